//! The geometry-only part of the design ([`Base`]): its columns, made once
//! per plan, their Gram matrix, and their independence, proved by the
//! Cholesky factor of the unit-scaled Gram matrix or decided by Householder
//! QR (faer). On a large test the columns are made again from the samples'
//! coordinates where read, a piece at a time ([`Base::by_pieces`]), their
//! products carried across the pieces with the bits of the whole-vector
//! products ([`Dot`]).

use std::sync::Arc;

use faer::Mat;

use super::cache::Col;
use super::design::{Coordinates, column, geometry_column, is_geometry, step_column};
use super::linear::{Dependent, cholesky};
use super::stored::{MADE_PIECE, Stored, dot_on, extent, within};
use crate::axis::{Axis, End};
use crate::error::FitError;
use crate::kernels::Dot;
use crate::model::{Param, Sample, Shape};

/// The geometry-only part of the design, computed once per plan, with its
/// Gram matrix. The shape-dependent columns (backlash with its take-up
/// zone, cyclic errors, spikes) are added to it block-wise by
/// [`super::solve_with`] and [`super::Fixed`], so the searches and refinements never form
/// the base's products again.
#[derive(Debug)]
pub(crate) struct Base {
    pub(super) params: Vec<Param>,
    pub(super) dropped: Vec<Param>,
    pub(super) cols: Vec<Arc<Stored>>,
    pub(super) norms: Vec<f64>,
    /// `XᵀX` of the unscaled columns, row-major, for the normal-equation
    /// path of the intermediate solves ([`super::linear::Normal`]).
    pub(super) gram: Vec<f64>,
    /// The plain backlash step (no take-up zone) of each reversal, made
    /// here from the coordinates as arrays and shared with the column
    /// cache, which keeps no coordinates of its own.
    pub(super) steps: Vec<((Axis, End), Arc<Stored>)>,
    /// Whether the columns are made where read ([`MADE_ABOVE`]): then the
    /// passes over them make every column a piece of samples at a time
    /// ([`Base::by_pieces`]), reading the coordinates once for all.
    pub(super) made: bool,
}

impl Base {
    /// The parameters factored (the dependent ones dropped).
    pub(crate) fn params(&self) -> &[Param] {
        &self.params
    }

    /// Their Gram matrix `XᵀX`, row-major.
    pub(crate) fn gram(&self) -> &[f64] {
        &self.gram
    }
}

/// Above this many samples (both runs) the geometry-only columns and the
/// plain steps are not kept but made again from the samples' coordinates
/// wherever they are read ([`Stored::made`]): 24 bytes per sample instead
/// of about a hundred. Below it they are kept (a few megabytes at most),
/// since reading them is cheaper than making them again.
const MADE_ABOVE: usize = 1 << 16;

#[cfg(test)]
thread_local! {
    /// [`MADE_ABOVE`] for the tests that make every column so.
    static MADE_ABOVE_IN_TESTS: std::cell::Cell<Option<usize>> = const { std::cell::Cell::new(None) };
}

impl Base {
    /// For each piece `a..b` of `lo..hi` in order (at most [`MADE_PIECE`]
    /// long), every column's values at its samples, to `f`; only those
    /// within a column's support are to be read.
    pub(super) fn by_pieces(
        &self,
        lo: usize,
        hi: usize,
        mut f: impl FnMut(usize, usize, &[Vec<f64>]),
    ) {
        let len = hi.saturating_sub(lo).min(MADE_PIECE);
        let mut bufs: Vec<Vec<f64>> = self.cols.iter().map(|_| Vec::with_capacity(len)).collect();
        for a in (lo..hi).step_by(MADE_PIECE) {
            let b = (a + MADE_PIECE).min(hi);
            for (buf, c) in bufs.iter_mut().zip(&self.cols) {
                c.values_into(a, b, buf);
            }
            f(a, b, &bufs);
        }
    }

    /// `cᵀx` ([`dot_on`]) for every column x, the columns made a piece at
    /// a time over c's support.
    pub(super) fn products_by_pieces(&self, c: &Stored) -> Vec<f64> {
        // Each column's overlaps with c's support in dot_on's order, with
        // the product over each.
        let mut dots: Vec<Overlaps> = self
            .cols
            .iter()
            .map(|x| {
                let mut overlaps = Vec::new();
                for &(lo, hi) in c.sup() {
                    for (s, e) in within(x.sup(), lo, hi) {
                        overlaps.push((s, e, Dot::new(e - s)));
                    }
                }
                overlaps
            })
            .collect();
        let mut cv = Vec::new();
        for &(lo, hi) in c.sup() {
            self.by_pieces(lo, hi, |a, b, vals| {
                c.values_into(a, b, &mut cv);
                for (overlaps, v) in dots.iter_mut().zip(vals) {
                    let first = overlaps.partition_point(|o| o.1 <= a);
                    for (s, e, dot) in overlaps[first..].iter_mut().take_while(|o| o.0 < b) {
                        let (p, q) = ((*s).max(a), (*e).min(b));
                        dot.feed(p - *s, &cv[p - a..q - a], &v[p - a..q - a]);
                    }
                }
            });
        }
        dots.into_iter()
            .map(|overlaps| overlaps.into_iter().fold(0.0, |sum, (_, _, dot)| sum + dot.finish()))
            .collect()
    }

    /// Factors the columns of `params`, dropping those that are dependent.
    pub(crate) fn new(
        params: &[Param],
        samples: &[Sample],
        shape: &Shape,
    ) -> Result<Base, FitError> {
        #[cfg(test)]
        let limit = MADE_ABOVE_IN_TESTS.get().unwrap_or(MADE_ABOVE);
        #[cfg(not(test))]
        let limit = MADE_ABOVE;
        Base::made_above(params, samples, shape, limit)
    }

    /// [`Base::new`], its columns made where read when there are more than
    /// `limit` samples.
    pub(super) fn made_above(
        params: &[Param],
        samples: &[Sample],
        shape: &Shape,
        limit: usize,
    ) -> Result<Base, FitError> {
        let mut params = params.to_vec();
        let made = samples.len() > limit;
        // Kept by the columns made from them; else needed only here, each
        // column kept over its support as soon as it is made.
        let coords = Arc::new(Coordinates::of(samples, shape));
        let mut cols: Vec<Stored> = params
            .iter()
            .map(|&p| {
                if made && is_geometry(p) {
                    return Stored::made(p, &coords);
                }
                match geometry_column(p, &coords) {
                    Some((lo, v)) => Stored::from_part(samples.len(), lo, v),
                    None => Stored::from_vec(column(p, samples, shape)),
                }
            })
            .collect();
        let steps = Axis::ALL
            .into_iter()
            .flat_map(|axis| End::ALL.map(|end| (axis, end)))
            .map(|(axis, end)| {
                let step = if made {
                    Stored::made(Param::Backlash { axis, end }, &coords)
                } else {
                    Stored::from_vec(step_column(axis, end, &coords))
                };
                ((axis, end), Arc::new(step))
            })
            .collect();
        drop(coords);
        let mut dropped = Vec::new();
        loop {
            let k = params.len();
            // Products over the overlaps of the columns' supports (a run's
            // own columns are zero on the other run).
            let gram = if made {
                gram_by_blocks(&cols)
            } else {
                let mut gram = vec![0.0; k * k];
                for i in 0..k {
                    for j in 0..=i {
                        gram[i * k + j] = dot_on(&cols[i], &cols[j]);
                        gram[j * k + i] = gram[i * k + j];
                    }
                }
                gram
            };
            let norms: Vec<f64> =
                (0..k).map(|j| gram[j * k + j].sqrt().max(f64::MIN_POSITIVE)).collect();
            // Cholesky of the unit-scaled Gram matrix proves independence
            // cheaply where every pivot exceeds 1e-12 (R's diagonal 1e-6);
            // below that, Householder QR (faer) decides what is dependent.
            let scaled: Vec<f64> =
                (0..k * k).map(|ij| gram[ij] / (norms[ij / k] * norms[ij % k])).collect();
            if cholesky(&scaled, k, 1e-12, Dependent::Fail).is_err() {
                let (xs, _) = unit_norm(&cols);
                let qr = xs.qr();
                let r = qr.thin_R();
                let diag_max = (0..k).map(|j| r[(j, j)].abs()).fold(0.0, f64::max);
                if let Some(bad) = (0..k).find(|&j| r[(j, j)].abs() <= 1e-9 * diag_max) {
                    dropped.push(params.remove(bad));
                    cols.remove(bad);
                    continue;
                }
            }
            let cols = cols.into_iter().map(Arc::new).collect();
            return Ok(Base { params, dropped, cols, norms, gram, steps, made });
        }
    }
}

/// The overlaps of two supports (`lo..hi`, in order), each with the
/// product of two columns over it, fed a piece at a time.
type Overlaps = Vec<(usize, usize, Dot)>;

/// The Gram matrix of `cols` (row-major), [`dot_on`]'s products to the bit,
/// with the columns made a block of samples at a time: a scratch of a block
/// per column, not the whole columns, and each product fed a block at a
/// time ([`Dot`]; the values fed outside a column's support
/// are zeros, which add nothing).
fn gram_by_blocks(cols: &[Stored]) -> Vec<f64> {
    const BLOCK: usize = 1 << 14;
    let (k, n) = (cols.len(), cols.first().map_or(0, |c| c.len()));
    // Each pair's overlaps of supports, as dot_on takes them, with the
    // product over each.
    let mut pairs: Vec<(usize, usize, Overlaps)> = Vec::new();
    for i in 0..k {
        for j in 0..=i {
            let (sa, sb) = (cols[i].sup(), cols[j].sup());
            let (mut a, mut b, mut overlaps) = (0, 0, Vec::new());
            while a < sa.len() && b < sb.len() {
                let (lo, hi) = (sa[a].0.max(sb[b].0), sa[a].1.min(sb[b].1));
                if lo < hi {
                    overlaps.push((lo, hi, Dot::new(hi - lo)));
                }
                if sa[a].1 <= sb[b].1 {
                    a += 1;
                } else {
                    b += 1;
                }
            }
            pairs.push((i, j, overlaps));
        }
    }
    let mut bufs: Vec<Vec<f64>> = cols.iter().map(|_| Vec::with_capacity(BLOCK)).collect();
    for a in (0..n).step_by(BLOCK) {
        let b = (a + BLOCK).min(n);
        for (buf, c) in bufs.iter_mut().zip(cols) {
            c.values_into(a, b, buf);
        }
        for (i, j, overlaps) in &mut pairs {
            for (lo, hi, dot) in overlaps.iter_mut() {
                let (s, e) = ((*lo).max(a), (*hi).min(b));
                if s < e {
                    let (x, y) = (&bufs[*i], &bufs[*j]);
                    dot.feed(s - *lo, &x[s - a..e - a], &y[s - a..e - a]);
                }
            }
        }
    }
    let mut gram = vec![0.0; k * k];
    for (i, j, overlaps) in pairs {
        let sum = overlaps.into_iter().fold(0.0, |sum, (_, _, dot)| sum + dot.finish());
        gram[i * k + j] = sum;
        gram[j * k + i] = sum;
    }
    gram
}

fn unit_norm(cols: &[Stored]) -> (Mat<f64>, Vec<f64>) {
    let n = cols.first().map_or(0, |c| c.len());
    let norms: Vec<f64> = cols.iter().map(|c| c.dot_self().sqrt().max(f64::MIN_POSITIVE)).collect();
    let mut a = Mat::<f64>::zeros(n, cols.len());
    for (j, (col, nrm)) in cols.iter().zip(&norms).enumerate() {
        for (dst, v) in a.col_mut(j).iter_mut().zip(col.to_vec()) {
            *dst = v / nrm;
        }
    }
    (a, norms)
}

/// A solution's columns with their extents.
#[derive(Default)]
pub(super) struct Design {
    pub(super) columns: Vec<Arc<Stored>>,
    pub(super) extents: Vec<std::ops::Range<usize>>,
}

/// The final design's columns (shared, not copied) and where each is not
/// zero, for the contributions of the terms.
pub(super) fn design(base: &Base, ecols: &[Col]) -> Design {
    Design {
        columns: base.cols.iter().cloned().chain(ecols.iter().map(|c| c.v.clone())).collect(),
        extents: base
            .cols
            .iter()
            .map(|c| extent(c.sup()))
            .chain(ecols.iter().map(|c| extent(c.sup())))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_made_where_read_give_the_analysis_of_kept_ones() {
        // Every simulated scenario (servo drives with spikes and lag, the
        // partial arc, cyclic errors on both axes): the whole analysis with
        // every geometry-only column and plain step made again from the
        // coordinates where it is read, as a large test's are, equals the
        // analysis with them kept, to the bit (their Debug forms).
        let config = crate::config::AnalysisConfig::default();
        for scenario in ballbar_sim::scenarios() {
            let test = ballbar_sim::simulate(&scenario.machine, &scenario.test).unwrap();
            let kept = crate::pipeline::analyse(&test, &config).unwrap();
            MADE_ABOVE_IN_TESTS.set(Some(0));
            let made = crate::pipeline::analyse(&test, &config);
            MADE_ABOVE_IN_TESTS.set(None);
            assert_eq!(format!("{:?}", made.unwrap()), format!("{kept:?}"), "{}", scenario.name);
        }
    }
}
