//! The sums of the cyclic terms' 2×2 least-squares problems, the pitch and
//! lag searches' one pass over the samples per candidate: `sin_cos` of the
//! phase and the products of the problem and of its first two derivatives,
//! vectorised like `sin_cos_slice` with the sums kept per lane (so they
//! depend on the lane width, to rounding).

use super::trig::{LIMIT, core, core_simd};
use super::{Kernel, dispatch};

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
/// otherwise. One pass, vectorised like [`super::sin_cos_slice`], the
/// sums kept per lane.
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
    impl<const M: u8> Kernel for Op<'_, M> {
        type Output = [f64; 16];
        #[inline(always)]
        fn run<S: pulp::Simd>(self, simd: S) -> [f64; 16] {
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
    dispatch(Op::<M>(&proj[..n], dproj, &y[..n], omega))
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
