//! Each machine error, injected alone on ideal axes, against its
//! first-order closed-form radial deviation ΔR(θ) (d = +1 CCW, −1 CW).

use ballbar_data::{Direction, Test};
use ballbar_sim::{
    AxisErrors, CircularTest, CyclicError, Machine, MachineErrors, modern_axis, simulate,
};

use crate::support::{arc, coefficient, mean};

fn sim(errors: MachineErrors) -> Test {
    let m = Machine { errors, ..Machine::ideal() };
    simulate(&m, &CircularTest::default()).unwrap()
}

/// Worst |reading − model| over the samples kept by `keep`, µm.
#[track_caller]
fn check(t: &Test, tol_um: f64, keep: impl Fn(f64) -> bool, model: impl Fn(f64, f64) -> f64) {
    for d in Direction::ALL {
        let mut worst: f64 = 0.0;
        let mut kept = 0;
        for s in arc(t, d) {
            let th = s.angle_deg.to_radians();
            if keep(th) {
                worst = worst.max((s.deviation_um - model(th, d.sign())).abs());
                kept += 1;
            }
        }
        assert!(kept > 500, "{kept} samples kept");
        assert!(worst <= tol_um, "{d}: worst gap {worst:.4} µm > {tol_um}");
    }
}

#[test]
fn backlash_steps_at_the_reversals_mirrored_between_directions() {
    let t = sim(MachineErrors {
        a: AxisErrors::default().with_backlash_um(10.0),
        ..Default::default()
    });
    // X: +(b/2)·d·sign(sin θ)·cos θ, away from the take-up zone at 0°/180°.
    check(&t, 0.02, |th| th.sin().abs() > 0.2, |th, d| 5.0 * d * th.sin().signum() * th.cos());
    let t =
        sim(MachineErrors { b: AxisErrors::default().with_backlash_um(6.0), ..Default::default() });
    // Y: −(b/2)·d·sign(cos θ)·sin θ.
    check(&t, 0.02, |th| th.cos().abs() > 0.2, |th, d| -3.0 * d * th.cos().signum() * th.sin());
}

#[test]
fn unequal_backlash_halves_give_unequal_steps_at_the_two_reversals() {
    let a = AxisErrors { backlash_pos_um: 8.0, backlash_neg_um: 2.0, ..Default::default() };
    let t = sim(MachineErrors { a, ..Default::default() });
    // The play's half width varies along X: h = (5 + 3·cos θ)/2 µm.
    check(
        &t,
        0.02,
        |th| th.sin().abs() > 0.2,
        |th, d| d * th.sin().signum() * 0.5 * (5.0 + 3.0 * th.cos()) * th.cos(),
    );
    // The jump across the reversal at 0° tends to the + half (8 µm), at 180°
    // to the − half (2 µm): 15° off the reversal it is 5 ± 3·cos 15°.
    let s = arc(&t, Direction::Ccw);
    let at = |deg: f64| {
        s.iter()
            .min_by(|a, b| {
                let off = |x: f64| ((x - deg + 540.0).rem_euclid(360.0) - 180.0).abs();
                off(a.angle_deg).total_cmp(&off(b.angle_deg))
            })
            .unwrap()
    };
    let step = |a: f64, b: f64| {
        at(a).deviation_um / at(a).angle_deg.to_radians().cos()
            - at(b).deviation_um / at(b).angle_deg.to_radians().cos()
    };
    let c15 = 15f64.to_radians().cos();
    assert!((step(15.0, 345.0) - (5.0 + 3.0 * c15)).abs() < 0.05, "{}", step(15.0, 345.0));
    assert!((step(165.0, 195.0) - (5.0 - 3.0 * c15)).abs() < 0.05, "{}", step(165.0, 195.0));
}

#[test]
fn cyclic_error_follows_axis_position_not_angle() {
    let a = AxisErrors {
        cyclic: vec![CyclicError { pitch_mm: 5.0, amplitude_um: 2.0, phase_deg: 40.0 }],
        ..Default::default()
    };
    let t = sim(MachineErrors { a, ..Default::default() });
    let model = |th: f64, _d: f64| {
        let x = 100.0 * th.cos();
        2.0 * th.cos() * (std::f64::consts::TAU * x / 5.0 + 40f64.to_radians()).sin()
    };
    check(&t, 0.02, |_| true, model);
}

#[test]
fn scale_squareness_and_straightness() {
    // Scale +30 ppm on X: R·s·cos²θ = 3 µm·cos²θ.
    let a = AxisErrors { scale_ppm: 30.0, ..Default::default() };
    check(
        &sim(MachineErrors { a, ..Default::default() }),
        0.02,
        |_| true,
        |th, _| 3.0 * th.cos().powi(2),
    );
    // Squareness 40 µm/m: (α·R/2)·sin 2θ = 2 µm·sin 2θ, the same both ways.
    let sq = sim(MachineErrors { squareness_um_per_m: 40.0, ..Default::default() });
    check(&sq, 0.02, |_| true, |th, _| 2.0 * (2.0 * th).sin());
    // Straightness bow δ on X: e_y = δ(1 − x²/R²), ΔR = δ·sin³θ.
    let a = AxisErrors { straightness_um: 3.0, ..Default::default() };
    check(
        &sim(MachineErrors { a, ..Default::default() }),
        0.02,
        |_| true,
        |th, _| 3.0 * th.sin().powi(3),
    );
    let b = AxisErrors { straightness_um: 2.0, ..Default::default() };
    check(
        &sim(MachineErrors { b, ..Default::default() }),
        0.02,
        |_| true,
        |th, _| 2.0 * th.cos().powi(3),
    );
}

#[test]
fn set_up_errors_bar_length_and_drift() {
    // Pivot off by (c_A, c_B): ΔR ≈ −(c_A cos θ + c_B sin θ).
    let t = sim(MachineErrors {
        centre_offset_a_mm: 0.05,
        centre_offset_b_mm: -0.03,
        ..Default::default()
    });
    check(&t, 0.03, |_| true, |th, _| -(50.0 * th.cos() - 30.0 * th.sin()));
    // A bar 5 µm long reads 5 µm short everywhere.
    check(
        &sim(MachineErrors { bar_length_error_um: 5.0, ..Default::default() }),
        0.006,
        |_| true,
        |_, _| -5.0,
    );
    // Drift 0.5 µm/min: the arc's last sample is later by the arc time.
    let t = sim(MachineErrors { drift_um_per_min: 0.5, ..Default::default() });
    let s = arc(&t, Direction::Ccw);
    let arc_time_s = 100.0 * std::f64::consts::TAU / (1000.0 / 60.0);
    let rise = s.last().unwrap().deviation_um - s[0].deviation_um;
    assert!((rise - 0.5 * arc_time_s * (1499.0 / 1500.0) / 60.0).abs() < 0.02, "{rise}");
    // The CW run comes later, so it reads higher.
    assert!(mean(&arc(&t, Direction::Cw)) > mean(&s) + 0.3);
}

#[test]
fn vibration_and_noise() {
    let e = MachineErrors {
        vibration_hz: 7.0,
        a: AxisErrors { vibration_um: 1.0, ..Default::default() },
        ..Default::default()
    };
    let t = sim(e);
    // Along X: V·cos θ·sin 2πft, t from the start of the CCW run: its arc
    // starts after the 45° lead-in at full feed plus half the ramp time.
    let run = &t.runs[0];
    let rate = run.sample_rate_hz().unwrap();
    let v = 1000.0 / 60.0;
    let t_arc = 100.0 * 45f64.to_radians() / v + 0.5 * v / 1000.0;
    let t0 = t_arc - (run.start_index() as f64 - 0.5) / rate;
    let mut worst: f64 = 0.0;
    for x in arc(&t, Direction::Ccw) {
        let th = x.angle_deg.to_radians();
        let time = t0 + x.reading_index as f64 / rate;
        let model = th.cos() * (std::f64::consts::TAU * 7.0 * time).sin();
        worst = worst.max((x.deviation_um - model).abs());
    }
    assert!(worst < 0.02, "worst gap {worst} µm");

    let t = sim(MachineErrors { noise_um: 0.5, ..Default::default() });
    let s = arc(&t, Direction::Ccw);
    let m = mean(&s);
    let sd =
        (s.iter().map(|x| (x.deviation_um - m).powi(2)).sum::<f64>() / (s.len() - 1) as f64).sqrt();
    assert!((sd - 0.5).abs() < 0.05, "σ = {sd}");
}

#[test]
fn servo_mismatch_is_a_direction_reversing_ellipse() {
    // Y lags X by Δt = 0.5 ms: d·(F/2)·(T_X − T_Y)·sin 2θ, F = 16.67 mm/s.
    let m = Machine::servo(modern_axis()).with_servo_mismatch_ms(0.5);
    let t = simulate(&m, &CircularTest::default()).unwrap();
    let expect = (1000.0 / 60.0) * 0.5e-3 / 2.0 * 1e3;
    let s2 = |d| coefficient(&arc(&t, d), |th| (2.0 * th).sin());
    let (ccw, cw) = (s2(Direction::Ccw), s2(Direction::Cw));
    assert!((ccw + expect).abs() < 0.1 * expect, "CCW sin 2θ {ccw:.3} µm, expected {:.3}", -expect);
    assert!((cw - expect).abs() < 0.1 * expect, "CW sin 2θ {cw:.3} µm, expected {expect:.3}");
    // Matched axes show none.
    let t = simulate(&Machine::servo(modern_axis()), &CircularTest::default()).unwrap();
    assert!(coefficient(&arc(&t, Direction::Ccw), |th| (2.0 * th).sin()).abs() < 0.05);
}

#[test]
fn friction_makes_spikes_just_after_each_reversal_in_the_direction_of_motion() {
    let mut ax = modern_axis();
    ax.friction = ballbar_sim::Friction { coulomb_nm: 0.0, static_nm: 0.05 };
    let mut m = Machine::servo(ax);
    if let ballbar_sim::AxisDrive::Servo(b) = &mut m.b {
        b.friction = Default::default();
    }
    let t = simulate(&m, &CircularTest::default()).unwrap();
    let peak_in = |d, lo: f64, hi: f64| {
        arc(&t, d)
            .iter()
            .filter(|s| {
                let a = s.angle_deg.rem_euclid(360.0);
                a >= lo && a < hi
            })
            .map(|s| s.deviation_um)
            .fold(f64::MIN, f64::max)
    };
    // CCW passes θ = 0 upwards: the spike is at θ > 0; CW at θ < 0.
    let (ccw_after, ccw_before) =
        (peak_in(Direction::Ccw, 0.0, 8.0), peak_in(Direction::Ccw, 352.0, 360.0));
    let (cw_after, cw_before) =
        (peak_in(Direction::Cw, 352.0, 360.0), peak_in(Direction::Cw, 0.0, 8.0));
    assert!(ccw_after > 1.0 && ccw_after > 3.0 * ccw_before.max(0.3), "{ccw_after} {ccw_before}");
    assert!(cw_after > 1.0 && cw_after > 3.0 * cw_before.max(0.3), "{cw_after} {cw_before}");
    // Outward spikes: the axis sticks at its extreme while the path moves in.
    assert!(peak_in(Direction::Ccw, 180.0, 188.0) > 1.0);
}

#[test]
fn same_seed_same_bits_and_partial_arcs() {
    let m = Machine {
        errors: MachineErrors { noise_um: 0.3, ..Default::default() },
        ..Machine::servo(modern_axis())
    };
    let cfg = CircularTest { seed: 7, ..CircularTest::default() };
    let a = simulate(&m, &cfg).unwrap();
    let b = simulate(&m, &cfg).unwrap();
    assert_eq!(a, b);
    let c = simulate(&m, &CircularTest { seed: 8, ..cfg.clone() }).unwrap();
    assert_ne!(a.runs[0].readings_mm(), c.runs[0].readings_mm());

    let partial = CircularTest::zx_220();
    let t = simulate(
        &Machine {
            errors: MachineErrors { squareness_um_per_m: 30.0, ..Default::default() },
            ..Machine::ideal()
        },
        &partial,
    )
    .unwrap();
    assert_eq!((t.plane.a_axis_name.as_str(), t.plane.b_axis_name.as_str()), ("Z", "X"));
    assert!((t.arc().span_deg() - 220.0).abs() < 1e-12);
    let s = arc(&t, Direction::Ccw);
    assert_eq!(s.len(), 1500);
    assert!((s[0].angle_deg - (-20.0 + 0.5 * 220.0 / 1500.0)).abs() < 1e-9);
    // The squareness signature holds on the partial arc too.
    for d in Direction::ALL {
        for x in arc(&t, d) {
            let th = x.angle_deg.to_radians();
            assert!((x.deviation_um - 1.5 * (2.0 * th).sin()).abs() < 0.02);
        }
    }
}
