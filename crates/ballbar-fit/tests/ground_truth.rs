//! Ground truth: simulated tests with known errors (ideal axes unless said,
//! 0.1 µm noise, seeded), each recovered within 5 % + 0.3 µm (or the unit
//! equivalent), with near zero reported for the errors not injected.

use ballbar_data::{Test, TestPlane};
use ballbar_fit::{Analysis, AnalysisConfig, ErrorValues, Term, analyse};
use ballbar_sim::{
    AxisErrors, CircularTest, CyclicError, Machine, MachineErrors, modern_axis, simulate,
};
use proptest::prelude::*;

use crate::support::{near, none_over};

fn analysed(machine: Machine, test: &CircularTest) -> Analysis {
    let t = simulate(&machine, test).unwrap();
    analyse(&t, &AnalysisConfig::default()).unwrap()
}

fn ideal(errors: MachineErrors) -> Analysis {
    analysed(
        Machine { errors: MachineErrors { noise_um: 0.1, ..errors }, ..Machine::ideal() },
        &CircularTest::default(),
    )
}

/// Everything not injected reads near zero (µm, or units noted).
#[track_caller]
fn quiet(e: &ErrorValues, except: &[&str]) {
    let checks: [(&str, Option<f64>, f64); 14] = [
        ("squareness", e.squareness_um_per_m, 6.0), // 6 µm/m at R = 100 mm is 0.3 µm
        ("scale_mismatch", e.scale_mismatch_um, 0.3),
        ("straightness_a", e.straightness_a_um, 0.3),
        ("straightness_b", e.straightness_b_um, 0.3),
        ("backlash_a_pos", e.backlash_a_pos_um, 0.3),
        ("backlash_a_neg", e.backlash_a_neg_um, 0.3),
        ("backlash_b_pos", e.backlash_b_pos_um, 0.3),
        ("backlash_b_neg", e.backlash_b_neg_um, 0.3),
        ("lateral_play_a", e.lateral_play_a_um, 0.3),
        ("lateral_play_b", e.lateral_play_b_um, 0.3),
        ("spikes_a_pos", e.reversal_spikes_a_pos_um, 0.3),
        ("spikes_b_pos", e.reversal_spikes_b_pos_um, 0.3),
        ("servo_mismatch_ms", e.servo_mismatch_ms, 0.036), // 0.3 µm of F·Δt/2
        ("cyclic_a", e.cyclic_a_fwd.map(|c| c.amplitude_um), 0.3),
    ];
    none_over("nothing injected", &checks, except);
}

#[test]
fn nothing_injected_reads_nothing() {
    let a = ideal(MachineErrors::default());
    quiet(&a.fit.errors, &[]);
    assert!((a.fit.residual_rms_um - 0.1).abs() < 0.02, "rms {}", a.fit.residual_rms_um);
}

#[test]
fn each_geometric_error_alone() {
    // Renishaw's signs: squareness −2·s2/R, straightness −δ.
    let a = ideal(MachineErrors { squareness_um_per_m: 40.0, ..Default::default() });
    near("squareness", a.fit.errors.squareness_um_per_m, -40.0, 6.0);
    quiet(&a.fit.errors, &["squareness"]);
    let a = ideal(MachineErrors {
        a: AxisErrors { scale_ppm: 30.0, ..Default::default() },
        ..Default::default()
    });
    near("scale error A", a.fit.errors.scale_error_a_ppm, 30.0, 3.0);
    near("scale error B", a.fit.errors.scale_error_b_ppm, 0.0, 3.0);
    near("scale mismatch", a.fit.errors.scale_mismatch_um, 30e-6 * 200e3, 0.3);
    quiet(&a.fit.errors, &["scale"]);
    let a = ideal(MachineErrors {
        a: AxisErrors { straightness_um: 3.0, ..Default::default() },
        ..Default::default()
    });
    near("straightness A", a.fit.errors.straightness_a_um, -3.0, 0.3);
    quiet(&a.fit.errors, &["straightness_a"]);
    let a = ideal(MachineErrors {
        b: AxisErrors { straightness_um: -2.0, ..Default::default() },
        ..Default::default()
    });
    near("straightness B", a.fit.errors.straightness_b_um, 2.0, 0.3);
    quiet(&a.fit.errors, &["straightness_b"]);
}

#[test]
fn backlash_and_its_halves() {
    let a = ideal(MachineErrors {
        a: AxisErrors::default().with_backlash_um(4.0),
        ..Default::default()
    });
    near("backlash A +", a.fit.errors.backlash_a_pos_um, 4.0, 0.3);
    near("backlash A −", a.fit.errors.backlash_a_neg_um, 4.0, 0.3);
    quiet(&a.fit.errors, &["backlash_a"]);
    let b = AxisErrors { backlash_pos_um: 5.0, backlash_neg_um: 2.0, ..Default::default() };
    let a = ideal(MachineErrors { b, ..Default::default() });
    near("backlash B +", a.fit.errors.backlash_b_pos_um, 5.0, 0.3);
    near("backlash B −", a.fit.errors.backlash_b_neg_um, 2.0, 0.3);
    quiet(&a.fit.errors, &["backlash_b"]);
}

#[test]
fn the_positional_tolerance_sums_the_errors_over_the_diameter() {
    // D = 0.2 m: D·(|30| + |−20| + |40|) = 18 µm, the larger backlash half
    // of each axis 4 (+A) + 3 (−B) µm, the bows |−3| + |2| µm: 30 µm.
    let a = ideal(MachineErrors {
        squareness_um_per_m: 40.0,
        a: AxisErrors {
            scale_ppm: 30.0,
            straightness_um: 3.0,
            backlash_pos_um: 4.0,
            backlash_neg_um: 2.0,
            ..Default::default()
        },
        b: AxisErrors {
            scale_ppm: -20.0,
            straightness_um: -2.0,
            backlash_pos_um: 1.0,
            backlash_neg_um: 3.0,
            ..Default::default()
        },
        ..Default::default()
    });
    let e = &a.fit.errors;
    let sigma = a.fit.errors_std_err.positional_tolerance_um.unwrap();
    assert!(sigma > 0.0 && sigma < 0.5, "σ {sigma}");
    near("positional tolerance", e.positional_tolerance_um, 30.0, 0.05 * 30.0 + 0.3);
    // Exactly the sum of the reported values.
    let d = 0.2;
    let want = d
        * (e.scale_error_a_ppm.unwrap().abs()
            + e.scale_error_b_ppm.unwrap().abs()
            + e.squareness_um_per_m.unwrap().abs())
        + e.backlash_a_pos_um.unwrap().abs().max(e.backlash_a_neg_um.unwrap().abs())
        + e.backlash_b_pos_um.unwrap().abs().max(e.backlash_b_neg_um.unwrap().abs())
        + e.straightness_a_um.unwrap().abs()
        + e.straightness_b_um.unwrap().abs();
    assert!((e.positional_tolerance_um.unwrap() - want).abs() < 1e-9);
    // A term left out: not every contribution is known, so no tolerance.
    let t = simulate(
        &Machine {
            errors: MachineErrors { noise_um: 0.1, ..Default::default() },
            ..Machine::ideal()
        },
        &CircularTest::default(),
    )
    .unwrap();
    let config = AnalysisConfig { exclude: vec![Term::StraightnessA], ..AnalysisConfig::default() };
    let a = analyse(&t, &config).unwrap();
    assert_eq!(a.fit.errors.positional_tolerance_um, None);
}

#[test]
fn cyclic_error_with_its_pitch() {
    let a = ideal(MachineErrors {
        a: AxisErrors {
            cyclic: vec![CyclicError { pitch_mm: 5.0, amplitude_um: 2.0, phase_deg: 30.0 }],
            ..Default::default()
        },
        ..Default::default()
    });
    let e = &a.fit.errors;
    near("pitch A", e.cyclic_pitch_a_mm, 5.0, 0.0);
    near("cyclic A fwd", e.cyclic_a_fwd.map(|c| c.amplitude_um), 2.0, 0.3);
    near("cyclic A rev", e.cyclic_a_rev.map(|c| c.amplitude_um), 2.0, 0.3);
    near("phase A", e.cyclic_a_fwd.map(|c| c.phase_deg), 30.0, 3.0);
    quiet(e, &["cyclic"]);
}

#[test]
fn set_up_errors_and_drift() {
    let a = ideal(MachineErrors {
        centre_offset_a_mm: 0.05,
        centre_offset_b_mm: -0.03,
        ..Default::default()
    });
    near("centre A", a.fit.errors.centre_offset_a_um, -50.0, 0.3);
    near("centre B", a.fit.errors.centre_offset_b_um, 30.0, 0.3);
    quiet(&a.fit.errors, &[]);
    let a = ideal(MachineErrors { bar_length_error_um: 5.0, ..Default::default() });
    near("global scale", a.fit.errors.global_scale_um, -5.0, 0.3);
    let a = ideal(MachineErrors { drift_um_per_min: 0.5, ..Default::default() });
    near("drift", a.fit.errors.drift_um_per_min, 0.5, 0.05);
}

#[test]
fn servo_mismatch_on_servo_axes() {
    // Y lags X by 0.5 ms: Renishaw's servo mismatch 2·m2/F = −0.5 ms.
    let m = Machine {
        errors: MachineErrors { noise_um: 0.1, ..Default::default() },
        ..Machine::servo(modern_axis())
    }
    .with_servo_mismatch_ms(0.5);
    let a = analysed(m, &CircularTest::default());
    near("servo mismatch", a.fit.errors.servo_mismatch_ms, -0.5, 0.036);
    quiet(&a.fit.errors, &["servo"]);
}

#[test]
fn all_together_and_on_a_partial_arc() {
    let errors = MachineErrors {
        squareness_um_per_m: -30.0,
        a: AxisErrors {
            scale_ppm: 20.0,
            cyclic: vec![CyclicError { pitch_mm: 10.0, amplitude_um: 1.5, phase_deg: 0.0 }],
            ..AxisErrors::default().with_backlash_um(3.0)
        },
        b: AxisErrors { straightness_um: 2.0, ..AxisErrors::default().with_backlash_um(2.0) },
        centre_offset_a_mm: 0.01,
        ..Default::default()
    };
    let a = ideal(errors.clone());
    let e = &a.fit.errors;
    near("squareness", e.squareness_um_per_m, 30.0, 6.0);
    near("scale A", e.scale_error_a_ppm, 20.0, 3.0);
    near("backlash A", e.backlash_a_global_um(), 3.0, 0.3);
    near("backlash B", e.backlash_b_global_um(), 2.0, 0.3);
    near("straightness B", e.straightness_b_um, -2.0, 0.3);
    near("cyclic A", e.cyclic_a_fwd.map(|c| c.amplitude_um), 1.5, 0.3);
    near("pitch A", e.cyclic_pitch_a_mm, 10.0, 0.1);
    // Squareness and the two backlashes lead the ranking.
    let top: Vec<Term> = a.fit.ranking().iter().take(3).map(|t| t.term).collect();
    assert!(top.contains(&Term::Squareness) && top.contains(&Term::BacklashA), "{top:?}");

    // 220° in ZX: squareness and A's backlash still; scale and straightness
    // are marked as not identifiable instead of given as numbers.
    let partial = CircularTest::zx_220();
    let m = Machine {
        errors: MachineErrors {
            squareness_um_per_m: -30.0,
            a: AxisErrors::default().with_backlash_um(3.0),
            noise_um: 0.1,
            ..Default::default()
        },
        ..Machine::ideal()
    };
    let a = analysed(m, &partial);
    let e = &a.fit.errors;
    near("partial squareness", e.squareness_um_per_m, 30.0, 6.0);
    near("partial backlash A +", e.backlash_a_pos_um, 3.0, 0.3);
    near("partial backlash A −", e.backlash_a_neg_um, 3.0, 0.3);
    assert!(e.scale_mismatch_um.is_none() && e.straightness_a_um.is_none());
    for t in [Term::ScaleMismatch, Term::StraightnessA, Term::StraightnessB] {
        let r = a.fit.term(t).unwrap();
        assert!(!r.identifiable && r.reason.is_some() && r.influence_um.is_none());
    }
    assert!(e.backlash_b_neg_um.is_none(), "B's −end reversal (270°) is outside the arc");
}

#[test]
fn what_if_removes_the_term_from_the_circularity() {
    let a = ideal(MachineErrors {
        a: AxisErrors::default().with_backlash_um(6.0),
        ..Default::default()
    });
    let g = a.iso230_4.largest_circular_deviation_um();
    let without = a.fit.term(Term::BacklashA).unwrap().circular_deviation_without_um.unwrap();
    assert!(g > 5.5 && without < 1.0, "G {g:.2} → {without:.2} without backlash");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]

    #[test]
    fn random_mixtures_are_recovered(
        sq in -50.0f64..50.0,
        bl in 0.0f64..6.0,
        scale_b in -40.0f64..40.0,
        amp in 0.5f64..3.0,
        pitch in 4.0f64..20.0,
        seed in 0u64..1000,
    ) {
        let errors = MachineErrors {
            squareness_um_per_m: sq,
            a: AxisErrors { cyclic: vec![CyclicError { pitch_mm: pitch, amplitude_um: amp, phase_deg: 45.0 }], ..AxisErrors::default().with_backlash_um(bl) },
            b: AxisErrors { scale_ppm: scale_b, ..Default::default() },
            noise_um: 0.1,
            ..Default::default()
        };
        let t = simulate(&Machine { errors, ..Machine::ideal() }, &CircularTest { seed, ..CircularTest::default() }).unwrap();
        let a = analyse(&t, &AnalysisConfig::default()).unwrap();
        let e = &a.fit.errors;
        near("squareness", e.squareness_um_per_m, -sq, 6.0);
        near("backlash A", e.backlash_a_global_um(), bl, 0.3);
        near("scale B", e.scale_error_b_ppm, scale_b, 3.0);
        near("cyclic A", e.cyclic_a_fwd.map(|c| c.amplitude_um), amp, 0.3);
        near("pitch A", e.cyclic_pitch_a_mm, pitch, 0.02 * pitch);
    }
}

#[test]
fn minimum_zone_is_never_wider_than_least_squares() {
    // A tri-lobe of ±3 µm: both evaluations give 6 µm; with a centring error
    // and noise on top the minimum zone stays at or below the LSQ value.
    let mut t = Test::new(100.0, 1000.0, ballbar_data::Plane::new(TestPlane::Xy));
    let n = 1440;
    for d in [ballbar_data::Direction::Ccw, ballbar_data::Direction::Cw] {
        let readings: Vec<f64> = (0..n)
            .map(|k| {
                let th = ((k as f64 + 0.5) * 360.0 / n as f64).to_radians() * d.sign();
                (3.0 * (3.0 * th).sin() + 0.7 * (5.0 * th).cos()) / 1000.0
            })
            .collect();
        t.runs.push(ballbar_data::Run::from_arc(d, readings).unwrap());
    }
    let config = AnalysisConfig { minimum_zone: true, ..AnalysisConfig::default() };
    let a = analyse(&t, &config).unwrap();
    for r in &a.iso230_4.runs {
        let mz = r.minimum_zone_deviation_um.unwrap();
        assert!(mz <= r.circular_deviation_um + 1e-9, "{mz} > {}", r.circular_deviation_um);
        assert!(mz > 6.0 && mz < r.circular_deviation_um + 1e-9, "{mz}");
    }
}

#[test]
fn a_plan_serves_tests_of_the_same_geometry_and_refuses_others() {
    use ballbar_fit::{AnalysisPlan, FitError};
    let make = |seed, sq| {
        let m = Machine {
            errors: MachineErrors { squareness_um_per_m: sq, noise_um: 0.1, ..Default::default() },
            ..Machine::ideal()
        };
        simulate(&m, &CircularTest { seed, ..CircularTest::default() }).unwrap()
    };
    let (a, b) = (make(1, 10.0), make(2, -20.0));
    let plan = AnalysisPlan::new(&a, &AnalysisConfig::default()).unwrap();
    for t in [&a, &b] {
        assert_eq!(plan.analyse(t).unwrap(), analyse(t, &AnalysisConfig::default()).unwrap());
    }
    let other =
        simulate(&Machine::ideal(), &CircularTest { radius_mm: 150.0, ..CircularTest::default() })
            .unwrap();
    assert!(matches!(plan.analyse(&other), Err(FitError::PlanMismatch)));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Any valid test is analysed or refused with an error, never a panic.
    #[test]
    fn analysis_never_panics(
        n in 0usize..400,
        start in -360.0f64..360.0,
        span in prop_oneof![Just(0.0), 1.0f64..359.0],
        radius in 1.0f64..500.0,
        feed in prop_oneof![Just(0.0), 1.0f64..5000.0],
        both in any::<bool>(),
        amp in 0.0f64..0.05,
        seed in 0u64..1000,
    ) {
        let mut t = Test::new(radius, feed, ballbar_data::Plane::new(TestPlane::Xy));
        t.start_angle_deg = start;
        t.end_angle_deg = start + span;
        let dirs: &[ballbar_data::Direction] = if both { &ballbar_data::Direction::ALL } else { &[ballbar_data::Direction::Cw] };
        for (k, &d) in dirs.iter().enumerate() {
            let readings: Vec<f64> = (0..n).map(|i| amp * (((i as u64 * 2654435761 + seed + k as u64) % 1000) as f64 / 500.0 - 1.0)).collect();
            let run = ballbar_data::Run::from_arc(d, readings).unwrap().with_sample_rate_hz(Some(50.0));
            t.runs.push(run);
        }
        let _ = analyse(&t, &AnalysisConfig::default());
    }
}
