//! Helpers shared by the black-box tests: the binary, fixtures, and the
//! checks on output and failures.

use std::path::{Path, PathBuf};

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

/// The scenario's machine tested at `feeds` (mm/min), each from its program.
#[allow(dead_code)] // used by the tests of several feeds only
pub fn tests_at(dir: &Path, scenario: &str, feeds: &[u32]) -> Vec<PathBuf> {
    feeds
        .iter()
        .map(|f| {
            let (nc, b5r) = (dir.join(format!("p{f}.nc")), dir.join(format!("{scenario}-{f}.b5r")));
            let feed = f.to_string();
            stdout_of(
                ballbar()
                    .args(["program", "--plane", "XY", "--radius", "100", "--feed"])
                    .args([feed.as_str(), "--arc", "360", "--dialect", "fanuc", "--force", "-o"])
                    .arg(&nc),
            );
            stdout_of(
                ballbar()
                    .args(["simulate", "--scenario", scenario, "--program"])
                    .arg(&nc)
                    .args(["--dialect", "fanuc", "--overshoot", "45", "-o"])
                    .arg(&b5r),
            );
            b5r
        })
        .collect()
}
