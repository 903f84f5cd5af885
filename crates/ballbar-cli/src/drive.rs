//! `ballbar drive params|reversal`: the paper's feed drive.

use std::io::Write;
use std::path::Path;

use ballbar_sim::{
    Controller, DriveParameters, MovementCycle, ServoAxis, movement_cycle, step_response,
};
use serde_json::json;

use crate::files::{Overwrite, write_new};
use crate::{Failure, ReportFormat, input};

pub(crate) fn params(xi: f64, format: ReportFormat, out: &mut impl Write) -> Result<(), Failure> {
    if !(xi.is_finite() && xi > 0.0) {
        return Err(input(anyhow::anyhow!("--xi {xi} is not a positive damping ratio")));
    }
    let p = DriveParameters::paper_table_1();
    let d = p.derived();
    let kp = p.kp_for_damping(xi);
    let cl = p.closed_loop(kp);
    let v = json!({
        "alpha": d.alpha,
        "ka": p.amplifier_gain,
        "k1": d.k1_rad_per_v_s,
        "k2": d.k2_rad_per_n_m_s,
        "kc": d.kc_v_per_bit,
        "ke": d.ke_pulses_per_rad,
        "kg": d.kg_m_per_rad,
        "tau_s": d.tau_s,
        "tau_m_s": d.tau_m_s,
        "kp": kp,
        "xi": xi,
        "k_per_s": cl.k_per_s,
        "omega_n_rad_per_s": cl.omega_n_rad_per_s,
        "blu_um": d.blu_um,
    });
    if format == ReportFormat::Json {
        writeln!(out, "{}", serde_json::to_string_pretty(&v).map_err(input)?)?;
        return Ok(());
    }
    writeln!(out, "The paper's feed drive (Table 1, as read in docs/drive-model.md)")?;
    writeln!(out, "  α   attenuation factor           {:.4}", d.alpha)?;
    writeln!(out, "  Ka  amplifier gain               {:.4}", p.amplifier_gain)?;
    writeln!(out, "  K1  velocity-loop gain           {:.4} rad/(V·s)", d.k1_rad_per_v_s)?;
    writeln!(out, "  K2  load-torque gain             {:.4} rad/(N·m·s)", d.k2_rad_per_n_m_s)?;
    writeln!(out, "  Kc  DAC gain                     {:.4e} V/bit", d.kc_v_per_bit)?;
    writeln!(out, "  Ke  encoder gain                 {:.3} pulses/rad", d.ke_pulses_per_rad)?;
    writeln!(out, "  Kg  screw gain                   {:.4e} m/rad", d.kg_m_per_rad)?;
    writeln!(out, "  τm  mechanical time constant     {:.2} ms", d.tau_m_s * 1e3)?;
    writeln!(out, "  τ   velocity-loop time constant  {:.2} ms", d.tau_s * 1e3)?;
    writeln!(out, "  Kp  position gain for ξ = {xi}   {kp:.4}")?;
    writeln!(out, "  K   loop gain                    {:.2} 1/s", cl.k_per_s)?;
    writeln!(out, "  ωn  natural frequency            {:.2} rad/s", cl.omega_n_rad_per_s)?;
    Ok(())
}

fn svg_plot(r: &ballbar_sim::CycleResult, title: &str) -> String {
    let (w, h, m) = (900.0, 420.0, 60.0);
    let t_max = r.time_s.last().copied().unwrap_or(1.0).max(1e-9);
    let (lo, hi) = r
        .reference_mm
        .iter()
        .chain(&r.position_mm)
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let span = (hi - lo).max(1e-9);
    let x = |t: f64| m + (w - 2.0 * m) * t / t_max;
    let y = |v: f64| h - m - (h - 2.0 * m) * (v - lo) / span;
    let line = |vals: &[f64]| -> String {
        let step = (vals.len() / 2000).max(1);
        r.time_s
            .iter()
            .zip(vals)
            .step_by(step)
            .map(|(t, v)| format!("{:.1},{:.1}", x(*t), y(*v)))
            .collect::<Vec<_>>()
            .join(" ")
    };
    format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="13">
<rect width="100%" height="100%" fill="white"/>
<text x="{m}" y="28" font-size="16">{title}</text>
<line x1="{m}" y1="{b}" x2="{r0}" y2="{b}" stroke="black"/><line x1="{m}" y1="{m}" x2="{m}" y2="{b}" stroke="black"/>
<text x="{r0}" y="{lb}" text-anchor="end">time {t_max:.2} s</text>
<text x="12" y="{m}">{hi:.1} mm</text><text x="12" y="{b}">{lo:.1} mm</text>
<polyline fill="none" stroke="#1f77b4" stroke-width="2" points="{refp}"/>
<polyline fill="none" stroke="#d62728" stroke-width="1.5" stroke-dasharray="6 3" points="{posp}"/>
<text x="{lx}" y="50" fill="#1f77b4">reference</text><text x="{lx}" y="68" fill="#d62728">slide position</text>
<text x="{lx}" y="86">reversal lag {lag:.1} ms, peak following error {pfe:.0} µm</text>
</svg>
"##,
        b = h - m,
        r0 = w - m,
        lb = h - m + 20.0,
        lx = m + 20.0,
        refp = line(&r.reference_mm),
        posp = line(&r.position_mm),
        lag = r.reversal_lag_ms,
        pfe = r.peak_following_error_um,
    )
}

pub(crate) fn reversal(
    kp: Option<f64>,
    kd: f64,
    format: ReportFormat,
    plot: Option<&Path>,
    overwrite: Overwrite,
    out: &mut impl Write,
) -> Result<(), Failure> {
    let mut axis = ServoAxis::paper();
    axis.controller = Controller { kp: kp.unwrap_or(axis.controller.kp), kd };
    // No friction: the loop itself, as in the paper's Fig. 9 and 10.
    let cycle = movement_cycle(&axis, &MovementCycle::default()).map_err(input)?;
    let step = step_response(&axis, 0.1, 1.0, 1e-4).map_err(input)?;
    if let Some(p) = plot {
        let title = format!("Movement cycle, Kp = {:.4}, Kd = {kd}", axis.controller.kp);
        write_new(p, &svg_plot(&cycle, &title), overwrite)?;
    }
    let v = json!({
        "kp": axis.controller.kp,
        "kd": kd,
        "reversal_lag_ms": cycle.reversal_lag_ms,
        "peak_following_error_um": cycle.peak_following_error_um,
        "reversal_overshoot_um": cycle.reversal_overshoot_um,
        "overshoot_percent": step.overshoot_percent,
        "step_crossings": step.crossings,
        "settling_time_s": step.settling_time_s,
    });
    if format == ReportFormat::Json {
        writeln!(out, "{}", serde_json::to_string_pretty(&v).map_err(input)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "Movement cycle (Fig. 9): 20 mm strokes at 1000 mm/min, Kp = {:.4}, Kd = {kd}",
        axis.controller.kp
    )?;
    writeln!(out, "  reversal lag             {:.1} ms", cycle.reversal_lag_ms)?;
    writeln!(out, "  peak following error     {:.0} µm", cycle.peak_following_error_um)?;
    writeln!(
        out,
        "  0.1 mm step overshoot    {:.1} % ({} crossings, settles in {:.3} s)",
        step.overshoot_percent, step.crossings, step.settling_time_s
    )?;
    Ok(())
}
