//! The cyclic terms' 2×2 least-squares problems laid out for the pitch and
//! lag searches: the samples' cos θ and sin θ once per axis ([`Unlagged`]),
//! and for one lag each sample's projection on the axis with its deviation
//! ([`CyclicScan`]), whose residual after the cyclic term and its first two
//! derivatives come from one pass of [`cyclic_sums`] per candidate.

use std::borrow::Cow;

use ballbar_data::Direction;

use super::{golden_min, newton_min};
use crate::axis::Axis;
use crate::iso::RunPoints;
use crate::kernels::{by, cyclic_sums};
use crate::model::Lag;
#[cfg(test)]
use crate::model::Sample;

/// The inputs of one axis's cyclic 2×2 problems for one lag laid out flat, so a
/// pitch search reads 16 bytes per sample per candidate instead of the whole
/// sample: each sample's projection on the axis (at the lagged angle) and
/// its deviation, in blocks of consecutive samples of one direction.
pub(super) struct CyclicScan<'a> {
    /// Per block: its samples `lo..hi`, its direction, the projections
    /// (borrowed from [`Unlagged`] at no lag) and their derivative by the
    /// lag for the lag's Newton steps (empty where not asked for).
    blocks: Vec<Block<'a>>,
    y: &'a [f64],
    radius_mm: f64,
}

/// Consecutive samples `lo..hi` of one direction `d` with two arrays over
/// them: cos θ and sin θ in [`Unlagged`], the projections and their
/// derivative by the lag in [`CyclicScan`].
struct Block<'a> {
    lo: usize,
    hi: usize,
    d: Direction,
    first: Cow<'a, [f64]>,
    second: Cow<'a, [f64]>,
}

/// The samples' cos θ and sin θ, in blocks of consecutive samples of one
/// direction, from which either axis's projections at any lag follow by
/// angle addition without reading the samples again: at lag φ the
/// projection is `u·cos φ + v·sin φ` and its derivative by φ is
/// `v·cos φ − u·sin φ` (for A `u = cos θ`, `v = d·sin θ`; for B
/// `u = sin θ`, `v = −d·cos θ`), the same bits as [`Lag::turn`] since
/// d = ±1 only changes signs. A block that is one run borrows the run's
/// own cos θ and sin θ.
pub(crate) struct Unlagged<'a> {
    /// Per block: its samples `lo..hi`, its direction, cos θ and sin θ.
    blocks: Vec<Block<'a>>,
}

impl<'a> Unlagged<'a> {
    /// From the runs in the order the design lays out their samples: runs
    /// of one direction in a row make one block (copied together).
    pub(crate) fn of_runs(runs: &'a [RunPoints<'_>]) -> Unlagged<'a> {
        let mut blocks = Vec::new();
        let mut lo = 0;
        for group in runs.chunk_by(|a, b| a.direction == b.direction) {
            let d = group[0].direction;
            let n: usize = group.iter().map(|r| r.theta.len()).sum();
            let (cos, sin) = match group {
                [r] => {
                    (Cow::Borrowed(&r.cos[..r.theta.len()]), Cow::Borrowed(&r.sin[..r.theta.len()]))
                }
                _ => (
                    Cow::Owned(
                        group.iter().flat_map(|r| &r.cos[..r.theta.len()]).copied().collect(),
                    ),
                    Cow::Owned(
                        group.iter().flat_map(|r| &r.sin[..r.theta.len()]).copied().collect(),
                    ),
                ),
            };
            blocks.push(Block { lo, hi: lo + n, d, first: cos, second: sin });
            lo += n;
        }
        Unlagged { blocks }
    }

    /// From the samples, copying their cos θ and sin θ.
    #[cfg(test)]
    pub(super) fn of_samples(samples: &[Sample]) -> Unlagged<'static> {
        let mut blocks = Vec::new();
        let mut lo = 0;
        for run in samples.chunk_by(|a, b| (a.d < 0.0) == (b.d < 0.0)) {
            let d = if run[0].d < 0.0 { Direction::Cw } else { Direction::Ccw };
            let cos = Cow::Owned(run.iter().map(|s| s.cos).collect());
            let sin = Cow::Owned(run.iter().map(|s| s.sin).collect());
            blocks.push(Block { lo, hi: lo + run.len(), d, first: cos, second: sin });
            lo += run.len();
        }
        Unlagged { blocks }
    }
}

impl<'a> CyclicScan<'a> {
    #[cfg(test)]
    pub(super) fn new(
        axis: Axis,
        samples: &[Sample],
        y: &'a [f64],
        radius_mm: f64,
        lag: Lag,
    ) -> CyclicScan<'a> {
        let un = Unlagged::of_samples(samples);
        let scan = CyclicScan::at_lag(&un, axis, y, radius_mm, lag, true);
        let own = |c: Cow<'_, [f64]>| -> Cow<'a, [f64]> { Cow::Owned(c.into_owned()) };
        let blocks = scan.blocks.into_iter().map(|b| Block {
            first: own(b.first),
            second: own(b.second),
            ..b
        });
        CyclicScan { blocks: blocks.collect(), y, radius_mm }
    }

    /// The scan of `axis` at `lag` from the cos θ and sin θ at none (the
    /// projections borrowed at none), with the projections' derivative by
    /// the lag where `by_lag`.
    pub(super) fn at_lag(
        un: &'a Unlagged<'_>,
        axis: Axis,
        y: &'a [f64],
        radius_mm: f64,
        lag: Lag,
        by_lag: bool,
    ) -> CyclicScan<'a> {
        let (c, s) = lag.cos_sin();
        let blocks = un
            .blocks
            .iter()
            .map(|b| {
                let (cos, sin) = (&b.first[..], &b.second[..]);
                let (u, w) = if axis == Axis::A { (cos, sin) } else { (sin, cos) };
                // v = d·sin θ for A, −(d·cos θ) for B: a product by ±1,
                // exact either way, so (−d)·cos θ has the same bits.
                let dv = if axis == Axis::A { b.d.sign() } else { -b.d.sign() };
                let v = |w: f64| dv * w;
                let (proj, dproj): (Cow<'a, [f64]>, Cow<'a, [f64]>) = if lag.rad == 0.0 {
                    let dproj = if by_lag { w.iter().map(|&w| v(w)).collect() } else { Vec::new() };
                    (Cow::Borrowed(u), Cow::Owned(dproj))
                } else {
                    let proj = u.iter().zip(w).map(|(&u, &w)| u * c + v(w) * s).collect();
                    let dproj = if by_lag {
                        u.iter().zip(w).map(|(&u, &w)| v(w) * c - u * s).collect()
                    } else {
                        Vec::new()
                    };
                    (Cow::Owned(proj), Cow::Owned(dproj))
                };
                Block { lo: b.lo, hi: b.hi, d: b.d, first: proj, second: dproj }
            })
            .collect();
        CyclicScan { blocks, y, radius_mm }
    }

    /// The sums of [`cyclic_sums`] per direction (CCW, CW).
    fn sums<const M: u8>(&self, omega: f64) -> [[f64; 16]; 2] {
        let mut sums = [[0.0f64; 16]; 2];
        for b in &self.blocks {
            let dproj = if M == by::PROJ { &b.second[..] } else { &[][..] };
            let got = cyclic_sums::<M>(&b.first, dproj, &self.y[b.lo..b.hi], omega);
            for (acc, v) in sums[usize::from(b.d == Direction::Cw)].iter_mut().zip(got) {
                *acc += v;
            }
        }
        sums
    }

    /// The residual sum of squares of the runs `dirs` after the cyclic term
    /// of pitch `pitch_mm`.
    pub(super) fn rss(&self, dirs: &[Direction], pitch_mm: f64) -> f64 {
        self.rss_d::<{ by::NONE }>(dirs, self.omega(pitch_mm)).0
    }

    /// The phase rate ω = 2πR/p of pitch `pitch_mm` (phase = ω·projection).
    pub(super) fn omega(&self, pitch_mm: f64) -> f64 {
        std::f64::consts::TAU / pitch_mm * self.radius_mm
    }

    /// The residual sum of squares at phase rate `omega`, with its first
    /// and second derivatives by what `M` names (zero for
    /// [`by::NONE`]): per run `E = N/D` with `N = B·U² − 2C·U·V + S·V²`
    /// and `D = S·B − C²` (S = Σa², C = Σab, B = Σb², U = Σya, V = Σyb),
    /// differentiated by the product rule.
    pub(super) fn rss_d<const M: u8>(&self, dirs: &[Direction], omega: f64) -> (f64, f64, f64) {
        let sums = self.sums::<M>(omega);
        let (mut rss, mut g, mut h) = (0.0, 0.0, 0.0);
        for &d in dirs {
            let t = sums[usize::from(d == Direction::Cw)];
            let [s, c, b, u, v, yy] = [t[0], t[1], t[2], t[3], t[4], t[5]];
            rss += yy;
            let den = s * b - c * c;
            if den.is_nan() || den <= 1e-12 * (s * b).max(f64::MIN_POSITIVE) {
                continue;
            }
            let (s1, c1, b1, u1, v1) = (2.0 * t[6], t[7], 2.0 * t[8], t[9], t[10]);
            let (s2, c2, b2, u2, v2) = (2.0 * t[11], t[12], 2.0 * t[13], t[14], t[15]);
            let n0 = b * u * u - 2.0 * c * u * v + s * v * v;
            let e0 = n0 / den;
            rss -= e0;
            if M == by::NONE {
                continue;
            }
            let n1 = b1 * u * u + 2.0 * b * u * u1 - 2.0 * (c1 * u * v + c * u1 * v + c * u * v1)
                + s1 * v * v
                + 2.0 * s * v * v1;
            let n2 = b2 * u * u + 4.0 * b1 * u * u1 + 2.0 * b * (u1 * u1 + u * u2)
                - 2.0
                    * (c2 * u * v
                        + c * u2 * v
                        + c * u * v2
                        + 2.0 * (c1 * u1 * v + c1 * u * v1 + c * u1 * v1))
                + s2 * v * v
                + 4.0 * s1 * v * v1
                + 2.0 * s * (v1 * v1 + v * v2);
            let d1 = s1 * b + s * b1 - 2.0 * c * c1;
            let d2 = s2 * b + 2.0 * s1 * b1 + s * b2 - 2.0 * (c1 * c1 + c * c2);
            let e1 = (n1 - e0 * d1) / den;
            let e2 = (n2 - 2.0 * e1 * d1 - e0 * d2) / den;
            g -= e1;
            h -= e2;
        }
        (rss, g, h)
    }

    /// The residual and its first two derivatives by ω at the phase rate
    /// of pitch `pitch_mm` ([`CyclicScan::rss_d`]).
    pub(super) fn at_pitch(&self, dirs: &[Direction], pitch_mm: f64) -> (f64, f64, f64) {
        self.rss_d::<{ by::OMEGA }>(dirs, self.omega(pitch_mm))
    }

    /// The pitch within `[lo_mm, hi_mm]` that leaves the least residual,
    /// by Newton's method on ω from `start_mm` (whose values `at_start`,
    /// [`CyclicScan::at_pitch`], may be known), with golden section (then
    /// polished by Newton) where the residual is not convex there or a step
    /// leaves the bracket.
    pub(super) fn refine_pitch(
        &self,
        dirs: &[Direction],
        start_mm: f64,
        at_start: Option<(f64, f64, f64)>,
        (lo_mm, hi_mm): (f64, f64),
    ) -> (f64, f64) {
        let bracket = (self.omega(hi_mm), self.omega(lo_mm));
        let newton = |w: f64, at_w| {
            newton_min(&|w| self.rss_d::<{ by::OMEGA }>(dirs, w), w, at_w, bracket, 1e-4 * w)
                .map(|(w, r)| (std::f64::consts::TAU * self.radius_mm / w, r))
        };
        if let Some(found) = newton(self.omega(start_mm), at_start) {
            return found;
        }
        let (p, r) = golden_min(&|p| self.rss(dirs, p), lo_mm, hi_mm, 7);
        newton(self.omega(p), None).filter(|f| f.1 <= r).unwrap_or((p, r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::full_circle;

    #[test]
    fn the_pitch_residual_has_the_derivatives_newton_uses() {
        // One axis's cyclic error (3.7 mm, different phases per run) with a
        // smooth disturbance, both runs of a full circle of R = 100 mm.
        let n = 800;
        let samples = full_circle(n);
        let y: Vec<f64> = samples
            .iter()
            .map(|s| {
                let x = 100.0 * s.cos;
                s.cos * (std::f64::consts::TAU * x / 3.7 + 0.4 * s.d).sin() + 0.3 * s.h()[1]
            })
            .collect();
        let scan = CyclicScan::new(Axis::A, &samples, &y, 100.0, Lag::new(0.0));
        let dirs = Direction::ALL;
        for pitch in [3.65, 3.7, 3.74, 5.0] {
            let w = scan.omega(pitch);
            let (rss, g, h) = scan.rss_d::<{ by::OMEGA }>(&dirs, w);
            assert!((rss - scan.rss(&dirs, pitch)).abs() < 1e-9 * rss.max(1.0));
            let f = |w: f64| scan.rss_d::<{ by::OMEGA }>(&dirs, w).0;
            let e = 1e-4;
            let g_fd = (f(w + e) - f(w - e)) / (2.0 * e);
            let h_fd = (f(w + e) - 2.0 * f(w) + f(w - e)) / (e * e);
            assert!((g - g_fd).abs() < 1e-5 * (1.0 + g.abs()), "at {pitch}: {g} vs {g_fd}");
            assert!((h - h_fd).abs() < 1e-3 * (1.0 + h.abs()), "at {pitch}: {h} vs {h_fd}");
        }
        // Newton's answer is the minimum golden section approaches, from
        // anywhere in the bracket the spectrum gives (±1 bin of 4× padding:
        // 800 mm / 217 to 800 mm / 215), where the residual is unimodal.
        let bracket = (800.0 / 217.0, 800.0 / 215.0);
        let (pg, rg) = crate::search::golden_min(&|p| scan.rss(&dirs, p), bracket.0, bracket.1, 60);
        assert!((pg - 3.7).abs() < 1e-3, "{pg}");
        for start in [3.699, 3.69, 3.687, 3.714] {
            let (p, r) = scan.refine_pitch(&dirs, start, None, bracket);
            // The last step is the quadratic model's: pitch within 1e-6 mm,
            // residual within 1e-6 of its own.
            assert!(
                (p - pg).abs() < 1e-6 && (r - rg).abs() < 1e-6 * rg,
                "{p} ({r}) vs {pg} ({rg})"
            );
        }
    }

    #[test]
    fn projections_at_a_lag_are_those_of_the_lagged_angle() {
        // Both axes, both runs, lags of either sign and none: the angle
        // addition from the unlagged projections gives Lag::turn's bits,
        // and the derivative by the lag is the turned angle's.
        let samples = full_circle(500);
        let y = vec![0.0; samples.len()];
        // The same from the runs' own cos θ and sin θ, borrowed.
        let runs: Vec<RunPoints<'_>> = samples
            .chunk_by(|a, b| (a.d > 0.0) == (b.d > 0.0))
            .map(|run| RunPoints {
                direction: if run[0].d > 0.0 {
                    ballbar_data::Direction::Ccw
                } else {
                    ballbar_data::Direction::Cw
                },
                theta: run.iter().map(|s| s.theta).collect(),
                cos: run.iter().map(|s| s.cos).collect(),
                sin: run.iter().map(|s| s.sin).collect(),
                dev_um: vec![0.0; run.len()].into(),
                rate_hz: None,
            })
            .collect();
        let flat = |scan: &CyclicScan<'_>, dp: bool| -> Vec<f64> {
            scan.blocks
                .iter()
                .flat_map(|b| if dp { b.second.to_vec() } else { b.first.to_vec() })
                .collect()
        };
        let (un, of_runs) = (Unlagged::of_samples(&samples), Unlagged::of_runs(&runs));
        assert!(of_runs.blocks.iter().all(|b| matches!(b.first, Cow::Borrowed(_))));
        for axis in Axis::ALL {
            for rad in [0.0, 0.013, -0.4, 1.1] {
                let lag = Lag::new(rad);
                let scan = CyclicScan::at_lag(&un, axis, &y, 100.0, lag, true);
                let (proj, dproj) = (flat(&scan, false), flat(&scan, true));
                for (i, smp) in samples.iter().enumerate() {
                    let (c, s) = lag.turn(smp);
                    let (p, dp) = if axis == Axis::A { (c, smp.d * s) } else { (s, -(smp.d * c)) };
                    assert_eq!(proj[i].to_bits(), p.to_bits(), "axis {axis:?}, lag {rad}, {i}");
                    assert_eq!(dproj[i].to_bits(), dp.to_bits(), "axis {axis:?}, lag {rad}, {i}");
                }
                let borrowed = CyclicScan::at_lag(&of_runs, axis, &y, 100.0, lag, true);
                let same = |a: Vec<f64>, b: Vec<f64>| {
                    a.len() == b.len() && a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits())
                };
                assert!(same(flat(&borrowed, false), proj) && same(flat(&borrowed, true), dproj));
                // Without the derivative, the same projections and none of it.
                let plain = CyclicScan::at_lag(&un, axis, &y, 100.0, lag, false);
                assert!(same(flat(&plain, false), flat(&scan, false)));
                assert!(plain.blocks.iter().all(|b| b.second.is_empty()));
            }
        }
    }
}
