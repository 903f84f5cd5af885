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

/// What a parameter must be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Must {
    /// Finite and greater than zero.
    Positive,
    /// Finite and at least zero.
    NonNegative,
    /// Finite.
    Finite,
}

/// Checks named values, reporting the first that breaks the rule.
pub(crate) fn check(must: Must, values: &[(&'static str, f64)]) -> Result<(), SimError> {
    let (ok, expected): (fn(f64) -> bool, _) = match must {
        Must::Positive => (|v| v.is_finite() && v > 0.0, "a positive number"),
        Must::NonNegative => (|v| v.is_finite() && v >= 0.0, "a number ≥ 0"),
        Must::Finite => (|v| v.is_finite(), "a finite number"),
    };
    match values.iter().find(|(_, v)| !ok(*v)) {
        Some(&(name, value)) => Err(SimError::InvalidParameter { name, value, expected }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_names_the_first_bad_value() {
        assert!(check(Must::Positive, &[("a", 1.0), ("b", 2.0)]).is_ok());
        let e = check(Must::Positive, &[("a", 1.0), ("b", 0.0), ("c", -1.0)]).unwrap_err();
        assert!(matches!(e, SimError::InvalidParameter { name: "b", .. }), "{e}");
        assert!(check(Must::NonNegative, &[("a", 0.0)]).is_ok());
        assert!(check(Must::NonNegative, &[("a", f64::INFINITY)]).is_err());
        assert!(check(Must::Finite, &[("a", -5.0)]).is_ok());
        assert!(check(Must::Finite, &[("a", f64::NAN)]).is_err());
    }
}
