//! # ballbar-sim
//!
//! The paper's feed-drive model and a two-axis circular-test simulator.
//! Work in progress: see the open issue for the simulator.
