//! The simulation-backed (Kp, Kd) search on the paper's drive.

use ballbar_diagnose::tune::evaluate;
use ballbar_diagnose::{DiagnoseError, TuneOptions, tune};
use ballbar_sim::Controller;

use crate::support::paper_tuning;

#[test]
fn the_papers_setting_is_acceptable_and_the_search_does_at_least_as_well() {
    let t = paper_tuning();
    eprintln!("before {:?}\npaper {:?}\nbest {:?}", t.before, t.paper, t.best);
    // The paper's Kp = 25, Kd = 0.1: 28.6 % overshoot, 5 crossings (as the
    // simulator's own paper tests find), accepted by the default limits.
    assert!(t.paper.acceptable);
    assert!(
        (t.paper.overshoot_percent - 28.6).abs() < 0.5 && t.paper.crossings == 5,
        "{:?}",
        t.paper
    );
    assert!(t.best.acceptable && t.best.spike_um <= t.paper.spike_um);
    // Retuning shrinks the paper's ~210 µm X spike to well under half.
    assert!(
        t.before.spike_um > 180.0 && t.paper.spike_um < 0.5 * t.before.spike_um,
        "{:?}",
        t.paper
    );
    assert!(t.best.reversal_lag_ms < t.before.reversal_lag_ms);
    assert!(
        t.best.overshoot_percent <= t.max_overshoot_percent && t.best.crossings <= t.max_crossings
    );
    assert!(t.acceptable > 10 && t.evaluated == 2 + 24 * 13, "{} of {}", t.acceptable, t.evaluated);
}

#[test]
fn raising_kp_alone_oscillates() {
    // The paper: "a greater value of Kp will introduce a significant amount
    // of oscillations", so it needs the derivative term.
    let s = evaluate(&TuneOptions::default(), Controller { kp: 25.0, kd: 0.0 }).unwrap();
    assert!(!s.acceptable && s.crossings > 20, "{s:?}");
}

#[test]
fn bad_options_and_impossible_limits_are_errors() {
    let empty = TuneOptions { kd_grid: vec![], ..TuneOptions::default() };
    assert!(matches!(tune(&empty), Err(DiagnoseError::InvalidOption { .. })));
    let nan = TuneOptions { kp_grid: vec![f64::NAN], ..TuneOptions::default() };
    assert!(matches!(tune(&nan), Err(DiagnoseError::InvalidOption { .. })));
    let strict = TuneOptions {
        kp_grid: vec![25.0],
        kd_grid: vec![0.0],
        max_crossings: 2,
        ..TuneOptions::default()
    };
    let e = tune(&strict).unwrap_err();
    assert!(matches!(e, DiagnoseError::NoAcceptableSetting { max_crossings: 2, .. }), "{e}");
}
