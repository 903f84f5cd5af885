//! Our results beside the vendor's stored values, feature by feature: the
//! difference in the vendor's unit (angles wrapped to (−180°, 180°]), and
//! what a comparison means where the vendor marks a value not identifiable.

use ballbar_data::{Feature, Test, Unit};
use serde::{Deserialize, Serialize};

use crate::renishaw::{RenishawFeature, diagnostics_version};

/// What one row of a comparison holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum ComparisonStatus {
    /// Both sides give a value: `difference` is ours − vendor.
    Compared,
    /// The vendor marks its value not identifiable (`VALID="False"`), or
    /// it is a `_MISMATCH` (half the difference of `_POS` and `_NEG`) of
    /// which the vendor marks a half not identifiable, and we give none
    /// either: the two agree, nothing is compared.
    NotIdentifiableBoth,
    /// The vendor marks its value not identifiable but we give one: the
    /// difference is shown, but it is not a miss, since the vendor's
    /// number carries no estimate.
    VendorInvalidOursGiven,
}

/// One stored vendor feature beside ours.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VendorComparison {
    /// Block.
    pub analysis: String,
    /// Block version.
    pub version: Option<String>,
    /// Run, for per-run features.
    pub run: Option<String>,
    /// Feature name.
    pub feature: String,
    /// The vendor's `DT`.
    pub dt: String,
    /// The vendor's value, as stored (also where it is marked invalid).
    pub vendor: f64,
    /// Ours, in the vendor's unit; `None` where we give none.
    pub ours: Option<f64>,
    /// ours − vendor, angles wrapped to (−180°, 180°]; `None` where either
    /// side has no value.
    pub difference: Option<f64>,
    /// What the row compares.
    pub status: ComparisonStatus,
}

impl VendorComparison {
    /// True when both sides give a value the vendor considers identified.
    pub fn is_compared(&self) -> bool {
        self.status == ComparisonStatus::Compared
    }
}

fn convert(value: f64, from: &str, to: &Unit) -> Option<f64> {
    let from = Unit::from_code(from);
    match (&from, to) {
        (a, b) if a == b => Some(value),
        (Unit::LengthMm, Unit::LengthUm) => Some(value * 1000.0),
        (Unit::LengthUm, Unit::LengthMm) => Some(value / 1000.0),
        _ => None,
    }
}

/// ours − vendor in `unit`; an angle difference is the shorter way round,
/// in (−180°, 180°], since both sides give locations and phases mod 360°.
fn difference(ours: f64, vendor: f64, unit: &Unit) -> f64 {
    let d = ours - vendor;
    // A difference already in range is kept as it is, to the bit.
    if *unit != Unit::Angle || (-180.0 < d && d <= 180.0) {
        return d;
    }
    let w = d.rem_euclid(360.0);
    if w > 180.0 { w - 360.0 } else { w }
}

/// A stored feature: block, the version ours are listed under, the stored
/// version, the run, the feature, and whether the vendor's value is no
/// estimate.
type Stored<'a> = (&'a str, Option<&'a str>, Option<&'a str>, Option<&'a str>, &'a Feature, bool);

/// Whether the vendor's `f` among its block's `features` is no estimate:
/// marked so, or a `_MISMATCH` of which a `_POS` or `_NEG` half is (Renishaw
/// writes a partial arc's lone reversal's other half as a copy marked
/// invalid, and their difference, 0, as valid).
fn vendor_invalid(f: &Feature, features: &[Feature]) -> bool {
    if f.valid == Some(false) {
        return true;
    }
    let Some(stem) = f.name.strip_suffix("_MISMATCH") else { return false };
    features.iter().any(|g| {
        g.valid == Some(false)
            && g.name.strip_prefix(stem).is_some_and(|end| end == "_POS" || end == "_NEG")
    })
}

/// Every stored vendor feature that we compute, beside ours, and every
/// feature the vendor marks not identifiable (with ours where we give one).
pub fn vendor_comparison(test: &Test, ours: &[RenishawFeature]) -> Vec<VendorComparison> {
    let mut stored: Vec<Stored<'_>> = Vec::new();
    for rf in &test.vendor.run_features {
        for f in &rf.features {
            let invalid = vendor_invalid(f, &rf.features);
            stored.push(("BALLBAR_RUN", None, None, Some(rf.direction.as_str()), f, invalid));
        }
    }
    for a in &test.vendor.analyses {
        // Ours are listed under the version the test's software writes; a
        // diagnostics block of another version is still matched by name.
        let ours_version = if a.name == "RENISHAW_DIAGNOSTICS" {
            Some(diagnostics_version(test))
        } else {
            a.version.as_deref()
        };
        for f in &a.features {
            let invalid = vendor_invalid(f, &a.features);
            stored.push((&a.name, ours_version, a.version.as_deref(), None, f, invalid));
        }
    }
    stored
        .into_iter()
        .filter_map(|(analysis, ours_version, version, run, f, invalid)| {
            let mine = ours
                .iter()
                .find(|o| {
                    o.analysis == analysis
                        && o.version.as_deref() == ours_version
                        && o.run.as_deref() == run
                        && o.feature == f.name
                })
                .and_then(|m| convert(m.value, &m.dt, &f.unit));
            let status = match (invalid, mine) {
                (false, None) => return None,
                (false, Some(_)) => ComparisonStatus::Compared,
                (true, None) => ComparisonStatus::NotIdentifiableBoth,
                (true, Some(_)) => ComparisonStatus::VendorInvalidOursGiven,
            };
            Some(VendorComparison {
                analysis: analysis.to_string(),
                version: version.map(str::to_string),
                run: run.map(str::to_string),
                feature: f.name.clone(),
                dt: f.unit.code().to_string(),
                vendor: f.value,
                ours: mine,
                difference: mine.map(|v| difference(v, f.value, &f.unit)),
                status,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_differences_take_the_shorter_way_round() {
        let a = Unit::Angle;
        for (ours, vendor, want) in [
            (5.2, 360.0, 5.2),
            (0.2, 355.0, 5.2),
            (355.0, 0.2, -5.2),
            (10.0, 190.0, 180.0),
            (190.0, 10.0, 180.0),
            (78.0, 95.3, -17.3),
        ] {
            let d = difference(ours, vendor, &a);
            assert!((d - want).abs() < 1e-9, "{ours} − {vendor}: {d}, want {want}");
        }
        // Lengths are not wrapped.
        assert!((difference(400.0, 10.0, &Unit::LengthUm) - 390.0).abs() < 1e-12);
    }
}
