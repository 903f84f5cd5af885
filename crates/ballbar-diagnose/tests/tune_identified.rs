//! The loop closed on a machine that is not the paper's: a simulated
//! machine of known Kv per axis, friction and lost motion, tested at two
//! feeds, identified and tuned; the change applied to the true machine,
//! which is re-simulated: its circularity improves as predicted.

use ballbar_data::Test;
use ballbar_diagnose::{
    IdentifiedTuneOptions, IdentifyOptions, apply_change, identify_machine, tune_identified,
    velocity_lag_ms_of,
};
use ballbar_fit::Analysis;
use ballbar_sim::{CircularTest, Machine, modern_axis};

const FEEDS_MM_PER_MIN: [f64; 2] = [1000.0, 2000.0];

fn tests_of(m: &Machine, seed: u64) -> Vec<(Test, Analysis)> {
    FEEDS_MM_PER_MIN
        .iter()
        .enumerate()
        .map(|(i, &f)| {
            let t = CircularTest {
                feed_mm_per_min: f,
                seed: seed + i as u64,
                ..CircularTest::default()
            };
            let test = ballbar_sim::simulate(m, &t).unwrap();
            let a = ballbar_fit::analyse(&test, &Default::default()).unwrap();
            (test, a)
        })
        .collect()
}

fn pairs(t: &[(Test, Analysis)]) -> Vec<(&Test, &Analysis)> {
    t.iter().map(|(t, a)| (t, a)).collect()
}

#[test]
fn the_tuned_true_machine_improves_as_predicted_within_ten_percent() {
    let machine = ballbar_sim::loop_example();
    let tests = tests_of(&machine, 11);
    let params = modern_axis().params;
    let lag = IdentifyOptions { velocity_lag_ms: velocity_lag_ms_of(&params) };
    let id = identify_machine(&pairs(&tests), lag).unwrap();
    let options = IdentifiedTuneOptions { params, ..IdentifiedTuneOptions::default() };
    // What the model is built from, against the true machine's values.
    for (x, (kv, lost)) in id.axes.iter().zip([(24.0, 3.0), (20.0, 2.0)]) {
        assert!((x.kv_per_s.value - kv).abs() <= 0.02 * kv, "{x:?}");
        for b in [x.lost_motion_pos_um.value, x.lost_motion_neg_um.value] {
            assert!((b - lost).abs() <= 0.1 * lost, "{x:?}");
        }
        assert_eq!(x.sticks, 2, "{x:?}");
    }
    let g = &id.geometry;
    assert!((g.squareness_um_per_m - 10.0).abs() < 0.5, "the simulator's sign: {g:?}");
    assert!(g.scale_difference_ppm.abs() < 1.0, "the drive's part removed: {g:?}");
    assert!((g.noise_um - 0.1).abs() < 0.02, "{g:?}");
    let tuned = tune_identified(&id, &pairs(&tests), &options).unwrap();
    let change = &tuned.change;
    // Both axes to one Kv: the slower (Y) raised by 20 % more than X.
    assert_eq!(change.lag_match_axis, "Y");
    assert!((change.lag_match_raise_percent - 20.0).abs() < 2.0, "{change:?}");
    assert!(
        change.axes.iter().all(|a| a.raise_kv_percent > 20.0 && a.friction_compensation_um > 1.0)
    );
    assert!(tuned.paper_form.is_empty(), "not the paper's drive: no Kp/Kd form");
    let after = tests_of(&apply_change(&machine, change), 21);
    for (p, (_, a)) in tuned.predictions.iter().zip(&after) {
        let got = a.iso230_4.largest_circular_deviation_um();
        let what = format!(
            "{} mm/min: measured {:.2} µm, simulated {:.2}, predicted {:.2}, re-simulated {got:.2}",
            p.feed_mm_per_min,
            p.measured_circularity_um,
            p.simulated_circularity_um,
            p.predicted_circularity_um
        );
        // The model reproduces the test, the change improves it, as predicted.
        let m = p.measured_circularity_um;
        assert!((p.simulated_circularity_um - m).abs() <= 0.05 * m, "{what}");
        assert!(got < 0.2 * m, "{what}");
        assert!((p.predicted_circularity_um - got).abs() <= 0.10 * got, "{what}");
    }
}

/// The paper's machine, backlash compensated, at two feeds on its own
/// drive: the change, and the paper's Kp/Kd form from its identified loop.
#[test]
fn the_papers_drive_gets_the_papers_kp_kd_form() {
    let s = ballbar_sim::scenario("paper-backlash-compensated").unwrap();
    let tests: Vec<(Test, Analysis)> = FEEDS_MM_PER_MIN
        .iter()
        .map(|&f| {
            let t = CircularTest { feed_mm_per_min: f, ..s.test.clone() };
            let test = ballbar_sim::simulate(&s.machine, &t).unwrap();
            let a = ballbar_fit::analyse(&test, &Default::default()).unwrap();
            (test, a)
        })
        .collect();
    let params = ballbar_sim::DriveParameters::paper_table_1();
    let lag = IdentifyOptions { velocity_lag_ms: velocity_lag_ms_of(&params) };
    let id = identify_machine(&pairs(&tests), lag).unwrap();
    let tuned = tune_identified(&id, &pairs(&tests), &IdentifiedTuneOptions::default()).unwrap();
    let x = tuned.paper_form.iter().find(|p| p.axis == "X").expect("X sticks: a Kp/Kd form");
    let t = &x.tuning;
    assert!(t.assumes.paper_drive);
    // Its current Kp is the identified loop's: the paper's ξ = 0.707 Kp.
    let kp = ballbar_sim::Controller::paper_uncompensated(&params).kp;
    assert!((t.before.kp - kp).abs() <= 0.10 * kp, "Kp {} against {kp}", t.before.kp);
    assert!(t.best.acceptable && t.best.spike_um < 0.5 * t.before.spike_um, "{t:?}");
    assert!(t.best.kd > 0.0, "the paper's remedy has D: {t:?}");
}
