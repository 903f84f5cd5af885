//! The reported standard errors (`errors_std_err`) against the spread of
//! the estimates over seeded noise: one simulated machine measured with
//! many noise seeds, the σ of squareness, backlash and a cyclic amplitude
//! each within 15 % of the standard deviation of its values; and a stick
//! spike's σ scaled as its height.

use ballbar_fit::{AnalysisConfig, End, ErrorValues, SpikeShape, Term, analyse};
use ballbar_sim::{AxisErrors, CircularTest, CyclicError, Machine, MachineErrors, simulate};

/// Noise seeds: enough that the spread itself is known to about 5 %.
const SEEDS: u64 = 200;

/// Each value's (estimates, reported σ) over the seeds.
fn over_seeds(pick: &[fn(&ErrorValues) -> Option<f64>]) -> Vec<(Vec<f64>, Vec<f64>)> {
    let errors = MachineErrors {
        squareness_um_per_m: 20.0,
        a: AxisErrors {
            backlash_pos_um: 3.0,
            backlash_neg_um: 2.0,
            cyclic: vec![CyclicError { pitch_mm: 5.0, amplitude_um: 2.0, phase_deg: 30.0 }],
            ..Default::default()
        },
        noise_um: 0.5,
        ..Default::default()
    };
    let machine = Machine { errors, ..Machine::ideal() };
    let mut out = vec![(Vec::new(), Vec::new()); pick.len()];
    for seed in 1..=SEEDS {
        let mut c = CircularTest { overshoot_angle_deg: 2.0, seed, ..CircularTest::default() };
        c.sample_rate_hz = c.renishaw_rate_hz();
        let a = analyse(&simulate(&machine, &c).unwrap(), &AnalysisConfig::default()).unwrap();
        for (f, (vs, ss)) in pick.iter().zip(&mut out) {
            vs.push(f(&a.fit.errors).unwrap());
            ss.push(f(&a.fit.errors_std_err).unwrap());
        }
    }
    out
}

#[test]
fn the_standard_errors_match_the_spread_over_noise_seeds() {
    let names = ["squareness", "backlash A +", "cyclic A fwd amplitude"];
    let got = over_seeds(&[
        |e| e.squareness_um_per_m,
        |e| e.backlash_a_pos_um,
        |e| e.cyclic_a_fwd.map(|c| c.amplitude_um),
    ]);
    for (name, (vs, ss)) in names.iter().zip(&got) {
        let n = vs.len() as f64;
        let mean = vs.iter().sum::<f64>() / n;
        let spread = (vs.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let sigma = ss.iter().sum::<f64>() / n;
        assert!(
            (sigma / spread - 1.0).abs() < 0.15,
            "{name}: reported σ {sigma} against the spread {spread} of {n} seeds"
        );
    }
}

#[test]
fn a_stick_spikes_standard_error_is_scaled_as_its_height() {
    // A stick's height is its coefficient times its column's peak at the
    // samples (below 1, the breakaway lying between samples): its σ is the
    // coefficient's σ times the same peak.
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/paper-initial.b5r");
    let test = ballbar_data::b5r::from_path(&path).expect("the fixture reads");
    let a = analyse(&test, &AnalysisConfig::default()).unwrap();
    assert!(matches!(a.fit.spike_shape[0], SpikeShape::Stick { .. }));
    let (e, s) = (&a.fit.errors, &a.fit.errors_std_err);
    for (end, h, se) in [
        (End::Plus, e.reversal_spikes_a_pos_um, s.reversal_spikes_a_pos_um),
        (End::Minus, e.reversal_spikes_a_neg_um, s.reversal_spikes_a_neg_um),
    ] {
        let p = a
            .fit
            .parameters
            .iter()
            .find(|p| p.term == Term::ReversalSpikesA && p.end == Some(end))
            .unwrap();
        let (h, se) = (h.unwrap(), se.unwrap());
        let peak = h / p.value;
        assert!(peak > 0.5 && peak < 1.0, "{end:?}: peak {peak}");
        assert!((se - p.std_err * peak).abs() <= 1e-12 * se, "{end:?}: σ {se} for {p:?}");
    }
}
