//! Thresholds above which a finding is reported as exceeding, and the
//! machine facts some rules need. Defaults are documented on each field and
//! in `docs/diagnostics.md`; a user gives their own as JSON with any subset
//! of the fields (`ballbar analyse --tolerances FILE`).

use serde::{Deserialize, Serialize};

use crate::error::DiagnoseError;

/// Thresholds (each in the unit its name carries) and machine facts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tolerances {
    /// Cyclic error amplitude, µm (default 2).
    pub cyclic_error_um: f64,
    /// Backlash at either reversal, magnitude, µm (default 3).
    pub backlash_um: f64,
    /// Reversal spike height, µm (default 3).
    pub reversal_spike_um: f64,
    /// Squareness, magnitude, µm/m (default 20).
    pub squareness_um_per_m: f64,
    /// Scale mismatch, magnitude, µm (default 3).
    pub scale_mismatch_um: f64,
    /// Straightness bow, magnitude, µm (default 2).
    pub straightness_um: f64,
    /// Servo mismatch, magnitude, ms (default 0.3).
    pub servo_mismatch_ms: f64,
    /// Lateral play, magnitude, µm (default 2).
    pub lateral_play_um: f64,
    /// Stick-slip: stick spike height, µm (default 3).
    pub stick_slip_um: f64,
    /// Vibration: robust RMS of what the model leaves, µm (default 1).
    pub vibration_rms_um: f64,
    /// Master–slave changeover: step at the 45° diagonals, µm (default 2).
    pub changeover_step_um: f64,
    /// Centring: centre offset, magnitude, µm (default 200).
    pub centre_offset_um: f64,
    /// Bar length: mean radius offset, magnitude, µm (default 3).
    pub bar_length_um: f64,
    /// Drift over the test's runs, magnitude, µm (default 0.5).
    pub drift_um: f64,
    /// Tri-lobe: third harmonic that differs between the runs, µm (default 1).
    pub tri_lobe_um: f64,
    /// Screw lead of the A and B axes, mm, when known (default: unknown).
    /// A cyclic pitch within 3 % of it points to the screw or its encoder
    /// mounting; another pitch to a scale or encoder interpolation.
    pub screw_lead_mm: [Option<f64>; 2],
    /// The acceptance tolerance on the largest per-run circular deviation
    /// G, µm, when the test is to pass or fail (default: none).
    pub circular_deviation_um: Option<f64>,
}

impl Default for Tolerances {
    fn default() -> Tolerances {
        Tolerances {
            cyclic_error_um: 2.0,
            backlash_um: 3.0,
            reversal_spike_um: 3.0,
            squareness_um_per_m: 20.0,
            scale_mismatch_um: 3.0,
            straightness_um: 2.0,
            servo_mismatch_ms: 0.3,
            lateral_play_um: 2.0,
            stick_slip_um: 3.0,
            vibration_rms_um: 1.0,
            changeover_step_um: 2.0,
            centre_offset_um: 200.0,
            bar_length_um: 3.0,
            drift_um: 0.5,
            tri_lobe_um: 1.0,
            screw_lead_mm: [None, None],
            circular_deviation_um: None,
        }
    }
}

impl Tolerances {
    /// Reads tolerances from JSON; fields left out keep their defaults.
    ///
    /// # Errors
    /// [`DiagnoseError::Tolerances`] with the line and column of the fault,
    /// [`DiagnoseError::InvalidOption`] for a negative or non-finite value.
    pub fn from_json(text: &str) -> Result<Tolerances, DiagnoseError> {
        let t: Tolerances = serde_json::from_str(text).map_err(|e| DiagnoseError::Tolerances {
            message: e.to_string().split(" at line").next().unwrap_or_default().to_string(),
            line: e.line(),
            column: e.column(),
        })?;
        t.validate()?;
        Ok(t)
    }

    /// Checks that every threshold is finite and not negative.
    ///
    /// # Errors
    /// [`DiagnoseError::InvalidOption`] naming the first bad one.
    pub fn validate(&self) -> Result<(), DiagnoseError> {
        let all = [
            ("cyclic_error_um", self.cyclic_error_um),
            ("backlash_um", self.backlash_um),
            ("reversal_spike_um", self.reversal_spike_um),
            ("squareness_um_per_m", self.squareness_um_per_m),
            ("scale_mismatch_um", self.scale_mismatch_um),
            ("straightness_um", self.straightness_um),
            ("servo_mismatch_ms", self.servo_mismatch_ms),
            ("lateral_play_um", self.lateral_play_um),
            ("stick_slip_um", self.stick_slip_um),
            ("vibration_rms_um", self.vibration_rms_um),
            ("changeover_step_um", self.changeover_step_um),
            ("centre_offset_um", self.centre_offset_um),
            ("bar_length_um", self.bar_length_um),
            ("drift_um", self.drift_um),
            ("tri_lobe_um", self.tri_lobe_um),
        ];
        if let Some((name, value)) = all.into_iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
            return Err(DiagnoseError::InvalidOption {
                name,
                value,
                expected: "a finite value ≥ 0",
            });
        }
        if let Some(g) = self.circular_deviation_um.filter(|g| !(g.is_finite() && *g > 0.0)) {
            return Err(DiagnoseError::InvalidOption {
                name: "circular_deviation_um",
                value: g,
                expected: "a positive tolerance in µm",
            });
        }
        for lead in self.screw_lead_mm.into_iter().flatten() {
            if !(lead.is_finite() && lead > 0.0) {
                return Err(DiagnoseError::InvalidOption {
                    name: "screw_lead_mm",
                    value: lead,
                    expected: "a positive lead in mm",
                });
            }
        }
        Ok(())
    }
}
