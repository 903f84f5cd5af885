//! `ballbar batch FILES...|DIR`: many tests in parallel (rayon), a progress
//! bar on a terminal (indicatif), one summary row per test. A bad file is
//! reported and skipped; the summary of the good ones is still written; the
//! exit code is 2 if any file could not be read, else 1 if any could not be
//! analysed.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use rayon::prelude::*;

use crate::analyse::{Analysed, analyse_file, tolerances};
use crate::files::{Overwrite, write_new};
use crate::{AnalysisOpts, Failure, input, one_line, overwrite};

/// The files to analyse: the given files, and the test files in each
/// given folder (`.b5r`, `.csv`, `.json`, sorted by name).
fn expand(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, Failure> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| input(anyhow!("{}: {e}", p.display())))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && ballbar_data::Format::from_extension(f).is_some())
                .collect();
            found.sort();
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    if out.is_empty() {
        return Err(input(anyhow!("no test files given or found")));
    }
    Ok(out)
}

const HEADER: [&str; 9] = [
    "file",
    "machine",
    "date",
    "plane",
    "circular_deviation_ccw_um",
    "circular_deviation_cw_um",
    "bidirectional_circular_deviation_um",
    "findings_over_threshold",
    "top_findings",
];

fn row(a: &Analysed) -> Vec<String> {
    let g = |d| {
        a.analysis
            .iso230_4
            .run(d)
            .map(|r| format!("{:.3}", r.circular_deviation_um))
            .unwrap_or_default()
    };
    let top: Vec<String> = a
        .diagnosis
        .exceeding()
        .take(3)
        .map(|f| format!("{} {:.2} {}", f.title, f.magnitude, f.threshold_unit))
        .collect();
    vec![
        a.file.display().to_string(),
        a.test.machine.clone(),
        a.test.date_started.map(|d| d.to_string()).unwrap_or_default(),
        a.test.plane.test_plane.as_str().to_string(),
        g(ballbar_data::Direction::Ccw),
        g(ballbar_data::Direction::Cw),
        a.analysis
            .iso230_4
            .bidirectional
            .as_ref()
            .map(|b| format!("{:.3}", b.bidirectional_circular_deviation_um))
            .unwrap_or_default(),
        a.diagnosis.exceeding().count().to_string(),
        top.join("; "),
    ]
}

pub(crate) fn run(
    inputs: &[PathBuf],
    output: Option<&Path>,
    jobs: Option<usize>,
    opts: &AnalysisOpts,
    out: &mut impl Write,
) -> Result<(), Failure> {
    let files = expand(inputs)?;
    let tol = tolerances(opts.tolerances.as_deref())?;
    let overwrite = overwrite(opts.force);
    let csv = &opts.csv;
    if let Some(o) = output.filter(|o| overwrite == Overwrite::Refuse && o.exists()) {
        return Err(input(anyhow!(
            "{}: the file exists (give --force to replace it)",
            o.display()
        )));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .map_err(|e| input(anyhow!("--jobs: {e}")))?;
    let bar = if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(files.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let results: Vec<Result<Analysed, Failure>> = pool.install(|| {
        files
            .par_iter()
            .map(|f| {
                let r = analyse_file(f, csv, &tol);
                bar.inc(1);
                r
            })
            .collect()
    });
    bar.finish_and_clear();
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut worst = 0u8;
    w.write_record(HEADER).map_err(input)?;
    for r in &results {
        match r {
            Ok(a) => w.write_record(row(a)).map_err(input)?,
            Err(Failure::Input(e)) => {
                eprintln!("error: {}", one_line(e));
                worst = 2;
            }
            Err(Failure::Analysis(e)) => {
                eprintln!("error: {}", one_line(e));
                worst = worst.max(1);
            }
            Err(Failure::BrokenPipe) => {}
        }
    }
    let text =
        String::from_utf8(w.into_inner().map_err(|e| input(anyhow!("{e}")))?).map_err(input)?;
    match output {
        Some(o) => write_new(o, &text, overwrite)?,
        None => out.write_all(text.as_bytes())?,
    }
    let failed = results.iter().filter(|r| r.is_err()).count();
    match worst {
        0 => Ok(()),
        2 => Err(input(anyhow!("{failed} of {} files failed (see above)", files.len()))),
        _ => {
            Err(Failure::Analysis(anyhow!("{failed} of {} files failed (see above)", files.len())))
        }
    }
}
