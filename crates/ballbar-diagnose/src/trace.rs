//! The feed drive identified from one test (`docs/identification.md`,
//! "The trace fit"): each axis whose reversals stick has the simulator's
//! drive fitted to the trace around them (`ballbar_sim::identify`), its
//! loop gain K, breakaway following error and lost motion; an axis that
//! does not stick takes its K from the other's and the fit's servo
//! mismatch Δt = T_A − T_B.
//!
//! The search starts from what the analysis gives in closed form: the
//! stick's height plus the lost motion for the breakaway error, the fitted
//! backlash for the lost motion, the base drive's loop gain for K; the
//! cyclic errors and the servo lag are the analysis's, the rest of the
//! geometry an offset and a slope per window.

use ballbar_data::{Direction, Test};
use ballbar_fit::{Analysis, Axis, CyclicValues, End, SpikeShape};
use ballbar_sim::identify::{
    DriveStart, ParameterCorrelation, PlaneAxis, ReversalFitProblem, fit_reversals,
    reversal_windows,
};
use ballbar_sim::{Controller, CyclicError, Friction, ServoAxis};
use serde::Serialize;

use crate::identify::{Estimate, IdentifyError};
use crate::{DiagnoseError, SIGNIFICANCE, TuneOptions, tune_options_for};

/// The window's start before each reversal, degrees.
const BEFORE_DEG: f64 = 4.0;
/// How far past the breakaway the window goes, degrees: the recovery of
/// the slowest loop the bounds allow is over by then.
const AFTER_BREAKAWAY_DEG: f64 = 4.0;

/// See [`TestIdentification::fitted_lags_agree`].
pub const LAGS_AGREE_SIGMAS: f64 = 3.0;
/// See [`TestIdentification::fitted_lags_agree`].
pub const LAGS_AGREE_SHARE: f64 = 0.10;

/// What the one-test identification assumes.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct TraceOptions {
    /// The assumed drive (motor, velocity loop, controller period,
    /// encoder, DAC, Coulomb friction): the trace identifies K and the
    /// friction as a speed; in N·m the friction holds for this motor.
    pub drive: TuneOptions,
}

/// How an axis's loop gain was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum KvSource {
    /// The drive fitted to the trace around the axis's sticking reversals.
    ReversalFit,
    /// The other axis's fitted lag and the servo mismatch.
    ServoMismatch,
}

/// One axis's drive from one test.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TraceAxis {
    /// The axis's name (X, Y, Z).
    pub axis: String,
    /// How Kv was found.
    pub kv_source: KvSource,
    /// The position-loop gain Kv = K, 1/s.
    pub kv_per_s: Estimate,
    /// The following error at which the axis breaks away,
    /// e_s = K2·Kg·M_s/K, µm (reversal fit only).
    pub breakaway_following_error_um: Option<Estimate>,
    /// The static friction as the slide speed it costs the velocity loop,
    /// K2·Kg·M_s, mm/s: what the trace identifies of it.
    pub static_friction_speed_mm_per_s: Option<Estimate>,
    /// M_s for the assumed drive's K2 and Kg, N·m.
    pub static_friction_nm: Option<Estimate>,
    /// The lost motion at the + and − reversals, µm (the reversal fit's,
    /// else the analysis's backlash).
    pub lost_motion_um: [Option<Estimate>; 2],
    /// The correlations of the fitted parameters.
    pub correlations: Vec<ParameterCorrelation>,
    /// The reversal windows fitted, and their samples.
    pub windows: usize,
    /// Samples in the windows.
    pub samples: usize,
    /// RMS of the windows' residual, µm.
    pub residual_rms_um: Option<f64>,
}

/// The drive identified from one test.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TestIdentification {
    /// The plane.
    pub plane: &'static str,
    /// The test radius, mm.
    pub radius_mm: f64,
    /// The programmed feed, mm/min.
    pub feed_mm_per_min: f64,
    /// The fitted servo mismatch Δt = T_A − T_B, ms.
    pub servo_mismatch_ms: Estimate,
    /// 1/K_A − 1/K_B from two reversal fits, ms, to compare with Δt
    /// (none when one axis took its K from Δt).
    pub fitted_lag_difference_ms: Option<Estimate>,
    /// Whether that difference matches Δt, within [`LAGS_AGREE_SIGMAS`]
    /// combined standard errors or [`LAGS_AGREE_SHARE`] of the mean lag:
    /// when not, the assumed drive does not reproduce the machine's
    /// reversals and the Kv are not reliable.
    pub fitted_lags_agree: Option<bool>,
    /// The A and B axes.
    pub axes: [TraceAxis; 2],
}

impl TestIdentification {
    /// The tuning options of `base` with the axis named `axis`'s loop gain
    /// (Kp = Kv/(K1·Kc·Ke), [`tune_options_for`]) and, where the trace
    /// identified it, its static friction (Coulomb friction kept below
    /// it); `None` when no axis has that name.
    ///
    /// # Errors
    /// [`DiagnoseError`] when the Kp or the friction is out of bounds.
    pub fn tune_options(
        &self,
        base: &TuneOptions,
        axis: &str,
    ) -> Option<Result<TuneOptions, DiagnoseError>> {
        let a = self.axes.iter().find(|a| a.axis == axis)?;
        Some(tune_options_for(base, a.kv_per_s.value).and_then(|mut o| {
            if let Some(ms) = a.static_friction_nm {
                let s = ms.value.max(0.0);
                o.friction = Friction { coulomb_nm: base.friction.coulomb_nm.min(s), static_nm: s };
                o.validate()?;
            }
            Ok(o)
        }))
    }
}

fn plane_axis(axis: Axis) -> PlaneAxis {
    match axis {
        Axis::A => PlaneAxis::A,
        Axis::B => PlaneAxis::B,
    }
}

/// The analysis's cyclic error of each axis in a run, as the simulator
/// applies it.
fn cyclic_of(analysis: &Analysis, dir: Direction) -> [Vec<CyclicError>; 2] {
    let e = &analysis.fit.errors;
    let one = |pitch: Option<f64>, c: &Option<CyclicValues>| match (pitch, c) {
        (Some(pitch_mm), Some(c)) if pitch_mm > 0.0 => {
            vec![CyclicError { pitch_mm, amplitude_um: c.amplitude_um, phase_deg: c.phase_deg }]
        }
        _ => Vec::new(),
    };
    match dir {
        Direction::Ccw => {
            [one(e.cyclic_pitch_a_mm, &e.cyclic_a_fwd), one(e.cyclic_pitch_b_mm, &e.cyclic_b_fwd)]
        }
        Direction::Cw => {
            [one(e.cyclic_pitch_a_mm, &e.cyclic_a_rev), one(e.cyclic_pitch_b_mm, &e.cyclic_b_rev)]
        }
    }
}

/// The base drive as the fit's starting axis: its controller (or the
/// paper's uncompensated one) and Coulomb friction.
fn base_axis(base: &TuneOptions) -> ServoAxis {
    ServoAxis {
        params: base.params.clone(),
        controller: base.current.unwrap_or_else(|| Controller::paper_uncompensated(&base.params)),
        friction: Friction { coulomb_nm: base.friction.coulomb_nm, static_nm: 0.0 },
        load_force_n: 0.0,
    }
}

/// The analysis's lost motion at each reversal of `axis`, µm, with σ.
fn fitted_lost_motion(analysis: &Analysis, axis: Axis) -> [Option<Estimate>; 2] {
    let (e, s) = (&analysis.fit.errors, &analysis.fit.errors_std_err);
    End::ALL.map(|end| {
        e.backlash_um(axis, end)
            .map(|v| Estimate { value: v, std_err: s.backlash_um(axis, end).unwrap_or(0.0) })
    })
}

/// An axis's drive fitted to its sticking reversals, or `None` when none
/// sticks clear of its noise.
fn fit_axis(
    test: &Test,
    analysis: &Analysis,
    axis: Axis,
    base: &ServoAxis,
) -> Result<Option<TraceAxis>, IdentifyError> {
    let name = [&test.plane.a_axis_name, &test.plane.b_axis_name][axis.index()].clone();
    let SpikeShape::Stick { breakaway_deg } = analysis.fit.spike_shape[axis.index()] else {
        return Ok(None);
    };
    let (e, s) = (&analysis.fit.errors, &analysis.fit.errors_std_err);
    let mut heights = Vec::new();
    for end in End::ALL {
        let (Some(h), Some(hs)) =
            (e.reversal_spikes_um(axis, end), s.reversal_spikes_um(axis, end))
        else {
            continue;
        };
        if h > SIGNIFICANCE * hs {
            heights.push(h + e.backlash_um(axis, end).unwrap_or(0.0).max(0.0));
        }
    }
    if heights.is_empty() {
        return Ok(None);
    }
    let lost = fitted_lost_motion(analysis, axis).map(|b| b.map_or(0.0, |b| b.value.max(0.0)));
    let omega = test.programmed_feed_mm_per_min / 60.0 / test.test_radius_mm;
    let windows = reversal_windows(
        test,
        plane_axis(axis),
        -BEFORE_DEG,
        breakaway_deg + AFTER_BREAKAWAY_DEG,
        |d| cyclic_of(analysis, d),
    );
    let k0 = base.params.closed_loop(base.controller.kp).k_per_s;
    let problem = ReversalFitProblem {
        base: base.clone(),
        axis: plane_axis(axis),
        radius_mm: test.test_radius_mm,
        feed_mm_per_min: test.programmed_feed_mm_per_min,
        other_lag_ms: analysis.fit.lag_deg.to_radians() / omega * 1e3,
        windows,
        start: DriveStart {
            k_per_s: k0,
            breakaway_error_um: heights.iter().sum::<f64>() / heights.len() as f64,
            lost_motion_um: lost,
        },
    };
    let n_windows = problem.windows.len();
    let fit = fit_reversals(&problem)
        .map_err(|err| IdentifyError::TraceFit { axis: name.clone(), message: err.to_string() })?;
    let est = |v: ballbar_sim::identify::FitValue| Estimate { value: v.value, std_err: v.std_err };
    Ok(Some(TraceAxis {
        axis: name,
        kv_source: KvSource::ReversalFit,
        kv_per_s: est(fit.k_per_s),
        breakaway_following_error_um: Some(est(fit.breakaway_error_um)),
        static_friction_speed_mm_per_s: Some(est(fit.static_friction_speed_mm_per_s)),
        static_friction_nm: Some(est(fit.static_friction_nm)),
        lost_motion_um: fit.lost_motion_um.map(|b| b.map(est)),
        correlations: fit.correlations,
        windows: n_windows,
        samples: fit.samples,
        residual_rms_um: Some(fit.residual_rms_um),
    }))
}

/// The lag 1/K with its σ, ms.
fn lag_ms(kv: &Estimate) -> Estimate {
    Estimate { value: 1e3 / kv.value, std_err: 1e3 * kv.std_err / (kv.value * kv.value) }
}

/// An axis that does not stick: its K from the other's lag and Δt.
fn from_mismatch(
    name: String,
    lag: Estimate,
    lost: [Option<Estimate>; 2],
) -> Result<TraceAxis, IdentifyError> {
    if lag.value.is_nan() || lag.value <= 0.0 {
        return Err(IdentifyError::NoPositiveLag { axis: name, lag_ms: lag.value });
    }
    Ok(TraceAxis {
        axis: name,
        kv_source: KvSource::ServoMismatch,
        kv_per_s: Estimate {
            value: 1e3 / lag.value,
            std_err: 1e3 * lag.std_err / (lag.value * lag.value),
        },
        breakaway_following_error_um: None,
        static_friction_speed_mm_per_s: None,
        static_friction_nm: None,
        lost_motion_um: lost,
        correlations: Vec::new(),
        windows: 0,
        samples: 0,
        residual_rms_um: None,
    })
}

/// Identifies each axis's drive from one test and its analysis: the
/// reversal fit on each axis that sticks, the servo mismatch for an axis
/// that does not.
///
/// # Errors
/// [`IdentifyError::NotFitted`] without a servo mismatch,
/// [`IdentifyError::NoStick`] when neither axis sticks (one test then
/// gives only Δt), [`IdentifyError::TraceFit`] when a fit fails and
/// [`IdentifyError::NoPositiveLag`] when Δt leaves the other axis no lag.
pub fn identify_test(
    test: &Test,
    analysis: &Analysis,
    options: &TraceOptions,
) -> Result<TestIdentification, IdentifyError> {
    let (e, s) = (&analysis.fit.errors, &analysis.fit.errors_std_err);
    let dt = Estimate {
        value: e
            .servo_mismatch_ms
            .ok_or(IdentifyError::NotFitted { what: "servo mismatch", index: 1 })?,
        std_err: s.servo_mismatch_ms.unwrap_or(0.0),
    };
    let base = base_axis(&options.drive);
    // An axis whose windows do not separate its drive takes its K from the
    // other's and Δt, as one that does not stick; both failing is an error.
    let fits = match (
        fit_axis(test, analysis, Axis::A, &base),
        fit_axis(test, analysis, Axis::B, &base),
    ) {
        (Ok(a), Ok(b)) => [a, b],
        (Ok(Some(a)), Err(_)) => [Some(a), None],
        (Err(_), Ok(Some(b))) => [None, Some(b)],
        (Err(e), _) | (_, Err(e)) => return Err(e),
    };
    let names = [test.plane.a_axis_name.clone(), test.plane.b_axis_name.clone()];
    let comb = |a: Estimate, sign: f64| Estimate {
        value: a.value + sign * dt.value,
        std_err: a.std_err.hypot(dt.std_err),
    };
    let [fa, fb] = fits;
    let (axes, diff) = match (fa, fb) {
        (Some(a), Some(b)) => {
            let (ta, tb) = (lag_ms(&a.kv_per_s), lag_ms(&b.kv_per_s));
            let d = Estimate { value: ta.value - tb.value, std_err: ta.std_err.hypot(tb.std_err) };
            ([a, b], Some(d))
        }
        (Some(a), None) => {
            let lost = fitted_lost_motion(analysis, Axis::B);
            // T_B = T_A − Δt.
            let b = from_mismatch(names[1].clone(), comb(lag_ms(&a.kv_per_s), -1.0), lost)?;
            ([a, b], None)
        }
        (None, Some(b)) => {
            let lost = fitted_lost_motion(analysis, Axis::A);
            let a = from_mismatch(names[0].clone(), comb(lag_ms(&b.kv_per_s), 1.0), lost)?;
            ([a, b], None)
        }
        (None, None) => return Err(IdentifyError::NoStick { servo_mismatch_ms: dt.value }),
    };
    let agree = diff.map(|d| {
        let mean_lag_ms = 0.5 * axes.iter().map(|a| 1e3 / a.kv_per_s.value).sum::<f64>();
        let gap = (d.value - dt.value).abs();
        gap <= LAGS_AGREE_SIGMAS * d.std_err.hypot(dt.std_err)
            || gap <= LAGS_AGREE_SHARE * mean_lag_ms
    });
    Ok(TestIdentification {
        fitted_lags_agree: agree,
        plane: test.plane.test_plane.as_str(),
        radius_mm: test.test_radius_mm,
        feed_mm_per_min: test.programmed_feed_mm_per_min,
        servo_mismatch_ms: dt,
        fitted_lag_difference_ms: diff,
        axes,
    })
}
