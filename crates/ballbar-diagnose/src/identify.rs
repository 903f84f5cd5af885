//! The feed drive identified from tests at several feeds
//! (`docs/identification.md`): the feed-dependent radius reduction and the
//! feed-independent servo mismatch give each axis's position-loop lag
//! T = 1/Kv.
//!
//! Per axis the closed position loop `K/(τₑ·s² + s + K)` (T = 1/K, τₑ the
//! velocity loop's lag plus half the controller period) follows a circle
//! of angular speed ω = v/R with amplitude `1 − ω²·(T² − 2τₑ·T)/2` and a lag
//! of T. Over both axes the mean radius is then
//!
//! ```text
//! r₀(v) = r_g − v²/(4R)·(T_A² + T_B² − 2τₑ·(T_A + T_B) + Δt²/4),  Δt = T_A − T_B
//! ```
//!
//! (the Δt² term: the ellipse two different phases make). `r_g`, the
//! geometric part, does not depend on the feed; neither does Δt. A
//! weighted straight line of r₀ against v² over the tests gives the bracket,
//! and Δt its split between the axes.

use ballbar_data::Test;
use ballbar_fit::Analysis;
use ballbar_sim::{Controller, DriveParameters};
use serde::Serialize;
use thiserror::Error;

use crate::{DiagnoseError, TuneOptions};

/// Feeds closer than this fraction are one feed: they add no lever arm.
pub(crate) const SAME_FEED: f64 = 0.01;
/// Radii closer than this fraction are one radius.
const SAME_RADIUS: f64 = 1e-6;
/// The smallest standard error a weight takes, µm or ms: a noise-free test
/// still weighs finitely.
const MIN_STD_ERR: f64 = 1e-6;

/// Why a set of tests identifies no drive.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum IdentifyError {
    /// No test was given.
    #[error("no test to identify a drive from")]
    Empty,
    /// The tests are not of one plane.
    #[error("test {index} is of plane {other}, test 1 of {first}: one plane at a time")]
    MixedPlanes {
        /// The first test's plane.
        first: &'static str,
        /// The other plane.
        other: &'static str,
        /// The other test, 1-based.
        index: usize,
    },
    /// The tests are not of one radius.
    #[error("test {index} has radius {other_mm} mm, test 1 {first_mm} mm: one radius at a time")]
    MixedRadii {
        /// The first test's radius, mm.
        first_mm: f64,
        /// The other radius, mm.
        other_mm: f64,
        /// The other test, 1-based.
        index: usize,
    },
    /// The tests name different machines.
    #[error("test {index} is of machine {other:?}, test 1 of {first:?}: one machine at a time")]
    MixedMachines {
        /// The first test's machine.
        first: String,
        /// The other machine.
        other: String,
        /// The other test, 1-based.
        index: usize,
    },
    /// A test's fit gives no servo mismatch or no mean radius (one run, a
    /// short arc).
    #[error("test {index} identifies no {what}: it needs both runs over an arc that separates it")]
    NotFitted {
        /// `servo mismatch` or `global scale`.
        what: &'static str,
        /// The test, 1-based.
        index: usize,
    },
    /// All tests are at one feed: only the servo mismatch is identified.
    #[error(
        "one feed ({feed_mm_per_min} mm/min) identifies only the servo mismatch Δt = T_A − T_B = {servo_mismatch_ms:.3} ms; Kv per axis needs tests at two or more feeds"
    )]
    OneFeed {
        /// The feed, mm/min.
        feed_mm_per_min: f64,
        /// The servo mismatch found, ms.
        servo_mismatch_ms: f64,
    },
    /// The radius reduction is too small for the servo mismatch: no pair of
    /// real lags above τₑ gives both.
    #[error(
        "the radius reduction over the feeds ({lag_bracket_ms2:.1} ms²) is too small for the servo mismatch ({servo_mismatch_ms:.3} ms) with a velocity lag of {velocity_lag_ms} ms: no lags fit both (a well-damped drive near ξ = 0.707 barely reduces the radius; give its velocity lag)"
    )]
    NoRealLags {
        /// The fitted `T_A² + T_B² − 2τₑ(T_A + T_B)`, ms².
        lag_bracket_ms2: f64,
        /// The servo mismatch, ms.
        servo_mismatch_ms: f64,
        /// The velocity lag assumed, ms.
        velocity_lag_ms: f64,
    },
    /// Neither axis sticks at its reversals clear of the noise: one test
    /// then gives only the servo mismatch.
    #[error(
        "no axis sticks at its reversals, so one test identifies only the servo mismatch Δt = T_A − T_B = {servo_mismatch_ms:.3} ms; Kv per axis needs a sticking reversal or tests at two or more feeds"
    )]
    NoStick {
        /// The servo mismatch found, ms.
        servo_mismatch_ms: f64,
    },
    /// The drive's fit to an axis's reversal windows failed.
    #[error("the {axis} axis's reversal fit: {message}")]
    TraceFit {
        /// The axis's name.
        axis: String,
        /// Why.
        message: String,
    },
    /// The servo mismatch leaves an axis that does not stick no positive
    /// lag.
    #[error("the servo mismatch leaves the {axis} axis a lag of {lag_ms:.3} ms: no loop gain")]
    NoPositiveLag {
        /// The axis's name.
        axis: String,
        /// Its lag, ms.
        lag_ms: f64,
    },
    /// A test's trace fit gives lags whose difference the servo mismatch
    /// contradicts: its Kv are not reliable enough to tune on.
    #[error(
        "test {index}: the reversal fits' lags differ by {fitted_ms:.3} ms where the servo mismatch is {servo_mismatch_ms:.3} ms: its Kv are not reliable; tune from tests at two or more feeds"
    )]
    LagsDisagree {
        /// The fits' lag difference T_A − T_B, ms.
        fitted_ms: f64,
        /// The fitted servo mismatch, ms.
        servo_mismatch_ms: f64,
        /// The test, 1-based.
        index: usize,
    },
}

impl IdentifyError {
    /// The test (1-based, in the order given) the error is about, if one.
    pub fn test_index(&self) -> Option<usize> {
        match self {
            IdentifyError::MixedPlanes { index, .. }
            | IdentifyError::MixedRadii { index, .. }
            | IdentifyError::MixedMachines { index, .. }
            | IdentifyError::NotFitted { index, .. }
            | IdentifyError::LagsDisagree { index, .. } => Some(*index),
            _ => None,
        }
    }
}

/// What the identification assumes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct IdentifyOptions {
    /// τₑ, ms: the velocity loop's time constant plus half the position
    /// controller's period. 0 for a velocity loop much faster than the
    /// position loop.
    pub velocity_lag_ms: f64,
}

impl Default for IdentifyOptions {
    fn default() -> IdentifyOptions {
        IdentifyOptions { velocity_lag_ms: 0.0 }
    }
}

/// One test's feed-dependent values.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FeedPoint {
    /// The programmed feed, mm/min.
    pub feed_mm_per_min: f64,
    /// The fitted mean radius offset r₀ (Renishaw's global scale), µm.
    pub global_scale_um: f64,
    /// Its standard error, µm.
    pub global_scale_std_err_um: f64,
    /// The fitted servo mismatch Δt = T_A − T_B, ms.
    pub servo_mismatch_ms: f64,
    /// Its standard error, ms.
    pub servo_mismatch_std_err_ms: f64,
    /// r₀ less the fitted line at this feed, µm.
    pub radius_residual_um: f64,
}

/// A value with its standard error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its standard error.
    pub std_err: f64,
}

/// One axis's position loop.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AxisLoop {
    /// The axis's name (X, Y, Z).
    pub axis: String,
    /// Its lag T, ms.
    pub lag_ms: Estimate,
    /// Its position-loop gain Kv = 1/T, 1/s.
    pub kv_per_s: Estimate,
}

/// The drive identified from tests at several feeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FeedIdentification {
    /// The plane.
    pub plane: &'static str,
    /// The test radius, mm.
    pub radius_mm: f64,
    /// The machine named by the tests.
    pub machine: String,
    /// The assumptions.
    pub options: IdentifyOptions,
    /// Each test, in the order given.
    pub feeds: Vec<FeedPoint>,
    /// The feed-independent (geometric) radius offset r_g, µm.
    pub geometric_radius_offset_um: Estimate,
    /// The slope of r₀ against v² (v in mm/s), µm·s²/mm².
    pub radius_slope_um_s2_per_mm2: Estimate,
    /// `√(χ²/(n − 2))` of the line, 1 with two feeds; the standard errors
    /// are widened by it where it exceeds 1.
    pub radius_birge_ratio: f64,
    /// The servo mismatch over the tests (weighted mean), ms.
    pub servo_mismatch_ms: Estimate,
    /// `√(χ²/(n − 1))` of the servo mismatches about their mean.
    pub servo_mismatch_birge_ratio: f64,
    /// `T_A² + T_B² − 2τₑ(T_A + T_B)`, ms², from the slope.
    pub lag_bracket_ms2: Estimate,
    /// The A and B axes' loops.
    pub axes: [AxisLoop; 2],
    /// What removes the servo mismatch on any control.
    pub match_lags: MatchLags,
}

/// The change that matches the two axes' lags: the slower axis's Kv raised
/// by `T_slow/T_fast − 1 = |Δt|/T_fast`, a ratio that holds whatever the
/// control calls its gain.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MatchLags {
    /// The slower axis's name.
    pub axis: String,
    /// How much to raise its Kv, %.
    pub raise_kv_percent: Estimate,
}

fn match_lags(axes: &[AxisLoop; 2], dt: &Estimate) -> MatchLags {
    let (slow, fast) = if axes[0].lag_ms.value >= axes[1].lag_ms.value { (0, 1) } else { (1, 0) };
    let tf = axes[fast].lag_ms;
    let r = dt.value.abs() / tf.value;
    let rel = (dt.std_err / dt.value.abs().max(f64::MIN_POSITIVE)).hypot(tf.std_err / tf.value);
    MatchLags {
        axis: axes[slow].axis.clone(),
        raise_kv_percent: Estimate { value: 100.0 * r, std_err: 100.0 * r * rel },
    }
}

/// τₑ of a drive: its velocity loop's τ (eq. 3) plus half its controller
/// period, ms: the lag [`IdentifyOptions::velocity_lag_ms`] assumes.
pub fn velocity_lag_ms_of(params: &DriveParameters) -> f64 {
    (params.derived().tau_s + 0.5 * params.sampling_period_s) * 1e3
}

/// The tuning options of `base` with its current controller set to the
/// identified loop gain: Kp = Kv/(K1·Kc·Ke) of `base`'s drive, its Kd kept
/// (a type-1 loop's lag does not depend on Kd). The drive, friction and
/// grids stay `base`'s: a ballbar test gives only the loop gain.
///
/// # Errors
/// [`DiagnoseError`] when the Kp that gives `kv_per_s` is outside its bounds.
pub fn tune_options_for(base: &TuneOptions, kv_per_s: f64) -> Result<TuneOptions, DiagnoseError> {
    let kd = base.current.map_or(0.0, |c| c.kd);
    let kp = base.params.kp_for_loop_gain(kv_per_s);
    let options = TuneOptions { current: Some(Controller { kp, kd }), ..base.clone() };
    options.validate()?;
    Ok(options)
}

/// A weighted straight line y = a + b·x with standard errors.
pub(crate) struct Line {
    pub(crate) a: Estimate,
    pub(crate) b: Estimate,
    pub(crate) birge: f64,
}

pub(crate) fn weighted_line(x: &[f64], y: &[f64], sigma: &[f64]) -> Line {
    let w: Vec<f64> = sigma.iter().map(|s| s.max(MIN_STD_ERR).powi(-2)).collect();
    let sw: f64 = w.iter().sum();
    let xm = x.iter().zip(&w).map(|(x, w)| w * x).sum::<f64>() / sw;
    let ym = y.iter().zip(&w).map(|(y, w)| w * y).sum::<f64>() / sw;
    // Centred sums: no cancellation between large v² and small r₀.
    let sxx: f64 = x.iter().zip(&w).map(|(x, w)| w * (x - xm).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).zip(&w).map(|((x, y), w)| w * (x - xm) * (y - ym)).sum();
    let b = sxy / sxx;
    let a = ym - b * xm;
    let chi2: f64 = x.iter().zip(y).zip(&w).map(|((x, y), w)| w * (y - a - b * x).powi(2)).sum();
    let birge = if x.len() > 2 { (chi2 / (x.len() - 2) as f64).sqrt() } else { 1.0 };
    let k = birge.max(1.0);
    Line {
        a: Estimate { value: a, std_err: k * (1.0 / sw + xm * xm / sxx).sqrt() },
        b: Estimate { value: b, std_err: k / sxx.sqrt() },
        birge,
    }
}

/// The weighted mean and its Birge ratio.
pub(crate) fn weighted_mean(y: &[f64], sigma: &[f64]) -> (Estimate, f64) {
    let w: Vec<f64> = sigma.iter().map(|s| s.max(MIN_STD_ERR).powi(-2)).collect();
    let sw: f64 = w.iter().sum();
    let m = y.iter().zip(&w).map(|(y, w)| w * y).sum::<f64>() / sw;
    let chi2: f64 = y.iter().zip(&w).map(|(y, w)| w * (y - m).powi(2)).sum();
    let birge = if y.len() > 1 { (chi2 / (y.len() - 1) as f64).sqrt() } else { 1.0 };
    (Estimate { value: m, std_err: birge.max(1.0) / sw.sqrt() }, birge)
}

/// Checks that the tests are of one machine, plane and radius.
pub(crate) fn check_set(tests: &[(&Test, &Analysis)]) -> Result<(), IdentifyError> {
    let (first, _) = tests.first().ok_or(IdentifyError::Empty)?;
    for (i, (t, _)) in tests.iter().enumerate().skip(1) {
        let index = i + 1;
        if t.plane.test_plane != first.plane.test_plane {
            return Err(IdentifyError::MixedPlanes {
                first: first.plane.test_plane.as_str(),
                other: t.plane.test_plane.as_str(),
                index,
            });
        }
        if (t.test_radius_mm - first.test_radius_mm).abs() > SAME_RADIUS * first.test_radius_mm {
            return Err(IdentifyError::MixedRadii {
                first_mm: first.test_radius_mm,
                other_mm: t.test_radius_mm,
                index,
            });
        }
        if t.machine != first.machine {
            return Err(IdentifyError::MixedMachines {
                first: first.machine.clone(),
                other: t.machine.clone(),
                index,
            });
        }
    }
    Ok(())
}

/// Each test's feed, global scale and servo mismatch.
fn points(tests: &[(&Test, &Analysis)]) -> Result<Vec<FeedPoint>, IdentifyError> {
    tests
        .iter()
        .enumerate()
        .map(|(i, (t, a))| {
            let (e, s) = (&a.fit.errors, &a.fit.errors_std_err);
            let missing = |what| IdentifyError::NotFitted { what, index: i + 1 };
            Ok(FeedPoint {
                feed_mm_per_min: t.programmed_feed_mm_per_min,
                global_scale_um: e.global_scale_um.ok_or(missing("global scale"))?,
                global_scale_std_err_um: s.global_scale_um.unwrap_or(0.0),
                servo_mismatch_ms: e.servo_mismatch_ms.ok_or(missing("servo mismatch"))?,
                servo_mismatch_std_err_ms: s.servo_mismatch_ms.unwrap_or(0.0),
                radius_residual_um: 0.0,
            })
        })
        .collect()
}

/// Identifies each axis's position-loop lag and gain from tests of one
/// machine, plane and radius at two or more feeds, with their analyses.
///
/// # Errors
/// [`IdentifyError`]: a mixed set, a test without the two terms, one feed
/// only (which gives only the servo mismatch), or a radius reduction no
/// real lags explain.
pub fn identify_feeds(
    tests: &[(&Test, &Analysis)],
    options: IdentifyOptions,
) -> Result<FeedIdentification, IdentifyError> {
    check_set(tests)?;
    let mut feeds = points(tests)?;
    let first = tests[0].0;
    let radius_mm = first.test_radius_mm;
    let dts: Vec<f64> = feeds.iter().map(|p| p.servo_mismatch_ms).collect();
    let dt_sig: Vec<f64> = feeds.iter().map(|p| p.servo_mismatch_std_err_ms).collect();
    let (dt, dt_birge) = weighted_mean(&dts, &dt_sig);
    let f0 = feeds[0].feed_mm_per_min;
    if feeds.iter().all(|p| (p.feed_mm_per_min - f0).abs() <= SAME_FEED * f0) {
        return Err(IdentifyError::OneFeed { feed_mm_per_min: f0, servo_mismatch_ms: dt.value });
    }
    let v2: Vec<f64> = feeds.iter().map(|p| (p.feed_mm_per_min / 60.0).powi(2)).collect();
    let r0: Vec<f64> = feeds.iter().map(|p| p.global_scale_um).collect();
    let r0_sig: Vec<f64> = feeds.iter().map(|p| p.global_scale_std_err_um).collect();
    let line = weighted_line(&v2, &r0, &r0_sig);
    for (p, x) in feeds.iter_mut().zip(&v2) {
        p.radius_residual_um = p.global_scale_um - line.a.value - line.b.value * x;
    }
    let names = [first.plane.a_axis_name.as_str(), first.plane.b_axis_name.as_str()];
    let axes = lags(radius_mm, &line.b, &dt, options.velocity_lag_ms, names)?;
    Ok(FeedIdentification {
        plane: first.plane.test_plane.as_str(),
        radius_mm,
        machine: first.machine.clone(),
        options,
        feeds,
        geometric_radius_offset_um: line.a,
        radius_slope_um_s2_per_mm2: line.b,
        radius_birge_ratio: line.birge,
        servo_mismatch_ms: dt,
        servo_mismatch_birge_ratio: dt_birge,
        lag_bracket_ms2: axes.0,
        match_lags: match_lags(&axes.1, &dt),
        axes: axes.1,
    })
}

/// The two lags from the slope and Δt. With uᵢ = Tᵢ − τₑ the bracket is
/// `u_A² + u_B² − 2τₑ²`, so `u_A + u_B = √(2P − 3Δt²/2 + 4τₑ²)` with
/// `P = −4R·slope` the bracket plus Δt²/4; each lag is taken above τₑ.
fn lags(
    radius_mm: f64,
    slope: &Estimate,
    dt: &Estimate,
    tau_ms: f64,
    names: [&str; 2],
) -> Result<(Estimate, [AxisLoop; 2]), IdentifyError> {
    // µm·s²/mm² × mm → µm·s²/mm = 10⁻³ s²; in ms² that is ×10³.
    let p = -4.0 * radius_mm * slope.value * 1e3;
    let p_sig = 4.0 * radius_mm * slope.std_err * 1e3;
    let (d, d_sig) = (dt.value, dt.std_err);
    let bracket = Estimate { value: p - d * d / 4.0, std_err: p_sig };
    let s2 = 2.0 * p - 1.5 * d * d + 4.0 * tau_ms * tau_ms;
    let no_lags = || IdentifyError::NoRealLags {
        lag_bracket_ms2: bracket.value,
        servo_mismatch_ms: d,
        velocity_lag_ms: tau_ms,
    };
    if s2.is_nan() || s2 <= 0.0 {
        return Err(no_lags());
    }
    let s = s2.sqrt();
    if s <= d.abs() {
        return Err(no_lags());
    }
    let axis = |sign: f64, name: &str| {
        let t = tau_ms + 0.5 * (s + sign * d);
        let dt_dp = 0.5 / s;
        let dt_dd = 0.5 * (sign - 1.5 * d / s);
        let t_sig = ((dt_dp * p_sig).powi(2) + (dt_dd * d_sig).powi(2)).sqrt();
        AxisLoop {
            axis: name.to_string(),
            lag_ms: Estimate { value: t, std_err: t_sig },
            kv_per_s: Estimate { value: 1e3 / t, std_err: 1e3 * t_sig / (t * t) },
        }
    };
    Ok((bracket, [axis(1.0, names[0]), axis(-1.0, names[1])]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_through_three_exact_points_is_exact() {
        let l = weighted_line(&[0.0, 1.0, 3.0], &[2.0, 1.5, 0.5], &[0.1, 0.1, 0.1]);
        assert!((l.a.value - 2.0).abs() < 1e-12);
        assert!((l.b.value + 0.5).abs() < 1e-12);
        assert!(l.birge < 1e-9);
        // Unit-free check of the slope's error: 1/√Sxx with w = 100,
        // x̄ = 4/3, Sxx = 100·(16/9 + 1/9 + 25/9) = 1400/3.
        assert!((l.b.std_err - (3.0f64 / 1400.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn the_written_controller_has_the_identified_loop_gain() {
        let base = TuneOptions::default();
        let o = tune_options_for(&base, 38.0).unwrap();
        let kp = o.current.unwrap().kp;
        assert!((base.params.closed_loop(kp).k_per_s - 38.0).abs() < 1e-9);
        // The paper's drive: 13.04 ms of velocity loop and a 10 ms period.
        assert!((velocity_lag_ms_of(&base.params) - 18.042).abs() < 1e-3);
        assert!(tune_options_for(&base, 1e12).is_err());
    }

    #[test]
    fn the_lags_come_back_from_their_own_radius_slope() {
        // T_A = 50 ms, T_B = 40 ms, τₑ = 5 ms, R = 100 mm.
        let (ta, tb, tau, r) = (50.0, 40.0, 5.0, 100.0);
        let d = ta - tb;
        let p = ta * ta + tb * tb - 2.0 * tau * (ta + tb) + d * d / 4.0;
        let slope = Estimate { value: -p / (4.0 * r * 1e3), std_err: 0.0 };
        let dt = Estimate { value: d, std_err: 0.0 };
        let (_, axes) = lags(r, &slope, &dt, tau, ["X", "Y"]).unwrap();
        assert!((axes[0].lag_ms.value - ta).abs() < 1e-9);
        assert!((axes[1].lag_ms.value - tb).abs() < 1e-9);
        assert!((axes[0].kv_per_s.value - 20.0).abs() < 1e-9);
        assert!((axes[1].kv_per_s.value - 25.0).abs() < 1e-9);
        // X lags 10 ms more than Y's 40 ms: raise X's Kv by 25 %.
        let m = match_lags(&axes, &dt);
        assert_eq!(m.axis, "X");
        assert!((m.raise_kv_percent.value - 25.0).abs() < 1e-9);
    }
}
