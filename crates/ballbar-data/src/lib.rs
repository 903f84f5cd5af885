//! # ballbar-data
//!
//! The vocabulary of the workspace: a ballbar (telescoping circular) test
//! as a typed [`Test`] with its [`Run`]s, the results a vendor stored in
//! the file as [`VendorResults`], and readers and writers for Renishaw
//! `.b5r` ([`b5r`]), [`csv`] and [`json`].
//!
//! ## Conventions
//!
//! * A reading is the measured bar length minus the nominal bar length, in
//!   mm, as the instrument writes it; [`ArcSample::deviation_um`] gives it
//!   in µm.
//! * θ is measured in the test plane from +A towards +B (XY: from +X
//!   towards +Y). CCW runs turn towards increasing θ. The angle of each
//!   reading follows the rule of [`Run::angle_of_deg`].
//! * No reader panics on any input; every error says what and where
//!   ([`Error`], [`Location`]).
//!
//! ## Example
//! ```
//! use ballbar_data::{csv, Direction};
//!
//! let text = "# test_radius_mm = 100\n# programmed_feed_mm_per_min = 1000\n\
//!             angle_deg,deviation_um\n0.5,1.25\n1.5,1.5\n2.5,1.0\n";
//! let test = csv::from_str(text)?;
//! let arc = test.data_arc(Direction::Ccw).expect("one CCW run");
//! assert_eq!(arc.len(), 3);
//! assert_eq!(arc[1].deviation_um, 1.5);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

pub mod b5r;
pub mod csv;
mod error;
pub mod json;
mod model;
mod number;
mod vendor;
mod xml;

use std::path::Path;

pub use error::{Error, ErrorKind, Location};
pub use model::limits;
pub use model::{
    ArcSample, ArcSpec, Ballbar, Calibrator, Date, DateTime, Direction, Instrument, MachineAxis,
    Plane, Run, Software, Test, TestPlane, View,
};
pub use vendor::{
    Feature, FeatureSpec, RunFeatures, Simulation, Tolerance, Unit, VendorAnalysis, VendorResults,
};

/// The file formats this crate reads and writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    /// Renishaw `.b5r` XML.
    B5r,
    /// The CSV format of [`csv`].
    Csv,
    /// The JSON form of the model ([`json`]).
    Json,
}

impl Format {
    /// The format a file name's extension names (`.b5r`, `.csv`, `.txt`,
    /// `.json`), case-insensitively.
    pub fn from_extension(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "b5r" | "xml" => Some(Format::B5r),
            "csv" | "txt" => Some(Format::Csv),
            "json" => Some(Format::Json),
            _ => None,
        }
    }

    /// The format the content looks like: XML, JSON, or else CSV.
    pub fn sniff(bytes: &[u8]) -> Format {
        let b = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
        match b.iter().find(|c| !c.is_ascii_whitespace()) {
            Some(b'<') => Format::B5r,
            Some(b'{') => Format::Json,
            _ => Format::Csv,
        }
    }

    /// Reads a test in this format from bytes.
    ///
    /// # Errors
    /// That format's reader's errors.
    pub fn read_slice(self, bytes: &[u8], csv_options: &csv::CsvOptions) -> Result<Test, Error> {
        match self {
            Format::B5r => b5r::from_slice(bytes),
            Format::Csv => csv::from_slice_with(bytes, csv_options),
            Format::Json => json::from_slice(bytes),
        }
    }

    /// Writes a test in this format.
    ///
    /// # Errors
    /// A test that breaks its invariants.
    pub fn write_string(self, test: &Test) -> Result<String, Error> {
        match self {
            Format::B5r => b5r::to_string(test),
            Format::Csv => csv::to_string(test),
            Format::Json => json::to_string(test),
        }
    }
}

/// The default input limit of [`ReadLimits`]: 256 MiB, room for a test of
/// ten million readings per run (a `.b5r` reading takes about nine bytes).
pub const DEFAULT_MAX_INPUT_BYTES: u64 = 256 << 20;

/// What a reader accepts at most.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReadLimits {
    /// The largest input, bytes.
    pub max_bytes: u64,
}

impl Default for ReadLimits {
    fn default() -> ReadLimits {
        ReadLimits { max_bytes: DEFAULT_MAX_INPUT_BYTES }
    }
}

/// What a path that is not a regular file names, for the message.
fn file_kind(t: std::fs::FileType) -> Option<&'static str> {
    if t.is_file() {
        return None;
    }
    if t.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Some("a FIFO");
        }
        if t.is_char_device() {
            return Some("a character device");
        }
        if t.is_block_device() {
            return Some("a block device");
        }
        if t.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a file")
}

/// Reads at most `limits.max_bytes` from a reader; one byte more is
/// [`ErrorKind::TooLarge`], so an endless stream ends at the limit.
///
/// # Errors
/// [`ErrorKind::Io`] or [`ErrorKind::TooLarge`].
pub fn read_bounded(reader: impl std::io::Read, limits: ReadLimits) -> Result<Vec<u8>, Error> {
    read_bounded_into(reader, limits, Vec::new())
}

/// [`read_bounded`] into `bytes` (empty, with room for what is expected):
/// a file of known length is read without growing its buffer step by step.
fn read_bounded_into(
    reader: impl std::io::Read,
    limits: ReadLimits,
    mut bytes: Vec<u8>,
) -> Result<Vec<u8>, Error> {
    use std::io::Read;
    reader
        .take(limits.max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| Error::from(ErrorKind::Io(e)))?;
    if bytes.len() as u64 > limits.max_bytes {
        return Err(Error::new(ErrorKind::TooLarge { limit_bytes: limits.max_bytes }));
    }
    Ok(bytes)
}

/// Reads a whole regular file, at most `limits.max_bytes`. Anything else (a
/// directory, a FIFO, a device such as `/dev/zero`) is refused before it is
/// opened, so that nothing blocks or reads without end. Errors name the file.
///
/// # Errors
/// [`ErrorKind::NotRegularFile`], [`ErrorKind::TooLarge`], [`ErrorKind::Io`].
pub fn read_file_bounded(path: impl AsRef<Path>, limits: ReadLimits) -> Result<Vec<u8>, Error> {
    let path = path.as_ref();
    let at = |e: Error| e.with_path(path);
    let io = |e: std::io::Error| at(Error::from(ErrorKind::Io(e)));
    let meta = std::fs::metadata(path).map_err(io)?;
    if let Some(what) = file_kind(meta.file_type()) {
        return Err(at(Error::new(ErrorKind::NotRegularFile { what })));
    }
    if meta.len() > limits.max_bytes {
        return Err(at(Error::new(ErrorKind::TooLarge { limit_bytes: limits.max_bytes })));
    }
    let file = std::fs::File::open(path).map_err(io)?;
    // The file may have been swapped between the two looks.
    let meta = file.metadata().map_err(io)?;
    if let Some(what) = file_kind(meta.file_type()) {
        return Err(at(Error::new(ErrorKind::NotRegularFile { what })));
    }
    // Room for the length seen and the read that finds the end; a file
    // grown since is read on, within the limit.
    let room = usize::try_from(meta.len().min(limits.max_bytes)).unwrap_or(0).saturating_add(1);
    read_bounded_into(file, limits, Vec::with_capacity(room)).map_err(at)
}

/// Reads a test from bytes in any supported format, chosen by the name's
/// extension or, for other names, by content.
///
/// # Errors
/// The chosen reader's errors.
pub fn read_slice(name: &Path, bytes: &[u8], csv_options: &csv::CsvOptions) -> Result<Test, Error> {
    let format = Format::from_extension(name).unwrap_or_else(|| Format::sniff(bytes));
    format.read_slice(bytes, csv_options)
}

/// Reads a test file in any supported format, chosen by extension or, for
/// other names, by content, within the default [`ReadLimits`]. Errors name
/// the file.
///
/// # Errors
/// As [`read_path_with`].
pub fn read_path(path: impl AsRef<Path>, csv_options: &csv::CsvOptions) -> Result<Test, Error> {
    read_path_with(path, csv_options, ReadLimits::default())
}

/// [`read_path`] with the default CSV options: a `.b5r` or JSON test needs
/// none, and a CSV file that names its radius and feed in its header none
/// either.
///
/// ```no_run
/// let test = ballbar_data::read("my test.b5r")?;
/// println!("{} runs of the {} plane", test.runs.len(), test.plane.test_plane.as_str());
/// # Ok::<(), ballbar_data::Error>(())
/// ```
///
/// # Errors
/// As [`read_path_with`].
pub fn read(path: impl AsRef<Path>) -> Result<Test, Error> {
    read_path(path, &csv::CsvOptions::default())
}

/// [`read_path`] within the given limits.
///
/// # Errors
/// [`read_file_bounded`]'s errors, or the chosen reader's.
pub fn read_path_with(
    path: impl AsRef<Path>,
    csv_options: &csv::CsvOptions,
    limits: ReadLimits,
) -> Result<Test, Error> {
    let path = path.as_ref();
    let bytes = read_file_bounded(path, limits)?;
    read_slice(path, &bytes, csv_options).map_err(|e| e.with_path(path))
}

/// Checks UTF-8, pointing at the first bad byte.
pub(crate) fn utf8(bytes: &[u8]) -> Result<&str, Error> {
    if bytes.is_empty() {
        return Err(Error::new(ErrorKind::Empty));
    }
    // simdutf8's check is the fast one; std's pass, where it fails, says
    // where.
    if let Ok(text) = simdutf8::basic::from_utf8(bytes) {
        return Ok(text);
    }
    std::str::from_utf8(bytes).map_err(|e| {
        let good = e.valid_up_to();
        let text = std::str::from_utf8(&bytes[..good]).unwrap_or("");
        let mut loc = Location::at_byte(text, good);
        loc.byte = Some(good as u64);
        Error::new(ErrorKind::NotUtf8).with_location(loc)
    })
}
