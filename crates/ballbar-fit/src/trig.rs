//! The analysis's vector kernels on pulp's lanes: `sin_cos` for the
//! cyclic-error columns and the pitch and lag searches, which evaluate it
//! hundreds of thousands of times per analysis (a fifth of the analysis time
//! went to the C library's `sincos`), the searches' `cyclic_sums`, and the
//! plain `dot`, `sub_scaled` and `min_max` of the solves and the influence
//! passes. All but `cyclic_sums` give the same bits on every processor; its
//! per-lane sums depend on the lane width, to rounding.
//!
//! Cody–Waite reduction by π/2 in two parts (exact for |x| < 2²⁰·π/2, far
//! beyond any phase a test reaches: 2π·R/p is at most a few thousand) and
//! fdlibm's minimax kernels on [−π/4, π/4]. Plain arithmetic without
//! branches on the data, so it stays inline and predictable; the error is
//! within 4·10⁻¹⁶ of `f64::sin_cos` (tested below).

// The constants as fdlibm publishes them.
#![allow(clippy::excessive_precision)]

// Vector arithmetic on pulp's lanes, as macros so that it reads like the
// scalar forms it repeats and expands inside the functions that carry the
// target features.
macro_rules! add {
    ($s:ident, $a:expr, $b:expr) => {
        $s.add_f64s($a, $b)
    };
}
macro_rules! sub {
    ($s:ident, $a:expr, $b:expr) => {
        $s.sub_f64s($a, $b)
    };
}
macro_rules! mul {
    ($s:ident, $a:expr, $b:expr) => {
        $s.mul_f64s($a, $b)
    };
}

/// π/2 in two parts: the first 33 bits, exact when multiplied by an
/// integer below 2²⁰, and the rest (fdlibm's `pio2_1`, `pio2_1t`).
const PIO2_HI: f64 = 1.570_796_326_734_125_614_17e+00;
const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11;
/// 1.5·2⁵²: adding and subtracting it rounds to the nearest integer.
const ROUND: f64 = 6_755_399_441_055_744.0;

/// `(sin x, cos x)`; for |x| beyond 10⁶ it falls back to the library.
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() >= LIMIT || x.is_nan() {
        return x.sin_cos();
    }
    core(x)
}

/// Where the reduction stops being exact; beyond it the library's.
const LIMIT: f64 = 1.0e6;

/// `sin_cos` of every element of `xs` into `sin` and `cos` (equal
/// lengths), vectorised for the widest instruction set the processor has
/// (AVX2 or AVX-512 where present, chosen at run time by pulp, the SIMD
/// layer faer uses). No fused multiply-add is formed, so the results are
/// the same bits on every processor and equal to [`sin_cos`]'s.
#[allow(missing_docs)]
pub fn sin_cos_slice(xs: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    struct Op<'a>(&'a [f64], &'a mut [f64], &'a mut [f64]);
    impl pulp::WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) {
            let (xh, xt) = S::as_simd_f64s(self.0);
            let (sh, st) = S::as_mut_simd_f64s(self.1);
            let (ch, ct) = S::as_mut_simd_f64s(self.2);
            for ((x, s), c) in xh.iter().zip(sh).zip(ch) {
                (*s, *c) = core_simd(simd, *x);
            }
            for ((x, s), c) in xt.iter().zip(st).zip(ct) {
                (*s, *c) = core(*x);
            }
        }
    }
    pulp::Arch::new().dispatch(Op(xs, sin, cos));
    for (i, x) in xs.iter().enumerate().filter(|(_, x)| x.abs() >= LIMIT || x.is_nan()) {
        (sin[i], cos[i]) = x.sin_cos();
    }
}

/// `f` at each element of `a`, `b` and `c` (over the shortest), the loop
/// compiled inside pulp's dispatch so that the compiler vectorises it for
/// the processor's widest lanes (AVX2 or AVX-512) instead of the baseline's
/// two. `f` is inlined into the loop; its elementwise arithmetic keeps its
/// bits at any width (each operation correctly rounded, no multiply-add
/// formed), so the values are those of the plain loop.
pub(crate) fn map3(a: &[f64], b: &[f64], c: &[f64], f: impl Fn(f64, f64, f64) -> f64) -> Vec<f64> {
    struct Op<'a, F>(&'a [f64], &'a [f64], &'a [f64], F);
    impl<F: Fn(f64, f64, f64) -> f64> pulp::WithSimd for Op<'_, F> {
        type Output = Vec<f64>;
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _: S) -> Vec<f64> {
            let Op(a, b, c, f) = self;
            a.iter().zip(b).zip(c).map(|((&a, &b), &c)| f(a, b, c)).collect()
        }
    }
    pulp::Arch::new().dispatch(Op(a, b, c, f))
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
    impl pulp::WithSimd for Op<'_> {
        type Output = f64;
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) -> f64 {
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
    pulp::Arch::new().dispatch(Op(a, b))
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
        impl pulp::WithSimd for Op<'_> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: pulp::Simd>(self, simd: S) {
                let Op(dot, start, a, b) = self;
                dot.feed_in(simd, start, a, b);
            }
        }
        pulp::Arch::new().dispatch(Op(self, start, a, b));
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
    impl pulp::WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) {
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
    pulp::Arch::new().dispatch(Op(r, c, x));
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
    impl pulp::WithSimd for Op<'_> {
        type Output = (f64, f64);
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) -> (f64, f64) {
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
    pulp::Arch::new().dispatch(Op(g, x, cos, sin, c))
}

/// The least and greatest of `v` (`f64::MAX` and `f64::MIN` when empty),
/// on pulp's lanes: the analysis takes the peak-to-valley of every term's
/// contribution and what-if residual, and a scalar fold is four times
/// slower. Exact (a minimum is one of its inputs); inputs are finite.
pub(crate) fn min_max(v: &[f64]) -> (f64, f64) {
    struct Op<'a>(&'a [f64]);
    impl pulp::WithSimd for Op<'_> {
        type Output = (f64, f64);
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) -> (f64, f64) {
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
    pulp::Arch::new().dispatch(Op(v))
}

/// What [`cyclic_sums`] differentiates by.
pub(crate) mod by {
    /// No derivatives.
    pub(crate) const NONE: u8 = 0;
    /// The phase rate ω: `a′ = p·b`, `b′ = −p·a`.
    pub(crate) const OMEGA: u8 = 1;
    /// The projections' parameter (the servo lag): `p′` given, `p″ = −p`.
    pub(crate) const PROJ: u8 = 2;
}

/// The sums a cyclic term's 2×2 least-squares problem needs, for
/// `a = p·sin(ω·p)` and `b = p·cos(ω·p)` over the samples' projections `p`
/// (|p| ≤ 1) and values `y`: `[Σa², Σab, Σb², Σya, Σyb, Σy²]`, then the
/// sums of their first and second derivatives by what `M` names ([`by`]):
/// `Σaa′, Σ(a′b + ab′), Σbb′, Σya′, Σyb′, Σ(a′² + aa″),
/// Σ(a″b + 2a′b′ + ab″), Σ(b′² + bb″), Σya″, Σyb″` (zero for
/// [`by::NONE`]). `dproj` holds `p′` for [`by::PROJ`] and is not read
/// otherwise. One pass, vectorised like [`sin_cos_slice`], the sums kept
/// per lane.
pub(crate) fn cyclic_sums<const M: u8>(
    proj: &[f64],
    dproj: &[f64],
    y: &[f64],
    omega: f64,
) -> [f64; 16] {
    // One sample's terms; the vector form below repeats it operation for
    // operation.
    fn scalar<const M: u8>(p: f64, dp: f64, v: f64, (sn, cs): (f64, f64), w: f64) -> [f64; 16] {
        let (a, b) = (p * sn, p * cs);
        let mut t = [0.0; 16];
        t[..6].copy_from_slice(&[a * a, a * b, b * b, v * a, v * b, v * v]);
        if M == by::NONE {
            return t;
        }
        let (a1, b1, a2, b2) = if M == by::OMEGA {
            let (a1, b1) = (p * b, -(p * a));
            (a1, b1, p * b1, -(p * a1))
        } else {
            let (sp, cp) = (sn + w * b, cs - w * a);
            let q = dp * dp * w;
            (dp * sp, dp * cp, q * (2.0 * cs - w * a) - p * sp, -(q * (2.0 * sn + w * b)) - p * cp)
        };
        t[6..].copy_from_slice(&[
            a * a1,
            a1 * b + a * b1,
            b * b1,
            v * a1,
            v * b1,
            a1 * a1 + a * a2,
            a2 * b + 2.0 * (a1 * b1) + a * b2,
            b1 * b1 + b * b2,
            v * a2,
            v * b2,
        ]);
        t
    }
    struct Op<'a, const M: u8>(&'a [f64], &'a [f64], &'a [f64], f64);
    impl<const M: u8> pulp::WithSimd for Op<'_, M> {
        type Output = [f64; 16];
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, simd: S) -> [f64; 16] {
            let (ph, pt) = S::as_simd_f64s(self.0);
            let (yh, yt) = S::as_simd_f64s(self.2);
            // p′ is read only when differentiating by it.
            let dp_of = |i: usize| if M == by::PROJ { self.1[i] } else { 0.0 };
            let w = simd.splat_f64s(self.3);
            let two = simd.splat_f64s(2.0);
            let lanes = self.0.len() - pt.len();
            let (dh, _) =
                S::as_simd_f64s(if M == by::PROJ { &self.1[..lanes] } else { &self.0[..lanes] });
            let mut acc = [simd.splat_f64s(0.0); 16];
            for ((p, v), dp) in ph.iter().zip(yh).zip(dh) {
                let (p, v, dp) = (*p, *v, *dp);
                let (sn, cs) = core_simd(simd, mul!(simd, w, p));
                let (a, b) = (mul!(simd, p, sn), mul!(simd, p, cs));
                let t0 = [
                    mul!(simd, a, a),
                    mul!(simd, a, b),
                    mul!(simd, b, b),
                    mul!(simd, v, a),
                    mul!(simd, v, b),
                    mul!(simd, v, v),
                ];
                for (acc, x) in acc.iter_mut().zip(t0) {
                    *acc = add!(simd, *acc, x);
                }
                if M == by::NONE {
                    continue;
                }
                let (a1, b1, a2, b2) = if M == by::OMEGA {
                    let (a1, b1) = (mul!(simd, p, b), simd.neg_f64s(mul!(simd, p, a)));
                    (a1, b1, mul!(simd, p, b1), simd.neg_f64s(mul!(simd, p, a1)))
                } else {
                    let (sp, cp) =
                        (add!(simd, sn, mul!(simd, w, b)), sub!(simd, cs, mul!(simd, w, a)));
                    let q = mul!(simd, mul!(simd, dp, dp), w);
                    (
                        mul!(simd, dp, sp),
                        mul!(simd, dp, cp),
                        sub!(
                            simd,
                            mul!(simd, q, sub!(simd, mul!(simd, two, cs), mul!(simd, w, a))),
                            mul!(simd, p, sp)
                        ),
                        sub!(
                            simd,
                            simd.neg_f64s(mul!(
                                simd,
                                q,
                                add!(simd, mul!(simd, two, sn), mul!(simd, w, b))
                            )),
                            mul!(simd, p, cp)
                        ),
                    )
                };
                let t1 = [
                    mul!(simd, a, a1),
                    add!(simd, mul!(simd, a1, b), mul!(simd, a, b1)),
                    mul!(simd, b, b1),
                    mul!(simd, v, a1),
                    mul!(simd, v, b1),
                    add!(simd, mul!(simd, a1, a1), mul!(simd, a, a2)),
                    add!(
                        simd,
                        add!(simd, mul!(simd, a2, b), mul!(simd, two, mul!(simd, a1, b1))),
                        mul!(simd, a, b2)
                    ),
                    add!(simd, mul!(simd, b1, b1), mul!(simd, b, b2)),
                    mul!(simd, v, a2),
                    mul!(simd, v, b2),
                ];
                for (acc, x) in acc[6..].iter_mut().zip(t1) {
                    *acc = add!(simd, *acc, x);
                }
            }
            let mut out = acc.map(|v| simd.reduce_sum_f64s(v));
            for (j, (p, v)) in pt.iter().zip(yt).enumerate() {
                let t = scalar::<M>(*p, dp_of(lanes + j), *v, core(self.3 * p), self.3);
                for (o, x) in out.iter_mut().zip(t) {
                    *o += x;
                }
            }
            out
        }
    }
    let n = proj.len().min(y.len());
    let n = if M == by::PROJ { n.min(dproj.len()) } else { n };
    if omega.abs() >= LIMIT || omega.is_nan() {
        // Beyond the reduction's range: the library, sample by sample.
        let mut out = [0.0; 16];
        for i in 0..n {
            let dp = if M == by::PROJ { dproj[i] } else { 0.0 };
            let t = scalar::<M>(proj[i], dp, y[i], (omega * proj[i]).sin_cos(), omega);
            for (o, x) in out.iter_mut().zip(t) {
                *o += x;
            }
        }
        return out;
    }
    let dproj = if M == by::PROJ { &dproj[..n] } else { &[][..] };
    pulp::Arch::new().dispatch(Op::<M>(&proj[..n], dproj, &y[..n], omega))
}

/// The reduction and kernels, for |x| below [`LIMIT`].
#[inline(always)]
fn core(x: f64) -> (f64, f64) {
    let shifted = x * std::f64::consts::FRAC_2_PI + ROUND;
    let quadrant = shifted.to_bits() & 3;
    let n = shifted - ROUND;
    let r = (x - n * PIO2_HI) - n * PIO2_LO;
    let (s, c) = kernel(r);
    // The quadrant by bit masks, not a jump or a conversion: it changes
    // from sample to sample, and a mispredicted jump costs more than the
    // polynomials. Odd quadrants swap sine and cosine (cos ← −sin); the
    // upper two negate both.
    let odd = 0u64.wrapping_sub(quadrant & 1);
    let sin = (s.to_bits() & !odd) | (c.to_bits() & odd);
    let cos = (c.to_bits() & !odd) | ((-s).to_bits() & odd);
    let flip = (quadrant & 2) << 62;
    (f64::from_bits(sin ^ flip), f64::from_bits(cos ^ flip))
}

/// [`core`] on a vector of lanes, operation for operation, so every lane
/// gets the same bits as the scalar form.
#[inline(always)]
fn core_simd<S: pulp::Simd>(simd: S, x: S::f64s) -> (S::f64s, S::f64s) {
    let shifted = add!(
        simd,
        mul!(simd, x, simd.splat_f64s(std::f64::consts::FRAC_2_PI)),
        simd.splat_f64s(ROUND)
    );
    let n = sub!(simd, shifted, simd.splat_f64s(ROUND));
    let r = sub!(
        simd,
        sub!(simd, x, mul!(simd, n, simd.splat_f64s(PIO2_HI))),
        mul!(simd, n, simd.splat_f64s(PIO2_LO))
    );
    let z = mul!(simd, r, r);
    // Horner from the inside out, as the scalar form evaluates it.
    let mut poly_s = mul!(simd, z, simd.splat_f64s(S6));
    for c in [S5, S4, S3, S2] {
        poly_s = mul!(simd, z, add!(simd, simd.splat_f64s(c), poly_s));
    }
    let poly_s = add!(simd, simd.splat_f64s(S1), poly_s);
    let sin = add!(simd, r, mul!(simd, mul!(simd, z, r), poly_s));
    let hz = mul!(simd, simd.splat_f64s(0.5), z);
    let w = sub!(simd, simd.splat_f64s(1.0), hz);
    let mut poly_c = mul!(simd, z, simd.splat_f64s(C6));
    for c in [C5, C4, C3, C2] {
        poly_c = mul!(simd, z, add!(simd, simd.splat_f64s(c), poly_c));
    }
    let poly_c = add!(simd, simd.splat_f64s(C1), poly_c);
    let tail = mul!(simd, mul!(simd, z, z), poly_c);
    let cos = add!(simd, w, add!(simd, sub!(simd, sub!(simd, simd.splat_f64s(1.0), w), hz), tail));
    let quadrant = simd.and_u64s(simd.transmute_u64s_f64s(shifted), simd.splat_u64s(3));
    let odd = simd.equal_u64s(simd.and_u64s(quadrant, simd.splat_u64s(1)), simd.splat_u64s(1));
    let upper = simd.equal_u64s(simd.and_u64s(quadrant, simd.splat_u64s(2)), simd.splat_u64s(2));
    let s1 = simd.select_f64s(odd, cos, sin);
    let c1 = simd.select_f64s(odd, simd.neg_f64s(sin), cos);
    (simd.select_f64s(upper, simd.neg_f64s(s1), s1), simd.select_f64s(upper, simd.neg_f64s(c1), c1))
}

const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;
const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// fdlibm's `__kernel_sin` and `__kernel_cos` for |r| ≤ π/4.
#[inline(always)]
fn kernel(r: f64) -> (f64, f64) {
    let z = r * r;
    let sin = r + z * r * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let tail = z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let cos = w + (((1.0 - w) - hz) + tail);
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn worst(xs: impl Iterator<Item = f64>) -> f64 {
        xs.map(|x| {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            (s - s0).abs().max((c - c0).abs())
        })
        .fold(0.0, f64::max)
    }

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
            let mut r = g.clone();
            sub_scaled(&mut r, 0.37, &x);
            for i in 0..n {
                assert_eq!(r[i].to_bits(), (g[i] - 0.37 * x[i]).to_bits(), "n = {n}, {i}");
            }
        }
    }

    #[test]
    fn agrees_with_the_library_over_the_phases_a_test_reaches() {
        // Dense near zero and the quadrant boundaries, then out to 10⁵ rad.
        let near = worst((-20_000..=20_000).map(|i| i as f64 * 1e-3));
        let far = worst((0..200_000).map(|i| -1e5 + i as f64 * 1.000_013_7));
        assert!(near < 4e-16 && far < 4e-16, "worst error {near:e} near, {far:e} far");
    }

    #[test]
    fn the_slice_form_gives_the_same_bits() {
        let xs: Vec<f64> =
            (0..5000).map(|i| (i as f64 * 0.37).sin() * 3e3).chain([2e6, -7e6, f64::NAN]).collect();
        let (mut s, mut c) = (vec![0.0; xs.len()], vec![0.0; xs.len()]);
        sin_cos_slice(&xs, &mut s, &mut c);
        for (i, x) in xs.iter().enumerate() {
            let (s1, c1) = sin_cos(*x);
            assert!(s1.to_bits() == s[i].to_bits() && c1.to_bits() == c[i].to_bits(), "at {x}");
        }
    }

    #[test]
    fn the_cyclic_sums_are_those_of_the_library() {
        // Every sum against its definition with the library's sin_cos, and
        // the derivative sums against finite differences of the plain ones.
        let theta: Vec<f64> = (0..1003).map(|i| i as f64 * 0.0123).collect();
        let y: Vec<f64> = (0..1003).map(|i| (i as f64 * 0.71).sin() * 2.0 + 0.3).collect();
        let proj_at = |lag: f64| -> (Vec<f64>, Vec<f64>) {
            theta.iter().map(|t| ((t - lag).cos(), (t - lag).sin())).unzip()
        };
        let (proj, dproj) = proj_at(0.01);
        for omega in [0.0, 37.7, 5026.5, 2.0e6] {
            let mut want = [0.0; 6];
            for (p, v) in proj.iter().zip(&y) {
                let (sn, cs) = (omega * p).sin_cos();
                let (a, b) = (p * sn, p * cs);
                for (o, x) in want.iter_mut().zip([a * a, a * b, b * b, v * a, v * b, v * v]) {
                    *o += x;
                }
            }
            let plain = cyclic_sums::<{ by::NONE }>(&proj, &[], &y, omega);
            for (j, (g, w)) in plain.iter().zip(&want).enumerate() {
                assert!((g - w).abs() < 1e-12 * (1.0 + w.abs()), "ω {omega}, sum {j}: {g} vs {w}");
            }
            assert!(plain[6..].iter().all(|v| *v == 0.0));
        }
        // d/dx of the plain sums: [Σa², Σab, Σb², Σya, Σyb] have first
        // derivatives [2Σaa′, Σ(a′b + ab′), 2Σbb′, Σya′, Σyb′] and second
        // [2Σ(a′² + aa″), Σ(a″b + 2a′b′ + ab″), 2Σ(b′² + bb″), Σya″, Σyb″].
        let check = |d: [f64; 16], f: &dyn Fn(f64) -> [f64; 16], e: f64| {
            let (hi, mid, lo) = (f(e), f(0.0), f(-e));
            let k = [2.0, 1.0, 2.0, 1.0, 1.0];
            for j in 0..5 {
                let (g, h) = (k[j] * d[6 + j], k[j] * d[11 + j]);
                let g_fd = (hi[j] - lo[j]) / (2.0 * e);
                let h_fd = (hi[j] - 2.0 * mid[j] + lo[j]) / (e * e);
                assert!((g - g_fd).abs() < 1e-5 * (1.0 + g.abs()), "sum {j}: {g} vs {g_fd}");
                assert!((h - h_fd).abs() < 1e-3 * (1.0 + h.abs()), "sum {j}: {h} vs {h_fd}");
            }
        };
        for omega in [3.0, 37.7, 170.0] {
            let d = cyclic_sums::<{ by::OMEGA }>(&proj, &[], &y, omega);
            check(d, &|e| cyclic_sums::<{ by::NONE }>(&proj, &[], &y, omega + e), 1e-4);
            // The lag: p(φ) = cos(θ − φ) has p′ = sin(θ − φ).
            let d = cyclic_sums::<{ by::PROJ }>(&proj, &dproj, &y, omega);
            let at = |e: f64| cyclic_sums::<{ by::NONE }>(&proj_at(0.01 + e).0, &[], &y, omega);
            check(d, &at, 1e-5);
        }
    }

    #[test]
    fn exact_at_the_quadrant_points_and_falls_back_outside_its_range() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(std::f64::consts::FRAC_PI_2);
        assert!((s - 1.0).abs() < 1e-16 && c.abs() < 1e-16);
        assert_eq!(sin_cos(3.0e7), 3.0e7f64.sin_cos());
        assert!(sin_cos(f64::NAN).0.is_nan());
    }
}
