//! The analysis of a test: the ISO evaluation, the fit, the derived error
//! values in Renishaw's conventions, influence and ranking, and the
//! what-if figures.

use ballbar_data::Test;

use crate::config::AnalysisConfig;
use crate::error::FitError;
use crate::fit::{
    Base, Columns, Solution, Stats, scan_lag, scan_pitch, scan_spike_shape, solve_with,
};
use crate::identify;
use crate::influence::{Inputs, run_ranges, term_reports};
use crate::iso::{RunPoints, evaluate};
use crate::model::{Lag, Param, Recipe, Sample, Shape, SpikeShape, Term, recipe};
use crate::report::{Analysis, FitReport, FittedParameter, ModelTrace};
use crate::values::{error_values, value, withhold_traded_set_up};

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
        crate::trig::sin_cos_slice(&theta, &mut sin, &mut cos);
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
        cache.keep_near(crate::fit::spike_reach(
            &config.spike_widths_deg,
            &config.spike_breakaways_deg,
        ));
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
    let unlagged = params.iter().any(is_cyc).then(|| crate::fit::Unlagged::of_runs(runs));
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
    let ranges = run_ranges(run_of, runs.len());
    let terms = term_reports(&Inputs {
        sol: &sol,
        runs,
        own_circles: &own_circles,
        samples,
        ranges: &ranges,
        excluded: &config.exclude,
        not_identifiable: &not_identifiable,
        flagged: &flagged,
    });
    let mut errors = error_values(test, &sol, runs, &ranges, &shape, pitches);
    withhold_traded_set_up(&mut errors, &flagged);
    // Only the residual is read from here on: the columns go before the
    // model traces are made.
    (sol.columns, sol.extents) = (Vec::new(), Vec::new());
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
