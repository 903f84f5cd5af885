//! Bad input: each reader names the problem and where it is.

use ballbar_data::{ErrorKind, b5r, csv, json};

use crate::support::sample_test;

fn good() -> String {
    b5r::to_string(&sample_test()).unwrap()
}

#[track_caller]
fn b5r_err(text: &str) -> ballbar_data::Error {
    match b5r::from_str(text) {
        Ok(_) => panic!("accepted bad input:\n{text}"),
        Err(e) => e,
    }
}

#[test]
fn truncated_file_names_the_open_element() {
    let g = good();
    let cut = &g[..g.find("<READINGS>").unwrap() + 30];
    let e = b5r_err(cut);
    assert!(matches!(e.kind(), ErrorKind::Truncated { element } if element == "READINGS"), "{e}");
    assert!(e.location().line.is_some());
    let e = b5r_err(&g[..g.len() - 5]);
    assert!(matches!(e.kind(), ErrorKind::Truncated { .. }), "{e}");
}

#[test]
fn not_xml_and_wrong_root() {
    assert!(matches!(b5r_err("hello, world").kind(), ErrorKind::NotXml { .. }));
    assert!(matches!(b5r_err("").kind(), ErrorKind::Empty));
    let e = b5r_err("<?xml version=\"1.0\"?>\n<OTHER_DOC></OTHER_DOC>");
    assert!(matches!(e.kind(), ErrorKind::WrongRoot { found } if found == "OTHER_DOC"), "{e}");
    assert_eq!(e.location().line, Some(2));
    let e = b5r_err("<TEST_DOCUMENT><A></B></TEST_DOCUMENT>");
    assert!(matches!(e.kind(), ErrorKind::NotXml { .. }), "{e}");
    assert!(matches!(b5r::from_slice(b"\xff\xfe<").unwrap_err().kind(), ErrorKind::NotUtf8));
}

#[test]
fn missing_required_element_gives_its_path() {
    let g = good().replace("<TEST_RADIUS>150</TEST_RADIUS>", "");
    let e = b5r_err(&g);
    assert!(matches!(e.kind(), ErrorKind::MissingElement { element } if element == "TEST_RADIUS"));
    assert_eq!(
        e.location().element.as_deref(),
        Some("TEST_DOCUMENT/TEST_SPEC/INSTRUMENT/DYNAMIC_BALLBAR/TEST_RADIUS")
    );
}

#[test]
fn non_numeric_and_non_finite_readings_give_the_sample_index() {
    let g = good();
    let i = g.find("<READINGS>").unwrap() + "<READINGS>".len();
    let first_space = i + g[i..].find(' ').unwrap();
    let second_space = first_space + 1 + g[first_space + 1..].find(' ').unwrap();
    for (bad, want_nonfinite) in [("0.0x1", false), ("NaN", true), ("inf", true), ("1e400", true)] {
        let text = format!("{}{}{}", &g[..first_space + 1], bad, &g[second_space..]);
        let e = b5r_err(&text);
        assert_eq!(e.location().sample_index, Some(1), "{e}");
        assert!(e.location().element.as_deref().unwrap().ends_with("BALLBAR_RUN[1]/READINGS"));
        assert_eq!(
            e.location().column,
            Some((first_space - g[..first_space].rfind('\n').unwrap()) as u64 + 1)
        );
        match e.kind() {
            ErrorKind::NonFiniteValue { .. } => assert!(want_nonfinite, "{e}"),
            ErrorKind::InvalidNumber { .. } => assert!(!want_nonfinite, "{e}"),
            other => panic!("unexpected {other:?}"),
        }
    }
}

#[test]
fn index_errors() {
    let g = good();
    let e =
        b5r_err(&g.replacen("<START_INDEX>2</START_INDEX>", "<START_INDEX>38</START_INDEX>", 1));
    assert!(matches!(e.kind(), ErrorKind::IndexOrder { start: 38, end: 37 }), "{e}");
    let e = b5r_err(&g.replacen("<END_INDEX>37</END_INDEX>", "<END_INDEX>40</END_INDEX>", 1));
    assert!(matches!(e.kind(), ErrorKind::IndexPastReadings { index: 40, len: 40 }), "{e}");
    let e = b5r_err(&g.replacen("<END_INDEX>37</END_INDEX>", "<END_INDEX>-1</END_INDEX>", 1));
    assert!(matches!(e.kind(), ErrorKind::InvalidValue { .. }), "{e}");
}

#[test]
fn radius_direction_and_duplicate_runs() {
    let g = good();
    let e = b5r_err(&g.replace("<TEST_RADIUS>150</TEST_RADIUS>", "<TEST_RADIUS>0</TEST_RADIUS>"));
    assert!(matches!(e.kind(), ErrorKind::NonPositiveRadius { .. }), "{e}");
    assert!(e.location().line.is_some());
    let e = b5r_err(&g.replace("<TEST_RADIUS>150</TEST_RADIUS>", "<TEST_RADIUS>-5</TEST_RADIUS>"));
    assert!(matches!(e.kind(), ErrorKind::NonPositiveRadius { .. }), "{e}");
    let e = b5r_err(&g.replacen(
        "<RUN_DIRECTION>CW</RUN_DIRECTION>\n      <RUN_TEMP",
        "<RUN_DIRECTION>UP</RUN_DIRECTION>\n      <RUN_TEMP",
        1,
    ));
    assert!(matches!(e.kind(), ErrorKind::UnknownDirection { text } if text == "UP"), "{e}");
    let e = b5r_err(&g.replacen(
        "<RUN_DIRECTION>CW</RUN_DIRECTION>\n      <RUN_TEMP",
        "<RUN_DIRECTION>CCW</RUN_DIRECTION>\n      <RUN_TEMP",
        1,
    ));
    assert!(matches!(e.kind(), ErrorKind::DuplicateRun { .. }), "{e}");
    assert_eq!(e.location().element.as_deref(), Some("TEST_DOCUMENT/RUN_RESULTS/BALLBAR_RUN[2]"));
}

#[test]
fn tolerated_variations() {
    let g = good();
    // Unknown elements and attributes, no BOM, no declaration, no analyses.
    let mut v = g
        .replace("<TEST_SPEC ", "<TEST_SPEC EXTRA=\"1\" ")
        .replace("<OPERATOR>", "<NEW_THING a=\"b\"><X/></NEW_THING><OPERATOR>");
    v = v.trim_start_matches('\u{feff}').to_string();
    let cut = v.find("<ANALYSIS ").unwrap();
    v = format!("{}</TEST_DOCUMENT>\n", &v[..cut]);
    let t = b5r::from_str(&v).unwrap();
    assert!(t.vendor.analyses.is_empty());
    assert_eq!(t.runs.len(), 2);
    // Metadata only: no readings at all.
    let start = v.find("<RUN_RESULTS>").unwrap();
    let end = v.find("</RUN_RESULTS>").unwrap() + "</RUN_RESULTS>".len();
    let meta = format!("{}{}", &v[..start], &v[end..]);
    let t = b5r::from_str(&meta).unwrap();
    assert!(t.runs.is_empty());
    let empty_readings =
        v.replace(&v[v.find("<READINGS>").unwrap()..v.find("</READINGS>").unwrap()], "<READINGS>");
    let t = b5r::from_str(&empty_readings).unwrap();
    assert!(t.runs[0].data_arc(t.arc()).is_empty());
}

#[test]
fn display_is_one_line_with_the_place() {
    let g = good().replace("<TEST_RADIUS>150</TEST_RADIUS>", "<TEST_RADIUS>abc</TEST_RADIUS>");
    let e = b5r_err(&g).with_path("m.b5r");
    let s = e.to_string();
    assert!(s.starts_with("m.b5r: 'abc' is not a number (line "), "{s}");
    assert!(
        s.ends_with("element TEST_DOCUMENT/TEST_SPEC/INSTRUMENT/DYNAMIC_BALLBAR/TEST_RADIUS)"),
        "{s}"
    );
    assert!(!s.contains('\n'));
}

#[test]
fn csv_errors_carry_line_and_record() {
    let head = "# test_radius_mm = 100\n# programmed_feed_mm_per_min = 1000\ndirection,angle_deg,deviation_um\n";
    let e = csv::from_str(&format!("{head}CCW,1,2\nCCW,2,x\n")).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::InvalidNumber { .. }), "{e}");
    assert_eq!((e.location().line, e.location().record), (Some(5), Some(2)));
    assert_eq!(e.location().element.as_deref(), Some("deviation_um"));
    let e = csv::from_str(&format!("{head}UP,1,2\n")).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::UnknownDirection { .. }), "{e}");
    let e = csv::from_str(&format!("{head}CCW,1,2\nCW,1,2\nCCW,3,3\n")).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::DuplicateRun { .. }), "{e}");
    let e = csv::from_str(&format!("{head}CCW,nan,2\n")).unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::InvalidNumber { .. }), "{e}");
    let e = csv::from_str("angle_deg,deviation_um\n1,2\n").unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::MissingMetadata { key: "test_radius_mm", .. }), "{e}");
    let e = csv::from_str("# test_radius_mm = -3\n# programmed_feed_mm_per_min = 1\n1,2\n")
        .unwrap_err();
    assert!(matches!(e.kind(), ErrorKind::NonPositiveRadius { .. }), "{e}");
    let e = csv::from_str("# test_radius_mm = \"big\"\n# programmed_feed_mm_per_min = 1\n1,2\n")
        .unwrap_err();
    assert_eq!(e.location().line, Some(1), "{e}");
    let e = csv::from_str("a,b\n1,2\n").unwrap_err();
    assert!(e.to_string().contains("angle_deg"), "{e}");
}

#[test]
fn json_errors_carry_line_and_column() {
    let good = json::to_string(&sample_test()).unwrap();
    let e = json::from_str(&good[..good.len() / 2]).unwrap_err();
    assert!(e.location().line.is_some(), "{e}");
    let bad = good.replacen("\"end_index\": 37", "\"end_index\": 99", 1);
    let e = json::from_str(&bad).unwrap_err();
    assert!(e.to_string().contains("END_INDEX 99"), "{e}");
}

#[test]
fn ballbar_20_files_carry_explicit_signs() {
    let g = good();
    assert!(
        g.contains("<READINGS>+0.00000 +0.001446461727859848 +0.0026971516465125"),
        "{}",
        &g[g.find("<READINGS>").unwrap()..][..60]
    );
    assert_eq!(b5r::from_str(&g).unwrap(), sample_test());
}

#[test]
fn characters_xml_cannot_hold_are_refused_both_ways() {
    let mut t = sample_test();
    t.operator = "a\u{1}b".into();
    let e = b5r::to_string(&t).unwrap_err();
    assert!(e.to_string().contains("U+0001"), "{e}");
    let g = good().replace("<OPERATOR>Op</OPERATOR>", "<OPERATOR>O\u{0}p</OPERATOR>");
    assert!(matches!(b5r_err(&g).kind(), ErrorKind::NotXml { .. }));
    let g = good().replace("<OPERATOR>Op</OPERATOR>", "<OPERATOR>O&#1;p</OPERATOR>");
    assert!(matches!(b5r_err(&g).kind(), ErrorKind::NotXml { .. }));
    // Allowed controls survive a round trip as character references.
    t.operator = "tab\there\r\nand CR".into();
    assert_eq!(b5r::from_str(&b5r::to_string(&t).unwrap()).unwrap(), t);
}

#[test]
fn errors_inside_multibyte_characters_do_not_panic() {
    // Found by `cargo fuzz run b5r`: an error position inside a BOM character.
    for text in [
        "<TEST_DOCUMENT a=\"\u{feff}",
        "<\u{feff}",
        "<TEST_DOCUMENT>\u{feff}<",
        "<TEST_DOCUMENT><!--\u{feff}",
    ] {
        let e = b5r_err(text);
        assert!(e.location().line.is_some(), "{e}");
    }
}
