//! Errors of the simulator: bad parameters with their name, value and
//! allowed range; simulations too long to run; runs that diverged.

use std::fmt;

use crate::drive::Instability;

/// What is wrong with a simulation request.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A parameter is out of its range.
    #[error("{name} = {} is not valid (expected {expected})", Num(*.value))]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it should be.
        expected: &'static str,
    },
    /// A parameter is outside its physical bounds ([`Bound`]).
    #[error(transparent)]
    OutOfRange(#[from] OutOfRange),
    /// A simulation would take more sub-steps (or keep more records) than
    /// the limit, so it is refused before anything is allocated.
    #[error(
        "the {what} would take {} sub-steps ({} s simulated in steps of {} s), more than the limit of {limit}",
        Sig(*.sub_steps), Sig(*.duration_s), Sig(*.step_s)
    )]
    TooLong {
        /// The simulation (`movement cycle`, `step response`, `circular test run`).
        what: &'static str,
        /// Sub-steps it would take.
        sub_steps: f64,
        /// Simulated time, s.
        duration_s: f64,
        /// The sub-step, s.
        step_s: f64,
        /// The limit it exceeds ([`crate::limits`]).
        limit: u64,
    },
    /// A circular test would take more bar samples per run than the limit.
    #[error(
        "the circular test would take {} samples per run, more than the limit of {limit}",
        Sig(*.samples)
    )]
    TooManySamples {
        /// Samples per run it would take.
        samples: f64,
        /// The limit ([`crate::limits::MAX_SAMPLES_PER_RUN`]).
        limit: u64,
    },
    /// The simulated state diverged: the run was ended.
    #[error("the {what} diverged: {instability}")]
    Diverged {
        /// The simulation that diverged.
        what: &'static str,
        /// How.
        instability: Instability,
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

/// The physical range of a parameter: `min < x ≤ max` or `min ≤ x ≤ max`,
/// with the quantity's symbol and unit for messages and documentation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    /// The symbol in messages (`Ka`, `T`).
    pub symbol: &'static str,
    /// The unit, empty for a pure number.
    pub unit: &'static str,
    /// The lower end.
    pub min: f64,
    /// True when `min` itself is allowed.
    pub min_inclusive: bool,
    /// The upper end, always allowed.
    pub max: f64,
}

impl Bound {
    /// `min ≤ x ≤ max`.
    pub const fn closed(symbol: &'static str, unit: &'static str, min: f64, max: f64) -> Bound {
        Bound { symbol, unit, min, min_inclusive: true, max }
    }

    /// `min < x ≤ max`.
    pub const fn above(symbol: &'static str, unit: &'static str, min: f64, max: f64) -> Bound {
        Bound { symbol, unit, min, min_inclusive: false, max }
    }

    /// True when `v` is in the range (never for NaN).
    pub fn contains(&self, v: f64) -> bool {
        let low = if self.min_inclusive { v >= self.min } else { v > self.min };
        low && v <= self.max
    }

    /// Checks `value` of the parameter `name`.
    ///
    /// # Errors
    /// [`OutOfRange`] naming it, its value and this range.
    pub fn check(&self, name: &str, value: f64) -> Result<(), OutOfRange> {
        if self.contains(value) {
            Ok(())
        } else {
            Err(OutOfRange { name: name.to_string(), value, bound: *self })
        }
    }
}

impl fmt::Display for Bound {
    /// `0 < Ka ≤ 100000 V/V`, `0.001 ≤ R ≤ 1000 Ω`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let op = if self.min_inclusive { "≤" } else { "<" };
        write!(f, "{} {op} {} ≤ {}", Num(self.min), self.symbol, Num(self.max))?;
        if !self.unit.is_empty() {
            write!(f, " {}", self.unit)?;
        }
        Ok(())
    }
}

/// A parameter outside its [`Bound`]:
/// `params.amplifier_gain 1e30 V/V is outside 0 < Ka ≤ 100000 V/V`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{name} {}{}{} is outside {bound}", Num(*.value), if bound.unit.is_empty() { "" } else { " " }, bound.unit)]
pub struct OutOfRange {
    /// The parameter, as its file names it (`params.amplifier_gain`).
    pub name: String,
    /// Its value.
    pub value: f64,
    /// The range it must be in.
    pub bound: Bound,
}

impl OutOfRange {
    /// The same error for a parameter inside `prefix` (`params`).
    pub fn within(mut self, prefix: &str) -> OutOfRange {
        self.name = format!("{prefix}.{}", self.name);
        self
    }
}

/// A number as messages show it: plain between 10⁻³ and 10⁶, else with an
/// exponent (`1e30`, `2.5e-7`), so that a wild value stays readable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        if v == 0.0 || !v.is_finite() || (1e-3..1e6).contains(&v.abs()) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

/// A derived number as messages show it: four significant digits
/// (`2.4e7`, `2400`, `1.5e-6`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Sig(pub f64);

impl fmt::Display for Sig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        if v == 0.0 || !v.is_finite() {
            return write!(f, "{v}");
        }
        // Rounded to four digits, then shown as `Num` shows it.
        let rounded: f64 = format!("{v:.3e}").parse().unwrap_or(v);
        write!(f, "{}", Num(rounded))
    }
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

/// Checks named values against their bounds, reporting the first outside.
pub(crate) fn check_bounds(values: &[(&'static str, f64, Bound)]) -> Result<(), OutOfRange> {
    values.iter().try_for_each(|&(name, value, bound)| bound.check(name, value))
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

    #[test]
    fn bounds_say_what_where_and_the_range_with_units() {
        let ka = Bound::above("Ka", "V/V", 0.0, 1e5);
        assert!(ka.contains(7.8368) && ka.contains(1e5));
        assert!(!ka.contains(0.0) && !ka.contains(-1.0) && !ka.contains(f64::NAN));
        assert!(!ka.contains(f64::INFINITY) && !ka.contains(1.000_000_1e5));
        let e = ka.check("amplifier_gain", 1e30).unwrap_err().within("params");
        assert_eq!(e.to_string(), "params.amplifier_gain 1e30 V/V is outside 0 < Ka ≤ 100000 V/V");
        let i = Bound::closed("i", "", 1e-3, 1e3);
        assert!(i.contains(1e-3));
        assert_eq!(
            i.check("gear_ratio", f64::NAN).unwrap_err().to_string(),
            "gear_ratio NaN is outside 0.001 ≤ i ≤ 1000"
        );
        assert_eq!(Num(2.5e-7).to_string(), "2.5e-7");
        assert_eq!(Num(-0.01).to_string(), "-0.01");
        assert_eq!(Num(f64::NEG_INFINITY).to_string(), "-inf");
        assert_eq!(Sig(2400.400333333334).to_string(), "2400");
        assert_eq!(Sig(24_004_100.0).to_string(), "2.4e7");
        assert_eq!(Sig(1e-4).to_string(), "1e-4");
    }
}
