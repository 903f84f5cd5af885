//! Simulation-backed servo tuning: the paper's trial and error, automated.
//!
//! For each (Kp, Kd) on a grid the axis is simulated three ways (all with
//! `ballbar-sim`'s model of the paper's drive):
//!
//! 1. a 0.1 mm position step without friction: the overshoot (%) and the number of times the
//!    position crosses its final value (oscillation), and whether it settles
//!    at all (stability);
//! 2. the paper's movement cycle (Fig. 9): the reversal lag, ms;
//! 3. a circular test arc through the axis's reversal (the criterion): the
//!    spike height, the largest radial deviation in the 20° after the
//!    reversal above the mean of the 20° before it, µm.
//!
//! A setting is acceptable when it settles within the step's duration with
//! at most `max_overshoot_percent` and `max_crossings`. The best setting is
//! the acceptable one with the smallest spike. The default grid (Kp 2.5 to
//! 60 in steps of 2.5, Kd 0 to 0.3 in steps of 0.025) contains the paper's
//! Kp = 25, Kd = 0.1, and the paper's setting is always evaluated too, so
//! the best is never worse than it when it is acceptable.

use ballbar_data::Direction;
use ballbar_sim::{
    CircularTest, Controller, DriveParameters, Friction, Machine, MovementCycle, ServoAxis,
    movement_cycle, simulate, step_response,
};
use serde::{Deserialize, Serialize};

use crate::error::DiagnoseError;

/// What to tune and within which limits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TuneOptions {
    /// The drive (default: the paper's Table 1).
    pub params: DriveParameters,
    /// The axis's friction (default: the paper's X axis, static 2.2 N·m,
    /// Coulomb 0.02 N·m, which gives its Fig. 2 spikes).
    pub friction: Friction,
    /// The current controller, the "before" (default: P only, Kp for
    /// ξ = 0.707, as the paper's uncompensated drive).
    pub current: Option<Controller>,
    /// Kp values tried.
    pub kp_grid: Vec<f64>,
    /// Kd values tried.
    pub kd_grid: Vec<f64>,
    /// Largest step overshoot accepted, % (default 30: the paper's
    /// Kp = 25, Kd = 0.1 overshoots 28.6 %).
    pub max_overshoot_percent: f64,
    /// Largest number of crossings of the final value in the step
    /// response (default 6; the paper's setting makes 5, P-only Kp = 25
    /// makes 27).
    pub max_crossings: usize,
    /// Test radius of the criterion's arc, mm (default 100).
    pub radius_mm: f64,
    /// Feed of the criterion's arc and the movement cycle, mm/min
    /// (default 1000).
    pub feed_mm_per_min: f64,
}

impl Default for TuneOptions {
    fn default() -> TuneOptions {
        TuneOptions {
            params: DriveParameters::paper_table_1(),
            friction: Friction { coulomb_nm: 0.02, static_nm: 2.2 },
            current: None,
            kp_grid: (1..=24).map(|k| 2.5 * k as f64).collect(),
            kd_grid: (0..=12).map(|k| 0.025 * k as f64).collect(),
            max_overshoot_percent: 30.0,
            max_crossings: 6,
            radius_mm: 100.0,
            feed_mm_per_min: 1000.0,
        }
    }
}

/// One evaluated controller setting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Setting {
    /// Proportional gain.
    pub kp: f64,
    /// Derivative gain.
    pub kd: f64,
    /// Reversal lag in the movement cycle, ms.
    pub reversal_lag_ms: f64,
    /// Spike height in the circular test, µm (the criterion).
    pub spike_um: f64,
    /// Step overshoot, %.
    pub overshoot_percent: f64,
    /// Crossings of the final value in the step response.
    pub crossings: usize,
    /// True when the step settles within 2 % before its end.
    pub stable: bool,
    /// True when stable and within the overshoot and crossing limits.
    pub acceptable: bool,
}

/// The result of a tuning search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tuning {
    /// The current controller.
    pub before: Setting,
    /// The paper's Kp = 25, Kd = 0.1.
    pub paper: Setting,
    /// The acceptable setting with the smallest spike.
    pub best: Setting,
    /// Settings evaluated.
    pub evaluated: usize,
    /// Settings found acceptable.
    pub acceptable: usize,
    /// The overshoot limit used, %.
    pub max_overshoot_percent: f64,
    /// The crossings limit used.
    pub max_crossings: usize,
}

/// Evaluates one controller on the drive.
///
/// # Errors
/// [`DiagnoseError::Simulation`] when the simulator refuses the values.
pub fn evaluate(opts: &TuneOptions, controller: Controller) -> Result<Setting, DiagnoseError> {
    evaluate_if(opts, controller, true)
}

/// As [`evaluate`]; the slower simulations run only for stable settings,
/// and for unacceptable ones only when `always`.
fn evaluate_if(
    opts: &TuneOptions,
    controller: Controller,
    always: bool,
) -> Result<Setting, DiagnoseError> {
    let axis = ServoAxis {
        params: opts.params.clone(),
        controller,
        friction: opts.friction,
        load_force_n: 0.0,
    };
    const STEP_S: f64 = 1.0;
    // The step is judged without friction: static friction would hold the
    // slide short of its target and hide the loop's own damping.
    let frictionless = ServoAxis { friction: Friction::default(), ..axis.clone() };
    let step = step_response(&frictionless, 0.1, STEP_S, 1e-4)?;
    let stable = step.settling_time_s < 0.9 * STEP_S
        && step.position_mm.iter().all(|p| p.is_finite() && p.abs() < 1.0);
    let acceptable = stable
        && step.overshoot_percent <= opts.max_overshoot_percent
        && step.crossings <= opts.max_crossings;
    let (reversal_lag_ms, spike_um) = if stable && (acceptable || always) {
        let cycle = movement_cycle(
            &axis,
            &MovementCycle { feed_mm_per_min: opts.feed_mm_per_min, ..MovementCycle::default() },
        )?;
        (cycle.reversal_lag_ms, spike_um(&axis, opts)?)
    } else {
        (f64::INFINITY, f64::INFINITY)
    };
    Ok(Setting {
        kp: controller.kp,
        kd: controller.kd,
        reversal_lag_ms,
        spike_um,
        overshoot_percent: step.overshoot_percent,
        crossings: step.crossings,
        stable,
        acceptable,
    })
}

/// The spike after the A axis's reversal at 0° in a CCW arc from −30° to
/// 30°, both axes driven by `axis`, no other error, no noise.
fn spike_um(axis: &ServoAxis, opts: &TuneOptions) -> Result<f64, DiagnoseError> {
    let machine = Machine::servo(axis.clone());
    let mut test = CircularTest {
        radius_mm: opts.radius_mm,
        feed_mm_per_min: opts.feed_mm_per_min,
        start_angle_deg: -30.0,
        end_angle_deg: 30.0,
        overshoot_angle_deg: 30.0,
        directions: vec![Direction::Ccw],
        step_s: axis.params.sampling_period_s.min(1e-3),
        ..CircularTest::default()
    };
    test.sample_rate_hz = 4.0 * test.renishaw_rate_hz();
    let t = simulate(&machine, &test)?;
    let arc = t.arc();
    let samples = t.runs.first().map(|r| r.data_arc(arc)).unwrap_or_default();
    let rel = |a: f64| (a + 180.0).rem_euclid(360.0) - 180.0;
    let before: Vec<f64> = samples
        .iter()
        .filter(|s| (-25.0..=-5.0).contains(&rel(s.angle_deg)))
        .map(|s| s.deviation_um)
        .collect();
    let base = before.iter().sum::<f64>() / before.len().max(1) as f64;
    let peak = samples
        .iter()
        .filter(|s| (0.0..=20.0).contains(&rel(s.angle_deg)))
        .map(|s| s.deviation_um)
        .fold(f64::MIN, f64::max);
    Ok(peak - base)
}

/// Searches the grid for the acceptable setting with the smallest spike.
///
/// # Errors
/// [`DiagnoseError::InvalidOption`] for an empty grid or bad limits,
/// [`DiagnoseError::NoAcceptableSetting`], or a simulation error.
pub fn tune(opts: &TuneOptions) -> Result<Tuning, DiagnoseError> {
    if opts.kp_grid.is_empty() || opts.kd_grid.is_empty() {
        return Err(DiagnoseError::InvalidOption {
            name: "kp_grid",
            value: 0.0,
            expected: "at least one Kp and one Kd",
        });
    }
    if let Some(&bad) =
        opts.kp_grid.iter().chain(&opts.kd_grid).find(|v| !(v.is_finite() && **v >= 0.0))
    {
        return Err(DiagnoseError::InvalidOption {
            name: "kp_grid",
            value: bad,
            expected: "finite gains ≥ 0",
        });
    }
    if !(opts.max_overshoot_percent.is_finite() && opts.max_overshoot_percent >= 0.0) {
        return Err(DiagnoseError::InvalidOption {
            name: "max_overshoot_percent",
            value: opts.max_overshoot_percent,
            expected: "a percentage ≥ 0",
        });
    }
    let current = opts.current.unwrap_or_else(|| Controller::paper_uncompensated(&opts.params));
    let before = evaluate(opts, current)?;
    let paper = evaluate(opts, Controller::PAPER_COMPENSATED)?;
    let mut best: Option<Setting> = paper.acceptable.then(|| paper.clone());
    let (mut evaluated, mut acceptable) = (2, usize::from(paper.acceptable));
    for &kp in &opts.kp_grid {
        for &kd in &opts.kd_grid {
            let s = evaluate_if(opts, Controller { kp, kd }, false)?;
            evaluated += 1;
            if !s.acceptable {
                continue;
            }
            acceptable += 1;
            if best.as_ref().is_none_or(|b| s.spike_um < b.spike_um) {
                best = Some(s);
            }
        }
    }
    let best = best.ok_or(DiagnoseError::NoAcceptableSetting {
        max_overshoot_percent: opts.max_overshoot_percent,
        max_crossings: opts.max_crossings,
    })?;
    Ok(Tuning {
        before,
        paper,
        best,
        evaluated,
        acceptable,
        max_overshoot_percent: opts.max_overshoot_percent,
        max_crossings: opts.max_crossings,
    })
}
