//! The least-squares fit of the error model over both runs at once.
//!
//! Linear in every parameter but a few shape constants, which are searched
//! so that the rest stays linear:
//!
//! 1. the geometry-only columns are computed once per plan with their Gram
//!    matrix, their independence proved by its Cholesky factor or decided
//!    by Householder QR (faer) ([`Base`]). The intermediate solves (the
//!    backlash refinements of the take-up zone, the residual the searches
//!    start from) add the shape-dependent columns (backlash, cyclic errors,
//!    spikes) and solve the unit-scaled normal equations by Cholesky
//!    ([`Normal`]), their products cached per column ([`Columns`]);
//! 2. the cyclic pitch of each axis comes from the FFT spectrum of the
//!    base residual over axis position, refined by Newton's method on the
//!    exact residual ([`CyclicScan`]);
//! 3. the servo lag of the cyclic terms by Newton's method, and the spike
//!    shape on a grid by the residual it leaves: the decay φ₀ for both axes
//!    together, then for each axis in turn a stick with its breakaway φ_b if
//!    one leaves less. These searches hold the other columns fixed
//!    ([`Fixed`]), so a candidate costs a Gram update over its own few
//!    nonzero rows, not a new factorisation;
//! 4. the whole model is solved once more for the report: by the same
//!    normal equations refined once on the explicit residual where the
//!    unit-norm design's condition κ ≤ 1e4 (then κ²·ε ≤ 2·10⁻⁸ and the
//!    result is the QR solution's), else by one Householder QR of the
//!    design with y appended. Standard errors come from `σ²·(RᵀR)⁻¹`, the
//!    condition number from the singular values of R (the Cholesky factor's
//!    transpose is the R of the unit-norm design's QR).
//!
//! Columns whose R diagonal vanishes (1e-9 of the unit-norm design's) are
//! reported as not identifiable and the fit is repeated without them.

use std::sync::Arc;

use faer::Mat;

use crate::error::FitError;
use crate::model::{Param, Sample, Shape, SpikeShape, basis, cyclic_columns, spike_phi};

/// Whether a solve also computes standard errors and the condition number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stats {
    /// Coefficients only, the residual left empty and the RMS NaN (solves
    /// whose coefficients shape the next one).
    Coefficients,
    /// Coefficients and residual only (intermediate solves).
    Fast,
    /// Also standard errors and condition (the final solve).
    Full,
}

/// The numeric result of one linear solve.
#[derive(Clone, Debug)]
pub(crate) struct Solution {
    pub params: Vec<Param>,
    pub coef: Vec<f64>,
    pub std_err: Vec<f64>,
    /// The coefficients' correlation matrix (`k × k`, row-major; empty but
    /// for [`Stats::Full`]).
    pub corr: Vec<f64>,
    pub vif: Vec<f64>,
    pub residual: Vec<f64>,
    pub rms: f64,
    pub condition: f64,
    pub dropped: Vec<Param>,
    /// The design's columns (unscaled, shared), for contributions.
    pub columns: Vec<Arc<Stored>>,
    /// The sample range outside which each column is zero.
    pub extents: Vec<std::ops::Range<usize>>,
}

/// A solution's columns with their extents.
#[derive(Default)]
struct Design {
    columns: Vec<Arc<Stored>>,
    extents: Vec<std::ops::Range<usize>>,
}

/// The final design's columns (shared, not copied) and where each is not
/// zero, for the contributions of the terms.
fn design(base: &Base, ecols: &[Col]) -> Design {
    Design {
        columns: base.cols.iter().cloned().chain(ecols.iter().map(|c| c.v.clone())).collect(),
        extents: base
            .cols
            .iter()
            .map(|c| extent(c.sup()))
            .chain(ecols.iter().map(|c| extent(c.sup())))
            .collect(),
    }
}

/// The parts of the support's ranges within `lo..hi`, in order.
fn within(
    sup: &[(usize, usize)],
    lo: usize,
    hi: usize,
) -> impl Iterator<Item = (usize, usize)> + '_ {
    let first = sup.partition_point(|&(_, e)| e <= lo);
    sup[first..]
        .iter()
        .take_while(move |&&(s, _)| s < hi)
        .map(move |&(s, e)| (s.max(lo), e.min(hi)))
}

/// The range a support spans.
fn extent(sup: &[(usize, usize)]) -> std::ops::Range<usize> {
    match (sup.first(), sup.last()) {
        (Some(a), Some(b)) => a.0..b.1,
        _ => 0..0,
    }
}

/// A design column kept only where it can be non-zero ([`Values`]). A
/// run's columns are zero on the other run, a backlash step on half the
/// circle, a spike beyond its reach past the reversal, so most columns keep
/// half the samples or far fewer; a run's radius keeps none, a step with
/// its take-up zone only the samples where it differs from the plain step,
/// and on a large test a geometry-only column none (it is made again from
/// the coordinates where it is read). Every product and update runs over
/// the column's support ([`support`]) and reads the values there, so they
/// are those of the whole column.
#[derive(Clone, Debug)]
pub(crate) struct Stored {
    len: usize,
    /// Where the column is not zero ([`support`]).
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
const MADE_PIECE: usize = 1024;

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
    fn from_vec(mut v: Vec<f64>) -> Stored {
        let (len, sup) = (v.len(), support(&v));
        let values = if let [(lo, hi)] = sup[..] {
            if v[lo..hi].iter().all(|x| x.to_bits() == 1f64.to_bits()) {
                Values::Ones(lo, hi)
            } else {
                // One range: the vector itself, its ends cut off in place.
                v.truncate(hi);
                v.drain(..lo);
                v.shrink_to_fit();
                Values::Blocks(vec![(lo, v)])
            }
        } else {
            Values::Blocks(sup.iter().map(|&(lo, hi)| (lo, v[lo..hi].to_vec())).collect())
        };
        Stored::new(len, sup, values)
    }

    /// From its values over `lo..lo + v.len()` of `len` samples (one block).
    fn from_window(len: usize, lo: usize, v: Vec<f64>) -> Stored {
        // The support of the window is that of the whole column shifted:
        // the zeros outside it end every range.
        let sup = support(&v).into_iter().map(|(a, b)| (lo + a, lo + b)).collect();
        Stored::new(len, sup, Values::Blocks(vec![(lo, v)]))
    }

    /// From its non-zero values `val` at the ascending samples `idx`.
    fn from_nonzero(len: usize, idx: &[usize], val: &[f64]) -> Stored {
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
    fn made(p: Param, x: &Arc<Coordinates>) -> Stored {
        let mut whole = Vec::with_capacity(x.len());
        fill(p, x, 0, x.len(), &mut whole);
        Stored::new(x.len(), support(&whole), Values::Made { p, x: x.clone() })
    }

    /// `of` with the values `changed` (at ascending samples) in place of
    /// its own: only those that differ are kept, where every non-zero one
    /// lies within the support of `of` (as a step's take-up zone lies
    /// within its half circle); else the whole column.
    fn patched(of: &Arc<Stored>, changed: &[(usize, f64)]) -> Stored {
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
            scratch.clear();
            scratch.resize(hi - lo, 0.0);
            of.for_pieces(lo, hi, |s, v| scratch[s - lo..s - lo + v.len()].copy_from_slice(v));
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

    /// The ranges where the column is not zero.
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

    pub(crate) fn sup(&self) -> &[(usize, usize)] {
        &self.sup
    }

    /// The values over `lo..hi` as one slice, where they are kept so (or
    /// are ones, up to [`ONES`]'s length).
    #[inline]
    fn one_slice(&self, lo: usize, hi: usize) -> Option<&[f64]> {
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
    fn for_pieces(&self, lo: usize, hi: usize, mut f: impl FnMut(usize, &[f64])) {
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
    pub(crate) fn slice(&self, lo: usize, hi: usize) -> &[f64] {
        match self.one_slice(lo, hi) {
            Some(v) => v,
            None => &self.whole.get_or_init(|| self.to_vec())[lo..hi],
        }
    }

    /// The value at sample `i`.
    fn get(&self, i: usize) -> f64 {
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
    fn gather(&self, idx: &[usize], mut put: impl FnMut(usize, f64)) {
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

    /// `dot` of the column's values over `lo..hi` with `v` (that long),
    /// the same bits as `dot` of those values with their zeros.
    fn dot_with(&self, lo: usize, hi: usize, v: &[f64]) -> f64 {
        if let Some(x) = self.one_slice(lo, hi) {
            return dot(x, v);
        }
        let mut acc = crate::kernels::Dot::new(hi - lo);
        self.for_pieces(lo, hi, |s, x| acc.feed(s - lo, x, &v[s - lo..s - lo + x.len()]));
        acc.finish()
    }

    /// `dot` of the whole column with `y` (as long), the same bits.
    fn dot_full(&self, y: &[f64]) -> f64 {
        self.dot_with(0, self.len, y)
    }

    /// `dot` of the whole column with itself, the same bits.
    fn dot_self(&self) -> f64 {
        let mut acc = crate::kernels::Dot::new(self.len);
        self.for_pieces(0, self.len, |s, x| acc.feed(s, x, x));
        acc.finish()
    }

    /// `r[lo..hi] −= c·v` for the column's values `v` there (`sub_scaled`,
    /// the same bits: elementwise).
    fn sub_scaled_from(&self, lo: usize, hi: usize, c: f64, r: &mut [f64]) {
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

    /// Every value, zeros included, in order.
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
    fn values_into(&self, lo: usize, hi: usize, out: &mut Vec<f64>) {
        out.clear();
        match &self.values {
            Values::Made { p, x } => fill(*p, x, lo, hi, out),
            _ => {
                out.resize(hi - lo, 0.0);
                self.for_pieces(lo, hi, |s, v| out[s - lo..s - lo + v.len()].copy_from_slice(v));
            }
        }
    }

    /// [`Stored::range_to_vec`] into `out`, its allocation reused.
    fn range_into(&self, lo: usize, hi: usize, out: &mut Vec<f64>) {
        out.clear();
        out.resize(hi - lo, 0.0);
        self.for_pieces(lo, hi, |s, v| out[s - lo..s - lo + v.len()].copy_from_slice(v));
    }

    /// The whole column.
    fn to_vec(&self) -> Vec<f64> {
        self.range_to_vec(0, self.len)
    }

    /// How many values are kept (not counting those of a patched column's
    /// step).
    #[cfg(test)]
    fn kept(&self) -> usize {
        match &self.values {
            Values::Blocks(blocks) => blocks.iter().map(|b| b.1.len()).sum(),
            Values::Ones(..) | Values::Made { .. } => 0,
            Values::Patched { val, .. } => val.len(),
        }
    }
}

/// The values over a range ([`Stored::slice`]), for the reported values.
impl std::ops::Index<std::ops::Range<usize>> for Stored {
    type Output = [f64];
    fn index(&self, r: std::ops::Range<usize>) -> &[f64] {
        self.slice(r.start, r.end)
    }
}

/// One column of the design.
pub(crate) fn column(p: Param, samples: &[Sample], shape: &Shape) -> Vec<f64> {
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
        Param::Radius { d } => of!(Param::Radius { d }),
        Param::CentreA { d } => of!(Param::CentreA { d }),
        Param::CentreB { d } => of!(Param::CentreB { d }),
        Param::Cos2 => of!(Param::Cos2),
        Param::Sin2 => of!(Param::Sin2),
        Param::DirSin2 => of!(Param::DirSin2),
        Param::StraightA => of!(Param::StraightA),
        Param::StraightB => of!(Param::StraightB),
        Param::Sin4 => of!(Param::Sin4),
        Param::Backlash { axis, end } => of!(Param::Backlash { axis, end }),
        Param::LateralPlay { axis } => of!(Param::LateralPlay { axis }),
        Param::Spike { axis, end } => of!(Param::Spike { axis, end }),
        Param::Cyclic { axis, d, cos } => of!(Param::Cyclic { axis, d, cos }),
        Param::Drift => of!(Param::Drift),
    }
}

/// The samples' coordinates as arrays, from which the geometry-only columns
/// and the plain backlash steps are made ([`fill`]): cos θ, sin θ and the
/// time, and the direction by runs of consecutive samples.
#[derive(Debug, Default)]
struct Coordinates {
    cos: Vec<f64>,
    sin: Vec<f64>,
    t_min: Vec<f64>,
    /// Consecutive samples `lo..hi` of one direction `d`.
    runs: Vec<(usize, usize, f64)>,
}

impl Coordinates {
    fn of(samples: &[Sample]) -> Coordinates {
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
        }
    }

    fn len(&self) -> usize {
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
fn fill(p: Param, x: &Coordinates, lo: usize, hi: usize, out: &mut Vec<f64>) {
    struct Op<'a>(Param, &'a [f64], &'a [f64], &'a [f64], f64, &'a mut Vec<f64>);
    impl pulp::WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _: S) {
            use crate::model::sign;
            let Op(p, c, s, t, d, out) = self;
            // Each kind its own loop.
            macro_rules! each {
                (|$c:ident, $s:ident, $t:ident| $e:expr) => {
                    out.extend(c.iter().zip(s).map(|(&$c, &$s)| $e))
                };
            }
            let run = |dir: i8| if (dir > 0) == (d > 0.0) { 1.0 } else { 0.0 };
            match p {
                Param::Radius { d: dir } => out.resize(out.len() + c.len(), run(dir)),
                Param::CentreA { d: dir } => each!(|c, _s, _t| c * run(dir)),
                Param::CentreB { d: dir } => each!(|_c, s, _t| s * run(dir)),
                Param::Cos2 => each!(|c, _s, _t| 2.0 * c * c - 1.0),
                Param::Sin2 => each!(|c, s, _t| 2.0 * s * c),
                Param::DirSin2 => each!(|c, s, _t| d * (2.0 * s * c)),
                Param::StraightA => each!(|_c, s, _t| -(s * (3.0 - 4.0 * s * s)) / 4.0),
                Param::StraightB => each!(|c, _s, _t| c * (4.0 * c * c - 3.0) / 4.0),
                Param::Sin4 => each!(|c, s, _t| 2.0 * (2.0 * s * c) * (2.0 * c * c - 1.0)),
                Param::LateralPlay { axis: 0 } => each!(|c, _s, _t| 0.5 * d * c.abs()),
                Param::LateralPlay { .. } => each!(|_c, s, _t| 0.5 * d * s.abs()),
                Param::Drift => out.extend_from_slice(t),
                Param::Backlash { axis, end } => {
                    // The axis's own projection and the other's, whose sign
                    // the step takes.
                    let half = if axis == 0 { 0.5 } else { -0.5 };
                    let step = |own: f64, other: f64| {
                        let side = if own != 0.0 && (own > 0.0) == (end > 0) { 1.0 } else { 0.0 };
                        half * d * sign(other) * own * side
                    };
                    if axis == 0 {
                        each!(|c, s, _t| step(c, s));
                    } else {
                        each!(|c, s, _t| step(s, c));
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
        pulp::Arch::new().dispatch(Op(p, c, s, t, d, out));
    }
}

/// The whole column of a geometry-only parameter ([`fill`]); `None` for
/// the shaped parameters.
fn geometry_column(p: Param, x: &Coordinates) -> Option<Vec<f64>> {
    if !is_made(p) || matches!(p, Param::Backlash { .. }) {
        return None;
    }
    let mut v = Vec::with_capacity(x.len());
    fill(p, x, 0, x.len(), &mut v);
    Some(v)
}

/// The backlash column of (`axis`, `end`) as a plain step (no take-up
/// zone) ([`fill`]).
fn step_column(axis: u8, end: i8, x: &Coordinates) -> Vec<f64> {
    let mut v = Vec::with_capacity(x.len());
    fill(Param::Backlash { axis, end }, x, 0, x.len(), &mut v);
    v
}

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
    products: Products<'y>,
    /// Each backlash column as a plain step.
    steps: Vec<(Param, Col)>,
    /// The plain steps the base made, shared.
    base_steps: Vec<((u8, i8), Arc<Stored>)>,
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
            Param::Backlash { axis, end } => {
                [shape.backlash_um[axis as usize][if end > 0 { 0 } else { 1 }], 0.0, 0.0]
            }
            Param::Spike { axis, end } => {
                let [a, b] = shape.spike[axis as usize]
                    .key(shape.backlash_um[axis as usize][if end > 0 { 0 } else { 1 }]);
                [a, b, 0.0]
            }
            Param::Cyclic { axis, .. } => {
                [shape.pitch_mm[axis as usize], shape.radius_mm, shape.lag.rad]
            }
            _ => [0.0; 3],
        }
    }

    /// The samples whose travel past reversal (axis, end) is below `reach`
    /// rad, in order.
    fn within(&mut self, axis: u8, end: i8, samples: &[Sample], reach: f64) -> Vec<usize> {
        let (idx, phi) = self.near(axis, end, samples, reach);
        idx.iter().zip(phi).filter(|(_, p)| **p < reach).map(|(i, _)| *i).collect()
    }

    /// The samples near reversal (axis, end), in order, with their travel
    /// past it: at least those below `reach` rad. Kept from the list made
    /// for that reversal where it reaches as far, else made once more from
    /// every sample (twice as wide as asked, or [`Columns::keep_reach`]):
    /// only these samples' travel is kept, not every sample's.
    fn near(&mut self, axis: u8, end: i8, samples: &[Sample], reach: f64) -> (&[usize], &[f64]) {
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
                    list.idx.iter().zip(&list.phi).filter(|(_, p)| **p < 2.0 * reach).unzip();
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
                // vectorises), then the samples within reach.
                let mut travel = Vec::with_capacity(samples.len().min(MADE_PIECE));
                for (k, piece) in samples.chunks(MADE_PIECE).enumerate() {
                    travel.clear();
                    travel.extend(piece.iter().map(|s| spike_phi(axis, end, s)));
                    for (j, &p) in travel.iter().enumerate() {
                        if p < wide {
                            idx.push(k * MADE_PIECE + j);
                            phi.push(p);
                        }
                    }
                }
                // (Pushed one by one: their spare capacity is let go.)
                idx.shrink_to_fit();
                phi.shrink_to_fit();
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
        at: &[Option<(u8, i8)>],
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
    /// [`column`], tested).
    fn compute(&mut self, p: Param, samples: &[Sample], shape: &Shape) -> Col {
        let margin = reach_margin;
        match p {
            Param::Backlash { axis, end } => {
                let b = shape.backlash_um[axis as usize][if end > 0 { 0 } else { 1 }];
                let step = match self.steps.iter().position(|(q, _)| *q == p) {
                    Some(at) => self.steps[at].1.clone(),
                    None => {
                        let v = match self.base_steps.iter().find(|(k, _)| *k == (axis, end)) {
                            Some((_, v)) => v.clone(),
                            None => Arc::new(Stored::from_vec(step_column(
                                axis,
                                end,
                                &Coordinates::of(samples),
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
                let reach = match shape.spike[axis as usize] {
                    SpikeShape::Decay { width_deg } => {
                        crate::model::DECAY_REACH * width_deg.to_radians()
                    }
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
    pub(crate) fn get(&mut self, params: &[Param], samples: &[Sample], shape: &Shape) -> Vec<Col> {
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
                if let Param::Cyclic { axis, d, cos } = p {
                    // Both parts at once; the other is asked for next.
                    let (sc, cc) = cyclic_pair(axis, d, samples, shape);
                    let other = Param::Cyclic { axis, d, cos: !cos };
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

/// The samples near a reversal ([`Columns::near`]).
#[derive(Debug)]
struct NearList {
    /// The reversal (axis, end).
    at: (u8, i8),
    /// Every sample whose travel past it is below this (rad) is listed.
    reach: f64,
    idx: Vec<usize>,
    /// The travel past the reversal at each ([`spike_phi`]).
    phi: Vec<f64>,
}

/// A column's reach past its reversal in radians, with a margin: basis
/// decides at every sample within it.
fn reach_margin(r: f64) -> f64 {
    r * (1.0 + 1e-9) + 1e-12
}

/// The sine and cosine columns of one axis's cyclic error on run `d`
/// ([`cyclic_columns`]'s values), kept over the run's samples alone and
/// computed a piece of the run at a time, so that the trigonometry's
/// scratch stays small beside the columns.
fn cyclic_pair(axis: u8, d: i8, samples: &[Sample], shape: &Shape) -> (Stored, Stored) {
    const PIECE: usize = 1 << 14;
    let n = samples.len();
    let on_run = |s: &Sample| (d > 0) == (s.d > 0.0);
    let lo = samples.iter().position(on_run).unwrap_or(n);
    let hi = samples.iter().rposition(on_run).map_or(lo, |i| i + 1);
    let (sc, cc) = if hi - lo <= PIECE {
        cyclic_columns(axis, d, &samples[lo..hi], shape)
    } else {
        let (mut sc, mut cc) = (Vec::with_capacity(hi - lo), Vec::with_capacity(hi - lo));
        for a in (lo..hi).step_by(PIECE) {
            let (s, c) = cyclic_columns(axis, d, &samples[a..(a + PIECE).min(hi)], shape);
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
pub(crate) struct Col {
    id: u64,
    v: Arc<Stored>,
    /// The column it differs from at a few samples, when it does.
    patch: Option<Arc<Patch>>,
}

/// A column as another changed at a few samples: `v = of + Σ δᵢ·eᵢ`.
#[derive(Debug)]
pub(crate) struct Patch {
    of: Col,
    /// The changes, at ascending samples.
    delta: Vec<(usize, f64)>,
}

impl Patch {
    /// `Σ δᵢ·xᵢ` over the changes in order, the column's values read in
    /// one walk.
    fn delta_with(&self, x: &Stored) -> f64 {
        let Values::Blocks(blocks) = &x.values else {
            return self.delta.iter().map(|&(i, d)| d * x.get(i)).sum::<f64>();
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
        self.delta.iter().map(|&(i, d)| d * value(i, &mut b)).sum::<f64>()
    }
}

impl std::ops::Deref for Col {
    type Target = Stored;
    fn deref(&self) -> &Stored {
        &self.v
    }
}

/// Products of shaped columns with the base's and with each other, kept
/// across the solves of one analysis: most solves change a few columns.
#[derive(Debug, Default)]
struct Products<'y> {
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
/// serves (SipHash cost 3 % of an analysis's instructions).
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
    fn with_data(&mut self, base: &Base, ecols: &[Col], y: &'y [f64]) -> Vec<f64> {
        if !self.y.is_some_and(|old| std::ptr::eq(old, y) || old == y) {
            self.y = Some(y);
            self.base_y = if base.made {
                let mut dots: Vec<_> =
                    base.cols.iter().map(|_| crate::kernels::Dot::new(y.len())).collect();
                base.by_pieces(0, y.len(), |a, b, vals| {
                    for ((dot, c), v) in dots.iter_mut().zip(&base.cols).zip(vals) {
                        for (s, e) in within(c.sup(), a, b) {
                            dot.feed(s, &v[s - a..e - a], &y[s..e]);
                        }
                    }
                });
                dots.into_iter().map(crate::kernels::Dot::finish).collect()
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
    fn with_base(&mut self, base: &Base, c: &Col) -> Vec<f64> {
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
    fn pair(&mut self, a: &Col, b: &Col) -> f64 {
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

/// The geometry-only part of the design, computed once per plan, with its
/// Gram matrix. The shape-dependent columns (backlash with its take-up
/// zone, cyclic errors, spikes) are added to it block-wise by
/// [`solve_with`] and [`Fixed`], so the searches and refinements never form
/// the base's products again.
#[derive(Debug)]
pub(crate) struct Base {
    params: Vec<Param>,
    dropped: Vec<Param>,
    cols: Vec<Arc<Stored>>,
    norms: Vec<f64>,
    /// `XᵀX` of the unscaled columns, row-major, for the normal-equation
    /// path of the intermediate solves ([`Normal`]).
    gram: Vec<f64>,
    /// The plain backlash step (no take-up zone) of each reversal, made
    /// here from the coordinates as arrays and shared with the column
    /// cache, which keeps no coordinates of its own.
    steps: Vec<((u8, i8), Arc<Stored>)>,
    /// Whether the columns are made where read ([`MADE_ABOVE`]): then the
    /// passes over them make every column a piece of samples at a time
    /// ([`Base::by_pieces`]), reading the coordinates once for all.
    made: bool,
}

impl Base {
    /// The parameters factored (the dependent ones dropped).
    pub(crate) fn params(&self) -> &[Param] {
        &self.params
    }

    /// Their Gram matrix `XᵀX`, row-major.
    pub(crate) fn gram(&self) -> &[f64] {
        &self.gram
    }
}

pub(crate) use crate::kernels::{dot, sum};

/// The index ranges where a column is not zero (gaps of fewer than 32 zeros
/// bridged): a cyclic column lives on one run, a backlash column on half the
/// circle, a spike near its reversal, so their products need only overlaps.
fn support(c: &[f64]) -> Vec<(usize, usize)> {
    // Compiled inside pulp's dispatch: the block tests four or eight lanes
    // wide where the processor has AVX.
    struct Op<'a>(&'a [f64]);
    impl pulp::WithSimd for Op<'_> {
        type Output = Vec<(usize, usize)>;
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _: S) -> Vec<(usize, usize)> {
            support_scan(self.0)
        }
    }
    pulp::Arch::new().dispatch(Op(c))
}

/// [`support`]'s scan, inlined into its dispatch.
#[inline(always)]
fn support_scan(c: &[f64]) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    let mut push = |lo: usize, hi: usize| match out.last_mut() {
        Some(last) if lo - last.1 < 32 => last.1 = hi,
        _ => out.push((lo, hi)),
    };
    // 64 samples at a time: a block that does not end the current run or
    // start one is passed over by one branch-free test, which the compiler
    // vectorises; in the others the runs' ends come from a mask's bits.
    let mut start: Option<usize> = None;
    for (b, chunk) in c.chunks(64).enumerate() {
        let base = 64 * b;
        let uniform = if start.is_some() {
            !chunk.iter().fold(false, |a, v| a | (*v == 0.0))
        } else {
            !chunk.iter().fold(false, |a, v| a | (*v != 0.0))
        };
        if uniform {
            continue;
        }
        let mut m = 0u64;
        for (j, v) in chunk.iter().enumerate() {
            m |= u64::from(*v != 0.0) << j;
        }
        let valid = if chunk.len() == 64 { !0u64 } else { (1u64 << chunk.len()) - 1 };
        let mut pos = 0u32;
        loop {
            let from = valid & (!0u64 << pos);
            let rest = if start.is_some() { !m & from } else { m & from };
            if rest == 0 {
                break;
            }
            pos = rest.trailing_zeros();
            match start.take() {
                Some(lo) => push(lo, base + pos as usize),
                None => start = Some(base + pos as usize),
            }
        }
    }
    if let Some(lo) = start {
        push(lo, c.len());
    }
    out
}

/// [`support`] from the indices of the nonzero values, ascending.
fn support_of(nonzero: &[usize]) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    for &i in nonzero {
        match out.last_mut() {
            // Gaps of fewer than 32 zeros bridged, as `support` does.
            Some(last) if i - last.1 < 32 => last.1 = i + 1,
            _ => out.push((i, i + 1)),
        }
    }
    out
}

/// `aᵀb` over the overlap of their supports.
fn dot_on(a: &Stored, b: &Stored) -> f64 {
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

/// The Cholesky factor of a symmetric positive definite `k × k` matrix
/// (row-major, lower triangle used), or the first column whose pivot falls
/// below `tol` relative to its diagonal (near-dependent).
fn cholesky(g: &[f64], k: usize, tol: f64) -> Result<Vec<f64>, usize> {
    let mut l = vec![0.0; k * k];
    for j in 0..k {
        let mut d = g[j * k + j];
        for t in 0..j {
            d -= l[j * k + t] * l[j * k + t];
        }
        if d.is_nan() || d <= tol * g[j * k + j] {
            return Err(j);
        }
        let djj = d.sqrt();
        l[j * k + j] = djj;
        for r in j + 1..k {
            let mut v = g[r * k + j];
            for t in 0..j {
                v -= l[r * k + t] * l[j * k + t];
            }
            l[r * k + j] = v / djj;
        }
    }
    Ok(l)
}

/// Solves `L·x = b` in place (L lower triangular, row-major).
fn forward(l: &[f64], k: usize, b: &mut [f64]) {
    for i in 0..k {
        let mut v = b[i];
        for t in 0..i {
            v -= l[i * k + t] * b[t];
        }
        b[i] = v / l[i * k + i];
    }
}

/// Solves `Lᵀ·x = b` in place.
fn backward(l: &[f64], k: usize, b: &mut [f64]) {
    for i in (0..k).rev() {
        let mut v = b[i];
        for t in i + 1..k {
            v -= l[t * k + i] * b[t];
        }
        b[i] = v / l[i * k + i];
    }
}

/// The normal equations of the base and some extra columns, scaled to unit
/// diagonal and factored by Cholesky. The intermediate solves (the
/// backlash refinements, the residuals the searches start from) and the
/// searches' fixed model use them: with unit-norm columns the design's
/// condition is a few tens, so squaring it costs nothing that matters for
/// a search, and the Gram matrix of the base is formed once per plan. The
/// reported fit is always the QR solve ([`solve_with`] with
/// [`Stats::Full`]); near-dependent columns send the search back to QR too.
struct Normal {
    k: usize,
    /// 1/‖column‖ of each column.
    scale: Vec<f64>,
    /// The scaled Gram matrix, row-major, and its Cholesky factor.
    g: Vec<f64>,
    l: Vec<f64>,
    /// Coefficients of the unscaled columns.
    coef: Vec<f64>,
}

impl Normal {
    /// `Err(j)` names the first near-dependent column (base columns first).
    /// The extra columns' products come from (and go to) `products`.
    fn new<'y>(
        base: &Base,
        ecols: &[Col],
        products: &mut Products<'y>,
        y: &'y [f64],
        tol: f64,
    ) -> Result<Normal, usize> {
        let (k0, m) = (base.cols.len(), ecols.len());
        let k = k0 + m;
        let mut g = vec![0.0; k * k];
        for i in 0..k0 {
            g[i * k..i * k + k0].copy_from_slice(&base.gram[i * k0..(i + 1) * k0]);
        }
        for (a, ca) in ecols.iter().enumerate() {
            let i = k0 + a;
            for (j, v) in products.with_base(base, ca).into_iter().enumerate() {
                g[i * k + j] = v;
                g[j * k + i] = v;
            }
            for (b, cb) in ecols[..=a].iter().enumerate() {
                let v = products.pair(ca, cb);
                g[i * k + k0 + b] = v;
                g[(k0 + b) * k + i] = v;
            }
        }
        let scale: Vec<f64> =
            (0..k).map(|j| 1.0 / g[j * k + j].sqrt().max(f64::MIN_POSITIVE)).collect();
        for i in 0..k {
            for j in 0..k {
                g[i * k + j] *= scale[i] * scale[j];
            }
        }
        let l = cholesky(&g, k, tol)?;
        let mut coef: Vec<f64> = products.with_data(base, ecols, y);
        for (c, s) in coef.iter_mut().zip(&scale) {
            *c *= s;
        }
        forward(&l, k, &mut coef);
        backward(&l, k, &mut coef);
        for (c, s) in coef.iter_mut().zip(&scale) {
            *c *= s;
        }
        Ok(Normal { k, scale, g, l, coef })
    }

    /// One step of iterative refinement: the normal equations solved again
    /// for the explicit residual `r` (updated in place), which brings the
    /// coefficients to the accuracy of a QR solve when κ²·ε is small.
    fn refine(&mut self, base: &Base, ecols: &[Col], r: &mut [f64]) {
        let k0 = base.cols.len();
        let col = |j: usize| if j < k0 { &*base.cols[j] } else { &*ecols[j - k0].v };
        let range_dots = |c: &Stored, r: &[f64]| -> f64 {
            c.sup().iter().map(|&(lo, hi)| c.dot_with(lo, hi, &r[lo..hi])).sum::<f64>()
        };
        let mut delta: Vec<f64> = if base.made {
            // The base's products over each range of its supports, fed a
            // piece at a time, summed as above.
            let mut dots: Vec<Vec<crate::kernels::Dot>> = base
                .cols
                .iter()
                .map(|c| {
                    c.sup().iter().map(|&(lo, hi)| crate::kernels::Dot::new(hi - lo)).collect()
                })
                .collect();
            base.by_pieces(0, r.len(), |a, b, vals| {
                for ((dots, c), v) in dots.iter_mut().zip(&base.cols).zip(vals) {
                    let first = c.sup().partition_point(|&(_, e)| e <= a);
                    for (&(lo, hi), dot) in c.sup()[first..].iter().zip(&mut dots[first..]) {
                        if lo >= b {
                            break;
                        }
                        let (s, e) = (lo.max(a), hi.min(b));
                        dot.feed(s - lo, &v[s - a..e - a], &r[s..e]);
                    }
                }
            });
            let base_part =
                dots.into_iter().map(|d| d.into_iter().map(|d| d.finish()).sum::<f64>());
            base_part.chain(ecols.iter().map(|c| range_dots(c, r))).collect()
        } else {
            (0..self.k).map(|j| range_dots(col(j), r)).collect()
        };
        for (d, s) in delta.iter_mut().zip(&self.scale) {
            *d *= s;
        }
        forward(&self.l, self.k, &mut delta);
        backward(&self.l, self.k, &mut delta);
        let step: Vec<f64> = delta.iter().zip(&self.scale).map(|(d, s)| d * s).collect();
        for (c, s) in self.coef.iter_mut().zip(&step) {
            *c += s;
        }
        self.subtract(base, ecols, &step, r);
    }

    /// `r −= Σ c_j·col_j` over the columns in order (the base's first),
    /// each over its support: the base's a piece at a time where they are
    /// made (every sample still sees the columns in the same order).
    fn subtract(&self, base: &Base, ecols: &[Col], coef: &[f64], r: &mut [f64]) {
        let k0 = base.cols.len();
        if base.made {
            base.by_pieces(0, r.len(), |a, b, vals| {
                for ((c, col), v) in coef.iter().zip(&base.cols).zip(vals) {
                    for (s, e) in within(col.sup(), a, b) {
                        crate::kernels::sub_scaled(&mut r[s..e], *c, &v[s - a..e - a]);
                    }
                }
            });
        }
        let from = if base.made { k0 } else { 0 };
        let cols = base.cols.iter().map(|c| &**c).chain(ecols.iter().map(|c| &*c.v));
        for (c, col) in coef.iter().zip(cols).skip(from) {
            for &(lo, hi) in col.sup() {
                col.sub_scaled_from(lo, hi, *c, r);
            }
        }
    }

    /// `y` less the fitted columns.
    fn residual(&self, base: &Base, ecols: &[Col], y: &[f64]) -> Vec<f64> {
        let mut r = y.to_vec();
        self.subtract(base, ecols, &self.coef, &mut r);
        r
    }
}

fn unit_norm(cols: &[Stored]) -> (Mat<f64>, Vec<f64>) {
    let n = cols.first().map_or(0, |c| c.len);
    let norms: Vec<f64> = cols.iter().map(|c| c.dot_self().sqrt().max(f64::MIN_POSITIVE)).collect();
    let mut a = Mat::<f64>::zeros(n, cols.len());
    for (j, (col, nrm)) in cols.iter().zip(&norms).enumerate() {
        for (dst, v) in a.col_mut(j).iter_mut().zip(col.to_vec()) {
            *dst = v / nrm;
        }
    }
    (a, norms)
}

/// Above this many samples (both runs) the geometry-only columns and the
/// plain steps are not kept but made again from the samples' coordinates
/// wherever they are read ([`Values::Made`]): 24 bytes per sample instead
/// of about a hundred. Below it they are kept (a few megabytes at most),
/// since reading them is cheaper than making them again.
const MADE_ABOVE: usize = 1 << 16;

#[cfg(test)]
thread_local! {
    /// [`MADE_ABOVE`] for the tests that make every column so.
    static MADE_ABOVE_IN_TESTS: std::cell::Cell<Option<usize>> = const { std::cell::Cell::new(None) };
}

impl Base {
    /// For each piece `a..b` of `lo..hi` in order (at most [`MADE_PIECE`]
    /// long), every column's values at its samples, to `f`; only those
    /// within a column's support are to be read.
    fn by_pieces(&self, lo: usize, hi: usize, mut f: impl FnMut(usize, usize, &[Vec<f64>])) {
        let len = hi.saturating_sub(lo).min(MADE_PIECE);
        let mut bufs: Vec<Vec<f64>> = self.cols.iter().map(|_| Vec::with_capacity(len)).collect();
        for a in (lo..hi).step_by(MADE_PIECE) {
            let b = (a + MADE_PIECE).min(hi);
            for (buf, c) in bufs.iter_mut().zip(&self.cols) {
                c.values_into(a, b, buf);
            }
            f(a, b, &bufs);
        }
    }

    /// `cᵀx` ([`dot_on`]) for every column x, the columns made a piece at
    /// a time over c's support.
    fn products_by_pieces(&self, c: &Stored) -> Vec<f64> {
        // Each column's overlaps with c's support in dot_on's order, with
        // the product over each.
        let mut dots: Vec<Overlaps> = self
            .cols
            .iter()
            .map(|x| {
                let mut overlaps = Vec::new();
                for &(lo, hi) in c.sup() {
                    for (s, e) in within(x.sup(), lo, hi) {
                        overlaps.push((s, e, crate::kernels::Dot::new(e - s)));
                    }
                }
                overlaps
            })
            .collect();
        let mut cv = Vec::new();
        for &(lo, hi) in c.sup() {
            self.by_pieces(lo, hi, |a, b, vals| {
                c.values_into(a, b, &mut cv);
                for (overlaps, v) in dots.iter_mut().zip(vals) {
                    let first = overlaps.partition_point(|o| o.1 <= a);
                    for (s, e, dot) in overlaps[first..].iter_mut().take_while(|o| o.0 < b) {
                        let (p, q) = ((*s).max(a), (*e).min(b));
                        dot.feed(p - *s, &cv[p - a..q - a], &v[p - a..q - a]);
                    }
                }
            });
        }
        dots.into_iter()
            .map(|overlaps| overlaps.into_iter().fold(0.0, |sum, (_, _, dot)| sum + dot.finish()))
            .collect()
    }

    /// Factors the columns of `params`, dropping those that are dependent.
    pub(crate) fn new(
        params: &[Param],
        samples: &[Sample],
        shape: &Shape,
    ) -> Result<Base, FitError> {
        #[cfg(test)]
        let limit = MADE_ABOVE_IN_TESTS.get().unwrap_or(MADE_ABOVE);
        #[cfg(not(test))]
        let limit = MADE_ABOVE;
        Base::made_above(params, samples, shape, limit)
    }

    /// [`Base::new`], its columns made where read when there are more than
    /// `limit` samples.
    fn made_above(
        params: &[Param],
        samples: &[Sample],
        shape: &Shape,
        limit: usize,
    ) -> Result<Base, FitError> {
        let mut params = params.to_vec();
        let made = samples.len() > limit;
        // Kept by the columns made from them; else needed only here, each
        // column kept over its support as soon as it is made.
        let coords = Arc::new(Coordinates::of(samples));
        let mut cols: Vec<Stored> = params
            .iter()
            .map(|&p| match geometry_column(p, &coords) {
                Some(_) if made => Stored::made(p, &coords),
                Some(v) => Stored::from_vec(v),
                None => Stored::from_vec(column(p, samples, shape)),
            })
            .collect();
        let steps = (0..2u8)
            .flat_map(|axis| [1i8, -1].map(|end| (axis, end)))
            .map(|(axis, end)| {
                let step = if made {
                    Stored::made(Param::Backlash { axis, end }, &coords)
                } else {
                    Stored::from_vec(step_column(axis, end, &coords))
                };
                ((axis, end), Arc::new(step))
            })
            .collect();
        drop(coords);
        let mut dropped = Vec::new();
        loop {
            let k = params.len();
            // Products over the overlaps of the columns' supports (a run's
            // own columns are zero on the other run).
            let gram = if made {
                gram_by_blocks(&cols)
            } else {
                let mut gram = vec![0.0; k * k];
                for i in 0..k {
                    for j in 0..=i {
                        gram[i * k + j] = dot_on(&cols[i], &cols[j]);
                        gram[j * k + i] = gram[i * k + j];
                    }
                }
                gram
            };
            let norms: Vec<f64> =
                (0..k).map(|j| gram[j * k + j].sqrt().max(f64::MIN_POSITIVE)).collect();
            // Cholesky of the unit-scaled Gram matrix proves independence
            // cheaply where every pivot exceeds 1e-12 (R's diagonal 1e-6);
            // below that, Householder QR (faer) decides what is dependent.
            let scaled: Vec<f64> =
                (0..k * k).map(|ij| gram[ij] / (norms[ij / k] * norms[ij % k])).collect();
            if cholesky(&scaled, k, 1e-12).is_err() {
                let (xs, _) = unit_norm(&cols);
                let qr = xs.qr();
                let r = qr.thin_R();
                let diag_max = (0..k).map(|j| r[(j, j)].abs()).fold(0.0, f64::max);
                if let Some(bad) = (0..k).find(|&j| r[(j, j)].abs() <= 1e-9 * diag_max) {
                    dropped.push(params.remove(bad));
                    cols.remove(bad);
                    continue;
                }
            }
            let cols = cols.into_iter().map(Arc::new).collect();
            return Ok(Base { params, dropped, cols, norms, gram, steps, made });
        }
    }
}

/// The overlaps of two supports (`lo..hi`, in order), each with the
/// product of two columns over it, fed a piece at a time.
type Overlaps = Vec<(usize, usize, crate::kernels::Dot)>;

/// The Gram matrix of `cols` (row-major), [`dot_on`]'s products to the bit,
/// with the columns made a block of samples at a time: a scratch of a block
/// per column, not the whole columns, and each product fed a block at a
/// time ([`crate::kernels::Dot`]; the values fed outside a column's support
/// are zeros, which add nothing).
fn gram_by_blocks(cols: &[Stored]) -> Vec<f64> {
    const BLOCK: usize = 1 << 14;
    let (k, n) = (cols.len(), cols.first().map_or(0, |c| c.len));
    // Each pair's overlaps of supports, as dot_on takes them, with the
    // product over each.
    let mut pairs: Vec<(usize, usize, Overlaps)> = Vec::new();
    for i in 0..k {
        for j in 0..=i {
            let (sa, sb) = (cols[i].sup(), cols[j].sup());
            let (mut a, mut b, mut overlaps) = (0, 0, Vec::new());
            while a < sa.len() && b < sb.len() {
                let (lo, hi) = (sa[a].0.max(sb[b].0), sa[a].1.min(sb[b].1));
                if lo < hi {
                    overlaps.push((lo, hi, crate::kernels::Dot::new(hi - lo)));
                }
                if sa[a].1 <= sb[b].1 {
                    a += 1;
                } else {
                    b += 1;
                }
            }
            pairs.push((i, j, overlaps));
        }
    }
    let mut bufs: Vec<Vec<f64>> = cols.iter().map(|_| Vec::with_capacity(BLOCK)).collect();
    for a in (0..n).step_by(BLOCK) {
        let b = (a + BLOCK).min(n);
        for (buf, c) in bufs.iter_mut().zip(cols) {
            c.values_into(a, b, buf);
        }
        for (i, j, overlaps) in &mut pairs {
            for (lo, hi, dot) in overlaps.iter_mut() {
                let (s, e) = ((*lo).max(a), (*hi).min(b));
                if s < e {
                    let (x, y) = (&bufs[*i], &bufs[*j]);
                    dot.feed(s - *lo, &x[s - a..e - a], &y[s - a..e - a]);
                }
            }
        }
    }
    let mut gram = vec![0.0; k * k];
    for (i, j, overlaps) in pairs {
        let sum = overlaps.into_iter().fold(0.0, |sum, (_, _, dot)| sum + dot.finish());
        gram[i * k + j] = sum;
        gram[j * k + i] = sum;
    }
    gram
}

/// Least squares of `y` on the base and the `extra` columns, by the
/// unit-scaled normal equations ([`Normal`]) where they are as good as QR:
/// [`Stats::Fast`] (the searches' intermediate solves) whenever Cholesky's
/// pivots stay above 1e-12; [`Stats::Full`] (the reported fit) when, in
/// addition, the design's condition κ is at most 1e4, refined once on the
/// explicit residual (κ²·ε ≤ 2·10⁻⁸, so the refined coefficients are those
/// of a QR solve to the printed digit). Otherwise by Householder QR
/// ([`solve_qr`]), which decides what is dependent and drops it.
pub(crate) fn solve_with<'y>(
    base: &Base,
    extra: &[Param],
    samples: &[Sample],
    y: &'y [f64],
    shape: &Shape,
    cache: &mut Columns<'y>,
    stats: Stats,
) -> Result<Solution, FitError> {
    let n = samples.len();
    let k0 = base.params.len();
    let extra = extra.to_vec();
    let ecols = cache.get(&extra, samples, shape);
    let dropped = base.dropped.clone();
    if n > k0 + extra.len() {
        // Pivots below 1e-12 (R's diagonal below 1e-6) go to QR, which
        // decides what is dependent.
        if let Ok(mut ne) = Normal::new(base, &ecols, &mut cache.products, y, 1e-12) {
            let params: Vec<Param> = base.params.iter().chain(&extra).copied().collect();
            if stats == Stats::Coefficients {
                return Ok(Solution {
                    params,
                    coef: ne.coef,
                    std_err: vec![f64::NAN; ne.k],
                    corr: Vec::new(),
                    vif: Vec::new(),
                    rms: f64::NAN,
                    residual: Vec::new(),
                    condition: f64::NAN,
                    dropped,
                    columns: Vec::new(),
                    extents: Vec::new(),
                });
            }
            let mut residual = ne.residual(base, &ecols, y);
            if stats == Stats::Fast {
                let rss: f64 = dot(&residual, &residual);
                return Ok(Solution {
                    params,
                    coef: ne.coef,
                    std_err: vec![f64::NAN; ne.k],
                    corr: Vec::new(),
                    vif: Vec::new(),
                    rms: (rss / n as f64).sqrt(),
                    residual,
                    condition: f64::NAN,
                    dropped,
                    columns: Vec::new(),
                    extents: Vec::new(),
                });
            }
            // The reported fit: Lᵀ is the R of the unit-norm design's QR.
            // Where its condition κ is at most 1e4 (κ²·ε ≤ 2·10⁻⁸), one
            // refinement step on the explicit residual makes this solve as
            // accurate as Householder QR; a worse design goes to QR.
            let k = ne.k;
            let r = Mat::from_fn(k, k, |i, j| if i <= j { ne.l[j * k + i] } else { 0.0 });
            let condition = condition_of_gram(&ne.g, k)?;
            if condition <= 1e4 {
                ne.refine(base, &ecols, &mut residual);
                let rss: f64 = dot(&residual, &residual);
                let norms: Vec<f64> = ne.scale.iter().map(|s| 1.0 / s).collect();
                let Design { columns, extents } = design(base, &ecols);
                let (std_err, corr, vif) = std_errors(r.as_ref(), &norms, rss, n);
                return Ok(Solution {
                    params,
                    std_err,
                    corr,
                    vif,
                    coef: ne.coef,
                    rms: (rss / n as f64).sqrt(),
                    residual,
                    condition,
                    dropped,
                    columns,
                    extents,
                });
            }
        }
    }
    solve_qr(base, extra, ecols, y, dropped, stats)
}

/// The Householder QR path of [`solve_with`]: near-dependent designs, and
/// the reference the normal-equation path is tested against.
fn solve_qr(
    base: &Base,
    mut extra: Vec<Param>,
    mut ecols: Vec<Col>,
    y: &[f64],
    mut dropped: Vec<Param>,
    stats: Stats,
) -> Result<Solution, FitError> {
    let (n, k0) = (y.len(), base.params.len());
    loop {
        let m = extra.len();
        let k = k0 + m;
        if n <= k {
            return Err(FitError::TooFewSamples { samples: n, parameters: k });
        }
        // One Householder QR (faer) of the unit-norm design with y
        // appended: the last column of R holds Qᵀy, so Q is never formed.
        // The base's columns were kept independent by its own QR; a shaped
        // column is dependent when its pivot vanishes.
        let enorms: Vec<f64> =
            ecols.iter().map(|c| c.dot_self().sqrt().max(f64::MIN_POSITIVE)).collect();
        let norms: Vec<f64> = base.norms.iter().chain(&enorms).copied().collect();
        let mut a = Mat::<f64>::zeros(n, k + 1);
        let cols = base.cols.iter().map(|c| &**c).chain(ecols.iter().map(|c| &*c.v));
        for (j, (col, nrm)) in cols.zip(&norms).enumerate() {
            for (dst, v) in a.col_mut(j).iter_mut().zip(col.to_vec()) {
                *dst = v / nrm;
            }
        }
        for (dst, v) in a.col_mut(k).iter_mut().zip(y) {
            *dst = *v;
        }
        let qr = a.qr();
        let rz = qr.thin_R();
        if let Some(bad) = (k0..k).find(|&j| rz[(j, j)].abs() <= 1e-9) {
            dropped.push(extra.remove(bad - k0));
            ecols.remove(bad - k0);
            continue;
        }
        let r = Mat::from_fn(k, k, |i, j| rz[(i, j)]);
        let mut x: Vec<f64> = (0..k).map(|i| rz[(i, k)]).collect();
        for i in (0..k).rev() {
            let s: f64 = (i + 1..k).map(|j| r[(i, j)] * x[j]).sum();
            x[i] = (x[i] - s) / r[(i, i)];
        }
        let coef: Vec<f64> = x.iter().zip(&norms).map(|(c, nrm)| c / nrm).collect();
        let mut residual = y.to_vec();
        let cols = base.cols.iter().map(|c| &**c).chain(ecols.iter().map(|c| &*c.v));
        for (c, col) in coef.iter().zip(cols) {
            for &(lo, hi) in col.sup() {
                col.for_pieces(lo, hi, |s, x| {
                    for (ri, v) in residual[s..s + x.len()].iter_mut().zip(x) {
                        *ri -= c * v;
                    }
                });
            }
        }
        let rss: f64 = dot(&residual, &residual);
        let ((std_err, corr, vif), condition) = if stats == Stats::Full {
            (std_errors(r.as_ref(), &norms, rss, n), condition_of(r.as_ref())?)
        } else {
            ((vec![f64::NAN; k], Vec::new(), Vec::new()), f64::NAN)
        };
        let params: Vec<Param> = base.params.iter().chain(&extra).copied().collect();
        // The columns go out only with the final solution (for contributions).
        let Design { columns, extents } =
            if stats == Stats::Full { design(base, &ecols) } else { Design::default() };
        return Ok(Solution {
            columns,
            extents,
            params,
            coef,
            std_err,
            corr,
            vif,
            rms: (rss / n as f64).sqrt(),
            residual,
            condition,
            dropped,
        });
    }
}

/// Standard errors `σ·‖row j of R⁻¹‖ / ‖column j‖` from the R of the
/// unit-norm design, `(RᵀR)⁻¹ = R⁻¹R⁻ᵀ`, and the coefficients' correlation
/// matrix `Cᵢⱼ/√(CᵢᵢCⱼⱼ)` with `C = R⁻¹R⁻ᵀ` (scale-free, so the unit norms
/// do not enter).
fn std_errors(
    r: faer::MatRef<'_, f64>,
    norms: &[f64],
    rss: f64,
    n: usize,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let k = r.ncols();
    let sigma2 = rss / (n - k) as f64;
    let rinv = upper_inverse(r);
    // R⁻¹'s rows as plain slices (upper triangular), summed in column order.
    let rows: Vec<f64> = (0..k * k).map(|ij| rinv[(ij / k, ij % k)]).collect();
    let row = |i: usize, j: usize| -> f64 {
        let c0 = i.max(j);
        let (a, b) = (&rows[i * k + c0..(i + 1) * k], &rows[j * k + c0..(j + 1) * k]);
        a.iter().zip(b).map(|(x, y)| x * y).sum()
    };
    let diag: Vec<f64> = (0..k).map(|j| row(j, j)).collect();
    let std_err = (0..k).map(|j| (sigma2 * diag[j]).sqrt() / norms[j]).collect();
    let mut corr = vec![0.0; k * k];
    for i in 0..k {
        corr[i * k + i] = 1.0;
        for j in 0..i {
            let c = row(i, j) / (diag[i] * diag[j]).sqrt();
            corr[i * k + j] = c;
            corr[j * k + i] = c;
        }
    }
    (std_err, corr, diag)
}

/// The condition number of the unit-norm design: that of its R.
fn condition_of(r: faer::MatRef<'_, f64>) -> Result<f64, FitError> {
    let sv = r.singular_values().map_err(|_| FitError::Numerical { what: "singular values" })?;
    let (smax, smin) = sv.iter().fold((0.0f64, f64::MAX), |(a, b), &v| (a.max(v), b.min(v)));
    Ok(smax / smin.max(f64::MIN_POSITIVE))
}

/// The condition number of the unit-norm design from its Gram matrix
/// `G = XᵀX` (`k × k`, row-major): `√(λmax/λmin)`. nalgebra reduces G to
/// a tridiagonal T by Householder reflections; only T's two extreme
/// eigenvalues are needed, found by bisection on Sturm counts
/// ([`extreme_eigenvalues`]) in a tenth of the time of all of them. The
/// eigenvalues carry an absolute error of about ε·λmax, so κ is good to
/// κ²·ε relative: used only where κ ≤ 10⁴.
fn condition_of_gram(g: &[f64], k: usize) -> Result<f64, FitError> {
    let m = nalgebra::DMatrix::from_row_slice(k, k, g);
    let (d, e) = nalgebra::linalg::SymmetricTridiagonal::new(m).unpack_tridiagonal();
    let (lmin, lmax) = extreme_eigenvalues(d.as_slice(), e.as_slice());
    if !(lmin > 0.0 && lmax.is_finite()) {
        return Err(FitError::Numerical { what: "eigenvalues of the Gram matrix" });
    }
    Ok((lmax / lmin).sqrt())
}

/// The least and greatest eigenvalues of the symmetric tridiagonal matrix
/// with diagonal `d` and off-diagonal `e` (one shorter), by bisection
/// within the Gershgorin bounds to 1e-13 relative (κ is reported to a few
/// digits): the number of eigenvalues below x is the number of negative
/// pivots of `T − x·I = LDLᵀ` (Sturm), which is backward stable, so each is
/// found to about ε·‖T‖ besides. NaN where the input is not finite.
fn extreme_eigenvalues(d: &[f64], e: &[f64]) -> (f64, f64) {
    let k = d.len();
    if k == 0 || d.iter().chain(e).any(|v| !v.is_finite()) {
        return (f64::NAN, f64::NAN);
    }
    let off = |i: usize| if i < e.len() { e[i].abs() } else { 0.0 };
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for (i, &di) in d.iter().enumerate() {
        let r = off(i) + if i > 0 { off(i - 1) } else { 0.0 };
        (lo, hi) = (lo.min(di - r), hi.max(di + r));
    }
    let norm = lo.abs().max(hi.abs()).max(f64::MIN_POSITIVE);
    // A zero pivot is replaced by a tiny one of the same scale.
    let tiny = f64::EPSILON * f64::EPSILON * norm;
    // The Sturm counts at two points in one pass: two independent chains
    // of divisions, which the processor overlaps.
    let below = |x: [f64; 2]| -> [usize; 2] {
        let mut q = [d[0] - x[0], d[0] - x[1]];
        let mut count = q.map(|q| usize::from(q < 0.0));
        for i in 1..k {
            let e2 = e[i - 1] * e[i - 1];
            for j in 0..2 {
                let p = if q[j] == 0.0 { tiny } else { q[j] };
                q[j] = d[i] - x[j] - e2 / p;
                count[j] += usize::from(q[j] < 0.0);
            }
        }
        count
    };
    // For each of the least (at least one count) and the greatest (all k)
    // the bracket [a, b] with a below it and b at or above; halved until
    // it is within 1e-13 of the eigenvalue (its float error is larger).
    let want = [1, k];
    let (mut a, mut b) = ([lo - f64::EPSILON * norm; 2], [hi + f64::EPSILON * norm; 2]);
    for _ in 0..200 {
        let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        let done =
            |j: usize| b[j] - a[j] <= 1e-13 * mid[j].abs() || mid[j] <= a[j] || mid[j] >= b[j];
        if done(0) && done(1) {
            break;
        }
        let c = below(mid);
        for j in 0..2 {
            if c[j] >= want[j] {
                b[j] = mid[j];
            } else {
                a[j] = mid[j];
            }
        }
    }
    (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]))
}

fn upper_inverse(r: faer::MatRef<'_, f64>) -> Mat<f64> {
    let k = r.ncols();
    let mut inv = Mat::<f64>::zeros(k, k);
    for j in 0..k {
        inv[(j, j)] = 1.0 / r[(j, j)];
        for i in (0..j).rev() {
            let s: f64 = (i + 1..=j).map(|m| r[(i, m)] * inv[(m, j)]).sum();
            inv[(i, j)] = -s / r[(i, i)];
        }
    }
    inv
}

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
                let mut dots: Vec<_> = (0..k0).map(|_| crate::kernels::Dot::new(hi - lo)).collect();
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
        let mut rows = vec![0.0; idx.len() * w];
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
            for (k, row) in rows[t * w..e * w].chunks_exact_mut(w).enumerate() {
                for ((r, v), sc) in row.iter_mut().zip(&vals).zip(&self.scale) {
                    *r = v[k] * sc;
                }
                row[self.k] = self.residual[lo + k];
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
        impl pulp::WithSimd for Op<'_> {
            type Output = Vec<f64>;
            #[inline(always)]
            fn with_simd<S: pulp::Simd>(self, _: S) -> Vec<f64> {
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
        let mut acc = pulp::Arch::new().dispatch(Op(&col.val, at, rows, k + 1));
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
        // G = VᵀV − WᵀW, then the Cholesky of G skipping dependent columns;
        // the explained sum is |L_G⁻¹b|².
        let mut g = vec![0.0; m * m];
        for a in 0..m {
            for c in 0..=a {
                let vv = if a == c { cols[a].scale } else { cols[a].col.dot(&cols[c].col) };
                let ww: f64 = cols[a].w.iter().zip(&cols[c].w).map(|(x, y)| x * y).sum();
                g[a * m + c] = vv - ww;
                g[c * m + a] = vv - ww;
            }
        }
        let mut l = vec![0.0; m * m];
        let mut keep = vec![false; m];
        let mut z = vec![0.0; m];
        let mut explained = 0.0;
        for j in 0..m {
            let mut d = g[j * m + j];
            for t in (0..j).filter(|&t| keep[t]) {
                d -= l[j * m + t] * l[j * m + t];
            }
            if d.is_nan() || d <= 1e-12 * cols[j].scale {
                continue;
            }
            let djj = d.sqrt();
            l[j * m + j] = djj;
            keep[j] = true;
            for r in j + 1..m {
                let mut s = g[r * m + j];
                for t in (0..j).filter(|&t| keep[t]) {
                    s -= l[r * m + t] * l[j * m + t];
                }
                l[r * m + j] = s / djj;
            }
            let mut s = cols[j].b;
            for t in (0..j).filter(|&t| keep[t]) {
                s -= l[j * m + t] * z[t];
            }
            z[j] = s / djj;
            explained += z[j] * z[j];
        }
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

    /// Samples at a tenth of the peak or more ([`crate::identify::support`]).
    pub(crate) fn support(&self) -> usize {
        crate::identify::support(&self.val)
    }
}

impl Sparse {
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
/// Both runs of a full circle from 45°, `n` samples each, the time from
/// −½ to ½ over each run.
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
    use crate::model::{Lag, recipe};

    #[test]
    fn cached_columns_are_the_basis_at_every_sample() {
        // Backlash with and without take-up, decay and stick spikes, cyclic
        // errors with a lag, on both runs of a full circle: the cache's
        // columns, evaluated only within reach of their reversal and kept
        // only where they can be non-zero, equal the basis everywhere (the
        // zeros outside their support are not kept, nor their sign, which
        // no product or update reads), with the steps made by the cache
        // itself or taken from the base.
        let n = 700;
        let samples = full_circle(n);
        let geometry = [Param::Radius { d: 1 }, Param::Radius { d: -1 }, Param::Sin2];
        let base_shape = Shape {
            radius_mm: 100.0,
            spike: [SpikeShape::Decay { width_deg: 1.0 }; 2],
            lag: Lag::new(0.0),
            pitch_mm: [5.0, 7.0],
            backlash_um: [[0.0; 2]; 2],
        };
        let base = Base::new(&geometry, &samples, &base_shape).unwrap();
        let mut caches = [Columns::default(), Columns::for_base(&base)];
        caches[1].keep_near(0.3);
        let params: Vec<Param> = (0..2u8)
            .flat_map(|axis| {
                [1i8, -1].into_iter().flat_map(move |end| {
                    [
                        Param::Backlash { axis, end },
                        Param::Spike { axis, end },
                        Param::Cyclic { axis, d: end, cos: end > 0 },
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
                spike: [spike; 2],
                lag: Lag::new(if b > 10.0 { 0.003 } else { 0.0 }),
                pitch_mm: [5.0, 7.0],
                backlash_um: [[b, 0.5 * b], [2.0 * b, b]],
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
                    let most = if matches!(p, Param::Spike { .. }) { n / 4 } else { n + 32 };
                    assert!(kept <= most, "{p:?} keeps {kept} of {}", 2 * n);
                }
            }
        }
    }

    #[test]
    fn columns_made_where_read_give_the_analysis_of_kept_ones() {
        // Every simulated scenario (servo drives with spikes and lag, the
        // partial arc, cyclic errors on both axes): the whole analysis with
        // every geometry-only column and plain step made again from the
        // coordinates where it is read, as a large test's are, equals the
        // analysis with them kept, to the bit (their Debug forms).
        let config = crate::config::AnalysisConfig::default();
        for scenario in ballbar_sim::scenarios() {
            let test = ballbar_sim::simulate(&scenario.machine, &scenario.test).unwrap();
            let kept = crate::analysis::analyse(&test, &config).unwrap();
            MADE_ABOVE_IN_TESTS.set(Some(0));
            let made = crate::analysis::analyse(&test, &config);
            MADE_ABOVE_IN_TESTS.set(None);
            assert_eq!(format!("{:?}", made.unwrap()), format!("{kept:?}"), "{}", scenario.name);
        }
    }

    #[test]
    fn made_columns_give_the_products_and_solves_of_kept_ones() {
        // The base's Gram matrix, the solves and the fixed model's products
        // from columns made where read equal those from columns kept.
        let n = 900;
        let samples = full_circle(n);
        let r = recipe(&[1, -1], 45.0, 360.0, &|_| true);
        let shape = Shape {
            radius_mm: 100.0,
            spike: [SpikeShape::Stick { breakaway_deg: 2.0 }; 2],
            lag: Lag::new(0.002),
            pitch_mm: [5.0, 7.0],
            backlash_um: [[2.0, 1.0], [0.5, 0.0]],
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
        assert!(bases[1].cols.iter().all(|c| matches!(c.values, Values::Made { .. })));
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
                    full.residual,
                    full.std_err,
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
    fn geometry_columns_are_the_basis_bit_for_bit() {
        // Every geometry-only parameter of a two-run recipe, with a lag set
        // (which they must not see): the array form equals the basis.
        let samples = full_circle(501);
        let coords = Coordinates::of(&samples);
        let shape = Shape {
            radius_mm: 100.0,
            spike: [SpikeShape::Decay { width_deg: 1.0 }; 2],
            lag: Lag::new(0.01),
            pitch_mm: [5.0, 7.0],
            backlash_um: [[0.0; 2]; 2],
        };
        let recipe = recipe(&[1, -1], 45.0, 360.0, &|_| true);
        let mut seen = 0;
        for p in recipe.params {
            let Some(got) = geometry_column(p, &coords) else {
                assert!(matches!(
                    p,
                    Param::Backlash { .. } | Param::Spike { .. } | Param::Cyclic { .. }
                ));
                continue;
            };
            let want = column(p, &samples, &shape);
            assert!(got.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()), "{p:?}");
            assert_eq!(got.len(), want.len());
            seen += 1;
        }
        assert!(seen >= 15, "{seen} geometry columns");
        for axis in 0..2u8 {
            for end in [1i8, -1] {
                let got = step_column(axis, end, &coords);
                let want = column(Param::Backlash { axis, end }, &samples, &shape);
                assert!(got.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()));
                assert_eq!(got.len(), want.len());
            }
        }
    }

    #[test]
    fn supports_from_the_nonzero_indices_equal_the_scanned_ones() {
        for seed in 0..40usize {
            // Short runs and gaps in a varying pattern.
            let v: Vec<f64> = (0..700)
                .map(|i| {
                    if ((i * (seed + 3)) / (seed % 7 + 5)) % 3 == 0 { 1.0 + i as f64 } else { 0.0 }
                })
                .collect();
            let nonzero: Vec<usize> = (0..v.len()).filter(|&i| v[i] != 0.0).collect();
            assert_eq!(support_of(&nonzero), support(&v), "seed {seed}");
        }
        // Gaps on either side of the 32 zeros that are bridged, from a
        // leading gap of any length, across the 64-sample blocks.
        for gap in 28..=36usize {
            for lead in [0usize, 1, 31, 63, 64, 65] {
                let mut v = vec![0.0; 700];
                let mut i = lead;
                while i + 5 <= v.len() {
                    v[i..i + 5].fill(1.5);
                    i += 5 + gap;
                }
                let nonzero: Vec<usize> = (0..v.len()).filter(|&i| v[i] != 0.0).collect();
                let want = support(&v);
                assert_eq!(support_of(&nonzero), want, "gap {gap}, lead {lead}");
                assert_eq!(want.len() == 1, gap < 32, "gap {gap}, lead {lead}: {want:?}");
            }
        }
        let long_gaps: Vec<f64> = (0..700).map(|i| if i % 97 < 40 { 2.0 } else { 0.0 }).collect();
        let nonzero: Vec<usize> = (0..700).filter(|&i| long_gaps[i] != 0.0).collect();
        assert_eq!(support_of(&nonzero), support(&long_gaps));
        assert!(support(&long_gaps).len() > 1);
    }

    #[test]
    fn extreme_eigenvalues_are_those_of_the_full_decomposition() {
        // Gram matrices of random designs, well and badly conditioned.
        for (seed, skew) in [(1u64, 0.0), (2, 0.9), (3, 0.999), (4, 0.0)] {
            let (n, k) = (80, 12 + seed as usize * 5);
            let mut x = seed;
            let mut next = || {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            let mut a: Vec<f64> = (0..n * k).map(|_| next()).collect();
            for i in 0..n {
                // Column 1 close to column 0: a small eigenvalue.
                a[i * k + 1] = skew * a[i * k] + (1.0 - skew) * a[i * k + 1];
            }
            let g: Vec<f64> = (0..k * k)
                .map(|ij| (0..n).map(|t| a[t * k + ij / k] * a[t * k + ij % k]).sum())
                .collect();
            let m = nalgebra::DMatrix::from_row_slice(k, k, &g);
            let all = m.clone().symmetric_eigenvalues();
            let (want_min, want_max) =
                all.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            let (d, e) = nalgebra::linalg::SymmetricTridiagonal::new(m).unpack_tridiagonal();
            let (lmin, lmax) = extreme_eigenvalues(d.as_slice(), e.as_slice());
            let tol = 1e-13 * want_max;
            assert!((lmin - want_min).abs() <= tol, "{seed}: {lmin} against {want_min}");
            assert!((lmax - want_max).abs() <= tol, "{seed}: {lmax} against {want_max}");
        }
        // Diagonal: its extremes; one element; not finite.
        let (lo, hi) = extreme_eigenvalues(&[3.0, -1.0, 2.0], &[0.0, 0.0]);
        assert!((lo + 1.0).abs() < 1e-12 && (hi - 3.0).abs() < 3e-12);
        let (lo, hi) = extreme_eigenvalues(&[5.0], &[]);
        assert!((lo - 5.0).abs() < 5e-12 && (hi - 5.0).abs() < 5e-12);
        assert!(extreme_eigenvalues(&[f64::NAN, 1.0], &[0.5]).0.is_nan());
    }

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
    fn products_over_supports_equal_the_full_products() {
        // Sparse columns with runs of zeros shorter and longer than the gap
        // that support() bridges.
        let a: Vec<f64> = (0..500)
            .map(|i| if (i / 40) % 3 == 0 || i % 7 == 0 { 0.0 } else { i as f64 * 0.01 })
            .collect();
        let b: Vec<f64> =
            (0..500).map(|i| if i > 120 && i < 300 { (i as f64).sin() } else { 0.0 }).collect();
        let (sa, sb) = (support(&a), support(&b));
        let full: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        let (ca, cb) = (Stored::from_vec(a.clone()), Stored::from_vec(b.clone()));
        assert!((dot_on(&ca, &cb) - full).abs() < 1e-12 * full.abs().max(1.0));
        assert!(sa.len() > 1 && sb.len() == 1);
        // The ranges are those of the definition: every nonzero inside one,
        // gaps of fewer than 32 zeros bridged.
        let reference = |c: &[f64]| {
            let mut out: Vec<(usize, usize)> = Vec::new();
            for (i, _) in c.iter().enumerate().filter(|(_, v)| **v != 0.0) {
                match out.last_mut() {
                    Some(last) if i - last.1 < 32 => last.1 = i + 1,
                    _ => out.push((i, i + 1)),
                }
            }
            out
        };
        let c: Vec<f64> = (0..700).map(|i| if (i * 7919) % 97 < 60 { 0.0 } else { 1.0 }).collect();
        for col in [&a, &b, &c, &vec![0.0; 50], &vec![1.0; 50]] {
            assert_eq!(support(col), reference(col));
        }
    }

    #[test]
    fn the_normal_equation_solves_agree_with_the_qr_solve() {
        // Both runs of a full circle with every shaped column, on data with
        // a known mixture: the intermediate and the reported solves (normal
        // equations, the latter refined) give the coefficients, residual,
        // standard errors and condition of the Householder QR solve.
        let n = 600;
        let samples = full_circle(n);
        let r = recipe(&[1, -1], 45.0, 360.0, &|_| true);
        let shape = Shape {
            radius_mm: 100.0,
            spike: [SpikeShape::Decay { width_deg: 1.0 }; 2],
            lag: Lag::new(0.002),
            pitch_mm: [5.0, 7.0],
            backlash_um: [[2.0, 1.0], [0.5, 0.0]],
        };
        let shaped = |p: &Param| {
            matches!(p, Param::Cyclic { .. } | Param::Spike { .. } | Param::Backlash { .. })
        };
        let geometry: Vec<Param> = r.params.iter().copied().filter(|p| !shaped(p)).collect();
        let extra: Vec<Param> = r.params.iter().copied().filter(shaped).collect();
        let base = Base::new(&geometry, &samples, &shape).unwrap();
        let y: Vec<f64> = samples
            .iter()
            .enumerate()
            .map(|(i, s)| {
                3.0 * s.h()[1] - 1.5 * s.cos
                    + 0.8 * s.d * s.sin.abs()
                    + ((i * 7919) % 13) as f64 * 0.01
            })
            .collect();
        let mut cache = Columns::default();
        // The fast solve takes the normal-equation path here, not its QR
        // fallback.
        let ecols = cache.get(&extra, &samples, &shape);
        assert!(Normal::new(&base, &ecols, &mut cache.products, &y, 1e-12).is_ok());
        let fast =
            solve_with(&base, &extra, &samples, &y, &shape, &mut cache, Stats::Fast).unwrap();
        let full =
            solve_with(&base, &extra, &samples, &y, &shape, &mut cache, Stats::Full).unwrap();
        let ecols = cache.get(&extra, &samples, &shape);
        let qr = solve_qr(&base, extra, ecols, &y, Vec::new(), Stats::Full).unwrap();
        assert_eq!(fast.params, full.params);
        assert_eq!(qr.params, full.params);
        assert!(full.condition < 1e4, "the normal-equation path is taken: κ {}", full.condition);
        for ((a, b), c) in fast.coef.iter().zip(&full.coef).zip(&qr.coef) {
            assert!((a - c).abs() < 1e-9 && (b - c).abs() < 1e-11, "{a}, {b} vs QR {c}");
        }
        for (a, b) in full.std_err.iter().zip(&qr.std_err) {
            assert!(a.is_finite() && (a - b).abs() < 1e-9 * b, "{a} vs QR {b}");
        }
        assert!((full.condition - qr.condition).abs() < 1e-8 * qr.condition);
        assert!((fast.rms - qr.rms).abs() < 1e-12 && (full.rms - qr.rms).abs() < 1e-13);
        for (a, b) in full.residual.iter().zip(&qr.residual) {
            assert!((a - b).abs() < 1e-11, "{a} vs QR {b}");
        }
    }
}
