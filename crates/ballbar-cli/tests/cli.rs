//! Black-box tests of the `ballbar` command: exit codes, output, JSON
//! members, a bad-input case for each subcommand.

mod support;

use support::{ballbar, fails_with, fixture, stdout_of};

#[test]
fn info_on_fixtures_and_bad_input() {
    let text = stdout_of(ballbar().arg("info").arg(fixture("paper-initial.b5r")));
    assert!(text.contains("1500 in the data arc") && text.contains("plane        XY"), "{text}");
    let json: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar().args(["info", "--format", "json"]).arg(fixture("ideal-sin3.csv")),
    ))
    .unwrap();
    assert_eq!(json["runs"][0]["arc_samples"], 1500);
    assert_eq!(json["test_radius_mm"], 100.0);
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.b5r");
    std::fs::write(&bad, "<TEST_DOCUMENT><TEST_SPEC>").unwrap();
    fails_with(ballbar().arg("info").arg(&bad), 2, "is not closed");
    fails_with(
        ballbar().arg("info").arg(dir.path().join("missing.b5r")),
        2,
        "cannot read the file",
    );
    fails_with(ballbar().arg("info"), 2, "required");
}

#[test]
fn info_on_the_real_file() {
    let Some(p) = ballbar_testdata::RealFile::Xy360.path() else { return };
    let json: serde_json::Value =
        serde_json::from_str(&stdout_of(ballbar().args(["info", "--format", "json"]).arg(p)))
            .unwrap();
    assert_eq!(json["machine"], "Volumetric examples");
    assert_eq!(json["runs"][0]["arc_samples"], 1507);
    assert_eq!(json["runs"][1]["arc_samples"], 1506);
    let first = json["runs"][0]["first_arc_angle_deg"].as_f64().unwrap();
    assert!((first - 45.1194).abs() < 1e-4);
}

#[test]
fn simulate_lists_writes_and_never_overwrites() {
    let list = stdout_of(ballbar().args(["simulate", "--list"]));
    assert!(list.lines().any(|l| l.starts_with("paper-initial")) && list.lines().count() >= 20);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.b5r");
    stdout_of(
        ballbar().args(["simulate", "--scenario", "squareness", "--seed", "3", "-o"]).arg(&out),
    );
    let t = ballbar_data_read(&out);
    assert_eq!(t.runs.len(), 2);
    // Same seed, same bytes; the file is not replaced without --force.
    let first = std::fs::read(&out).unwrap();
    fails_with(
        ballbar().args(["simulate", "--scenario", "squareness", "-o"]).arg(&out),
        2,
        "exists",
    );
    stdout_of(
        ballbar()
            .args(["simulate", "--scenario", "squareness", "--seed", "3", "--force", "-o"])
            .arg(&out),
    );
    assert_eq!(std::fs::read(&out).unwrap(), first);
    fails_with(
        ballbar().args(["simulate", "--scenario", "nope", "-o"]).arg(dir.path().join("x.b5r")),
        2,
        "unknown scenario",
    );
    fails_with(
        ballbar().args(["simulate", "--scenario", "healthy", "-o"]).arg(dir.path().join("x.txt2")),
        2,
        "unknown output format",
    );
}

fn ballbar_data_read(p: &std::path::Path) -> ballbar_data::Test {
    ballbar_data::read_path(p, &Default::default()).unwrap()
}

#[test]
fn drive_params_and_reversal() {
    let v: serde_json::Value =
        serde_json::from_str(&stdout_of(ballbar().args(["drive", "params", "--format", "json"])))
            .unwrap();
    for key in
        ["alpha", "ka", "k1", "k2", "kc", "ke", "kg", "tau_s", "kp", "xi", "omega_n_rad_per_s"]
    {
        assert!(v[key].is_number(), "{key} missing");
    }
    assert!((v["kp"].as_f64().unwrap() - 10.0821).abs() / 10.0821 < 0.005);
    assert!((v["alpha"].as_f64().unwrap() - 0.3441).abs() / 0.3441 < 0.005);
    let slow: serde_json::Value =
        serde_json::from_str(&stdout_of(ballbar().args(["drive", "reversal", "--format", "json"])))
            .unwrap();
    let fast: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar().args(["drive", "reversal", "--kp", "25", "--kd", "0.1", "--format", "json"]),
    ))
    .unwrap();
    for v in [&slow, &fast] {
        for key in ["reversal_lag_ms", "peak_following_error_um", "overshoot_percent"] {
            assert!(v[key].is_number(), "{key} missing");
        }
    }
    assert!(
        fast["reversal_lag_ms"].as_f64().unwrap() < 0.6 * slow["reversal_lag_ms"].as_f64().unwrap()
    );
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("cycle.svg");
    stdout_of(ballbar().args(["drive", "reversal", "--plot"]).arg(&svg));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.contains("polyline") && text.contains("reversal lag"));
    fails_with(ballbar().args(["drive", "params", "--xi=-1"]), 2, "damping");
    fails_with(ballbar().args(["drive", "reversal", "--kp", "abc"]), 2, "invalid value");
}

#[test]
fn export_converts_and_refuses_to_overwrite() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("h.csv");
    let json = dir.path().join("h.json");
    let b5r = dir.path().join("h.b5r");
    stdout_of(
        ballbar().arg("export").arg(fixture("healthy.b5r")).args(["--to", "csv", "-o"]).arg(&csv),
    );
    stdout_of(ballbar().arg("export").arg(&csv).args(["--to", "json", "-o"]).arg(&json));
    stdout_of(ballbar().arg("export").arg(&json).args(["--to", "b5r", "-o"]).arg(&b5r));
    let a = ballbar_data_read(&fixture("healthy.b5r"));
    let b = ballbar_data_read(&b5r);
    for (x, y) in a.runs.iter().zip(&b.runs) {
        assert_eq!(x.readings_mm(), y.readings_mm());
    }
    fails_with(
        ballbar().arg("export").arg(fixture("healthy.b5r")).args(["--to", "csv", "-o"]).arg(&csv),
        2,
        "exists",
    );
    fails_with(
        ballbar()
            .arg("export")
            .arg(dir.path().join("none.b5r"))
            .args(["--to", "csv", "-o"])
            .arg(dir.path().join("o.csv")),
        2,
        "cannot read",
    );
}

#[test]
fn version_and_help() {
    assert!(stdout_of(ballbar().arg("--version")).starts_with("ballbar "));
    let help = stdout_of(ballbar().args(["drive", "reversal", "--help"]));
    assert!(help.contains("codes·s per count") && help.contains("--plot"));
    // The top-level help ends with the commands a first user types.
    let help = stdout_of(ballbar().arg("--help"));
    let examples = help.split("Examples:").nth(1).expect("examples");
    for cmd in ["ballbar analyse", "--circular-tolerance-um", "ballbar plot", "ballbar report"] {
        assert!(examples.contains(cmd), "{cmd} in {examples}");
    }
}
