//! Black-box tests of the command on hostile and mistaken input: it never
//! crashes, hangs or destroys what it was given; each refusal is one line
//! that says what and where, with exit code 2.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

mod support;

use support::{ballbar, fails_with, fixture, stdout_of};

fn copy_fixture(dir: &Path, name: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::copy(fixture(name), &p).unwrap();
    p
}

#[test]
fn deep_nesting_is_refused_alone_and_inside_a_batch() {
    let dir = tempfile::tempdir().unwrap();
    let n = 150_000;
    let deep = dir.path().join("deep.b5r");
    let doc = format!("<TEST_DOCUMENT>{}{}</TEST_DOCUMENT>", "<X>".repeat(n), "</X>".repeat(n));
    std::fs::write(&deep, doc).unwrap();
    fails_with(ballbar().arg("info").arg(&deep), 2, "elements are nested more than 64 deep");
    copy_fixture(dir.path(), "healthy.b5r");
    let summary = dir.path().join("s.csv");
    let out = ballbar().arg("batch").arg(dir.path()).arg("-o").arg(&summary).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("deep.b5r: elements are nested") && err.contains("1 of 2"), "{err}");
    let text = std::fs::read_to_string(&summary).unwrap();
    assert_eq!(text.lines().count(), 2, "{text}");
    assert!(text.lines().nth(1).unwrap().contains("healthy.b5r"), "{text}");
}

#[test]
fn a_csv_key_of_fifty_thousand_parts_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("key.csv");
    let key = vec!["a"; 50_000].join(".");
    std::fs::write(&p, format!("# {key} = 1\n# test_radius_mm = 100\n0.5,1\n")).unwrap();
    fails_with(ballbar().arg("info").arg(&p), 2, "(50000 parts, 99999 bytes; at most 8 parts");
}

#[cfg(unix)]
#[test]
fn devices_and_fifos_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let start = Instant::now();
    fails_with(
        ballbar().arg("info").arg("/dev/zero"),
        2,
        "not a regular file (a character device)",
    );
    fails_with(
        ballbar().arg("analyse").arg(fixture("healthy.b5r")).args(["--tolerances", "/dev/zero"]),
        2,
        "/dev/zero: not a regular file",
    );
    let fifo = dir.path().join("f.b5r");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    fails_with(ballbar().arg("info").arg(&fifo), 2, "not a regular file (a FIFO)");
    fails_with(ballbar().arg("info").arg(dir.path()), 2, "not a regular file (a directory)");
    assert!(start.elapsed() < Duration::from_secs(20), "took {:?}", start.elapsed());
}

#[test]
fn the_input_limit_is_an_option_and_standard_input_is_read_within_it() {
    let healthy = fixture("healthy.b5r");
    let size = std::fs::metadata(&healthy).unwrap().len();
    assert!(size > 20_000, "the fixture is big enough for the test");
    // A limit of 1 MiB reads it; one below its size is too little.
    stdout_of(ballbar().args(["info", "--max-input-mib", "1"]).arg(&healthy));
    fails_with(
        ballbar().args(["--max-input-mib", "0", "info"]).arg(&healthy),
        2,
        "--max-input-mib",
    );
    let bytes = std::fs::read(&healthy).unwrap();
    let text = stdout_of(ballbar().args(["info", "-"]).write_stdin(bytes.clone()));
    assert!(text.contains("file         -") && text.contains("plane        XY"), "{text}");
    let json: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar().args(["analyse", "--format", "json", "-"]).write_stdin(bytes),
    ))
    .unwrap();
    assert!(json["iso230_4"]["runs"][0]["circular_deviation_um"].as_f64().unwrap() > 0.0);
}

/// The healthy fixture as JSON, with one member changed.
fn json_with(dir: &Path, name: &str, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let mut v: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar().args(["export", "--to", "json", "-o", "-"]).arg(fixture("healthy.b5r")),
    ))
    .unwrap();
    edit(&mut v);
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
    p
}

#[test]
fn impossible_geometry_is_refused_with_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: [(&str, serde_json::Value, &str); 4] = [
        ("test_radius_mm", 1e300.into(), "test radius 1e300 mm is outside 0 < R ≤ 10000 mm"),
        ("start_angle_deg", 1e20.into(), "start angle 1e20 ° is outside"),
        ("programmed_feed_mm_per_min", (-1000.0).into(), "programmed feed -1000 mm/min"),
        ("overshoot_angle_deg", (-3.0).into(), "overshoot angle -3 °"),
    ];
    for (key, value, want) in cases {
        let p = json_with(d, "bad.json", |v| v[key] = value);
        fails_with(ballbar().arg("analyse").arg(&p), 2, want);
    }
}

#[test]
fn no_output_replaces_an_input_under_any_name() {
    let dir = tempfile::tempdir().unwrap();
    let v = copy_fixture(dir.path(), "healthy.b5r");
    let before = std::fs::read(&v).unwrap();
    let link = dir.path().join("link.b5r");
    let hard = dir.path().join("hard.b5r");
    std::fs::hard_link(&v, &hard).unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(&v, &link).unwrap();
    let dot = dir.path().join(".").join("healthy.b5r");
    let mut names = vec![v.clone(), dot, hard];
    if cfg!(unix) {
        names.push(link);
    }
    for o in &names {
        fails_with(
            ballbar().arg("export").arg(&v).args(["--to", "b5r", "--force", "-o"]).arg(o),
            2,
            "the output is the input",
        );
    }
    let summary = dir.path().join("h.csv");
    std::fs::write(&summary, "kept").unwrap();
    fails_with(
        ballbar().arg("batch").arg(&summary).arg(&v).args(["--force", "-o"]).arg(&summary),
        2,
        "the output is the input",
    );
    fails_with(
        ballbar().arg("plot").arg(&v).args(["--force", "-o"]).arg(&v),
        2,
        "plots are written as .svg or .png",
    );
    assert_eq!(std::fs::read(&v).unwrap(), before);
    assert_eq!(std::fs::read_to_string(&summary).unwrap(), "kept");
}

#[test]
fn the_format_follows_the_extension_and_dash_is_standard_output() {
    let dir = tempfile::tempdir().unwrap();
    let v = fixture("healthy.b5r");
    let json = dir.path().join("out.json");
    fails_with(
        ballbar().arg("export").arg(&v).args(["--to", "csv", "-o"]).arg(&json),
        2,
        "the extension says json but --to says csv",
    );
    assert!(!json.exists());
    stdout_of(ballbar().arg("export").arg(&v).arg("-o").arg(&json));
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(t["test_radius_mm"], 100.0);
    let csv = stdout_of(ballbar().arg("export").arg(&v).args(["--to", "csv", "-o", "-"]));
    assert!(csv.starts_with("# ballbar-csv 1"), "{}", &csv[..40]);
    fails_with(ballbar().arg("export").arg(&v).args(["-o", "-"]), 2, "give --to");
    let svg = stdout_of(ballbar().arg("plot").arg(&v).args(["-o", "-"]));
    assert!(svg.starts_with("<svg") || svg.starts_with("<?xml"), "{}", &svg[..40]);
    fails_with(
        ballbar().arg("analyse").arg(&v).args(["--plot", "-"]),
        2,
        "give the plot a file name",
    );
    fails_with(
        ballbar().arg("export").arg(&v).arg("-o").arg(dir.path().join("none/x.csv")),
        2,
        "does not exist",
    );
    assert!(!dir.path().join("none").exists());
    // A device or a folder is never replaced by a rename, even with --force.
    #[cfg(unix)]
    fails_with(
        ballbar().arg("export").arg(&v).args(["--to", "csv", "--force", "-o", "/dev/null"]),
        2,
        "/dev/null: not a regular file",
    );
    fails_with(
        ballbar().arg("plot").arg(&v).args(["--force", "-o"]).arg(dir.path()),
        2,
        "plots are written as .svg or .png",
    );
    let folder = dir.path().join("f.csv");
    std::fs::create_dir(&folder).unwrap();
    fails_with(
        ballbar().arg("export").arg(&v).args(["--force", "-o"]).arg(&folder),
        2,
        "not a regular file",
    );
    fails_with(
        ballbar().arg("plot").arg(&v).args(["-o", "x.svg", "--scale", "1e-300"]),
        2,
        "--scale",
    );
}

#[test]
fn of_two_writers_without_force_only_one_succeeds_and_no_file_is_torn() {
    let dir = tempfile::tempdir().unwrap();
    let a = copy_fixture(dir.path(), "healthy.b5r");
    let b = copy_fixture(dir.path(), "squareness.b5r");
    for round in 0..4 {
        let out = dir.path().join(format!("race{round}.json"));
        let spawn = |input: &Path| {
            std::process::Command::new(assert_cmd::cargo::cargo_bin("ballbar"))
                .arg("export")
                .arg(input)
                .arg("-o")
                .arg(&out)
                .stderr(std::process::Stdio::null())
                .spawn()
                .unwrap()
        };
        let (mut p, mut q) = (spawn(&a), spawn(&b));
        let (s, t) = (p.wait().unwrap(), q.wait().unwrap());
        assert!(s.success() != t.success(), "round {round}: {s} and {t}");
        let text = std::fs::read_to_string(&out).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).expect("a whole file");
        assert!(v["machine"].as_str().unwrap().contains("scenario"));
    }
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

#[test]
fn jobs_are_bounded() {
    fails_with(
        ballbar().arg("batch").arg(fixture("healthy.b5r")).args(["--jobs", "18446744073709551615"]),
        2,
        "--jobs",
    );
    fails_with(
        ballbar().arg("batch").arg(fixture("healthy.b5r")).args(["--jobs", "0"]),
        2,
        "--jobs",
    );
    stdout_of(ballbar().arg("batch").arg(fixture("healthy.b5r")).args(["--jobs", "256"]));
}

#[test]
fn control_characters_are_escaped_and_formulas_neutralised() {
    let dir = tempfile::tempdir().unwrap();
    let evil = json_with(dir.path(), "evil.json", |v| {
        v["machine"] = "\u{1b}[2J\u{1b}[31mgone\u{7}".into();
    });
    let formula = json_with(dir.path(), "formula.json", |v| {
        v["machine"] = "=HYPERLINK(\"http://x\")".into();
    });
    for args in [vec!["info"], vec!["analyse"], vec!["batch"]] {
        let out = stdout_of(ballbar().args(&args).arg(&evil));
        assert!(!out.contains('\u{1b}') && !out.contains('\u{7}'), "{args:?}: {out}");
        assert!(out.contains("\\u{1b}[2J\\u{1b}[31mgone\\u{7}"), "{args:?}: {out}");
    }
    let summary = stdout_of(ballbar().arg("batch").arg(&formula));
    let mut rows = csv::Reader::from_reader(summary.as_bytes());
    let row = rows.records().next().unwrap().unwrap();
    assert_eq!(&row[1], "'=HYPERLINK(\"http://x\")");
    // A bad value quoted in an error is escaped too.
    let bad = json_with(dir.path(), "bad.json", |v| v["plane"]["test_plane"] = "\u{1b}[2J".into());
    let out = ballbar().arg("info").arg(&bad).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains('\u{1b}') && out.status.code() == Some(2), "{err}");
}

#[test]
fn two_demos_at_once_take_two_folders() {
    let dir = tempfile::tempdir().unwrap();
    let spawn = || {
        std::process::Command::new(assert_cmd::cargo::cargo_bin("ballbar"))
            .arg("demo")
            .current_dir(dir.path())
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap()
    };
    let (mut p, mut q) = (spawn(), spawn());
    assert!(p.wait().unwrap().success() && q.wait().unwrap().success());
    for d in ["ballbar-demo", "ballbar-demo-2"] {
        assert!(dir.path().join(d).join("1-initial.b5r").exists(), "{d}");
    }
}

#[test]
fn a_term_the_test_cannot_see_is_reported_as_such_and_nothing_else() {
    // The simulated 220° ZX arc: its drift trades with the centre.
    let out =
        stdout_of(ballbar().args(["analyse", "--format", "json"]).arg(fixture("partial-zx.b5r")));
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    let drift =
        j["fit"]["terms"].as_array().unwrap().iter().find(|t| t["term"] == "drift").unwrap();
    assert_eq!(drift["identifiable"], false);
    let why = drift["reason"].as_str().unwrap();
    assert!(why.starts_with("traded against the centre on this test (correlation "), "{why}");
    assert!(why.contains("variance inflated 1811×"), "{why}");
    let errors = j["fit"]["errors"].as_object().unwrap();
    assert!(!errors.contains_key("drift_um_per_min") && errors.contains_key("squareness_um_per_m"));
    assert!(j["findings"].as_array().unwrap().iter().all(|f| f["rule"] != "drift"));
    let sq =
        j["fit"]["terms"].as_array().unwrap().iter().find(|t| t["term"] == "squareness").unwrap();
    assert!(sq["variance_inflation"].as_f64().unwrap() < 100.0, "{sq}");
    assert!(sq["largest_correlation"]["value"].as_f64().unwrap().abs() < 0.995, "{sq}");
    // Per-sample arrays only on request.
    assert!(j["fit"].get("model_trace").is_none());
    let with: serde_json::Value = serde_json::from_str(&stdout_of(
        ballbar().args(["analyse", "--format", "json", "--traces"]).arg(fixture("partial-zx.b5r")),
    ))
    .unwrap();
    assert_eq!(with["fit"]["model_trace"][0]["model_um"].as_array().unwrap().len(), 1500);
    let text = stdout_of(ballbar().arg("analyse").arg(fixture("partial-zx.b5r")));
    assert!(
        text.contains("Not identifiable from this test") && text.contains("  DRIFT: traded"),
        "{text}"
    );
}

#[test]
fn a_test_too_short_to_fit_gets_its_iso_values_and_exit_code_3() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("few.csv");
    let mut text = String::from(
        "# test_radius_mm = 100\n# programmed_feed_mm_per_min = 1000\ndirection,angle_deg,deviation_um\n",
    );
    for d in ["CCW", "CW"] {
        for i in 0..10 {
            let a = if d == "CCW" { 18 + 36 * i } else { 342 - 36 * i };
            text.push_str(&format!("{d},{a},{:.4}\n", 0.2 * (i as f64 * 1.7).sin()));
        }
    }
    std::fs::write(&p, text).unwrap();
    let out = ballbar().arg("analyse").arg(&p).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    let report = String::from_utf8(out.stdout).unwrap();
    assert!(report.contains("circular deviation G"), "{report}");
    assert!(
        report.contains("AF_SQUARENESS: too few samples to fit it: the CCW run has 10"),
        "{report}"
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("error: ") && err.contains("identifies none of the machine's error terms")
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    let out = ballbar().args(["analyse", "--format", "json"]).arg(&p).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(j["iso230_4"]["runs"][1]["circular_deviation_um"].as_f64().unwrap() > 0.0);
    assert!(j["findings"].as_array().unwrap().iter().all(|f| f["exceeds"] == false));
}
