//! Round trips over generated tests (proptest): `.b5r`, CSV and JSON.

use ballbar_data::{
    Ballbar, Calibrator, Date, DateTime, Direction, Feature, FeatureSpec, Instrument, Plane, Run,
    RunFeatures, Simulation, Software, Test, TestPlane, Tolerance, Unit, VendorAnalysis,
    VendorResults, View, b5r, csv, json,
};
use proptest::prelude::*;

/// Text as users write it: any character XML 1.0 can hold, markup
/// characters, tabs, newlines and carriage returns included.
fn text() -> impl Strategy<Value = String> {
    "[\\x09\\x0A\\x0D\\x20-\\u{D7FF}\\u{E000}-\\u{FFFD}\\u{10000}-\\u{10FFFF}]{0,12}"
}

fn name() -> impl Strategy<Value = String> {
    "[A-Z][A-Z0-9]{0,2}"
}

fn finite(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    // Arbitrary doubles, and values with two decimals as files hold them.
    let (a, b) = ((lo * 100.0) as i64, (hi * 100.0) as i64);
    prop_oneof![lo..hi, (a..b).prop_map(|i| i as f64 / 100.0)]
}

fn date() -> impl Strategy<Value = Date> {
    (1990u16..2100, 1u8..=12, 1u8..=28).prop_map(|(y, m, d)| Date::new(y, m, d).unwrap())
}

fn datetime() -> impl Strategy<Value = DateTime> {
    (date(), 0u8..24, 0u8..60, 0u8..60).prop_map(|(d, h, m, s)| DateTime::new(d, h, m, s).unwrap())
}

fn unit() -> impl Strategy<Value = Unit> {
    prop_oneof![
        Just(Unit::LengthMm),
        Just(Unit::LengthUm),
        Just(Unit::Squareness),
        Just(Unit::Angle),
        "UT_[A-Z]{1,6}".prop_map(|s| Unit::from_code(&s)),
    ]
}

fn feature() -> impl Strategy<Value = Feature> {
    (
        "AF_[A-Z_]{1,10}",
        unit(),
        finite(-1e4, 1e4),
        any::<Option<bool>>(),
        proptest::option::of("[A-Z_]{1,8}"),
    )
        .prop_map(|(name, unit, value, valid, status)| Feature {
            name,
            unit,
            value,
            valid,
            status,
        })
}

fn readings(max: usize) -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(finite(-1.0, 1.0), 1..max)
}

fn run(direction: Direction) -> impl Strategy<Value = Run> {
    (
        readings(60),
        any::<prop::sample::Index>(),
        any::<prop::sample::Index>(),
        proptest::option::of(finite(10.0, 30.0)),
        proptest::option::of(finite(1.0, 1000.0)),
    )
        .prop_map(move |(r, a, b, temp, hz)| {
            let (i, j) = (a.index(r.len()), b.index(r.len()));
            Run::new(direction, r, i.min(j), i.max(j))
                .unwrap()
                .with_temperature_c(temp)
                .with_sample_rate_hz(hz)
        })
}

fn runs() -> impl Strategy<Value = Vec<Run>> {
    prop_oneof![
        Just(vec![]),
        run(Direction::Ccw).prop_map(|r| vec![r]),
        run(Direction::Cw).prop_map(|r| vec![r]),
        (run(Direction::Ccw), run(Direction::Cw)).prop_map(|(a, b)| vec![a, b]),
        (run(Direction::Cw), run(Direction::Ccw)).prop_map(|(a, b)| vec![a, b]),
    ]
}

fn vendor(dirs: Vec<Direction>) -> impl Strategy<Value = VendorResults> {
    let specs = proptest::collection::vec(
        (
            "AF_[A-Z]{1,6}",
            unit(),
            proptest::collection::vec(
                (
                    "[A-Z]{1,8}",
                    proptest::option::of(finite(-10.0, 10.0)),
                    proptest::option::of(finite(-10.0, 10.0)),
                )
                    .prop_map(|(level, lower_limit, upper_limit)| Tolerance {
                        level,
                        lower_limit,
                        upper_limit,
                    }),
                0..2,
            ),
        )
            .prop_map(|(name, unit, tolerances)| FeatureSpec { name, unit, tolerances }),
        0..3,
    );
    let analyses = proptest::collection::vec(
        (
            "[A-Z0-9_]{1,12}",
            proptest::option::of("[0-9.]{1,4}"),
            proptest::option::of(0u32..5),
            proptest::option::of(0u32..5),
            proptest::collection::vec(feature(), 0..4),
            proptest::collection::vec(
                ("AF_[A-Z_]{1,8}", readings(20))
                    .prop_map(|(name, readings_mm)| Simulation { name, readings_mm }),
                0..2,
            ),
        )
            .prop_map(
                |(name, version, number_of_errors, number_of_warnings, features, simulations)| {
                    VendorAnalysis {
                        name,
                        version,
                        number_of_errors,
                        number_of_warnings,
                        features,
                        simulations,
                    }
                },
            ),
        0..3,
    );
    let per_run = proptest::collection::vec(proptest::collection::vec(feature(), 1..3), dirs.len());
    (specs, analyses, per_run).prop_map(move |(tolerances, analyses, per_run)| VendorResults {
        tolerances,
        run_features: dirs
            .iter()
            .zip(per_run)
            .map(|(&direction, features)| RunFeatures { direction, features })
            .collect(),
        analyses,
    })
}

prop_compose! {
    fn test_metadata()(
        strings in proptest::collection::vec(text(), 19),
        plane in prop_oneof![Just(TestPlane::Xy), Just(TestPlane::Zx), Just(TestPlane::Yz)],
        view in prop_oneof![Just(View::PlusAPlusB), Just(View::PlusBPlusA)],
        axes in (name(), name()),
        geometry in (finite(20.0, 600.0), finite(0.95, 1.05), finite(1.0, 1e4)),
        angles in (finite(-360.0, 360.0), finite(-360.0, 360.0), finite(0.0, 180.0)),
        dates in (proptest::option::of(datetime()), proptest::option::of(datetime()), proptest::option::of(date())),
        opts in (any::<Option<bool>>(), any::<Option<bool>>(), proptest::option::of(0u32..10),
                 proptest::option::of(finite(1.0, 1000.0)), finite(0.0, 20.0), finite(0.5, 1.5)),
        calibrator in proptest::option::of((proptest::option::of(finite(0.0, 20.0)),
                 proptest::option::of(finite(50.0, 600.0)), proptest::option::of(finite(15.0, 25.0)),
                 proptest::option::of(date()))),
        order in proptest::collection::vec(prop_oneof![Just(Direction::Ccw), Just(Direction::Cw)], 0..3),
        requested in proptest::collection::vec("[A-Z_0-9]{1,12}", 0..4),
    ) -> Test {
        let s = |i: usize| strings[i].clone();
        let mut t = Test::new(geometry.0, geometry.2, Plane { test_plane: plane, view, a_axis_name: axes.0, b_axis_name: axes.1 });
        t.name = s(0); t.spec_version = s(1); t.machine = s(2); t.operator = s(3); t.comment = s(4);
        t.date_started = dates.0; t.date_completed = dates.1;
        t.instrument = Instrument { manufacturer: s(5), model: s(6), calibration_required: opts.0 };
        t.ballbar = Ballbar { manufacturer: s(7), model: s(8), serial_number: s(9), scale_factor: opts.5,
            certificate_number: s(10), last_calibrated: dates.2 };
        t.calibrator = calibrator.map(|(e, l, temp, d)| Calibrator { manufacturer: s(11), model: s(12),
            serial_number: s(13), expansion_coefficient_ppm_per_c: e, calibrated_length_mm: l,
            temperature_c: temp, certificate_number: s(14), last_calibrated: d });
        t.software = Software { author: s(15), title: s(16), version: s(17) };
        t.nominal_length_mm = geometry.0 * geometry.1;
        t.start_angle_deg = angles.0; t.end_angle_deg = angles.0 + angles.1; t.overshoot_angle_deg = angles.2;
        t.run_order = order; t.centre = s(18); t.spindle_number = opts.2;
        t.nominal_sample_rate_hz = opts.3; t.averaging = opts.1; t.nc_program_id = s(2);
        t.material_coefficient_ppm_per_c = opts.4; t.analyses_requested = requested;
        t
    }
}

fn any_test() -> impl Strategy<Value = Test> {
    (test_metadata(), runs())
        .prop_flat_map(|(t, runs)| {
            let dirs: Vec<Direction> = runs.iter().map(|r| r.direction()).collect();
            (Just(t), Just(runs), vendor(dirs))
        })
        .prop_map(|(mut t, runs, vendor)| {
            t.runs = runs;
            t.vendor = vendor;
            t
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn b5r_round_trip_is_exact(t in any_test()) {
        let text = b5r::to_string(&t).unwrap();
        prop_assert_eq!(b5r::from_str(&text).unwrap(), t);
    }

    #[test]
    fn json_round_trip_is_exact(t in any_test()) {
        let text = json::to_string(&t).unwrap();
        prop_assert_eq!(json::from_str(&text).unwrap(), t);
    }

    #[test]
    fn csv_round_trip_keeps_readings_geometry_and_metadata(t in any_test()) {
        let text = csv::to_string(&t).unwrap();
        let back = match csv::from_str(&text) {
            Ok(b) => b,
            Err(e) if t.runs.is_empty() => {
                // A CSV file holds samples; a test without runs has none.
                prop_assert!(e.to_string().contains("no data rows"), "{e}");
                return Ok(());
            }
            Err(e) => return Err(TestCaseError::fail(format!("{e}\n{text}"))),
        };
        // Written again, the text is the same: the CSV form is a fixed point.
        prop_assert_eq!(csv::to_string(&back).unwrap(), text);
        // Everything but the vendor results and the angle representation.
        let mut expect = t.clone();
        expect.vendor = Default::default();
        let mut got = back.clone();
        prop_assert_eq!(got.runs.len(), expect.runs.len());
        for (g, e) in got.runs.iter().zip(&expect.runs) {
            prop_assert_eq!(g.readings_mm(), e.readings_mm());
            prop_assert_eq!((g.start_index(), g.end_index()), (e.start_index(), e.end_index()));
            prop_assert_eq!(g.temperature_c(), e.temperature_c());
            prop_assert_eq!(g.sample_rate_hz(), e.sample_rate_hz());
            let rule: Vec<f64> = (0..e.readings_mm().len()).map(|i| e.angle_of_deg(i, t.arc())).collect();
            prop_assert_eq!(g.angles_deg().unwrap(), rule.as_slice());
        }
        got.runs.clear();
        expect.runs.clear();
        prop_assert_eq!(got, expect);
    }

    #[test]
    fn csv_native_tests_round_trip_exactly(
        dev in proptest::collection::vec(-500.0f64..500.0, 2..50),
        start in -10.0f64..10.0,
        step in 0.01f64..3.0,
        cw in any::<bool>(),
    ) {
        let d = if cw { Direction::Cw } else { Direction::Ccw };
        let angles: Vec<f64> = (0..dev.len()).map(|i| start + d.sign() * step * i as f64).collect();
        let mm: Vec<f64> = dev.iter().map(|u| u / 1000.0).collect();
        let mut t = Test::new(100.0, 1000.0, Plane::new(TestPlane::Xy));
        t.runs.push(Run::from_arc(d, mm).unwrap().with_angles_deg(angles).unwrap());
        let text = csv::to_string(&t).unwrap();
        let back = csv::from_str(&text).unwrap();
        prop_assert_eq!(back.runs, t.runs);
    }
}

#[test]
fn two_column_csv_reads_with_direction_from_the_angles() {
    let text = "0.5,1.0\n1.5,2.0\n2.5,-1.0\n";
    let opts =
        csv::CsvOptions { test_radius_mm: Some(50.0), programmed_feed_mm_per_min: Some(500.0) };
    let t = csv::from_str_with(text, &opts).unwrap();
    assert_eq!(t.runs.len(), 1);
    assert_eq!(t.runs[0].direction(), Direction::Ccw);
    assert_eq!(t.runs[0].readings_mm(), &[0.001, 0.002, -0.001]);
    assert_eq!((t.test_radius_mm, t.nominal_length_mm), (50.0, 50.0));
    assert_eq!((t.start_angle_deg, t.end_angle_deg), (0.0, 3.0));
    let down = "angle_deg,deviation_um\n10,1\n9,2\n8,3\n";
    let t = csv::from_str_with(down, &opts).unwrap();
    assert_eq!(t.runs[0].direction(), Direction::Cw);
    let forced = "# direction = CW\nangle_deg,deviation_um\n2,1\n1,2\n";
    assert_eq!(csv::from_str_with(forced, &opts).unwrap().runs[0].direction(), Direction::Cw);
    // A direction the angles contradict is refused.
    let contradicted = "# direction = CW\nangle_deg,deviation_um\n1,1\n2,2\n";
    let e = csv::from_str_with(contradicted, &opts).unwrap_err().to_string();
    assert!(e.contains("its angles turn the other way): 'CW from 1° to 2°'"), "{e}");
}

#[test]
fn csv_full_circle_and_bare_metadata_values() {
    let mut text = String::from(
        "# test_radius_mm = 100\n# programmed_feed_mm_per_min = 1000\n# machine = Mill 3\n",
    );
    text.push_str("direction,angle_deg,deviation_um\n");
    for i in 0..360 {
        text.push_str(&format!("CCW,{},{}\n", i as f64 + 0.5, (i % 7) as f64));
    }
    let t = csv::from_str(&text).unwrap();
    assert_eq!(t.machine, "Mill 3");
    assert!(t.arc().is_full_circle());
    assert_eq!(t.start_angle_deg, 0.0);
    assert_eq!(t.data_arc(Direction::Ccw).unwrap().len(), 360);
}
