//! The analysis of a test, step by step: the runs read ([`runs`]), the
//! plan for their geometry ([`plan`]), the ISO evaluation, the error-term
//! fit ([`steps`]) and the report ([`crate::influence`],
//! [`crate::values`]).
//!
//! The steps, in order (1 to 6 are methods of [`steps::Fit`], 7 is the end
//! of [`fit_planned`]):
//!
//! 1. **Base fit**: the geometry-only columns (factored once in the plan)
//!    with the plain backlash steps, solved twice, the second time with the
//!    take-up zone of the lost motion the first found.
//! 2. **Pitch search**: each axis's cyclic pitch from the spectrum of the
//!    base residual; an axis with none loses its cyclic terms.
//! 3. **Lag search**: the servo lag, scored on the base residual like the
//!    pitch. The base residual is not read after this step.
//! 4. **Spike search**: each axis's spike shape, by the residual of the
//!    whole model.
//! 5. **Take-up refinement**: the whole model solved for a last lost
//!    motion.
//! 6. **Identifiability**: the final solve; a term whose columns reach too
//!    few samples or that trades with another is left out and the model
//!    solved again.
//! 7. **Report**: each term's contribution, influence, ranking and what-if
//!    ([`crate::influence`]), the error values in Renishaw's conventions
//!    ([`crate::values`]), the model traces and the parameters.
//!
//! Adding a parameter to the model (its `Param`, `Term`, basis and recipe
//! in `model.rs`; a new term's priority and words in `identify.rs`; its
//! Renishaw feature in `renishaw.rs`) takes, here, three edits:
//!
//! - its arm in [`kind`], which says which step shapes its column (the
//!   match has no catch-all, so the compiler asks for it);
//! - its field in [`crate::ErrorValues`] (`report.rs`);
//! - the line that derives it in [`crate::values::error_values`] (the
//!   struct is built whole, so the compiler asks for it).
//!
//! The steps, the influence, ranking and what-if, and the identifiability
//! loop read every parameter from the fit and need no edit. Only a column shaped by a new kind of
//! constant found from the data takes more: a [`Kind`] for it and its search,
//! a method of [`steps::Fit`] called from [`fit_planned`].

mod plan;
mod runs;
mod steps;

use ballbar_data::Test;

pub use plan::AnalysisPlan;
pub(crate) use runs::run_points;

use crate::config::AnalysisConfig;
use crate::error::FitError;
use crate::influence::{Inputs, term_reports};
use crate::iso::{RunPoints, evaluate};
use crate::model::Param;
use crate::report::{Analysis, FitReport, FittedParameter, ModelTrace};
use crate::search::Unlagged;
use crate::values::{error_values, positional_tolerance, withhold_flagged};

/// Which step shapes a parameter's column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// Made from the geometry alone: in the plan's factored base.
    Geometry,
    /// A backlash step, whose take-up zone the lost motion found shapes
    /// (steps 1 and 5).
    Backlash,
    /// A cyclic error, shaped by the pitch (step 2) and the lag (step 3).
    Cyclic,
    /// A reversal spike, shaped by the spike search (step 4).
    Spike,
}

/// The kind of a parameter's column.
fn kind(p: &Param) -> Kind {
    match p {
        Param::Radius { .. }
        | Param::CentreA { .. }
        | Param::CentreB { .. }
        | Param::Cos2
        | Param::Sin2
        | Param::DirSin2
        | Param::StraightA
        | Param::StraightB
        | Param::Sin4
        | Param::LateralPlay { .. }
        | Param::Drift => Kind::Geometry,
        Param::Backlash { .. } => Kind::Backlash,
        Param::Cyclic { .. } => Kind::Cyclic,
        Param::Spike { .. } => Kind::Spike,
    }
}

/// Columns whose shape depends on constants found from the data.
fn is_shaped(p: &Param) -> bool {
    kind(p) != Kind::Geometry
}

/// Analyses a test: ISO evaluation and the error-term fit.
pub(crate) fn analyse(test: &Test, config: &AnalysisConfig) -> Result<Analysis, FitError> {
    config.validate()?;
    let mut readings = Vec::new();
    let (runs, y) = runs::run_points(test, &mut readings)?;
    let plan = AnalysisPlan::of_runs(test, config, &runs)?;
    fit_planned(&plan, test, &runs, y)
}

/// The ISO evaluation and the fit's steps on the readings `y` of the
/// test's `runs`, planned by `plan`.
fn fit_planned(
    plan: &AnalysisPlan,
    test: &Test,
    runs: &[RunPoints<'_>],
    y: &[f64],
) -> Result<Analysis, FitError> {
    let (iso, own_circles) = evaluate(test, runs, plan.config.minimum_zone)?;
    let mut fit = steps::Fit::new(plan, test, runs, y);
    let base_residual = fit.base_fit()?;
    // The runs' cos θ and sin θ (borrowed), from which the pitch and lag
    // searches make each axis's projections.
    let unlagged = fit.fits(Kind::Cyclic).then(|| Unlagged::of_runs(runs));
    let pitches = fit.search_pitches(unlagged.as_ref(), &base_residual);
    fit.search_lag(unlagged.as_ref(), &base_residual, pitches);
    drop((unlagged, base_residual));
    fit.search_spikes()?;
    let pitches = fit.refine_pitches(pitches)?;
    fit.refine_take_up()?;
    let steps::Final { sol, residual, mut stats, shape, not_identifiable, flagged } =
        fit.identify()?;

    let samples = &plan.samples[..];
    let ranges = &plan.ranges[..];
    let terms = term_reports(&Inputs {
        sol: &sol,
        stats: &stats,
        runs,
        own_circles: &own_circles,
        samples,
        ranges,
        excluded: &plan.config.exclude,
        not_identifiable: &not_identifiable,
        flagged: &flagged,
    });
    let mut estimates = error_values(test, &sol, &stats, runs, ranges, &shape, pitches);
    withhold_flagged(&mut estimates, &flagged);
    estimates.positional_tolerance_um = positional_tolerance(&estimates, test.test_radius_mm);
    let errors = estimates.map(|e| Some(e.v));
    let errors_std_err = estimates.map(|e| e.std_err(&stats.corr));
    // Only the residual is read from here on: the columns go before the
    // model traces are made.
    (stats.columns, stats.extents) = (Vec::new(), Vec::new());
    let diagnostic_circularity_um =
        crate::renishaw::circularity_about_centre(test, runs, &iso, &errors);
    let model_trace = runs
        .iter()
        .zip(ranges)
        .map(|(r, at)| ModelTrace {
            direction: r.direction,
            angle_deg: r.theta.iter().map(|t| t.to_degrees()).collect(),
            model_um: y[at.clone()].iter().zip(&residual[at.clone()]).map(|(a, e)| a - e).collect(),
            measured_um: r.dev_um.to_vec(),
        })
        .collect();
    let parameters = sol
        .params
        .iter()
        .zip(sol.coef.iter().zip(&stats.std_err))
        .map(|(p, (v, e))| FittedParameter::new(*p, *v, *e))
        .collect();
    Ok(Analysis {
        diagnostic_circularity_um,
        iso230_4: iso,
        fit: FitReport {
            parameters,
            terms,
            errors,
            errors_std_err,
            residual_rms_um: stats.rms,
            condition_number: stats.condition,
            spike_shape: shape.spike.into_array(),
            lag_deg: shape.lag.rad.to_degrees(),
            samples: samples.len(),
            model_trace,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Recipe, recipe};

    #[test]
    fn a_full_circle_shapes_its_reversal_and_cyclic_columns_only() {
        let Recipe { params, .. } = recipe(&ballbar_data::Direction::ALL, 45.0, 360.0, &|_| true);
        let count = |k: Kind| params.iter().filter(|p| kind(p) == k).count();
        // Radius and centre per run, the six harmonics, two lateral plays
        // and the drift; two reversals per axis; a sine and a cosine per
        // axis and run.
        let counts = [Kind::Geometry, Kind::Backlash, Kind::Spike, Kind::Cyclic].map(count);
        assert_eq!(counts, [15, 4, 4, 8]);
    }
}
