//! The pitch of each axis's cyclic error: the FFT spectrum of the residual
//! over axis position starts the search, Newton's method on the exact
//! residual ([`CyclicScan`]) ends it.

use ballbar_data::Direction;

use super::cyclic::{CyclicScan, Unlagged};
use crate::axis::Axis;
use crate::model::{Sample, Shape};

/// The pitch (mm) of one axis's cyclic error that explains most of `y`.
///
/// The cyclic term is `proj(θ)·sin(2π·x/p + φ)` with `x` the axis position,
/// so its fit against every pitch at once is a Fourier transform of the
/// weights `y·proj` over x. They are binned on a uniform grid of x with at
/// least 8 bins to a period of the shortest pitch (256 bins over the
/// diameter at least, a power of two), zero-padded four times, and
/// transformed with one FFT per pair of runs: the padded bins are 8R/k
/// apart in pitch whatever the bin count. The two strongest peaks of the
/// summed power within the pitch range are then refined by Newton's method
/// on the exact residual, and the better kept: the spectrum only starts the
/// search.
pub(crate) fn scan_pitch(
    axis: Axis,
    unlagged: &Unlagged<'_>,
    dirs: &[Direction],
    samples: &[Sample],
    y: &[f64],
    shape: &Shape,
    range_mm: (f64, f64),
) -> Option<f64> {
    use rustfft::num_complex::Complex;
    let (lo, hi) = range_mm;
    if !(lo > 0.0 && hi > lo) {
        return None;
    }
    // Binning puts a sample at most half a bin from its place: an 8th of
    // the shortest period is a phase error of at most π/8 there (a power
    // lost of 5 % at most, which moves no peak far; the exact residual
    // decides the pitch).
    let bins = (16.0 * shape.radius_mm / lo).clamp(256.0, 1048576.0) as usize;
    let len = 4 * bins.next_power_of_two();
    // Planned once per length and process (the twiddles cost more than a
    // transform); the planner keeps the plans.
    static PLANNER: std::sync::Mutex<Option<rustfft::FftPlanner<f64>>> =
        std::sync::Mutex::new(None);
    let fft = {
        let mut planner = PLANNER.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        planner.get_or_insert_with(rustfft::FftPlanner::new).plan_fft_forward(len)
    };
    // The transform's buffers are kept per thread: fresh ones of this size
    // come from the system zeroed page by page, which cost more than the
    // transform.
    thread_local! {
        static BUFFERS: std::cell::RefCell<[Vec<Complex<f64>>; 2]> =
            const { std::cell::RefCell::new([Vec::new(), Vec::new()]) };
    }
    BUFFERS.with_borrow_mut(|[buf, scratch]| {
        buf.resize(len, Complex::new(0.0, 0.0));
        scratch.resize(fft.get_inplace_scratch_len(), Complex::new(0.0, 0.0));
        pitch_spectrum((axis, unlagged), dirs, samples, y, shape, range_mm, (&*fft, buf, scratch))
    })
}

/// The spectrum and refinement of [`scan_pitch`], with its FFT and buffers.
#[allow(clippy::type_complexity)] // the FFT with its two buffers
fn pitch_spectrum(
    (axis, unlagged): (Axis, &Unlagged<'_>),
    dirs: &[Direction],
    samples: &[Sample],
    y: &[f64],
    shape: &Shape,
    (lo, hi): (f64, f64),
    (fft, buf, scratch): (
        &dyn rustfft::Fft<f64>,
        &mut [rustfft::num_complex::Complex<f64>],
        &mut [rustfft::num_complex::Complex<f64>],
    ),
) -> Option<f64> {
    use rustfft::num_complex::Complex;
    let pad = buf.len();
    let bins = pad / 4;
    let r = shape.radius_mm;
    let bin_mm = 2.0 * r / bins as f64;
    // Bin k is k cycles over pad·bin mm: pitch = pad·bin/k. Only the bins
    // of the pitch range and their neighbours are read.
    let span = pad as f64 * bin_mm;
    let k_lo = ((span / hi).ceil() as usize).max(1);
    let k_hi = ((span / lo).floor() as usize).min(pad / 2 - 1);
    if k_lo >= k_hi {
        return None;
    }
    let mut power = vec![0.0f64; k_hi + 2];
    // Two runs' real weights share one complex transform (the first in the
    // real part, the second in the imaginary part): the sum of their
    // powers at bin k is (|Z_k|² + |Z_{N−k}|²)/2.
    for pair in dirs.chunks(2) {
        buf.iter_mut().for_each(|c| *c = Complex::new(0.0, 0.0));
        for (s, &v) in samples.iter().zip(y) {
            let Some(slot) = pair.iter().position(|&d| (s.d > 0.0) == (d == Direction::Ccw)) else {
                continue;
            };
            let (proj, x) = if axis == Axis::A { (s.cos, r * s.cos) } else { (s.sin, r * s.sin) };
            let k = (((x + r) / bin_mm) as usize).min(bins - 1);
            if slot == 0 {
                buf[k].re += v * proj;
            } else {
                buf[k].im += v * proj;
            }
        }
        fft.process_with_scratch(buf, scratch);
        for (k, p) in power.iter_mut().enumerate().skip(k_lo - 1) {
            *p += if pair.len() == 2 {
                // Bin N − k, read without an integer division per bin.
                0.5 * (buf[k].norm_sqr() + buf[if k == 0 { 0 } else { pad - k }].norm_sqr())
            } else {
                buf[k].norm_sqr()
            };
        }
    }
    let local = (k_lo..=k_hi).filter(|&k| power[k] >= power[k - 1] && power[k] >= power[k + 1]);
    let mut peaks = two_strongest(local, &power);
    // Two peaks: the strongest and its nearest rival (aliases of one pitch).
    // The power is the explained sum of squares to within the spectrum's
    // scalloping and binning (about ten percent together), so a rival with
    // a quarter of the power cannot win and is not looked at.
    if let [first, second] = peaks[..]
        && power[second] < 0.25 * power[first]
    {
        peaks.truncate(1);
    }
    let scan = CyclicScan::at_lag(unlagged, axis, y, r, shape.lag, false);
    let starts: Vec<_> = peaks
        .into_iter()
        .map(|k| {
            // The exact residual's minimum between the neighbouring bins,
            // from the spectrum's own peak between them (a parabola through
            // the three bins).
            let bracket = (span / (k as f64 + 1.0), span / (k as f64 - 1.0).max(0.5));
            let (pm, p0, pp) = (power[k - 1], power[k], power[k + 1]);
            let curve = pm - 2.0 * p0 + pp;
            let shift = if curve < 0.0 { (0.5 * (pm - pp) / curve).clamp(-0.5, 0.5) } else { 0.0 };
            let start = span / (k as f64 + shift);
            let at = scan.at_pitch(dirs, start);
            // What Newton's first step predicts: the least residual and
            // the gain on the start; none where it cannot step.
            let w = scan.omega(start);
            let (f, g, h) = at;
            let step_in =
                h > 0.0 && (scan.omega(bracket.1)..=scan.omega(bracket.0)).contains(&(w - g / h));
            let gain = if step_in { 0.5 * g * g / h } else { f64::INFINITY };
            (start, at, bracket, f - gain, gain)
        })
        .collect();
    // The peak that predicts the lesser residual first; the other only
    // where it could still do better: where it cannot be predicted, or
    // where twice its predicted gain would pass the first's minimum (the
    // start lies within half a padded bin of the peak, where the quadratic
    // model's gain is within a few percent of the true one).
    let mut order: Vec<usize> = (0..starts.len()).collect();
    order.sort_by(|&a, &b| starts[a].3.total_cmp(&starts[b].3));
    let mut best: Option<(f64, f64)> = None;
    for i in order {
        let (start, at, bracket, _, gain) = starts[i];
        if let Some((_, r)) = best
            && gain.is_finite()
            && at.0 - 2.0 * gain >= r
        {
            continue;
        }
        let found = scan.refine_pitch(dirs, start, Some(at), bracket);
        if best.is_none_or(|b| found.1 < b.1) {
            best = Some(found);
        }
    }
    best.map(|(p, _)| p.clamp(lo, hi))
}

/// The two strongest of the bins `ks` (ascending) by `power`, strongest
/// first and the earlier of equals first: the first two of a stable sort
/// by power, descending, without the sort.
fn two_strongest(ks: impl Iterator<Item = usize>, power: &[f64]) -> Vec<usize> {
    let mut best: [Option<usize>; 2] = [None, None];
    for k in ks {
        let beats = |b: Option<usize>| {
            b.is_none_or(|b| power[k].total_cmp(&power[b]) == std::cmp::Ordering::Greater)
        };
        if beats(best[0]) {
            best = [Some(k), best[0]];
        } else if beats(best[1]) {
            best[1] = Some(k);
        }
    }
    best.into_iter().flatten().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::axis::{PerAxis, PerReversal};
    use crate::model::{Lag, SpikeShape};
    use crate::solve::full_circle;

    #[test]
    fn the_two_strongest_are_a_stable_sorts_first_two() {
        let mut seed = 0x853C_49E6_748F_EA9Bu64;
        for n in 0..300 {
            let power: Vec<f64> = (0..n % 23)
                .map(|_| {
                    seed = seed
                        .wrapping_mul(6_364_136_223_846_793_005)
                        .wrapping_add(1_442_695_040_888_963_407);
                    // Few values, so that ties are common; signed zeros too.
                    [0.0, -0.0, 1.0, 2.5, 2.5, 4.0][(seed >> 33) as usize % 6]
                })
                .collect();
            let mut sorted: Vec<usize> = (0..power.len()).collect();
            sorted.sort_by(|&a, &b| power[b].total_cmp(&power[a]));
            sorted.truncate(2);
            assert_eq!(two_strongest(0..power.len(), &power), sorted, "{power:?}");
        }
    }

    #[test]
    fn the_pitch_scan_keeps_the_better_of_two_rival_peaks() {
        // Two cyclic errors on one axis, 4.1 mm and 6.3 mm, with amplitude
        // ratios around one, where either peak may be the answer: the
        // scan, which refines the second peak only where its first Newton
        // step says it could still win, finds the pitch of the least
        // residual that golden section finds around either.
        let n = 1200;
        let samples = full_circle(n);
        let scan_range = (2.0, 50.0);
        for (k, ratio) in [0.6, 0.9, 0.97, 1.0, 1.03, 1.1, 1.6].into_iter().enumerate() {
            let y: Vec<f64> = samples
                .iter()
                .enumerate()
                .map(|(i, s)| {
                    let x = 100.0 * s.cos;
                    let noise = 0.05 * (((i * 7919 + k * 104_729) % 1000) as f64 / 500.0 - 1.0);
                    s.cos * (std::f64::consts::TAU * x / 4.1 + 0.3).sin()
                        + ratio * s.cos * (std::f64::consts::TAU * x / 6.3 - 1.1 * s.d).sin()
                        + noise
                })
                .collect();
            let shape = Shape {
                radius_mm: 100.0,
                spike: PerAxis::both(SpikeShape::Decay { width_deg: 1.0 }),
                lag: Lag::new(0.0),
                pitch_mm: PerAxis::new(5.0, 5.0),
                backlash_um: PerReversal::all(0.0),
                whole_step: PerAxis::both(false),
            };
            let dirs = Direction::ALL;
            let un = Unlagged::of_samples(&samples);
            let found = scan_pitch(Axis::A, &un, &dirs, &samples, &y, &shape, scan_range).unwrap();
            let scan = CyclicScan::new(Axis::A, &samples, &y, 100.0, Lag::new(0.0));
            let best = [4.1, 6.3]
                .map(|p: f64| {
                    crate::search::golden_min(&|q| scan.rss(&dirs, q), 0.98 * p, 1.02 * p, 60)
                })
                .into_iter()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            let r = scan.rss(&dirs, found);
            assert!(
                (found - best.0).abs() < 1e-5 && r <= best.1 * (1.0 + 1e-9),
                "ratio {ratio}: {found} ({r}) vs {} ({})",
                best.0,
                best.1
            );
        }
    }
}
