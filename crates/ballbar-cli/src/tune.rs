//! `ballbar tune [--drive FILE]`: the simulation-backed (Kp, Kd) search.

use std::io::Write;
use std::path::Path;

use anyhow::anyhow;
use ballbar_diagnose::{Setting, TuneOptions, Tuning};

use crate::{Failure, ReportFormat, input};

/// The options from a JSON file (any subset of `TuneOptions`).
pub(crate) fn options(drive: Option<&Path>) -> Result<TuneOptions, Failure> {
    let Some(p) = drive else { return Ok(TuneOptions::default()) };
    let text = std::fs::read_to_string(p).map_err(|e| input(anyhow!("{}: {e}", p.display())))?;
    serde_json::from_str(&text).map_err(|e| input(anyhow!("{}: {e}", p.display())))
}

pub(crate) fn search(opts: &TuneOptions) -> Result<Tuning, Failure> {
    ballbar_diagnose::tune(opts).map_err(|e| match e {
        ballbar_diagnose::DiagnoseError::NoAcceptableSetting { .. } => Failure::Analysis(e.into()),
        other => input(other),
    })
}

fn line(name: &str, s: &Setting) -> String {
    format!(
        "  {name:<22} Kp {:>7.3}  Kd {:>6.3}  reversal lag {:>6.1} ms  spike {:>6.1} µm  step overshoot {:>5.1} % ({} crossings){}",
        s.kp,
        s.kd,
        s.reversal_lag_ms,
        s.spike_um,
        s.overshoot_percent,
        s.crossings,
        if s.acceptable { "" } else { "  [outside the limits]" }
    )
}

/// The text report of a tuning.
pub(crate) fn text(t: &Tuning, out: &mut impl Write) -> std::io::Result<()> {
    writeln!(
        out,
        "Servo tuning by simulation: {} settings, {} within the limits (overshoot ≤ {} %, ≤ {} crossings)",
        t.evaluated, t.acceptable, t.max_overshoot_percent, t.max_crossings
    )?;
    writeln!(out, "{}", line("current", &t.before))?;
    writeln!(out, "{}", line("paper (Kp 25, Kd 0.1)", &t.paper))?;
    writeln!(out, "{}", line("search's best", &t.best))?;
    Ok(())
}

pub(crate) fn run(
    drive: Option<&Path>,
    format: ReportFormat,
    out: &mut impl Write,
) -> Result<(), Failure> {
    let t = search(&options(drive)?)?;
    match format {
        ReportFormat::Json => {
            writeln!(out, "{}", serde_json::to_string_pretty(&t).map_err(input)?)?
        }
        ReportFormat::Text => text(&t, out)?,
    }
    Ok(())
}
