//! # ballbar-diagnose
//!
//! Maps fitted error signatures to causes and remedies. Work in progress:
//! see the open issue for the diagnostics engine.
