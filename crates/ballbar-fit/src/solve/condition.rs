//! The condition number of the unit-norm design, reported with the fit:
//! from the singular values of its R (faer), or from the two extreme
//! eigenvalues of its Gram matrix (nalgebra's tridiagonal reduction, then
//! Sturm bisection) where that is good enough; and the inverse of R that
//! the standard errors come from.

use crate::error::FitError;

/// The condition number of the unit-norm design: that of its R.
pub(super) fn condition_of(r: faer::MatRef<'_, f64>) -> Result<f64, FitError> {
    let sv = r.singular_values().map_err(|_| FitError::Numerical { what: "singular values" })?;
    let (smax, smin) = sv.iter().fold((0.0f64, f64::MAX), |(a, b), &v| (a.max(v), b.min(v)));
    Ok(smax / smin.max(f64::MIN_POSITIVE))
}

/// The condition number of the unit-norm design from its Gram matrix
/// `G = XᵀX` (`k × k`, row-major): `√(λmax/λmin)`. nalgebra reduces G to
/// a tridiagonal T by Householder reflections; only T's two extreme
/// eigenvalues are needed, found by bisection on Sturm counts
/// ([`extreme_eigenvalues`]) without the iterations that find all. The
/// eigenvalues carry an absolute error of about ε·λmax, so κ is good to
/// κ²·ε relative: used only where κ ≤ 10⁴.
pub(super) fn condition_of_gram(g: &[f64], k: usize) -> Result<f64, FitError> {
    let m = nalgebra::DMatrix::from_row_slice(k, k, g);
    let (d, e) = nalgebra::linalg::SymmetricTridiagonal::new(m).unpack_tridiagonal();
    let (lmin, lmax) = extreme_eigenvalues(d.as_slice(), e.as_slice());
    if !(lmin > 0.0 && lmax.is_finite()) {
        return Err(FitError::Numerical { what: "eigenvalues of the Gram matrix" });
    }
    Ok((lmax / lmin).sqrt())
}

/// The least and greatest eigenvalues of the symmetric tridiagonal matrix
/// with diagonal `d` and off-diagonal `e` (one shorter), by bisection
/// within the Gershgorin bounds to 1e-13 relative (κ is reported to a few
/// digits): the number of eigenvalues below x is the number of negative
/// pivots of `T − x·I = LDLᵀ` (Sturm), which is backward stable, so each is
/// found to about ε·‖T‖ besides. NaN where the input is not finite.
fn extreme_eigenvalues(d: &[f64], e: &[f64]) -> (f64, f64) {
    let k = d.len();
    if k == 0 || d.iter().chain(e).any(|v| !v.is_finite()) {
        return (f64::NAN, f64::NAN);
    }
    let off = |i: usize| if i < e.len() { e[i].abs() } else { 0.0 };
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for (i, &di) in d.iter().enumerate() {
        let r = off(i) + if i > 0 { off(i - 1) } else { 0.0 };
        (lo, hi) = (lo.min(di - r), hi.max(di + r));
    }
    let norm = lo.abs().max(hi.abs()).max(f64::MIN_POSITIVE);
    // A zero pivot is replaced by a tiny one of the same scale.
    let tiny = f64::EPSILON * f64::EPSILON * norm;
    // The Sturm counts at two points in one pass: two independent chains
    // of divisions, which the processor overlaps.
    let below = |x: [f64; 2]| -> [usize; 2] {
        let mut q = [d[0] - x[0], d[0] - x[1]];
        let mut count = q.map(|q| usize::from(q < 0.0));
        for i in 1..k {
            let e2 = e[i - 1] * e[i - 1];
            for j in 0..2 {
                let p = if q[j] == 0.0 { tiny } else { q[j] };
                q[j] = d[i] - x[j] - e2 / p;
                count[j] += usize::from(q[j] < 0.0);
            }
        }
        count
    };
    // For each of the least (at least one count) and the greatest (all k)
    // the bracket [a, b] with a below it and b at or above; halved until
    // it is within 1e-13 of the eigenvalue (its float error is larger).
    let want = [1, k];
    let (mut a, mut b) = ([lo - f64::EPSILON * norm; 2], [hi + f64::EPSILON * norm; 2]);
    for _ in 0..200 {
        let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        let done =
            |j: usize| b[j] - a[j] <= 1e-13 * mid[j].abs() || mid[j] <= a[j] || mid[j] >= b[j];
        if done(0) && done(1) {
            break;
        }
        let c = below(mid);
        for j in 0..2 {
            if c[j] >= want[j] {
                b[j] = mid[j];
            } else {
                a[j] = mid[j];
            }
        }
    }
    (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]))
}

/// The inverse of the upper triangular `r` (`k × k`), row-major, by back
/// substitution column by column: entry (i, j) is
/// `−(Σ_{m=i+1..=j} r(i, m)·inv(m, j)) / r(i, i)`, summed in `m`'s order.
/// R's rows and the inverse's columns are plain slices while it works, so
/// each sum runs over two contiguous pieces.
pub(super) fn upper_inverse(r: faer::MatRef<'_, f64>) -> Vec<f64> {
    let k = r.ncols();
    let rows: Vec<f64> = (0..k * k).map(|im| r[(im / k, im % k)]).collect();
    // Column j of the inverse at cols[j·k..(j + 1)·k].
    let mut cols = vec![0.0; k * k];
    for j in 0..k {
        let col = &mut cols[j * k..(j + 1) * k];
        col[j] = 1.0 / rows[j * k + j];
        for i in (0..j).rev() {
            let s: f64 = rows[i * k + i + 1..=i * k + j]
                .iter()
                .zip(&col[i + 1..=j])
                .map(|(a, b)| a * b)
                .sum();
            col[i] = -s / rows[i * k + i];
        }
    }
    (0..k * k).map(|ij| cols[(ij % k) * k + ij / k]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extreme_eigenvalues_are_those_of_the_full_decomposition() {
        // Gram matrices of random designs, well and badly conditioned.
        for (seed, skew) in [(1u64, 0.0), (2, 0.9), (3, 0.999), (4, 0.0)] {
            let (n, k) = (80, 12 + seed as usize * 5);
            let mut x = seed;
            let mut next = || {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            let mut a: Vec<f64> = (0..n * k).map(|_| next()).collect();
            for i in 0..n {
                // Column 1 close to column 0: a small eigenvalue.
                a[i * k + 1] = skew * a[i * k] + (1.0 - skew) * a[i * k + 1];
            }
            let g: Vec<f64> = (0..k * k)
                .map(|ij| (0..n).map(|t| a[t * k + ij / k] * a[t * k + ij % k]).sum())
                .collect();
            let m = nalgebra::DMatrix::from_row_slice(k, k, &g);
            let all = m.clone().symmetric_eigenvalues();
            let (want_min, want_max) =
                all.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            let (d, e) = nalgebra::linalg::SymmetricTridiagonal::new(m).unpack_tridiagonal();
            let (lmin, lmax) = extreme_eigenvalues(d.as_slice(), e.as_slice());
            let tol = 1e-13 * want_max;
            assert!((lmin - want_min).abs() <= tol, "{seed}: {lmin} against {want_min}");
            assert!((lmax - want_max).abs() <= tol, "{seed}: {lmax} against {want_max}");
        }
        // Diagonal: its extremes; one element; not finite.
        let (lo, hi) = extreme_eigenvalues(&[3.0, -1.0, 2.0], &[0.0, 0.0]);
        assert!((lo + 1.0).abs() < 1e-12 && (hi - 3.0).abs() < 3e-12);
        let (lo, hi) = extreme_eigenvalues(&[5.0], &[]);
        assert!((lo - 5.0).abs() < 5e-12 && (hi - 5.0).abs() < 5e-12);
        assert!(extreme_eigenvalues(&[f64::NAN, 1.0], &[0.5]).0.is_nan());
    }
}
