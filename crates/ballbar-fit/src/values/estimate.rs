//! A reported value with its sensitivity to the fitted coefficients, so
//! that each conversion of `values` is written once and gives both the
//! value and its standard error (the delta method; exact for the linear
//! conversions, which most are).

/// A value and its gradient over the standardised coefficients
/// `zᵢ = cᵢ/σᵢ`, whose covariance is the correlation matrix: then
/// `σ² = gᵀ·corr·g`, and a value of one coefficient, scaled, has its
/// σ scaled by the same operations (the bits of the scaling done by hand).
#[derive(Clone, Debug)]
pub(crate) struct Estimate {
    /// The value, by the same arithmetic as without a gradient.
    pub v: f64,
    /// `∂v/∂zᵢ`; absent for a value not made from the coefficients (a
    /// shape constant found by a search).
    g: Option<Vec<f64>>,
}

impl Estimate {
    /// Coefficient `i` of `k`, value `c` and standard error `std_err`.
    pub(crate) fn coefficient(c: f64, i: usize, k: usize, std_err: f64) -> Estimate {
        let mut g = vec![0.0; k];
        g[i] = std_err;
        Estimate { v: c, g: Some(g) }
    }

    /// A value found by a search, with no standard error from the fit.
    pub(crate) fn found(v: f64) -> Estimate {
        Estimate { v, g: None }
    }

    /// `v` with the gradient `Σ wⱼ·gⱼ` of the estimates given.
    fn combined(v: f64, terms: &[(f64, &Estimate)]) -> Estimate {
        let mut g: Option<Vec<f64>> = None;
        for (w, e) in terms {
            let Some(eg) = &e.g else { return Estimate { v, g: None } };
            let acc = g.get_or_insert_with(|| vec![0.0; eg.len()]);
            for (a, b) in acc.iter_mut().zip(eg) {
                *a += w * b;
            }
        }
        Estimate { v, g }
    }

    /// `k·self`.
    pub(crate) fn scale(&self, k: f64) -> Estimate {
        Estimate { v: k * self.v, g: self.g.as_ref().map(|g| g.iter().map(|x| k * x).collect()) }
    }

    /// `self/k`.
    pub(crate) fn div(&self, k: f64) -> Estimate {
        Estimate { v: self.v / k, g: self.g.as_ref().map(|g| g.iter().map(|x| x / k).collect()) }
    }

    /// `−self`.
    pub(crate) fn neg(&self) -> Estimate {
        Estimate { v: -self.v, g: self.g.as_ref().map(|g| g.iter().map(|x| -x).collect()) }
    }

    /// `self + o`.
    pub(crate) fn add(&self, o: &Estimate) -> Estimate {
        Estimate::combined(self.v + o.v, &[(1.0, self), (1.0, o)])
    }

    /// `self − o`.
    pub(crate) fn sub(&self, o: &Estimate) -> Estimate {
        Estimate::combined(self.v - o.v, &[(1.0, self), (-1.0, o)])
    }

    /// The mean of `xs` (zero for none), summed in their order.
    pub(crate) fn mean(xs: &[Estimate]) -> Estimate {
        let n = xs.len().max(1) as f64;
        let v = xs.iter().map(|e| e.v).sum::<f64>() / n;
        let w: Vec<(f64, &Estimate)> = xs.iter().map(|e| (1.0 / n, e)).collect();
        Estimate::combined(v, &w)
    }

    /// The amplitude `√(s² + c²)` of the sine part `s` and cosine part `c`.
    pub(crate) fn hypot(s: &Estimate, c: &Estimate) -> Estimate {
        let v = s.v.hypot(c.v);
        let (ws, wc) = if v > 0.0 { (s.v / v, c.v / v) } else { (0.0, 0.0) };
        Estimate::combined(v, &[(ws, s), (wc, c)])
    }

    /// The phase `atan2(c, s)` in degrees, in [0, 360).
    pub(crate) fn phase_deg(s: &Estimate, c: &Estimate) -> Estimate {
        let v = c.v.atan2(s.v).to_degrees().rem_euclid(360.0);
        let r2 = s.v * s.v + c.v * c.v;
        let k = if r2 > 0.0 { 1.0_f64.to_degrees() / r2 } else { 0.0 };
        Estimate::combined(v, &[(-c.v * k, s), (s.v * k, c)])
    }

    /// A value `v` that moves as `Σ wⱼ·xⱼ` of the estimates given near the
    /// estimate (e.g. a peak-to-valley, between its two extreme samples).
    pub(crate) fn moving_as(v: f64, terms: &[(f64, &Estimate)]) -> Estimate {
        Estimate::combined(v, terms)
    }

    /// The standard error, in the value's unit, from the coefficients'
    /// correlation matrix `corr` (`k × k`, row-major); none for a found
    /// value or a non-finite one.
    pub(crate) fn std_err(&self, corr: &[f64]) -> Option<f64> {
        let g = self.g.as_ref()?;
        let k = g.len();
        let nonzero: Vec<usize> = (0..k).filter(|&i| g[i] != 0.0).collect();
        let se = match nonzero[..] {
            [] => 0.0,
            // corrᵢᵢ = 1: the scaled σ itself, to the bit.
            [i] => g[i].abs(),
            _ => {
                let mut q = 0.0;
                for &i in &nonzero {
                    for &j in &nonzero {
                        q += g[i] * g[j] * corr[i * k + j];
                    }
                }
                q.max(0.0).sqrt()
            }
        };
        Some(se).filter(|s| s.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_combination_has_the_standard_error_of_its_covariance() {
        // Two coefficients with σ 2 and 3, correlation −0.5: a − 2b has
        // variance 4 + 4·9 − 2·2·(−0.5)·2·3 = 52.
        let corr = [1.0, -0.5, -0.5, 1.0];
        let a = Estimate::coefficient(1.0, 0, 2, 2.0);
        let b = Estimate::coefficient(4.0, 1, 2, 3.0);
        let d = a.sub(&b.scale(2.0));
        assert_eq!(d.v.to_bits(), (-7.0f64).to_bits());
        assert!((d.std_err(&corr).unwrap() - 52f64.sqrt()).abs() < 1e-12);
        // One coefficient scaled: its σ scaled by the same operations.
        let s = a.scale(-2.0).div(0.1);
        assert_eq!(s.std_err(&corr), Some((2.0 * 2.0) / 0.1));
        assert_eq!(Estimate::found(5.0).std_err(&corr), None);
        assert_eq!(Estimate::mean(&[a.clone(), b.clone()]).v.to_bits(), 2.5f64.to_bits());
    }

    #[test]
    fn the_amplitude_and_phase_take_the_gradient_at_the_estimate() {
        // s = 3, c = 4 independent with σ 0.1: the amplitude moves along
        // (0.6, 0.8), so σ 0.1; the phase by 0.1/5 rad.
        let corr = [1.0, 0.0, 0.0, 1.0];
        let s = Estimate::coefficient(3.0, 0, 2, 0.1);
        let c = Estimate::coefficient(4.0, 1, 2, 0.1);
        let amp = Estimate::hypot(&s, &c);
        assert_eq!(amp.v.to_bits(), 5f64.to_bits());
        assert!((amp.std_err(&corr).unwrap() - 0.1).abs() < 1e-15);
        let ph = Estimate::phase_deg(&s, &c);
        assert!((ph.std_err(&corr).unwrap() - (0.1f64 / 5.0).to_degrees()).abs() < 1e-12);
    }
}
