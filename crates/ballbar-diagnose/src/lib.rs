//! # ballbar-diagnose
//!
//! From an [`Analysis`](ballbar_fit::Analysis) to ranked findings with
//! causes and remedies, and the simulation-backed servo tuning that gives
//! the paper's reversal-spike remedy its numbers.
//!
//! - [`rules`]: one small rule per error, all registered in [`RULES`]; the
//!   paper's three groups (cyclic error, backlash, reversal spikes) first.
//! - [`diagnose`]: runs the rules and ranks the findings.
//! - [`tune()`]: searches (Kp, Kd) for the smallest simulated reversal spike
//!   within overshoot and oscillation limits.
//! - [`identify_machine`] and [`tune_identified()`]: a machine's drives
//!   identified from its tests, the change that holds on any control, and
//!   the circularity it gives, simulated.
//! - [`trend`]: a value's course over a machine's tests: its line, rate and
//!   standard error, a step change (a repair), and the history's flags.
//! - [`rules_markdown`]: `docs/diagnostics.md`, generated from the rules.
//!
//! A test file to its findings:
//!
//! ```
//! use ballbar_diagnose::{Drive, Tolerances, diagnose};
//! use ballbar_fit::{AnalysisConfig, analyse};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> { let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/backlash-x.b5r");
//! let test = ballbar_data::read(path)?; // .b5r, CSV or JSON
//! let analysis = analyse(&test, &AnalysisConfig::default())?;
//! // The machine's drive is not modelled, so no remedy names controller gains.
//! let diagnosis = diagnose(&test, &analysis, &Tolerances::default(), Drive::Unmodelled);
//! for f in diagnosis.exceeding() {
//!     println!("{} {:.2} {}", f.title, f.magnitude, f.threshold_unit);
//!     if let Some(r) = f.remedies.first() {
//!         println!("  remedy: {}", r.action);
//!     }
//! }
//! assert_eq!(diagnosis.findings[0].title, "Backlash X");
//! # Ok(()) }
//! ```

mod acceptance;
mod docs;
mod engine;
mod error;
pub mod feeds;
mod finding;
pub mod identified;
pub mod identify;
pub mod rules;
pub mod stick;
mod tolerance;
pub mod trace;
pub mod trend;
pub mod tune;
pub mod tune_identified;

pub use acceptance::{Acceptance, CircularCheck, SpecCheck, acceptance};
pub use docs::rules_markdown;
pub use engine::{Context, Diagnosis, Drive, Observation, SIGNIFICANCE, diagnose};
pub use error::DiagnoseError;
pub use feeds::{FeedSeparation, separate_feeds};
pub use finding::{Category, Finding, Measured, Remedy, WhatIf};
pub use identified::{
    Geometry, IdentifiedAxis, IdentifiedMachine, Source, identify_machine,
    identify_machine_from_traces,
};
pub use identify::{
    FeedIdentification, IdentifyError, IdentifyOptions, identify_feeds, tune_options_for,
    velocity_lag_ms_of,
};
pub use rules::{RULES, Rule};
pub use stick::{Stick, sticks};
pub use tolerance::Tolerances;
pub use trace::{KvSource, TestIdentification, TraceAxis, TraceOptions, identify_test};
pub use tune::{Assumptions, Setting, Status, TuneOptions, Tuning, tune};
pub use tune_identified::{
    AxisChange, Change, IdentifiedTuneOptions, IdentifiedTuning, PaperForm, Prediction,
    apply_change, tune_identified,
};
