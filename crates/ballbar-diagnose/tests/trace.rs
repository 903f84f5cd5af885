//! The feed drive identified back from one simulated test's trace near
//! its reversals: drives of known loop gain, static friction and lost
//! motion per axis, with noise and geometric errors, and the paper's
//! initial machine.

use ballbar_diagnose::{KvSource, TestIdentification, TraceOptions, TuneOptions, identify_test};
use ballbar_sim::{
    AxisDrive, AxisErrors, CircularTest, Friction, Machine, MachineErrors, ServoAxis, scenario,
};

/// One axis's known drive on the paper's motor (Table 1, a 10 ms loop).
struct Truth {
    k_per_s: f64,
    static_nm: f64,
    lost_motion_um: f64,
}

fn axis(t: &Truth) -> ServoAxis {
    let mut a = ServoAxis::paper();
    a.controller.kp = a.params.kp_for_loop_gain(t.k_per_s);
    // The base drive's Coulomb friction, which the fit keeps.
    a.friction = Friction { coulomb_nm: 0.02, static_nm: t.static_nm };
    a
}

fn identified(a: &Truth, b: &Truth, seed: u64) -> TestIdentification {
    let m = Machine {
        a: AxisDrive::Servo(axis(a)),
        b: AxisDrive::Servo(axis(b)),
        errors: MachineErrors {
            a: AxisErrors::default().with_backlash_um(a.lost_motion_um),
            b: AxisErrors::default().with_backlash_um(b.lost_motion_um),
            bar_length_error_um: 2.0,
            squareness_um_per_m: 5.0,
            centre_offset_a_mm: 0.003,
            noise_um: 0.1,
            ..MachineErrors::default()
        },
    };
    let test =
        ballbar_sim::simulate(&m, &CircularTest { seed, ..CircularTest::default() }).unwrap();
    let analysis = ballbar_fit::analyse(&test, &Default::default()).unwrap();
    identify_test(&test, &analysis, &TraceOptions::default()).unwrap()
}

#[track_caller]
fn check(id: &TestIdentification, truth: [&Truth; 2]) {
    for (ax, t) in id.axes.iter().zip(truth) {
        let kv = ax.kv_per_s.value;
        assert!((kv / t.k_per_s - 1.0).abs() < 0.10, "{} Kv {kv} (truth {})", ax.axis, t.k_per_s);
        if ax.kv_source == KvSource::ReversalFit {
            let ms = ax.static_friction_nm.unwrap().value;
            assert!(
                (ms / t.static_nm - 1.0).abs() < 0.20,
                "{} M_s {ms} (truth {})",
                ax.axis,
                t.static_nm
            );
            // The fitted lost motion (an axis not fitted has the analysis's).
            for b in ax.lost_motion_um.iter().flatten() {
                assert!((b.value - t.lost_motion_um).abs() < 4.5, "{} lost motion {b:?}", ax.axis);
            }
        }
    }
}

#[test]
fn known_drives_come_back_from_one_test_each() {
    let grid = [
        (
            Truth { k_per_s: 15.0, static_nm: 0.5, lost_motion_um: 10.0 },
            Truth { k_per_s: 25.0, static_nm: 1.5, lost_motion_um: 30.0 },
        ),
        (
            Truth { k_per_s: 25.0, static_nm: 1.0, lost_motion_um: 0.0 },
            Truth { k_per_s: 40.0, static_nm: 0.5, lost_motion_um: 15.0 },
        ),
        (
            Truth { k_per_s: 40.0, static_nm: 1.5, lost_motion_um: 30.0 },
            Truth { k_per_s: 15.0, static_nm: 1.0, lost_motion_um: 5.0 },
        ),
    ];
    for (i, (a, b)) in grid.iter().enumerate() {
        let id = identified(a, b, 11 + i as u64);
        check(&id, [a, b]);
        for ax in &id.axes {
            assert_eq!(ax.kv_source, KvSource::ReversalFit, "{}", ax.axis);
        }
        // The two fits' lags against the analysis's servo mismatch.
        assert_eq!(id.fitted_lags_agree, Some(true), "{:?}", id.fitted_lag_difference_ms);
    }
}

#[test]
fn the_papers_initial_machine_gives_back_its_table_1_loop() {
    let s = scenario("paper-initial").unwrap();
    let test = ballbar_sim::simulate(&s.machine, &s.test).unwrap();
    let analysis = ballbar_fit::analyse(&test, &Default::default()).unwrap();
    let id = identify_test(&test, &analysis, &TraceOptions::default()).unwrap();
    let k = ServoAxis::paper().params.closed_loop(ServoAxis::paper().controller.kp).k_per_s;
    let x = Truth { k_per_s: k, static_nm: 2.2, lost_motion_um: 60.0 };
    let y = Truth { k_per_s: k, static_nm: 0.3, lost_motion_um: 40.0 };
    check(&id, [&x, &y]);
    assert_eq!(id.axes[0].kv_source, KvSource::ReversalFit);
    // The drive for `tune`: X's loop gain and static friction on the base.
    let base = TuneOptions::default();
    let o = id.tune_options(&base, "X").unwrap().unwrap();
    let kp = o.current.unwrap().kp;
    assert!((base.params.closed_loop(kp).k_per_s - id.axes[0].kv_per_s.value).abs() < 1e-9);
    let ms = id.axes[0].static_friction_nm.unwrap().value;
    assert!((o.friction.static_nm - ms).abs() < 1e-12);
    assert!((o.friction.coulomb_nm - 0.02).abs() < 1e-12);
    assert!(id.tune_options(&base, "Z").is_none());
}
