//! The command line: every subcommand's arguments (clap), with each
//! option's unit and bounds in its help.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

use crate::{Failure, batch, input, program, text};

/// What `ballbar --help` ends with: the commands a first user types.
pub(crate) const EXAMPLES: &str = "Examples:
  ballbar analyse \"my test.b5r\"                      ISO 230-4, the fitted errors, the findings
  ballbar analyse \"my test.b5r\" --circular-tolerance-um 10   with a pass/fail verdict
  ballbar plot \"my test.b5r\" -o test.png --model     the polar plot, about the fitted circle
  ballbar report a.b5r b.b5r -o report.html          one HTML page for both tests
  ballbar compare before.b5r after.b5r               what a remedy changed
  ballbar volumetric xy.b5r zx.b5r yz.b5r            three planes of one machine combined
  ballbar identify f1000.b5r f2000.b5r f3000.b5r     each axis's Kv from tests at several feeds
  ballbar tune f1000.b5r f2000.b5r                   that drive tuned, the circularity after predicted
  ballbar batch tests/ -o summary.csv                one row per test
  ballbar history tests/ --plot history.svg          each machine's values over time
  ballbar demo                                       the paper's whole loop, simulated
  ballbar demo --loop                                the loop closed on a machine that is not the paper's
  ballbar program --plane XY --radius 100 --feed 1000 --arc 360 --dialect fanuc -o o8000.nc

Exit codes:
  0  done (a failed acceptance check is a result, not an error)
  1  the analysis cannot be done (too few samples, a fit that does not converge)
  2  bad input or usage (one line on stderr: error: FILE: what (where))
  3  the test identifies none of the machine's error terms: ISO 230-4 values only

Every command and JSON member: docs/cli.md";

/// Ballbar (telescoping circular test) analysis for CNC machine tools.
#[derive(Debug, Parser)]
#[command(name = "ballbar", version, about, long_about = None, after_help = EXAMPLES)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
    /// The largest input file read, MiB (test, tolerances and drive files;
    /// default 256).
    #[arg(long, global = true, value_name = "MIB", default_value_t = 256,
          value_parser = clap::value_parser!(u64).range(1..=65_536))]
    pub(crate) max_input_mib: u64,
}

#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Run the paper's whole loop on its simulated machine: analyse, find
    /// causes and remedies, tune by simulation, apply the remedies, re-test.
    Demo {
        /// Folder for the plots and simulated tests (default: ballbar-demo,
        /// or ballbar-demo-2, … if that exists).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Replace files that exist in the folder.
        #[arg(long)]
        force: bool,
        /// The three-plane loop instead: part programs, simulated XY, ZX
        /// and YZ tests of one three-axis machine, their volumetric analysis.
        #[arg(long)]
        volumetric: bool,
        /// The loop closed on a machine that is not the paper's: tests at
        /// two feeds, the drive identified and tuned (`tune FILE…`), the
        /// change applied and the machine tested again.
        #[arg(long = "loop", conflicts_with = "volumetric")]
        closed_loop: bool,
    },
    /// Print a test file's metadata and per-run sample counts.
    Info(InfoArgs),
    /// ISO 230-4 evaluation, fitted error terms and ranked findings with
    /// causes and remedies (also `analyze`).
    #[command(visible_alias = "analyze")]
    Analyse(AnalyseArgs),
    /// The polar plot of a test (or deviation against angle).
    Plot(PlotArgs),
    /// One self-contained HTML report of one or more tests: verdict, plot,
    /// ISO 230-4, findings with causes and remedies, the vendor's values.
    Report(ReportArgs),
    /// Search the position controller's (Kp, Kd) for the smallest simulated
    /// reversal spike within overshoot and oscillation limits; with test
    /// files, tune the drive identified from them and predict the
    /// circularity after the change (docs/identification.md).
    Tune(TuneArgs),
    /// Analyse many tests in parallel and write one summary row per test.
    Batch(BatchArgs),
    /// What changed between two tests, with an overlay plot.
    Compare(CompareArgs),
    /// Per machine and plane, each key value over time: its trend per
    /// month, step changes (repairs) and flags against the thresholds.
    History(HistoryArgs),
    /// Simulate a circular test from a named scenario and write it.
    Simulate(SimulateArgs),
    /// Write the part program of a ballbar test (CCW then CW) for a control.
    Program(program::ProgramArgs),
    /// The paper's feed drive: derived parameters, movement cycle.
    Drive {
        #[command(subcommand)]
        command: DriveCommand,
    },
    /// Convert a test file to another format.
    Export(ExportArgs),
    /// Two or three plane tests of one machine combined: each axis over the
    /// planes that see it, the three squarenesses, the servo lags, one
    /// sphere.
    Volumetric(VolumetricArgs),
    /// Each axis's feed drive: from each test, the simulator's drive fitted
    /// to the trace around the reversals (Kv, static friction, lost
    /// motion); from tests at two or more feeds, also Kv from the radius
    /// reduction against the feed and the servo mismatch
    /// (docs/identification.md).
    Identify(IdentifyArgs),
}

#[derive(Debug, Args)]
pub(crate) struct TuneArgs {
    /// Tests of one machine, plane and radius, at two or more feeds or
    /// (each from its trace near the reversals) at one: tune the drive
    /// identified from them (without: the (Kp, Kd) search).
    pub(crate) files: Vec<PathBuf>,
    /// JSON with any of the tuning options (docs/cli.md): `params` (the
    /// drive, as `ballbar drive params` names them), `friction`,
    /// `current`, `kp_grid`, `kd_grid`, `max_overshoot_percent`,
    /// `max_crossings`, `radius_mm`, `feed_mm_per_min`. Default: the
    /// paper's Table 1 drive and X-axis friction. Unknown keys are
    /// refused; every value has physical bounds (docs/drive-model.md).
    /// With FILEs, its `params` are the motor, screw, velocity loop and
    /// controller period assumed.
    #[arg(long, value_name = "FILE")]
    pub(crate) drive: Option<PathBuf>,
    /// With FILEs: τₑ, ms, the velocity loop's time constant plus half the
    /// controller's period, 0 to 1000 (default: the --drive's τ + T/2).
    #[arg(long, value_name = "MS", requires = "files")]
    pub(crate) velocity_lag_ms: Option<f64>,
    /// With FILEs: the largest overshoot of a frictionless step the raised
    /// Kv may give, %, 0 to 100.
    #[arg(long, value_name = "PERCENT", default_value_t = 5.0, requires = "files")]
    pub(crate) max_overshoot_percent: f64,
    /// With FILEs: the first test's measured and predicted traces, .svg or
    /// .png.
    #[arg(short = 'o', long = "output", value_name = "OUT.svg|OUT.png", requires = "files")]
    pub(crate) plot: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = ReportFormat::Text)]
    pub(crate) format: ReportFormat,
    #[command(flatten)]
    pub(crate) opts: AnalysisOpts,
}

#[derive(Debug, Args)]
pub(crate) struct IdentifyArgs {
    /// One test (its drive fitted to the trace around its reversals), or
    /// tests of one machine, plane and radius at two or more feeds (also
    /// Kv from the feed slope).
    #[arg(required = true)]
    pub(crate) files: Vec<PathBuf>,
    /// τₑ, ms: the velocity loop's time constant plus half the position
    /// controller's period, 0 to 1000 (default: the --drive's, else 0, a
    /// velocity loop much faster than the position loop).
    #[arg(long, value_name = "MS")]
    pub(crate) velocity_lag_ms: Option<f64>,
    /// The machine's drive as `tune --drive` reads it (default: the paper's
    /// Table 1): the base of --drive-out, and its τ + T/2 the default τₑ.
    #[arg(long, value_name = "FILE")]
    pub(crate) drive: Option<PathBuf>,
    /// Write the --drive with its current Kp set to the identified Kv of
    /// --drive-axis and its static friction to the identified one, for
    /// `tune --drive`.
    #[arg(long, value_name = "OUT.json", requires = "drive_axis")]
    pub(crate) drive_out: Option<PathBuf>,
    /// The axis (its name in the tests, e.g. X) whose Kv --drive-out takes.
    #[arg(long, value_name = "NAME", requires = "drive_out")]
    pub(crate) drive_axis: Option<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = ReportFormat::Text)]
    pub(crate) format: ReportFormat,
    #[command(flatten)]
    pub(crate) opts: AnalysisOpts,
}

#[derive(Debug, Args)]
pub(crate) struct VolumetricArgs {
    /// Two or three tests of one machine, each of another plane (XY, ZX, YZ).
    #[arg(required = true)]
    pub(crate) files: Vec<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = ReportFormat::Text)]
    pub(crate) format: ReportFormat,
    /// Also write the planes' polar plots side by side: .svg or .png.
    #[arg(long, value_name = "OUT.svg|OUT.png")]
    pub(crate) plot: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) opts: AnalysisOpts,
}

#[derive(Debug, Subcommand)]
pub(crate) enum DriveCommand {
    /// The derived quantities of the paper's eqs. (2)–(22).
    Params {
        /// Damping ratio ξ for the position gain Kp (eq. 22), 0.01 to 100.
        #[arg(long, default_value_t = 0.707)]
        xi: f64,
        /// Output format.
        #[arg(long, value_enum, default_value_t = ReportFormat::Text)]
        format: ReportFormat,
    },
    /// The paper's movement cycle (Fig. 9/10) without friction: reversal lag,
    /// following error, and the overshoot of a 0.1 mm step.
    Reversal {
        /// Position gain Kp, DAC codes per count, 0 to 10⁶ (default: Kp for
        /// ξ = 0.707).
        #[arg(long)]
        kp: Option<f64>,
        /// Derivative gain Kd, DAC codes·s per count (eq. 23), 0 to 10⁴.
        #[arg(long, default_value_t = 0.0)]
        kd: f64,
        /// Output format.
        #[arg(long, value_enum, default_value_t = ReportFormat::Text)]
        format: ReportFormat,
        /// Write the reference and slide position against time as SVG.
        #[arg(long, value_name = "OUT.svg")]
        plot: Option<PathBuf>,
        /// Replace the plot file if it exists.
        #[arg(long)]
        force: bool,
    },
}

#[derive(Debug, Args)]
pub(crate) struct SimulateArgs {
    /// List the scenarios and exit.
    #[arg(long, conflicts_with_all = ["scenario", "output"])]
    pub(crate) list: bool,
    /// Scenario name (see --list).
    #[arg(long, required_unless_present = "list")]
    pub(crate) scenario: Option<String>,
    /// Seed of the measurement noise (default: the scenario's).
    #[arg(long)]
    pub(crate) seed: Option<u64>,
    /// Run this part program's test (plane, radius, feed, angles, runs)
    /// on the scenario's machine instead of the scenario's test.
    #[arg(long, value_name = "FILE", requires = "overshoot")]
    pub(crate) program: Option<PathBuf>,
    /// The program's dialect.
    #[arg(long, value_enum, default_value_t = program::DialectArg::Iso, requires = "program")]
    pub(crate) dialect: program::DialectArg,
    /// The overshoot the ballbar software is set to for the program, each
    /// side, degrees (the program's arcs do not say where the data arc
    /// begins).
    #[arg(long, value_name = "DEG", requires = "program")]
    pub(crate) overshoot: Option<f64>,
    /// Drive both servo axes of the scenario's machine (or only
    /// `--drive-axis`) by this drive file: its `params`, `current`
    /// controller and `friction`, as `tune --drive` reads it and
    /// `identify --drive-out` writes it.
    #[arg(long, value_name = "FILE")]
    pub(crate) drive: Option<PathBuf>,
    /// The axis (X, Y or Z, of the test's plane) the `--drive` file drives.
    #[arg(long, value_name = "NAME", requires = "drive")]
    pub(crate) drive_axis: Option<String>,
    /// Output file: .b5r, .csv or .json, or - for standard output (with --to).
    #[arg(short = 'o', long = "output", value_name = "OUT", required_unless_present = "list")]
    pub(crate) output: Option<PathBuf>,
    /// Output format (default: the output's extension, which it must agree with).
    #[arg(long, value_enum)]
    pub(crate) to: Option<ExportFormat>,
    /// Replace the output file if it exists.
    #[arg(long)]
    pub(crate) force: bool,
}

/// Output formats of `export` and `simulate`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum ExportFormat {
    /// Renishaw .b5r.
    B5r,
    /// CSV (docs/formats.md).
    Csv,
    /// JSON.
    Json,
}

impl ExportFormat {
    pub(crate) fn format(self) -> ballbar_data::Format {
        match self {
            ExportFormat::B5r => ballbar_data::Format::B5r,
            ExportFormat::Csv => ballbar_data::Format::Csv,
            ExportFormat::Json => ballbar_data::Format::Json,
        }
    }
}

#[derive(Debug, Args)]
pub(crate) struct ExportArgs {
    /// Test file to convert.
    pub(crate) file: PathBuf,
    /// Target format (default: the output's extension, which it must agree
    /// with; needed for `-o -`).
    #[arg(long, value_enum)]
    pub(crate) to: Option<ExportFormat>,
    /// Output file: .b5r, .csv or .json, or - for standard output.
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    pub(crate) output: PathBuf,
    /// Replace the output file if it exists.
    #[arg(long)]
    pub(crate) force: bool,
    #[command(flatten)]
    pub(crate) csv: CsvArgs,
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
    pub(crate) radius_mm: Option<f64>,
    /// Programmed feed in mm/min, for CSV files without a
    /// `# programmed_feed_mm_per_min` line.
    #[arg(long, value_name = "MM_PER_MIN")]
    pub(crate) feed_mm_per_min: Option<f64>,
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
pub(crate) struct AnalyseArgs {
    /// Test files: .b5r, CSV or JSON.
    #[arg(required = true)]
    pub(crate) files: Vec<PathBuf>,
    /// Output format: a terminal report, or JSON (one object per file, an
    /// array for several).
    #[arg(long, value_enum, default_value_t = ReportFormat::Text)]
    pub(crate) format: ReportFormat,
    /// Also write the polar plot (one FILE only): .svg or .png.
    #[arg(long, value_name = "OUT.svg|OUT.png")]
    pub(crate) plot: Option<PathBuf>,
    /// Put the per-sample model trace (angle, model, measured) in the JSON
    /// report; left out by default, so its size does not grow with the
    /// samples.
    #[arg(long)]
    pub(crate) traces: bool,
    /// The FILEs are tests of one machine, plane and radius at two or more
    /// feeds: after their reports, tell each term geometric (the same at
    /// every feed) or feed-dependent (the drive's). JSON becomes
    /// `{"tests": [...], "feeds": {...}}`.
    #[arg(long)]
    pub(crate) feeds: bool,
    #[command(flatten)]
    pub(crate) opts: AnalysisOpts,
}

/// Options every analysing subcommand takes.
#[derive(Debug, Args)]
pub(crate) struct AnalysisOpts {
    /// JSON thresholds and screw leads (docs/diagnostics.md).
    #[arg(long, value_name = "FILE")]
    pub(crate) tolerances: Option<PathBuf>,
    /// Pass or fail: the tolerance on the largest per-run circular
    /// deviation G, µm (overrides the tolerances file's
    /// `circular_deviation_um`).
    #[arg(long, value_name = "UM")]
    pub(crate) circular_tolerance_um: Option<f64>,
    /// JSON with any of the fit's settings (docs/cli.md): `exclude` (terms
    /// left out), `pitch_range_mm`, `spike_widths_deg`,
    /// `spike_breakaways_deg`, `max_lag_deg`, `minimum_zone`.
    #[arg(long, value_name = "FILE")]
    pub(crate) fit_config: Option<PathBuf>,
    /// Replace output files (plot, summary) that exist.
    #[arg(long)]
    pub(crate) force: bool,
    #[command(flatten)]
    pub(crate) csv: CsvArgs,
}

/// Kinds of plot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum PlotKind {
    /// Radial deviation around the nominal circle, magnified.
    Polar,
    /// Radial deviation against angle.
    Linear,
}

#[derive(Debug, Args)]
pub(crate) struct PlotArgs {
    /// Test file.
    pub(crate) file: PathBuf,
    /// Output: .svg or .png.
    #[arg(short = 'o', long = "output", value_name = "OUT.svg|OUT.png")]
    pub(crate) output: PathBuf,
    /// Draw the fitted model trace too (dashed).
    #[arg(long)]
    pub(crate) model: bool,
    /// Radial scale in µm per division (default: a round value that fits
    /// the data).
    #[arg(long, value_name = "UM_PER_DIV")]
    pub(crate) scale: Option<f64>,
    /// Polar plot or deviation against angle.
    #[arg(long, value_enum, default_value_t = PlotKind::Polar)]
    pub(crate) kind: PlotKind,
    /// Draw the deviations as recorded, about the nominal circle and the
    /// pivot (default: about the fitted circle, centring and radius
    /// errors removed).
    #[arg(long)]
    pub(crate) raw: bool,
    #[command(flatten)]
    pub(crate) opts: AnalysisOpts,
}

#[derive(Debug, Args)]
pub(crate) struct ReportArgs {
    /// Test files: .b5r, CSV or JSON.
    #[arg(required = true)]
    pub(crate) files: Vec<PathBuf>,
    /// The report: an .html file (or - for standard output).
    #[arg(short = 'o', long = "output", value_name = "OUT.html")]
    pub(crate) output: PathBuf,
    #[command(flatten)]
    pub(crate) opts: AnalysisOpts,
}

#[derive(Debug, Args)]
pub(crate) struct BatchArgs {
    /// Test files, or folders whose .b5r, .csv and .json files are all taken.
    #[arg(required = true)]
    pub(crate) inputs: Vec<PathBuf>,
    /// The summary: .csv, or .ndjson (JSON lines); default, or -: CSV on
    /// standard output.
    #[arg(short = 'o', long = "output", value_name = "SUMMARY.csv|SUMMARY.ndjson")]
    pub(crate) output: Option<PathBuf>,
    /// Parallel jobs, 1 to 256 (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=256))]
    pub(crate) jobs: Option<u16>,
    #[command(flatten)]
    pub(crate) opts: AnalysisOpts,
}

#[derive(Debug, Args)]
pub(crate) struct HistoryArgs {
    /// Test files, or folders whose .b5r, .csv and .json files are all taken.
    #[arg(required = true)]
    pub(crate) inputs: Vec<PathBuf>,
    /// Only the tests of this machine (its name as the files give it).
    #[arg(long, value_name = "NAME")]
    pub(crate) machine: Option<String>,
    /// Only the tests of this plane: XY, ZX or YZ.
    #[arg(long, value_name = "PLANE")]
    pub(crate) plane: Option<String>,
    /// Only tests started on or after this day.
    #[arg(long, value_name = "YYYY-MM-DD")]
    pub(crate) since: Option<String>,
    /// Only tests started on or before this day.
    #[arg(long, value_name = "YYYY-MM-DD")]
    pub(crate) until: Option<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = ReportFormat::Text, conflicts_with = "json")]
    pub(crate) format: ReportFormat,
    /// JSON output (the same as --format json).
    #[arg(long)]
    pub(crate) json: bool,
    /// Also write the plot of every value over time: .svg or .png.
    #[arg(long, value_name = "OUT.svg|OUT.png")]
    pub(crate) plot: Option<PathBuf>,
    /// Parallel jobs, 1 to 256 (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=256))]
    pub(crate) jobs: Option<u16>,
    #[command(flatten)]
    pub(crate) opts: AnalysisOpts,
}

impl HistoryArgs {
    pub(crate) fn select(&self) -> Result<batch::Select, Failure> {
        let date = |s: &Option<String>, what: &str| {
            s.as_deref()
                .map(|d| {
                    ballbar_data::Date::parse_iso(d).ok_or_else(|| {
                        input(anyhow::anyhow!(
                            "{what} {}: expected a day as YYYY-MM-DD",
                            text::printable(d)
                        ))
                    })
                })
                .transpose()
        };
        let plane = self
            .plane
            .as_deref()
            .map(|p| p.parse().map_err(|e| input(anyhow::anyhow!("--plane: {e}"))))
            .transpose()?;
        Ok(batch::Select {
            machine: self.machine.clone(),
            plane,
            since: date(&self.since, "--since")?,
            until: date(&self.until, "--until")?,
        })
    }
}

#[derive(Debug, Args)]
pub(crate) struct CompareArgs {
    /// The earlier test.
    pub(crate) before: PathBuf,
    /// The later test.
    pub(crate) after: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value_t = ReportFormat::Text)]
    pub(crate) format: ReportFormat,
    /// Write an overlay of both polar plots: .svg or .png.
    #[arg(long, value_name = "OUT.svg|OUT.png")]
    pub(crate) plot: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) opts: AnalysisOpts,
}

#[derive(Debug, Args)]
pub(crate) struct InfoArgs {
    /// Test file: Renishaw .b5r, CSV (see docs/formats.md) or JSON.
    pub(crate) file: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value_t = ReportFormat::Text)]
    pub(crate) format: ReportFormat,
    #[command(flatten)]
    pub(crate) csv: CsvArgs,
}
