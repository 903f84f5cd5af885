//! The error values derived from the final fit in Renishaw's units and
//! signs (`docs/fit.md`, "Reported values and Renishaw's conventions").

mod estimate;

use ballbar_data::{Direction, Test};

pub(crate) use estimate::Estimate;

use crate::axis::{Axis, End, PerAxis};
use crate::iso::RunPoints;
use crate::kernels::min_max;
use crate::model::{Param, Shape, SpikeShape, Term};
use crate::report::{CyclicValues, ErrorValues};
use crate::solve::{Solution, Statistics};

/// The coefficient of `p` in `sol`, when fitted.
pub(crate) fn value(sol: &Solution, p: Param) -> Option<f64> {
    sol.params.iter().position(|q| *q == p).map(|i| sol.coef[i])
}

/// The mean of the values given: of both, or the one there is.
pub(crate) fn mean2(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(0.5 * (a + b)),
        (Some(v), None) | (None, Some(v)) => Some(v),
        (None, None) => None,
    }
}

/// The error values of the final fit `sol` (with its `stats`, whose
/// columns are the final design's) of the `runs`, whose samples lie at
/// `ranges` of the design, with the shape constants and the cyclic
/// pitches found: each value as an [`Estimate`], so that its standard
/// error comes from the same conversion.
pub(crate) fn error_values(
    test: &Test,
    sol: &Solution,
    stats: &Statistics,
    runs: &[RunPoints<'_>],
    ranges: &[std::ops::Range<usize>],
    shape: &Shape,
    pitches: PerAxis<Option<f64>>,
) -> ErrorValues<Estimate> {
    let k = sol.params.len();
    let at = |p: Param| sol.params.iter().position(|q| *q == p);
    let v = |p: Param| at(p).map(|i| Estimate::coefficient(sol.coef[i], i, k, stats.std_err[i]));
    // The final design's columns (the basis at every sample).
    let col = |p: Param| at(p).map(|j| &stats.columns[j]);
    let r_mm = test.test_radius_mm;
    let feed_mm_s = test.programmed_feed_mm_per_min / 60.0;
    let per_run = |f: &dyn Fn(Direction) -> Param| -> Vec<Estimate> {
        runs.iter().filter_map(|r| v(f(r.direction))).collect()
    };
    let shift =
        |f: &dyn Fn(Direction) -> Param| Some(v(f(Direction::Cw))?.sub(&v(f(Direction::Ccw))?));
    let global = Estimate::mean(&per_run(&|run| Param::Radius { run }));
    let mismatch = v(Param::Cos2).map(|c2| c2.scale(4.0));
    let cyclic = |axis: Axis, run: Direction| -> Option<CyclicValues<Estimate>> {
        let s = v(Param::Cyclic { axis, run, cos: false })?;
        let c = v(Param::Cyclic { axis, run, cos: true })?;
        let k = runs.iter().position(|r| r.direction == run)?;
        let (cs, cc) = (
            col(Param::Cyclic { axis, run, cos: false })?,
            col(Param::Cyclic { axis, run, cos: true })?,
        );
        let on = ranges.get(k)?.clone();
        let (cs, cc) = (&cs[on.clone()], &cc[on]);
        let contrib: Vec<f64> = cs.iter().zip(cc).map(|(a, b)| s.v * a + c.v * b).collect();
        let (lo, hi) = min_max(&contrib);
        // Near the estimate the peak-to-valley moves with its two extreme
        // samples (the first largest and the first least).
        let (ws, wc) = match extremes_of(&contrib, lo, hi) {
            Some((t, b)) => (cs[t] - cs[b], cc[t] - cc[b]),
            None => (0.0, 0.0),
        };
        Some(CyclicValues {
            amplitude_um: Estimate::hypot(&s, &c),
            phase_deg: Estimate::phase_deg(&s, &c),
            peak_to_valley_um: Estimate::moving_as(hi - lo, &[(ws, &s), (wc, &c)]),
        })
    };
    // A stick's unit is its value at the breakaway, which lies between
    // samples: its height is the largest value the samples reach.
    let spike = |axis: Axis, end: End| -> Option<Estimate> {
        let p = Param::Spike { axis, end };
        let h = v(p)?;
        Some(match shape.spike[axis] {
            SpikeShape::Decay { .. } => h,
            SpikeShape::Stick { .. } => h.scale(col(p)?.max_or_zero()),
        })
    };
    let fitted_cyclic = |axis: Axis| {
        at(Param::Cyclic { axis, run: Direction::Ccw, cos: false })
            .or(at(Param::Cyclic { axis, run: Direction::Cw, cos: false }))
            .is_some()
    };
    ErrorValues {
        centre_offset_a_um: Some(Estimate::mean(&per_run(&|run| Param::CentreA { run }))),
        centre_offset_b_um: Some(Estimate::mean(&per_run(&|run| Param::CentreB { run }))),
        offset_a_shift_um: shift(&|run| Param::CentreA { run }),
        offset_b_shift_um: shift(&|run| Param::CentreB { run }),
        radius_change_um: shift(&|run| Param::Radius { run }),
        // mean(s_A·R, s_B·R) = global and (s_A − s_B)·2R = mismatch.
        scale_error_a_ppm: mismatch
            .as_ref()
            .map(|m| global.add(&m.div(4.0)).div(r_mm * 1000.0).scale(1e6)),
        scale_error_b_ppm: mismatch
            .as_ref()
            .map(|m| global.sub(&m.div(4.0)).div(r_mm * 1000.0).scale(1e6)),
        global_scale_um: Some(global),
        scale_mismatch_um: mismatch,
        squareness_um_per_m: v(Param::Sin2).map(|s2| s2.scale(-2.0).div(r_mm / 1000.0)),
        straightness_a_um: v(Param::StraightA).map(|d| d.neg()),
        straightness_b_um: v(Param::StraightB).map(|d| d.neg()),
        servo_mismatch_ms: v(Param::DirSin2)
            .filter(|_| feed_mm_s > 0.0)
            .map(|m2| m2.scale(2.0).div(feed_mm_s)),
        sin_4_theta_um: v(Param::Sin4),
        backlash_a_pos_um: v(Param::Backlash { axis: Axis::A, end: End::Plus }),
        backlash_a_neg_um: v(Param::Backlash { axis: Axis::A, end: End::Minus }),
        backlash_b_pos_um: v(Param::Backlash { axis: Axis::B, end: End::Plus }),
        backlash_b_neg_um: v(Param::Backlash { axis: Axis::B, end: End::Minus }),
        lateral_play_a_um: v(Param::LateralPlay { axis: Axis::A }),
        lateral_play_b_um: v(Param::LateralPlay { axis: Axis::B }),
        reversal_spikes_a_pos_um: spike(Axis::A, End::Plus),
        reversal_spikes_a_neg_um: spike(Axis::A, End::Minus),
        reversal_spikes_b_pos_um: spike(Axis::B, End::Plus),
        reversal_spikes_b_neg_um: spike(Axis::B, End::Minus),
        cyclic_pitch_a_mm: pitches[Axis::A].filter(|_| fitted_cyclic(Axis::A)).map(Estimate::found),
        cyclic_pitch_b_mm: pitches[Axis::B].filter(|_| fitted_cyclic(Axis::B)).map(Estimate::found),
        cyclic_a_fwd: cyclic(Axis::A, Direction::Ccw),
        cyclic_a_rev: cyclic(Axis::A, Direction::Cw),
        cyclic_b_fwd: cyclic(Axis::B, Direction::Ccw),
        cyclic_b_rev: cyclic(Axis::B, Direction::Cw),
        drift_um_per_min: v(Param::Drift),
        // Made from the reported values, once they are withheld where
        // they must be: `positional_tolerance`.
        positional_tolerance_um: None,
    }
}

/// Renishaw's positional tolerance (`AF_POSITIONAL_TOLERANCE`), µm: what
/// the fitted errors add up to over the test's diameter D = 2R (in m), each
/// at its worst, `D·(|s_A| + |s_B| + |α|) + max(|b_A+|, |b_A−|) +
/// max(|b_B+|, |b_B−|) + |δ_A| + |δ_B|` (`docs/fit.md`); none unless every one
/// of them is reported. Its σ is the delta method's at the estimate (the
/// sign of each value, the larger backlash half).
pub(crate) fn positional_tolerance(e: &ErrorValues<Estimate>, radius_mm: f64) -> Option<Estimate> {
    let abs =
        |x: &Option<Estimate>| x.as_ref().map(|x| if x.v < 0.0 { x.neg() } else { x.clone() });
    let larger = |a: &Option<Estimate>, b: &Option<Estimate>| {
        let (a, b) = (abs(a)?, abs(b)?);
        Some(if a.v >= b.v { a } else { b })
    };
    let diameter_m = 2.0 * radius_mm / 1000.0;
    let sum_um_per_m = abs(&e.scale_error_a_ppm)?
        .add(&abs(&e.scale_error_b_ppm)?)
        .add(&abs(&e.squareness_um_per_m)?);
    Some(
        sum_um_per_m
            .scale(diameter_m)
            .add(&larger(&e.backlash_a_pos_um, &e.backlash_a_neg_um)?)
            .add(&larger(&e.backlash_b_pos_um, &e.backlash_b_neg_um)?)
            .add(&abs(&e.straightness_a_um)?)
            .add(&abs(&e.straightness_b_um)?),
    )
}

/// Leaves out the values of terms fitted but not reported: set-up terms
/// flagged as trading with each other (fitted, so that they absorb the
/// set-up: the centre's offsets and shifts, the radius's scale and change),
/// and the terms the recipe withholds (a partial arc's straightness).
pub(crate) fn withhold_flagged<T>(errors: &mut ErrorValues<T>, flagged: &[(Term, String)]) {
    // The positional tolerance sums the scale errors and bows: it goes
    // with any of them, whenever it was made.
    if flagged
        .iter()
        .any(|(t, _)| matches!(t, Term::Radius | Term::StraightnessA | Term::StraightnessB))
    {
        errors.positional_tolerance_um = None;
    }
    if flagged.iter().any(|(t, _)| *t == Term::StraightnessA) {
        errors.straightness_a_um = None;
    }
    if flagged.iter().any(|(t, _)| *t == Term::StraightnessB) {
        errors.straightness_b_um = None;
    }
    if flagged.iter().any(|(t, _)| *t == Term::Centre) {
        errors.centre_offset_a_um = None;
        errors.centre_offset_b_um = None;
        errors.offset_a_shift_um = None;
        errors.offset_b_shift_um = None;
    }
    if flagged.iter().any(|(t, _)| *t == Term::Radius) {
        errors.global_scale_um = None;
        errors.radius_change_um = None;
        errors.scale_error_a_ppm = None;
        errors.scale_error_b_ppm = None;
    }
}

/// The indices of the first largest and the first least of `v` by
/// `total_cmp` (none when empty).
fn extremes(v: &[f64]) -> Option<(usize, usize)> {
    use std::cmp::Ordering::{Greater, Less};
    let first = v.first()?;
    let (mut top, mut bottom) = ((0, first), (0, first));
    for (j, x) in v.iter().enumerate().skip(1) {
        if x.total_cmp(top.1) == Greater {
            top = (j, x);
        }
        if x.total_cmp(bottom.1) == Less {
            bottom = (j, x);
        }
    }
    Some((top.0, bottom.0))
}

/// [`extremes`] of `v`, whose least and largest by `min_max` are `lo` and
/// `hi`: the first index holding each, found by their bits, where every
/// value is finite (a NaN, which `min_max` passes over, or an infinity
/// would leave the sum not finite) and neither extreme is zero (±0 are
/// equal, but apart in `total_cmp`'s order); else `extremes` itself.
fn extremes_of(v: &[f64], lo: f64, hi: f64) -> Option<(usize, usize)> {
    if lo == 0.0 || hi == 0.0 || !crate::kernels::sum(v).is_finite() {
        return extremes(v);
    }
    let first = |m: f64| v.iter().position(|x| x.to_bits() == m.to_bits());
    Some((first(hi)?, first(lo)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_extremes_are_the_first_of_equals_by_total_order() {
        let v = [0.0, -0.0, 2.0, -1.0, 2.0, -1.0, 0.5];
        assert_eq!(extremes(&v), Some((2, 3)));
        assert_eq!(extremes(&[0.0, -0.0]), Some((0, 1)));
        assert_eq!(extremes(&[]), None);
        // From the least and largest as `extremes` finds them, with signed
        // zeros, infinities and NaN among the values.
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        for n in 1..400 {
            let v: Vec<f64> = (0..n % 61 + 1)
                .map(|_| {
                    seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                    let pick = (seed >> 33) as usize % (if n % 4 == 0 { 10 } else { 7 });
                    [-2.0, -1.5, -0.0, 0.0, 0.25, 1.5, 3.0, f64::NAN, f64::INFINITY, -f64::NAN]
                        [pick]
                        * if n % 3 == 0 { 1.0 } else { -1.0 }
                })
                .collect();
            let (lo, hi) = crate::kernels::min_max(&v);
            assert_eq!(extremes_of(&v, lo, hi), extremes(&v), "{v:?}");
        }
    }

    #[test]
    fn the_mean_of_two_values_is_of_those_there_are() {
        assert_eq!(mean2(Some(1.0), Some(2.5)), Some(1.75));
        assert_eq!(mean2(Some(-3.0), None), Some(-3.0));
        assert_eq!(mean2(None, Some(4.0)), Some(4.0));
        assert_eq!(mean2(None, None), None);
    }

    #[test]
    fn traded_set_up_terms_withhold_only_the_values_resting_on_them() {
        let all = ErrorValues {
            centre_offset_a_um: Some(1.0),
            centre_offset_b_um: Some(2.0),
            offset_a_shift_um: Some(3.0),
            offset_b_shift_um: Some(4.0),
            radius_change_um: Some(5.0),
            global_scale_um: Some(6.0),
            scale_mismatch_um: Some(7.0),
            scale_error_a_ppm: Some(8.0),
            scale_error_b_ppm: Some(9.0),
            squareness_um_per_m: Some(10.0),
            straightness_a_um: Some(11.0),
            straightness_b_um: Some(12.0),
            positional_tolerance_um: Some(13.0),
            ..ErrorValues::default()
        };
        let why = || "trades".to_string();
        let mut e = all.clone();
        withhold_flagged(&mut e, &[]);
        assert_eq!(e, all);

        let mut e = all.clone();
        withhold_flagged(&mut e, &[(Term::Centre, why())]);
        let centre_withheld = ErrorValues {
            centre_offset_a_um: None,
            centre_offset_b_um: None,
            offset_a_shift_um: None,
            offset_b_shift_um: None,
            ..all.clone()
        };
        assert_eq!(e, centre_withheld);

        let mut e = all.clone();
        withhold_flagged(&mut e, &[(Term::Radius, why()), (Term::Centre, why())]);
        let both_withheld = ErrorValues {
            radius_change_um: None,
            global_scale_um: None,
            scale_error_a_ppm: None,
            scale_error_b_ppm: None,
            positional_tolerance_um: None,
            ..centre_withheld
        };
        // The scale mismatch (cos 2θ) and squareness do not rest on them.
        assert_eq!(e, both_withheld);
        assert_eq!(e.scale_mismatch_um, Some(7.0));

        // A withheld bow takes out its own value only.
        let mut e = all.clone();
        withhold_flagged(&mut e, &[(Term::StraightnessB, why())]);
        assert_eq!(
            e,
            ErrorValues { straightness_b_um: None, positional_tolerance_um: None, ..all.clone() }
        );
    }

    #[test]
    fn the_positional_tolerance_sums_each_error_at_its_worst() {
        // Coefficients 0..8 with σ 0.1·(i + 1), uncorrelated.
        let k = 9;
        let c = |i: usize, v: f64| Some(Estimate::coefficient(v, i, k, 0.1 * (i + 1) as f64));
        let mut e = ErrorValues {
            scale_error_a_ppm: c(0, -30.0),
            scale_error_b_ppm: c(1, 20.0),
            squareness_um_per_m: c(2, -40.0),
            // An overshoot (negative) half is an error of its size.
            backlash_a_pos_um: c(3, 1.0),
            backlash_a_neg_um: c(4, -2.5),
            backlash_b_pos_um: c(5, 3.0),
            backlash_b_neg_um: c(6, 0.5),
            straightness_a_um: c(7, -3.0),
            straightness_b_um: c(8, 2.0),
            ..ErrorValues::<f64>::default().map(|_| None::<Estimate>)
        };
        // R = 100 mm, D = 0.2 m: 0.2·90 = 18, then 2.5 + 3 + 3 + 2.
        let p = positional_tolerance(&e, 100.0).unwrap();
        assert!((p.v - 28.5).abs() < 1e-12, "{}", p.v);
        // σ² = Σ (∂P/∂cᵢ · σᵢ)²: 0.2 on the three per-metre values, 1 on
        // the larger halves (coefficients 4 and 5) and the bows.
        let identity: Vec<f64> =
            (0..k * k).map(|i| if i % (k + 1) == 0 { 1.0 } else { 0.0 }).collect();
        let want =
            [(0.2, 0.1), (0.2, 0.2), (0.2, 0.3), (1.0, 0.5), (1.0, 0.6), (1.0, 0.8), (1.0, 0.9)]
                .iter()
                .map(|(w, s): &(f64, f64)| (w * s).powi(2))
                .sum::<f64>()
                .sqrt();
        assert!((p.std_err(&identity).unwrap() - want).abs() < 1e-12);
        // Any value not reported: none.
        e.backlash_b_neg_um = None;
        assert!(positional_tolerance(&e, 100.0).is_none());
    }
}
