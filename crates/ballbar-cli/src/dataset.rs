//! The batch table as a dataset: one row per test with every value we
//! report, under stable column names with units in them (`docs/cli.md`,
//! "batch"). The error terms are named after Renishaw's diagnostic
//! features (`AF_SQUARENESS` → `squareness_um_per_m`), and each value that
//! the file itself stores has a `vendor_` column beside ours.
//!
//! A cell is text, a number or empty: empty where a term is not
//! identifiable (ours), where the vendor marks it not identifiable or does
//! not store it (`vendor_`), or where a results-only file has no readings
//! to analyse (ours).

use std::path::Path;
use std::sync::OnceLock;

use ballbar_data::{Test, Unit};
use ballbar_fit::RenishawFeature;

use crate::analyse::Analysed;
use crate::dataset_columns::{
    DIAGNOSTICS, Ours, Stored, ValueColumn, decimals, diagnostic_name, iso_columns, leading_columns,
};

/// One cell of a row.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Cell {
    /// Text from the file or ours, as it is (each writer makes it safe).
    Text(String),
    /// A number, already rounded to its column's precision.
    Num(f64),
    /// A count.
    Count(u64),
    /// No value: not identifiable, not stored, or not analysed.
    Empty,
}

/// The identification columns after the first four (`file`, `machine`,
/// `date`, `plane`), and the findings' two.
const IDENT: [&str; 10] = [
    "kind",
    "operator",
    "ballbar_serial",
    "a_axis",
    "b_axis",
    "test_radius_mm",
    "programmed_feed_mm_per_min",
    "arc_deg",
    "start_angle_deg",
    "date_completed",
];
const FINDINGS: [&str; 3] = ["findings_over_threshold", "top_findings", "exceeding_rules"];

/// The layout of a row, made once.
struct Layout {
    header: Vec<String>,
    leading: [ValueColumn; 3],
    values: Vec<ValueColumn>,
}

fn layout() -> &'static Layout {
    static L: OnceLock<Layout> = OnceLock::new();
    L.get_or_init(|| {
        let leading = leading_columns();
        let mut values = iso_columns();
        values.extend(DIAGNOSTICS.iter().map(|(f, unit)| ValueColumn {
            name: diagnostic_name(f, unit),
            unit: unit.clone(),
            ours: Ours::Diagnostic(f),
            vendor: Some(Stored::Block("RENISHAW_DIAGNOSTICS", &[], f)),
        }));
        let mut header: Vec<String> = ["file", "machine", "date", "plane"].map(String::from).into();
        header.extend(leading.iter().map(|c| c.name.clone()));
        header.extend(FINDINGS[..2].iter().map(|s| s.to_string()));
        header.extend(IDENT.iter().map(|s| s.to_string()));
        header.push(FINDINGS[2].to_string());
        header.extend(values.iter().map(|c| c.name.clone()));
        let stored = leading.iter().chain(&values).filter(|c| c.vendor.is_some());
        header.extend(stored.map(|c| format!("vendor_{}", c.name)));
        Layout { header, leading, values }
    })
}

/// The column names, in order.
pub(crate) fn header() -> &'static [String] {
    &layout().header
}

/// The index of a column by name.
pub(crate) fn column(name: &str) -> Option<usize> {
    header().iter().position(|h| h == name)
}

/// A value rounded to its unit's decimals, as a cell (empty if none or
/// not finite).
fn num(v: Option<f64>, unit: &Unit) -> Cell {
    match v.filter(|v| v.is_finite()) {
        Some(v) => Cell::Num(crate::dataset_round::rounded(v, decimals(unit))),
        None => Cell::Empty,
    }
}

/// A value in `unit` from a stored feature in its own unit: the same unit,
/// or a length in mm for µm and back; a value the vendor marks not
/// identifiable is no value.
fn converted(f: &ballbar_data::Feature, unit: &Unit) -> Option<f64> {
    if f.valid == Some(false) {
        return None;
    }
    match unit {
        u if *u == f.unit => Some(f.value),
        Unit::LengthUm => f.value_um(),
        Unit::LengthMm => f.value_mm(),
        _ => None,
    }
}

fn vendor_value(test: &Test, stored: Stored, unit: &Unit) -> Option<f64> {
    let v = &test.vendor;
    let feature = match stored {
        Stored::Run(d, name) => v.run_feature(d, name),
        Stored::Block(block, [], name) => {
            v.analyses.iter().filter(|a| a.name == block).find_map(|a| a.feature(name))
        }
        Stored::Block(block, versions, name) => {
            versions.iter().find_map(|ver| v.analysis(block, *ver)?.feature(name))
        }
    };
    feature.and_then(|f| converted(f, unit))
}

/// Our value of a column, from the analysis and its Renishaw features.
fn our_value(c: &ValueColumn, a: &Analysed, features: &[RenishawFeature]) -> Option<f64> {
    match c.ours {
        Ours::Iso(f) => f(&a.analysis.iso230_4),
        Ours::Diagnostic(name) => features
            .iter()
            .find(|f| f.analysis == "RENISHAW_DIAGNOSTICS" && f.feature == name)
            .map(|f| f.value),
    }
}

fn text(s: &str) -> Cell {
    Cell::Text(s.to_string())
}

/// The identification cells of a test, by the layout's order.
fn identification(file: &Path, t: &Test, results_only: bool) -> ([Cell; 4], Vec<Cell>) {
    let first = [
        text(&file.display().to_string()),
        text(&t.machine),
        t.date_started.map_or(Cell::Empty, |d| Cell::Text(d.to_string())),
        text(t.plane.test_plane.as_str()),
    ];
    let kind = if results_only { "results_only" } else { "measured" };
    let rest = vec![
        text(kind),
        text(&t.operator),
        text(&t.ballbar.serial_number),
        text(&t.plane.a_axis_name),
        text(&t.plane.b_axis_name),
        // A results-only file's absent geometry is an empty cell, never 0.
        num(t.holds("TEST_RADIUS").then_some(t.test_radius_mm), &Unit::LengthMm),
        num(
            t.holds("PROGRAMMED_FEEDRATE").then_some(t.programmed_feed_mm_per_min),
            &Unit::Feedrate,
        ),
        num(
            (t.holds("START_ANGLE") && t.holds("END_ANGLE")).then(|| t.arc().span_deg()),
            &Unit::Angle,
        ),
        num(t.holds("START_ANGLE").then_some(t.start_angle_deg), &Unit::Angle),
        t.date_completed.map_or(Cell::Empty, |d| Cell::Text(d.to_string())),
    ];
    (first, rest)
}

/// The row of a test: ours from its analysis (`None` for a results-only
/// file, whose own cells are then empty), the vendor's from the file.
pub(crate) fn row(file: &Path, test: &Test, analysed: Option<&Analysed>) -> Vec<Cell> {
    let l = layout();
    let features = analysed.map(|a| ballbar_fit::renishaw_features(&a.test, &a.analysis));
    let ours = |c: &ValueColumn| {
        num(analysed.zip(features.as_deref()).and_then(|(a, f)| our_value(c, a, f)), &c.unit)
    };
    let (first, ident) = identification(file, test, analysed.is_none());
    let mut cells: Vec<Cell> = first.into();
    cells.extend(l.leading.iter().map(ours));
    match analysed {
        Some(a) => {
            let top: Vec<String> = a
                .diagnosis
                .exceeding()
                .take(3)
                .map(|f| format!("{} {:.2} {}", f.title, f.magnitude, f.threshold_unit))
                .collect();
            cells.push(Cell::Count(a.diagnosis.exceeding().count() as u64));
            cells.push(Cell::Text(top.join("; ")));
        }
        None => cells.extend([Cell::Empty, Cell::Empty]),
    }
    cells.extend(ident);
    cells.push(match analysed {
        Some(a) => {
            let rules: Vec<String> = a
                .diagnosis
                .exceeding()
                .map(|f| match &f.axis {
                    Some(axis) => format!("{}:{axis}", f.rule),
                    None => f.rule.clone(),
                })
                .collect();
            Cell::Text(rules.join(";"))
        }
        None => Cell::Empty,
    });
    cells.extend(l.values.iter().map(ours));
    let stored = l.leading.iter().chain(&l.values);
    cells.extend(stored.filter_map(|c| Some(num(vendor_value(test, c.vendor?, &c.unit), &c.unit))));
    debug_assert_eq!(cells.len(), l.header.len());
    cells
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_names_are_unique_and_carry_their_unit() {
        let h = header();
        let mut seen = std::collections::HashSet::new();
        for name in h {
            assert!(seen.insert(name), "{name} twice");
        }
        assert_eq!(&h[..9], &HEADER_OF_ONE_NINE);
        for name in ["squareness_um_per_m", "servo_mismatch_ms", "vendor_squareness_um_per_m"] {
            assert!(h.iter().any(|c| c == name), "{name}");
        }
        assert_eq!(diagnostic_name("AF_SCALE_ERROR_A", &Unit::ScaleError), "scale_error_a_ppm");
        assert_eq!(diagnostic_name("RMS", &Unit::LengthUm), "residual_rms_um");
    }

    /// The nine columns the summary had before it became a dataset, kept
    /// first and in their order.
    const HEADER_OF_ONE_NINE: [&str; 9] = [
        "file",
        "machine",
        "date",
        "plane",
        "circular_deviation_ccw_um",
        "circular_deviation_cw_um",
        "bidirectional_circular_deviation_um",
        "findings_over_threshold",
        "top_findings",
    ];

    #[test]
    fn numbers_are_rounded_to_their_unit_and_stored_lengths_converted() {
        assert_eq!(num(Some(1.23456), &Unit::LengthUm), Cell::Num(1.235));
        assert_eq!(num(Some(99.99431234), &Unit::LengthMm), Cell::Num(99.994312));
        assert_eq!(num(Some(f64::NAN), &Unit::LengthUm), Cell::Empty);
        assert!(
            matches!(num(Some(-0.0001), &Unit::LengthUm), Cell::Num(z) if z.is_sign_positive())
        );
        let f = |unit, valid| ballbar_data::Feature {
            name: "AF_X".into(),
            unit,
            value: 0.0072,
            valid,
            status: None,
        };
        assert_eq!(converted(&f(Unit::LengthMm, None), &Unit::LengthUm), Some(7.2));
        assert_eq!(converted(&f(Unit::LengthMm, Some(false)), &Unit::LengthUm), None);
        assert_eq!(converted(&f(Unit::Angle, None), &Unit::LengthUm), None);
    }
}
