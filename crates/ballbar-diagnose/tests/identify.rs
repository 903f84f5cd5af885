//! The feed drive identified back from simulated tests at several feeds:
//! drives of known position-loop gain per axis, with noise and a bar
//! length error, each at four feeds.

use ballbar_data::{Test, TestPlane};
use ballbar_diagnose::{IdentifyError, IdentifyOptions, identify_feeds};
use ballbar_fit::Analysis;
use ballbar_sim::{AxisDrive, CircularTest, Machine, MachineErrors, ServoAxis, modern_axis};

const FEEDS_MM_PER_MIN: [f64; 4] = [500.0, 1000.0, 2000.0, 3000.0];
const BAR_LENGTH_ERROR_UM: f64 = 2.0;

/// The modern axis with loop gain `k_per_s` and load inertia `jl_kg_m2`.
fn axis(k_per_s: f64, jl_kg_m2: f64) -> ServoAxis {
    let mut a = modern_axis();
    a.params.load_inertia_kg_m2 = jl_kg_m2;
    a.controller.kp = a.params.kp_for_loop_gain(k_per_s);
    a
}

/// τₑ of an axis: its velocity loop's τ plus half its controller period, ms.
fn velocity_lag_ms(a: &ServoAxis) -> f64 {
    (a.params.derived().tau_s + 0.5 * a.params.sampling_period_s) * 1e3
}

fn tests_of(m: &Machine, plane: TestPlane, feeds: &[f64]) -> Vec<(Test, Analysis)> {
    feeds
        .iter()
        .enumerate()
        .map(|(i, &f)| {
            let t = CircularTest {
                plane,
                feed_mm_per_min: f,
                seed: 7 + i as u64,
                ..CircularTest::default()
            };
            let test = ballbar_sim::simulate(m, &t).unwrap();
            let a = ballbar_fit::analyse(&test, &Default::default()).unwrap();
            (test, a)
        })
        .collect()
}

fn machine(a: ServoAxis, b: ServoAxis) -> Machine {
    Machine {
        a: AxisDrive::Servo(a),
        b: AxisDrive::Servo(b),
        errors: MachineErrors {
            bar_length_error_um: BAR_LENGTH_ERROR_UM,
            squareness_um_per_m: 5.0,
            noise_um: 0.1,
            ..MachineErrors::default()
        },
    }
}

fn pairs(t: &[(Test, Analysis)]) -> Vec<(&Test, &Analysis)> {
    t.iter().map(|(t, a)| (t, a)).collect()
}

#[test]
fn kv_per_axis_comes_back_within_ten_percent_from_four_feeds() {
    // (K_A, K_B) 1/s and the load inertia: a stiff velocity loop (τ ≈ 0)
    // and the paper's (τ = 13 ms), both with a 1 ms controller.
    let grid = [(30.0, 25.0, 1e-5), (60.0, 40.0, 1e-5), (20.0, 15.0, 2.583e-3)];
    for (ka, kb, jl) in grid {
        let (a, b) = (axis(ka, jl), axis(kb, jl));
        let options = IdentifyOptions { velocity_lag_ms: velocity_lag_ms(&a) };
        let tests = tests_of(&machine(a, b), TestPlane::Xy, &FEEDS_MM_PER_MIN);
        let id = identify_feeds(&pairs(&tests), options).unwrap();
        let what = format!("K = ({ka}, {kb}) 1/s, Jl = {jl} kg·m²");
        for (got, want) in id.axes.iter().zip([ka, kb]) {
            let kv = got.kv_per_s;
            assert!(
                (kv.value - want).abs() <= 0.10 * want,
                "{what}: {} Kv {:.2} ± {:.2} 1/s against {want}",
                got.axis,
                kv.value,
                kv.std_err
            );
            assert!(kv.std_err > 0.0 && kv.std_err < 0.1 * want, "{what}: σ {}", kv.std_err);
        }
        assert_eq!([id.axes[0].axis.as_str(), id.axes[1].axis.as_str()], ["X", "Y"]);
        let dt_ms = 1e3 / ka - 1e3 / kb;
        assert!((id.servo_mismatch_ms.value - dt_ms).abs() < 0.02 * dt_ms.abs(), "{what}: Δt");
        // The feed-independent part of the radius is the bar length error.
        let rg = id.geometric_radius_offset_um.value;
        assert!((rg + BAR_LENGTH_ERROR_UM).abs() < 0.1, "{what}: r_g {rg}");
    }
}

#[test]
fn a_stiff_velocity_loop_needs_no_velocity_lag() {
    let (a, b) = (axis(30.0, 1e-5), axis(25.0, 1e-5));
    let tests = tests_of(&machine(a, b), TestPlane::Xy, &[1000.0, 3000.0]);
    let id = identify_feeds(&pairs(&tests), IdentifyOptions::default()).unwrap();
    for (got, want) in id.axes.iter().zip([30.0, 25.0]) {
        assert!((got.kv_per_s.value - want).abs() <= 0.10 * want, "{got:?}");
    }
    // Two feeds: the line has no residual to judge it by.
    assert!((id.radius_birge_ratio - 1.0).abs() < 1e-12);
}

#[test]
fn one_feed_gives_only_the_servo_mismatch_and_a_mixed_set_is_refused() {
    let m = machine(axis(30.0, 1e-5), axis(25.0, 1e-5));
    let one = tests_of(&m, TestPlane::Xy, &[1000.0, 1000.0]);
    match identify_feeds(&pairs(&one), IdentifyOptions::default()) {
        Err(IdentifyError::OneFeed { feed_mm_per_min, servo_mismatch_ms }) => {
            assert!((feed_mm_per_min - 1000.0).abs() < 1e-12);
            assert!((servo_mismatch_ms - (1e3 / 30.0 - 1e3 / 25.0)).abs() < 0.1);
        }
        other => panic!("{other:?}"),
    }
    let zx = tests_of(&m, TestPlane::Zx, &[2000.0]);
    let mixed = [pairs(&one)[0], pairs(&zx)[0]];
    let e = identify_feeds(&mixed, IdentifyOptions::default()).unwrap_err();
    assert_eq!(e.to_string(), "test 2 is of plane ZX, test 1 of XY: one plane at a time");
}

/// The paper's X friction (static 2.2 N·m) from one simulated test of the
/// paper's drive, its loop gain the Table 1 drive's: with the lost motion
/// and without it.
#[test]
fn the_papers_static_friction_comes_back_within_twenty_percent() {
    use ballbar_diagnose::identify::Estimate;
    let drive = ballbar_sim::DriveParameters::paper_table_1();
    let k = drive.closed_loop(drive.kp_for_damping(0.707)).k_per_s;
    let kv = [Estimate { value: k, std_err: 0.0 }; 2];
    for name in ["paper-initial", "paper-backlash-compensated"] {
        let s = ballbar_sim::scenario(name).unwrap();
        let test = ballbar_sim::simulate(&s.machine, &s.test).unwrap();
        let a = ballbar_fit::analyse(&test, &Default::default()).unwrap();
        let sticks = ballbar_diagnose::sticks(&test, &a, kv, &drive);
        let x: Vec<_> = sticks.iter().filter(|s| s.axis == "X").collect();
        assert_eq!(x.len(), 2, "{name}: {sticks:?}");
        for s in x {
            let ms = s.static_friction_nm.value;
            assert!((ms - 2.2).abs() <= 0.2 * 2.2, "{name} {:?}: M_s {ms:.3} N·m", s.end);
            // 100 mm at 1000 mm/min: ω = 1/6 rad/s, so t_b = 6 s per rad.
            let tb = s.breakaway_deg.to_radians() * 6.0 * 1e3;
            assert!((s.breakaway_time_ms - tb).abs() < 1e-6 * tb);
            assert!(s.breakaway_time_ms > 100.0, "{name}: t_b {}", s.breakaway_time_ms);
        }
    }
}
