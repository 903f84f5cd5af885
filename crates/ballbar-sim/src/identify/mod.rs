//! One axis's feed drive identified from a single test's trace near its
//! reversals (`docs/identification.md`, "The trace fit"): the simulator's
//! own axis ([`ServoAxis`] with its [`crate::Friction`]) driven through each
//! reversal window at the test's feed and radius, its loop gain K, its
//! breakaway following error e_s and its lost motion at each reversal
//! found by least squares on the measured radial deviation.
//!
//! The window's geometric part that is not the drive's (centre, servo
//! mismatch, squareness and the slow terms) is an offset and a slope in the
//! angle per window, fitted jointly: for each trial drive they are the
//! linear least-squares solution (variable projection), so the optimiser
//! (argmin's Nelder–Mead: the stick's breakaway falls on controller samples,
//! which makes the cost a fine staircase no gradient method likes) sees the
//! drive's parameters only. The cyclic errors are the analysis's, given per
//! window. Standard errors: the Jacobian at the optimum (central
//! differences for the drive, exact for the offsets) with the residual
//! variance, `σ² (JᵀJ)⁻¹`.
//!
//! The trace sees the drive only through K, the velocity loop's τ and the
//! friction as a speed `K2·Kg·M` (`τ·v' = K·e − K2·Kg·M − v` at the
//! slide): τ, K2 and Kg are the base drive's, and the static friction in
//! N·m holds for them only.

mod extract;
mod solve;
mod window;

pub use extract::{reversal_angle_deg, reversal_windows};

use ballbar_data::Direction;
use serde::Serialize;
use thiserror::Error;

use crate::drive::ServoAxis;
use crate::machine::CyclicError;

/// Which axis of the test plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum PlaneAxis {
    /// The plane's first axis (X in XY): its reversals at 0° and 180°.
    A,
    /// The second (Y in XY): its reversals at 90° and 270°.
    B,
}

/// Which reversal of an axis: at its + end (0° for A, 90° for B) or its
/// − end; each has its own lost motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum ReversalEnd {
    /// The reversal at the axis's + end.
    Plus,
    /// The reversal at the axis's − end.
    Minus,
}

impl ReversalEnd {
    fn index(self) -> usize {
        match self {
            ReversalEnd::Plus => 0,
            ReversalEnd::Minus => 1,
        }
    }
}

/// The measured samples of one run around one reversal.
#[derive(Clone, Debug, PartialEq)]
pub struct ReversalWindow {
    /// The run.
    pub direction: Direction,
    /// θⱼ, the reversal's commanded angle, degrees.
    pub reversal_angle_deg: f64,
    /// The reversal's end.
    pub end: ReversalEnd,
    /// φ = d·(θ − θⱼ) of each sample, degrees, ascending.
    pub past_reversal_deg: Vec<f64>,
    /// The measured radial deviation at each sample, µm.
    pub measured_um: Vec<f64>,
    /// The cyclic errors of the A and B axes in this run (as the simulator
    /// applies them, at the axis position).
    pub cyclic: [Vec<CyclicError>; 2],
}

/// Where the search starts: the closed-form one-test estimates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DriveStart {
    /// K, 1/s.
    pub k_per_s: f64,
    /// e_s, µm.
    pub breakaway_error_um: f64,
    /// The lost motion at the + and − reversals, µm.
    pub lost_motion_um: [f64; 2],
}

/// One axis's reversal fit: the drive to start from, the test and its
/// windows.
#[derive(Clone, Debug)]
pub struct ReversalFitProblem {
    /// The assumed drive: its motor, velocity loop, controller period,
    /// encoder, DAC and Coulomb friction are kept; its Kp and static
    /// friction are what the fit sets.
    pub base: ServoAxis,
    /// The reversing axis.
    pub axis: PlaneAxis,
    /// The test radius, mm.
    pub radius_mm: f64,
    /// The feed, mm/min.
    pub feed_mm_per_min: f64,
    /// The other axis's lag behind its command, ms (the fit's servo lag).
    pub other_lag_ms: f64,
    /// The windows, at least one.
    pub windows: Vec<ReversalWindow>,
    /// The starting estimates.
    pub start: DriveStart,
}

/// A value with its standard error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FitValue {
    /// The value.
    pub value: f64,
    /// Its standard error.
    pub std_err: f64,
}

/// The correlation of two fitted parameters.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParameterCorrelation {
    /// One parameter's name.
    pub a: &'static str,
    /// The other's.
    pub b: &'static str,
    /// Their correlation, −1 to 1.
    pub value: f64,
}

/// One axis's drive fitted to its reversal windows.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReversalFit {
    /// K, the position-loop gain, 1/s.
    pub k_per_s: FitValue,
    /// e_s = K2·Kg·M_s/K, the following error at which the axis breaks
    /// away, µm.
    pub breakaway_error_um: FitValue,
    /// K2·Kg·M_s, the static friction as the slide speed it costs the
    /// velocity loop, mm/s: what the trace identifies of it.
    pub static_friction_speed_mm_per_s: FitValue,
    /// M_s for the base drive's K2 and Kg, N·m.
    pub static_friction_nm: FitValue,
    /// The lost motion at the + and − reversals, µm (none where no window
    /// of that reversal was given).
    pub lost_motion_um: [Option<FitValue>; 2],
    /// The correlations of the fitted drive parameters (`k`,
    /// `breakaway_error`, `lost_motion_plus`, `lost_motion_minus`).
    pub correlations: Vec<ParameterCorrelation>,
    /// RMS of the residual over the windows, µm.
    pub residual_rms_um: f64,
    /// Samples fitted.
    pub samples: usize,
    /// Evaluations of the model.
    pub evaluations: u64,
}

/// Why an axis's reversal fit failed.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ReversalFitError {
    /// No window, or too few samples for the parameters.
    #[error("{samples} samples in the reversal windows, fewer than the {needed} the fit needs")]
    TooFewSamples {
        /// Samples given.
        samples: usize,
        /// Samples needed.
        needed: usize,
    },
    /// A starting value or setting is not finite or not positive.
    #[error("the reversal fit's {name} {value} is not a positive finite number")]
    BadStart {
        /// The value's name.
        name: &'static str,
        /// The value.
        value: f64,
    },
    /// The optimiser failed.
    #[error("the reversal fit's optimiser failed: {0}")]
    Optimiser(String),
    /// The fitted parameters' covariance is singular: the windows do not
    /// separate them.
    #[error("the reversal windows do not separate the drive's parameters (singular normal matrix)")]
    Singular,
}

/// Fits one axis's K, e_s and lost motion to its reversal windows.
///
/// # Errors
/// [`ReversalFitError`]: too few samples, a bad start, the optimiser's
/// failure, or parameters the windows do not separate.
pub fn fit_reversals(problem: &ReversalFitProblem) -> Result<ReversalFit, ReversalFitError> {
    solve::fit(problem)
}

#[cfg(test)]
mod tests;
