//! The errors of the diagnostics engine.

use ballbar_sim::Num;
use thiserror::Error;

/// What went wrong.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum DiagnoseError {
    /// A tolerance file could not be read as JSON of [`crate::Tolerances`].
    #[error("tolerances: {message} (line {line}, column {column})")]
    Tolerances {
        /// What is wrong.
        message: String,
        /// Line in the tolerance text, 1-based.
        line: usize,
        /// Column, 1-based.
        column: usize,
    },
    /// A drive file could not be read as JSON of [`crate::TuneOptions`]
    /// (unknown keys are refused at every level).
    #[error("drive file: {message} (line {line}, column {column})")]
    DriveFile {
        /// What is wrong.
        message: String,
        /// Line in the drive text, 1-based.
        line: usize,
        /// Column, 1-based.
        column: usize,
    },
    /// A tolerance or tuning option is out of range.
    #[error("{name} = {} is invalid: expected {expected}", Num(*.value))]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },
    /// A drive or tuning parameter is outside its physical bounds: names
    /// the field as the drive file does (`params.amplifier_gain`), its value
    /// and the allowed range with units.
    #[error(transparent)]
    OutOfRange(#[from] ballbar_sim::OutOfRange),
    /// The feed is faster than the drive can move the slide.
    #[error(
        "feed_mm_per_min {} mm/min is more than the drive's top speed, {top_speed_mm_per_min:.0} mm/min (K1·U_max·Kg at the DAC's largest output, less Coulomb friction)",
        Num(*.feed_mm_per_min)
    )]
    FeedAboveTopSpeed {
        /// The feed asked for, mm/min.
        feed_mm_per_min: f64,
        /// The drive's top speed, mm/min.
        top_speed_mm_per_min: f64,
    },
    /// A friction torque the drive can never overcome.
    #[error(
        "{name} {} N·m is more than the drive's largest torque, {max_torque_nm:.2} N·m (K1·U_max/K2): the slide could never move",
        Num(*.torque_nm)
    )]
    FrictionAboveTorque {
        /// The friction field (`friction.static_nm`).
        name: &'static str,
        /// Its torque, N·m.
        torque_nm: f64,
        /// The drive's largest torque, N·m.
        max_torque_nm: f64,
    },
    /// The criterion arc's lead-in is too short to reach the feed.
    #[error(
        "feed_mm_per_min {} mm/min cannot be reached within the criterion arc's {lead_in_deg}° lead-in at radius_mm {} and {} mm/s² (at most {max_feed_mm_per_min:.0} mm/min)",
        Num(*.feed_mm_per_min), Num(*.radius_mm), Num(*.acceleration_mm_per_s2)
    )]
    LeadInTooShort {
        /// The feed, mm/min.
        feed_mm_per_min: f64,
        /// The test radius, mm.
        radius_mm: f64,
        /// The lead-in, degrees.
        lead_in_deg: f64,
        /// The arc's acceleration, mm/s².
        acceleration_mm_per_s2: f64,
        /// The fastest feed the lead-in reaches, mm/min.
        max_feed_mm_per_min: f64,
    },
    /// The search would simulate more than its budget.
    #[error(
        "the search would simulate up to {sub_steps:.3e} sub-steps ({settings} settings × {sub_steps_per_setting:.3e} each), more than the limit of {}: use fewer grid values, a faster feed, a smaller radius or a longer sampling period",
        Num(*.limit as f64)
    )]
    TooMuchWork {
        /// Settings the search would evaluate.
        settings: usize,
        /// Sub-steps of the three simulations of one setting.
        sub_steps_per_setting: f64,
        /// The total, at most.
        sub_steps: f64,
        /// The limit ([`crate::tune::bounds::MAX_SEARCH_SUB_STEPS`]).
        limit: u64,
    },
    /// The simulator refused the drive or test.
    #[error("simulation: {0}")]
    Simulation(#[from] ballbar_sim::SimError),
    /// A simulated test could not be analysed.
    #[error("the simulated test: {0}")]
    Fit(ballbar_fit::FitError),
    /// No candidate setting meets the limits.
    #[error(
        "no controller setting on the grid meets the limits (overshoot ≤ {max_overshoot_percent} %, crossings ≤ {max_crossings}): {evaluated} evaluated, {unstable} of them unstable"
    )]
    NoAcceptableSetting {
        /// The overshoot limit, %.
        max_overshoot_percent: f64,
        /// The crossings limit.
        max_crossings: usize,
        /// Settings evaluated (the current, the paper's and the grid).
        evaluated: usize,
        /// Of them, settings whose loop is unstable.
        unstable: usize,
    },
    /// The identified model does not reproduce a test: no change is
    /// predicted from it.
    #[error(
        "the identified drive does not reproduce the test at {feed_mm_per_min:.0} mm/min (simulated circularity {simulated_um:.2} µm against the measured {measured_um:.2} µm, more than {limit_percent} % apart): no change is recommended from it (give the machine's motor, screw and velocity loop with --drive, or test at other feeds)"
    )]
    ModelMismatch {
        /// The test's feed, mm/min.
        feed_mm_per_min: f64,
        /// The model's circularity as the test was run, µm.
        simulated_um: f64,
        /// The test's, µm.
        measured_um: f64,
        /// The limit ([`crate::tune_identified::MODEL_CHECK_PERCENT`]), %.
        limit_percent: f64,
    },
}
