//! Bounded reading and validated geometry: hostile or impossible input is
//! refused at once with what and where, never a crash, a hang or a test
//! that no ballbar can have.

use ballbar_data::{ArcSpec, ErrorKind, ReadLimits, b5r, csv, json, limits, read_bounded};

use crate::support::sample_test;

fn good() -> String {
    let mut t = sample_test();
    t.nominal_sample_rate_hz = Some(125.0);
    b5r::to_string(&t).unwrap()
}

#[track_caller]
fn message_of(r: Result<ballbar_data::Test, ballbar_data::Error>) -> String {
    match r {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn deep_nesting_is_refused_at_the_limit_without_overflowing_the_stack() {
    // 150 000 levels overflowed the stack before; the limit stops at 64.
    let n = 150_000;
    let doc = format!("<TEST_DOCUMENT>{}{}</TEST_DOCUMENT>", "<X>".repeat(n), "</X>".repeat(n));
    let e = b5r::from_str(&doc).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::TooDeep { limit: 64 }), "{e}");
    // The 65th element is refused: 15 bytes of root, then 63 `<X>` of 3.
    assert_eq!(e.location().column, Some(15 + 63 * 3 + 1), "{e}");
    // 64 deep is still read (and refused later for its content, not its depth).
    let ok = format!("<TEST_DOCUMENT>{}{}</TEST_DOCUMENT>", "<X>".repeat(63), "</X>".repeat(63));
    let e = b5r::from_str(&ok).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::MissingElement { .. }), "{e}");
}

#[test]
fn a_flood_of_elements_or_attributes_is_refused() {
    let doc = format!("<TEST_DOCUMENT>{}</TEST_DOCUMENT>", "<X/>".repeat(1_000_001));
    let e = b5r::from_str(&doc).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::TooManyNodes { limit: 1_000_000 }), "{e}");
    let attrs: String = (0..1_000_000).map(|i| format!(" a{i}=\"\"")).collect();
    let doc = format!("<TEST_DOCUMENT><X{attrs}/></TEST_DOCUMENT>");
    let e = b5r::from_str(&doc).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::TooManyNodes { .. }), "{e}");
}

#[test]
fn a_csv_key_of_many_parts_is_refused_with_its_line() {
    let key = vec!["a"; 50_000].join(".");
    let text = format!(
        "# test_radius_mm = 100\n# {key} = 1\n# programmed_feed_mm_per_min = 1000\n0.5,1\n1.5,2\n"
    );
    let e = csv::from_str(&text).unwrap_err();
    assert_eq!(e.location().line, Some(2), "{e}");
    assert!(e.to_string().contains("50000 parts"), "{e}");
    // Eight parts are accepted (and ignored as unknown), nine are not.
    let ok = "# test_radius_mm = 100\n# programmed_feed_mm_per_min = 1000\n# a.b.c.d.e.f.g.h = 1\n0.5,1\n1.5,2\n";
    assert!(csv::from_str(ok).is_ok());
    assert!(csv::from_str(&ok.replace("a.b.c", "a.b.c.i")).is_err());
}

#[test]
fn reads_stop_at_the_limit() {
    let limits = ReadLimits { max_bytes: 1000 };
    let endless = std::io::repeat(b'0');
    let e = read_bounded(endless, limits).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::TooLarge { limit_bytes: 1000 }), "{e}");
    assert_eq!(read_bounded(&[7u8; 1000][..], limits).unwrap().len(), 1000);
    assert_eq!(ballbar_data::DEFAULT_MAX_INPUT_BYTES, 256 << 20);
}

#[test]
fn only_regular_files_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let e = ballbar_data::read_path(dir.path(), &csv::CsvOptions::default()).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::NotRegularFile { what: "a directory" }), "{e}");
    #[cfg(unix)]
    {
        let e = ballbar_data::read_path("/dev/zero", &csv::CsvOptions::default()).unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::NotRegularFile { what: "a character device" }));
        assert!(e.to_string().starts_with("/dev/zero: not a regular file"), "{e}");
    }
    let big = dir.path().join("big.b5r");
    std::fs::write(&big, good()).unwrap();
    let small = ReadLimits { max_bytes: 100 };
    let e = ballbar_data::read_path_with(&big, &csv::CsvOptions::default(), small).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::TooLarge { .. }), "{e}");
    assert!(ballbar_data::read_path(&big, &csv::CsvOptions::default()).is_ok());
}

/// The sample test written with one element's text replaced.
fn with(element: &str, value: &str) -> String {
    let g = good();
    let open = format!("<{element}>");
    let i = g.find(&open).unwrap() + open.len();
    let j = i + g[i..].find('<').unwrap();
    format!("{}{value}{}", &g[..i], &g[j..])
}

#[test]
fn impossible_geometry_is_refused_with_the_field_and_its_value() {
    let cases = [
        ("TEST_RADIUS", "1e300", "test radius 1e300 mm is outside 0 < R ≤ 10000 mm"),
        ("TEST_RADIUS", "0", "test radius 0 mm is not positive"),
        ("NOMINAL_LENGTH", "1e300", "nominal length 1e300 mm is outside 0 < L ≤ 10000 mm"),
        ("NOMINAL_LENGTH", "100", "nominal length 100 mm is outside 10 % of the test radius 150"),
        ("PROGRAMMED_FEEDRATE", "0.001", "programmed feed 0.001 mm/min is outside 0.1 ≤ F"),
        ("PROGRAMMED_FEEDRATE", "-5", "programmed feed -5 mm/min is outside"),
        ("START_ANGLE", "1e20", "start angle 1e20 ° is outside −720° ≤ θ ≤ 720°"),
        ("END_ANGLE", "500", "arc (end − start) 520 ° is outside at most 360°"),
        ("OVERSHOOT_ANGLE", "-2", "overshoot angle -2 ° is outside"),
        ("SAMPLE_RATE", "0", "sample rate 0 Hz is outside 0.001 Hz ≤ f ≤ 10 MHz"),
    ];
    for (element, value, want) in cases {
        let m = message_of(b5r::from_str(&with(element, value)));
        assert!(m.contains(want), "{element} = {value}: {m}");
        assert!(m.contains(element), "{element} = {value} names the element: {m}");
    }
}

#[test]
fn a_reading_beyond_a_tenth_of_the_bar_is_refused_with_its_sample() {
    let mut t = sample_test();
    let mut r: Vec<f64> = t.runs[1].readings_mm().to_vec();
    r[17] = -16.0;
    t.runs[1] = ballbar_data::Run::new(t.runs[1].direction(), r, 2, 37).unwrap();
    let e = t.validate().unwrap_err();
    assert_eq!(e.location().sample_index, Some(17), "{e}");
    assert!(e.to_string().contains("reading -16 mm is outside ±15 mm"), "{e}");
    let e = json::from_str(&serde_json::to_string(&t).unwrap()).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::OutOfRange { what: "reading", .. }), "{e}");
}

#[test]
fn an_end_angle_within_the_tolerance_of_a_full_turn_is_a_full_circle() {
    let tol = limits::FULL_CIRCLE_TOLERANCE_DEG;
    assert_eq!(tol, 1e-3);
    let arc = |s, e| ArcSpec { start_angle_deg: s, end_angle_deg: e };
    for (s, e) in
        [(0.0, 359.9999999), (0.0, 0.0), (45.0, 45.0 + 1e-13), (10.0, 369.9995), (0.0, -1e-4)]
    {
        assert!(arc(s, e).is_full_circle(), "{s} → {e}");
        assert_eq!(arc(s, e).span_deg(), 360.0);
    }
    for (s, e, span) in [(0.0, 359.99, 359.99), (250.0, 110.0, 220.0), (0.0, 0.002, 0.002)] {
        assert!(!arc(s, e).is_full_circle(), "{s} → {e}");
        assert!((arc(s, e).span_deg() - span).abs() < 1e-9);
    }
}
