//! What a plot draws, made from an analysis: the traces (decimated, about
//! the fitted circle or as recorded), the band of the measured deviations,
//! the title and the box's lines. `crate::plot` renders them.

use ballbar_data::{Direction, Test};
use ballbar_fit::{Analysis, ModelTrace};

use crate::plot::{MODEL_CCW, MODEL_CW, Trace};

/// The circle the deviations are drawn about: `d − (r + a·cos θ + b·sin θ)`
/// with the centre (a, b) and the radius offset r in µm. The fitted circle
/// of a test is the mean of its runs' least-squares circles, one circle for
/// both runs, so that a shift between CW and CCW stays visible.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct About {
    pub centre_a_um: f64,
    pub centre_b_um: f64,
    pub radius_um: f64,
}

impl About {
    /// The mean of the runs' least-squares circles (`None` without runs).
    pub(crate) fn fitted(analysis: &Analysis, test: &Test) -> Option<About> {
        let runs = &analysis.iso230_4.runs;
        if runs.is_empty() {
            return None;
        }
        let n = runs.len() as f64;
        let mean =
            |f: &dyn Fn(&ballbar_fit::RunEvaluation) -> f64| runs.iter().map(f).sum::<f64>() / n;
        let about = About {
            centre_a_um: mean(&|r| r.circle.centre_a_um),
            centre_b_um: mean(&|r| r.circle.centre_b_um),
            radius_um: mean(&|r| (r.circle.radius_mm - test.test_radius_mm) * 1000.0),
        };
        [about.centre_a_um, about.centre_b_um, about.radius_um]
            .iter()
            .all(|v| v.is_finite())
            .then_some(about)
    }

    /// A deviation at `theta_deg` about this circle.
    pub(crate) fn of(&self, theta_deg: f64, dev_um: f64) -> f64 {
        let (s, c) = theta_deg.to_radians().sin_cos();
        dev_um - (self.radius_um + self.centre_a_um * c + self.centre_b_um * s)
    }
}

/// The most points a trace is drawn with: about two per pixel along the
/// circumference of the largest plot, far below a recording's 10⁶ samples.
pub(crate) const MAX_TRACE_POINTS: usize = 4000;

/// A trace decimated to [`MAX_TRACE_POINTS`]: in consecutive buckets of
/// samples, the lowest and the highest, in their order, so that no spike is
/// lost; a trace of fewer points is kept whole.
pub(crate) fn decimated(angle_deg: &[f64], value: &[f64]) -> Vec<(f64, f64)> {
    let n = angle_deg.len().min(value.len());
    let all = || angle_deg.iter().copied().zip(value.iter().copied());
    if n <= MAX_TRACE_POINTS {
        return all().collect();
    }
    let per = n.div_ceil(MAX_TRACE_POINTS / 2);
    let mut out = Vec::with_capacity(MAX_TRACE_POINTS);
    for lo in (0..n).step_by(per) {
        let hi = (lo + per).min(n);
        let (mut a, mut b) = (lo, lo);
        for i in lo..hi {
            if value[i] < value[a] {
                a = i;
            }
            if value[i] > value[b] {
                b = i;
            }
        }
        for i in [a.min(b), a.max(b)] {
            out.push((angle_deg[i], value[i]));
        }
        if a == b {
            out.pop();
        }
    }
    out
}

/// The measured traces of a test (data arc), and the model's if asked,
/// about the circle `about` (as recorded where `None`).
pub(crate) fn traces(
    model_trace: &[ModelTrace],
    model: bool,
    colours: [&'static str; 2],
    prefix: &str,
    about: Option<About>,
) -> Vec<Trace> {
    let shifted = |angle_deg: &[f64], dev_um: &[f64]| -> Vec<f64> {
        match about {
            Some(c) => angle_deg.iter().zip(dev_um).map(|(&t, &d)| c.of(t, d)).collect(),
            None => dev_um.to_vec(),
        }
    };
    let mut out = Vec::new();
    for tr in model_trace {
        let (c, mc) = match tr.direction {
            Direction::Ccw => (colours[0], MODEL_CCW),
            Direction::Cw => (colours[1], MODEL_CW),
        };
        out.push(Trace {
            label: format!("{prefix}{} measured", tr.direction),
            colour: c,
            dashed: false,
            width: 1.6,
            points: decimated(&tr.angle_deg, &shifted(&tr.angle_deg, &tr.measured_um)),
        });
        if model {
            out.push(Trace {
                label: format!("{prefix}{} model", tr.direction),
                colour: mc,
                dashed: true,
                width: 1.2,
                points: decimated(&tr.angle_deg, &shifted(&tr.angle_deg, &tr.model_um)),
            });
        }
    }
    out
}

/// The least and largest of the measured traces' deviations (µm), over
/// every sample (not the decimated points), about `about`.
pub(crate) fn band(model_trace: &[ModelTrace], about: About) -> Option<(f64, f64)> {
    let all = model_trace.iter().flat_map(|tr| {
        tr.angle_deg.iter().zip(&tr.measured_um).map(move |(&t, &d)| about.of(t, d))
    });
    all.fold(None, |m, v| Some(m.map_or((v, v), |(lo, hi): (f64, f64)| (lo.min(v), hi.max(v)))))
}

/// Title and subtitle of a test.
pub(crate) fn titles(test: &Test, file: &str) -> (String, String) {
    let machine = crate::text::printable(test.machine.trim());
    let machine = if machine.is_empty() { "machine not named".into() } else { machine };
    let file = crate::text::printable(file);
    let date = test.date_started.map(readable_date).unwrap_or_default();
    (
        if date.is_empty() { machine.to_string() } else { format!("{machine} · {date}") },
        format!(
            "{file} · {} plane, R {} mm, F {} mm/min, {:.0}° arc",
            test.plane.test_plane.as_str(),
            test.test_radius_mm,
            test.programmed_feed_mm_per_min,
            test.arc().span_deg()
        ),
    )
}

/// A test's date as people write it: `29 Oct 2009 15:00`.
pub(crate) fn readable_date(d: ballbar_data::DateTime) -> String {
    const MONTHS: [&str; 12] =
        ["Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"];
    let month = MONTHS.get(usize::from(d.date.month).wrapping_sub(1)).copied().unwrap_or("?");
    format!("{} {month} {} {:02}:{:02}", d.date.day, d.date.year, d.hour, d.minute)
}

/// The test's details for the box: arc, overshoot and rate; operator and
/// bar where the file names them.
pub(crate) fn test_lines(test: &Test) -> Vec<String> {
    let arc = test.arc();
    let mut v = vec![format!(
        "Arc {:.0}° from {}°, overshoot {}°",
        arc.span_deg(),
        test.start_angle_deg,
        test.overshoot_angle_deg
    )];
    let rate =
        test.runs.first().and_then(|r| r.sample_rate_hz()).filter(|r| r.is_finite() && *r > 0.0);
    if let Some(r) = rate.or(test.nominal_sample_rate_hz) {
        v.push(format!("Sample rate {r:.2} Hz"));
    }
    let operator = crate::text::printable(test.operator.trim());
    if !operator.is_empty() {
        v.push(format!("Operator: {operator}"));
    }
    let bar = format!("{} {}", test.ballbar.model.trim(), test.ballbar.serial_number.trim());
    let bar = crate::text::printable(bar.trim()).to_string();
    if !bar.is_empty() {
        v.push(format!("Ballbar: {bar}"));
    }
    v
}

/// The info lines: circular deviation per run and the top findings.
pub(crate) fn info_lines(
    analysis: &Analysis,
    diagnosis: &ballbar_diagnose::Diagnosis,
) -> Vec<String> {
    let mut v = Vec::new();
    for r in &analysis.iso230_4.runs {
        v.push(format!("Circular deviation {}: {:.1} µm", r.direction, r.circular_deviation_um));
    }
    if let Some(b) = &analysis.iso230_4.bidirectional {
        v.push(format!("Bidirectional: {:.1} µm", b.bidirectional_circular_deviation_um));
    }
    v.push("Top findings:".into());
    let top: Vec<_> = diagnosis.exceeding().take(3).collect();
    if top.is_empty() {
        v.push("  none over its threshold".into());
    }
    for (i, f) in top.iter().enumerate() {
        let share = f.share_percent.map(|p| format!(" ({p:.0} %)")).unwrap_or_default();
        v.push(format!("  {}. {} {:.1} {}{share}", i + 1, f.title, f.magnitude, f.threshold_unit));
    }
    v
}
