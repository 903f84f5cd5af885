//! The analysis's vector kernels on pulp's lanes (the SIMD layer faer
//! uses), each compiled for the processor's widest instruction set (AVX2 or
//! AVX-512 where present, chosen at run time) through one [`dispatch`]:
//!
//! - [`trig`]: `sin_cos`, scalar and vectorised with the same bits, and
//!   `times_sin_cos` in place, for the cyclic-error columns, the runs'
//!   cos θ and sin θ, and the pitch and lag searches;
//! - [`simd`]: `dot` and its piecewise form `Dot`, `sub_scaled`,
//!   `add_scaled`, `set_scaled`, `min_max`, `recentred_min_max`, `map3` and `sum`, for
//!   the solves, the ISO evaluation and the influence passes;
//! - [`cyclic`]: `cyclic_sums`, the pitch and lag searches' one pass per
//!   candidate.
//!
//! Invariant: every kernel but `cyclic_sums` gives the same bits at every
//! lane width (no multiply-add is formed where the scalar form has none,
//! and no sum is reordered), so AVX2 and AVX-512 processors agree.
//! `cyclic_sums` keeps its sums per lane, so they depend on the lane width,
//! to rounding.

// Vector arithmetic on pulp's lanes, as macros so that it reads like the
// scalar forms it repeats and expands inside the functions that carry the
// target features. (Defined before the modules that use them.)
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

mod cyclic;
mod simd;
mod trig;

pub(crate) use cyclic::{by, cyclic_sums};
pub(crate) use simd::{
    Dot, add_scaled, dot, map3, min_max, recentred_min_max, set_scaled, sub_scaled, sum,
};
pub(crate) use trig::{sin_cos, sin_cos_slice, times_sin_cos};

/// A loop compiled inside [`dispatch`], with the target features of the
/// processor's widest lanes: [`Kernel::run`] either computes on the lanes
/// it is given (`simd`) or ignores them and leaves a plain loop for the
/// compiler to vectorise under those features.
pub(crate) trait Kernel {
    /// What the loop returns.
    type Output;
    /// The loop. Every implementation is `#[inline(always)]`: a call left
    /// between the dispatch and the loop would compile the loop for the
    /// baseline target instead.
    fn run<S: pulp::Simd>(self, simd: S) -> Self::Output;
}

/// Runs `kernel` on the widest lanes the processor has.
#[inline(always)]
pub(crate) fn dispatch<K: Kernel>(kernel: K) -> K::Output {
    pulp::Arch::new().dispatch(Dispatched(kernel))
}

/// The one implementation of pulp's `WithSimd`: pulp calls it inside a
/// function with the target features, where [`Kernel::run`] is inlined.
struct Dispatched<K>(K);

impl<K: Kernel> pulp::WithSimd for Dispatched<K> {
    type Output = K::Output;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> K::Output {
        self.0.run(simd)
    }
}
