//! The paper's feed drive: DC servo motor with a tachometer velocity loop,
//! a numeric position loop with zero-order holds, a ball screw.
//!
//! Continuous part (eq. 4): `τ·dω/dt = K1·U − K2·M − ω`, `dθ/dt = ω`, slide
//! position `x = Kg·θ`. Discrete part (Fig. 6–8): every `T` the encoder count
//! `N = ⌊Ke·θ⌋` is sampled and held, the position error `e = N_ref − N` (counts)
//! goes through the controller `u = Kp·e + Kd·(e_k − e_{k−1})/T` (eq. 23), is
//! rounded to a DAC code, limited to the converter's range, and held as
//! `U = Kc·u` until the next sample.
//!
//! Between samples the linear part is integrated exactly (the input `U` and
//! the load `M` are constant over a sub-step, so `ω` relaxes exponentially
//! towards `K1·U − K2·M`); a change of sign of `ω` inside a sub-step is found
//! analytically, so Coulomb and static friction switch at the right instant.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::error::{Must, Num, OutOfRange, SimError, check, check_bounds};
use crate::limits::{self, drive as bound};

/// Table 1 of the paper: the experimental feed-drive parameters, plus the
/// amplifier gain and DAC data the text gives.
///
/// Units are in the names. See [`DriveParameters::paper_table_1`] for the
/// reading of the table that reproduces the paper's derived values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveParameters {
    /// Motor rated power, W.
    pub rated_power_w: f64,
    /// Motor rated armature voltage, V.
    pub rated_voltage_v: f64,
    /// Motor rated torque, N·m.
    pub rated_torque_nm: f64,
    /// Motor rated speed, 1/min.
    pub rated_speed_rpm: f64,
    /// Motor instantaneous maximum armature current, A.
    pub max_current_a: f64,
    /// Armature winding resistance `R`, Ω.
    pub armature_resistance_ohm: f64,
    /// Torque constant `Kt`, N·m/A.
    pub torque_constant_nm_per_a: f64,
    /// Velocity (back-EMF) constant `Kv`, V·s/rad.
    pub velocity_constant_v_s_per_rad: f64,
    /// Motor instantaneous maximum angular acceleration, rad/s².
    pub max_angular_acceleration_rad_per_s2: f64,
    /// Rotor inertia `Jm`, kg·m².
    pub rotor_inertia_kg_m2: f64,
    /// Load inertia `Jl` (reflected to the motor), kg·m². This is the inertia
    /// that enters the mechanical time constant τm of eq. (2).
    pub load_inertia_kg_m2: f64,
    /// Viscous friction constant `B`, N·m·s/rad.
    pub viscous_friction_nm_s_per_rad: f64,
    /// Tachometer gain `Kth`, V·s/rad.
    pub tachometer_gain_v_s_per_rad: f64,
    /// Amplifier gain `Ka` (dimensionless; given in the text, not in Table 1).
    pub amplifier_gain: f64,
    /// Lead screw step (lead) `p`, mm.
    pub screw_lead_mm: f64,
    /// Gear ratio `i` (motor to screw).
    pub gear_ratio: f64,
    /// Encoder pulses per revolution of the screw (`Ke = N/2π`).
    pub encoder_pulses_per_rev: f64,
    /// DAC full-scale voltage `U_DAC`, V (the converter spans ±U_DAC).
    pub dac_voltage_v: f64,
    /// DAC bits `n`.
    pub dac_bits: u32,
    /// Mass of the slide, kg.
    pub slide_mass_kg: f64,
    /// Cutting force, N (a load opposing motion; 0 in a ballbar test).
    pub cutting_force_n: f64,
    /// Sampling period of the position loop `T`, s.
    pub sampling_period_s: f64,
}

/// Quantities derived from [`DriveParameters`] by eqs. (2)–(15).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DerivedDrive {
    /// Attenuation factor α of the tachometer loop (dimensionless).
    pub alpha: f64,
    /// Mechanical time constant τm = R·J/(R·B + Kt·Kv), s.
    pub tau_m_s: f64,
    /// Velocity-loop time constant τ = α·τm, s (eq. 3).
    pub tau_s: f64,
    /// Velocity-loop voltage gain K1 = α·Ka·Kt/(R·B + Kt·Kv), rad/(V·s) (eq. 5).
    pub k1_rad_per_v_s: f64,
    /// Load-torque gain K2 = α·R/(R·B + Kt·Kv), rad/(N·m·s) (eq. 6).
    pub k2_rad_per_n_m_s: f64,
    /// DAC gain Kc = 2·U_DAC/2ⁿ, V/bit.
    pub kc_v_per_bit: f64,
    /// Encoder gain Ke = N/2π, pulses/rad (eq. 14).
    pub ke_pulses_per_rad: f64,
    /// Screw gain Kg = i·p/2π, m/rad (eq. 15).
    pub kg_m_per_rad: f64,
    /// Slide travel per encoder count (the BLU), µm.
    pub blu_um: f64,
}

/// The closed position loop as a continuous second-order system (eqs. 17–21).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoop {
    /// Position gain Kp (DAC codes per count).
    pub kp: f64,
    /// Loop gain K = K1·Kp·Kc·Ke, 1/s (eq. 18).
    pub k_per_s: f64,
    /// Damping ratio ξ = 1/(2·√(K·τ)) (eq. 20).
    pub xi: f64,
    /// Natural frequency ωn = √(K/τ), rad/s (eq. 20).
    pub omega_n_rad_per_s: f64,
}

impl DriveParameters {
    /// Table 1 of the paper, in the reading that reproduces its derived
    /// values (`docs/drive-model.md`):
    ///
    /// * the tachometer gain is 0.0668 V·s/rad: the printed 0.00668 gives
    ///   α = 0.84, while 0.0668 gives the paper's α = 0.3441 with its Ka;
    /// * the inertia in τm is the load inertia Jl = 2.583·10⁻³ kg·m² (the
    ///   motor's own Jm gives Table 1's τm ≈ 4 ms, and a Kp near 100, not the
    ///   paper's 10.08);
    /// * the DAC spans ±8 V with 14 bits, Kc = 16 V/2¹⁴ = 9.7656·10⁻⁴ V/bit;
    /// * Ka = 7.8368 as given in the text (eq. 13 cannot give it: see
    ///   [`DriveParameters::eq13_speed_rad_per_s`]).
    pub fn paper_table_1() -> DriveParameters {
        DriveParameters {
            rated_power_w: 300.0,
            rated_voltage_v: 75.0,
            rated_torque_nm: 1.18,
            rated_speed_rpm: 2500.0,
            max_current_a: 40.0,
            armature_resistance_ohm: 1.1,
            torque_constant_nm_per_a: 0.273,
            velocity_constant_v_s_per_rad: 0.273,
            max_angular_acceleration_rad_per_s2: 38_400.0,
            rotor_inertia_kg_m2: 0.270e-3,
            load_inertia_kg_m2: 2.583e-3,
            viscous_friction_nm_s_per_rad: 3.7242e-4,
            tachometer_gain_v_s_per_rad: 0.0668,
            amplifier_gain: 7.8368,
            screw_lead_mm: 5.0,
            gear_ratio: 1.0,
            encoder_pulses_per_rev: 2500.0,
            dac_voltage_v: 8.0,
            dac_bits: 14,
            slide_mass_kg: 30.0,
            cutting_force_n: 1000.0,
            sampling_period_s: 0.01,
        }
    }

    /// Table 1 exactly as printed: tachometer gain 0.00668 V·s/rad and the
    /// motor's rotor inertia in τm. Kept to show, in tests and docs, that this
    /// reading does not give the paper's derived values.
    pub fn paper_table_1_as_printed() -> DriveParameters {
        DriveParameters {
            tachometer_gain_v_s_per_rad: 0.00668,
            load_inertia_kg_m2: 0.270e-3,
            ..DriveParameters::paper_table_1()
        }
    }

    fn denominator(&self) -> f64 {
        self.armature_resistance_ohm * self.viscous_friction_nm_s_per_rad
            + self.torque_constant_nm_per_a * self.velocity_constant_v_s_per_rad
    }

    /// The derived quantities of eqs. (2)–(15).
    pub fn derived(&self) -> DerivedDrive {
        let den = self.denominator();
        let a = self.torque_constant_nm_per_a / den;
        // The tachometer feedback Ka·Kth around the motor attenuates the gain.
        let alpha = 1.0 / (1.0 + self.amplifier_gain * self.tachometer_gain_v_s_per_rad * a);
        let tau_m_s = self.armature_resistance_ohm * self.load_inertia_kg_m2 / den;
        let ke = self.encoder_pulses_per_rev / std::f64::consts::TAU;
        let kg = self.gear_ratio * self.screw_lead_mm * 1e-3 / std::f64::consts::TAU;
        DerivedDrive {
            alpha,
            tau_m_s,
            tau_s: alpha * tau_m_s,
            k1_rad_per_v_s: alpha * self.amplifier_gain * a,
            k2_rad_per_n_m_s: alpha * self.armature_resistance_ohm / den,
            kc_v_per_bit: 2.0 * self.dac_voltage_v / 2f64.powi(self.dac_bits as i32),
            ke_pulses_per_rad: ke,
            kg_m_per_rad: kg,
            blu_um: kg / ke * 1e6,
        }
    }

    /// Position gain for a damping ratio ξ: Kp = 1/(4ξ²·τ·Kc·K1·Ke) (eq. 22).
    pub fn kp_for_damping(&self, xi: f64) -> f64 {
        let d = self.derived();
        1.0 / (4.0 * xi * xi * d.tau_s * d.kc_v_per_bit * d.k1_rad_per_v_s * d.ke_pulses_per_rad)
    }

    /// The controller gain Kp that gives position-loop gain `k_per_s`
    /// (1/s): the loop gain is linear in Kp (`K = K1·Kp·Kc·Ke`).
    pub fn kp_for_loop_gain(&self, k_per_s: f64) -> f64 {
        k_per_s / self.closed_loop(1.0).k_per_s
    }

    /// The continuous closed loop for a position gain Kp (eqs. 17–20).
    pub fn closed_loop(&self, kp: f64) -> ClosedLoop {
        let d = self.derived();
        let k = d.k1_rad_per_v_s * kp * d.kc_v_per_bit * d.ke_pulses_per_rad;
        ClosedLoop {
            kp,
            k_per_s: k,
            xi: 1.0 / (2.0 * (k * d.tau_s).sqrt()),
            omega_n_rad_per_s: (k / d.tau_s).sqrt(),
        }
    }

    /// The steady motor speed of eq. (13) for a voltage `u_v` and a static
    /// load `m_nm`: `ω = α·Ka·Kt/(R·B+Kt·Kv)·U − α·Kt·R/(R·B+Kt·Kv)·M`.
    ///
    /// Eq. (13) was to fix Ka and Kth from "the maximum voltage gives the
    /// maximum speed". With the tachometer gain that gives α, the speed is
    /// bounded by `U/Kth` however large Ka is (119.8 rad/s at U = 8 V, against
    /// the rated 261.8 rad/s), so no reading of Table 1 yields Ka from it; Ka
    /// is taken as the text gives it.
    pub fn eq13_speed_rad_per_s(&self, u_v: f64, m_nm: f64) -> f64 {
        let d = self.derived();
        let den = self.denominator();
        d.k1_rad_per_v_s * u_v
            - d.alpha * self.torque_constant_nm_per_a * self.armature_resistance_ohm / den * m_nm
    }

    /// Checks every parameter against its physical bounds
    /// ([`limits::drive`], `docs/drive-model.md`), then that the derived
    /// quantities are finite and positive.
    ///
    /// # Errors
    /// [`SimError::OutOfRange`] naming the first parameter outside its
    /// range (its field name, value and the range with units);
    /// [`SimError::InvalidParameter`] for a derived quantity that is not.
    pub fn validate(&self) -> Result<(), SimError> {
        check_bounds(&[
            ("rated_power_w", self.rated_power_w, bound::RATED_POWER_W),
            ("rated_voltage_v", self.rated_voltage_v, bound::RATED_VOLTAGE_V),
            ("rated_torque_nm", self.rated_torque_nm, bound::RATED_TORQUE_NM),
            ("rated_speed_rpm", self.rated_speed_rpm, bound::RATED_SPEED_RPM),
            ("max_current_a", self.max_current_a, bound::MAX_CURRENT_A),
            (
                "armature_resistance_ohm",
                self.armature_resistance_ohm,
                bound::ARMATURE_RESISTANCE_OHM,
            ),
            (
                "torque_constant_nm_per_a",
                self.torque_constant_nm_per_a,
                bound::TORQUE_CONSTANT_NM_PER_A,
            ),
            (
                "velocity_constant_v_s_per_rad",
                self.velocity_constant_v_s_per_rad,
                bound::VELOCITY_CONSTANT_V_S_PER_RAD,
            ),
            (
                "max_angular_acceleration_rad_per_s2",
                self.max_angular_acceleration_rad_per_s2,
                bound::MAX_ANGULAR_ACCELERATION_RAD_PER_S2,
            ),
            ("rotor_inertia_kg_m2", self.rotor_inertia_kg_m2, bound::ROTOR_INERTIA_KG_M2),
            ("load_inertia_kg_m2", self.load_inertia_kg_m2, bound::LOAD_INERTIA_KG_M2),
            (
                "viscous_friction_nm_s_per_rad",
                self.viscous_friction_nm_s_per_rad,
                bound::VISCOUS_FRICTION_NM_S_PER_RAD,
            ),
            (
                "tachometer_gain_v_s_per_rad",
                self.tachometer_gain_v_s_per_rad,
                bound::TACHOMETER_GAIN_V_S_PER_RAD,
            ),
            ("amplifier_gain", self.amplifier_gain, bound::AMPLIFIER_GAIN),
            ("screw_lead_mm", self.screw_lead_mm, bound::SCREW_LEAD_MM),
            ("gear_ratio", self.gear_ratio, bound::GEAR_RATIO),
            ("encoder_pulses_per_rev", self.encoder_pulses_per_rev, bound::ENCODER_PULSES_PER_REV),
            ("dac_voltage_v", self.dac_voltage_v, bound::DAC_VOLTAGE_V),
            ("dac_bits", f64::from(self.dac_bits), bound::DAC_BITS),
            ("slide_mass_kg", self.slide_mass_kg, bound::SLIDE_MASS_KG),
            ("cutting_force_n", self.cutting_force_n, bound::CUTTING_FORCE_N),
            ("sampling_period_s", self.sampling_period_s, bound::SAMPLING_PERIOD_S),
        ])?;
        // Within the bounds these cannot fail; the check keeps a future
        // bound from letting a degenerate drive through unnoticed.
        let d = self.derived();
        check(
            Must::Positive,
            &[
                ("tau_s (derived)", d.tau_s),
                ("k1_rad_per_v_s (derived)", d.k1_rad_per_v_s),
                ("k2_rad_per_n_m_s (derived)", d.k2_rad_per_n_m_s),
                ("kc_v_per_bit (derived)", d.kc_v_per_bit),
                ("ke_pulses_per_rad (derived)", d.ke_pulses_per_rad),
                ("kg_m_per_rad (derived)", d.kg_m_per_rad),
            ],
        )
    }

    /// The largest DAC voltage the controller puts out, V: the largest code
    /// `2ⁿ⁻¹ − 1` times Kc.
    pub fn max_output_v(&self) -> f64 {
        let code_max = 2f64.powi(self.dac_bits as i32 - 1) - 1.0;
        code_max * self.derived().kc_v_per_bit
    }

    /// The slide's top speed, mm/s: the steady speed of the velocity loop at
    /// the DAC's largest output against a Coulomb friction `coulomb_nm`
    /// (`Kg·(K1·U_max − K2·M_c)`, eq. 13; 0 when friction wins).
    pub fn top_speed_mm_per_s(&self, coulomb_nm: f64) -> f64 {
        let d = self.derived();
        let omega = d.k1_rad_per_v_s * self.max_output_v() - d.k2_rad_per_n_m_s * coulomb_nm;
        (omega * d.kg_m_per_rad * 1e3).max(0.0)
    }

    /// The largest torque the drive applies at rest, N·m: `K1·U_max/K2`, the
    /// load that holds the velocity loop at zero speed at the DAC's largest
    /// output (what static friction is compared with).
    pub fn max_torque_nm(&self) -> f64 {
        let d = self.derived();
        d.k1_rad_per_v_s * self.max_output_v() / d.k2_rad_per_n_m_s
    }

    /// The plant sampled through the zero-order hold (eq. 22'): from the
    /// held voltage to the encoder count over one period T.
    fn sampled(&self) -> SampledPlant {
        let d = self.derived();
        let tau = d.tau_s;
        let x = self.sampling_period_s / tau;
        // φ1 = x − 1 + e^(−x) and φ0 = 1 − (1 + x)·e^(−x) lose every digit
        // to cancellation when T ≪ τ; their series do not.
        let (phi1, phi0) = if x < 0.5 {
            // term = (−1)^k·x^k/k!, from k = 2.
            let (mut p1, mut p0, mut term) = (0.0, 0.0, -x);
            for k in 2..=24 {
                term *= -x / k as f64;
                p1 += term;
                p0 += term * (k - 1) as f64;
            }
            (p1, p0)
        } else {
            let a = (-x).exp();
            (x - 1.0 + a, 1.0 - (1.0 + x) * a)
        };
        SampledPlant {
            a: (-x).exp(),
            one_minus_a: -(-x).exp_m1(),
            b1: tau * phi1,
            b0: tau * phi0,
            gain_per_s: d.kc_v_per_bit * d.ke_pulses_per_rad * d.k1_rad_per_v_s,
        }
    }

    /// The sampled position loop with `controller`, linearised (no
    /// quantisation, no DAC limit, no friction): its characteristic
    /// polynomial, its largest pole and whether it is stable.
    ///
    /// With `a = e^(−T/τ)` the hold gives the plant
    /// `G(z) = K1·(b1·z + b0)/((z − 1)(z − a))` from volts to motor angle,
    /// `b1 = T − τ(1 − a)`, `b0 = τ(1 − a) − a·T`; the controller (eq. 23)
    /// is `Kc·Ke·((Kp + Kd/T)·z − Kd/T)/z` from the angle to volts. The closed
    /// loop's characteristic polynomial is
    ///
    /// `z·(z − 1)(z − a) + g·((Kp + Kd/T)·z − Kd/T)·(b1·z + b0)`, `g = Kc·Ke·K1`,
    ///
    /// and the loop is stable when all three roots lie inside the unit
    /// circle, decided by Jury's test on terms that keep their digits when
    /// T ≪ τ. The P loop is stable exactly for
    /// `0 < Kp < (1 − a)/(g·b0)` ([`DriveParameters::kp_stability_limit`]).
    pub fn discrete_loop(&self, controller: Controller) -> DiscreteLoop {
        let s = self.sampled();
        let t = self.sampling_period_s;
        let (g, a, b1, b0) = (s.gain_per_s, s.a, s.b1, s.b0);
        let q = controller.kd / t;
        let p = controller.kp + q;
        let c2 = -(1.0 + a) + g * p * b1;
        let c1 = a + g * (p * b0 - q * b1);
        let c0 = -g * q * b0;
        // Jury's conditions for z³ + c2·z² + c1·z + c0, each expanded so that
        // no two numbers near 1 are subtracted: P(1) > 0, P(−1) < 0,
        // |c0| < 1 and 1 − c0² > |c0·c2 − c1|.
        let p_at_1 = g * controller.kp * (b1 + b0);
        let minus_p_at_minus_1 = 2.0 * (1.0 + a) - g * (p + q) * (b1 - b0);
        let common = g * q * b0 * (1.0 + a) - g * g * p * q * b0 * b1 - g * p * b0 + g * q * b1;
        let c0_sq = g * g * q * q * b0 * b0;
        let m_plus = s.one_minus_a + common - c0_sq;
        let m_minus = (1.0 + a) - common - c0_sq;
        let stable = p_at_1 > 0.0
            && minus_p_at_minus_1 > 0.0
            && g * q * b0 < 1.0
            && m_plus > 0.0
            && m_minus > 0.0;
        DiscreteLoop {
            characteristic: [c2, c1, c0],
            largest_pole_magnitude: largest_root_magnitude(c2, c1, c0),
            stable,
        }
    }

    /// The largest Kp for which the sampled P loop (Kd = 0) is stable:
    /// `(1 − a)/(g·b0)` (see [`DriveParameters::discrete_loop`]); 60.006 for
    /// Table 1 at T = 10 ms.
    pub fn kp_stability_limit(&self) -> f64 {
        let s = self.sampled();
        s.one_minus_a / (s.gain_per_s * s.b0)
    }
}

/// The zero-order-hold sampled plant of [`DriveParameters::discrete_loop`].
#[derive(Clone, Copy, Debug)]
struct SampledPlant {
    a: f64,
    one_minus_a: f64,
    b1: f64,
    b0: f64,
    /// g = Kc·Ke·K1, counts per second per DAC code.
    gain_per_s: f64,
}

/// The magnitude of the largest root of `z³ + c2·z² + c1·z + c0`: the real
/// root by bisection inside Cauchy's bound, the other two from the
/// quadratic left after dividing it out.
fn largest_root_magnitude(c2: f64, c1: f64, c0: f64) -> f64 {
    let f = |z: f64| ((z + c2) * z + c1) * z + c0;
    let bound = 1.0 + c2.abs().max(c1.abs()).max(c0.abs());
    if !bound.is_finite() {
        return f64::INFINITY;
    }
    // f(−bound) < 0 < f(bound): every real root lies strictly inside.
    let (mut lo, mut hi) = (-bound, bound);
    for _ in 0..2200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let r = 0.5 * (lo + hi);
    // (z − r)(z² + d1·z + d0); d0 from the constant term when r is large,
    // where that division is the stable one.
    let d1 = c2 + r;
    let d0 = if r.abs() > 1.0 { -c0 / r } else { c1 + r * d1 };
    let disc = d1 * d1 - 4.0 * d0;
    let pair = if disc < 0.0 {
        d0.sqrt()
    } else {
        let q = -0.5 * (d1 + disc.sqrt().copysign(d1));
        if q == 0.0 { 0.0 } else { q.abs().max((d0 / q).abs()) }
    };
    r.abs().max(pair)
}

/// The sampled position loop of [`DriveParameters::discrete_loop`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiscreteLoop {
    /// `[c2, c1, c0]` of the monic characteristic polynomial
    /// `z³ + c2·z² + c1·z + c0`.
    pub characteristic: [f64; 3],
    /// The largest magnitude of its roots (the poles of the closed loop).
    pub largest_pole_magnitude: f64,
    /// True when every pole lies inside the unit circle (Jury's test).
    pub stable: bool,
}

impl DiscreteLoop {
    /// Why the loop is unstable, or `None` when it is stable.
    pub fn instability(&self) -> Option<Instability> {
        (!self.stable).then_some(Instability::PoleOutsideUnitCircle {
            largest_pole_magnitude: self.largest_pole_magnitude,
        })
    }
}

/// Why a position loop is not stable: the analytic verdict on the sampled
/// linear loop, or what ended a simulation that diverged.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "cause", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Instability {
    /// The sampled linear loop has a pole on or outside the unit circle
    /// ([`DriveParameters::discrete_loop`]).
    PoleOutsideUnitCircle {
        /// The largest pole magnitude |z|.
        largest_pole_magnitude: f64,
    },
    /// An axis's following error passed the simulation's limit
    /// ([`limits::FOLLOWING_ERROR_LIMIT_M`], or a share of a circular test's
    /// radius): the loop ran away, or the drive could not follow.
    FollowingError {
        /// When, s from the start of the run.
        time_s: f64,
        /// The following error reached, mm.
        following_error_mm: f64,
        /// The limit, mm.
        limit_mm: f64,
    },
    /// The simulated state became NaN or infinite.
    NonFinite {
        /// When, s from the start of the run.
        time_s: f64,
    },
}

impl fmt::Display for Instability {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Instability::PoleOutsideUnitCircle { largest_pole_magnitude } => write!(
                f,
                "the sampled position loop has a pole at |z| = {largest_pole_magnitude:.6} (stable needs every |z| < 1)"
            ),
            Instability::FollowingError { time_s, following_error_mm, limit_mm } => write!(
                f,
                "the following error reached {} mm at t = {time_s:.3} s, beyond the {} mm limit (the loop runs away or the drive cannot follow)",
                Num(following_error_mm),
                Num(limit_mm)
            ),
            Instability::NonFinite { time_s } => {
                write!(f, "the simulated state became non-finite at t = {time_s:.3} s")
            }
        }
    }
}

/// The numeric position controller: P, or PD with `D = Kd·(z − 1)/(T·z)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Controller {
    /// Proportional gain Kp, DAC codes per count.
    pub kp: f64,
    /// Derivative gain Kd, DAC codes·s per count.
    pub kd: f64,
}

impl Controller {
    /// The paper's uncompensated controller: Kp for ξ = 0.707, no D.
    pub fn paper_uncompensated(params: &DriveParameters) -> Controller {
        Controller { kp: params.kp_for_damping(0.707), kd: 0.0 }
    }

    /// The paper's remedy: Kp = 25, Kd = 0.1.
    pub const PAPER_COMPENSATED: Controller = Controller { kp: 25.0, kd: 0.1 };

    /// Checks both gains against their bounds ([`limits::drive::KP`],
    /// [`limits::drive::KD`]).
    ///
    /// # Errors
    /// [`OutOfRange`] naming `kp` or `kd`.
    pub fn validate(&self) -> Result<(), OutOfRange> {
        check_bounds(&[("kp", self.kp, bound::KP), ("kd", self.kd, bound::KD)])
    }
}

/// Friction at the motor shaft (the load torque through K2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Friction {
    /// Coulomb (sliding) friction torque, N·m, opposing motion.
    pub coulomb_nm: f64,
    /// Static (breakaway) friction torque, N·m: at rest the axis stays put
    /// until the drive's torque exceeds it. Values below `coulomb_nm` act as
    /// `coulomb_nm`.
    pub static_nm: f64,
}

impl Friction {
    /// Checks both torques against their bounds.
    ///
    /// # Errors
    /// [`OutOfRange`] naming `coulomb_nm` or `static_nm`.
    pub fn validate(&self) -> Result<(), OutOfRange> {
        check_bounds(&[
            ("coulomb_nm", self.coulomb_nm, bound::COULOMB_NM),
            ("static_nm", self.static_nm, bound::STATIC_NM),
        ])
    }
}

/// One servo axis: drive, controller, friction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ServoAxis {
    /// The drive parameters.
    pub params: DriveParameters,
    /// The position controller.
    pub controller: Controller,
    /// Friction at the shaft.
    pub friction: Friction,
    /// A load force opposing motion (cutting), N; 0 in a ballbar test.
    pub load_force_n: f64,
}

impl ServoAxis {
    /// The paper's axis with the uncompensated controller and no friction.
    pub fn paper() -> ServoAxis {
        let params = DriveParameters::paper_table_1();
        ServoAxis {
            controller: Controller::paper_uncompensated(&params),
            params,
            friction: Friction::default(),
            load_force_n: 0.0,
        }
    }

    /// Checks parameters, controller, friction and load against their
    /// bounds.
    ///
    /// # Errors
    /// [`SimError::OutOfRange`] (or [`SimError::InvalidParameter`] for a
    /// derived quantity), naming the first bad value.
    pub fn validate(&self) -> Result<(), SimError> {
        self.params.validate()?;
        self.controller.validate()?;
        self.friction.validate()?;
        bound::LOAD_FORCE_N.check("load_force_n", self.load_force_n)?;
        Ok(())
    }

    /// The sampled position loop of this axis
    /// ([`DriveParameters::discrete_loop`]).
    pub fn discrete_loop(&self) -> DiscreteLoop {
        self.params.discrete_loop(self.controller)
    }
}

/// The running state of one servo axis, stepped by [`AxisSim::advance`].
#[derive(Clone, Debug)]
pub(crate) struct AxisSim {
    k1: f64,
    k2: f64,
    tau: f64,
    kc: f64,
    ke: f64,
    kg: f64,
    period: f64,
    kp: f64,
    kd: f64,
    code_max: f64,
    coulomb: f64,
    stat: f64,
    load: f64,
    /// Motor speed ω, rad/s.
    pub omega: f64,
    /// Motor angle θ, rad (slide position = Kg·θ).
    pub theta: f64,
    stuck: bool,
    prev_error: Option<f64>,
    u_volts: f64,
    /// The following error that ends a run as diverged, m.
    limit_m: f64,
}

impl AxisSim {
    /// A drive at rest at slide position `x0_m`, locked on it; a following
    /// error beyond `limit_m` ends the run ([`AxisSim::sample`]).
    pub(crate) fn new(axis: &ServoAxis, x0_m: f64, limit_m: f64) -> AxisSim {
        let d = axis.params.derived();
        AxisSim {
            k1: d.k1_rad_per_v_s,
            k2: d.k2_rad_per_n_m_s,
            tau: d.tau_s,
            kc: d.kc_v_per_bit,
            ke: d.ke_pulses_per_rad,
            kg: d.kg_m_per_rad,
            period: axis.params.sampling_period_s,
            kp: axis.controller.kp,
            kd: axis.controller.kd,
            code_max: 2f64.powi(axis.params.dac_bits as i32 - 1) - 1.0,
            coulomb: axis.friction.coulomb_nm,
            stat: axis.friction.static_nm.max(axis.friction.coulomb_nm),
            // A force F on the slide is a torque F·Kg at the motor (F·v = M·ω).
            load: axis.load_force_n * d.kg_m_per_rad,
            omega: 0.0,
            theta: x0_m / d.kg_m_per_rad,
            stuck: true,
            prev_error: None,
            u_volts: 0.0,
            limit_m,
        }
    }

    /// Slide (nut) position, m.
    pub(crate) fn position_m(&self) -> f64 {
        self.kg * self.theta
    }

    /// A controller sample at `t_s`: reads the encoder, updates the held
    /// DAC voltage.
    ///
    /// # Errors
    /// The [`Instability`] that ends the run: a state that is no longer
    /// finite, or a following error beyond the limit.
    pub(crate) fn sample(&mut self, t_s: f64, reference_m: f64) -> Result<(), Instability> {
        if !(self.theta.is_finite() && self.omega.is_finite() && self.u_volts.is_finite()) {
            return Err(Instability::NonFinite { time_s: t_s });
        }
        let following_m = reference_m - self.position_m();
        if following_m.abs() > self.limit_m {
            return Err(Instability::FollowingError {
                time_s: t_s,
                following_error_mm: following_m.abs() * 1e3,
                limit_mm: self.limit_m * 1e3,
            });
        }
        let counts = (self.ke * self.theta).floor();
        let ref_counts = (self.ke * reference_m / self.kg).round();
        let e = ref_counts - counts;
        let de = self.prev_error.map_or(0.0, |p| e - p);
        self.prev_error = Some(e);
        let code =
            (self.kp * e + self.kd * de / self.period).round().clamp(-self.code_max, self.code_max);
        self.u_volts = code * self.kc;
        Ok(())
    }

    /// The torque the drive applies at rest, N·m: the load that would hold
    /// the velocity loop at zero speed, `K1·U/K2`.
    fn drive_torque_nm(&self) -> f64 {
        self.k1 * self.u_volts / self.k2
    }

    /// Integrates the continuous part over `h` seconds with the held voltage.
    pub(crate) fn advance(&mut self, mut h: f64) {
        // At most a few friction events per sub-step; the bound keeps a
        // chattering case from looping.
        for _ in 0..8 {
            if h <= 0.0 {
                return;
            }
            if self.stuck {
                let m = self.drive_torque_nm();
                if m.abs() <= self.stat {
                    return;
                }
                self.stuck = false;
                self.omega = 0.0;
                // Break away in the direction of the drive torque.
                let s = m.signum();
                let target = self.k1 * self.u_volts - self.k2 * (self.coulomb + self.load) * s;
                if target * s <= 0.0 {
                    // Sliding friction alone would stop it again at once.
                    self.stuck = true;
                    return;
                }
                self.omega = f64::EPSILON.copysign(s);
                continue;
            }
            let s = self.omega.signum();
            let target = self.k1 * self.u_volts - self.k2 * (self.coulomb + self.load) * s;
            let a = (-h / self.tau).exp();
            let w_end = target + (self.omega - target) * a;
            if w_end * s > 0.0 {
                self.theta += target * h + (self.omega - target) * self.tau * (1.0 - a);
                self.omega = w_end;
                return;
            }
            // ω reaches zero inside the step, at t* = τ·ln((ω0 − target)/(−target)).
            // A NaN here (a degenerate drive) ends the sub-step rather than
            // poisoning `h`; the next sample reports the state.
            let t_star = self.tau * ((self.omega - target) / (-target)).ln();
            let t_star = if t_star.is_nan() { h } else { t_star.clamp(0.0, h) };
            let a_star = (-t_star / self.tau).exp();
            self.theta += target * t_star + (self.omega - target) * self.tau * (1.0 - a_star);
            self.omega = 0.0;
            self.stuck = true;
            h -= t_star;
        }
    }
}

/// The paper's movement cycle (Fig. 9): accelerate, constant feed,
/// decelerate, reverse, the same backwards, stop.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MovementCycle {
    /// Travel of each stroke, mm.
    pub stroke_mm: f64,
    /// Feed, mm/min.
    pub feed_mm_per_min: f64,
    /// Acceleration and deceleration, mm/s².
    pub acceleration_mm_per_s2: f64,
    /// Time at rest before the start and after the end, s.
    pub rest_s: f64,
    /// Integration sub-step, s (the controller period is divided into whole
    /// sub-steps no longer than this).
    pub step_s: f64,
}

impl MovementCycle {
    /// The cycle's simulated time, s: two rests and two strokes.
    pub fn duration_s(&self) -> f64 {
        let v = self.feed_mm_per_min / 60.0;
        2.0 * self.rest_s + 2.0 * stroke_duration_s(self.stroke_mm, v, self.acceleration_mm_per_s2)
    }

    /// The sub-steps (records) the cycle takes on a drive sampled every
    /// `sampling_period_s` (infinite or NaN for values no simulation takes).
    pub fn sub_steps(&self, sampling_period_s: f64) -> f64 {
        sub_steps(self.duration_s(), sampling_period_s, self.step_s).0
    }
}

/// The sub-steps of a simulation of `duration_s` whose controller samples
/// every `period_s`, each period split into `n = ⌈T/step⌉` whole sub-steps
/// no longer than `step_s`: `(⌈duration/T⌉·n, n)`. In floating point, so
/// that no value can overflow before it is checked.
pub(crate) fn sub_steps(duration_s: f64, period_s: f64, step_s: f64) -> (f64, f64) {
    let n_sub = (period_s / step_s).ceil().max(1.0);
    ((duration_s / period_s).ceil() * n_sub, n_sub)
}

/// The sub-steps (records) of [`step_response`] for a drive sampled every
/// `sampling_period_s`.
pub fn step_response_sub_steps(sampling_period_s: f64, duration_s: f64, sub_step_s: f64) -> f64 {
    sub_steps(duration_s, sampling_period_s, sub_step_s).0
}

/// Refuses a simulation that keeps a record per sub-step when it would
/// take more than [`limits::MAX_RECORDED_STEPS`].
fn check_recorded(what: &'static str, steps: f64, duration_s: f64, h: f64) -> Result<(), SimError> {
    // NaN fails the comparison too.
    if steps <= limits::MAX_RECORDED_STEPS as f64 {
        Ok(())
    } else {
        Err(SimError::TooLong {
            what,
            sub_steps: steps,
            duration_s,
            step_s: h,
            limit: limits::MAX_RECORDED_STEPS,
        })
    }
}

impl Default for MovementCycle {
    /// 20 mm strokes at 1000 mm/min, 100 mm/s², 0.2 s rest, 0.1 ms steps.
    fn default() -> MovementCycle {
        MovementCycle {
            stroke_mm: 20.0,
            feed_mm_per_min: 1000.0,
            acceleration_mm_per_s2: 100.0,
            rest_s: 0.2,
            step_s: 1e-4,
        }
    }
}

/// The reference of one stroke: trapezoidal velocity, position at `t`, mm.
fn stroke_position_mm(t: f64, stroke: f64, v: f64, a: f64) -> f64 {
    let t_acc = v / a;
    let d_acc = 0.5 * a * t_acc * t_acc;
    if 2.0 * d_acc >= stroke {
        // Triangular profile.
        let t_half = (stroke / a).sqrt();
        if t <= t_half {
            0.5 * a * t * t
        } else {
            let tt = (2.0 * t_half - t).max(0.0);
            stroke - 0.5 * a * tt * tt
        }
    } else {
        let t_const = (stroke - 2.0 * d_acc) / v;
        if t <= t_acc {
            0.5 * a * t * t
        } else if t <= t_acc + t_const {
            d_acc + v * (t - t_acc)
        } else {
            let tt = (2.0 * t_acc + t_const - t).max(0.0);
            stroke - 0.5 * a * tt * tt
        }
    }
}

fn stroke_duration_s(stroke: f64, v: f64, a: f64) -> f64 {
    let t_acc = v / a;
    if a * t_acc * t_acc >= stroke {
        2.0 * (stroke / a).sqrt()
    } else {
        2.0 * t_acc + (stroke - a * t_acc * t_acc) / v
    }
}

/// The result of a movement cycle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CycleResult {
    /// Time of each record, s.
    pub time_s: Vec<f64>,
    /// Reference position, mm.
    pub reference_mm: Vec<f64>,
    /// Slide position, mm.
    pub position_mm: Vec<f64>,
    /// Time from the reference turning to the slide starting back, ms.
    ///
    /// The reference turns at the end of the first stroke; the slide starts
    /// back when it has left its extreme position by more than 0.1 µm.
    pub reversal_lag_ms: f64,
    /// Largest |reference − position| over the cycle, µm.
    pub peak_following_error_um: f64,
    /// Overshoot of the slide beyond the reference's turning point, µm.
    pub reversal_overshoot_um: f64,
}

/// Runs the paper's movement cycle on one axis.
///
/// # Errors
/// [`SimError::OutOfRange`] or [`SimError::InvalidParameter`] for bad drive
/// or cycle values; [`SimError::TooLong`] when the cycle would take more
/// than [`limits::MAX_RECORDED_STEPS`] sub-steps (checked before anything
/// is allocated); [`SimError::Diverged`] when the state becomes non-finite
/// or the following error passes [`limits::FOLLOWING_ERROR_LIMIT_M`].
pub fn movement_cycle(axis: &ServoAxis, cycle: &MovementCycle) -> Result<CycleResult, SimError> {
    axis.validate()?;
    check(
        Must::Positive,
        &[
            ("stroke_mm", cycle.stroke_mm),
            ("feed_mm_per_min", cycle.feed_mm_per_min),
            ("acceleration_mm_per_s2", cycle.acceleration_mm_per_s2),
            ("step_s", cycle.step_s),
        ],
    )?;
    check(Must::NonNegative, &[("rest_s", cycle.rest_s)])?;
    let v = cycle.feed_mm_per_min / 60.0;
    let a = cycle.acceleration_mm_per_s2;
    let t_stroke = stroke_duration_s(cycle.stroke_mm, v, a);
    let reference = |t: f64| -> f64 {
        let t = t - cycle.rest_s;
        if t <= 0.0 {
            0.0
        } else if t <= t_stroke {
            stroke_position_mm(t, cycle.stroke_mm, v, a)
        } else {
            cycle.stroke_mm
                - stroke_position_mm((t - t_stroke).min(t_stroke), cycle.stroke_mm, v, a)
        }
    };
    let t_turn = cycle.rest_s + t_stroke;
    let t_end = 2.0 * cycle.rest_s + 2.0 * t_stroke;
    let period = axis.params.sampling_period_s;
    let (steps, n_sub) = sub_steps(t_end, period, cycle.step_s);
    check_recorded("movement cycle", steps, t_end, period / n_sub)?;
    // Both below the limit now, so the conversions are exact.
    let n_sub = n_sub as usize;
    let h = period / n_sub as f64;
    let n_ticks = (t_end / period).ceil() as usize;
    let mut sim = AxisSim::new(axis, 0.0, limits::FOLLOWING_ERROR_LIMIT_M);
    let diverged = |instability| SimError::Diverged { what: "movement cycle", instability };
    let mut out = CycleResult {
        time_s: Vec::with_capacity(n_ticks * n_sub + 1),
        reference_mm: Vec::with_capacity(n_ticks * n_sub + 1),
        position_mm: Vec::with_capacity(n_ticks * n_sub + 1),
        reversal_lag_ms: 0.0,
        peak_following_error_um: 0.0,
        reversal_overshoot_um: 0.0,
    };
    for k in 0..n_ticks {
        let t0 = k as f64 * period;
        sim.sample(t0, reference(t0) * 1e-3).map_err(diverged)?;
        for j in 0..n_sub {
            let t = t0 + j as f64 * h;
            out.time_s.push(t);
            out.reference_mm.push(reference(t));
            out.position_mm.push(sim.position_m() * 1e3);
            sim.advance(h);
        }
    }
    out.peak_following_error_um = out
        .reference_mm
        .iter()
        .zip(&out.position_mm)
        .map(|(r, x)| (r - x).abs() * 1e3)
        .fold(0.0, f64::max);
    // The slide's extreme near the turn: search from the turn to the end of
    // the second stroke's acceleration.
    let i_turn = out.time_s.partition_point(|&t| t < t_turn);
    let (i_max, x_max) = out.position_mm[i_turn.saturating_sub(n_sub * 10)..]
        .iter()
        .enumerate()
        .fold((0, f64::MIN), |(bi, bx), (i, &x)| if x > bx { (i, x) } else { (bi, bx) });
    let i_max = i_max + i_turn.saturating_sub(n_sub * 10);
    let i_depart = out.position_mm[i_max..]
        .iter()
        .position(|&x| x < x_max - 1e-4)
        .map_or(out.position_mm.len() - 1, |i| i + i_max);
    out.reversal_lag_ms = (out.time_s[i_depart] - t_turn) * 1e3;
    out.reversal_overshoot_um = (x_max - cycle.stroke_mm) * 1e3;
    Ok(out)
}

/// The response of the position loop to a step of the reference.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepResponse {
    /// Time of each record, s.
    pub time_s: Vec<f64>,
    /// Slide position, mm.
    pub position_mm: Vec<f64>,
    /// Overshoot beyond the step, in percent of the step.
    pub overshoot_percent: f64,
    /// Number of times the position crosses the step's final value.
    pub crossings: usize,
    /// Time after which the position stays within 2 % of the step, s.
    pub settling_time_s: f64,
}

impl StepResponse {
    /// True when the position is within 2 % of the step at the end of the
    /// simulation, so that [`StepResponse::settling_time_s`] is a settling
    /// time and not merely the end.
    pub fn settled(&self) -> bool {
        self.time_s.last().is_some_and(|&end| self.settling_time_s < end)
    }
}

/// Simulates a position step of `step_mm` for `duration_s`.
///
/// # Errors
/// [`SimError::OutOfRange`] or [`SimError::InvalidParameter`] for bad
/// values; [`SimError::TooLong`] beyond [`limits::MAX_RECORDED_STEPS`]
/// sub-steps (checked before anything is allocated);
/// [`SimError::Diverged`] when the state becomes non-finite or the slide
/// runs more than [`limits::FOLLOWING_ERROR_LIMIT_M`] beyond the step.
pub fn step_response(
    axis: &ServoAxis,
    step_mm: f64,
    duration_s: f64,
    sub_step_s: f64,
) -> Result<StepResponse, SimError> {
    axis.validate()?;
    check(
        Must::Positive,
        &[("step_mm", step_mm), ("duration_s", duration_s), ("sub_step_s", sub_step_s)],
    )?;
    let period = axis.params.sampling_period_s;
    let (steps, n_sub) = sub_steps(duration_s, period, sub_step_s);
    check_recorded("step response", steps, duration_s, period / n_sub)?;
    let n_sub = n_sub as usize;
    let h = period / n_sub as f64;
    let n_ticks = (duration_s / period).ceil() as usize;
    // The step itself is a following error at the start.
    let limit_m = limits::FOLLOWING_ERROR_LIMIT_M + step_mm * 1e-3;
    let mut sim = AxisSim::new(axis, 0.0, limit_m);
    let (mut time_s, mut position_mm) = (Vec::new(), Vec::new());
    for k in 0..n_ticks {
        let t = k as f64 * period;
        sim.sample(t, step_mm * 1e-3)
            .map_err(|instability| SimError::Diverged { what: "step response", instability })?;
        for j in 0..n_sub {
            time_s.push(k as f64 * period + j as f64 * h);
            position_mm.push(sim.position_m() * 1e3);
            sim.advance(h);
        }
    }
    let peak = position_mm.iter().copied().fold(f64::MIN, f64::max);
    let overshoot_percent = ((peak - step_mm) / step_mm * 100.0).max(0.0);
    let crossings =
        position_mm.windows(2).filter(|w| (w[0] - step_mm) * (w[1] - step_mm) < 0.0).count();
    let settle = position_mm.iter().rposition(|x| (x - step_mm).abs() > 0.02 * step_mm);
    let settling_time_s = settle.map_or(0.0, |i| time_s[(i + 1).min(time_s.len() - 1)]);
    Ok(StepResponse { time_s, position_mm, overshoot_percent, crossings, settling_time_s })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A drive with no quantisation to speak of: a very fine encoder and DAC.
    fn fine(period_s: f64) -> ServoAxis {
        let mut a = ServoAxis::paper();
        a.params.encoder_pulses_per_rev = 1e10;
        a.params.dac_bits = 32;
        a.params.dac_voltage_v = 1e4;
        a.params.sampling_period_s = period_s;
        a
    }

    #[test]
    fn velocity_loop_follows_the_closed_form_step_of_eq_11() {
        // ω(t) = (K1·U − K2·M)(1 − e^(−t/τ)) for a step U and a load M.
        let mut axis = ServoAxis::paper();
        axis.friction = Friction { coulomb_nm: 0.2, static_nm: 0.0 };
        let d = axis.params.derived();
        let mut sim = AxisSim::new(&axis, 0.0, limits::FOLLOWING_ERROR_LIMIT_M);
        sim.u_volts = 2.0;
        let (h, n) = (1e-3, 100);
        let mut worst: f64 = 0.0;
        for k in 1..=n {
            sim.advance(h);
            let t = k as f64 * h;
            let exact =
                (d.k1_rad_per_v_s * 2.0 - d.k2_rad_per_n_m_s * 0.2) * (1.0 - (-t / d.tau_s).exp());
            worst = worst.max((sim.omega - exact).abs());
        }
        // The sub-step is integrated exactly: only rounding remains.
        assert!(worst < 1e-9, "worst speed error {worst} rad/s");
        let w_inf = d.k1_rad_per_v_s * 2.0 - d.k2_rad_per_n_m_s * 0.2;
        assert!((sim.omega - w_inf).abs() / w_inf < 1e-3);
    }

    #[test]
    fn static_friction_holds_until_the_drive_exceeds_it() {
        let mut axis = ServoAxis::paper();
        axis.friction = Friction { coulomb_nm: 0.1, static_nm: 0.5 };
        let d = axis.params.derived();
        let mut sim = AxisSim::new(&axis, 0.0, limits::FOLLOWING_ERROR_LIMIT_M);
        // Just below breakaway: K1·U/K2 = 0.49 N·m.
        sim.u_volts = 0.49 * d.k2_rad_per_n_m_s / d.k1_rad_per_v_s;
        sim.advance(0.1);
        assert!(sim.theta.abs() < 1e-300, "moved while held");
        sim.u_volts = 0.51 * d.k2_rad_per_n_m_s / d.k1_rad_per_v_s;
        sim.advance(0.1);
        assert!(sim.theta > 0.0 && sim.omega > 0.0);
    }

    fn second_order_step(xi: f64, wn: f64, t: f64) -> f64 {
        let wd = wn * (1.0 - xi * xi).sqrt();
        1.0 - (-xi * wn * t).exp() * ((wd * t).cos() + xi / (1.0 - xi * xi).sqrt() * (wd * t).sin())
    }

    #[test]
    fn position_loop_converges_to_the_second_order_system_of_eq_17_to_20() {
        // As T → 0 the sampled loop becomes K/(τs² + s + K): the worst gap to
        // the closed-form step response falls with T.
        let mut gaps = Vec::new();
        for period in [1e-3, 1e-4, 1e-5] {
            let mut axis = fine(period);
            let target_kp = axis.params.kp_for_damping(0.5);
            axis.controller = Controller { kp: target_kp, kd: 0.0 };
            let cl = axis.params.closed_loop(target_kp);
            assert!((cl.xi - 0.5).abs() < 1e-12);
            let r = step_response(&axis, 1.0, 0.3, period).unwrap();
            let gap = r
                .time_s
                .iter()
                .zip(&r.position_mm)
                .map(|(&t, &x)| (x - second_order_step(cl.xi, cl.omega_n_rad_per_s, t)).abs())
                .fold(0.0, f64::max);
            gaps.push(gap);
        }
        eprintln!("worst gap to the closed form for T = 1 ms, 0.1 ms, 10 µs: {gaps:?} mm");
        assert!(gaps[0] > gaps[1] && gaps[1] > gaps[2], "{gaps:?}");
        assert!(gaps[2] < 2e-3, "{gaps:?}");
        // ξ = 0.5 overshoots by e^(−πξ/√(1−ξ²)) = 16.3 %.
        let mut axis = fine(1e-5);
        axis.controller.kp = axis.params.kp_for_damping(0.5);
        let r = step_response(&axis, 1.0, 0.3, 1e-5).unwrap();
        assert!((r.overshoot_percent - 16.30).abs() < 0.2, "{}", r.overshoot_percent);
    }

    #[test]
    fn a_state_that_is_no_longer_finite_ends_the_run() {
        let mut sim = AxisSim::new(&ServoAxis::paper(), 0.0, limits::FOLLOWING_ERROR_LIMIT_M);
        assert_eq!(sim.sample(0.0, 1e-4), Ok(()));
        sim.omega = f64::NAN;
        assert_eq!(sim.sample(0.01, 1e-4), Err(Instability::NonFinite { time_s: 0.01 }));
        let mut sim = AxisSim::new(&ServoAxis::paper(), 0.0, 1e-3);
        assert_eq!(
            sim.sample(0.02, 2e-3),
            Err(Instability::FollowingError {
                time_s: 0.02,
                following_error_mm: 2.0,
                limit_mm: 1.0
            })
        );
    }

    #[test]
    fn the_sampled_plant_keeps_its_digits_on_both_sides_of_the_series() {
        // b1 = T − τ(1 − a) and b0 = τ(1 − a) − a·T in closed form, against
        // the series the code switches to below T/τ = 0.5.
        let tau = DriveParameters::paper_table_1().derived().tau_s;
        for x in [0.3, 0.499_999_999, 0.500_000_001, 2.0] {
            let p =
                DriveParameters { sampling_period_s: x * tau, ..DriveParameters::paper_table_1() };
            let s = p.sampled();
            let (t, a) = (p.sampling_period_s, (-x).exp());
            let (b1, b0) = (t - tau * (1.0 - a), tau * (1.0 - a) - a * t);
            assert!(((s.b1 - b1) / b1).abs() < 1e-12 && ((s.b0 - b0) / b0).abs() < 1e-12, "{x}");
        }
        // T = 1 µs against τ = 13 ms: x² ≈ 6·10⁻⁹, which the closed form
        // would lose to rounding; the first terms of the series are
        // b1 = τ(x²/2 − x³/6 + x⁴/24), b0 = τ(x²/2 − x³/3 + x⁴/8).
        let p = DriveParameters { sampling_period_s: 1e-6, ..DriveParameters::paper_table_1() };
        let s = p.sampled();
        let x = 1e-6 / tau;
        let b1 = tau * x * x * (0.5 - x / 6.0 + x * x / 24.0);
        let b0 = tau * x * x * (0.5 - x / 3.0 + x * x / 8.0);
        assert!((s.b1 / b1 - 1.0).abs() < 1e-12 && (s.b0 / b0 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn sub_steps_converge_with_friction() {
        let mut axis = ServoAxis::paper();
        axis.friction = Friction { coulomb_nm: 0.1, static_nm: 0.6 };
        let run = |step_s| {
            movement_cycle(&axis, &MovementCycle { step_s, ..MovementCycle::default() }).unwrap()
        };
        let (a, b, c) = (run(1e-3), run(1e-4), run(1e-5));
        let end = |r: &CycleResult| *r.position_mm.last().unwrap();
        // Friction events are solved exactly, so the end points agree closely.
        assert!((end(&a) - end(&c)).abs() < 1e-6 && (end(&b) - end(&c)).abs() < 1e-6);
        assert!((a.reversal_lag_ms - c.reversal_lag_ms).abs() <= 1.0);
    }
}
