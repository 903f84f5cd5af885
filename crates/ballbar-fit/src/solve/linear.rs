//! The factorisations and solves: one Cholesky factorisation with an
//! explicit policy for near-dependent columns ([`cholesky`]), the unit-scaled
//! normal equations of the base and the shaped columns ([`Normal`]), the
//! Householder QR solve (faer) of designs too ill-conditioned for them
//! ([`solve_qr`]), and the standard errors ([`std_errors`]).

use faer::Mat;

use super::base::{Base, design};
use super::cache::Col;
use super::condition::{condition_of, upper_inverse};
use super::products::Products;
use super::stored::{Stored, within};
use super::{Solution, Statistics, Stats};
use crate::error::FitError;
use crate::kernels::{Dot, sub_scaled};
use crate::model::Param;

/// What [`cholesky`] does with a near-dependent column: one whose pivot
/// (its diagonal less the squares of its row of L so far) is NaN or at most
/// `tol` times a reference.
#[derive(Clone, Copy, Debug)]
pub(super) enum Dependent<'a> {
    /// The factorisation stops, `Err(j)` naming the column; the reference
    /// is the column's own diagonal.
    Fail,
    /// The column is left out and the factorisation goes on without it:
    /// its column of L stays zero, its diagonal too, which marks it for
    /// [`forward_kept`]. The reference of column `j` is `scale[j]`.
    Skip { scale: &'a [f64] },
}

/// The Cholesky factor L of a symmetric positive definite `k × k` matrix
/// `g` (row-major, lower triangle used; L row-major), its near-dependent
/// columns treated as `dependent` says. A column left out adds only
/// products of its zeros to the sums of the others, so theirs have the
/// bits of the factor of the matrix without it.
pub(super) fn cholesky(
    g: &[f64],
    k: usize,
    tol: f64,
    dependent: Dependent<'_>,
) -> Result<Vec<f64>, usize> {
    // Each policy its own copy of the loops, with its test and reference
    // resolved at compile time.
    match dependent {
        Dependent::Fail => factor(g, k, |j| tol * g[j * k + j], false),
        Dependent::Skip { scale } => factor(g, k, |j| tol * scale[j], true),
    }
}

/// [`cholesky`], a pivot at `limit(j)` or below failing or skipped.
///
/// Each entry's sum runs over `t` in order, as in [`factor_plain`] (the
/// same bits), but four rows' sums run side by side: each is a chain of
/// dependent subtractions, and four chains at once overlap their latency.
#[inline(always)]
fn factor(
    g: &[f64],
    k: usize,
    limit: impl Fn(usize) -> f64,
    skip: bool,
) -> Result<Vec<f64>, usize> {
    let mut l = vec![0.0; k * k];
    for j in 0..k {
        let (head, tail) = l.split_at_mut((j + 1) * k);
        let (lj, ljj) = head[j * k..].split_at_mut(j);
        let mut d = g[j * k + j];
        for &x in &*lj {
            d -= x * x;
        }
        if d.is_nan() || d <= limit(j) {
            if skip {
                continue;
            }
            return Err(j);
        }
        let djj = d.sqrt();
        ljj[0] = djj;
        let lj = &*lj;
        let mut fours = tail.chunks_exact_mut(4 * k);
        let mut r = j + 1;
        for rows in fours.by_ref() {
            let (x0, rest) = rows.split_at_mut(k);
            let (x1, rest) = rest.split_at_mut(k);
            let (x2, x3) = rest.split_at_mut(k);
            let mut v = [g[r * k + j], g[(r + 1) * k + j], g[(r + 2) * k + j], g[(r + 3) * k + j]];
            let (a0, a1, a2, a3) = (&x0[..j], &x1[..j], &x2[..j], &x3[..j]);
            for (t, &b) in lj.iter().enumerate() {
                v[0] -= a0[t] * b;
                v[1] -= a1[t] * b;
                v[2] -= a2[t] * b;
                v[3] -= a3[t] * b;
            }
            (x0[j], x1[j], x2[j], x3[j]) = (v[0] / djj, v[1] / djj, v[2] / djj, v[3] / djj);
            r += 4;
        }
        for x in fours.into_remainder().chunks_exact_mut(k) {
            let mut v = g[r * k + j];
            for (a, b) in x[..j].iter().zip(lj) {
                v -= a * b;
            }
            x[j] = v / djj;
            r += 1;
        }
    }
    Ok(l)
}

/// [`factor`] one entry at a time, the form it is tested against.
#[cfg(test)]
fn factor_plain(
    g: &[f64],
    k: usize,
    limit: impl Fn(usize) -> f64,
    skip: bool,
) -> Result<Vec<f64>, usize> {
    let mut l = vec![0.0; k * k];
    for j in 0..k {
        let mut d = g[j * k + j];
        for t in 0..j {
            d -= l[j * k + t] * l[j * k + t];
        }
        if d.is_nan() || d <= limit(j) {
            if skip {
                continue;
            }
            return Err(j);
        }
        let djj = d.sqrt();
        l[j * k + j] = djj;
        for r in j + 1..k {
            let mut v = g[r * k + j];
            for t in 0..j {
                v -= l[r * k + t] * l[j * k + t];
            }
            l[r * k + j] = v / djj;
        }
    }
    Ok(l)
}

/// Solves `L·x = b` in place (L lower triangular, row-major).
pub(super) fn forward(l: &[f64], k: usize, b: &mut [f64]) {
    substitute(l, k, b, false);
}

/// [`forward`] for a factor with columns left out ([`Dependent::Skip`]):
/// their `x` is zero, so the others' are those of the factor without them.
pub(super) fn forward_kept(l: &[f64], k: usize, b: &mut [f64]) {
    substitute(l, k, b, true);
}

/// [`forward`], the columns with a zero diagonal given `x = 0` where `skip`.
#[inline(always)]
fn substitute(l: &[f64], k: usize, b: &mut [f64], skip: bool) {
    for i in 0..k {
        if skip && l[i * k + i] == 0.0 {
            b[i] = 0.0;
            continue;
        }
        let mut v = b[i];
        for t in 0..i {
            v -= l[i * k + t] * b[t];
        }
        b[i] = v / l[i * k + i];
    }
}

/// Solves `g·x = b` in place for a small symmetric positive definite `g`
/// (`k × k`, row-major) by the one Cholesky factorisation.
///
/// # Errors
/// The column whose pivot is not positive.
pub(crate) fn solve_spd(g: &[f64], k: usize, b: &mut [f64]) -> Result<(), usize> {
    let l = cholesky(g, k, 0.0, Dependent::Fail)?;
    forward(&l, k, b);
    backward(&l, k, b);
    Ok(())
}

/// Solves `Lᵀ·x = b` in place.
fn backward(l: &[f64], k: usize, b: &mut [f64]) {
    for i in (0..k).rev() {
        let mut v = b[i];
        for t in i + 1..k {
            v -= l[t * k + i] * b[t];
        }
        b[i] = v / l[i * k + i];
    }
}

/// The normal equations of the base and some extra columns, scaled to unit
/// diagonal and factored by Cholesky. The intermediate solves (the
/// backlash refinements, the residuals the searches start from) and the
/// searches' fixed model use them: with unit-norm columns the design's
/// condition is a few tens, so squaring it costs nothing that matters for
/// a search, and the Gram matrix of the base is formed once per plan. The
/// reported fit ([`super::solve_with`] with [`Stats::Full`]) takes them
/// too where the unit-norm design's condition κ is at most 1e4, refined
/// once on the explicit residual ([`Normal::refine`]; κ²·ε ≤ 2·10⁻⁸, so
/// the result is the QR solution's); a worse design, or a pivot at the
/// tolerance or below (near-dependent columns), goes to Householder QR
/// ([`solve_qr`]).
pub(super) struct Normal {
    pub(super) k: usize,
    /// 1/‖column‖ of each column.
    pub(super) scale: Vec<f64>,
    /// The scaled Gram matrix, row-major, and its Cholesky factor.
    pub(super) g: Vec<f64>,
    pub(super) l: Vec<f64>,
    /// Coefficients of the unscaled columns.
    pub(super) coef: Vec<f64>,
}

impl Normal {
    /// `Err(j)` names the first near-dependent column (base columns first).
    /// The extra columns' products come from (and go to) `products`.
    pub(super) fn new<'y>(
        base: &Base,
        ecols: &[Col],
        products: &mut Products<'y>,
        y: &'y [f64],
        tol: f64,
    ) -> Result<Normal, usize> {
        let (k0, m) = (base.cols.len(), ecols.len());
        let k = k0 + m;
        let mut g = vec![0.0; k * k];
        for i in 0..k0 {
            g[i * k..i * k + k0].copy_from_slice(&base.gram[i * k0..(i + 1) * k0]);
        }
        for (a, ca) in ecols.iter().enumerate() {
            let i = k0 + a;
            for (j, v) in products.with_base(base, ca).into_iter().enumerate() {
                g[i * k + j] = v;
                g[j * k + i] = v;
            }
            for (b, cb) in ecols[..=a].iter().enumerate() {
                let v = products.pair(ca, cb);
                g[i * k + k0 + b] = v;
                g[(k0 + b) * k + i] = v;
            }
        }
        let scale: Vec<f64> =
            (0..k).map(|j| 1.0 / g[j * k + j].sqrt().max(f64::MIN_POSITIVE)).collect();
        for i in 0..k {
            for j in 0..k {
                g[i * k + j] *= scale[i] * scale[j];
            }
        }
        let l = cholesky(&g, k, tol, Dependent::Fail)?;
        let mut coef: Vec<f64> = products.with_data(base, ecols, y);
        for (c, s) in coef.iter_mut().zip(&scale) {
            *c *= s;
        }
        forward(&l, k, &mut coef);
        backward(&l, k, &mut coef);
        for (c, s) in coef.iter_mut().zip(&scale) {
            *c *= s;
        }
        Ok(Normal { k, scale, g, l, coef })
    }

    /// One step of iterative refinement: the normal equations solved again
    /// for the explicit residual `r` (updated in place), which brings the
    /// coefficients to the accuracy of a QR solve when κ²·ε is small.
    pub(super) fn refine(&mut self, base: &Base, ecols: &[Col], r: &mut [f64]) {
        let k0 = base.cols.len();
        let col = |j: usize| if j < k0 { &*base.cols[j] } else { &*ecols[j - k0].v };
        let range_dots = |c: &Stored, r: &[f64]| -> f64 {
            c.sup().iter().map(|&(lo, hi)| c.dot_with(lo, hi, &r[lo..hi])).sum::<f64>()
        };
        let mut delta: Vec<f64> = if base.made {
            // The base's products over each range of its supports, fed a
            // piece at a time, summed as above.
            let mut dots: Vec<Vec<Dot>> = base
                .cols
                .iter()
                .map(|c| c.sup().iter().map(|&(lo, hi)| Dot::new(hi - lo)).collect())
                .collect();
            base.by_pieces(0, r.len(), |a, b, vals| {
                for ((dots, c), v) in dots.iter_mut().zip(&base.cols).zip(vals) {
                    let first = c.sup().partition_point(|&(_, e)| e <= a);
                    for (&(lo, hi), dot) in c.sup()[first..].iter().zip(&mut dots[first..]) {
                        if lo >= b {
                            break;
                        }
                        let (s, e) = (lo.max(a), hi.min(b));
                        dot.feed(s - lo, &v[s - a..e - a], &r[s..e]);
                    }
                }
            });
            let base_part =
                dots.into_iter().map(|d| d.into_iter().map(|d| d.finish()).sum::<f64>());
            base_part.chain(ecols.iter().map(|c| range_dots(c, r))).collect()
        } else {
            (0..self.k).map(|j| range_dots(col(j), r)).collect()
        };
        for (d, s) in delta.iter_mut().zip(&self.scale) {
            *d *= s;
        }
        forward(&self.l, self.k, &mut delta);
        backward(&self.l, self.k, &mut delta);
        let step: Vec<f64> = delta.iter().zip(&self.scale).map(|(d, s)| d * s).collect();
        for (c, s) in self.coef.iter_mut().zip(&step) {
            *c += s;
        }
        self.subtract(base, ecols, &step, r);
    }

    /// `r −= Σ c_j·col_j` over the columns in order (the base's first),
    /// each over its support: the base's a piece at a time where they are
    /// made (every sample still sees the columns in the same order).
    fn subtract(&self, base: &Base, ecols: &[Col], coef: &[f64], r: &mut [f64]) {
        let k0 = base.cols.len();
        if base.made {
            base.by_pieces(0, r.len(), |a, b, vals| {
                for ((c, col), v) in coef.iter().zip(&base.cols).zip(vals) {
                    for (s, e) in within(col.sup(), a, b) {
                        sub_scaled(&mut r[s..e], *c, &v[s - a..e - a]);
                    }
                }
            });
        }
        let from = if base.made { k0 } else { 0 };
        let cols = base.cols.iter().map(|c| &**c).chain(ecols.iter().map(|c| &*c.v));
        for (c, col) in coef.iter().zip(cols).skip(from) {
            for &(lo, hi) in col.sup() {
                col.sub_scaled_from(lo, hi, *c, r);
            }
        }
    }

    /// `y` less the fitted columns.
    pub(super) fn residual(&self, base: &Base, ecols: &[Col], y: &[f64]) -> Vec<f64> {
        let mut r = y.to_vec();
        self.subtract(base, ecols, &self.coef, &mut r);
        r
    }
}

/// The Householder QR path of [`super::solve_with`]: near-dependent designs, and
/// the reference the normal-equation path is tested against.
pub(super) fn solve_qr(
    base: &Base,
    mut extra: Vec<Param>,
    mut ecols: Vec<Col>,
    y: &[f64],
    mut dropped: Vec<Param>,
    stats: Stats,
) -> Result<Solution, FitError> {
    let (n, k0) = (y.len(), base.params.len());
    loop {
        let m = extra.len();
        let k = k0 + m;
        if n <= k {
            return Err(FitError::TooFewSamples { samples: n, parameters: k });
        }
        // One Householder QR (faer) of the unit-norm design with y
        // appended: the last column of R holds Qᵀy, so Q is never formed.
        // The base's columns were kept independent by its own QR; a shaped
        // column is dependent when its pivot vanishes.
        let enorms: Vec<f64> =
            ecols.iter().map(|c| c.dot_self().sqrt().max(f64::MIN_POSITIVE)).collect();
        let norms: Vec<f64> = base.norms.iter().chain(&enorms).copied().collect();
        let mut a = Mat::<f64>::zeros(n, k + 1);
        let cols = base.cols.iter().map(|c| &**c).chain(ecols.iter().map(|c| &*c.v));
        for (j, (col, nrm)) in cols.zip(&norms).enumerate() {
            for (dst, v) in a.col_mut(j).iter_mut().zip(col.to_vec()) {
                *dst = v / nrm;
            }
        }
        for (dst, v) in a.col_mut(k).iter_mut().zip(y) {
            *dst = *v;
        }
        let qr = a.qr();
        let rz = qr.thin_R();
        if let Some(bad) = (k0..k).find(|&j| rz[(j, j)].abs() <= 1e-9) {
            dropped.push(extra.remove(bad - k0));
            ecols.remove(bad - k0);
            continue;
        }
        let r = Mat::from_fn(k, k, |i, j| rz[(i, j)]);
        let mut x: Vec<f64> = (0..k).map(|i| rz[(i, k)]).collect();
        for i in (0..k).rev() {
            let s: f64 = (i + 1..k).map(|j| r[(i, j)] * x[j]).sum();
            x[i] = (x[i] - s) / r[(i, i)];
        }
        let coef: Vec<f64> = x.iter().zip(&norms).map(|(c, nrm)| c / nrm).collect();
        let mut residual = y.to_vec();
        let cols = base.cols.iter().map(|c| &**c).chain(ecols.iter().map(|c| &*c.v));
        for (c, col) in coef.iter().zip(cols) {
            for &(lo, hi) in col.sup() {
                col.for_pieces(lo, hi, |s, x| {
                    for (ri, v) in residual[s..s + x.len()].iter_mut().zip(x) {
                        *ri -= c * v;
                    }
                });
            }
        }
        let params: Vec<Param> = base.params.iter().chain(&extra).copied().collect();
        // The columns go out only with the final solution (for contributions).
        let stats = if stats == Stats::Full {
            let condition = condition_of(r.as_ref())?;
            Some(Statistics::new(r.as_ref(), &norms, &residual, condition, design(base, &ecols)))
        } else {
            None
        };
        return Ok(Solution { params, coef, dropped, residual: Some(residual), stats });
    }
}

/// Standard errors `σ·‖row j of R⁻¹‖ / ‖column j‖` from the R of the
/// unit-norm design, `(RᵀR)⁻¹ = R⁻¹R⁻ᵀ`, and the coefficients' correlation
/// matrix `Cᵢⱼ/√(CᵢᵢCⱼⱼ)` with `C = R⁻¹R⁻ᵀ` (scale-free, so the unit norms
/// do not enter).
pub(super) fn std_errors(
    r: faer::MatRef<'_, f64>,
    norms: &[f64],
    rss: f64,
    n: usize,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let k = r.ncols();
    let sigma2 = rss / (n - k) as f64;
    // R⁻¹'s rows as plain slices (upper triangular), summed in column order.
    let rows = upper_inverse(r);
    let row = |i: usize, j: usize| -> f64 {
        let c0 = i.max(j);
        let (a, b) = (&rows[i * k + c0..(i + 1) * k], &rows[j * k + c0..(j + 1) * k]);
        a.iter().zip(b).map(|(x, y)| x * y).sum()
    };
    let diag: Vec<f64> = (0..k).map(|j| row(j, j)).collect();
    let std_err = (0..k).map(|j| (sigma2 * diag[j]).sqrt() / norms[j]).collect();
    let mut corr = vec![0.0; k * k];
    for i in 0..k {
        corr[i * k + i] = 1.0;
        for j in 0..i {
            let c = row(i, j) / (diag[i] * diag[j]).sqrt();
            corr[i * k + j] = c;
            corr[j * k + i] = c;
        }
    }
    (std_err, corr, diag)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_factor_has_the_bits_of_the_plain_one() {
        // Gram matrices of seeded columns at every size around the four
        // rows done at once, some with a column the sum of two others
        // (failed at, or skipped), and one not positive definite at all.
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for k in 1..=13 {
            for dependent in [false, true] {
                let n = k + 5;
                let mut cols: Vec<Vec<f64>> =
                    (0..k).map(|_| (0..n).map(|_| next()).collect()).collect();
                if dependent && k >= 3 {
                    cols[k / 2] = cols[0].iter().zip(&cols[1]).map(|(a, b)| a + b).collect();
                }
                let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
                let g: Vec<f64> = (0..k * k).map(|ij| dot(&cols[ij / k], &cols[ij % k])).collect();
                let scale: Vec<f64> = (0..k).map(|j| g[j * k + j]).collect();
                let bits = |l: Result<Vec<f64>, usize>| {
                    l.map(|l| l.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                };
                for tol in [1e-12, 0.0] {
                    let fail = |j: usize| tol * g[j * k + j];
                    assert_eq!(
                        bits(factor(&g, k, fail, false)),
                        bits(factor_plain(&g, k, fail, false)),
                        "{k}"
                    );
                    let skip = |j: usize| tol * scale[j];
                    assert_eq!(
                        bits(factor(&g, k, skip, true)),
                        bits(factor_plain(&g, k, skip, true)),
                        "{k}"
                    );
                }
                let negated: Vec<f64> = g.iter().map(|x| -x).collect();
                let none = |_| 0.0;
                assert_eq!(
                    bits(factor(&negated, k, none, false)),
                    bits(factor_plain(&negated, k, none, false))
                );
            }
        }
    }

    #[test]
    fn a_skipped_column_leaves_the_factor_of_the_others() {
        // Four columns, the third the sum of the first two: failing names
        // it; skipping leaves it out, and the factor and the forward solve
        // of the others have the bits of those without it.
        let cols: [[f64; 6]; 4] = [
            [1.0, 2.0, 0.0, -1.0, 3.0, 1.0],
            [0.0, 1.0, 4.0, 2.0, -2.0, 1.0],
            [1.0, 3.0, 4.0, 1.0, 1.0, 2.0],
            [2.0, -1.0, 1.0, 0.0, 1.0, 5.0],
        ];
        let gram = |keep: &[usize]| -> Vec<f64> {
            let dot = |a: &[f64; 6], b: &[f64; 6]| a.iter().zip(b).map(|(x, y)| x * y).sum();
            keep.iter().flat_map(|&i| keep.iter().map(move |&j| dot(&cols[i], &cols[j]))).collect()
        };
        let g = gram(&[0, 1, 2, 3]);
        assert_eq!(cholesky(&g, 4, 1e-12, Dependent::Fail), Err(2));
        let scale: Vec<f64> = (0..4).map(|j| g[j * 4 + j]).collect();
        let l = cholesky(&g, 4, 1e-12, Dependent::Skip { scale: &scale }).unwrap();
        let l3 = cholesky(&gram(&[0, 1, 3]), 3, 1e-12, Dependent::Fail).unwrap();
        let kept = [0, 1, 3];
        for (a, &i) in kept.iter().enumerate() {
            for (b, &j) in kept.iter().enumerate() {
                assert_eq!(l[i * 4 + j].to_bits(), l3[a * 3 + b].to_bits(), "{i}, {j}");
            }
        }
        assert!((0..4).all(|t| l[t * 4 + 2].to_bits() == 0));
        let mut x = [1.0, -2.0, 3.0, 0.5];
        forward_kept(&l, 4, &mut x);
        let mut x3 = [1.0, -2.0, 0.5];
        forward(&l3, 3, &mut x3);
        assert_eq!(x[2].to_bits(), 0);
        for (a, &i) in kept.iter().enumerate() {
            assert_eq!(x[i].to_bits(), x3[a].to_bits(), "{i}");
        }
    }
}
