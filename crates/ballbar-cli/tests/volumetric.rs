//! Black-box tests of `ballbar volumetric` and `ballbar demo --volumetric`:
//! the simulated three-plane machine's values come back through text, JSON
//! and the plot; bad sets of tests are refused in one line.

#[allow(dead_code)]
mod support;

use std::path::{Path, PathBuf};

use support::{ballbar, fails_with, stdout_of};

/// The example machine's three tests, simulated into `dir`.
fn planes(dir: &Path) -> Vec<PathBuf> {
    ["xy", "zx", "yz"]
        .iter()
        .map(|p| {
            let f = dir.join(format!("{p}.b5r"));
            stdout_of(
                ballbar()
                    .args(["simulate", "--scenario", &format!("volumetric-{p}"), "-o"])
                    .arg(&f),
            );
            f
        })
        .collect()
}

fn near(got: &serde_json::Value, want: f64, tol: f64) {
    let g = got.as_f64().unwrap_or_else(|| panic!("not a number: {got}"));
    assert!((g - want).abs() <= tol, "{g} against {want} ± {tol}");
}

#[test]
fn three_simulated_planes_give_back_the_machine() {
    let dir = tempfile::tempdir().unwrap();
    let files = planes(dir.path());
    let j: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar().args(["volumetric", "--format", "json"]).args(&files),
    ))
    .unwrap();
    let v = &j["volumetric"];
    // Renishaw's sign: the simulator's α negated (XY 20, YZ −15, ZX 25 µm/m).
    for (k, want) in [(0, -20.0), (1, 15.0), (2, -25.0)] {
        near(&v["squareness"][k]["value_um_per_m"], want, 0.05 * 25.0 + 1.0);
    }
    let x = &v["axes"][0];
    near(&x["backlash_pos_um"]["value"], 3.0, 0.45);
    near(&x["backlash_neg_um"]["value"], 2.0, 0.4);
    assert_eq!(x["backlash_pos_um"]["seen"].as_array().unwrap().len(), 2);
    near(&x["scale_error_ppm"]["value"], 10.0, 1.0);
    near(&x["cyclic_pitch_mm"]["value"], 5.0, 0.05);
    let z = &v["axes"][2];
    assert!(z["backlash_neg_um"]["value"].is_null());
    assert!(z["backlash_neg_um"]["not_given"].as_str().unwrap().contains("not identified"));
    near(&v["servo"]["closure_ms"], 0.0, 0.05);
    near(&v["sphere"]["mean_diameter_mm"], 200.0, 0.001);
    near(&v["sphere"]["centre_um"][0], -20.0, 1.0);
    assert!(v["sphere_not_given"].is_null());
    assert_eq!(j["machine"], "ballbar-sim volumetric example machine");
    assert_eq!(j["warnings"].as_array().unwrap().len(), 0, "{}", j["warnings"]);
    // The text says the same, and what it cannot give.
    let text = stdout_of(ballbar().arg("volumetric").args(&files));
    assert!(text.contains("Volumetric: 3 tests") && text.contains("sphericity"), "{text}");
    assert!(text.contains("backlash − of Z is not identified by the ZX or YZ test"), "{text}");
    // The plot: three planes side by side, as SVG and PNG.
    let svg = dir.path().join("planes.svg");
    stdout_of(ballbar().arg("volumetric").args(&files).arg("--plot").arg(&svg));
    let s = std::fs::read_to_string(&svg).unwrap();
    assert_eq!(s.matches("<svg").count(), 4, "one outer and three plane plots");
    for axis in ["+Y", "+Z", "+X"] {
        assert!(s.contains(&format!(">{axis}<")), "{axis}");
    }
    let png = dir.path().join("planes.png");
    stdout_of(ballbar().arg("volumetric").args(&files).arg("--plot").arg(&png));
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    fails_with(ballbar().arg("volumetric").args(&files).arg("--plot").arg(&png), 2, "exists");
}

#[test]
fn bad_sets_of_tests_are_refused_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let files = planes(dir.path());
    fails_with(ballbar().arg("volumetric").arg(&files[0]), 2, "two or three tests");
    fails_with(
        ballbar().arg("volumetric").arg(&files[0]).arg(&files[0]),
        2,
        "both of the XY plane",
    );
    let mut four = files.clone();
    four.push(files[0].clone());
    fails_with(ballbar().arg("volumetric").args(&four), 2, "two or three tests");
}

#[test]
fn the_real_files_of_one_machine() {
    let (Some(xy), Some(zx)) =
        (ballbar_testdata::RealFile::Xy360.path(), ballbar_testdata::RealFile::Zx220.path())
    else {
        return;
    };
    let j: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar().args(["volumetric", "--format", "json"]).arg(xy).arg(zx),
    ))
    .unwrap();
    let v = &j["volumetric"];
    near(&v["squareness"][0]["value_um_per_m"], 30.95, 0.01);
    assert_eq!(v["squareness"][1]["not_given"], "no YZ test");
    near(&v["squareness"][2]["value_um_per_m"], 28.09, 0.01);
    assert!(v["servo"]["closure_ms"].is_null());
    // X's pitches differ between the planes: no one cyclic error of X.
    assert!(v["axes"][0]["cyclic_pitch_mm"]["not_given"].as_str().unwrap().contains("different"));
    assert!(v["sphere"]["sphericity_um"].as_f64().unwrap() > 7.0);
    assert_eq!(j["warnings"].as_array().unwrap().len(), 0, "{}", j["warnings"]);
}

#[test]
fn the_volumetric_demo_runs_the_three_plane_loop() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d");
    let text = stdout_of(ballbar().args(["demo", "--volumetric", "--out"]).arg(&out));
    assert!(text.contains("Injected → found") && text.contains("program zx.nc (Fanuc)"), "{text}");
    for f in ["xy.nc", "zx.nc", "yz.nc", "xy.b5r", "zx.b5r", "yz.b5r", "planes.svg"] {
        assert!(out.join(f).exists(), "{f}");
    }
    assert!(std::fs::read_to_string(out.join("zx.nc")).unwrap().contains("G18"));
    // Its tests are ordinary tests.
    let again =
        stdout_of(ballbar().arg("volumetric").arg(out.join("xy.b5r")).arg(out.join("yz.b5r")));
    assert!(again.contains("Volumetric: 2 tests"), "{again}");
}

#[test]
fn the_html_report_of_one_machine_in_three_planes_has_a_volumetric_section() {
    let dir = tempfile::tempdir().unwrap();
    let files = planes(dir.path());
    let html = dir.path().join("r.html");
    stdout_of(ballbar().arg("report").args(&files).arg("-o").arg(&html));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(
        page.contains("<h1>Volumetric: ballbar-sim volumetric example machine"),
        "volumetric heading"
    );
    assert!(page.contains("Sphericity <span class=\"tag\">"), "the sphere line");
    assert!(page.contains("backlash − of Z is not identified by the ZX or YZ test"));
    // Tests of other machines are reported one by one only.
    let other = dir.path().join("other.b5r");
    stdout_of(ballbar().args(["simulate", "--scenario", "squareness", "-o"]).arg(&other));
    let html2 = dir.path().join("r2.html");
    stdout_of(ballbar().arg("report").arg(&other).arg(&files[1]).arg("-o").arg(&html2));
    assert!(!std::fs::read_to_string(&html2).unwrap().contains("Volumetric:"));
}
