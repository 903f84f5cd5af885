//! The simulated machine: two axes (A and B of the test plane), each an
//! ideal or a servo drive, and the machine errors applied to them.
//!
//! Every error is a parameter with its unit, zero by default, applied to
//! the axis positions by exact geometry; the bar reading is the distance
//! between the two ball centres minus the nominal bar length. Conventions
//! (`docs/simulator.md`), with `u`, `w` the A and B positions relative to
//! the programmed circle centre and R the test radius:
//!
//! * lost motion (backlash): the table follows the nut through a play of
//!   width `b(u)`, `b = backlash_pos_um` at reversals on the + side of the
//!   circle and `backlash_neg_um` on the − side, varying linearly in between;
//! * cyclic error: `u += A·sin(2π·u/p + φ)` per component (phase at the
//!   test centre);
//! * scale: `u ← u·(1 + s·10⁻⁶)`;
//! * straightness of the A axis (bow `δ` peak-to-valley over the test
//!   diameter): `w += δ·(1 − u²/R²)`; of the B axis: `u += δ·(1 − w²/R²)`;
//! * squareness α (µm/m): `u += α·10⁻⁶·w` (α > 0: acute angle between +A
//!   and +B, the 45° diagonal elongated);
//! * vibration: `u += V_A·sin 2πft`, `w += V_B·sin 2πft`;
//! * set-up: the pivot ball sits at `(c_A, c_B)` from the programmed centre;
//! * bar length error `ΔL`: the readings are lower by ΔL;
//! * drift: the readings grow by `k·t` (t from the start of the test);
//! * noise: Gaussian, σ, from a seeded ChaCha8 generator.

use serde::{Deserialize, Serialize};

use crate::drive::{DriveParameters, ServoAxis};
use crate::error::{Must, SimError, check};

/// How an axis follows its reference.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[allow(clippy::large_enum_variant)] // two per machine; boxing buys nothing
pub enum AxisDrive {
    /// The slide is where the interpolator puts it, with no lag.
    Ideal,
    /// The paper's servo drive.
    Servo(ServoAxis),
}

/// One cyclic error component of an axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CyclicError {
    /// Pitch (period in axis position), mm: the screw lead, or an encoder
    /// or scale period.
    pub pitch_mm: f64,
    /// Amplitude (half the peak-to-valley), µm.
    pub amplitude_um: f64,
    /// Phase at the test centre, degrees.
    pub phase_deg: f64,
}

/// The errors of one axis.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AxisErrors {
    /// Lost motion at reversals on the + side of the test circle, µm.
    pub backlash_pos_um: f64,
    /// Lost motion at reversals on the − side of the test circle, µm.
    pub backlash_neg_um: f64,
    /// Cyclic errors.
    #[serde(default)]
    pub cyclic: Vec<CyclicError>,
    /// Scale error, ppm (positive = over-travel).
    pub scale_ppm: f64,
    /// Straightness bow of this axis's travel, peak-to-valley over the test
    /// diameter, µm (error perpendicular to the axis).
    pub straightness_um: f64,
    /// Vibration amplitude along this axis, µm.
    pub vibration_um: f64,
}

impl AxisErrors {
    /// The same lost motion at both reversals.
    pub fn with_backlash_um(mut self, b: f64) -> AxisErrors {
        self.backlash_pos_um = b;
        self.backlash_neg_um = b;
        self
    }
}

/// The machine errors of a test.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MachineErrors {
    /// The A axis (X in XY).
    pub a: AxisErrors,
    /// The B axis (Y in XY).
    pub b: AxisErrors,
    /// Squareness of B to A, µm/m.
    pub squareness_um_per_m: f64,
    /// Vibration frequency, Hz.
    pub vibration_hz: f64,
    /// Pivot position along A from the programmed centre, mm.
    pub centre_offset_a_mm: f64,
    /// Pivot position along B from the programmed centre, mm.
    pub centre_offset_b_mm: f64,
    /// Bar length error ΔL, µm (readings lower by ΔL).
    pub bar_length_error_um: f64,
    /// Thermal drift of the readings, µm/min.
    pub drift_um_per_min: f64,
    /// Measurement noise σ, µm.
    pub noise_um: f64,
}

/// A simulated machine: the two drives of the plane and its errors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    /// The A axis drive.
    pub a: AxisDrive,
    /// The B axis drive.
    pub b: AxisDrive,
    /// The errors.
    pub errors: MachineErrors,
}

impl Machine {
    /// Two ideal axes, no errors.
    pub fn ideal() -> Machine {
        Machine { a: AxisDrive::Ideal, b: AxisDrive::Ideal, errors: MachineErrors::default() }
    }

    /// Two servo axes, no friction, no errors.
    pub fn servo(axis: ServoAxis) -> Machine {
        Machine {
            a: AxisDrive::Servo(axis.clone()),
            b: AxisDrive::Servo(axis),
            errors: MachineErrors::default(),
        }
    }

    /// Makes the B axis lag the A axis by `dt_ms` more (servo mismatch), by
    /// lowering its Kp so that `1/K_B − 1/K_A = Δt`. Ideal axes are left alone.
    pub fn with_servo_mismatch_ms(mut self, dt_ms: f64) -> Machine {
        if let (AxisDrive::Servo(a), AxisDrive::Servo(b)) = (&self.a, &mut self.b) {
            let k_a = a.params.closed_loop(a.controller.kp).k_per_s;
            let k_b = 1.0 / (1.0 / k_a + dt_ms * 1e-3);
            b.controller.kp *= k_b / b.params.closed_loop(b.controller.kp).k_per_s;
        }
        self
    }

    /// Checks every parameter.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] naming the first bad one.
    pub fn validate(&self) -> Result<(), SimError> {
        for d in [&self.a, &self.b] {
            if let AxisDrive::Servo(s) = d {
                s.validate()?;
            }
        }
        let e = &self.errors;
        let mut finite: Vec<(&'static str, f64)> = vec![
            ("squareness_um_per_m", e.squareness_um_per_m),
            ("vibration_hz", e.vibration_hz),
            ("centre_offset_a_mm", e.centre_offset_a_mm),
            ("centre_offset_b_mm", e.centre_offset_b_mm),
            ("bar_length_error_um", e.bar_length_error_um),
            ("drift_um_per_min", e.drift_um_per_min),
            ("noise_um", e.noise_um),
        ];
        for ax in [&e.a, &e.b] {
            finite.extend([
                ("backlash_pos_um", ax.backlash_pos_um),
                ("backlash_neg_um", ax.backlash_neg_um),
                ("scale_ppm", ax.scale_ppm),
                ("straightness_um", ax.straightness_um),
                ("vibration_um", ax.vibration_um),
            ]);
            for c in &ax.cyclic {
                finite.extend([("amplitude_um", c.amplitude_um), ("phase_deg", c.phase_deg)]);
                if !(c.pitch_mm.is_finite() && c.pitch_mm > 0.0) {
                    return Err(SimError::InvalidParameter {
                        name: "pitch_mm",
                        value: c.pitch_mm,
                        expected: "a positive number",
                    });
                }
            }
        }
        check(Must::Finite, &finite)?;
        check(
            Must::NonNegative,
            &[
                ("noise_um", e.noise_um),
                ("backlash_pos_um", e.a.backlash_pos_um.min(e.b.backlash_pos_um)),
                ("backlash_neg_um", e.a.backlash_neg_um.min(e.b.backlash_neg_um)),
            ],
        )?;
        Ok(())
    }
}

/// A modern axis ([`modern_axis`]) with loop gain `k_per_s` (1/s, P only)
/// and static friction `static_nm` (N·m), no Coulomb friction.
pub fn modern_axis_with(k_per_s: f64, static_nm: f64) -> ServoAxis {
    let mut a = modern_axis();
    a.controller = crate::drive::Controller { kp: a.params.kp_for_loop_gain(k_per_s), kd: 0.0 };
    a.friction = crate::drive::Friction { coulomb_nm: 0.0, static_nm };
    a
}

/// The machine that is not the paper's, on which `demo --loop` and the
/// tuning ground truth close the loop: modern axes of Kv 24 and 20 1/s,
/// static friction 0.08 and 0.05 N·m, lost motion 3 and 2 µm, squareness
/// 10 µm/m, noise 0.1 µm.
pub fn loop_example() -> Machine {
    Machine {
        a: AxisDrive::Servo(modern_axis_with(24.0, 0.08)),
        b: AxisDrive::Servo(modern_axis_with(20.0, 0.05)),
        errors: MachineErrors {
            a: AxisErrors::default().with_backlash_um(3.0),
            b: AxisErrors::default().with_backlash_um(2.0),
            squareness_um_per_m: 10.0,
            noise_um: 0.1,
            ..MachineErrors::default()
        },
    }
}

/// A modern drive for healthy-machine scenarios: the paper's motor and
/// screw, a 1 ms controller, a 24-bit DAC and a fine encoder (1 nm BLU),
/// with Kp for ξ = 0.707.
pub fn modern_axis() -> ServoAxis {
    let params = DriveParameters {
        sampling_period_s: 0.001,
        encoder_pulses_per_rev: 5_000_000.0,
        dac_bits: 24,
        ..DriveParameters::paper_table_1()
    };
    ServoAxis {
        controller: crate::drive::Controller { kp: params.kp_for_damping(0.707), kd: 0.0 },
        params,
        friction: crate::drive::Friction::default(),
        load_force_n: 0.0,
    }
}
