//! # ballbar-sim
//!
//! The paper's feed-drive model ([`drive`]) and a two-axis circular-test
//! simulator ([`circle`]) with injectable machine errors, whose output is a
//! [`ballbar_data::Test`] like the ones users record; the part programs
//! that run a test on a control, and their path as the simulator's test
//! ([`program`]); one axis's drive fitted to a test's trace around its
//! reversals ([`identify`]).
//!
//! Every input has physical bounds and every simulation a length limit
//! ([`limits`], `docs/drive-model.md`), checked before anything is
//! allocated, so that no input can hang the simulator or exhaust memory; a
//! run whose state diverges ends with [`SimError::Diverged`].

#![deny(missing_docs)]

pub mod circle;
pub mod drive;
mod error;
pub mod identify;
pub mod machine;
pub mod program;
pub mod scenario;
pub mod three_axis;

pub use circle::{CircularTest, simulate};
pub use drive::{
    ClosedLoop, Controller, CycleResult, DerivedDrive, DiscreteLoop, DriveParameters, Friction,
    Instability, MovementCycle, ServoAxis, StepResponse, movement_cycle, step_response,
    step_response_sub_steps,
};
pub use error::{Bound, Num, OutOfRange, SimError};
pub use machine::{
    AxisDrive, AxisErrors, CyclicError, Machine, MachineErrors, loop_example, modern_axis,
    modern_axis_with,
};
pub use scenario::{Scenario, scenario, scenarios};
pub use three_axis::{
    MachineAxisModel, SetUp, Straightness, ThreeAxisMachine, volumetric_example, volumetric_tests,
};

/// The physical bounds of the drive's parameters and the limits on the
/// length of a simulation (`docs/drive-model.md` gives them with their
/// reasons).
pub mod limits {
    /// The most sub-steps of a simulation that keeps a record per sub-step
    /// (the movement cycle: 3 numbers, 96 MB at the limit; the step
    /// response: 2).
    pub const MAX_RECORDED_STEPS: u64 = 4_000_000;
    /// The most sub-steps of one run of a circular test (it keeps nothing
    /// per sub-step: about 2 s of computing on the build machine).
    pub const MAX_SUB_STEPS: u64 = 50_000_000;
    /// The most bar samples of one run of a circular test, overshoot
    /// included (16 bytes each while simulating): room for the 10⁷ data-arc
    /// samples a run the analysis takes, with its lead-in and lead-out.
    pub const MAX_SAMPLES_PER_RUN: u64 = 20_000_000;
    /// The following error that ends a movement cycle or a step response
    /// as diverged, m (the step response: this beyond the step). No feed
    /// drive lags its reference by a metre; a loop that does has run away.
    pub const FOLLOWING_ERROR_LIMIT_M: f64 = 1.0;
    /// The following error that ends a circular test run as diverged, as a
    /// share of the test radius: beyond it the bar's reading would leave a
    /// tenth of its length, which no ballbar measures.
    pub const FOLLOWING_ERROR_LIMIT_SHARE_OF_RADIUS: f64 = 0.05;

    /// The bounds of [`crate::DriveParameters`], [`crate::Controller`],
    /// [`crate::Friction`] and the load force: generous for any real feed
    /// drive, finite so that every derived quantity stays finite.
    pub mod drive {
        use crate::error::Bound;

        /// Motor rated power P (not used by the model).
        pub const RATED_POWER_W: Bound = Bound::above("P", "W", 0.0, 1e6);
        /// Motor rated armature voltage (not used by the model).
        pub const RATED_VOLTAGE_V: Bound = Bound::above("U_b", "V", 0.0, 1e4);
        /// Motor rated torque (not used by the model).
        pub const RATED_TORQUE_NM: Bound = Bound::above("M", "N·m", 0.0, 1e5);
        /// Motor rated speed (not used by the model).
        pub const RATED_SPEED_RPM: Bound = Bound::above("n", "1/min", 0.0, 1e5);
        /// Motor peak current (not used by the model).
        pub const MAX_CURRENT_A: Bound = Bound::above("i", "A", 0.0, 1e4);
        /// Armature resistance R.
        pub const ARMATURE_RESISTANCE_OHM: Bound = Bound::closed("R", "Ω", 1e-3, 1e3);
        /// Torque constant Kt.
        pub const TORQUE_CONSTANT_NM_PER_A: Bound = Bound::closed("Kt", "N·m/A", 1e-4, 100.0);
        /// Back-EMF constant Kv (equal to Kt in SI units for a DC motor).
        pub const VELOCITY_CONSTANT_V_S_PER_RAD: Bound =
            Bound::closed("Kv", "V·s/rad", 1e-4, 100.0);
        /// Motor peak angular acceleration (not used by the model).
        pub const MAX_ANGULAR_ACCELERATION_RAD_PER_S2: Bound =
            Bound::above("ε", "rad/s²", 0.0, 1e7);
        /// Rotor inertia Jm (not used by the model: τm takes Jl).
        pub const ROTOR_INERTIA_KG_M2: Bound = Bound::closed("Jm", "kg·m²", 1e-8, 100.0);
        /// Load inertia Jl at the motor.
        pub const LOAD_INERTIA_KG_M2: Bound = Bound::closed("Jl", "kg·m²", 1e-8, 100.0);
        /// Viscous friction B.
        pub const VISCOUS_FRICTION_NM_S_PER_RAD: Bound =
            Bound::closed("B", "N·m·s/rad", 0.0, 100.0);
        /// Tachometer gain Kth (0: no velocity loop).
        pub const TACHOMETER_GAIN_V_S_PER_RAD: Bound = Bound::closed("Kth", "V·s/rad", 0.0, 10.0);
        /// Amplifier gain Ka.
        pub const AMPLIFIER_GAIN: Bound = Bound::above("Ka", "V/V", 0.0, 1e5);
        /// Screw lead p.
        pub const SCREW_LEAD_MM: Bound = Bound::closed("p", "mm", 0.01, 1000.0);
        /// Gear ratio i, screw turns per motor turn.
        pub const GEAR_RATIO: Bound = Bound::closed("i", "", 1e-3, 1e3);
        /// Encoder pulses per screw revolution N.
        pub const ENCODER_PULSES_PER_REV: Bound = Bound::closed("N", "pulses/rev", 1.0, 1e10);
        /// DAC full-scale voltage U_DAC.
        pub const DAC_VOLTAGE_V: Bound = Bound::closed("U_DAC", "V", 1e-3, 1e4);
        /// DAC bits n (2 at least: a 1-bit converter limited to ±(2⁰ − 1)
        /// has only the code 0).
        pub const DAC_BITS: Bound = Bound::closed("n", "bits", 2.0, 32.0);
        /// Slide mass (not used by the model).
        pub const SLIDE_MASS_KG: Bound = Bound::above("m", "kg", 0.0, 1e5);
        /// Cutting force in Table 1 (not used by the model: the load force
        /// of a [`crate::ServoAxis`] is).
        pub const CUTTING_FORCE_N: Bound = Bound::closed("F", "N", 0.0, 1e6);
        /// Sampling period T of the position loop.
        pub const SAMPLING_PERIOD_S: Bound = Bound::closed("T", "s", 1e-6, 1.0);
        /// Proportional gain Kp (0 holds no position: reported unstable).
        pub const KP: Bound = Bound::closed("Kp", "codes/count", 0.0, 1e6);
        /// Derivative gain Kd.
        pub const KD: Bound = Bound::closed("Kd", "codes·s/count", 0.0, 1e4);
        /// Coulomb friction torque.
        pub const COULOMB_NM: Bound = Bound::closed("M_c", "N·m", 0.0, 1e4);
        /// Static friction torque.
        pub const STATIC_NM: Bound = Bound::closed("M_s", "N·m", 0.0, 1e4);
        /// Load force on the slide.
        pub const LOAD_FORCE_N: Bound = Bound::closed("F", "N", 0.0, 1e6);
    }
}
