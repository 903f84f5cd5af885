//! ISO 230-4 (1996, 2005) and ASME B5.54 evaluation of a circular test.
//!
//! Each sample is the point at polar coordinates `(L + reading, θ)` in the
//! plane (L the nominal bar length, θ by the angle rule). The least-squares
//! circle is the geometric one (it minimises Σ(|pᵢ − c| − ρ)²), found by
//! Gauss–Newton from the limaçon estimate; the residual of a sample is its
//! distance from the centre minus the fitted radius.
//!
//! * circular deviation G = max − min of the residual, per run;
//! * radial deviation = residual + (fitted radius − nominal radius), i.e.
//!   rᵢ − R₀ about the least-squares centre; its range max − min per run;
//! * bidirectional circular deviation: max − min of the residuals of both
//!   runs from one circle fitted to both (ASME B5.54 also reports that
//!   circle's centre and radius);
//! * circular hysteresis (1996): Renishaw stores `G_bidirectional − max(G)`
//!   and, as its location, the angle of the largest difference between the
//!   two runs' residuals; we give both that and the largest difference
//!   itself (`max_run_difference_um`), which is the standard's wording;
//! * mean bidirectional radial deviation (2005): the mean of the two runs'
//!   (fitted radius − nominal radius);
//! * calculated feed: test radius × arc / (samples / sample rate).
//!
//! Locations are the samples' angles θ, wrapped to [0°, 360°).

use std::borrow::Cow;

use ballbar_data::{Direction, Test};
use serde::{Deserialize, Serialize};

use crate::error::FitError;
use crate::model::wrap;

/// One direction's samples in the plane.
#[derive(Clone, Debug)]
pub(crate) struct RunPoints<'y> {
    pub direction: Direction,
    /// θ, rad.
    pub theta: Vec<f64>,
    /// cos θ and sin θ ([`crate::kernels::sin_cos`]'s bits).
    pub cos: Vec<f64>,
    /// See `cos`.
    pub sin: Vec<f64>,
    /// Reading, µm: in the analysis a range of the design's readings,
    /// borrowed so that they are held once; owned by tests that make runs.
    pub dev_um: Cow<'y, [f64]>,
    /// Sample rate, Hz, when known.
    pub rate_hz: Option<f64>,
}

/// A fitted circle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Circle {
    /// Centre along A, µm.
    pub centre_a_um: f64,
    /// Centre along B, µm.
    pub centre_b_um: f64,
    /// Radius, mm.
    pub radius_mm: f64,
}

/// A least-squares circle as fitted, relative to the nominal bar length
/// (µm), from which its residuals are made again when needed
/// ([`Fitted::residuals`]) rather than kept.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Fitted {
    l_um: f64,
    a: f64,
    b: f64,
    r: f64,
}

impl Fitted {
    /// The residuals of a run's samples from the circle, µm: the distance
    /// from its centre less its radius.
    pub(crate) fn residuals(&self, run: &RunPoints<'_>) -> Vec<f64> {
        let Fitted { l_um, a, b, r } = *self;
        // Elementwise in pulp's lanes (square roots correctly rounded, no
        // multiply-add formed: the bits of the plain loop).
        crate::kernels::map3(&run.cos, &run.sin, &run.dev_um, |c, s, d| {
            let (x, y) = ((l_um + d) * c - a, (l_um + d) * s - b);
            (x * x + y * y).sqrt() - (l_um + r)
        })
    }
}

/// Least-squares circle through points `(L + dev, θ)` of the runs.
pub(crate) fn lsq_circle(length_mm: f64, runs: &[&RunPoints<'_>]) -> (Circle, Fitted) {
    // Work relative to the nominal circle, in µm, for precision. The
    // points are read from the runs, not gathered.
    let count: usize = runs.iter().map(|r| r.cos.len().min(r.sin.len()).min(r.dev_um.len())).sum();
    let l_um = length_mm * 1000.0;
    // Limaçon start: ρ ≈ r0 + a cos θ + b sin θ by linear least squares.
    let (mut a, mut b, mut r) = limacon(runs, count);
    for _ in 0..20 {
        // Gauss–Newton on f_i = |p_i − c| − ρ, in the 3 unknowns (a, b, ρ),
        // with Jacobian rows (−uₓ, −u_y, −1), u the unit vector from the
        // centre.
        let mut sums = [0.0f64; 8];
        for run in runs {
            let got = gauss_newton_sums(run, l_um, (a, b, r));
            for (s, g) in sums.iter_mut().zip(got) {
                *s += g;
            }
        }
        let [uxx, uxy, uyy, ux, uy, uxf, uyf, f] = sums;
        let n = count as f64;
        let jtj = [[uxx, uxy, ux], [uxy, uyy, uy], [ux, uy, n]];
        let jtf = [-uxf, -uyf, -f];
        let Some(step) = solve3(jtj, jtf) else { break };
        a -= step[0];
        b -= step[1];
        r -= step[2];
        // Converged to well below the 0.01 µm the readings resolve.
        if step.iter().map(|v| v.abs()).fold(0.0, f64::max) < 1e-7 {
            break;
        }
    }
    let circle = Circle { centre_a_um: a, centre_b_um: b, radius_mm: length_mm + r / 1000.0 };
    (circle, Fitted { l_um, a, b, r })
}

/// One Gauss–Newton pass of [`lsq_circle`] over a run: `Σuₓ², Σuₓu_y,
/// Σu_y², Σuₓ, Σu_y, Σuₓf, Σu_yf, Σf`. Four partial sums each, in a fixed
/// order (the compiler vectorises the four lanes; the result does not
/// depend on the processor), one square root and one division per sample.
fn gauss_newton_sums(run: &RunPoints<'_>, l_um: f64, (a, b, r): (f64, f64, f64)) -> [f64; 8] {
    let terms = |c: f64, s: f64, d: f64| -> [f64; 8] {
        // sqrt, not hypot: the coordinates are near 10⁵ µm, far from
        // overflow, and hypot's care costs a fifth of the evaluation.
        let (x, y) = ((l_um + d) * c - a, (l_um + d) * s - b);
        let dist = (x * x + y * y).sqrt();
        let inv = 1.0 / dist;
        let (ux, uy) = (x * inv, y * inv);
        let f = dist - (l_um + r);
        [ux * ux, ux * uy, uy * uy, ux, uy, ux * f, uy * f, f]
    };
    let n = run.cos.len().min(run.sin.len()).min(run.dev_um.len());
    let (cs, sn, dv) = (&run.cos[..n], &run.sin[..n], &run.dev_um[..n]);
    // The four lanes as one vector where the processor has AVX: the loop
    // is compiled inside pulp's dispatch, with its target features (the
    // square roots and divisions are correctly rounded either way, and no
    // multiply-add is formed, so the bits do not change).
    struct Lanes<'a, F>(&'a [f64], &'a [f64], &'a [f64], F);
    impl<F: Fn(f64, f64, f64) -> [f64; 8]> crate::kernels::Kernel for Lanes<'_, F> {
        type Output = [[f64; 4]; 8];
        #[inline(always)]
        fn run<S: pulp::Simd>(self, _: S) -> [[f64; 4]; 8] {
            let Lanes(cs, sn, dv, terms) = self;
            let mut acc = [[0.0f64; 4]; 8];
            // Blocks of four by chunks, which the compiler sees are in bounds.
            let blocks = cs.chunks_exact(4).zip(sn.chunks_exact(4)).zip(dv.chunks_exact(4));
            for ((c4, s4), d4) in blocks {
                for t in 0..4 {
                    let v = terms(c4[t], s4[t], d4[t]);
                    for (acc, v) in acc.iter_mut().zip(v) {
                        acc[t] += v;
                    }
                }
            }
            acc
        }
    }
    let acc = crate::kernels::dispatch(Lanes(cs, sn, dv, terms));
    let mut out = acc.map(|l| (l[0] + l[1]) + (l[2] + l[3]));
    let full = n / 4 * 4;
    for i in full..n {
        for (o, v) in out.iter_mut().zip(terms(cs[i], sn[i], dv[i])) {
            *o += v;
        }
    }
    out
}

fn limacon(runs: &[&RunPoints<'_>], count: usize) -> (f64, f64, f64) {
    let mut m = [[0.0f64; 3]; 3];
    let mut v = [0.0f64; 3];
    // Run by run, in the order of the points.
    for run in runs {
        for ((&c, &s), &d) in run.cos.iter().zip(&run.sin).zip(run.dev_um.iter()) {
            let row = [c, s, 1.0];
            for p in 0..3 {
                v[p] += row[p] * d;
                for q in 0..3 {
                    m[p][q] += row[p] * row[q];
                }
            }
        }
    }
    match solve3(m, v) {
        Some(x) => (x[0], x[1], x[2]),
        None => {
            let devs = runs.iter().flat_map(|r| r.cos.iter().zip(&r.sin).zip(r.dev_um.iter()));
            (0.0, 0.0, devs.map(|(_, d)| *d).sum::<f64>() / count.max(1) as f64)
        }
    }
}

/// Solves a 3×3 system by Gaussian elimination with partial pivoting.
fn solve3(mut m: [[f64; 3]; 3], mut v: [f64; 3]) -> Option<[f64; 3]> {
    for col in 0..3 {
        let piv = (col..3).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if m[piv][col].abs() < 1e-300 {
            return None;
        }
        m.swap(col, piv);
        v.swap(col, piv);
        for row in col + 1..3 {
            let f = m[row][col] / m[col][col];
            let pivot_row = m[col];
            for (x, p) in m[row].iter_mut().zip(pivot_row).skip(col) {
                *x -= f * p;
            }
            v[row] -= f * v[col];
        }
    }
    let mut x = [0.0; 3];
    for i in (0..3).rev() {
        let s: f64 = (i + 1..3).map(|k| m[i][k] * x[k]).sum();
        x[i] = (v[i] - s) / m[i][i];
    }
    Some(x)
}

/// Extremes of a residual with their locations.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Extremes {
    /// Largest value, µm.
    pub max_um: f64,
    /// Its angle, degrees in [0, 360).
    pub max_location_deg: f64,
    /// Smallest value, µm.
    pub min_um: f64,
    /// Its angle, degrees in [0, 360).
    pub min_location_deg: f64,
}

/// The extremes of `f` of the values of the parts `(θ, values)` taken in
/// order as one sequence (the first of equal extremes), without joining
/// them.
fn extremes(parts: &[(&[f64], &[f64])], f: impl Fn(f64) -> f64) -> Extremes {
    let first = parts.iter().find_map(|(t, v)| Some((t.first()?, f(*v.first()?))));
    let Some((&t0, v0)) = first else {
        // (No run is empty.)
        let nan = f64::NAN;
        return Extremes { max_um: nan, max_location_deg: nan, min_um: nan, min_location_deg: nan };
    };
    // The largest and least values and whether any is NaN, in a pass the
    // compiler vectorises; without a NaN, the walk's extremes are the
    // first samples of those values (a tie or a zero of either sign is
    // kept at its first, as the walk keeps it).
    let (mut hi, mut lo, mut nan) = (v0, v0, false);
    for (_, values) in parts {
        let (h, l, n) = crate::kernels::dispatch(Bounds(values, &f));
        (hi, lo, nan) = (hi.max(h), lo.min(l), nan | n);
    }
    // The very value found (a zero of either sign equal to the other).
    #[allow(clippy::float_cmp)]
    let first_of = |m: f64| {
        parts.iter().find_map(|(theta, values)| {
            theta.iter().zip(*values).map(|(&t, &v)| (f(v), t)).find(|(v, _)| *v == m)
        })
    };
    let found = (!nan).then(|| first_of(hi).zip(first_of(lo))).flatten();
    let (max, min) = found.unwrap_or_else(|| walk(parts, &f, (v0, t0)));
    let wrap = |t: f64| t.to_degrees().rem_euclid(360.0);
    Extremes {
        max_um: max.0,
        max_location_deg: wrap(max.1),
        min_um: min.0,
        min_location_deg: wrap(min.1),
    }
}

/// [`extremes`]' values with their angles, sample after sample from the
/// first: the plain form, and the one a NaN leaves.
fn walk(
    parts: &[(&[f64], &[f64])],
    f: impl Fn(f64) -> f64,
    first: (f64, f64),
) -> ((f64, f64), (f64, f64)) {
    let (mut max, mut min) = (first, first);
    for (theta, values) in parts {
        for (&t, &v) in theta.iter().zip(*values) {
            let v = f(v);
            if v > max.0 {
                max = (v, t);
            }
            if v < min.0 {
                min = (v, t);
            }
        }
    }
    (max, min)
}

/// The largest and least of `f` of the values (NaN left out) and whether
/// any is NaN, eight lanes at a time.
struct Bounds<'a, F>(&'a [f64], F);

impl<F: Fn(f64) -> f64> crate::kernels::Kernel for Bounds<'_, F> {
    type Output = (f64, f64, bool);
    #[inline(always)]
    fn run<S: pulp::Simd>(self, _: S) -> (f64, f64, bool) {
        let Bounds(values, f) = self;
        let (mut hi, mut lo, mut nan) = ([f64::NEG_INFINITY; 8], [f64::INFINITY; 8], [false; 8]);
        let blocks = values.chunks_exact(8);
        for &v in blocks.remainder() {
            let x = f(v);
            (hi[0], lo[0], nan[0]) = (hi[0].max(x), lo[0].min(x), nan[0] | x.is_nan());
        }
        for block in blocks {
            for i in 0..8 {
                let x = f(block[i]);
                (hi[i], lo[i], nan[i]) = (hi[i].max(x), lo[i].min(x), nan[i] | x.is_nan());
            }
        }
        (
            hi.into_iter().fold(f64::NEG_INFINITY, f64::max),
            lo.into_iter().fold(f64::INFINITY, f64::min),
            nan.contains(&true),
        )
    }
}

/// The evaluation of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunEvaluation {
    /// The run.
    pub direction: Direction,
    /// Samples in the data arc.
    pub samples: usize,
    /// The run's least-squares circle.
    pub circle: Circle,
    /// Circular deviation G = max − min of the residual, µm.
    pub circular_deviation_um: f64,
    /// Extremes of the residual from the least-squares circle.
    pub circular: Extremes,
    /// Extremes of the radial deviation (residual + fitted − nominal radius).
    pub radial: Extremes,
    /// Range of the radial deviation, max − min, µm (ASME's
    /// `AF_RADIAL_DEVIATION`).
    pub radial_deviation_um: f64,
    /// Minimum-zone circular deviation, µm (when asked for).
    pub minimum_zone_deviation_um: Option<f64>,
    /// Feed from the sample count and rate, mm/min (when the rate is known).
    pub calculated_feed_mm_per_min: Option<f64>,
}

/// The bidirectional evaluation (both runs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BidirectionalEvaluation {
    /// One least-squares circle through both runs (ASME B5.54).
    pub circle: Circle,
    /// Bidirectional circular deviation: max − min of both runs' residuals
    /// from that circle, µm (ISO 230-4:2005, and 1996's
    /// `CIRCULAR_DEVIATION_BIDIRECTIONAL`).
    pub bidirectional_circular_deviation_um: f64,
    /// Extremes of both runs' residuals from the common circle.
    pub circular: Extremes,
    /// Circular hysteresis as Renishaw stores it: `G_bidirectional − max(G_CCW, G_CW)`, µm.
    pub circular_hysteresis_um: f64,
    /// Where the two runs differ most, degrees (Renishaw's hysteresis location).
    pub circular_hysteresis_location_deg: f64,
    /// The largest |residual_CCW(θ) − residual_CW(θ)| (each run from its own
    /// circle, CCW interpolated at the CW angles), µm.
    pub max_run_difference_um: f64,
    /// Mean bidirectional radial deviation (2005): mean over the runs of
    /// (fitted radius − nominal), µm.
    pub mean_bidirectional_radial_deviation_um: f64,
    /// Mean of the runs' calculated feeds, mm/min.
    pub calculated_feed_mm_per_min: Option<f64>,
}

/// The ISO 230-4 / ASME B5.54 evaluation of a test.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IsoEvaluation {
    /// Nominal test radius, mm.
    pub nominal_radius_mm: f64,
    /// Data arc, degrees.
    pub arc_deg: f64,
    /// Per run, in file order.
    pub runs: Vec<RunEvaluation>,
    /// Both runs together (when there are a CCW and a CW run).
    pub bidirectional: Option<BidirectionalEvaluation>,
}

impl IsoEvaluation {
    /// The largest per-run circular deviation G, µm (the circularity the
    /// diagnostics' what-if figures start from).
    pub fn largest_circular_deviation_um(&self) -> f64 {
        self.runs.iter().map(|r| r.circular_deviation_um).fold(0.0, f64::max)
    }

    /// The evaluation of the run in one direction.
    pub fn run(&self, d: Direction) -> Option<&RunEvaluation> {
        self.runs.iter().find(|r| r.direction == d)
    }
}

/// Renishaw's diagnostic circularity (`AF_CIRCULARITY` of
/// `RENISHAW_DIAGNOSTICS`), µm: the largest over the runs of max − min of
/// the samples' distances |pᵢ − c| from one centre c for both runs (the
/// diagnostic fit's), not from each run's own least-squares centre.
pub(crate) fn circularity_about(
    length_mm: f64,
    runs: &[RunPoints<'_>],
    centre_a_um: f64,
    centre_b_um: f64,
) -> f64 {
    // A zero radius: the range of |pᵢ − c| does not depend on it.
    let about = Fitted { l_um: length_mm * 1000.0, a: centre_a_um, b: centre_b_um, r: 0.0 };
    runs.iter()
        .map(|run| {
            let d = about.residuals(run);
            let (lo, hi) =
                d.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            hi - lo
        })
        .fold(0.0, f64::max)
}

/// Minimum-zone circular deviation: min over the centre of (max − min) of
/// the linearised residual, a convex problem solved by nested golden-section
/// searches around the least-squares centre.
fn minimum_zone(theta: &[f64], resid: &[f64]) -> f64 {
    let zone = |a: f64, b: f64| {
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        for (t, r) in theta.iter().zip(resid) {
            let v = r - a * t.cos() - b * t.sin();
            lo = lo.min(v);
            hi = hi.max(v);
        }
        hi - lo
    };
    let span = resid.iter().map(|r| r.abs()).fold(0.0, f64::max).max(1e-6);
    let inner = |a: f64| crate::search::golden_min(&|b| zone(a, b), -span, span, 60).1;
    crate::search::golden_min(&inner, -span, span, 60).1
}

fn feed(test: &Test, run: &RunPoints<'_>) -> Option<f64> {
    let rate = run.rate_hz.filter(|r| *r > 0.0)?;
    let time_s = run.theta.len() as f64 / rate;
    Some(test.test_radius_mm * test.arc().span_deg().to_radians() / time_s * 60.0)
}

/// Evaluates the runs.
/// Also gives each run's own least-squares circle, from which its residual
/// (µm) is made again where needed.
pub(crate) fn evaluate(
    test: &Test,
    runs: &[RunPoints<'_>],
    minimum_zone_too: bool,
) -> Result<(IsoEvaluation, Vec<Fitted>), FitError> {
    let l = test.nominal_length_mm;
    let mut out = IsoEvaluation {
        nominal_radius_mm: test.test_radius_mm,
        arc_deg: test.arc().span_deg(),
        runs: Vec::new(),
        bidirectional: None,
    };
    let (mut own, mut fitted): (Vec<Vec<f64>>, Vec<Fitted>) = (Vec::new(), Vec::new());
    for run in runs {
        let (circle, fit) = lsq_circle(l, &[run]);
        let res = fit.residuals(run);
        let circular = extremes(&[(&run.theta, &res)], |v| v);
        let offset_um = (circle.radius_mm - test.test_radius_mm) * 1000.0;
        let radial = extremes(&[(&run.theta, &res)], |r| r + offset_um);
        out.runs.push(RunEvaluation {
            direction: run.direction,
            samples: run.theta.len(),
            circle,
            circular_deviation_um: circular.max_um - circular.min_um,
            circular,
            radial,
            radial_deviation_um: radial.max_um - radial.min_um,
            minimum_zone_deviation_um: minimum_zone_too.then(|| minimum_zone(&run.theta, &res)),
            calculated_feed_mm_per_min: feed(test, run),
        });
        own.push(res);
        fitted.push(fit);
    }
    let ccw = runs.iter().position(|r| r.direction == Direction::Ccw);
    let cw = runs.iter().position(|r| r.direction == Direction::Cw);
    if let (Some(i), Some(j)) = (ccw, cw) {
        let (circle, fit) = lsq_circle(l, &[&runs[i], &runs[j]]);
        let (ri, rj) = (fit.residuals(&runs[i]), fit.residuals(&runs[j]));
        let circular = extremes(&[(&runs[i].theta, &ri), (&runs[j].theta, &rj)], |v| v);
        drop((ri, rj));
        let g_bi = circular.max_um - circular.min_um;
        let g_max = out.runs[i].circular_deviation_um.max(out.runs[j].circular_deviation_um);
        // CCW residual interpolated at the CW angles (periodic in 360°).
        let (loc, diff) = max_difference(&runs[i].theta, &own[i], &runs[j].theta, &own[j]);
        let mean_radial = 0.5
            * ((out.runs[i].circle.radius_mm - test.test_radius_mm)
                + (out.runs[j].circle.radius_mm - test.test_radius_mm))
            * 1000.0;
        let feeds: Vec<f64> =
            [i, j].iter().filter_map(|&k| out.runs[k].calculated_feed_mm_per_min).collect();
        out.bidirectional = Some(BidirectionalEvaluation {
            circle,
            bidirectional_circular_deviation_um: g_bi,
            circular,
            circular_hysteresis_um: (g_bi - g_max).max(0.0),
            circular_hysteresis_location_deg: loc,
            max_run_difference_um: diff,
            mean_bidirectional_radial_deviation_um: mean_radial,
            calculated_feed_mm_per_min: (feeds.len() == 2).then(|| 0.5 * (feeds[0] + feeds[1])),
        });
    }
    Ok((out, fitted))
}

/// Largest |a(θ) − b(θ)| over b's angles, with a interpolated linearly in
/// angle (periodically for a full circle); returns (location°, value µm).
fn max_difference(ta: &[f64], a: &[f64], tb: &[f64], b: &[f64]) -> (f64, f64) {
    let mut pts: Vec<(f64, f64)> =
        ta.iter().map(|t| wrap(t.to_degrees(), 360.0)).zip(a.iter().copied()).collect();
    pts.sort_by(|x, y| x.0.total_cmp(&y.0));
    if pts.is_empty() {
        return (0.0, 0.0);
    }
    // The first point at or past x, found by walking from the last one: the
    // other run's angles are monotonic, so the walk is short (a binary
    // search mispredicts at every level).
    let mut cursor = 0;
    let mut interp = |x: f64| -> f64 {
        let mut i = cursor;
        while i > 0 && pts[i - 1].0 >= x {
            i -= 1;
        }
        while i < pts.len() && pts[i].0 < x {
            i += 1;
        }
        cursor = i;
        let (p0, p1) = if i == 0 {
            ((pts[pts.len() - 1].0 - 360.0, pts[pts.len() - 1].1), pts[0])
        } else if i == pts.len() {
            (pts[pts.len() - 1], (pts[0].0 + 360.0, pts[0].1))
        } else {
            (pts[i - 1], pts[i])
        };
        let w = if p1.0 > p0.0 { (x - p0.0) / (p1.0 - p0.0) } else { 0.0 };
        p0.1 + w * (p1.1 - p0.1)
    };
    let mut best = (0.0, -1.0);
    for (t, v) in tb.iter().zip(b) {
        let x = wrap(t.to_degrees(), 360.0);
        let d = (interp(x) - v).abs();
        if d > best.1 {
            best = (x, d);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_extremes_are_those_of_the_walk() {
        // Values of few levels (ties everywhere), zeros of both signs, a
        // NaN now and then (first or later), in one part or two of every
        // length around the eight lanes, under the identity and a shift.
        let mut x = 11u64;
        let mut next = || {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            x >> 33
        };
        let level = [-2.0, -0.0, 0.0, 0.5, 3.0, 3.0, -2.0, f64::NAN];
        let bits = |e: Extremes| {
            [e.max_um, e.max_location_deg, e.min_um, e.min_location_deg].map(f64::to_bits)
        };
        for case in 0..400 {
            let n = (case % 23) + 1;
            let with_nan = case % 5 == 0;
            let v: Vec<f64> =
                (0..n).map(|_| level[(next() % if with_nan { 8 } else { 7 }) as usize]).collect();
            let t: Vec<f64> = (0..n).map(|i| 0.1 * i as f64).collect();
            let cut = (next() as usize) % (n + 1);
            let one = [(&t[..], &v[..])];
            let two = [(&t[..cut], &v[..cut]), (&t[cut..], &v[cut..])];
            for parts in [&one[..], &two[..]] {
                for shift in [0.0, 0.25] {
                    let f = |v: f64| v + shift;
                    let (first_t, first_v) = parts
                        .iter()
                        .find_map(|(t, v)| Some((*t.first()?, f(*v.first()?))))
                        .unwrap();
                    let (max, min) = walk(parts, f, (first_v, first_t));
                    let wrap = |t: f64| t.to_degrees().rem_euclid(360.0);
                    let want = Extremes {
                        max_um: max.0,
                        max_location_deg: wrap(max.1),
                        min_um: min.0,
                        min_location_deg: wrap(min.1),
                    };
                    assert_eq!(bits(extremes(parts, f)), bits(want), "{v:?} cut {cut}");
                }
            }
        }
    }

    /// A run whose points lie on the circle of `radius_um` about `centre_um`
    /// (relative to the nominal length `l_um`), over `arc_deg` from 0°.
    fn on_circle(
        l_um: f64,
        centre_um: (f64, f64),
        radius_um: f64,
        arc_deg: f64,
    ) -> RunPoints<'static> {
        let n = 720;
        let theta: Vec<f64> =
            (0..n).map(|k| ((k as f64 + 0.5) * arc_deg / n as f64).to_radians()).collect();
        let (cos, sin): (Vec<f64>, Vec<f64>) = theta.iter().map(|t| (t.cos(), t.sin())).unzip();
        let rho = l_um + radius_um;
        // The distance along the ray from the origin to the circle.
        let dev_um = cos
            .iter()
            .zip(&sin)
            .map(|(c, s)| {
                let cu = centre_um.0 * c + centre_um.1 * s;
                let m2 = centre_um.0.powi(2) + centre_um.1.powi(2);
                cu + (rho * rho - m2 + cu * cu).sqrt() - l_um
            })
            .collect();
        RunPoints {
            direction: Direction::Ccw,
            theta,
            cos,
            sin,
            dev_um: Cow::Owned(dev_um),
            rate_hz: None,
        }
    }

    #[test]
    fn circularity_about_a_circle_centre_is_zero_and_about_another_its_offset_twice() {
        let l_um = 100_000.0;
        let (c, r) = ((5.0, -3.0), 2.0);
        let runs = [on_circle(l_um, c, r, 360.0), on_circle(l_um, c, r + 0.5, 360.0)];
        let g = circularity_about(100.0, &runs, c.0, c.1);
        assert!(g.abs() < 1e-6, "{g}");
        // About the origin the distances run over 2·|c| (to |c|²/L).
        let g0 = circularity_about(100.0, &runs, 0.0, 0.0);
        let want = 2.0 * (c.0 * c.0 + c.1 * c.1).sqrt();
        assert!((g0 - want).abs() < 1e-3, "{g0} against {want}");
        // The larger of the runs, not their pooled range: the second run's
        // larger radius does not widen it.
        let one = circularity_about(100.0, &runs[..1], 0.0, 0.0);
        assert!((g0 - one).abs() < 1e-3, "{g0} against {one}");
        // The least-squares circle of one run finds that centre.
        let (circle, _) = lsq_circle(100.0, &[&runs[0]]);
        assert!((circle.centre_a_um - c.0).abs() < 1e-6 && (circle.centre_b_um - c.1).abs() < 1e-6);
    }
}
