//! Where a column is not zero: its support as index ranges, gaps of fewer
//! than 32 zeros bridged, from the values or from the indices of the
//! nonzero ones, and the parts of a support within a range.

use crate::kernels::{Kernel, dispatch};

/// The index ranges where a column is not zero (gaps of fewer than 32 zeros
/// bridged): a cyclic column lives on one run, a backlash column on half the
/// circle, a spike near its reversal, so their products need only overlaps.
pub(in crate::solve) fn support(c: &[f64]) -> Vec<(usize, usize)> {
    // Compiled inside pulp's dispatch: the block tests four or eight lanes
    // wide where the processor has AVX.
    struct Op<'a>(&'a [f64]);
    impl Kernel for Op<'_> {
        type Output = Vec<(usize, usize)>;
        #[inline(always)]
        fn run<S: pulp::Simd>(self, _: S) -> Vec<(usize, usize)> {
            support_scan(self.0)
        }
    }
    dispatch(Op(c))
}

/// [`support`]'s scan, inlined into its dispatch.
#[inline(always)]
fn support_scan(c: &[f64]) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    let mut push = |lo: usize, hi: usize| match out.last_mut() {
        Some(last) if lo - last.1 < 32 => last.1 = hi,
        _ => out.push((lo, hi)),
    };
    // 64 samples at a time: a block that does not end the current run or
    // start one is passed over by one branch-free test, which the compiler
    // vectorises; in the others the runs' ends come from a mask's bits.
    let mut start: Option<usize> = None;
    for (b, chunk) in c.chunks(64).enumerate() {
        let base = 64 * b;
        let uniform = if start.is_some() {
            !chunk.iter().fold(false, |a, v| a | (*v == 0.0))
        } else {
            !chunk.iter().fold(false, |a, v| a | (*v != 0.0))
        };
        if uniform {
            continue;
        }
        let mut m = 0u64;
        for (j, v) in chunk.iter().enumerate() {
            m |= u64::from(*v != 0.0) << j;
        }
        let valid = if chunk.len() == 64 { !0u64 } else { (1u64 << chunk.len()) - 1 };
        let mut pos = 0u32;
        loop {
            let from = valid & (!0u64 << pos);
            let rest = if start.is_some() { !m & from } else { m & from };
            if rest == 0 {
                break;
            }
            pos = rest.trailing_zeros();
            match start.take() {
                Some(lo) => push(lo, base + pos as usize),
                None => start = Some(base + pos as usize),
            }
        }
    }
    if let Some(lo) = start {
        push(lo, c.len());
    }
    out
}

/// [`support`] from the indices of the nonzero values, ascending.
pub(super) fn support_of(nonzero: &[usize]) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    for &i in nonzero {
        match out.last_mut() {
            // Gaps of fewer than 32 zeros bridged, as `support` does.
            Some(last) if i - last.1 < 32 => last.1 = i + 1,
            _ => out.push((i, i + 1)),
        }
    }
    out
}

/// The parts of the support's ranges within `lo..hi`, in order.
pub(in crate::solve) fn within(
    sup: &[(usize, usize)],
    lo: usize,
    hi: usize,
) -> impl Iterator<Item = (usize, usize)> + '_ {
    let first = sup.partition_point(|&(_, e)| e <= lo);
    sup[first..]
        .iter()
        .take_while(move |&&(s, _)| s < hi)
        .map(move |&(s, e)| (s.max(lo), e.min(hi)))
}

/// The range a support spans.
pub(in crate::solve) fn extent(sup: &[(usize, usize)]) -> std::ops::Range<usize> {
    match (sup.first(), sup.last()) {
        (Some(a), Some(b)) => a.0..b.1,
        _ => 0..0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::stored::{Stored, dot_on};

    #[test]
    fn supports_from_the_nonzero_indices_equal_the_scanned_ones() {
        for seed in 0..40usize {
            // Short runs and gaps in a varying pattern.
            let v: Vec<f64> = (0..700)
                .map(|i| {
                    if ((i * (seed + 3)) / (seed % 7 + 5)) % 3 == 0 { 1.0 + i as f64 } else { 0.0 }
                })
                .collect();
            let nonzero: Vec<usize> = (0..v.len()).filter(|&i| v[i] != 0.0).collect();
            assert_eq!(support_of(&nonzero), support(&v), "seed {seed}");
        }
        // Gaps on either side of the 32 zeros that are bridged, from a
        // leading gap of any length, across the 64-sample blocks.
        for gap in 28..=36usize {
            for lead in [0usize, 1, 31, 63, 64, 65] {
                let mut v = vec![0.0; 700];
                let mut i = lead;
                while i + 5 <= v.len() {
                    v[i..i + 5].fill(1.5);
                    i += 5 + gap;
                }
                let nonzero: Vec<usize> = (0..v.len()).filter(|&i| v[i] != 0.0).collect();
                let want = support(&v);
                assert_eq!(support_of(&nonzero), want, "gap {gap}, lead {lead}");
                assert_eq!(want.len() == 1, gap < 32, "gap {gap}, lead {lead}: {want:?}");
            }
        }
        let long_gaps: Vec<f64> = (0..700).map(|i| if i % 97 < 40 { 2.0 } else { 0.0 }).collect();
        let nonzero: Vec<usize> = (0..700).filter(|&i| long_gaps[i] != 0.0).collect();
        assert_eq!(support_of(&nonzero), support(&long_gaps));
        assert!(support(&long_gaps).len() > 1);
    }

    #[test]
    fn products_over_supports_equal_the_full_products() {
        // Sparse columns with runs of zeros shorter and longer than the gap
        // that support() bridges.
        let a: Vec<f64> = (0..500)
            .map(|i| if (i / 40) % 3 == 0 || i % 7 == 0 { 0.0 } else { i as f64 * 0.01 })
            .collect();
        let b: Vec<f64> =
            (0..500).map(|i| if i > 120 && i < 300 { (i as f64).sin() } else { 0.0 }).collect();
        let (sa, sb) = (support(&a), support(&b));
        let full: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        let (ca, cb) = (Stored::from_vec(a.clone()), Stored::from_vec(b.clone()));
        assert!((dot_on(&ca, &cb) - full).abs() < 1e-12 * full.abs().max(1.0));
        assert!(sa.len() > 1 && sb.len() == 1);
        // The ranges are those of the definition: every nonzero inside one,
        // gaps of fewer than 32 zeros bridged.
        let reference = |c: &[f64]| {
            let mut out: Vec<(usize, usize)> = Vec::new();
            for (i, _) in c.iter().enumerate().filter(|(_, v)| **v != 0.0) {
                match out.last_mut() {
                    Some(last) if i - last.1 < 32 => last.1 = i + 1,
                    _ => out.push((i, i + 1)),
                }
            }
            out
        };
        let c: Vec<f64> = (0..700).map(|i| if (i * 7919) % 97 < 60 { 0.0 } else { 1.0 }).collect();
        for col in [&a, &b, &c, &vec![0.0; 50], &vec![1.0; 50]] {
            assert_eq!(support(col), reference(col));
        }
    }
}
