//! Tuning the identified drive (`docs/identification.md`, "Tuning the
//! identified drive"): the change that holds on any control, and the
//! circularity it gives, simulated.
//!
//! The change, per axis and for the pair:
//!
//! 1. Kv raised to the largest gain at which the identified loop (the
//!    assumed motor's velocity loop and controller period, P only) is
//!    stable and a frictionless step overshoots at most
//!    [`IdentifiedTuneOptions::max_overshoot_percent`]; the slower axis is
//!    raised to the faster's when that is higher, so the two lag alike.
//!    Both as ratios: a Kv raised by x % is any control's gain raised so.
//! 2. Friction compensation of the breakaway following error e_b: at each
//!    reversal, a command of `Kv·e_b` (mm/min of velocity) in the new
//!    direction while the axis stands, which lets it break away at once.
//!    The simulator has it as the static friction lowered by the torque
//!    that command gives, `Kv·e_b/(K2·Kg)` ([`apply_change`]).
//!
//! The identified machine's model ([`IdentifiedMachine::model`]) is
//! simulated as each test was run (plane, radius, feed, arcs, sampling) and
//! with the change, and both are analysed: the first against the measured
//! circularity is the check of the model, the second the prediction.

use ballbar_data::Test;
use ballbar_fit::{Analysis, AnalysisConfig};
use ballbar_sim::{
    AxisDrive, CircularTest, DriveParameters, Friction, Machine, ServoAxis, simulate, step_response,
};
use serde::Serialize;

use crate::identified::{IdentifiedMachine, controller_for, static_friction_nm};
use crate::{DiagnoseError, TuneOptions, Tuning};

/// The step of the overshoot check, mm, its duration, s, and sub-step, s.
const STEP_MM: f64 = 0.1;
const STEP_S: f64 = 1.0;
const STEP_SUB_STEP_S: f64 = 1e-4;
/// Bisection steps on Kv: the limit to a few parts in 10⁹ of the bracket.
const BISECTIONS: usize = 32;

/// What the tuning of an identified drive assumes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IdentifiedTuneOptions {
    /// The motor, screw, velocity loop and controller period assumed (the
    /// identification gives only Kv): the model's drive, and the N·m of the
    /// friction compensation.
    pub params: DriveParameters,
    /// Largest overshoot of a frictionless step the raised Kv may give, %
    /// (default 5: a P loop at ξ ≈ 0.7).
    pub max_overshoot_percent: f64,
    /// The fit's settings for the simulated tests.
    #[serde(skip)]
    pub config: AnalysisConfig,
}

impl Default for IdentifiedTuneOptions {
    fn default() -> IdentifiedTuneOptions {
        IdentifiedTuneOptions {
            params: DriveParameters::paper_table_1(),
            max_overshoot_percent: 5.0,
            config: AnalysisConfig::default(),
        }
    }
}

/// One axis's change.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AxisChange {
    /// The axis's name.
    pub axis: String,
    /// Its identified Kv, 1/s.
    pub kv_per_s: f64,
    /// Its Kv after the change, 1/s.
    pub kv_after_per_s: f64,
    /// How much to raise Kv, % (any control's position gain by as much).
    pub raise_kv_percent: f64,
    /// The friction compensation as the following error it stands for at
    /// the identified Kv, µm (the breakaway following error e_b).
    pub friction_compensation_um: f64,
    /// The same as a velocity command, `Kv·e_b`, mm/min.
    pub friction_compensation_mm_per_min: f64,
    /// The same as a torque on the assumed motor and screw, N·m.
    pub friction_compensation_assumed_nm: f64,
}

/// The recommended change of both axes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Change {
    /// The A and B axes.
    pub axes: [AxisChange; 2],
    /// The largest Kv within the limits on the identified loop, 1/s.
    pub kv_limit_per_s: f64,
    /// The slower axis, whose Kv is raised more.
    pub lag_match_axis: String,
    /// The raise of its Kv that alone matches the lags, `Kv_fast/Kv_slow − 1`,
    /// % (0 when they match).
    pub lag_match_raise_percent: f64,
}

/// One test: measured, simulated as it is, and predicted after the change.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Prediction {
    /// The test's feed, mm/min.
    pub feed_mm_per_min: f64,
    /// The measured circularity (largest per-run ISO 230-4 G), µm.
    pub measured_circularity_um: f64,
    /// The model simulated as the test was run, µm: the check of the model.
    pub simulated_circularity_um: f64,
    /// The model with the change, µm: the prediction.
    pub predicted_circularity_um: f64,
}

/// The paper's (Kp, Kd) search on one axis of the paper's drive.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PaperForm {
    /// The axis's name.
    pub axis: String,
    /// The search from the identified Kp and friction.
    pub tuning: Tuning,
}

/// The tuning of an identified drive.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IdentifiedTuning {
    /// The identified machine.
    pub identified: IdentifiedMachine,
    /// What it assumes.
    pub options: IdentifiedTuneOptions,
    /// The change.
    pub change: Change,
    /// Each test, in the order given.
    pub predictions: Vec<Prediction>,
    /// The paper's Kp/Kd form, per axis with a stick, when the drive
    /// assumed is the paper's Table 1.
    pub paper_form: Vec<PaperForm>,
    /// The predicted tests (after the change), in the order given.
    #[serde(skip)]
    pub predicted_tests: Vec<Test>,
}

/// The simulator's test as `test` was run: plane, radius, feed, arcs,
/// runs and nominal sampling.
pub fn circular_test_of(test: &Test, seed: u64) -> CircularTest {
    let mut c = CircularTest {
        plane: test.plane.test_plane,
        radius_mm: test.test_radius_mm,
        feed_mm_per_min: test.programmed_feed_mm_per_min,
        start_angle_deg: test.start_angle_deg,
        end_angle_deg: test.end_angle_deg,
        overshoot_angle_deg: test.overshoot_angle_deg,
        directions: test.runs.iter().map(|r| r.direction()).collect(),
        seed,
        ..CircularTest::default()
    };
    c.sample_rate_hz = test.nominal_sample_rate_hz.unwrap_or_else(|| c.renishaw_rate_hz());
    c
}

/// `machine` with `change` applied: each servo axis's Kp scaled by its Kv
/// ratio, its static friction lowered by the compensation's torque on its
/// own motor and screw (not below 0).
pub fn apply_change(machine: &Machine, change: &Change) -> Machine {
    let mut m = machine.clone();
    for (d, c) in [&mut m.a, &mut m.b].into_iter().zip(&change.axes) {
        if let AxisDrive::Servo(s) = d {
            s.controller.kp *= c.kv_after_per_s / c.kv_per_s;
            let m_c = static_friction_nm(&s.params, c.kv_per_s, c.friction_compensation_um);
            s.friction.static_nm = (s.friction.static_nm - m_c).max(0.0);
        }
    }
    m
}

/// True when the P loop of gain `kv_per_s` on `params` is stable and a
/// frictionless step overshoots at most `max_percent`.
fn within_limits(params: &DriveParameters, kv_per_s: f64, max_percent: f64) -> bool {
    let axis = ServoAxis {
        params: params.clone(),
        controller: controller_for(params, kv_per_s),
        friction: Friction::default(),
        load_force_n: 0.0,
    };
    if axis.validate().is_err() || axis.discrete_loop().instability().is_some() {
        return false;
    }
    step_response(&axis, STEP_MM, STEP_S, STEP_SUB_STEP_S)
        .is_ok_and(|s| s.settled() && s.overshoot_percent <= max_percent)
}

/// The largest Kv within the limits, by bisection between `from` (the
/// identified gain, returned when it is already beyond them) and the
/// sampled loop's stability limit.
fn kv_limit_per_s(params: &DriveParameters, from: f64, max_percent: f64) -> f64 {
    let hi = params.closed_loop(params.kp_stability_limit()).k_per_s;
    if !within_limits(params, from, max_percent) || hi <= from {
        return from;
    }
    let (mut lo, mut hi) = (from, hi);
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        if within_limits(params, mid, max_percent) { lo = mid } else { hi = mid }
    }
    lo
}

/// The change for the identified machine.
pub fn recommend(id: &IdentifiedMachine, options: &IdentifiedTuneOptions) -> Change {
    let [a, b] = &id.axes;
    let (ka, kb) = (a.kv_per_s.value, b.kv_per_s.value);
    let limit = kv_limit_per_s(&options.params, ka.min(kb), options.max_overshoot_percent);
    let target = limit.max(ka).max(kb);
    let d = options.params.derived();
    let axis = |x: &crate::IdentifiedAxis| {
        let kv = x.kv_per_s.value;
        let e_b = x.breakaway_following_error_um.value.max(0.0);
        AxisChange {
            axis: x.axis.clone(),
            kv_per_s: kv,
            kv_after_per_s: target,
            raise_kv_percent: 100.0 * (target / kv - 1.0),
            friction_compensation_um: e_b,
            // 1/s · µm = µm/s; ·60/1000 → mm/min.
            friction_compensation_mm_per_min: kv * e_b * 0.06,
            friction_compensation_assumed_nm: kv * e_b * 1e-6
                / (d.k2_rad_per_n_m_s * d.kg_m_per_rad),
        }
    };
    let (slow, fast) = if ka <= kb { (a, b) } else { (b, a) };
    Change {
        axes: [axis(a), axis(b)],
        kv_limit_per_s: limit,
        lag_match_axis: slow.axis.clone(),
        lag_match_raise_percent: 100.0 * (fast.kv_per_s.value / slow.kv_per_s.value - 1.0),
    }
}

/// Simulates and analyses a machine on a test's path.
fn simulated(
    machine: &Machine,
    test: &Test,
    config: &AnalysisConfig,
) -> Result<(Test, Analysis), DiagnoseError> {
    let t = simulate(machine, &circular_test_of(test, 1))?;
    let a = ballbar_fit::analyse(&t, config).map_err(DiagnoseError::Fit)?;
    Ok((t, a))
}

/// The paper's (Kp, Kd) search for each axis with a stick, from its
/// identified Kp and static friction on the paper's drive.
fn paper_form(id: &IdentifiedMachine) -> Result<Vec<PaperForm>, DiagnoseError> {
    let params = DriveParameters::paper_table_1();
    let mut out = Vec::new();
    for x in id.axes.iter().filter(|x| x.sticks > 0) {
        let kv = x.kv_per_s.value;
        let e_b = x.breakaway_following_error_um.value.max(0.0);
        let opts = TuneOptions {
            friction: Friction { coulomb_nm: 0.0, static_nm: static_friction_nm(&params, kv, e_b) },
            current: Some(controller_for(&params, kv)),
            params: params.clone(),
            ..TuneOptions::default()
        };
        out.push(PaperForm { axis: x.axis.clone(), tuning: crate::tune(&opts)? });
    }
    Ok(out)
}

/// The identified model, simulated as each test was run, must give the
/// test's circularity within this share before its prediction after the
/// change is given, %.
pub const MODEL_CHECK_PERCENT: f64 = 20.0;

/// Tunes the identified machine: the change ([`recommend`]), each test
/// simulated on the model as it is and with the change, and the paper's
/// Kp/Kd form when `options.params` is the paper's Table 1.
///
/// # Errors
/// [`DiagnoseError::Simulation`] when the model is outside the simulator's
/// bounds or a test's path cannot be simulated; [`DiagnoseError::Fit`]
/// when a simulated test cannot be analysed; [`DiagnoseError::ModelMismatch`]
/// when the model does not reproduce a test's circularity within
/// [`MODEL_CHECK_PERCENT`]; the paper form's search errors.
pub fn tune_identified(
    id: &IdentifiedMachine,
    tests: &[(&Test, &Analysis)],
    options: &IdentifiedTuneOptions,
) -> Result<IdentifiedTuning, DiagnoseError> {
    let model = id.model(&options.params)?;
    let change = recommend(id, options);
    let changed = apply_change(&model, &change);
    let mut predictions = Vec::new();
    let mut predicted_tests = Vec::new();
    // Every test checked on the model before any change is simulated.
    let mut checked = Vec::new();
    for (test, analysis) in tests {
        let (_, before) = simulated(&model, test, &options.config)?;
        let measured_um = analysis.iso230_4.largest_circular_deviation_um();
        let simulated_um = before.iso230_4.largest_circular_deviation_um();
        let off = (simulated_um - measured_um).abs();
        if off.is_nan() || off > MODEL_CHECK_PERCENT / 100.0 * measured_um {
            return Err(DiagnoseError::ModelMismatch {
                feed_mm_per_min: test.programmed_feed_mm_per_min,
                simulated_um,
                measured_um,
                limit_percent: MODEL_CHECK_PERCENT,
            });
        }
        checked.push((measured_um, simulated_um));
    }
    for ((test, _), (measured_um, simulated_um)) in tests.iter().zip(checked) {
        let (after_test, after) = simulated(&changed, test, &options.config)?;
        predictions.push(Prediction {
            feed_mm_per_min: test.programmed_feed_mm_per_min,
            measured_circularity_um: measured_um,
            simulated_circularity_um: simulated_um,
            predicted_circularity_um: after.iso230_4.largest_circular_deviation_um(),
        });
        predicted_tests.push(after_test);
    }
    let paper_form = if options.params == DriveParameters::paper_table_1() {
        paper_form(id)?
    } else {
        Vec::new()
    };
    Ok(IdentifiedTuning {
        identified: id.clone(),
        options: options.clone(),
        change,
        predictions,
        paper_form,
        predicted_tests,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kv_limit_is_the_damping_that_overshoots_five_percent() {
        // A 1 ms controller on the paper's motor: nearly the continuous
        // loop K/(τₑs² + s + K), whose step overshoots 5 % at
        // ξ = −ln 0.05/√(π² + ln² 0.05), that is K = 1/(4ξ²τₑ).
        let params = ballbar_sim::modern_axis().params;
        let tau_s = crate::velocity_lag_ms_of(&params) * 1e-3;
        let l = 0.05f64.ln();
        let xi = -l / (std::f64::consts::PI.powi(2) + l * l).sqrt();
        let k = 1.0 / (4.0 * xi * xi * tau_s);
        let got = kv_limit_per_s(&params, 10.0, 5.0);
        assert!((got - k).abs() <= 0.02 * k, "limit {got} against {k}");
        assert!(within_limits(&params, 0.999 * got, 5.0));
        assert!(!within_limits(&params, 1.01 * got, 5.0));
        // Already beyond the limits: no raise.
        assert!((kv_limit_per_s(&params, 60.0, 5.0) - 60.0).abs() < 1e-12);
    }
}
