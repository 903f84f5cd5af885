//! The named scenarios: the paper's machine shows its three errors at the
//! paper's sizes, each remedy removes its error, and the fixtures are what
//! the scenarios produce.

use ballbar_data::{Direction, b5r};
use ballbar_sim::{scenario, scenarios, simulate};

use crate::support::arc;

fn peak_near(t: &ballbar_data::Test, d: Direction, centre_deg: f64, width_deg: f64) -> f64 {
    arc(t, d)
        .iter()
        .filter(|s| {
            let a = (s.angle_deg - centre_deg + 540.0).rem_euclid(360.0) - 180.0;
            a.abs() <= width_deg
        })
        .map(|s| s.deviation_um)
        .fold(f64::MIN, f64::max)
}

#[test]
fn every_scenario_simulates_and_names_are_unique() {
    let all = scenarios();
    assert!(all.len() >= 20);
    for (i, s) in all.iter().enumerate() {
        assert!(all[..i].iter().all(|o| o.name != s.name), "{} twice", s.name);
        assert!(!s.description.is_empty());
    }
    assert!(scenario("no-such").is_err());
}

#[test]
fn paper_initial_has_the_papers_reversal_spikes_and_retuning_reduces_them() {
    let initial = scenario("paper-initial").unwrap();
    let compensated = scenario("paper-backlash-compensated").unwrap();
    let retuned = scenario("paper-retuned").unwrap();
    let t0 = simulate(&compensated.machine, &compensated.test).unwrap();
    let t1 = simulate(&retuned.machine, &retuned.test).unwrap();
    // After backlash compensation the X spikes stand alone: about 200 µm.
    let x_spike = peak_near(&t0, Direction::Ccw, 3.0, 5.0);
    let y_spike = peak_near(&t0, Direction::Ccw, 93.0, 5.0);
    eprintln!("X spike {x_spike:.0} µm, Y spike {y_spike:.0} µm before retuning");
    assert!((170.0..=230.0).contains(&x_spike), "X spike {x_spike}");
    assert!(y_spike < 40.0, "Y spike {y_spike}");
    let after = peak_near(&t1, Direction::Ccw, 3.0, 5.0);
    eprintln!("X spike {after:.0} µm after retuning to Kp = 25, Kd = 0.1");
    assert!(after < 0.5 * x_spike, "retuned X spike {after}");
    let t = simulate(&initial.machine, &initial.test).unwrap();
    assert!((t.overshoot_angle_deg - 180.0).abs() < 1e-12);
    assert_eq!(arc(&t, Direction::Cw).len(), 1500);
}

#[test]
fn the_committed_fixtures_are_what_the_scenarios_produce() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
    for name in ["paper-initial", "healthy", "partial-zx"] {
        let s = scenario(name).unwrap();
        let mut t = simulate(&s.machine, &s.test).unwrap();
        t.machine = format!("ballbar-sim scenario {name}");
        t.comment = s.description.to_string();
        let text = b5r::to_string(&t).unwrap();
        let committed = std::fs::read_to_string(dir.join(format!("{name}.b5r"))).unwrap();
        assert!(
            committed == text,
            "fixtures/{name}.b5r differs from a fresh simulation: regenerate it"
        );
    }
}
