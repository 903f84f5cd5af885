//! The analysis of a test: the ISO evaluation, the fit, the derived error
//! values in Renishaw's conventions, influence and ranking, and the
//! what-if figures.

use ballbar_data::{Direction, Test};
use serde::{Deserialize, Serialize};

use crate::config::AnalysisConfig;
use crate::error::FitError;
use crate::identify;
use crate::iso::{IsoEvaluation, RunPoints, evaluate};
use crate::kernels::{dot, min_max, recentred_min_max, sin_cos_slice, sum};
use crate::model::{Lag, Param, Recipe, Sample, Shape, SpikeShape, Term, recipe};
use crate::search::{Unlagged, scan_lag, scan_pitch, scan_spike_shape, spike_reach};
use crate::solve::{Base, Columns, Solution, Stats, solve_with};

/// A fitted parameter with its standard error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FittedParameter {
    /// Which parameter.
    pub param: Param,
    /// Its value (µm, or µm/min for drift).
    pub value: f64,
    /// Its standard error, same unit.
    pub std_err: f64,
}

/// One term's standing: identifiable or not, its influence, its rank.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TermReport {
    /// The term.
    pub term: Term,
    /// False when the test cannot identify it (then no value is given).
    pub identifiable: bool,
    /// Why not, when not.
    pub reason: Option<String>,
    /// Influence on circularity: the largest peak-to-valley of the term's own
    /// contribution within one run, µm (Renishaw's `_IC`).
    pub influence_um: Option<f64>,
    /// Share of the summed influence of all ranked terms, % (`_PERC`).
    pub share_percent: Option<f64>,
    /// Rank by influence among the ranked terms, 1 = largest (`_RANK`).
    pub rank: Option<usize>,
    /// The largest per-run ISO circular deviation of the data with this
    /// term's contribution removed, µm (what-if).
    pub circular_deviation_without_um: Option<f64>,
    /// The largest correlation of the term's coefficients with another
    /// term's in the final fit (`docs/fit.md`, "Identifiability").
    pub largest_correlation: Option<Correlation>,
    /// The largest variance inflation of its coefficients: how many times
    /// their variance exceeds that of an orthogonal design (1 = none).
    pub variance_inflation: Option<f64>,
}

/// A term's largest correlation with another term.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Correlation {
    /// The other term.
    pub term: Term,
    /// The correlation of their coefficients, −1 to 1.
    pub value: f64,
}

impl From<identify::Trade> for Correlation {
    fn from(t: identify::Trade) -> Correlation {
        Correlation { term: t.with, value: t.corr }
    }
}

/// Cyclic error of one axis in one run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CyclicValues {
    /// Amplitude of `A·sin(2πx/p + φ)` along the axis, µm.
    pub amplitude_um: f64,
    /// Phase φ, degrees in [0, 360), position x from the test centre.
    pub phase_deg: f64,
    /// Peak-to-valley of its contribution to the trace in that run, µm
    /// (Renishaw's `AF_CYCLIC_ERROR_*`).
    pub peak_to_valley_um: f64,
}

/// The error values in the units and signs Renishaw writes
/// (`docs/fit.md` gives each convention with its equation). A value the
/// test does not identify is absent (`None`, and left out of JSON); its
/// term's [`TermReport`] says why.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ErrorValues {
    /// Mean centre along A over the runs, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centre_offset_a_um: Option<f64>,
    /// Mean centre along B over the runs, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centre_offset_b_um: Option<f64>,
    /// Centre shift CW − CCW along A, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset_a_shift_um: Option<f64>,
    /// Centre shift CW − CCW along B, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset_b_shift_um: Option<f64>,
    /// Radius change CW − CCW, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius_change_um: Option<f64>,
    /// Global scale: the mean radius offset, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub global_scale_um: Option<f64>,
    /// Scale mismatch `(s_A − s_B)·2R = 4·c2`, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale_mismatch_um: Option<f64>,
    /// Scale error of A, ppm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale_error_a_ppm: Option<f64>,
    /// Scale error of B, ppm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale_error_b_ppm: Option<f64>,
    /// Squareness `−2·s2/R`, µm/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub squareness_um_per_m: Option<f64>,
    /// Straightness of A (Renishaw's sign: −δ), µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub straightness_a_um: Option<f64>,
    /// Straightness of B, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub straightness_b_um: Option<f64>,
    /// Servo mismatch `2·m2/F`, ms.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub servo_mismatch_ms: Option<f64>,
    /// The sin 4θ coefficient, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sin_4_theta_um: Option<f64>,
    /// Backlash of A at the +A and −A reversals, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backlash_a_pos_um: Option<f64>,
    /// See `backlash_a_pos_um`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backlash_a_neg_um: Option<f64>,
    /// Backlash of B at the +B and −B reversals, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backlash_b_pos_um: Option<f64>,
    /// See `backlash_b_pos_um`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backlash_b_neg_um: Option<f64>,
    /// Lateral play of A, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lateral_play_a_um: Option<f64>,
    /// Lateral play of B, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lateral_play_b_um: Option<f64>,
    /// Reversal spike height at the +A / −A reversal, µm, outward positive.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reversal_spikes_a_pos_um: Option<f64>,
    /// See `reversal_spikes_a_pos_um`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reversal_spikes_a_neg_um: Option<f64>,
    /// Reversal spike height at the +B / −B reversal, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reversal_spikes_b_pos_um: Option<f64>,
    /// See `reversal_spikes_b_pos_um`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reversal_spikes_b_neg_um: Option<f64>,
    /// Cyclic pitch of A, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cyclic_pitch_a_mm: Option<f64>,
    /// Cyclic pitch of B, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cyclic_pitch_b_mm: Option<f64>,
    /// Cyclic error of A in the CCW (forward) and CW (reverse) runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cyclic_a_fwd: Option<CyclicValues>,
    /// See `cyclic_a_fwd`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cyclic_a_rev: Option<CyclicValues>,
    /// Cyclic error of B, forward.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cyclic_b_fwd: Option<CyclicValues>,
    /// Cyclic error of B, reverse.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cyclic_b_rev: Option<CyclicValues>,
    /// Drift, µm/min.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drift_um_per_min: Option<f64>,
}

impl ErrorValues {
    /// Backlash of A: the mean of its two reversals, µm.
    pub fn backlash_a_global_um(&self) -> Option<f64> {
        mean2(self.backlash_a_pos_um, self.backlash_a_neg_um)
    }
    /// Backlash of B: the mean of its two reversals, µm.
    pub fn backlash_b_global_um(&self) -> Option<f64> {
        mean2(self.backlash_b_pos_um, self.backlash_b_neg_um)
    }
    /// Half the difference between A's reversals, µm.
    pub fn backlash_a_mismatch_um(&self) -> Option<f64> {
        Some(0.5 * (self.backlash_a_pos_um? - self.backlash_a_neg_um?))
    }
    /// Half the difference between B's reversals, µm.
    pub fn backlash_b_mismatch_um(&self) -> Option<f64> {
        Some(0.5 * (self.backlash_b_pos_um? - self.backlash_b_neg_um?))
    }
}

fn mean2(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) => Some(0.5 * (a + b)),
        (Some(v), None) | (None, Some(v)) => Some(v),
        (None, None) => None,
    }
}

/// The model's fitted trace of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelTrace {
    /// The run.
    pub direction: Direction,
    /// θ of each sample, degrees (as in the data arc).
    pub angle_deg: Vec<f64>,
    /// The model's radial deviation, µm.
    pub model_um: Vec<f64>,
    /// The measured radial deviation, µm.
    pub measured_um: Vec<f64>,
}

/// The fit of the error model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// Every fitted parameter.
    pub parameters: Vec<FittedParameter>,
    /// Every term: identifiable or not, influence, rank, what-if.
    pub terms: Vec<TermReport>,
    /// The error values in Renishaw's conventions.
    pub errors: ErrorValues,
    /// RMS of the residual, µm.
    pub residual_rms_um: f64,
    /// Condition number of the design with unit-norm columns.
    pub condition_number: f64,
    /// The spike shape found for each axis (A, B).
    pub spike_shape: [SpikeShape; 2],
    /// The servo lag found, as degrees of travel (0 when the search is off
    /// or finds none).
    pub lag_deg: f64,
    /// Samples fitted (both runs).
    pub samples: usize,
    /// The fitted trace of each run.
    pub model_trace: Vec<ModelTrace>,
}

impl FitReport {
    /// The report of one term.
    pub fn term(&self, t: Term) -> Option<&TermReport> {
        self.terms.iter().find(|r| r.term == t)
    }

    /// The ranked terms, largest influence first.
    pub fn ranking(&self) -> Vec<&TermReport> {
        let mut v: Vec<&TermReport> = self.terms.iter().filter(|t| t.rank.is_some()).collect();
        v.sort_by_key(|t| t.rank);
        v
    }
}

/// The whole analysis of a test.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Analysis {
    /// ISO 230-4 and ASME B5.54 evaluation.
    pub iso230_4: IsoEvaluation,
    /// The error-term fit.
    pub fit: FitReport,
}

/// The most samples a run may have: memory grows linearly, about 200 bytes
/// a sample, so ten million per run is a few gigabytes.
pub(crate) const MAX_SAMPLES_PER_RUN: usize = 10_000_000;

/// The fewest samples a run needs for its ISO circle.
pub(crate) const MIN_CIRCLE_SAMPLES: usize = 5;

/// The least angle a run's samples must span for its ISO circle, degrees.
pub(crate) const MIN_CIRCLE_SPAN_DEG: f64 = 1.0;

/// The fewest samples per run for the error terms beyond the set-up: fewer
/// fit the radius and centre only.
pub(crate) const MIN_FIT_SAMPLES: usize = 16;

pub(crate) fn run_points(test: &Test) -> Result<Vec<RunPoints>, FitError> {
    let arc = test.arc();
    let mut out = Vec::new();
    for run in &test.runs {
        // Before the samples are made, which would cost the memory refused.
        if run.arc_len() > MAX_SAMPLES_PER_RUN {
            return Err(FitError::TooManySamples {
                direction: run.direction(),
                samples: run.arc_len(),
                limit: MAX_SAMPLES_PER_RUN,
            });
        }
        let s = run.data_arc(arc);
        if s.is_empty() {
            continue;
        }
        if s.len() < MIN_CIRCLE_SAMPLES {
            return Err(FitError::TooFewForCircle {
                direction: run.direction(),
                samples: s.len(),
                needed: MIN_CIRCLE_SAMPLES,
            });
        }
        let (lo, hi) = s
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), x| (lo.min(x.angle_deg), hi.max(x.angle_deg)));
        if (hi - lo).is_nan() || hi - lo < MIN_CIRCLE_SPAN_DEG {
            return Err(FitError::CollapsedArc {
                direction: run.direction(),
                span_deg: (hi - lo).max(0.0),
                needed_deg: MIN_CIRCLE_SPAN_DEG,
            });
        }
        let theta: Vec<f64> = s.iter().map(|x| x.angle_deg.to_radians()).collect();
        let (mut sin, mut cos) = (vec![0.0; theta.len()], vec![0.0; theta.len()]);
        sin_cos_slice(&theta, &mut sin, &mut cos);
        out.push(RunPoints {
            direction: run.direction(),
            theta,
            cos,
            sin,
            dev_um: s.iter().map(|x| x.deviation_um).collect(),
            rate_hz: run.sample_rate_hz(),
        });
    }
    if out.is_empty() {
        return Err(FitError::NoData);
    }
    Ok(out)
}

fn samples_of(runs: &[RunPoints]) -> (Vec<Sample>, Vec<f64>, Vec<usize>) {
    let total: usize = runs.iter().map(|r| r.theta.len()).sum();
    let mut samples = Vec::with_capacity(total);
    let mut y = Vec::with_capacity(total);
    let mut run_of = Vec::with_capacity(total);
    for (k, r) in runs.iter().enumerate() {
        let n = r.theta.len();
        // Minutes from the run's middle sample: one division per sample.
        let per = r.rate_hz.filter(|v| *v > 0.0).map_or(n as f64, |hz| hz * 60.0);
        let mid = 0.5 * (n - 1) as f64;
        let d = r.direction.sign();
        samples.extend(r.theta.iter().zip(&r.sin).zip(&r.cos).enumerate().map(
            |(i, ((&th, &sn), &cs))| Sample::with_sin_cos(th, (sn, cs), d, (i as f64 - mid) / per),
        ));
        y.extend_from_slice(&r.dev_um[..n]);
        run_of.extend(std::iter::repeat_n(k, n));
    }
    (samples, y, run_of)
}

fn value(sol: &Solution, p: Param) -> Option<f64> {
    sol.params.iter().position(|q| *q == p).map(|i| sol.coef[i])
}

/// A reusable analysis plan: the configuration, the recipe and the
/// factored geometry-only part of the design for one test geometry (arc,
/// runs, sample counts and rates, radius). Tests of the same geometry, as a
/// batch from one machine usually is, are analysed without refactoring it.
#[derive(Debug)]
pub struct AnalysisPlan {
    config: AnalysisConfig,
    radius_bits: u64,
    length_bits: u64,
    feed_bits: u64,
    samples: Vec<Sample>,
    run_of: Vec<usize>,
    dirs: Vec<i8>,
    params: Vec<Param>,
    not_identifiable: Vec<(Term, String)>,
    /// Set-up terms fitted but not reported (they trade with each other).
    flagged: Vec<(Term, String)>,
    base: Base,
}

impl AnalysisPlan {
    /// Plans the analysis of tests shaped like `test`.
    ///
    /// # Errors
    /// As [`crate::analyse`].
    pub fn new(test: &Test, config: &AnalysisConfig) -> Result<AnalysisPlan, FitError> {
        config.validate()?;
        AnalysisPlan::of_runs(test, config, &run_points(test)?)
    }

    /// [`AnalysisPlan::new`] for the test's runs already read.
    fn of_runs(
        test: &Test,
        config: &AnalysisConfig,
        runs: &[RunPoints],
    ) -> Result<AnalysisPlan, FitError> {
        let (samples, _, run_of) = samples_of(runs);
        let dirs: Vec<i8> = runs.iter().map(|r| r.direction.sign() as i8).collect();
        let arc = test.arc();
        let Recipe { mut params, mut not_identifiable } =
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
        let mut flagged: Vec<(Term, String)> = Vec::new();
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
        Ok(AnalysisPlan {
            config: config.clone(),
            radius_bits: test.test_radius_mm.to_bits(),
            length_bits: test.nominal_length_mm.to_bits(),
            feed_bits: test.programmed_feed_mm_per_min.to_bits(),
            samples,
            run_of,
            dirs,
            params,
            not_identifiable,
            flagged,
            base,
        })
    }

    /// Analyses a test of the planned geometry.
    ///
    /// # Errors
    /// [`FitError::PlanMismatch`] for a test of another geometry, else as
    /// [`crate::analyse`].
    pub fn analyse(&self, test: &Test) -> Result<Analysis, FitError> {
        let runs = run_points(test)?;
        let (samples, y, _) = samples_of(&runs);
        let same = test.test_radius_mm.to_bits() == self.radius_bits
            && test.nominal_length_mm.to_bits() == self.length_bits
            && test.programmed_feed_mm_per_min.to_bits() == self.feed_bits
            && samples.len() == self.samples.len()
            && samples.iter().zip(&self.samples).all(|(a, b)| {
                a.theta.to_bits() == b.theta.to_bits()
                    && a.t_min.to_bits() == b.t_min.to_bits()
                    && a.d.to_bits() == b.d.to_bits()
            });
        if !same {
            return Err(FitError::PlanMismatch);
        }
        fit_planned(self, test, &runs, &y)
    }
}

/// Applies [`identify::judge`] until it asks for a term to be left out
/// (returned with the reason) or accepts the fit (`None`); set-up terms
/// found to trade are added to `flagged` on the way.
fn settle(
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

/// Columns whose shape depends on constants found from the data.
fn is_shaped(p: &Param) -> bool {
    matches!(p, Param::Cyclic { .. } | Param::Spike { .. } | Param::Backlash { .. })
}

fn base_shape(test: &Test, config: &AnalysisConfig) -> Shape {
    Shape {
        radius_mm: test.test_radius_mm,
        spike: [SpikeShape::Decay {
            width_deg: config.spike_widths_deg.first().copied().unwrap_or(2.0),
        }; 2],
        pitch_mm: [config.pitch_range_mm.0; 2],
        backlash_um: [[0.0; 2]; 2],
        lag: Lag::new(0.0),
    }
}

/// Analyses a test: ISO evaluation and the error-term fit.
pub(crate) fn analyse(test: &Test, config: &AnalysisConfig) -> Result<Analysis, FitError> {
    config.validate()?;
    let runs = run_points(test)?;
    let plan = AnalysisPlan::of_runs(test, config, &runs)?;
    let y: Vec<f64> = runs.iter().flat_map(|r| r.dev_um.iter().copied()).collect();
    fit_planned(&plan, test, &runs, &y)
}

fn fit_planned(
    plan: &AnalysisPlan,
    test: &Test,
    runs: &[RunPoints],
    y: &[f64],
) -> Result<Analysis, FitError> {
    let config = &plan.config;
    let (iso, own_circles) = evaluate(test, runs, config.minimum_zone)?;
    let samples: &[Sample] = &plan.samples;
    let run_of: &[usize] = &plan.run_of;
    let dirs: &[i8] = &plan.dirs;
    let params = plan.params.clone();
    let arc = test.arc();
    let radius = test.test_radius_mm;
    let mut shape = base_shape(test, config);

    let update_backlash = |sol: &Solution, shape: &mut Shape| {
        for axis in 0..2u8 {
            for (k, end) in [1i8, -1].into_iter().enumerate() {
                shape.backlash_um[axis as usize][k] =
                    value(sol, Param::Backlash { axis, end }).unwrap_or(0.0).max(0.0);
            }
        }
    };
    // 1. The geometry-only columns, factored once; then with the backlash
    //    steps, once more with the take-up zone of the lost motion they found
    //    (b shapes its own basis).
    let is_cyc = |p: &Param| matches!(p, Param::Cyclic { .. });
    let is_spike = |p: &Param| matches!(p, Param::Spike { .. });
    let is_bl = |p: &Param| matches!(p, Param::Backlash { .. });
    let backlash: Vec<Param> = params.iter().copied().filter(is_bl).collect();
    let base = &plan.base;
    let mut cache = Columns::for_base(base);
    if params.iter().any(is_spike) {
        // The samples near each reversal are kept as far as the spike
        // search reaches, found once for the take-up zones as well.
        cache.keep_near(spike_reach(&config.spike_widths_deg, &config.spike_breakaways_deg));
    }
    // (The first solve's coefficients shape the second; its products are
    // kept, so where no take-up is found the second costs the residual.)
    let first = solve_with(base, &backlash, samples, y, &shape, &mut cache, Stats::Coefficients)?;
    update_backlash(&first, &mut shape);
    let base_sol = solve_with(base, &backlash, samples, y, &shape, &mut cache, Stats::Fast)?;
    update_backlash(&base_sol, &mut shape);
    // 2. Cyclic pitch per axis, from the spectrum of the base residual. The
    //    shortest pitch keeps four samples per period where the axis moves
    //    fastest.
    let n_min = runs.iter().map(|r| r.theta.len()).min().unwrap_or(0).max(1) as f64;
    let nyquist_mm = 4.0 * radius * arc.span_deg().to_radians() / n_min;
    let range = (config.pitch_range_mm.0.max(nyquist_mm), config.pitch_range_mm.1);
    let mut pitches: [Option<f64>; 2] = [None, None];
    // The runs' cos θ and sin θ (borrowed), from which the pitch and lag
    // searches make each axis's projections.
    let unlagged = params.iter().any(is_cyc).then(|| Unlagged::of_runs(runs));
    for axis in (0..2u8).filter(|_| unlagged.is_some()) {
        if let Some(un) = &unlagged
            && params.iter().any(|p| matches!(p, Param::Cyclic { axis: a, .. } if *a == axis))
        {
            pitches[axis as usize] =
                scan_pitch(axis, un, dirs, samples, &base_sol.residual, &shape, range);
        }
        if let Some(p) = pitches[axis as usize] {
            shape.pitch_mm[axis as usize] = p;
        }
    }
    let mut not_identifiable = plan.not_identifiable.clone();
    for (axis, term) in [(0u8, Term::CyclicErrorA), (1, Term::CyclicErrorB)] {
        let fitted =
            params.iter().any(|p| matches!(p, Param::Cyclic { axis: a, .. } if *a == axis));
        if fitted && pitches[axis as usize].is_none() {
            let why = if range.0 >= range.1 {
                format!(
                    "the samples are too sparse for a cyclic pitch up to {} mm (four samples a period where the axis moves fastest resolve {:.1} mm and longer)",
                    range.1, range.0
                )
            } else {
                format!("no cyclic pitch found between {:.1} and {} mm", range.0, range.1)
            };
            not_identifiable.push((term, why));
        }
    }
    let params: Vec<Param> = params
        .into_iter()
        .filter(|p| match p {
            Param::Cyclic { axis, .. } => pitches[*axis as usize].is_some(),
            _ => true,
        })
        .collect();
    let extra: Vec<Param> =
        params.iter().copied().filter(|p| is_bl(p) || is_cyc(p) || is_spike(p)).collect();
    // 3. The servo lag angle, by Newton's method on the residual, when a
    //    cyclic error is fitted: a servo axis is one lag behind its command,
    //    which shifts the phase of a cyclic error by 2π·v·T/p. Scored on the
    //    base residual like the pitch.
    if let Some(un) = &unlagged
        && config.max_lag_deg > 0.0
        && extra.iter().any(is_cyc)
    {
        let lag_deg = scan_lag(dirs, un, &base_sol.residual, radius, pitches, config.max_lag_deg);
        shape.lag = Lag::new(lag_deg.to_radians());
    }
    // The searches from the base residual are done.
    drop((unlagged, base_sol));
    // 4. Spike shapes.
    if params.iter().any(is_spike) {
        shape.spike = scan_spike_shape(
            base,
            &extra,
            samples,
            y,
            &shape,
            &config.spike_widths_deg,
            &config.spike_breakaways_deg,
            &mut cache,
        )?;
    }
    // 5. The whole model, and a last refinement of the take-up zone.
    let sol = solve_with(base, &extra, samples, y, &shape, &mut cache, Stats::Coefficients)?;
    if shape.backlash_um.iter().flatten().any(|b| *b > 0.0) {
        update_backlash(&sol, &mut shape);
    }
    // 6. What the test identifies: a term whose columns reach too few
    //    samples, or that trades with another, is left out and the model
    //    fitted again (`identify`); a full circle of an ordinary test needs
    //    no second solve.
    let mut flagged = plan.flagged.clone();
    let mut extra = extra;
    let mut rebuilt: Option<Base> = None;
    let sol = loop {
        let b = rebuilt.as_ref().unwrap_or(base);
        let sol = solve_with(b, &extra, samples, y, &shape, &mut cache, Stats::Full)?;
        // Only the shaped columns act locally; a smooth geometry column
        // reaches every sample of its run.
        let thin =
            sol.params.iter().enumerate().filter(|(_, p)| is_shaped(p)).find_map(|(j, p)| {
                let n = sol.columns[j].support_up_to(identify::MIN_SUPPORT);
                (n < identify::MIN_SUPPORT).then(|| (p.term(), identify::too_few(n)))
            });
        let s = identify::Structure { params: &sol.params, inflation: &sol.vif, corr: &sol.corr };
        let Some((term, reason)) = thin.or_else(|| settle(&s, &mut flagged)) else { break sol };
        not_identifiable.push((term, reason));
        if extra.iter().any(|p| p.term() == term) {
            extra.retain(|p| p.term() != term);
        } else {
            let geometry: Vec<Param> =
                b.params().iter().copied().filter(|p| p.term() != term).collect();
            let new = Base::new(&geometry, samples, &base_shape(test, config))?;
            cache = Columns::for_base(&new);
            rebuilt = Some(new);
        }
    };
    let mut sol = sol;
    // The final design's columns are in the solution; nothing else cached
    // is needed.
    drop(cache);
    let structure =
        identify::Structure { params: &sol.params, inflation: &sol.vif, corr: &sol.corr };

    // Contributions of each term, per sample, from the final design, with
    // the range of samples outside which they are zero.
    // `out` is zero on entry; the caller zeroes the range again after use.
    let contribution = |term: Term, out: &mut [f64]| -> std::ops::Range<usize> {
        let (mut lo, mut hi) = (samples.len(), 0);
        for (j, (p, c)) in sol.params.iter().zip(&sol.coef).enumerate() {
            let e = sol.extents[j].clone();
            if p.term() == term && !e.is_empty() {
                (lo, hi) = (lo.min(e.start), hi.max(e.end));
                let col = &sol.columns[j];
                for &(a, b) in col.sup() {
                    col.add_scaled_to(a, b, *c, out);
                }
            }
        }
        lo.min(hi)..hi
    };
    let mut c = vec![0.0; samples.len()];
    // Each run's samples, consecutive in the design.
    let ranges: Vec<std::ops::Range<usize>> = (0..runs.len())
        .map(|k| {
            let lo = run_of.iter().position(|&r| r == k).unwrap_or(0);
            lo..lo + run_of[lo..].iter().take_while(|&&r| r == k).count()
        })
        .collect();
    let overlap = |r: &std::ops::Range<usize>, e: &std::ops::Range<usize>| {
        r.start.max(e.start)..r.end.min(e.end)
    };
    // The largest peak-to-valley of a contribution within a run (zero
    // where it is not within the run).
    let per_run_pv = |v: &[f64], e: &std::ops::Range<usize>| -> f64 {
        ranges
            .iter()
            .map(|r| {
                let on = overlap(r, e);
                if on.is_empty() {
                    return 0.0;
                }
                let (mut lo, mut hi) = min_max(&v[on.clone()]);
                if on != *r {
                    (lo, hi) = (lo.min(0.0), hi.max(0.0));
                }
                hi - lo
            })
            .fold(0.0, f64::max)
    };
    // What-if: each run's residual from its own geometric circle (`geo`,
    // from the ISO evaluation), less the term's contribution, re-centred by
    // least squares on [1, cos θ, sin θ]. The large set-up offsets are
    // already in the geometric circle, so the linear re-centring of the
    // small change is exact to well below 0.001 µm. The re-centring is
    // linear: the circle's own part (and with it the what-if of a term
    // absent from a run) is found once, the term's from its extent alone.
    // Each run's residual from its own circle, made again here rather than
    // kept through the fit.
    let geo: Vec<Vec<f64>> = runs.iter().zip(&own_circles).map(|(r, c)| c.residuals(r)).collect();
    let grams: Vec<Option<[[f64; 3]; 3]>> = ranges
        .iter()
        .map(|r| {
            let mut m = [[0.0; 3]; 3];
            for s in &samples[r.clone()] {
                let b = [1.0, s.cos, s.sin];
                for p in 0..3 {
                    for q in 0..3 {
                        m[p][q] += b[p] * b[q];
                    }
                }
            }
            invert3(m)
        })
        .collect();
    let recentre = |k: usize, v: &[f64], cos: &[f64], sin: &[f64]| -> [f64; 3] {
        let rhs = [sum(v), dot(v, cos), dot(v, sin)];
        grams[k].map_or([0.0; 3], |g| {
            [0, 1, 2].map(|p| g[p][0] * rhs[0] + g[p][1] * rhs[1] + g[p][2] * rhs[2])
        })
    };
    // Each run's residual re-centred, made in place of the residual.
    let own: Vec<(Vec<f64>, f64)> = geo
        .into_iter()
        .zip(runs)
        .enumerate()
        .map(|(k, (mut w, run))| {
            let c = recentre(k, &w, &run.cos, &run.sin);
            for ((g, cs), sn) in w.iter_mut().zip(&run.cos).zip(&run.sin) {
                *g = *g - c[0] - c[1] * cs - c[2] * sn;
            }
            let (lo, hi) = min_max(&w);
            (w, hi - lo)
        })
        .collect();
    let circ_without = |v: &[f64], e: &std::ops::Range<usize>| -> f64 {
        ranges
            .iter()
            .zip(runs)
            .enumerate()
            .map(|(k, (r, run))| {
                let on = overlap(r, e);
                if on.is_empty() {
                    return own[k].1;
                }
                let at = on.start - r.start..on.end - r.start;
                let c = recentre(k, &v[on], &run.cos[at.clone()], &run.sin[at]);
                let (lo, hi) = recentred_min_max(&own[k].0, &v[r.clone()], &run.cos, &run.sin, c);
                hi - lo
            })
            .fold(0.0, f64::max)
    };
    let mut terms: Vec<TermReport> = Vec::new();
    let not_reported = |term: Term, reason: String| TermReport {
        term,
        identifiable: false,
        reason: Some(reason),
        influence_um: None,
        share_percent: None,
        rank: None,
        circular_deviation_without_um: None,
        largest_correlation: structure.trade_of(term).map(Correlation::from),
        variance_inflation: structure.inflation_of(term),
    };
    for term in Term::ALL {
        if config.exclude.contains(&term) {
            continue;
        }
        let why = not_identifiable.iter().chain(&flagged).find(|(t, _)| *t == term);
        if let Some((_, why)) = why {
            terms.push(not_reported(term, why.clone()));
            continue;
        }
        if !sol.params.iter().any(|p| p.term() == term) {
            let reason = if sol.dropped.iter().any(|p| p.term() == term) {
                "numerically dependent on other terms in this test".to_string()
            } else {
                "not fitted".to_string()
            };
            terms.push(not_reported(term, reason));
            continue;
        }
        let e = contribution(term, &mut c);
        terms.push(TermReport {
            term,
            identifiable: true,
            reason: None,
            influence_um: Some(per_run_pv(&c, &e)),
            share_percent: None,
            rank: None,
            // What-if only for the machine errors that are ranked.
            circular_deviation_without_um: term.is_ranked().then(|| circ_without(&c, &e)),
            largest_correlation: structure.trade_of(term).map(Correlation::from),
            variance_inflation: structure.inflation_of(term),
        });
        c[e].fill(0.0);
    }
    // Ranking and shares among the ranked terms.
    let total: f64 =
        terms.iter().filter(|t| t.term.is_ranked()).filter_map(|t| t.influence_um).sum();
    let mut order: Vec<usize> = (0..terms.len())
        .filter(|&i| terms[i].term.is_ranked() && terms[i].influence_um.is_some())
        .collect();
    order.sort_by(|&a, &b| {
        terms[b].influence_um.unwrap_or(0.0).total_cmp(&terms[a].influence_um.unwrap_or(0.0))
    });
    for (rank, &i) in order.iter().enumerate() {
        terms[i].rank = Some(rank + 1);
        terms[i].share_percent =
            (total > 0.0).then(|| 100.0 * terms[i].influence_um.unwrap_or(0.0) / total);
    }

    let mut errors = error_values(test, &sol, runs, &ranges, &shape, pitches);
    if flagged.iter().any(|(t, _)| *t == Term::Centre) {
        errors.centre_offset_a_um = None;
        errors.centre_offset_b_um = None;
        errors.offset_a_shift_um = None;
        errors.offset_b_shift_um = None;
    }
    if flagged.iter().any(|(t, _)| *t == Term::Radius) {
        errors.global_scale_um = None;
        errors.radius_change_um = None;
        errors.scale_error_a_ppm = None;
        errors.scale_error_b_ppm = None;
    }
    // Only the residual is read from here on: the columns and the what-if's
    // arrays go before the model traces are made.
    (sol.columns, sol.extents) = (Vec::new(), Vec::new());
    drop((c, own));
    let model_trace = runs
        .iter()
        .zip(&ranges)
        .map(|(r, at)| ModelTrace {
            direction: r.direction,
            angle_deg: r.theta.iter().map(|t| t.to_degrees()).collect(),
            model_um: y[at.clone()]
                .iter()
                .zip(&sol.residual[at.clone()])
                .map(|(a, e)| a - e)
                .collect(),
            measured_um: r.dev_um.clone(),
        })
        .collect();
    let parameters = sol
        .params
        .iter()
        .zip(sol.coef.iter().zip(&sol.std_err))
        .map(|(p, (v, e))| FittedParameter { param: *p, value: *v, std_err: *e })
        .collect();
    Ok(Analysis {
        iso230_4: iso,
        fit: FitReport {
            parameters,
            terms,
            errors,
            residual_rms_um: sol.rms,
            condition_number: sol.condition,
            spike_shape: shape.spike,
            lag_deg: shape.lag.rad.to_degrees(),
            samples: samples.len(),
            model_trace,
        },
    })
}

fn error_values(
    test: &Test,
    sol: &Solution,
    runs: &[RunPoints],
    ranges: &[std::ops::Range<usize>],
    shape: &Shape,
    pitches: [Option<f64>; 2],
) -> ErrorValues {
    let v = |p| value(sol, p);
    // The final design's columns (the basis at every sample).
    let col = |p: Param| sol.params.iter().position(|q| *q == p).map(|j| &sol.columns[j]);
    let r_mm = test.test_radius_mm;
    let feed_mm_s = test.programmed_feed_mm_per_min / 60.0;
    let per_run = |f: &dyn Fn(i8) -> Param| -> Vec<f64> {
        runs.iter().filter_map(|r| v(f(r.direction.sign() as i8))).collect()
    };
    let mean = |xs: Vec<f64>| xs.iter().sum::<f64>() / xs.len().max(1) as f64;
    let shift = |f: &dyn Fn(i8) -> Param| Some(v(f(-1))? - v(f(1))?);
    let global = mean(per_run(&|d| Param::Radius { d }));
    let mismatch = v(Param::Cos2).map(|c2| 4.0 * c2);
    let cyclic = |axis: u8, d: i8| -> Option<CyclicValues> {
        let s = v(Param::Cyclic { axis, d, cos: false })?;
        let c = v(Param::Cyclic { axis, d, cos: true })?;
        let k = runs.iter().position(|r| r.direction.sign() as i8 == d)?;
        let (cs, cc) = (
            col(Param::Cyclic { axis, d, cos: false })?,
            col(Param::Cyclic { axis, d, cos: true })?,
        );
        let on = ranges.get(k)?.clone();
        let contrib: Vec<f64> =
            cs[on.clone()].iter().zip(&cc[on]).map(|(a, b)| s * a + c * b).collect();
        let (lo, hi) = min_max(&contrib);
        Some(CyclicValues {
            amplitude_um: s.hypot(c),
            phase_deg: c.atan2(s).to_degrees().rem_euclid(360.0),
            peak_to_valley_um: hi - lo,
        })
    };
    // A stick's unit is its value at the breakaway, which lies between
    // samples: its height is the largest value the samples reach.
    let spike = |axis: u8, end: i8| -> Option<f64> {
        let p = Param::Spike { axis, end };
        let h = v(p)?;
        Some(match shape.spike[axis as usize] {
            SpikeShape::Decay { .. } => h,
            SpikeShape::Stick { .. } => h * col(p)?.iter().copied().fold(0.0, f64::max),
        })
    };
    ErrorValues {
        centre_offset_a_um: Some(mean(per_run(&|d| Param::CentreA { d }))),
        centre_offset_b_um: Some(mean(per_run(&|d| Param::CentreB { d }))),
        offset_a_shift_um: shift(&|d| Param::CentreA { d }),
        offset_b_shift_um: shift(&|d| Param::CentreB { d }),
        radius_change_um: shift(&|d| Param::Radius { d }),
        global_scale_um: Some(global),
        scale_mismatch_um: mismatch,
        // mean(s_A·R, s_B·R) = global and (s_A − s_B)·2R = mismatch.
        scale_error_a_ppm: mismatch.map(|m| (global + m / 4.0) / (r_mm * 1000.0) * 1e6),
        scale_error_b_ppm: mismatch.map(|m| (global - m / 4.0) / (r_mm * 1000.0) * 1e6),
        squareness_um_per_m: v(Param::Sin2).map(|s2| -2.0 * s2 / (r_mm / 1000.0)),
        straightness_a_um: v(Param::StraightA).map(|d| -d),
        straightness_b_um: v(Param::StraightB).map(|d| -d),
        servo_mismatch_ms: v(Param::DirSin2)
            .filter(|_| feed_mm_s > 0.0)
            .map(|m2| 2.0 * m2 / feed_mm_s),
        sin_4_theta_um: v(Param::Sin4),
        backlash_a_pos_um: v(Param::Backlash { axis: 0, end: 1 }),
        backlash_a_neg_um: v(Param::Backlash { axis: 0, end: -1 }),
        backlash_b_pos_um: v(Param::Backlash { axis: 1, end: 1 }),
        backlash_b_neg_um: v(Param::Backlash { axis: 1, end: -1 }),
        lateral_play_a_um: v(Param::LateralPlay { axis: 0 }),
        lateral_play_b_um: v(Param::LateralPlay { axis: 1 }),
        reversal_spikes_a_pos_um: spike(0, 1),
        reversal_spikes_a_neg_um: spike(0, -1),
        reversal_spikes_b_pos_um: spike(1, 1),
        reversal_spikes_b_neg_um: spike(1, -1),
        cyclic_pitch_a_mm: pitches[0].filter(|_| {
            v(Param::Cyclic { axis: 0, d: 1, cos: false })
                .or(v(Param::Cyclic { axis: 0, d: -1, cos: false }))
                .is_some()
        }),
        cyclic_pitch_b_mm: pitches[1].filter(|_| {
            v(Param::Cyclic { axis: 1, d: 1, cos: false })
                .or(v(Param::Cyclic { axis: 1, d: -1, cos: false }))
                .is_some()
        }),
        cyclic_a_fwd: cyclic(0, 1),
        cyclic_a_rev: cyclic(0, -1),
        cyclic_b_fwd: cyclic(1, 1),
        cyclic_b_rev: cyclic(1, -1),
        drift_um_per_min: v(Param::Drift),
    }
}

/// Inverse of a symmetric 3×3 matrix by cofactors (None when singular).
fn invert3(m: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c =
        |r0: usize, r1: usize, c0: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let cof = [
        [c(1, 2, 1, 2), -c(1, 2, 0, 2), c(1, 2, 0, 1)],
        [-c(0, 2, 1, 2), c(0, 2, 0, 2), -c(0, 2, 0, 1)],
        [c(0, 1, 1, 2), -c(0, 1, 0, 2), c(0, 1, 0, 1)],
    ];
    let det = m[0][0] * cof[0][0] + m[0][1] * cof[0][1] + m[0][2] * cof[0][2];
    if det.abs() < 1e-300 {
        return None;
    }
    // The adjugate is the transpose of the cofactors.
    Some([0, 1, 2].map(|i| [0, 1, 2].map(|j| cof[j][i] / det)))
}
