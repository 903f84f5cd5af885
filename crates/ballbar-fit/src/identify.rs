//! Which terms a test identifies, decided from its design before a value
//! is reported (`docs/fit.md`, "Identifiability").
//!
//! A term is fitted and reported only when
//!
//! 1. its reversal lies inside the arc (the [`recipe`](crate::model)),
//! 2. each of its columns reaches at least [`MIN_SUPPORT`] samples at a
//!    tenth of its peak or more (a spike between two samples of a sparse
//!    test is not seen), and
//! 3. it is not traded against another term: no parameter of it has a
//!    variance inflated more than [`MAX_VARIANCE_INFLATION`] times over an
//!    orthogonal design (its multiple correlation with the other columns is
//!    below 0.995).
//!
//! When two terms trade, the one lower in [`priority`] is left out and the
//! fit repeated; the set-up terms (radius and centre of each run) are always
//! fitted, so a term that trades with them is left out, and when they trade
//! with each other (a short arc) they stay in the fit but their values are
//! not reported. The decision depends only on the design (angles, runs,
//! times, shapes), never on the readings' values.

use crate::model::{Param, Term};

/// The largest variance inflation accepted: the multiple correlation of a
/// parameter with all the others is then at most √(1 − 1/100) ≈ 0.995, and
/// its standard error at most ten times that of an orthogonal design.
pub(crate) const MAX_VARIANCE_INFLATION: f64 = 100.0;

/// The fewest samples a column must reach at a tenth of its peak or more.
pub(crate) const MIN_SUPPORT: usize = 3;

/// The set-up terms, fitted whatever the test.
pub(crate) fn is_setup(t: Term) -> bool {
    matches!(t, Term::Radius | Term::Centre)
}

/// Which of two trading terms stays: the higher. The set-up first, then
/// the machine errors a circular test measures best (squareness, the
/// reversal terms), the thermal drift last.
fn priority(t: Term) -> u8 {
    match t {
        Term::Radius | Term::Centre => 20,
        Term::Squareness => 15,
        Term::BacklashA | Term::BacklashB => 14,
        Term::ReversalSpikesA | Term::ReversalSpikesB => 13,
        Term::ServoMismatch => 12,
        Term::ScaleMismatch => 11,
        Term::CyclicErrorA | Term::CyclicErrorB => 10,
        Term::StraightnessA | Term::StraightnessB => 9,
        Term::LateralPlayA | Term::LateralPlayB => 8,
        Term::Sin4Theta => 7,
        Term::Drift => 6,
    }
}

/// A term in words, for reasons.
pub(crate) fn describe(t: Term) -> &'static str {
    match t {
        Term::Radius => "the radius",
        Term::Centre => "the centre",
        Term::ScaleMismatch => "the scale mismatch",
        Term::Squareness => "the squareness",
        Term::ServoMismatch => "the servo mismatch",
        Term::StraightnessA => "the straightness of A",
        Term::StraightnessB => "the straightness of B",
        Term::Sin4Theta => "the sin 4θ term",
        Term::BacklashA => "the backlash of A",
        Term::BacklashB => "the backlash of B",
        Term::LateralPlayA => "the lateral play of A",
        Term::LateralPlayB => "the lateral play of B",
        Term::ReversalSpikesA => "the reversal spikes of A",
        Term::ReversalSpikesB => "the reversal spikes of B",
        Term::CyclicErrorA => "the cyclic error of A",
        Term::CyclicErrorB => "the cyclic error of B",
        Term::Drift => "the drift",
    }
}

/// The correlation structure of a design: for each parameter its variance
/// inflation (the diagonal of the inverse of the unit-scaled Gram matrix)
/// and the coefficients' correlation matrix (`k × k`, row-major).
#[derive(Clone, Debug)]
pub(crate) struct Structure<'a> {
    pub params: &'a [Param],
    pub inflation: &'a [f64],
    pub corr: &'a [f64],
}

/// A term's largest correlation with a parameter of another term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Trade {
    /// The other term.
    pub with: Term,
    /// The correlation, signed.
    pub corr: f64,
}

impl Structure<'_> {
    fn k(&self) -> usize {
        self.params.len()
    }

    /// The largest variance inflation of a term's parameters.
    pub(crate) fn inflation_of(&self, t: Term) -> Option<f64> {
        (0..self.k())
            .filter(|&j| self.params[j].term() == t)
            .map(|j| self.inflation[j])
            .fold(None, |m, v| Some(m.map_or(v, |m: f64| m.max(v))))
    }

    /// The largest correlation of parameter `j` with another term's.
    fn partner(&self, j: usize) -> Option<(usize, f64)> {
        let t = self.params[j].term();
        (0..self.k())
            .filter(|&l| self.params[l].term() != t)
            .map(|l| (l, self.corr[j * self.k() + l]))
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    }

    /// A term's largest correlation with another term.
    pub(crate) fn trade_of(&self, t: Term) -> Option<Trade> {
        (0..self.k())
            .filter(|&j| self.params[j].term() == t)
            .filter_map(|j| self.partner(j))
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .map(|(l, c)| Trade { with: self.params[l].term(), corr: c })
    }
}

/// What to do with a fit after looking at its structure.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Verdict {
    /// Every term left is identified.
    Keep,
    /// Leave this term out and fit again.
    Drop { term: Term, reason: String },
    /// These set-up terms trade with each other: keep them in the fit, do
    /// not report their values.
    SetUp { terms: Vec<Term>, reason: String },
}

/// The next step for a fit whose structure is `s`; `flagged` are terms
/// fitted but not reported (set-up terms already found to trade, terms the
/// recipe withholds), which are not judged again.
pub(crate) fn judge(s: &Structure<'_>, flagged: &[Term]) -> Verdict {
    let worst = (0..s.k())
        .filter(|&j| !flagged.contains(&s.params[j].term()))
        .filter(|&j| s.inflation[j].is_nan() || s.inflation[j] > MAX_VARIANCE_INFLATION)
        .max_by(|&a, &b| s.inflation[a].total_cmp(&s.inflation[b]));
    let Some(j) = worst else { return Verdict::Keep };
    let t = s.params[j].term();
    let vif = s.inflation[j];
    let Some((l, corr)) = s.partner(j) else {
        // A term alone with an inflated variance trades within itself.
        return Verdict::Drop {
            term: t,
            reason: format!("its own columns trade (variance inflated {}×)", round(vif)),
        };
    };
    let u = s.params[l].term();
    let why = |other: Term| {
        format!(
            "traded against {} on this test (correlation {corr:.4}, variance inflated {}×): the test cannot tell them apart",
            describe(other),
            round(vif),
        )
    };
    match (is_setup(t), is_setup(u)) {
        (true, true) => {
            let mut terms = vec![t];
            if u != t && !flagged.contains(&u) {
                terms.push(u);
            }
            Verdict::SetUp {
                terms,
                reason: format!(
                    "{} and {} trade on this arc (correlation {corr:.4}, variance inflated {}×): they are fitted, but their values cannot be told apart",
                    describe(t),
                    describe(u),
                    round(vif)
                ),
            }
        }
        (true, false) => Verdict::Drop { term: u, reason: why(t) },
        (false, true) => Verdict::Drop { term: t, reason: why(u) },
        (false, false) if priority(u) < priority(t) => Verdict::Drop { term: u, reason: why(t) },
        (false, false) => Verdict::Drop { term: t, reason: why(u) },
    }
}

/// Samples at which a column reaches a tenth of its peak or more.
pub(crate) fn support(column: &[f64]) -> usize {
    support_up_to(column, usize::MAX)
}

/// [`support`], counted only up to `enough` (a column of a whole circle is
/// not counted to its end).
pub(crate) fn support_up_to(column: &[f64], enough: usize) -> usize {
    let (lo, hi) = crate::kernels::min_max(column);
    let peak = lo.abs().max(hi.abs());
    if peak.is_nan() || peak <= 0.0 {
        return 0;
    }
    let mut n = 0;
    for v in column {
        if v.abs() >= 0.1 * peak {
            n += 1;
            if n >= enough {
                break;
            }
        }
    }
    n
}

/// The reason a column with `n` samples of support cannot be fitted.
pub(crate) fn too_few(n: usize) -> String {
    format!(
        "its column reaches only {n} sample{} (at least {MIN_SUPPORT} needed): too few samples where it acts",
        if n == 1 { "" } else { "s" }
    )
}

/// A variance inflation for a message: a few significant digits.
fn round(v: f64) -> String {
    if !v.is_finite() {
        "without bound".to_string()
    } else if v < 1e4 {
        format!("{v:.0}")
    } else {
        format!("{v:.1e}")
    }
}

/// Variance inflations and correlations from a Gram matrix (`k × k`,
/// row-major, any column scale), by Cholesky; `None` when it is not
/// positive definite (a dependent column: infinite inflation).
pub(crate) fn structure_of_gram(gram: &[f64], k: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    let d: Vec<f64> = (0..k).map(|j| gram[j * k + j].sqrt()).collect();
    if d.iter().any(|v| v.is_nan() || *v <= 0.0) {
        return None;
    }
    let m = nalgebra::DMatrix::from_fn(k, k, |i, j| gram[i * k + j] / (d[i] * d[j]));
    let inv = m.cholesky()?.inverse();
    let inflation: Vec<f64> = (0..k).map(|j| inv[(j, j)]).collect();
    let corr = (0..k * k)
        .map(|ij| {
            let (i, j) = (ij / k, ij % k);
            inv[(i, j)] / (inflation[i] * inflation[j]).sqrt()
        })
        .collect();
    Some((inflation, corr))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ballbar_data::Direction;

    fn structure<'a>(params: &'a [Param], inflation: &'a [f64], corr: &'a [f64]) -> Structure<'a> {
        Structure { params, inflation, corr }
    }

    #[test]
    fn the_inverse_gram_gives_known_inflations_and_correlations() {
        // Two unit columns at correlation ρ: inflation 1/(1 − ρ²), and the
        // coefficients' correlation is −ρ.
        let rho: f64 = 0.9;
        let (inf, corr) = structure_of_gram(&[4.0, 4.0 * rho, 4.0 * rho, 4.0], 2).unwrap();
        for v in &inf {
            assert!((v - 1.0 / (1.0 - rho * rho)).abs() < 1e-12, "{v}");
        }
        assert!((corr[1] + rho).abs() < 1e-12 && (corr[0] - 1.0).abs() < 1e-12, "{corr:?}");
        assert!(structure_of_gram(&[1.0, 1.0, 1.0, 1.0], 2).is_none());
    }

    #[test]
    fn the_lower_priority_term_of_a_trading_pair_is_dropped() {
        let params = [Param::Radius { run: Direction::Ccw }, Param::DirSin2, Param::Drift];
        let inflation = [2.0, 500.0, 800.0];
        let corr = [1.0, 0.1, 0.2, 0.1, 1.0, -0.998, 0.2, -0.998, 1.0];
        let v = judge(&structure(&params, &inflation, &corr), &[]);
        let Verdict::Drop { term, reason } = v else { panic!("{v:?}") };
        assert_eq!(term, Term::Drift);
        assert!(reason.contains("the servo mismatch") && reason.contains("-0.9980"), "{reason}");
    }

    #[test]
    fn a_term_trading_with_the_set_up_is_dropped_and_set_up_pairs_are_flagged() {
        let params = [
            Param::Radius { run: Direction::Ccw },
            Param::CentreA { run: Direction::Ccw },
            Param::Sin2,
        ];
        let corr = [1.0, 0.3, 0.9995, 0.3, 1.0, 0.2, 0.9995, 0.2, 1.0];
        let v = judge(&structure(&params, &[1000.0, 3.0, 900.0], &corr), &[]);
        assert!(matches!(v, Verdict::Drop { term: Term::Squareness, .. }), "{v:?}");
        let corr = [1.0, 0.999, 0.999, 1.0];
        let s = structure(&params[..2], &[1e6, 1e6], &corr);
        let v = judge(&s, &[]);
        let Verdict::SetUp { mut terms, .. } = v else { panic!("{v:?}") };
        terms.sort();
        assert_eq!(terms, vec![Term::Radius, Term::Centre]);
        assert_eq!(judge(&s, &[Term::Radius, Term::Centre]), Verdict::Keep);
    }

    #[test]
    fn support_counts_the_samples_at_a_tenth_of_the_peak() {
        assert_eq!(support(&[0.0, 0.05, 0.1, 1.0, -0.5, 0.0]), 3);
        assert_eq!(support(&[0.0; 4]), 0);
    }
}
