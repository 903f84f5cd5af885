//! # ballbar-sim
//!
//! The paper's feed-drive model ([`drive`]) and a two-axis circular-test
//! simulator ([`circle`]) with injectable machine errors, whose output is a
//! [`ballbar_data::Test`] like the ones users record.

#![deny(missing_docs)]

pub mod circle;
pub mod drive;
mod error;
pub mod machine;
pub mod scenario;

pub use circle::{CircularTest, simulate};
pub use drive::{
    ClosedLoop, Controller, CycleResult, DerivedDrive, DriveParameters, Friction, MovementCycle,
    ServoAxis, StepResponse, movement_cycle, step_response,
};
pub use error::SimError;
pub use machine::{AxisDrive, AxisErrors, CyclicError, Machine, MachineErrors, modern_axis};
pub use scenario::{Scenario, scenario, scenarios};
