//! Black-box tests of `ballbar identify`: the `servo-mismatch` scenario's
//! drives (Y lags X by 0.5 ms) run by part programs at four feeds, their
//! Kv given back; sets that cannot give Kv refused in one line.

#[allow(dead_code)]
mod support;

use support::{ballbar, fails_with, fixture, stdout_of, tests_at};

/// The modern axis's velocity loop (13.042 ms) plus half its 1 ms period.
const VELOCITY_LAG_MS: &str = "13.542";
/// Its loop gain for ξ = 0.707, 1/(4ξ²τ), and Y's with 0.5 ms more lag.
const KV_X_PER_S: f64 = 38.35;
const KV_Y_PER_S: f64 = 37.63;

#[test]
fn four_feeds_give_each_axis_its_kv() {
    let dir = tempfile::tempdir().unwrap();
    let files = tests_at(dir.path(), "servo-mismatch", &[500, 1000, 2000, 3000]);
    let j: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar()
            .args(["identify", "--format", "json", "--velocity-lag-ms", VELOCITY_LAG_MS])
            .args(&files),
    ))
    .unwrap();
    let id = &j["identification"];
    assert_eq!(j["files"].as_array().unwrap().len(), 4);
    assert_eq!(id["plane"], "XY");
    assert_eq!(id["feeds"].as_array().unwrap().len(), 4);
    for (k, name, want) in [(0, "X", KV_X_PER_S), (1, "Y", KV_Y_PER_S)] {
        let ax = &id["axes"][k];
        assert_eq!(ax["axis"], name);
        let kv = ax["kv_per_s"]["value"].as_f64().unwrap();
        assert!((kv - want).abs() < 0.01 * want, "{name}: {kv}");
        assert!(ax["kv_per_s"]["std_err"].as_f64().unwrap() > 0.0);
        let lag = ax["lag_ms"]["value"].as_f64().unwrap();
        assert!((lag - 1e3 / want).abs() < 0.01 * lag, "{name}: {lag}");
    }
    // No friction in this machine: no stick to read.
    let sticks = j["sticks"].as_array().unwrap();
    assert_eq!(sticks.len(), 4);
    assert!(sticks.iter().all(|t| t["reversals"].as_array().unwrap().is_empty()));
    let dt = id["servo_mismatch_ms"]["value"].as_f64().unwrap();
    assert!((dt + 0.5).abs() < 0.01, "{dt}");
    // Y lags by 0.5 ms over X's 26.08 ms: raise Y's Kv by 1.92 %.
    assert_eq!(id["match_lags"]["axis"], "Y");
    let raise = id["match_lags"]["raise_kv_percent"]["value"].as_f64().unwrap();
    assert!((raise - 100.0 * 0.5 / 26.08).abs() < 0.02, "{raise}");

    let text =
        stdout_of(ballbar().args(["identify", "--velocity-lag-ms", VELOCITY_LAG_MS]).args(&files));
    assert!(text.contains("X: lag T 26.08"), "{text}");
    assert!(text.contains("position-loop gain Kv 38.3"), "{text}");
    assert!(text.contains("no stick-shaped reversal spike"), "{text}");
}

#[test]
fn the_papers_drive_gives_its_loop_gain_and_its_static_friction() {
    // The paper's machine with its friction (X 2.2 N·m, Y 0.3 N·m), lost
    // motion compensated, at two feeds; τₑ = 13.04 ms + 10 ms/2.
    let dir = tempfile::tempdir().unwrap();
    let files = tests_at(dir.path(), "paper-backlash-compensated", &[1000, 2000]);
    let j: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar()
            .args(["identify", "--format", "json", "--velocity-lag-ms", "18.042"])
            .args(&files),
    ))
    .unwrap();
    for ax in j["identification"]["axes"].as_array().unwrap() {
        let kv = ax["kv_per_s"]["value"].as_f64().unwrap();
        assert!((kv - 38.35).abs() < 0.10 * 38.35, "{ax}");
    }
    let mut x = 0;
    for t in j["sticks"].as_array().unwrap() {
        for r in t["reversals"].as_array().unwrap().iter().filter(|r| r["axis"] == "X") {
            let ms = r["static_friction_nm"]["value"].as_f64().unwrap();
            assert!((ms - 2.2).abs() < 0.2 * 2.2, "{r}");
            x += 1;
        }
    }
    assert_eq!(x, 4, "{}", j["sticks"]);
    // Each test's own trace fit agrees with the feed slope.
    let tests = j["tests"].as_array().unwrap();
    assert_eq!(tests.len(), 2);
    for t in tests {
        let kv = t["identification"]["axes"][0]["kv_per_s"]["value"].as_f64().unwrap();
        assert!((kv - 38.35).abs() < 0.10 * 38.35, "{t}");
    }
    for a in j["agreement"].as_array().unwrap() {
        assert_eq!(a["agree"], true, "{a}");
    }
}

#[test]
fn one_test_gives_its_drive_from_the_trace_around_its_reversals() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.json");
    let file = fixture("paper-initial.b5r");
    let j: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar()
            .args(["identify", "--format", "json", "--drive-axis", "X", "--drive-out"])
            .arg(&out)
            .arg(&file),
    ))
    .unwrap();
    assert!(j["identification"].is_null(), "one feed: no feed slope");
    let x = &j["tests"][0]["identification"]["axes"][0];
    assert_eq!(x["axis"], "X");
    assert_eq!(x["kv_source"], "reversal_fit");
    // Table 1's loop (Kp for ξ = 0.707) and the scenario's 2.2 N·m on X.
    let kv = x["kv_per_s"]["value"].as_f64().unwrap();
    assert!((kv - 38.35).abs() < 0.10 * 38.35, "{x}");
    let ms = x["static_friction_nm"]["value"].as_f64().unwrap();
    assert!((ms - 2.2).abs() < 0.2 * 2.2, "{x}");
    assert_eq!(j["tests"][0]["identification"]["axes"][1]["kv_source"], "servo_mismatch");
    // The written drive carries both, and tune starts from it.
    assert_eq!(j["drive_out"]["kv_from"], "one-test fit");
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let static_nm = written["friction"]["static_nm"].as_f64().unwrap();
    assert!((static_nm - ms).abs() < 1e-9, "{written}");
    let kp = written["current"]["kp"].as_f64().unwrap();
    assert!((kp * 3.816 - kv).abs() < 0.01 * kv, "{kp}");
    let tuned: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar().args(["tune", "--format", "json", "--drive"]).arg(&out),
    ))
    .unwrap();
    assert!((tuned["before"]["kp"].as_f64().unwrap() - kp).abs() < 1e-9);

    let text = stdout_of(ballbar().arg("identify").arg(&file));
    assert!(text.contains("X: Kv "), "{text}");
    assert!(text.contains("N·m for the assumed motor"), "{text}");
    // No friction: no stick, and one test gives only the servo mismatch.
    fails_with(
        ballbar().arg("identify").arg(fixture("servo-mismatch.b5r")),
        2,
        "no axis sticks at its reversals, so one test identifies only the servo mismatch",
    );
}

#[test]
fn one_feed_or_a_mixed_set_is_refused_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let one = tests_at(dir.path(), "servo-mismatch", &[1000]);
    fails_with(
        ballbar().arg("identify").arg(&one[0]).arg(&one[0]),
        2,
        "one feed (1000 mm/min) identifies only the servo mismatch Δt = T_A − T_B = -0.500 ms",
    );
    let other = tests_at(dir.path(), "healthy", &[2000]);
    fails_with(
        ballbar().arg("identify").arg(&one[0]).arg(&other[0]),
        2,
        "healthy-2000.b5r: test 2 is of machine \"ballbar-sim scenario healthy\"",
    );
    fails_with(
        ballbar().arg("identify").arg(&one[0]).arg(fixture("partial-zx.b5r")),
        2,
        "test 2 is of plane ZX, test 1 of XY: one plane at a time",
    );
    // Without its velocity lag a drive at ξ = 0.707 barely reduces the
    // radius: no real lags explain the set.
    let more = tests_at(dir.path(), "servo-mismatch", &[3000]);
    fails_with(
        ballbar().arg("identify").arg(&one[0]).arg(&more[0]),
        2,
        "too small for the servo mismatch",
    );
    fails_with(
        ballbar().args(["identify", "--velocity-lag-ms=-1"]).arg(&one[0]).arg(&more[0]),
        2,
        "--velocity-lag-ms -1 is outside 0 to 1000 ms",
    );
}

#[test]
fn the_identified_drive_is_written_for_tune_and_its_velocity_lag_read_from_the_drive() {
    let dir = tempfile::tempdir().unwrap();
    let files = tests_at(dir.path(), "servo-mismatch", &[1000, 2000, 3000]);
    // The default base is the paper's drive: Kp such that K = Kv of Y.
    let paper = dir.path().join("paper-y.json");
    let j: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar()
            .args(["identify", "--format", "json", "--velocity-lag-ms", VELOCITY_LAG_MS])
            .args(&files)
            .args(["--drive-axis", "Y", "--drive-out"])
            .arg(&paper),
    ))
    .unwrap();
    assert_eq!(j["drive_out"]["axis"], "Y");
    // The paper's K per unit Kp, K1·Kc·Ke = 3.816 1/s.
    let kp = j["drive_out"]["kp"].as_f64().unwrap();
    assert!((kp * 3.816 - KV_Y_PER_S).abs() < 0.01 * KV_Y_PER_S, "{kp}");
    let tuned: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar().args(["tune", "--format", "json", "--drive"]).arg(&paper),
    ))
    .unwrap();
    let before = tuned["before"]["kp"].as_f64().unwrap();
    assert!((before - kp).abs() < 1e-9, "{before} against {kp}");

    // A base drive with the scenario's own loop (1 ms, fine encoder and
    // DAC): τₑ = τ + T/2 comes from it, and its Kp is the scenario's.
    let mut base: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&paper).unwrap()).unwrap();
    base["params"]["sampling_period_s"] = 0.001.into();
    base["params"]["encoder_pulses_per_rev"] = 5_000_000.0.into();
    base["params"]["dac_bits"] = 24.into();
    let base_file = dir.path().join("modern.json");
    std::fs::write(&base_file, base.to_string()).unwrap();
    let j: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar().args(["identify", "--format", "json", "--drive"]).arg(&base_file).args(&files),
    ))
    .unwrap();
    let id = &j["identification"];
    let tau = id["options"]["velocity_lag_ms"].as_f64().unwrap();
    assert!((tau - 13.542).abs() < 1e-3, "{tau}");
    let kv = id["axes"][0]["kv_per_s"]["value"].as_f64().unwrap();
    assert!((kv - KV_X_PER_S).abs() < 0.01 * KV_X_PER_S, "{kv}");
    assert!(j["drive_out"].is_null());

    fails_with(
        ballbar()
            .args(["identify", "--velocity-lag-ms", VELOCITY_LAG_MS])
            .args(&files)
            .args(["--drive-axis", "Z", "--drive-out"])
            .arg(dir.path().join("z.json")),
        2,
        "--drive-axis Z: the tests' axes are X and Y",
    );
}

/// The drive `identify --drive-out` writes from the paper's initial test
/// drives a healthy machine's X in `simulate --drive`: the friction it
/// identified comes back as the stick-slip spike it was read from.
#[test]
fn the_identified_drive_drives_the_simulator() {
    let dir = tempfile::tempdir().unwrap();
    let (drive, test) = (dir.path().join("x.json"), dir.path().join("h.b5r"));
    stdout_of(
        ballbar()
            .arg("identify")
            .arg(fixture("paper-initial.b5r"))
            .args(["--drive-axis", "X", "--drive-out"])
            .arg(&drive),
    );
    stdout_of(
        ballbar()
            .args(["simulate", "--scenario", "healthy", "--drive-axis", "X", "--drive"])
            .arg(&drive)
            .arg("-o")
            .arg(&test),
    );
    let j: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar().args(["analyse", "--format", "json"]).arg(&test),
    ))
    .unwrap();
    let e = &j["fit"]["errors"];
    // paper-initial's X spikes read 150 µm with its 60 µm of lost motion;
    // the healthy machine has none, so the stick shows whole.
    let spike = e["reversal_spikes_a_pos_um"].as_f64().unwrap();
    assert!(spike > 150.0 && spike < 260.0, "{spike}");
    assert!(e["reversal_spikes_b_pos_um"].as_f64().unwrap().abs() < 1.0, "Y is not driven");
    fails_with(
        ballbar()
            .args(["simulate", "--scenario", "healthy", "--drive-axis", "Q", "--drive"])
            .arg(&drive)
            .arg("-o")
            .arg(dir.path().join("q.b5r")),
        2,
        "--drive-axis Q: the scenario's test is in XY with axes X and Y",
    );
}

/// A test whose reversal fits give lags its servo mismatch contradicts
/// (the loop demo's machine, its drive taken for the paper's) writes no
/// drive: `tune` would refuse the same Kv.
#[test]
fn an_unreliable_fit_writes_no_drive() {
    let dir = tempfile::tempdir().unwrap();
    stdout_of(ballbar().args(["demo", "--loop", "--out"]).arg(dir.path()));
    let out = dir.path().join("x.json");
    fails_with(
        ballbar()
            .arg("identify")
            .arg(dir.path().join("1-measured-f1000.b5r"))
            .args(["--drive-axis", "X", "--drive-out"])
            .arg(&out),
        2,
        "--drive-out: the tests' reversal fits give lags their servo mismatch contradicts",
    );
    assert!(!out.exists());
}
