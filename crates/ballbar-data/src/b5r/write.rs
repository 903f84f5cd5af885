//! `.b5r` writer, in the layout of Renishaw's files: BOM, declaration,
//! two-space indent, LF, Renishaw's element order.

use std::borrow::Cow;
use std::cell::Cell;

use crate::error::ErrorKind;
use crate::xml::is_xml_char;

/// Escapes markup characters, and writes control characters as character
/// references so that a reader's end-of-line and attribute normalisation
/// cannot change them.
fn escape<'a>(s: &'a str, unwritable: &Cell<Option<char>>) -> Cow<'a, str> {
    let needs =
        |c: char| matches!(c, '<' | '>' | '&' | '"' | '\'') || (c.is_control() && c != '\n');
    if !s.contains(needs) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if !is_xml_char(c) => unwritable.set(unwritable.get().or(Some(c))),
            c if c.is_control() && c != '\n' => out.push_str(&format!("&#x{:X};", c as u32)),
            c => out.push(c),
        }
    }
    Cow::Owned(out)
}

/// In attributes a literal newline is normalised to a space by readers.
fn escape_attr<'a>(s: &'a str, unwritable: &Cell<Option<char>>) -> Cow<'a, str> {
    match escape(s, unwritable) {
        Cow::Borrowed(b) if !b.contains('\n') => Cow::Borrowed(b),
        other => Cow::Owned(other.replace('\n', "&#xA;")),
    }
}

use crate::error::Error;
use crate::model::Test;
use crate::vendor::Feature;

/// Formats a number so that it reads back to the same `f64`.
///
/// Renishaw writes readings with five decimals; where five decimals are
/// exact we do the same, otherwise the shortest exact form.
fn reading(v: f64, signed: bool) -> String {
    let s = fixed(v, 5);
    if signed && !s.starts_with('-') { format!("+{s}") } else { s }
}

/// `decimals` fixed decimals when that form is exact (Renishaw writes
/// `20.0`, `40.000`), else the shortest exact form.
fn fixed(v: f64, decimals: usize) -> String {
    let f = format!("{v:.decimals$}");
    if f.parse::<f64>().ok() == Some(v) { f } else { format!("{v}") }
}

/// Shortest exact decimal form of a number (`100`, `39.7887357729738`).
pub(crate) fn num(v: f64) -> String {
    format!("{v}")
}

fn bool_text(b: bool) -> &'static str {
    if b { "True" } else { "False" }
}

struct W {
    out: String,
    depth: usize,
    /// The first character met that XML 1.0 cannot hold.
    unwritable: Cell<Option<char>>,
}

impl W {
    fn indent(&mut self) {
        for _ in 0..self.depth {
            self.out.push_str("  ");
        }
    }

    fn tag(&mut self, name: &str, attrs: &[(&str, &str)]) {
        self.out.push('<');
        self.out.push_str(name);
        for (k, v) in attrs {
            self.out.push(' ');
            self.out.push_str(k);
            self.out.push_str("=\"");
            self.out.push_str(&escape_attr(v, &self.unwritable));
            self.out.push('"');
        }
    }

    fn open(&mut self, name: &str, attrs: &[(&str, &str)]) {
        self.indent();
        self.tag(name, attrs);
        self.out.push_str(">\n");
        self.depth += 1;
    }

    fn close(&mut self, name: &str) {
        self.depth -= 1;
        self.indent();
        self.out.push_str("</");
        self.out.push_str(name);
        self.out.push_str(">\n");
    }

    /// `<X a="b">text</X>`, also for empty text (`<X></X>`, as Renishaw does).
    fn leaf(&mut self, name: &str, attrs: &[(&str, &str)], text: &str) {
        self.indent();
        self.tag(name, attrs);
        self.out.push('>');
        self.out.push_str(&escape(text, &self.unwritable));
        self.out.push_str("</");
        self.out.push_str(name);
        self.out.push_str(">\n");
    }

    /// `<X a="b" />`.
    fn empty(&mut self, name: &str, attrs: &[(&str, &str)]) {
        self.indent();
        self.tag(name, attrs);
        self.out.push_str(" />\n");
    }

    fn opt_num(&mut self, name: &str, v: Option<f64>) {
        if let Some(v) = v {
            self.leaf(name, &[], &num(v));
        }
    }

    fn feature(&mut self, f: &Feature) {
        let valid = f.valid.map(bool_text);
        let mut attrs = vec![("NAME", f.name.as_str()), ("DT", f.unit.code())];
        if let Some(v) = valid {
            attrs.push(("VALID", v));
        }
        if let Some(s) = &f.status {
            attrs.push(("STATUS", s.as_str()));
        }
        self.leaf("FEATURE", &attrs, &num(f.value));
    }
}

/// Writes a test as `.b5r` text.
///
/// Explicit per-reading angles and times (from CSV input) have no place in
/// the format and are not written; per-run vendor features of a direction
/// without a run are not written either.
///
/// # Errors
/// The test's own invariants ([`Test::validate`]), and text holding a
/// character XML 1.0 cannot represent (C0 controls other than tab, LF, CR).
pub(crate) fn write_string(test: &Test) -> Result<String, Error> {
    test.validate()?;
    let signed = test.software.title.contains("Ballbar 20");
    let mut w = W { out: String::with_capacity(4096), depth: 0, unwritable: Cell::new(None) };
    w.out.push('\u{feff}');
    w.out.push_str("<?xml version=\"1.0\" encoding=\"utf-8\" standalone=\"yes\"?>\n");
    w.open("TEST_DOCUMENT", &[]);
    w.open("TEST_SPEC", &[("NAME", &test.name), ("version", &test.spec_version)]);
    w.open(
        "INSTRUMENT",
        &[("MANUFACTURER", &test.instrument.manufacturer), ("MODEL", &test.instrument.model)],
    );
    match test.instrument.calibration_required {
        Some(c) => w.open("DYNAMIC_BALLBAR", &[("CALIBRATION_REQUIRED", bool_text(c))]),
        None => w.open("DYNAMIC_BALLBAR", &[]),
    }
    w.leaf("NOMINAL_LENGTH", &[], &num(test.nominal_length_mm));
    w.leaf("PROGRAMMED_FEEDRATE", &[], &num(test.programmed_feed_mm_per_min));
    w.leaf("START_ANGLE", &[], &num(test.start_angle_deg));
    w.leaf("END_ANGLE", &[], &num(test.end_angle_deg));
    w.leaf("OVERSHOOT_ANGLE", &[], &num(test.overshoot_angle_deg));
    w.leaf("TEST_RADIUS", &[], &num(test.test_radius_mm));
    w.open(
        "PLANE",
        &[("VIEW", test.plane.view.as_str()), ("TEST_PLANE", test.plane.test_plane.as_str())],
    );
    w.leaf("A_AXIS_NAME", &[], &test.plane.a_axis_name);
    w.leaf("B_AXIS_NAME", &[], &test.plane.b_axis_name);
    w.close("PLANE");
    w.open("RUN_SPEC", &[]);
    for d in &test.run_order {
        w.leaf("RUN_DIRECTION", &[], d.as_str());
    }
    for fs in &test.vendor.tolerances {
        w.open("FEATURE_SPEC", &[("NAME", &fs.name), ("DT", fs.unit.code())]);
        for t in &fs.tolerances {
            w.open("TOLERANCE", &[("LEVEL", &t.level)]);
            w.opt_num("LOWER_LIMIT", t.lower_limit);
            w.opt_num("UPPER_LIMIT", t.upper_limit);
            w.close("TOLERANCE");
        }
        w.close("FEATURE_SPEC");
    }
    w.close("RUN_SPEC");
    w.leaf("CENTRE", &[], &test.centre);
    if let Some(s) = test.spindle_number {
        w.leaf("SPINDLE_NUMBER", &[], &s.to_string());
    }
    w.opt_num("SAMPLE_RATE", test.nominal_sample_rate_hz);
    if let Some(a) = test.averaging {
        w.empty("AVERAGING", &[("ENABLED", bool_text(a))]);
    }
    w.leaf("NC_PROGRAM_ID", &[], &test.nc_program_id);
    w.leaf("TEMP_MATERIAL_COEFFICIENT", &[], &num(test.material_coefficient_ppm_per_c));
    w.close("DYNAMIC_BALLBAR");
    w.close("INSTRUMENT");
    for a in &test.analyses_requested {
        w.empty("ANALYSIS_SPEC", &[("NAME", a)]);
    }
    w.close("TEST_SPEC");

    w.leaf("OPERATOR", &[], &test.operator);
    w.leaf("COMMENT", &[("NAME", "PRE_TEST_COMMENT")], &test.comment);
    if let Some(d) = test.date_started {
        w.leaf("DATE_STARTED", &[], &d.to_compact());
    }
    if let Some(d) = test.date_completed {
        w.leaf("DATE_COMPLETED", &[], &d.to_compact());
    }
    w.empty("MACHINE_TESTED", &[("NAME", &test.machine)]);

    w.open("EQUIPMENT", &[]);
    let b = &test.ballbar;
    w.open("BALLBAR", &[]);
    w.leaf("MANUFACTURER", &[], &b.manufacturer);
    w.leaf("MODEL", &[], &b.model);
    w.leaf("SERIAL_NUMBER", &[], &b.serial_number);
    w.leaf("SCALE_FACTOR", &[], &num(b.scale_factor));
    w.leaf("CERTIFICATE_NUMBER", &[], &b.certificate_number);
    if let Some(d) = b.last_calibrated {
        w.leaf("LAST_CALIBRATED", &[], &d.to_compact());
    }
    w.close("BALLBAR");
    if let Some(c) = &test.calibrator {
        w.open("CALIBRATOR", &[]);
        w.leaf("MANUFACTURER", &[], &c.manufacturer);
        w.leaf("MODEL", &[], &c.model);
        w.leaf("SERIAL_NUMBER", &[], &c.serial_number);
        w.opt_num("EXPANSION_COEFFICIENT", c.expansion_coefficient_ppm_per_c);
        w.opt_num("CALIBRATED_LENGTH", c.calibrated_length_mm);
        w.opt_num("TEMPERATURE", c.temperature_c);
        w.leaf("CERTIFICATE_NUMBER", &[], &c.certificate_number);
        if let Some(d) = c.last_calibrated {
            w.leaf("LAST_CALIBRATED", &[], &d.to_compact());
        }
        w.close("CALIBRATOR");
    }
    w.open("SOFTWARE", &[]);
    w.leaf("AUTHOR", &[], &test.software.author);
    w.leaf("TITLE", &[], &test.software.title);
    w.leaf("VERSION", &[], &test.software.version);
    w.close("SOFTWARE");
    w.close("EQUIPMENT");

    w.open("RUN_RESULTS", &[]);
    for r in &test.runs {
        w.open("BALLBAR_RUN", &[]);
        w.leaf("RUN_DIRECTION", &[], r.direction().as_str());
        if let Some(t) = r.temperature_c() {
            w.leaf("RUN_TEMPERATURE", &[], &fixed(t, 1));
        }
        w.leaf("START_INDEX", &[], &r.start_index().to_string());
        w.leaf("END_INDEX", &[], &r.end_index().to_string());
        if let Some(hz) = r.sample_rate_hz() {
            w.leaf("SAMPLE_RATE", &[], &fixed(hz, 3));
        }
        let text: Vec<String> = r.readings_mm().iter().map(|&v| reading(v, signed)).collect();
        w.leaf("READINGS", &[], &text.join(" "));
        for f in test.vendor.features_of_run(r.direction()) {
            w.feature(f);
        }
        w.close("BALLBAR_RUN");
    }
    w.close("RUN_RESULTS");

    for a in &test.vendor.analyses {
        match &a.version {
            Some(v) => w.open("ANALYSIS", &[("NAME", &a.name), ("version", v)]),
            None => w.open("ANALYSIS", &[("NAME", &a.name)]),
        }
        if let Some(n) = a.number_of_errors {
            w.leaf("NUMBER_OF_ERRORS", &[], &n.to_string());
        }
        if let Some(n) = a.number_of_warnings {
            w.leaf("NUMBER_OF_WARNINGS", &[], &n.to_string());
        }
        for f in &a.features {
            w.feature(f);
        }
        for s in &a.simulations {
            let text: Vec<String> = s.readings_mm.iter().map(|&v| reading(v, signed)).collect();
            w.leaf("SIMULATION", &[("NAME", &s.name)], &text.join(" "));
        }
        w.close("ANALYSIS");
    }
    w.close("TEST_DOCUMENT");
    if let Some(c) = w.unwritable.get() {
        return Err(ErrorKind::InvalidValue {
            what: "text: XML 1.0 cannot hold the character",
            text: format!("U+{:04X}", c as u32),
        }
        .into());
    }
    Ok(w.out)
}
