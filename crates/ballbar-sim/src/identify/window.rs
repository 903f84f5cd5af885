//! The model of one reversal window: the simulator's own axis
//! ([`AxisSim`], the drive with its friction) follows the circle's command
//! through the reversal, its nut through a play of the lost motion, and the
//! bar reads the table with the other axis on its commanded path one lag
//! behind, both with the cyclic errors given (`docs/identification.md`,
//! "The trace fit").

use crate::drive::{AxisSim, ServoAxis};
use crate::machine::CyclicError;

use super::{PlaneAxis, ReversalWindow};

/// How far before the window's first sample the axis starts, degrees of
/// travel: it starts at rest, and its transient must be gone by then.
pub(super) const LEAD_IN_DEG: f64 = 8.0;
/// The longest sub-step of the window's integration, s: the positions are
/// interpolated linearly between sub-steps, as the simulator does.
const MAX_SUB_STEP_S: f64 = 5e-4;

/// What the window model takes from the test.
#[derive(Clone, Debug)]
pub(super) struct Geometry {
    pub(super) radius_mm: f64,
    pub(super) omega_rad_per_s: f64,
    pub(super) axis: PlaneAxis,
    /// The other axis's lag behind its command, s.
    pub(super) other_lag_s: f64,
}

/// The drive parameters of one evaluation.
#[derive(Clone, Copy, Debug)]
pub(super) struct Drive {
    pub(super) k_per_s: f64,
    /// K2·Kg·M_s / K: the following error that breaks the axis away, µm.
    pub(super) breakaway_error_um: f64,
    /// The lost motion at the window's reversal, µm.
    pub(super) lost_motion_um: f64,
    /// When the controller samples, s after the reversal (mod its period).
    pub(super) tick_s: f64,
}

/// The axis of `base` with its loop gain and static friction set to
/// `drive`'s: Kp scaled to give K, M_s = K·e_s/(K2·Kg), Coulomb friction
/// kept below it.
pub(super) fn servo(base: &ServoAxis, drive: &Drive) -> ServoAxis {
    let mut axis = base.clone();
    let d = base.params.derived();
    axis.controller.kp = base.params.kp_for_loop_gain(drive.k_per_s);
    let ms = drive.k_per_s * drive.breakaway_error_um.max(0.0) * 1e-6
        / (d.k2_rad_per_n_m_s * d.kg_m_per_rad);
    axis.friction.static_nm = ms;
    axis.friction.coulomb_nm = base.friction.coulomb_nm.min(ms);
    axis
}

/// The modelled radial deviation at each of the window's samples, µm.
pub(super) fn evaluate(
    base: &ServoAxis,
    geometry: &Geometry,
    window: &ReversalWindow,
    drive: &Drive,
) -> Vec<f64> {
    let axis = servo(base, drive);
    let r = geometry.radius_mm;
    let w = geometry.omega_rad_per_s;
    let d = window.direction.sign();
    let theta_j = window.reversal_angle_deg.to_radians();
    // Time from the reversal of each sample: the samples carry their
    // commanded angle, and the feed is constant through the window.
    let times: Vec<f64> = window.past_reversal_deg.iter().map(|phi| phi.to_radians() / w).collect();
    let Some(&first) = times.first() else { return Vec::new() };
    let last = times.last().copied().unwrap_or(first);
    let period = axis.params.sampling_period_s;
    let t0 = first - LEAD_IN_DEG.to_radians() / w;
    // The first controller sample on the grid `tick_s + k·T`.
    let t0 = drive.tick_s + period * ((t0 - drive.tick_s) / period).floor();
    let theta = |t: f64| theta_j + d * w * t;
    let own = |t: f64| match geometry.axis {
        PlaneAxis::A => r * theta(t).cos(),
        PlaneAxis::B => r * theta(t).sin(),
    };
    let other = |t: f64| {
        let th = theta(t - geometry.other_lag_s);
        match geometry.axis {
            PlaneAxis::A => r * th.sin(),
            PlaneAxis::B => r * th.cos(),
        }
    };
    let n_sub = (period / MAX_SUB_STEP_S).ceil().max(1.0);
    let h = period / n_sub;
    let n_sub = n_sub as usize;
    // A divergence cannot happen within a window's metres-free travel; the
    // bound only keeps a wild trial of the optimiser finite.
    let mut sim = AxisSim::new(&axis, own(t0) * 1e-3, r * 1e-3);
    let half_play_mm = 0.5 * drive.lost_motion_um.max(0.0) * 1e-3;
    let mut table = sim.position_m() * 1e3;
    let mut out = Vec::with_capacity(times.len());
    let mut next = 0;
    let mut t = t0;
    let mut step = 0usize;
    let (own_cyclic, other_cyclic) = match geometry.axis {
        PlaneAxis::A => (&window.cyclic[0], &window.cyclic[1]),
        PlaneAxis::B => (&window.cyclic[1], &window.cyclic[0]),
    };
    while next < times.len() && t <= last + h {
        if step.is_multiple_of(n_sub) && sim.sample(t, own(t) * 1e-3).is_err() {
            // A trial so wild that the axis ran away: the rest of the
            // window reads as the last table position.
            break;
        }
        sim.advance(h);
        let before = table;
        let nut = sim.position_m() * 1e3;
        table = table.clamp(nut - half_play_mm, nut + half_play_mm);
        let t1 = t + h;
        while next < times.len() && times[next] <= t1 {
            let f = ((times[next] - t) / h).clamp(0.0, 1.0);
            let u = before + f * (table - before);
            out.push(reading_um(r, u, other(times[next]), own_cyclic, other_cyclic, geometry.axis));
            next += 1;
        }
        t = t1;
        step += 1;
    }
    while out.len() < times.len() {
        let tt = times[out.len()];
        out.push(reading_um(r, table, other(tt), own_cyclic, other_cyclic, geometry.axis));
    }
    out
}

/// The bar's reading for the reversing axis's table at `own_mm` and the
/// other at `other_mm` (from the programmed centre), µm.
fn reading_um(
    r: f64,
    own_mm: f64,
    other_mm: f64,
    own_cyclic: &[CyclicError],
    other_cyclic: &[CyclicError],
    axis: PlaneAxis,
) -> f64 {
    let p = own_mm + cyclic_mm(own_mm, own_cyclic);
    let q = other_mm + cyclic_mm(other_mm, other_cyclic);
    let (u, w) = match axis {
        PlaneAxis::A => (p, q),
        PlaneAxis::B => (q, p),
    };
    (u.hypot(w) - r) * 1e3
}

/// `Σ A·sin(2π·x/p + φ)`, mm, as the simulator applies it.
fn cyclic_mm(x_mm: f64, cyclic: &[CyclicError]) -> f64 {
    cyclic
        .iter()
        .map(|c| {
            c.amplitude_um
                * 1e-3
                * (std::f64::consts::TAU * x_mm / c.pitch_mm + c.phase_deg.to_radians()).sin()
        })
        .sum()
}
