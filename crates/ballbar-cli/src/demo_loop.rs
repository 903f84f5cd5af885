//! `ballbar demo --loop`: the paper's loop closed on a machine that is not
//! the paper's. A simulated machine (the paper's motor and screw with a
//! modern 1 ms controller, its own Kv per axis, friction and lost motion)
//! is tested at two feeds; the tests are written, read back, the drive
//! identified and tuned (`tune FILE…`); the change is applied to the
//! simulated machine, which is tested again: the circularity it gives
//! against the prediction.

use std::io::Write;
use std::path::{Path, PathBuf};

use ballbar_data::Test;
use ballbar_diagnose::{IdentifiedTuneOptions, IdentifyOptions, apply_change};
use ballbar_sim::{CircularTest, Machine, modern_axis};

use ballbar_diagnose::Tolerances;
use ballbar_fit::AnalysisConfig;

use crate::analyse::{Analysed, analyse_file};
use crate::files::{Overwrite, write_new};
use crate::{CsvArgs, Failure, input};

/// The feeds of the tests, mm/min.
const FEEDS_MM_PER_MIN: [f64; 2] = [1000.0, 2000.0];

/// The machine's tests at the feeds, written as `{stem}-f{feed}.b5r`.
fn tested(
    m: &Machine,
    dir: &Path,
    stem: &str,
    seed: u64,
    overwrite: Overwrite,
) -> Result<Vec<PathBuf>, Failure> {
    let mut files = Vec::new();
    for (i, f) in FEEDS_MM_PER_MIN.into_iter().enumerate() {
        let c =
            CircularTest { feed_mm_per_min: f, seed: seed + i as u64, ..CircularTest::default() };
        let mut t: Test = ballbar_sim::simulate(m, &c).map_err(|e| Failure::Analysis(e.into()))?;
        t.machine = "a machine that is not the paper's (simulated, ballbar-sim)".into();
        let path = dir.join(format!("{stem}-f{f}.b5r"));
        let text = ballbar_data::Format::B5r.write_string(&t).map_err(input)?;
        write_new(&path, &text, overwrite)?;
        files.push(path);
    }
    Ok(files)
}

/// The machine in one line, from its own values.
fn described(m: &Machine) -> String {
    let servo = |d: &ballbar_sim::AxisDrive| match d {
        ballbar_sim::AxisDrive::Servo(a) => Some((
            a.params.closed_loop(a.controller.kp).k_per_s,
            a.friction.static_nm,
            a.params.sampling_period_s,
        )),
        ballbar_sim::AxisDrive::Ideal => None,
    };
    let (Some((ka, fa, ts)), Some((kb, fb, _))) = (servo(&m.a), servo(&m.b)) else {
        return "two ideal axes".to_string();
    };
    let e = &m.errors;
    format!(
        "the paper's motor and screw with a {} ms controller; Kv {ka:.0} and {kb:.0} 1/s, static friction {fa} and {fb} N·m, lost motion {} and {} µm, squareness {} µm/m",
        ts * 1e3,
        e.a.backlash_pos_um,
        e.b.backlash_pos_um,
        e.squareness_um_per_m
    )
}

pub(crate) fn run(
    dir: Option<&Path>,
    overwrite: Overwrite,
    out: &mut impl Write,
) -> Result<(), Failure> {
    let dir = crate::demo::out_dir(dir)?;
    let truth = ballbar_sim::loop_example();
    let params = modern_axis().params;
    writeln!(
        out,
        "The loop closed on a machine that is not the paper's, simulated with ballbar-sim (XY, R 100 mm):"
    )?;
    writeln!(out, "  {}", described(&truth))?;
    writeln!(out)?;
    let files = tested(&truth, &dir, "1-measured", 11, overwrite)?;
    writeln!(
        out,
        "1. Tested at {} and {} mm/min, written and read back: {}",
        FEEDS_MM_PER_MIN[0],
        FEEDS_MM_PER_MIN[1],
        files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(", ")
    )?;
    let (config, tol) = (AnalysisConfig::default(), Tolerances::default());
    let csv = CsvArgs { radius_mm: None, feed_mm_per_min: None };
    let read = |files: &[PathBuf]| -> Result<Vec<Analysed>, Failure> {
        files.iter().map(|f| analyse_file(f, &csv, &config, &tol)).collect()
    };
    let measured = read(&files)?;
    let pairs: Vec<_> = measured.iter().map(|a| (&a.test, &a.analysis)).collect();
    let lag = IdentifyOptions { velocity_lag_ms: ballbar_diagnose::velocity_lag_ms_of(&params) };
    let id = ballbar_diagnose::identify_machine(&pairs, lag).map_err(input)?;
    let options = IdentifiedTuneOptions { params, ..IdentifiedTuneOptions::default() };
    let t = ballbar_diagnose::tune_identified(&id, &pairs, &options).map_err(input)?;
    writeln!(out)?;
    writeln!(out, "2. Identified and tuned (`ballbar tune FILE…`):")?;
    out.write_all(crate::tune_files::text(&files, &t, "the machine's own").as_bytes())?;
    writeln!(out)?;
    let after_files = tested(&apply_change(&truth, &t.change), &dir, "2-tuned", 21, overwrite)?;
    let after = read(&after_files)?;
    writeln!(out, "3. The change applied to the machine and tested again:")?;
    for ((p, a), f) in t.predictions.iter().zip(&after).zip(&after_files) {
        writeln!(
            out,
            "   {} mm/min: circularity {:.2} → {:.2} µm (predicted {:.2} µm)  {}",
            p.feed_mm_per_min,
            p.measured_circularity_um,
            a.circularity_um(),
            p.predicted_circularity_um,
            f.display()
        )?;
    }
    let plot = dir.join("prediction.svg");
    crate::tune_files::write_prediction_plot(&measured[0], &t, &plot, (&config, &tol), overwrite)?;
    // The drive assumed, so that `tune FILE… --drive` repeats step 2.
    let drive = dir.join("drive.json");
    let text = serde_json::to_string_pretty(&serde_json::json!({ "params": options.params }))
        .map_err(input)?;
    write_new(&drive, &format!("{text}\n"), overwrite)?;
    writeln!(out)?;
    writeln!(
        out,
        "The tests (.b5r), the drive assumed and the measured and predicted traces are in {}/; try `ballbar tune {} --drive {}`.",
        dir.display(),
        files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(" "),
        drive.display()
    )?;
    Ok(())
}
