//! CSV: one row per sample, for data that do not come as `.b5r`.
//!
//! # Format
//!
//! ```text
//! # ballbar-csv 1
//! # test_radius_mm = 100
//! # programmed_feed_mm_per_min = 1000
//! # plane.test_plane = "XY"
//! # machine = "Mill 3"
//! direction,angle_deg,deviation_um,time_s,part
//! CCW,45.119,-1.19,4.7,arc
//! ```
//!
//! * Leading lines that start with `#` carry the test metadata as
//!   `key = value`. Keys are the JSON field names of [`Test`], nested ones
//!   joined with `.` (`ballbar.serial_number`, `plane.a_axis_name`); values
//!   are JSON (`100`, `"text"`, `true`, `["CCW","CW"]`), and a value that is
//!   not JSON is taken as a string (`# machine = Mill 3`). Per-run values
//!   are `run.CCW.temperature_c` and `run.CCW.sample_rate_hz`. Other `#`
//!   lines are comments. Vendor results are not carried by CSV. A key has at
//!   most 8 parts and 256 bytes.
//! * `test_radius_mm` and `programmed_feed_mm_per_min` are required, from
//!   the file or from [`CsvOptions`]; `nominal_length_mm` defaults to the
//!   radius; `start_angle_deg` and `end_angle_deg` default to the span of the
//!   first run's angles (a span within one step of 360° is a full circle).
//! * The header names the columns, in any order, case-insensitively:
//!   `direction` (`CCW`/`CW`), `angle_deg` (θ from +A towards +B),
//!   `deviation_um` (measured minus nominal bar length, µm), and optionally
//!   `time_s` and `part` (`lead-in`, `arc`, `lead-out`; default `arc`).
//!   The rows of one run are contiguous and in time order.
//! * A plain two-column file `angle_deg,deviation_um` (with or without that
//!   header) is one run; its direction comes from `# direction = CW`, or
//!   else from the sense of the angles (increasing = CCW).
//!
//! Deviations convert between µm and the model's mm by moving the decimal
//! point, so writing and reading back gives the very same `f64`.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

use serde_json::{Map, Value};

use crate::error::{Error, ErrorKind, Location, clip};
use crate::model::{Direction, Run, Test};

/// The most `.`-separated parts a metadata key may have.
const MAX_KEY_PARTS: usize = 8;

/// The longest metadata key, bytes.
const MAX_KEY_BYTES: usize = 256;

/// Values to use where a CSV file does not give them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CsvOptions {
    /// Nominal test radius, mm.
    pub test_radius_mm: Option<f64>,
    /// Programmed feed, mm/min.
    pub programmed_feed_mm_per_min: Option<f64>,
}

/// Parses a decimal number scaled by `10^exp10`, exactly rounded once.
fn parse_scaled(text: &str, exp10: i32) -> Result<f64, ErrorKind> {
    let t = text.trim();
    let bad = || ErrorKind::InvalidNumber { text: clip(t) };
    if t.is_empty() || t.contains(|c: char| c.is_ascii_alphabetic() && c != 'e' && c != 'E') {
        return Err(bad());
    }
    let (mantissa, exp) = match t.find(['e', 'E']) {
        Some(i) => (&t[..i], t[i + 1..].parse::<i32>().map_err(|_| bad())?),
        None => (t, 0),
    };
    let v: f64 = format!("{mantissa}e{}", exp.saturating_add(exp10)).parse().map_err(|_| bad())?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ErrorKind::NonFiniteValue { what: "value", index: 0, value: clip(t) })
    }
}

/// Formats `v · 1000` exactly, from the shortest decimal form of `v`.
fn format_times_1000(v: f64) -> String {
    let s = format!("{v}");
    let (sign, digits) = match s.strip_prefix('-') {
        Some(d) => ("-", d),
        None => ("", s.as_str()),
    };
    let (int, frac) = digits.split_once('.').unwrap_or((digits, ""));
    let mut frac = frac.to_string();
    while frac.len() < 3 {
        frac.push('0');
    }
    let new_int = format!("{int}{}", &frac[..3]);
    let new_int = new_int.trim_start_matches('0');
    let new_int = if new_int.is_empty() { "0" } else { new_int };
    let rest = frac[3..].trim_end_matches('0');
    if rest.is_empty() { format!("{sign}{new_int}") } else { format!("{sign}{new_int}.{rest}") }
}

fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                flatten(&key, x, out);
            }
        }
        other => out.push((prefix.to_string(), other.to_string())),
    }
}

fn insert_path(root: &mut Map<String, Value>, key: &str, value: Value) {
    let mut parts = key.split('.').peekable();
    let mut map = root;
    while let Some(p) = parts.next() {
        if parts.peek().is_none() {
            map.insert(p.to_string(), value);
            return;
        }
        let entry = map.entry(p.to_string()).or_insert_with(|| Value::Object(Map::new()));
        if !entry.is_object() {
            *entry = Value::Object(Map::new());
        }
        let Value::Object(m) = entry else { return };
        map = m;
    }
}

#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Part {
    LeadIn,
    Arc,
    LeadOut,
}

#[derive(Default)]
struct RunRows {
    readings_mm: Vec<f64>,
    angles_deg: Vec<f64>,
    times_s: Vec<Option<f64>>,
    parts: Vec<Part>,
    first_line: u64,
}

struct Meta {
    line: u64,
    value: Value,
}

/// Reads a CSV document from text.
///
/// # Errors
/// [`ErrorKind::Csv`], [`ErrorKind::InvalidNumber`],
/// [`ErrorKind::UnknownDirection`], [`ErrorKind::DuplicateRun`],
/// [`ErrorKind::MissingMetadata`] and the model's invariants, with the line,
/// record and sample index.
pub fn from_str(text: &str) -> Result<Test, Error> {
    from_str_with(text, &CsvOptions::default())
}

/// Reads a CSV document from text, with defaults for absent metadata.
///
/// # Errors
/// As [`from_str`].
pub fn from_str_with(text: &str, options: &CsvOptions) -> Result<Test, Error> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if text.trim().is_empty() {
        return Err(Error::new(ErrorKind::Empty));
    }
    // Metadata: the leading `#` and blank lines.
    let mut meta: BTreeMap<String, Meta> = BTreeMap::new();
    let mut body_start = 0usize;
    let mut body_line = 1u64;
    for (i, line) in text.split_inclusive('\n').enumerate() {
        let t = line.trim();
        if !(t.is_empty() || t.starts_with('#')) {
            break;
        }
        body_start += line.len();
        body_line = i as u64 + 2;
        let Some(kv) = t.strip_prefix('#') else { continue };
        let Some((k, v)) = kv.split_once('=') else { continue };
        let (k, v) = (k.trim(), v.trim());
        if k.is_empty() || k.contains(char::is_whitespace) {
            continue;
        }
        // Every key of the model has at most three parts (`run.CCW.temperature_c`);
        // a bound keeps the nesting built from a key, and its drop, shallow.
        let parts = k.split('.').count();
        if parts > MAX_KEY_PARTS || k.len() > MAX_KEY_BYTES {
            return Err(Error::new(ErrorKind::Csv {
                message: format!(
                    "metadata key '{}' is too long ({parts} parts, {} bytes; at most {MAX_KEY_PARTS} parts and {MAX_KEY_BYTES} bytes)",
                    clip(k),
                    k.len()
                ),
            })
            .with_location(Location { line: Some(i as u64 + 1), ..Location::default() }));
        }
        let value = serde_json::from_str(v).unwrap_or_else(|_| Value::String(v.to_string()));
        meta.insert(k.to_string(), Meta { line: i as u64 + 1, value });
    }
    let body = &text[body_start..];
    let meta_err = |kind: ErrorKind, key: &str| {
        let line = meta.get(key).map(|m| m.line);
        Error::new(kind).with_location(Location { line, ..Location::default() })
    };

    let mut rdr = ::csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(::csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(body.as_bytes());
    let mut records = rdr.records();
    let csv_err = |e: ::csv::Error| {
        let line = e.position().map(|p| p.line() + body_line - 1);
        Error::new(ErrorKind::Csv { message: e.to_string() })
            .with_location(Location { line, ..Location::default() })
    };
    let Some(first) = records.next().transpose().map_err(csv_err)? else {
        return Err(Error::new(ErrorKind::Csv { message: "no data rows".into() }));
    };
    let first_is_data = first.get(0).is_some_and(|f| parse_scaled(f, 0).is_ok());
    let header: Vec<String> = if first_is_data {
        vec!["angle_deg".into(), "deviation_um".into()]
    } else {
        first.iter().map(|h| h.to_ascii_lowercase()).collect()
    };
    let col = |name: &str| header.iter().position(|h| h == name);
    let (c_dir, c_ang, c_dev, c_time, c_part) =
        (col("direction"), col("angle_deg"), col("deviation_um"), col("time_s"), col("part"));
    let header_line = body_line;
    let (Some(c_ang), Some(c_dev)) = (c_ang, c_dev) else {
        return Err(Error::new(ErrorKind::Csv {
            message: format!(
                "the header must name angle_deg and deviation_um (found: {})",
                clip(&header.join(","))
            ),
        })
        .with_location(Location { line: Some(header_line), ..Location::default() }));
    };
    let default_direction = match meta.get("direction") {
        Some(m) => Some(
            m.value
                .as_str()
                .unwrap_or("")
                .parse::<Direction>()
                .map_err(|k| meta_err(k, "direction"))?,
        ),
        None => None,
    };

    let mut runs: Vec<(Option<Direction>, RunRows)> = Vec::new();
    let mut pending = if first_is_data { Some(first) } else { None };
    let mut record_no = 0u64;
    loop {
        let rec = match pending.take() {
            Some(r) => r,
            None => match records.next() {
                Some(r) => r.map_err(csv_err)?,
                None => break,
            },
        };
        record_no += 1;
        let line = rec.position().map_or(0, |p| p.line() + body_line - 1);
        let at = |kind: ErrorKind, column: &str| {
            Error::new(kind).with_location(Location {
                line: Some(line),
                record: Some(record_no),
                element: Some(column.to_string()),
                ..Location::default()
            })
        };
        let field = |c: usize| rec.get(c).unwrap_or("");
        let direction = match c_dir {
            Some(c) => Some(field(c).parse::<Direction>().map_err(|k| at(k, "direction"))?),
            None => default_direction,
        };
        let angle = parse_scaled(field(c_ang), 0).map_err(|k| at(k, "angle_deg"))?;
        let dev_mm = parse_scaled(field(c_dev), -3).map_err(|k| at(k, "deviation_um"))?;
        let time = match c_time.map(field) {
            Some(t) if !t.is_empty() => Some(parse_scaled(t, 0).map_err(|k| at(k, "time_s"))?),
            _ => None,
        };
        let part = match c_part.map(field) {
            None | Some("") => Part::Arc,
            Some(p) => match p.to_ascii_lowercase().as_str() {
                "lead-in" => Part::LeadIn,
                "arc" => Part::Arc,
                "lead-out" => Part::LeadOut,
                _ => {
                    return Err(at(
                        ErrorKind::InvalidValue {
                            what: "part (expected lead-in, arc or lead-out)",
                            text: clip(p),
                        },
                        "part",
                    ));
                }
            },
        };
        let same = runs.last().is_some_and(|(d, _)| *d == direction);
        if !same {
            if runs.iter().any(|(d, _)| *d == direction) {
                let kind = match direction {
                    Some(d) => ErrorKind::DuplicateRun { direction: d },
                    None => ErrorKind::Csv { message: "rows of one run are not contiguous".into() },
                };
                return Err(at(kind, "direction"));
            }
            runs.push((direction, RunRows { first_line: line, ..RunRows::default() }));
        }
        let Some((_, rows)) = runs.last_mut() else { continue };
        if rows.parts.last().is_some_and(|&p| p > part) {
            return Err(at(
                ErrorKind::Csv {
                    message: "parts out of order (lead-in, then arc, then lead-out)".into(),
                },
                "part",
            ));
        }
        rows.readings_mm.push(dev_mm);
        rows.angles_deg.push(angle);
        rows.times_s.push(time);
        rows.parts.push(part);
    }

    let mut built = Vec::new();
    for (direction, rows) in runs {
        let line = rows.first_line;
        let at = |kind: ErrorKind| {
            Error::new(kind).with_location(Location { line: Some(line), ..Location::default() })
        };
        let direction = direction.unwrap_or_else(|| {
            let a = &rows.angles_deg;
            if a.len() >= 2 && a[a.len() - 1] < a[0] { Direction::Cw } else { Direction::Ccw }
        });
        let start = rows.parts.iter().take_while(|&&p| p == Part::LeadIn).count();
        let arc = rows.parts.iter().filter(|&&p| p == Part::Arc).count();
        if arc == 0 {
            return Err(at(ErrorKind::Csv {
                message: format!("the {direction} run has no arc rows"),
            }));
        }
        let mut run = Run::new(direction, rows.readings_mm, start, start + arc - 1)
            .map_err(at)?
            .with_angles_deg(rows.angles_deg)
            .map_err(at)?;
        let given = rows.times_s.iter().filter(|t| t.is_some()).count();
        if given == rows.times_s.len() {
            run = run.with_times_s(rows.times_s.into_iter().flatten().collect()).map_err(at)?;
        } else if given > 0 {
            return Err(at(ErrorKind::Csv {
                message: format!("time_s is given for only some rows of the {direction} run"),
            }));
        }
        let key = |name: &str| format!("run.{direction}.{name}");
        let num_meta = |name: &str| -> Result<Option<f64>, Error> {
            match meta.get(&key(name)) {
                None => Ok(None),
                Some(m) => m.value.as_f64().map(Some).ok_or_else(|| {
                    meta_err(
                        ErrorKind::InvalidNumber { text: clip(&m.value.to_string()) },
                        &key(name),
                    )
                }),
            }
        };
        run = run
            .with_temperature_c(num_meta("temperature_c")?)
            .with_sample_rate_hz(num_meta("sample_rate_hz")?);
        built.push(run);
    }

    // Metadata into a test: defaults, then the file's keys, then checks.
    let mut base = Test::new(1.0, 1.0, crate::Plane::new(crate::TestPlane::Xy));
    base.spec_version = String::new();
    let Value::Object(mut obj) = serde_json::to_value(&base).map_err(json_kind)? else {
        return Err(Error::new(ErrorKind::Json { message: "test is not an object".into() }));
    };
    for (k, m) in &meta {
        if !k.starts_with("run.") && k != "direction" {
            insert_path(&mut obj, k, m.value.clone());
        }
    }
    let required = |key: &'static str, opt: Option<f64>| -> Result<(), Error> {
        if meta.contains_key(key) || opt.is_some() {
            Ok(())
        } else {
            Err(Error::new(ErrorKind::MissingMetadata {
                key,
                hint: "give it as a '# key = value' line before the header",
            }))
        }
    };
    required("test_radius_mm", options.test_radius_mm)?;
    required("programmed_feed_mm_per_min", options.programmed_feed_mm_per_min)?;
    for (key, opt) in [
        ("test_radius_mm", options.test_radius_mm),
        ("programmed_feed_mm_per_min", options.programmed_feed_mm_per_min),
    ] {
        if let (false, Some(v)) = (meta.contains_key(key), opt) {
            obj.insert(key.to_string(), Value::from(v));
        }
    }
    if !meta.contains_key("nominal_length_mm") {
        let r = obj.get("test_radius_mm").cloned().unwrap_or(Value::Null);
        obj.insert("nominal_length_mm".into(), r);
    }
    let mut test: Test = match serde_json::from_value(Value::Object(obj.clone())) {
        Ok(t) => t,
        Err(e) => {
            // Name the key whose value does not fit.
            let culprit = meta.iter().find(|(k, m)| {
                let mut probe = serde_json::to_value(&base).ok();
                if let Some(Value::Object(p)) = probe.as_mut() {
                    insert_path(p, k, m.value.clone());
                }
                probe.is_some_and(|p| serde_json::from_value::<Test>(p).is_err())
            });
            let (line, key) =
                culprit.map_or((None, String::new()), |(k, m)| (Some(m.line), k.clone()));
            return Err(Error::new(ErrorKind::Csv { message: format!("metadata {key}: {e}") })
                .with_location(Location { line, ..Location::default() }));
        }
    };
    test.runs = built;
    if let (false, false, Some(r)) = (
        meta.contains_key("start_angle_deg"),
        meta.contains_key("end_angle_deg"),
        test.runs.first(),
    ) {
        let (s, e) = default_arc(r);
        test.start_angle_deg = s;
        test.end_angle_deg = e;
    }
    test.validate()?;
    Ok(test)
}

/// Start and end angle from a run's own angles: half a step outside the
/// first and last arc samples, a full circle within one step of 360°.
fn default_arc(run: &Run) -> (f64, f64) {
    let Some(a) = run.angles_deg() else { return (0.0, 0.0) };
    let arc = &a[run.start_index()..=run.end_index()];
    let n = arc.len();
    let (first, last) = (arc[0], arc[n - 1]);
    let step = if n > 1 { (last - first).abs() / (n - 1) as f64 } else { 0.0 };
    let span = (last - first).abs() + step;
    let (lo, hi) = if last >= first { (first, last) } else { (last, first) };
    let start = lo - step / 2.0;
    if (span - 360.0).abs() <= step.max(1e-9) || span > 360.0 {
        (start, start)
    } else {
        (start, hi + step / 2.0)
    }
}

fn json_kind(e: serde_json::Error) -> Error {
    Error::new(ErrorKind::Json { message: e.to_string() })
}

/// Reads a CSV document from bytes (UTF-8, BOM optional).
///
/// # Errors
/// [`ErrorKind::NotUtf8`], or as [`from_str_with`].
pub fn from_slice_with(bytes: &[u8], options: &CsvOptions) -> Result<Test, Error> {
    from_str_with(crate::utf8(bytes)?, options)
}

/// Reads a CSV document from a reader.
///
/// # Errors
/// [`ErrorKind::Io`], [`ErrorKind::TooLarge`] past the default
/// [`ReadLimits`](crate::ReadLimits), or as [`from_slice_with`].
pub fn from_reader_with(reader: impl Read, options: &CsvOptions) -> Result<Test, Error> {
    let bytes = crate::read_bounded(reader, crate::ReadLimits::default())?;
    from_slice_with(&bytes, options)
}

/// Reads a CSV file; errors name the file.
///
/// # Errors
/// As [`from_slice_with`], plus those of
/// [`read_file_bounded`](crate::read_file_bounded).
pub fn from_path_with(path: impl AsRef<Path>, options: &CsvOptions) -> Result<Test, Error> {
    let path = path.as_ref();
    let b = crate::read_file_bounded(path, crate::ReadLimits::default())?;
    from_slice_with(&b, options).map_err(|e| e.with_path(path))
}

/// Writes a test as CSV: metadata lines, header, one row per reading.
///
/// Every reading is written, overshoot included (`part` tells which), with
/// its angle (explicit, or by the `.b5r` angle rule) and its time when known
/// (explicit, or index / sample rate). Vendor results are not written.
///
/// # Errors
/// A test that breaks its invariants ([`Test::validate`]).
pub fn to_string(test: &Test) -> Result<String, Error> {
    test.validate()?;
    let mut out = String::from("# ballbar-csv 1\n");
    let mut bare = test.clone();
    bare.runs.clear();
    bare.vendor = Default::default();
    let v = serde_json::to_value(&bare).map_err(json_kind)?;
    let mut lines = Vec::new();
    flatten("", &v, &mut lines);
    for (k, val) in lines {
        if k == "runs" || k.starts_with("vendor") {
            continue;
        }
        out.push_str(&format!("# {k} = {val}\n"));
    }
    for r in &test.runs {
        if let Some(t) = r.temperature_c() {
            out.push_str(&format!(
                "# run.{}.temperature_c = {}\n",
                r.direction(),
                crate::b5r::num(t)
            ));
        }
        if let Some(hz) = r.sample_rate_hz() {
            out.push_str(&format!(
                "# run.{}.sample_rate_hz = {}\n",
                r.direction(),
                crate::b5r::num(hz)
            ));
        }
    }
    let with_time = test.runs.iter().any(|r| r.times_s().is_some() || r.sample_rate_hz().is_some());
    out.push_str(if with_time {
        "direction,angle_deg,deviation_um,time_s,part\n"
    } else {
        "direction,angle_deg,deviation_um,part\n"
    });
    let arc = test.arc();
    for r in &test.runs {
        for s in r.all_samples(arc) {
            let i = s.reading_index;
            let part = if i < r.start_index() {
                "lead-in"
            } else if i > r.end_index() {
                "lead-out"
            } else {
                "arc"
            };
            out.push_str(r.direction().as_str());
            out.push(',');
            out.push_str(&format!("{}", s.angle_deg));
            out.push(',');
            out.push_str(&format_times_1000(r.readings_mm()[i]));
            if with_time {
                out.push(',');
                if let Some(t) = s.time_s {
                    out.push_str(&format!("{t}"));
                }
            }
            out.push(',');
            out.push_str(part);
            out.push('\n');
        }
    }
    Ok(out)
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact conversion is what is tested
mod tests {
    use super::*;

    #[test]
    fn micrometre_text_round_trips_exactly() {
        for v in [-0.00119, 0.0, 1e-7, 123.456789, -5e-9, 0.1 + 0.2, 1.0 / 3.0, 7.0] {
            let um = format_times_1000(v);
            assert_eq!(parse_scaled(&um, -3).ok(), Some(v), "{v} -> {um}");
        }
        assert_eq!(format_times_1000(-0.00119), "-1.19");
        assert_eq!(format_times_1000(0.1), "100");
    }

    #[test]
    fn scaled_parse_handles_exponents_and_rejects_junk() {
        assert_eq!(parse_scaled("1.5e3", -3).ok(), Some(1.5));
        assert_eq!(parse_scaled("+2", -3).ok(), Some(0.002));
        assert!(matches!(parse_scaled("inf", 0), Err(ErrorKind::InvalidNumber { .. })));
        assert!(matches!(parse_scaled("1e999", 0), Err(ErrorKind::NonFiniteValue { .. })));
        assert!(parse_scaled("", 0).is_err());
        assert!(parse_scaled("1.2.3", 0).is_err());
    }
}
