//! The drive file of `ballbar tune`: unknown keys refused at every level
//! with their line and column, physical bounds named with value and range,
//! the search's length bounded, and unstable settings reported as such.

use ballbar_diagnose::tune::{bounds, evaluate};
use ballbar_diagnose::{DiagnoseError, Status, TuneOptions, tune};
use ballbar_sim::{Controller, DriveParameters, Instability, SimError};

/// The paper's drive as JSON, one field a line, with `extra` lines added
/// after the first field.
fn params_json(extra: &str) -> String {
    let v = serde_json::to_value(DriveParameters::paper_table_1()).unwrap();
    let fields: Vec<String> =
        v.as_object().unwrap().iter().map(|(k, v)| format!("    \"{k}\": {v}")).collect();
    format!("{{\n  \"params\": {{\n{},\n{extra}{}\n  }}\n}}", fields[0], fields[1..].join(",\n"))
}

fn read_err(text: &str) -> DiagnoseError {
    TuneOptions::from_json(text).unwrap_err()
}

#[test]
fn the_paper_drive_written_out_reads_back_as_the_default() {
    let o = TuneOptions::from_json(&params_json("")).unwrap();
    assert_eq!(o, TuneOptions::default());
    assert_eq!(TuneOptions::from_json("{}").unwrap(), TuneOptions::default());
}

#[test]
fn unknown_keys_are_refused_at_every_level_with_line_and_column() {
    let at = |e: DiagnoseError| match e {
        DiagnoseError::DriveFile { message, line, column } => (message, line, column),
        other => panic!("{other}"),
    };
    let (m, line, column) = at(read_err("{\n  \"kp_gird\": [10]\n}"));
    assert!(m.starts_with("unknown field `kp_gird`, expected one of `params`"), "{m}");
    assert_eq!((line, column), (2, 11));
    // Inside params: the key is on line 4, after the first field.
    let (m, line, _) = at(read_err(&params_json("    \"amplifier_gian\": 7.8,\n")));
    assert!(m.starts_with("unknown field `amplifier_gian`"), "{m}");
    assert_eq!(line, 4);
    let (m, line, column) =
        at(read_err(r#"{"friction": {"coulomb_nm": 0.02, "static_nm": 2.2, "viscous_nm": 1}}"#));
    assert!(
        m.starts_with("unknown field `viscous_nm`, expected `coulomb_nm` or `static_nm`"),
        "{m}"
    );
    assert_eq!((line, column), (1, 64));
    let (m, _, _) = at(read_err(r#"{"current": {"kp": 10, "kd": 0, "ki": 1}}"#));
    assert!(m.starts_with("unknown field `ki`, expected `kp` or `kd`"), "{m}");
    let e = read_err(r#"{"kp_grid": "many"}"#).to_string();
    assert!(
        e.starts_with("drive file: invalid type: string \"many\"")
            && e.ends_with("(line 1, column 18)"),
        "{e}"
    );
}

#[test]
fn every_field_is_checked_against_its_bounds_with_value_and_unit() {
    let msg = |text: &str| read_err(text).to_string();
    let ka = params_json("").replace("\"amplifier_gain\": 7.8368", "\"amplifier_gain\": 1e30");
    assert_eq!(msg(&ka), "params.amplifier_gain 1e30 V/V is outside 0 < Ka ≤ 100000 V/V");
    let t = params_json("").replace("\"sampling_period_s\": 0.01", "\"sampling_period_s\": 1e-9");
    assert_eq!(msg(&t), "params.sampling_period_s 1e-9 s is outside 1e-6 ≤ T ≤ 1 s");
    let n = params_json("").replace("\"dac_bits\": 14", "\"dac_bits\": 40");
    assert_eq!(msg(&n), "params.dac_bits 40 bits is outside 2 ≤ n ≤ 32 bits");
    assert_eq!(
        msg(r#"{"current": {"kp": -1, "kd": 0}}"#),
        "current.kp -1 codes/count is outside 0 ≤ Kp ≤ 1e6 codes/count"
    );
    assert_eq!(
        msg(r#"{"friction": {"coulomb_nm": 0.02, "static_nm": 1e5}}"#),
        "friction.static_nm 100000 N·m is outside 0 ≤ M_s ≤ 10000 N·m"
    );
    assert_eq!(msg(r#"{"radius_mm": 1e9}"#), "radius_mm 1e9 mm is outside 10 ≤ R ≤ 2000 mm");
    assert_eq!(
        msg(r#"{"feed_mm_per_min": 1e-3}"#),
        "feed_mm_per_min 0.001 mm/min is outside 1 ≤ F ≤ 100000 mm/min"
    );
    assert_eq!(
        msg(r#"{"max_overshoot_percent": 150}"#),
        "max_overshoot_percent 150 % is outside 0 ≤ overshoot ≤ 100 %"
    );
    assert_eq!(
        msg(r#"{"max_crossings": 5000}"#),
        "max_crossings 5000 is outside 0 ≤ crossings ≤ 1000"
    );
    let long: Vec<String> = (1..=101).map(|k| k.to_string()).collect();
    assert_eq!(
        msg(&format!(r#"{{"kp_grid": [{}]}}"#, long.join(","))),
        "kp_grid = 101 is invalid: expected 1 to 100 gains, each 0 ≤ Kp ≤ 1e6 codes/count"
    );
    assert_eq!(
        msg(r#"{"kd_grid": [0, 1e7]}"#),
        "kd_grid = 1e7 is invalid: expected 1 to 100 gains, each 0 ≤ Kd ≤ 10000 codes·s/count"
    );
    // The grids' messages quote the very bounds the simulator checks.
    let (kp, kd) = (ballbar_sim::limits::drive::KP, ballbar_sim::limits::drive::KD);
    let o = TuneOptions::default();
    let e = TuneOptions { kp_grid: vec![-1.0], ..o.clone() }.validate().unwrap_err();
    assert!(e.to_string().ends_with(&format!("each {kp}")), "{e}");
    let e = TuneOptions { kd_grid: vec![f64::NAN], ..o }.validate().unwrap_err();
    assert!(e.to_string().ends_with(&format!("each {kd}")), "{e}");
    assert_eq!(bounds::MAX_GRID_LEN, 100);
}

#[test]
fn a_drive_that_cannot_follow_is_refused_with_its_top_speed() {
    // K1·U_max·Kg − K2·M_c·Kg: 9.8206 × 7.9990 V × 0.79577 mm/rad, less
    // the 0.02 N·m of Coulomb friction: 62.4 mm/s = 3746 mm/min.
    match read_err(r#"{"feed_mm_per_min": 5000}"#) {
        DiagnoseError::FeedAboveTopSpeed { top_speed_mm_per_min, .. } => {
            assert!((top_speed_mm_per_min - 3746.0).abs() < 2.0, "{top_speed_mm_per_min}")
        }
        other => panic!("{other}"),
    }
    // The drive's largest torque K1·U_max/K2 = 15.6 N·m: static friction
    // beyond it holds the slide for ever.
    match read_err(r#"{"friction": {"coulomb_nm": 0.02, "static_nm": 20}}"#) {
        DiagnoseError::FrictionAboveTorque {
            name: "friction.static_nm", max_torque_nm, ..
        } => {
            assert!((max_torque_nm - 15.55).abs() < 0.05, "{max_torque_nm}")
        }
        other => panic!("{other}"),
    }
    // A 20 mm lead makes a 15 m/min drive; at R 10 mm the 30° lead-in
    // (5.24 mm at 1000 mm/s²) reaches 60·√(2·1000·5.236) = 6139 mm/min.
    let fast = params_json("").replace("\"screw_lead_mm\": 5.0", "\"screw_lead_mm\": 20.0");
    let fast = fast.replacen('{', r#"{"radius_mm": 10, "feed_mm_per_min": 10000, "#, 1);
    match read_err(&fast) {
        DiagnoseError::LeadInTooShort { max_feed_mm_per_min, .. } => {
            assert!((max_feed_mm_per_min - 6139.0).abs() < 1.0, "{max_feed_mm_per_min}")
        }
        other => panic!("{other}"),
    }
}

#[test]
fn the_search_is_bounded_before_it_starts() {
    let t = std::time::Instant::now();
    // 1 mm/min: the movement cycle alone is 2401 s, 2.4·10⁷ sub-steps.
    match read_err(r#"{"feed_mm_per_min": 1}"#) {
        DiagnoseError::Simulation(SimError::TooLong {
            what: "movement cycle", sub_steps, ..
        }) => {
            assert!((sub_steps / 2.4e7 - 1.0).abs() < 1e-3, "{sub_steps}")
        }
        other => panic!("{other}"),
    }
    // T = 1 µs: 1.8·10⁷ sub-steps a setting (1 s step, 3.1 s cycle, 13.6 s
    // arc, all at 1 µs), times 314 settings.
    let fine =
        params_json("").replace("\"sampling_period_s\": 0.01", "\"sampling_period_s\": 1e-6");
    match read_err(&fine) {
        DiagnoseError::TooMuchWork { settings: 314, sub_steps_per_setting, limit, .. } => {
            assert!((sub_steps_per_setting / 1.77e7 - 1.0).abs() < 0.01, "{sub_steps_per_setting}");
            assert_eq!(limit, bounds::MAX_SEARCH_SUB_STEPS);
        }
        other => panic!("{other}"),
    }
    // The same drive with a grid of one setting is within the budget.
    let one = fine.replacen('{', r#"{"kp_grid": [20], "kd_grid": [0.05], "#, 1);
    let o = TuneOptions::from_json(&one).unwrap();
    assert!(3.0 * o.sub_steps_per_setting().unwrap() < bounds::MAX_SEARCH_SUB_STEPS as f64);
    assert!(t.elapsed().as_secs_f64() < 1.0);
    // The default search, a setting: the step's 10⁴ sub-steps, the cycle's
    // 314 periods of 100, the arc's 12.58 s (+ 1 s) at 1 ms: 54 984.
    let d = TuneOptions::default().sub_steps_per_setting().unwrap();
    assert!((d - 54_984.0).abs() < 1.0, "{d}");
}

#[test]
fn an_unstable_gain_is_reported_unstable_from_the_characteristic_polynomial() {
    // Kp = 80 without D is past the P loop's limit of 60.006 (T = 10 ms):
    // the largest pole is at |z| = 1.08555.
    let s = evaluate(&TuneOptions::default(), Controller { kp: 80.0, kd: 0.0 }).unwrap();
    assert_eq!(s.status(), Status::Unstable);
    assert!(!s.stable && !s.acceptable);
    match s.instability {
        Some(Instability::PoleOutsideUnitCircle { largest_pole_magnitude }) => {
            assert!((largest_pole_magnitude - 1.085_548).abs() < 1e-5)
        }
        other => panic!("{other:?}"),
    }
    // JSON carries the verdict and its reason instead of numbers.
    let j = serde_json::to_value(&s).unwrap();
    assert_eq!(j["status"], "unstable");
    assert_eq!(j["instability"]["cause"], "pole_outside_unit_circle");
    for m in ["reversal_lag_ms", "spike_um", "overshoot_percent", "crossings"] {
        assert!(j[m].is_null(), "{m}: {}", j[m]);
    }
    let back: ballbar_diagnose::Setting = serde_json::from_value(j).unwrap();
    assert_eq!(back.instability, s.instability);
    // The paper's setting stays stable, with its numbers.
    let p = evaluate(&TuneOptions::default(), Controller::PAPER_COMPENSATED).unwrap();
    assert_eq!((p.status(), p.instability), (Status::Stable, None));
    assert!((p.overshoot_percent - 28.57).abs() < 0.01 && p.crossings == 5, "{p:?}");
    let j = serde_json::to_value(&p).unwrap();
    assert_eq!((j["status"].as_str(), j["spike_um"].as_f64()), (Some("stable"), Some(p.spike_um)));
    let e = evaluate(&TuneOptions::default(), Controller { kp: f64::NAN, kd: 0.0 }).unwrap_err();
    assert!(e.to_string().starts_with("controller.kp NaN codes/count is outside"), "{e}");
}

/// The default options with the position loop sampled every `t` s.
fn sampled_every(t: f64) -> TuneOptions {
    let mut o = TuneOptions::default();
    o.params.sampling_period_s = t;
    o
}

#[test]
fn an_unstable_paper_or_current_setting_is_reported_and_the_search_goes_on() {
    // T = 40 ms: the paper's Kp 25, Kd 0.1 has a pole at |z| = 1.0368, the
    // ξ = 0.707 Kp (0.6723) is stable.
    let t = tune(&sampled_every(0.04)).unwrap();
    assert_eq!(t.paper.status(), Status::Unstable);
    match t.paper.instability {
        Some(Instability::PoleOutsideUnitCircle { largest_pole_magnitude }) => {
            assert!((largest_pole_magnitude - 1.036_84).abs() < 1e-4)
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(t.before.status(), Status::Stable);
    assert!(t.best.acceptable && t.unstable >= 1 && t.unstable < t.evaluated);
    // T = 80 ms: even the ξ = 0.707 Kp is unstable (|z| = 1.1283).
    let t = tune(&sampled_every(0.08)).unwrap();
    assert_eq!(t.before.status(), Status::Unstable);
    match t.before.instability {
        Some(Instability::PoleOutsideUnitCircle { largest_pole_magnitude }) => {
            assert!((largest_pole_magnitude - 1.128_32).abs() < 1e-4)
        }
        other => panic!("{other:?}"),
    }
    // Nothing on a grid of unstable gains: the error counts them.
    let o = TuneOptions { kp_grid: vec![40.0, 60.0], kd_grid: vec![0.0], ..sampled_every(0.08) };
    match tune(&o).unwrap_err() {
        DiagnoseError::NoAcceptableSetting { evaluated: 4, unstable: 4, .. } => {}
        other => panic!("{other}"),
    }
}
