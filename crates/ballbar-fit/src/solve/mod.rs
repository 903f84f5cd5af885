//! The least-squares solves of the error model over both runs at once.
//!
//! The model is linear in every parameter but a few shape constants (the
//! backlash's take-up, the cyclic pitches, the servo lag, the spike shape),
//! which [`crate::search`] chooses so that the rest stays linear. The
//! solves, in the order an analysis makes them:
//!
//! 1. the geometry-only columns, computed once per plan with their Gram
//!    matrix, their independence proved by its Cholesky factor or decided
//!    by Householder QR (faer) ([`Base`]);
//! 2. the intermediate solves (the backlash refinements of the take-up
//!    zone, the residuals the searches start from): the shape-dependent
//!    columns (backlash, cyclic errors, spikes) added to the base and the
//!    unit-scaled normal equations solved by Cholesky ([`Normal`]), the
//!    columns and their products kept across solves ([`Columns`]);
//! 3. the searches' fixed model ([`Fixed`]): every column but the
//!    candidates' factored once, so that a candidate costs a Gram update
//!    over its own few nonzero rows, not a new factorisation;
//! 4. the reported fit ([`solve_with`] with [`Stats::Full`]): the whole
//!    model by the same normal equations refined once on the explicit
//!    residual where the unit-norm design's condition κ ≤ 1e4 (then
//!    κ²·ε ≤ 2·10⁻⁸ and the result is the QR solution's), else by one
//!    Householder QR of the design with y appended ([`solve_qr`]).
//!    Standard errors come from `σ²·(RᵀR)⁻¹`, the condition number from
//!    the singular values of R ([`condition`]; the Cholesky factor's
//!    transpose is the R of the unit-norm design's QR).
//!
//! Columns whose R diagonal vanishes (1e-9 of the unit-norm design's) are
//! reported as not identifiable and the fit is repeated without them.
//!
//! Where things are: [`design`](mod@design) makes the columns from the samples,
//! [`stored`] keeps a column over its support only, [`cache`] and
//! [`products`] keep the shaped columns and their products across the
//! solves of an analysis, [`base`] holds the geometry-only part,
//! [`linear`] the factorisations and solves, [`condition`] the condition
//! number and [`fixed`] the searches' fixed model.

mod base;
mod cache;
mod condition;
mod design;
mod fixed;
mod linear;
mod products;
mod stored;

use std::sync::Arc;

use faer::Mat;

pub(crate) use base::Base;
use base::{Design, design};
pub(crate) use cache::{Columns, NearSeed};
use condition::condition_of_gram;
#[cfg(test)]
pub(crate) use design::full_circle;
pub(crate) use fixed::{Fixed, Prepared, Sparse};
pub(crate) use linear::solve_spd;
use linear::{Normal, solve_qr, std_errors};
use stored::Stored;

use crate::error::FitError;
use crate::kernels::dot;
use crate::model::{Param, Sample, Shape};

/// Whether a solve also computes standard errors and the condition number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stats {
    /// Coefficients only (solves whose coefficients shape the next one);
    /// the residual only where the solve made it anyway (QR).
    Coefficients,
    /// Coefficients and residual (intermediate solves).
    Fast,
    /// Also the statistics (the final solve).
    Full,
}

/// The numeric result of one linear solve: what each [`Stats`] asks for,
/// and nothing standing in for what it does not.
#[derive(Clone, Debug)]
pub(crate) struct Solution {
    pub params: Vec<Param>,
    pub coef: Vec<f64>,
    /// Parameters left out as numerically dependent.
    pub dropped: Vec<Param>,
    /// `y` less the model at every sample, µm: for [`Stats::Fast`] and
    /// [`Stats::Full`].
    pub residual: Option<Vec<f64>>,
    /// For [`Stats::Full`] only.
    pub stats: Option<Statistics>,
}

/// What the final solve adds to its coefficients.
#[derive(Clone, Debug)]
pub(crate) struct Statistics {
    pub std_err: Vec<f64>,
    /// The coefficients' correlation matrix (`k × k`, row-major).
    pub corr: Vec<f64>,
    pub vif: Vec<f64>,
    /// RMS of the residual, µm.
    pub rms: f64,
    pub condition: f64,
    /// The design's columns (unscaled, shared), for contributions.
    pub columns: Vec<Arc<Stored>>,
    /// The sample range outside which each column is zero.
    pub extents: Vec<std::ops::Range<usize>>,
}

impl Statistics {
    /// The statistics of a solve whose unit-norm design has the R factor
    /// `r` (columns of norm `norms`), the explicit `residual` and the
    /// condition number `condition`, with its design's columns.
    fn new(
        r: faer::MatRef<'_, f64>,
        norms: &[f64],
        residual: &[f64],
        condition: f64,
        design: Design,
    ) -> Statistics {
        let n = residual.len();
        let rss = dot(residual, residual);
        let (std_err, corr, vif) = std_errors(r, norms, rss, n);
        let Design { columns, extents } = design;
        Statistics { std_err, corr, vif, rms: (rss / n as f64).sqrt(), condition, columns, extents }
    }
}

/// Least squares of `y` on the base and the `extra` columns, by the
/// unit-scaled normal equations ([`Normal`]) where they are as good as QR:
/// [`Stats::Fast`] (the searches' intermediate solves) whenever Cholesky's
/// pivots stay above 1e-12; [`Stats::Full`] (the reported fit) when, in
/// addition, the design's condition κ is at most 1e4, refined once on the
/// explicit residual (κ²·ε ≤ 2·10⁻⁸, so the refined coefficients are those
/// of a QR solve to the printed digit). Otherwise by Householder QR
/// ([`solve_qr`]), which decides what is dependent and drops it.
pub(crate) fn solve_with<'y>(
    base: &Base,
    extra: &[Param],
    samples: &[Sample],
    y: &'y [f64],
    shape: &Shape,
    cache: &mut Columns<'y>,
    stats: Stats,
) -> Result<Solution, FitError> {
    let n = samples.len();
    let k0 = base.params.len();
    let extra = extra.to_vec();
    let ecols = cache.get(&extra, samples, shape);
    let dropped = base.dropped.clone();
    if n > k0 + extra.len() {
        // Pivots below 1e-12 (R's diagonal below 1e-6) go to QR, which
        // decides what is dependent.
        if let Ok(mut ne) = Normal::new(base, &ecols, &mut cache.products, y, 1e-12) {
            let params: Vec<Param> = base.params.iter().chain(&extra).copied().collect();
            if stats == Stats::Coefficients {
                return Ok(Solution {
                    params,
                    coef: ne.coef,
                    dropped,
                    residual: None,
                    stats: None,
                });
            }
            let mut residual = ne.residual(base, &ecols, y);
            if stats == Stats::Fast {
                let residual = Some(residual);
                return Ok(Solution { params, coef: ne.coef, dropped, residual, stats: None });
            }
            // The reported fit: Lᵀ is the R of the unit-norm design's QR.
            // Where its condition κ is at most 1e4 (κ²·ε ≤ 2·10⁻⁸), one
            // refinement step on the explicit residual makes this solve as
            // accurate as Householder QR; a worse design goes to QR.
            let k = ne.k;
            let r = Mat::from_fn(k, k, |i, j| if i <= j { ne.l[j * k + i] } else { 0.0 });
            let condition = condition_of_gram(&ne.g, k)?;
            if condition <= 1e4 {
                ne.refine(base, &ecols, &mut residual);
                let norms: Vec<f64> = ne.scale.iter().map(|s| 1.0 / s).collect();
                let stats =
                    Statistics::new(r.as_ref(), &norms, &residual, condition, design(base, &ecols));
                let (residual, stats) = (Some(residual), Some(stats));
                return Ok(Solution { params, coef: ne.coef, dropped, residual, stats });
            }
        }
    }
    solve_qr(base, extra, ecols, y, dropped, stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::axis::{PerAxis, PerReversal};
    use crate::model::{Lag, SpikeShape, recipe};

    #[test]
    fn the_normal_equation_solves_agree_with_the_qr_solve() {
        // Both runs of a full circle with every shaped column, on data with
        // a known mixture: the intermediate and the reported solves (normal
        // equations, the latter refined) give the coefficients, residual,
        // standard errors and condition of the Householder QR solve.
        let n = 600;
        let samples = full_circle(n);
        let r = recipe(&ballbar_data::Direction::ALL, 45.0, 360.0, &|_| true);
        let shape = Shape {
            radius_mm: 100.0,
            spike: PerAxis::both(SpikeShape::Decay { width_deg: 1.0 }),
            lag: Lag::new(0.002),
            pitch_mm: PerAxis::new(5.0, 7.0),
            backlash_um: PerReversal::new([[2.0, 1.0], [0.5, 0.0]]),
            whole_step: PerAxis::both(false),
        };
        let shaped = |p: &Param| {
            matches!(p, Param::Cyclic { .. } | Param::Spike { .. } | Param::Backlash { .. })
        };
        let geometry: Vec<Param> = r.params.iter().copied().filter(|p| !shaped(p)).collect();
        let extra: Vec<Param> = r.params.iter().copied().filter(shaped).collect();
        let base = Base::new(&geometry, &samples, &shape).unwrap();
        let y: Vec<f64> = samples
            .iter()
            .enumerate()
            .map(|(i, s)| {
                3.0 * s.h()[1] - 1.5 * s.cos
                    + 0.8 * s.d * s.sin.abs()
                    + ((i * 7919) % 13) as f64 * 0.01
            })
            .collect();
        let mut cache = Columns::default();
        // The fast solve takes the normal-equation path here, not its QR
        // fallback.
        let ecols = cache.get(&extra, &samples, &shape);
        assert!(Normal::new(&base, &ecols, &mut cache.products, &y, 1e-12).is_ok());
        let fast =
            solve_with(&base, &extra, &samples, &y, &shape, &mut cache, Stats::Fast).unwrap();
        let full =
            solve_with(&base, &extra, &samples, &y, &shape, &mut cache, Stats::Full).unwrap();
        let ecols = cache.get(&extra, &samples, &shape);
        let qr = solve_qr(&base, extra, ecols, &y, Vec::new(), Stats::Full).unwrap();
        assert_eq!(fast.params, full.params);
        assert_eq!(qr.params, full.params);
        let (fs, qs) = (full.stats.as_ref().unwrap(), qr.stats.as_ref().unwrap());
        assert!(fast.stats.is_none() && fs.condition < 1e4, "the normal path: κ {}", fs.condition);
        for ((a, b), c) in fast.coef.iter().zip(&full.coef).zip(&qr.coef) {
            assert!((a - c).abs() < 1e-9 && (b - c).abs() < 1e-11, "{a}, {b} vs QR {c}");
        }
        for (a, b) in fs.std_err.iter().zip(&qs.std_err) {
            assert!(a.is_finite() && (a - b).abs() < 1e-9 * b, "{a} vs QR {b}");
        }
        assert!((fs.condition - qs.condition).abs() < 1e-8 * qs.condition);
        let fast_residual = fast.residual.unwrap();
        let fast_rms = (dot(&fast_residual, &fast_residual) / samples.len() as f64).sqrt();
        assert!((fast_rms - qs.rms).abs() < 1e-12 && (fs.rms - qs.rms).abs() < 1e-13);
        for (a, b) in full.residual.unwrap().iter().zip(&qr.residual.unwrap()) {
            assert!((a - b).abs() < 1e-11, "{a} vs QR {b}");
        }
    }
}
