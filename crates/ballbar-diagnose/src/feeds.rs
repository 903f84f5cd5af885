//! Tests of one machine, plane and radius at two or more feeds: which
//! fitted terms stay the same at every feed (geometric: compensate them)
//! and which change with it (the drive's: tune them), `docs/identification.md`
//! ("Across feeds").

use ballbar_data::Test;
use ballbar_fit::{Analysis, ErrorValues};
use serde::Serialize;

use crate::identify::{
    Estimate, IdentifyError, SAME_FEED, check_set, weighted_line, weighted_mean,
};

/// A change over the feeds smaller than this radial size, µm, is not called
/// feed-dependent however small its standard error: tests repeat to about
/// this (`docs/identification.md`).
pub const REPEATABILITY_UM: f64 = 0.3;

/// A change is feed-dependent when it exceeds this many standard errors
/// (and [`REPEATABILITY_UM`]).
pub const SIGNIFICANCE: f64 = 3.0;

/// What a term is regressed on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Regressor {
    /// The feed v.
    Feed,
    /// v²: a lagging axis's amplitude, and so the mean radius and the
    /// scales, change with v² (`docs/identification.md`).
    FeedSquared,
}

/// How a term behaves over the feeds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TermKind {
    /// The same at every feed, within its errors and the repeatability.
    Geometric,
    /// Changes steadily with the feed (a line in v or v²) by more than
    /// both.
    FeedDependent,
    /// Changes between the tests by more than the repeatability, but not
    /// along a line in the feed: the tests do not repeat (a fit that trades
    /// this term with another, or a machine that changed between them).
    Unsettled,
}

/// One term over the feeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FeedTerm {
    /// The `ErrorValues` member (and its unit): `squareness_um_per_m`, …
    pub term: &'static str,
    /// Its value in each test, in the order given.
    pub values: Vec<Estimate>,
    /// What the line is fitted against.
    pub against: Regressor,
    /// The weighted line's value at no feed: the geometric part of a
    /// feed-dependent term (an extrapolation; for spikes it is not a static
    /// value).
    pub at_no_feed: Estimate,
    /// The value at the highest feed less that at the lowest.
    pub change: Estimate,
    /// The weighted mean over the tests: the value of a geometric term.
    pub mean: Estimate,
    /// `√(χ²/(n − 1))` of the values about their mean.
    pub birge_ratio: f64,
    /// Geometric or feed-dependent.
    pub kind: TermKind,
}

/// The servo mismatch over the feeds: a lag difference is the same time at
/// every feed, while its ellipse grows with the feed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LagAcrossFeeds {
    /// Δt in each test, ms.
    pub values_ms: Vec<Estimate>,
    /// Their weighted mean, ms.
    pub mean_ms: Estimate,
    /// `√(χ²/(n − 1))` about the mean.
    pub birge_ratio: f64,
    /// The ellipse's half-axis difference at each feed, `v·Δt/2`, µm.
    pub ellipse_um: Vec<f64>,
    /// False when Δt itself changes with the feed by more than
    /// [`SIGNIFICANCE`] standard errors: not a plain lag difference.
    pub constant: bool,
}

/// The terms of a set of tests at several feeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FeedSeparation {
    /// The machine named by the tests.
    pub machine: String,
    /// The plane.
    pub plane: &'static str,
    /// The test radius, mm.
    pub radius_mm: f64,
    /// Each test's programmed feed, mm/min, in the order given.
    pub feeds_mm_per_min: Vec<f64>,
    /// Every term every test identifies, in `ErrorValues` order.
    pub terms: Vec<FeedTerm>,
    /// Terms some tests identify and others do not: not compared.
    pub not_in_every_test: Vec<&'static str>,
    /// The servo mismatch, when every test identifies it.
    pub servo_mismatch: Option<LagAcrossFeeds>,
}

type Member = fn(&ErrorValues) -> Option<f64>;

/// How big 1 of a term's unit is as a radial deviation at radius R (mm), µm.
type RadialSize = fn(f64) -> f64;

/// The terms compared, each with its radial size for the repeatability
/// floor.
const TERMS: &[(&str, Member, Regressor, RadialSize)] = &[
    ("global_scale_um", |e| e.global_scale_um, Regressor::FeedSquared, um),
    ("scale_mismatch_um", |e| e.scale_mismatch_um, Regressor::FeedSquared, um),
    ("scale_error_a_ppm", |e| e.scale_error_a_ppm, Regressor::FeedSquared, ppm),
    ("scale_error_b_ppm", |e| e.scale_error_b_ppm, Regressor::FeedSquared, ppm),
    ("squareness_um_per_m", |e| e.squareness_um_per_m, Regressor::Feed, um_per_m),
    ("straightness_a_um", |e| e.straightness_a_um, Regressor::Feed, um),
    ("straightness_b_um", |e| e.straightness_b_um, Regressor::Feed, um),
    ("sin_4_theta_um", |e| e.sin_4_theta_um, Regressor::Feed, um),
    ("backlash_a_pos_um", |e| e.backlash_a_pos_um, Regressor::Feed, um),
    ("backlash_a_neg_um", |e| e.backlash_a_neg_um, Regressor::Feed, um),
    ("backlash_b_pos_um", |e| e.backlash_b_pos_um, Regressor::Feed, um),
    ("backlash_b_neg_um", |e| e.backlash_b_neg_um, Regressor::Feed, um),
    ("lateral_play_a_um", |e| e.lateral_play_a_um, Regressor::Feed, um),
    ("lateral_play_b_um", |e| e.lateral_play_b_um, Regressor::Feed, um),
    ("reversal_spikes_a_pos_um", |e| e.reversal_spikes_a_pos_um, Regressor::Feed, um),
    ("reversal_spikes_a_neg_um", |e| e.reversal_spikes_a_neg_um, Regressor::Feed, um),
    ("reversal_spikes_b_pos_um", |e| e.reversal_spikes_b_pos_um, Regressor::Feed, um),
    ("reversal_spikes_b_neg_um", |e| e.reversal_spikes_b_neg_um, Regressor::Feed, um),
];

fn um(_radius_mm: f64) -> f64 {
    1.0
}

/// A squareness α bends the circle by `R·α/2` at 45°.
fn um_per_m(radius_mm: f64) -> f64 {
    radius_mm * 1e-3 / 2.0
}

/// A scale error s moves the axis's end by `R·s`.
fn ppm(radius_mm: f64) -> f64 {
    radius_mm * 1e-3
}

/// Compares every term over the feeds of tests of one machine, plane and
/// radius.
///
/// # Errors
/// [`IdentifyError`]: an empty or mixed set, or tests all at one feed.
pub fn separate_feeds(tests: &[(&Test, &Analysis)]) -> Result<FeedSeparation, IdentifyError> {
    check_set(tests)?;
    let first = tests[0].0;
    let feeds: Vec<f64> = tests.iter().map(|(t, _)| t.programmed_feed_mm_per_min).collect();
    let f0 = feeds[0];
    if feeds.iter().all(|f| (f - f0).abs() <= SAME_FEED * f0) {
        let dt = first_servo_mismatch(tests);
        return Err(IdentifyError::OneFeed { feed_mm_per_min: f0, servo_mismatch_ms: dt });
    }
    let radius_mm = first.test_radius_mm;
    let mut terms = Vec::new();
    let mut not_in_every_test = Vec::new();
    for &(name, member, against, unit_um) in TERMS {
        match values_of(tests, member) {
            Some(values) => {
                let floor = REPEATABILITY_UM / unit_um(radius_mm);
                terms.push(term(name, values, &feeds, against, floor));
            }
            None if tests.iter().any(|(_, a)| member(&a.fit.errors).is_some()) => {
                not_in_every_test.push(name);
            }
            None => {}
        }
    }
    let servo_mismatch = values_of(tests, |e| e.servo_mismatch_ms).map(|v| lag(v, &feeds));
    Ok(FeedSeparation {
        machine: first.machine.clone(),
        plane: first.plane.test_plane.as_str(),
        radius_mm,
        feeds_mm_per_min: feeds,
        terms,
        not_in_every_test,
        servo_mismatch,
    })
}

fn first_servo_mismatch(tests: &[(&Test, &Analysis)]) -> f64 {
    tests.iter().find_map(|(_, a)| a.fit.errors.servo_mismatch_ms).unwrap_or(0.0)
}

/// Each test's value with its standard error, if every test has one.
fn values_of(tests: &[(&Test, &Analysis)], member: Member) -> Option<Vec<Estimate>> {
    tests
        .iter()
        .map(|(_, a)| {
            let value = member(&a.fit.errors)?;
            let std_err = member(&a.fit.errors_std_err).unwrap_or(0.0);
            Some(Estimate { value, std_err })
        })
        .collect()
}

fn split(values: &[Estimate]) -> (Vec<f64>, Vec<f64>) {
    values.iter().map(|e| (e.value, e.std_err)).unzip()
}

fn regressor(feeds: &[f64], against: Regressor) -> Vec<f64> {
    // v in m/min keeps v² of a few units, so the sums stay well scaled.
    let v = feeds.iter().map(|f| f * 1e-3);
    match against {
        Regressor::Feed => v.collect(),
        Regressor::FeedSquared => v.map(|v| v * v).collect(),
    }
}

fn term(
    name: &'static str,
    values: Vec<Estimate>,
    feeds: &[f64],
    against: Regressor,
    floor: f64,
) -> FeedTerm {
    let (y, sigma) = split(&values);
    let line = weighted_line(&regressor(feeds, against), &y, &sigma);
    let (mean, birge_ratio) = weighted_mean(&y, &sigma);
    let mut order: Vec<usize> = (0..y.len()).collect();
    order.sort_by(|&i, &j| feeds[i].total_cmp(&feeds[j]));
    let (lo, hi) = (order[0], order[order.len() - 1]);
    let change = Estimate { value: y[hi] - y[lo], std_err: sigma[hi].hypot(sigma[lo]) };
    let spread = y.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v))
        - y.iter().fold(f64::INFINITY, |m, &v| m.min(v));
    // Steady: no step from one feed to the next goes against the change by
    // more than half the repeatability or its errors.
    let steady = order.windows(2).all(|w| {
        let step = (y[w[1]] - y[w[0]]) * change.value.signum();
        step >= -(floor / 2.0).max(SIGNIFICANCE * sigma[w[0]].hypot(sigma[w[1]]))
    });
    let kind = if spread <= floor || birge_ratio <= SIGNIFICANCE {
        TermKind::Geometric
    } else if steady
        && change.value.abs() > floor
        && change.value.abs() > SIGNIFICANCE * change.std_err
    {
        TermKind::FeedDependent
    } else {
        TermKind::Unsettled
    };
    FeedTerm { term: name, values, against, at_no_feed: line.a, change, mean, birge_ratio, kind }
}

fn lag(values_ms: Vec<Estimate>, feeds: &[f64]) -> LagAcrossFeeds {
    let (y, sigma) = split(&values_ms);
    let (mean_ms, birge_ratio) = weighted_mean(&y, &sigma);
    // v (mm/s) · Δt (ms) / 2 is µm.
    let ellipse = |f: f64, dt_ms: f64| f / 60.0 * dt_ms / 2.0;
    let ellipse_um: Vec<f64> = feeds.iter().map(|&f| ellipse(f, mean_ms.value)).collect();
    // One Δt for all: within its errors, or within the repeatability as the
    // ellipse each test would have drawn.
    let constant = birge_ratio <= SIGNIFICANCE
        || feeds
            .iter()
            .zip(&y)
            .all(|(&f, &dt)| ellipse(f, dt - mean_ms.value).abs() <= REPEATABILITY_UM);
    LagAcrossFeeds { values_ms, mean_ms, birge_ratio, ellipse_um, constant }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn est(values: &[f64]) -> Vec<Estimate> {
        values.iter().map(|&value| Estimate { value, std_err: 0.02 }).collect()
    }

    #[test]
    fn a_term_that_grows_with_the_feed_is_told_from_one_that_does_not() {
        let feeds = [500.0, 1000.0, 2000.0];
        // 1 µm per 1000 mm/min from 0.5 µm at no feed.
        let spike = term("s", est(&[1.0, 1.5, 2.5]), &feeds, Regressor::Feed, 0.3);
        assert_eq!(spike.kind, TermKind::FeedDependent);
        assert!((spike.at_no_feed.value - 0.5).abs() < 1e-12);
        assert!((spike.change.value - 1.5).abs() < 1e-12);
        // 0.1 µm over the feeds: many standard errors, but under the floor.
        let backlash = term("b", est(&[2.0, 2.05, 2.1]), &feeds, Regressor::Feed, 0.3);
        assert_eq!(backlash.kind, TermKind::Geometric);
        assert!((backlash.mean.value - 2.05).abs() < 0.01);
        // Up and down by 3 µm: neither the same nor a line.
        let jumpy = term("j", est(&[1.0, 4.0, 1.2]), &feeds, Regressor::Feed, 0.3);
        assert_eq!(jumpy.kind, TermKind::Unsettled);
    }

    #[test]
    fn the_radius_falls_with_the_square_of_the_feed() {
        let feeds = [1000.0, 2000.0, 3000.0];
        // r₀ = −1 − 0.5·v² (v in m/min).
        let r0: Vec<f64> = feeds.iter().map(|f| -1.0 - 0.5 * (f * 1e-3f64).powi(2)).collect();
        let t = term("g", est(&r0), &feeds, Regressor::FeedSquared, 0.3);
        assert_eq!(t.kind, TermKind::FeedDependent);
        assert!((t.at_no_feed.value + 1.0).abs() < 1e-9);
        assert!((t.change.value + 4.0).abs() < 1e-9);
        assert!(t.birge_ratio > 10.0);
    }

    #[test]
    fn a_lag_difference_is_the_same_time_at_every_feed() {
        let l = lag(est(&[0.5, 0.51, 0.49]), &[600.0, 1200.0, 2400.0]);
        assert!(l.constant);
        assert!((l.mean_ms.value - 0.5).abs() < 0.01);
        // 2400 mm/min = 40 mm/s; 40 mm/s · 0.5 ms / 2 = 10 µm.
        assert!((l.ellipse_um[2] - 40.0 * l.mean_ms.value / 2.0).abs() < 1e-9);
        assert!(!lag(est(&[0.2, 0.5, 1.1]), &[600.0, 1200.0, 2400.0]).constant);
    }
}
