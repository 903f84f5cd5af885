//! The error model: its parameters, their basis functions, and the recipe
//! that decides which of them a test can identify.
//!
//! Every basis function gives the radial deviation (µm) caused by one unit
//! of its parameter at a sample with angle θ (from +A towards +B), direction
//! `d` (+1 CCW, −1 CW) and time `t` (minutes from the middle of its run):
//!
//! | parameter | basis | unit |
//! |---|---|---|
//! | radius of run r | `[run = r]` | µm |
//! | centre of run r along A, B | `cos θ·[run = r]`, `sin θ·[run = r]` | µm |
//! | scale mismatch `c2` | `cos 2θ` | µm |
//! | squareness `s2` | `sin 2θ` | µm |
//! | servo mismatch `m2` | `d·sin 2θ` | µm |
//! | straightness A, B (bow δ) | `−sin 3θ/4`, `cos 3θ/4` | µm |
//! | sin 4θ `s4` (direction-dependent) | `½·d·sin 4θ` | µm |
//! | backlash A at the +A / −A reversal | `½·d·sign(sin θ)·cos θ·[cos θ ≷ 0]` (the bracket 1 over an arc that holds only this reversal of A), with the take-up zone | µm |
//! | backlash B at the +B / −B reversal | `−½·d·sign(cos θ)·sin θ·[sin θ ≷ 0]` (likewise), with the take-up zone | µm |
//! | lateral play A, B | `½·d·|cos θ|`, `½·d·|sin θ|` | µm |
//! | reversal spike A at 0° / 180°, B at 90° / 270° | `exp(−φ/φ₀)` (decay) or `(R(1 − cos φ) − b)₊/(R(1 − cos φ_b) − b)·[φ < φ_b]` (stick, b the lost motion), `φ = (d·(θ − θⱼ)) mod 2π` | µm (outward +) |
//! | cyclic A (run r) | `cos θ·sin(2π·R cos θ/p)`, `cos θ·cos(…)`, `[run = r]` | µm |
//! | cyclic B (run r) | `sin θ·sin(2π·R sin θ/p)`, `sin θ·cos(…)`, `[run = r]` | µm |
//! | drift | `t` | µm/min |
//!
//! The take-up zone: after a reversal the table stands still until the nut
//! has come back by the lost motion b, i.e. for `R·(1 − cos φ) < b`; there
//! the step basis runs from −½ to +½ as `R·(1 − cos φ)/b`. b comes from the
//! previous iteration of the fit (two refinements; exact geometry, no
//! small-angle step).
//!
//! A spike is one of two shapes, chosen per axis by the residual it leaves:
//! a decay, the servo's transient that starts at the reversal, or a stick,
//! the axis held by static friction while the other moves on (the radial
//! error grows as `R·(1 − cos φ)`) until it breaks away at `φ_b`. The
//! decay φ₀, the breakaway φ_b and the cyclic pitches p are found by
//! searches that keep the rest linear (`search/`).

use ballbar_data::Direction;
use serde::{Deserialize, Serialize};

use crate::axis::{Axis, End, PerAxis, PerReversal};
pub(crate) use crate::term::Term;

/// One column of the design: a parameter of the model (the report names
/// it by its term: `report::FittedParameter`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Param {
    /// Radius offset of one run.
    Radius {
        /// The run.
        run: Direction,
    },
    /// Centre of one run along A.
    CentreA {
        /// The run.
        run: Direction,
    },
    /// Centre of one run along B.
    CentreB {
        /// The run.
        run: Direction,
    },
    /// `c2·cos 2θ`.
    Cos2,
    /// `s2·sin 2θ`.
    Sin2,
    /// `m2·d·sin 2θ`.
    DirSin2,
    /// Straightness bow of A.
    StraightA,
    /// Straightness bow of B.
    StraightB,
    /// `½·d·sin 4θ`.
    Sin4,
    /// Backlash step at a reversal.
    Backlash {
        /// The axis.
        axis: Axis,
        /// The reversal.
        end: End,
    },
    /// Lateral play.
    LateralPlay {
        /// The axis.
        axis: Axis,
    },
    /// Reversal spike at one reversal.
    Spike {
        /// The axis.
        axis: Axis,
        /// The reversal.
        end: End,
    },
    /// Cyclic error, sine or cosine part, one run.
    Cyclic {
        /// The axis.
        axis: Axis,
        /// The run.
        run: Direction,
        /// false: sine part, true: cosine part.
        cos: bool,
    },
    /// Drift, µm/min.
    Drift,
}

impl Param {
    /// The term the parameter belongs to.
    pub fn term(self) -> Term {
        match self {
            Param::Radius { .. } => Term::Radius,
            Param::CentreA { .. } | Param::CentreB { .. } => Term::Centre,
            Param::Cos2 => Term::ScaleMismatch,
            Param::Sin2 => Term::Squareness,
            Param::DirSin2 => Term::ServoMismatch,
            Param::StraightA => Term::StraightnessA,
            Param::StraightB => Term::StraightnessB,
            Param::Sin4 => Term::Sin4Theta,
            Param::Backlash { axis, .. } => Term::backlash(axis),
            Param::LateralPlay { axis } => Term::lateral_play(axis),
            Param::Spike { axis, .. } => Term::reversal_spikes(axis),
            Param::Cyclic { axis, .. } => Term::cyclic_error(axis),
            Param::Drift => Term::Drift,
        }
    }
}

/// One sample of the fit: angle, direction, time, deviation.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sample {
    pub theta: f64,
    pub cos: f64,
    pub sin: f64,
    /// The run's `Direction::sign()`, kept as a number because the bases
    /// multiply by it in the passes over the samples.
    pub d: f64,
    pub t_min: f64,
}

impl Sample {
    #[cfg(test)]
    pub(crate) fn new(theta: f64, d: f64, t_min: f64) -> Sample {
        Sample::with_sin_cos(theta, crate::kernels::sin_cos(theta), d, t_min)
    }

    /// The same from `(sin θ, cos θ)` already known.
    pub(crate) fn with_sin_cos(theta: f64, (s, c): (f64, f64), d: f64, t_min: f64) -> Sample {
        Sample { theta, cos: c, sin: s, d, t_min }
    }

    /// cos 2θ, sin 2θ, sin 3θ, cos 3θ, sin 4θ by the multiple-angle
    /// formulas. Computed where used rather than stored: the passes over
    /// the samples are bound by the memory they read, and a basis reads
    /// one of them (the compiler computes only that one).
    #[inline(always)]
    pub(crate) fn h(&self) -> [f64; 5] {
        let (s, c) = (self.sin, self.cos);
        let (c2, s2) = (2.0 * c * c - 1.0, 2.0 * s * c);
        [c2, s2, s * (3.0 - 4.0 * s * s), c * (4.0 * c * c - 3.0), 2.0 * s2 * c2]
    }
}

/// The shape of an axis's reversal spikes (`docs/fit.md`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SpikeShape {
    /// `exp(−φ/φ₀)`: a transient that peaks at the reversal and decays.
    Decay {
        /// φ₀, degrees of travel past the reversal.
        width_deg: f64,
    },
    /// `(R·(1 − cos φ) − b)₊ / (R·(1 − cos φ_b) − b)` up to `φ_b`, then
    /// nothing: the axis, once its lost motion `b` is taken up, sticks
    /// and breaks away at `φ_b`.
    Stick {
        /// φ_b, degrees of travel past the reversal.
        breakaway_deg: f64,
    },
}

impl SpikeShape {
    /// The shape's value per unit of spike height at `phi` rad past the
    /// reversal (`0 ≤ φ < 2π`). A stick starts where the take-up of the
    /// lost motion `b_um` ends, since until then the backlash step already
    /// holds the table; from there the error grows as `R·(1 − cos φ) − b`.
    pub(crate) fn at(self, phi: f64, radius_um: f64, b_um: f64) -> f64 {
        self.on(radius_um, b_um).at(phi, || phi.cos())
    }

    /// The shape at one reversal, its constants worked out once for a
    /// column's samples.
    pub(crate) fn on(self, radius_um: f64, b_um: f64) -> SpikeAt {
        match self {
            SpikeShape::Decay { width_deg } => SpikeAt::Decay { width_rad: width_deg.to_radians() },
            SpikeShape::Stick { breakaway_deg } => {
                let b = breakaway_deg.to_radians();
                let top = radius_um * (1.0 - b.cos()) - b_um;
                SpikeAt::Stick { breakaway_rad: b, top, radius_um, b_um }
            }
        }
    }

    /// Bits that identify the column of this shape at a reversal with lost
    /// motion `b_um`, for the column cache.
    pub(crate) fn key(self, b_um: f64) -> [f64; 2] {
        match self {
            SpikeShape::Decay { width_deg } => [width_deg, -1.0],
            SpikeShape::Stick { breakaway_deg } => [breakaway_deg, b_um],
        }
    }
}

/// How many decay widths past its reversal a decaying spike reaches: there
/// `e^−18 ≈ 1.5·10⁻⁸` of its height is left, 10⁻⁶ µm of a 100 µm spike,
/// far below what a ballbar resolves; beyond it the column is zero.
pub(crate) const DECAY_REACH: f64 = 18.0;

/// A [`SpikeShape`] at one reversal ([`SpikeShape::on`]).
#[derive(Clone, Copy, Debug)]
pub(crate) enum SpikeAt {
    Decay { width_rad: f64 },
    Stick { breakaway_rad: f64, top: f64, radius_um: f64, b_um: f64 },
}

impl SpikeAt {
    /// [`SpikeShape::at`] at `phi`, `cos_phi` giving cos φ (a stick's
    /// travel needs it; callers that keep it pass it in).
    #[inline]
    pub(crate) fn at(self, phi: f64, cos_phi: impl FnOnce() -> f64) -> f64 {
        match self {
            // Exactly zero past DECAY_REACH widths, so the column is zero
            // away from its reversal and the searches skip those rows.
            SpikeAt::Decay { width_rad } => {
                let x = phi / width_rad;
                if x > DECAY_REACH { 0.0 } else { (-x).exp() }
            }
            SpikeAt::Stick { breakaway_rad, top, radius_um, b_um } => {
                if phi >= breakaway_rad {
                    return 0.0;
                }
                if top > 0.0 { (radius_um * (1.0 - cos_phi()) - b_um).max(0.0) / top } else { 0.0 }
            }
        }
    }
}

/// The servo lag angle with its sine and cosine, so that the lagged
/// position comes from the angle-addition formulas without trigonometry
/// per sample.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Lag {
    pub rad: f64,
    cos: f64,
    sin: f64,
}

impl Lag {
    pub(crate) fn new(rad: f64) -> Lag {
        Lag { rad, cos: rad.cos(), sin: rad.sin() }
    }

    /// `(cos φ, sin φ)`.
    pub(crate) fn cos_sin(self) -> (f64, f64) {
        (self.cos, self.sin)
    }

    /// `(cos(θ − dφ), sin(θ − dφ))` at a sample, by angle addition
    /// (d = ±1): where the table is when its command is at θ. Every lagged
    /// column and search takes the angle from here.
    #[inline]
    pub(crate) fn turn(self, s: &Sample) -> (f64, f64) {
        if self.rad == 0.0 {
            return (s.cos, s.sin);
        }
        let (c, sn) = (self.cos, s.d * self.sin);
        (s.cos * c + s.sin * sn, s.sin * c - s.cos * sn)
    }
}

/// Values that some basis functions need besides the sample.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Shape {
    pub radius_mm: f64,
    /// The spike shape of each axis.
    pub spike: PerAxis<SpikeShape>,
    /// The servo lag as an angle of travel, rad: the table is where the
    /// command was `φ_lag` earlier, so a cyclic error, bound to the axis
    /// position, is seen at `θ − d·φ_lag`. (The reversal terms are left at
    /// the commanded angle, as Renishaw's are: on the shared file lagging
    /// them too moved A's backlash further from Renishaw's value.)
    pub lag: Lag,
    pub pitch_mm: PerAxis<f64>,
    /// Lost motion (µm) at each reversal from the previous iteration, which
    /// shapes the take-up zone of the backlash step.
    pub backlash_um: PerReversal<f64>,
    /// The axes whose one reversal inside the arc steps over the whole arc
    /// ([`whole_arc_steps`]), not over its own half of the circle.
    pub whole_step: PerAxis<bool>,
}

/// For each axis, whether its backlash step holds over the whole data arc:
/// when the arc holds one of its reversals (with room either side) and not
/// the other at all, the nut never changes flank elsewhere, so the table
/// sits on one side of the play before that reversal and on the other after
/// it, all the way to the arc's ends (`docs/fit.md`, "Backlash").
pub(crate) fn whole_arc_steps(start_deg: f64, span_deg: f64) -> PerAxis<bool> {
    let mut out = PerAxis::both(false);
    for axis in Axis::ALL {
        let [plus, minus] = End::ALL.map(|end| axis.reversal_rad(end));
        let inside = |at: f64| covers(start_deg, span_deg, at, REVERSAL_MARGIN_DEG);
        let touched = |at: f64| covers(start_deg, span_deg, at, 0.0);
        out[axis] = (inside(plus) && !touched(minus)) || (inside(minus) && !touched(plus));
    }
    out
}

/// Whether a sample travelling the direction of sign `d` (the samples'
/// `d`: +1 CCW, −1 CW) belongs to `run`: a run's own columns are zero on
/// the other run's samples.
#[inline]
pub(crate) fn in_run(run: Direction, d: f64) -> bool {
    (run == Direction::Ccw) == (d > 0.0)
}

/// The sign of `v`, zero at zero (the step of a backlash column is zero
/// exactly where the other axis's projection is, as `basis` defines it).
#[inline]
pub(crate) fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The axis error per unit of lost motion at a reversal, with the take-up
/// zone: after the reversal the table stands still until the nut has come
/// back by the lost motion `b`, which takes `R·(1 − cos φ) = b`.
fn backlash_error(s: &Sample, axis: Axis, end: End, shape: &Shape) -> f64 {
    // The step basis: the table lags the nut by half the lost motion.
    let e = match axis {
        Axis::A => 0.5 * s.d * sign(s.sin),
        Axis::B => -0.5 * s.d * sign(s.cos),
    };
    let b = shape.backlash_um[(axis, end)];
    if b <= 0.0 {
        return e;
    }
    let at = axis.reversal_rad(end);
    let phi = wrap_tau(s.d * (s.theta - at) + std::f64::consts::PI) - std::f64::consts::PI;
    let radius_um = shape.radius_mm * 1000.0;
    // 1 − cos φ ≥ 2(φ/π)² on [0, π]: past that bound the take-up is over,
    // and most samples skip the cosine.
    let maybe = phi >= 0.0 && 2.0 * radius_um * (phi / std::f64::consts::PI).powi(2) < b;
    let travel_um = if maybe { radius_um * (1.0 - phi.cos()) } else { f64::INFINITY };
    if phi >= 0.0 && travel_um < b {
        // Still taking up the play: from the value before the reversal to
        // the value after it, which is ½ at the + end and −½ at the − end
        // in either direction. Decided by φ, so a sample exactly at the
        // reversal is "not yet moved".
        let after = 0.5 * end.sign();
        -after + 2.0 * after * travel_um / b
    } else {
        e
    }
}

/// 1 where the backlash step of the reversal at `end` acts, from the axis's
/// own projection `own`: its half of the circle, or the whole arc.
#[inline(always)]
pub(crate) fn step_side(own: f64, end: End, whole: bool) -> f64 {
    if whole || (own != 0.0 && (own > 0.0) == (end == End::Plus)) { 1.0 } else { 0.0 }
}

/// The travel past a reversal, rad in `[0, 2π)`, in the run's direction.
pub(crate) fn spike_phi(axis: Axis, end: End, s: &Sample) -> f64 {
    wrap_tau(s.d * (s.theta - axis.reversal_rad(end)))
}

/// `x.rem_euclid(2π)`, bit for bit ([`wrap`]).
#[inline]
pub(crate) fn wrap_tau(x: f64) -> f64 {
    wrap(x, std::f64::consts::TAU)
}

/// `x.rem_euclid(period)`, bit for bit, without the division for
/// |x| < 2·period (every angle of a test): there `x − period` is exact
/// (Sterbenz), so the remainder is what `fmod` would give.
#[inline]
pub(crate) fn wrap(x: f64, period: f64) -> f64 {
    let r = if x.abs() < period {
        x
    } else if x.abs() < 2.0 * period {
        // fmod's zero keeps the sign of x.
        let r = x - period.copysign(x);
        if r == 0.0 { 0.0f64.copysign(x) } else { r }
    } else {
        return x.rem_euclid(period);
    };
    if r < 0.0 { r + period } else { r }
}

/// The basis function of a parameter at a sample. Always inlined, so that
/// a loop over the samples for one constant kind ([`crate::solve`]'s
/// `column`) resolves the match once, not per sample (a call per sample
/// costs four times the evaluation).
#[inline(always)]
pub(crate) fn basis(p: Param, s: &Sample, shape: &Shape) -> f64 {
    let run = |run: Direction| if in_run(run, s.d) { 1.0 } else { 0.0 };
    // The cyclic terms see the sample where the table actually is (the
    // harmonics they do not use are left as they are).
    let lagged;
    let s = if shape.lag.rad != 0.0 && matches!(p, Param::Cyclic { .. }) {
        let (cos, sin) = shape.lag.turn(s);
        lagged = Sample { theta: s.theta - s.d * shape.lag.rad, cos, sin, ..*s };
        &lagged
    } else {
        s
    };
    match p {
        Param::Radius { run: r } => run(r),
        Param::CentreA { run: r } => s.cos * run(r),
        Param::CentreB { run: r } => s.sin * run(r),
        Param::Cos2 => s.h()[0],
        Param::Sin2 => s.h()[1],
        Param::DirSin2 => s.d * s.h()[1],
        Param::StraightA => -s.h()[2] / 4.0,
        Param::StraightB => s.h()[3] / 4.0,
        Param::Sin4 => 0.5 * s.d * s.h()[4],
        Param::Backlash { axis: Axis::A, end } => {
            let side = step_side(s.cos, end, shape.whole_step[Axis::A]);
            backlash_error(s, Axis::A, end, shape) * s.cos * side
        }
        Param::Backlash { axis: Axis::B, end } => {
            let side = step_side(s.sin, end, shape.whole_step[Axis::B]);
            backlash_error(s, Axis::B, end, shape) * s.sin * side
        }
        Param::LateralPlay { axis: Axis::A } => 0.5 * s.d * s.cos.abs(),
        Param::LateralPlay { axis: Axis::B } => 0.5 * s.d * s.sin.abs(),
        Param::Spike { axis, end } => {
            let phi = spike_phi(axis, end, s);
            let b = shape.backlash_um[(axis, end)];
            shape.spike[axis].at(phi, shape.radius_mm * 1000.0, b)
        }
        Param::Cyclic { axis, run: r, cos } => {
            // Zero on the other run; skip its trigonometry.
            if run(r) == 0.0 {
                return 0.0;
            }
            let (proj, pos) = match axis {
                Axis::A => (s.cos, shape.radius_mm * s.cos),
                Axis::B => (s.sin, shape.radius_mm * s.sin),
            };
            let arg = std::f64::consts::TAU * pos / shape.pitch_mm[axis];
            let (sin, cos_) = crate::kernels::sin_cos(arg);
            proj * if cos { cos_ } else { sin }
        }
        Param::Drift => s.t_min,
    }
}

/// The sine and cosine columns of one axis's cyclic error on `run`
/// together, the trigonometry vectorised: the same values as [`basis`]
/// gives for `Param::Cyclic { axis, run, cos: false / true }`.
pub(crate) fn cyclic_columns(
    axis: Axis,
    run: Direction,
    samples: &[Sample],
    shape: &Shape,
) -> (Vec<f64>, Vec<f64>) {
    let n = samples.len();
    // The run's samples are consecutive (as the design lays them out);
    // samples of the other run inside its range are left at zero.
    let on_run = |s: &Sample| in_run(run, s.d);
    let lo = samples.iter().position(on_run).unwrap_or(n);
    let hi = samples.iter().rposition(on_run).map_or(lo, |i| i + 1);
    let of_run = &samples[lo..hi];
    let pitch = shape.pitch_mm[axis];
    let (mut proj, mut arg): (Vec<f64>, Vec<f64>) = of_run
        .iter()
        .map(|s| {
            let (c, sn) = shape.lag.turn(s);
            let pr = if axis == Axis::A { c } else { sn };
            (pr, std::f64::consts::TAU * (shape.radius_mm * pr) / pitch)
        })
        .unzip();
    // Samples of one run only (the cache passes a run's window): the
    // columns are the products made in place, no zeros to fill.
    if hi - lo == n
        && of_run.iter().all(on_run)
        && crate::kernels::times_sin_cos(&mut arg, &mut proj)
    {
        return (proj, arg);
    }
    let (mut sin_col, mut cos_col) = (vec![0.0; n], vec![0.0; n]);
    let (mut sv, mut cv) = (vec![0.0; arg.len()], vec![0.0; arg.len()]);
    crate::kernels::sin_cos_slice(&arg, &mut sv, &mut cv);
    for (j, s) in of_run.iter().enumerate() {
        if on_run(s) {
            sin_col[lo + j] = proj[j] * sv[j];
            cos_col[lo + j] = proj[j] * cv[j];
        }
    }
    (sin_col, cos_col)
}

/// The recipe: which parameters a test can identify, and why the others
/// are left out. Pure data, decided before any numerics.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Recipe {
    /// The parameters fitted, in column order.
    pub params: Vec<Param>,
    /// Terms left out, with the reason.
    pub not_identifiable: Vec<(Term, String)>,
    /// Terms fitted (among `params`) but not reported, with the reason: on
    /// a partial arc the straightness bows, which would bias the squareness
    /// if left out, but whose values the arc does not pin down.
    pub withheld: Vec<(Term, String)>,
}

/// The room a reversal term needs on each side of its reversal inside the
/// data arc, degrees.
const REVERSAL_MARGIN_DEG: f64 = 10.0;

/// True when angle `at` (rad) lies inside the data arc with `margin` on
/// both sides.
fn covers(start_deg: f64, span_deg: f64, at_rad: f64, margin_deg: f64) -> bool {
    if span_deg >= 360.0 - 1e-9 {
        return true;
    }
    let rel = (at_rad.to_degrees() - start_deg).rem_euclid(360.0);
    rel >= margin_deg && rel <= span_deg - margin_deg
}

/// Decides the parameters for a test with these runs and this arc.
pub(crate) fn recipe(
    dirs: &[Direction],
    start_deg: f64,
    span_deg: f64,
    wanted: &dyn Fn(Term) -> bool,
) -> Recipe {
    let full = span_deg >= 360.0 - 1e-9;
    let both = dirs.contains(&Direction::Ccw) && dirs.contains(&Direction::Cw);
    let mut params = Vec::new();
    let mut out: Vec<(Term, String)> = Vec::new();
    for &run in dirs {
        params.push(Param::Radius { run });
        params.push(Param::CentreA { run });
        params.push(Param::CentreB { run });
    }
    let mut add = |term: Term, ps: Vec<Param>, why_not: Option<String>| {
        if !wanted(term) {
            return;
        }
        match why_not {
            Some(w) => out.push((term, w)),
            None if ps.is_empty() => {}
            None => params.extend(ps),
        }
    };
    let partial = (!full)
        .then(|| "not identifiable on a partial arc (suppressed as Renishaw does)".to_string());
    let mut withheld = Vec::new();
    add(Term::ScaleMismatch, vec![Param::Cos2], partial.clone());
    add(Term::Squareness, vec![Param::Sin2], None);
    let one_run = (!both).then(|| "needs both a CCW and a CW run".to_string());
    add(Term::ServoMismatch, vec![Param::DirSin2], one_run.clone());
    // On a partial arc the bows are fitted, so that the squareness, the
    // centre and sin 4θ are not biased by them (their third harmonics are
    // not orthogonal to those terms over part of a circle), but not
    // reported: Renishaw fits them too and marks them invalid.
    add(Term::StraightnessA, vec![Param::StraightA], None);
    add(Term::StraightnessB, vec![Param::StraightB], None);
    if !full {
        for t in [Term::StraightnessA, Term::StraightnessB] {
            if wanted(t) {
                let why = "fitted, so that it does not bias the squareness and the centre, but not reported on a partial arc (Renishaw marks it invalid too)";
                withheld.push((t, why.to_string()));
            }
        }
    }
    // Direction-dependent, like the servo mismatch: one run alone cannot
    // tell it from a geometric sin 4θ.
    add(Term::Sin4Theta, vec![Param::Sin4], one_run.clone());
    // Reversal terms need the reversal inside the arc, with room either side.
    for axis in Axis::ALL {
        let ends: Vec<End> = End::ALL
            .into_iter()
            .filter(|&end| covers(start_deg, span_deg, axis.reversal_rad(end), REVERSAL_MARGIN_DEG))
            .collect();
        let none =
            ends.is_empty().then(|| "no reversal of this axis inside the data arc".to_string());
        let backlash = ends.iter().map(|&end| Param::Backlash { axis, end }).collect();
        add(Term::backlash(axis), backlash, none.clone());
        let spikes = ends.iter().map(|&end| Param::Spike { axis, end }).collect();
        add(Term::reversal_spikes(axis), spikes, none.clone());
        let play = vec![Param::LateralPlay { axis }];
        add(Term::lateral_play(axis), play, partial.clone().or(one_run.clone()));
    }
    for axis in Axis::ALL {
        let ps = dirs
            .iter()
            .flat_map(|&run| [false, true].map(|cos| Param::Cyclic { axis, run, cos }))
            .collect();
        add(Term::cyclic_error(axis), ps, None);
    }
    add(Term::Drift, vec![Param::Drift], None);
    Recipe { params, not_identifiable: out, withheld }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lone_reversal_steps_over_the_whole_arc() {
        let whole = |start, span| whole_arc_steps(start, span).into_array();
        assert_eq!(whole(45.0, 360.0), [false, false]);
        // Renishaw's vertical arcs: +A at 0° inside, −A at 180° outside.
        assert_eq!(whole(250.0, 220.0), [true, false]);
        // −20° → 200°: +B at 90° inside, −B at 270° outside.
        assert_eq!(whole(-20.0, 220.0), [false, true]);
        // −95° → 125°: −B at 270° inside the arc but too near its start to
        // be fitted; B still changes flank there, so its +B step keeps its
        // half. A's −A end is outside.
        assert_eq!(whole(-95.0, 220.0), [true, false]);
    }

    #[test]
    fn wrap_tau_is_rem_euclid_bit_for_bit() {
        let tau = std::f64::consts::TAU;
        let edges = [0.0, -0.0, tau, -tau, 2.0 * tau, -2.0 * tau, 1e-300, -1e-300, 40.0, -40.0];
        let xs = (-300_000..=300_000).map(|i| i as f64 * 5.3e-5).chain(edges).chain(
            edges
                .iter()
                .flat_map(|e| [f64::from_bits(e.to_bits() + 1), e.next_down(), e.next_up()]),
        );
        for x in xs {
            assert_eq!(wrap_tau(x).to_bits(), x.rem_euclid(tau).to_bits(), "at {x:e}");
        }
    }

    #[test]
    fn full_circle_recipe_has_every_term() {
        let r = recipe(&Direction::ALL, 45.0, 360.0, &|_| true);
        assert!(r.not_identifiable.is_empty() && r.withheld.is_empty());
        assert_eq!(r.params.len(), 6 + 6 + 4 + 4 + 2 + 8 + 1);
    }

    #[test]
    fn partial_arc_recipe_leaves_out_what_it_cannot_see() {
        // 220° from −20°: A reverses at 0° and 180°, B only at 90°.
        let r = recipe(&Direction::ALL, -20.0, 220.0, &|_| true);
        let out: Vec<Term> = r.not_identifiable.iter().map(|x| x.0).collect();
        assert!(out.contains(&Term::ScaleMismatch) && !r.params.contains(&Param::Cos2));
        // The bows are fitted, so they do not bias the squareness, but
        // withheld from the report.
        let withheld: Vec<Term> = r.withheld.iter().map(|x| x.0).collect();
        assert_eq!(withheld, [Term::StraightnessA, Term::StraightnessB]);
        assert!(r.params.contains(&Param::StraightA) && r.params.contains(&Param::StraightB));
        assert!(!out.contains(&Term::StraightnessA));
        assert!(r.params.contains(&Param::Backlash { axis: Axis::B, end: End::Plus }));
        assert!(!r.params.contains(&Param::Backlash { axis: Axis::B, end: End::Minus }));
        assert!(r.params.contains(&Param::Spike { axis: Axis::A, end: End::Minus }));
    }

    #[test]
    fn cyclic_columns_equal_the_basis_bit_for_bit() {
        let samples: Vec<Sample> = (0..400)
            .map(|i| {
                let d = if i < 200 { 1.0 } else { -1.0 };
                Sample::new(0.7 + i as f64 * 0.0314, d, i as f64 * 0.01)
            })
            .collect();
        for lag in [0.0, 0.004] {
            let shape = Shape {
                radius_mm: 150.0,
                spike: PerAxis::both(SpikeShape::Decay { width_deg: 1.0 }),
                lag: Lag::new(lag),
                pitch_mm: PerAxis::new(5.0, 7.3),
                backlash_um: PerReversal::all(0.0),
                whole_step: PerAxis::both(false),
            };
            for axis in Axis::ALL {
                for run in Direction::ALL {
                    let (sc, cc) = cyclic_columns(axis, run, &samples, &shape);
                    for (i, smp) in samples.iter().enumerate() {
                        let b = |cos| basis(Param::Cyclic { axis, run, cos }, smp, &shape);
                        assert_eq!(sc[i].to_bits(), b(false).to_bits(), "sin at {i}");
                        assert_eq!(cc[i].to_bits(), b(true).to_bits(), "cos at {i}");
                    }
                    // The columns of the run's own window (made in place)
                    // are the same bits.
                    let lo = if run == Direction::Ccw { 0 } else { 200 };
                    let (ws, wc) = cyclic_columns(axis, run, &samples[lo..lo + 200], &shape);
                    for j in 0..200 {
                        assert_eq!(ws[j].to_bits(), sc[lo + j].to_bits(), "window sin at {j}");
                        assert_eq!(wc[j].to_bits(), cc[lo + j].to_bits(), "window cos at {j}");
                    }
                }
            }
        }
    }

    #[test]
    fn one_run_cannot_separate_direction_terms() {
        let r = recipe(&[Direction::Ccw], 0.0, 360.0, &|_| true);
        let out: Vec<Term> = r.not_identifiable.iter().map(|x| x.0).collect();
        assert!(out.contains(&Term::ServoMismatch) && out.contains(&Term::LateralPlayA));
        assert!(out.contains(&Term::Sin4Theta));
        assert!(r.params.contains(&Param::Backlash { axis: Axis::A, end: End::Plus }));
    }
}
