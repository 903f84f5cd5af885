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
mod vendor;
mod xml;

use std::path::Path;

pub use error::{Error, ErrorKind, Location};
pub use model::{
    ArcSample, ArcSpec, Ballbar, Calibrator, Date, DateTime, Direction, Instrument, Plane, Run,
    Software, Test, TestPlane, View,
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

/// Reads a test file in any supported format, chosen by extension or, for
/// other names, by content. Errors name the file.
///
/// # Errors
/// [`ErrorKind::Io`], or the chosen reader's errors.
pub fn read_path(path: impl AsRef<Path>, csv_options: &csv::CsvOptions) -> Result<Test, Error> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| Error::from(ErrorKind::Io(e)).with_path(path))?;
    let format = Format::from_extension(path).unwrap_or_else(|| Format::sniff(&bytes));
    format.read_slice(&bytes, csv_options).map_err(|e| e.with_path(path))
}

/// Checks UTF-8, pointing at the first bad byte.
pub(crate) fn utf8(bytes: &[u8]) -> Result<&str, Error> {
    if bytes.is_empty() {
        return Err(Error::new(ErrorKind::Empty));
    }
    std::str::from_utf8(bytes).map_err(|e| {
        let good = e.valid_up_to();
        let text = std::str::from_utf8(&bytes[..good]).unwrap_or("");
        let mut loc = Location::at_byte(text, good);
        loc.byte = Some(good as u64);
        Error::new(ErrorKind::NotUtf8).with_location(loc)
    })
}
