//! Pass or fail: the test's circular deviation against a tolerance the
//! user gives, and the set-up against the tolerances the file itself
//! carries (`RUN_SPEC/FEATURE_SPEC`: the centre offset and the feed that
//! Renishaw's software warns about).

use ballbar_data::{Direction, Test, Unit};
use ballbar_fit::Analysis;
use serde::{Deserialize, Serialize};

use crate::tolerance::Tolerances;

/// The largest per-run circular deviation against the user's tolerance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CircularCheck {
    /// The tolerance, µm.
    pub tolerance_um: f64,
    /// The largest per-run ISO 230-4 circular deviation G, µm.
    pub circular_deviation_um: f64,
    /// The run it is of.
    pub run: Direction,
    /// G ≤ tolerance.
    pub pass: bool,
}

/// One stored tolerance band applied to one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpecCheck {
    /// The feature, e.g. `AF_OFFSET_A`.
    pub feature: String,
    /// The run.
    pub run: Direction,
    /// The band's level, e.g. `WARNING`.
    pub level: String,
    /// Our value, in `unit`.
    pub value: f64,
    /// The `DT` unit code of the value and limits.
    pub unit: String,
    /// The band's limits, where given.
    pub lower_limit: Option<f64>,
    pub upper_limit: Option<f64>,
    /// Inside the band.
    pub within: bool,
}

/// What the test is accepted against.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Acceptance {
    /// Against `Tolerances::circular_deviation_um`, when given.
    pub circular: Option<CircularCheck>,
    /// The file's own set-up tolerances, per run.
    pub set_up: Vec<SpecCheck>,
    /// Stored tolerances on features we do not check, by name.
    pub not_checked: Vec<String>,
}

impl Acceptance {
    /// False when the circular deviation fails or a set-up value is
    /// outside its band.
    pub fn passes(&self) -> bool {
        self.circular.as_ref().is_none_or(|c| c.pass) && self.set_up.iter().all(|s| s.within)
    }
}

/// The checks of a test.
pub fn acceptance(test: &Test, analysis: &Analysis, tolerances: &Tolerances) -> Acceptance {
    let runs = &analysis.iso230_4.runs;
    let circular = tolerances.circular_deviation_um.and_then(|tol| {
        let worst = runs
            .iter()
            .max_by(|a, b| a.circular_deviation_um.total_cmp(&b.circular_deviation_um))?;
        Some(CircularCheck {
            tolerance_um: tol,
            circular_deviation_um: worst.circular_deviation_um,
            run: worst.direction,
            pass: worst.circular_deviation_um <= tol,
        })
    });
    let mut set_up = Vec::new();
    let mut not_checked = Vec::new();
    for spec in &test.vendor.tolerances {
        // Our value of the feature for a run, in the spec's unit.
        let value = |r: &ballbar_fit::RunEvaluation| -> Option<f64> {
            let um = match spec.name.as_str() {
                "AF_OFFSET_A" => r.circle.centre_a_um,
                "AF_OFFSET_B" => r.circle.centre_b_um,
                "AF_FEEDRATE" => {
                    return r.calculated_feed_mm_per_min.filter(|_| spec.unit == Unit::Feedrate);
                }
                _ => return None,
            };
            match spec.unit {
                Unit::LengthMm => Some(um / 1000.0),
                Unit::LengthUm => Some(um),
                _ => None,
            }
        };
        let mut checked = false;
        for r in runs {
            let Some(v) = value(r) else { continue };
            for band in &spec.tolerances {
                checked = true;
                set_up.push(SpecCheck {
                    feature: spec.name.clone(),
                    run: r.direction,
                    level: band.level.clone(),
                    value: v,
                    unit: spec.unit.code().to_string(),
                    lower_limit: band.lower_limit,
                    upper_limit: band.upper_limit,
                    within: band.lower_limit.is_none_or(|lo| v >= lo)
                        && band.upper_limit.is_none_or(|hi| v <= hi),
                });
            }
        }
        if !checked && !not_checked.contains(&spec.name) {
            not_checked.push(spec.name.clone());
        }
    }
    Acceptance { circular, set_up, not_checked }
}
