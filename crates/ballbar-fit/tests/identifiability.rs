//! Identifiability: simulated tests that cannot support some numbers (short
//! arcs, sparse samples, a drift traded against the centre on a partial
//! arc) report those terms as not identifiable with the reason, and keep
//! the ones they do identify, recovered to their injected values.

use ballbar_data::{Direction, Run, Test};
use ballbar_fit::{Analysis, AnalysisConfig, FitError, Term, analyse};
use ballbar_sim::{AxisErrors, CircularTest, Machine, MachineErrors, simulate};

fn noisy(errors: MachineErrors) -> Machine {
    Machine { errors: MachineErrors { noise_um: 0.2, ..errors }, ..Machine::ideal() }
}

fn arc_test(start_deg: f64, arc_deg: f64) -> CircularTest {
    let mut c = CircularTest {
        start_angle_deg: start_deg,
        end_angle_deg: start_deg + arc_deg,
        overshoot_angle_deg: 2.0,
        ..CircularTest::default()
    };
    c.sample_rate_hz = c.renishaw_rate_hz();
    c
}

fn analysed(machine: &Machine, test: &CircularTest) -> Analysis {
    analyse(&simulate(machine, test).unwrap(), &AnalysisConfig::default()).unwrap()
}

#[track_caller]
fn not_identifiable(a: &Analysis, term: Term, because: &str) {
    let t = a.fit.term(term).unwrap_or_else(|| panic!("{term:?} has no report"));
    let why = t.reason.as_deref().unwrap_or("");
    assert!(!t.identifiable && why.contains(because), "{term:?}: {t:?}");
    assert!(t.influence_um.is_none() && t.rank.is_none(), "{term:?} has numbers: {t:?}");
}

#[track_caller]
fn identified(a: &Analysis, term: Term) {
    let t = a.fit.term(term).unwrap_or_else(|| panic!("{term:?} has no report"));
    assert!(t.identifiable, "{term:?}: {t:?}");
    let vif = t.variance_inflation.unwrap();
    assert!((1.0..=100.0).contains(&vif), "{term:?} inflation {vif}");
}

#[test]
fn a_short_arc_of_a_perfect_machine_states_nothing_it_cannot_see() {
    // 10° and 30° arcs away from every reversal: before, a squareness of a
    // million µm/m, a 6 ms servo mismatch and hundreds of µm of drift.
    for arc in [10.0, 30.0] {
        let a = analysed(&noisy(MachineErrors::default()), &arc_test(20.0, arc));
        for t in [Term::Squareness, Term::ServoMismatch, Term::Drift] {
            not_identifiable(&a, t, "traded against");
        }
        not_identifiable(&a, Term::Radius, "trade on this arc");
        not_identifiable(&a, Term::Centre, "trade on this arc");
        let e = &a.fit.errors;
        assert!(e.squareness_um_per_m.is_none() && e.servo_mismatch_ms.is_none());
        assert!(e.drift_um_per_min.is_none() && e.global_scale_um.is_none());
        assert!(e.centre_offset_a_um.is_none() && e.offset_a_shift_um.is_none());
        // The ISO 230-4 values are still given: a noise-sized circularity.
        for r in &a.iso230_4.runs {
            assert!(
                r.circular_deviation_um > 0.5 && r.circular_deviation_um < 2.0,
                "{arc}°: {r:?}"
            );
        }
    }
}

#[test]
fn a_quarter_arc_identifies_the_reversal_it_holds_and_not_the_drift() {
    // 90° from 40°: B reverses at 90°, A never.
    let errors =
        MachineErrors { b: AxisErrors::default().with_backlash_um(4.0), ..Default::default() };
    let a = analysed(&noisy(errors), &arc_test(40.0, 90.0));
    identified(&a, Term::BacklashB);
    let b = a.fit.errors.backlash_b_global_um().unwrap();
    assert!((b - 4.0).abs() <= 0.05 * 4.0 + 0.3, "backlash B {b}");
    not_identifiable(&a, Term::BacklashA, "no reversal of this axis");
    not_identifiable(&a, Term::Drift, "traded against");
}

#[test]
fn a_partial_arc_leaves_out_the_drift_that_trades_with_the_centre() {
    // The usual 220° ZX test: drift and the centre shift trade over 220°.
    let errors = MachineErrors {
        squareness_um_per_m: 30.0,
        a: AxisErrors::default().with_backlash_um(3.0),
        ..Default::default()
    };
    let a = analysed(&noisy(errors), &CircularTest::zx_220());
    not_identifiable(&a, Term::Drift, "traded against the centre");
    for t in [Term::Radius, Term::Centre, Term::Squareness, Term::ServoMismatch, Term::BacklashA] {
        identified(&a, t);
    }
    let sq = a.fit.errors.squareness_um_per_m.unwrap();
    assert!((sq + 30.0).abs() <= 0.05 * 30.0 + 3.0, "squareness {sq}");
}

#[test]
fn a_full_circle_identifies_every_term() {
    let errors =
        MachineErrors { a: AxisErrors::default().with_backlash_um(3.0), ..Default::default() };
    let a = analysed(&noisy(errors), &CircularTest::default());
    for r in &a.fit.terms {
        if r.term == Term::CyclicErrorA || r.term == Term::CyclicErrorB {
            continue;
        }
        assert!(r.identifiable, "{r:?}");
        assert!(r.variance_inflation.unwrap() <= 100.0, "{r:?}");
        let c = r.largest_correlation.unwrap();
        assert!(c.term != r.term && c.value.abs() < 0.995, "{r:?}");
    }
}

#[test]
fn sparse_samples_cannot_see_a_spike_between_them() {
    // 17 samples per run, 21° apart: a spike a few degrees wide falls
    // between them (before: "Reversal spikes X 26 864 µm").
    let errors = MachineErrors {
        squareness_um_per_m: 30.0,
        a: AxisErrors::default().with_backlash_um(5.0),
        ..Default::default()
    };
    let mut c = CircularTest { overshoot_angle_deg: 2.0, ..CircularTest::default() };
    c.sample_rate_hz = c.renishaw_rate_hz() * 17.0 / 1500.0;
    let a = analysed(&noisy(errors), &c);
    assert_eq!(a.fit.samples, 34);
    not_identifiable(&a, Term::ReversalSpikesA, "reaches only 1 sample (at least 3 needed)");
    not_identifiable(&a, Term::ReversalSpikesB, "reaches only 1 sample (at least 3 needed)");
    assert!(a.fit.errors.reversal_spikes_a_pos_um.is_none());
    // What the samples do support is still measured.
    let sq = a.fit.errors.squareness_um_per_m.unwrap();
    let s2 = a.fit.parameters.iter().find(|p| p.term == Term::Squareness).unwrap();
    // squareness = −2·s2/R with R = 0.1 m, so its standard error is 20·σ(s2).
    let sigma = a.fit.errors_std_err.squareness_um_per_m.unwrap();
    assert_eq!(sigma.to_bits(), (2.0 * s2.std_err / 0.1).to_bits());
    assert!(sigma < 2.0 && (sq + 30.0).abs() < 4.0 * sigma, "squareness {sq} ± {sigma}");
}

/// A test of `n` samples per run on a full circle, readings of a centred
/// perfect circle with a little ripple.
fn few_samples(n: usize) -> Test {
    let mut t = Test::new(100.0, 1000.0, ballbar_data::Plane::new(ballbar_data::TestPlane::Xy));
    for d in Direction::ALL {
        let r: Vec<f64> = (0..n).map(|i| 0.0002 * (i as f64 * 1.7).sin()).collect();
        t.runs.push(Run::from_arc(d, r).unwrap().with_sample_rate_hz(Some(1.0)));
    }
    t
}

#[test]
fn too_few_samples_fit_the_set_up_and_say_why_the_rest_is_not_fitted() {
    let a = analyse(&few_samples(10), &AnalysisConfig::default()).unwrap();
    assert_eq!(a.iso230_4.runs.len(), 2);
    for r in &a.fit.terms {
        if matches!(r.term, Term::Radius | Term::Centre) {
            continue;
        }
        assert!(!r.identifiable, "{r:?}");
        let why = r.reason.as_deref().unwrap_or("");
        assert!(why.contains("the CCW run has 10") || why.contains("reversal"), "{r:?}");
    }
    assert!(a.fit.parameters.iter().all(|p| matches!(p.term, Term::Radius | Term::Centre)));
    // Four samples are too few even for a circle.
    let e = analyse(&few_samples(4), &AnalysisConfig::default()).unwrap_err();
    assert!(matches!(e, FitError::TooFewForCircle { samples: 4, needed: 5, .. }), "{e}");
}

#[test]
fn samples_collapsed_onto_one_angle_give_no_circle() {
    let mut t = few_samples(40);
    let run = t.runs[0].clone().with_angles_deg(vec![30.0; 40]).unwrap();
    t.runs[0] = run;
    let e = analyse(&t, &AnalysisConfig::default()).unwrap_err();
    assert!(matches!(e, FitError::CollapsedArc { .. }), "{e}");
    assert!(e.to_string().contains("span only 0.0000°"), "{e}");
}

#[test]
fn more_samples_than_the_analysis_takes_are_refused_before_they_cost_memory() {
    let mut t = few_samples(16);
    t.runs[0] = Run::from_arc(Direction::Ccw, vec![0.0; 10_000_001]).unwrap();
    let e = analyse(&t, &AnalysisConfig::default()).unwrap_err();
    assert!(
        matches!(e, FitError::TooManySamples { samples: 10_000_001, limit: 10_000_000, .. }),
        "{e}"
    );
}
