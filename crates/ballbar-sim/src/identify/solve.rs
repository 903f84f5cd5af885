//! The reversal fit's numerics: the cost with each window's offset and
//! slope projected out, argmin's Nelder–Mead on the drive's parameters,
//! and the covariance from the Jacobian at the optimum.

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;

use super::window::{self, Drive, Geometry};
use super::{
    FitValue, ParameterCorrelation, ReversalFit, ReversalFitError, ReversalFitProblem,
    ReversalWindow,
};

/// The optimiser's iterations at most: a 4-parameter simplex converges in
/// well under this from the closed-form start.
const MAX_ITERATIONS: u64 = 400;
/// The simplex's spread of costs at which it stops, relative to the cost
/// at the start.
const COST_TOLERANCE: f64 = 1e-7;
/// Loop gains tried before the simplex, as factors of the start: the
/// one-test start of K is the base drive's, which a real machine need
/// not have.
const K_SCAN: [f64; 9] = [0.3, 0.45, 0.6, 0.8, 1.0, 1.25, 1.6, 2.2, 3.0];
/// Breakaway errors and lost motions tried with each K for a second start,
/// as factors of theirs: those come from the analysis's stick heights and
/// backlash, which on a sticking axis share the stick between them. (The
/// narrow start is the grid's point at 1 and 1.)
const BREAKAWAY_SCAN: [f64; 3] = [0.5, 1.0, 1.5];
/// See [`BREAKAWAY_SCAN`].
const LOST_MOTION_SCAN: [f64; 3] = [0.25, 0.5, 1.0];
/// Central-difference steps of the Jacobian, relative: wider than the
/// staircase the controller samples make of the breakaway.
const JACOBIAN_STEP: f64 = 0.03;
/// The smallest Jacobian step of a length, µm.
const MIN_STEP_UM: f64 = 0.5;
/// Controller phases tried per window, over one period.
const PHASES: usize = 16;
/// Rounds of (phase scan, simplex) at most: each finds the phases of the
/// drive the last found, and the drive for them.
const MAX_ROUNDS: usize = 8;
/// A round that lowers the cost by less than this share ends the search.
const ROUND_GAIN: f64 = 0.02;

/// The free parameters: K always, e_s always, the lost motion of each end
/// that has a window.
#[derive(Clone, Debug)]
struct Layout {
    ends: Vec<usize>,
    fixed_lost_motion_um: [f64; 2],
}

impl Layout {
    fn names(&self) -> Vec<&'static str> {
        let mut n = vec!["k", "breakaway_error"];
        for &e in &self.ends {
            n.push(if e == 0 { "lost_motion_plus" } else { "lost_motion_minus" });
        }
        n
    }

    /// Natural units: K (1/s), e_s (µm), lost motions (µm).
    fn drive(&self, p: &[f64], end: usize, tick_s: f64) -> Drive {
        let mut b = self.fixed_lost_motion_um;
        for (i, &e) in self.ends.iter().enumerate() {
            b[e] = p[2 + i];
        }
        Drive { k_per_s: p[0], breakaway_error_um: p[1], lost_motion_um: b[end], tick_s }
    }
}

#[derive(Clone)]
struct Cost<'a> {
    problem: &'a ReversalFitProblem,
    geometry: Geometry,
    layout: Layout,
    /// Each window's controller phase: when the control samples, s after
    /// the reversal. The trace does not give it; it is scanned between
    /// the simplex's rounds.
    ticks_s: Vec<f64>,
}

impl Cost<'_> {
    /// The optimiser's vector (ln K, the rest as they are) in natural units.
    fn natural(x: &[f64]) -> Vec<f64> {
        let mut p = x.to_vec();
        p[0] = x[0].exp();
        p
    }

    /// The residual of each window after its offset and slope.
    fn residuals(&self, p: &[f64]) -> Vec<f64> {
        let mut out = Vec::new();
        for (w, &tick) in self.problem.windows.iter().zip(&self.ticks_s) {
            out.extend(self.window_residuals(p, w, tick));
        }
        out
    }

    fn window_residuals(&self, p: &[f64], w: &ReversalWindow, tick_s: f64) -> Vec<f64> {
        let drive = self.layout.drive(p, w.end.index(), tick_s);
        let model = window::evaluate(&self.problem.base, &self.geometry, w, &drive);
        let r: Vec<f64> = w.measured_um.iter().zip(&model).map(|(y, m)| y - m).collect();
        detrended(w, &r)
    }

    /// Each window's controller phase that leaves it the least residual
    /// for the drive `p` (natural units), on a grid of the period.
    fn scan_ticks(&mut self, p: &[f64]) -> u64 {
        let period = self.problem.base.params.sampling_period_s;
        let mut evaluations = 0;
        for (i, w) in self.problem.windows.iter().enumerate() {
            let mut best = (f64::INFINITY, self.ticks_s[i]);
            for k in 0..PHASES {
                let tick = period * k as f64 / PHASES as f64;
                let ss: f64 = self.window_residuals(p, w, tick).iter().map(|r| r * r).sum();
                evaluations += 1;
                if ss < best.0 {
                    best = (ss, tick);
                }
            }
            self.ticks_s[i] = best.1;
        }
        evaluations / self.problem.windows.len().max(1) as u64
    }
}

impl CostFunction for Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Self::Param) -> Result<f64, argmin::core::Error> {
        let p = Cost::natural(x);
        if p.iter().any(|v| !v.is_finite()) || p[1] < 0.0 || p[2..].iter().any(|b| *b < 0.0) {
            return Ok(f64::MAX);
        }
        let ss: f64 = self.residuals(&p).iter().map(|r| r * r).sum();
        Ok(if ss.is_finite() { ss } else { f64::MAX })
    }
}

/// `r` less its least-squares line `a + b·φ` over the window.
pub(super) fn detrended(w: &ReversalWindow, r: &[f64]) -> Vec<f64> {
    let phi = &w.past_reversal_deg;
    let n = r.len() as f64;
    let pm = phi.iter().sum::<f64>() / n;
    let rm = r.iter().sum::<f64>() / n;
    let sxx: f64 = phi.iter().map(|p| (p - pm).powi(2)).sum();
    let sxy: f64 = phi.iter().zip(r).map(|(p, y)| (p - pm) * (y - rm)).sum();
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    phi.iter().zip(r).map(|(p, y)| y - rm - b * (p - pm)).collect()
}

pub(super) fn fit(problem: &ReversalFitProblem) -> Result<ReversalFit, ReversalFitError> {
    let s = &problem.start;
    for (name, value) in
        [("start K", s.k_per_s), ("radius", problem.radius_mm), ("feed", problem.feed_mm_per_min)]
    {
        if !(value.is_finite() && value > 0.0) {
            return Err(ReversalFitError::BadStart { name, value });
        }
    }
    let mut ends: Vec<usize> = problem.windows.iter().map(|w| w.end.index()).collect();
    ends.sort_unstable();
    ends.dedup();
    let layout = Layout {
        ends,
        fixed_lost_motion_um: s
            .lost_motion_um
            .map(|b| if b.is_finite() { b.max(0.0) } else { 0.0 }),
    };
    let n_drive = 2 + layout.ends.len();
    let n_nuisance = 2 * problem.windows.len();
    let samples: usize = problem.windows.iter().map(|w| w.measured_um.len()).sum();
    let needed = n_drive + n_nuisance + 1;
    if samples < needed || problem.windows.iter().any(|w| w.measured_um.len() < 3) {
        return Err(ReversalFitError::TooFewSamples { samples, needed });
    }
    let geometry = Geometry {
        radius_mm: problem.radius_mm,
        omega_rad_per_s: problem.feed_mm_per_min / 60.0 / problem.radius_mm,
        axis: problem.axis,
        other_lag_s: problem.other_lag_ms.max(0.0) * 1e-3,
    };
    let mut cost = Cost { problem, geometry, layout, ticks_s: vec![0.0; problem.windows.len()] };
    let e0 = if s.breakaway_error_um.is_finite() { s.breakaway_error_um.max(0.0) } else { 0.0 };
    let mut x = vec![s.k_per_s.ln(), e0];
    x.extend(cost.layout.ends.iter().map(|&e| cost.layout.fixed_lost_motion_um[e]));
    // Two starts: the best of K alone, the rest at its start, and the best
    // of K with the breakaway error and the lost motions; the simplex from
    // each, the lower end kept (the cost has more than one minimum).
    let mut evaluations = 0u64;
    let (narrow, wide) = scan(&mut cost, &x, s.k_per_s, &mut evaluations)?;
    let mut end = descend(&mut cost, narrow.clone(), &mut evaluations)?;
    if wide.x != narrow.x {
        let other = descend(&mut cost, wide, &mut evaluations)?;
        if other.cost < end.cost {
            end = other;
        }
    }
    cost.ticks_s = end.ticks_s;
    let p = Cost::natural(&end.x);
    report(&cost, &p, samples, evaluations)
}

/// A point of the search: the optimiser's vector, its cost and the
/// windows' phases it was found with.
#[derive(Clone, Debug)]
struct Point {
    cost: f64,
    x: Vec<f64>,
    ticks_s: Vec<f64>,
}

/// The grid about `x`: K at each [`K_SCAN`] factor of `k_start`, e_s and
/// the lost motions at each [`BREAKAWAY_SCAN`] and [`LOST_MOTION_SCAN`]
/// factor, each point with its phases (a point that repeats one already
/// tried is skipped). The best with e_s and the lost motions at their
/// start, and the best of all.
fn scan(
    cost: &mut Cost,
    x: &[f64],
    k_start: f64,
    evaluations: &mut u64,
) -> Result<(Point, Point), ReversalFitError> {
    let none = || Point { cost: f64::MAX, x: x.to_vec(), ticks_s: cost.ticks_s.clone() };
    let (mut narrow, mut wide) = (none(), none());
    for f in K_SCAN {
        let mut tried: Vec<Point> = Vec::new();
        for g in BREAKAWAY_SCAN {
            for h in LOST_MOTION_SCAN {
                let mut xk = x.to_vec();
                xk[0] = (k_start * f).ln();
                xk[1] *= g;
                for b in &mut xk[2..] {
                    *b *= h;
                }
                // A start of zero makes several factors the same point.
                let p = match tried.iter().find(|q| q.x == xk) {
                    Some(q) => q.clone(),
                    None => {
                        *evaluations += cost.scan_ticks(&Cost::natural(&xk));
                        let c = cost.cost(&xk).map_err(optimiser)?;
                        *evaluations += 1;
                        let p = Point { cost: c, x: xk, ticks_s: cost.ticks_s.clone() };
                        tried.push(p.clone());
                        p
                    }
                };
                let at_start = g.to_bits() == 1f64.to_bits() && h.to_bits() == 1f64.to_bits();
                if at_start && p.cost < narrow.cost {
                    narrow = p.clone();
                }
                if p.cost < wide.cost {
                    wide = p;
                }
            }
        }
    }
    Ok((narrow, wide))
}

/// Rounds of (phase scan, simplex) from `start` until a round gains less
/// than [`ROUND_GAIN`].
fn descend(
    cost: &mut Cost,
    start: Point,
    evaluations: &mut u64,
) -> Result<Point, ReversalFitError> {
    let (mut c, mut x) = (start.cost, start.x);
    cost.ticks_s = start.ticks_s;
    for round in 0..MAX_ROUNDS {
        let before = c;
        if round > 0 {
            *evaluations += cost.scan_ticks(&Cost::natural(&x));
        }
        let mut simplex = vec![x.clone()];
        for i in 0..x.len() {
            let mut v = x.clone();
            v[i] += if i == 0 { 0.15 } else { (0.15 * x[i].abs()).max(3.0) };
            simplex.push(v);
        }
        let tol = COST_TOLERANCE * c.max(f64::MIN_POSITIVE);
        let solver = NelderMead::new(simplex).with_sd_tolerance(tol).map_err(optimiser)?;
        let result = Executor::new(cost.clone(), solver)
            .configure(|st| st.max_iters(MAX_ITERATIONS))
            .run()
            .map_err(optimiser)?;
        *evaluations += result.problem.counts.values().sum::<u64>();
        if let Some(b) = result.state().get_best_param() {
            x = b.clone();
        }
        c = result.state().get_best_cost();
        if round > 0 && c > (1.0 - ROUND_GAIN) * before {
            break;
        }
    }
    Ok(Point { cost: c, x, ticks_s: cost.ticks_s.clone() })
}

fn optimiser(e: impl std::fmt::Display) -> ReversalFitError {
    ReversalFitError::Optimiser(e.to_string())
}

/// Values, standard errors and correlations at the optimum `p`.
fn report(
    cost: &Cost,
    p: &[f64],
    samples: usize,
    evaluations: u64,
) -> Result<ReversalFit, ReversalFitError> {
    let r0 = cost.residuals(p);
    let n_drive = p.len();
    let windows = &cost.problem.windows;
    let n_par = n_drive + 2 * windows.len();
    // Columns: the drive's by central differences of the modelled trace
    // (the residual's negative), then each window's offset and slope.
    let mut cols: Vec<Vec<f64>> = Vec::with_capacity(n_par);
    for i in 0..n_drive {
        let step = if i == 0 {
            JACOBIAN_STEP * p[0]
        } else {
            (JACOBIAN_STEP * p[i].abs()).max(MIN_STEP_UM)
        };
        let (mut hi, mut lo) = (p.to_vec(), p.to_vec());
        hi[i] += step;
        lo[i] = (lo[i] - step).max(0.0);
        let width = hi[i] - lo[i];
        let (m_hi, m_lo) = (raw_model(cost, &hi), raw_model(cost, &lo));
        cols.push(m_hi.iter().zip(&m_lo).map(|(a, b)| (a - b) / width).collect());
    }
    let mut offset = 0;
    for w in windows {
        let n = w.measured_um.len();
        for k in 0..2 {
            let mut c = vec![0.0; samples];
            for (j, phi) in w.past_reversal_deg.iter().enumerate() {
                c[offset + j] = if k == 0 { 1.0 } else { *phi };
            }
            cols.push(c);
        }
        offset += n;
    }
    let mut jtj = vec![vec![0.0; n_par]; n_par];
    for i in 0..n_par {
        for j in 0..=i {
            let v: f64 = cols[i].iter().zip(&cols[j]).map(|(a, b)| a * b).sum();
            jtj[i][j] = v;
            jtj[j][i] = v;
        }
    }
    let inv = invert_spd(&jtj).ok_or(ReversalFitError::Singular)?;
    let rss: f64 = r0.iter().map(|r| r * r).sum();
    let dof = samples.saturating_sub(n_par).max(1) as f64;
    let s2 = rss / dof;
    let sd: Vec<f64> = (0..n_drive).map(|i| (s2 * inv[i][i]).max(0.0).sqrt()).collect();
    let names = cost.layout.names();
    let mut correlations = Vec::new();
    for i in 0..n_drive {
        for j in i + 1..n_drive {
            let v = inv[i][j] / (inv[i][i] * inv[j][j]).sqrt();
            correlations.push(ParameterCorrelation { a: names[i], b: names[j], value: v });
        }
    }
    let d = cost.problem.base.params.derived();
    // µm·(1/s) → mm/s; N·m = (mm/s·10⁻³) / (K2·Kg).
    let (k, e) = (p[0], p[1]);
    let cov_ke = s2 * inv[0][1];
    let speed = k * e * 1e-3;
    let speed_sd =
        1e-3 * ((e * sd[0]).powi(2) + (k * sd[1]).powi(2) + 2.0 * k * e * cov_ke).max(0.0).sqrt();
    let per = 1e-3 / (d.k2_rad_per_n_m_s * d.kg_m_per_rad);
    let mut lost = [None, None];
    for (i, &end) in cost.layout.ends.iter().enumerate() {
        lost[end] = Some(FitValue { value: p[2 + i], std_err: sd[2 + i] });
    }
    Ok(ReversalFit {
        k_per_s: FitValue { value: k, std_err: sd[0] },
        breakaway_error_um: FitValue { value: e, std_err: sd[1] },
        static_friction_speed_mm_per_s: FitValue { value: speed, std_err: speed_sd },
        static_friction_nm: FitValue { value: speed * per, std_err: speed_sd * per },
        lost_motion_um: lost,
        correlations,
        residual_rms_um: (rss / samples as f64).sqrt(),
        samples,
        evaluations,
    })
}

/// The modelled trace of every window, concatenated, µm.
fn raw_model(cost: &Cost, p: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    for (w, &tick) in cost.problem.windows.iter().zip(&cost.ticks_s) {
        let drive = cost.layout.drive(p, w.end.index(), tick);
        out.extend(window::evaluate(&cost.problem.base, &cost.geometry, w, &drive));
    }
    out
}

/// The inverse of a symmetric positive-definite matrix by Cholesky, or
/// `None` when a pivot is not positive. Scaled to unit diagonal first: the
/// columns' units differ by orders of magnitude.
fn invert_spd(a: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
    let n = a.len();
    let scale: Vec<f64> = (0..n).map(|i| a[i][i].sqrt()).collect();
    if scale.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return None;
    }
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let v =
                a[i][j] / (scale[i] * scale[j]) - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                if v <= 1e-12 {
                    return None;
                }
                l[i][i] = v.sqrt();
            } else {
                l[i][j] = v / l[j][j];
            }
        }
    }
    // Columns of L⁻¹, then (L⁻¹)ᵀ·L⁻¹.
    let mut li = vec![vec![0.0; n]; n];
    for i in 0..n {
        // Row i of L⁻¹ from the rows above it.
        let row: Vec<f64> = (0..n)
            .map(|c| {
                if c > i {
                    return 0.0;
                }
                let unit = if i == c { 1.0 } else { 0.0 };
                (unit - (c..i).map(|k| l[i][k] * li[k][c]).sum::<f64>()) / l[i][i]
            })
            .collect();
        li[i] = row;
    }
    let mut inv = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..n {
            let v: f64 = (i.max(j)..n).map(|k| li[k][i] * li[k][j]).sum();
            inv[i][j] = v / (scale[i] * scale[j]);
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_inverse_of_a_known_matrix() {
        // [[4, 2], [2, 3]]⁻¹ = [[3, −2], [−2, 4]] / 8.
        let inv = invert_spd(&[vec![4.0, 2.0], vec![2.0, 3.0]]).unwrap();
        let want = [[0.375, -0.25], [-0.25, 0.5]];
        for i in 0..2 {
            for j in 0..2 {
                assert!((inv[i][j] - want[i][j]).abs() < 1e-12, "{i}{j}: {}", inv[i][j]);
            }
        }
        assert!(invert_spd(&[vec![1.0, 1.0], vec![1.0, 1.0]]).is_none());
    }
}
