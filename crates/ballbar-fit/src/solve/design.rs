//! The design's columns from the samples: any column by [`basis`] at
//! each sample ([`column`](fn@column)), and the geometry-only columns and the plain
//! backlash steps from the samples' coordinates as arrays
//! ([`Coordinates`], [`fill`]), bit for bit the basis (tested), in loops
//! the compiler vectorises.

use ballbar_data::Direction;

use crate::axis::{Axis, End, PerAxis};
use crate::kernels::{Kernel, dispatch};
use crate::model::{Param, Sample, Shape, basis, in_run, step_side};

/// One column of the design.
pub(super) fn column(p: Param, samples: &[Sample], shape: &Shape) -> Vec<f64> {
    // Each kind named once more, so that each loop sees a constant kind;
    // plain loops, which the compiler keeps inline where an iterator chain
    // per arm was left as calls.
    macro_rules! of {
        ($p:expr) => {{
            let p = $p;
            let mut out = vec![0.0; samples.len()];
            for (o, s) in out.iter_mut().zip(samples) {
                *o = basis(p, s, shape);
            }
            out
        }};
    }
    match p {
        Param::Radius { run } => of!(Param::Radius { run }),
        Param::CentreA { run } => of!(Param::CentreA { run }),
        Param::CentreB { run } => of!(Param::CentreB { run }),
        Param::Cos2 => of!(Param::Cos2),
        Param::Sin2 => of!(Param::Sin2),
        Param::DirSin2 => of!(Param::DirSin2),
        Param::StraightA => of!(Param::StraightA),
        Param::StraightB => of!(Param::StraightB),
        Param::Sin4 => of!(Param::Sin4),
        Param::Backlash { axis, end } => of!(Param::Backlash { axis, end }),
        Param::LateralPlay { axis } => of!(Param::LateralPlay { axis }),
        Param::Spike { axis, end } => of!(Param::Spike { axis, end }),
        Param::Cyclic { axis, run, cos } => of!(Param::Cyclic { axis, run, cos }),
        Param::Drift => of!(Param::Drift),
    }
}

/// The samples' coordinates as arrays, from which the geometry-only columns
/// and the plain backlash steps are made ([`fill`]): cos θ, sin θ and the
/// time, and the direction by runs of consecutive samples.
#[derive(Debug, Default)]
pub(super) struct Coordinates {
    cos: Vec<f64>,
    sin: Vec<f64>,
    t_min: Vec<f64>,
    /// Consecutive samples `lo..hi` of one direction `d`.
    runs: Vec<(usize, usize, f64)>,
    /// The shape's axes whose backlash step holds over the whole arc.
    whole_step: PerAxis<bool>,
}

impl Coordinates {
    /// The coordinates of `samples`, for the backlash steps of `shape`.
    pub(super) fn of(samples: &[Sample], shape: &Shape) -> Coordinates {
        let mut runs = Vec::new();
        let mut lo = 0;
        for run in samples.chunk_by(|a, b| a.d.to_bits() == b.d.to_bits()) {
            runs.push((lo, lo + run.len(), run[0].d));
            lo += run.len();
        }
        Coordinates {
            cos: samples.iter().map(|s| s.cos).collect(),
            sin: samples.iter().map(|s| s.sin).collect(),
            t_min: samples.iter().map(|s| s.t_min).collect(),
            runs,
            whole_step: shape.whole_step,
        }
    }

    pub(super) fn len(&self) -> usize {
        self.cos.len()
    }
}

/// Whether column `p` is made from the coordinates alone ([`fill`]; for a
/// backlash, its plain step).
fn is_made(p: Param) -> bool {
    !matches!(p, Param::Spike { .. } | Param::Cyclic { .. })
}

/// The values of geometry-only column `p` (for a backlash, its plain step,
/// no take-up zone) at the samples `lo..hi`, appended to `out`: [`basis`]'s
/// formula, operation for operation (the same bits, tested), in loops over
/// plain arrays compiled inside pulp's dispatch, which the compiler
/// vectorises where the samples' records defeat it. Zero for the spikes
/// and cyclic errors, which are not made so.
pub(super) fn fill(p: Param, x: &Coordinates, lo: usize, hi: usize, out: &mut Vec<f64>) {
    struct Op<'a>(Param, &'a [f64], &'a [f64], &'a [f64], f64, PerAxis<bool>, &'a mut Vec<f64>);
    impl Kernel for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn run<S: pulp::Simd>(self, _: S) {
            use crate::model::sign;
            let Op(p, c, s, t, d, whole_step, out) = self;
            // Each kind its own loop.
            macro_rules! each {
                (|$c:ident, $s:ident, $t:ident| $e:expr) => {
                    out.extend(c.iter().zip(s).map(|(&$c, &$s)| $e))
                };
            }
            let on = |run: Direction| if in_run(run, d) { 1.0 } else { 0.0 };
            match p {
                Param::Radius { run } => out.resize(out.len() + c.len(), on(run)),
                Param::CentreA { run } => each!(|c, _s, _t| c * on(run)),
                Param::CentreB { run } => each!(|_c, s, _t| s * on(run)),
                Param::Cos2 => each!(|c, _s, _t| 2.0 * c * c - 1.0),
                Param::Sin2 => each!(|c, s, _t| 2.0 * s * c),
                Param::DirSin2 => each!(|c, s, _t| d * (2.0 * s * c)),
                Param::StraightA => each!(|_c, s, _t| -(s * (3.0 - 4.0 * s * s)) / 4.0),
                Param::StraightB => each!(|c, _s, _t| c * (4.0 * c * c - 3.0) / 4.0),
                Param::Sin4 => {
                    each!(|c, s, _t| 0.5 * d * (2.0 * (2.0 * s * c) * (2.0 * c * c - 1.0)))
                }
                Param::LateralPlay { axis: Axis::A } => each!(|c, _s, _t| 0.5 * d * c.abs()),
                Param::LateralPlay { axis: Axis::B } => each!(|_c, s, _t| 0.5 * d * s.abs()),
                Param::Drift => out.extend_from_slice(t),
                Param::Backlash { axis, end } => {
                    // The axis's own projection and the other's, whose sign
                    // the step takes.
                    let half = if axis == Axis::A { 0.5 } else { -0.5 };
                    let whole = whole_step[axis];
                    let step = |own: f64, other: f64| {
                        half * d * sign(other) * own * step_side(own, end, whole)
                    };
                    match axis {
                        Axis::A => each!(|c, s, _t| step(c, s)),
                        Axis::B => each!(|c, s, _t| step(s, c)),
                    }
                }
                Param::Spike { .. } | Param::Cyclic { .. } => out.resize(out.len() + c.len(), 0.0),
            }
        }
    }
    let first = x.runs.partition_point(|&(_, e, _)| e <= lo);
    for &(a, e, d) in x.runs[first..].iter().take_while(|(a, _, _)| *a < hi) {
        let (a, e) = (a.max(lo), e.min(hi));
        let (c, s, t) = (&x.cos[a..e], &x.sin[a..e], &x.t_min[a..e]);
        dispatch(Op(p, c, s, t, d, x.whole_step, out));
    }
}

/// Whether `p`'s column is made from the geometry alone (not shaped by a
/// constant found from the data).
pub(super) fn is_geometry(p: Param) -> bool {
    is_made(p) && !matches!(p, Param::Backlash { .. })
}

/// The column of a geometry-only parameter ([`fill`]) over the samples
/// outside which it is zero, and the first of them: a run's radius and
/// centre over that run, the others over every sample; `None` for the
/// shaped parameters.
pub(super) fn geometry_column(p: Param, x: &Coordinates) -> Option<(usize, Vec<f64>)> {
    if !is_geometry(p) {
        return None;
    }
    let (lo, hi) = match p {
        Param::Radius { run } | Param::CentreA { run } | Param::CentreB { run } => {
            // The runs of that direction, and those between them.
            let mine = x.runs.iter().filter(|r| in_run(run, r.2));
            mine.fold(None, |w: Option<(usize, usize)>, &(a, e, _)| {
                Some(w.map_or((a, e), |(lo, hi)| (lo.min(a), hi.max(e))))
            })
            .unwrap_or((0, 0))
        }
        _ => (0, x.len()),
    };
    let mut v = Vec::with_capacity(hi - lo);
    fill(p, x, lo, hi, &mut v);
    Some((lo, v))
}

/// The backlash column of (`axis`, `end`) as a plain step (no take-up
/// zone) ([`fill`]).
pub(super) fn step_column(axis: Axis, end: End, x: &Coordinates) -> Vec<f64> {
    let mut v = Vec::with_capacity(x.len());
    fill(Param::Backlash { axis, end }, x, 0, x.len(), &mut v);
    v
}

/// Both runs of a full circle from 45°, `n` samples each, the time from
/// −½ to ½ over each run (for the tests).
#[cfg(test)]
pub(crate) fn full_circle(n: usize) -> Vec<Sample> {
    (0..2 * n)
        .map(|i| {
            let (d, k) = if i < n { (1.0, i) } else { (-1.0, i - n) };
            let th = 45f64.to_radians() + d * (k as f64 + 0.5) * std::f64::consts::TAU / n as f64;
            Sample::new(th, d, (k as f64 - 0.5 * n as f64) / n as f64)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::axis::{PerAxis, PerReversal};
    use crate::model::{Lag, SpikeShape, recipe};

    #[test]
    fn geometry_columns_are_the_basis_bit_for_bit() {
        // Every geometry-only parameter of a two-run recipe, with a lag set
        // (which they must not see): the array form equals the basis.
        let samples = full_circle(501);
        let mut shape = Shape {
            radius_mm: 100.0,
            spike: PerAxis::both(SpikeShape::Decay { width_deg: 1.0 }),
            lag: Lag::new(0.01),
            pitch_mm: PerAxis::new(5.0, 7.0),
            backlash_um: PerReversal::all(0.0),
            whole_step: PerAxis::both(false),
        };
        let coords = Coordinates::of(&samples, &shape);
        let recipe = recipe(&Direction::ALL, 45.0, 360.0, &|_| true);
        let mut seen = 0;
        for p in recipe.params {
            let Some((lo, part)) = geometry_column(p, &coords) else {
                assert!(matches!(
                    p,
                    Param::Backlash { .. } | Param::Spike { .. } | Param::Cyclic { .. }
                ));
                continue;
            };
            let want = column(p, &samples, &shape);
            // The basis is zero (of either sign) outside the part made.
            let hi = lo + part.len();
            let outside = want[..lo].iter().chain(&want[hi..]);
            assert!(outside.into_iter().all(|b| b.to_bits() << 1 == 0), "{p:?}");
            assert!(part.iter().zip(&want[lo..hi]).all(|(a, b)| a.to_bits() == b.to_bits()));
            seen += 1;
        }
        assert!(seen >= 15, "{seen} geometry columns");
        // The steps on their half of the circle, and over the whole arc.
        for whole_step in
            [PerAxis::both(false), PerAxis::new(true, false), PerAxis::new(false, true)]
        {
            shape.whole_step = whole_step;
            let coords = Coordinates::of(&samples, &shape);
            for axis in Axis::ALL {
                for end in End::ALL {
                    let got = step_column(axis, end, &coords);
                    let want = column(Param::Backlash { axis, end }, &samples, &shape);
                    assert!(got.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()));
                    assert_eq!(got.len(), want.len());
                    let nonzero = got.iter().filter(|v| **v != 0.0).count();
                    let half = nonzero < samples.len() * 3 / 4;
                    assert_eq!(half, !whole_step[axis], "{axis:?} {end:?}: {nonzero} nonzero");
                }
            }
        }
    }
}
