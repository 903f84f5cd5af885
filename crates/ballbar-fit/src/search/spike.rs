//! The spike shape: a decay for both axes, then for each axis a stick if
//! one leaves less, each candidate scored by a Gram update of its own few
//! nonzero rows against the rest of the model held fixed ([`Fixed`]).

use std::borrow::Cow;
use std::cell::RefCell;
use std::rc::Rc;

use super::golden_min;
use crate::axis::{Axis, End, PerAxis};
use crate::error::FitError;
use crate::model::{DECAY_REACH, Param, Sample, Shape, SpikeShape};
use crate::solve::{Base, Columns, Fixed, Prepared, Sparse};

/// The samples near one reversal that a spike column can reach: their
/// indices and their travel φ past it, so that a candidate shape costs one
/// evaluation per sample it reaches. The decays' are the column cache's own
/// lists, borrowed ([`Columns::near_lists`]); the sticks' a few of them.
#[derive(Debug)]
struct Near<'c> {
    axis: Axis,
    /// The samples, ascending, with their travel; only those whose travel
    /// is below `reach` are these.
    idx: Cow<'c, [usize]>,
    phi: Cow<'c, [f64]>,
    reach: f64,
    /// cos φ, for the stick shapes (empty where only decays are tried).
    cos_phi: Vec<f64>,
    b_um: f64,
}

impl<'c> Near<'c> {
    /// From the samples near the reversal of `param` and their travel past
    /// it (`near`: at least those below `reach_rad`).
    fn new(
        param: Param,
        near: Option<(&'c [usize], &'c [f64])>,
        shape: &Shape,
        reach_rad: f64,
    ) -> Near<'c> {
        let (Param::Spike { axis, end }, Some((idx, phi))) = (param, near) else {
            let (idx, phi) = (Cow::Borrowed(&[][..]), Cow::Borrowed(&[][..]));
            return Near { axis: Axis::A, idx, phi, reach: 0.0, cos_phi: Vec::new(), b_um: 0.0 };
        };
        let b_um = shape.backlash_um[(axis, end)];
        let (idx, phi) = (Cow::Borrowed(idx), Cow::Borrowed(phi));
        Near { axis, idx, phi, reach: reach_rad, cos_phi: Vec::new(), b_um }
    }

    /// The samples of these within `reach_rad` of the reversal, with their
    /// cos φ for the stick shapes.
    fn within(&self, reach_rad: f64) -> Near<'static> {
        let reach = reach_rad.min(self.reach);
        let (idx, phi): (Vec<usize>, Vec<f64>) =
            self.idx.iter().zip(&self.phi[..]).filter(|(_, p)| **p < reach).unzip();
        let cos_phi = phi.iter().map(|p| p.cos()).collect();
        let (idx, phi) = (Cow::Owned(idx), Cow::Owned(phi));
        Near { axis: self.axis, idx, phi, reach, cos_phi, b_um: self.b_um }
    }

    /// The column of this spike under `spike`, its zeros left out.
    fn column(&self, spike: SpikeShape, radius_um: f64) -> Sparse {
        self.column_into(spike, radius_um, None)
    }

    /// [`Near::column`] with the place in these samples of each value it
    /// keeps.
    fn column_with_places(&self, spike: SpikeShape, radius_um: f64) -> (Sparse, Vec<usize>) {
        let mut at = Vec::with_capacity(self.idx.len());
        (self.column_into(spike, radius_um, Some(&mut at)), at)
    }

    /// [`Near::column`], pushing each value's place to `at` where given.
    fn column_into(
        &self,
        spike: SpikeShape,
        radius_um: f64,
        mut at: Option<&mut Vec<usize>>,
    ) -> Sparse {
        let mut out = Sparse::with_capacity(self.idx.len());
        let on = spike.on(radius_um, self.b_um);
        for (t, (&i, &p)) in self.idx.iter().zip(&self.phi[..]).enumerate() {
            if p >= self.reach {
                continue;
            }
            let v = on.at(p, || self.cos_phi.get(t).copied().unwrap_or_else(|| p.cos()));
            if v != 0.0 {
                out.push(i, v);
                if let Some(at) = at.as_deref_mut() {
                    at.push(t);
                }
            }
        }
        // A stick's values end at its breakaway, before the list does.
        out.shrink_to_fit();
        out
    }
}

/// What a candidate column of [`scan_spike_shape`] is made from: its
/// reversal, its shape's kind and constant (bits), and whether from the
/// fixed model's rows ([`Fixed::prepare_rows`], other roundings than
/// [`Fixed::prepare`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Made {
    reversal: usize,
    stick: bool,
    constant_bits: u64,
    from_rows: bool,
}

impl Made {
    fn of(reversal: usize, spike: SpikeShape, rows: bool) -> Made {
        let (stick, c) = match spike {
            SpikeShape::Decay { width_deg } => (false, width_deg),
            SpikeShape::Stick { breakaway_deg } => (true, breakaway_deg),
        };
        // Decays never read rows.
        Made { reversal, stick, constant_bits: c.to_bits(), from_rows: rows && stick }
    }
}

/// The candidates made, for [`Fixed::rss_with`].
fn refs(cols: &[Option<Rc<Prepared>>]) -> Vec<&Prepared> {
    cols.iter().flatten().map(|p| &**p).collect()
}

/// How far past its reversal (rad) any candidate of the spike search
/// reaches: DECAY_REACH widths or the widest breakaway bracket.
pub(crate) fn spike_reach(widths_deg: &[f64], breakaways_deg: &[f64]) -> f64 {
    let reach_deg = widths_deg
        .iter()
        .map(|w| DECAY_REACH * w)
        .chain(breakaways_deg.iter().map(|b| 1.5 * b))
        .fold(0.0, f64::max);
    reach_deg.to_radians().min(std::f64::consts::TAU)
}

/// Chooses the spike shapes by the residual the whole model leaves: one
/// decay for both axes from `widths_deg`, then for each axis with spikes in
/// turn the best of that and a stick breaking away at each of
/// `breakaways_deg`, refined between the grid's neighbours. Every candidate
/// is scored by a Gram update of its own spike columns against the rest,
/// factored once ([`Fixed`]).
#[allow(clippy::too_many_arguments)] // the solve's inputs plus the two grids
pub(crate) fn scan_spike_shape<'y>(
    base: &Base,
    extra: &[Param],
    samples: &[Sample],
    y: &'y [f64],
    shape: &Shape,
    widths_deg: &[f64],
    breakaways_deg: &[f64],
    cache: &mut Columns<'y>,
) -> Result<PerAxis<SpikeShape>, FitError> {
    let spikes_of = |axis: Option<Axis>| -> Vec<Param> {
        extra
            .iter()
            .copied()
            .filter(|p| matches!(p, Param::Spike { axis: a, .. } if axis.is_none_or(|x| x == *a)))
            .collect()
    };
    let others = |varying: &[Param]| -> Vec<Param> {
        extra.iter().copied().filter(|p| !varying.contains(p)).collect()
    };
    let all = spikes_of(None);
    let fixed = Fixed::new(base, &others(&all), samples, y, shape, cache);
    let reach = spike_reach(widths_deg, breakaways_deg);
    let at: Vec<Option<(Axis, End)>> = all
        .iter()
        .map(|p| match *p {
            Param::Spike { axis, end } => Some((axis, end)),
            _ => None,
        })
        .collect();
    let lists = cache.near_lists(&at, samples, reach);
    let near: Vec<Near> =
        all.iter().zip(lists).map(|(&p, l)| Near::new(p, l, shape, reach)).collect();
    // A stick reaches only its widest breakaway bracket.
    let stick_reach = breakaways_deg.iter().map(|b| 1.5 * b).fold(0.0, f64::max).to_radians();
    let near_stick: Vec<Near> = near.iter().map(|n| n.within(stick_reach)).collect();
    // A stick column spans a few samples per run: its products come from
    // rows of the fixed model at the samples it can reach, made for the
    // reversals of the axes `axes` while their sticks are tried (every
    // reversal's at once would hold the fixed model's k values per sample
    // near all four).
    let rows_of = |axes: &dyn Fn(Axis) -> bool| -> Vec<Option<Vec<f64>>> {
        near_stick.iter().map(|n| axes(n.axis).then(|| fixed.rows(&n.idx))).collect()
    };
    let radius_um = shape.radius_mm * 1000.0;
    // Every candidate column made, by reversal, shape and whether from
    // rows: the searches ask again for the shapes they keep (the other
    // axis's best, the grid's decays), and the same inputs give the same
    // bits.
    let made: RefCell<Vec<(Made, Option<Rc<Prepared>>)>> = RefCell::new(Vec::new());
    // The columns of the spikes on `axes` under `spike`, by reversal, with
    // their products against the fixed model.
    let cols = |spike: PerAxis<SpikeShape>,
                axes: &dyn Fn(Axis) -> bool,
                rows: &[Option<Vec<f64>>]|
     -> Vec<Option<Rc<Prepared>>> {
        near.iter()
            .zip(&near_stick)
            .enumerate()
            .map(|(r, (n, ns))| {
                if !axes(n.axis) {
                    return None;
                }
                let rows = rows.get(r).and_then(Option::as_deref);
                let key = Made::of(r, spike[n.axis], rows.is_some());
                if let Some((_, p)) = made.borrow().iter().find(|(k, _)| *k == key) {
                    return p.clone();
                }
                // A shape that reaches too few samples would fit their
                // noise: such a candidate leaves its spike out.
                let enough = |c: &Sparse| c.support() >= crate::identify::MIN_SUPPORT;
                let p = match (spike[n.axis], rows) {
                    (SpikeShape::Stick { .. }, Some(rows)) => {
                        let (col, at) = ns.column_with_places(spike[n.axis], radius_um);
                        enough(&col).then(|| fixed.prepare_rows(col, rows, &at))
                    }
                    // (Rows are made for every stick tried.)
                    (SpikeShape::Stick { .. }, None) => {
                        let col = ns.column(spike[n.axis], radius_um);
                        enough(&col).then(|| fixed.prepare(col))
                    }
                    (SpikeShape::Decay { .. }, _) => {
                        let col = n.column(spike[n.axis], radius_um);
                        enough(&col).then(|| fixed.prepare(col))
                    }
                };
                let p = p.map(Rc::new);
                made.borrow_mut().push((key, p.clone()));
                p
            })
            .collect()
    };
    let is_stick = |s: SpikeShape| matches!(s, SpikeShape::Stick { .. });
    let mut best = (shape.spike, f64::MAX);
    for &w in widths_deg {
        let c = PerAxis::both(SpikeShape::Decay { width_deg: w });
        let r = fixed.rss_with(&refs(&cols(c, &|_| true, &[])));
        if r < best.1 {
            best = (c, r);
        }
    }
    // Of the decays only the best is asked for again (the other axis's
    // shape while sticks are tried): the others go.
    made.borrow_mut().retain(|(k, _)| {
        k.stick || near.iter().enumerate().any(|(r, n)| *k == Made::of(r, best.0[n.axis], false))
    });
    // The rows of the axis last searched, for the next one's view of its
    // sticks.
    let mut last: Option<(Axis, Vec<Option<Vec<f64>>>)> = None;
    for axis in Axis::ALL {
        let mine = spikes_of(Some(axis));
        if mine.is_empty() {
            continue;
        }
        // The other axis's spikes keep their current best shape; both go in
        // as candidate columns, so one factorisation serves every search.
        let start = best.0;
        let at = |b: f64| {
            let mut c = start;
            c[axis] = SpikeShape::Stick { breakaway_deg: b };
            c
        };
        let theirs = match last.take() {
            Some((a, rows)) if a != axis => cols(start, &|a| a != axis, &rows),
            _ => cols(start, &|a| a != axis, &rows_of(&|a| a != axis && is_stick(start[a]))),
        };
        let rows = rows_of(&|a| a == axis);
        let rss = |b: f64| {
            let mine = cols(at(b), &|a| a == axis, &rows);
            let both: Vec<Option<Rc<Prepared>>> =
                theirs.iter().zip(mine).map(|(t, m)| t.clone().or(m)).collect();
            fixed.rss_with(&refs(&both))
        };
        let mut grid_best = None;
        for (k, &b) in breakaways_deg.iter().enumerate() {
            let r = rss(b);
            if r < best.1 {
                best = (at(b), r);
                grid_best = Some(k);
            }
        }
        // The breakaway between the grid's neighbours, by golden section:
        // a slow drive's stick ends at a sample the grid rarely hits, and a
        // breakaway one sample early leaves most of the spike unfitted.
        if let Some(k) = grid_best {
            let b = breakaways_deg[k];
            let lo = if k > 0 { breakaways_deg[k - 1] } else { 0.5 * b };
            let hi = breakaways_deg.get(k + 1).copied().unwrap_or(1.5 * b);
            let (b_best, r) = golden_min(&rss, lo, hi, 7);
            if r < best.1 {
                best = (at(b_best), r);
            }
        }
        last = Some((axis, rows));
    }
    Ok(best.0)
}
