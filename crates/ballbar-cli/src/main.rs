//! The `ballbar` command: glue between the libraries, files and the terminal.
//!
//! Exit codes: 0 success, 1 an analysis that cannot be done, 2 bad input or
//! usage. Errors are one line on stderr: `error: FILE: what (where)`.
//! Output to a closed pipe ends quietly with 0.

mod info;
mod output;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};

use crate::output::Out;

/// Ballbar (telescoping circular test) analysis for CNC machine tools.
#[derive(Debug, Parser)]
#[command(name = "ballbar", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print a test file's metadata and per-run sample counts.
    Info(InfoArgs),
}

/// Output format of a report.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum ReportFormat {
    /// Readable text for a terminal.
    Text,
    /// JSON for scripts.
    Json,
}

/// Defaults for CSV files that do not carry the test geometry.
#[derive(Clone, Debug, Args)]
pub(crate) struct CsvArgs {
    /// Test radius in mm, for CSV files without a `# test_radius_mm` line.
    #[arg(long, value_name = "MM")]
    radius_mm: Option<f64>,
    /// Programmed feed in mm/min, for CSV files without a
    /// `# programmed_feed_mm_per_min` line.
    #[arg(long, value_name = "MM_PER_MIN")]
    feed_mm_per_min: Option<f64>,
}

impl CsvArgs {
    pub(crate) fn options(&self) -> ballbar_data::csv::CsvOptions {
        ballbar_data::csv::CsvOptions {
            test_radius_mm: self.radius_mm,
            programmed_feed_mm_per_min: self.feed_mm_per_min,
        }
    }
}

#[derive(Debug, Args)]
struct InfoArgs {
    /// Test file: Renishaw .b5r, CSV (see docs/formats.md) or JSON.
    file: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value_t = ReportFormat::Text)]
    format: ReportFormat,
    #[command(flatten)]
    csv: CsvArgs,
}

/// Why a command failed, which decides the exit code.
#[derive(Debug)]
pub(crate) enum Failure {
    /// Bad input or usage: exit 2.
    Input(anyhow::Error),
    /// The analysis cannot be done: exit 1.
    #[allow(dead_code)]
    Analysis(anyhow::Error),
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

/// Reads a test file of any supported format.
pub(crate) fn read_test(
    path: &std::path::Path,
    csv: &CsvArgs,
) -> Result<ballbar_data::Test, Failure> {
    ballbar_data::read_path(path, &csv.options()).map_err(input)
}

fn one_line(e: &anyhow::Error) -> String {
    // Context chains are joined so that the message stays on one line.
    let text = format!("{e:#}");
    text.lines().map(str::trim).collect::<Vec<_>>().join(" ")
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
    let mut out = Out::stdout();
    let result = match cli.command {
        Command::Info(a) => info::run(&a.file, a.format, &a.csv, &mut out),
    };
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
    }
}
