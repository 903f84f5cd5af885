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

use serde::{Deserialize, Serialize};

use crate::error::{Must, SimError, check};

/// Table 1 of the paper: the experimental feed-drive parameters, plus the
/// amplifier gain and DAC data the text gives.
///
/// Units are in the names. See [`DriveParameters::paper_table_1`] for the
/// reading of the table that reproduces the paper's derived values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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

    /// Checks that the parameters make a drive that can be simulated.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] naming the first bad one.
    pub fn validate(&self) -> Result<(), SimError> {
        let positive = [
            ("armature_resistance_ohm", self.armature_resistance_ohm),
            ("torque_constant_nm_per_a", self.torque_constant_nm_per_a),
            ("load_inertia_kg_m2", self.load_inertia_kg_m2),
            ("amplifier_gain", self.amplifier_gain),
            ("screw_lead_mm", self.screw_lead_mm),
            ("gear_ratio", self.gear_ratio),
            ("encoder_pulses_per_rev", self.encoder_pulses_per_rev),
            ("dac_voltage_v", self.dac_voltage_v),
            ("sampling_period_s", self.sampling_period_s),
        ];
        check(Must::Positive, &positive)?;
        let non_negative = [
            ("velocity_constant_v_s_per_rad", self.velocity_constant_v_s_per_rad),
            ("viscous_friction_nm_s_per_rad", self.viscous_friction_nm_s_per_rad),
            ("tachometer_gain_v_s_per_rad", self.tachometer_gain_v_s_per_rad),
            ("cutting_force_n", self.cutting_force_n),
        ];
        check(Must::NonNegative, &non_negative)?;
        if !(1..=32).contains(&self.dac_bits) {
            return Err(SimError::InvalidParameter {
                name: "dac_bits",
                value: self.dac_bits as f64,
                expected: "1 to 32",
            });
        }
        Ok(())
    }
}

/// The numeric position controller: P, or PD with `D = Kd·(z − 1)/(T·z)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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
}

/// Friction at the motor shaft (the load torque through K2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Friction {
    /// Coulomb (sliding) friction torque, N·m, opposing motion.
    pub coulomb_nm: f64,
    /// Static (breakaway) friction torque, N·m: at rest the axis stays put
    /// until the drive's torque exceeds it. Values below `coulomb_nm` act as
    /// `coulomb_nm`.
    pub static_nm: f64,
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

    /// Checks parameters, controller and friction.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`].
    pub fn validate(&self) -> Result<(), SimError> {
        self.params.validate()?;
        let checks = [
            ("kp", self.controller.kp),
            ("kd", self.controller.kd),
            ("coulomb_nm", self.friction.coulomb_nm),
            ("static_nm", self.friction.static_nm),
            ("load_force_n", self.load_force_n),
        ];
        check(Must::NonNegative, &checks)?;
        Ok(())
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
}

impl AxisSim {
    /// A drive at rest at slide position `x0_m`, locked on it.
    pub(crate) fn new(axis: &ServoAxis, x0_m: f64) -> AxisSim {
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
        }
    }

    /// Slide (nut) position, m.
    pub(crate) fn position_m(&self) -> f64 {
        self.kg * self.theta
    }

    /// The controller period T, s.
    pub(crate) fn period_s(&self) -> f64 {
        self.period
    }

    /// A controller sample: reads the encoder, updates the held DAC voltage.
    pub(crate) fn sample(&mut self, reference_m: f64) {
        let counts = (self.ke * self.theta).floor();
        let ref_counts = (self.ke * reference_m / self.kg).round();
        let e = ref_counts - counts;
        let de = self.prev_error.map_or(0.0, |p| e - p);
        self.prev_error = Some(e);
        let code =
            (self.kp * e + self.kd * de / self.period).round().clamp(-self.code_max, self.code_max);
        self.u_volts = code * self.kc;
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
            let t_star = (self.tau * ((self.omega - target) / (-target)).ln()).clamp(0.0, h);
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
/// [`SimError::InvalidParameter`] for bad drive or cycle values.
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
    let mut sim = AxisSim::new(axis, 0.0);
    let period = sim.period_s();
    let n_sub = (period / cycle.step_s).ceil().max(1.0) as usize;
    let h = period / n_sub as f64;
    let n_ticks = (t_end / period).ceil() as usize;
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
        sim.sample(reference(t0) * 1e-3);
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

/// Simulates a position step of `step_mm` for `duration_s`.
///
/// # Errors
/// [`SimError::InvalidParameter`] for bad values.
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
    let mut sim = AxisSim::new(axis, 0.0);
    let period = sim.period_s();
    let n_sub = (period / sub_step_s).ceil().max(1.0) as usize;
    let h = period / n_sub as f64;
    let n_ticks = (duration_s / period).ceil() as usize;
    let (mut time_s, mut position_mm) = (Vec::new(), Vec::new());
    for k in 0..n_ticks {
        sim.sample(step_mm * 1e-3);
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
        let mut sim = AxisSim::new(&axis, 0.0);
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
        let mut sim = AxisSim::new(&axis, 0.0);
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
