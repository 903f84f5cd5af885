//! The searches' fixed model ([`Fixed`]): every column but a few
//! candidates factored once, so that a candidate column ([`Sparse`], zero
//! but near its reversal) is scored by a Gram update over its own nonzero
//! rows ([`Prepared`]), not a new factorisation.

use super::base::Base;
use super::cache::{Col, Columns};
use super::linear::{Dependent, Normal, cholesky, forward, forward_kept};
use super::stored::Stored;
use crate::kernels::{Dot, Kernel, dispatch, dot};
use crate::model::{Param, Sample, Shape};

/// The model with some columns held fixed, for searches that change only a
/// few columns at a time: the fixed columns F (the base's and the fixed
/// shaped ones) with their unit-norm scales, the Cholesky factor
/// L of their Gram matrix ([`Normal`]) and the residual r of `y` on them. A
/// candidate block V adds `bᵀ·G⁻¹·b` to the explained sum of squares, with
/// `b = Vᵀr`, `W = L⁻¹·FᵀV` and `G = VᵀV − WᵀW`; every product runs over
/// the rows where V is not zero, so a spike column near its reversal costs
/// its few samples, not n.
#[derive(Debug)]
pub(crate) struct Fixed<'a> {
    base: &'a Base,
    ecols: Vec<Col>,
    /// 1/‖column‖ of each fixed column, base first.
    scale: Vec<f64>,
    k: usize,
    l: Vec<f64>,
    residual: Vec<f64>,
    rss: f64,
}

impl<'a> Fixed<'a> {
    /// The base and the `fixed` shaped columns under `shape`.
    pub(crate) fn new<'y>(
        base: &'a Base,
        fixed: &[Param],
        samples: &[Sample],
        y: &'y [f64],
        shape: &Shape,
        cache: &mut Columns<'y>,
    ) -> Fixed<'a> {
        let k0 = base.cols.len();
        let mut ecols = cache.get(fixed, samples, shape);
        // Dependent shaped columns are dropped, as the solve drops them;
        // the base columns are independent by construction.
        let ne = loop {
            match Normal::new(base, &ecols, &mut cache.products, y, 1e-12) {
                Ok(ne) => break Some(ne),
                Err(j) if j >= k0 => {
                    ecols.remove(j - k0);
                }
                Err(_) => break None,
            }
        };
        let Some(ne) = ne else {
            // Unreachable for a factored base; score against nothing fixed
            // rather than fail.
            let rss = dot(y, y);
            let (ecols, scale, l, residual) = (Vec::new(), Vec::new(), Vec::new(), y.to_vec());
            return Fixed { base, ecols, scale, k: 0, l, residual, rss };
        };
        let residual = ne.residual(base, &ecols, y);
        let rss = dot(&residual, &residual);
        Fixed { base, ecols, scale: ne.scale, k: ne.k, l: ne.l, residual, rss }
    }

    /// A candidate column's products with the fixed model: `w = L⁻¹Fᵀv`
    /// and `vᵀr`, computed once however many candidate sets it joins.
    pub(crate) fn prepare(&self, col: Sparse) -> Prepared {
        let (k, k0) = (self.k, self.base.cols.len());
        let mut w = vec![0.0; k];
        let mut b = 0.0;
        // By runs of consecutive samples: contiguous products.
        let mut t = 0;
        while t < col.idx.len() {
            let start = t;
            while t + 1 < col.idx.len() && col.idx[t + 1] == col.idx[t] + 1 {
                t += 1;
            }
            t += 1;
            let (lo, hi) = (col.idx[start], col.idx[t - 1] + 1);
            let v = &col.val[start..t];
            b += dot(&self.residual[lo..hi], v);
            if self.base.made {
                // The base's columns made a piece at a time over the run.
                let mut dots: Vec<_> = (0..k0).map(|_| Dot::new(hi - lo)).collect();
                self.base.by_pieces(lo, hi, |a, e, vals| {
                    for (dot, x) in dots.iter_mut().zip(vals) {
                        dot.feed(a - lo, &x[..e - a], &v[a - lo..e - lo]);
                    }
                });
                for ((c, dot), s) in w.iter_mut().zip(dots).zip(&self.scale) {
                    *c += dot.finish() * s;
                }
            }
            let from = if self.base.made { k0 } else { 0 };
            for (j, c) in w.iter_mut().enumerate().skip(from) {
                let f = if j < k0 { &*self.base.cols[j] } else { &*self.ecols[j - k0].v };
                *c += f.dot_with(lo, hi, v) * self.scale[j];
            }
        }
        forward(&self.l, k, &mut w);
        let scale = col.val.iter().map(|v| v * v).sum();
        Prepared { col, w, b, scale }
    }

    /// The fixed columns (unit-scaled) and the residual at the samples
    /// `idx`, one row of `k + 1` values per sample: the products of short
    /// candidate columns from rows are one pass instead of `k + 1` dot
    /// products of a few samples each ([`Fixed::prepare_rows`]).
    pub(crate) fn rows(&self, idx: &[usize]) -> Vec<f64> {
        // The columns resolved once, not per value.
        let cols: Vec<&Stored> = (self.base.cols.iter().map(|c| &**c))
            .chain(self.ecols.iter().map(|c| &*c.v))
            .take(self.k)
            .collect();
        let w = self.k + 1;
        // Every value is written, row after row: pushed, not zeroed first.
        let mut rows = Vec::with_capacity(idx.len() * w);
        // By runs of consecutive samples: each column's values there as one
        // slice where it keeps them so (else gathered), then row by row.
        let mut gathered: Vec<Vec<f64>> = vec![Vec::new(); cols.len()];
        let mut t = 0;
        while t < idx.len() {
            let mut e = t + 1;
            while e < idx.len() && idx[e] == idx[e - 1] + 1 {
                e += 1;
            }
            let (lo, hi) = (idx[t], idx[e - 1] + 1);
            let vals: Vec<&[f64]> = cols
                .iter()
                .zip(&mut gathered)
                .map(|(f, g)| match f.one_slice(lo, hi) {
                    Some(v) => v,
                    None => {
                        f.range_into(lo, hi, g);
                        &g[..]
                    }
                })
                .collect();
            for k in 0..e - t {
                let start = rows.len();
                rows.extend(vals.iter().zip(&self.scale).map(|(v, sc)| v[k] * sc));
                rows.resize(start + self.k, 0.0);
                rows.push(self.residual[lo + k]);
            }
            t = e;
        }
        rows
    }

    /// [`Fixed::prepare`] from the rows ([`Fixed::rows`]) of the samples
    /// of a column, `at[t]` the row of its `t`-th value.
    pub(crate) fn prepare_rows(&self, col: Sparse, rows: &[f64], at: &[usize]) -> Prepared {
        let k = self.k;
        // Compiled inside pulp's dispatch: each row's update four or eight
        // lanes wide where the processor has AVX (the same bits).
        struct Op<'a>(&'a [f64], &'a [usize], &'a [f64], usize);
        impl Kernel for Op<'_> {
            type Output = Vec<f64>;
            #[inline(always)]
            fn run<S: pulp::Simd>(self, _: S) -> Vec<f64> {
                let Op(val, at, rows, w) = self;
                let mut acc = vec![0.0; w];
                for (&v, &t) in val.iter().zip(at) {
                    for (a, x) in acc.iter_mut().zip(&rows[t * w..(t + 1) * w]) {
                        *a += v * x;
                    }
                }
                acc
            }
        }
        let mut acc = dispatch(Op(&col.val, at, rows, k + 1));
        let b = acc.pop().unwrap_or(0.0);
        forward(&self.l, k, &mut acc);
        let scale = col.val.iter().map(|v| v * v).sum();
        Prepared { col, w: acc, b, scale }
    }

    /// The residual sum of squares with `cols` added to the fixed model.
    /// A column within 1e-6 (relative) of the span of the others adds
    /// nothing, as a dependent column in the solve.
    pub(crate) fn rss_with(&self, cols: &[&Prepared]) -> f64 {
        let m = cols.len();
        // G = VᵀV − WᵀW, then the Cholesky factor of G without the
        // dependent columns; the explained sum is |L_G⁻¹b|².
        let mut g = vec![0.0; m * m];
        for a in 0..m {
            for c in 0..=a {
                let vv = if a == c { cols[a].scale } else { cols[a].col.dot(&cols[c].col) };
                let ww: f64 = cols[a].w.iter().zip(&cols[c].w).map(|(x, y)| x * y).sum();
                g[a * m + c] = vv - ww;
                g[c * m + a] = vv - ww;
            }
        }
        let scale: Vec<f64> = cols.iter().map(|c| c.scale).collect();
        let dependent = Dependent::Skip { scale: &scale };
        // (Skipping never fails.)
        let Ok(l) = cholesky(&g, m, 1e-12, dependent) else { return self.rss };
        let mut z: Vec<f64> = cols.iter().map(|c| c.b).collect();
        forward_kept(&l, m, &mut z);
        let explained = z.iter().fold(0.0, |e, z| e + z * z);
        (self.rss - explained).max(0.0)
    }
}

/// A candidate column with its products against a [`Fixed`] model.
#[derive(Debug)]
pub(crate) struct Prepared {
    col: Sparse,
    w: Vec<f64>,
    b: f64,
    /// `vᵀv`, the scale of the dependence test.
    scale: f64,
}

/// A design column that is zero except at the sorted sample indices `idx`.
#[derive(Clone, Debug, Default)]
pub(crate) struct Sparse {
    idx: Vec<usize>,
    val: Vec<f64>,
}

impl Sparse {
    /// Room for `n` values, none yet.
    #[inline]
    pub(crate) fn with_capacity(n: usize) -> Sparse {
        Sparse { idx: Vec::with_capacity(n), val: Vec::with_capacity(n) }
    }

    /// Value `v` at sample `i`, after every sample pushed before.
    #[inline]
    pub(crate) fn push(&mut self, i: usize, v: f64) {
        self.idx.push(i);
        self.val.push(v);
    }

    /// Gives back the room beyond the values pushed: a candidate made with
    /// room for every sample its reversal's list holds keeps only those its
    /// shape reaches, while the search keeps it.
    pub(crate) fn shrink_to_fit(&mut self) {
        self.idx.shrink_to_fit();
        self.val.shrink_to_fit();
    }

    /// Samples at a tenth of the peak or more ([`crate::identify::support`]).
    pub(crate) fn support(&self) -> usize {
        crate::identify::support(&self.val)
    }

    /// The dot product of two sparse columns, merging their indices.
    fn dot(&self, other: &Sparse) -> f64 {
        let (Some(&a0), Some(&b0)) = (self.idx.first(), other.idx.first()) else {
            return 0.0;
        };
        // Start each at the other's first index: columns of different
        // reversals rarely overlap, and then nothing is walked.
        let (mut a, mut b, mut sum) =
            (self.idx.partition_point(|&i| i < b0), other.idx.partition_point(|&i| i < a0), 0.0);
        // Past a run of indices the other lacks by binary search: the
        // columns of two reversals share no samples, and each holds a block
        // per run, so a step at a time would walk a whole block.
        while a < self.idx.len() && b < other.idx.len() {
            let (x, y) = (self.idx[a], other.idx[b]);
            match x.cmp(&y) {
                std::cmp::Ordering::Less => a += self.idx[a..].partition_point(|&i| i < y),
                std::cmp::Ordering::Greater => b += other.idx[b..].partition_point(|&i| i < x),
                std::cmp::Ordering::Equal => {
                    sum += self.val[a] * other.val[b];
                    a += 1;
                    b += 1;
                }
            }
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::axis::{PerAxis, PerReversal};
    use crate::model::{Lag, SpikeShape, recipe};
    use crate::solve::{Stats, full_circle, solve_with};

    #[test]
    fn sparse_products_equal_the_dense_ones() {
        // Blocks per run that overlap in part, not at all, or in one sample.
        let dense = |blocks: &[(usize, usize)], k: usize| -> Vec<f64> {
            let mut v = vec![0.0; 400];
            for &(lo, hi) in blocks {
                for (i, x) in v.iter_mut().enumerate().take(hi).skip(lo) {
                    *x = ((i * 31 + k) % 17) as f64 - 8.0;
                }
            }
            v
        };
        let sparse = |v: &[f64]| {
            let idx: Vec<usize> = (0..v.len()).filter(|&i| v[i] != 0.0).collect();
            Sparse { val: idx.iter().map(|&i| v[i]).collect(), idx }
        };
        let cases: [&[(usize, usize)]; 5] = [
            &[(10, 60), (210, 260)],
            &[(40, 90), (240, 300)],
            &[(100, 150), (350, 390)],
            &[(59, 60)],
            &[],
        ];
        for (i, a) in cases.iter().enumerate() {
            for (j, b) in cases.iter().enumerate() {
                let (da, db) = (dense(a, i), dense(b, j));
                let want: f64 = da.iter().zip(&db).map(|(x, y)| x * y).sum();
                let got = sparse(&da).dot(&sparse(&db));
                assert_eq!(got.to_bits(), want.to_bits(), "{a:?} · {b:?}");
            }
        }
    }

    #[test]
    fn made_columns_give_the_products_and_solves_of_kept_ones() {
        // The base's Gram matrix, the solves and the fixed model's products
        // from columns made where read equal those from columns kept.
        let n = 900;
        let samples = full_circle(n);
        let r = recipe(&ballbar_data::Direction::ALL, 45.0, 360.0, &|_| true);
        let shape = Shape {
            radius_mm: 100.0,
            spike: PerAxis::both(SpikeShape::Stick { breakaway_deg: 2.0 }),
            lag: Lag::new(0.002),
            pitch_mm: PerAxis::new(5.0, 7.0),
            backlash_um: PerReversal::new([[2.0, 1.0], [0.5, 0.0]]),
            whole_step: PerAxis::both(false),
        };
        let shaped = |p: &Param| {
            matches!(p, Param::Cyclic { .. } | Param::Spike { .. } | Param::Backlash { .. })
        };
        let geometry: Vec<Param> = r.params.iter().copied().filter(|p| !shaped(p)).collect();
        let extra: Vec<Param> = r.params.iter().copied().filter(shaped).collect();
        let y: Vec<f64> = samples
            .iter()
            .enumerate()
            .map(|(i, s)| 3.0 * s.h()[1] - 1.5 * s.cos + ((i * 7919) % 13) as f64 * 0.01)
            .collect();
        let bases = [
            Base::made_above(&geometry, &samples, &shape, usize::MAX).unwrap(),
            Base::made_above(&geometry, &samples, &shape, 0).unwrap(),
        ];
        assert!(bases[1].cols.iter().all(|c| c.is_made_where_read()));
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&bases[0].gram), bits(&bases[1].gram));
        let got: Vec<_> = bases
            .iter()
            .map(|base| {
                let mut cache = Columns::for_base(base);
                let fast = solve_with(base, &extra, &samples, &y, &shape, &mut cache, Stats::Fast)
                    .unwrap();
                let full = solve_with(base, &extra, &samples, &y, &shape, &mut cache, Stats::Full)
                    .unwrap();
                let spikes: Vec<Param> =
                    extra.iter().copied().filter(|p| matches!(p, Param::Spike { .. })).collect();
                let others: Vec<Param> =
                    extra.iter().copied().filter(|p| !spikes.contains(p)).collect();
                let fixed = Fixed::new(base, &others, &samples, &y, &shape, &mut cache);
                let idx: Vec<usize> = (0..2 * n).step_by(37).collect();
                let col = Sparse { val: idx.iter().map(|&i| (i % 5) as f64 - 2.0).collect(), idx };
                let w = fixed.prepare(col).w;
                (
                    fast.coef,
                    full.coef,
                    full.residual.unwrap(),
                    full.stats.unwrap().std_err,
                    fixed.rss,
                    w,
                    fixed.rows(&[3, 4, 700]),
                )
            })
            .collect();
        let (a, b) = (&got[0], &got[1]);
        assert_eq!(bits(&a.0), bits(&b.0));
        assert_eq!(bits(&a.1), bits(&b.1));
        assert_eq!(bits(&a.2), bits(&b.2));
        assert_eq!(bits(&a.3), bits(&b.3));
        assert_eq!(a.4.to_bits(), b.4.to_bits());
        assert_eq!(bits(&a.5), bits(&b.5));
        assert_eq!(bits(&a.6), bits(&b.6));
    }
}
