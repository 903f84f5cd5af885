//! The paper's loop end to end: the initial machine is analysed, its three
//! errors found with their causes and remedies, and each remedy applied in
//! the paper's order (encoder adjustment, backlash compensation, controller
//! retune), re-simulated and re-analysed.

use ballbar_data::Direction;
use ballbar_diagnose::Tolerances;
use ballbar_sim::{AxisDrive, Controller, scenario, simulate};

use crate::support::{circularity, diagnosed, finding, paper_tuning, simulated, value};

fn within(got: f64, want: f64, rel: f64, what: &str) {
    assert!(
        (got - want).abs() <= rel * want,
        "{what}: {got:.2} against {want:.2} (±{:.0} %)",
        rel * 100.0
    );
}

/// The X spike of the paper's friction alone, as the simulator makes it:
/// the largest reading within 5° after the X reversal at 0° (CCW), with
/// backlash compensated and no cyclic error.
fn isolated_x_spike_um() -> f64 {
    let t = simulated("paper-backlash-compensated");
    let arc = t.arc();
    let run = t.run(Direction::Ccw).unwrap();
    run.data_arc(arc)
        .iter()
        .filter(|s| (s.angle_deg.rem_euclid(360.0)) < 5.0)
        .map(|s| s.deviation_um)
        .fold(f64::MIN, f64::max)
}

#[test]
fn the_papers_loop_finds_each_error_and_each_remedy_removes_it() {
    let tol = Tolerances { screw_lead_mm: [Some(5.0), Some(5.0)], ..Tolerances::default() };
    let tuning = paper_tuning();
    let spike_alone = isolated_x_spike_um();

    // 1. The initial machine: cyclic 40 µm at the 5 mm lead on both axes,
    //    lost motion 60 µm on X and 40 µm on Y, the X friction.
    let (a0, d0) = diagnosed(&simulated("paper-initial"), &tol, Some(tuning));
    let c0 = circularity(&a0);
    for axis in ["X", "Y"] {
        let f = finding(&d0, "cyclic_error", Some(axis));
        assert!(f.exceeds);
        within(f.magnitude, 40.0, 0.10, "cyclic amplitude");
        within(value(f, "pitch_mm"), 5.0, 0.01, "cyclic pitch");
        assert!(f.causes[0].contains("ballscrew thread is defective"));
        assert!(f.causes.iter().any(|c| c.contains("encoder mountings may be eccentric")));
        assert!(f.remedies[0].action.contains("mechanical adjustment of the encoder mounting"));
    }
    // The machine's backlash is the injected lost motion plus the step the
    // friction itself leaves at each reversal (a P-only position loop must
    // wind up a following error before static friction lets go, a dead
    // band): the same machine simulated without lost motion shows it.
    let (_, d_friction) = diagnosed(&simulated("paper-backlash-compensated"), &tol, Some(tuning));
    for (axis, lost) in [("X", 60.0), ("Y", 40.0)] {
        let dead_band = finding(&d_friction, "backlash", Some(axis)).magnitude;
        assert!(dead_band < 6.0, "{axis}: friction step {dead_band}");
        let f = finding(&d0, "backlash", Some(axis));
        assert!(f.exceeds);
        within(f.remedies[0].value.unwrap(), lost + dead_band, 0.10, "backlash to enter");
        assert!(f.remedies[0].action.contains("backlash compensation"));
    }
    // The X spike rides on the lost motion: the axis stands still from the
    // reversal until it breaks away, and the backlash step takes the first
    // part of that excursion. So the spike above the step lies between the
    // spike alone less the lost motion and the spike alone.
    let f = finding(&d0, "reversal_spikes", Some("X"));
    assert!(f.exceeds);
    assert!(
        (spike_alone - 60.0..=spike_alone).contains(&f.magnitude),
        "X spike {} outside [{}, {spike_alone}]",
        f.magnitude,
        spike_alone - 60.0
    );
    assert!(f.causes[0].contains("inadequate amount of torque"));
    assert!(f.causes.iter().any(|c| c.contains("crossover point is poor")));
    assert!(
        f.remedies[0]
            .action
            .contains(&format!("Kp = {:.3} → {:.3}", tuning.before.kp, tuning.best.kp))
    );
    // The three paper errors are the top five findings.
    let top: Vec<&str> = d0.findings[..5].iter().map(|f| f.rule.as_str()).collect();
    for rule in ["cyclic_error", "backlash", "reversal_spikes"] {
        assert!(top.contains(&rule), "{top:?}");
    }

    // 2. Encoder mountings adjusted: the cyclic error is gone.
    let (a1, d1) = diagnosed(&simulated("paper-encoder-adjusted"), &tol, Some(tuning));
    let c1 = circularity(&a1);
    for axis in ["X", "Y"] {
        let f = finding(&d1, "cyclic_error", Some(axis));
        assert!(!f.exceeds && f.magnitude < 1.0, "{}", f.magnitude);
    }

    // 3. Backlash compensated: the steps fall by the lost motion taken out
    //    (60 and 40 µm); a few µm remain, each axis's friction step.
    let (a2, d2) = diagnosed(&simulated("paper-backlash-compensated"), &tol, Some(tuning));
    let c2 = circularity(&a2);
    for (axis, lost) in [("X", 60.0), ("Y", 40.0)] {
        let before = finding(&d1, "backlash", Some(axis)).magnitude;
        let after = finding(&d2, "backlash", Some(axis)).magnitude;
        within(before - after, lost, 0.10, "backlash taken out");
    }
    let s2 = finding(&d2, "reversal_spikes", Some("X"));
    within(s2.magnitude, spike_alone, 0.10, "X spike alone");
    assert_eq!(d2.findings[0].title, "Reversal spikes X (stick-slip)");

    // 4. The controller retuned as the paper did (Kp = 25, Kd = 0.1) and as
    //    the search suggests.
    let (a3, d3) = diagnosed(&simulated("paper-retuned"), &tol, Some(tuning));
    let c3 = circularity(&a3);
    let s3 = finding(&d3, "reversal_spikes", Some("X")).magnitude;
    assert!(s3 < 0.5 * s2.magnitude, "{} → {s3}", s2.magnitude);
    let mut best = scenario("paper-backlash-compensated").unwrap();
    for d in [&mut best.machine.a, &mut best.machine.b] {
        if let AxisDrive::Servo(s) = d {
            s.controller = Controller { kp: tuning.best.kp, kd: tuning.best.kd };
        }
    }
    let (a4, d4) = diagnosed(&simulate(&best.machine, &best.test).unwrap(), &tol, Some(tuning));
    let c4 = circularity(&a4);
    let s4 = finding(&d4, "reversal_spikes", Some("X")).magnitude;

    eprintln!(
        "paper loop circularity: initial {c0:.1} µm, encoder adjusted {c1:.1} µm, backlash compensated \
         {c2:.1} µm, retuned Kp 25 Kd 0.1 {c3:.1} µm; search's best Kp {} Kd {} {c4:.1} µm (X spike {:.0} → {s3:.0} / {s4:.0} µm)",
        tuning.best.kp, tuning.best.kd, s2.magnitude
    );
    assert!(c0 > c1 && c1 > c2 && c2 > c3, "{c0} {c1} {c2} {c3}");
    assert!(c4 < c2 && s4 < s2.magnitude, "{c4} {s4}");
}
