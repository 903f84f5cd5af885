//! `ballbar analyse FILE… --feeds`: tests of one machine, plane and radius
//! at two or more feeds, with each term told geometric (the same at every
//! feed) or feed-dependent (the drive's), `docs/identification.md`.

use std::fmt::Write as _;

use anyhow::anyhow;
use ballbar_diagnose::FeedSeparation;
use ballbar_diagnose::feeds::{Regressor, TermKind};
use ballbar_diagnose::identify::Estimate;

use crate::analyse::Analysed;
use crate::{Failure, input};

/// The separation of the analysed tests, or the one line that says why the
/// set has none.
pub(crate) fn separation(analysed: &[Analysed]) -> Result<FeedSeparation, Failure> {
    let pairs: Vec<_> = analysed.iter().map(|a| (&a.test, &a.analysis)).collect();
    let sep = ballbar_diagnose::separate_feeds(&pairs).map_err(|e| match e.test_index() {
        Some(i) => input(anyhow!("--feeds: {}: {e}", analysed[i - 1].file.display())),
        None => input(anyhow!("--feeds: {e}")),
    })?;
    if let Some(p) = crate::finite::first_non_finite(&sep) {
        return Err(Failure::Analysis(anyhow!(
            "internal error (please report it): feeds.{p} is not a finite number"
        )));
    }
    Ok(sep)
}

/// A term's name for people: `reversal_spikes_a_pos_um` on an XY test is
/// "Reversal spikes X+ µm".
fn label(term: &str, axes: [&str; 2]) -> String {
    let (stem, unit) = [("_um_per_m", "µm/m"), ("_ppm", "ppm"), ("_um", "µm")]
        .iter()
        .find_map(|(suffix, unit)| term.strip_suffix(suffix).map(|s| (s, *unit)))
        .unwrap_or((term, ""));
    let mut words: Vec<String> = Vec::new();
    for w in stem.split('_') {
        match w {
            "a" => words.push(axes[0].to_string()),
            "b" => words.push(axes[1].to_string()),
            "pos" | "neg" => {
                let sign = if w == "pos" { "+" } else { "−" };
                if let Some(last) = words.last_mut() {
                    last.push_str(sign);
                }
            }
            "4" => words.push("4".into()),
            w => words.push(w.to_string()),
        }
    }
    let mut s = words.join(" ").replace("sin 4 theta", "sin 4θ");
    if let Some(first) = s.get_mut(0..1) {
        first.make_ascii_uppercase();
    }
    format!("{s} {unit}")
}

fn pm(e: &Estimate) -> String {
    format!("{:+.2} ± {:.2}", e.value, e.std_err)
}

/// The section printed after the tests' reports.
pub(crate) fn text(sep: &FeedSeparation, axes: [&str; 2]) -> String {
    let mut s = String::new();
    let feeds: Vec<String> = sep.feeds_mm_per_min.iter().map(|f| format!("{f:.0}")).collect();
    let _ = writeln!(
        s,
        "Across feeds ({} tests of {:?}, plane {}, R = {} mm): {} mm/min",
        sep.feeds_mm_per_min.len(),
        crate::text::printable(&sep.machine),
        sep.plane,
        sep.radius_mm,
        feeds.join(", ")
    );
    let _ = write!(s, "  {:<26}", "term");
    for f in &feeds {
        let _ = write!(s, " {f:>8}");
    }
    let _ = writeln!(s, "  over the feeds");
    for t in &sep.terms {
        let _ = write!(s, "  {:<26}", label(t.term, axes));
        for v in &t.values {
            let _ = write!(s, " {:>+8.2}", v.value);
        }
        let verdict = match t.kind {
            TermKind::Geometric => {
                format!("geometric, the same at every feed: {}", pm(&t.mean))
            }
            TermKind::Unsettled => {
                let v = t.values.iter().map(|v| v.value);
                let spread =
                    v.clone().fold(f64::NEG_INFINITY, f64::max) - v.fold(f64::INFINITY, f64::min);
                format!(
                    "unsettled: changes between the tests by {spread:.2}, not steadily with the feed"
                )
            }
            TermKind::FeedDependent => {
                let with = match t.against {
                    Regressor::Feed => "v",
                    Regressor::FeedSquared => "v²",
                };
                format!(
                    "feed-dependent: {} from the lowest feed to the highest (line in {with}; {} at no feed)",
                    pm(&t.change),
                    pm(&t.at_no_feed)
                )
            }
        };
        let _ = writeln!(s, "  {verdict}");
    }
    if let Some(l) = &sep.servo_mismatch {
        let _ = write!(s, "  {:<26}", "Servo mismatch ms");
        for v in &l.values_ms {
            let _ = write!(s, " {:>+8.3}", v.value);
        }
        let ellipse: Vec<String> = l.ellipse_um.iter().map(|e| format!("{:.2}", e.abs())).collect();
        if l.constant {
            let _ = writeln!(
                s,
                "  a lag difference, the same time at every feed: {:+.3} ± {:.3} ms; its ellipse grows with the feed ({} µm): the drive's",
                l.mean_ms.value,
                l.mean_ms.std_err,
                ellipse.join(", ")
            );
        } else {
            let _ = writeln!(
                s,
                "  changes with the feed (Birge ratio {:.1}): not a plain lag difference",
                l.birge_ratio
            );
        }
    }
    if !sep.not_in_every_test.is_empty() {
        let names: Vec<String> = sep.not_in_every_test.iter().map(|t| label(t, axes)).collect();
        let _ = writeln!(s, "  not in every test, not compared: {}", names.join(", "));
    }
    let _ = writeln!(
        s,
        "  geometric terms are compensated; feed-dependent ones are the drive's (ballbar identify FILE… gives each axis's Kv)"
    );
    s
}

#[cfg(test)]
mod tests {
    use super::label;

    #[test]
    fn terms_read_as_words_with_the_test_axes() {
        assert_eq!(label("reversal_spikes_a_pos_um", ["X", "Y"]), "Reversal spikes X+ µm");
        assert_eq!(label("backlash_b_neg_um", ["Z", "X"]), "Backlash X− µm");
        assert_eq!(label("squareness_um_per_m", ["X", "Y"]), "Squareness µm/m");
        assert_eq!(label("scale_error_a_ppm", ["X", "Y"]), "Scale error X ppm");
        assert_eq!(label("sin_4_theta_um", ["X", "Y"]), "Sin 4θ µm");
        assert_eq!(label("global_scale_um", ["X", "Y"]), "Global scale µm");
    }
}
