//! Results that a vendor's software stored in a test file.
//!
//! They are kept apart from the measurement so that our own analysis can be
//! set beside them, never mixed with them. Every value carries the `DT` unit
//! code it was written with; convert through [`Unit`], never by guessing,
//! because the same quantity is written in mm in one block and in µm in
//! another.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::model::Direction;

/// A `DT` unit code.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Unit {
    /// `UT_LENGTH_MM`: mm.
    LengthMm,
    /// `UT_LENGTH_UM`: µm.
    LengthUm,
    /// `UT_FEEDRATE`: mm/min.
    Feedrate,
    /// `UT_SQUARENESS`: µm/m.
    Squareness,
    /// `UT_SERVO_MISMATCH`: ms.
    ServoMismatch,
    /// `UT_ANGLE`: degrees.
    Angle,
    /// `UT_SCALE_ERROR`: ppm.
    ScaleError,
    /// `UT_PERCENT`: %.
    Percent,
    /// `UT_RANKING`: rank, 1 = largest.
    Ranking,
    /// A code not known here, kept as written.
    Other(String),
}

impl Unit {
    /// Parses a `DT` code (unknown codes are kept).
    pub fn from_code(code: &str) -> Unit {
        match code {
            "UT_LENGTH_MM" => Unit::LengthMm,
            "UT_LENGTH_UM" => Unit::LengthUm,
            "UT_FEEDRATE" => Unit::Feedrate,
            "UT_SQUARENESS" => Unit::Squareness,
            "UT_SERVO_MISMATCH" => Unit::ServoMismatch,
            "UT_ANGLE" => Unit::Angle,
            "UT_SCALE_ERROR" => Unit::ScaleError,
            "UT_PERCENT" => Unit::Percent,
            "UT_RANKING" => Unit::Ranking,
            other => Unit::Other(other.to_string()),
        }
    }

    /// The `DT` code.
    pub fn code(&self) -> &str {
        match self {
            Unit::Other(s) => s,
            known => known.known_code().unwrap_or_default(),
        }
    }

    /// The `DT` code of a unit Renishaw defines, `None` for
    /// [`Unit::Other`].
    pub fn known_code(&self) -> Option<&'static str> {
        Some(match self {
            Unit::LengthMm => "UT_LENGTH_MM",
            Unit::LengthUm => "UT_LENGTH_UM",
            Unit::Feedrate => "UT_FEEDRATE",
            Unit::Squareness => "UT_SQUARENESS",
            Unit::ServoMismatch => "UT_SERVO_MISMATCH",
            Unit::Angle => "UT_ANGLE",
            Unit::ScaleError => "UT_SCALE_ERROR",
            Unit::Percent => "UT_PERCENT",
            Unit::Ranking => "UT_RANKING",
            Unit::Other(_) => return None,
        })
    }

    /// The unit's symbol, for reports.
    pub fn symbol(&self) -> &str {
        match self {
            Unit::LengthMm => "mm",
            Unit::LengthUm => "µm",
            Unit::Feedrate => "mm/min",
            Unit::Squareness => "µm/m",
            Unit::ServoMismatch => "ms",
            Unit::Angle => "°",
            Unit::ScaleError => "ppm",
            Unit::Percent => "%",
            Unit::Ranking => "rank",
            Unit::Other(s) => s,
        }
    }
}

impl fmt::Display for Unit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.code())
    }
}

impl Serialize for Unit {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.code())
    }
}

impl<'de> Deserialize<'de> for Unit {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(Unit::from_code(&String::deserialize(d)?))
    }
}

/// One stored `FEATURE`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Feature {
    /// `NAME`, e.g. `AF_CIRCULARITY`.
    pub name: String,
    /// `DT`: the unit the value is written in.
    pub unit: Unit,
    /// The value, in `unit`.
    pub value: f64,
    /// `VALID`: `Some(false)` marks a value the vendor considers not identifiable.
    #[serde(default)]
    pub valid: Option<bool>,
    /// `STATUS`, e.g. `AF_TOLERANCE_OK`.
    #[serde(default)]
    pub status: Option<String>,
}

impl Feature {
    /// The value in µm, if the unit is a length.
    pub fn value_um(&self) -> Option<f64> {
        match self.unit {
            Unit::LengthMm => Some(self.value * 1000.0),
            Unit::LengthUm => Some(self.value),
            _ => None,
        }
    }

    /// The value in mm, if the unit is a length.
    pub fn value_mm(&self) -> Option<f64> {
        match self.unit {
            Unit::LengthMm => Some(self.value),
            Unit::LengthUm => Some(self.value / 1000.0),
            _ => None,
        }
    }
}

/// One stored `SIMULATION` trace (the vendor model's fitted readings).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Simulation {
    /// `NAME`, e.g. `AF_SIMULATED_READINGS_CCW`.
    pub name: String,
    /// The trace, mm (its length need not equal the data arc's).
    pub readings_mm: Vec<f64>,
}

/// One stored `ANALYSIS` block. `(name, version)` is its key.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VendorAnalysis {
    /// `NAME`, e.g. `ISO230_4`.
    pub name: String,
    /// `version`, e.g. `1996`; absent on some blocks.
    #[serde(default)]
    pub version: Option<String>,
    /// `NUMBER_OF_ERRORS`.
    #[serde(default)]
    pub number_of_errors: Option<u32>,
    /// `NUMBER_OF_WARNINGS`.
    #[serde(default)]
    pub number_of_warnings: Option<u32>,
    /// The features, in file order.
    pub features: Vec<Feature>,
    /// The simulation traces, in file order.
    #[serde(default)]
    pub simulations: Vec<Simulation>,
}

impl VendorAnalysis {
    /// The feature with this name.
    pub fn feature(&self, name: &str) -> Option<&Feature> {
        self.features.iter().find(|f| f.name == name)
    }

    /// The simulation trace with this name.
    pub fn simulation(&self, name: &str) -> Option<&Simulation> {
        self.simulations.iter().find(|s| s.name == name)
    }
}

/// The per-run features stored inside one `BALLBAR_RUN`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunFeatures {
    /// The run they belong to.
    pub direction: Direction,
    /// The features, in file order.
    pub features: Vec<Feature>,
}

/// One tolerance band of a `FEATURE_SPEC`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tolerance {
    /// `LEVEL`, e.g. `WARNING`.
    pub level: String,
    /// `LOWER_LIMIT`, in the spec's unit.
    pub lower_limit: Option<f64>,
    /// `UPPER_LIMIT`, in the spec's unit.
    pub upper_limit: Option<f64>,
}

/// A `FEATURE_SPEC`: a tolerance on a feature.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeatureSpec {
    /// `NAME`, e.g. `AF_FEEDRATE`.
    pub name: String,
    /// `DT`.
    pub unit: Unit,
    /// The bands.
    pub tolerances: Vec<Tolerance>,
}

/// Everything a vendor stored besides the measurement.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VendorResults {
    /// `RUN_SPEC/FEATURE_SPEC` tolerances.
    #[serde(default)]
    pub tolerances: Vec<FeatureSpec>,
    /// Per-run features, by run.
    #[serde(default)]
    pub run_features: Vec<RunFeatures>,
    /// `ANALYSIS` blocks, in file order.
    #[serde(default)]
    pub analyses: Vec<VendorAnalysis>,
}

impl VendorResults {
    /// True when nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.tolerances.is_empty() && self.run_features.is_empty() && self.analyses.is_empty()
    }

    /// The analysis block with this name and version (`None` matches a
    /// block without version).
    pub fn analysis(&self, name: &str, version: Option<&str>) -> Option<&VendorAnalysis> {
        self.analyses.iter().find(|a| a.name == name && a.version.as_deref() == version)
    }

    /// A per-run feature.
    pub fn run_feature(&self, direction: Direction, name: &str) -> Option<&Feature> {
        self.run_features
            .iter()
            .find(|r| r.direction == direction)
            .and_then(|r| r.features.iter().find(|f| f.name == name))
    }

    /// The features stored for one run (empty when none).
    pub fn features_of_run(&self, direction: Direction) -> &[Feature] {
        self.run_features
            .iter()
            .find(|r| r.direction == direction)
            .map_or(&[], |r| r.features.as_slice())
    }
}
