//! The dataset's value columns: where ours come from (the ISO 230-4
//! evaluation, or our value under a Renishaw diagnostic feature), where the
//! file stores the vendor's, each column's unit, name and decimals.

use ballbar_data::{Direction, Unit};
use ballbar_fit::IsoEvaluation;

/// Where ours come from.
#[derive(Clone, Copy)]
pub(crate) enum Ours {
    /// The ISO 230-4 evaluation.
    Iso(fn(&IsoEvaluation) -> Option<f64>),
    /// Our value under a `RENISHAW_DIAGNOSTICS` feature name.
    Diagnostic(&'static str),
}

/// Where the vendor's value is stored: a block (any of its versions, the
/// first listed found first) or a run's own features.
#[derive(Clone, Copy)]
pub(crate) enum Stored {
    Block(&'static str, &'static [Option<&'static str>], &'static str),
    Run(Direction, &'static str),
}

/// A column of values, ours and, where the file may store it, the vendor's.
pub(crate) struct ValueColumn {
    pub(crate) name: String,
    pub(crate) unit: Unit,
    pub(crate) ours: Ours,
    pub(crate) vendor: Option<Stored>,
}

/// The diagnostic features reported as columns, with their units.
pub(crate) const DIAGNOSTICS: &[(&str, Unit)] = &[
    ("AF_CIRCULARITY", Unit::LengthUm),
    ("AF_CENTRE_OFFSET_A", Unit::LengthUm),
    ("AF_CENTRE_OFFSET_B", Unit::LengthUm),
    ("AF_BEST_RADIUS", Unit::LengthMm),
    ("AF_GLOBAL_SCALE", Unit::LengthUm),
    ("AF_SCALE_MISMATCH", Unit::LengthUm),
    ("AF_SCALE_ERROR_A", Unit::ScaleError),
    ("AF_SCALE_ERROR_B", Unit::ScaleError),
    ("AF_SQUARENESS", Unit::Squareness),
    ("AF_STRAIGHTNESS_A", Unit::LengthUm),
    ("AF_STRAIGHTNESS_B", Unit::LengthUm),
    ("AF_SERVO_MISMATCH", Unit::ServoMismatch),
    ("AF_SIN_4_THETA", Unit::LengthUm),
    ("AF_BACKLASH_A_GLOBAL", Unit::LengthUm),
    ("AF_BACKLASH_B_GLOBAL", Unit::LengthUm),
    ("AF_BACKLASH_A_POS", Unit::LengthUm),
    ("AF_BACKLASH_A_NEG", Unit::LengthUm),
    ("AF_BACKLASH_B_POS", Unit::LengthUm),
    ("AF_BACKLASH_B_NEG", Unit::LengthUm),
    ("AF_BACKLASH_A_MISMATCH", Unit::LengthUm),
    ("AF_BACKLASH_B_MISMATCH", Unit::LengthUm),
    ("AF_LATERAL_PLAY_A_GLOBAL", Unit::LengthUm),
    ("AF_LATERAL_PLAY_B_GLOBAL", Unit::LengthUm),
    ("AF_REVERSAL_SPIKES_A_POS", Unit::LengthUm),
    ("AF_REVERSAL_SPIKES_A_NEG", Unit::LengthUm),
    ("AF_REVERSAL_SPIKES_B_POS", Unit::LengthUm),
    ("AF_REVERSAL_SPIKES_B_NEG", Unit::LengthUm),
    ("AF_CYCLIC_PITCH_A", Unit::LengthMm),
    ("AF_CYCLIC_PITCH_B", Unit::LengthMm),
    ("AF_CYCLIC_ERROR_A_FWD", Unit::LengthUm),
    ("AF_CYCLIC_ERROR_A_REV", Unit::LengthUm),
    ("AF_CYCLIC_ERROR_B_FWD", Unit::LengthUm),
    ("AF_CYCLIC_ERROR_B_REV", Unit::LengthUm),
    ("AF_CYCLIC_PHASE_A_FWD", Unit::Angle),
    ("AF_CYCLIC_PHASE_A_REV", Unit::Angle),
    ("AF_CYCLIC_PHASE_B_FWD", Unit::Angle),
    ("AF_CYCLIC_PHASE_B_REV", Unit::Angle),
    ("AF_OFFSET_A_SHIFT", Unit::LengthUm),
    ("AF_OFFSET_B_SHIFT", Unit::LengthUm),
    ("AF_RADIUS_CHANGE", Unit::LengthUm),
    ("AF_CALCULATED_FEEDRATE", Unit::Feedrate),
    ("RMS", Unit::LengthUm),
    ("AF_POSITIONAL_TOLERANCE", Unit::LengthUm),
];

/// A unit as a column name ends: `_um`, `_um_per_m`, ….
fn suffix(unit: &Unit) -> &'static str {
    match unit {
        Unit::LengthMm => "mm",
        Unit::LengthUm => "um",
        Unit::Feedrate => "mm_per_min",
        Unit::Squareness => "um_per_m",
        Unit::ServoMismatch => "ms",
        Unit::Angle => "deg",
        Unit::ScaleError => "ppm",
        Unit::Percent => "percent",
        Unit::Ranking | Unit::Other(_) => "value",
    }
}

/// Decimals kept per unit: finer than any instrument resolves, so that
/// rounding never shows in an analysis of the table.
pub(crate) fn decimals(unit: &Unit) -> usize {
    match unit {
        Unit::LengthMm => 6,
        Unit::ServoMismatch => 4,
        Unit::Feedrate | Unit::Percent => 2,
        _ => 3,
    }
}

/// The column name of a diagnostic feature: `AF_SQUARENESS` in µm/m is
/// `squareness_um_per_m`; `RMS` is `residual_rms_um`.
pub(crate) fn diagnostic_name(feature: &str, unit: &Unit) -> String {
    let stem = match feature {
        "RMS" => "residual_rms".to_string(),
        f => f.trim_start_matches("AF_").to_ascii_lowercase(),
    };
    format!("{stem}_{}", suffix(unit))
}

const ISO_ANY: &[Option<&str>] = &[Some("2005"), Some("1996")];

fn run_of(i: &IsoEvaluation, d: Direction) -> Option<&ballbar_fit::RunEvaluation> {
    i.run(d)
}

/// The ISO 230-4 columns: per run, then both runs.
pub(crate) fn iso_columns() -> Vec<ValueColumn> {
    use Direction::{Ccw, Cw};
    let um = || Unit::LengthUm;
    let col = |name: &str, unit: Unit, ours, vendor| ValueColumn {
        name: name.to_string(),
        unit,
        ours: Ours::Iso(ours),
        vendor,
    };
    vec![
        col(
            "radial_deviation_max_ccw_um",
            um(),
            |i| run_of(i, Ccw).map(|r| r.radial.max_um),
            Some(Stored::Block("ISO230_4", ISO_ANY, "AF_MAX_RADIAL_DEVIATION_CCW")),
        ),
        col(
            "radial_deviation_min_ccw_um",
            um(),
            |i| run_of(i, Ccw).map(|r| r.radial.min_um),
            Some(Stored::Block("ISO230_4", ISO_ANY, "AF_MIN_RADIAL_DEVIATION_CCW")),
        ),
        col(
            "radial_deviation_max_cw_um",
            um(),
            |i| run_of(i, Cw).map(|r| r.radial.max_um),
            Some(Stored::Block("ISO230_4", ISO_ANY, "AF_MAX_RADIAL_DEVIATION_CW")),
        ),
        col(
            "radial_deviation_min_cw_um",
            um(),
            |i| run_of(i, Cw).map(|r| r.radial.min_um),
            Some(Stored::Block("ISO230_4", ISO_ANY, "AF_MIN_RADIAL_DEVIATION_CW")),
        ),
        col(
            "minimum_zone_deviation_ccw_um",
            um(),
            |i| run_of(i, Ccw).and_then(|r| r.minimum_zone_deviation_um),
            None,
        ),
        col(
            "minimum_zone_deviation_cw_um",
            um(),
            |i| run_of(i, Cw).and_then(|r| r.minimum_zone_deviation_um),
            None,
        ),
        col(
            "centre_a_ccw_um",
            um(),
            |i| run_of(i, Ccw).map(|r| r.circle.centre_a_um),
            Some(Stored::Run(Ccw, "AF_CENTRE_OFFSET_A")),
        ),
        col(
            "centre_b_ccw_um",
            um(),
            |i| run_of(i, Ccw).map(|r| r.circle.centre_b_um),
            Some(Stored::Run(Ccw, "AF_CENTRE_OFFSET_B")),
        ),
        col(
            "centre_a_cw_um",
            um(),
            |i| run_of(i, Cw).map(|r| r.circle.centre_a_um),
            Some(Stored::Run(Cw, "AF_CENTRE_OFFSET_A")),
        ),
        col(
            "centre_b_cw_um",
            um(),
            |i| run_of(i, Cw).map(|r| r.circle.centre_b_um),
            Some(Stored::Run(Cw, "AF_CENTRE_OFFSET_B")),
        ),
        col(
            "best_radius_ccw_mm",
            Unit::LengthMm,
            |i| run_of(i, Ccw).map(|r| r.circle.radius_mm),
            Some(Stored::Run(Ccw, "AF_BEST_RADIUS")),
        ),
        col(
            "best_radius_cw_mm",
            Unit::LengthMm,
            |i| run_of(i, Cw).map(|r| r.circle.radius_mm),
            Some(Stored::Run(Cw, "AF_BEST_RADIUS")),
        ),
        col(
            "calculated_feed_ccw_mm_per_min",
            Unit::Feedrate,
            |i| run_of(i, Ccw).and_then(|r| r.calculated_feed_mm_per_min),
            Some(Stored::Run(Ccw, "AF_CALCULATED_FEEDRATE")),
        ),
        col(
            "calculated_feed_cw_mm_per_min",
            Unit::Feedrate,
            |i| run_of(i, Cw).and_then(|r| r.calculated_feed_mm_per_min),
            Some(Stored::Run(Cw, "AF_CALCULATED_FEEDRATE")),
        ),
        col(
            "circular_hysteresis_um",
            um(),
            |i| i.bidirectional.as_ref().map(|b| b.circular_hysteresis_um),
            Some(Stored::Block("ISO230_4", &[Some("1996")], "AF_CIRCULAR_HYSTERESIS")),
        ),
        col(
            "max_run_difference_um",
            um(),
            |i| i.bidirectional.as_ref().map(|b| b.max_run_difference_um),
            None,
        ),
        col(
            "mean_bidirectional_radial_deviation_um",
            um(),
            |i| i.bidirectional.as_ref().map(|b| b.mean_bidirectional_radial_deviation_um),
            Some(Stored::Block(
                "ISO230_4",
                &[Some("2005")],
                "AF_MEAN_BIDIRECTIONAL_RADIAL_DEVIATION",
            )),
        ),
    ]
}

/// The three circular deviations of the first columns (kept where they
/// always were), with the vendor's beside them later in the row.
pub(crate) fn leading_columns() -> [ValueColumn; 3] {
    let um = || Unit::LengthUm;
    [
        ValueColumn {
            name: "circular_deviation_ccw_um".into(),
            unit: um(),
            ours: Ours::Iso(|i| run_of(i, Direction::Ccw).map(|r| r.circular_deviation_um)),
            vendor: Some(Stored::Block("ISO230_4", ISO_ANY, "AF_CIRCULAR_DEVIATION_CCW")),
        },
        ValueColumn {
            name: "circular_deviation_cw_um".into(),
            unit: um(),
            ours: Ours::Iso(|i| run_of(i, Direction::Cw).map(|r| r.circular_deviation_um)),
            vendor: Some(Stored::Block("ISO230_4", ISO_ANY, "AF_CIRCULAR_DEVIATION_CW")),
        },
        ValueColumn {
            name: "bidirectional_circular_deviation_um".into(),
            unit: um(),
            ours: Ours::Iso(|i| {
                i.bidirectional.as_ref().map(|b| b.bidirectional_circular_deviation_um)
            }),
            vendor: Some(Stored::Block(
                "ISO230_4",
                &[Some("2005")],
                "AF_BIDIRECTIONAL_CIRCULAR_DEVIATION",
            )),
        },
    ]
}
