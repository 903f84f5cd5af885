//! `ballbar report`: one self-contained HTML file for one or more tests
//! (inline SVG plots and CSS, no script, nothing fetched), printable on A4:
//! per test the verdict, the polar plot, the ISO 230-4 table, the findings
//! with their causes and remedies, and the vendor's stored values beside
//! ours; for two or three planes of one machine, their volumetric
//! combination (`report_volumetric.rs`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ballbar_fit::ComparisonStatus;

use crate::analyse::{Analysed, analyse_file, config_of, plot_of, tolerances_of};
use crate::files::{check_output, remember_input, write_new};
use crate::{AnalysisOpts, Failure, overwrite};

/// Analyses each file and writes the report to `output`.
pub(crate) fn run(files: &[PathBuf], output: &Path, opts: &AnalysisOpts) -> Result<(), Failure> {
    for f in files {
        remember_input(f);
    }
    check_output(output, overwrite(opts.force))?;
    let tol = tolerances_of(opts)?;
    let config = config_of(opts)?;
    let mut body = String::new();
    let (mut tests, mut rows) = (Vec::new(), Vec::new());
    for f in files {
        let a = analyse_file(f, &opts.csv, &config, &tol)?;
        section(&mut body, &a)?;
        rows.push(crate::dataset::row(f, &a.test, Some(&a)));
        tests.push(a);
    }
    crate::report_volumetric::section(&mut body, &tests)?;
    history(&mut body, &rows, &tol);
    write_new(output, &page(&body), overwrite(opts.force))
}

const CSS: &str = "
@page { size: A4; margin: 14mm; }
body { font-family: 'DejaVu Sans', Arial, sans-serif; font-size: 10.5pt; color: #111; margin: 0 auto; max-width: 190mm; }
h1 { font-size: 16pt; margin: 0 0 2pt; }
h2 { font-size: 12.5pt; margin: 14pt 0 4pt; border-bottom: 1px solid #bbb; }
h3 { font-size: 11pt; margin: 8pt 0 2pt; }
.sub { color: #444; margin: 0 0 8pt; }
.verdict { border: 2px solid #888; padding: 6pt 9pt; margin: 6pt 0; }
.verdict.pass { border-color: #2c8a2c; } .verdict.fail { border-color: #c62828; }
.tag { font-weight: bold; } .pass .tag { color: #2c8a2c; } .fail .tag { color: #c62828; }
figure { margin: 6pt 0; } figure svg { width: 100%; height: auto; }
table { border-collapse: collapse; margin: 4pt 0; font-size: 9.5pt; }
th, td { border: 1px solid #ccc; padding: 2pt 5pt; text-align: right; }
th:first-child, td:first-child { text-align: left; }
.finding { page-break-inside: avoid; break-inside: avoid; margin-bottom: 6pt; }
h1, h2, h3 { page-break-after: avoid; break-after: avoid; }
tr, figure, .verdict { page-break-inside: avoid; break-inside: avoid; }
thead { display: table-header-group; }
table.axes td:nth-child(2), table.axes td:nth-child(4) { text-align: left; }
.muted { color: #555; }
section.test + section.test { page-break-before: always; }
";

fn page(body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>Ballbar report</title>\n<style>{CSS}</style>\n</head>\n<body>\n{body}</body>\n</html>\n"
    )
}

/// Text as HTML.
pub(crate) fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The machine history, where some machine and plane has two dated
/// tests or more: the `history` command's plot and rates.
fn history(
    out: &mut String,
    rows: &[Vec<crate::dataset::Cell>],
    tol: &ballbar_diagnose::Tolerances,
) {
    let groups: Vec<_> = crate::history::groups_of_rows(rows, tol)
        .into_iter()
        .filter(|g| g.series.first().is_some_and(|s| s.points.len() >= 2))
        .collect();
    if groups.is_empty() {
        return;
    }
    out.push_str("<section class=\"test\">\n<h1>Machine history</h1>\n");
    let _ = writeln!(out, "<figure>{}</figure>", crate::history_plot::svg(&groups));
    out.push_str("<table>\n<tr><th>machine</th><th>plane</th><th>value</th><th>rate per month</th><th>step</th></tr>\n");
    for g in &groups {
        for s in g.series.iter().filter(|s| s.trend.is_some()) {
            let Some(t) = s.trend else { continue };
            let (rate, se) = t.rate();
            let se = se.map_or(String::new(), |e| format!(" ± {e:.4}"));
            let step = t
                .step
                .map_or("—".to_string(), |st| format!("{:+.3} {}", st.size, esc(s.metric.unit)));
            let _ = writeln!(
                out,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{rate:.4}{se} {}</td><td>{step}</td></tr>",
                esc(&crate::text::printable(&g.machine)),
                esc(&g.plane),
                s.metric.name,
                esc(s.metric.unit)
            );
        }
    }
    out.push_str("</table>\n</section>\n");
}

/// One test's section.
fn section(out: &mut String, a: &Analysed) -> Result<(), Failure> {
    let plot = plot_of(a, true, None, false)?;
    let _ = writeln!(out, "<section class=\"test\">");
    let _ = writeln!(
        out,
        "<h1>{}</h1>\n<p class=\"sub\">{}</p>",
        esc(&plot.title),
        esc(&plot.subtitle)
    );
    verdict(out, a);
    let _ = writeln!(out, "<figure>{}</figure>", plot.polar_svg());
    iso_table(out, a);
    findings(out, a);
    vendor(out, a);
    let _ = writeln!(out, "</section>");
    Ok(())
}

fn verdict(out: &mut String, a: &Analysed) {
    let acc = &a.diagnosis.acceptance;
    let class = match &acc.circular {
        Some(c) if !c.pass => "fail",
        Some(_) => "pass",
        None => "",
    };
    let _ = write!(out, "<div class=\"verdict {class}\">");
    let g = a.circularity_um();
    match &acc.circular {
        Some(c) => {
            let tag = if c.pass { "PASS" } else { "FAIL" };
            let _ = write!(
                out,
                "<p>Circularity <b>{g:.2} µm</b> ({} run) against the tolerance {} µm: <span class=\"tag\">{tag}</span></p>",
                c.run, c.tolerance_um
            );
        }
        None => {
            let _ = write!(out, "<p>Circularity <b>{g:.2} µm</b> (no tolerance given)</p>");
        }
    }
    let _ = write!(out, "<p>{}</p>", esc(&crate::report_text::positional_tolerance_line(a)));
    let limit = |v: Option<f64>| v.map_or("—".to_string(), |v| v.to_string());
    for s in acc.set_up.iter().filter(|s| !s.within) {
        let _ = write!(
            out,
            "<p>Set-up {}: {} of the {} run, {:.4} {}, is outside the file's band {} … {}</p>",
            esc(&s.level),
            esc(&s.feature),
            s.run,
            s.value,
            esc(crate::report_text::unit_name(&s.unit)),
            limit(s.lower_limit),
            limit(s.upper_limit)
        );
    }
    match a.diagnosis.exceeding().next() {
        Some(f) => {
            let action = f.remedies.first().map_or("see its causes", |r| r.action.as_str());
            let _ = write!(
                out,
                "<p>First: <b>{} {:.2} {}</b>: {}</p>",
                esc(&f.title),
                f.magnitude,
                esc(&f.threshold_unit),
                esc(action)
            );
        }
        None => out.push_str("<p>No finding over its threshold.</p>"),
    }
    out.push_str("</div>\n");
}

/// One row of the ISO table: its name and each run's cell.
type IsoRow<'a> = (String, &'a dyn Fn(&ballbar_fit::RunEvaluation) -> String);

fn iso_table(out: &mut String, a: &Analysed) {
    let iso = &a.analysis.iso230_4;
    let p = &a.test.plane;
    out.push_str("<h2>ISO 230-4</h2>\n<table>\n<thead><tr><th></th>");
    for r in &iso.runs {
        let _ = write!(out, "<th>{}</th>", r.direction);
    }
    out.push_str("</tr></thead>\n");
    let rows: [IsoRow<'_>; 5] = [
        ("circular deviation G, µm".into(), &|r| format!("{:.2}", r.circular_deviation_um)),
        ("max / min radial deviation, µm".into(), &|r| {
            format!("{:+.2} / {:+.2}", r.radial.max_um, r.radial.min_um)
        }),
        ("best-fit radius, mm".into(), &|r| format!("{:.4}", r.circle.radius_mm)),
        (format!("centre {} / {}, µm", p.a_axis_name, p.b_axis_name), &|r| {
            format!("{:+.1} / {:+.1}", r.circle.centre_a_um, r.circle.centre_b_um)
        }),
        ("calculated feed, mm/min".into(), &|r| {
            r.calculated_feed_mm_per_min.map_or("—".into(), |f| format!("{f:.1}"))
        }),
    ];
    for (name, f) in rows {
        let _ = write!(out, "<tr><td>{}</td>", esc(&name));
        for r in &iso.runs {
            let _ = write!(out, "<td>{}</td>", esc(&f(r)));
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</table>\n");
    if let Some(b) = &iso.bidirectional {
        let _ = writeln!(
            out,
            "<p>Bidirectional circular deviation {:.2} µm; circular hysteresis {:.2} µm.</p>",
            b.bidirectional_circular_deviation_um, b.circular_hysteresis_um
        );
    }
}

fn findings(out: &mut String, a: &Analysed) {
    let over: Vec<_> = a.diagnosis.exceeding().collect();
    let _ = writeln!(out, "<h2>Findings over their thresholds ({})</h2>", over.len());
    if over.is_empty() {
        out.push_str("<p>None: every error is within its tolerance.</p>\n");
    }
    for (i, f) in over.iter().enumerate() {
        let share =
            f.share_percent.map(|p| format!(", {p:.0} % of circularity")).unwrap_or_default();
        let _ = write!(
            out,
            "<div class=\"finding\"><h3>{}. {}: {:.2} {} (threshold {} {}){share}</h3>",
            i + 1,
            esc(&f.title),
            f.magnitude,
            esc(&f.threshold_unit),
            f.threshold,
            esc(&f.threshold_unit)
        );
        let _ = write!(out, "<p class=\"muted\">{}</p>", esc(&f.signature));
        if !f.causes.is_empty() {
            out.push_str("<p>Causes:</p><ul>");
            for c in &f.causes {
                let _ = write!(out, "<li>{}</li>", esc(c));
            }
            out.push_str("</ul>");
        }
        for r in &f.remedies {
            let _ = write!(out, "<p><b>Remedy:</b> {}</p>", esc(&r.action));
        }
        if let Some(w) = &f.what_if {
            let why = w.interplay().map(|n| format!("; {n}")).unwrap_or_default();
            let _ = write!(
                out,
                "<p class=\"muted\">What-if: circularity {:.1} → {:.1} µm with the fitted term taken out of the data (not simulated){}</p>",
                w.circular_deviation_before_um,
                w.circular_deviation_after_um,
                esc(&why)
            );
        }
        out.push_str("</div>\n");
    }
    let within: Vec<String> = a
        .diagnosis
        .findings
        .iter()
        .filter(|f| !f.exceeds)
        .map(|f| format!("{} {:.2} {}", f.title, f.magnitude, f.threshold_unit))
        .collect();
    if !within.is_empty() {
        let _ =
            writeln!(out, "<p class=\"muted\">Within tolerance: {}.</p>", esc(&within.join(", ")));
    }
    let missing = crate::report_text::not_identifiable(a);
    if !missing.is_empty() {
        out.push_str("<p>Not identifiable from this test (no value, no finding):</p><ul>");
        for m in missing {
            let _ = write!(out, "<li>{}</li>", esc(&m));
        }
        out.push_str("</ul>\n");
    }
}

fn vendor(out: &mut String, a: &Analysed) {
    let cmp = crate::report_text::vendor_comparison_of(a);
    let diag = crate::report_text::diagnostic_rows(&cmp);
    if diag.is_empty() {
        return;
    }
    out.push_str("<h2>Renishaw's stored diagnostics beside ours</h2>\n<table>\n");
    out.push_str("<thead><tr><th>feature</th><th>Renishaw</th><th>ours</th><th>ours − Renishaw</th><th>unit</th></tr></thead>\n");
    for c in diag {
        let (ours, diff) = match (c.status, c.ours, c.difference) {
            (ComparisonStatus::NotIdentifiableBoth, _, _) => {
                ("—".to_string(), "not identifiable (both)".to_string())
            }
            (_, Some(o), Some(d)) => {
                let p = if c.dt == "UT_LENGTH_MM" { 4 } else { 3 };
                (format!("{o:.p$}"), format!("{d:+.p$}"))
            }
            _ => ("—".to_string(), "—".to_string()),
        };
        let vendor = if c.status == ComparisonStatus::NotIdentifiableBoth {
            "—".to_string()
        } else {
            c.vendor.to_string()
        };
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td>{vendor}</td><td>{ours}</td><td>{diff}</td><td>{}</td></tr>",
            esc(&c.feature),
            esc(crate::report_text::unit_name(&c.dt))
        );
    }
    out.push_str("</table>\n");
}
