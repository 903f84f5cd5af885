//! Renishaw `.b5r` files (Ballbar 5 and Ballbar 20).
//!
//! The reader takes both flavours: with or without BOM, LF or CRLF, signed
//! (`+0.05212`) or unsigned readings, unknown elements and attributes
//! (ignored), and missing optional blocks (calibrator, run results,
//! analyses, simulation traces). A file with runs but no readings
//! (metadata only) reads as runs with no samples.
//!
//! The writer produces the layout of Renishaw's files and reads back to an
//! equal [`Test`]. What it cannot keep: explicit per-reading angles and
//! times (the format derives angles from the arc, see
//! [`Run::data_arc`](crate::Run::data_arc)), per-run vendor features of a
//! direction with no run, unknown elements and attributes of a file that was
//! read, and the number formatting of the input (numbers are written in the
//! shortest form that reads back exactly; readings with five decimals where
//! that is exact, as Renishaw does).
//!
//! # Example
//! ```
//! use ballbar_data::{b5r, Direction, Plane, Run, Test, TestPlane};
//!
//! let mut test = Test::new(100.0, 1000.0, Plane::new(TestPlane::Xy));
//! test.runs.push(Run::from_arc(Direction::Ccw, vec![0.001, 0.002, -0.001, 0.0])?);
//! let text = b5r::to_string(&test)?;
//! assert_eq!(b5r::from_str(&text)?, test);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod read;
mod write;

use std::io::{Read, Write};
use std::path::Path;

use crate::error::{Error, ErrorKind};
use crate::model::{DateTime, Test, TestPlane};

pub(crate) use write::num;

/// Reads a `.b5r` document from text.
///
/// # Errors
/// Any [`ErrorKind`] of the reader, located by line, column and element path.
pub fn from_str(text: &str) -> Result<Test, Error> {
    read::read_str(text, read::Readings::Parse)
}

/// Reads a `.b5r` document's metadata: the test as [`from_slice`] reads it,
/// every check included, but with every run's readings and every simulation
/// trace left empty, which are most of a file's reading time. For ordering
/// or listing many files; a file whose readings are bad reads here.
///
/// # Errors
/// As [`from_slice`], but for errors in readings and traces.
pub fn metadata_from_slice(bytes: &[u8]) -> Result<Test, Error> {
    read::read_str(crate::utf8(bytes)?, read::Readings::Skip)
}

/// What orders and selects a test among many: its machine, plane and
/// start, as [`from_slice`] reads them.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct Key {
    /// [`Test::machine`].
    pub machine: String,
    /// [`Plane::test_plane`](crate::Plane::test_plane).
    pub test_plane: TestPlane,
    /// [`Test::date_started`].
    pub date_started: Option<DateTime>,
}

impl Key {
    /// The key of a test read whole.
    pub fn of(test: &Test) -> Self {
        Key {
            machine: test.machine.clone(),
            test_plane: test.plane.test_plane,
            date_started: test.date_started,
        }
    }
}

/// How much of a file [`key_from_slice`] tries first ([`key_from_head`]):
/// Renishaw's files give their key within their first few kilobytes.
pub const KEY_HEAD_BYTES: usize = 16 * 1024;

/// Reads a `.b5r` document's [`Key`] from as much of it as holds the key:
/// up to the end of the first of the root's `TEST_SPEC`, `MACHINE_TESTED`
/// and `DATE_STARTED` to close last (the whole document where one is
/// missing). What follows is not read, so a document whose key reads may
/// still fail to read; for ordering many files before reading each.
///
/// # Errors
/// As [`from_slice`], for the part of the document read and the key's
/// elements.
pub fn key_from_slice(bytes: &[u8]) -> Result<Key, Error> {
    // The head alone is checked as UTF-8 and parsed first; a head that
    // does not hold the whole key (or does not read) leaves it to the
    // whole file, which gives the same key or the error.
    if let Some(key) = key_from_head(bytes) {
        return Ok(key);
    }
    read::read_key(crate::utf8(bytes)?).map(|(key, _)| key)
}

/// The [`Key`] that [`key_from_slice`] reads from a whole file, read from
/// its first [`KEY_HEAD_BYTES`] alone (`bytes` may be the whole file or
/// those bytes of it), or `None` where they do not hold it whole or the
/// file is shorter: then only the whole file tells the key or the error.
pub fn key_from_head(bytes: &[u8]) -> Option<Key> {
    let head = bytes.get(..KEY_HEAD_BYTES).and_then(utf8_prefix)?;
    match read::read_key(head) {
        Ok((key, true)) => Some(key),
        _ => None,
    }
}

/// The longest prefix of the bytes that is UTF-8, when what follows it is
/// only a character cut short by the end.
fn utf8_prefix(bytes: &[u8]) -> Option<&str> {
    // simdutf8's check is the fast one; std's says where a cut-short
    // character starts.
    if let Ok(s) = simdutf8::basic::from_utf8(bytes) {
        return Some(s);
    }
    match std::str::from_utf8(bytes) {
        Ok(s) => Some(s),
        Err(e) if e.error_len().is_none() => std::str::from_utf8(&bytes[..e.valid_up_to()]).ok(),
        Err(_) => None,
    }
}

/// Reads a `.b5r` document from bytes (UTF-8, BOM optional).
///
/// # Errors
/// [`ErrorKind::NotUtf8`] with the offending byte's position, or any error of
/// [`from_str`].
pub fn from_slice(bytes: &[u8]) -> Result<Test, Error> {
    from_str(crate::utf8(bytes)?)
}

/// Reads a `.b5r` document from a reader.
///
/// # Errors
/// [`ErrorKind::Io`], [`ErrorKind::TooLarge`] past the default
/// [`ReadLimits`](crate::ReadLimits), or any error of [`from_slice`].
pub fn from_reader(reader: impl Read) -> Result<Test, Error> {
    let bytes = crate::read_bounded(reader, crate::ReadLimits::default())?;
    from_slice(&bytes)
}

/// Reads a `.b5r` file; errors name the file.
///
/// # Errors
/// As [`from_slice`], plus those of
/// [`read_file_bounded`](crate::read_file_bounded).
pub fn from_path(path: impl AsRef<Path>) -> Result<Test, Error> {
    let path = path.as_ref();
    let b = crate::read_file_bounded(path, crate::ReadLimits::default())?;
    from_slice(&b).map_err(|e| e.with_path(path))
}

/// Writes a test as `.b5r` text (BOM included).
///
/// # Errors
/// A test that breaks its invariants ([`Test::validate`]).
pub fn to_string(test: &Test) -> Result<String, Error> {
    write::write_string(test)
}

/// Writes a test as `.b5r` to a writer.
///
/// # Errors
/// As [`to_string`], plus those of
/// [`read_file_bounded`](crate::read_file_bounded).
pub fn to_writer(test: &Test, mut writer: impl Write) -> Result<(), Error> {
    let s = to_string(test)?;
    writer.write_all(s.as_bytes()).map_err(|e| Error::from(ErrorKind::Io(e)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Direction, Plane, Run};

    #[test]
    fn the_metadata_is_the_test_without_its_readings() {
        let mut test = Test::new(100.0, 1000.0, Plane::new(TestPlane::Zx));
        test.machine = "Mill 3".into();
        test.runs.push(Run::from_arc(Direction::Ccw, vec![0.001, 0.002, -0.001]).unwrap());
        test.runs.push(Run::from_arc(Direction::Cw, vec![0.003, 0.001]).unwrap());
        let text = to_string(&test).unwrap();
        let meta = metadata_from_slice(text.as_bytes()).unwrap();
        assert!(meta.runs.iter().all(|r| r.readings_mm().is_empty()));
        let mut stripped = test.clone();
        stripped.runs = test
            .runs
            .iter()
            .map(|r| Run::new(r.direction(), Vec::new(), r.start_index(), r.end_index()).unwrap())
            .collect();
        assert_eq!(meta, stripped);
        // A bad reading is not read, so not refused; the full read refuses it.
        let bad = text.replace("0.00300", "0.0x300");
        assert!(from_str(&bad).is_err());
        assert_eq!(metadata_from_slice(bad.as_bytes()).unwrap().machine, "Mill 3");
    }

    /// A test with a key and one run of `readings` readings.
    fn keyed(readings: usize) -> Test {
        let mut test = Test::new(100.0, 1000.0, Plane::new(TestPlane::Yz));
        test.machine = "Mill <3> & \"4\"".into();
        test.date_started = DateTime::parse_compact("20091029-150008");
        let arc: Vec<f64> = (0..readings).map(|i| f64::from(i as u32 % 97) * 1e-5).collect();
        test.runs.push(Run::from_arc(Direction::Ccw, arc).unwrap());
        test
    }

    #[track_caller]
    fn key_is_the_read_tests(text: &str) {
        let test = from_str(text).unwrap();
        let key = key_from_slice(text.as_bytes()).unwrap();
        assert_eq!(key, Key::of(&test));
        assert_eq!(key.machine, test.machine);
    }

    #[test]
    fn the_key_is_the_tests_machine_plane_and_date_read_from_the_head() {
        for readings in [3, 5_000] {
            let text = to_string(&keyed(readings)).unwrap();
            key_is_the_read_tests(&text);
            // What follows the key is not read: its head alone gives it.
            let cut = text.find("<RUN_RESULTS").unwrap();
            let key = key_from_slice(&text.as_bytes()[..cut]).unwrap();
            assert_eq!(key.machine, "Mill <3> & \"4\"");
            assert_eq!(key.test_plane, TestPlane::Yz);
            assert_eq!(key.date_started.map(|d| d.date.day), Some(29));
            // The file's first KEY_HEAD_BYTES alone give it where it is that
            // long; a shorter file is left to the whole read.
            let head = &text.as_bytes()[..KEY_HEAD_BYTES.min(text.len())];
            let from_head = key_from_head(head);
            assert_eq!(from_head.is_some(), text.len() >= KEY_HEAD_BYTES, "{readings}");
            if let Some(k) = from_head {
                assert_eq!(k, Key::of(&from_str(&text).unwrap()));
            }
        }
        // A key element after the readings (or none) is read from the whole
        // file, well past the head tried first.
        let text = to_string(&keyed(5_000)).unwrap();
        let machine = text.find("<MACHINE_TESTED").unwrap();
        let line_end = machine + text[machine..].find('\n').unwrap() + 1;
        let moved = text[machine..line_end].to_string();
        let mut late = text.replacen(&moved, "", 1);
        let close = late.rfind("</TEST_DOCUMENT>").unwrap();
        late.insert_str(close, &moved);
        assert!(
            late.len() > 2 * KEY_HEAD_BYTES
                && late.find("<MACHINE_TESTED").unwrap() > KEY_HEAD_BYTES
        );
        key_is_the_read_tests(&late);
        assert_eq!(key_from_head(&late.as_bytes()[..KEY_HEAD_BYTES]), None);
        let none = text.replacen(&moved, "", 1);
        key_is_the_read_tests(&none);
        assert_eq!(key_from_slice(none.as_bytes()).unwrap().machine, "");
        // A bad key element is refused as the full read refuses it.
        let bad = text.replace("20091029-150008", "2009-10-29");
        let (a, b) = (key_from_slice(bad.as_bytes()), from_str(&bad));
        assert_eq!(a.unwrap_err().to_string(), b.unwrap_err().to_string());
        // Bad bytes past the key are not read; before it, they are refused.
        let mut bytes = text.into_bytes();
        let n = bytes.len();
        bytes[n - 20] = 0xFF;
        assert_eq!(key_from_slice(&bytes).unwrap().test_plane, TestPlane::Yz);
        bytes[40] = 0xFF;
        assert!(matches!(key_from_slice(&bytes).unwrap_err().kind(), ErrorKind::NotUtf8));
    }
}
