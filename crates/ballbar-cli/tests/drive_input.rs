//! Black-box tests of the drive file of `ballbar tune` and the gains of
//! `ballbar drive`: unknown keys, physical bounds, the length of the
//! simulations, and unstable loops reported as such, never as numbers.

// Shared with the other test binaries, which use the fixtures.
#[allow(dead_code)]
mod support;

use std::path::PathBuf;
use std::time::Instant;

use support::{ballbar, fails_with, stdout_of};

/// Table 1 as the drive file's `params`, one field a line.
const TABLE_1: &str = r#"{
  "params": {
    "rated_power_w": 300.0,
    "rated_voltage_v": 75.0,
    "rated_torque_nm": 1.18,
    "rated_speed_rpm": 2500.0,
    "max_current_a": 40.0,
    "armature_resistance_ohm": 1.1,
    "torque_constant_nm_per_a": 0.273,
    "velocity_constant_v_s_per_rad": 0.273,
    "max_angular_acceleration_rad_per_s2": 38400.0,
    "rotor_inertia_kg_m2": 0.00027,
    "load_inertia_kg_m2": 0.002583,
    "viscous_friction_nm_s_per_rad": 0.00037242,
    "tachometer_gain_v_s_per_rad": 0.0668,
    "amplifier_gain": 7.8368,
    "screw_lead_mm": 5.0,
    "gear_ratio": 1.0,
    "encoder_pulses_per_rev": 2500.0,
    "dac_voltage_v": 8.0,
    "dac_bits": 14,
    "slide_mass_kg": 30.0,
    "cutting_force_n": 1000.0,
    "sampling_period_s": 0.01
  }
}"#;

/// Table 1 with one field's text replaced, and `extra` members added.
fn table_1(from: &str, to: &str, extra: &str) -> String {
    assert!(TABLE_1.contains(from), "{from}");
    TABLE_1.replace(from, to).replacen('{', &format!("{{{extra}"), 1)
}

struct Drive {
    dir: tempfile::TempDir,
}

impl Drive {
    fn new() -> Drive {
        Drive { dir: tempfile::tempdir().unwrap() }
    }

    /// Writes `text` as `name` and returns its path.
    fn file(&self, name: &str, text: &str) -> PathBuf {
        let p = self.dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}

/// `tune --drive FILE` fails with `code` and `needle`, within a few seconds.
#[track_caller]
fn tune_fails(file: &PathBuf, code: i32, needle: &str) {
    let t = Instant::now();
    fails_with(ballbar().arg("tune").arg("--drive").arg(file), code, needle);
    assert!(t.elapsed().as_secs_f64() < 10.0, "{needle}: {:?}", t.elapsed());
}

fn json(cmd: &mut assert_cmd::Command) -> serde_json::Value {
    let text = stdout_of(cmd);
    assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
    serde_json::from_str(&text).unwrap()
}

#[test]
fn unknown_keys_are_refused_at_every_level_with_line_and_column() {
    let d = Drive::new();
    let top = d.file("top.json", "{\n  \"kp_gird\": [10]\n}");
    tune_fails(&top, 2, "top.json: drive file: unknown field `kp_gird`, expected one of `params`");
    tune_fails(&top, 2, "(line 2, column 11)");
    let params = d.file(
        "params.json",
        &table_1("\"gear_ratio\": 1.0", "\"gear_ratio\": 1.0, \"gear\": 2", ""),
    );
    tune_fails(&params, 2, "params.json: drive file: unknown field `gear`, expected one of");
    tune_fails(&params, 2, "(line 18, column 29)");
    let friction = d.file(
        "friction.json",
        r#"{"friction": {"coulomb_nm": 0.02, "static_nm": 2.2, "viscous_nm": 1}}"#,
    );
    tune_fails(
        &friction,
        2,
        "unknown field `viscous_nm`, expected `coulomb_nm` or `static_nm` (line 1, column 64)",
    );
    let current = d.file("current.json", r#"{"current": {"kp": 10, "kd": 0, "ki": 1}}"#);
    tune_fails(&current, 2, "unknown field `ki`, expected `kp` or `kd` (line 1, column 36)");
    // The full Table 1 is accepted as it is.
    let ok = d.file(
        "ok.json",
        &table_1("\"dac_bits\": 14", "\"dac_bits\": 14", r#""kp_grid": [25], "kd_grid": [0.1], "#),
    );
    let j = json(ballbar().args(["tune", "--format", "json", "--drive"]).arg(&ok));
    assert_eq!(j["evaluated"], 3);
}

#[test]
fn every_parameter_is_bounded_and_named_with_its_value_and_range() {
    let d = Drive::new();
    for (name, text, needle) in [
        (
            "ka.json",
            table_1("\"amplifier_gain\": 7.8368", "\"amplifier_gain\": 1e30", ""),
            "ka.json: params.amplifier_gain 1e30 V/V is outside 0 < Ka ≤ 100000 V/V",
        ),
        (
            "t.json",
            table_1("\"sampling_period_s\": 0.01", "\"sampling_period_s\": 1e-9", ""),
            "params.sampling_period_s 1e-9 s is outside 1e-6 ≤ T ≤ 1 s",
        ),
        (
            "kth.json",
            table_1(
                "\"tachometer_gain_v_s_per_rad\": 0.0668",
                "\"tachometer_gain_v_s_per_rad\": -1",
                "",
            ),
            "params.tachometer_gain_v_s_per_rad -1 V·s/rad is outside 0 ≤ Kth ≤ 10 V·s/rad",
        ),
        (
            "bits.json",
            table_1("\"dac_bits\": 14", "\"dac_bits\": 1", ""),
            "params.dac_bits 1 bits is outside 2 ≤ n ≤ 32 bits",
        ),
        (
            "radius.json",
            r#"{"radius_mm": 1e9}"#.into(),
            "radius_mm 1e9 mm is outside 10 ≤ R ≤ 2000 mm",
        ),
        (
            "feed.json",
            r#"{"feed_mm_per_min": 1e-3}"#.into(),
            "feed_mm_per_min 0.001 mm/min is outside 1 ≤ F ≤ 100000 mm/min",
        ),
        (
            "kp.json",
            r#"{"current": {"kp": -5, "kd": 0}}"#.into(),
            "current.kp -5 codes/count is outside 0 ≤ Kp ≤ 1e6 codes/count",
        ),
        (
            "static.json",
            r#"{"friction": {"coulomb_nm": 0.02, "static_nm": 20}}"#.into(),
            "friction.static_nm 20 N·m is more than the drive's largest torque, 15.56 N·m (K1·U_max/K2)",
        ),
        (
            "overshoot.json",
            r#"{"max_overshoot_percent": 1000}"#.into(),
            "max_overshoot_percent 1000 % is outside 0 ≤ overshoot ≤ 100 %",
        ),
        (
            "crossings.json",
            r#"{"max_crossings": 100000}"#.into(),
            "max_crossings 100000 is outside 0 ≤ crossings ≤ 1000",
        ),
        (
            "grid.json",
            r#"{"kd_grid": [0, 0.1, 1e9]}"#.into(),
            "kd_grid = 1e9 is invalid: expected 1 to 100 gains, each 0 ≤ Kd ≤ 10000 codes·s/count",
        ),
        (
            "empty.json",
            r#"{"kp_grid": []}"#.into(),
            "kp_grid = 0 is invalid: expected 1 to 100 gains",
        ),
        (
            "fast.json",
            r#"{"feed_mm_per_min": 5000}"#.into(),
            "feed_mm_per_min 5000 mm/min is more than the drive's top speed, 3746 mm/min",
        ),
    ] {
        tune_fails(&d.file(name, &text), 2, needle);
    }
}

#[test]
fn no_drive_file_can_make_the_search_hang_or_exhaust_memory() {
    let d = Drive::new();
    // Once a 192 GB allocation: now refused at once.
    tune_fails(
        &d.file("slow.json", r#"{"feed_mm_per_min": 1}"#),
        2,
        "simulation: the movement cycle would take 2.4e7 sub-steps (2400 s simulated in steps of 1e-4 s), more than the limit of 4000000",
    );
    // Once a search that never ended.
    let fine = table_1("\"sampling_period_s\": 0.01", "\"sampling_period_s\": 1e-6", "");
    tune_fails(
        &d.file("fine.json", &fine),
        2,
        "the search would simulate up to 5.563e9 sub-steps (314 settings × 1.772e7 each), more than the limit of 5e8",
    );
    tune_fails(
        &d.file("far.json", r#"{"radius_mm": 2000, "feed_mm_per_min": 10}"#),
        2,
        "the search would simulate up to",
    );
}

#[test]
fn an_unstable_current_setting_is_reported_unstable_and_the_search_goes_on() {
    let d = Drive::new();
    // Kp = 80 without D: past the sampled P loop's limit, Kp 60.006.
    let f = d.file(
        "cur.json",
        r#"{"current": {"kp": 80, "kd": 0}, "kp_grid": [20, 70], "kd_grid": [0.1]}"#,
    );
    let j = json(ballbar().args(["tune", "--format", "json", "--drive"]).arg(&f));
    let before = &j["before"];
    assert_eq!(before["status"], "unstable");
    assert_eq!(before["stable"], false);
    assert_eq!(before["instability"]["cause"], "pole_outside_unit_circle");
    let rho = before["instability"]["largest_pole_magnitude"].as_f64().unwrap();
    assert!((rho - 1.085_548).abs() < 1e-5, "{rho}");
    for m in ["reversal_lag_ms", "spike_um", "overshoot_percent", "crossings"] {
        assert!(before[m].is_null(), "{m}");
    }
    // Kp = 70, Kd = 0.1 is unstable too; the paper's setting is not.
    assert_eq!((j["evaluated"].as_u64(), j["unstable"].as_u64()), (Some(4), Some(2)));
    assert_eq!(j["paper"]["status"], "stable");
    assert!((j["paper"]["overshoot_percent"].as_f64().unwrap() - 28.57).abs() < 0.01);
    let text = stdout_of(ballbar().arg("tune").arg("--drive").arg(&f));
    assert!(
        text.contains("current                Kp  80.000  Kd  0.000  unstable: the sampled position loop has a pole at |z| = 1.0855")
            && text.contains("; 2 unstable"),
        "{text}"
    );
    assert!(!text.contains("inf") && !text.contains("NaN"), "{text}");
}

#[test]
fn no_acceptable_setting_is_exit_1_with_the_count_of_unstable_ones() {
    let d = Drive::new();
    // T = 80 ms: Kp 40 and 60 are unstable, so are the paper's Kp 25,
    // Kd 0.1 and the ξ = 0.707 Kp.
    let f = d.file(
        "slow.json",
        &table_1(
            "\"sampling_period_s\": 0.01",
            "\"sampling_period_s\": 0.08",
            r#""kp_grid": [40, 60], "kd_grid": [0], "#,
        ),
    );
    tune_fails(
        &f,
        1,
        "no controller setting on the grid meets the limits (overshoot ≤ 30 %, crossings ≤ 6): 4 evaluated, 4 of them unstable",
    );
}

#[test]
fn drive_params_says_when_the_damping_gives_an_unstable_sampled_loop() {
    let j = json(ballbar().args(["drive", "params", "--format", "json"]));
    assert_eq!((j["status"].as_str(), j["stable"].as_bool()), (Some("stable"), Some(true)));
    assert!((j["kp_stability_limit"].as_f64().unwrap() - 60.0064).abs() < 1e-3);
    assert!(j["instability"].is_null());
    // ξ = 0.2 by eq. (22): Kp = 125.58, twice the sampled loop's limit.
    let j = json(ballbar().args(["drive", "params", "--xi", "0.2", "--format", "json"]));
    assert_eq!(j["status"], "unstable");
    assert!((j["kp"].as_f64().unwrap() - 125.583).abs() < 1e-3);
    let rho = j["instability"]["largest_pole_magnitude"].as_f64().unwrap();
    assert!((rho - 1.2590).abs() < 1e-4, "{rho}");
    let text = stdout_of(ballbar().args(["drive", "params", "--xi", "0.2"]));
    assert!(
        text.contains(
            "the sampled loop with this Kp is unstable: its largest pole is at |z| = 1.2590"
        ),
        "{text}"
    );
    fails_with(
        ballbar().args(["drive", "params", "--xi", "1e9"]),
        2,
        "--xi: the damping ratio 1e9 is outside 0.01 ≤ ξ ≤ 100",
    );
    fails_with(
        ballbar().args(["drive", "params", "--xi", "NaN"]),
        2,
        "--xi: the damping ratio NaN is outside",
    );
}

#[test]
fn drive_reversal_checks_its_gains_and_reports_an_unstable_loop() {
    fails_with(
        ballbar().args(["drive", "reversal", "--kp", "2e6"]),
        2,
        "--kp 2e6 codes/count is outside 0 ≤ Kp ≤ 1e6 codes/count",
    );
    fails_with(
        ballbar().args(["drive", "reversal", "--kd=-1"]),
        2,
        "--kd -1 codes·s/count is outside 0 ≤ Kd ≤ 10000 codes·s/count",
    );
    fails_with(ballbar().args(["drive", "reversal", "--kp", "inf"]), 2, "--kp inf codes/count");
    let j = json(ballbar().args(["drive", "reversal", "--kp", "80", "--format", "json"]));
    assert_eq!((j["status"].as_str(), j["stable"].as_bool()), (Some("unstable"), Some(false)));
    for m in ["reversal_lag_ms", "peak_following_error_um", "overshoot_percent", "step_crossings"] {
        assert!(j[m].is_null(), "{m}");
    }
    let text = stdout_of(ballbar().args(["drive", "reversal", "--kp", "25", "--kd", "1.2"]));
    assert!(
        text.contains("unstable: the sampled position loop has a pole at |z| = 1.125090")
            && text.contains("no reversal lag"),
        "{text}"
    );
    let d = Drive::new();
    let svg = d.dir.path().join("x.svg");
    fails_with(
        ballbar().args(["drive", "reversal", "--kp", "80", "--plot"]).arg(&svg),
        1,
        "cannot plot the movement cycle with Kp = 80, Kd = 0: the loop is unstable",
    );
    assert!(!svg.exists());
    // The paper's settings keep their numbers (docs/drive-model.md).
    let j = json(
        ballbar().args(["drive", "reversal", "--kp", "25", "--kd", "0.1", "--format", "json"]),
    );
    assert_eq!(j["status"], "stable");
    assert!((j["reversal_lag_ms"].as_f64().unwrap() - 13.2).abs() < 0.05);
    assert!((j["overshoot_percent"].as_f64().unwrap() - 28.57).abs() < 0.01);
    assert_eq!(j["step_crossings"], 5);
    // A slow loop that does not settle within the step's second says so.
    let j = json(ballbar().args(["drive", "reversal", "--kp", "0.5", "--format", "json"]));
    assert_eq!((j["status"].as_str(), j["settling_time_s"].is_null()), (Some("not_settled"), true));
}
