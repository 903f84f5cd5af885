//! A stored column's values read back: as one slice where it keeps them
//! so, else piece by piece in order (the zeros between pieces not read),
//! at single samples, or whole.

use super::{MADE_PIECE, ONES, Stored, Values};
use crate::solve::design::fill;

impl Stored {
    /// The values over `lo..hi` as one slice, where they are kept so (or
    /// are ones, up to [`ONES`]'s length).
    #[inline]
    pub(in crate::solve) fn one_slice(&self, lo: usize, hi: usize) -> Option<&[f64]> {
        if lo >= hi {
            return Some(&[]);
        }
        match &self.values {
            Values::Blocks(blocks) => {
                let (s, v) = match &blocks[..] {
                    [only] => only,
                    _ => &blocks[blocks.partition_point(|(s, _)| *s <= lo).checked_sub(1)?],
                };
                (*s <= lo && hi <= s + v.len()).then(|| &v[lo - s..hi - s])
            }
            Values::Ones(a, b) => {
                (*a <= lo && hi <= *b && hi - lo <= ONES.len()).then(|| &ONES[..hi - lo])
            }
            Values::Patched { .. } | Values::Made { .. } => None,
        }
    }

    /// The values within `lo..hi` that are kept (or made), in order, to `f`
    /// as pieces (start, values); the column is zero between them.
    pub(in crate::solve) fn for_pieces(
        &self,
        lo: usize,
        hi: usize,
        mut f: impl FnMut(usize, &[f64]),
    ) {
        self.pieces_to(lo, hi, &mut f);
    }

    /// [`Stored::for_pieces`] (not generic, as a patched column's calls
    /// its step's).
    fn pieces_to(&self, lo: usize, hi: usize, f: &mut dyn FnMut(usize, &[f64])) {
        match &self.values {
            Values::Blocks(blocks) => {
                let first = blocks.partition_point(|(s, v)| s + v.len() <= lo);
                for (s, v) in blocks[first..].iter().take_while(|(s, _)| *s < hi) {
                    let (a, e) = ((*s).max(lo), (s + v.len()).min(hi));
                    if a < e {
                        f(a, &v[a - s..e - s]);
                    }
                }
            }
            Values::Ones(a, b) => {
                let (mut p, e) = ((*a).max(lo), (*b).min(hi));
                while p < e {
                    let n = (e - p).min(ONES.len());
                    f(p, &ONES[..n]);
                    p += n;
                }
            }
            Values::Patched { of, at, val } => {
                // The pieces of `of`, each split at the changed samples.
                let mut j = at.partition_point(|&i| i < lo);
                of.pieces_to(lo, hi, &mut |s, v| {
                    let mut p = s;
                    while j < at.len() && at[j] < s + v.len() {
                        let i = at[j];
                        if i > p {
                            f(p, &v[p - s..i - s]);
                        }
                        // Changed samples in a row, one piece.
                        let mut m = j + 1;
                        while m < at.len() && at[m] == at[m - 1] + 1 && at[m] < s + v.len() {
                            m += 1;
                        }
                        f(i, &val[j..m]);
                        (p, j) = (at[m - 1] + 1, m);
                    }
                    if p < s + v.len() {
                        f(p, &v[p - s..]);
                    }
                });
            }
            Values::Made { p, x } => {
                // Over the support only: the column is zero elsewhere. (A
                // scratch no longer than asked for: a short range is read
                // often.)
                let mut buf = Vec::with_capacity(hi.saturating_sub(lo).min(MADE_PIECE));
                let first = self.sup.partition_point(|&(_, e)| e <= lo);
                for &(a, e) in self.sup[first..].iter().take_while(|(a, _)| *a < hi) {
                    let (mut s, e) = (a.max(lo), e.min(hi));
                    while s < e {
                        let n = (e - s).min(MADE_PIECE);
                        buf.clear();
                        fill(*p, x, s, s + n, &mut buf);
                        f(s, &buf);
                        s += n;
                    }
                }
            }
        }
    }

    /// The values over `lo..hi`: a slice the column keeps where the range
    /// lies within one (a run of a cyclic column does), else the whole
    /// column's, made once and kept with it (its memory spent only by
    /// such a reader).
    fn slice(&self, lo: usize, hi: usize) -> &[f64] {
        match self.one_slice(lo, hi) {
            Some(v) => v,
            None => &self.whole.get_or_init(|| self.to_vec())[lo..hi],
        }
    }

    /// The value at sample `i`.
    pub(in crate::solve) fn get(&self, i: usize) -> f64 {
        match &self.values {
            Values::Blocks(_) => self.one_slice(i, i + 1).map_or(0.0, |v| v[0]),
            Values::Ones(a, b) => {
                if (*a..*b).contains(&i) {
                    1.0
                } else {
                    0.0
                }
            }
            Values::Patched { of, at, val } => match at.binary_search(&i) {
                Ok(j) => val[j],
                Err(_) => of.get(i),
            },
            Values::Made { p, x } => {
                let r = self.sup.partition_point(|&(_, hi)| hi <= i);
                let mut v = Vec::with_capacity(1);
                if self.sup.get(r).is_some_and(|&(lo, _)| lo <= i) {
                    fill(*p, x, i, i + 1, &mut v);
                }
                v.first().copied().unwrap_or(0.0)
            }
        }
    }

    /// The value at each of the ascending samples `idx`, to `put` with its
    /// place in `idx`: one walk over the blocks, not a search per value.
    #[cfg(test)]
    pub(super) fn gather(&self, idx: &[usize], mut put: impl FnMut(usize, f64)) {
        let blocks = match &self.values {
            Values::Blocks(blocks) => blocks,
            Values::Made { .. } => {
                // By runs of consecutive samples, each made at once.
                let (mut t, mut v) = (0, Vec::new());
                while t < idx.len() {
                    let mut e = t + 1;
                    while e < idx.len() && idx[e] == idx[e - 1] + 1 && e - t < MADE_PIECE {
                        e += 1;
                    }
                    self.range_into(idx[t], idx[e - 1] + 1, &mut v);
                    for (k, x) in v.iter().enumerate() {
                        put(t + k, *x);
                    }
                    t = e;
                }
                return;
            }
            _ => {
                for (t, &i) in idx.iter().enumerate() {
                    put(t, self.get(i));
                }
                return;
            }
        };
        let mut b = 0;
        for (t, &i) in idx.iter().enumerate() {
            while b < blocks.len() && blocks[b].0 + blocks[b].1.len() <= i {
                b += 1;
            }
            let v = match blocks.get(b) {
                Some((s, v)) if *s <= i => v[i - s],
                _ => 0.0,
            };
            put(t, v);
        }
    }

    /// Every value, zeros included, in order.
    #[cfg(test)]
    pub(crate) fn iter(&self) -> impl Iterator<Item = &f64> + '_ {
        static ZERO: f64 = 0.0;
        let blocks: &[(usize, Vec<f64>)] = match &self.values {
            Values::Blocks(blocks) => blocks,
            _ => &[],
        };
        let whole = match &self.values {
            Values::Blocks(_) => &[][..],
            _ => &self.whole.get_or_init(|| self.to_vec())[..],
        };
        let ends = std::iter::once(0).chain(blocks.iter().map(|(s, v)| s + v.len()));
        let last = blocks.last().map_or(0, |(s, v)| s + v.len());
        let rest = if whole.is_empty() { self.len - last } else { 0 };
        whole.iter().chain(
            blocks
                .iter()
                .zip(ends)
                .flat_map(|((s, v), prev)| std::iter::repeat_n(&ZERO, s - prev).chain(v.iter()))
                .chain(std::iter::repeat_n(&ZERO, rest)),
        )
    }

    /// The values over `lo..hi`, zeros included.
    fn range_to_vec(&self, lo: usize, hi: usize) -> Vec<f64> {
        let mut out = Vec::new();
        self.range_into(lo, hi, &mut out);
        out
    }

    /// The values at every sample of `lo..hi` as `out`, for reading within
    /// the support only: a made column's are made there whatever they are
    /// (zeros of either sign outside its support).
    pub(in crate::solve) fn values_into(&self, lo: usize, hi: usize, out: &mut Vec<f64>) {
        out.clear();
        match &self.values {
            Values::Made { p, x } => fill(*p, x, lo, hi, out),
            _ => self.range_into(lo, hi, out),
        }
    }

    /// [`Stored::range_to_vec`] into `out`, its allocation reused.
    pub(in crate::solve) fn range_into(&self, lo: usize, hi: usize, out: &mut Vec<f64>) {
        out.clear();
        // The pieces come in order: only the gaps are zeroed.
        self.for_pieces(lo, hi, |s, v| {
            out.resize(s - lo, 0.0);
            out.extend_from_slice(v);
        });
        out.resize(hi - lo, 0.0);
    }

    /// The whole column.
    pub(in crate::solve) fn to_vec(&self) -> Vec<f64> {
        self.range_to_vec(0, self.len)
    }
}

/// The values over a range ([`Stored::slice`]), for the reported values.
impl std::ops::Index<std::ops::Range<usize>> for Stored {
    type Output = [f64];
    fn index(&self, r: std::ops::Range<usize>) -> &[f64] {
        self.slice(r.start, r.end)
    }
}
