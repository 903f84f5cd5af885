//! The servo lag of the cyclic terms: Newton's method on the residual the
//! lagged cyclic columns leave, each axis's a 2×2 problem per run.

use ballbar_data::Direction;

use super::cyclic::{CyclicScan, Unlagged};
use super::{golden_min, newton_min};
use crate::axis::{Axis, PerAxis};
use crate::kernels::by;
use crate::model::Lag;

/// The servo lag (degrees of travel, in `[0, max_deg]`) that lets the
/// cyclic terms of pitches `pitches` explain most of `y`: each axis's term
/// alone, a 2×2 problem per run (the cyclic columns are nearly orthogonal
/// to the rest of the model, so the base residual scores them). Newton's
/// method from no lag; none where the residual rises from there (the
/// least of a unimodal residual is then at zero), golden section polished
/// by Newton where Newton cannot step. A lag is kept only where it leaves
/// less than none.
pub(crate) fn scan_lag(
    dirs: &[Direction],
    unlagged: &Unlagged<'_>,
    y: &[f64],
    radius_mm: f64,
    pitches: PerAxis<Option<f64>>,
    max_deg: f64,
) -> f64 {
    let k = 1f64.to_radians();
    let rss_d = |lag_deg: f64| -> (f64, f64, f64) {
        let lag = Lag::new(lag_deg * k);
        let mut out = (0.0, 0.0, 0.0);
        for axis in Axis::ALL {
            let Some(p) = pitches[axis] else { continue };
            let scan = CyclicScan::at_lag(unlagged, axis, y, radius_mm, lag, true);
            let (r, g, h) = scan.rss_d::<{ by::PROJ }>(dirs, scan.omega(p));
            // Derivatives by the lag in degrees.
            out = (out.0 + r, out.1 + g * k, out.2 + h * k * k);
        }
        out
    };
    let (at_zero, slope, curve) = rss_d(0.0);
    if slope.is_nan() || slope >= 0.0 {
        return 0.0;
    }
    let bracket = (0.0, max_deg);
    let newton = |x: f64| newton_min(&rss_d, x, None, bracket, 1e-4);
    // Newton's first step from zero, from the values already at hand.
    let first = -slope / curve;
    let from_zero = (curve > 0.0 && first <= max_deg).then(|| newton(first)).flatten();
    let found = from_zero.unwrap_or_else(|| {
        let (x, r) = golden_min(&|x| rss_d(x).0, 0.0, max_deg, 9);
        newton(x).filter(|f| f.1 <= r).unwrap_or((x, r))
    });
    if found.1 < at_zero { found.0 } else { 0.0 }
}
