//! The reversal windows of a test: each run's readings (overshoot
//! included) around one axis's reversals, with φ = d·(θ − θⱼ) the angle
//! past the reversal.

use ballbar_data::{Direction, Test};

use super::{PlaneAxis, ReversalEnd, ReversalWindow};
use crate::machine::CyclicError;

/// The commanded angle of an axis's reversal, degrees: where its
/// component of the circle turns.
pub fn reversal_angle_deg(axis: PlaneAxis, end: ReversalEnd) -> f64 {
    match (axis, end) {
        (PlaneAxis::A, ReversalEnd::Plus) => 0.0,
        (PlaneAxis::A, ReversalEnd::Minus) => 180.0,
        (PlaneAxis::B, ReversalEnd::Plus) => 90.0,
        (PlaneAxis::B, ReversalEnd::Minus) => 270.0,
    }
}

/// One pass of a run past a reversal: its samples in the window, and
/// whether the run reaches beyond the window on either side.
#[derive(Default)]
struct Pass {
    turn: i64,
    phi: Vec<f64>,
    measured: Vec<f64>,
    before: bool,
    after: bool,
}

/// The windows `from_deg ≤ φ ≤ to_deg` around `axis`'s reversals in each
/// run of `test` that covers them whole; `cyclic(direction)` gives the A
/// and B cyclic errors of a run. A window the run does not reach on both
/// sides is left out.
pub fn reversal_windows(
    test: &Test,
    axis: PlaneAxis,
    from_deg: f64,
    to_deg: f64,
    cyclic: impl Fn(Direction) -> [Vec<CyclicError>; 2],
) -> Vec<ReversalWindow> {
    let arc = test.arc();
    let mut out = Vec::new();
    for run in &test.runs {
        let d = run.direction().sign();
        let readings = run.readings_mm();
        for end in [ReversalEnd::Plus, ReversalEnd::Minus] {
            let theta_j = reversal_angle_deg(axis, end);
            // A run with long overshoot arcs passes a reversal more than
            // once: one window for each pass, told apart by the turn.
            let mut passes: Vec<Pass> = Vec::new();
            for (i, r) in readings.iter().enumerate() {
                let psi = d * (run.angle_of_deg(i, arc) - theta_j);
                let turn = (psi / 360.0).round();
                let p = psi - 360.0 * turn;
                let turn = turn as i64;
                let k = match passes.iter().position(|w| w.turn == turn) {
                    Some(k) => k,
                    None => {
                        passes.push(Pass { turn, ..Pass::default() });
                        passes.len() - 1
                    }
                };
                let w = &mut passes[k];
                w.before |= p < from_deg;
                w.after |= p > to_deg;
                if (from_deg..=to_deg).contains(&p) {
                    w.phi.push(p);
                    w.measured.push(r * 1e3);
                }
            }
            for Pass { phi, measured, before, after, .. } in passes {
                if !(before && after) || phi.len() < 3 || phi.windows(2).any(|w| w[1] <= w[0]) {
                    continue;
                }
                out.push(ReversalWindow {
                    direction: run.direction(),
                    reversal_angle_deg: theta_j,
                    end,
                    past_reversal_deg: phi,
                    measured_um: measured,
                    cyclic: cyclic(run.direction()),
                });
            }
        }
    }
    out
}
