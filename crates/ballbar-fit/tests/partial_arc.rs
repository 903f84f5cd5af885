//! Ground truth on partial arcs: 220° tests in ZX and YZ, placed as
//! Renishaw's vertical-plane tests are (symmetric about +A, from 250° to
//! 110°) and as the simulator's default (−20° to 200°), with one machine
//! error at a time (0.1 µm noise, seeded). Each error the arc identifies
//! comes back within 5 % + 0.3 µm (or the unit equivalent); what it does
//! not identify is not reported; nothing else reads over that tolerance.

use ballbar_data::TestPlane;
use ballbar_fit::{Analysis, AnalysisConfig, ErrorValues, Term, analyse};
use ballbar_sim::{AxisErrors, CircularTest, CyclicError, Machine, MachineErrors, simulate};

use crate::support::{near, none_over};

/// The arcs: each plane at both placements.
fn arcs() -> Vec<CircularTest> {
    let mut out = Vec::new();
    for plane in [TestPlane::Zx, TestPlane::Yz] {
        for (start, end) in [(250.0, 110.0), (-20.0, 200.0)] {
            let mut t = CircularTest {
                plane,
                start_angle_deg: start,
                end_angle_deg: end,
                ..CircularTest::zx_220()
            };
            t.sample_rate_hz = t.renishaw_rate_hz();
            out.push(t);
        }
    }
    out
}

fn analysed(errors: MachineErrors, test: &CircularTest) -> Analysis {
    let m = Machine { errors: MachineErrors { noise_um: 0.1, ..errors }, ..Machine::ideal() };
    analyse(&simulate(&m, test).unwrap(), &AnalysisConfig::default()).unwrap()
}

fn label(t: &CircularTest) -> String {
    format!("{:?} {}°→{}°", t.plane, t.start_angle_deg, t.end_angle_deg)
}

/// Everything not injected reads within 0.3 µm of zero (or the unit
/// equivalent), where reported.
#[track_caller]
fn quiet(what: &str, e: &ErrorValues, except: &[&str]) {
    let checks: [(&str, Option<f64>, f64); 13] = [
        ("squareness", e.squareness_um_per_m, 6.0),
        ("backlash_a_pos", e.backlash_a_pos_um, 0.3),
        ("backlash_a_neg", e.backlash_a_neg_um, 0.3),
        ("backlash_b_pos", e.backlash_b_pos_um, 0.3),
        ("backlash_b_neg", e.backlash_b_neg_um, 0.3),
        ("spikes_a_pos", e.reversal_spikes_a_pos_um, 0.3),
        ("spikes_a_neg", e.reversal_spikes_a_neg_um, 0.3),
        ("spikes_b_pos", e.reversal_spikes_b_pos_um, 0.3),
        ("spikes_b_neg", e.reversal_spikes_b_neg_um, 0.3),
        ("servo_mismatch_ms", e.servo_mismatch_ms, 0.036),
        ("sin4", e.sin_4_theta_um, 0.3),
        ("cyclic_a", e.cyclic_a_fwd.map(|c| c.amplitude_um), 0.3),
        ("cyclic_b", e.cyclic_b_fwd.map(|c| c.amplitude_um), 0.3),
    ];
    none_over(what, &checks, except);
}

/// The terms a partial arc never reports.
#[track_caller]
fn suppressed(what: &str, a: &Analysis) {
    let e = &a.fit.errors;
    assert!(e.scale_mismatch_um.is_none(), "{what}: scale mismatch reported");
    assert!(e.straightness_a_um.is_none() && e.straightness_b_um.is_none(), "{what}: bows");
    for t in [Term::ScaleMismatch, Term::StraightnessA, Term::StraightnessB] {
        let r = a.fit.term(t).unwrap();
        assert!(!r.identifiable && r.reason.is_some() && r.influence_um.is_none(), "{what}: {t:?}");
    }
}

#[test]
fn nothing_injected_reads_nothing() {
    for t in arcs() {
        let a = analysed(MachineErrors::default(), &t);
        quiet(&label(&t), &a.fit.errors, &[]);
        suppressed(&label(&t), &a);
        let rms = a.fit.residual_rms_um;
        assert!((rms - 0.1).abs() < 0.02, "{}: rms {rms}", label(&t));
    }
}

#[test]
fn squareness_alone() {
    for t in arcs() {
        let w = label(&t);
        let a = analysed(MachineErrors { squareness_um_per_m: 40.0, ..Default::default() }, &t);
        near(&w, a.fit.errors.squareness_um_per_m, -40.0, 6.0);
        quiet(&w, &a.fit.errors, &["squareness"]);
    }
}

#[test]
fn a_straightness_bow_does_not_bias_the_squareness() {
    // Left out of the fit, a 3 µm bow of either axis would move the
    // squareness by several µm/m on these arcs.
    for t in arcs() {
        for (a_um, b_um) in [(3.0, 0.0), (0.0, -3.0)] {
            let w = format!("{} bow A {a_um} B {b_um}", label(&t));
            let errors = MachineErrors {
                a: AxisErrors { straightness_um: a_um, ..Default::default() },
                b: AxisErrors { straightness_um: b_um, ..Default::default() },
                ..Default::default()
            };
            let a = analysed(errors, &t);
            quiet(&w, &a.fit.errors, &[]);
            suppressed(&w, &a);
        }
    }
}

#[test]
fn backlash_alone_at_the_reversals_inside_the_arc() {
    for t in arcs() {
        let w = label(&t);
        let a_axis =
            AxisErrors { backlash_pos_um: 4.0, backlash_neg_um: 2.5, ..Default::default() };
        let a = analysed(MachineErrors { a: a_axis, ..Default::default() }, &t);
        let e = &a.fit.errors;
        near(&format!("{w} backlash A +"), e.backlash_a_pos_um, 4.0, 0.3);
        // A's − end (180°) lies inside the −20°→200° arc only.
        if t.start_angle_deg < 0.0 {
            near(&format!("{w} backlash A −"), e.backlash_a_neg_um, 2.5, 0.3);
        } else {
            assert!(e.backlash_a_neg_um.is_none(), "{w}: A − is outside the arc");
        }
        quiet(&w, e, &["backlash_a"]);
        let b_axis = AxisErrors::default().with_backlash_um(3.0);
        let a = analysed(MachineErrors { b: b_axis, ..Default::default() }, &t);
        let e = &a.fit.errors;
        near(&format!("{w} backlash B +"), e.backlash_b_pos_um, 3.0, 0.3);
        if t.start_angle_deg > 0.0 {
            near(&format!("{w} backlash B −"), e.backlash_b_neg_um, 3.0, 0.3);
        }
        quiet(&w, e, &["backlash_b"]);
    }
}

/// An axis with one reversal inside the arc and the other outside it
/// keeps its nut on one flank before that reversal and on the other after
/// it, to the arc's ends: its step is fitted over the whole arc, and its
/// lost motion comes back without the bias a half-circle step has (2.92 µm
/// for 3 on the 250° → 110° ZX arc).
#[test]
fn a_lone_reversal_steps_over_the_whole_arc() {
    for t in arcs() {
        let w = label(&t);
        let lost = AxisErrors::default().with_backlash_um(3.0);
        // A's −A end (180°) is outside the 250° → 110° arcs, B's −B end
        // (270°) outside the −20° → 200° ones.
        let (axis, errors) = if t.start_angle_deg > 0.0 {
            ("A", MachineErrors { a: lost, ..Default::default() })
        } else {
            ("B", MachineErrors { b: lost, ..Default::default() })
        };
        let e = analysed(errors, &t).fit.errors;
        let (plus, minus) = if axis == "A" {
            (e.backlash_a_pos_um, e.backlash_a_neg_um)
        } else {
            (e.backlash_b_pos_um, e.backlash_b_neg_um)
        };
        assert!(minus.is_none(), "{w}: {axis}− is outside the arc");
        let got = plus.unwrap_or_else(|| panic!("{w}: {axis}+ not reported"));
        assert!((got - 3.0).abs() < 0.05, "{w}: lone {axis}+ reads {got:.3} for 3.0");
        quiet(&w, &e, &["backlash"]);
    }
}

#[test]
fn cyclic_error_alone() {
    for t in arcs() {
        let w = label(&t);
        let b_axis = AxisErrors {
            cyclic: vec![CyclicError { pitch_mm: 8.0, amplitude_um: 1.5, phase_deg: 60.0 }],
            ..Default::default()
        };
        let a = analysed(MachineErrors { b: b_axis, ..Default::default() }, &t);
        let e = &a.fit.errors;
        near(&format!("{w} pitch B"), e.cyclic_pitch_b_mm, 8.0, 0.0);
        near(&format!("{w} cyclic B fwd"), e.cyclic_b_fwd.map(|c| c.amplitude_um), 1.5, 0.3);
        near(&format!("{w} cyclic B rev"), e.cyclic_b_rev.map(|c| c.amplitude_um), 1.5, 0.3);
        quiet(&w, e, &["cyclic_b"]);
    }
}

#[test]
fn set_up_errors_alone() {
    for t in arcs() {
        let w = label(&t);
        let errors = MachineErrors {
            centre_offset_a_mm: 0.02,
            centre_offset_b_mm: -0.01,
            ..Default::default()
        };
        let a = analysed(errors, &t);
        let e = &a.fit.errors;
        near(&format!("{w} centre A"), e.centre_offset_a_um, -20.0, 0.3);
        near(&format!("{w} centre B"), e.centre_offset_b_um, 10.0, 0.3);
        quiet(&w, e, &[]);
        let a = analysed(MachineErrors { bar_length_error_um: 4.0, ..Default::default() }, &t);
        near(&format!("{w} global scale"), a.fit.errors.global_scale_um, -4.0, 0.3);
        quiet(&w, &a.fit.errors, &[]);
    }
}
