//! JSON: serde on the public model.
//!
//! Field names are stable and carry their units (`test_radius_mm`,
//! `readings_mm`, `programmed_feed_mm_per_min`); dates are ISO 8601
//! strings; directions are `"CCW"`/`"CW"`; planes `"XY"`/`"ZX"`/`"YZ"`.
//! Numbers round-trip exactly. A run is validated as it is read, like a
//! `.b5r` run.

use std::io::Read;
use std::path::Path;

use crate::error::{Error, ErrorKind, Location};
use crate::model::Test;

fn json_error(e: &serde_json::Error) -> Error {
    let line = e.line() as u64;
    let loc = if line == 0 {
        Location::default()
    } else {
        Location { line: Some(line), column: Some(e.column() as u64), ..Location::default() }
    };
    // serde_json's message ends with " at line L column C"; the location says it.
    let msg = e.to_string();
    let msg = msg.split(" at line ").next().unwrap_or(&msg).to_string();
    Error::new(ErrorKind::Json { message: msg }).with_location(loc)
}

/// Reads a test from JSON text.
///
/// # Errors
/// [`ErrorKind::Json`] with line and column, or the model's invariants.
pub fn from_str(text: &str) -> Result<Test, Error> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if text.trim().is_empty() {
        return Err(Error::new(ErrorKind::Empty));
    }
    let test: Test = serde_json::from_str(text).map_err(|e| json_error(&e))?;
    test.validate()?;
    Ok(test)
}

/// Reads a test from JSON bytes.
///
/// # Errors
/// [`ErrorKind::NotUtf8`], or as [`from_str`].
pub fn from_slice(bytes: &[u8]) -> Result<Test, Error> {
    from_str(crate::utf8(bytes)?)
}

/// Reads a test from a JSON reader.
///
/// # Errors
/// [`ErrorKind::Io`], [`ErrorKind::TooLarge`] past the default
/// [`ReadLimits`](crate::ReadLimits), or as [`from_slice`].
pub fn from_reader(reader: impl Read) -> Result<Test, Error> {
    let bytes = crate::read_bounded(reader, crate::ReadLimits::default())?;
    from_slice(&bytes)
}

/// Reads a JSON file; errors name the file.
///
/// # Errors
/// As [`from_slice`], plus those of
/// [`read_file_bounded`](crate::read_file_bounded).
pub fn from_path(path: impl AsRef<Path>) -> Result<Test, Error> {
    let path = path.as_ref();
    let b = crate::read_file_bounded(path, crate::ReadLimits::default())?;
    from_slice(&b).map_err(|e| e.with_path(path))
}

/// Writes a test as pretty-printed JSON.
///
/// # Errors
/// A test that breaks its invariants ([`Test::validate`]).
pub fn to_string(test: &Test) -> Result<String, Error> {
    test.validate()?;
    serde_json::to_string_pretty(test)
        .map_err(|e| Error::new(ErrorKind::Json { message: e.to_string() }))
}
