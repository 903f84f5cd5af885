//! The rules: one small unit per error, all registered in [`RULES`]. Each
//! rule has its static description (signature, threshold, causes and
//! remedies in general terms), from which `docs/diagnostics.md` is
//! generated, and an `evaluate` function that turns an analysis into
//! observations with numbers.
//!
//! The paper's three groups come first and use its wording.

use ballbar_fit::{Axis, End, SpikeShape, Term};

use crate::engine::{Context, Observation, remedy, wrap_deg};
use crate::finding::{Category, Remedy};
use crate::tolerance::Tolerances;

/// One diagnostic rule.
#[derive(Debug)]
pub struct Rule {
    /// Stable identifier, e.g. `backlash`.
    pub id: &'static str,
    /// Title (the axis name is appended for per-axis findings).
    pub title: &'static str,
    /// Machine or test error.
    pub category: Category,
    /// True for the paper's three groups.
    pub from_paper: bool,
    /// The plot signature in words.
    pub signature: &'static str,
    /// The tolerance field that holds its threshold.
    pub threshold_name: &'static str,
    /// What is compared with the threshold.
    pub measure: &'static str,
    /// The threshold's unit.
    pub threshold_unit: &'static str,
    /// Possible causes, most likely first.
    pub causes: &'static [&'static str],
    /// Remedies in general terms (findings give them with numbers).
    pub remedies: &'static [&'static str],
    /// The threshold from the tolerances.
    pub threshold: fn(&Tolerances) -> f64,
    /// Observations in an analysis.
    pub evaluate: fn(&Context<'_>) -> Vec<Observation>,
}

/// Every rule, the paper's first.
pub static RULES: &[Rule] = &[
    Rule {
        id: "cyclic_error",
        title: "Cyclic error",
        category: Category::MachineError,
        from_paper: true,
        signature: "sinusoidal ripple on the trace with a constant period in axis position: \
                    dense where the axis moves fast, sparse near its own reversals; the same CW and CCW",
        threshold_name: "cyclic_error_um",
        measure: "the largest amplitude over the runs of `A·sin(2πx/p + φ)` along the axis",
        threshold_unit: "µm",
        causes: &[
            "the axis ballscrew thread is defective, causing the axis to move in a sinusoidal manner rather than at a uniform rate",
            "the encoder mountings may be eccentric",
            "the ballscrew mountings may be eccentric",
            "badly adjusted resolvers or inductosyns",
        ],
        remedies: &[
            "mechanical adjustment of the encoder mountings (and of the ballscrew mountings)",
        ],
        threshold: |t| t.cyclic_error_um,
        evaluate: cyclic_error,
    },
    Rule {
        id: "backlash",
        title: "Backlash",
        category: Category::MachineError,
        from_paper: true,
        signature: "a step at the axis reversals (0°/180° for A, 90°/270° for B), full at the reversal and \
                    fading 90° either side, mirrored between CW and CCW",
        threshold_name: "backlash_um",
        measure: "the larger magnitude of the two reversals' backlash",
        threshold_unit: "µm",
        causes: &[
            "lost motion in the feed chain: ballscrew end float, worn nut, play in the guideways",
            "unequal halves: ballscrew wind-up, or a stiff spot at one end of travel",
            "negative backlash: the CNC's backlash compensation is set too high (over-compensation)",
        ],
        remedies: &[
            "enter the value of the backlash of each axis in the CNC's backlash compensation, and the \
             CNC controller will compensate it (the paper enters the maximum; with equal ends that is \
             their value)",
            "unequal ends: one compensation value cannot correct both; enter each end where the CNC \
             compensates backlash by position, else the mean, after checking the cause",
            "for negative backlash, reduce the compensation value by the amount shown",
        ],
        threshold: |t| t.backlash_um,
        evaluate: backlash,
    },
    Rule {
        id: "reversal_spikes",
        title: "Reversal spikes",
        category: Category::MachineError,
        from_paper: true,
        signature: "short spikes, usually outward, just after each reversal of the axis, pointing in the \
                    direction of motion (mirrored CW/CCW)",
        threshold_name: "reversal_spike_um",
        measure: "the largest spike height at the axis's reversals",
        threshold_unit: "µm",
        causes: &[
            "an inadequate amount of torque has been applied by the axis drive motor at the axis reversal point, \
             causing it to stick momentarily at the reversal point, as the frictional forces change direction",
            "the servo response time of the machine is inadequate on backlash compensation: the machine is unable \
             to compensate for the backlash in time, causing the axis to stop while the slack is being taken up",
            "servo response at the crossover point is poor, causing a short delay between the axis stopping \
             movement in one direction and starting movement in the other",
        ],
        remedies: &[
            "retune the position controller: raise Kp and add a derivative term Kd (the paper's remedy, found \
             by simulating its feed drive, `ballbar tune`; on another control, its own gain, derivative \
             action or reversal compensation)",
        ],
        threshold: |t| t.reversal_spike_um,
        evaluate: reversal_spikes,
    },
    Rule {
        id: "squareness",
        title: "Squareness",
        category: Category::MachineError,
        from_paper: false,
        signature: "an oval with its major axis at 45° or 135°, the same for CW and CCW, independent of feed",
        threshold_name: "squareness_um_per_m",
        measure: "|squareness|",
        threshold_unit: "µm/m",
        causes: &[
            "the axes are out of perpendicular: a bent or misaligned axis",
            "machine installation or levelling; foundation",
            "crash damage",
        ],
        remedies: &["realign the axes, or enter the squareness (skew) compensation in the CNC"],
        threshold: |t| t.squareness_um_per_m,
        evaluate: squareness,
    },
    Rule {
        id: "scale_mismatch",
        title: "Scale mismatch",
        category: Category::MachineError,
        from_paper: false,
        signature: "an oval or peanut shape distorted along 0° or 90°, the same for CW and CCW",
        threshold_name: "scale_mismatch_um",
        measure: "|scale mismatch| over the test diameter",
        threshold_unit: "µm",
        causes: &[
            "pitch or lead error of a ballscrew, or its thermal growth",
            "linear error compensation wrong or missing",
            "encoder or scale scaling",
        ],
        remedies: &[
            "laser-calibrate and compensate the linear positioning of both axes; manage the heat of the screws",
        ],
        threshold: |t| t.scale_mismatch_um,
        evaluate: scale_mismatch,
    },
    Rule {
        id: "straightness",
        title: "Straightness",
        category: Category::MachineError,
        from_paper: false,
        signature: "three smooth lobes in the overall shape, repeatable, the same for CW and CCW, independent of feed",
        threshold_name: "straightness_um",
        measure: "|straightness bow| over the test diameter",
        threshold_unit: "µm",
        causes: &[
            "guideways bent locally or misaligned; wear",
            "accident damage",
            "poor foundations bowing the machine",
        ],
        remedies: &[
            "first check the cups and ballbar joints for dirt or looseness; then realign, rescrape or regrind \
             the ways, or fix the foundations",
        ],
        threshold: |t| t.straightness_um,
        evaluate: straightness,
    },
    Rule {
        id: "servo_mismatch",
        title: "Servo mismatch",
        category: Category::MachineError,
        from_paper: false,
        signature: "an oval with its major axis at 45° or 135° whose orientation swaps between CW and CCW, \
                    growing with feed",
        threshold_name: "servo_mismatch_ms",
        measure: "|servo mismatch|",
        threshold_unit: "ms",
        causes: &[
            "unequal position-loop gains (Kv) of the interpolated axes",
            "unequal feed-forward between the axes; one axis leading the other",
        ],
        remedies: &["match the position-loop gains (Kv) and feed-forward of the interpolated axes"],
        threshold: |t| t.servo_mismatch_ms,
        evaluate: servo_mismatch,
    },
    Rule {
        id: "lateral_play",
        title: "Lateral play",
        category: Category::MachineError,
        from_paper: false,
        signature: "step-like features at the reversals of the other axis, mirrored CW/CCW, less clean than backlash",
        threshold_name: "lateral_play_um",
        measure: "|lateral play|",
        threshold_unit: "µm",
        causes: &[
            "play in the guideways or gibs perpendicular to the travel",
            "worn linear bearings; loose gib strips",
        ],
        remedies: &["adjust the gibs and preload the linear bearings; check the ways for wear"],
        threshold: |t| t.lateral_play_um,
        evaluate: lateral_play,
    },
    Rule {
        id: "stick_slip",
        title: "Stick-slip",
        category: Category::MachineError,
        from_paper: false,
        signature: "the trace runs outward along the nominal path's tangent after a reversal while the axis \
                    stands still, then drops back when it breaks away (a sawtooth)",
        threshold_name: "stick_slip_um",
        measure: "the height of a stick-shaped spike (the fit chose the stick shape for the axis)",
        threshold_unit: "µm",
        causes: &[
            "friction makes the axis stick when it moves slowly: bad or damaged guideways or bearings",
            "wrong or insufficient lubrication",
        ],
        remedies: &["fix the lubrication; repair the ways; use the drive's friction compensation"],
        threshold: |t| t.stick_slip_um,
        evaluate: stick_slip,
    },
    Rule {
        id: "vibration",
        title: "Vibration",
        category: Category::MachineError,
        from_paper: false,
        signature: "noise or ripple along the whole trace that the error model does not explain",
        threshold_name: "vibration_rms_um",
        measure: "the robust RMS of the residual, 1.4826 × its median absolute value (a few unmodelled spikes do not count)",
        threshold_unit: "µm",
        causes: &[
            "a poorly tuned servo (gain too high)",
            "machine resonance or loose parts",
            "spindle or external vibration",
        ],
        remedies: &[
            "retune the servo; fix loose mountings; isolate the source and repeat at another feed",
        ],
        threshold: |t| t.vibration_rms_um,
        evaluate: vibration,
    },
    Rule {
        id: "master_slave_changeover",
        title: "Master–slave changeover",
        category: Category::MachineError,
        from_paper: false,
        signature: "steps at 45°, 135°, 225° and 315°, where the axes' speeds are equal",
        threshold_name: "changeover_step_um",
        measure: "the mean jump of the residual across the four diagonals, from a line fitted on 0.5°–5° either side",
        threshold_unit: "µm",
        causes: &["the controller's interpolation or servo behaviour when the leading axis swaps"],
        remedies: &["check the controller's interpolation parameters and match the servos"],
        threshold: |t| t.changeover_step_um,
        evaluate: changeover,
    },
    Rule {
        id: "centring",
        title: "Centring offset",
        category: Category::TestError,
        from_paper: false,
        signature: "the whole trace offset sideways (eccentric), the same CW and CCW",
        threshold_name: "centre_offset_um",
        measure: "the distance of the circle's centre from the pivot",
        threshold_unit: "µm",
        causes: &["the pivot is not at the circle centre; a wrong centre in the part program"],
        remedies: &["re-centre the pivot with the setting ball and repeat the test"],
        threshold: |t| t.centre_offset_um,
        evaluate: centring,
    },
    Rule {
        id: "bar_length",
        title: "Bar length or global scale",
        category: Category::TestError,
        from_paper: false,
        signature: "a mean radius different from the nominal, all round",
        threshold_name: "bar_length_um",
        measure: "|mean radius − nominal|",
        threshold_unit: "µm",
        causes: &[
            "the bar was not calibrated (or the calibrator's length is wrong)",
            "temperature: the bar or machine at another temperature than entered",
            "with a calibrated bar: both axes scale short or long (the mean of their scale errors), \
             from their linear compensation or thermal growth",
        ],
        remedies: &[
            "calibrate the bar in its calibrator; enter the material and machine temperatures; if the bar \
             was calibrated, laser-calibrate the axes' linear positioning",
        ],
        threshold: |t| t.bar_length_um,
        evaluate: bar_length,
    },
    Rule {
        id: "drift",
        title: "Drift",
        category: Category::TestError,
        from_paper: false,
        signature: "the trace does not close: start and end differ, a slow ramp with time",
        threshold_name: "drift_um",
        measure: "|drift rate × the runs' duration|",
        threshold_unit: "µm",
        causes: &["thermal growth of the machine or the bar during the test"],
        remedies: &[
            "warm the machine up before testing; shorten the runs; keep the bar out of the sun and draughts",
        ],
        threshold: |t| t.drift_um,
        evaluate: drift,
    },
    Rule {
        id: "tri_lobe",
        title: "Tri-lobe",
        category: Category::TestError,
        from_paper: false,
        signature: "three lobes like straightness, but sharper and not repeated between the runs",
        threshold_name: "tri_lobe_um",
        measure: "the magnitude of the difference between the runs' third harmonics (measured traces)",
        threshold_unit: "µm",
        causes: &["the test set-up: ballbar or cup condition, a ball not seated"],
        remedies: &["clean and inspect the cups and balls, reseat the bar and repeat the test"],
        threshold: |t| t.tri_lobe_um,
        evaluate: tri_lobe,
    },
];

fn um(name: &str, value: f64, std_err: Option<f64>) -> crate::finding::Measured {
    crate::finding::Measured { name: name.to_string(), value, unit: "µm".into(), std_err }
}

fn measured(name: &str, value: f64, unit: &str, std_err: Option<f64>) -> crate::finding::Measured {
    crate::finding::Measured { name: name.to_string(), value, unit: unit.into(), std_err }
}

fn cyclic_error(cx: &Context<'_>) -> Vec<Observation> {
    let e = &cx.analysis.fit.errors;
    let mut out = Vec::new();
    for axis in Axis::ALL {
        let (pitch, runs) = if axis == Axis::A {
            (e.cyclic_pitch_a_mm, [e.cyclic_a_fwd, e.cyclic_a_rev])
        } else {
            (e.cyclic_pitch_b_mm, [e.cyclic_b_fwd, e.cyclic_b_rev])
        };
        let Some(pitch) = pitch else { continue };
        let runs: Vec<_> = runs.into_iter().flatten().collect();
        if runs.is_empty() {
            continue;
        }
        let amplitude = runs.iter().map(|r| r.amplitude_um).fold(0.0, f64::max);
        let name = cx.axis_name(axis);
        let mut values = vec![measured("pitch_mm", pitch, "mm", None)];
        for (k, r) in runs.iter().enumerate() {
            let run = if k == 0 { "ccw" } else { "cw" };
            values.push(um(&format!("amplitude_{run}_um"), r.amplitude_um, None));
            values.push(measured(&format!("phase_{run}_deg"), r.phase_deg, "°", None));
        }
        // The pitch tells which part: the screw's lead, or another period.
        let rule = &RULES[0];
        let (causes, pitch_note) = match cx.tolerances.screw_lead_mm[axis.index()] {
            Some(lead) if (pitch / lead - 1.0).abs() <= 0.03 => (
                rule.causes.iter().map(|c| c.to_string()).collect(),
                format!(
                    "the pitch {pitch:.2} mm equals the {lead} mm screw lead: the screw or its encoder mounting"
                ),
            ),
            Some(lead) => {
                let mut c: Vec<String> = vec![format!(
                    "a pitch of {pitch:.2} mm, not the {lead} mm screw lead: a linear scale or the encoder's \
                     interpolation (sub-divisional) error"
                )];
                c.extend(rule.causes.iter().map(|c| c.to_string()));
                (c, format!("pitch {pitch:.2} mm ≠ lead {lead} mm"))
            }
            None => (
                rule.causes.iter().map(|c| c.to_string()).collect(),
                format!(
                    "pitch {pitch:.2} mm: if it equals the screw lead, the screw or its encoder mounting; \
                     otherwise a scale or the encoder's interpolation"
                ),
            ),
        };
        out.push(Observation {
            axis: Some(axis),
            values,
            magnitude: amplitude,
            term: Some(Term::cyclic_error(axis)),
            causes: Some(causes),
            remedies: vec![remedy(
                format!(
                    "mechanical adjustment of the encoder mounting of {name} (and its ballscrew mountings): \
                     {amplitude:.1} µm amplitude at {pitch:.2} mm pitch to remove"
                ),
                Some(amplitude),
                "µm",
            )],
            note: Some(pitch_note),
        });
    }
    out
}

fn backlash(cx: &Context<'_>) -> Vec<Observation> {
    let (e, se) = (&cx.analysis.fit.errors, &cx.analysis.fit.errors_std_err);
    let mut out = Vec::new();
    for axis in Axis::ALL {
        let halves: Vec<(End, f64, Option<f64>)> = End::ALL
            .into_iter()
            .filter_map(|end| Some((end, e.backlash_um(axis, end)?, se.backlash_um(axis, end))))
            .collect();
        if halves.is_empty() {
            continue;
        }
        let name = cx.axis_name(axis);
        let mut values = Vec::new();
        for &(end, v, s) in &halves {
            let key = if end == End::Plus { "backlash_pos_um" } else { "backlash_neg_um" };
            values.push(um(key, v, s));
        }
        let magnitude =
            halves.iter().map(|h| h.1).fold(0.0f64, |a, b| if b.abs() > a.abs() { b } else { a });
        let remedies = backlash_remedy(name, &halves);
        out.push(Observation {
            axis: Some(axis),
            values,
            magnitude: magnitude.abs(),
            term: Some(Term::backlash(axis)),
            causes: None,
            remedies,
            note: None,
        });
    }
    out
}

/// Ends whose backlash differs by more than this (µm), and by three
/// standard errors of the difference, are unequal: one compensation value
/// would leave half the difference at each end.
const UNEQUAL_ENDS_UM: f64 = 0.5;

/// What to enter for an axis's backlash measured at `halves` (its ends with
/// their values and standard errors, µm). Equal ends (or one end seen):
/// their mean, added to the compensation (or, negative, taken off it).
/// Unequal ends: each end where the CNC compensates by position, else the
/// mean, which leaves ± half the difference; the paper's "maximum" would
/// over-compensate the smaller end by the whole difference.
fn backlash_remedy(name: &str, halves: &[(End, f64, Option<f64>)]) -> Vec<Remedy> {
    let mean = halves.iter().map(|h| h.1).sum::<f64>() / halves.len() as f64;
    let unequal = match halves {
        [(_, p, sp), (_, n, sn)] => {
            let diff = (p - n).abs();
            let sigma = sp.zip(*sn).map_or(0.0, |(a, b)| a.hypot(b));
            diff > UNEQUAL_ENDS_UM && diff > 3.0 * sigma
        }
        _ => false,
    };
    if unequal {
        let ends: Vec<String> = halves
            .iter()
            .map(|(end, v, _)| {
                format!("{v:+.1} µm at {}{name}", if *end == End::Plus { '+' } else { '−' })
            })
            .collect();
        let half_diff = (halves[0].1 - halves[1].1).abs() / 2.0;
        return vec![remedy(
            format!(
                "the two ends of {name} differ ({}): one backlash compensation value cannot correct both; \
                 check for ball-screw wind-up or wear at one end first; where the CNC compensates backlash \
                 by position (bidirectional pitch-error compensation), enter each end's value; otherwise \
                 enter the mean, {mean:.1} µm ({:.4} mm), which leaves ±{half_diff:.1} µm at the ends",
                ends.join(", "),
                mean / 1000.0
            ),
            Some(mean),
            "µm",
        )];
    }
    if mean >= 0.0 {
        vec![remedy(
            format!(
                "enter {mean:.1} µm ({:.4} mm), the backlash of {name}, in the CNC's backlash \
                 compensation (add it to any value already set)",
                mean / 1000.0
            ),
            Some(mean),
            "µm",
        )]
    } else {
        vec![remedy(
            format!(
                "negative backlash on {name}: the backlash compensation is set {:.1} µm too high \
                 (over-compensation); reduce it by {:.4} mm",
                -mean,
                -mean / 1000.0
            ),
            Some(mean),
            "µm",
        )]
    }
}

/// Each reversal's spike height with its standard error, + end first.
fn spike_heights(cx: &Context<'_>, axis: Axis) -> Vec<(End, f64, Option<f64>)> {
    let (e, se) = (&cx.analysis.fit.errors, &cx.analysis.fit.errors_std_err);
    End::ALL
        .into_iter()
        .filter_map(|end| {
            Some((end, e.reversal_spikes_um(axis, end)?, se.reversal_spikes_um(axis, end)))
        })
        .collect()
}

fn reversal_spikes(cx: &Context<'_>) -> Vec<Observation> {
    let mut out = Vec::new();
    for axis in Axis::ALL {
        let heights = spike_heights(cx, axis);
        if heights.is_empty() {
            continue;
        }
        let name = cx.axis_name(axis);
        let values = heights
            .iter()
            .map(|&(end, v, s)| {
                let key = if end == End::Plus { "spike_pos_um" } else { "spike_neg_um" };
                um(key, v, s)
            })
            .collect();
        let worst =
            heights.iter().map(|h| h.1).fold(0.0f64, |a, b| if b.abs() > a.abs() { b } else { a });
        let mut remedies = vec![];
        if let Some(t) = cx.tuning {
            remedies.push(remedy(
                format!(
                    "retune the position controller of {name}: Kp = {:.3} → {:.3}, Kd = {:.3} → {:.3} \
                     (reversal lag {:.1} → {:.1} ms, spike {:.0} → {:.0} µm, {}); the paper's \
                     Kp = {}, Kd = {} gives {:.1} ms and {:.0} µm",
                    t.before.kp,
                    t.best.kp,
                    t.before.kd,
                    t.best.kd,
                    t.before.reversal_lag_ms,
                    t.best.reversal_lag_ms,
                    t.before.spike_um,
                    t.best.spike_um,
                    t.assumes.describe(),
                    t.paper.kp,
                    t.paper.kd,
                    t.paper.reversal_lag_ms,
                    t.paper.spike_um
                ),
                Some(t.best.kp),
                "Kp",
            ));
        } else {
            remedies.push(remedy(
                format!(
                    "retune the position controller of {name}: raise its gain and add derivative action \
                     or the drive's reversal (friction) compensation, in the control's own units; \
                     `ballbar tune` shows the effect on the paper's feed drive, whose Kp and Kd are that \
                     controller's, not values for this machine"
                ),
                None,
                "",
            ));
        }
        out.push(Observation {
            axis: Some(axis),
            values,
            magnitude: worst.abs(),
            term: Some(Term::reversal_spikes(axis)),
            causes: None,
            remedies,
            note: None,
        });
    }
    out
}

fn squareness(cx: &Context<'_>) -> Vec<Observation> {
    let e = &cx.analysis.fit.errors;
    let Some(sq) = e.squareness_um_per_m else { return vec![] };
    let se = cx.analysis.fit.errors_std_err.squareness_um_per_m;
    let (a, b) = (cx.axis_name(Axis::A), cx.axis_name(Axis::B));
    vec![Observation {
        axis: None,
        values: vec![measured("squareness_um_per_m", sq, "µm/m", se)],
        magnitude: sq.abs(),
        term: Some(Term::Squareness),
        causes: None,
        remedies: vec![remedy(
            format!(
                "the angle between +{a} and +{b} is {} than 90° by {:.1} arcsec: realign {a} and {b}, \
                 or enter a squareness compensation of {:.1} µm/m (this report's sign, Renishaw's; \
                 check the CNC's convention)",
                // Renishaw's sign is −α, with α > 0 an acute angle.
                if sq > 0.0 { "more" } else { "less" },
                sq.abs() * 0.206_265,
                -sq
            ),
            Some(-sq),
            "µm/m",
        )],
        note: None,
    }]
}

fn scale_mismatch(cx: &Context<'_>) -> Vec<Observation> {
    let e = &cx.analysis.fit.errors;
    let Some(m) = e.scale_mismatch_um else { return vec![] };
    let se = cx.analysis.fit.errors_std_err.scale_mismatch_um;
    let mut values = vec![um("scale_mismatch_um", m, se)];
    if let (Some(a), Some(b)) = (e.scale_error_a_ppm, e.scale_error_b_ppm) {
        values.push(measured("scale_error_a_ppm", a, "ppm", None));
        values.push(measured("scale_error_b_ppm", b, "ppm", None));
    }
    let ppm = m / (2.0 * cx.radius_mm * 1000.0) * 1e6;
    vec![Observation {
        axis: None,
        values,
        magnitude: m.abs(),
        term: Some(Term::ScaleMismatch),
        causes: None,
        remedies: vec![remedy(
            format!(
                "{} travels {:.1} ppm more than {} over the test diameter: laser-calibrate both axes and \
                 correct their linear compensation",
                cx.axis_name(Axis::A),
                ppm,
                cx.axis_name(Axis::B)
            ),
            Some(ppm),
            "ppm",
        )],
        note: None,
    }]
}

fn straightness(cx: &Context<'_>) -> Vec<Observation> {
    let (e, se) = (&cx.analysis.fit.errors, &cx.analysis.fit.errors_std_err);
    let mut out = Vec::new();
    for (axis, v, s) in [
        (Axis::A, e.straightness_a_um, se.straightness_a_um),
        (Axis::B, e.straightness_b_um, se.straightness_b_um),
    ] {
        let Some(v) = v else { continue };
        out.push(Observation {
            axis: Some(axis),
            values: vec![um("straightness_um", v, s)],
            magnitude: v.abs(),
            term: Some(Term::straightness(axis)),
            causes: None,
            remedies: vec![remedy(
                format!(
                    "{:.1} µm bow of {} over {:.0} mm: check the cups, then realign or rework its ways",
                    v,
                    cx.axis_name(axis),
                    2.0 * cx.radius_mm
                ),
                Some(v),
                "µm",
            )],
            note: None,
        });
    }
    out
}

fn servo_mismatch(cx: &Context<'_>) -> Vec<Observation> {
    let e = &cx.analysis.fit.errors;
    let Some(ms) = e.servo_mismatch_ms else { return vec![] };
    let se = cx.analysis.fit.errors_std_err.servo_mismatch_ms;
    // Δt = 1/K_A − 1/K_B: the gain ratio that removes it at a usual K_A.
    let (lead, lag) = if ms > 0.0 {
        (cx.axis_name(Axis::B), cx.axis_name(Axis::A))
    } else {
        (cx.axis_name(Axis::A), cx.axis_name(Axis::B))
    };
    vec![Observation {
        axis: None,
        values: vec![measured("servo_mismatch_ms", ms, "ms", se)],
        magnitude: ms.abs(),
        term: Some(Term::ServoMismatch),
        causes: None,
        remedies: vec![remedy(
            format!(
                "{lag} lags {lead} by {:.2} ms: raise the position-loop gain of {lag} (or lower that of \
                 {lead}) until 1/Kv of both axes agree, e.g. with Kv = 30 1/s on {lead}, {lag} needs \
                 {:.1} 1/s more",
                ms.abs(),
                30.0 - 1.0 / (1.0 / 30.0 + ms.abs() * 1e-3)
            ),
            Some(ms),
            "ms",
        )],
        note: None,
    }]
}

fn lateral_play(cx: &Context<'_>) -> Vec<Observation> {
    let (e, se) = (&cx.analysis.fit.errors, &cx.analysis.fit.errors_std_err);
    let mut out = Vec::new();
    for (axis, v, s) in [
        (Axis::A, e.lateral_play_a_um, se.lateral_play_a_um),
        (Axis::B, e.lateral_play_b_um, se.lateral_play_b_um),
    ] {
        let Some(v) = v else { continue };
        out.push(Observation {
            axis: Some(axis),
            values: vec![um("lateral_play_um", v, s)],
            magnitude: v.abs(),
            term: Some(Term::lateral_play(axis)),
            causes: None,
            remedies: vec![remedy(
                format!(
                    "{v:.1} µm of play across {}: adjust its gibs or bearing preload",
                    cx.axis_name(axis)
                ),
                Some(v),
                "µm",
            )],
            note: None,
        });
    }
    out
}

fn stick_slip(cx: &Context<'_>) -> Vec<Observation> {
    let mut out = Vec::new();
    for axis in Axis::ALL {
        let SpikeShape::Stick { breakaway_deg } = cx.analysis.fit.spike_shape[axis.index()] else {
            continue;
        };
        let heights = spike_heights(cx, axis);
        let worst = heights.iter().map(|h| h.1).fold(0.0f64, f64::max);
        if heights.is_empty() {
            continue;
        }
        // How long the axis stands: the breakaway angle at the test's speed.
        let omega_deg_s = (cx.feed_mm_per_min / 60.0 / cx.radius_mm).to_degrees();
        let stick_ms =
            if omega_deg_s > 0.0 { breakaway_deg / omega_deg_s * 1000.0 } else { f64::NAN };
        out.push(Observation {
            axis: Some(axis),
            values: vec![
                um("stick_height_um", worst, None),
                measured("breakaway_deg", breakaway_deg, "°", None),
                measured("stick_time_ms", stick_ms, "ms", None),
            ],
            magnitude: worst,
            term: None,
            causes: None,
            remedies: vec![remedy(
                format!(
                    "{} stands still for {breakaway_deg:.1}° ({stick_ms:.0} ms) after its reversals: check \
                     its lubrication and ways, then the drive's friction compensation",
                    cx.axis_name(axis)
                ),
                Some(stick_ms),
                "ms",
            )],
            note: None,
        });
    }
    out
}

fn vibration(cx: &Context<'_>) -> Vec<Observation> {
    // A robust scale of the residual, so that a few unmodelled spikes do
    // not pass for vibration: 1.4826 × the median absolute residual.
    // Of values without a sign, the total order is that of their bits.
    let mut r: Vec<u64> =
        cx.residuals().iter().flat_map(|(_, v)| v.iter().map(|(_, x)| x.abs().to_bits())).collect();
    if r.is_empty() {
        return vec![];
    }
    // The middle element in the total order: the sorted vector's, without
    // the sort.
    let mid = r.len() / 2;
    let robust = 1.4826 * f64::from_bits(*r.select_nth_unstable(mid).1);
    vec![Observation {
        axis: None,
        values: vec![
            um("residual_robust_rms_um", robust, None),
            um("residual_rms_um", cx.analysis.fit.residual_rms_um, None),
        ],
        magnitude: robust,
        term: None,
        causes: None,
        remedies: vec![remedy(
            format!(
                "{robust:.2} µm of unexplained ripple: repeat at another feed; if its angular period scales \
                 with feed it is a vibration at a fixed frequency — retune the servo or find the source"
            ),
            None,
            "",
        )],
        note: None,
    }]
}

fn changeover(cx: &Context<'_>) -> Vec<Observation> {
    // The jump of the residual across each diagonal, from a line fitted on
    // either side (5° each, 0.5° left out): the model is continuous there,
    // so what it absorbed of a step (much of it goes to cos 2θ) leaves the
    // jump itself in the residual. The mean size of the jump over the
    // diagonals and runs is reported.
    let line_at_zero = |pts: &[(f64, f64)]| -> Option<f64> {
        let n = pts.len() as f64;
        if pts.len() < 3 {
            return None;
        }
        let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
        let (mx, my) = (sx / n, sy / n);
        let (sxx, sxy) = pts
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a + (p.0 - mx).powi(2), b + (p.0 - mx) * (p.1 - my)));
        let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
        Some(my - slope * mx)
    };
    const DIAGONALS_DEG: [f64; 4] = [45.0, 135.0, 225.0, 315.0];
    let mut steps = Vec::new();
    // Each diagonal's two sides, in the run's order, from one pass: a sample
    // can lie near its nearest diagonal only, the others being 45° away or
    // more.
    let mut sides: [[Vec<(f64, f64)>; 2]; 4] = Default::default();
    for (_, run) in cx.residuals() {
        sides.iter_mut().flatten().for_each(Vec::clear);
        for &(th, v) in run {
            // θ is within [0°, 360°], so the wrap is a subtraction.
            let k = ((th / 90.0) as usize).min(3);
            // Most samples lie far from their diagonal: the plain distance,
            // within 10⁻¹² of `rel`, leaves them out before `rel` is formed.
            if (th - DIAGONALS_DEG[k]).abs() > 5.001 {
                continue;
            }
            let rel = wrap_deg(th - DIAGONALS_DEG[k] + 540.0) - 180.0;
            if (-5.0..=-0.5).contains(&rel) {
                sides[k][0].push((rel, v));
            } else if (0.5..=5.0).contains(&rel) {
                sides[k][1].push((rel, v));
            }
        }
        for [before, after] in &sides {
            if let (Some(before), Some(after)) = (line_at_zero(before), line_at_zero(after)) {
                steps.push((after - before).abs());
            }
        }
    }
    if steps.is_empty() {
        return vec![];
    }
    let mean = steps.iter().sum::<f64>() / steps.len() as f64;
    vec![Observation {
        axis: None,
        values: vec![um("mean_diagonal_step_um", mean, None)],
        magnitude: mean,
        term: None,
        causes: None,
        remedies: vec![remedy(
            format!(
                "a {mean:.1} µm step at the 45° diagonals: check the interpolation parameters and servo matching"
            ),
            None,
            "",
        )],
        note: None,
    }]
}

fn centring(cx: &Context<'_>) -> Vec<Observation> {
    let e = &cx.analysis.fit.errors;
    let (Some(a), Some(b)) = (e.centre_offset_a_um, e.centre_offset_b_um) else { return vec![] };
    let off = a.hypot(b);
    vec![Observation {
        axis: None,
        values: vec![um("centre_offset_a_um", a, None), um("centre_offset_b_um", b, None)],
        magnitude: off,
        term: None,
        causes: None,
        remedies: vec![remedy(
            format!(
                // The offsets are the circle's centre seen from the pivot.
                "move the pivot by {:+.1} µm along {} and {:+.1} µm along {}, onto the circle's centre, \
                 and repeat",
                a,
                cx.axis_name(Axis::A),
                b,
                cx.axis_name(Axis::B)
            ),
            Some(off),
            "µm",
        )],
        note: None,
    }]
}

fn bar_length(cx: &Context<'_>) -> Vec<Observation> {
    let Some(g) = cx.analysis.fit.errors.global_scale_um else { return vec![] };
    let ppm = g / (cx.radius_mm * 1000.0) * 1e6;
    vec![Observation {
        axis: None,
        values: vec![
            um("mean_radius_offset_um", g, None),
            measured("global_scale_ppm", ppm, "ppm", None),
        ],
        magnitude: g.abs(),
        term: None,
        causes: None,
        remedies: vec![remedy(
            format!(
                "the mean radius is {g:+.1} µm ({ppm:+.0} ppm) from nominal: calibrate the bar and check \
                 the temperatures entered; with a calibrated bar, the axes' linear compensation"
            ),
            Some(g),
            "µm",
        )],
        note: None,
    }]
}

fn drift(cx: &Context<'_>) -> Vec<Observation> {
    let Some(rate) = cx.analysis.fit.errors.drift_um_per_min else { return vec![] };
    let over_run = rate * cx.test_minutes;
    vec![Observation {
        axis: None,
        values: vec![
            measured(
                "drift_um_per_min",
                rate,
                "µm/min",
                cx.analysis.fit.errors_std_err.drift_um_per_min,
            ),
            um("drift_over_test_um", over_run, None),
        ],
        magnitude: over_run.abs(),
        term: Some(Term::Drift),
        causes: None,
        remedies: vec![remedy(
            format!(
                "{over_run:.1} µm drift over a run ({rate:.2} µm/min): warm the machine up and repeat"
            ),
            Some(over_run),
            "µm",
        )],
        note: None,
    }]
}

fn tri_lobe(cx: &Context<'_>) -> Vec<Observation> {
    // The third harmonic of each run's measured trace; straightness (shared
    // by both runs) cannot make it differ between them. The measured trace,
    // not the residual, because per-run cyclic terms of long pitch would
    // take up part of it. Large reversal spikes, mirrored between the runs,
    // raise it too: it is ranked after the fitted terms.
    let runs: Vec<_> = cx.analysis.fit.model_trace.iter().collect();
    if runs.len() < 2 || !cx.full_circle {
        return vec![];
    }
    let (s0, c0) = runs[0].measured_harmonic_um(3);
    let (s1, c1) = runs[1].measured_harmonic_um(3);
    let diff = (s0 - s1).hypot(c0 - c1);
    vec![Observation {
        axis: None,
        values: vec![um("third_harmonic_difference_um", diff, None)],
        magnitude: diff,
        term: None,
        causes: None,
        remedies: vec![remedy(
            format!(
                "{diff:.2} µm of three-lobe shape differs between the runs: clean the cups and balls, \
                 reseat, repeat"
            ),
            Some(diff),
            "µm",
        )],
        note: None,
    }]
}
