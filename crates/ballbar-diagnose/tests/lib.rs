//! Tests of the diagnostics engine: each rule on a test with its error
//! alone, the tuning search, the paper's loop end to end, and the generated
//! documentation.

mod acceptance;
mod docs;
mod drive_file;
mod identify;
mod paper_loop;
mod rules;
mod support;
mod trace;
mod tune;
mod tune_identified;
