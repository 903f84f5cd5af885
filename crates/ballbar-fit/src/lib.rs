//! # ballbar-fit
//!
//! ISO 230-4 evaluation and the least-squares error-term fit of a ballbar
//! test. Work in progress: see the open issue for the fitter.
