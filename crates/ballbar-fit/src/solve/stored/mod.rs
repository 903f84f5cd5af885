//! A design column kept only where it can be non-zero ([`Stored`]): its
//! representation and constructors and its products over the support here,
//! its reads in [`pieces`], the supports in [`support`](mod@support). Every
//! product and update gives the bits of the same operation on the whole
//! column.

mod pieces;
mod support;

use std::sync::Arc;

use support::support_of;
pub(in crate::solve) use support::{extent, support, within};

use super::design::{Coordinates, fill};
use crate::kernels::dot;
use crate::model::Param;

/// A design column kept only where it can be non-zero ([`Values`]). A
/// run's columns are zero on the other run, a backlash step on half the
/// circle, a spike beyond its reach past the reversal, so most columns keep
/// half the samples or far fewer; a run's radius keeps none, a step with
/// its take-up zone only the samples where it differs from the plain step,
/// and on a large test a geometry-only column none (it is made again from
/// the coordinates where it is read). Every product and update runs over
/// the column's support ([`support`](fn@support)) and reads the values there, so they
/// are those of the whole column.
#[derive(Clone, Debug)]
pub(crate) struct Stored {
    len: usize,
    /// Where the column is not zero ([`support`](fn@support)).
    sup: Vec<(usize, usize)>,
    values: Values,
    /// The whole column, made only where it is read as one: by
    /// [`Stored::iter`] of a column not kept in blocks, or over a range
    /// not kept as one slice ([`Stored::slice`]).
    whole: std::sync::OnceLock<Vec<f64>>,
}

/// The values of a [`Stored`] column; zero wherever none is kept.
#[derive(Clone, Debug)]
enum Values {
    /// The values over a few ranges (ascending, disjoint; each range of the
    /// support lies within one), each its start and values.
    Blocks(Vec<(usize, Vec<f64>)>),
    /// One over `lo..hi` (a run's radius).
    Ones(usize, usize),
    /// Those of `of`, but at the ascending samples `at`, where they are
    /// `val`: a backlash step with its take-up zone.
    Patched { of: Arc<Stored>, at: Vec<usize>, val: Vec<f64> },
    /// Made from the coordinates a piece at a time ([`fill`]): a
    /// geometry-only column or a plain step of a large test.
    Made { p: Param, x: Arc<Coordinates> },
}

/// Ones for [`Values::Ones`], read in pieces this long.
static ONES: [f64; 4096] = [1.0; 4096];

/// How many values of a [`Values::Made`] column are made at a time.
pub(super) const MADE_PIECE: usize = 1024;

impl Default for Stored {
    fn default() -> Stored {
        Stored::new(0, Vec::new(), Values::Blocks(Vec::new()))
    }
}

impl Stored {
    fn new(len: usize, sup: Vec<(usize, usize)>, values: Values) -> Stored {
        Stored { len, sup, values, whole: std::sync::OnceLock::new() }
    }

    /// From the whole column: the ranges of its support kept, or none where
    /// it is one over a single range.
    pub(super) fn from_vec(v: Vec<f64>) -> Stored {
        Stored::from_part(v.len(), 0, v)
    }

    /// [`Stored::from_vec`] of the column of `len` samples that is `v` over
    /// `start..start + v.len()` and zero elsewhere: the same ranges and
    /// values, without the zeros made.
    pub(super) fn from_part(len: usize, start: usize, mut v: Vec<f64>) -> Stored {
        let sup = support(&v);
        let values = match sup[..] {
            [(lo, hi)] if v[lo..hi].iter().all(|x| x.to_bits() == 1f64.to_bits()) => {
                Values::Ones(start + lo, start + hi)
            }
            // One range from the first value: the vector itself, its end
            // cut off in place.
            [(0, hi)] => {
                v.truncate(hi);
                v.shrink_to_fit();
                Values::Blocks(vec![(start, v)])
            }
            // Else each range copied once.
            _ => Values::Blocks(
                sup.iter().map(|&(lo, hi)| (start + lo, v[lo..hi].to_vec())).collect(),
            ),
        };
        let sup = sup.into_iter().map(|(lo, hi)| (start + lo, start + hi)).collect();
        Stored::new(len, sup, values)
    }

    /// From its values over `lo..lo + v.len()` of `len` samples (one block).
    pub(super) fn from_window(len: usize, lo: usize, v: Vec<f64>) -> Stored {
        // The support of the window is that of the whole column shifted:
        // the zeros outside it end every range.
        let sup = support(&v).into_iter().map(|(a, b)| (lo + a, lo + b)).collect();
        Stored::new(len, sup, Values::Blocks(vec![(lo, v)]))
    }

    /// From its non-zero values `val` at the ascending samples `idx`.
    pub(super) fn from_nonzero(len: usize, idx: &[usize], val: &[f64]) -> Stored {
        let sup = support_of(idx);
        let mut blocks: Vec<(usize, Vec<f64>)> =
            sup.iter().map(|&(lo, hi)| (lo, vec![0.0; hi - lo])).collect();
        let mut b = 0;
        for (&i, &v) in idx.iter().zip(val) {
            while blocks[b].0 + blocks[b].1.len() <= i {
                b += 1;
            }
            let (start, vals) = &mut blocks[b];
            vals[i - *start] = v;
        }
        Stored::new(len, sup, Values::Blocks(blocks))
    }

    /// Column `p` made from the coordinates where it is read; its support
    /// found once from the whole column.
    pub(super) fn made(p: Param, x: &Arc<Coordinates>) -> Stored {
        let mut whole = Vec::with_capacity(x.len());
        fill(p, x, 0, x.len(), &mut whole);
        Stored::new(x.len(), support(&whole), Values::Made { p, x: x.clone() })
    }

    /// `of` with the values `changed` (at ascending samples) in place of
    /// its own: only those that differ are kept, where every non-zero one
    /// lies within the support of `of` (as a step's take-up zone lies
    /// within its half circle); else the whole column.
    pub(super) fn patched(of: &Arc<Stored>, changed: &[(usize, f64)]) -> Stored {
        let within = |i: usize| {
            let r = of.sup.partition_point(|&(_, hi)| hi <= i);
            of.sup.get(r).is_some_and(|&(lo, _)| lo <= i)
        };
        if matches!(of.values, Values::Patched { .. })
            || changed.iter().any(|&(i, v)| v != 0.0 && !within(i))
        {
            return Stored::from_vec(Stored::with(of, changed));
        }
        let (mut at, mut val) = (Vec::new(), Vec::new());
        for &(i, v) in changed {
            if v.to_bits() != of.get(i).to_bits() && within(i) {
                at.push(i);
                val.push(v);
            }
        }
        // The support: that of `of` but in the ranges the changes fall in,
        // made again there with them; the ranges are 32 zeros apart or
        // more, so each one's support is the column's there.
        let mut sup = Vec::new();
        let mut scratch = Vec::new();
        for &(lo, hi) in &of.sup {
            let (from, to) = (at.partition_point(|&i| i < lo), at.partition_point(|&i| i < hi));
            if from == to {
                sup.push((lo, hi));
                continue;
            }
            of.range_into(lo, hi, &mut scratch);
            for (&i, &x) in at[from..to].iter().zip(&val[from..to]) {
                scratch[i - lo] = x;
            }
            sup.extend(support(&scratch).into_iter().map(|(a, e)| (lo + a, lo + e)));
        }
        let values = match &of.values {
            // A step kept in blocks (a small test's) is copied with its
            // changes, read as fast as any kept column; a made one (a large
            // test's) keeps only its changes.
            Values::Blocks(blocks) => {
                let mut blocks = blocks.clone();
                let mut b = 0;
                for (&i, &x) in at.iter().zip(&val) {
                    while blocks[b].0 + blocks[b].1.len() <= i {
                        b += 1;
                    }
                    let (start, vals) = &mut blocks[b];
                    vals[i - *start] = x;
                }
                Values::Blocks(blocks)
            }
            _ => Values::Patched { of: of.clone(), at, val },
        };
        Stored::new(of.len, sup, values)
    }

    /// The whole of `of` with the values `changed` in place of its own.
    fn with(of: &Stored, changed: &[(usize, f64)]) -> Vec<f64> {
        let mut v = of.to_vec();
        for &(i, x) in changed {
            v[i] = x;
        }
        v
    }

    /// The ranges where the column is not zero ([`support`](fn@support)).
    pub(crate) fn sup(&self) -> &[(usize, usize)] {
        &self.sup
    }

    /// How many samples the column spans (both runs).
    pub(super) fn len(&self) -> usize {
        self.len
    }

    /// Whether the column is made from the coordinates where it is read.
    #[cfg(test)]
    pub(super) fn is_made_where_read(&self) -> bool {
        matches!(self.values, Values::Made { .. })
    }

    /// How many values are kept (not counting those of a patched column's
    /// step).
    #[cfg(test)]
    pub(super) fn kept(&self) -> usize {
        match &self.values {
            Values::Blocks(blocks) => blocks.iter().map(|b| b.1.len()).sum(),
            Values::Ones(..) | Values::Made { .. } => 0,
            Values::Patched { val, .. } => val.len(),
        }
    }
}

/// Products and updates over the support, with the bits of the whole
/// column's.
impl Stored {
    /// `dot` of the column's values over `lo..hi` with `v` (that long),
    /// the same bits as `dot` of those values with their zeros.
    pub(super) fn dot_with(&self, lo: usize, hi: usize, v: &[f64]) -> f64 {
        if let Some(x) = self.one_slice(lo, hi) {
            return dot(x, v);
        }
        let mut acc = crate::kernels::Dot::new(hi - lo);
        self.for_pieces(lo, hi, |s, x| acc.feed(s - lo, x, &v[s - lo..s - lo + x.len()]));
        acc.finish()
    }

    /// `dot` of the whole column with `y` (as long), the same bits.
    pub(super) fn dot_full(&self, y: &[f64]) -> f64 {
        self.dot_with(0, self.len, y)
    }

    /// `dot` of the whole column with itself, the same bits.
    pub(super) fn dot_self(&self) -> f64 {
        let mut acc = crate::kernels::Dot::new(self.len);
        self.for_pieces(0, self.len, |s, x| acc.feed(s, x, x));
        acc.finish()
    }

    /// `r[lo..hi] −= c·v` for the column's values `v` there (`sub_scaled`,
    /// the same bits: elementwise).
    pub(super) fn sub_scaled_from(&self, lo: usize, hi: usize, c: f64, r: &mut [f64]) {
        match self.one_slice(lo, hi) {
            Some(x) => crate::kernels::sub_scaled(&mut r[lo..hi], c, x),
            None => self.for_pieces(lo, hi, |s, x| {
                crate::kernels::sub_scaled(&mut r[s..s + x.len()], c, x);
            }),
        }
    }

    /// `out[lo..hi] += c·v` for the column's values `v` there.
    pub(crate) fn add_scaled_to(&self, lo: usize, hi: usize, c: f64, out: &mut [f64]) {
        match self.one_slice(lo, hi) {
            Some(x) => crate::kernels::add_scaled(&mut out[lo..hi], c, x),
            None => self.for_pieces(lo, hi, |s, x| {
                crate::kernels::add_scaled(&mut out[s..s + x.len()], c, x);
            }),
        }
    }

    /// `out[lo..hi] = 0 + c·v` for the column's values `v` there: the bits
    /// of [`add_scaled_to`](Self::add_scaled_to) onto zeros, every sample of
    /// `lo..hi` written.
    pub(crate) fn set_scaled_to(&self, lo: usize, hi: usize, c: f64, out: &mut [f64]) {
        match self.one_slice(lo, hi) {
            Some(x) => {
                crate::kernels::set_scaled(&mut out[lo..hi], c, x);
                out[lo + x.len().min(hi - lo)..hi].fill(0.0);
            }
            None => {
                out[lo..hi].fill(0.0);
                self.add_scaled_to(lo, hi, c, out);
            }
        }
    }

    /// `Σ δᵢ·vᵢ` over the changes `(i, δᵢ)` of `delta` (at ascending
    /// samples) and the column's values `vᵢ` there, in order, the values
    /// read in one walk.
    pub(super) fn dot_at(&self, delta: &[(usize, f64)]) -> f64 {
        let Values::Blocks(blocks) = &self.values else {
            return delta.iter().map(|&(i, d)| d * self.get(i)).sum::<f64>();
        };
        // The block holding each sample, found by walking on from the last.
        let mut b = 0;
        let value = |i: usize, b: &mut usize| {
            while *b < blocks.len() && blocks[*b].0 + blocks[*b].1.len() <= i {
                *b += 1;
            }
            match blocks.get(*b) {
                Some((s, v)) if *s <= i => v[i - s],
                _ => 0.0,
            }
        };
        delta.iter().map(|&(i, d)| d * value(i, &mut b)).sum::<f64>()
    }

    /// The largest value, zero where none is larger (the column is zero
    /// off its support): `iter().fold(0.0, f64::max)` over its kept pieces
    /// alone, by the vectorised kernel.
    pub(crate) fn max_or_zero(&self) -> f64 {
        let mut top = 0.0f64;
        for &(lo, hi) in self.sup() {
            self.for_pieces(lo, hi, |_, v| top = top.max(crate::kernels::min_max(v).1));
        }
        top
    }

    /// Samples at a tenth of the column's peak or more, counted up to
    /// `enough` ([`crate::identify::support`]), over its kept pieces.
    pub(crate) fn support_up_to(&self, enough: usize) -> usize {
        let mut peak = 0.0f64;
        for &(lo, hi) in self.sup() {
            self.for_pieces(lo, hi, |_, v| {
                let (a, b) = crate::kernels::min_max(v);
                peak = peak.max(a.abs()).max(b.abs());
            });
        }
        if peak.is_nan() || peak <= 0.0 {
            return 0;
        }
        let mut n = 0;
        for &(lo, hi) in self.sup() {
            self.for_pieces(lo, hi, |_, v| n += v.iter().filter(|x| x.abs() >= 0.1 * peak).count());
            if n >= enough {
                break;
            }
        }
        n
    }
}

/// `aᵀb` over the overlap of their supports.
pub(super) fn dot_on(a: &Stored, b: &Stored) -> f64 {
    let (sa, sb) = (a.sup(), b.sup());
    let (mut i, mut j, mut sum) = (0, 0, 0.0);
    while i < sa.len() && j < sb.len() {
        let (lo, hi) = (sa[i].0.max(sb[j].0), sa[i].1.min(sb[j].1));
        if lo < hi {
            sum += match (a.one_slice(lo, hi), b.one_slice(lo, hi)) {
                (Some(x), Some(y)) => dot(x, y),
                (_, Some(y)) => a.dot_with(lo, hi, y),
                (Some(x), None) => b.dot_with(lo, hi, x),
                (None, None) => {
                    // Both made or patched: a piece of each at a time (the
                    // zeros fed add nothing).
                    let mut acc = crate::kernels::Dot::new(hi - lo);
                    let (mut xa, mut xb) = (Vec::new(), Vec::new());
                    for s in (lo..hi).step_by(MADE_PIECE) {
                        let e = (s + MADE_PIECE).min(hi);
                        a.range_into(s, e, &mut xa);
                        b.range_into(s, e, &mut xb);
                        acc.feed(s - lo, &xa, &xb);
                    }
                    acc.finish()
                }
            };
        }
        if sa[i].1 <= sb[j].1 {
            i += 1;
        } else {
            j += 1;
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stored_columns_give_the_products_of_the_whole_columns() {
        // Columns with blocks at every alignment to the sixteen lanes,
        // against data of every length around them: the dot products of
        // the stored blocks have the bits of those of the whole columns,
        // and so do their values over any range.
        for n in [1usize, 15, 16, 17, 40, 100, 333] {
            let y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() + 0.1).collect();
            for (lo, gap, len) in [(0, 0, n), (3, 40, 5), (17, 33, 20), (n / 2, 0, n - n / 2)] {
                let on = |i: usize| {
                    (i >= lo && i < lo + len) || (gap > 0 && i >= lo + len + gap && i + 1 < n)
                };
                let v: Vec<f64> =
                    (0..n).map(|i| if on(i) { 1.0 + (i % 7) as f64 } else { 0.0 }).collect();
                let stored = Stored::from_vec(v.clone());
                assert_eq!(stored.sup(), &support(&v)[..]);
                assert_eq!(stored.dot_full(&y).to_bits(), dot(&v, &y).to_bits(), "{n} {lo}");
                assert_eq!(stored.dot_self().to_bits(), dot(&v, &v).to_bits(), "{n} {lo}");
                for (a, b) in [(0, n), (lo.min(n), n), (0, n / 3), (n / 3, n / 2 + 1)] {
                    let got = stored.dot_with(a, b, &y[a..b]);
                    assert_eq!(got.to_bits(), dot(&v[a..b], &y[a..b]).to_bits(), "{a}..{b}");
                }
                assert!(stored.iter().zip(&v).all(|(a, b)| a.to_bits() == b.to_bits()));
                let top = v.iter().copied().fold(0.0, f64::max);
                assert_eq!(stored.max_or_zero().to_bits(), top.to_bits(), "{n} {lo}");
                let negated = Stored::from_vec(v.iter().map(|x| -x).collect());
                assert_eq!(negated.max_or_zero().to_bits(), 0, "{n} {lo}");
                assert_eq!(stored.to_vec(), v);
                // Any range reads as a slice, within one block or not.
                for (a, b) in [(0, n), (n / 3, n / 2 + 1), (lo.min(n), n)] {
                    assert_eq!(&stored[a..b], &v[a..b]);
                }
                let nz: Vec<usize> = (0..n).filter(|&i| v[i] != 0.0).collect();
                let val: Vec<f64> = nz.iter().map(|&i| v[i]).collect();
                let sparse = Stored::from_nonzero(n, &nz, &val);
                assert_eq!(sparse.to_vec(), v);
                assert_eq!(sparse.dot_full(&y).to_bits(), dot(&v, &y).to_bits());
                // The same column changed at a few samples it keeps (one
                // to zero), and ones over the first range (kept as none).
                let of = Arc::new(stored.clone());
                let changed: Vec<(usize, f64)> =
                    nz.iter().step_by(3).enumerate().map(|(k, &i)| (i, 0.5 * k as f64)).collect();
                let mut w = v.clone();
                for &(i, x) in &changed {
                    w[i] = x;
                }
                let ones: Vec<f64> =
                    (0..n).map(|i| if i >= lo && i < lo + len { 1.0 } else { 0.0 }).collect();
                for (col, want) in
                    [(Stored::patched(&of, &changed), &w), (Stored::from_vec(ones.clone()), &ones)]
                {
                    assert_eq!(col.sup(), &support(want)[..]);
                    assert_eq!(col.to_vec(), *want);
                    assert!(col.iter().zip(want).all(|(a, b)| a.to_bits() == b.to_bits()));
                    assert_eq!(col.dot_full(&y).to_bits(), dot(want, &y).to_bits());
                    assert_eq!(col.dot_self().to_bits(), dot(want, want).to_bits());
                    for (a, b) in [(0, n), (n / 3, n / 2 + 1)] {
                        let got = col.dot_with(a, b, &y[a..b]);
                        assert_eq!(got.to_bits(), dot(&want[a..b], &y[a..b]).to_bits());
                        let (mut r, mut r0) = (y.clone(), y.clone());
                        col.sub_scaled_from(a, b, 0.3, &mut r);
                        crate::kernels::sub_scaled(&mut r0[a..b], 0.3, &want[a..b]);
                        assert!(r.iter().zip(&r0).all(|(x, z)| x.to_bits() == z.to_bits()));
                    }
                    let idx: Vec<usize> = (0..n).step_by(2).collect();
                    col.gather(&idx, |t, x| assert_eq!(x.to_bits(), want[idx[t]].to_bits()));
                }
                assert_eq!(Stored::from_vec(ones).kept(), 0);
            }
        }
    }

    #[test]
    fn a_part_is_stored_as_its_whole_column() {
        // Ones, values starting at the part's first sample or after zeros,
        // and two ranges, each in five parts that hold it: the same
        // ranges, kept values and products as from the whole column.
        let n = 300;
        let y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() + 0.1).collect();
        let shapes: [&dyn Fn(usize) -> f64; 4] = [
            &|i| if (100..200).contains(&i) { 1.0 } else { 0.0 },
            &|i| if (100..200).contains(&i) { -0.5 - i as f64 } else { 0.0 },
            &|i| if (120..200).contains(&i) { (i as f64).cos() } else { 0.0 },
            &|i| if (100..130).contains(&i) || (180..200).contains(&i) { 2.0 } else { 0.0 },
        ];
        for f in shapes {
            let v: Vec<f64> = (0..n).map(f).collect();
            let whole = Stored::from_vec(v.clone());
            for (lo, hi) in [(0, n), (100, 200), (90, 250), (0, 200), (100, n)] {
                let part = Stored::from_part(n, lo, v[lo..hi].to_vec());
                assert_eq!(part.sup(), whole.sup(), "{lo}..{hi}");
                assert_eq!(part.kept(), whole.kept(), "{lo}..{hi}");
                assert_eq!(format!("{:?}", part.values), format!("{:?}", whole.values));
                assert_eq!(part.dot_full(&y).to_bits(), whole.dot_full(&y).to_bits());
                assert_eq!(part.to_vec(), v);
            }
        }
    }
}
