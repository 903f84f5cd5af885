//! The shaped columns (backlash with its take-up zone, cyclic errors,
//! spikes) kept across the solves of one analysis ([`Columns`]), each
//! under an id its products are cached by ([`Col`], [`Products`]).
//!
//! Invariant: a cached product belongs to one column id, and a new shape
//! constant makes a new id; only the cyclic columns are keyed by the servo
//! lag, the only columns that see it.

use std::sync::Arc;

use ballbar_data::Direction;

use super::base::Base;
use super::design::{Coordinates, column, step_column};
use super::products::Products;
use super::stored::Stored;
use crate::axis::{Axis, End};
use crate::model::{
    DECAY_REACH, Param, Sample, Shape, SpikeShape, basis, cyclic_columns, in_run, spike_phi,
};

/// How many samples' travel [`Columns::near`] makes at a time.
const NEAR_PIECE: usize = 64;

/// Design columns kept across the solves of one analysis: a column is
/// computed again only when the shape constant it depends on changed, and
/// then only where that constant matters: a spike column is zero beyond its
/// reach past the reversal, and a backlash column differs from its plain
/// step (no take-up zone) only within the take-up of its lost motion, so
/// both are evaluated at the samples within reach of their reversal alone.
#[derive(Debug, Default)]
pub(crate) struct Columns<'y> {
    cols: Vec<(Param, [f64; 3], Col)>,
    next_id: u64,
    /// Products of the cached columns, by their ids.
    pub(super) products: Products<'y>,
    /// Each backlash column as a plain step.
    steps: Vec<(Param, Col)>,
    /// The plain steps the base made, shared.
    base_steps: Vec<((Axis, End), Arc<Stored>)>,
    /// The samples near each reversal with their travel φ past it
    /// ([`spike_phi`]), in order, and the reach they were kept for
    /// ([`Columns::near`]).
    near: Vec<NearList>,
    /// The least reach (rad) a list of samples near a reversal is kept
    /// for: the spike search's, so that one scan of the samples serves the
    /// take-up zones, the search and the spike columns.
    keep_reach: f64,
}

impl<'y> Columns<'y> {
    /// The shape constants a column depends on. Only the cyclic columns
    /// see the servo lag ([`basis`]): a new lag leaves the reversal
    /// columns and their products as they were.
    fn key(p: Param, shape: &Shape) -> [f64; 3] {
        match p {
            Param::Backlash { axis, end } => [shape.backlash_um[(axis, end)], 0.0, 0.0],
            Param::Spike { axis, end } => {
                let [a, b] = shape.spike[axis].key(shape.backlash_um[(axis, end)]);
                [a, b, 0.0]
            }
            Param::Cyclic { axis, .. } => [shape.pitch_mm[axis], shape.radius_mm, shape.lag.rad],
            _ => [0.0; 3],
        }
    }

    /// The samples whose travel past reversal (axis, end) is below `reach`
    /// rad, in order.
    fn within(&mut self, axis: Axis, end: End, samples: &[Sample], reach: f64) -> Vec<usize> {
        let (idx, phi) = self.near(axis, end, samples, reach);
        idx.iter().zip(phi).filter(|(_, p)| **p < reach).map(|(i, _)| *i).collect()
    }

    /// The samples near reversal (axis, end), in order, with their travel
    /// past it: at least those below `reach` rad. Kept from the list made
    /// for that reversal where it reaches as far, else made once more from
    /// every sample (twice as wide as asked, or [`Columns::keep_reach`]):
    /// only these samples' travel is kept, not every sample's.
    fn near(&mut self, axis: Axis, end: End, samples: &[Sample], reach: f64) -> (&[usize], &[f64]) {
        // The shortest list kept that reaches as far.
        let kept = (self.near.iter().enumerate())
            .filter(|(_, l)| l.at == (axis, end) && l.reach >= reach)
            .min_by(|a, b| a.1.reach.total_cmp(&b.1.reach))
            .map(|(at, l)| (at, l.reach));
        let at = match kept {
            // Far wider than asked (a take-up zone from the spike search's
            // list): a short list is drawn from it once, so that the
            // refinements that ask again read a few samples, not all near.
            Some((at, wide)) if wide > 4.0 * reach && reach > 0.0 => {
                let list = &self.near[at];
                let (idx, phi): (Vec<usize>, Vec<f64>) =
                    list.idx.iter().zip(list.phi.iter()).filter(|(_, p)| **p < 2.0 * reach).unzip();
                let (idx, phi) = (Arc::new(idx), Arc::new(phi));
                self.near.push(NearList { at: (axis, end), reach: 2.0 * reach, idx, phi });
                self.near.len() - 1
            }
            Some((at, _)) => at,
            None => {
                // Kept a little wider than asked: the refinements ask again
                // with a lost motion a little larger.
                let wide = (2.0 * reach).max(self.keep_reach);
                let (mut idx, mut phi) = (Vec::new(), Vec::new());
                // The travel a piece at a time (a loop the compiler
                // vectorises), then the samples within reach, looked for
                // only in a piece that holds one (a reversal's reach is a
                // small part of the circle).
                let mut travel = [0.0; NEAR_PIECE];
                for (k, piece) in samples.chunks(NEAR_PIECE).enumerate() {
                    let travel = &mut travel[..piece.len()];
                    for (t, s) in travel.iter_mut().zip(piece) {
                        *t = spike_phi(axis, end, s);
                    }
                    if !travel.iter().fold(false, |any, &p| any | (p < wide)) {
                        continue;
                    }
                    for (j, &p) in travel.iter().enumerate() {
                        if p < wide {
                            idx.push(k * NEAR_PIECE + j);
                            phi.push(p);
                        }
                    }
                }
                // (Pushed one by one: their spare capacity is let go.)
                idx.shrink_to_fit();
                phi.shrink_to_fit();
                let (idx, phi) = (Arc::new(idx), Arc::new(phi));
                self.near.retain(|l| l.at != (axis, end));
                self.near.push(NearList { at: (axis, end), reach: wide, idx, phi });
                self.near.len() - 1
            }
        };
        (&self.near[at].idx, &self.near[at].phi)
    }

    /// [`Columns::near`] of each reversal of `at` (none where `None`),
    /// borrowed together.
    pub(crate) fn near_lists(
        &mut self,
        at: &[Option<(Axis, End)>],
        samples: &[Sample],
        reach: f64,
    ) -> Vec<Option<(&[usize], &[f64])>> {
        for &(axis, end) in at.iter().flatten() {
            self.near(axis, end, samples, reach);
        }
        let lists = &self.near;
        at.iter()
            .map(|k| {
                let l = lists.iter().find(|l| Some(l.at) == *k && l.reach >= reach)?;
                Some((&l.idx[..], &l.phi[..]))
            })
            .collect()
    }

    /// The lists of samples near every reversal that [`Columns::keep_near`]
    /// with `reach` keeps, made from the geometry alone: a plan makes them
    /// once for the tests of its geometry ([`Columns::seed_near`]).
    pub(crate) fn near_seed(samples: &[Sample], reach: f64) -> NearSeed {
        let mut c = Columns::default();
        c.keep_near(reach);
        for axis in Axis::ALL {
            for end in End::ALL {
                c.near(axis, end, samples, 0.0);
            }
        }
        NearSeed { keep_reach: c.keep_reach, lists: c.near }
    }

    /// [`Columns::keep_near`] with the lists it keeps already made: each
    /// holds every sample within its reach, as a list made here would, and
    /// every reader takes only the samples within its own reach.
    pub(crate) fn seed_near(&mut self, seed: &NearSeed) {
        self.keep_reach = self.keep_reach.max(seed.keep_reach);
        self.near.clone_from(&seed.lists);
    }

    /// Keeps every list of samples near a reversal out to `reach` rad at
    /// least (with a column's margin), so that the spike search (which
    /// reaches that far) and the columns after it do not scan the samples
    /// again.
    pub(crate) fn keep_near(&mut self, reach: f64) {
        // A little more than the margin: the widest decay's own reach,
        // made from its width by another rounding, may lie an ulp beyond.
        self.keep_reach = self.keep_reach.max(reach_margin(reach) * (1.0 + 1e-6));
    }

    /// Column `p` under `shape`, evaluating [`basis`] only where it can
    /// differ from a column known beforehand (the same values as
    /// [`column`](fn@column), tested).
    fn compute(&mut self, p: Param, samples: &[Sample], shape: &Shape) -> Col {
        let margin = reach_margin;
        match p {
            Param::Backlash { axis, end } => {
                let b = shape.backlash_um[(axis, end)];
                let step = match self.steps.iter().position(|(q, _)| *q == p) {
                    Some(at) => self.steps[at].1.clone(),
                    None => {
                        let v = match self.base_steps.iter().find(|(k, _)| *k == (axis, end)) {
                            Some((_, v)) => v.clone(),
                            None => Arc::new(Stored::from_vec(step_column(
                                axis,
                                end,
                                &Coordinates::of(samples, shape),
                            ))),
                        };
                        self.next_id += 1;
                        let step = Col { id: self.next_id, v, patch: None };
                        self.steps.push((p, step.clone()));
                        step
                    }
                };
                if b <= 0.0 {
                    return step;
                }
                // The take-up runs while 2R(φ/π)² < b (backlash_error); the
                // column is the step changed there, and its products are the
                // step's changed by as much.
                let radius_um = shape.radius_mm * 1000.0;
                let reach = margin(std::f64::consts::PI * (b / (2.0 * radius_um)).sqrt());
                let changed: Vec<(usize, f64)> = self
                    .within(axis, end, samples, reach)
                    .into_iter()
                    .map(|i| (i, basis(p, &samples[i], shape)))
                    .collect();
                let delta: Vec<(usize, f64)> = changed
                    .iter()
                    .map(|&(i, v)| (i, v, step.get(i)))
                    .filter(|(_, v, s)| v.to_bits() != s.to_bits())
                    .map(|(i, v, s)| (i, v - s))
                    .collect();
                let col = Stored::patched(&step.v, &changed);
                self.wrap(col, Some(Patch { of: step, delta }))
            }
            Param::Spike { axis, end } => {
                let reach = match shape.spike[axis] {
                    SpikeShape::Decay { width_deg } => DECAY_REACH * width_deg.to_radians(),
                    SpikeShape::Stick { breakaway_deg } => breakaway_deg.to_radians(),
                };
                let reach = margin(reach);
                let (mut idx, mut val) = (Vec::new(), Vec::new());
                for i in self.within(axis, end, samples, reach) {
                    let v = basis(p, &samples[i], shape);
                    if v != 0.0 {
                        idx.push(i);
                        val.push(v);
                    }
                }
                self.wrap(Stored::from_nonzero(samples.len(), &idx, &val), None)
            }
            _ => self.wrap(Stored::from_vec(column(p, samples, shape)), None),
        }
    }

    /// A cache for the solves on `base`, sharing its plain steps.
    pub(crate) fn for_base(base: &Base) -> Columns<'y> {
        Columns { base_steps: base.steps.clone(), ..Columns::default() }
    }

    /// The columns of `params` under `shape`.
    pub(super) fn get(&mut self, params: &[Param], samples: &[Sample], shape: &Shape) -> Vec<Col> {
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
                if let Param::Cyclic { axis, run, cos } = p {
                    // Both parts at once; the other is asked for next.
                    let (sc, cc) = cyclic_pair(axis, run, samples, shape);
                    let other = Param::Cyclic { axis, run, cos: !cos };
                    self.cols.retain(|(q, _, _)| *q != p && *q != other);
                    let (mine, theirs) = if cos { (cc, sc) } else { (sc, cc) };
                    let theirs = self.wrap(theirs, None);
                    self.cols.push((other, key, theirs));
                    let mine = self.wrap(mine, None);
                    self.cols.push((p, key, mine.clone()));
                    return mine;
                }
                let c = self.compute(p, samples, shape);
                self.cols.retain(|(q, _, _)| *q != p);
                self.cols.push((p, key, c.clone()));
                c
            })
            .collect()
    }

    /// A new column with a new id.
    fn wrap(&mut self, v: Stored, patch: Option<Patch>) -> Col {
        self.next_id += 1;
        Col { id: self.next_id, v: Arc::new(v), patch: patch.map(Arc::new) }
    }
}

/// The samples near every reversal, for [`Columns::seed_near`].
#[derive(Clone, Debug, Default)]
pub(crate) struct NearSeed {
    keep_reach: f64,
    lists: Vec<NearList>,
}

/// The samples near a reversal ([`Columns::near`]).
#[derive(Clone, Debug)]
struct NearList {
    /// The reversal (axis, end).
    at: (Axis, End),
    /// Every sample whose travel past it is below this (rad) is listed.
    reach: f64,
    /// (Shared: a plan's lists serve each of its tests.)
    idx: Arc<Vec<usize>>,
    /// The travel past the reversal at each ([`spike_phi`]).
    phi: Arc<Vec<f64>>,
}

/// A column's reach past its reversal in radians, with a margin: basis
/// decides at every sample within it.
fn reach_margin(r: f64) -> f64 {
    r * (1.0 + 1e-9) + 1e-12
}

/// The sine and cosine columns of one axis's cyclic error on `run`
/// ([`cyclic_columns`]'s values), kept over the run's samples alone and
/// computed a piece of the run at a time, so that the trigonometry's
/// scratch stays small beside the columns.
fn cyclic_pair(axis: Axis, run: Direction, samples: &[Sample], shape: &Shape) -> (Stored, Stored) {
    const PIECE: usize = 1 << 14;
    let n = samples.len();
    let on_run = |s: &Sample| in_run(run, s.d);
    let lo = samples.iter().position(on_run).unwrap_or(n);
    let hi = samples.iter().rposition(on_run).map_or(lo, |i| i + 1);
    let (sc, cc) = if hi - lo <= PIECE {
        cyclic_columns(axis, run, &samples[lo..hi], shape)
    } else {
        let (mut sc, mut cc) = (Vec::with_capacity(hi - lo), Vec::with_capacity(hi - lo));
        for a in (lo..hi).step_by(PIECE) {
            let (s, c) = cyclic_columns(axis, run, &samples[a..(a + PIECE).min(hi)], shape);
            sc.extend_from_slice(&s);
            cc.extend_from_slice(&c);
        }
        (sc, cc)
    };
    (Stored::from_window(n, lo, sc), Stored::from_window(n, lo, cc))
}

/// A shaped design column, shared rather than copied, with an id its
/// products are cached under (a new id for every new shape constant).
#[derive(Clone, Debug)]
pub(super) struct Col {
    pub(super) id: u64,
    pub(super) v: Arc<Stored>,
    /// The column it differs from at a few samples, when it does.
    pub(super) patch: Option<Arc<Patch>>,
}

/// A column as another changed at a few samples: `v = of + Σ δᵢ·eᵢ`.
#[derive(Debug)]
pub(super) struct Patch {
    pub(super) of: Col,
    /// The changes, at ascending samples.
    pub(super) delta: Vec<(usize, f64)>,
}

impl Patch {
    /// `Σ δᵢ·xᵢ` over the changes in order, the column's values read in
    /// one walk.
    pub(super) fn delta_with(&self, x: &Stored) -> f64 {
        x.dot_at(&self.delta)
    }
}

impl std::ops::Deref for Col {
    type Target = Stored;
    fn deref(&self) -> &Stored {
        &self.v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::axis::{PerAxis, PerReversal};
    use crate::model::Lag;
    use crate::solve::full_circle;
    use crate::solve::stored::support;

    #[test]
    fn cached_columns_are_the_basis_at_every_sample() {
        // Each step on its half of the circle, and A's over the whole arc.
        for whole_step in [PerAxis::both(false), PerAxis::new(true, false)] {
            cached_columns_are_the_basis(whole_step);
        }
    }

    fn cached_columns_are_the_basis(whole_step: PerAxis<bool>) {
        // Backlash with and without take-up, decay and stick spikes, cyclic
        // errors with a lag, on both runs of a full circle: the cache's
        // columns, evaluated only within reach of their reversal and kept
        // only where they can be non-zero, equal the basis everywhere (the
        // zeros outside their support are not kept, nor their sign, which
        // no product or update reads), with the steps made by the cache
        // itself or taken from the base.
        let n = 700;
        let samples = full_circle(n);
        let geometry = [
            Param::Radius { run: Direction::Ccw },
            Param::Radius { run: Direction::Cw },
            Param::Sin2,
        ];
        let base_shape = Shape {
            radius_mm: 100.0,
            spike: PerAxis::both(SpikeShape::Decay { width_deg: 1.0 }),
            lag: Lag::new(0.0),
            pitch_mm: PerAxis::new(5.0, 7.0),
            backlash_um: PerReversal::all(0.0),
            whole_step,
        };
        let base = Base::new(&geometry, &samples, &base_shape).unwrap();
        // Also with the lists near each reversal made beforehand, as a plan
        // makes them: one reaching past every column, one short of the
        // spikes (which then make their own).
        let mut caches = [0.0, 0.3, 0.3, 0.05].map(|_| Columns::for_base(&base));
        caches[0] = Columns::default();
        caches[1].keep_near(0.3);
        caches[2].seed_near(&Columns::near_seed(&samples, 0.3));
        caches[3].seed_near(&Columns::near_seed(&samples, 0.05));
        let params: Vec<Param> = Axis::ALL
            .into_iter()
            .flat_map(|axis| {
                End::ALL.into_iter().zip(Direction::ALL).flat_map(move |(end, run)| {
                    [
                        Param::Backlash { axis, end },
                        Param::Spike { axis, end },
                        Param::Cyclic { axis, run, cos: end == End::Plus },
                    ]
                })
            })
            .collect();
        for (b, spike) in [
            (0.0, SpikeShape::Decay { width_deg: 2.0 }),
            (40.0, SpikeShape::Decay { width_deg: 0.5 }),
            (40.0, SpikeShape::Stick { breakaway_deg: 3.0 }),
            (3.0, SpikeShape::Stick { breakaway_deg: 1.5 }),
        ] {
            let shape = Shape {
                radius_mm: 100.0,
                spike: PerAxis::both(spike),
                lag: Lag::new(if b > 10.0 { 0.003 } else { 0.0 }),
                pitch_mm: PerAxis::new(5.0, 7.0),
                backlash_um: PerReversal::new([[b, 0.5 * b], [2.0 * b, b]]),
                whole_step,
            };
            for cache in &mut caches {
                let got = cache.get(&params, &samples, &shape);
                for (p, col) in params.iter().zip(&got) {
                    let want = column(*p, &samples, &shape);
                    let inside = |i: usize| col.sup().iter().any(|&(lo, hi)| lo <= i && i < hi);
                    assert_eq!(col.iter().count(), want.len(), "{p:?}");
                    assert!(
                        col.iter().zip(&want).enumerate().all(|(i, (a, b))| {
                            a.to_bits() == b.to_bits() || (!inside(i) && *a == 0.0 && *b == 0.0)
                        }),
                        "{p:?}"
                    );
                    assert_eq!(col.sup(), &support(&want)[..], "{p:?}");
                    assert!(col.iter().any(|v| *v != 0.0), "{p:?} is not all zero");
                    // Kept over half the samples at most (a step's half
                    // circle, a cyclic error's run), a spike over far fewer.
                    let kept = col.kept();
                    let most = match p {
                        Param::Spike { .. } => n / 4,
                        Param::Backlash { axis, .. } if whole_step[*axis] => 2 * n,
                        _ => n + 32,
                    };
                    assert!(kept <= most, "{p:?} keeps {kept} of {}", 2 * n);
                }
            }
        }
    }
}
