//! `sin_cos`, scalar and vectorised with the same bits: the cyclic-error
//! columns and the pitch and lag searches evaluate it hundreds of thousands
//! of times per analysis, where the C library's `sincos` is a call per
//! value that the compiler cannot vectorise.
//!
//! Cody–Waite reduction by π/2 in two parts (exact for |x| < 2²⁰·π/2, far
//! beyond any phase a test reaches: 2π·R/p is at most a few thousand) and
//! fdlibm's minimax kernels on [−π/4, π/4]. Plain arithmetic without
//! branches on the data, so it stays inline and predictable; the error is
//! within 4·10⁻¹⁶ of `f64::sin_cos` (tested below).

// The constants as fdlibm publishes them.
#![allow(clippy::excessive_precision)]

use super::{Kernel, dispatch};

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
pub(super) const LIMIT: f64 = 1.0e6;

/// `sin_cos` of every element of `xs` into `sin` and `cos` (equal
/// lengths), vectorised for the widest instruction set the processor has.
/// No fused multiply-add is formed, so the results are the same bits on
/// every processor and equal to [`sin_cos`]'s.
pub(crate) fn sin_cos_slice(xs: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    struct Op<'a>(&'a [f64], &'a mut [f64], &'a mut [f64]);
    impl Kernel for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn run<S: pulp::Simd>(self, simd: S) {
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
    dispatch(Op(xs, sin, cos));
    for (i, x) in xs.iter().enumerate().filter(|(_, x)| x.abs() >= LIMIT || x.is_nan()) {
        (sin[i], cos[i]) = x.sin_cos();
    }
}

/// The reduction and kernels, for |x| below [`LIMIT`].
#[inline(always)]
pub(super) fn core(x: f64) -> (f64, f64) {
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

/// [`core`](fn@core) on a vector of lanes, operation for operation, so every lane
/// gets the same bits as the scalar form.
#[inline(always)]
pub(super) fn core_simd<S: pulp::Simd>(simd: S, x: S::f64s) -> (S::f64s, S::f64s) {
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

/// `p·sin x` into `p` and `p·cos x` into `x`, element by element (equal
/// lengths): [`sin_cos_slice`] and the products, without buffers of their
/// own for the cyclic columns. The same bits as those two steps; `false`,
/// with nothing changed, where an element lies beyond the reduction's
/// range (the caller then takes them).
pub(crate) fn times_sin_cos(x: &mut [f64], p: &mut [f64]) -> bool {
    // (NaN fails the test too.)
    if !x.iter().all(|x| x.abs() < LIMIT) || x.len() != p.len() {
        return false;
    }
    struct Op<'a>(&'a mut [f64], &'a mut [f64]);
    impl Kernel for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn run<S: pulp::Simd>(self, simd: S) {
            let (xh, xt) = S::as_mut_simd_f64s(self.0);
            let (ph, pt) = S::as_mut_simd_f64s(self.1);
            for (x, p) in xh.iter_mut().zip(ph) {
                let (s, c) = core_simd(simd, *x);
                (*p, *x) = (simd.mul_f64s(*p, s), simd.mul_f64s(*p, c));
            }
            for (x, p) in xt.iter_mut().zip(pt) {
                let (s, c) = core(*x);
                (*p, *x) = (*p * s, *p * c);
            }
        }
    }
    dispatch(Op(x, p));
    true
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
    fn the_products_in_place_give_the_bits_of_the_slice_form() {
        let xs: Vec<f64> = (0..5003).map(|i| (i as f64 * 0.37).sin() * 3e3).collect();
        let ps: Vec<f64> = (0..5003).map(|i| (i as f64 * 0.11).cos() - 0.25).collect();
        let (mut s, mut c) = (vec![0.0; xs.len()], vec![0.0; xs.len()]);
        sin_cos_slice(&xs, &mut s, &mut c);
        let (mut x, mut p) = (xs.clone(), ps.clone());
        assert!(times_sin_cos(&mut x, &mut p));
        for i in 0..xs.len() {
            let (ws, wc) = (ps[i] * s[i], ps[i] * c[i]);
            assert!(ws.to_bits() == p[i].to_bits() && wc.to_bits() == x[i].to_bits(), "at {i}");
        }
        // Beyond the reduction's range nothing is changed.
        let (mut x, mut p) = (vec![1.0, 2e6], vec![1.0, 1.0]);
        assert!(!times_sin_cos(&mut x, &mut p) && x == [1.0, 2e6] && p == [1.0, 1.0]);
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
