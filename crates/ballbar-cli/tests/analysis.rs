//! Black-box tests of the analysis subcommands: analyse, plot, tune, demo,
//! batch, compare.

use std::path::{Path, PathBuf};

mod support;

use support::{ballbar, fails_with, fixture, stdout_of};

fn real_file() -> Option<PathBuf> {
    ballbar_testdata::RealFile::Xy360.path()
}

fn json_of(cmd: &mut assert_cmd::Command) -> serde_json::Value {
    serde_json::from_str(&stdout_of(cmd)).unwrap()
}

/// Renders an SVG file and counts the pixels that are not white or grey.
fn coloured_pixels_of_svg(path: &Path) -> usize {
    let svg = std::fs::read_to_string(path).unwrap();
    let tree =
        resvg::usvg::Tree::from_str(&svg, &resvg::usvg::Options::default()).expect("valid SVG");
    let size = tree.size().to_int_size();
    let mut px = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).unwrap();
    resvg::render(&tree, resvg::tiny_skia::Transform::default(), &mut px.as_mut());
    coloured(&px)
}

fn coloured(px: &resvg::tiny_skia::Pixmap) -> usize {
    px.pixels().iter().filter(|c| c.red().abs_diff(c.blue()) > 60).count()
}

#[test]
fn analyse_reports_iso_fit_findings_and_renishaw_names() {
    let text = stdout_of(ballbar().arg("analyse").arg(fixture("backlash-x.b5r")));
    assert!(
        text.contains("circular deviation G") && text.contains("1. Backlash X: 3.97 µm"),
        "{text}"
    );
    assert!(text.contains("remedy:    enter 4.0 µm (0.0040 mm)"), "{text}");
    let j = json_of(ballbar().args(["analyse", "--format", "json"]).arg(fixture("backlash-x.b5r")));
    for m in ["iso230_4", "fit", "findings", "renishaw", "vendor_comparison"] {
        assert!(j.get(m).is_some(), "no {m}");
    }
    assert_eq!(j["findings"][0]["title"], "Backlash X");
    assert!((j["findings"][0]["magnitude"].as_f64().unwrap() - 4.0).abs() < 0.2);
    let features = j["renishaw"].as_array().unwrap();
    let find = |analysis: &str, feature: &str| {
        features
            .iter()
            .find(|f| f["analysis"] == analysis && f["feature"] == feature)
            .unwrap_or_else(|| panic!("no {analysis} {feature}"))
    };
    let run = find("BALLBAR_RUN", "AF_CIRCULARITY");
    assert!(run["run"] == "CCW" || run["run"] == "CW");
    let f = find("RENISHAW_DIAGNOSTICS", "AF_BACKLASH_A_GLOBAL");
    assert!((f["value"].as_f64().unwrap() - 4.0).abs() < 0.2 && f["run"].is_null());
    for k in ["analysis", "version", "run", "feature", "dt", "value"] {
        assert!(f.get(k).is_some(), "no {k}");
    }
    assert!(find("ISO230_4", "AF_CIRCULAR_HYSTERESIS").get("dt").is_some());
    assert!(
        j["vendor_comparison"].as_array().unwrap().is_empty(),
        "a simulated file has no vendor results"
    );
    // Several files: an array, in order.
    let j = json_of(
        ballbar()
            .args(["analyse", "--format", "json"])
            .arg(fixture("healthy.b5r"))
            .arg(fixture("squareness.b5r")),
    );
    assert_eq!(j.as_array().unwrap().len(), 2);
    assert!(j[1]["file"].as_str().unwrap().ends_with("squareness.b5r"));
    assert_eq!(j[1]["findings"][0]["rule"], "squareness");
}

#[test]
fn analyse_on_the_real_file_sets_ours_beside_renishaws() {
    let Some(p) = real_file() else { return };
    let j = json_of(ballbar().args(["analyse", "--format", "json"]).arg(&p));
    let cmp = j["vendor_comparison"].as_array().unwrap();
    assert!(cmp.len() > 100, "{} compared", cmp.len());
    let iso = cmp
        .iter()
        .filter(|c| c["analysis"] == "ISO230_4" && c["dt"] == "UT_LENGTH_UM")
        .collect::<Vec<_>>();
    assert!(!iso.is_empty());
    for c in iso {
        for k in [
            "analysis",
            "version",
            "run",
            "feature",
            "dt",
            "vendor",
            "ours",
            "difference",
            "status",
        ] {
            assert!(c.get(k).is_some(), "no {k}");
        }
        assert_eq!(c["status"], "compared", "{c}");
        assert!(c["difference"].as_f64().unwrap().abs() <= 0.1, "{c}");
    }
    let sq = cmp.iter().find(|c| c["feature"] == "AF_SQUARENESS").unwrap();
    assert!(sq["difference"].as_f64().unwrap().abs() < 2.0, "{sq}");
    let text = stdout_of(ballbar().arg("analyse").arg(&p));
    assert!(text.contains("Squareness"), "{text}");
    // The vendor's values in the text report too, ours beside them.
    assert!(text.contains("Renishaw's diagnostics stored in the file, beside ours"), "{text}");
    let row = text.lines().find(|l| l.trim_start().starts_with("AF_SQUARENESS ")).unwrap();
    let cells: Vec<&str> = row.split_whitespace().collect();
    assert_eq!(cells[1], "31", "{row}");
    assert!((cells[2].parse::<f64>().unwrap() - 31.0).abs() < 2.0, "{row}");
    assert!(text.contains("Renishaw's ISO 230-4, ASME and per-run values: 66 beside ours"));
    // The positional tolerance, ours near Renishaw's 35.3 µm, in the text
    // as in the JSON; none on the partial arc, whose scale errors it needs.
    let tol = j["fit"]["errors"]["positional_tolerance_um"].as_f64().unwrap();
    assert!((tol - 35.3).abs() < 0.5, "{tol}");
    assert!(
        text.contains(&format!("Positional tolerance {tol:.2} ± 0.17 µm over the 200 mm diameter")),
        "{text}"
    );
    if let Some(zx) = ballbar_testdata::RealFile::Zx220.path() {
        let text = stdout_of(ballbar().arg("analyse").arg(&zx));
        // It says what the partial arc lacks: Z's −Z reversal is outside it.
        assert!(
            text.contains(
                "Positional tolerance not estimated: this test does not give the scale error of Z, \
                 the scale error of X, both backlash halves of Z"
            ),
            "{text}"
        );
    }
    // Its polar plot renders, with the axis names the file gives.
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("real.svg");
    stdout_of(ballbar().arg("plot").arg(&p).arg("-o").arg(&svg).arg("--model"));
    assert!(std::fs::read_to_string(&svg).unwrap().contains("+X"));
    assert!(coloured_pixels_of_svg(&svg) > 2000);
}

#[test]
fn analyse_bad_input_and_usage() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.b5r");
    std::fs::write(&bad, "<TEST_DOCUMENT>").unwrap();
    fails_with(ballbar().arg("analyse").arg(&bad), 2, "bad.b5r");
    fails_with(
        ballbar()
            .arg("analyse")
            .arg(fixture("healthy.b5r"))
            .arg(fixture("healthy.csv"))
            .args(["--plot", "x.svg"]),
        2,
        "--plot needs exactly one FILE",
    );
    let tol = dir.path().join("tol.json");
    std::fs::write(&tol, "{\n \"backlash\": 1\n}").unwrap();
    fails_with(
        ballbar().arg("analyse").arg(fixture("healthy.b5r")).arg("--tolerances").arg(&tol),
        2,
        "line 2",
    );
    // A tolerance file changes the verdict.
    std::fs::write(&tol, r#"{"backlash_um": 10}"#).unwrap();
    let j = json_of(
        ballbar()
            .args(["analyse", "--format", "json"])
            .arg(fixture("backlash-x.b5r"))
            .arg("--tolerances")
            .arg(&tol),
    );
    let b = j["findings"].as_array().unwrap().iter().find(|f| f["title"] == "Backlash X").unwrap();
    assert_eq!(b["exceeds"], false);
    // Too few samples to fit: an analysis that cannot be done, exit 1.
    let short = dir.path().join("short.csv");
    std::fs::write(&short, "# test_radius_mm = 100\n# programmed_feed_mm_per_min = 1000\ndirection,angle_deg,deviation_um\nccw,0,1\nccw,90,2\nccw,180,1\nccw,270,0\n").unwrap();
    fails_with(ballbar().arg("analyse").arg(&short), 1, "short.csv");
}

#[test]
fn a_ring_value_under_a_run_arrow_is_left_out() {
    // The partial ZX arc starts 20° from +Z: its CCW arrow passes the ring
    // values' column above the centre, so the outer ring's value goes and
    // the others stay; the XY test's arrows leave every value.
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("p.svg");
    stdout_of(ballbar().arg("plot").arg(fixture("partial-zx.b5r")).arg("-o").arg(&svg));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("Scale 2 µm/div"), "scale");
    assert!(!text.contains(">+8 µm<") && text.contains(">+6 µm<") && text.contains(">-8 µm<"));
    let svg = dir.path().join("q.svg");
    stdout_of(ballbar().arg("plot").arg(fixture("backlash-x.b5r")).arg("-o").arg(&svg));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("Scale 1 µm/div") && text.contains(">+4 µm<"), "outer value kept");
}

#[test]
fn plot_writes_svg_and_png_that_render_and_never_overwrites() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("p.svg");
    stdout_of(
        ballbar().arg("plot").arg(fixture("backlash-x.b5r")).arg("-o").arg(&svg).arg("--model"),
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.contains("+X") && text.contains("CCW model") && text.contains("Scale 1 µm/div"),
        "labels"
    );
    assert!(text.contains("1. Backlash X"), "the top finding in the box");
    assert!(coloured_pixels_of_svg(&svg) > 2000);
    let png = dir.path().join("p.png");
    stdout_of(
        ballbar()
            .arg("plot")
            .arg(fixture("paper-initial.b5r"))
            .arg("-o")
            .arg(&png)
            .args(["--scale", "50"]),
    );
    let px = resvg::tiny_skia::Pixmap::decode_png(&std::fs::read(&png).unwrap()).unwrap();
    assert!(px.width() > 800 && coloured(&px) > 2000);
    let lin = dir.path().join("l.svg");
    stdout_of(
        ballbar()
            .arg("plot")
            .arg(fixture("squareness.b5r"))
            .arg("-o")
            .arg(&lin)
            .args(["--kind", "linear"]),
    );
    assert!(std::fs::read_to_string(&lin).unwrap().contains("angle θ from +X towards +Y"));
    fails_with(ballbar().arg("plot").arg(fixture("healthy.b5r")).arg("-o").arg(&svg), 2, "exists");
    fails_with(
        ballbar().arg("plot").arg(fixture("healthy.b5r")).arg("-o").arg(dir.path().join("p.pdf")),
        2,
        ".svg or .png",
    );
    fails_with(
        ballbar()
            .arg("plot")
            .arg(fixture("healthy.b5r"))
            .arg("-o")
            .arg(dir.path().join("q.svg"))
            .arg("--scale=-1"),
        2,
        "--scale",
    );
}

#[test]
fn tune_reports_the_best_and_the_papers_setting() {
    let j = json_of(ballbar().args(["tune", "--format", "json"]));
    for k in ["best", "paper"] {
        for m in ["kp", "kd", "reversal_lag_ms", "spike_um"] {
            assert!(j[k][m].is_number(), "no {k}.{m}");
        }
    }
    assert_eq!(j["paper"]["kp"], 25.0);
    assert!(j["best"]["spike_um"].as_f64() <= j["paper"]["spike_um"].as_f64());
    let dir = tempfile::tempdir().unwrap();
    let drive = dir.path().join("drive.json");
    std::fs::write(
        &drive,
        r#"{"kp_grid": [10, 20], "kd_grid": [0, 0.1], "max_overshoot_percent": 40}"#,
    )
    .unwrap();
    let j = json_of(ballbar().args(["tune", "--format", "json", "--drive"]).arg(&drive));
    assert_eq!(j["evaluated"], 6);
    std::fs::write(&drive, r#"{"kp_grid": "many"}"#).unwrap();
    fails_with(ballbar().args(["tune", "--drive"]).arg(&drive), 2, "drive.json");
}

#[test]
fn demo_runs_the_papers_loop_and_keeps_earlier_output() {
    let dir = tempfile::tempdir().unwrap();
    let text = stdout_of(ballbar().arg("demo").arg("--out").arg(dir.path().join("d")));
    assert!(text.contains("Circularity at each step"), "{text}");
    for step in [
        "initial machine",
        "encoder mountings adjusted",
        "backlash compensated",
        "retuned, Kp 25, Kd 0.1",
    ] {
        assert!(text.contains(step), "{step}");
    }
    assert!(
        text.contains("mechanical adjustment of the encoder mounting")
            && text.contains("backlash compensation")
    );
    for f in ["1-initial.svg", "1-initial.b5r", "4-retuned-paper.svg", "5-retuned-search.svg"] {
        assert!(dir.path().join("d").join(f).exists(), "{f}");
    }
    fails_with(ballbar().arg("demo").arg("--out").arg(dir.path().join("d")), 2, "exists");
    // Without --out, a fresh folder each time.
    stdout_of(ballbar().arg("demo").current_dir(dir.path()));
    stdout_of(ballbar().arg("demo").current_dir(dir.path()));
    assert!(dir.path().join("ballbar-demo/1-initial.svg").exists());
    assert!(dir.path().join("ballbar-demo-2/1-initial.svg").exists());
}

#[test]
fn batch_summarises_the_good_files_and_fails_for_the_bad() {
    let dir = tempfile::tempdir().unwrap();
    for f in ["healthy.b5r", "backlash-x.b5r", "squareness.b5r"] {
        std::fs::copy(fixture(f), dir.path().join(f)).unwrap();
    }
    std::fs::write(dir.path().join("broken.b5r"), "<TEST_DOCUMENT>").unwrap();
    let summary = dir.path().join("out/summary.csv");
    // A missing folder is an error, not made silently.
    fails_with(ballbar().arg("batch").arg(dir.path()).arg("-o").arg(&summary), 2, "does not exist");
    std::fs::create_dir(dir.path().join("out")).unwrap();
    let out = ballbar()
        .arg("batch")
        .arg(dir.path())
        .arg("-o")
        .arg(&summary)
        .args(["--jobs", "2"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.b5r") && err.contains("1 of 4 files failed"), "{err}");
    let text = std::fs::read_to_string(&summary).unwrap();
    let mut rows = csv::Reader::from_reader(text.as_bytes());
    let headers = rows.headers().unwrap().clone();
    assert_eq!(&headers[0], "file");
    assert!(headers.iter().any(|h| h == "circular_deviation_ccw_um"));
    let rows: Vec<csv::StringRecord> = rows.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 3);
    let bx = rows.iter().find(|r| r[0].ends_with("backlash-x.b5r")).unwrap();
    assert!(bx[8].contains("Backlash X"), "{bx:?}");
    // All good: exit 0, the summary on standard output.
    let text = stdout_of(
        ballbar()
            .arg("batch")
            .arg(dir.path().join("healthy.b5r"))
            .arg(dir.path().join("squareness.b5r")),
    );
    assert_eq!(text.lines().count(), 3);
    fails_with(ballbar().arg("batch").arg(dir.path()).arg("-o").arg(&summary), 2, "exists");
}

#[test]
fn compare_shows_what_the_remedy_changed() {
    let dir = tempfile::tempdir().unwrap();
    let plot = dir.path().join("c.svg");
    let j = json_of(
        ballbar()
            .args(["compare", "--format", "json"])
            .arg(fixture("paper-initial.b5r"))
            .arg(fixture("paper-encoder-adjusted.b5r"))
            .arg("--plot")
            .arg(&plot),
    );
    assert!(j["circularity_after_um"].as_f64() < j["circularity_before_um"].as_f64());
    let resolved: Vec<&str> =
        j["findings_resolved"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert!(
        resolved.contains(&"Cyclic error X") && resolved.contains(&"Cyclic error Y"),
        "{resolved:?}"
    );
    // The values analyse prints, beside the influences.
    let f = j["findings"].as_array().unwrap().iter().find(|f| f["title"] == "Cyclic error X");
    let f = f.unwrap_or_else(|| panic!("{}", j["findings"]));
    assert!(f["before"].as_f64().unwrap() > 30.0 && f["after"].as_f64().unwrap() < 1.0, "{f}");
    assert_eq!(f["unit"], "µm");
    let c = j["terms"].as_array().unwrap().iter().find(|t| t["term"] == "cyclic_error_a").unwrap();
    let (before, after) =
        (c["influence_before_um"].as_f64().unwrap(), c["influence_after_um"].as_f64().unwrap());
    assert!(after < 0.05 * before, "{c}");
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.contains("before: CCW measured") && svg.contains("after: CW measured"));
    assert!(coloured_pixels_of_svg(&plot) > 2000);
    let text = stdout_of(
        ballbar().arg("compare").arg(fixture("healthy.b5r")).arg(fixture("backlash-x.b5r")),
    );
    assert!(text.contains("over threshold after, not before: Backlash X"), "{text}");
    // Same geometry: only the simulator's machine names differ.
    let warnings = j["warnings"].as_array().unwrap();
    assert!(warnings.len() == 1 && warnings[0].as_str().unwrap().contains("machines"), "{j}");
    assert!(text.contains("warning: the machines differ"), "{text}");
    // An XY test against a ZX partial arc: said, and the axes named both ways.
    let text = stdout_of(
        ballbar().arg("compare").arg(fixture("healthy.b5r")).arg(fixture("partial-zx.b5r")),
    );
    assert!(text.contains("warning: the tests are of different planes (XY before, ZX after)"));
    assert!(text.contains("warning: the arcs differ (360°"), "{text}");
    assert!(text.contains("Backlash X / Z"), "{text}");
    fails_with(
        ballbar().arg("compare").arg(fixture("healthy.b5r")).arg(dir.path().join("none.b5r")),
        2,
        "none.b5r",
    );
}

#[test]
fn a_circular_tolerance_gives_pass_or_fail_and_the_files_set_up_bands_are_checked() {
    let text = stdout_of(
        ballbar()
            .arg("analyse")
            .arg(fixture("backlash-x.b5r"))
            .args(["--circular-tolerance-um", "1"]),
    );
    assert!(
        text.contains("acceptance: circular deviation 4.2") && text.contains("against 1 µm: FAIL")
    );
    let j = json_of(
        ballbar()
            .args(["analyse", "--format", "json", "--circular-tolerance-um", "10"])
            .arg(fixture("backlash-x.b5r")),
    );
    assert_eq!(j["acceptance"]["pass"], true, "{}", j["acceptance"]);
    assert_eq!(j["acceptance"]["circular"]["tolerance_um"], 10.0);
    fails_with(
        ballbar().arg("analyse").arg(fixture("healthy.b5r")).arg("--circular-tolerance-um=-1"),
        2,
        "--circular-tolerance-um",
    );
    // The plot draws the tolerance band (orange) only when one is given.
    let dir = tempfile::tempdir().unwrap();
    let (with, without) = (dir.path().join("t.svg"), dir.path().join("n.svg"));
    stdout_of(
        ballbar()
            .arg("plot")
            .arg(fixture("backlash-x.b5r"))
            .arg("-o")
            .arg(&with)
            .args(["--circular-tolerance-um", "10"]),
    );
    stdout_of(ballbar().arg("plot").arg(fixture("backlash-x.b5r")).arg("-o").arg(&without));
    let (with, without) =
        (std::fs::read_to_string(&with).unwrap(), std::fs::read_to_string(&without).unwrap());
    assert_eq!(with.matches("#e08a00").count(), 2, "two tolerance circles");
    assert!(with.contains("Tolerance 10 µm (orange): PASS") && !without.contains("#e08a00"));
    // The real file carries Renishaw's warning bands: centre ±0.1 mm, feed 900–1100.
    let Some(real) = real_file() else { return };
    let text = stdout_of(ballbar().arg("analyse").arg(&real));
    assert!(
        text.contains("set-up within the file's tolerances: centre offset X -0.1 … 0.1 mm"),
        "{text}"
    );
    assert!(text.contains("feed 900 … 1100 mm/min"), "{text}");
}
