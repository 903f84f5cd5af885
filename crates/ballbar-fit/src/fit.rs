//! The least-squares fit of the error model over both runs at once.
//!
//! Linear in every parameter but two shape constants, which are searched
//! so that the rest stays linear:
//!
//! 1. the base model (everything but cyclic errors and spikes) is solved by
//!    Householder QR (faer);
//! 2. the cyclic pitch of each axis is scanned over a log-spaced grid of
//!    plausible pitches against the base residual, then refined by golden
//!    section;
//! 3. the spike decay φ₀ is chosen on a grid by the residual it leaves;
//! 4. the whole model is solved once more by QR. Standard errors come from
//!    `σ²·(RᵀR)⁻¹`, the condition number from the singular values of R with
//!    unit-norm columns.
//!
//! Columns whose R diagonal vanishes (relative 1e-9) are reported as not
//! identifiable and the fit is repeated without them.

use faer::Mat;
use faer::prelude::*;

use crate::error::FitError;
use crate::model::{Param, Sample, Shape, basis};

/// Whether a solve also computes standard errors and the condition number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stats {
    /// Coefficients and residual only (intermediate solves).
    Fast,
    /// Also standard errors and condition (the final solve).
    Full,
}

/// The numeric result of one linear solve.
#[derive(Clone, Debug)]
pub(crate) struct Solution {
    pub params: Vec<Param>,
    pub coef: Vec<f64>,
    pub std_err: Vec<f64>,
    pub residual: Vec<f64>,
    pub rms: f64,
    pub condition: f64,
    pub dropped: Vec<Param>,
    /// The design's columns (unscaled), for contributions.
    pub columns: Vec<Vec<f64>>,
}

/// One column of the design.
pub(crate) fn column(p: Param, samples: &[Sample], shape: &Shape) -> Vec<f64> {
    samples.iter().map(|s| basis(p, s, shape)).collect()
}

/// Design columns kept across the solves of one analysis: a column is
/// computed again only when the shape constant it depends on changed.
#[derive(Debug, Default)]
pub(crate) struct Columns {
    cols: Vec<(Param, [f64; 2], Vec<f64>)>,
}

impl Columns {
    /// The shape constants a column depends on.
    fn key(p: Param, shape: &Shape) -> [f64; 2] {
        match p {
            Param::Backlash { axis, end } => {
                [shape.backlash_um[axis as usize][if end > 0 { 0 } else { 1 }], 0.0]
            }
            Param::Spike { .. } => [shape.spike_width_rad, 0.0],
            Param::Cyclic { axis, .. } => [shape.pitch_mm[axis as usize], shape.radius_mm],
            _ => [0.0, 0.0],
        }
    }

    /// The columns of `params` under `shape`.
    pub(crate) fn get(
        &mut self,
        params: &[Param],
        samples: &[Sample],
        shape: &Shape,
    ) -> Vec<Vec<f64>> {
        params
            .iter()
            .map(|&p| {
                let key = Columns::key(p, shape);
                if let Some((_, _, c)) = self
                    .cols
                    .iter()
                    .find(|(q, k, _)| *q == p && k.map(f64::to_bits) == key.map(f64::to_bits))
                {
                    return c.clone();
                }
                let c = column(p, samples, shape);
                self.cols.retain(|(q, _, _)| *q != p);
                self.cols.push((p, key, c.clone()));
                c
            })
            .collect()
    }
}

/// Least squares by QR; drops columns that are numerically dependent.
pub(crate) fn solve(
    params: &[Param],
    samples: &[Sample],
    y: &[f64],
    shape: &Shape,
    cache: &mut Columns,
    stats: Stats,
) -> Result<Solution, FitError> {
    let mut params = params.to_vec();
    let mut dropped = Vec::new();
    let mut cols = cache.get(&params, samples, shape);
    loop {
        let n = samples.len();
        let k = params.len();
        if n <= k {
            return Err(FitError::TooFewSamples { samples: n, parameters: k });
        }
        let x = Mat::from_fn(n, k, |i, j| cols[j][i]);
        // Scale columns to unit norm so that the rank test and the condition
        // number speak of shapes, not of units.
        let norms: Vec<f64> = (0..k).map(|j| x.col(j).norm_l2().max(f64::MIN_POSITIVE)).collect();
        let xs = Mat::from_fn(n, k, |i, j| x[(i, j)] / norms[j]);
        let qr = xs.qr();
        let r = qr.thin_R();
        let diag_max = (0..k).map(|j| r[(j, j)].abs()).fold(0.0, f64::max);
        if let Some(bad) = (0..k).find(|&j| r[(j, j)].abs() <= 1e-9 * diag_max) {
            dropped.push(params.remove(bad));
            cols.remove(bad);
            continue;
        }
        let rhs = Mat::from_fn(n, 1, |i, _| y[i]);
        let sol = qr.solve_lstsq(&rhs);
        let coef_s: Vec<f64> = (0..k).map(|j| sol[(j, 0)]).collect();
        let coef: Vec<f64> = coef_s.iter().zip(&norms).map(|(c, nrm)| c / nrm).collect();
        let fitted = &xs * &sol;
        let residual: Vec<f64> = (0..n).map(|i| y[i] - fitted[(i, 0)]).collect();
        let rss: f64 = residual.iter().map(|v| v * v).sum();
        let sigma2 = rss / (n - k) as f64;
        let (std_err, condition) = if stats == Stats::Full {
            // (RᵀR)⁻¹ = R⁻¹R⁻ᵀ: the row norms of R⁻¹ give the variances.
            let rinv = upper_inverse(r);
            let std_err = (0..k)
                .map(|j| {
                    let row: f64 = (j..k).map(|c| rinv[(j, c)] * rinv[(j, c)]).sum();
                    (sigma2 * row).sqrt() / norms[j]
                })
                .collect();
            let rk = Mat::from_fn(k, k, |i, j| r[(i, j)]);
            let sv = rk
                .singular_values()
                .map_err(|_| FitError::Numerical { what: "singular values" })?;
            let (smax, smin) =
                sv.iter().fold((0.0f64, f64::MAX), |(a, b), &v| (a.max(v), b.min(v)));
            (std_err, smax / smin.max(f64::MIN_POSITIVE))
        } else {
            (vec![f64::NAN; k], f64::NAN)
        };
        return Ok(Solution {
            columns: cols,
            params,
            coef,
            std_err,
            rms: (rss / n as f64).sqrt(),
            residual,
            condition,
            dropped,
        });
    }
}

fn upper_inverse(r: faer::MatRef<'_, f64>) -> Mat<f64> {
    let k = r.ncols();
    let mut inv = Mat::<f64>::zeros(k, k);
    for j in 0..k {
        inv[(j, j)] = 1.0 / r[(j, j)];
        for i in (0..j).rev() {
            let s: f64 = (i + 1..=j).map(|m| r[(i, m)] * inv[(m, j)]).sum();
            inv[(i, j)] = -s / r[(i, i)];
        }
    }
    inv
}

/// Residual sum of squares left when the columns of `params` are fitted to
/// `y` (small normal equations; only used to rank scan candidates).
#[allow(dead_code)] // kept as the control for the scan's closed form
fn rss_after(params: &[Param], samples: &[Sample], y: &[f64], shape: &Shape) -> f64 {
    let k = params.len();
    let mut ata = vec![0.0; k * k];
    let mut aty = vec![0.0; k];
    let mut yy = 0.0;
    let mut row = vec![0.0; k];
    for (s, &v) in samples.iter().zip(y) {
        for (j, p) in params.iter().enumerate() {
            row[j] = basis(*p, s, shape);
        }
        for a in 0..k {
            aty[a] += row[a] * v;
            for b in 0..=a {
                ata[a * k + b] += row[a] * row[b];
            }
        }
        yy += v * v;
    }
    for a in 0..k {
        for b in 0..a {
            ata[b * k + a] = ata[a * k + b];
        }
    }
    let m = Mat::from_fn(k, k, |i, j| ata[i * k + j]);
    let rhs = Mat::from_fn(k, 1, |i, _| aty[i]);
    // A tiny ridge keeps a degenerate candidate from blowing up.
    let ridge = 1e-12 * (0..k).map(|i| ata[i * k + i]).fold(0.0, f64::max);
    let m = Mat::from_fn(k, k, |i, j| m[(i, j)] + if i == j { ridge } else { 0.0 });
    let Ok(ch) = m.llt(faer::Side::Lower) else { return yy };
    let x = ch.solve(&rhs);
    let explained: f64 = (0..k).map(|i| x[(i, 0)] * aty[i]).sum();
    yy - explained
}

/// The pitch (mm) of one axis's cyclic error that explains most of `y`.
///
/// The cyclic term is `proj(θ)·sin(2π·x/p + φ)` with `x` the axis position,
/// so its fit against every pitch at once is a Fourier transform of the
/// weights `y·proj` over x. They are binned on a fine uniform grid of x
/// (4096 bins over the diameter, zero-padded four times) and transformed
/// with one FFT per run; the peaks of the summed power within the pitch
/// range are then refined by golden section on the exact residual.
pub(crate) fn scan_pitch(
    axis: u8,
    dirs: &[i8],
    samples: &[Sample],
    y: &[f64],
    shape: &Shape,
    range_mm: (f64, f64),
    planner: &mut rustfft::FftPlanner<f64>,
) -> Option<f64> {
    use rustfft::num_complex::Complex;
    let (lo, hi) = range_mm;
    if !(lo > 0.0 && hi > lo) {
        return None;
    }
    const BINS: usize = 4096;
    const PAD: usize = 4 * BINS;
    let r = shape.radius_mm;
    let bin_mm = 2.0 * r / BINS as f64;
    let fft = planner.plan_fft_forward(PAD);
    let mut power = vec![0.0f64; PAD / 2];
    let mut buf = vec![Complex::new(0.0, 0.0); PAD];
    for &d in dirs {
        buf.iter_mut().for_each(|c| *c = Complex::new(0.0, 0.0));
        for (s, &v) in samples.iter().zip(y) {
            if (s.d > 0.0) != (d > 0) {
                continue;
            }
            let (proj, x) = if axis == 0 { (s.cos, r * s.cos) } else { (s.sin, r * s.sin) };
            let k = (((x + r) / bin_mm) as usize).min(BINS - 1);
            buf[k].re += v * proj;
        }
        fft.process(&mut buf);
        for (p, c) in power.iter_mut().zip(&buf) {
            *p += c.norm_sqr();
        }
    }
    // Bin k is k cycles over PAD·bin mm: pitch = PAD·bin/k.
    let span = PAD as f64 * bin_mm;
    let k_lo = ((span / hi).ceil() as usize).max(1);
    let k_hi = ((span / lo).floor() as usize).min(PAD / 2 - 1);
    if k_lo >= k_hi {
        return None;
    }
    let mut peaks: Vec<usize> =
        (k_lo..=k_hi).filter(|&k| power[k] >= power[k - 1] && power[k] >= power[k + 1]).collect();
    peaks.sort_by(|&a, &b| power[b].total_cmp(&power[a]));
    peaks.truncate(2);
    // Two peaks: the strongest and its nearest rival (aliases of one pitch).
    // The cyclic columns of one run are zero on the other, so the residual
    // after fitting them is a 2×2 problem per run; one sin_cos per sample.
    let cost = |p: f64| -> f64 {
        let k = std::f64::consts::TAU / p;
        let mut total = 0.0;
        for &d in dirs {
            let (mut ss, mut sc, mut cc, mut ys, mut yc, mut yy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
            for (smp, &v) in samples.iter().zip(y) {
                if (smp.d > 0.0) != (d > 0) {
                    continue;
                }
                let (proj, x) =
                    if axis == 0 { (smp.cos, r * smp.cos) } else { (smp.sin, r * smp.sin) };
                let (sn, cs) = (k * x).sin_cos();
                let (a, b) = (proj * sn, proj * cs);
                ss += a * a;
                sc += a * b;
                cc += b * b;
                ys += v * a;
                yc += v * b;
                yy += v * v;
            }
            let det = ss * cc - sc * sc;
            let explained = if det > 1e-12 * (ss * cc).max(f64::MIN_POSITIVE) {
                (cc * ys * ys - 2.0 * sc * ys * yc + ss * yc * yc) / det
            } else {
                0.0
            };
            total += yy - explained;
        }
        total
    };
    peaks
        .into_iter()
        .map(|k| {
            // Golden section between the neighbouring bins.
            let (a, b) = (span / (k as f64 + 1.0), span / (k as f64 - 1.0).max(0.5));
            crate::search::golden_min(&cost, a, b, 10)
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(p, _)| p.clamp(lo, hi))
}

/// Chooses the spike decay (rad) from a grid by the residual the whole
/// model leaves. The rest of the model is factored once (QR); for each
/// width only the spike columns are projected out of it and fitted to
/// what is left, so the search costs one QR plus a few dot products.
pub(crate) fn scan_spike_width(
    params: &[Param],
    samples: &[Sample],
    y: &[f64],
    shape: &Shape,
    widths_rad: &[f64],
    cache: &mut Columns,
) -> Result<f64, FitError> {
    let is_spike = |p: &Param| matches!(p, Param::Spike { .. });
    let rest: Vec<Param> = params.iter().copied().filter(|p| !is_spike(p)).collect();
    let spikes: Vec<Param> = params.iter().copied().filter(is_spike).collect();
    if spikes.is_empty() || widths_rad.len() < 2 {
        return Ok(widths_rad.first().copied().unwrap_or(shape.spike_width_rad));
    }
    let n = samples.len();
    let c0 = cache.get(&rest, samples, shape);
    let x0 = Mat::from_fn(n, rest.len(), |i, j| c0[j][i]);
    let q = x0.qr().compute_thin_Q();
    let k = q.ncols();
    let project_out = |v: &mut [f64]| {
        for j in 0..k {
            let c: f64 = (0..n).map(|i| q[(i, j)] * v[i]).sum();
            for (i, x) in v.iter_mut().enumerate() {
                *x -= c * q[(i, j)];
            }
        }
    };
    let mut r0 = y.to_vec();
    project_out(&mut r0);
    let mut best = (widths_rad[0], f64::MAX);
    for &w in widths_rad {
        let sh = Shape { spike_width_rad: w, ..*shape };
        let cols: Vec<Vec<f64>> = spikes
            .iter()
            .map(|p| {
                let mut c: Vec<f64> = samples.iter().map(|s| basis(*p, s, &sh)).collect();
                project_out(&mut c);
                c
            })
            .collect();
        let m = cols.len();
        let a = Mat::from_fn(n, m, |i, j| cols[j][i]);
        let rhs = Mat::from_fn(n, 1, |i, _| r0[i]);
        let sol = a.qr().solve_lstsq(&rhs);
        let fitted = &a * &sol;
        let rss: f64 = (0..n).map(|i| (r0[i] - fitted[(i, 0)]).powi(2)).sum();
        if rss < best.1 {
            best = (w, rss);
        }
    }
    Ok(best.0)
}
