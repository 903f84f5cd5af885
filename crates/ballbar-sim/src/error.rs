//! Errors of the simulator: bad parameters, with the name and value.

/// What is wrong with a simulation request.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A parameter is out of its range.
    #[error("{name} = {value} is not valid (expected {expected})")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it should be.
        expected: &'static str,
    },
    /// No scenario has this name.
    #[error("unknown scenario '{name}' (see `ballbar simulate --list`)")]
    UnknownScenario {
        /// The name asked for.
        name: String,
    },
    /// The simulated test could not be assembled as a `Test`.
    #[error("the simulated test is not valid: {message}")]
    Assembly {
        /// The data layer's message.
        message: String,
    },
}
