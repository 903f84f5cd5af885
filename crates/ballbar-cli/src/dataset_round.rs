//! A dataset cell's value rounded to its unit's decimals: the `f64` that
//! the text `format!("{v:.d$}")` reads back as, made without the text where
//! that is provably the same bits.

/// 10ᵈ for the decimals a column may have: each exact in `f64`.
const POW10: [f64; 10] = [1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9];

/// `v` (finite) rounded to `d` decimals: `format!("{v:.d$}")` parsed back,
/// −0 made 0.
pub(crate) fn rounded(v: f64, d: usize) -> f64 {
    fast(v, d).unwrap_or_else(|| by_text(v, d)) + 0.0
}

/// The rounding through the decimal text: the reference.
fn by_text(v: f64, d: usize) -> f64 {
    format!("{v:.d$}").parse().unwrap_or(v)
}

/// [`by_text`] without the text, where it is sure to agree; `None`
/// elsewhere.
///
/// The text rounds the exact value |v|·10ᵈ to an integer m (its digits),
/// and reading it back gives the `f64` nearest to m / 10ᵈ. Below 2⁵² every
/// half-integer h is exact in `f64`, and rounding is monotonic, so
/// x = fl(|v|·10ᵈ) lies on the same side of h as the exact product: unless
/// x is a half-integer itself (then the text decides), x's nearest integer
/// is m. And m < 2⁵³ and 10ᵈ are exact, so the one correctly rounded
/// division m / 10ᵈ is the `f64` nearest to the decimal (Clinger's fast
/// path, as `str::parse` reads it). The sign is the text's own (a value
/// that rounds to zero keeps it).
fn fast(v: f64, d: usize) -> Option<f64> {
    let p = *POW10.get(d)?;
    let x = v.abs() * p;
    // (Infinities and NaN are left to the text too.)
    if x.is_nan() || x >= (1u64 << 52) as f64 {
        return None;
    }
    let whole = x.floor();
    // Exact: below 2⁵² the integers lie on x's grid.
    let frac = x - whole;
    if frac.to_bits() == 0.5f64.to_bits() {
        return None;
    }
    let m = if frac > 0.5 { whole + 1.0 } else { whole };
    let r = m / p;
    Some(if v.is_sign_negative() { -r } else { r })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bit for bit the text's rounding, over values of every size the
    /// columns hold, values at and beside a half of the last decimal, and
    /// negative ones.
    #[test]
    fn the_rounding_is_the_texts_bit_for_bit() {
        let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let (mut random, mut fast_taken) = (0, 0);
        for d in [2, 3, 4, 6] {
            for _ in 0..40_000 {
                let r = next();
                let mantissa = (r >> 11) as f64 / (1u64 << 53) as f64;
                let exponent = (r % 19) as i32 - 8;
                let mut v = mantissa * 10f64.powi(exponent);
                if r & 1 == 1 {
                    v = -v;
                }
                // Ties of the last decimal and their neighbours.
                let tie = ((r >> 20) % 100_000) as f64 + 0.5;
                let t = tie / POW10[d];
                for w in [v, t, -t, t.next_up(), t.next_down(), 0.0, -0.0] {
                    let want = by_text(w, d) + 0.0;
                    let got = rounded(w, d);
                    assert_eq!(got.to_bits(), want.to_bits(), "{w:e} to {d} decimals");
                }
                random += 1;
                fast_taken += usize::from(fast(v, d).is_some());
            }
        }
        // Most values take the fast path (a value whose product with 10ᵈ is
        // a half-integer, or 2⁵² and more, does not).
        assert!(fast_taken * 10 > random * 8, "{fast_taken} of {random}");
        assert_eq!(rounded(-0.0001, 3).to_bits(), 0.0f64.to_bits());
        assert_eq!(rounded(1e300, 3).to_bits(), 1e300f64.to_bits());
    }
}
