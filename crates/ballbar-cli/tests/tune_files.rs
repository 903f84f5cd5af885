//! Black-box tests of `ballbar tune FILE…` and `ballbar demo --loop`: the
//! demo's machine (not the paper's: Kv 24 and 20 1/s, friction, lost
//! motion) tested at two feeds, its drive identified and tuned, the
//! prediction against the re-simulated machine; bad sets refused in one
//! line.

#[allow(dead_code)]
mod support;

use std::path::{Path, PathBuf};

use support::{ballbar, fails_with, stdout_of};

/// Runs `demo --loop` into `dir` and returns its text.
fn demo(dir: &Path) -> String {
    stdout_of(ballbar().args(["demo", "--loop", "--out"]).arg(dir))
}

fn measured(dir: &Path) -> Vec<PathBuf> {
    ["1-measured-f1000.b5r", "1-measured-f2000.b5r"].iter().map(|f| dir.join(f)).collect()
}

/// A number after `label` on the line that holds `line`.
fn number_after(text: &str, line: &str, label: &str) -> f64 {
    let l = text.lines().find(|l| l.contains(line)).unwrap_or_else(|| panic!("{line}: {text}"));
    let rest = &l[l.find(label).unwrap_or_else(|| panic!("{label}: {l}")) + label.len()..];
    rest.trim_start()
        .split(|c: char| c.is_whitespace() || c == ',')
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn the_demo_closes_the_loop_and_tune_repeats_it_from_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let text = demo(dir.path());
    // Re-simulated after the change: circularity "before → after (predicted p".
    for feed in ["1000 mm/min", "2000 mm/min"] {
        let before = number_after(&text, &format!("   {feed}: circularity"), "circularity");
        let after = number_after(&text, &format!("   {feed}: circularity"), "→");
        let predicted = number_after(&text, &format!("   {feed}: circularity"), "(predicted");
        assert!(after < 0.1 * before, "{feed}: {before} → {after}\n{text}");
        assert!((predicted - after).abs() <= 0.10 * after, "{feed}: {predicted} against {after}");
    }
    let files = measured(dir.path());
    let plot = dir.path().join("again.svg");
    let json = stdout_of(
        ballbar()
            .arg("tune")
            .args(&files)
            .arg("--drive")
            .arg(dir.path().join("drive.json"))
            .args(["--format", "json", "-o"])
            .arg(&plot),
    );
    let j: serde_json::Value = serde_json::from_str(&json).unwrap();
    let t = &j["tuning"];
    for (axis, kv) in t["identified"]["axes"].as_array().unwrap().iter().zip([24.0, 20.0]) {
        let got = axis["kv_per_s"]["value"].as_f64().unwrap();
        assert!((got - kv).abs() <= 0.10 * kv, "Kv {got} against {kv}");
        assert!(axis["breakaway_following_error_um"]["value"].as_f64().unwrap() > 1.0);
    }
    assert_eq!(t["change"]["lag_match_axis"], "Y");
    for p in t["predictions"].as_array().unwrap() {
        let m = p["measured_circularity_um"].as_f64().unwrap();
        let s = p["simulated_circularity_um"].as_f64().unwrap();
        assert!((s - m).abs() <= 0.05 * m, "the model's check: {s} against {m}");
        assert!(p["predicted_circularity_um"].as_f64().unwrap() < 0.1 * m);
    }
    assert_eq!(t["paper_form"].as_array().unwrap().len(), 0, "not the paper's drive");
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.contains("predicted: CCW") && svg.contains("measured: CW"));
}

/// The paper's initial machine from its one test: X's drive fitted to the
/// trace near its reversals gives its Table 1 loop (K 38.35 1/s) within
/// 10 %, and the model reproduces the test within the check's 20 %.
#[test]
fn one_test_of_the_paper_machine_is_tuned_from_its_trace() {
    let out = stdout_of(
        ballbar().args(["tune", "--format", "json"]).arg(support::fixture("paper-initial.b5r")),
    );
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    let id = &j["tuning"]["identified"];
    assert_eq!(id["source"]["kind"], "traces", "{id}");
    let kv = id["axes"][0]["kv_per_s"]["value"].as_f64().unwrap();
    assert!((kv / 38.35 - 1.0).abs() < 0.10, "X Kv {kv}");
    let p = &j["tuning"]["predictions"][0];
    let (m, s) = (
        p["measured_circularity_um"].as_f64().unwrap(),
        p["simulated_circularity_um"].as_f64().unwrap(),
    );
    assert!((s - m).abs() <= 0.2 * m, "{p}");
    assert!(p["predicted_circularity_um"].as_f64().unwrap() < 0.5 * m, "{p}");
}

#[test]
fn one_test_or_options_without_tests_are_refused_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    demo(dir.path());
    let files = measured(dir.path());
    // One test: each axis's drive from its trace, refused where it cannot
    // be trusted: with the paper's drive assumed, the fits' lags contradict
    // the servo mismatch; with the machine's own drive, the model does not
    // reproduce the test.
    fails_with(
        ballbar().arg("tune").arg(&files[0]),
        2,
        "the reversal fits' lags differ by 0.881 ms where the servo mismatch is -8.329 ms",
    );
    fails_with(
        ballbar().arg("tune").arg(&files[0]).arg("--drive").arg(dir.path().join("drive.json")),
        1,
        "the identified drive does not reproduce the test at 1000 mm/min",
    );
    fails_with(ballbar().args(["tune", "--velocity-lag-ms", "5"]), 2, "<FILES>");
    fails_with(
        ballbar().arg("tune").args(&files).args(["--max-overshoot-percent", "500"]),
        2,
        "outside 0 to 100 %",
    );
}
