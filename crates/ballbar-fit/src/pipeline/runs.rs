//! A test's runs as the fit reads them: each run's samples in its data
//! arc, checked against the limits, with cos θ and sin θ made once, and the
//! design's samples of all runs in order.

use std::borrow::Cow;
use std::ops::Range;

use ballbar_data::Test;

use crate::error::FitError;
use crate::iso::RunPoints;
use crate::model::Sample;

/// The most samples a run may have: memory grows linearly, about 200 bytes
/// a sample, so ten million per run is a few gigabytes.
pub(crate) const MAX_SAMPLES_PER_RUN: usize = 10_000_000;

/// The fewest samples a run needs for its ISO circle.
pub(crate) const MIN_CIRCLE_SAMPLES: usize = 5;

/// The least angle a run's samples must span for its ISO circle, degrees.
pub(crate) const MIN_CIRCLE_SPAN_DEG: f64 = 1.0;

/// The fewest samples per run for the error terms beyond the set-up: fewer
/// fit the radius and centre only.
pub(crate) const MIN_FIT_SAMPLES: usize = 16;

/// Each run of the test with samples in its data arc, and the readings of
/// all runs in the design's order (µm), which the runs' readings borrow:
/// the design's data vector is the only copy of them.
///
/// # Errors
/// [`FitError::TooManySamples`], [`FitError::TooFewForCircle`] or
/// [`FitError::CollapsedArc`] for a run beyond the limits above, and
/// [`FitError::NoData`] when no run has a sample in the arc.
pub(crate) fn run_points<'y>(
    test: &Test,
    readings_um: &'y mut Vec<f64>,
) -> Result<(Vec<RunPoints<'y>>, &'y [f64]), FitError> {
    let arc = test.arc();
    readings_um.clear();
    // Exact: each run's readings are appended whole or the call fails, so
    // the vector is never reallocated (a run over the limit is refused
    // below, before anything is reserved for it).
    readings_um.reserve_exact(
        test.runs.iter().map(|r| r.arc_len()).filter(|&n| n <= MAX_SAMPLES_PER_RUN).sum::<usize>(),
    );
    // Each run's range of the readings, which it borrows once all are in.
    let (mut runs, mut ranges) = (Vec::new(), Vec::new());
    for run in &test.runs {
        // Before the samples are made, which would cost the memory refused.
        if run.arc_len() > MAX_SAMPLES_PER_RUN {
            return Err(FitError::TooManySamples {
                direction: run.direction(),
                samples: run.arc_len(),
                limit: MAX_SAMPLES_PER_RUN,
            });
        }
        let s = run.data_arc(arc);
        if s.is_empty() {
            continue;
        }
        if s.len() < MIN_CIRCLE_SAMPLES {
            return Err(FitError::TooFewForCircle {
                direction: run.direction(),
                samples: s.len(),
                needed: MIN_CIRCLE_SAMPLES,
            });
        }
        let (lo, hi) = s
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), x| (lo.min(x.angle_deg), hi.max(x.angle_deg)));
        if (hi - lo).is_nan() || hi - lo < MIN_CIRCLE_SPAN_DEG {
            return Err(FitError::CollapsedArc {
                direction: run.direction(),
                span_deg: (hi - lo).max(0.0),
                needed_deg: MIN_CIRCLE_SPAN_DEG,
            });
        }
        let theta: Vec<f64> = s.iter().map(|x| x.angle_deg.to_radians()).collect();
        // cos θ made in place of θ, sin θ in place of ones (1·x is x): no
        // zeroed buffers; angles beyond the fast reduction take the slice form.
        let mut cos = theta.clone();
        let mut sin = vec![1.0; theta.len()];
        if !crate::kernels::times_sin_cos(&mut cos, &mut sin) {
            crate::kernels::sin_cos_slice(&theta, &mut sin, &mut cos);
        }
        ranges.push(readings_um.len()..readings_um.len() + s.len());
        readings_um.extend(s.iter().map(|x| x.deviation_um));
        runs.push(RunPoints {
            direction: run.direction(),
            theta,
            cos,
            sin,
            dev_um: Cow::Borrowed(&[]),
            rate_hz: run.sample_rate_hz(),
        });
    }
    if runs.is_empty() {
        return Err(FitError::NoData);
    }
    let all: &'y [f64] = readings_um;
    for (run, at) in runs.iter_mut().zip(ranges) {
        run.dev_um = Cow::Borrowed(&all[at]);
    }
    Ok((runs, all))
}

/// The design's samples of all runs in order, made as they are read: the
/// plan keeps them, and a test checked against a plan is compared sample
/// by sample without a copy.
pub(super) fn samples_of<'r>(runs: &'r [RunPoints<'_>]) -> impl Iterator<Item = Sample> + 'r {
    runs.iter().flat_map(|r| {
        let n = r.theta.len();
        // Minutes from the run's middle sample: one division per sample.
        let per = r.rate_hz.filter(|v| *v > 0.0).map_or(n as f64, |hz| hz * 60.0);
        let mid = 0.5 * (n - 1) as f64;
        let d = r.direction.sign();
        r.theta.iter().zip(&r.sin).zip(&r.cos).enumerate().map(move |(i, ((&th, &sn), &cs))| {
            Sample::with_sin_cos(th, (sn, cs), d, (i as f64 - mid) / per)
        })
    })
}

/// Each run's samples in the design: consecutive, in the runs' order.
pub(super) fn ranges_of(runs: &[RunPoints<'_>]) -> Vec<Range<usize>> {
    let mut lo = 0;
    runs.iter()
        .map(|r| {
            lo += r.theta.len();
            lo - r.theta.len()..lo
        })
        .collect()
}
