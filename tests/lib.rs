//! End-to-end and tidy tests of the workspace.

mod tidy;
