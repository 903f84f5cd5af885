//! Black-box tests of `ballbar analyse --feeds`: simulated machines tested
//! by part programs at two and three feeds, each term told geometric or
//! feed-dependent; sets that are not one machine at several feeds refused
//! in one line.

#[allow(dead_code)]
mod support;

use std::path::PathBuf;

use support::{ballbar, fails_with, stdout_of, tests_at};

fn feeds_json(files: &[PathBuf]) -> serde_json::Value {
    let out = stdout_of(ballbar().args(["analyse", "--feeds", "--format", "json"]).args(files));
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(j["tests"].as_array().unwrap().len(), files.len());
    j["feeds"].clone()
}

fn term<'a>(feeds: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    feeds["terms"].as_array().unwrap().iter().find(|t| t["term"] == name).unwrap()
}

fn num(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

#[test]
fn friction_spikes_and_the_radius_change_with_the_feed_and_the_lost_motion_does_not() {
    let dir = tempfile::tempdir().unwrap();
    let files = tests_at(dir.path(), "reversal-spikes", &[500, 1500, 3000]);
    let f = feeds_json(&files);
    assert_eq!(f["plane"], "XY");
    assert_eq!(f["feeds_mm_per_min"], serde_json::json!([500.0, 1500.0, 3000.0]));
    for name in ["reversal_spikes_a_pos_um", "reversal_spikes_b_neg_um"] {
        let t = term(&f, name);
        assert_eq!(t["kind"], "feed_dependent", "{name}: {t}");
        // The stick's spike at 500 mm/min is gone by 3000.
        assert!(num(&t["change"]["value"]) < -2.0, "{name}: {t}");
    }
    let r = term(&f, "global_scale_um");
    assert_eq!(r["kind"], "feed_dependent");
    assert_eq!(r["against"], "feed_squared");
    assert!(num(&r["at_no_feed"]["value"]).abs() < 0.05, "{r}");
    // Friction's lost motion is the same step at every feed.
    for name in ["backlash_a_pos_um", "backlash_b_neg_um", "squareness_um_per_m"] {
        assert_eq!(term(&f, name)["kind"], "geometric", "{name}");
    }
    assert!((num(&term(&f, "backlash_a_pos_um")["mean"]["value"]) - 2.1).abs() < 0.1);
}

#[test]
fn a_lag_difference_is_one_time_at_every_feed_and_its_ellipse_grows() {
    let dir = tempfile::tempdir().unwrap();
    let files = tests_at(dir.path(), "servo-mismatch", &[1000, 3000]);
    let f = feeds_json(&files);
    let l = &f["servo_mismatch"];
    assert_eq!(l["constant"], true);
    assert!((num(&l["mean_ms"]["value"]) + 0.5).abs() < 0.01, "{l}");
    // v·Δt/2: 1000 mm/min = 16.67 mm/s, × 0.5 ms / 2 = 4.17 µm; three times that at 3000.
    let e = l["ellipse_um"].as_array().unwrap();
    assert!((num(&e[0]).abs() - 4.17).abs() < 0.05, "{l}");
    assert!((num(&e[1]) / num(&e[0]) - 3.0).abs() < 1e-9);
    let text = stdout_of(ballbar().args(["analyse", "--feeds"]).args(&files));
    assert!(text.contains("Across feeds (2 tests of \"ballbar-sim scenario servo-mismatch\", plane XY, R = 100 mm): 1000, 3000 mm/min"), "{text}");
    assert!(
        text.contains("a lag difference, the same time at every feed: -0.500 ± 0.000 ms"),
        "{text}"
    );
    assert!(text.contains("Squareness µm/m"), "{text}");
}

#[test]
fn a_set_that_is_not_one_machine_at_several_feeds_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let one = tests_at(dir.path(), "servo-mismatch", &[1000]);
    fails_with(
        ballbar().args(["analyse", "--feeds"]).arg(&one[0]).arg(&one[0]),
        2,
        "--feeds: one feed (1000 mm/min) identifies only the servo mismatch",
    );
    let other = tests_at(dir.path(), "healthy", &[2000]);
    fails_with(
        ballbar().args(["analyse", "--feeds"]).arg(&one[0]).arg(&other[0]),
        2,
        "healthy-2000.b5r: test 2 is of machine \"ballbar-sim scenario healthy\"",
    );
    fails_with(
        ballbar().args(["analyse", "--feeds", "--plot", "x.svg"]).arg(&one[0]).arg(&other[0]),
        2,
        "--plot takes one FILE; --feeds takes several",
    );
}
