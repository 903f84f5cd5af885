//! The identified machine (`docs/identification.md`, "Tuning the identified
//! drive"): per axis what ballbar tests tell of its drive (the loop gain
//! Kv, the following error at which it breaks away after a reversal, the
//! lost motion, each with its standard error) and the geometric errors the
//! fit found, built by [`identify_machine`] (tests at several feeds) or
//! [`identify_machine_from_traces`] (tests at one feed, each from its
//! trace). It is the one seam between identification and tuning: whichever
//! way the drive is identified, tuning reads only this.
//!
//! [`IdentifiedMachine::model`] turns it into the simulator's [`Machine`]
//! for an assumed motor and screw: the controller's Kp set to give each
//! axis's Kv, static friction set to give its breakaway following error
//! (`M_s = Kv·e_b/(K2·Kg)`, so the trace does not depend on the motor
//! assumed), the lost motion, the geometric errors and the noise.

use ballbar_data::{Test, TestPlane};
use ballbar_fit::{Analysis, Axis, End};
use ballbar_sim::{
    AxisDrive, AxisErrors, Controller, DriveParameters, Friction, Machine, MachineErrors, ServoAxis,
};
use serde::Serialize;

use crate::identify::{Estimate, FeedIdentification, IdentifyError, IdentifyOptions};
use crate::trace::{TestIdentification, TraceOptions, identify_test};
use crate::{DiagnoseError, identify_feeds, sticks};

/// What one axis's drive is identified as.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IdentifiedAxis {
    /// The axis's name (X, Y, Z).
    pub axis: String,
    /// The position-loop gain Kv, 1/s.
    pub kv_per_s: Estimate,
    /// e_b, µm: the following error at which the axis broke away after
    /// its reversals (the weighted mean of its sticks); 0 where no
    /// stick-shaped spike was found.
    pub breakaway_following_error_um: Estimate,
    /// The sticks it was read from.
    pub sticks: usize,
    /// The lost motion at the reversal on the + side of the circle, µm.
    pub lost_motion_pos_um: Estimate,
    /// The lost motion at the − side, µm.
    pub lost_motion_neg_um: Estimate,
}

/// The geometric errors of the tests' fits (at no feed), in the
/// simulator's conventions (`docs/simulator.md`): squareness positive for
/// an acute angle, bows as the simulator's δ.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Geometry {
    /// Squareness of B to A, µm/m (acute positive: the fit's sign reversed).
    pub squareness_um_per_m: f64,
    /// Scale of A less that of B, ppm (the fit's scale mismatch).
    pub scale_difference_ppm: f64,
    /// Straightness bow of A, µm (the fit's sign reversed).
    pub straightness_a_um: f64,
    /// Straightness bow of B, µm.
    pub straightness_b_um: f64,
    /// The readings' noise σ, µm, from their second differences: the
    /// noise the model is simulated with.
    pub noise_um: f64,
}

/// How the drive was identified.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Source {
    /// Tests at two or more feeds ([`identify_feeds`]).
    Feeds(Box<FeedIdentification>),
    /// Tests at one feed, each axis's drive fitted to each test's trace
    /// near its reversals ([`identify_test`]).
    Traces {
        /// Each test's drives, in the order given.
        tests: Vec<TestIdentification>,
    },
}

/// A machine's two drives and geometric errors, identified from its tests.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IdentifiedMachine {
    /// The plane.
    pub plane: TestPlane,
    /// The test radius, mm.
    pub radius_mm: f64,
    /// The machine named by the tests.
    pub machine: String,
    /// τₑ assumed, ms.
    pub velocity_lag_ms: f64,
    /// The A and B axes.
    pub axes: [IdentifiedAxis; 2],
    /// The geometric errors.
    pub geometry: Geometry,
    /// How Kv was identified, with its details.
    pub source: Source,
}

/// The weighted mean of values with standard errors; 0 ± 0 for none.
fn mean(values: &[Estimate]) -> Estimate {
    if values.is_empty() {
        return Estimate { value: 0.0, std_err: 0.0 };
    }
    let w: Vec<f64> = values.iter().map(|e| e.std_err.max(1e-6).powi(-2)).collect();
    let sw: f64 = w.iter().sum();
    let value = values.iter().zip(&w).map(|(e, w)| w * e.value).sum::<f64>() / sw;
    Estimate { value, std_err: sw.sqrt().recip() }
}

/// A fitted value at no feed: the intercept of its least-squares line
/// against v² over the tests (0 where none fits it, the mean where all are
/// at one feed). The drive makes feed-dependent parts of the geometric
/// terms (two axes' amplitudes `1 − ω²(T² − 2τₑT)/2` differ: a scale
/// mismatch); the model's drive makes them again.
fn at_no_feed(tests: &[(&Test, &Analysis)], f: impl Fn(&Analysis) -> Option<f64>) -> f64 {
    let p: Vec<(f64, f64)> = tests
        .iter()
        .filter_map(|(t, a)| Some(((t.programmed_feed_mm_per_min / 60.0).powi(2), f(a)?)))
        .collect();
    if p.is_empty() {
        return 0.0;
    }
    let n = p.len() as f64;
    let xm = p.iter().map(|q| q.0).sum::<f64>() / n;
    let ym = p.iter().map(|q| q.1).sum::<f64>() / n;
    let sxx: f64 = p.iter().map(|q| (q.0 - xm).powi(2)).sum();
    if sxx <= 1e-12 * xm * xm {
        return ym;
    }
    let sxy: f64 = p.iter().map(|q| (q.0 - xm) * (q.1 - ym)).sum();
    ym - sxy / sxx * xm
}

/// The readings' white noise σ, µm: the median over the runs of
/// `1.4826·median|Δ²x|/√6` (a second difference of white noise has the
/// variance 6σ²). Second differences, unlike the fit's residual, hold
/// almost nothing of a smooth error the model leaves out.
fn noise_um(tests: &[(&Test, &Analysis)]) -> f64 {
    let mut per_run: Vec<f64> = tests
        .iter()
        .flat_map(|(t, _)| &t.runs)
        .filter_map(|r| {
            let x = r.readings_mm();
            let mut d: Vec<f64> =
                x.windows(3).map(|w| ((w[2] - 2.0 * w[1] + w[0]) * 1e3).abs()).collect();
            d.sort_by(f64::total_cmp);
            let m = *d.get(d.len() / 2)?;
            Some(1.4826 * m / 6f64.sqrt())
        })
        .collect();
    per_run.sort_by(f64::total_cmp);
    per_run.get(per_run.len() / 2).copied().unwrap_or(0.0)
}

/// Identifies a machine's drives and geometric errors from its tests of
/// one plane and radius: Kv per axis from tests at two or more feeds
/// ([`identify_feeds`]), each axis's breakaway following error from its
/// stick-shaped spikes ([`sticks`]), its lost motion and the geometry from
/// the fits.
///
/// # Errors
/// [`IdentifyError`] as [`identify_feeds`]: one test (one feed) gives
/// [`IdentifyError::OneFeed`].
pub fn identify_machine(
    tests: &[(&Test, &Analysis)],
    options: IdentifyOptions,
) -> Result<IdentifiedMachine, IdentifyError> {
    let feeds = identify_feeds(tests, options)?;
    let kv = [feeds.axes[0].kv_per_s, feeds.axes[1].kv_per_s];
    // Only e_b is used: the drive given to `sticks` sets just the N·m.
    let paper = DriveParameters::paper_table_1();
    let all: Vec<_> = tests.iter().flat_map(|(t, a)| sticks(t, a, kv, &paper)).collect();
    let axis = |k: Axis| {
        let name = feeds.axes[k.index()].axis.clone();
        let e_b: Vec<Estimate> =
            all.iter().filter(|s| s.axis == name).map(|s| s.breakaway_following_error_um).collect();
        let lost = |end: End| {
            let v: Vec<Estimate> = tests
                .iter()
                .filter_map(|(_, a)| {
                    let (e, s) = (&a.fit.errors, &a.fit.errors_std_err);
                    let value = e.backlash_um(k, end)?;
                    Some(Estimate { value, std_err: s.backlash_um(k, end).unwrap_or(0.0) })
                })
                .collect();
            mean(&v)
        };
        IdentifiedAxis {
            axis: name,
            kv_per_s: kv[k.index()],
            breakaway_following_error_um: mean(&e_b),
            sticks: e_b.len(),
            lost_motion_pos_um: lost(End::Plus),
            lost_motion_neg_um: lost(End::Minus),
        }
    };
    Ok(IdentifiedMachine {
        plane: tests[0].0.plane.test_plane,
        radius_mm: feeds.radius_mm,
        machine: feeds.machine.clone(),
        velocity_lag_ms: options.velocity_lag_ms,
        axes: [axis(Axis::A), axis(Axis::B)],
        geometry: geometry_of(tests, feeds.radius_mm),
        source: Source::Feeds(Box::new(feeds)),
    })
}

/// [`identify_machine`] for tests all at one feed: each test's drives
/// fitted to its trace near the reversals ([`identify_test`], with the
/// drive `trace` assumes), Kv, breakaway following error and lost motion
/// their weighted means over the tests.
///
/// # Errors
/// [`IdentifyError`] as [`identify_test`] for any test, and
/// [`IdentifyError::LagsDisagree`] for a test whose fitted lags the servo
/// mismatch contradicts.
pub fn identify_machine_from_traces(
    tests: &[(&Test, &Analysis)],
    trace: &TraceOptions,
    velocity_lag_ms: f64,
) -> Result<IdentifiedMachine, IdentifyError> {
    crate::identify::check_set(tests)?;
    let fits = tests
        .iter()
        .enumerate()
        .map(|(i, (t, a))| {
            let id = identify_test(t, a, trace)?;
            match (id.fitted_lags_agree, id.fitted_lag_difference_ms) {
                (Some(false), Some(d)) => Err(IdentifyError::LagsDisagree {
                    fitted_ms: d.value,
                    servo_mismatch_ms: id.servo_mismatch_ms.value,
                    index: i + 1,
                }),
                _ => Ok(id),
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    let axis = |k: Axis| {
        let of = |id: &TestIdentification| id.axes[k.index()].clone();
        let e_b: Vec<Estimate> =
            fits.iter().filter_map(|id| of(id).breakaway_following_error_um).collect();
        let lost = |end: End| {
            let v: Vec<Estimate> = fits
                .iter()
                .zip(tests)
                .filter_map(|(id, (_, a))| {
                    of(id).lost_motion_um[end.index()].or_else(|| {
                        let (e, s) = (&a.fit.errors, &a.fit.errors_std_err);
                        let value = e.backlash_um(k, end)?;
                        Some(Estimate { value, std_err: s.backlash_um(k, end).unwrap_or(0.0) })
                    })
                })
                .collect();
            mean(&v)
        };
        let kv: Vec<Estimate> = fits.iter().map(|id| of(id).kv_per_s).collect();
        IdentifiedAxis {
            axis: of(&fits[0]).axis,
            kv_per_s: mean(&kv),
            breakaway_following_error_um: mean(&e_b),
            sticks: e_b.len(),
            lost_motion_pos_um: lost(End::Plus),
            lost_motion_neg_um: lost(End::Minus),
        }
    };
    let first = tests[0].0;
    Ok(IdentifiedMachine {
        plane: first.plane.test_plane,
        radius_mm: first.test_radius_mm,
        machine: first.machine.clone(),
        velocity_lag_ms,
        axes: [axis(Axis::A), axis(Axis::B)],
        geometry: geometry_of(tests, first.test_radius_mm),
        source: Source::Traces { tests: fits },
    })
}

/// The geometric errors at no feed, in the simulator's signs, and the noise.
fn geometry_of(tests: &[(&Test, &Analysis)], r_mm: f64) -> Geometry {
    Geometry {
        squareness_um_per_m: -at_no_feed(tests, |a| a.fit.errors.squareness_um_per_m),
        // mismatch = (s_A − s_B)·2R, µm with s in ppm and R in mm.
        scale_difference_ppm: at_no_feed(tests, |a| a.fit.errors.scale_mismatch_um) / (2e-3 * r_mm),
        straightness_a_um: -at_no_feed(tests, |a| a.fit.errors.straightness_a_um),
        straightness_b_um: -at_no_feed(tests, |a| a.fit.errors.straightness_b_um),
        noise_um: noise_um(tests),
    }
}

/// The controller gain that gives loop gain `kv_per_s` on `params`, P only.
pub fn controller_for(params: &DriveParameters, kv_per_s: f64) -> Controller {
    Controller { kp: params.kp_for_loop_gain(kv_per_s), kd: 0.0 }
}

/// The static friction torque that makes an axis of loop gain `kv_per_s`
/// on `params` break away at following error `e_b_um`, N·m.
pub fn static_friction_nm(params: &DriveParameters, kv_per_s: f64, e_b_um: f64) -> f64 {
    let d = params.derived();
    kv_per_s * e_b_um * 1e-6 / (d.k2_rad_per_n_m_s * d.kg_m_per_rad)
}

impl IdentifiedMachine {
    /// The simulator's machine of this identification on the motor and
    /// screw `params` (its velocity loop and controller period should be
    /// those τₑ assumed).
    ///
    /// # Errors
    /// [`DiagnoseError::Simulation`] when a parameter is outside the
    /// simulator's bounds (a Kp or a friction torque the drive cannot have).
    pub fn model(&self, params: &DriveParameters) -> Result<Machine, DiagnoseError> {
        let drive = |a: &IdentifiedAxis| {
            let kv = a.kv_per_s.value;
            let e_b = a.breakaway_following_error_um.value.max(0.0);
            AxisDrive::Servo(ServoAxis {
                params: params.clone(),
                controller: controller_for(params, kv),
                friction: Friction {
                    coulomb_nm: 0.0,
                    static_nm: static_friction_nm(params, kv, e_b),
                },
                load_force_n: 0.0,
            })
        };
        let lost = |a: &IdentifiedAxis| AxisErrors {
            backlash_pos_um: a.lost_motion_pos_um.value.max(0.0),
            backlash_neg_um: a.lost_motion_neg_um.value.max(0.0),
            ..AxisErrors::default()
        };
        let g = &self.geometry;
        let [a, b] = &self.axes;
        let machine = Machine {
            a: drive(a),
            b: drive(b),
            errors: MachineErrors {
                a: AxisErrors {
                    scale_ppm: 0.5 * g.scale_difference_ppm,
                    straightness_um: g.straightness_a_um,
                    ..lost(a)
                },
                b: AxisErrors {
                    scale_ppm: -0.5 * g.scale_difference_ppm,
                    straightness_um: g.straightness_b_um,
                    ..lost(b)
                },
                squareness_um_per_m: g.squareness_um_per_m,
                noise_um: g.noise_um,
                ..MachineErrors::default()
            },
        };
        machine.validate()?;
        Ok(machine)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_weighted_mean_weighs_by_the_inverse_variance() {
        let e = |value, std_err| Estimate { value, std_err };
        // Weights 1/1 and 1/4: (1·1 + 4·0.25)/(1.25) = 1.6, σ = 1/√1.25.
        let m = mean(&[e(1.0, 1.0), e(4.0, 2.0)]);
        assert!((m.value - 1.6).abs() < 1e-12);
        assert!((m.std_err - 1.25f64.sqrt().recip()).abs() < 1e-12);
        assert_eq!(mean(&[]), e(0.0, 0.0));
    }

    #[test]
    fn controller_and_friction_give_the_loop_gain_and_the_breakaway_error() {
        let p = DriveParameters::paper_table_1();
        let c = controller_for(&p, 30.0);
        assert!((p.closed_loop(c.kp).k_per_s - 30.0).abs() < 1e-9);
        // M_s·K2·Kg/Kv is the following error back, µm.
        let m = static_friction_nm(&p, 30.0, 12.0);
        let d = p.derived();
        let e_um = m * d.k2_rad_per_n_m_s * d.kg_m_per_rad / 30.0 * 1e6;
        assert!((e_um - 12.0).abs() < 1e-9);
    }
}
