//! `ballbar tune FILE…`: the drive identified from the tests, tuned
//! (`docs/identification.md`, "Tuning the identified drive"): the change
//! on any control, each test simulated on the identified model as it is
//! and with the change, the paper's Kp/Kd form on the paper's drive; text
//! or JSON, and the measured and predicted traces as a plot.

use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use ballbar_diagnose::identify::Estimate;
use ballbar_diagnose::{
    IdentifiedTuneOptions, IdentifiedTuning, IdentifyError, IdentifyOptions, Tolerances,
    TraceOptions,
};
use ballbar_fit::AnalysisConfig;

use crate::analyse::{analysed, config_of, plot_of, tolerances_of};
use crate::files::Overwrite;
use crate::plot::{About, BEFORE_CCW, BEFORE_CW, traces, write_plot};
use crate::{AnalysisOpts, Failure, ReportFormat, input, overwrite};

/// What `tune FILE…` takes beside the files.
pub(crate) struct TuneFiles<'a> {
    pub(crate) files: &'a [PathBuf],
    pub(crate) drive: Option<&'a Path>,
    pub(crate) velocity_lag_ms: Option<f64>,
    pub(crate) max_overshoot_percent: f64,
    pub(crate) plot: Option<&'a Path>,
    pub(crate) format: ReportFormat,
    pub(crate) opts: &'a AnalysisOpts,
}

pub(crate) fn run(a: &TuneFiles, out: &mut impl Write) -> Result<(), Failure> {
    for f in a.files {
        crate::files::remember_input(f);
    }
    if let Some(p) = a.drive {
        crate::files::remember_input(p);
    }
    if let Some(p) = a.plot {
        crate::analyse::refuse_std_plot(p)?;
        crate::plot::check_plot_output(p, overwrite(a.opts.force))?;
    }
    let drive = crate::tune::options(a.drive)?;
    let params = drive.params.clone();
    let velocity_lag_ms =
        a.velocity_lag_ms.unwrap_or_else(|| ballbar_diagnose::velocity_lag_ms_of(&params));
    if !(0.0..=1000.0).contains(&velocity_lag_ms) {
        return Err(input(anyhow!("--velocity-lag-ms {velocity_lag_ms} is outside 0 to 1000 ms")));
    }
    if !(0.0..=100.0).contains(&a.max_overshoot_percent) {
        return Err(input(anyhow!(
            "--max-overshoot-percent {} is outside 0 to 100 %",
            a.max_overshoot_percent
        )));
    }
    let analysed_files = crate::analyse::analyse_files(a.files, a.opts)?;
    let pairs: Vec<_> = analysed_files.iter().map(|x| (&x.test, &x.analysis)).collect();
    // Tests at one feed: each test's drive from its trace near the reversals.
    let id =
        match ballbar_diagnose::identify_machine(&pairs, IdentifyOptions { velocity_lag_ms }) {
            Err(IdentifyError::OneFeed { .. }) => ballbar_diagnose::identify_machine_from_traces(
                &pairs,
                // P only, as the model that is tuned and checked.
                &TraceOptions {
                    drive: ballbar_diagnose::TuneOptions {
                        current: drive.current.map(|c| ballbar_sim::Controller { kd: 0.0, ..c }),
                        ..drive
                    },
                },
                velocity_lag_ms,
            ),
            other => other,
        }
        .map_err(|e| match e.test_index() {
            Some(i) => input(anyhow!("{}: {e}", a.files[i - 1].display())),
            None => input(e),
        })?;
    let options = IdentifiedTuneOptions {
        params,
        max_overshoot_percent: a.max_overshoot_percent,
        config: config_of(a.opts)?,
    };
    let t = ballbar_diagnose::tune_identified(&id, &pairs, &options).map_err(|e| match e {
        ballbar_diagnose::DiagnoseError::NoAcceptableSetting { .. }
        | ballbar_diagnose::DiagnoseError::ModelMismatch { .. } => Failure::Analysis(e.into()),
        other => input(anyhow!("the identified drive: {other}")),
    })?;
    if let Some(p) = crate::finite::first_non_finite(&t) {
        return Err(Failure::Analysis(anyhow!(
            "internal error (please report it): the tuning's {p} is not a finite number"
        )));
    }
    if let Some(p) = a.plot {
        let (config, tol) = (config_of(a.opts)?, tolerances_of(a.opts)?);
        write_prediction_plot(&analysed_files[0], &t, p, (&config, &tol), overwrite(a.opts.force))?;
    }
    match a.format {
        ReportFormat::Json => {
            let names: Vec<String> = a.files.iter().map(|f| f.display().to_string()).collect();
            let j = serde_json::json!({ "files": names, "tuning": t });
            writeln!(out, "{}", serde_json::to_string_pretty(&j).map_err(input)?)?;
        }
        ReportFormat::Text => {
            let motor = if a.drive.is_some() { "the --drive's" } else { "the paper's Table 1" };
            out.write_all(text(a.files, &t, motor).as_bytes())?;
            for p in &t.paper_form {
                writeln!(
                    out,
                    "The paper's Kp/Kd form for {} (Table 1 drive, from its identified Kp and static friction):",
                    crate::text::printable(&p.axis)
                )?;
                crate::tune::text(&p.tuning, out)?;
            }
        }
    }
    Ok(())
}

/// The first test as measured and as predicted after the change, each
/// about its own fitted circle.
pub(crate) fn write_prediction_plot(
    measured: &crate::analyse::Analysed,
    t: &IdentifiedTuning,
    path: &Path,
    (config, tol): (&AnalysisConfig, &Tolerances),
    overwrite: Overwrite,
) -> Result<(), Failure> {
    let Some(test) = t.predicted_tests.first() else { return Ok(()) };
    let mut test = test.clone();
    test.machine.clone_from(&measured.test.machine);
    let after = analysed(&measured.file, test, config, tol, None)?;
    let mut pl = plot_of(&after, false, None, false)?;
    (pl.band_um, pl.tolerance_um) = (None, None);
    let about = About::fitted(&measured.analysis, &measured.test);
    let mut old =
        traces(measured.model_trace()?, false, [BEFORE_CCW, BEFORE_CW], "measured: ", about);
    for tr in old.iter_mut().chain(&mut pl.traces) {
        tr.label = tr.label.replace(" measured", "");
    }
    for tr in &mut pl.traces {
        tr.label = format!("predicted: {}", tr.label);
    }
    old.append(&mut pl.traces);
    pl.traces = old;
    pl.subtitle = format!("{} — predicted after the change (simulated)", pl.subtitle);
    pl.info = vec![
        format!("Circularity measured: {:.1} µm", measured.circularity_um()),
        format!("Circularity predicted: {:.1} µm", after.circularity_um()),
    ];
    write_plot(path, &pl.polar_svg(), overwrite)
}

fn pm(e: &Estimate, digits: usize) -> String {
    format!("{:.digits$} ± {:.digits$}", e.value, e.std_err)
}

/// The identification, the change and the predictions; `motor` names the
/// motor and screw assumed.
pub(crate) fn text(files: &[PathBuf], t: &IdentifiedTuning, motor: &str) -> String {
    let mut s = String::new();
    let id = &t.identified;
    let _ = writeln!(
        s,
        "Tuning the drive identified from {} tests of {:?}, plane {}, R = {} mm (motor, screw and velocity loop assumed: {motor}; τₑ {:.3} ms)",
        files.len(),
        crate::text::printable(&id.machine),
        id.plane.as_str(),
        id.radius_mm,
        id.velocity_lag_ms
    );
    for x in &id.axes {
        let _ = writeln!(
            s,
            "  {}: Kv {} 1/s, breakaway following error {} µm ({} sticks), lost motion {} µm (+ side) and {} µm (− side)",
            crate::text::printable(&x.axis),
            pm(&x.kv_per_s, 2),
            pm(&x.breakaway_following_error_um, 2),
            x.sticks,
            pm(&x.lost_motion_pos_um, 2),
            pm(&x.lost_motion_neg_um, 2)
        );
    }
    let c = &t.change;
    let _ =
        writeln!(s, "Recommended change (ratios and following errors: they hold on any control):");
    for x in &c.axes {
        let _ = writeln!(
            s,
            "  {}: raise Kv by {:.1} % ({:.2} → {:.2} 1/s); friction compensation {:.2} µm of following error at the present Kv (a velocity command of {:.2} mm/min in the new direction at each reversal; {:.4} N·m on the assumed motor and screw)",
            crate::text::printable(&x.axis),
            x.raise_kv_percent,
            x.kv_per_s,
            x.kv_after_per_s,
            x.friction_compensation_um,
            x.friction_compensation_mm_per_min,
            x.friction_compensation_assumed_nm
        );
    }
    let fastest = c.axes[0].kv_per_s.max(c.axes[1].kv_per_s);
    let limit = if c.kv_limit_per_s > fastest {
        format!(
            "the largest Kv at which the identified loop is stable and a step overshoots ≤ {} %",
            t.options.max_overshoot_percent
        )
    } else {
        format!(
            "the faster axis's: the identified loop already overshoots more than {} % there, so no axis is raised beyond it",
            t.options.max_overshoot_percent
        )
    };
    let _ = writeln!(
        s,
        "  the pair: both at {:.2} 1/s, {limit}; the lags alone match with {}'s Kv raised by {:.1} % to the other's",
        c.axes[0].kv_after_per_s,
        crate::text::printable(&c.lag_match_axis),
        c.lag_match_raise_percent
    );
    let _ = writeln!(
        s,
        "Circularity (largest per-run ISO 230-4 G), the identified model simulated as each test was run:"
    );
    let _ = writeln!(
        s,
        "  {:>10}  {:>11}  {:>22}  {:>22}  file",
        "feed", "measured µm", "simulated µm (check)", "predicted µm (after)"
    );
    for (p, f) in t.predictions.iter().zip(files) {
        let _ = writeln!(
            s,
            "  {:>10.1}  {:>11.2}  {:>22.2}  {:>22.2}  {}",
            p.feed_mm_per_min,
            p.measured_circularity_um,
            p.simulated_circularity_um,
            p.predicted_circularity_um,
            crate::text::printable(&f.display().to_string())
        );
    }
    s
}
