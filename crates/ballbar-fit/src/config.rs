//! The analysis configuration: a value with documented defaults.

use serde::{Deserialize, Serialize};

use crate::error::FitError;
use crate::model::Term;

/// What the analysis does. `AnalysisConfig::default()` is what the command
/// line uses.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnalysisConfig {
    /// Terms left out of the fit (default: none).
    pub exclude: Vec<Term>,
    /// Range of cyclic pitches scanned, mm (default 2–50 mm; the lower end
    /// is raised to four samples per period where the axis moves fastest).
    pub pitch_range_mm: (f64, f64),
    /// Spike decays φ₀ tried, degrees (default 0.5, 1, 1.5, 2: spikes are
    /// short transients, and wider shapes trade off against the backlash
    /// steps at the same reversals).
    pub spike_widths_deg: Vec<f64>,
    /// Breakaway angles φ_b tried for stick spikes, degrees (default 0.5,
    /// 1, 2, 3, 4, 6: static friction holds an axis past its reversal for
    /// a fraction of a degree on a well-tuned drive and several degrees on
    /// a slow one, as in the paper's Fig. 2). Empty: decays only.
    pub spike_breakaways_deg: Vec<f64>,
    /// Largest servo lag searched, degrees of travel (default 1°: a
    /// position loop of Kv = 10 1/s at 10 mm/s on R = 50 mm lags 1.1°;
    /// faster loops, slower feeds and larger radii lag less). 0: off.
    pub max_lag_deg: f64,
    /// Also compute the minimum-zone circular deviation (default false).
    pub minimum_zone: bool,
}

impl Default for AnalysisConfig {
    fn default() -> AnalysisConfig {
        AnalysisConfig {
            exclude: Vec::new(),
            pitch_range_mm: (2.0, 50.0),
            spike_widths_deg: vec![0.5, 1.0, 1.5, 2.0],
            spike_breakaways_deg: vec![0.5, 1.0, 2.0, 3.0, 4.0, 6.0],
            max_lag_deg: 1.0,
            minimum_zone: false,
        }
    }
}

impl AnalysisConfig {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`FitError::InvalidConfig`].
    pub fn validate(&self) -> Result<(), FitError> {
        let (lo, hi) = self.pitch_range_mm;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo) {
            return Err(FitError::InvalidConfig {
                name: "pitch_range_mm",
                value: lo,
                expected: "0 < low < high",
            });
        }
        if self.spike_widths_deg.is_empty()
            || self.spike_widths_deg.iter().any(|w| !(w.is_finite() && *w > 0.0))
        {
            return Err(FitError::InvalidConfig {
                name: "spike_widths_deg",
                value: f64::NAN,
                expected: "positive degrees",
            });
        }
        if !(self.max_lag_deg.is_finite() && (0.0..90.0).contains(&self.max_lag_deg)) {
            return Err(FitError::InvalidConfig {
                name: "max_lag_deg",
                value: self.max_lag_deg,
                expected: "degrees in [0, 90)",
            });
        }
        if self.spike_breakaways_deg.iter().any(|b| !(b.is_finite() && *b > 0.0 && *b < 90.0)) {
            return Err(FitError::InvalidConfig {
                name: "spike_breakaways_deg",
                value: f64::NAN,
                expected: "degrees between 0 and 90",
            });
        }
        Ok(())
    }
}
