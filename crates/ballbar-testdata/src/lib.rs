//! The shared real Renishaw recordings, for tests, examples and benches.
//!
//! The files are not in this repository (their licence keeps them in the
//! shared data folder): `BALLBAR_SHARED_DATA` names the folder that holds
//! `renishaw/*.b5r`, as `.ci/run` sets it. Without it a test that needs a
//! real file prints a skip note and passes; with it a missing file fails.

use std::path::PathBuf;

/// The environment variable that names the shared data folder.
pub const VARIABLE: &str = "BALLBAR_SHARED_DATA";

/// One of the shared real recordings (both of one machine, "Volumetric
/// examples", QC20-W bar, Ballbar 5 software).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RealFile {
    /// XY plane, 360°, R 100 mm.
    Xy360,
    /// ZX plane, 220° partial arc, R 100 mm.
    Zx220,
}

impl RealFile {
    /// Every shared real recording.
    pub const ALL: [RealFile; 2] = [RealFile::Xy360, RealFile::Zx220];

    /// The file's path inside the shared data folder.
    pub fn relative_path(self) -> &'static str {
        match self {
            RealFile::Xy360 => "renishaw/XY 360deg 100mm 20091029-150241.b5r",
            RealFile::Zx220 => "renishaw/ZX 220deg 100mm 20091029-155039.b5r",
        }
    }

    /// The file's path when `BALLBAR_SHARED_DATA` is set; `None` with a skip
    /// note on standard error otherwise.
    ///
    /// # Panics
    ///
    /// When the variable is set but the file is missing: a test that was
    /// meant to read it must not pass silently.
    pub fn path(self) -> Option<PathBuf> {
        let Some(dir) = std::env::var_os(VARIABLE) else {
            eprintln!("skipped: {VARIABLE} is unset, so the real Renishaw file is not read");
            return None;
        };
        let p = PathBuf::from(dir).join(self.relative_path());
        assert!(p.is_file(), "{VARIABLE} is set but {} is missing", p.display());
        Some(p)
    }

    /// The file's bytes, under the same rule as [`RealFile::path`].
    ///
    /// # Panics
    ///
    /// When the variable is set and the file is missing or unreadable.
    pub fn bytes(self) -> Option<Vec<u8>> {
        let p = self.path()?;
        Some(std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
    }
}
