//! The products of the shaped columns with the data, with the base's
//! columns and with each other, kept across the solves of one analysis by
//! column id ([`Products`]): most solves change a few columns, and a
//! column changed at a few samples ([`super::cache::Patch`]) has the
//! products of the one it changes, updated there.

use super::base::Base;
use super::cache::Col;
use super::stored::{dot_on, within};
use crate::kernels::Dot;

/// Products of shaped columns with the base's and with each other, kept
/// across the solves of one analysis: most solves change a few columns.
#[derive(Debug, Default)]
pub(super) struct Products<'y> {
    with_base: IdMap<u64, Vec<f64>>,
    pairs: IdMap<(u64, u64), f64>,
    /// The data the products below are with (every solve of an analysis
    /// fits the same; another clears them), borrowed rather than copied:
    /// while it is borrowed it cannot change, so the same slice is the
    /// same data.
    y: Option<&'y [f64]>,
    base_y: Vec<f64>,
    with_y: IdMap<u64, f64>,
}

/// A map keyed by column ids: small sequential integers from this
/// analysis, not input an adversary chooses, so a multiplicative hash
/// serves: SipHash's resistance to chosen keys costs several times as much
/// per lookup, in every solve.
type IdMap<K, V> = std::collections::HashMap<K, V, std::hash::BuildHasherDefault<IdHasher>>;

/// Fibonacci hashing of the ids written into it.
#[derive(Debug, Default)]
struct IdHasher(u64);

impl std::hash::Hasher for IdHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.write_u64(u64::from(*b));
        }
    }
    fn write_u64(&mut self, id: u64) {
        self.0 = (self.0.rotate_left(5) ^ id).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }
}

impl<'y> Products<'y> {
    /// `xᵀy` for every base column, then for each of `ecols`.
    pub(super) fn with_data(&mut self, base: &Base, ecols: &[Col], y: &'y [f64]) -> Vec<f64> {
        if !self.y.is_some_and(|old| std::ptr::eq(old, y) || old == y) {
            self.y = Some(y);
            self.base_y = if base.made {
                let mut dots: Vec<_> = base.cols.iter().map(|_| Dot::new(y.len())).collect();
                base.by_pieces(0, y.len(), |a, b, vals| {
                    for ((dot, c), v) in dots.iter_mut().zip(&base.cols).zip(vals) {
                        for (s, e) in within(c.sup(), a, b) {
                            dot.feed(s, &v[s - a..e - a], &y[s..e]);
                        }
                    }
                });
                dots.into_iter().map(Dot::finish).collect()
            } else {
                base.cols.iter().map(|c| c.dot_full(y)).collect()
            };
            self.with_y.clear();
        }
        let mut out = self.base_y.clone();
        for c in ecols {
            out.push(self.col_data(c, y));
        }
        out
    }

    fn col_data(&mut self, c: &Col, y: &[f64]) -> f64 {
        if let Some(v) = self.with_y.get(&c.id) {
            return *v;
        }
        let v = match &c.patch {
            Some(p) => {
                self.col_data(&p.of, y) + p.delta.iter().map(|&(i, d)| d * y[i]).sum::<f64>()
            }
            None => c.sup().iter().map(|&(lo, hi)| c.dot_with(lo, hi, &y[lo..hi])).sum(),
        };
        self.with_y.insert(c.id, v);
        v
    }

    /// `cᵀx` for every base column x.
    pub(super) fn with_base(&mut self, base: &Base, c: &Col) -> Vec<f64> {
        if let Some(v) = self.with_base.get(&c.id) {
            return v.clone();
        }
        let v = match &c.patch {
            Some(p) => {
                let mut v = self.with_base(base, &p.of);
                for (o, x) in v.iter_mut().zip(&base.cols) {
                    *o += p.delta_with(x);
                }
                v
            }
            None if base.made => base.products_by_pieces(c),
            None => base.cols.iter().map(|x| dot_on(c, x)).collect(),
        };
        self.with_base.insert(c.id, v.clone());
        v
    }

    /// `aᵀb`.
    pub(super) fn pair(&mut self, a: &Col, b: &Col) -> f64 {
        let key = (a.id.min(b.id), a.id.max(b.id));
        if let Some(v) = self.pairs.get(&key) {
            return *v;
        }
        let v = match (&a.patch, &b.patch) {
            (Some(p), _) => self.pair(&p.of, b) + p.delta_with(b),
            (None, Some(p)) => self.pair(a, &p.of) + p.delta_with(a),
            (None, None) => dot_on(a, b),
        };
        self.pairs.insert(key, v);
        v
    }
}
