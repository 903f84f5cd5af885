//! The reversal fit against the simulator's own tests of known drives.

use super::*;
use crate::circle::{CircularTest, simulate};
use crate::drive::Friction;
use crate::machine::{AxisDrive, AxisErrors, Machine};

fn axis_with(k_per_s: f64, static_nm: f64) -> ServoAxis {
    let mut a = ServoAxis::paper();
    a.controller.kp = a.params.kp_for_loop_gain(k_per_s);
    a.friction = Friction { coulomb_nm: 0.0, static_nm };
    a
}

#[test]
fn a_known_drive_comes_back_from_its_reversals() {
    let truth = axis_with(25.0, 1.5);
    let mut m = Machine {
        a: AxisDrive::Servo(truth.clone()),
        b: AxisDrive::Servo(axis_with(30.0, 0.0)),
        errors: Default::default(),
    };
    m.errors.a = AxisErrors::default().with_backlash_um(20.0);
    m.errors.noise_um = 0.1;
    let test = simulate(&m, &CircularTest::default()).unwrap();
    let windows = reversal_windows(&test, PlaneAxis::A, -4.0, 10.0, |_| [vec![], vec![]]);
    assert_eq!(windows.len(), 4);
    let problem = ReversalFitProblem {
        base: ServoAxis::paper(),
        axis: PlaneAxis::A,
        radius_mm: 100.0,
        feed_mm_per_min: 1000.0,
        other_lag_ms: 33.0,
        windows,
        start: DriveStart { k_per_s: 38.35, breakaway_error_um: 150.0, lost_motion_um: [15.0; 2] },
    };
    let fit = fit_reversals(&problem).unwrap();
    assert!((fit.k_per_s.value / 25.0 - 1.0).abs() < 0.1, "K {:?}", fit.k_per_s);
    assert!((fit.static_friction_nm.value / 1.5 - 1.0).abs() < 0.2, "{:?}", fit.static_friction_nm);
    let b = fit.lost_motion_um[0].unwrap().value;
    assert!((b - 20.0).abs() < 2.0, "lost motion {b}");
    assert!(fit.residual_rms_um < 1.0, "{}", fit.residual_rms_um);
}
