//! The terminal report of `analyse`: the verdict first, the ISO 230-4
//! table with the acceptance, the findings with their detail, what the
//! test cannot identify, and the vendor's stored values beside ours; and
//! the names and units it prints, shared with `compare` and the HTML report.

use std::io::Write;

use crate::Failure;
use crate::analyse::Analysed;
use crate::plot::titles;

/// The detail of a finding under its title line: values and signature
/// (`full`), causes (`causes`), remedies and what-if.
pub(crate) fn finding_detail(
    f: &ballbar_diagnose::Finding,
    full: bool,
    causes: bool,
    out: &mut impl Write,
) -> std::io::Result<()> {
    if full {
        let vals: Vec<String> = f
            .values
            .iter()
            .map(|v| match v.std_err {
                Some(se) => format!("{} {:.3} ± {:.3} {}", v.name, v.value, se, v.unit),
                None => format!("{} {:.3} {}", v.name, v.value, v.unit),
            })
            .collect();
        writeln!(out, "       values:    {}", vals.join("; "))?;
        writeln!(out, "       signature: {}", f.signature)?;
    }
    if causes {
        for (k, c) in f.causes.iter().enumerate() {
            writeln!(out, "       {} {c}", if k == 0 { "causes:   " } else { "          " })?;
        }
    }
    for r in &f.remedies {
        writeln!(out, "       remedy:    {}", r.action)?;
    }
    if let Some(w) = &f.what_if {
        writeln!(
            out,
            "       what-if:   circularity {:.1} µm → {:.1} µm with the fitted term taken out of the data (not simulated){}",
            w.circular_deviation_before_um,
            w.circular_deviation_after_um,
            w.interplay().map(|n| format!("; {n}")).unwrap_or_default()
        )?;
    }
    Ok(())
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "—".to_string(), |v| format!("{v:.digits$}"))
}

/// The terminal report.
pub(crate) fn text(a: &Analysed, out: &mut impl Write) -> Result<(), Failure> {
    let t = &a.test;
    let iso = &a.analysis.iso230_4;
    let (title, subtitle) = titles(t, &a.file.display().to_string());
    writeln!(out, "{title}")?;
    writeln!(out, "{subtitle}")?;
    writeln!(out)?;
    verdict(out, a)?;
    writeln!(out)?;
    writeln!(
        out,
        "ISO 230-4                          {}",
        iso.runs.iter().map(|r| format!("{:>12}", r.direction.to_string())).collect::<String>()
    )?;
    let row = |out: &mut dyn Write,
               name: &str,
               f: &dyn Fn(&ballbar_fit::RunEvaluation) -> String|
     -> std::io::Result<()> {
        writeln!(
            out,
            "  {name:<33}{}",
            iso.runs.iter().map(|r| format!("{:>12}", f(r))).collect::<String>()
        )
    };
    row(out, "circular deviation G   µm", &|r| format!("{:.2}", r.circular_deviation_um))?;
    if iso.runs.iter().any(|r| r.minimum_zone_deviation_um.is_some()) {
        row(out, "minimum-zone deviation µm", &|r| opt(r.minimum_zone_deviation_um, 2))?;
    }
    row(out, "max radial deviation   µm", &|r| format!("{:+.2}", r.radial.max_um))?;
    row(out, "  at                   °", &|r| format!("{:.1}", r.radial.max_location_deg))?;
    row(out, "min radial deviation   µm", &|r| format!("{:+.2}", r.radial.min_um))?;
    row(out, "  at                   °", &|r| format!("{:.1}", r.radial.min_location_deg))?;
    row(out, "best-fit radius        mm", &|r| format!("{:.4}", r.circle.radius_mm))?;
    let centre = format!("centre {} / {}", a.test.plane.a_axis_name, a.test.plane.b_axis_name);
    row(out, &format!("{centre:<23}µm"), &|r| {
        format!("{:+.1}/{:+.1}", r.circle.centre_a_um, r.circle.centre_b_um)
    })?;
    row(out, "calculated feed        mm/min", &|r| opt(r.calculated_feed_mm_per_min, 1))?;
    if let Some(b) = &iso.bidirectional {
        writeln!(
            out,
            "  bidirectional circular deviation {:.2} µm",
            b.bidirectional_circular_deviation_um
        )?;
        writeln!(
            out,
            "  circular hysteresis (1996)       {:.2} µm at {:.1}°",
            b.circular_hysteresis_um, b.circular_hysteresis_location_deg
        )?;
        writeln!(
            out,
            "  mean bidirectional radial (2005) {:+.2} µm",
            b.mean_bidirectional_radial_deviation_um
        )?;
    }
    acceptance_text(out, &a.diagnosis.acceptance, &a.test.plane)?;
    writeln!(out)?;
    let over: Vec<_> = a.diagnosis.exceeding().collect();
    writeln!(
        out,
        "Findings over their thresholds ({}), largest share of circularity first",
        over.len()
    )?;
    if over.is_empty() {
        writeln!(out, "  none: every error is within its tolerance")?;
    }
    for (i, f) in over.iter().enumerate() {
        let share =
            f.share_percent.map(|p| format!(", {p:.0} % of circularity")).unwrap_or_default();
        writeln!(
            out,
            "{:>3}. {}: {:.2} {} (threshold {} {}){share}",
            i + 1,
            f.title,
            f.magnitude,
            f.threshold_unit,
            f.threshold,
            f.threshold_unit
        )?;
        finding_detail(f, true, true, out)?;
    }
    let list = |f: &ballbar_diagnose::Finding| {
        let se = f.values.iter().find_map(|v| v.std_err.map(|s| (v.value, s, &v.unit)));
        match se {
            Some((v, s, u)) if !f.significant => {
                format!("{} {:.2} {} ({v:.2} ± {s:.2} {u})", f.title, f.magnitude, f.threshold_unit)
            }
            _ => format!("{} {:.2} {}", f.title, f.magnitude, f.threshold_unit),
        }
    };
    let within: Vec<String> =
        a.diagnosis.findings.iter().filter(|f| !f.exceeds && f.significant).map(list).collect();
    writeln!(out, "Within tolerance: {}", within.join(", "))?;
    let noise: Vec<String> = a
        .diagnosis
        .findings
        .iter()
        .filter(|f| !f.significant && f.magnitude > f.threshold)
        .map(list)
        .collect();
    if !noise.is_empty() {
        writeln!(
            out,
            "Over the threshold but within {} standard errors of zero, so not findings: {}",
            ballbar_diagnose::SIGNIFICANCE,
            noise.join(", ")
        )?;
    }
    let missing = not_identifiable(a);
    if !missing.is_empty() {
        writeln!(out, "Not identifiable from this test (no value, no finding):")?;
        for m in missing {
            writeln!(out, "  {m}")?;
        }
    }
    vendor_text(out, a)?;
    writeln!(out)?;
    let fit = &a.analysis.fit;
    writeln!(
        out,
        "Fit: {} samples, residual RMS {:.3} µm, condition {:.1}; ranking {}",
        fit.samples,
        fit.residual_rms_um,
        fit.condition_number,
        if fit.ranking().is_empty() {
            "none (no machine error identified)".to_string()
        } else {
            fit.ranking()
                .iter()
                .take(5)
                .map(|t| {
                    let share = t.share_percent.unwrap_or(0.0);
                    format!("{} {share:.0} %", term_label(t.term, &a.test.plane))
                })
                .collect::<Vec<_>>()
                .join(", ")
        }
    )?;
    writeln!(out, "{}", positional_tolerance_line(a))?;
    Ok(())
}

/// The positional tolerance with its σ over the test's diameter, or why
/// the test gives none (`docs/fit.md`).
pub(crate) fn positional_tolerance_line(a: &Analysed) -> String {
    let e = &a.analysis.fit;
    // 200 mm as "200", 304.8 as "304.8".
    let diameter_mm = (20.0 * a.test.test_radius_mm).round() / 10.0;
    match (e.errors.positional_tolerance_um, e.errors_std_err.positional_tolerance_um) {
        (Some(p), sigma) => format!(
            "Positional tolerance {p:.2}{} µm over the {diameter_mm} mm diameter: the scale \
             errors, squareness, larger backlash and straightness of both axes at their worst",
            sigma.map_or(String::new(), |s| format!(" ± {s:.2}"))
        ),
        (None, _) => {
            let v = &e.errors;
            let (x, y) = (&a.test.plane.a_axis_name, &a.test.plane.b_axis_name);
            let missing: Vec<String> = [
                (v.scale_error_a_ppm.is_none(), format!("the scale error of {x}")),
                (v.scale_error_b_ppm.is_none(), format!("the scale error of {y}")),
                (v.squareness_um_per_m.is_none(), "the squareness".to_string()),
                (
                    v.backlash_a_pos_um.is_none() || v.backlash_a_neg_um.is_none(),
                    format!("both backlash halves of {x}"),
                ),
                (
                    v.backlash_b_pos_um.is_none() || v.backlash_b_neg_um.is_none(),
                    format!("both backlash halves of {y}"),
                ),
                (v.straightness_a_um.is_none(), format!("the straightness of {x}")),
                (v.straightness_b_um.is_none(), format!("the straightness of {y}")),
            ]
            .into_iter()
            .filter_map(|(gone, what)| gone.then_some(what))
            .collect();
            // (Absent with every part given only where a part was withheld
            // as traded, which takes its value out too.)
            let what = if missing.is_empty() {
                "all of its parts".to_string()
            } else {
                missing.join(", ")
            };
            format!("Positional tolerance not estimated: this test does not give {what}")
        }
    }
}

/// The report's first lines: the circularity with its verdict where a
/// tolerance is given, and the action to take first (the top finding's
/// first remedy).
fn verdict(out: &mut dyn Write, a: &Analysed) -> std::io::Result<()> {
    let acc = &a.diagnosis.acceptance;
    let worst = a
        .analysis
        .iso230_4
        .runs
        .iter()
        .max_by(|x, y| x.circular_deviation_um.total_cmp(&y.circular_deviation_um));
    if let Some(r) = worst {
        let verdict = match &acc.circular {
            Some(c) => {
                format!(": {} against {} µm", if c.pass { "PASS" } else { "FAIL" }, c.tolerance_um)
            }
            None => " (no tolerance given: --circular-tolerance-um)".to_string(),
        };
        writeln!(
            out,
            "Circularity {:.2} µm ({} run){verdict}",
            r.circular_deviation_um, r.direction
        )?;
    }
    if acc.set_up.iter().any(|s| !s.within) {
        writeln!(out, "Set-up outside the file's tolerances: see below")?;
    }
    match a.diagnosis.exceeding().next() {
        Some(f) => {
            let action = f.remedies.first().map_or("see its causes", |r| r.action.as_str());
            writeln!(out, "First: {} {:.2} {}: {action}", f.title, f.magnitude, f.threshold_unit)?;
        }
        None => writeln!(out, "No finding over its threshold")?,
    }
    Ok(())
}

/// The terms the test cannot identify, each `NAME: reason`.
pub(crate) fn not_identifiable(a: &Analysed) -> Vec<String> {
    let terms = a.analysis.fit.terms.iter().filter(|t| !t.identifiable);
    terms
        .map(|t| format!("{}: {}", t.term.renishaw_name(), t.reason.as_deref().unwrap_or("")))
        .collect()
}

/// Our results beside the vendor's stored ones (empty without them).
pub(crate) fn vendor_comparison_of(a: &Analysed) -> Vec<ballbar_fit::VendorComparison> {
    let renishaw = ballbar_fit::renishaw_features(&a.test, &a.analysis);
    ballbar_fit::vendor_comparison(&a.test, &renishaw)
}

/// The diagnostics rows of a comparison a reader is shown: not their
/// ranks, shares and influences.
pub(crate) fn diagnostic_rows(
    cmp: &[ballbar_fit::VendorComparison],
) -> Vec<&ballbar_fit::VendorComparison> {
    cmp.iter()
        .filter(|c| c.analysis == "RENISHAW_DIAGNOSTICS")
        .filter(|c| !["_RANK", "_PERC", "_IC"].iter().any(|s| c.feature.ends_with(s)))
        .collect()
}

/// A vendor `DT` code as the unit people read (`UT_LENGTH_UM` → µm).
pub(crate) fn unit_name(dt: &str) -> &str {
    match dt {
        "UT_LENGTH_MM" => "mm",
        "UT_LENGTH_UM" => "µm",
        "UT_FEEDRATE" => "mm/min",
        "UT_SQUARENESS" => "µm/m",
        "UT_SERVO_MISMATCH" => "ms",
        "UT_ANGLE" => "°",
        "UT_SCALE_ERROR" => "ppm",
        other => other,
    }
}

/// The vendor's stored results beside ours, where the file holds them:
/// the diagnostics row by row (not their ranks and shares), and the ISO
/// 230-4 and ASME values as their largest difference.
fn vendor_text(out: &mut dyn Write, a: &Analysed) -> std::io::Result<()> {
    use ballbar_fit::ComparisonStatus;
    let cmp = vendor_comparison_of(a);
    if cmp.is_empty() {
        return Ok(());
    }
    let unit = unit_name;
    let diag = diagnostic_rows(&cmp);
    writeln!(out)?;
    if !diag.is_empty() {
        writeln!(out, "Renishaw's diagnostics stored in the file, beside ours")?;
        writeln!(
            out,
            "  {:<30} {:>9} {:>10} {:>10}  unit",
            "feature", "Renishaw", "ours", "ours − R"
        )?;
        for c in diag {
            match (c.status, c.ours, c.difference) {
                (ComparisonStatus::NotIdentifiableBoth, _, _) => writeln!(
                    out,
                    "  {:<30} {:>9} {:>10} {:>10}",
                    c.feature, "—", "—", "not identifiable (both)"
                )?,
                (status, Some(ours), Some(d)) => {
                    // A length in mm to a tenth of a µm, the rest to 0.001.
                    let p = if c.dt == "UT_LENGTH_MM" { 4 } else { 3 };
                    writeln!(
                        out,
                        "  {:<30} {:>9} {:>10.p$} {:>+10.p$}  {}{}",
                        c.feature,
                        c.vendor,
                        ours,
                        d,
                        unit(&c.dt),
                        if status == ComparisonStatus::VendorInvalidOursGiven {
                            " (Renishaw marks its value invalid)"
                        } else {
                            ""
                        }
                    )?
                }
                _ => {}
            }
        }
    }
    // The evaluations' values agree to the vendor's rounding; one line.
    let iso: Vec<_> =
        cmp.iter().filter(|c| c.analysis != "RENISHAW_DIAGNOSTICS" && c.is_compared()).collect();
    let worst_um = iso
        .iter()
        .filter_map(|c| {
            let d = c.difference?;
            match c.dt.as_str() {
                "UT_LENGTH_UM" => Some(d.abs()),
                "UT_LENGTH_MM" => Some(1000.0 * d.abs()),
                _ => None,
            }
        })
        .fold(0.0f64, f64::max);
    if !iso.is_empty() {
        writeln!(
            out,
            "Renishaw's ISO 230-4, ASME and per-run values: {} beside ours, lengths within {worst_um:.2} µm (JSON vendor_comparison lists each)",
            iso.len()
        )?;
    }
    Ok(())
}

/// The acceptance lines of the text report: the circular deviation
/// against the user's tolerance, the set-up against the file's.
fn acceptance_text(
    out: &mut dyn Write,
    acc: &ballbar_diagnose::Acceptance,
    plane: &ballbar_data::Plane,
) -> std::io::Result<()> {
    let name = |f: &str| match f {
        "AF_OFFSET_A" => format!("centre offset {}", plane.a_axis_name),
        "AF_OFFSET_B" => format!("centre offset {}", plane.b_axis_name),
        "AF_FEEDRATE" => "feed".to_string(),
        other => other.to_string(),
    };
    let unit = |code: &str| {
        match code {
            "UT_LENGTH_MM" => "mm",
            "UT_LENGTH_UM" => "µm",
            "UT_FEEDRATE" => "mm/min",
            other => other,
        }
        .to_string()
    };
    let limit = |v: Option<f64>| v.map_or("—".to_string(), |v| v.to_string());
    if let Some(c) = &acc.circular {
        writeln!(
            out,
            "  acceptance: circular deviation {:.2} µm ({}) against {} µm: {}",
            c.circular_deviation_um,
            c.run,
            c.tolerance_um,
            if c.pass { "PASS" } else { "FAIL" }
        )?;
    }
    if acc.set_up.is_empty() {
        return Ok(());
    }
    let outside: Vec<&ballbar_diagnose::SpecCheck> =
        acc.set_up.iter().filter(|s| !s.within).collect();
    if outside.is_empty() {
        let mut bands: Vec<String> = acc
            .set_up
            .iter()
            .map(|s| {
                let (lo, hi) = (limit(s.lower_limit), limit(s.upper_limit));
                format!("{} {lo} … {hi} {}", name(&s.feature), unit(&s.unit))
            })
            .collect();
        bands.dedup();
        writeln!(out, "  set-up within the file's tolerances: {}", bands.join(", "))?;
    }
    for s in outside {
        writeln!(
            out,
            "  set-up {}: {} of the {} run, {:.4} {}, is outside the file's band {} … {}",
            s.level,
            name(&s.feature),
            s.run,
            s.value,
            unit(&s.unit),
            limit(s.lower_limit),
            limit(s.upper_limit)
        )?;
    }
    Ok(())
}

/// A term in words with the plane's name of its axis ("Backlash Z").
pub(crate) fn term_label(term: ballbar_fit::Term, plane: &ballbar_data::Plane) -> String {
    match term.axis() {
        Some(ballbar_fit::Axis::A) => format!("{} {}", term.title(), plane.a_axis_name),
        Some(ballbar_fit::Axis::B) => format!("{} {}", term.title(), plane.b_axis_name),
        None => term.title().to_string(),
    }
}
