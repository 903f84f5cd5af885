//! The real Renishaw Ballbar 5 file: every modelled field, the counts and
//! angles of the data arcs, the vendor results, and the write-back.

use std::collections::BTreeSet;

use ballbar_data::{Date, DateTime, Direction, TestPlane, Unit, View, b5r};

use crate::support::{real_bytes, real_file};

fn approx(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn every_field_of_the_real_file() {
    let Some(path) = real_file() else { return };
    let t = b5r::from_path(&path).expect("the real file reads");
    assert_eq!(t.name, "XY 360deg 100mm");
    assert_eq!(t.spec_version, "2.0");
    assert_eq!(t.machine, "Volumetric examples");
    assert_eq!(t.operator, "A Other");
    assert_eq!(t.comment, "");
    let d = Date::new(2009, 10, 29).unwrap();
    assert_eq!(t.date_started, DateTime::new(d, 15, 0, 8));
    assert_eq!(t.date_completed, DateTime::new(d, 15, 2, 41));
    assert_eq!(t.instrument.manufacturer, "Renishaw");
    assert_eq!(t.instrument.model, "QC10");
    assert_eq!(t.instrument.calibration_required, None);
    assert_eq!(t.ballbar.manufacturer, "Renishaw");
    assert_eq!(t.ballbar.model, "QC20-W");
    assert_eq!(t.ballbar.serial_number, "Mock");
    assert_eq!(t.ballbar.scale_factor, 1.0);
    assert_eq!(t.ballbar.certificate_number, "Mock-20091029-01");
    assert_eq!(t.ballbar.last_calibrated, Some(d));
    assert!(t.calibrator.is_none());
    assert_eq!(t.software.author, "Renishaw");
    assert_eq!(t.software.title, "Renishaw Ballbar 5");
    assert_eq!(t.software.version, "5.09.00.21");
    assert_eq!(t.nominal_length_mm, 100.0);
    assert_eq!(t.test_radius_mm, 100.0);
    assert_eq!(t.programmed_feed_mm_per_min, 1000.0);
    assert_eq!(t.plane.test_plane, TestPlane::Xy);
    assert_eq!(t.plane.view, View::PlusAPlusB);
    assert_eq!((t.plane.a_axis_name.as_str(), t.plane.b_axis_name.as_str()), ("X", "Y"));
    assert_eq!((t.start_angle_deg, t.end_angle_deg, t.overshoot_angle_deg), (45.0, 45.0, 45.0));
    assert!(t.arc().is_full_circle());
    assert_eq!(t.run_order, vec![Direction::Ccw, Direction::Cw]);
    assert_eq!(t.centre, "");
    assert_eq!(t.spindle_number, Some(1));
    assert_eq!(t.nominal_sample_rate_hz, Some(39.7887357729738));
    assert_eq!(t.averaging, Some(true));
    assert_eq!(t.nc_program_id, "8000");
    assert_eq!(t.material_coefficient_ppm_per_c, 0.0);
    assert_eq!(
        t.analyses_requested,
        ["RENISHAW_DIAGNOSTICS", "ANSI_B_5_54", "ANSI_B_5_57", "ISO230_4"]
    );

    // Runs: matched by their own direction.
    assert_eq!(t.runs.len(), 2);
    let ccw = t.run(Direction::Ccw).unwrap();
    let cw = t.run(Direction::Cw).unwrap();
    assert_eq!((ccw.start_index(), ccw.end_index()), (188, 1694));
    assert_eq!((cw.start_index(), cw.end_index()), (188, 1693));
    assert_eq!(ccw.readings_mm().len(), 1883);
    assert_eq!(cw.readings_mm().len(), 1882);
    assert_eq!(ccw.readings_mm()[0], -0.00119);
    assert_eq!(cw.readings_mm()[0], -0.00439);
    for r in [ccw, cw] {
        assert_eq!(r.temperature_c(), Some(20.0));
        assert_eq!(r.sample_rate_hz(), Some(40.0));
        // Lead-in and lead-out have the same count.
        assert_eq!(r.start_index(), r.readings_mm().len() - 1 - r.end_index());
    }

    // The data arcs: counts and the first angles by the angle rule.
    let a_ccw = t.data_arc(Direction::Ccw).unwrap();
    let a_cw = t.data_arc(Direction::Cw).unwrap();
    assert_eq!(a_ccw.len(), 1507);
    assert_eq!(a_cw.len(), 1506);
    assert!(approx(a_ccw[0].angle_deg, 45.1194, 5e-5), "{}", a_ccw[0].angle_deg);
    assert!(approx(a_ccw[0].angle_deg, 45.0 + 0.5 * 360.0 / 1507.0, 1e-12));
    assert!(approx(a_cw[0].angle_deg, 45.0 - 0.5 * 360.0 / 1506.0, 1e-12));
    assert!(approx(a_ccw[1506].angle_deg, 405.0 - 0.5 * 360.0 / 1507.0, 1e-9));
    assert_eq!(a_ccw[0].reading_index, 188);
    assert!(approx(a_ccw[0].deviation_um, ccw.readings_mm()[188] * 1000.0, 0.0));
    assert!(approx(a_ccw[0].time_s.unwrap(), 188.0 / 40.0, 1e-12));
}

#[test]
fn vendor_results_of_the_real_file() {
    let Some(path) = real_file() else { return };
    let t = b5r::from_path(&path).unwrap();
    let v = &t.vendor;
    assert_eq!(v.tolerances.len(), 3);
    assert_eq!(v.tolerances[2].name, "AF_FEEDRATE");
    assert_eq!(v.tolerances[2].unit, Unit::Feedrate);
    assert_eq!(v.tolerances[2].tolerances[0].level, "WARNING");
    assert_eq!(v.tolerances[2].tolerances[0].lower_limit, Some(900.0));
    assert_eq!(v.tolerances[2].tolerances[0].upper_limit, Some(1100.0));

    let f = v.run_feature(Direction::Ccw, "AF_CENTRE_OFFSET_B").unwrap();
    assert_eq!((f.value, &f.unit), (-0.0028, &Unit::LengthMm));
    assert_eq!(f.status.as_deref(), Some("AF_TOLERANCE_OK"));
    assert_eq!(v.run_feature(Direction::Cw, "AF_BEST_RADIUS").unwrap().value, 99.9942);
    assert_eq!(v.features_of_run(Direction::Ccw).len(), 5);

    let keys: Vec<(String, Option<String>)> =
        v.analyses.iter().map(|a| (a.name.clone(), a.version.clone())).collect();
    let s = |x: &str| x.to_string();
    assert_eq!(
        keys,
        vec![
            (s("RENISHAW_DIAGNOSTICS"), Some(s("2.0"))),
            (s("ANSI_B_5_54"), None),
            (s("ANSI_B_5_54"), Some(s("2005"))),
            (s("ANSI_B_5_57"), None),
            (s("ISO230_4"), Some(s("1996"))),
            (s("ISO230_4"), Some(s("2005"))),
        ]
    );
    let diag = v.analysis("RENISHAW_DIAGNOSTICS", Some("2.0")).unwrap();
    assert_eq!(diag.features.len(), 88);
    let sq = diag.feature("AF_SQUARENESS").unwrap();
    assert_eq!((sq.value, &sq.unit), (31.0, &Unit::Squareness));
    assert_eq!(diag.feature("AF_SERVO_MISMATCH").unwrap().unit, Unit::ServoMismatch);
    assert_eq!(diag.feature("RMS").unwrap().value, 0.6);
    assert_eq!(diag.feature("AF_SQUARENESS_RANK").unwrap().unit, Unit::Ranking);
    assert!(approx(diag.feature("AF_BEST_RADIUS").unwrap().value_um().unwrap(), 99994.3, 1e-6));
    let sim_ccw = diag.simulation("AF_SIMULATED_READINGS_CCW").unwrap();
    let sim_cw = diag.simulation("AF_SIMULATED_READINGS_CW").unwrap();
    assert_eq!(sim_ccw.readings_mm[0], -0.00942);
    assert_eq!(sim_cw.readings_mm[0], -0.00896);
    assert!(sim_ccw.readings_mm.len() > 1400 && sim_cw.readings_mm.len() > 1400);

    let ansi = v.analysis("ANSI_B_5_54", None).unwrap();
    assert_eq!((ansi.number_of_errors, ansi.number_of_warnings), (Some(0), Some(0)));
    let iso96 = v.analysis("ISO230_4", Some("1996")).unwrap();
    assert_eq!(iso96.feature("AF_CIRCULAR_HYSTERESIS_LOCATION").unwrap().value, 182.6);
    assert_eq!(iso96.number_of_errors, None);
    let iso05 = v.analysis("ISO230_4", Some("2005")).unwrap();
    assert_eq!(iso05.feature("AF_MEAN_BIDIRECTIONAL_RADIAL_DEVIATION").unwrap().value, -5.7);
}

/// Element paths (with attribute names) of a document, via quick-xml.
fn element_paths(doc: &str) -> BTreeSet<String> {
    use quick_xml::events::Event;
    let mut r = quick_xml::Reader::from_str(doc.trim_start_matches('\u{feff}'));
    let mut stack: Vec<String> = Vec::new();
    let mut out = BTreeSet::new();
    loop {
        let ev = r.read_event().unwrap();
        let is_start = matches!(ev, Event::Start(_));
        match ev {
            Event::Start(e) | Event::Empty(e) => {
                let name = e.name().as_ref().to_string();
                let path = format!("{}/{}", stack.join("/"), name);
                for a in e.attributes() {
                    out.insert(format!("{path}@{}", a.unwrap().key.as_ref()));
                }
                out.insert(path);
                if is_start {
                    stack.push(name);
                }
            }
            Event::End(_) => {
                stack.pop();
            }
            Event::Eof => break,
            _ => {}
        }
    }
    out
}

#[test]
fn the_real_file_written_back_keeps_every_element_and_value() {
    let Some(bytes) = real_bytes() else { return };
    let t = b5r::from_slice(&bytes).unwrap();
    let written = b5r::to_string(&t).unwrap();
    assert!(
        written
            .starts_with("\u{feff}<?xml version=\"1.0\" encoding=\"utf-8\" standalone=\"yes\"?>\n")
    );
    assert_eq!(b5r::from_str(&written).unwrap(), t);
    let original = std::str::from_utf8(&bytes).unwrap();
    let lost: Vec<_> =
        element_paths(original).difference(&element_paths(&written)).cloned().collect();
    assert!(lost.is_empty(), "elements lost on write-back: {lost:?}");
    // Same layout: the same number of lines, line for line the same tags.
    let tags = |s: &str| -> Vec<String> {
        s.lines()
            .map(|l| {
                l.trim_start_matches('\u{feff}').split(['>', ' ']).next().unwrap_or("").to_string()
            })
            .collect()
    };
    assert_eq!(tags(original), tags(&written));
}

#[test]
fn crlf_and_no_bom_read_the_same() {
    let Some(bytes) = real_bytes() else { return };
    let text = std::str::from_utf8(&bytes).unwrap();
    let base = b5r::from_str(text).unwrap();
    let crlf = text.trim_start_matches('\u{feff}').replace('\n', "\r\n");
    assert_eq!(b5r::from_str(&crlf).unwrap(), base);
    // Ballbar 20 style: explicit signs on every reading.
    let signed: Vec<String> = text
        .lines()
        .map(|l| match l.split_once("<READINGS>") {
            Some((pre, rest)) => {
                let (vals, post) = rest.split_once("</READINGS>").unwrap();
                let vals: Vec<String> = vals
                    .split(' ')
                    .map(|v| if v.starts_with('-') { v.to_string() } else { format!("+{v}") })
                    .collect();
                format!("{pre}<READINGS>{}</READINGS>{post}", vals.join(" "))
            }
            None => l.to_string(),
        })
        .collect();
    let signed = signed.join("\n");
    assert!(signed.contains("<READINGS>-0.00119"));
    assert_eq!(b5r::from_str(&signed).unwrap(), base);
}
