//! The analysis plan: what one test geometry decides before any reading is
//! fitted (the recipe, the geometry-only part of the design factored once,
//! the geometry-only terms that trade), reused across tests of that
//! geometry.

use std::ops::Range;

use ballbar_data::{Direction, Test};

use super::runs::{MIN_FIT_SAMPLES, ranges_of, run_points, samples_of};
use super::{fit_planned, is_shaped};
use crate::axis::{PerAxis, PerReversal};
use crate::config::AnalysisConfig;
use crate::error::FitError;
use crate::identify;
use crate::iso::RunPoints;
use crate::model::{Lag, Param, Recipe, Sample, Shape, SpikeShape, Term, recipe, whole_arc_steps};
use crate::report::Analysis;
use crate::search::spike_reach;
use crate::solve::{Base, Columns, NearSeed};

/// A reusable analysis plan: the configuration, the recipe and the
/// factored geometry-only part of the design for one test geometry (arc,
/// runs, sample counts and rates, radius). Tests of the same geometry, as a
/// batch from one machine usually is, are analysed without refactoring it.
#[derive(Debug)]
pub struct AnalysisPlan {
    pub(super) config: AnalysisConfig,
    radius_bits: u64,
    length_bits: u64,
    feed_bits: u64,
    /// The arc's start and span (degrees), which the recipe reads.
    arc_bits: [u64; 2],
    pub(super) samples: Vec<Sample>,
    /// Each run's samples in the design.
    pub(super) ranges: Vec<Range<usize>>,
    pub(super) dirs: Vec<Direction>,
    /// The parameters the recipe and the geometry leave in, in design
    /// order.
    pub(super) params: Vec<Param>,
    /// Terms the test does not identify, with the reason.
    pub(super) not_identifiable: Vec<(Term, String)>,
    /// Set-up terms fitted but not reported (they trade with each other).
    pub(super) flagged: Vec<(Term, String)>,
    /// The geometry-only columns, factored.
    pub(super) base: Base,
    /// The samples near each reversal as far as the spike search reaches,
    /// where spikes are fitted.
    pub(super) near: Option<NearSeed>,
}

impl AnalysisPlan {
    /// Plans the analysis of tests shaped like `test`.
    ///
    /// # Errors
    /// As [`crate::analyse`].
    pub fn new(test: &Test, config: &AnalysisConfig) -> Result<AnalysisPlan, FitError> {
        config.validate()?;
        AnalysisPlan::of_runs(test, config, &run_points(test, &mut Vec::new())?.0)
    }

    /// The configuration the plan analyses with.
    pub fn config(&self) -> &AnalysisConfig {
        &self.config
    }

    /// [`AnalysisPlan::new`] for the test's runs already read.
    pub(super) fn of_runs(
        test: &Test,
        config: &AnalysisConfig,
        runs: &[RunPoints<'_>],
    ) -> Result<AnalysisPlan, FitError> {
        // Allocated whole: the chained runs give no size to collect by.
        let mut samples: Vec<Sample> =
            Vec::with_capacity(ranges_of(runs).last().map_or(0, |r| r.end));
        samples.extend(samples_of(runs));
        let dirs: Vec<Direction> = runs.iter().map(|r| r.direction).collect();
        let arc = test.arc();
        let Recipe { mut params, mut not_identifiable, withheld } =
            recipe(&dirs, arc.start_angle_deg, arc.span_deg(), &|t| !config.exclude.contains(&t));
        // Too few samples for anything but the set-up.
        if let Some(r) = runs.iter().find(|r| r.theta.len() < MIN_FIT_SAMPLES) {
            let why = format!(
                "too few samples to fit it: the {} run has {} in its data arc (at least {MIN_FIT_SAMPLES} needed)",
                r.direction,
                r.theta.len()
            );
            for p in &params {
                let t = p.term();
                if !identify::is_setup(t) && !not_identifiable.iter().any(|(u, _)| *u == t) {
                    not_identifiable.push((t, why.clone()));
                }
            }
            params.retain(|p| identify::is_setup(p.term()));
        }
        // The geometry-only terms that trade, decided from their columns.
        let shape = base_shape(test, config);
        // Terms fitted but not reported are not judged; a term trading with
        // one of them is, and the lower of the two is left out.
        let mut flagged: Vec<(Term, String)> =
            withheld.into_iter().filter(|(t, _)| params.iter().any(|p| p.term() == *t)).collect();
        let base = loop {
            let geometry: Vec<Param> = params.iter().copied().filter(|p| !is_shaped(p)).collect();
            let base = Base::new(&geometry, &samples, &shape)?;
            let k = base.params().len();
            let Some((inflation, corr)) = identify::structure_of_gram(base.gram(), k) else {
                break base;
            };
            let s =
                identify::Structure { params: base.params(), inflation: &inflation, corr: &corr };
            match settle(&s, &mut flagged) {
                None => break base,
                Some((term, reason)) => {
                    params.retain(|p| p.term() != term);
                    not_identifiable.push((term, reason));
                }
            }
        };
        let near = params.iter().any(|p| matches!(p, Param::Spike { .. })).then(|| {
            let reach = spike_reach(&config.spike_widths_deg, &config.spike_breakaways_deg);
            Columns::near_seed(&samples, reach)
        });
        Ok(AnalysisPlan {
            config: config.clone(),
            radius_bits: test.test_radius_mm.to_bits(),
            length_bits: test.nominal_length_mm.to_bits(),
            feed_bits: test.programmed_feed_mm_per_min.to_bits(),
            arc_bits: arc_bits(test),
            samples,
            ranges: ranges_of(runs),
            dirs,
            params,
            not_identifiable,
            flagged,
            base,
            near,
        })
    }

    /// Analyses a test of the planned geometry.
    ///
    /// # Errors
    /// [`FitError::PlanMismatch`] for a test of another geometry, else as
    /// [`crate::analyse`].
    pub fn analyse(&self, test: &Test) -> Result<Analysis, FitError> {
        let mut readings = Vec::new();
        let (runs, y) = run_points(test, &mut readings)?;
        // Everything the plan was made from: the recipe reads the arc and
        // the runs (which their ranges and the samples' directions give).
        // The samples are compared as they are made, not kept.
        let same = test.test_radius_mm.to_bits() == self.radius_bits
            && test.nominal_length_mm.to_bits() == self.length_bits
            && test.programmed_feed_mm_per_min.to_bits() == self.feed_bits
            && arc_bits(test) == self.arc_bits
            && ranges_of(&runs) == self.ranges
            && samples_of(&runs).zip(&self.samples).all(|(a, b)| {
                a.theta.to_bits() == b.theta.to_bits()
                    && a.t_min.to_bits() == b.t_min.to_bits()
                    && a.d.to_bits() == b.d.to_bits()
            });
        if !same {
            return Err(FitError::PlanMismatch);
        }
        fit_planned(self, test, &runs, y)
    }
}

/// The bits of the test's arc start and span, as the recipe reads them.
fn arc_bits(test: &Test) -> [u64; 2] {
    let arc = test.arc();
    [arc.start_angle_deg.to_bits(), arc.span_deg().to_bits()]
}

/// Applies [`identify::judge`] until it asks for a term to be left out
/// (returned with the reason) or accepts the fit (`None`); set-up terms
/// found to trade are added to `flagged` on the way.
pub(super) fn settle(
    s: &identify::Structure<'_>,
    flagged: &mut Vec<(Term, String)>,
) -> Option<(Term, String)> {
    loop {
        let terms: Vec<Term> = flagged.iter().map(|(t, _)| *t).collect();
        match identify::judge(s, &terms) {
            identify::Verdict::Keep => return None,
            identify::Verdict::Drop { term, reason } => return Some((term, reason)),
            identify::Verdict::SetUp { terms, reason } => {
                flagged.extend(terms.into_iter().map(|t| (t, reason.clone())));
            }
        }
    }
}

/// The shape constants before any search, which the searches start from:
/// the first spike width, the shortest pitch, no lost motion and no lag.
pub(super) fn base_shape(test: &Test, config: &AnalysisConfig) -> Shape {
    Shape {
        radius_mm: test.test_radius_mm,
        spike: PerAxis::both(SpikeShape::Decay {
            width_deg: config.spike_widths_deg.first().copied().unwrap_or(2.0),
        }),
        pitch_mm: PerAxis::both(config.pitch_range_mm.0),
        backlash_um: PerReversal::all(0.0),
        lag: Lag::new(0.0),
        whole_step: whole_arc_steps(test.arc().start_angle_deg, test.arc().span_deg()),
    }
}
