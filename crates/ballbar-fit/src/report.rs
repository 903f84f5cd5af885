//! The analysis's public report: owned, serialisable values with units in
//! their names. Angles, directions and signs follow `docs/conventions.md`
//! (θ from +A towards +B, d = +1 CCW and −1 CW, a positive radial deviation
//! outside the nominal circle); the derived values take Renishaw's signs,
//! each given with its equation in `docs/fit.md` ("Reported values and
//! Renishaw's conventions").

use ballbar_data::Direction;
use serde::{Deserialize, Serialize};

use crate::axis::{Axis, End};
use crate::identify;
use crate::iso::IsoEvaluation;
use crate::model::{Param, SpikeShape, Term};
use crate::values::mean2;

/// A fitted parameter with its standard error: one coefficient of the
/// model's design (`docs/fit.md`, "The error model"), in the model's sign
/// (not Renishaw's: [`ErrorValues`] carries those), named by its term and,
/// where the term has several, which of them: its run, its axis (the
/// centre's), its reversal or its part (a cyclic error's sine or cosine).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FittedParameter {
    /// The term it belongs to.
    pub term: Term,
    /// The run, for the radius, centre and cyclic terms.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<Direction>,
    /// The axis, for the centre.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<Axis>,
    /// The reversal, for backlash and spikes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end: Option<End>,
    /// The part, for cyclic errors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub part: Option<CyclicPart>,
    /// Its coefficient, in `unit`: radial deviation per unit of its basis
    /// function.
    pub value: f64,
    /// Its standard error, same unit.
    pub std_err: f64,
    /// `µm`, or `µm/min` for drift.
    pub unit: String,
}

/// The sine or cosine part of a cyclic error.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CyclicPart {
    /// The coefficient of `sin(2πx/p)`.
    Sin,
    /// The coefficient of `cos(2πx/p)`.
    Cos,
}

impl FittedParameter {
    /// The report of parameter `p`, its coefficient and standard error.
    pub(crate) fn new(p: Param, value: f64, std_err: f64) -> FittedParameter {
        let (run, axis, end, part) = match p {
            Param::Radius { run } => (Some(run), None, None, None),
            Param::CentreA { run } => (Some(run), Some(Axis::A), None, None),
            Param::CentreB { run } => (Some(run), Some(Axis::B), None, None),
            Param::Backlash { end, .. } | Param::Spike { end, .. } => (None, None, Some(end), None),
            Param::Cyclic { run, cos, .. } => {
                (Some(run), None, None, Some(if cos { CyclicPart::Cos } else { CyclicPart::Sin }))
            }
            Param::Cos2
            | Param::Sin2
            | Param::DirSin2
            | Param::StraightA
            | Param::StraightB
            | Param::Sin4
            | Param::LateralPlay { .. }
            | Param::Drift => (None, None, None, None),
        };
        let unit = if p == Param::Drift { "µm/min" } else { "µm" };
        FittedParameter {
            term: p.term(),
            run,
            axis,
            end,
            part,
            value,
            std_err,
            unit: unit.to_string(),
        }
    }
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
pub struct CyclicValues<T = f64> {
    /// Amplitude of `A·sin(2πx/p + φ)` along the axis, µm.
    pub amplitude_um: T,
    /// Phase φ, degrees in [0, 360), position x from the test centre.
    pub phase_deg: T,
    /// Peak-to-valley of its contribution to the trace in that run, µm
    /// (Renishaw's `AF_CYCLIC_ERROR_*`).
    pub peak_to_valley_um: T,
}

/// The error values in the units and signs Renishaw writes
/// (`docs/fit.md` gives each convention with its equation). A value the
/// test does not identify is absent (`None`, and left out of JSON); its
/// term's [`TermReport`] says why.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ErrorValues<T = f64> {
    /// Mean centre along A over the runs, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centre_offset_a_um: Option<T>,
    /// Mean centre along B over the runs, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centre_offset_b_um: Option<T>,
    /// Centre shift CW − CCW along A, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset_a_shift_um: Option<T>,
    /// Centre shift CW − CCW along B, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset_b_shift_um: Option<T>,
    /// Radius change CW − CCW, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius_change_um: Option<T>,
    /// Global scale: the mean radius offset, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub global_scale_um: Option<T>,
    /// Scale mismatch `(s_A − s_B)·2R = 4·c2`, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale_mismatch_um: Option<T>,
    /// Scale error of A, `(r₀ + mismatch/4)/R` with r₀ the global scale,
    /// ppm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale_error_a_ppm: Option<T>,
    /// Scale error of B, `(r₀ − mismatch/4)/R`, ppm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale_error_b_ppm: Option<T>,
    /// Squareness `−2·s2/R`, µm/m: Renishaw's sign, so positive is an obtuse
    /// angle between +A and +B (`docs/conventions.md`, "Squareness").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub squareness_um_per_m: Option<T>,
    /// Straightness of A, µm: −δ for the bow δ of the model's
    /// `−(δ/4)·sin 3θ` (Renishaw's sign).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub straightness_a_um: Option<T>,
    /// Straightness of B, µm: −δ for the bow δ of `(δ/4)·cos 3θ`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub straightness_b_um: Option<T>,
    /// Servo mismatch `2·m2/F` (F in mm/s), ms: the lag of A less that of
    /// B (`docs/conventions.md`, "Servo mismatch").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub servo_mismatch_ms: Option<T>,
    /// The direction-dependent sin 4θ term s4 of `½·d·s4·sin 4θ`, µm
    /// (`docs/conventions.md`, "Sin 4θ").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sin_4_theta_um: Option<T>,
    /// Backlash of A at the +A and −A reversals, µm: the lost motion,
    /// positive when the trace steps from inside to outside in the
    /// direction of travel (`docs/conventions.md`, "Backlash sign").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backlash_a_pos_um: Option<T>,
    /// See `backlash_a_pos_um`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backlash_a_neg_um: Option<T>,
    /// Backlash of B at the +B and −B reversals, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backlash_b_pos_um: Option<T>,
    /// See `backlash_b_pos_um`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backlash_b_neg_um: Option<T>,
    /// Lateral play of A: the coefficient of `½·d·|cos θ|`, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lateral_play_a_um: Option<T>,
    /// Lateral play of B: the coefficient of `½·d·|sin θ|`, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lateral_play_b_um: Option<T>,
    /// Reversal spike height at the +A / −A reversal, µm, outward positive.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reversal_spikes_a_pos_um: Option<T>,
    /// See `reversal_spikes_a_pos_um`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reversal_spikes_a_neg_um: Option<T>,
    /// Reversal spike height at the +B / −B reversal, µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reversal_spikes_b_pos_um: Option<T>,
    /// See `reversal_spikes_b_pos_um`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reversal_spikes_b_neg_um: Option<T>,
    /// Cyclic pitch of A found by the pitch search, mm; absent when no
    /// cyclic error of A is fitted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cyclic_pitch_a_mm: Option<T>,
    /// Cyclic pitch of B, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cyclic_pitch_b_mm: Option<T>,
    /// Cyclic error of A in the CCW (forward) and CW (reverse) runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cyclic_a_fwd: Option<CyclicValues<T>>,
    /// See `cyclic_a_fwd`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cyclic_a_rev: Option<CyclicValues<T>>,
    /// Cyclic error of B, forward.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cyclic_b_fwd: Option<CyclicValues<T>>,
    /// Cyclic error of B, reverse.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cyclic_b_rev: Option<CyclicValues<T>>,
    /// Drift, µm/min, time from each run's middle sample.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drift_um_per_min: Option<T>,
    /// Positional tolerance, µm (Renishaw's `AF_POSITIONAL_TOLERANCE`): the
    /// positioning error over the test's diameter that the scale errors,
    /// squareness, backlash and straightness add up to (`docs/fit.md`);
    /// absent unless all of them are reported.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub positional_tolerance_um: Option<T>,
}

impl<T> ErrorValues<T> {
    /// The same members, each mapped by `f`; a member is absent where `f`
    /// gives none (a cyclic run's where any of its three does).
    pub(crate) fn map<U>(&self, f: impl Fn(&T) -> Option<U>) -> ErrorValues<U> {
        // Every member named, so that a new one is not left out unseen.
        let ErrorValues {
            centre_offset_a_um,
            centre_offset_b_um,
            offset_a_shift_um,
            offset_b_shift_um,
            radius_change_um,
            global_scale_um,
            scale_mismatch_um,
            scale_error_a_ppm,
            scale_error_b_ppm,
            squareness_um_per_m,
            straightness_a_um,
            straightness_b_um,
            servo_mismatch_ms,
            sin_4_theta_um,
            backlash_a_pos_um,
            backlash_a_neg_um,
            backlash_b_pos_um,
            backlash_b_neg_um,
            lateral_play_a_um,
            lateral_play_b_um,
            reversal_spikes_a_pos_um,
            reversal_spikes_a_neg_um,
            reversal_spikes_b_pos_um,
            reversal_spikes_b_neg_um,
            cyclic_pitch_a_mm,
            cyclic_pitch_b_mm,
            cyclic_a_fwd,
            cyclic_a_rev,
            cyclic_b_fwd,
            cyclic_b_rev,
            drift_um_per_min,
            positional_tolerance_um,
        } = self;
        let o = |x: &Option<T>| x.as_ref().and_then(&f);
        let c = |x: &Option<CyclicValues<T>>| {
            let x = x.as_ref()?;
            Some(CyclicValues {
                amplitude_um: f(&x.amplitude_um)?,
                phase_deg: f(&x.phase_deg)?,
                peak_to_valley_um: f(&x.peak_to_valley_um)?,
            })
        };
        ErrorValues {
            centre_offset_a_um: o(centre_offset_a_um),
            centre_offset_b_um: o(centre_offset_b_um),
            offset_a_shift_um: o(offset_a_shift_um),
            offset_b_shift_um: o(offset_b_shift_um),
            radius_change_um: o(radius_change_um),
            global_scale_um: o(global_scale_um),
            scale_mismatch_um: o(scale_mismatch_um),
            scale_error_a_ppm: o(scale_error_a_ppm),
            scale_error_b_ppm: o(scale_error_b_ppm),
            squareness_um_per_m: o(squareness_um_per_m),
            straightness_a_um: o(straightness_a_um),
            straightness_b_um: o(straightness_b_um),
            servo_mismatch_ms: o(servo_mismatch_ms),
            sin_4_theta_um: o(sin_4_theta_um),
            backlash_a_pos_um: o(backlash_a_pos_um),
            backlash_a_neg_um: o(backlash_a_neg_um),
            backlash_b_pos_um: o(backlash_b_pos_um),
            backlash_b_neg_um: o(backlash_b_neg_um),
            lateral_play_a_um: o(lateral_play_a_um),
            lateral_play_b_um: o(lateral_play_b_um),
            reversal_spikes_a_pos_um: o(reversal_spikes_a_pos_um),
            reversal_spikes_a_neg_um: o(reversal_spikes_a_neg_um),
            reversal_spikes_b_pos_um: o(reversal_spikes_b_pos_um),
            reversal_spikes_b_neg_um: o(reversal_spikes_b_neg_um),
            cyclic_pitch_a_mm: o(cyclic_pitch_a_mm),
            cyclic_pitch_b_mm: o(cyclic_pitch_b_mm),
            cyclic_a_fwd: c(cyclic_a_fwd),
            cyclic_a_rev: c(cyclic_a_rev),
            cyclic_b_fwd: c(cyclic_b_fwd),
            cyclic_b_rev: c(cyclic_b_rev),
            drift_um_per_min: o(drift_um_per_min),
            positional_tolerance_um: o(positional_tolerance_um),
        }
    }
}

impl<T: Copy> ErrorValues<T> {
    /// The backlash at one reversal, µm (or its σ).
    pub fn backlash_um(&self, axis: Axis, end: End) -> Option<T> {
        match (axis, end) {
            (Axis::A, End::Plus) => self.backlash_a_pos_um,
            (Axis::A, End::Minus) => self.backlash_a_neg_um,
            (Axis::B, End::Plus) => self.backlash_b_pos_um,
            (Axis::B, End::Minus) => self.backlash_b_neg_um,
        }
    }

    /// The reversal spike at one reversal, µm (or its σ).
    pub fn reversal_spikes_um(&self, axis: Axis, end: End) -> Option<T> {
        match (axis, end) {
            (Axis::A, End::Plus) => self.reversal_spikes_a_pos_um,
            (Axis::A, End::Minus) => self.reversal_spikes_a_neg_um,
            (Axis::B, End::Plus) => self.reversal_spikes_b_pos_um,
            (Axis::B, End::Minus) => self.reversal_spikes_b_neg_um,
        }
    }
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

impl ModelTrace {
    /// The measured trace's harmonic of `order` cycles a turn, µm: its
    /// sine and cosine coefficients over the samples, (2/N)·Σ mᵢ·sin kθᵢ
    /// and (2/N)·Σ mᵢ·cos kθᵢ (the amplitudes on samples spread evenly
    /// over whole turns). Both zero for a run without samples.
    pub fn measured_harmonic_um(&self, order: u32) -> (f64, f64) {
        let n = self.angle_deg.len().min(self.measured_um.len());
        if n == 0 {
            return (0.0, 0.0);
        }
        let k = f64::from(order);
        let phase: Vec<f64> = self.angle_deg[..n].iter().map(|a| k * a.to_radians()).collect();
        let (mut sin, mut cos) = (vec![0.0; n], vec![0.0; n]);
        crate::kernels::sin_cos_slice(&phase, &mut sin, &mut cos);
        let m = &self.measured_um[..n];
        let w = 2.0 / n as f64;
        (w * crate::kernels::dot(m, &sin), w * crate::kernels::dot(m, &cos))
    }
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
    /// The standard error of each of `errors`, same member and unit
    /// (absent where the value is, and for the cyclic pitches, which a
    /// search finds).
    pub errors_std_err: ErrorValues,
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
    /// The diagnostics' `AF_CIRCULARITY` (`renishaw_features`), made with
    /// the analysis from the runs it read, where they are at hand; not
    /// reported on its own (an analysis read back from JSON has it made
    /// again from its test).
    #[serde(skip)]
    pub(crate) diagnostic_circularity_um: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backlash_global_is_the_mean_and_mismatch_half_the_difference() {
        let e = ErrorValues {
            backlash_a_pos_um: Some(3.0),
            backlash_a_neg_um: Some(1.0),
            backlash_b_pos_um: Some(2.0),
            ..ErrorValues::default()
        };
        assert_eq!(e.backlash_a_global_um(), Some(2.0));
        assert_eq!(e.backlash_a_mismatch_um(), Some(1.0));
        // One reversal only: its value is the global, and no mismatch.
        assert_eq!(e.backlash_b_global_um(), Some(2.0));
        assert_eq!(e.backlash_b_mismatch_um(), None);
    }

    #[test]
    fn each_reversal_reads_its_own_member() {
        let e = ErrorValues {
            backlash_a_pos_um: Some(1),
            backlash_a_neg_um: Some(2),
            backlash_b_pos_um: Some(3),
            reversal_spikes_a_neg_um: Some(5),
            reversal_spikes_b_pos_um: Some(6),
            reversal_spikes_b_neg_um: Some(7),
            ..ErrorValues::default()
        };
        let at = |f: &dyn Fn(Axis, End) -> Option<i32>| {
            [
                (Axis::A, End::Plus),
                (Axis::A, End::Minus),
                (Axis::B, End::Plus),
                (Axis::B, End::Minus),
            ]
            .map(|(a, end)| f(a, end))
        };
        assert_eq!(at(&|a, end| e.backlash_um(a, end)), [Some(1), Some(2), Some(3), None]);
        assert_eq!(at(&|a, end| e.reversal_spikes_um(a, end)), [None, Some(5), Some(6), Some(7)]);
    }

    fn term(term: Term, rank: Option<usize>) -> TermReport {
        TermReport {
            term,
            identifiable: true,
            reason: None,
            influence_um: None,
            share_percent: None,
            rank,
            circular_deviation_without_um: None,
            largest_correlation: None,
            variance_inflation: None,
        }
    }

    #[test]
    fn the_ranking_lists_the_ranked_terms_by_rank() {
        let fit = FitReport {
            parameters: Vec::new(),
            terms: vec![
                term(Term::Radius, None),
                term(Term::Squareness, Some(2)),
                term(Term::BacklashA, Some(1)),
                term(Term::Drift, None),
                term(Term::ServoMismatch, Some(3)),
            ],
            errors: ErrorValues::default(),
            errors_std_err: ErrorValues::default(),
            residual_rms_um: 0.0,
            condition_number: 1.0,
            spike_shape: [SpikeShape::Decay { width_deg: 1.0 }; 2],
            lag_deg: 0.0,
            samples: 0,
            model_trace: Vec::new(),
        };
        let order: Vec<Term> = fit.ranking().iter().map(|t| t.term).collect();
        assert_eq!(order, [Term::BacklashA, Term::Squareness, Term::ServoMismatch]);
        assert_eq!(fit.term(Term::Drift).map(|t| t.rank), Some(None));
        assert!(fit.term(Term::Sin4Theta).is_none());
    }

    #[test]
    fn a_harmonic_of_the_measured_trace_reads_its_amplitudes() {
        // 2 sin 3θ + 0.5 cos 3θ + 1.5 cos θ on 1 440 samples over a turn:
        // the third harmonic reads (2, 0.5), the first (0, 1.5), the
        // second nothing, each as the plain sums read them.
        let angle_deg: Vec<f64> = (0..1440).map(|i| f64::from(i) * 0.25).collect();
        let measured_um: Vec<f64> = angle_deg
            .iter()
            .map(|a| {
                let t = a.to_radians();
                2.0 * (3.0 * t).sin() + 0.5 * (3.0 * t).cos() + 1.5 * t.cos()
            })
            .collect();
        let trace = ModelTrace {
            direction: Direction::Ccw,
            model_um: vec![0.0; angle_deg.len()],
            angle_deg,
            measured_um,
        };
        let plain = |k: f64| {
            let n = trace.angle_deg.len() as f64;
            trace.angle_deg.iter().zip(&trace.measured_um).fold((0.0, 0.0), |(s, c), (&a, &v)| {
                let p = k * a.to_radians();
                (s + 2.0 * v * p.sin() / n, c + 2.0 * v * p.cos() / n)
            })
        };
        for (order, want) in [(3, (2.0, 0.5)), (1, (0.0, 1.5)), (2, (0.0, 0.0))] {
            let (s, c) = trace.measured_harmonic_um(order);
            let (ps, pc) = plain(f64::from(order));
            assert!((s - want.0).abs() < 1e-12 && (c - want.1).abs() < 1e-12, "{order}: {s} {c}");
            assert!((s - ps).abs() < 1e-13 && (c - pc).abs() < 1e-13, "{order}: {s} {c}");
        }
        let empty =
            ModelTrace { angle_deg: vec![], model_um: vec![], measured_um: vec![], ..trace };
        assert_eq!(empty.measured_harmonic_um(3), (0.0, 0.0));
    }
}
