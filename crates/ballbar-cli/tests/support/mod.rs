//! Helpers shared by the black-box tests: the binary, fixtures, and the
//! checks on output and failures.

use std::path::PathBuf;

use assert_cmd::Command;

/// The `ballbar` binary.
pub fn ballbar() -> Command {
    Command::cargo_bin("ballbar").expect("the binary is built")
}

/// A file of `fixtures/`.
pub fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures").join(name)
}

/// Standard output of a command that must succeed.
pub fn stdout_of(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

/// A command fails with `code` and one line on stderr containing `needle`.
#[track_caller]
pub fn fails_with(cmd: &mut Command, code: i32, needle: &str) {
    let out = cmd.output().unwrap();
    assert_eq!(out.status.code(), Some(code), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("error: ") && err.contains(needle), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
}
