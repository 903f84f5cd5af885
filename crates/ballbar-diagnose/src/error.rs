//! The errors of the diagnostics engine.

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
    /// A tolerance or tuning option is out of range.
    #[error("{name} = {value} is invalid: expected {expected}")]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },
    /// The simulator refused the drive or test.
    #[error("simulation: {0}")]
    Simulation(#[from] ballbar_sim::SimError),
    /// No candidate setting meets the limits.
    #[error(
        "no controller setting on the grid meets the limits (overshoot ≤ {max_overshoot_percent} %, crossings ≤ {max_crossings})"
    )]
    NoAcceptableSetting {
        /// The overshoot limit, %.
        max_overshoot_percent: f64,
        /// The crossings limit.
        max_crossings: usize,
    },
}
