//! Pass or fail: the circular deviation against the user's tolerance, the
//! set-up against the tolerances a file carries.

use ballbar_data::{FeatureSpec, Tolerance, Unit};
use ballbar_diagnose::Tolerances;

use crate::support::{diagnosed, simulated};

fn band(name: &str, unit: Unit, lo: f64, hi: f64) -> FeatureSpec {
    FeatureSpec {
        name: name.into(),
        unit,
        tolerances: vec![Tolerance {
            level: "WARNING".into(),
            lower_limit: Some(lo),
            upper_limit: Some(hi),
        }],
    }
}

#[test]
fn the_circular_deviation_passes_or_fails_against_the_tolerance_given() {
    let t = simulated("backlash-x");
    let (a, d) = diagnosed(&t, &Tolerances::default(), None);
    assert!(d.acceptance.circular.is_none() && d.acceptance.passes(), "no tolerance, no verdict");
    let g = a.iso230_4.largest_circular_deviation_um();
    for (tol, pass) in [(g + 0.01, true), (g - 0.01, false)] {
        let tolerances = Tolerances { circular_deviation_um: Some(tol), ..Tolerances::default() };
        let (_, d) = diagnosed(&t, &tolerances, None);
        let c = d.acceptance.circular.as_ref().unwrap();
        assert!((c.circular_deviation_um - g).abs() < 1e-12 && c.pass == pass, "{c:?}");
        assert_eq!(d.acceptance.passes(), pass);
    }
    let bad = Tolerances { circular_deviation_um: Some(0.0), ..Tolerances::default() };
    assert!(bad.validate().unwrap_err().to_string().contains("circular_deviation_um"));
}

#[test]
fn the_set_up_is_checked_against_the_files_own_tolerances() {
    let mut t = simulated("healthy");
    // The simulated set-up is centred and at its feed; the centre band in
    // µm is tight enough to catch the fitted centre's noise only if wrong.
    t.vendor.tolerances = vec![
        band("AF_OFFSET_A", Unit::LengthMm, -0.1, 0.1),
        band("AF_OFFSET_B", Unit::LengthUm, -100.0, 100.0),
        band("AF_FEEDRATE", Unit::Feedrate, 900.0, 1100.0),
        band("AF_SOMETHING_ELSE", Unit::LengthUm, 0.0, 1.0),
    ];
    let (_, d) = diagnosed(&t, &Tolerances::default(), None);
    let acc = &d.acceptance;
    assert_eq!(acc.set_up.len(), 6, "three bands, two runs: {acc:?}");
    assert!(acc.set_up.iter().all(|s| s.within) && acc.passes(), "{acc:?}");
    assert_eq!(acc.not_checked, ["AF_SOMETHING_ELSE"]);
    // A feed band the test's 1000 mm/min misses.
    t.vendor.tolerances = vec![band("AF_FEEDRATE", Unit::Feedrate, 1100.0, 1200.0)];
    let (_, d) = diagnosed(&t, &Tolerances::default(), None);
    assert!(!d.acceptance.passes());
    assert!(d.acceptance.set_up.iter().all(|s| !s.within && (s.value - 1000.0).abs() < 20.0));
}
