//! The searches of the few shape constants that keep the rest of the model
//! linear, and the one-dimensional minimisation they share (with the ISO
//! evaluation's minimum zone): golden section where only values are known,
//! Newton's method where the first two derivatives come with them.
//!
//! - [`pitch`]: each axis's cyclic pitch, from the FFT spectrum of the
//!   residual over axis position, refined by Newton's method;
//! - [`lag`]: the servo lag of the cyclic terms, by Newton's method;
//! - [`spike`]: the spike shape on a grid, by the residual it leaves;
//! - [`cyclic`]: the cyclic terms' 2×2 problems the pitch and lag searches
//!   score candidates by.

mod cyclic;
mod lag;
mod pitch;
mod spike;

pub(crate) use cyclic::Unlagged;
pub(crate) use lag::scan_lag;
pub(crate) use pitch::scan_pitch;
pub(crate) use spike::{scan_spike_shape, spike_reach};

/// Golden-section search for the minimum of a unimodal `f` on `[lo, hi]`;
/// returns the best point and its value after `iterations` shrinks of the
/// bracket by 0.618.
pub(crate) fn golden_min(
    f: &dyn Fn(f64) -> f64,
    mut lo: f64,
    mut hi: f64,
    iterations: usize,
) -> (f64, f64) {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..iterations {
        if f1 < f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    if f1 < f2 { (x1, f1) } else { (x2, f2) }
}

/// Newton's method for a minimum of `f`, which returns the value with its
/// first and second derivatives, from `x` within `[lo, hi]`. Once a step
/// is below `tol` it is taken without another evaluation: the point and
/// value the quadratic model predicts, `x − g/h` and `f − g²/2h`, whose
/// errors are of the order of the step squared. `None` where `f` is not
/// convex or a step leaves the bracket (the caller then brackets by golden
/// section). `at_x` is `f(x)` where the caller has it already.
fn newton_min(
    f: &dyn Fn(f64) -> (f64, f64, f64),
    mut x: f64,
    mut at_x: Option<(f64, f64, f64)>,
    (lo, hi): (f64, f64),
    tol: f64,
) -> Option<(f64, f64)> {
    for _ in 0..12 {
        let (fx, g, h) = at_x.take().unwrap_or_else(|| f(x));
        let next = x - g / h;
        if h.is_nan() || h <= 0.0 || !(lo..=hi).contains(&next) {
            return None;
        }
        if (next - x).abs() <= tol {
            return Some((next, fx - 0.5 * g * g / h));
        }
        x = next;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_minimum_of_a_parabola() {
        let (x, fx) = golden_min(&|x| (x - 1.25).powi(2) + 3.0, -10.0, 10.0, 60);
        // Golden section resolves x to about √ε of the bracket.
        assert!((x - 1.25).abs() < 1e-6 && (fx - 3.0).abs() < 1e-12);
    }

    #[test]
    fn newton_converges_where_convex_and_declines_elsewhere() {
        // cosh(x − 0.7) has its minimum 1 at 0.7 and is convex everywhere.
        let f = |x: f64| ((x - 0.7).cosh(), (x - 0.7).sinh(), (x - 0.7).cosh());
        let (x, fx) = newton_min(&f, 2.0, None, (-3.0, 3.0), 1e-6).unwrap();
        assert!((x - 0.7).abs() < 1e-14 && (fx - 1.0).abs() < 1e-15, "{x} {fx}");
        // The same from the start's values given: f is not asked for them.
        let counted = std::cell::Cell::new(0);
        let g = |x: f64| {
            counted.set(counted.get() + 1);
            f(x)
        };
        let (y, _) = newton_min(&g, 2.0, Some(f(2.0)), (-3.0, 3.0), 1e-6).unwrap();
        let calls = counted.get();
        counted.set(0);
        newton_min(&g, 2.0, None, (-3.0, 3.0), 1e-6).unwrap();
        assert!(y.to_bits() == x.to_bits() && calls + 1 == counted.get(), "{calls}");
        // −cos x is concave at 2: no step.
        let g = |x: f64| (-x.cos(), x.sin(), x.cos());
        assert!(newton_min(&g, 2.0, None, (-3.0, 3.0), 1e-12).is_none());
        // A step out of the bracket is refused.
        assert!(newton_min(&f, 2.0, None, (1.0, 3.0), 1e-12).is_none());
    }
}
