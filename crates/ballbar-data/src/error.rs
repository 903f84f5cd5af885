//! Typed errors that say what is wrong and where.
//!
//! An [`Error`] is an [`ErrorKind`] (what) plus a [`Location`] (where: file,
//! line and column, element path, sample index, CSV record). It displays as
//! one line: `FILE: what (line L, column C, element PATH, sample K)`.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::model::Direction;

/// What went wrong. New variants may be added.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The input is empty.
    #[error("the file is empty")]
    Empty,
    /// The input is not valid UTF-8.
    #[error("the file is not UTF-8 text")]
    NotUtf8,
    /// The input is not well-formed XML.
    #[error("not well-formed XML: {message}")]
    NotXml {
        /// The XML parser's message.
        message: String,
    },
    /// The input ends before the document is complete.
    #[error("the file ends before the document is complete (<{element}> is not closed)")]
    Truncated {
        /// The innermost element left open.
        element: String,
    },
    /// Elements are nested deeper than any test file needs.
    #[error("elements are nested more than {limit} deep")]
    TooDeep {
        /// The deepest nesting accepted.
        limit: usize,
    },
    /// The document holds more elements and attributes than any test file needs.
    #[error("the document holds more than {limit} elements and attributes")]
    TooManyNodes {
        /// The most accepted.
        limit: usize,
    },
    /// The input is larger than the limit the reader was given.
    #[error("the file is larger than the input limit of {} MiB", limit_bytes / (1 << 20))]
    TooLarge {
        /// The limit, bytes.
        limit_bytes: u64,
    },
    /// The path names something other than a regular file.
    #[error("not a regular file ({what}); only regular files and - (standard input) are read")]
    NotRegularFile {
        /// What it is: a directory, a FIFO, a device, ….
        what: &'static str,
    },
    /// A value is outside the range any ballbar test can have.
    #[error("{what} {value} {unit} is outside {range}")]
    OutOfRange {
        /// What the value is.
        what: &'static str,
        /// The value as text (plain, or with an exponent beyond 10⁹).
        value: String,
        /// Its unit.
        unit: &'static str,
        /// The range accepted, as text (`0 < R ≤ 10000 mm`).
        range: String,
    },
    /// The root element is not `TEST_DOCUMENT`.
    #[error("the root element is <{found}>, expected <TEST_DOCUMENT>")]
    WrongRoot {
        /// The root element found.
        found: String,
    },
    /// A required element is absent.
    #[error("missing required element <{element}>")]
    MissingElement {
        /// Its name.
        element: String,
    },
    /// A required attribute is absent.
    #[error("missing required attribute {attribute}")]
    MissingAttribute {
        /// Its name.
        attribute: String,
    },
    /// Required test metadata is absent from a CSV file.
    #[error("missing test metadata '{key}' ({hint})")]
    MissingMetadata {
        /// The metadata key.
        key: &'static str,
        /// How to give it.
        hint: &'static str,
    },
    /// A number could not be parsed.
    #[error("'{text}' is not a number")]
    InvalidNumber {
        /// The offending text (shortened if long).
        text: String,
    },
    /// A value is NaN or infinite.
    #[error("{what} {value} is not finite")]
    NonFiniteValue {
        /// What the value is.
        what: &'static str,
        /// Index of the value in its list (0 for a single value).
        index: usize,
        /// The value as text.
        value: String,
    },
    /// A value is not one of the allowed ones.
    #[error("invalid {what}: '{text}'")]
    InvalidValue {
        /// What the value is.
        what: &'static str,
        /// The offending text.
        text: String,
    },
    /// `START_INDEX` is greater than `END_INDEX`.
    #[error("START_INDEX {start} is greater than END_INDEX {end}")]
    IndexOrder {
        /// `START_INDEX`.
        start: usize,
        /// `END_INDEX`.
        end: usize,
    },
    /// An index points past the readings.
    #[error("END_INDEX {index} is past the last reading (the run has {len} readings)")]
    IndexPastReadings {
        /// The index.
        index: usize,
        /// Number of readings.
        len: usize,
    },
    /// The test radius is zero or negative.
    #[error("test radius {value} mm is not positive")]
    NonPositiveRadius {
        /// The radius, mm.
        value: f64,
    },
    /// The bar length is zero or negative.
    #[error("nominal bar length {value} mm is not positive")]
    NonPositiveLength {
        /// The length, mm.
        value: f64,
    },
    /// A run direction other than CCW or CW.
    #[error("unknown run direction '{text}' (expected CCW or CW)")]
    UnknownDirection {
        /// The offending text.
        text: String,
    },
    /// Two runs have the same direction.
    #[error("a second run with direction {direction}")]
    DuplicateRun {
        /// The repeated direction.
        direction: Direction,
    },
    /// A per-reading list has the wrong length.
    #[error("{found} {what} for {expected} readings")]
    LengthMismatch {
        /// What the list holds.
        what: &'static str,
        /// Number of readings.
        expected: usize,
        /// Number of values.
        found: usize,
    },
    /// A CSV-level problem (bad quoting, wrong number of fields, …).
    #[error("{message}")]
    Csv {
        /// What the CSV layer said.
        message: String,
    },
    /// A JSON-level problem.
    #[error("{message}")]
    Json {
        /// What the JSON layer said.
        message: String,
    },
    /// The file format could not be told from the name or the content.
    #[error("unknown file format (expected .b5r, .csv or .json)")]
    UnknownFormat,
    /// Reading the file failed.
    #[error("cannot read the file: {0}")]
    Io(#[from] std::io::Error),
}

/// Where a problem is. Every part is optional.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Location {
    /// 1-based line.
    pub line: Option<u64>,
    /// 1-based column, in characters.
    pub column: Option<u64>,
    /// Byte offset from the start of the input.
    pub byte: Option<u64>,
    /// Element path, e.g. `TEST_DOCUMENT/RUN_RESULTS/BALLBAR_RUN[2]/READINGS`.
    pub element: Option<String>,
    /// 0-based index of the sample (reading) concerned.
    pub sample_index: Option<usize>,
    /// 1-based CSV record (data row) number.
    pub record: Option<u64>,
}

impl Location {
    /// Line and column of a byte offset in `text`.
    pub fn at_byte(text: &str, byte: usize) -> Location {
        let byte = byte.min(text.len());
        let before = &text.as_bytes()[..byte];
        let line = before.iter().filter(|&&b| b == b'\n').count() as u64 + 1;
        let line_start = before.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
        let column = String::from_utf8_lossy(&before[line_start..]).chars().count() as u64 + 1;
        Location {
            line: Some(line),
            column: Some(column),
            byte: Some(byte as u64),
            ..Location::default()
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut parts = Vec::new();
        if let Some(l) = self.line {
            parts.push(format!("line {l}"));
        }
        if let Some(c) = self.column {
            parts.push(format!("column {c}"));
        }
        if let Some(r) = self.record {
            parts.push(format!("record {r}"));
        }
        if let Some(e) = &self.element {
            parts.push(format!("element {e}"));
        }
        if let Some(s) = self.sample_index {
            parts.push(format!("sample {s}"));
        }
        f.write_str(&parts.join(", "))
    }
}

/// An error from a reader or writer: what ([`ErrorKind`]) and where ([`Location`]).
#[derive(Debug)]
pub struct Error(Box<Inner>);

#[derive(Debug)]
struct Inner {
    kind: ErrorKind,
    location: Location,
    path: Option<PathBuf>,
}

impl Error {
    /// An error with no location yet.
    pub fn new(kind: ErrorKind) -> Error {
        Error(Box::new(Inner { kind, location: Location::default(), path: None }))
    }

    /// What went wrong.
    pub fn kind(&self) -> &ErrorKind {
        &self.0.kind
    }

    /// Consumes the error, giving what went wrong.
    pub fn into_kind(self) -> ErrorKind {
        self.0.kind
    }

    /// Where it went wrong.
    pub fn location(&self) -> &Location {
        &self.0.location
    }

    /// The file, when known.
    pub fn path(&self) -> Option<&Path> {
        self.0.path.as_deref()
    }

    /// Sets the location, keeping parts already set.
    pub(crate) fn with_location(mut self, loc: Location) -> Error {
        let l = &mut self.0.location;
        l.line = l.line.or(loc.line);
        l.column = l.column.or(loc.column);
        l.byte = l.byte.or(loc.byte);
        l.element = l.element.take().or(loc.element);
        l.sample_index = l.sample_index.or(loc.sample_index);
        l.record = l.record.or(loc.record);
        self
    }

    /// Sets the element path unless one is set.
    pub(crate) fn with_element(mut self, element: &str) -> Error {
        if self.0.location.element.is_none() {
            self.0.location.element = Some(element.to_string());
        }
        self
    }

    /// Sets the sample index unless one is set.
    pub(crate) fn with_sample(mut self, index: usize) -> Error {
        if self.0.location.sample_index.is_none() {
            self.0.location.sample_index = Some(index);
        }
        self
    }

    /// Sets the file the error is about.
    pub fn with_path(mut self, path: impl Into<PathBuf>) -> Error {
        self.0.path = Some(path.into());
        self
    }
}

impl From<ErrorKind> for Error {
    fn from(kind: ErrorKind) -> Error {
        // Per-value errors carry their index; surface it as the sample index.
        let index = match &kind {
            ErrorKind::NonFiniteValue { index, .. } => Some(*index),
            _ => None,
        };
        let e = Error::new(kind);
        match index {
            Some(i) => e.with_sample(i),
            None => e,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(p) = &self.0.path {
            write!(f, "{}: ", p.display())?;
        }
        write!(f, "{}", self.0.kind)?;
        let loc = self.0.location.to_string();
        if !loc.is_empty() {
            write!(f, " ({loc})")?;
        }
        Ok(())
    }
}

/// The message already includes any underlying I/O error, so no source is
/// chained (a chain would repeat it).
impl std::error::Error for Error {}

/// A number for a message: plain where it reads well, else with an exponent
/// (`1e300`, not three hundred digits).
pub(crate) fn show(v: f64) -> String {
    if v == 0.0 || (1e-4..1e9).contains(&v.abs()) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Shortens long offending text for messages.
pub(crate) fn clip(text: &str) -> String {
    const MAX: usize = 40;
    if text.chars().count() <= MAX {
        text.to_string()
    } else {
        let mut s: String = text.chars().take(MAX).collect();
        s.push('…');
        s
    }
}
