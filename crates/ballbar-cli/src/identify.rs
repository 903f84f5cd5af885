//! `ballbar identify FILE…`: each axis's feed drive from each test's trace
//! around its reversals, and, from tests of one machine, plane and radius
//! at two or more feeds, each axis's Kv from the feed slope
//! (`docs/identification.md`): text or JSON.

use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use ballbar_diagnose::identify::Estimate;
use ballbar_diagnose::{FeedIdentification, IdentifyError, IdentifyOptions, TraceOptions};

use crate::identify_trace::{self, TestTrace};

use crate::{AnalysisOpts, Failure, ReportFormat, input};

/// The drive options: the base drive file, the output and its axis.
pub(crate) struct DriveArgs<'a> {
    pub(crate) base: Option<&'a Path>,
    pub(crate) out: Option<&'a Path>,
    pub(crate) axis: Option<&'a str>,
}

pub(crate) fn run(
    files: &[PathBuf],
    velocity_lag_ms: Option<f64>,
    drive: &DriveArgs,
    format: ReportFormat,
    opts: &AnalysisOpts,
    out: &mut impl Write,
) -> Result<(), Failure> {
    for f in files {
        crate::files::remember_input(f);
    }
    if let Some(p) = drive.base {
        crate::files::remember_input(p);
    }
    let base = crate::tune::options(drive.base)?;
    let velocity_lag_ms = velocity_lag_ms.unwrap_or_else(|| {
        if drive.base.is_some() { ballbar_diagnose::velocity_lag_ms_of(&base.params) } else { 0.0 }
    });
    if !(0.0..=1000.0).contains(&velocity_lag_ms) {
        return Err(input(anyhow!("--velocity-lag-ms {velocity_lag_ms} is outside 0 to 1000 ms")));
    }
    let analysed = crate::analyse::analyse_files(files, opts)?;
    let pairs: Vec<_> = analysed.iter().map(|a| (&a.test, &a.analysis)).collect();
    let trace_options = TraceOptions { drive: base.clone() };
    let traces: Vec<TestTrace> = analysed
        .iter()
        .map(|a| {
            let r = ballbar_diagnose::identify_test(&a.test, &a.analysis, &trace_options);
            TestTrace {
                file: a.file.display().to_string(),
                error: r.as_ref().err().map(|e| e.to_string()),
                identification: r.ok(),
            }
        })
        .collect();
    let feeds = match ballbar_diagnose::identify_feeds(&pairs, IdentifyOptions { velocity_lag_ms })
    {
        Ok(id) => Some(id),
        // One feed: the tests' own fits are the estimate, if any sticks.
        Err(e @ IdentifyError::OneFeed { .. }) => {
            if traces.iter().all(|t| t.identification.is_none()) {
                let why = traces.first().and_then(|t| t.error.clone()).unwrap_or_default();
                return Err(input(if files.len() == 1 {
                    anyhow!("{}: {why}", files[0].display())
                } else {
                    anyhow!("{e}; nor does any single test: {why}")
                }));
            }
            None
        }
        Err(e) => {
            return Err(match e.test_index() {
                Some(i) => input(anyhow!("{}: {e}", files[i - 1].display())),
                None => input(e),
            });
        }
    };
    let agreements = feeds.as_ref().map(|f| identify_trace::agreements(f, &traces));
    // On the typed values: a JSON value would hold a NaN as null.
    if let Some(p) = crate::finite::first_non_finite(&(&feeds, &traces)) {
        return Err(Failure::Analysis(anyhow!(
            "internal error (please report it): identification.{p} is not a finite number"
        )));
    }
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    let mut j = serde_json::json!({
        "files": names,
        "identification": feeds,
        "tests": traces,
        "agreement": agreements,
    });
    let sticks: Vec<TestSticks> = analysed
        .iter()
        .zip(&traces)
        .map(|(a, t)| {
            let kv = kv_for_sticks(feeds.as_ref(), t.identification.as_ref());
            TestSticks {
                file: a.file.display().to_string(),
                reversals: kv.map_or_else(Vec::new, |kv| {
                    ballbar_diagnose::sticks(&a.test, &a.analysis, kv, &base.params)
                }),
            }
        })
        .collect();
    let written = match (drive.out, drive.axis) {
        (Some(path), Some(name)) => {
            Some(write_drive(feeds.as_ref(), &traces, &base, path, name, opts.force)?)
        }
        _ => None,
    };
    match format {
        ReportFormat::Json => {
            j["sticks"] = serde_json::to_value(&sticks).map_err(input)?;
            j["drive_out"] = serde_json::to_value(&written).map_err(input)?;
            writeln!(out, "{}", serde_json::to_string_pretty(&j).map_err(input)?)?;
        }
        ReportFormat::Text => {
            out.write_all(identify_trace::text(&traces, drive.base.is_some()).as_bytes())?;
            if let Some(id) = &feeds {
                out.write_all(text(files, id).as_bytes())?;
            }
            if let Some(a) = &agreements {
                out.write_all(identify_trace::agreement_text(a).as_bytes())?;
            }
            out.write_all(sticks_text(&sticks, drive.base.is_some()).as_bytes())?;
            if let (Some(w), Some(p)) = (&written, drive.out) {
                let friction = match w.static_friction_nm {
                    Some(ms) => format!("static friction {ms:.3} N·m identified"),
                    None => "friction the base's (none identified)".to_string(),
                };
                writeln!(
                    out,
                    "  wrote {}: the drive with the {} axis's Kp {:.4} (Kv {:.2} 1/s, from {}), {friction}, for tune --drive",
                    crate::text::printable(&p.display().to_string()),
                    crate::text::printable(&w.axis),
                    w.kp,
                    w.kv_per_s,
                    w.kv_from
                )?;
            }
        }
    }
    Ok(())
}

/// The Kv the sticks' static friction takes: the feed slope's, else the
/// test's own.
fn kv_for_sticks(
    feeds: Option<&FeedIdentification>,
    trace: Option<&ballbar_diagnose::TestIdentification>,
) -> Option<[Estimate; 2]> {
    if let Some(f) = feeds {
        return Some([f.axes[0].kv_per_s, f.axes[1].kv_per_s]);
    }
    trace.map(|t| [t.axes[0].kv_per_s, t.axes[1].kv_per_s])
}

/// One test's reversal sticks.
#[derive(serde::Serialize)]
struct TestSticks {
    file: String,
    reversals: Vec<ballbar_diagnose::Stick>,
}

fn sticks_text(sticks: &[TestSticks], own_drive: bool) -> String {
    let mut s = String::new();
    if sticks.iter().all(|t| t.reversals.is_empty()) {
        s.push_str("  no stick-shaped reversal spike: no static friction read\n");
        return s;
    }
    s.push_str(if own_drive {
        "  reversal sticks (static friction for the --drive's K2 and Kg):\n"
    } else {
        "  reversal sticks (static friction for the paper's Table 1 K2 and Kg: give --drive for the machine's motor and screw):\n"
    });
    for t in sticks {
        for r in &t.reversals {
            let end = match r.end {
                ballbar_fit::End::Plus => "+",
                ballbar_fit::End::Minus => "-",
            };
            let _ = writeln!(
                s,
                "    {}{end} {}: breakaway {:.2}° after {:.0} ms, following error {:.1} ± {:.1} µm, static friction {:.3} ± {:.3} N·m",
                crate::text::printable(&r.axis),
                crate::text::printable(&t.file),
                r.breakaway_deg,
                r.breakaway_time_ms,
                r.breakaway_following_error_um.value,
                r.breakaway_following_error_um.std_err,
                r.static_friction_nm.value,
                r.static_friction_nm.std_err
            );
        }
    }
    s
}

/// What `--drive-out` wrote.
#[derive(serde::Serialize)]
struct Written {
    file: String,
    axis: String,
    kv_per_s: f64,
    /// `feed slope` or `one-test fit`.
    kv_from: &'static str,
    kp: f64,
    /// The static friction written, N·m (none: the base's kept).
    static_friction_nm: Option<f64>,
}

/// The mean of the values, if any.
fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn write_drive(
    feeds: Option<&FeedIdentification>,
    traces: &[TestTrace],
    base: &ballbar_diagnose::TuneOptions,
    path: &Path,
    name: &str,
    force: bool,
) -> Result<Written, Failure> {
    // A test whose fitted lags its servo mismatch contradicts gives no
    // drive (as `tune` refuses it).
    let ids = || traces.iter().filter_map(|t| t.identification.as_ref());
    let axes: Vec<&ballbar_diagnose::TraceAxis> = ids()
        .filter(|id| id.fitted_lags_agree != Some(false))
        .flat_map(|id| id.axes.iter())
        .filter(|a| a.axis == name)
        .collect();
    let kv_fit = mean(&axes.iter().map(|a| a.kv_per_s.value).collect::<Vec<_>>());
    let feed_kv =
        feeds.and_then(|f| f.axes.iter().find(|a| a.axis == name)).map(|a| a.kv_per_s.value);
    let unreliable = ids()
        .any(|id| id.fitted_lags_agree == Some(false) && id.axes.iter().any(|a| a.axis == name));
    let (kv, kv_from) = match (feed_kv, kv_fit) {
        (Some(k), _) => (k, "feed slope"),
        (None, Some(k)) => (k, "one-test fit"),
        (None, None) if unreliable => {
            return Err(input(anyhow!(
                "--drive-out: the tests' reversal fits give lags their servo mismatch contradicts: their Kv are not reliable, and no drive is written"
            )));
        }
        (None, None) => {
            let pair = |a: &str, b: &str| {
                format!("{} and {}", crate::text::printable(a), crate::text::printable(b))
            };
            let names = match (feeds, traces.iter().find_map(|t| t.identification.as_ref())) {
                (Some(f), _) => pair(&f.axes[0].axis, &f.axes[1].axis),
                (None, Some(id)) => pair(&id.axes[0].axis, &id.axes[1].axis),
                (None, None) => "not identified".to_string(),
            };
            return Err(input(anyhow!(
                "--drive-axis {}: the tests' axes are {names}",
                crate::text::printable(name)
            )));
        }
    };
    let ms = mean(
        &axes.iter().filter_map(|a| a.static_friction_nm.map(|m| m.value)).collect::<Vec<_>>(),
    );
    let mut options = ballbar_diagnose::tune_options_for(base, kv)
        .map_err(|e| input(anyhow!("--drive-out: Kv {kv:.3} 1/s on this drive: {e}")))?;
    if let Some(ms) = ms {
        options.friction =
            ballbar_sim::Friction { coulomb_nm: base.friction.coulomb_nm.min(ms), static_nm: ms };
        options.validate().map_err(|e| {
            input(anyhow!("--drive-out: static friction {ms:.3} N·m on this drive: {e}"))
        })?;
    }
    let text = serde_json::to_string_pretty(&options).map_err(input)?;
    crate::files::write_new(path, &format!("{text}\n"), crate::overwrite(force))?;
    Ok(Written {
        file: path.display().to_string(),
        axis: name.to_string(),
        kv_per_s: kv,
        kv_from,
        kp: options.current.map_or(0.0, |c| c.kp),
        static_friction_nm: ms,
    })
}

fn pm(e: &Estimate, digits: usize) -> String {
    format!("{:+.digits$} ± {:.digits$}", e.value, e.std_err)
}

fn text(files: &[PathBuf], id: &FeedIdentification) -> String {
    let mut s = String::new();
    let machine = crate::text::printable(&id.machine);
    let _ = writeln!(
        s,
        "Feed drive from {} tests of {:?}, plane {}, R = {} mm (velocity lag τₑ assumed {} ms)",
        id.feeds.len(),
        machine,
        id.plane,
        id.radius_mm,
        id.options.velocity_lag_ms
    );
    let _ = writeln!(
        s,
        "  {:>10}  {:>20}  {:>20}  {:>11}  file",
        "feed", "global scale µm", "servo mismatch ms", "residual µm"
    );
    for (p, f) in id.feeds.iter().zip(files) {
        let _ = writeln!(
            s,
            "  {:>10.1}  {:>20}  {:>20}  {:>+11.3}  {}",
            p.feed_mm_per_min,
            format!("{:+.3} ± {:.3}", p.global_scale_um, p.global_scale_std_err_um),
            format!("{:+.3} ± {:.3}", p.servo_mismatch_ms, p.servo_mismatch_std_err_ms),
            p.radius_residual_um,
            crate::text::printable(&f.display().to_string())
        );
    }
    let _ = writeln!(
        s,
        "  radius offset at no feed (geometric): {} µm",
        pm(&id.geometric_radius_offset_um, 3)
    );
    let _ = writeln!(
        s,
        "  radius slope against v²: {:+.4e} ± {:.1e} µm·s²/mm² (Birge ratio {:.2})",
        id.radius_slope_um_s2_per_mm2.value,
        id.radius_slope_um_s2_per_mm2.std_err,
        id.radius_birge_ratio
    );
    let (a, b) = (&id.axes[0].axis, &id.axes[1].axis);
    let _ = writeln!(
        s,
        "  servo mismatch Δt = T_{a} − T_{b}: {} ms (Birge ratio {:.2})",
        pm(&id.servo_mismatch_ms, 3),
        id.servo_mismatch_birge_ratio
    );
    let _ =
        writeln!(s, "  T_{a}² + T_{b}² − 2τₑ(T_{a} + T_{b}): {} ms²", pm(&id.lag_bracket_ms2, 1));
    for ax in &id.axes {
        let _ = writeln!(
            s,
            "  {}: lag T {:.2} ± {:.2} ms, position-loop gain Kv {:.2} ± {:.2} 1/s",
            ax.axis, ax.lag_ms.value, ax.lag_ms.std_err, ax.kv_per_s.value, ax.kv_per_s.std_err
        );
    }
    let m = &id.match_lags;
    let _ = writeln!(
        s,
        "  to match the lags: raise {}'s Kv by {:.1} ± {:.1} % (any control)",
        crate::text::printable(&m.axis),
        m.raise_kv_percent.value,
        m.raise_kv_percent.std_err
    );
    s
}
