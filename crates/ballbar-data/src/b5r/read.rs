//! `.b5r` reader: element tree → [`Test`], with element paths in errors.
//!
//! Paths are passed as [`Display`] values (`format_args!`, [`Named`]) and
//! written out only when an error names them, since a file has hundreds of
//! elements and almost never an error.

use std::fmt::{self, Display};

use crate::error::{Error, ErrorKind, Location, clip};
use crate::model::{
    Ballbar, Calibrator, Date, DateTime, Direction, Instrument, Plane, Run, Software, Test,
    TestPlane, View,
};
use crate::number::{BadReading, parse_f64, parse_readings};
use crate::vendor::{
    Feature, FeatureSpec, RunFeatures, Simulation, Tolerance, Unit, VendorAnalysis, VendorResults,
};
use crate::xml::{self, Element};

use super::Key;

fn parse_bool(text: &str) -> Option<bool> {
    let t = text.trim();
    if t.eq_ignore_ascii_case("true") {
        Some(true)
    } else if t.eq_ignore_ascii_case("false") {
        Some(false)
    } else {
        None
    }
}

/// Text content as the model keeps it (line ends already normalised).
fn string_of(el: Element<'_, '_>) -> String {
    el.text().to_string()
}

/// The path of an element picked out by its `NAME` attribute.
struct Named<'a> {
    path: &'a dyn Display,
    name: &'a str,
}

impl Display for Named<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}[@NAME=\"{}\"]", self.path, self.name)
    }
}

struct Ctx<'d> {
    doc: &'d str,
}

impl Ctx<'_> {
    fn at(&self, kind: ErrorKind, byte: usize, path: &dyn Display) -> Error {
        Error::new(kind).with_location(Location {
            element: Some(path.to_string()),
            ..Location::at_byte(self.doc, byte)
        })
    }

    fn req<'t, 'x>(
        &self,
        parent: Element<'t, 'x>,
        name: &str,
        path: &dyn Display,
    ) -> Result<Element<'t, 'x>, Error> {
        parent.child(name).ok_or_else(|| {
            self.at(
                ErrorKind::MissingElement { element: name.to_string() },
                parent.start(),
                &format_args!("{path}/{name}"),
            )
        })
    }

    fn f64_of(&self, el: Element<'_, '_>, path: &dyn Display) -> Result<f64, Error> {
        parse_f64(el.text()).map_err(|k| self.at(k, el.text_start(), path))
    }

    fn req_f64(
        &self,
        parent: Element<'_, '_>,
        name: &str,
        path: &dyn Display,
    ) -> Result<f64, Error> {
        let el = self.req(parent, name, path)?;
        self.f64_of(el, &format_args!("{path}/{name}"))
    }

    /// An optional number: absent or empty element gives `None`.
    fn opt_f64(
        &self,
        parent: Element<'_, '_>,
        name: &str,
        path: &dyn Display,
    ) -> Result<Option<f64>, Error> {
        match parent.child(name) {
            Some(el) if !el.text().trim().is_empty() => {
                self.f64_of(el, &format_args!("{path}/{name}")).map(Some)
            }
            _ => Ok(None),
        }
    }

    fn opt_string(&self, parent: Element<'_, '_>, name: &str) -> String {
        parent.child(name).map(string_of).unwrap_or_default()
    }

    fn opt_u32(
        &self,
        parent: Element<'_, '_>,
        name: &str,
        path: &dyn Display,
    ) -> Result<Option<u32>, Error> {
        match parent.child(name) {
            Some(el) if !el.text().trim().is_empty() => {
                el.text().trim().parse::<u32>().map(Some).map_err(|_| {
                    self.at(
                        ErrorKind::InvalidNumber { text: clip(el.text().trim()) },
                        el.text_start(),
                        &format_args!("{path}/{name}"),
                    )
                })
            }
            _ => Ok(None),
        }
    }

    fn opt_bool_attr(
        &self,
        el: Element<'_, '_>,
        attr: &str,
        path: &dyn Display,
    ) -> Result<Option<bool>, Error> {
        match el.attr(attr) {
            None => Ok(None),
            Some(v) => parse_bool(v).map(Some).ok_or_else(|| {
                self.at(
                    ErrorKind::InvalidValue { what: "boolean attribute", text: clip(v) },
                    el.start(),
                    &format_args!("{path}@{attr}"),
                )
            }),
        }
    }

    fn opt_date(
        &self,
        parent: Element<'_, '_>,
        name: &str,
        path: &dyn Display,
    ) -> Result<Option<Date>, Error> {
        match parent.child(name) {
            Some(el) if !el.text().trim().is_empty() => {
                Date::parse_compact(el.text()).map(Some).ok_or_else(|| {
                    self.at(
                        ErrorKind::InvalidValue {
                            what: "date (expected YYYYMMDD)",
                            text: clip(el.text().trim()),
                        },
                        el.text_start(),
                        &format_args!("{path}/{name}"),
                    )
                })
            }
            _ => Ok(None),
        }
    }

    fn opt_datetime(
        &self,
        parent: Element<'_, '_>,
        name: &str,
        path: &dyn Display,
    ) -> Result<Option<DateTime>, Error> {
        match parent.child(name) {
            Some(el) if !el.text().trim().is_empty() => {
                DateTime::parse_compact(el.text()).map(Some).ok_or_else(|| {
                    self.at(
                        ErrorKind::InvalidValue {
                            what: "date and time (expected YYYYMMDD-HHMMSS)",
                            text: clip(el.text().trim()),
                        },
                        el.text_start(),
                        &format_args!("{path}/{name}"),
                    )
                })
            }
            _ => Ok(None),
        }
    }

    fn direction(&self, el: Element<'_, '_>, path: &dyn Display) -> Result<Direction, Error> {
        el.text().parse().map_err(|k| self.at(k, el.text_start(), path))
    }

    /// Space-separated readings, mm, parsed from the element's text where
    /// it stands. Errors name the sample index.
    fn readings(&self, el: Element<'_, '_>, path: &dyn Display) -> Result<Vec<f64>, Error> {
        // The files give no count; a reading and its separator take at least
        // eight bytes in Renishaw's files.
        let mut out = Vec::with_capacity(el.text().len() / 8);
        parse_readings(el.text(), &mut out).map_err(|BadReading { index, offset, kind }| {
            let kind = match kind {
                ErrorKind::NonFiniteValue { value, .. } => {
                    ErrorKind::NonFiniteValue { what: "reading", index, value }
                }
                other => other,
            };
            self.at(kind, el.text_start() + offset, path).with_sample(index)
        })?;
        Ok(out)
    }

    fn feature(&self, el: Element<'_, '_>, path: &dyn Display) -> Result<Feature, Error> {
        let name = el.attr("NAME").ok_or_else(|| {
            self.at(ErrorKind::MissingAttribute { attribute: "NAME".into() }, el.start(), path)
        })?;
        let fpath = Named { path, name };
        Ok(Feature {
            name: name.to_string(),
            unit: Unit::from_code(el.attr("DT").unwrap_or("")),
            value: self.f64_of(el, &fpath)?,
            valid: self.opt_bool_attr(el, "VALID", &fpath)?,
            status: el.attr("STATUS").map(str::to_string),
        })
    }
}

/// Whether the readings and simulation traces are parsed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Readings {
    /// Parsed and kept.
    Parse,
    /// Left empty: the metadata alone, at the cost of the elements.
    Skip,
}

/// The elements every reading of a document starts from.
struct Head<'t, 'x> {
    root: Element<'t, 'x>,
    spec: Element<'t, 'x>,
    instrument: Element<'t, 'x>,
    ballbar: Element<'t, 'x>,
}

const P0: &str = "TEST_DOCUMENT";
const P3: &str = "TEST_DOCUMENT/TEST_SPEC/INSTRUMENT/DYNAMIC_BALLBAR";

impl<'x> Ctx<'x> {
    fn head<'t>(&self, tree: &'t xml::Tree<'x>) -> Result<Head<'t, 'x>, Error> {
        let root = tree.root();
        if root.name() != "TEST_DOCUMENT" {
            return Err(self.at(
                ErrorKind::WrongRoot { found: clip(root.name()) },
                root.start(),
                &root.name(),
            ));
        }
        let spec = self.req(root, "TEST_SPEC", &P0)?;
        let instrument = self.req(spec, "INSTRUMENT", &"TEST_DOCUMENT/TEST_SPEC")?;
        let ballbar =
            self.req(instrument, "DYNAMIC_BALLBAR", &"TEST_DOCUMENT/TEST_SPEC/INSTRUMENT")?;
        Ok(Head { root, spec, instrument, ballbar })
    }

    /// The `PLANE` element and its required `TEST_PLANE`.
    fn plane<'t>(&self, bb: Element<'t, 'x>) -> Result<(Element<'t, 'x>, TestPlane), Error> {
        let plane_el = self.req(bb, "PLANE", &P3)?;
        let pp = format_args!("{P3}/PLANE");
        match plane_el.attr("TEST_PLANE") {
            Some(t) => t
                .parse()
                .map(|p| (plane_el, p))
                .map_err(|k| self.at(k, plane_el.start(), &format_args!("{pp}@TEST_PLANE"))),
            None => Err(self.at(
                ErrorKind::MissingAttribute { attribute: "TEST_PLANE".into() },
                plane_el.start(),
                &pp,
            )),
        }
    }
}

/// The machine tested: the `NAME` of `MACHINE_TESTED`, empty without one.
fn machine_of(root: Element<'_, '_>) -> String {
    root.child("MACHINE_TESTED").and_then(|m| m.attr("NAME")).unwrap_or("").to_string()
}

/// The root's children that a [`Key`] is read from (`PLANE` is in
/// `TEST_SPEC`).
const KEY_ELEMENTS: [&str; 3] = ["TEST_SPEC", "MACHINE_TESTED", "DATE_STARTED"];

/// Reads a document's [`Key`], parsing it only as far as the root's first
/// children of [`KEY_ELEMENTS`]; the bool says that the parse stopped there
/// (it read the whole document where one of them is missing).
pub(crate) fn read_key(doc: &str) -> Result<(Key, bool), Error> {
    let doc = doc.strip_prefix('\u{feff}').unwrap_or(doc);
    let mut stopped = false;
    let tree = xml::parse_until(doc, |t| {
        let root = t.root();
        stopped = KEY_ELEMENTS.iter().all(|n| root.child(n).is_some());
        stopped
    })?;
    let cx = Ctx { doc };
    let head = cx.head(&tree)?;
    let (_, test_plane) = cx.plane(head.ballbar)?;
    let key = Key {
        machine: machine_of(head.root),
        test_plane,
        date_started: cx.opt_datetime(head.root, "DATE_STARTED", &P0)?,
    };
    Ok((key, stopped))
}

/// Reads a `.b5r` document from text (a leading BOM is allowed).
pub(crate) fn read_str(doc: &str, mode: Readings) -> Result<Test, Error> {
    let doc = doc.strip_prefix('\u{feff}').unwrap_or(doc);
    let tree = xml::parse(doc)?;
    let cx = Ctx { doc };
    let Head { root, spec, instrument: instrument_el, ballbar: bb } = cx.head(&tree)?;
    let p0 = P0;
    let p3 = P3;

    // A results-only file (stored results, no readings) may leave out the
    // geometry: what it lacks is recorded, not guessed.
    let no_readings = root
        .child("RUN_RESULTS")
        .is_none_or(|rr| rr.children_named("BALLBAR_RUN").all(|r| r.child("READINGS").is_none()));
    let stored = root.children_named("ANALYSIS").next().is_some()
        || root.child("RUN_RESULTS").is_some_and(|rr| {
            rr.children_named("BALLBAR_RUN").any(|r| r.children_named("FEATURE").next().is_some())
        });
    let results_only = no_readings && stored;
    let mut absent = Vec::new();
    let mut geometry = |name: &str| -> Result<f64, Error> {
        if !results_only {
            return cx.req_f64(bb, name, &p3);
        }
        Ok(cx.opt_f64(bb, name, &p3)?.unwrap_or_else(|| {
            absent.push(name.to_string());
            0.0
        }))
    };
    let nominal_length_mm = geometry("NOMINAL_LENGTH")?;
    let test_radius_mm = geometry("TEST_RADIUS")?;
    let programmed_feed_mm_per_min = geometry("PROGRAMMED_FEEDRATE")?;
    let start_angle_deg = geometry("START_ANGLE")?;
    let end_angle_deg = geometry("END_ANGLE")?;

    let (plane_el, test_plane) = cx.plane(bb)?;
    let pp = format_args!("{p3}/PLANE");
    let view: View = match plane_el.attr("VIEW") {
        Some(v) => v.parse().map_err(|k| cx.at(k, plane_el.start(), &format_args!("{pp}@VIEW")))?,
        None => View::PlusAPlusB,
    };
    let (da, db) = test_plane.default_axis_names();
    let axis = |name: &str, default: &str| match plane_el.child(name) {
        Some(el) if !el.text().trim().is_empty() => el.text().trim().to_string(),
        _ => default.to_string(),
    };
    let plane = Plane {
        test_plane,
        view,
        a_axis_name: axis("A_AXIS_NAME", da),
        b_axis_name: axis("B_AXIS_NAME", db),
    };

    let mut vendor = VendorResults::default();
    let mut run_order = Vec::new();
    if let Some(rs) = bb.child("RUN_SPEC") {
        let rp = format_args!("{p3}/RUN_SPEC");
        for d in rs.children_named("RUN_DIRECTION") {
            run_order.push(cx.direction(d, &format_args!("{rp}/RUN_DIRECTION"))?);
        }
        let fp = format_args!("{rp}/FEATURE_SPEC");
        let tp = format_args!("{fp}/TOLERANCE");
        for fs in rs.children_named("FEATURE_SPEC") {
            let mut tolerances = Vec::new();
            for t in fs.children_named("TOLERANCE") {
                tolerances.push(Tolerance {
                    level: t.attr("LEVEL").unwrap_or("").to_string(),
                    lower_limit: cx.opt_f64(t, "LOWER_LIMIT", &tp)?,
                    upper_limit: cx.opt_f64(t, "UPPER_LIMIT", &tp)?,
                });
            }
            vendor.tolerances.push(FeatureSpec {
                name: fs.attr("NAME").unwrap_or("").to_string(),
                unit: Unit::from_code(fs.attr("DT").unwrap_or("")),
                tolerances,
            });
        }
    }

    let averaging = match bb.child("AVERAGING") {
        Some(el) => cx.opt_bool_attr(el, "ENABLED", &format_args!("{p3}/AVERAGING"))?,
        None => None,
    };

    let equipment = root.child("EQUIPMENT");
    let ep = "TEST_DOCUMENT/EQUIPMENT";
    let ballbar = match equipment.and_then(|e| e.child("BALLBAR")) {
        Some(b) => {
            let bp = format_args!("{ep}/BALLBAR");
            Ballbar {
                manufacturer: cx.opt_string(b, "MANUFACTURER"),
                model: cx.opt_string(b, "MODEL"),
                serial_number: cx.opt_string(b, "SERIAL_NUMBER"),
                scale_factor: cx.opt_f64(b, "SCALE_FACTOR", &bp)?.unwrap_or(1.0),
                certificate_number: cx.opt_string(b, "CERTIFICATE_NUMBER"),
                last_calibrated: cx.opt_date(b, "LAST_CALIBRATED", &bp)?,
            }
        }
        None => Ballbar::default(),
    };
    let calibrator = match equipment.and_then(|e| e.child("CALIBRATOR")) {
        Some(c) => {
            let cp = format_args!("{ep}/CALIBRATOR");
            Some(Calibrator {
                manufacturer: cx.opt_string(c, "MANUFACTURER"),
                model: cx.opt_string(c, "MODEL"),
                serial_number: cx.opt_string(c, "SERIAL_NUMBER"),
                expansion_coefficient_ppm_per_c: cx.opt_f64(c, "EXPANSION_COEFFICIENT", &cp)?,
                calibrated_length_mm: cx.opt_f64(c, "CALIBRATED_LENGTH", &cp)?,
                temperature_c: cx.opt_f64(c, "TEMPERATURE", &cp)?,
                certificate_number: cx.opt_string(c, "CERTIFICATE_NUMBER"),
                last_calibrated: cx.opt_date(c, "LAST_CALIBRATED", &cp)?,
            })
        }
        None => None,
    };
    let software = match equipment.and_then(|e| e.child("SOFTWARE")) {
        Some(s) => Software {
            author: cx.opt_string(s, "AUTHOR"),
            title: cx.opt_string(s, "TITLE"),
            version: cx.opt_string(s, "VERSION"),
        },
        None => Software::default(),
    };

    let mut runs: Vec<Run> = Vec::new();
    if let Some(rr) = root.child("RUN_RESULTS") {
        for (i, r) in rr.children_named("BALLBAR_RUN").enumerate() {
            let n = i + 1;
            let rp = format_args!("TEST_DOCUMENT/RUN_RESULTS/BALLBAR_RUN[{n}]");
            let direction = cx
                .direction(cx.req(r, "RUN_DIRECTION", &rp)?, &format_args!("{rp}/RUN_DIRECTION"))?;
            if runs.iter().any(|o| o.direction() == direction) {
                return Err(cx.at(ErrorKind::DuplicateRun { direction }, r.start(), &rp));
            }
            let readings = match r.child("READINGS") {
                Some(el) if mode == Readings::Parse => {
                    cx.readings(el, &format_args!("{rp}/READINGS"))?
                }
                _ => Vec::new(),
            };
            let index = |name: &str| -> Result<Option<usize>, Error> {
                match r.child(name) {
                    Some(el) if !el.text().trim().is_empty() => {
                        el.text().trim().parse::<usize>().map(Some).map_err(|_| {
                            cx.at(
                                ErrorKind::InvalidValue {
                                    what: "index (expected a whole number ≥ 0)",
                                    text: clip(el.text().trim()),
                                },
                                el.text_start(),
                                &format_args!("{rp}/{name}"),
                            )
                        })
                    }
                    _ if readings.is_empty() => Ok(None),
                    _ => Err(cx.at(
                        ErrorKind::MissingElement { element: name.to_string() },
                        r.start(),
                        &format_args!("{rp}/{name}"),
                    )),
                }
            };
            let start = index("START_INDEX")?.unwrap_or(0);
            let end = index("END_INDEX")?.unwrap_or(start);
            let end_el = r.child("END_INDEX").unwrap_or(r);
            let run = Run::new(direction, readings, start, end)
                .map_err(|k| cx.at(k, end_el.start(), &format_args!("{rp}/END_INDEX")))?
                .with_temperature_c(cx.opt_f64(r, "RUN_TEMPERATURE", &rp)?)
                .with_sample_rate_hz(cx.opt_f64(r, "SAMPLE_RATE", &rp)?);
            let mut features = Vec::new();
            for f in r.children_named("FEATURE") {
                features.push(cx.feature(f, &format_args!("{rp}/FEATURE"))?);
            }
            if !features.is_empty() {
                vendor.run_features.push(RunFeatures { direction, features });
            }
            runs.push(run);
        }
    }

    for (i, a) in root.children_named("ANALYSIS").enumerate() {
        let n = i + 1;
        let ap = format_args!("TEST_DOCUMENT/ANALYSIS[{n}]");
        let mut features = Vec::new();
        for f in a.children_named("FEATURE") {
            features.push(cx.feature(f, &format_args!("{ap}/FEATURE"))?);
        }
        let mut simulations = Vec::new();
        for s in a.children_named("SIMULATION") {
            let name = s.attr("NAME").unwrap_or("").to_string();
            let sp = Named { path: &format_args!("{ap}/SIMULATION"), name: &name };
            let readings_mm =
                if mode == Readings::Parse { cx.readings(s, &sp)? } else { Vec::new() };
            simulations.push(Simulation { readings_mm, name });
        }
        vendor.analyses.push(VendorAnalysis {
            name: a.attr("NAME").unwrap_or("").to_string(),
            version: a.attr("version").map(str::to_string),
            number_of_errors: cx.opt_u32(a, "NUMBER_OF_ERRORS", &ap)?,
            number_of_warnings: cx.opt_u32(a, "NUMBER_OF_WARNINGS", &ap)?,
            features,
            simulations,
        });
    }

    let test = Test {
        name: spec.attr("NAME").unwrap_or("").to_string(),
        spec_version: spec.attr("version").unwrap_or("").to_string(),
        machine: machine_of(root),
        operator: cx.opt_string(root, "OPERATOR"),
        comment: cx.opt_string(root, "COMMENT"),
        date_started: cx.opt_datetime(root, "DATE_STARTED", &p0)?,
        date_completed: cx.opt_datetime(root, "DATE_COMPLETED", &p0)?,
        instrument: Instrument {
            manufacturer: instrument_el.attr("MANUFACTURER").unwrap_or("").to_string(),
            model: instrument_el.attr("MODEL").unwrap_or("").to_string(),
            calibration_required: cx.opt_bool_attr(bb, "CALIBRATION_REQUIRED", &p3)?,
        },
        ballbar,
        calibrator,
        software,
        nominal_length_mm,
        test_radius_mm,
        programmed_feed_mm_per_min,
        plane,
        start_angle_deg,
        end_angle_deg,
        overshoot_angle_deg: cx.opt_f64(bb, "OVERSHOOT_ANGLE", &p3)?.unwrap_or(0.0),
        run_order,
        centre: cx.opt_string(bb, "CENTRE"),
        spindle_number: cx.opt_u32(bb, "SPINDLE_NUMBER", &p3)?,
        nominal_sample_rate_hz: cx.opt_f64(bb, "SAMPLE_RATE", &p3)?,
        averaging,
        nc_program_id: cx.opt_string(bb, "NC_PROGRAM_ID"),
        material_coefficient_ppm_per_c: cx
            .opt_f64(bb, "TEMP_MATERIAL_COEFFICIENT", &p3)?
            .unwrap_or(0.0),
        analyses_requested: spec
            .children_named("ANALYSIS_SPEC")
            .map(|a| a.attr("NAME").unwrap_or("").to_string())
            .collect(),
        runs,
        vendor,
        absent,
    };
    // Radius and length checks point at their elements.
    test.validate().map_err(|e| {
        let byte = match e.kind() {
            ErrorKind::NonPositiveRadius { .. } => bb.child("TEST_RADIUS").map(|x| x.text_start()),
            ErrorKind::NonPositiveLength { .. } => {
                bb.child("NOMINAL_LENGTH").map(|x| x.text_start())
            }
            _ => None,
        };
        let loc = byte.map(|b| Location::at_byte(doc, b)).unwrap_or_default();
        e.with_location(Location { element: None, ..loc })
    })?;
    Ok(test)
}
