//! The steps of the error-term fit, as methods on its state ([`Fit`]):
//! each says what it reads and what it sets, and [`super::fit_planned`]
//! calls them in order.

use ballbar_data::Test;

use super::plan::{AnalysisPlan, base_shape, settle};
use super::{Kind, is_shaped, kind};
use crate::axis::{Axis, End, PerAxis};
use crate::error::FitError;
use crate::identify;
use crate::iso::RunPoints;
use crate::model::{Lag, Param, Shape, Term};
use crate::search::{Unlagged, scan_lag, scan_pitch, scan_spike_shape};
use crate::solve::{Base, Columns, Solution, Statistics, Stats, solve_with};
use crate::values::value;

/// The fit between its steps: the shape constants found so far, the
/// shaped parameters still in the model, why terms were left out, and the
/// columns with their products kept across the solves.
pub(super) struct Fit<'a, 'y> {
    plan: &'a AnalysisPlan,
    test: &'a Test,
    runs: &'a [RunPoints<'y>],
    /// The readings, µm, in the design's order.
    y: &'y [f64],
    /// The shape constants found so far (the base shape before any step).
    shape: Shape,
    /// The shaped parameters still in the model, in the plan's order (the
    /// geometry-only ones are the base's).
    extra: Vec<Param>,
    /// Terms the test does not identify, with the reason: the plan's, then
    /// each step's.
    not_identifiable: Vec<(Term, String)>,
    cache: Columns<'y>,
}

/// What the fit ends with.
pub(super) struct Final {
    /// The final solve's coefficients.
    pub sol: Solution,
    /// Its residual, µm.
    pub residual: Vec<f64>,
    /// Its standard errors, condition and columns.
    pub stats: Statistics,
    /// The shape constants found.
    pub shape: Shape,
    /// Terms the test does not identify, with the reason.
    pub not_identifiable: Vec<(Term, String)>,
    /// Set-up terms fitted but not reported (they trade with each other).
    pub flagged: Vec<(Term, String)>,
}

impl<'a, 'y> Fit<'a, 'y> {
    /// The state before the first step: the plan's shaped parameters, the
    /// base shape, and the plan's base in the column cache.
    pub(super) fn new(
        plan: &'a AnalysisPlan,
        test: &'a Test,
        runs: &'a [RunPoints<'y>],
        y: &'y [f64],
    ) -> Fit<'a, 'y> {
        let extra: Vec<Param> = plan.params.iter().copied().filter(is_shaped).collect();
        let mut cache = Columns::for_base(&plan.base);
        if let Some(near) = &plan.near {
            // The samples near each reversal as far as the spike search
            // reaches, found once per plan for the take-up zones as well.
            cache.seed_near(near);
        }
        Fit {
            plan,
            test,
            runs,
            y,
            shape: base_shape(test, &plan.config),
            extra,
            not_identifiable: plan.not_identifiable.clone(),
            cache,
        }
    }

    /// Whether a parameter of this kind is still in the model.
    pub(super) fn fits(&self, k: Kind) -> bool {
        self.extra.iter().any(|p| kind(p) == k)
    }

    /// Step 1, the base fit: the geometry-only columns with the plain
    /// backlash steps, solved twice, the second time with the take-up zone
    /// of the lost motion the first found. Sets the lost motion of the
    /// shape; returns the residual, which the pitch and lag searches
    /// score.
    pub(super) fn base_fit(&mut self) -> Result<Vec<f64>, FitError> {
        let backlash: Vec<Param> =
            self.extra.iter().copied().filter(|p| kind(p) == Kind::Backlash).collect();
        let (base, samples) = (&self.plan.base, &self.plan.samples[..]);
        // The first solve's coefficients shape the second; its products
        // are kept, so where no take-up is found the second costs the
        // residual.
        let first = solve_with(
            base,
            &backlash,
            samples,
            self.y,
            &self.shape,
            &mut self.cache,
            Stats::Coefficients,
        )?;
        take_up(&first, &mut self.shape);
        let sol = solve_with(
            base,
            &backlash,
            samples,
            self.y,
            &self.shape,
            &mut self.cache,
            Stats::Fast,
        )?;
        take_up(&sol, &mut self.shape);
        sol.residual.ok_or(FitError::Numerical { what: "the base fit's residual" })
    }

    /// Step 2, the pitch search: the cyclic pitch of each axis with cyclic
    /// terms, from the spectrum of the base residual `residual` and the
    /// runs' projections `unlagged`. Sets the pitches of the shape; an axis
    /// where none is found loses its cyclic terms, with the reason.
    /// Returns the pitches found.
    pub(super) fn search_pitches(
        &mut self,
        unlagged: Option<&Unlagged<'_>>,
        residual: &[f64],
    ) -> PerAxis<Option<f64>> {
        let config = &self.plan.config;
        // The shortest pitch keeps four samples per period where the axis
        // moves fastest.
        let n_min = self.runs.iter().map(|r| r.theta.len()).min().unwrap_or(0).max(1) as f64;
        let nyquist_mm =
            4.0 * self.test.test_radius_mm * self.test.arc().span_deg().to_radians() / n_min;
        let range = (config.pitch_range_mm.0.max(nyquist_mm), config.pitch_range_mm.1);
        let on_axis =
            |p: &Param, axis: Axis| matches!(p, Param::Cyclic { axis: a, .. } if *a == axis);
        let mut pitches: PerAxis<Option<f64>> = PerAxis::both(None);
        for axis in Axis::ALL.into_iter().filter(|_| unlagged.is_some()) {
            if let Some(un) = unlagged
                && self.extra.iter().any(|p| on_axis(p, axis))
            {
                pitches[axis] = scan_pitch(
                    axis,
                    un,
                    &self.plan.dirs,
                    &self.plan.samples,
                    residual,
                    &self.shape,
                    range,
                );
            }
            if let Some(p) = pitches[axis] {
                self.shape.pitch_mm[axis] = p;
            }
        }
        for axis in Axis::ALL {
            let fitted = self.extra.iter().any(|p| on_axis(p, axis));
            if fitted && pitches[axis].is_none() {
                let why = if range.0 >= range.1 {
                    format!(
                        "the samples are too sparse for a cyclic pitch up to {} mm (four samples a period where the axis moves fastest resolve {:.1} mm and longer)",
                        range.1, range.0
                    )
                } else {
                    format!("no cyclic pitch found between {:.1} and {} mm", range.0, range.1)
                };
                self.not_identifiable.push((Term::cyclic_error(axis), why));
            }
        }
        self.extra.retain(|p| match p {
            Param::Cyclic { axis, .. } => pitches[*axis].is_some(),
            _ => true,
        });
        pitches
    }

    /// Step 3, the lag search: the servo lag angle, by Newton's method on
    /// the base residual like the pitch, when a cyclic error is fitted: a
    /// servo axis is one lag behind its command, which shifts the phase of
    /// a cyclic error by 2π·v·T/p. Sets the lag of the shape.
    pub(super) fn search_lag(
        &mut self,
        unlagged: Option<&Unlagged<'_>>,
        residual: &[f64],
        pitches: PerAxis<Option<f64>>,
    ) {
        let max_lag_deg = self.plan.config.max_lag_deg;
        if let Some(un) = unlagged
            && max_lag_deg > 0.0
            && self.fits(Kind::Cyclic)
        {
            let radius = self.test.test_radius_mm;
            let lag_deg = scan_lag(&self.plan.dirs, un, residual, radius, pitches, max_lag_deg);
            self.shape.lag = Lag::new(lag_deg.to_radians());
        }
    }

    /// Step 4, the spike search: each axis's spike shape, by the residual
    /// of the whole model. Sets the spike shapes of the shape.
    pub(super) fn search_spikes(&mut self) -> Result<(), FitError> {
        if self.fits(Kind::Spike) {
            let config = &self.plan.config;
            self.shape.spike = scan_spike_shape(
                &self.plan.base,
                &self.extra,
                &self.plan.samples,
                self.y,
                &self.shape,
                &config.spike_widths_deg,
                &config.spike_breakaways_deg,
                &mut self.cache,
            )?;
        }
        Ok(())
    }

    /// Step 4b, on a partial arc only: each cyclic pitch refined on the
    /// whole model's residual. The scan fits the cyclic term alone to the
    /// base residual, which is its least-squares pitch where the cyclic
    /// columns are orthogonal to the others (a full circle); over part of
    /// a circle the harmonic terms absorb part of the ripple and pull the
    /// scan's pitch aside. Searched by golden section within a quarter
    /// period of phase over the diameter either side (|Δp| ≤ p²/8R), to a
    /// precision of a hundredth of a radian; the scan's pitch is kept
    /// unless the whole model fits better. Sets the pitches of the shape;
    /// returns them.
    pub(super) fn refine_pitches(
        &mut self,
        mut pitches: PerAxis<Option<f64>>,
    ) -> Result<PerAxis<Option<f64>>, FitError> {
        if self.test.arc().span_deg() >= 360.0 - 1e-9 {
            return Ok(pitches);
        }
        let radius_mm = self.test.test_radius_mm;
        let (lo_mm, hi_mm) = self.plan.config.pitch_range_mm;
        for axis in Axis::ALL {
            let Some(p0) = pitches[axis] else { continue };
            if !self.extra.iter().any(|p| matches!(p, Param::Cyclic { axis: a, .. } if *a == axis))
            {
                continue;
            }
            let half_mm = p0 * p0 / (8.0 * radius_mm);
            let cache = std::cell::RefCell::new(&mut self.cache);
            let (base, extra, samples, y) =
                (&self.plan.base, &self.extra[..], &self.plan.samples[..], self.y);
            let rss = |p: f64| -> f64 {
                let mut shape = self.shape;
                shape.pitch_mm[axis] = p;
                let mut cache = cache.borrow_mut();
                match solve_with(base, extra, samples, y, &shape, &mut cache, Stats::Fast) {
                    Ok(Solution { residual: Some(r), .. }) => r.iter().map(|e| e * e).sum(),
                    _ => f64::INFINITY,
                }
            };
            let at_scan = rss(p0);
            let (lo, hi) = ((p0 - half_mm).max(lo_mm), (p0 + half_mm).min(hi_mm));
            let (p, r) = crate::search::golden_min(&rss, lo, hi, 12);
            if r < at_scan {
                pitches[axis] = Some(p);
                self.shape.pitch_mm[axis] = p;
            }
        }
        Ok(pitches)
    }

    /// Step 5, the whole model solved once more for a last refinement of
    /// the take-up zone. Sets the lost motion of the shape where the base
    /// fit found some.
    pub(super) fn refine_take_up(&mut self) -> Result<(), FitError> {
        let sol = solve_with(
            &self.plan.base,
            &self.extra,
            &self.plan.samples,
            self.y,
            &self.shape,
            &mut self.cache,
            Stats::Coefficients,
        )?;
        if self.shape.backlash_um.values().any(|b| b > 0.0) {
            take_up(&sol, &mut self.shape);
        }
        Ok(())
    }

    /// Step 6, what the test identifies: the final solve, then a term whose
    /// columns reach too few samples, or that trades with another, is left
    /// out and the model solved again (`identify`); a full circle of an
    /// ordinary test needs no second solve. Returns the final solve with
    /// what the fit found.
    pub(super) fn identify(mut self) -> Result<Final, FitError> {
        let samples = &self.plan.samples[..];
        let mut flagged = self.plan.flagged.clone();
        let mut rebuilt: Option<Base> = None;
        let (sol, stats, residual) = loop {
            let b = rebuilt.as_ref().unwrap_or(&self.plan.base);
            let mut sol = solve_with(
                b,
                &self.extra,
                samples,
                self.y,
                &self.shape,
                &mut self.cache,
                Stats::Full,
            )?;
            let (Some(stats), Some(residual)) = (sol.stats.take(), sol.residual.take()) else {
                return Err(FitError::Numerical { what: "the final solve's statistics" });
            };
            // Only the shaped columns act locally; a smooth geometry column
            // reaches every sample of its run.
            let thin =
                sol.params.iter().enumerate().filter(|(_, p)| is_shaped(p)).find_map(|(j, p)| {
                    let n = stats.columns[j].support_up_to(identify::MIN_SUPPORT);
                    (n < identify::MIN_SUPPORT).then(|| (p.term(), identify::too_few(n)))
                });
            let s = identify::Structure {
                params: &sol.params,
                inflation: &stats.vif,
                corr: &stats.corr,
            };
            let Some((term, reason)) = thin.or_else(|| settle(&s, &mut flagged)) else {
                break (sol, stats, residual);
            };
            self.not_identifiable.push((term, reason));
            if self.extra.iter().any(|p| p.term() == term) {
                self.extra.retain(|p| p.term() != term);
            } else {
                let geometry: Vec<Param> =
                    b.params().iter().copied().filter(|p| p.term() != term).collect();
                let new = Base::new(&geometry, samples, &base_shape(self.test, &self.plan.config))?;
                self.cache = Columns::for_base(&new);
                rebuilt = Some(new);
            }
        };
        // The final design's columns are in the statistics; nothing else
        // cached is needed.
        let not_identifiable = self.not_identifiable;
        Ok(Final { sol, residual, stats, shape: self.shape, not_identifiable, flagged })
    }
}

/// Sets the lost motion at each reversal from the backlash coefficients
/// of `sol` (none where not fitted, and never negative): it shapes the
/// take-up zone of the next solve's backlash steps.
fn take_up(sol: &Solution, shape: &mut Shape) {
    for axis in Axis::ALL {
        for end in End::ALL {
            shape.backlash_um[(axis, end)] =
                value(sol, Param::Backlash { axis, end }).unwrap_or(0.0).max(0.0);
        }
    }
}
