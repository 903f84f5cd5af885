//! Shared helpers: the real file, and generated tests.

use std::path::PathBuf;

use ballbar_testdata::RealFile;

use ballbar_data::{
    Ballbar, Direction, Feature, Plane, Run, Software, Test, TestPlane, Unit, VendorAnalysis,
};

/// The real XY file, when `BALLBAR_SHARED_DATA` is set (`ballbar-testdata`).
pub fn real_file() -> Option<PathBuf> {
    RealFile::Xy360.path()
}

pub fn real_bytes() -> Option<Vec<u8>> {
    RealFile::Xy360.bytes()
}

/// A small but complete test: two runs with overshoot, vendor results.
pub fn sample_test() -> Test {
    let mut t = Test::new(150.0, 2000.0, Plane::new(TestPlane::Zx));
    t.name = "ZX 220° <test> & \"quotes\" 度".into();
    t.machine = "Mill 'A'".into();
    t.operator = "Op".into();
    t.comment = "line one\nline two".into();
    t.start_angle_deg = -20.0;
    t.end_angle_deg = 200.0;
    t.overshoot_angle_deg = 2.0;
    t.run_order = vec![Direction::Ccw, Direction::Cw];
    t.ballbar = Ballbar { serial_number: "X1".into(), ..Ballbar::default() };
    t.software =
        Software { author: "a".into(), title: "Renishaw Ballbar 20".into(), version: "1".into() };
    for d in Direction::ALL {
        let readings: Vec<f64> = (0..40).map(|i| (i as f64 * 0.37).sin() * 0.004).collect();
        t.runs.push(Run::new(d, readings, 2, 37).unwrap().with_temperature_c(Some(20.5)));
    }
    t.vendor.analyses.push(VendorAnalysis {
        name: "ISO230_4".into(),
        version: Some("2005".into()),
        number_of_errors: None,
        number_of_warnings: Some(0),
        features: vec![Feature {
            name: "AF_CIRCULAR_DEVIATION_CCW".into(),
            unit: Unit::LengthUm,
            value: 7.2,
            valid: Some(false),
            status: None,
        }],
        simulations: vec![],
    });
    t
}
