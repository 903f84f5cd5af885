//! One-dimensional minimisation shared by the searches of the analysis.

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_minimum_of_a_parabola() {
        let (x, fx) = golden_min(&|x| (x - 1.25).powi(2) + 3.0, -10.0, 10.0, 60);
        // Golden section resolves x to about √ε of the bracket.
        assert!((x - 1.25).abs() < 1e-6 && (fx - 3.0).abs() < 1e-12);
    }
}
