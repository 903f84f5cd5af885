//! # ballbar
//!
//! The facade of the workspace: one dependency for users of the libraries.
//!
//! * [`data`]: the test data model and the `.b5r`, CSV and JSON formats;
//! * [`fit`]: ISO 230-4 evaluation and the error-term fit;
//! * [`diagnose`]: causes and remedies;
//! * [`sim`]: the paper's feed-drive model and the circular-test simulator.
//!
//! See `docs/ARCHITECTURE.md` for which crate owns what.

pub use ballbar_data as data;
pub use ballbar_diagnose as diagnose;
pub use ballbar_fit as fit;
pub use ballbar_sim as sim;
