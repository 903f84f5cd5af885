//! The comparison with stored vendor values on a synthetic test that
//! carries a vendor's features: ASME radial deviations from the nominal
//! radius (as Ballbar 20 writes them), angle differences wrapped, and
//! features the vendor marks not identifiable.

use ballbar_data::{Direction, Feature, Plane, Run, Test, TestPlane, Unit, VendorAnalysis};
use ballbar_fit::{
    AnalysisConfig, ComparisonStatus, VendorComparison, analyse, renishaw_features,
    vendor_comparison,
};

/// The readings' deviation at θ, µm: lobes peaking near 0.1°, with no
/// first harmonic, so that the least-squares centre is the origin.
fn lobes_um(theta_deg: f64) -> f64 {
    let t = (theta_deg - 0.1).to_radians();
    3.0 + 2.0 * (2.0 * t).cos() + (3.0 * t).cos()
}

const N: usize = 720;

fn angle_deg(d: Direction, k: usize) -> f64 {
    d.sign() * (k as f64 + 0.5) * 360.0 / N as f64
}

fn feature(name: &str, unit: Unit, value: f64, valid: Option<bool>) -> Feature {
    Feature { name: name.to_string(), unit, value, valid, status: None }
}

fn block(name: &str, version: Option<&str>, features: Vec<Feature>) -> VendorAnalysis {
    VendorAnalysis {
        name: name.to_string(),
        version: version.map(str::to_string),
        number_of_errors: None,
        number_of_warnings: None,
        features,
        simulations: Vec::new(),
    }
}

fn test_with(vendor: Vec<VendorAnalysis>) -> Test {
    let mut t = Test::new(100.0, 1000.0, Plane::new(TestPlane::Xy));
    for d in [Direction::Ccw, Direction::Cw] {
        let readings = (0..N).map(|k| lobes_um(angle_deg(d, k)) / 1000.0).collect();
        t.runs.push(Run::from_arc(d, readings).unwrap());
    }
    t.vendor.analyses = vendor;
    t
}

/// The samples' extremes of the deviation from the nominal radius: the
/// known answer (centre at the origin, mean of the lobes 3 µm).
fn extremes(d: Direction) -> (f64, f64) {
    let v: Vec<f64> = (0..N).map(|k| lobes_um(angle_deg(d, k))).collect();
    (v.iter().copied().fold(f64::MIN, f64::max), v.iter().copied().fold(f64::MAX, f64::min))
}

fn row<'a>(cmp: &'a [VendorComparison], block: &str, name: &str) -> &'a VendorComparison {
    cmp.iter()
        .find(|c| c.analysis == block && c.feature == name)
        .unwrap_or_else(|| panic!("{block} {name} not compared"))
}

#[test]
fn asme_radial_deviations_from_the_nominal_radius_are_compared_where_stored() {
    let (max_ccw, min_ccw) = extremes(Direction::Ccw);
    let (max_cw, min_cw) = extremes(Direction::Cw);
    let um = || Unit::LengthUm;
    // Vendor values as a Ballbar 20 file writes them, to 0.1 µm and 0.1°.
    let r1 = |v: f64| (v * 10.0).round() / 10.0;
    let asme_2005 = block(
        "ANSI_B_5_54",
        Some("2005"),
        vec![
            feature("AF_RADIAL_DEVIATION_CCW", um(), r1(max_ccw - min_ccw), None),
            feature("AF_MAX_RADIAL_DEVIATION_CCW", um(), r1(max_ccw), None),
            feature("AF_MIN_RADIAL_DEVIATION_CCW", um(), r1(min_ccw), None),
            // Just below 360°: ours is just past 0°, 0.35° away.
            feature("AF_MAX_RADIAL_DEVIATION_LOCATION_CCW", Unit::Angle, 359.9, None),
        ],
    );
    let asme_57 = block(
        "ANSI_B_5_57",
        None,
        vec![
            feature("AF_RADIAL_DEVIATION_CW", um(), r1(max_cw - min_cw), None),
            feature("AF_MAX_RADIAL_DEVIATION_CW", um(), r1(max_cw), None),
            feature("AF_MIN_RADIAL_DEVIATION_CW", um(), r1(min_cw), None),
        ],
    );
    let t = test_with(vec![asme_2005, asme_57]);
    let a = analyse(&t, &AnalysisConfig::default()).unwrap();
    // Our own JSON has the range per run.
    let ccw = a.iso230_4.run(Direction::Ccw).unwrap();
    assert!((ccw.radial_deviation_um - (max_ccw - min_ccw)).abs() < 1e-3, "{ccw:?}");
    assert!(
        (ccw.radial.max_um - max_ccw).abs() < 1e-3 && (ccw.radial.min_um - min_ccw).abs() < 1e-3
    );
    assert!((ccw.radial.max_location_deg - 0.25).abs() < 1e-9, "{ccw:?}");
    let cmp = vendor_comparison(&t, &renishaw_features(&t, &a));
    assert_eq!(cmp.len(), 7, "{cmp:#?}");
    for c in &cmp {
        assert_eq!(c.status, ComparisonStatus::Compared, "{c:?}");
        let d = c.difference.unwrap();
        let tol = if c.dt == "UT_ANGLE" { 0.36 } else { 0.05 + 1e-3 };
        assert!(d.abs() <= tol, "{c:?}");
    }
    let loc = row(&cmp, "ANSI_B_5_54", "AF_MAX_RADIAL_DEVIATION_LOCATION_CCW");
    assert!((loc.difference.unwrap() - 0.35).abs() < 1e-9, "{loc:?}");
    assert!((loc.ours.unwrap() - 0.25).abs() < 1e-9, "{loc:?}");
    // The 1992 ASME block and ISO 230-4 do not carry the range.
    let ours = renishaw_features(&t, &a);
    let range = |blk: &str, ver: Option<&str>| {
        ours.iter().any(|f| {
            f.analysis == blk
                && f.version.as_deref() == ver
                && f.feature == "AF_RADIAL_DEVIATION_CCW"
        })
    };
    assert!(range("ANSI_B_5_54", Some("2005")) && range("ANSI_B_5_57", None));
    assert!(!range("ANSI_B_5_54", None) && !range("ISO230_4", Some("2005")));
}

#[test]
fn features_the_vendor_marks_not_identifiable_are_not_misses() {
    let diag = block(
        "RENISHAW_DIAGNOSTICS",
        Some("2.0"),
        vec![
            // We give none: not identifiable on both sides.
            feature("AF_LATERAL_PLAY_B_POS", Unit::LengthUm, 0.0, Some(false)),
            // We give one: shown, but not as a difference.
            feature("AF_BACKLASH_A_POS", Unit::LengthUm, 0.0, Some(false)),
            // Valid and ours: an ordinary row.
            feature("AF_BACKLASH_B_POS", Unit::LengthUm, 0.4, Some(true)),
            // Valid but not ours: no row.
            feature("AF_LATERAL_PLAY_A_POS", Unit::LengthUm, 0.1, None),
        ],
    );
    let t = test_with(vec![diag]);
    let a = analyse(&t, &AnalysisConfig::default()).unwrap();
    let cmp = vendor_comparison(&t, &renishaw_features(&t, &a));
    assert_eq!(cmp.len(), 3, "{cmp:#?}");
    let both = row(&cmp, "RENISHAW_DIAGNOSTICS", "AF_LATERAL_PLAY_B_POS");
    assert_eq!(both.status, ComparisonStatus::NotIdentifiableBoth);
    assert_eq!((both.ours, both.difference), (None, None));
    let given = row(&cmp, "RENISHAW_DIAGNOSTICS", "AF_BACKLASH_A_POS");
    assert_eq!(given.status, ComparisonStatus::VendorInvalidOursGiven);
    // A lobed trace with no step at the reversal: no backlash.
    let b = given.ours.unwrap();
    assert!(b.abs() < 0.05, "{given:?}");
    assert_eq!(given.difference, Some(b));
    let ordinary = row(&cmp, "RENISHAW_DIAGNOSTICS", "AF_BACKLASH_B_POS");
    assert_eq!(ordinary.status, ComparisonStatus::Compared);
    assert!(ordinary.is_compared() && !given.is_compared() && !both.is_compared());
    let d = ordinary.difference.unwrap();
    assert!((d - (ordinary.ours.unwrap() - 0.4)).abs() < 1e-12 && (d + 0.4).abs() < 0.05);
    // In the JSON: the status by name, absent values as null.
    let j = serde_json::to_value(&cmp).unwrap();
    let statuses: Vec<&str> =
        j.as_array().unwrap().iter().map(|c| c["status"].as_str().unwrap()).collect();
    assert_eq!(statuses, ["not_identifiable_both", "vendor_invalid_ours_given", "compared"]);
    assert!(j[0]["ours"].is_null() && j[0]["difference"].is_null());
}

#[test]
fn a_mismatch_of_a_half_the_vendor_marks_not_identifiable_is_not_identifiable() {
    // As Renishaw writes a partial arc's lone reversal: the −A half a copy
    // of the +A half, marked invalid, and their difference valid.
    let diag = block(
        "RENISHAW_DIAGNOSTICS",
        Some("2.0"),
        vec![
            feature("AF_BACKLASH_A_POS", Unit::LengthUm, 2.0, None),
            feature("AF_BACKLASH_A_NEG", Unit::LengthUm, 2.0, Some(false)),
            feature("AF_BACKLASH_A_MISMATCH", Unit::LengthUm, 0.0, None),
            // Both halves valid: the mismatch is an ordinary row.
            feature("AF_BACKLASH_B_POS", Unit::LengthUm, 0.0, None),
            feature("AF_BACKLASH_B_NEG", Unit::LengthUm, 0.0, Some(true)),
            feature("AF_BACKLASH_B_MISMATCH", Unit::LengthUm, 0.0, None),
            // Not a mismatch: a global stays the vendor's estimate.
            feature("AF_BACKLASH_A_GLOBAL", Unit::LengthUm, 2.0, None),
        ],
    );
    let t = test_with(vec![diag]);
    let a = analyse(&t, &AnalysisConfig::default()).unwrap();
    let cmp = vendor_comparison(&t, &renishaw_features(&t, &a));
    let status = |name: &str| row(&cmp, "RENISHAW_DIAGNOSTICS", name).status;
    // This full circle gives both of A's halves, so ours is shown, not a miss.
    assert_eq!(status("AF_BACKLASH_A_MISMATCH"), ComparisonStatus::VendorInvalidOursGiven);
    assert_eq!(status("AF_BACKLASH_A_NEG"), ComparisonStatus::VendorInvalidOursGiven);
    assert_eq!(status("AF_BACKLASH_B_MISMATCH"), ComparisonStatus::Compared);
    assert_eq!(status("AF_BACKLASH_A_GLOBAL"), ComparisonStatus::Compared);
    assert_eq!(status("AF_BACKLASH_A_POS"), ComparisonStatus::Compared);
}
