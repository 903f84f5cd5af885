//! Assertions shared by the ground-truth tests.

/// `got` within 5 % of `want` plus `abs`, and reported.
#[track_caller]
pub fn near(what: &str, got: Option<f64>, want: f64, abs: f64) {
    let got = got.unwrap_or_else(|| panic!("{what} not reported"));
    let tol = 0.05 * want.abs() + abs;
    assert!((got - want).abs() <= tol, "{what}: got {got:.4}, want {want} ± {tol:.3}");
}

/// Each `(name, value, tolerance)` within its tolerance of zero where
/// reported, but those whose name starts with one of `except`.
#[track_caller]
pub fn none_over(what: &str, checks: &[(&str, Option<f64>, f64)], except: &[&str]) {
    for &(name, v, tol) in checks {
        if except.iter().any(|x| name.starts_with(x)) {
            continue;
        }
        if let Some(v) = v {
            assert!(v.abs() <= tol, "{what}: {name} reads {v:.3} (tolerance {tol})");
        }
    }
}
