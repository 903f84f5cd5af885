//! Our results under Renishaw's feature names, each in the `DT` unit that
//! Renishaw writes in that block (their comparison with stored values is
//! `compare.rs`).

use std::borrow::Cow;

use ballbar_data::{Direction, Test, Unit};
use serde::{Deserialize, Serialize};

use crate::iso::{self, IsoEvaluation, RunPoints};
use crate::report::{Analysis, CyclicValues, ErrorValues};

/// One result under a Renishaw feature name. The names are Renishaw's
/// own, so they are borrowed (a test's hundred and more features would
/// otherwise allocate five strings each); those made from a term's name
/// are owned.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RenishawFeature {
    /// Block: `BALLBAR_RUN`, `ISO230_4`, `ANSI_B_5_54`, `ANSI_B_5_57`, `RENISHAW_DIAGNOSTICS`.
    pub analysis: Cow<'static, str>,
    /// Block version (`1996`, `2005`, `2.0`), `None` where there is none.
    pub version: Option<Cow<'static, str>>,
    /// `CCW` / `CW` for per-run features, else `None`.
    pub run: Option<Cow<'static, str>>,
    /// Feature name, e.g. `AF_CIRCULAR_DEVIATION_CCW`.
    pub feature: Cow<'static, str>,
    /// The `DT` unit code.
    pub dt: Cow<'static, str>,
    /// The value, in `dt`.
    pub value: f64,
}

struct Out(Vec<RenishawFeature>);

/// A per-run feature's name: the stem and the run's direction (`_CCW`,
/// `_CW`), as Renishaw spells them.
macro_rules! per_run {
    ($d:expr, $stem:literal) => {
        match $d {
            Direction::Ccw => concat!($stem, "_CCW"),
            Direction::Cw => concat!($stem, "_CW"),
        }
    };
}

impl Out {
    fn push(
        &mut self,
        analysis: &'static str,
        version: Option<&'static str>,
        run: Option<Direction>,
        feature: impl Into<Cow<'static, str>>,
        unit: Unit,
        value: Option<f64>,
    ) {
        if let Some(value) = value.filter(|v| v.is_finite()) {
            self.0.push(RenishawFeature {
                analysis: Cow::Borrowed(analysis),
                version: version.map(Cow::Borrowed),
                run: run.map(|d| Cow::Borrowed(d.as_str())),
                feature: feature.into(),
                dt: unit
                    .known_code()
                    .map_or_else(|| Cow::Owned(unit.code().to_string()), Cow::Borrowed),
                value,
            });
        }
    }
}

/// Our results under Renishaw's feature names, for every test.
pub fn renishaw_features(test: &Test, a: &Analysis) -> Vec<RenishawFeature> {
    let mut o = Out(Vec::new());
    let iso = &a.iso230_4;
    for r in &iso.runs {
        let d = Some(r.direction);
        o.push(
            "BALLBAR_RUN",
            None,
            d,
            "AF_CENTRE_OFFSET_A",
            Unit::LengthMm,
            Some(r.circle.centre_a_um / 1000.0),
        );
        o.push(
            "BALLBAR_RUN",
            None,
            d,
            "AF_CENTRE_OFFSET_B",
            Unit::LengthMm,
            Some(r.circle.centre_b_um / 1000.0),
        );
        o.push("BALLBAR_RUN", None, d, "AF_BEST_RADIUS", Unit::LengthMm, Some(r.circle.radius_mm));
        o.push(
            "BALLBAR_RUN",
            None,
            d,
            "AF_CIRCULARITY",
            Unit::LengthMm,
            Some(r.circular_deviation_um / 1000.0),
        );
        o.push(
            "BALLBAR_RUN",
            None,
            d,
            "AF_CALCULATED_FEEDRATE",
            Unit::Feedrate,
            r.calculated_feed_mm_per_min,
        );
    }
    // Per-direction blocks: ISO 230-4 1996 and 2005, ANSI B5.54-2005, B5.57.
    for (block, version) in [
        ("ISO230_4", Some("1996")),
        ("ISO230_4", Some("2005")),
        ("ANSI_B_5_54", Some("2005")),
        ("ANSI_B_5_57", None),
    ] {
        for r in &iso.runs {
            let d = r.direction;
            let um = Unit::LengthUm;
            o.push(
                block,
                version,
                None,
                per_run!(d, "AF_CIRCULAR_DEVIATION"),
                um.clone(),
                Some(r.circular_deviation_um),
            );
            o.push(
                block,
                version,
                None,
                per_run!(d, "AF_MAX_CIRCULAR_DEVIATION"),
                um.clone(),
                Some(r.circular.max_um),
            );
            o.push(
                block,
                version,
                None,
                per_run!(d, "AF_MIN_CIRCULAR_DEVIATION"),
                um.clone(),
                Some(r.circular.min_um),
            );
            o.push(
                block,
                version,
                None,
                per_run!(d, "AF_MAX_CIRCULAR_DEVIATION_LOCATION"),
                Unit::Angle,
                Some(r.circular.max_location_deg),
            );
            o.push(
                block,
                version,
                None,
                per_run!(d, "AF_MIN_CIRCULAR_DEVIATION_LOCATION"),
                Unit::Angle,
                Some(r.circular.min_location_deg),
            );
            // Deviations from the nominal radius: ISO 230-4 as Ballbar 5
            // writes it; ASME B5.54-2005 and B5.57 with their range too, as
            // Ballbar 20 writes them.
            let asme_radial =
                block == "ANSI_B_5_57" || (block, version) == ("ANSI_B_5_54", Some("2005"));
            if block == "ISO230_4" || asme_radial {
                let rad = &r.radial;
                for (name, unit, v) in [
                    (per_run!(d, "AF_MAX_RADIAL_DEVIATION"), um.clone(), rad.max_um),
                    (per_run!(d, "AF_MIN_RADIAL_DEVIATION"), um.clone(), rad.min_um),
                    (
                        per_run!(d, "AF_MAX_RADIAL_DEVIATION_LOCATION"),
                        Unit::Angle,
                        rad.max_location_deg,
                    ),
                    (
                        per_run!(d, "AF_MIN_RADIAL_DEVIATION_LOCATION"),
                        Unit::Angle,
                        rad.min_location_deg,
                    ),
                ] {
                    o.push(block, version, None, name, unit, Some(v));
                }
            }
            if asme_radial {
                let name = per_run!(d, "AF_RADIAL_DEVIATION");
                o.push(block, version, None, name, um.clone(), Some(r.radial_deviation_um));
            }
        }
        if let Some(b) = &iso.bidirectional {
            let g = Some(b.bidirectional_circular_deviation_um);
            if version == Some("2005") && block == "ISO230_4" {
                o.push(
                    block,
                    version,
                    None,
                    "AF_BIDIRECTIONAL_CIRCULAR_DEVIATION",
                    Unit::LengthUm,
                    g,
                );
                o.push(
                    block,
                    version,
                    None,
                    "AF_MEAN_BIDIRECTIONAL_RADIAL_DEVIATION",
                    Unit::LengthUm,
                    Some(b.mean_bidirectional_radial_deviation_um),
                );
            } else {
                o.push(
                    block,
                    version,
                    None,
                    "AF_CIRCULAR_DEVIATION_BIDIRECTIONAL",
                    Unit::LengthUm,
                    g,
                );
            }
            if version == Some("1996") {
                o.push(
                    block,
                    version,
                    None,
                    "AF_CIRCULAR_HYSTERESIS",
                    Unit::LengthUm,
                    Some(b.circular_hysteresis_um),
                );
                o.push(
                    block,
                    version,
                    None,
                    "AF_CIRCULAR_HYSTERESIS_LOCATION",
                    Unit::Angle,
                    Some(b.circular_hysteresis_location_deg),
                );
            }
        }
    }
    // ANSI B5.54 (1992): one circle through both runs.
    if let Some(b) = &iso.bidirectional {
        let blk = "ANSI_B_5_54";
        o.push(
            blk,
            None,
            None,
            "AF_NON_ROUNDNESS",
            Unit::LengthUm,
            Some(b.bidirectional_circular_deviation_um),
        );
        o.push(
            blk,
            None,
            None,
            "AF_MAX_CIRCULAR_DEVIATION",
            Unit::LengthUm,
            Some(b.circular.max_um),
        );
        o.push(
            blk,
            None,
            None,
            "AF_MAX_CIRCULAR_DEVIATION_LOCATION",
            Unit::Angle,
            Some(b.circular.max_location_deg),
        );
        o.push(
            blk,
            None,
            None,
            "AF_MIN_CIRCULAR_DEVIATION",
            Unit::LengthUm,
            Some(b.circular.min_um),
        );
        o.push(
            blk,
            None,
            None,
            "AF_MIN_CIRCULAR_DEVIATION_LOCATION",
            Unit::Angle,
            Some(b.circular.min_location_deg),
        );
        o.push(blk, None, None, "AF_BEST_RADIUS", Unit::LengthMm, Some(b.circle.radius_mm));
        o.push(blk, None, None, "AF_CENTRE_OFFSET_A", Unit::LengthUm, Some(b.circle.centre_a_um));
        o.push(blk, None, None, "AF_CENTRE_OFFSET_B", Unit::LengthUm, Some(b.circle.centre_b_um));
        o.push(
            blk,
            None,
            None,
            "AF_CALCULATED_FEEDRATE",
            Unit::Feedrate,
            b.calculated_feed_mm_per_min,
        );
    }
    diagnostics(&mut o, test, a);
    o.0
}

/// The diagnostics block's version as the test's software writes it:
/// 2.1 from Ballbar 20, 2.0 from Ballbar 5 and everything else.
pub(crate) fn diagnostics_version(test: &Test) -> &'static str {
    if test.software.title.contains("Ballbar 20") { "2.1" } else { "2.0" }
}

fn diagnostics(o: &mut Out, test: &Test, a: &Analysis) {
    let blk = "RENISHAW_DIAGNOSTICS";
    let ver = Some(diagnostics_version(test));
    let e = &a.fit.errors;
    let um = || Unit::LengthUm;
    let mut p = |name: &'static str, unit: Unit, v: Option<f64>| {
        o.push(blk, ver, None, name, unit, v);
    };
    p("AF_CYCLIC_PITCH_A", Unit::LengthMm, e.cyclic_pitch_a_mm);
    p("AF_CYCLIC_PITCH_B", Unit::LengthMm, e.cyclic_pitch_b_mm);
    let cyc = |c: &Option<CyclicValues>| c.map(|c| c.peak_to_valley_um);
    let ph = |c: &Option<CyclicValues>| c.map(|c| c.phase_deg);
    p("AF_CYCLIC_ERROR_A_FWD", um(), cyc(&e.cyclic_a_fwd));
    p("AF_CYCLIC_ERROR_A_REV", um(), cyc(&e.cyclic_a_rev));
    p("AF_CYCLIC_ERROR_B_FWD", um(), cyc(&e.cyclic_b_fwd));
    p("AF_CYCLIC_ERROR_B_REV", um(), cyc(&e.cyclic_b_rev));
    p("AF_CYCLIC_PHASE_A_FWD", Unit::Angle, ph(&e.cyclic_a_fwd));
    p("AF_CYCLIC_PHASE_A_REV", Unit::Angle, ph(&e.cyclic_a_rev));
    p("AF_CYCLIC_PHASE_B_FWD", Unit::Angle, ph(&e.cyclic_b_fwd));
    p("AF_CYCLIC_PHASE_B_REV", Unit::Angle, ph(&e.cyclic_b_rev));
    let iso = &a.iso230_4;
    p(
        "AF_CALCULATED_FEEDRATE",
        Unit::Feedrate,
        iso.bidirectional.as_ref().and_then(|b| b.calculated_feed_mm_per_min),
    );
    p("AF_CENTRE_OFFSET_A", um(), e.centre_offset_a_um);
    p("AF_CENTRE_OFFSET_B", um(), e.centre_offset_b_um);
    p("AF_GLOBAL_SCALE", um(), e.global_scale_um);
    p("AF_SCALE_MISMATCH", um(), e.scale_mismatch_um);
    p("AF_STRAIGHTNESS_A", um(), e.straightness_a_um);
    p("AF_STRAIGHTNESS_B", um(), e.straightness_b_um);
    p("AF_SQUARENESS", Unit::Squareness, e.squareness_um_per_m);
    p("AF_SCALE_ERROR_A", Unit::ScaleError, e.scale_error_a_ppm);
    p("AF_SCALE_ERROR_B", Unit::ScaleError, e.scale_error_b_ppm);
    let best = iso
        .bidirectional
        .as_ref()
        .map(|b| b.circle.radius_mm)
        .or(iso.runs.first().map(|r| r.circle.radius_mm));
    p("AF_BEST_RADIUS", Unit::LengthMm, best);
    p("AF_BACKLASH_A_GLOBAL", um(), e.backlash_a_global_um());
    p("AF_BACKLASH_B_GLOBAL", um(), e.backlash_b_global_um());
    p("AF_LATERAL_PLAY_A_GLOBAL", um(), e.lateral_play_a_um);
    p("AF_LATERAL_PLAY_B_GLOBAL", um(), e.lateral_play_b_um);
    p("AF_SERVO_MISMATCH", Unit::ServoMismatch, e.servo_mismatch_ms);
    p("AF_SIN_4_THETA", um(), e.sin_4_theta_um);
    p("AF_BACKLASH_A_MISMATCH", um(), e.backlash_a_mismatch_um());
    p("AF_BACKLASH_B_MISMATCH", um(), e.backlash_b_mismatch_um());
    p("AF_OFFSET_A_SHIFT", um(), e.offset_a_shift_um);
    p("AF_OFFSET_B_SHIFT", um(), e.offset_b_shift_um);
    p("AF_RADIUS_CHANGE", um(), e.radius_change_um);
    p("AF_BACKLASH_A_POS", um(), e.backlash_a_pos_um);
    p("AF_BACKLASH_A_NEG", um(), e.backlash_a_neg_um);
    p("AF_BACKLASH_B_POS", um(), e.backlash_b_pos_um);
    p("AF_BACKLASH_B_NEG", um(), e.backlash_b_neg_um);
    p("AF_REVERSAL_SPIKES_A_POS", um(), e.reversal_spikes_a_pos_um);
    p("AF_REVERSAL_SPIKES_B_POS", um(), e.reversal_spikes_b_pos_um);
    p("AF_REVERSAL_SPIKES_A_NEG", um(), e.reversal_spikes_a_neg_um);
    p("AF_REVERSAL_SPIKES_B_NEG", um(), e.reversal_spikes_b_neg_um);
    p("AF_CIRCULARITY", um(), diagnostic_circularity(test, a));
    p("AF_POSITIONAL_TOLERANCE", um(), e.positional_tolerance_um);
    p("RMS", um(), Some(a.fit.residual_rms_um));
    for t in a.fit.ranking() {
        let stem = t.term.renishaw_name();
        o.push(blk, ver, None, format!("{stem}_RANK"), Unit::Ranking, t.rank.map(|r| r as f64));
        o.push(blk, ver, None, format!("{stem}_PERC"), Unit::Percent, t.share_percent);
        o.push(blk, ver, None, format!("{stem}_IC"), um(), t.influence_um);
    }
}

/// `AF_CIRCULARITY` as the diagnostics report it: made with the analysis
/// ([`circularity_about_centre`]), or made again from the test for an
/// analysis read back without it.
fn diagnostic_circularity(test: &Test, a: &Analysis) -> Option<f64> {
    if let Some(v) = a.diagnostic_circularity_um {
        return Some(v);
    }
    match crate::pipeline::run_points(test, &mut Vec::new()) {
        Ok((runs, _)) => circularity_about_centre(test, &runs, &a.iso230_4, &a.fit.errors),
        // (The analysis was made from the same runs, so this is not reached.)
        Err(_) => own_circularity(&a.iso230_4),
    }
}

/// The runs' largest ISO circular deviation, each about its own centre.
fn own_circularity(iso: &IsoEvaluation) -> Option<f64> {
    iso.runs.iter().map(|r| r.circular_deviation_um).reduce(f64::max)
}

/// `AF_CIRCULARITY` as the diagnostics report it: about the diagnostic
/// fit's centre (`AF_CENTRE_OFFSET_A/B`, the mean of the runs' centres),
/// largest over the runs (`docs/fit.md`). Where the test cannot tell that
/// centre (a short arc), each run's own least-squares centre, the ISO value.
pub(crate) fn circularity_about_centre(
    test: &Test,
    runs: &[RunPoints<'_>],
    iso: &IsoEvaluation,
    e: &ErrorValues,
) -> Option<f64> {
    let (Some(ca), Some(cb)) = (e.centre_offset_a_um, e.centre_offset_b_um) else {
        return own_circularity(iso);
    };
    Some(iso::circularity_about(test.nominal_length_mm, runs, ca, cb))
}

#[cfg(test)]
mod tests {
    use ballbar_data::{Direction, Plane, Run, TestPlane};

    use super::*;

    #[test]
    fn the_circularity_made_with_the_analysis_is_the_one_made_again_from_the_test() {
        // A centre 4 µm off along A and a 2 µm third lobe: about the fitted
        // centre the range of the distances is about twice the lobe.
        let mut test = Test::new(100.0, 1000.0, Plane::new(TestPlane::Xy));
        for d in [Direction::Ccw, Direction::Cw] {
            let readings = (0..720)
                .map(|k| {
                    let t = (d.sign() * (k as f64 + 0.5) * 0.5).to_radians();
                    (4.0 * t.cos() + 2.0 * (3.0 * t).cos()) / 1000.0
                })
                .collect();
            test.runs.push(Run::from_arc(d, readings).unwrap());
        }
        let a = crate::analyse(&test, &crate::AnalysisConfig::default()).unwrap();
        let made = a.diagnostic_circularity_um.unwrap();
        assert!((made - 4.0).abs() < 0.05, "{made}");
        let again = Analysis { diagnostic_circularity_um: None, ..a.clone() };
        let circularity = |a: &Analysis| {
            let f = renishaw_features(&test, a);
            let c = f
                .iter()
                .find(|f| f.feature == "AF_CIRCULARITY" && f.analysis == "RENISHAW_DIAGNOSTICS");
            c.map(|c| c.value.to_bits())
        };
        assert_eq!(circularity(&a), Some(made.to_bits()));
        assert_eq!(circularity(&again), Some(made.to_bits()));
    }
}
