//! Each term's part in the trace, from the final fit: its contribution per
//! sample, its influence on circularity (Renishaw's `_IC`), the ranking and
//! shares of the ranked terms, and the what-if (the circular deviation
//! with the term's contribution removed). `docs/fit.md`, "Reported values
//! and Renishaw's conventions", gives each definition.

use std::ops::Range;

use crate::identify::Structure;
use crate::iso::{Fitted, RunPoints};
use crate::kernels::{dot, min_max, recentred_min_max, sum};
use crate::model::{Sample, Term};
use crate::report::{Correlation, TermReport};
use crate::solve::{Solution, Statistics};

/// What the report of the terms reads: the final fit, its runs and where
/// their samples lie in the design, and why a term is not reported.
pub(crate) struct Inputs<'a> {
    /// The final fit's coefficients.
    pub sol: &'a Solution,
    /// Its statistics, the columns still in them.
    pub stats: &'a Statistics,
    /// The runs, each with its own geometric circle from the ISO evaluation.
    pub runs: &'a [RunPoints<'a>],
    /// See `runs`.
    pub own_circles: &'a [Fitted],
    /// The design's samples.
    pub samples: &'a [Sample],
    /// Each run's samples in the design, consecutive.
    pub ranges: &'a [Range<usize>],
    /// Terms left out by the configuration, not reported at all.
    pub excluded: &'a [Term],
    /// Terms the test does not identify, with the reason; searched before
    /// `flagged`.
    pub not_identifiable: &'a [(Term, String)],
    /// Set-up terms fitted but not reported (they trade with each other).
    pub flagged: &'a [(Term, String)],
}

/// The report of every term not excluded, in [`Term::ALL`]'s order: the
/// identifiable ones with their influence, what-if, rank and share.
pub(crate) fn term_reports(i: &Inputs<'_>) -> Vec<TermReport> {
    let (sol, stats) = (i.sol, i.stats);
    let structure = Structure { params: &sol.params, inflation: &stats.vif, corr: &stats.corr };
    let what_if = WhatIf::new(i.runs, i.own_circles, i.samples, i.ranges);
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
    // One term's contribution at a time, zero outside its extent; `dirty`
    // holds where the last one may have left values.
    let mut c = vec![0.0; i.samples.len()];
    let mut dirty: Vec<(usize, usize)> = Vec::new();
    let mut terms: Vec<TermReport> = Vec::new();
    for term in Term::ALL {
        if i.excluded.contains(&term) {
            continue;
        }
        let why = i.not_identifiable.iter().chain(i.flagged).find(|(t, _)| *t == term);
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
        let e = contribution(sol, stats, term, &mut c, &mut dirty);
        terms.push(TermReport {
            term,
            identifiable: true,
            reason: None,
            influence_um: Some(per_run_pv(i.ranges, &c, &e)),
            share_percent: None,
            rank: None,
            // What-if only for the machine errors that are ranked.
            circular_deviation_without_um: term
                .is_ranked()
                .then(|| what_if.circular_deviation_without(&c, &e)),
            largest_correlation: structure.trade_of(term).map(Correlation::from),
            variance_inflation: structure.inflation_of(term),
        });
    }
    rank(&mut terms);
    terms
}

/// Ranks the ranked terms by influence, largest first, and gives each its
/// share of their summed influence.
fn rank(terms: &mut [TermReport]) {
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
}

/// Writes the term's contribution at each sample, from the final design,
/// to `out`, zero elsewhere, and returns the range of samples outside
/// which it is zero. `out` is zero on entry outside `dirty` (ascending,
/// disjoint ranges), which becomes the ranges the term wrote: the first
/// column is written over its support outright, so only what the last term
/// left outside it is cleared (the same bits as adding to zeros).
fn contribution(
    sol: &Solution,
    stats: &Statistics,
    term: Term,
    out: &mut [f64],
    dirty: &mut Vec<(usize, usize)>,
) -> Range<usize> {
    let (mut lo, mut hi) = (out.len(), 0);
    let mut first = true;
    let mut written: Vec<(usize, usize)> = Vec::new();
    for (j, (p, c)) in sol.params.iter().zip(&sol.coef).enumerate() {
        let e = stats.extents[j].clone();
        if p.term() == term && !e.is_empty() {
            (lo, hi) = (lo.min(e.start), hi.max(e.end));
            let col = &stats.columns[j];
            if first {
                clear_outside(out, dirty, col.sup());
                for &(a, b) in col.sup() {
                    col.set_scaled_to(a, b, *c, out);
                }
                first = false;
            } else {
                for &(a, b) in col.sup() {
                    col.add_scaled_to(a, b, *c, out);
                }
            }
            written.extend_from_slice(col.sup());
        }
    }
    if first {
        clear_outside(out, dirty, &[]);
    }
    merge(&mut written);
    *dirty = written;
    lo.min(hi)..hi
}

/// Zeroes `out` over `dirty` but not over `keep` (both ascending and
/// disjoint).
fn clear_outside(out: &mut [f64], dirty: &[(usize, usize)], keep: &[(usize, usize)]) {
    let mut k = 0;
    for &(a, b) in dirty {
        let mut at = a;
        while k < keep.len() && keep[k].1 <= at {
            k += 1;
        }
        let mut m = k;
        while at < b {
            match keep.get(m) {
                Some(&(ka, kb)) if ka < b => {
                    if at < ka {
                        out[at..ka].fill(0.0);
                    }
                    at = at.max(kb);
                    m += 1;
                }
                _ => {
                    out[at..b].fill(0.0);
                    at = b;
                }
            }
        }
    }
}

/// Sorts `ranges` and merges those that overlap or touch, in place.
fn merge(ranges: &mut Vec<(usize, usize)>) {
    ranges.sort_unstable();
    let mut n = 0;
    for k in 0..ranges.len() {
        let (a, b) = ranges[k];
        if n > 0 && a <= ranges[n - 1].1 {
            ranges[n - 1].1 = ranges[n - 1].1.max(b);
        } else {
            ranges[n] = (a, b);
            n += 1;
        }
    }
    ranges.truncate(n);
}

fn overlap(r: &Range<usize>, e: &Range<usize>) -> Range<usize> {
    r.start.max(e.start)..r.end.min(e.end)
}

/// The largest peak-to-valley of a contribution `v` (zero outside `e`)
/// within a run: a run that `e` covers in part also sees its zeros.
fn per_run_pv(ranges: &[Range<usize>], v: &[f64], e: &Range<usize>) -> f64 {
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
}

/// What-if: each run's residual from its own geometric circle (from the ISO
/// evaluation), less the term's contribution, re-centred by least squares
/// on [1, cos θ, sin θ]. The large set-up offsets are already in the
/// geometric circle, so the linear re-centring of the small change is
/// exact to well below 0.001 µm. The re-centring is linear: the circle's
/// own part (and with it the what-if of a term absent from a run) is found
/// once, the term's from its extent alone.
struct WhatIf<'a> {
    runs: &'a [RunPoints<'a>],
    ranges: &'a [Range<usize>],
    /// Each run's inverse Gram matrix of [1, cos θ, sin θ] (None when
    /// singular: no re-centring).
    grams: Vec<Option<[[f64; 3]; 3]>>,
    /// Each run's residual from its own circle, re-centred, and its
    /// peak-to-valley.
    own: Vec<(Vec<f64>, f64)>,
}

impl<'a> WhatIf<'a> {
    fn new(
        runs: &'a [RunPoints<'a>],
        own_circles: &[Fitted],
        samples: &[Sample],
        ranges: &'a [Range<usize>],
    ) -> WhatIf<'a> {
        // Each run's residual from its own circle, made again here rather
        // than kept through the fit.
        let geo: Vec<Vec<f64>> =
            runs.iter().zip(own_circles).map(|(r, c)| c.residuals(r)).collect();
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
        // Each run's residual re-centred, made in place of the residual.
        let own = geo
            .into_iter()
            .zip(runs)
            .zip(&grams)
            .map(|((mut w, run), gram)| {
                let c = recentre(*gram, &w, &run.cos, &run.sin);
                for ((g, cs), sn) in w.iter_mut().zip(&run.cos).zip(&run.sin) {
                    *g = *g - c[0] - c[1] * cs - c[2] * sn;
                }
                let (lo, hi) = min_max(&w);
                (w, hi - lo)
            })
            .collect();
        WhatIf { runs, ranges, grams, own }
    }

    /// The largest per-run circular deviation with the contribution `v`
    /// (zero outside `e`) removed, µm.
    fn circular_deviation_without(&self, v: &[f64], e: &Range<usize>) -> f64 {
        self.ranges
            .iter()
            .zip(self.runs)
            .enumerate()
            .map(|(k, (r, run))| {
                let on = overlap(r, e);
                if on.is_empty() {
                    return self.own[k].1;
                }
                let at = on.start - r.start..on.end - r.start;
                let c = recentre(self.grams[k], &v[on], &run.cos[at.clone()], &run.sin[at]);
                let (lo, hi) =
                    recentred_min_max(&self.own[k].0, &v[r.clone()], &run.cos, &run.sin, c);
                hi - lo
            })
            .fold(0.0, f64::max)
    }
}

/// The least-squares offsets `[r, a, b]` on [1, cos θ, sin θ] of `v` at
/// the angles whose cos θ and sin θ are given, from the run's inverse Gram
/// matrix `g` (none without it).
fn recentre(g: Option<[[f64; 3]; 3]>, v: &[f64], cos: &[f64], sin: &[f64]) -> [f64; 3] {
    let rhs = [sum(v), dot(v, cos), dot(v, sin)];
    g.map_or([0.0; 3], |g| {
        [0, 1, 2].map(|p| g[p][0] * rhs[0] + g[p][1] * rhs[1] + g[p][2] * rhs[2])
    })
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_contribution_over_part_of_a_run_also_sees_its_zeros() {
        let ranges = [0..4, 4..8];
        let v = [0.0, 2.0, -1.0, 0.0, 1.0, 2.0, 3.0, 4.0];
        // Within run 0 only at 1..3: from −1 to 2, the zeros around within.
        assert_eq!(per_run_pv(&ranges, &v, &(1..3)).to_bits(), 3f64.to_bits());
        let v = [0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0];
        // The whole of run 1: from 1 to 4, no zero added; run 0 has none.
        assert_eq!(per_run_pv(&ranges, &v, &(4..8)).to_bits(), 3f64.to_bits());
        assert_eq!(per_run_pv(&ranges, &v, &(8..8)).to_bits(), 0f64.to_bits());
    }

    #[test]
    fn only_what_the_next_column_does_not_cover_is_cleared() {
        let mut out = [1.0; 12];
        clear_outside(&mut out, &[(0, 5), (7, 12)], &[(1, 2), (4, 8), (9, 10)]);
        let want = [0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0];
        assert_eq!(out.map(f64::to_bits), want.map(f64::to_bits));
        let mut r = vec![(5, 7), (0, 2), (2, 3), (6, 9)];
        merge(&mut r);
        assert_eq!(r, [(0, 3), (5, 9)]);
    }

    fn with_influence(term: Term, influence_um: Option<f64>) -> TermReport {
        TermReport {
            term,
            identifiable: influence_um.is_some(),
            reason: None,
            influence_um,
            share_percent: None,
            rank: None,
            circular_deviation_without_um: None,
            largest_correlation: None,
            variance_inflation: None,
        }
    }

    #[test]
    fn the_ranked_terms_are_ranked_by_influence_with_their_shares() {
        let mut terms = vec![
            with_influence(Term::Radius, Some(50.0)),
            with_influence(Term::Squareness, Some(1.0)),
            with_influence(Term::BacklashA, Some(3.0)),
            with_influence(Term::BacklashB, None),
        ];
        rank(&mut terms);
        let got: Vec<(Option<usize>, Option<f64>)> =
            terms.iter().map(|t| (t.rank, t.share_percent)).collect();
        // The radius is not ranked and not in the total; a term without an
        // influence has neither.
        assert_eq!(got, [(None, None), (Some(2), Some(25.0)), (Some(1), Some(75.0)), (None, None)]);
    }

    #[test]
    fn the_inverse_of_a_symmetric_matrix_and_none_when_singular() {
        let m = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.25], [0.5, 0.25, 2.0]];
        let inv = invert3(m).unwrap();
        let product =
            [0, 1, 2].map(|i| [0, 1, 2].map(|j| (0..3).map(|k| m[i][k] * inv[k][j]).sum::<f64>()));
        for (i, row) in product.iter().enumerate() {
            for (j, p) in row.iter().enumerate() {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((p - want).abs() < 1e-15, "({i}, {j}): {p}");
            }
        }
        // Two equal rows: no re-centring.
        assert!(invert3([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0], [0.0, 1.0, 5.0]]).is_none());
    }
}
