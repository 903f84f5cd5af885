//! Prints the comparison of our diagnostics with Renishaw's stored values
//! for the real file, as the Markdown table of `docs/validation.md`.
//!
//! `BALLBAR_SHARED_DATA=../shared/data cargo run --release -p ballbar-fit --example validation`

use ballbar_fit::{AnalysisConfig, analyse, renishaw_features, vendor_comparison};

fn target(feature: &str) -> Option<f64> {
    let f = feature;
    Some(match () {
        _ if f == "AF_SQUARENESS" => 2.0,
        _ if f.starts_with("AF_SCALE_MISMATCH")
            && !f.ends_with("_RANK")
            && !f.ends_with("_PERC") =>
        {
            0.5
        }
        _ if f.starts_with("AF_STRAIGHTNESS")
            && !f.contains("_RANK")
            && !f.contains("_PERC")
            && !f.contains("_IC") =>
        {
            0.5
        }
        _ if (f.starts_with("AF_BACKLASH") || f.starts_with("AF_LATERAL_PLAY"))
            && !f.contains("_RANK")
            && !f.contains("_PERC")
            && !f.contains("_IC") =>
        {
            0.5
        }
        _ if f.starts_with("AF_REVERSAL_SPIKES")
            && !f.contains("_RANK")
            && !f.contains("_PERC")
            && !f.contains("_IC") =>
        {
            1.0
        }
        _ if f.starts_with("AF_CYCLIC_ERROR")
            && !f.contains("_RANK")
            && !f.contains("_PERC")
            && !f.contains("_IC") =>
        {
            1.0
        }
        _ if f == "AF_SERVO_MISMATCH" => 0.03,
        _ if f == "RMS" => 0.2,
        _ => return None,
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let p = ballbar_testdata::RealFile::Xy360.path().ok_or("set BALLBAR_SHARED_DATA")?;
    let t = ballbar_data::b5r::from_path(&p)?;
    let a = analyse(&t, &AnalysisConfig::default())?;
    let cmp = vendor_comparison(&t, &renishaw_features(&t, &a));
    println!("| feature | unit | Renishaw | ours | difference | target | met |");
    println!("|---|---|---|---|---|---|---|");
    for c in cmp.iter().filter(|c| c.analysis == "RENISHAW_DIAGNOSTICS") {
        let (tg, met) = match target(&c.feature) {
            Some(tol) => {
                (format!("±{tol}"), if c.difference.abs() <= tol { "yes" } else { "**no**" })
            }
            None => ("—".to_string(), ""),
        };
        println!(
            "| {} | {} | {} | {:.3} | {:+.3} | {} | {} |",
            c.feature, c.dt, c.vendor, c.ours, c.difference, tg, met
        );
    }
    let stored =
        t.vendor.analysis("RENISHAW_DIAGNOSTICS", Some("2.0")).map_or(0, |a| a.features.len());
    let compared = cmp.iter().filter(|c| c.analysis == "RENISHAW_DIAGNOSTICS").count();
    println!(
        "\n{compared} of {stored} stored diagnostics compared; spike shapes {}, condition {:.1}, residual RMS {:.3} µm; servo lag {:.3}°.",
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
    Ok(())
}

fn shapes(s: &[ballbar_fit::SpikeShape; 2]) -> String {
    let one = |s: &ballbar_fit::SpikeShape| match s {
        ballbar_fit::SpikeShape::Decay { width_deg } => format!("decay {width_deg:.1}°"),
        ballbar_fit::SpikeShape::Stick { breakaway_deg } => format!("stick to {breakaway_deg:.1}°"),
    };
    format!("A {}, B {}", one(&s[0]), one(&s[1]))
}
