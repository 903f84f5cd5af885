//! The `ballbar` command: glue between the libraries, files and the terminal.
//!
//! Exit codes: 0 success, 1 an analysis that cannot be done, 2 bad input or
//! usage, 3 a report of a test that identifies none of the machine's error
//! terms (its ISO 230-4 values only). Errors are one line on stderr: `error: FILE: what (where)`.
//! Output to a closed pipe ends quietly with 0.

mod analyse;
mod analyse_feeds;
mod args;
mod batch;
mod compare;
mod dataset;
mod dataset_columns;
mod dataset_out;
mod dataset_round;
mod demo;
mod demo_loop;
mod demo_volumetric;
mod drive;
mod export;
mod files;
mod finite;
mod history;
mod history_plot;
mod history_text;
mod identify;
mod identify_trace;
mod info;
mod ordered;
mod output;
mod panics;
mod plot;
mod plot_cmd;
mod plot_data;
mod program;
mod report;
mod report_text;
mod report_volumetric;
mod simulate;
mod text;
mod tune;
mod tune_files;
mod volumetric;

use std::process::ExitCode;

use clap::Parser;

pub(crate) use crate::args::{AnalysisOpts, CsvArgs, PlotKind, ReportFormat};
use crate::args::{Cli, Command, DriveCommand, ExportFormat};

use crate::output::Out;

/// mimalloc, not the system allocator: a test's read and analysis make and
/// drop thousands of short-lived vectors, which mimalloc's per-thread free
/// lists serve in fewer instructions than glibc's bins and their
/// consolidation. Its v2 line (the `v2` feature): freed pages go back to
/// the system after 10 ms, not v3's second, so a large test's peak is what
/// it holds, not what it held in the last second.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

pub(crate) fn overwrite(force: bool) -> files::Overwrite {
    if force { files::Overwrite::Allow } else { files::Overwrite::Refuse }
}

/// Why a command failed, which decides the exit code.
#[derive(Debug)]
pub(crate) enum Failure {
    /// Bad input or usage: exit 2.
    Input(anyhow::Error),
    /// The analysis cannot be done: exit 1.
    Analysis(anyhow::Error),
    /// The report is given, but the test identifies none of the machine's
    /// error terms (ISO 230-4 values only): exit 3.
    Partial(anyhow::Error),
    /// Standard output was closed: exit 0 quietly.
    BrokenPipe,
}

impl From<std::io::Error> for Failure {
    fn from(e: std::io::Error) -> Failure {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            Failure::BrokenPipe
        } else {
            Failure::Input(e.into())
        }
    }
}

pub(crate) fn input<E: Into<anyhow::Error>>(e: E) -> Failure {
    Failure::Input(e.into())
}

pub(crate) use files::read_test;

pub(crate) fn one_line(e: &anyhow::Error) -> String {
    // Context chains are joined so that the message stays on one line.
    // Messages quote file content (a bad value, a name): escaped, so that
    // it cannot drive the terminal.
    let text = format!("{e:#}");
    let line = text.lines().map(str::trim).collect::<Vec<_>>().join(" ");
    text::printable(&line).into_owned()
}

/// Runs one subcommand.
fn run(command: Command, out: &mut Out) -> Result<(), Failure> {
    match command {
        Command::Demo { out: dir, force, closed_loop: true, .. } => {
            demo_loop::run(dir.as_deref(), overwrite(force), out)
        }
        Command::Demo { out: dir, force, volumetric: false, .. } => {
            demo::run(dir.as_deref(), overwrite(force), out)
        }
        Command::Demo { out: dir, force, volumetric: true, .. } => {
            demo_volumetric::run(dir.as_deref(), overwrite(force), out)
        }
        Command::Info(a) => info::run(&a.file, a.format, &a.csv, out),
        Command::Analyse(a) => {
            analyse::run(&a.files, a.format, a.plot.as_deref(), a.traces, a.feeds, &a.opts, out)
        }
        Command::Plot(a) => {
            plot_cmd::run(&a.file, &a.output, a.kind, a.model, a.scale, a.raw, &a.opts)
        }
        Command::Report(a) => report::run(&a.files, &a.output, &a.opts),
        Command::Tune(a) if a.files.is_empty() => tune::run(a.drive.as_deref(), a.format, out),
        Command::Tune(a) => tune_files::run(
            &tune_files::TuneFiles {
                files: &a.files,
                drive: a.drive.as_deref(),
                velocity_lag_ms: a.velocity_lag_ms,
                max_overshoot_percent: a.max_overshoot_percent,
                plot: a.plot.as_deref(),
                format: a.format,
                opts: &a.opts,
            },
            out,
        ),
        Command::Batch(a) => {
            batch::run(&a.inputs, a.output.as_deref(), a.jobs.map(usize::from), &a.opts, out)
        }
        Command::History(a) => history::run(
            history::HistoryRequest {
                inputs: &a.inputs,
                select: a.select()?,
                format: if a.json { ReportFormat::Json } else { a.format },
                plot: a.plot.as_deref(),
                jobs: a.jobs.map(usize::from),
                opts: &a.opts,
            },
            out,
        ),
        Command::Compare(a) => {
            compare::run(&a.before, &a.after, a.format, a.plot.as_deref(), &a.opts, out)
        }
        Command::Simulate(a) if a.list => simulate::list(out),
        Command::Simulate(a) => match (a.scenario.as_deref(), a.output.as_deref()) {
            (Some(name), Some(o)) => {
                let program = a.program.as_deref().map(|path| simulate::FromProgram {
                    path,
                    dialect: a.dialect.dialect(),
                    overshoot_deg: a.overshoot.unwrap_or(0.0),
                });
                let to = a.to.map(ExportFormat::format);
                let drive = a
                    .drive
                    .as_deref()
                    .map(|path| simulate::Drive { path, axis: a.drive_axis.as_deref() });
                simulate::run(name, a.seed, program, drive, o, to, overwrite(a.force))
            }
            _ => Err(input(anyhow::anyhow!("--scenario and -o are required"))),
        },
        Command::Program(a) => program::run(&a, out),
        Command::Drive { command: DriveCommand::Params { xi, format } } => {
            drive::params(xi, format, out)
        }
        Command::Drive { command: DriveCommand::Reversal { kp, kd, format, plot, force } } => {
            drive::reversal(kp, kd, format, plot.as_deref(), overwrite(force), out)
        }
        Command::Volumetric(a) => {
            volumetric::run(&a.files, a.format, a.plot.as_deref(), &a.opts, out)
        }
        Command::Identify(a) => {
            let drive = identify::DriveArgs {
                base: a.drive.as_deref(),
                out: a.drive_out.as_deref(),
                axis: a.drive_axis.as_deref(),
            };
            identify::run(&a.files, a.velocity_lag_ms, &drive, a.format, &a.opts, out)
        }
        Command::Export(a) => export::run(
            &a.file,
            a.to.map(ExportFormat::format),
            &a.output,
            overwrite(a.force),
            &a.csv,
        ),
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind as K;
            if matches!(e.kind(), K::DisplayHelp | K::DisplayVersion) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            let rendered = e.render().to_string();
            // One line: the message up to clap's blank line before the usage.
            let first: Vec<&str> =
                rendered.lines().take_while(|l| !l.trim().is_empty()).map(str::trim).collect();
            eprintln!("{}", first.join(" "));
            return ExitCode::from(2);
        }
    };
    files::set_input_limit_mib(cli.max_input_mib);
    panics::install_hook();
    let mut out = Out::stdout();
    let command = std::panic::AssertUnwindSafe(|| run(cli.command, &mut out));
    let result = std::panic::catch_unwind(command).unwrap_or_else(|p| {
        Err(Failure::Analysis(anyhow::anyhow!(
            "internal error (please report it): {}",
            panics::message(&p)
        )))
    });
    match result.and_then(|()| out.flush().map_err(Failure::from)) {
        Ok(()) | Err(Failure::BrokenPipe) => ExitCode::SUCCESS,
        Err(Failure::Input(e)) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::from(2)
        }
        Err(Failure::Analysis(e)) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::from(1)
        }
        Err(Failure::Partial(e)) => {
            eprintln!("error: {}", one_line(&e));
            ExitCode::from(3)
        }
    }
}
