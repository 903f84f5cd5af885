//! The plain vector kernels of the solves, the ISO evaluation and the
//! influence passes: `dot` (sixteen fixed partial sums, the same bits on
//! every processor) and `Dot`, its sums carried across pieces; the updates
//! `add_scaled`, `sub_scaled` and `set_scaled`; the extremes `min_max` and
//! `recentred_min_max` (the what-if's, without storing the residual);
//! `map3`, a plain elementwise loop compiled inside the dispatch; and `sum`.

use super::{Kernel, dispatch};

/// `f` at each element of `a`, `b` and `c` (over the shortest), the loop
/// compiled inside pulp's dispatch so that the compiler vectorises it for
/// the processor's widest lanes (AVX2 or AVX-512) instead of the baseline's
/// two. `f` is inlined into the loop; its elementwise arithmetic keeps its
/// bits at any width (each operation correctly rounded, no multiply-add
/// formed), so the values are those of the plain loop.
pub(crate) fn map3(a: &[f64], b: &[f64], c: &[f64], f: impl Fn(f64, f64, f64) -> f64) -> Vec<f64> {
    struct Op<'a, F>(&'a [f64], &'a [f64], &'a [f64], F);
    impl<F: Fn(f64, f64, f64) -> f64> Kernel for Op<'_, F> {
        type Output = Vec<f64>;
        #[inline(always)]
        fn run<S: pulp::Simd>(self, _: S) -> Vec<f64> {
            let Op(a, b, c, f) = self;
            a.iter().zip(b).zip(c).map(|((&a, &b), &c)| f(a, b, c)).collect()
        }
    }
    dispatch(Op(a, b, c, f))
}

/// `aᵀb` over the shorter length, on pulp's lanes in sixteen partial
/// sums whatever the lane width (four registers of AVX2, two of AVX-512,
/// sixteen scalars without either), each summed in order by fused
/// multiply-adds and the sixteen then added pairwise, the tail last: the
/// same bits on every processor (pulp's scalar fallback fuses with
/// `f64::mul_add` too). Several times the speed of the compiler's two-lane
/// loop for the baseline target.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    struct Op<'a>(&'a [f64], &'a [f64]);
    impl Kernel for Op<'_> {
        type Output = f64;
        #[inline(always)]
        fn run<S: pulp::Simd>(self, simd: S) -> f64 {
            let n = self.0.len().min(self.1.len());
            let full = n / 16 * 16;
            let (ah, _) = S::as_simd_f64s(&self.0[..full]);
            let (bh, _) = S::as_simd_f64s(&self.1[..full]);
            let regs = 16 / S::F64_LANES;
            let mut acc = [simd.splat_f64s(0.0); 16];
            for (ca, cb) in ah.chunks_exact(regs).zip(bh.chunks_exact(regs)) {
                for r in 0..regs {
                    acc[r] = simd.mul_add_f64s(ca[r], cb[r], acc[r]);
                }
            }
            let mut lanes = [0.0f64; 16];
            lanes.copy_from_slice(pulp::bytemuck::cast_slice(&acc[..regs]));
            for w in [8, 4, 2, 1] {
                for i in 0..w {
                    lanes[i] += lanes[i + w];
                }
            }
            let tail = self.0[full..n]
                .iter()
                .zip(&self.1[full..n])
                .fold(0.0, |t, (x, y)| x.mul_add(*y, t));
            lanes[0] + tail
        }
    }
    dispatch(Op(a, b))
}

/// [`dot`]'s sixteen partial sums and its tail, kept between pieces: the
/// dot product of two vectors of length `n` that are zero outside the
/// pieces fed to it (ascending, disjoint), without reading the zeros. Every
/// value goes to the lane [`dot`] gives its index and the sums are added as
/// it adds them, so the bits are those of `dot` of the whole vectors
/// however they are cut into pieces: a zero adds nothing (`fma(±0, y, s)`
/// is `s` for finite `y`, and no partial sum is −0).
#[derive(Clone, Debug)]
pub(crate) struct Dot {
    n: usize,
    lanes: [f64; 16],
    tail: f64,
}

impl Dot {
    /// The product of vectors of length `n`, nothing fed yet.
    pub(crate) fn new(n: usize) -> Dot {
        Dot { n, lanes: [0.0; 16], tail: 0.0 }
    }

    /// Feeds both vectors' values from index `start` (after every piece fed
    /// before).
    pub(crate) fn feed(&mut self, start: usize, a: &[f64], b: &[f64]) {
        struct Op<'a>(&'a mut Dot, usize, &'a [f64], &'a [f64]);
        impl Kernel for Op<'_> {
            type Output = ();
            #[inline(always)]
            fn run<S: pulp::Simd>(self, simd: S) {
                let Op(dot, start, a, b) = self;
                dot.feed_in(simd, start, a, b);
            }
        }
        dispatch(Op(self, start, a, b));
    }

    /// [`Dot::feed`] inside a dispatch.
    #[inline(always)]
    fn feed_in<S: pulp::Simd>(&mut self, simd: S, start: usize, a: &[f64], b: &[f64]) {
        let full = self.n / 16 * 16;
        let regs = 16 / S::F64_LANES;
        let end = (start + a.len().min(b.len())).min(self.n);
        let at = |i: usize| (a[i - start], b[i - start]);
        let lanes = &mut self.lanes;
        // Up to the lanes' end: one by one to a multiple of 16, then
        // sixteen at a time in vectors, then one by one.
        let lane_end = end.min(full);
        let mut i = start;
        while i < lane_end && !i.is_multiple_of(16) {
            let (x, y) = at(i);
            lanes[i % 16] = x.mul_add(y, lanes[i % 16]);
            i += 1;
        }
        let body = i + lane_end.saturating_sub(i) / 16 * 16;
        if body > i {
            let mut acc = [simd.splat_f64s(0.0); 16];
            let regs_of: &mut [f64] = pulp::bytemuck::cast_slice_mut(&mut acc[..regs]);
            regs_of.copy_from_slice(&lanes[..]);
            let (ah, _) = S::as_simd_f64s(&a[i - start..body - start]);
            let (bh, _) = S::as_simd_f64s(&b[i - start..body - start]);
            for (ca, cb) in ah.chunks_exact(regs).zip(bh.chunks_exact(regs)) {
                for r in 0..regs {
                    acc[r] = simd.mul_add_f64s(ca[r], cb[r], acc[r]);
                }
            }
            lanes.copy_from_slice(pulp::bytemuck::cast_slice(&acc[..regs]));
            i = body;
        }
        while i < lane_end {
            let (x, y) = at(i);
            lanes[i % 16] = x.mul_add(y, lanes[i % 16]);
            i += 1;
        }
        for i in start.max(full)..end {
            let (x, y) = at(i);
            self.tail = x.mul_add(y, self.tail);
        }
    }

    /// The product: the sixteen sums added pairwise, the tail last.
    pub(crate) fn finish(self) -> f64 {
        let mut lanes = self.lanes;
        for w in [8, 4, 2, 1] {
            for i in 0..w {
                lanes[i] += lanes[i + w];
            }
        }
        lanes[0] + self.tail
    }
}

/// `r −= c·x` elementwise over the shorter length, on pulp's lanes: the
/// same bits as the scalar loop, as [`add_scaled`] of `−c` (`a − b` is
/// `a + (−b)` exactly, and `(−c)·x` is `−(c·x)`).
pub(crate) fn sub_scaled(r: &mut [f64], c: f64, x: &[f64]) {
    add_scaled(r, -c, x);
}

/// `r += c·x` elementwise over the shorter length, on pulp's lanes (the
/// same bits as the scalar loop: one product and one sum each).
pub(crate) fn add_scaled(r: &mut [f64], c: f64, x: &[f64]) {
    struct Op<'a>(&'a mut [f64], f64, &'a [f64]);
    impl Kernel for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn run<S: pulp::Simd>(self, simd: S) {
            let n = self.0.len().min(self.2.len());
            let (rh, rt) = S::as_mut_simd_f64s(&mut self.0[..n]);
            let (xh, xt) = S::as_simd_f64s(&self.2[..n]);
            let c = simd.splat_f64s(self.1);
            for (r, x) in rh.iter_mut().zip(xh) {
                *r = add!(simd, *r, mul!(simd, c, *x));
            }
            for (r, x) in rt.iter_mut().zip(xt) {
                *r += self.1 * x;
            }
        }
    }
    dispatch(Op(r, c, x));
}

/// `r = 0 + c·x` elementwise over the shorter length: [`add_scaled`] onto
/// zeros, the same bits (the sum turns a −0 product into +0), without
/// zeroing `r` first.
pub(crate) fn set_scaled(r: &mut [f64], c: f64, x: &[f64]) {
    struct Op<'a>(&'a mut [f64], f64, &'a [f64]);
    impl Kernel for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn run<S: pulp::Simd>(self, simd: S) {
            let n = self.0.len().min(self.2.len());
            let (rh, rt) = S::as_mut_simd_f64s(&mut self.0[..n]);
            let (xh, xt) = S::as_simd_f64s(&self.2[..n]);
            let (c, zero) = (simd.splat_f64s(self.1), simd.splat_f64s(0.0));
            for (r, x) in rh.iter_mut().zip(xh) {
                *r = add!(simd, zero, mul!(simd, c, *x));
            }
            for (r, x) in rt.iter_mut().zip(xt) {
                *r = 0.0 + self.1 * x;
            }
        }
    }
    dispatch(Op(r, c, x));
}

/// [`min_max`] of `g − x + c₀ + c₁·cos + c₂·sin` elementwise (over the
/// shortest length), evaluated left to right as written, without storing
/// it: the what-if's residual of a run re-centred after a term's removal.
pub(crate) fn recentred_min_max(
    g: &[f64],
    x: &[f64],
    cos: &[f64],
    sin: &[f64],
    c: [f64; 3],
) -> (f64, f64) {
    struct Op<'a>(&'a [f64], &'a [f64], &'a [f64], &'a [f64], [f64; 3]);
    impl Kernel for Op<'_> {
        type Output = (f64, f64);
        #[inline(always)]
        fn run<S: pulp::Simd>(self, simd: S) -> (f64, f64) {
            let n = self.0.len().min(self.1.len()).min(self.2.len()).min(self.3.len());
            let (gh, gt) = S::as_simd_f64s(&self.0[..n]);
            let (xh, xt) = S::as_simd_f64s(&self.1[..n]);
            let (ch, ct) = S::as_simd_f64s(&self.2[..n]);
            let (sh, st) = S::as_simd_f64s(&self.3[..n]);
            let [c0, c1, c2] = self.4;
            let (v0, v1, v2) = (simd.splat_f64s(c0), simd.splat_f64s(c1), simd.splat_f64s(c2));
            let (mut lo, mut hi) = (simd.splat_f64s(f64::MAX), simd.splat_f64s(f64::MIN));
            for (((g, x), cs), sn) in gh.iter().zip(xh).zip(ch).zip(sh) {
                let w = add!(simd, add!(simd, sub!(simd, *g, *x), v0), mul!(simd, v1, *cs));
                let w = add!(simd, w, mul!(simd, v2, *sn));
                (lo, hi) = (simd.min_f64s(lo, w), simd.max_f64s(hi, w));
            }
            let mut out = (simd.reduce_min_f64s(lo), simd.reduce_max_f64s(hi));
            for (((g, x), cs), sn) in gt.iter().zip(xt).zip(ct).zip(st) {
                let w = g - x + c0 + c1 * cs + c2 * sn;
                out = (out.0.min(w), out.1.max(w));
            }
            out
        }
    }
    dispatch(Op(g, x, cos, sin, c))
}

/// The least and greatest of `v` (`f64::MAX` and `f64::MIN` when empty),
/// on pulp's lanes: the analysis takes the peak-to-valley of every term's
/// contribution and what-if residual, where a scalar fold is several
/// times slower. Exact (a minimum is one of its inputs); inputs are finite.
pub(crate) fn min_max(v: &[f64]) -> (f64, f64) {
    struct Op<'a>(&'a [f64]);
    impl Kernel for Op<'_> {
        type Output = (f64, f64);
        #[inline(always)]
        fn run<S: pulp::Simd>(self, simd: S) -> (f64, f64) {
            let (head, tail) = S::as_simd_f64s(self.0);
            // Two accumulators each, to hide the instructions' latency.
            let (mut lo, mut hi) = (simd.splat_f64s(f64::MAX), simd.splat_f64s(f64::MIN));
            let (mut lo2, mut hi2) = (lo, hi);
            let pairs = head.chunks_exact(2);
            for x in pairs.remainder() {
                (lo, hi) = (simd.min_f64s(lo, *x), simd.max_f64s(hi, *x));
            }
            for x in pairs {
                (lo, hi) = (simd.min_f64s(lo, x[0]), simd.max_f64s(hi, x[0]));
                (lo2, hi2) = (simd.min_f64s(lo2, x[1]), simd.max_f64s(hi2, x[1]));
            }
            let mut out = (
                simd.reduce_min_f64s(simd.min_f64s(lo, lo2)),
                simd.reduce_max_f64s(simd.max_f64s(hi, hi2)),
            );
            for &x in tail {
                out = (out.0.min(x), out.1.max(x));
            }
            out
        }
    }
    dispatch(Op(v))
}

/// `Σ aᵢ` in four partial sums, several times faster than one running sum.
pub(crate) fn sum(a: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let ca = a.chunks_exact(4);
    let tail: f64 = ca.remainder().iter().sum();
    for x in ca {
        for t in 0..4 {
            acc[t] += x[t];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dot_and_sub_scaled_are_their_definitions() {
        // Every length around the sixteen lanes, against the sum in
        // sixteen lanes written out, and against a plain sum.
        for n in [0usize, 1, 5, 15, 16, 17, 31, 32, 33, 100, 1507] {
            let a: Vec<f64> = (0..n).map(|i| ((i * 37) % 11) as f64 * 0.37 - 1.1).collect();
            let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.71).sin()).collect();
            let full = n / 16 * 16;
            let mut lanes = [0.0f64; 16];
            for i in 0..full {
                lanes[i % 16] = a[i].mul_add(b[i], lanes[i % 16]);
            }
            for w in [8, 4, 2, 1] {
                for i in 0..w {
                    lanes[i] += lanes[i + w];
                }
            }
            let tail = (full..n).fold(0.0, |t, i| a[i].mul_add(b[i], t));
            assert_eq!(dot(&a, &b).to_bits(), (lanes[0] + tail).to_bits(), "n = {n}");
            let plain: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!((dot(&a, &b) - plain).abs() < 1e-12 * (1.0 + plain.abs()));
            let mut r = b.clone();
            sub_scaled(&mut r, 0.3, &a);
            assert!(
                r.iter().zip(&a).zip(&b).all(|((r, x), y)| r.to_bits() == (y - 0.3 * x).to_bits())
            );
        }
    }

    #[test]
    fn dot_fed_in_pieces_is_dot_of_the_whole_vectors() {
        // Pieces at every alignment to the sixteen lanes, in the lanes and
        // in the tail, one value to a hundred long, against dot of the
        // vectors with their zeros.
        for n in [1usize, 15, 16, 17, 33, 64, 100, 1507] {
            let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.71).sin()).collect();
            for (start, len, gap) in
                [(0, n, 0), (3, 5, 20), (15, 18, 1), (16, 48, 7), (n - 1, 1, 0)]
            {
                let mut a = vec![0.0; n];
                let mut pieces = Vec::new();
                let mut s = start;
                while s < n {
                    let e = (s + len).min(n);
                    for (i, x) in a.iter_mut().enumerate().take(e).skip(s) {
                        *x = ((i * 37) % 11) as f64 * 0.37 - 1.1;
                    }
                    pieces.push((s, e));
                    s = e + gap.max(1);
                }
                let mut acc = Dot::new(n);
                for &(s, e) in &pieces {
                    acc.feed(s, &a[s..e], &b[s..e]);
                }
                let got = acc.finish();
                assert_eq!(got.to_bits(), dot(&a, &b).to_bits(), "n {n}, {start} {len} {gap}");
                // The same pieces cut again at every 7th sample.
                let mut acc = Dot::new(n);
                for &(s, e) in &pieces {
                    for c in (s..e).step_by(7) {
                        let ce = (c + 7).min(e);
                        acc.feed(c, &a[c..ce], &b[c..ce]);
                    }
                }
                assert_eq!(acc.finish().to_bits(), dot(&a, &b).to_bits(), "n {n}, cut by 7");
            }
            assert_eq!(Dot::new(n).finish().to_bits(), dot(&b, &vec![0.0; n]).to_bits());
        }
    }

    #[test]
    fn min_max_finds_the_extremes_at_every_length_and_place() {
        for n in [0usize, 1, 3, 4, 7, 8, 9, 31, 64, 1507] {
            let v: Vec<f64> = (0..n).map(|i| ((i * 7919) % 97) as f64 - 40.5).collect();
            let want = v.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
            assert_eq!(min_max(&v), want, "n = {n}");
            // An extreme in each lane and in the tail.
            for at in (0..n).step_by(5) {
                let mut w = v.clone();
                w[at] = 1e9;
                assert_eq!(min_max(&w).1.to_bits(), 1e9f64.to_bits(), "n = {n}, at {at}");
                w[at] = -1e9;
                assert_eq!(min_max(&w).0.to_bits(), (-1e9f64).to_bits(), "n = {n}, at {at}");
            }
        }
    }

    #[test]
    fn the_fused_kernels_equal_their_scalar_loops() {
        for n in [0usize, 1, 3, 4, 7, 9, 64, 1507] {
            let f = |k: usize| -> Vec<f64> {
                (0..n).map(|i| (((i + k) * 7919) % 97) as f64 / 7.0 - 6.5).collect()
            };
            let (g, x, cs, sn) = (f(1), f(2), f(3), f(4));
            let c = [0.3, -1.7, 2.9];
            let w: Vec<f64> =
                (0..n).map(|i| g[i] - x[i] + c[0] + c[1] * cs[i] + c[2] * sn[i]).collect();
            let want = w.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            let got = recentred_min_max(&g, &x, &cs, &sn, c);
            assert_eq!((got.0.to_bits(), got.1.to_bits()), (want.0.to_bits(), want.1.to_bits()));
            let mut r = g.clone();
            add_scaled(&mut r, 0.37, &x);
            for i in 0..n {
                assert_eq!(r[i].to_bits(), (g[i] + 0.37 * x[i]).to_bits(), "n = {n}, {i}");
            }
            // Onto zeros, with −0 products among them.
            let (mut r, mut want) = (g.clone(), vec![0.0; n]);
            let minus_zero: Vec<f64> = x.iter().map(|v| if *v > 0.0 { -0.0 } else { *v }).collect();
            set_scaled(&mut r, -0.37, &minus_zero);
            add_scaled(&mut want, -0.37, &minus_zero);
            for i in 0..n {
                assert_eq!(r[i].to_bits(), want[i].to_bits(), "n = {n}, {i}");
            }
            let mut r = g.clone();
            sub_scaled(&mut r, 0.37, &x);
            for i in 0..n {
                assert_eq!(r[i].to_bits(), (g[i] - 0.37 * x[i]).to_bits(), "n = {n}, {i}");
            }
        }
    }
}
