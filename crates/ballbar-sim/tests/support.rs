//! Helpers: harmonic coefficients and residuals of simulated runs.

use ballbar_data::{ArcSample, Direction, Test};

pub fn arc(t: &Test, d: Direction) -> Vec<ArcSample> {
    t.data_arc(d).expect("run present")
}

/// Coefficient of `f(θ)` in the deviation (µm) on a uniformly sampled full
/// circle, after the mean and the first harmonic (centring) are removed
/// from both: the basis is orthogonal there, so a projection suffices.
pub fn coefficient(samples: &[ArcSample], f: impl Fn(f64) -> f64) -> f64 {
    let n = samples.len() as f64;
    let th: Vec<f64> = samples.iter().map(|s| s.angle_deg.to_radians()).collect();
    let centre = |v: Vec<f64>| -> Vec<f64> {
        let m = v.iter().sum::<f64>() / n;
        let c = 2.0 * v.iter().zip(&th).map(|(x, t)| x * t.cos()).sum::<f64>() / n;
        let s = 2.0 * v.iter().zip(&th).map(|(x, t)| x * t.sin()).sum::<f64>() / n;
        v.iter().zip(&th).map(|(x, t)| x - m - c * t.cos() - s * t.sin()).collect()
    };
    let y = centre(samples.iter().map(|s| s.deviation_um).collect());
    let g = centre(th.iter().map(|&t| f(t)).collect());
    let num: f64 = y.iter().zip(&g).map(|(a, b)| a * b).sum();
    let den: f64 = g.iter().map(|b| b * b).sum();
    num / den
}

pub fn mean(samples: &[ArcSample]) -> f64 {
    samples.iter().map(|s| s.deviation_um).sum::<f64>() / samples.len() as f64
}
