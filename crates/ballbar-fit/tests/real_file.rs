//! The real Renishaw files: every stored per-run, ISO 230-4 and ASME value
//! reproduced within 0.1 µm (locations within 0.2°), and, for the XY full
//! circle, the diagnostics beside Renishaw's (the ZX partial arc's:
//! `real_file_zx.rs`).

use ballbar_fit::{
    AnalysisConfig, ComparisonStatus, Term, VendorComparison, analyse, renishaw_features,
    vendor_comparison,
};
use ballbar_testdata::RealFile;

pub(crate) fn real(file: RealFile) -> Option<ballbar_data::Test> {
    let p = file.path()?;
    Some(ballbar_data::b5r::from_path(&p).expect("the real file reads"))
}

pub(crate) fn comparison(
    file: RealFile,
) -> Option<(ballbar_data::Test, ballbar_fit::Analysis, Vec<VendorComparison>)> {
    let t = real(file)?;
    let a = analyse(&t, &AnalysisConfig::default()).unwrap();
    let c = vendor_comparison(&t, &renishaw_features(&t, &a));
    Some((t, a, c))
}

/// Every stored per-run, ISO 230-4 and ASME feature has ours beside it,
/// within 0.1 µm, 1e-4 mm, 0.1 mm/min and 0.2° (`angle_tol_deg` overrides
/// the last for the features it names); returns how many were checked.
pub(crate) fn stored_iso_values_reproduced(
    file: RealFile,
    angle_tol_deg: &[(&str, f64)],
) -> Option<usize> {
    let (t, _, cmp) = comparison(file)?;
    let mut checked = 0;
    for block in ["BALLBAR_RUN", "ISO230_4", "ANSI_B_5_54", "ANSI_B_5_57"] {
        let stored: usize = if block == "BALLBAR_RUN" {
            t.vendor.run_features.iter().map(|r| r.features.len()).sum()
        } else {
            t.vendor.analyses.iter().filter(|a| a.name == block).map(|a| a.features.len()).sum()
        };
        let ours: Vec<&VendorComparison> = cmp.iter().filter(|c| c.analysis == block).collect();
        assert_eq!(
            ours.len(),
            stored,
            "{block}: {} of {stored} stored features compared",
            ours.len()
        );
        for c in ours {
            assert_eq!(c.status, ComparisonStatus::Compared, "{block} {}", c.feature);
            let tol = match c.dt.as_str() {
                "UT_LENGTH_MM" => 1e-4,
                "UT_LENGTH_UM" => 0.1,
                "UT_ANGLE" => {
                    angle_tol_deg.iter().find(|(n, _)| *n == c.feature).map_or(0.2, |(_, tol)| *tol)
                }
                // Stored with one decimal.
                "UT_FEEDRATE" => 0.1,
                other => panic!("unexpected unit {other} for {}", c.feature),
            };
            let d = c.difference.unwrap();
            assert!(
                d.abs() <= tol,
                "{block} {:?} {:?} {}: vendor {} ours {:?}",
                c.version,
                c.run,
                c.feature,
                c.vendor,
                c.ours
            );
            checked += 1;
        }
    }
    Some(checked)
}

#[test]
fn every_stored_iso_and_per_run_value_is_reproduced() {
    let Some(checked) = stored_iso_values_reproduced(RealFile::Xy360, &[]) else { return };
    assert_eq!(checked, 10 + 9 + 11 + 11 + 13 + 12);
}

pub(crate) fn diag<'a>(cmp: &'a [VendorComparison], name: &str) -> &'a VendorComparison {
    cmp.iter()
        .find(|c| c.analysis == "RENISHAW_DIAGNOSTICS" && c.feature == name)
        .unwrap_or_else(|| panic!("{name} not compared"))
}

#[test]
fn diagnostics_beside_renishaws() {
    let Some((t, a, cmp)) = comparison(RealFile::Xy360) else { return };
    let within = |name: &str, tol: f64| {
        let c = diag(&cmp, name);
        assert!(
            c.difference.unwrap().abs() <= tol,
            "{name}: vendor {} ours {:?} (target ±{tol})",
            c.vendor,
            c.ours
        );
    };
    within("AF_SQUARENESS", 2.0);
    for n in [
        "AF_SCALE_MISMATCH",
        "AF_STRAIGHTNESS_A",
        "AF_STRAIGHTNESS_B",
        "AF_LATERAL_PLAY_A_GLOBAL",
        "AF_LATERAL_PLAY_B_GLOBAL",
    ] {
        within(n, 0.5);
    }
    for n in [
        "AF_BACKLASH_A_GLOBAL",
        "AF_BACKLASH_B_GLOBAL",
        "AF_BACKLASH_A_MISMATCH",
        "AF_BACKLASH_B_MISMATCH",
        "AF_BACKLASH_A_POS",
        "AF_BACKLASH_A_NEG",
        "AF_BACKLASH_B_POS",
        "AF_BACKLASH_B_NEG",
        "AF_SIN_4_THETA",
    ] {
        within(n, 0.5);
    }
    within("AF_REVERSAL_SPIKES_A_POS", 1.0);
    within("AF_REVERSAL_SPIKES_A_NEG", 1.0);
    // FIXME: the target is ±1 µm; our B spikes read 1.36 and 1.48 µm more
    // inward than Renishaw's (docs/validation.md): asserted as misses within
    // a band, so a change either way shows.
    for name in ["AF_REVERSAL_SPIKES_B_POS", "AF_REVERSAL_SPIKES_B_NEG"] {
        let d = diag(&cmp, name).difference.unwrap();
        assert!((1.0..=1.6).contains(&d.abs()), "{name}: {d:+.3} (a miss of 1 to 1.6 µm)");
    }
    for n in [
        "AF_CYCLIC_ERROR_A_FWD",
        "AF_CYCLIC_ERROR_A_REV",
        "AF_CYCLIC_ERROR_B_FWD",
        "AF_CYCLIC_ERROR_B_REV",
    ] {
        within(n, 1.0);
    }
    within("AF_SERVO_MISMATCH", 0.03);
    within("RMS", 0.2);
    within("AF_CENTRE_OFFSET_A", 0.1);
    within("AF_CENTRE_OFFSET_B", 0.1);
    within("AF_GLOBAL_SCALE", 0.1);
    within("AF_BEST_RADIUS", 1e-4);
    // About the diagnostic fit's centre, not each run's own (docs/fit.md).
    within("AF_CIRCULARITY", 0.15);
    // The fitted errors summed over the diameter (docs/fit.md).
    within("AF_POSITIONAL_TOLERANCE", 0.5);
    // Our model trace against Renishaw's SIMULATION traces.
    let sims = t.vendor.analysis("RENISHAW_DIAGNOSTICS", Some("2.0")).unwrap();
    for tr in &a.fit.model_trace {
        let s = sims.simulation(&format!("AF_SIMULATED_READINGS_{}", tr.direction)).unwrap();
        let n = tr.model_um.len().min(s.readings_mm.len());
        let rms = (tr.model_um[..n]
            .iter()
            .zip(&s.readings_mm[..n])
            .map(|(m, v)| (m - v * 1000.0).powi(2))
            .sum::<f64>()
            / n as f64)
            .sqrt();
        assert!(rms < 0.5, "{} trace differs from Renishaw's by {rms:.3} µm RMS", tr.direction);
    }
    // Squareness and A's backlash are the two largest, as Renishaw ranks
    // them. FIXME: Renishaw's third is B's backlash, ours B's spikes.
    assert_eq!(a.fit.term(Term::Squareness).and_then(|t| t.rank), Some(1));
    assert_eq!(a.fit.term(Term::BacklashA).and_then(|t| t.rank), Some(2));
}

/// Renishaw's own fitted model trace (`SIMULATION`) put in place of the
/// readings: noise-free data whose parameters are Renishaw's stored values.
/// Our fit of it meets every target of the data comparison, the reversal
/// terms too, though it leaves 0.163 µm RMS that a model spanning theirs would
/// not: inside about ±9° of each reversal their trace has shapes our columns
/// lack (docs/fit.md, "Renishaw's model trace"). So the misses on the data
/// come from how its noise projects onto reversal shapes that differ, not from
/// the harmonic terms or the conventions.
#[test]
fn renishaws_own_model_trace_fitted_as_data_meets_the_targets() {
    let Some(t) = real(RealFile::Xy360) else { return };
    let sims = t.vendor.analysis("RENISHAW_DIAGNOSTICS", Some("2.0")).unwrap();
    let mut traced = t.clone();
    for r in traced.runs.iter_mut() {
        let s = sims.simulation(&format!("AF_SIMULATED_READINGS_{}", r.direction())).unwrap();
        let mut readings = r.readings_mm().to_vec();
        // The CW trace holds one value more than its data arc.
        let n = r.arc_len().min(s.readings_mm.len());
        readings[r.start_index()..r.start_index() + n].copy_from_slice(&s.readings_mm[..n]);
        *r = ballbar_data::Run::new(r.direction(), readings, r.start_index(), r.end_index())
            .unwrap()
            .with_sample_rate_hz(r.sample_rate_hz())
            .with_temperature_c(r.temperature_c());
    }
    let a = analyse(&traced, &AnalysisConfig::default()).unwrap();
    let cmp = vendor_comparison(&t, &renishaw_features(&traced, &a));
    let diff = |name: &str| {
        cmp.iter()
            .find(|c| c.analysis == "RENISHAW_DIAGNOSTICS" && c.feature == name)
            .unwrap_or_else(|| panic!("{name} compared"))
            .difference
            .unwrap()
    };
    for (name, tol) in [
        ("AF_SQUARENESS", 2.0),
        ("AF_SCALE_MISMATCH", 0.5),
        ("AF_STRAIGHTNESS_A", 0.5),
        ("AF_STRAIGHTNESS_B", 0.5),
        ("AF_SERVO_MISMATCH", 0.03),
        ("AF_BACKLASH_A_GLOBAL", 0.5),
        ("AF_BACKLASH_B_GLOBAL", 0.5),
        ("AF_BACKLASH_A_POS", 0.5),
        ("AF_BACKLASH_A_NEG", 0.5),
        ("AF_BACKLASH_B_POS", 0.5),
        ("AF_BACKLASH_B_NEG", 0.5),
        ("AF_LATERAL_PLAY_A_GLOBAL", 0.5),
        ("AF_LATERAL_PLAY_B_GLOBAL", 0.5),
        ("AF_REVERSAL_SPIKES_A_POS", 1.0),
        ("AF_REVERSAL_SPIKES_A_NEG", 1.0),
        ("AF_REVERSAL_SPIKES_B_POS", 1.0),
        ("AF_REVERSAL_SPIKES_B_NEG", 1.0),
        ("AF_CYCLIC_ERROR_A_FWD", 1.0),
        ("AF_CYCLIC_ERROR_B_REV", 1.0),
        ("AF_CYCLIC_PITCH_A", 0.1),
        ("AF_CYCLIC_PITCH_B", 0.1),
        ("AF_SIN_4_THETA", 0.1),
    ] {
        let d = diff(name);
        eprintln!("{name:28} {d:+.3}");
        assert!(d.abs() <= tol, "{name}: {d:+.3} against ±{tol}");
    }
    // Their reversal shapes are not in our model: what is left is well
    // above the trace's 0.005 µm rounding, and well below the data's 0.55.
    let rms = a.fit.residual_rms_um;
    eprintln!("residual {rms:.3} µm RMS, spike shapes {:?}", a.fit.spike_shape);
    assert!((0.1..0.25).contains(&rms), "residual {rms:.3} µm RMS");
}

#[test]
fn a_plan_of_the_real_geometry_gives_the_analysis_bit_for_bit() {
    // A batch analyses its tests by the plan of the first of their geometry
    // (`ballbar batch`): other readings on the same samples must give what
    // `analyse` gives them, to the last bit (Debug prints every f64 so that
    // it reads back to its bits).
    let Some(t) = real(RealFile::Xy360) else { return };
    let mut other = t.clone();
    for r in &mut other.runs {
        let readings: Vec<f64> =
            r.readings_mm().iter().enumerate().map(|(i, v)| v + 1e-3 * (i as f64).sin()).collect();
        *r = ballbar_data::Run::new(r.direction(), readings, r.start_index(), r.end_index())
            .unwrap()
            .with_temperature_c(r.temperature_c())
            .with_sample_rate_hz(r.sample_rate_hz());
    }
    let config = AnalysisConfig::default();
    let plan = ballbar_fit::AnalysisPlan::new(&t, &config).unwrap();
    for test in [&t, &other] {
        let (planned, plain) = (plan.analyse(test).unwrap(), analyse(test, &config).unwrap());
        assert_eq!(format!("{planned:?}"), format!("{plain:?}"));
    }
    // The two differ: the test compares two analyses, not one twice.
    assert_ne!(
        format!("{:?}", plan.analyse(&t).unwrap()),
        format!("{:?}", plan.analyse(&other).unwrap())
    );
}
