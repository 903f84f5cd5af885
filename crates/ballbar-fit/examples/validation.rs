//! Prints the comparison of our diagnostics with Renishaw's stored values
//! for each shared real file, as the Markdown of `docs/validation.md`.
//!
//! `BALLBAR_SHARED_DATA=../shared/data cargo run --release -p ballbar-fit --example validation`

use ballbar_data::Test;
use ballbar_fit::{
    Analysis, AnalysisConfig, ComparisonStatus, SpikeShape, VendorComparison, analyse,
    renishaw_features, vendor_comparison,
};
use ballbar_testdata::RealFile;

/// The target for a diagnostic, in its `DT` unit, for a test of
/// radius `radius_mm`; `None` where none is set (ranks, shares and
/// influences are compared through the ranking's top three instead).
fn target(feature: &str, dt: &str, radius_mm: f64) -> Option<f64> {
    let f = feature;
    if f.ends_with("_RANK") || f.ends_with("_PERC") || f.ends_with("_IC") {
        return None;
    }
    Some(match dt {
        "UT_LENGTH_UM" if f == "RMS" => 0.2,
        "UT_LENGTH_UM" if f == "AF_CIRCULARITY" => 0.15,
        "UT_LENGTH_UM"
            if f.starts_with("AF_REVERSAL_SPIKES") || f.starts_with("AF_CYCLIC_ERROR") =>
        {
            1.0
        }
        "UT_LENGTH_UM" => 0.5,
        "UT_LENGTH_MM" if f == "AF_BEST_RADIUS" => 0.15e-3,
        "UT_SQUARENESS" => 2.0,
        "UT_SERVO_MISMATCH" => 0.03,
        // 0.5 µm over the radius, in ppm.
        "UT_SCALE_ERROR" => 0.5e3 / radius_mm,
        "UT_FEEDRATE" => 0.5,
        _ => return None,
    })
}

#[derive(Default)]
struct Tally {
    met: usize,
    missed: usize,
    not_identifiable: usize,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("# Our diagnostics beside Renishaw's stored values\n");
    println!(
        "Written by `BALLBAR_SHARED_DATA=../shared/data cargo run --release -p ballbar-fit \
         --example validation > docs/validation.md`. Per real file: every stored \
         `RENISHAW_DIAGNOSTICS` feature that we give or that Renishaw marks not identifiable, \
         `difference` = ours − Renishaw (angles the shorter way round), the target \
         where one is set, and whether it is met; ranks, shares and influences are compared \
         through the ranking's top three, which counts as one target.\n"
    );
    for (i, file) in RealFile::ALL.into_iter().enumerate() {
        let p = file.path().ok_or("set BALLBAR_SHARED_DATA")?;
        let t = ballbar_data::b5r::from_path(&p)?;
        let a = analyse(&t, &AnalysisConfig::default())?;
        if i > 0 {
            println!();
        }
        section(file, &t, &a);
    }
    println!("\n{TRIED}");
    Ok(())
}

/// What the misses are understood to come from, and what was tried for the
/// stored diagnostics we do not give (reference, not a log: each item says
/// what the evidence is).
const TRIED: &str = "## Not reproduced yet, and what was tried

- **Renishaw's reversal zones.** Both files' stored model traces (`AF_SIMULATED_READINGS_*`) hold a zone model of their own within a centre sample ± ⌊9°/Δθ⌋ samples of every reversal (±37 on XY, ±62 on ZX): a straight line least-squares fitted to the readings per zone and run, then a 0.72° backlash ramp and a spike (`docs/fit.md`, \"Renishaw's model trace\"). Not found: how the zone shapes are chosen (they are not the readings' best fit: a search over them ends 0.14 µm RMS from their trace, free straight pieces 0.12–0.19), what a stored spike value is (about 12 000 readings of their own trace tried: peaks, dips, first samples, window-end levels, per run and the runs' mean; the runs' mean of the zone's extreme less its level at the window's end gives both files' A spikes and ZX's B+ to 0.07 µm and misses the other three B zones by 0.6–0.9 µm), and how the far field is fitted (not the readings' least-squares fit outside the zones: XY A+ backlash 0.98 µm against their 1.48; not one joint least-squares fit with each zone's line, ramp and spike: 0.41–0.52 µm). Our reversal columns keep their physical shapes, and the XY readings dip for one or two samples right after each B reversal: our decay takes that dip, so B's spikes read −1.68/−2.16 µm against Renishaw's −0.2/−0.8 and rank third in ours where Renishaw ranks B's backlash.
- **Sin 4θ, direction-dependent (adopted).** Renishaw's traces hold `d·sin 4θ` and no direction-independent sin 4θ (−0.173/+0.173 µm CCW/CW on XY, −0.258/+0.262 on ZX), and `AF_SIN_4_THETA` is twice that coefficient. With the term as Renishaw has it (`docs/fit.md`, \"The error model\") the ZX squareness reads 28.1 µm/m (23.3 with a direction-independent sin 4θ, which trades with the squareness and A's bow over 220°), A's backlash 1.92 µm (1.46), B's 1.27/0.76 (0.68/0.15), B's spikes −1.67/−0.95 (+0.64/+1.40) and the circularity 6.62 (6.44): every ZX target met; on XY A's backlash 1.40/2.19 µm (1.05/1.75) against 1.5/2.3.
- **A lone reversal on a partial arc.** On the ZX arc A has one reversal (+A at 0°) and its −A end (180°) lies outside the arc, so A's nut changes flank only there: its step is fitted over the whole arc (`docs/fit.md`), which is also what Renishaw's `AF_BACKLASH_A_NEG` says (2.1 µm, marked invalid, equal to `_POS`, mismatch 0). It moved A's backlash 1.39 → 1.46 µm before the sin 4θ change, and the simulator's lone reversals on 220° arcs from 2.92 to within 0.05 µm of 3.
- **Stick or decay.** On the ZX arc the search keeps a stick for A (breakaway 3.9°, 1.35 µm high), under 1 % of the travel a standing axis would fall behind by then, `R(1 − cos φ_b) − b` ≈ 230 µm, where the simulator's friction sticks read 2.5–77 % of it: the stick shape there is doubtful. No rule that tells a stick from a curve by its height was found that keeps every simulated friction stick (a tenth of the travel drops the search-retuned paper machine's).
- **Spike shapes.** In a plain least-squares model of the harmonic, step and spike columns (no take-up zone, no searches), triangular spikes (a rise over 1–2°, as Renishaw's trace on A rises over 1.4–2.1° from the zone's centre sample, then a fall over 3–6°) fit the XY data better (0.553 against 0.560 µm RMS) but move the backlash further from Renishaw's (A + 0.88–0.99 µm against 1.5). With the direction-dependent sin 4θ, a spike that rises linearly over 0.25–1.5° and then decays over 1–3° brings XY's B spikes within their target only where the rise is 1° or more, and there XY's A− backlash falls 0.5–0.7 µm below Renishaw's; the residual prefers no rise (0.564 µm RMS on XY against 0.565–0.569 with one), so a rise would be a constant chosen for these files: not adopted.
- **XY's B reversals.** Renishaw's backlash ramp (0.72°, linear) in place of our take-up zone moves B's spikes only to −1.55/−2.00 µm. With the two samples after each B reversal (the one- or two-sample dip) replaced by the last one before it, B+ reads −0.96 µm (within its target) but B− still −1.96: in the CCW run B−'s inward feature lasts about 1.2° (−1.6, −0.8, −0.4 µm below the level before it), as in Renishaw's trace (a −1.2 µm jump falling over 1.4°). At +B the runs disagree in shape: the CCW readings stand 2.4–2.7 µm above their level before the reversal about 3° after it (Renishaw's trace 2.4), a late outward peak, where the CW readings dip 1.2–1.7 µm below it within 0.5° (Renishaw's trace 1.1 µm at 0.9°); one spike shape per axis, shared by the runs, cannot take both, and Renishaw's −0.2 µm is near the mean of an outward and an inward value. Not adopted: a shape per reversal and run would be a fit to these files' noise as much as to their machine.
- **Cyclic error per direction of travel.** Renishaw's `_FWD` and `_REV` are the axis travelling towards + and −, each the mean over the two runs of one sine pair per run and direction (`docs/fit.md`, \"Renishaw's model trace\": their phases from their trace within 0.4° on XY). Our cyclic terms are one pair per run, reported as FWD = the CCW run and REV = the CW run: their amplitudes meet the targets, their phases differ from Renishaw's by up to 70°. Tried: the pairs split by the axis's travel in our fit, FWD and REV the means over the runs. The XY phases then differ by 9–31° (A's pitch reads 12.03 mm for Renishaw's 12, which alone turns the phase 8° at the ends of the axis), but B's pitch search keeps 6.03 mm, the residual preferring it (0.551 against 0.562 µm RMS at 11.95 mm) where Renishaw reads 12, and B's − backlash then misses (1.33 µm for 0.7): not adopted.
- **Lateral play ± halves and mismatch** (XY A −0.3/+0.3, B +0.2/0.0; ZX A −0.1/+0.2, B −0.2/−0.3; global = the halves' mean, mismatch = half their difference, as for backlash). Tried on both stored traces: halves split by the play's own axis (their difference is the CW − CCW centre shift, so not identifiable beside per-run centres), by the other axis's reversal (traded against backlash), and with one centre for both runs and a centre and radius drifting linearly in time. One centre for both runs with the halves split by the sign of the play's own axis's cosine (A) or sine (B) keeps their far field (0.0094 µm RMS) and gives A's halves with the opposite sign within 0.1 µm on both files (XY +0.33/−0.21 for −0.3/+0.3, ZX +0.08/−0.11 for −0.1/+0.2) but not B's (XY +0.20/−0.28 for 0.2/0.0, ZX +0.47/+0.34 for −0.2/−0.3), so no one parametrisation is found; they are not given. On the ZX arc the global plays, fitted, read A −0.53 and B +0.47 µm against Renishaw's 0.0 and −0.3 and cost another target: they stay out there as not identifiable on a partial arc.";

fn section(file: RealFile, t: &Test, a: &Analysis) {
    let name = file.relative_path().trim_start_matches("renishaw/");
    println!("## {name}\n");
    let cmp = vendor_comparison(t, &renishaw_features(t, a));
    let diag: Vec<&VendorComparison> =
        cmp.iter().filter(|c| c.analysis == "RENISHAW_DIAGNOSTICS").collect();
    println!("| feature | unit | Renishaw | ours | difference | target | met |");
    println!("|---|---|---|---|---|---|---|");
    let mut tally = Tally::default();
    for c in &diag {
        let tol = target(&c.feature, &c.dt, t.test_radius_mm);
        let tg = tol.map_or("—".to_string(), |tol| format!("±{tol}"));
        let ours = c.ours.map_or("not identifiable".to_string(), |v| format!("{v:.3}"));
        let (vendor, diff, met) = match (c.status, c.difference) {
            (ComparisonStatus::Compared, Some(d)) => {
                let met = match tol {
                    Some(tol) if d.abs() <= tol => {
                        tally.met += 1;
                        "yes"
                    }
                    Some(_) => {
                        tally.missed += 1;
                        "**no**"
                    }
                    None => "",
                };
                (c.vendor.to_string(), format!("{d:+.3}"), met)
            }
            (ComparisonStatus::NotIdentifiableBoth, _) => {
                tally.not_identifiable += 1;
                ("not identifiable".to_string(), "—".to_string(), "both not identifiable")
            }
            // Renishaw's stored number carries no estimate: no difference.
            _ => ("not identifiable".to_string(), "—".to_string(), "Renishaw: not identifiable"),
        };
        println!("| {} | {} | {vendor} | {ours} | {diff} | {tg} | {met} |", c.feature, c.dt);
    }
    let stored = t.vendor.analyses.iter().filter(|x| x.name == "RENISHAW_DIAGNOSTICS");
    let stored: Vec<&str> =
        stored.flat_map(|x| x.features.iter().map(|f| f.name.as_str())).collect();
    let not_given: Vec<&str> =
        stored.iter().copied().filter(|n| !diag.iter().any(|c| c.feature == *n)).collect();
    let (ours_top, theirs_top) = (our_top_three(a), renishaws_top_three(t));
    let top_met = ours_top == theirs_top;
    let (met, missed) = (tally.met + usize::from(top_met), tally.missed + usize::from(!top_met));
    println!(
        "\nTop three of the ranking: Renishaw {}, ours {} ({}).",
        theirs_top.join(", "),
        ours_top.join(", "),
        if top_met { "met" } else { "**missed**" }
    );
    println!(
        "{} of {} stored diagnostics beside ours, {} not identifiable on both sides; not given by us: {}.",
        diag.len(),
        stored.len(),
        tally.not_identifiable,
        if not_given.is_empty() { "none".to_string() } else { not_given.join(", ") }
    );
    println!(
        "Spike shapes {}, condition {:.1}, residual RMS {:.3} µm; servo lag {:.3}°.",
        shapes(&a.fit.spike_shape),
        a.fit.condition_number,
        a.fit.residual_rms_um,
        a.fit.lag_deg
    );
    let rank: Vec<String> = a
        .fit
        .ranking()
        .iter()
        .take(5)
        .map(|t| format!("{:?} ({:.2} µm)", t.term, t.influence_um.unwrap_or(0.0)))
        .collect();
    println!("Our ranking: {}.", rank.join(", "));
    println!(
        "\n**Targets: {met} met, {missed} missed; {} stored diagnostics not given by us.**",
        not_given.len()
    );
}

/// The terms ranked 1 to 3 by Renishaw, as their feature stems (from the
/// stored ranks, whether or not we rank the term).
fn renishaws_top_three(t: &Test) -> Vec<String> {
    let stored = t.vendor.analyses.iter().filter(|x| x.name == "RENISHAW_DIAGNOSTICS");
    let mut ranked: Vec<(f64, String)> = stored
        .flat_map(|x| &x.features)
        .filter_map(|f| {
            let stem = f.name.strip_suffix("_RANK")?;
            (f.value <= 3.0).then(|| (f.value, stem.to_string()))
        })
        .collect();
    ranked.sort_by(|x, y| x.0.total_cmp(&y.0));
    ranked.into_iter().map(|(_, s)| s).collect()
}

/// Our three largest terms, as Renishaw's feature stems.
fn our_top_three(a: &Analysis) -> Vec<String> {
    a.fit.ranking().iter().take(3).map(|t| t.term.renishaw_name().to_string()).collect()
}

fn shapes(s: &[SpikeShape; 2]) -> String {
    let one = |s: &SpikeShape| match s {
        SpikeShape::Decay { width_deg } => format!("decay {width_deg:.1}°"),
        SpikeShape::Stick { breakaway_deg } => format!("stick to {breakaway_deg:.1}°"),
    };
    format!("A {}, B {}", one(&s[0]), one(&s[1]))
}
