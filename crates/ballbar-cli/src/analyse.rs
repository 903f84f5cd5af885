//! `ballbar analyse FILE...`: the ISO evaluation, the fitted error terms and
//! the ranked findings, as a terminal report or JSON (`docs/cli.md`).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use ballbar_data::Test;
use ballbar_diagnose::{Diagnosis, Tolerances, Tuning};
use ballbar_fit::{
    Analysis, AnalysisConfig, ErrorValues, FitError, FitReport, FittedParameter, ModelTrace,
    SpikeShape, TermReport,
};
use serde_json::json;

use crate::finite::first_non_finite;
use crate::plot::{About, CCW_COLOUR, CW_COLOUR, Plot, info_lines, titles, traces, write_plot};
use crate::{AnalysisOpts, CsvArgs, Failure, ReportFormat, input, overwrite, read_test};

/// A test with its analysis and diagnosis.
pub(crate) struct Analysed {
    pub file: PathBuf,
    pub test: Test,
    pub analysis: Analysis,
    pub diagnosis: Diagnosis,
}

impl Analysed {
    /// The largest per-run ISO circular deviation, µm.
    pub(crate) fn circularity_um(&self) -> f64 {
        self.analysis.iso230_4.largest_circular_deviation_um()
    }
}

/// Refuses `--plot -`, which would mix the plot into the report on
/// standard output.
pub(crate) fn refuse_std_plot(plot: &Path) -> Result<(), Failure> {
    if crate::files::is_std(plot) {
        return Err(input(anyhow!(
            "--plot -: the report goes to standard output; give the plot a file name"
        )));
    }
    Ok(())
}

/// Reads the tolerance file, if one is given.
pub(crate) fn tolerances(path: Option<&Path>) -> Result<Tolerances, Failure> {
    let Some(p) = path else { return Ok(Tolerances::default()) };
    let text = crate::files::read_text(p)?;
    Tolerances::from_json(&text).map_err(|e| input(anyhow!("{}: {e}", p.display())))
}

/// The tolerances of a command: the file's (or the defaults), with
/// `--circular-tolerance-um` over its `circular_deviation_um`.
pub(crate) fn tolerances_of(opts: &crate::AnalysisOpts) -> Result<Tolerances, Failure> {
    let mut t = tolerances(opts.tolerances.as_deref())?;
    if let Some(g) = opts.circular_tolerance_um {
        t.circular_deviation_um = Some(g);
        t.validate().map_err(|e| input(anyhow!("--circular-tolerance-um: {e}")))?;
    }
    Ok(t)
}

/// The fit's configuration of a command: `--fit-config FILE`'s, or the
/// defaults.
pub(crate) fn config_of(opts: &crate::AnalysisOpts) -> Result<AnalysisConfig, Failure> {
    let Some(p) = opts.fit_config.as_deref() else { return Ok(AnalysisConfig::default()) };
    let text = crate::files::read_text(p)?;
    AnalysisConfig::from_json(&text).map_err(|e| input(anyhow!("{}: {e}", p.display())))
}

/// The fit's report as printed: every member of [`FitReport`] but the
/// per-sample traces, which only a plot or `--traces` prints.
#[derive(serde::Serialize)]
struct FitSummary<'a> {
    parameters: &'a [FittedParameter],
    terms: &'a [TermReport],
    errors: &'a ErrorValues,
    errors_std_err: &'a ErrorValues,
    residual_rms_um: f64,
    condition_number: f64,
    spike_shape: &'a [SpikeShape; 2],
    lag_deg: f64,
    samples: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    model_trace: Option<&'a [ModelTrace]>,
}

impl<'a> FitSummary<'a> {
    fn of(fit: &'a FitReport, traces: bool) -> FitSummary<'a> {
        // Every member named, so that a new one is not left out unseen.
        let FitReport {
            parameters,
            terms,
            errors,
            errors_std_err,
            residual_rms_um,
            condition_number,
            spike_shape,
            lag_deg,
            samples,
            model_trace,
        } = fit;
        FitSummary {
            parameters,
            terms,
            errors,
            errors_std_err,
            residual_rms_um: *residual_rms_um,
            condition_number: *condition_number,
            spike_shape,
            lag_deg: *lag_deg,
            samples: *samples,
            model_trace: traces.then_some(model_trace.as_slice()),
        }
    }
}

/// The refusal of a report that holds a non-finite number at `path`.
fn not_finite(file: &Path, path: &str) -> Failure {
    Failure::Analysis(anyhow!(
        "{}: internal error (please report it): {path} is not a finite number, so no report is given",
        file.display()
    ))
}

/// The refusal to analyse a file of the vendor's results alone.
pub(crate) fn results_only(file: &Path) -> Failure {
    Failure::Analysis(anyhow!(
        "{}: results only: the file stores the vendor's results but no readings, so there is nothing to analyse (`ballbar info` shows them, `ballbar batch` tabulates them)",
        file.display()
    ))
}

/// Analyses and diagnoses a test already read.
pub(crate) fn analysed(
    file: &Path,
    test: Test,
    config: &AnalysisConfig,
    tol: &Tolerances,
    tuning: Option<&Tuning>,
) -> Result<Analysed, Failure> {
    let analysis = ballbar_fit::analyse(&test, config);
    analysed_from(file, test, analysis, tol, tuning)
}

/// [`analysed`] with the test's analysis already made (as a batch's plan
/// makes it).
pub(crate) fn analysed_from(
    file: &Path,
    test: Test,
    analysis: Result<Analysis, FitError>,
    tol: &Tolerances,
    tuning: Option<&Tuning>,
) -> Result<Analysed, Failure> {
    if test.is_results_only() {
        return Err(results_only(file));
    }
    let analysis = analysis.map_err(|e| Failure::Analysis(anyhow!("{}: {e}", file.display())))?;
    let drive = tuning.map_or(ballbar_diagnose::Drive::Unmodelled, ballbar_diagnose::Drive::Tuned);
    let diagnosis = ballbar_diagnose::diagnose(&test, &analysis, tol, drive);
    Analysed::checked(file, test, analysis, diagnosis)
}

impl Analysed {
    /// A test with its analysis and diagnosis, refused if a number that
    /// every command prints is not finite.
    ///
    /// Every printed number is checked: the ISO values, the fit's summary
    /// and the findings here, since every command prints from them and they
    /// do not grow with the samples; the per-sample traces where they are
    /// printed ([`Analysed::model_trace`]).
    fn checked(
        file: &Path,
        test: Test,
        analysis: Analysis,
        diagnosis: Diagnosis,
    ) -> Result<Analysed, Failure> {
        let bad = first_non_finite(&analysis.iso230_4)
            .map(|p| format!("analysis.iso230_4.{p}"))
            .or_else(|| {
                first_non_finite(&FitSummary::of(&analysis.fit, false))
                    .map(|p| format!("analysis.fit.{p}"))
            })
            .or_else(|| first_non_finite(&diagnosis).map(|p| format!("diagnosis.{p}")));
        if let Some(path) = bad {
            return Err(not_finite(file, &path));
        }
        Ok(Analysed { file: file.to_path_buf(), test, analysis, diagnosis })
    }

    /// The fit's per-sample traces, checked finite: for the commands that
    /// print them.
    pub(crate) fn model_trace(&self) -> Result<&[ModelTrace], Failure> {
        let traces = &self.analysis.fit.model_trace;
        match first_non_finite(traces) {
            Some(p) => Err(not_finite(&self.file, &format!("analysis.fit.model_trace.{p}"))),
            None => Ok(traces),
        }
    }
}

/// Reads, analyses and diagnoses one file.
pub(crate) fn analyse_file(
    file: &Path,
    csv: &CsvArgs,
    config: &AnalysisConfig,
    tol: &Tolerances,
) -> Result<Analysed, Failure> {
    let test = read_test(file, csv)?;
    analysed(file, test, config, tol, None)
}

/// Reads, analyses and diagnoses each file with the command's tolerances
/// and fit configuration, in order; the first failure ends it.
pub(crate) fn analyse_files(
    files: &[std::path::PathBuf],
    opts: &crate::AnalysisOpts,
) -> Result<Vec<Analysed>, Failure> {
    let (tol, config) = (tolerances_of(opts)?, config_of(opts)?);
    files.iter().map(|f| analyse_file(f, &opts.csv, &config, &tol)).collect()
}

/// The JSON object of one file (`docs/cli.md`).
///
/// The model trace (per-sample arrays) is left out unless `traces`, so the
/// report's size does not grow with the samples.
pub(crate) fn json_of(a: &Analysed, traces: bool) -> Result<serde_json::Value, Failure> {
    let renishaw = ballbar_fit::renishaw_features(&a.test, &a.analysis);
    let vendor = ballbar_fit::vendor_comparison(&a.test, &renishaw);
    if let Some(p) = first_non_finite(&(&renishaw, &vendor)) {
        return Err(Failure::Analysis(anyhow!(
            "{}: internal error (please report it): the Renishaw features' {p} is not finite",
            a.file.display()
        )));
    }
    // Without traces the per-sample arrays are never serialised.
    if traces {
        a.model_trace()?;
    }
    let fit = serde_json::to_value(FitSummary::of(&a.analysis.fit, traces)).map_err(input)?;
    Ok(json!({
        "file": a.file.display().to_string(),
        "machine": a.test.machine,
        "date_started": a.test.date_started.map(|d| d.to_string()),
        "plane": a.test.plane.test_plane.as_str(),
        "axis_names": [a.test.plane.a_axis_name, a.test.plane.b_axis_name],
        "iso230_4": a.analysis.iso230_4,
        "fit": fit,
        "findings": a.diagnosis.findings,
        "acceptance": acceptance_json(&a.diagnosis.acceptance),
        "renishaw": renishaw,
        "vendor_comparison": vendor,
    }))
}

/// The polar (or linear) plot of an analysed test, about its fitted
/// circle unless `raw`.
pub(crate) fn plot_of(
    a: &Analysed,
    model: bool,
    scale: Option<f64>,
    raw: bool,
) -> Result<Plot, Failure> {
    let (title, subtitle) =
        titles(&a.test, &a.file.file_name().map(|f| f.to_string_lossy()).unwrap_or_default());
    let about = if raw { None } else { About::fitted(&a.analysis, &a.test) };
    let mut info = crate::plot::test_lines(&a.test);
    info.extend(info_lines(&a.analysis, &a.diagnosis));
    let band_um = about.and_then(|c| crate::plot::band(a.model_trace().ok()?, c));
    let circular = a.diagnosis.acceptance.circular.as_ref();
    let tolerance_um = band_um.zip(circular).map(|((lo, hi), c)| {
        let mid = 0.5 * (lo + hi);
        (mid - 0.5 * c.tolerance_um, mid + 0.5 * c.tolerance_um)
    });
    if let Some(c) = circular {
        let verdict = if c.pass { "PASS" } else { "FAIL" };
        info.push(format!("Tolerance {} µm (orange): {verdict}", c.tolerance_um));
    }
    match (about, band_um) {
        (Some(c), Some((lo, hi))) => {
            info.push(format!("Band about the fitted circle: {:.1} µm", hi - lo));
            let names = &a.test.plane;
            info.push(format!(
                "Centre removed: {} {:+.1}, {} {:+.1} µm",
                names.a_axis_name, c.centre_a_um, names.b_axis_name, c.centre_b_um
            ));
            info.push(format!("Radius removed: {:+.1} µm", c.radius_um));
        }
        _ => info.push("As recorded: about the nominal circle".into()),
    }
    Ok(Plot {
        title,
        subtitle,
        axis_names: [a.test.plane.a_axis_name.clone(), a.test.plane.b_axis_name.clone()],
        view: a.test.plane.view,
        start_angle_deg: a.test.start_angle_deg,
        arc_deg: a.test.arc().span_deg(),
        scale_um_per_div: scale,
        traces: traces(a.model_trace()?, model, [CCW_COLOUR, CW_COLOUR], "", about),
        info,
        band_um,
        tolerance_um,
    })
}

/// True when the test identifies at least one of the machine's error
/// terms; otherwise only its ISO 230-4 values are worth reading.
pub(crate) fn identifies_an_error(a: &Analysed) -> bool {
    a.analysis.fit.terms.iter().any(|t| t.identifiable && t.term.is_ranked())
}

/// Analyses each file in turn and prints its report as soon as it is done
/// (JSON: one object, or an array written element by element), so memory
/// does not grow with the number of files.
pub(crate) fn run(
    files: &[PathBuf],
    format: ReportFormat,
    plot: Option<&Path>,
    traces: bool,
    feeds: bool,
    opts: &AnalysisOpts,
    out: &mut impl Write,
) -> Result<(), Failure> {
    if feeds {
        if plot.is_some() {
            return Err(input(anyhow!("--plot takes one FILE; --feeds takes several")));
        }
        return run_feeds(files, format, traces, opts, out);
    }
    if plot.is_some() && files.len() != 1 {
        return Err(input(anyhow!("--plot needs exactly one FILE ({} given)", files.len())));
    }
    for f in files {
        crate::files::remember_input(f);
    }
    let tol = tolerances_of(opts)?;
    let config = config_of(opts)?;
    if let Some(p) = plot {
        refuse_std_plot(p)?;
        crate::plot::check_plot_output(p, overwrite(opts.force))?;
    }
    let array = format == ReportFormat::Json && files.len() > 1;
    if array {
        writeln!(out, "[")?;
    }
    let mut partial = Vec::new();
    for (i, f) in files.iter().enumerate() {
        let a = analyse_file(f, &opts.csv, &config, &tol)?;
        if let (Some(p), 0) = (plot, i) {
            write_plot(p, &plot_of(&a, true, None, false)?.polar_svg(), overwrite(opts.force))?;
        }
        match format {
            ReportFormat::Json => {
                let text = serde_json::to_string_pretty(&json_of(&a, traces)?).map_err(input)?;
                let sep = if array && i + 1 < files.len() { "," } else { "" };
                writeln!(out, "{text}{sep}")?;
            }
            ReportFormat::Text => {
                if i > 0 {
                    writeln!(out)?;
                }
                crate::report_text::text(&a, out)?;
            }
        }
        if !identifies_an_error(&a) {
            partial.push(crate::text::printable(&f.display().to_string()).into_owned());
        }
    }
    if array {
        writeln!(out, "]")?;
    }
    if !partial.is_empty() {
        return Err(Failure::Partial(anyhow!(
            "{}: the test identifies none of the machine's error terms; only its ISO 230-4 values are given (see \"Not identifiable\")",
            partial.join(", ")
        )));
    }
    Ok(())
}

/// `analyse --feeds`: every file analysed first (the set is checked before
/// anything is printed), their reports, then the terms across the feeds.
fn run_feeds(
    files: &[PathBuf],
    format: ReportFormat,
    traces: bool,
    opts: &AnalysisOpts,
    out: &mut impl Write,
) -> Result<(), Failure> {
    for f in files {
        crate::files::remember_input(f);
    }
    let analysed = analyse_files(files, opts)?;
    let sep = crate::analyse_feeds::separation(&analysed)?;
    match format {
        ReportFormat::Json => {
            let tests =
                analysed.iter().map(|a| json_of(a, traces)).collect::<Result<Vec<_>, _>>()?;
            let j = json!({ "tests": tests, "feeds": sep });
            writeln!(out, "{}", serde_json::to_string_pretty(&j).map_err(input)?)?;
        }
        ReportFormat::Text => {
            for a in &analysed {
                crate::report_text::text(a, out)?;
                writeln!(out)?;
            }
            let p = &analysed[0].test.plane;
            let axes = [p.a_axis_name.as_str(), p.b_axis_name.as_str()];
            out.write_all(crate::analyse_feeds::text(&sep, axes).as_bytes())?;
        }
    }
    Ok(())
}

/// The acceptance as JSON: its members and `pass`.
fn acceptance_json(acc: &ballbar_diagnose::Acceptance) -> serde_json::Value {
    let mut v = json!(acc);
    v["pass"] = json!(acc.passes());
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(r: Result<impl Sized, Failure>) -> String {
        match r {
            Err(Failure::Analysis(e)) => e.to_string(),
            Err(other) => panic!("not an analysis failure: {other:?}"),
            Ok(_) => panic!("accepted"),
        }
    }

    #[test]
    fn a_non_finite_number_is_refused_where_it_would_be_printed() {
        let s = ballbar_sim::scenario("squareness").unwrap();
        let test = ballbar_sim::simulate(&s.machine, &s.test).unwrap();
        let analysis = ballbar_fit::analyse(&test, &AnalysisConfig::default()).unwrap();
        let diagnosis = ballbar_diagnose::diagnose(
            &test,
            &analysis,
            &Tolerances::default(),
            ballbar_diagnose::Drive::Unmodelled,
        );
        let file = Path::new("t.b5r");
        let refusal = |path: &str| {
            format!(
                "t.b5r: internal error (please report it): {path} is not a finite number, so no report is given"
            )
        };

        // In what every command prints: no report at all.
        let mut bad = analysis.clone();
        bad.fit.errors.squareness_um_per_m = Some(f64::NAN);
        let r = Analysed::checked(file, test.clone(), bad, diagnosis.clone());
        assert_eq!(message(r), refusal("analysis.fit.errors.squareness_um_per_m"));
        let mut bad = diagnosis.clone();
        bad.findings[0].magnitude = f64::INFINITY;
        let r = Analysed::checked(file, test.clone(), analysis.clone(), bad);
        assert_eq!(message(r), refusal("diagnosis.findings.0.magnitude"));

        // In a trace: the reports without traces are given, those with
        // them refused.
        let mut bad = analysis.clone();
        bad.fit.model_trace[1].model_um[7] = f64::NAN;
        let a = Analysed::checked(file, test, bad, diagnosis).unwrap();
        let mut out = Vec::new();
        crate::report_text::text(&a, &mut out).unwrap();
        assert!(String::from_utf8(out).unwrap().contains("Squareness"));
        assert!(json_of(&a, false).is_ok());
        let want = refusal("analysis.fit.model_trace.1.model_um.7");
        assert_eq!(message(json_of(&a, true)), want);
        assert_eq!(message(plot_of(&a, true, None, false)), want);
        assert_eq!(message(a.model_trace()), want);
    }
}
