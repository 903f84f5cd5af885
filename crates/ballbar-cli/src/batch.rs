//! `ballbar batch FILES...|DIR`: many tests in parallel, a progress bar on
//! a terminal (indicatif), one row of the dataset (`dataset.rs`) per test,
//! as CSV or JSON lines. A bad file is reported and skipped, even one that
//! makes the analysis panic; the rows of the good ones are still written;
//! the exit code is 2 if any file could not be read, else 1 if any could
//! not be analysed.
//!
//! The rows are ordered by machine, plane and date: a first pass reads
//! each file for its key alone (of a `.b5r` only the first 16 KiB, where
//! Renishaw's files hold it, `b5r::key_from_head`; the whole file where
//! they do not). The second analyses them in parallel and
//! writes each row as soon as it and all before it are done, with a
//! bounded number waiting (`ordered.rs`): memory does not grow with the
//! number of files, and a summary file is written beside its name and
//! renamed into place at the end.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use std::cell::RefCell;

use anyhow::anyhow;
use ballbar_data::Test;
use ballbar_diagnose::Tolerances;
use ballbar_fit::{Analysis, AnalysisConfig, AnalysisPlan, FitError};

use crate::analyse::{analysed_from, config_of, tolerances_of};
use crate::dataset::{self, Cell};
use crate::dataset_out::{TableFormat, TableWriter};
use crate::files::{NewFile, check_output, is_std, remember_input};
use crate::{AnalysisOpts, Failure, input, one_line, ordered, overwrite};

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

/// What orders the rows: machine, plane, date started (a test without a
/// date first), then the file's name.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Order {
    machine: String,
    plane: &'static str,
    date: Option<ballbar_data::DateTime>,
    file: PathBuf,
}

/// Which tests to take: every one, or those of one machine, one plane and
/// a period (dates started, both ends included; a test without a date is
/// outside every period). A file whose key cannot be read is always taken,
/// so that it is reported.
#[derive(Clone, Debug, Default)]
pub(crate) struct Select {
    pub machine: Option<String>,
    pub plane: Option<ballbar_data::TestPlane>,
    pub since: Option<ballbar_data::Date>,
    pub until: Option<ballbar_data::Date>,
}

impl Select {
    fn keeps(&self, o: &Order) -> bool {
        if o.plane.is_empty() {
            return true;
        }
        let date = o.date.map(|d| d.date);
        self.machine.as_ref().is_none_or(|m| *m == o.machine)
            && self.plane.is_none_or(|p| p.as_str() == o.plane)
            && self.since.is_none_or(|s| date.is_some_and(|d| d >= s))
            && self.until.is_none_or(|u| date.is_some_and(|d| d <= u))
    }
}

/// The order of a file, from its key (one whose key cannot be read sorts
/// by its name alone, first, and is reported when its row is made).
/// Standard input can be read only once: it is left to the second pass,
/// and sorts as a file that cannot be read.
fn order_of(f: &Path, csv: &crate::CsvArgs) -> Order {
    let unknown = || Order { machine: String::new(), plane: "", date: None, file: f.to_path_buf() };
    if is_std(f) {
        return unknown();
    }
    // Of a .b5r only the head that holds the key is read and parsed; the
    // whole file where the head does not hold it.
    let read = || match ballbar_data::Format::from_extension(f) {
        Some(ballbar_data::Format::B5r) => {
            let head = crate::files::read_head(f, ballbar_data::b5r::KEY_HEAD_BYTES);
            match head.ok().and_then(|h| ballbar_data::b5r::key_from_head(&h)) {
                Some(key) => Ok(key),
                None => crate::files::read_input(f)
                    .and_then(|bytes| ballbar_data::b5r::key_from_slice(&bytes).map_err(input)),
            }
        }
        _ => crate::read_test(f, csv).map(|t| ballbar_data::b5r::Key::of(&t)),
    };
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(read));
    match caught {
        Ok(Ok(k)) => Order {
            machine: k.machine,
            plane: k.test_plane.as_str(),
            date: k.date_started,
            file: f.to_path_buf(),
        },
        _ => unknown(),
    }
}

/// One file's row, or why it has none: ours and the vendor's for a test
/// with readings, the vendor's alone for a results-only file. A panic in
/// the analysis of one file is caught and reported as that file's failure.
fn row_of(
    f: &Path,
    csv: &crate::CsvArgs,
    config: &AnalysisConfig,
    tol: &Tolerances,
) -> Result<Vec<Cell>, Failure> {
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let test = crate::read_test(f, csv)?;
        if test.is_results_only() {
            return Ok(dataset::row(f, &test, None));
        }
        let analysis = planned_analysis(&test, config);
        analysed_from(f, test, analysis, tol, None).map(|a| dataset::row(f, &a.test, Some(&a)))
    }));
    caught.unwrap_or_else(|p| {
        Err(Failure::Analysis(anyhow!(
            "{}: internal error (please report it): {}",
            f.display(),
            crate::panics::message(&p)
        )))
    })
}

/// The analysis of a test by the plan of the last geometry analysed on
/// this thread, made anew for a test of another or for another
/// configuration (the plan outlives a batch on the command's own thread):
/// a batch from one machine shares its geometry, whose columns and their
/// factor are then made once. (A plan's analysis is the analysis, bit for
/// bit, and so are its errors: the plan is made as `analyse` makes it.)
fn planned_analysis(test: &Test, config: &AnalysisConfig) -> Result<Analysis, FitError> {
    thread_local! {
        static PLAN: RefCell<Option<AnalysisPlan>> = const { RefCell::new(None) };
    }
    PLAN.with_borrow_mut(|plan| {
        if let Some(p) = plan.as_ref().filter(|p| p.config() == config) {
            match p.analyse(test) {
                Err(FitError::PlanMismatch) => {}
                done => return done,
            }
        }
        let p = plan.insert(AnalysisPlan::new(test, config)?);
        p.analyse(test)
    })
}

/// The test files of the inputs (each folder's, sorted by name), each
/// remembered as an input that no output may replace.
pub(crate) fn input_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, Failure> {
    let files = expand(inputs)?;
    for f in &files {
        remember_input(f);
    }
    Ok(files)
}

/// How many files failed, and the worst failure's exit code.
#[derive(Debug, Default)]
pub(crate) struct Failed {
    count: usize,
    worst: u8,
    of: usize,
}

impl Failed {
    /// The batch's result: `Ok` when no file failed.
    pub(crate) fn result(&self) -> Result<(), Failure> {
        let msg = || anyhow!("{} of {} files failed (see above)", self.count, self.of);
        match self.worst {
            0 => Ok(()),
            2 => Err(input(msg())),
            _ => Err(Failure::Analysis(msg())),
        }
    }
}

/// The rows of the files, in the dataset's order (machine, plane, date,
/// file), each given to `take` as soon as it and every row before it are
/// made; a file without a row is reported on stderr and counted.
pub(crate) fn rows_in_order(
    files: &[PathBuf],
    jobs: Option<usize>,
    opts: &AnalysisOpts,
    tol: &Tolerances,
    select: &Select,
    mut take: impl FnMut(Vec<Cell>) -> Result<(), Failure>,
) -> Result<Failed, Failure> {
    let csv = &opts.csv;
    let config = config_of(opts)?;
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    // A first pass reads each file for its place in the order; only the
    // keys are kept, so memory stays bounded by the reorder window.
    let window = (WINDOW_PER_JOB * jobs).max(MIN_WINDOW);
    let mut order = Vec::with_capacity(files.len());
    ordered::for_each_ordered(
        files,
        jobs,
        window,
        |f| order_of(f, csv),
        |_, o| {
            if select.keeps(&o) {
                order.push(o);
            }
            Ok::<(), Failure>(())
        },
    )?;
    order.sort();
    let files: Vec<PathBuf> = order.into_iter().map(|o| o.file).collect();
    let bar = if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(files.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut failed = Failed { of: files.len(), ..Failed::default() };
    ordered::for_each_ordered(
        &files,
        jobs,
        window,
        |f| {
            let r = row_of(f, csv, &config, tol);
            bar.inc(1);
            r
        },
        |_, r| match r {
            Ok(cells) => take(cells),
            Err(e) => {
                let (Failure::Input(m) | Failure::Analysis(m)) = &e else { return Ok(()) };
                bar.suspend(|| eprintln!("error: {}", one_line(m)));
                failed.count += 1;
                failed.worst = failed.worst.max(if matches!(e, Failure::Input(_)) { 2 } else { 1 });
                Ok(())
            }
        },
    )?;
    bar.finish_and_clear();
    Ok(failed)
}

/// Rows made ahead of the next to write, per job, and at least.
const WINDOW_PER_JOB: usize = 8;
const MIN_WINDOW: usize = 64;

pub(crate) fn run(
    inputs: &[PathBuf],
    output: Option<&Path>,
    jobs: Option<usize>,
    opts: &AnalysisOpts,
    out: &mut impl Write,
) -> Result<(), Failure> {
    let files = input_files(inputs)?;
    let tol = tolerances_of(opts)?;
    let overwrite = overwrite(opts.force);
    let output = output.filter(|o| !is_std(o));
    let format = output.map(TableFormat::of).transpose()?.unwrap_or(TableFormat::Csv);
    if let Some(o) = output {
        check_output(o, overwrite)?;
    }
    // Rows go out as they are made, in order: to standard output, or to
    // the summary's temporary file, put in place at the end.
    let mut file = output.map(|o| NewFile::create(o, overwrite)).transpose()?;
    let sink: &mut dyn Write = match file.as_mut() {
        Some(f) => f,
        None => out,
    };
    let mut w = TableWriter::new(format, sink)?;
    let failed = rows_in_order(&files, jobs, opts, &tol, &Select::default(), |cells| {
        w.write(&cells)?;
        w.flush()
    })?;
    drop(w);
    if let Some(f) = file {
        f.commit()?;
    }
    failed.result()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plan_kept_on_the_thread_serves_only_its_configuration() {
        // The same geometry under another configuration: the plan kept
        // from the first is not used for the second, whose analysis is
        // `analyse`'s under its own configuration.
        let s = ballbar_sim::scenario("squareness").unwrap();
        let test = ballbar_sim::simulate(&s.machine, &s.test).unwrap();
        let first = AnalysisConfig::default();
        let other = AnalysisConfig {
            exclude: vec![ballbar_fit::Term::Squareness],
            ..AnalysisConfig::default()
        };
        assert_eq!(
            planned_analysis(&test, &first).unwrap(),
            ballbar_fit::analyse(&test, &first).unwrap()
        );
        let got = planned_analysis(&test, &other).unwrap();
        assert_eq!(got, ballbar_fit::analyse(&test, &other).unwrap());
        assert_ne!(got, ballbar_fit::analyse(&test, &first).unwrap());
    }
}
