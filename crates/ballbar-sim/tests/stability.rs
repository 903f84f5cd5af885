//! The sampled position loop's stability against known answers, the
//! physical bounds of the drive, the length limits of every simulation, and
//! the guard that ends a diverging run.

use ballbar_sim::limits::{self, drive as bound};
use ballbar_sim::{
    CircularTest, Controller, DriveParameters, Instability, Machine, MovementCycle, ServoAxis,
    SimError, movement_cycle, simulate, step_response,
};

fn paper(kp: f64, kd: f64) -> ServoAxis {
    ServoAxis { controller: Controller { kp, kd }, ..ServoAxis::paper() }
}

#[test]
fn the_p_loop_of_table_1_is_stable_below_kp_60() {
    // Kd = 0: z·((z − 1)(z − a) + g·Kp·(b1·z + b0)); the constant term
    // a + g·Kp·b0 reaches 1 at Kp = (1 − a)/(g·b0). With τ = 13.042 ms,
    // T = 10 ms: a = 0.464525, b0 = 2.33854 ms, g = 3.815897 1/s, so
    // Kp = 0.535475/(3.815897 × 0.00233854) = 60.006.
    let p = DriveParameters::paper_table_1();
    let limit = p.kp_stability_limit();
    assert!((limit - 60.0064).abs() < 1e-3, "{limit}");
    let at = |kp| p.discrete_loop(Controller { kp, kd: 0.0 });
    assert!(at(limit * 0.999).stable && !at(limit * 1.001).stable);
    assert!((at(limit).largest_pole_magnitude - 1.0).abs() < 1e-9);
    // The default grid's largest Kp, 60, is (just) stable.
    assert!(at(60.0).stable && (at(60.0).largest_pole_magnitude - 0.999_971_3).abs() < 1e-6);
    // No position gain, no position loop: a pole stays at z = 1.
    assert!(!at(0.0).stable);
    assert!(!p.discrete_loop(Controller { kp: 0.0, kd: 0.1 }).stable);
}

#[test]
fn pole_magnitudes_match_an_independent_root_finder() {
    // Largest |z| of the characteristic cubic, by Durand–Kerner iteration
    // on the same polynomial (computed outside this crate).
    let p = DriveParameters::paper_table_1();
    for (kp, kd, rho, stable) in [
        (10.0497, 0.0, 0.744_449_4, true),
        (25.0, 0.0, 0.829_226_0, true),
        (25.0, 0.1, 0.710_984_0, true),
        (35.0, 0.275, 0.755_149_7, true),
        (60.0, 0.3, 0.940_342_8, true),
        (80.0, 0.0, 1.085_548_3, false),
        (25.0, 1.2, 1.125_089_7, false),
    ] {
        let l = p.discrete_loop(Controller { kp, kd });
        assert!((l.largest_pole_magnitude - rho).abs() < 1e-6, "{kp} {kd}: {l:?}");
        assert_eq!(l.stable, stable, "{kp} {kd}");
        assert_eq!(l.instability().is_none(), stable);
    }
}

#[test]
fn jury_test_and_roots_agree_across_drives_and_gains() {
    let modern = ballbar_sim::modern_axis().params;
    let slow = DriveParameters { sampling_period_s: 0.05, ..DriveParameters::paper_table_1() };
    // T ≪ τ: the terms that would cancel are kept by their series.
    let fast = DriveParameters { sampling_period_s: 1e-6, ..DriveParameters::paper_table_1() };
    let (mut stable, mut unstable) = (0, 0);
    for p in [DriveParameters::paper_table_1(), modern, slow, fast] {
        for i in 0..60 {
            for j in 0..25 {
                let kp = 0.5 * 1.15f64.powi(i);
                let kd = if j == 0 { 0.0 } else { 1e-4 * 1.6f64.powi(j) };
                let l = p.discrete_loop(Controller { kp, kd });
                if (l.largest_pole_magnitude - 1.0).abs() > 1e-6 {
                    assert_eq!(l.stable, l.largest_pole_magnitude < 1.0, "{kp} {kd}: {l:?}");
                }
                if l.stable { stable += 1 } else { unstable += 1 }
            }
        }
    }
    assert!(stable > 500 && unstable > 500, "{stable} stable, {unstable} unstable");
}

#[test]
fn the_simulation_oscillates_where_the_analysis_says_unstable() {
    // Below the limit the step stays above the start; above it the
    // oscillation grows until the DAC limits it, swinging back past the
    // start by more than the step itself, and never settles.
    let lowest = |kp| {
        let r = step_response(&paper(kp, 0.0), 0.1, 1.0, 1e-4).unwrap();
        (r.position_mm.iter().copied().fold(f64::MAX, f64::min), r.settled())
    };
    let (low_59, _) = lowest(59.0);
    let (low_80, settled_80) = lowest(80.0);
    assert!(low_59 > -1e-3, "{low_59}");
    assert!(low_80 < -0.2 && !settled_80, "{low_80}");
    assert!(paper(59.0, 0.0).discrete_loop().stable && !paper(80.0, 0.0).discrete_loop().stable);
}

#[test]
fn every_parameter_is_bounded_with_its_unit() {
    assert!(DriveParameters::paper_table_1().validate().is_ok());
    assert!(ServoAxis::paper().validate().is_ok() && ballbar_sim::modern_axis().validate().is_ok());
    let bad = |f: &dyn Fn(&mut DriveParameters)| {
        let mut p = DriveParameters::paper_table_1();
        f(&mut p);
        p.validate().unwrap_err().to_string()
    };
    assert_eq!(
        bad(&|p| p.amplifier_gain = 1e30),
        "amplifier_gain 1e30 V/V is outside 0 < Ka ≤ 100000 V/V"
    );
    assert_eq!(
        bad(&|p| p.sampling_period_s = 1e-9),
        "sampling_period_s 1e-9 s is outside 0.000001 ≤ T ≤ 1 s".replace("0.000001", "1e-6")
    );
    assert_eq!(bad(&|p| p.dac_bits = 1), "dac_bits 1 bits is outside 2 ≤ n ≤ 32 bits");
    assert_eq!(
        bad(&|p| p.tachometer_gain_v_s_per_rad = -0.1),
        "tachometer_gain_v_s_per_rad -0.1 V·s/rad is outside 0 ≤ Kth ≤ 10 V·s/rad"
    );
    assert!(bad(&|p| p.load_inertia_kg_m2 = f64::NAN).starts_with("load_inertia_kg_m2 NaN kg·m²"));
    assert!(bad(&|p| p.rated_power_w = f64::INFINITY).starts_with("rated_power_w inf W"));
    // The velocity constant can no longer be 0 with B = 0 (R·B + Kt·Kv = 0).
    assert!(
        bad(&|p| {
            p.velocity_constant_v_s_per_rad = 0.0;
            p.viscous_friction_nm_s_per_rad = 0.0
        })
        .starts_with("velocity_constant_v_s_per_rad 0 V·s/rad")
    );
    let mut a = paper(2e6, 0.0);
    assert_eq!(
        a.validate().unwrap_err().to_string(),
        "kp 2e6 codes/count is outside 0 ≤ Kp ≤ 1e6 codes/count"
    );
    a.controller.kp = 25.0;
    a.friction.static_nm = -1.0;
    assert!(a.validate().unwrap_err().to_string().starts_with("static_nm -1 N·m is outside"));
    assert!(bound::KD.contains(0.0) && !bound::KD.contains(-1e-9) && bound::KD.contains(1e4));
}

#[test]
fn simulations_too_long_are_refused_before_they_start() {
    // 1e-3 mm/min: each 20 mm stroke takes 1.2·10⁶ s, 2.4·10¹⁰ sub-steps of
    // 0.1 ms; once this allocated 192 GB.
    let slow = MovementCycle { feed_mm_per_min: 1e-3, ..MovementCycle::default() };
    let t = std::time::Instant::now();
    match movement_cycle(&ServoAxis::paper(), &slow) {
        Err(SimError::TooLong { what: "movement cycle", sub_steps, limit, .. }) => {
            assert!((sub_steps / 2.4e10 - 1.0).abs() < 1e-3, "{sub_steps}");
            assert_eq!(limit, limits::MAX_RECORDED_STEPS);
        }
        other => panic!("{other:?}"),
    }
    // ⌈(0.4 s + 2 × 1.2·10⁶ s)/10 ms⌉ periods of 100 sub-steps (one more
    // period from rounding).
    assert!((slow.sub_steps(0.01) - 24_000_004_000.0).abs() <= 100.0);
    let e = step_response(&ServoAxis::paper(), 0.1, 1e9, 1e-4).unwrap_err();
    assert!(e.to_string().contains("more than the limit of 4000000"), "{e}");
    // R = 10⁹ mm at the default rate: 1.5·10¹⁰ samples in the data arc
    // and 45° of overshoot at each end, 1.875·10¹⁰ in all.
    let huge = CircularTest { radius_mm: 1e9, ..CircularTest::default() };
    match simulate(&Machine::servo(ServoAxis::paper()), &huge) {
        Err(SimError::TooManySamples { samples, .. }) => {
            assert!((samples / 1.875e10 - 1.0).abs() < 1e-6, "{samples}")
        }
        other => panic!("{:?}", other.map(|t| t.name)),
    }
    // A 0.1 µs integration step over a run of 450° at R 100 mm and
    // 1000 mm/min (47.1 s, plus the loop's 1 s allowance): 4.8·10⁸ sub-steps.
    let fine = CircularTest { step_s: 1e-7, ..CircularTest::default() };
    match simulate(&Machine::ideal(), &fine) {
        Err(SimError::TooLong { what: "circular test run", sub_steps, .. }) => {
            assert!((sub_steps / 4.814e8 - 1.0).abs() < 1e-3, "{sub_steps}")
        }
        other => panic!("{:?}", other.map(|t| t.name)),
    }
    assert!(t.elapsed().as_secs_f64() < 1.0);
    // The default test is far inside: 48.1 s at 0.1 ms.
    let n = CircularTest::default().sub_steps_per_run(&Machine::servo(ServoAxis::paper())).unwrap();
    assert!((n - 481_406.0).abs() < 2.0, "{n}");
}

#[test]
fn a_run_whose_following_error_grows_without_bound_ends_as_diverged() {
    // 10 m/min against the drive's 3.75 m/min top speed (K1·U_max·Kg): the
    // gap grows by about 104 mm/s and passes 1 m some 10 s in.
    let p = DriveParameters::paper_table_1();
    assert!((p.top_speed_mm_per_s(0.0) - 62.5).abs() < 0.1, "{}", p.top_speed_mm_per_s(0.0));
    let run_away =
        MovementCycle { stroke_mm: 5000.0, feed_mm_per_min: 10_000.0, ..MovementCycle::default() };
    match movement_cycle(&ServoAxis::paper(), &run_away) {
        Err(SimError::Diverged {
            what: "movement cycle",
            instability: Instability::FollowingError { time_s, following_error_mm, limit_mm },
        }) => {
            assert!((9.0..13.0).contains(&time_s), "{time_s}");
            assert!(following_error_mm > 1000.0 && following_error_mm < 1002.0);
            assert!((limit_mm - 1000.0).abs() < 1e-9);
        }
        other => panic!("{other:?}"),
    }
    // In a circular test the limit is 5 % of the radius: the bar's reading
    // would leave a tenth of its length.
    let fast = CircularTest { feed_mm_per_min: 10_000.0, ..CircularTest::default() };
    match simulate(&Machine::servo(ServoAxis::paper()), &fast) {
        Err(SimError::Diverged {
            instability: Instability::FollowingError { limit_mm, .. },
            ..
        }) => assert!((limit_mm - 5.0).abs() < 1e-12),
        other => panic!("{:?}", other.map(|t| t.name)),
    }
}
