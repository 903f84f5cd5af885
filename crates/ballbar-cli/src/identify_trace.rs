//! `ballbar identify`'s one-test part: each test's drive fitted to its
//! trace around the reversals (`ballbar_diagnose::identify_test`), its
//! text, and its agreement with the feed slope's Kv.

use std::fmt::Write as _;

use ballbar_diagnose::identify::Estimate;
use ballbar_diagnose::{FeedIdentification, KvSource, TestIdentification};

use crate::text::printable;

/// Two estimates of one Kv agree when they differ by less than this
/// share or by less than [`AGREE_SIGMAS`] combined standard errors: the
/// standard errors carry the noise, not the models' bias.
pub(crate) const AGREE_SHARE: f64 = 0.10;
/// See [`AGREE_SHARE`].
pub(crate) const AGREE_SIGMAS: f64 = 3.0;

/// One test's one-test identification, or why it gave none.
#[derive(serde::Serialize)]
pub(crate) struct TestTrace {
    pub(crate) file: String,
    pub(crate) identification: Option<TestIdentification>,
    pub(crate) error: Option<String>,
}

/// An axis's Kv by the feed slope against one test's.
#[derive(serde::Serialize)]
pub(crate) struct Agreement {
    axis: String,
    feed_slope_kv_per_s: Estimate,
    tests_kv_per_s: Vec<Option<Estimate>>,
    agree: bool,
}

pub(crate) fn agree(a: &Estimate, b: &Estimate) -> bool {
    let d = (a.value - b.value).abs();
    d <= AGREE_SHARE * a.value.abs().max(b.value.abs())
        || d <= AGREE_SIGMAS * a.std_err.hypot(b.std_err)
}

pub(crate) fn agreements(feeds: &FeedIdentification, traces: &[TestTrace]) -> Vec<Agreement> {
    feeds
        .axes
        .iter()
        .map(|ax| {
            let tests: Vec<Option<Estimate>> = traces
                .iter()
                .map(|t| {
                    let id = t.identification.as_ref()?;
                    id.axes.iter().find(|a| a.axis == ax.axis).map(|a| a.kv_per_s)
                })
                .collect();
            let agree = tests.iter().flatten().all(|k| agree(&ax.kv_per_s, k));
            Agreement {
                axis: ax.axis.clone(),
                feed_slope_kv_per_s: ax.kv_per_s,
                tests_kv_per_s: tests,
                agree,
            }
        })
        .collect()
}

fn pm(e: &Estimate, digits: usize) -> String {
    format!("{:.digits$} ± {:.digits$}", e.value, e.std_err)
}

pub(crate) fn text(traces: &[TestTrace], own_drive: bool) -> String {
    let mut s = String::new();
    let motor = if own_drive {
        "the --drive's"
    } else {
        "the paper's Table 1 (give --drive for the machine's)"
    };
    for t in traces {
        let file = printable(&t.file);
        let Some(id) = &t.identification else {
            let _ = writeln!(
                s,
                "One-test drive from {file}: none ({})",
                t.error.as_deref().unwrap_or("")
            );
            continue;
        };
        let _ = writeln!(
            s,
            "One-test drive from {file} (F = {} mm/min, R = {} mm), fitted to the trace around the reversals; motor, velocity loop and controller period assumed: {motor}",
            id.feed_mm_per_min, id.radius_mm
        );
        let (a, b) = (printable(&id.axes[0].axis), printable(&id.axes[1].axis));
        let _ =
            write!(s, "  servo mismatch Δt = T_{a} − T_{b}: {} ms", pm(&id.servo_mismatch_ms, 3));
        if let Some(d) = &id.fitted_lag_difference_ms {
            let _ = write!(s, "; the fits' 1/K_{a} − 1/K_{b}: {} ms", pm(d, 3));
        }
        s.push('\n');
        if id.fitted_lags_agree == Some(false) {
            let _ = writeln!(
                s,
                "  the two fits' lags disagree with the servo mismatch: the assumed drive does not reproduce this machine's reversals, and these Kv are not reliable (give --drive, or test at two or more feeds)"
            );
        }
        for ax in &id.axes {
            let name = printable(&ax.axis);
            let how = match ax.kv_source {
                KvSource::ReversalFit => format!(
                    "reversal fit, {} windows, {} samples, residual {:.2} µm",
                    ax.windows,
                    ax.samples,
                    ax.residual_rms_um.unwrap_or(0.0)
                ),
                KvSource::ServoMismatch => "from the other axis's lag and Δt: no stick".to_string(),
            };
            let _ = writeln!(s, "  {name}: Kv {} 1/s ({how})", pm(&ax.kv_per_s, 2));
            if let (Some(e), Some(v), Some(m)) = (
                &ax.breakaway_following_error_um,
                &ax.static_friction_speed_mm_per_s,
                &ax.static_friction_nm,
            ) {
                let _ = writeln!(
                    s,
                    "    static friction: breaks away at a following error of {} µm, K2·Kg·M_s = {} mm/s of slide speed, M_s = {} N·m for the assumed motor",
                    pm(e, 1),
                    pm(v, 3),
                    pm(m, 3)
                );
            } else {
                let _ = writeln!(
                    s,
                    "    static friction: not identified (no stick clear of the noise)"
                );
            }
            let lost: Vec<String> = ["+", "-"]
                .iter()
                .zip(&ax.lost_motion_um)
                .filter_map(|(end, b)| b.map(|b| format!("{end} {} µm", pm(&b, 1))))
                .collect();
            if !lost.is_empty() {
                let _ = writeln!(s, "    lost motion: {}", lost.join(", "));
            }
            if let Some(c) =
                ax.correlations.iter().max_by(|x, y| x.value.abs().total_cmp(&y.value.abs()))
            {
                let _ =
                    writeln!(s, "    largest correlation: {} with {} {:+.2}", c.a, c.b, c.value);
            }
        }
    }
    s
}

pub(crate) fn agreement_text(agreements: &[Agreement]) -> String {
    let mut s = String::from("  the feed slope's Kv against each test's own:\n");
    for a in agreements {
        let tests: Vec<String> = a
            .tests_kv_per_s
            .iter()
            .map(|k| k.map_or("–".to_string(), |k| format!("{:.2}", k.value)))
            .collect();
        let _ = writeln!(
            s,
            "    {}: {} 1/s against {} 1/s: {}",
            printable(&a.axis),
            pm(&a.feed_slope_kv_per_s, 2),
            tests.join(", "),
            if a.agree { "agree (within 10 % or 3σ)" } else { "differ by more than 10 % and 3σ" }
        );
    }
    s
}
