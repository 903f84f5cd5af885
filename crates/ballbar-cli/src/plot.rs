//! Plots: the polar plot users know from ballbar software (nominal circle,
//! radial deviation magnified, CCW and CW traces, the fitted model, axis
//! names, start point and direction marks, a box with the circular
//! deviation and the top findings), the same data against angle, and
//! PNG rendering through resvg.
//!
//! Screen geometry: the plane is drawn as viewed (`+A+B`: +A right, +B up;
//! `+B+A`: +B right, +A up). A sample at angle θ with radial deviation d is
//! drawn at radius `r0 + d/scale·div` from the centre, `scale` in µm per
//! division. By default d is taken about the fitted circle ([`About`]), as
//! ballbar software draws it: the set-up's centring and radius errors
//! removed.

use std::fmt::Write;
use std::path::Path;

pub(crate) use crate::plot_data::{About, band, info_lines, test_lines, titles, traces};
use anyhow::Context;
use ballbar_data::View;

/// One trace: (θ in degrees, deviation in µm) in the order measured.
#[derive(Clone, Debug)]
pub(crate) struct Trace {
    pub label: String,
    pub colour: &'static str,
    pub dashed: bool,
    pub width: f64,
    pub points: Vec<(f64, f64)>,
}

/// What a plot shows.
#[derive(Clone, Debug)]
pub(crate) struct Plot {
    pub title: String,
    pub subtitle: String,
    pub axis_names: [String; 2],
    pub view: View,
    pub start_angle_deg: f64,
    pub arc_deg: f64,
    /// µm per division; `None` chooses one from the data.
    pub scale_um_per_div: Option<f64>,
    pub traces: Vec<Trace>,
    /// Lines of the information box.
    pub info: Vec<String>,
    /// The least and largest measured deviation drawn (µm), shown as the
    /// band's two circles, where the traces are about a fitted circle.
    pub band_um: Option<(f64, f64)>,
    /// The acceptance tolerance drawn as a band of its width centred on the
    /// measured band (µm, least and largest), where one is given.
    pub tolerance_um: Option<(f64, f64)>,
}

pub(crate) const CCW_COLOUR: &str = "#1f5fbf";
pub(crate) const CW_COLOUR: &str = "#d62728";
pub(crate) const MODEL_CCW: &str = "#0b2d66";
pub(crate) const MODEL_CW: &str = "#7a1010";
/// The previous test in an overlay.
pub(crate) const BEFORE_CCW: &str = "#8fb3e6";
pub(crate) const BEFORE_CW: &str = "#f0a0a0";

/// The polar layout: centre, radius of the nominal circle, pixels per
/// division, divisions inside and outside.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Polar {
    pub cx: f64,
    pub cy: f64,
    pub r0: f64,
    pub div_px: f64,
    pub scale_um: f64,
    pub plus_b_right: bool,
}

pub(crate) const DIVISIONS: usize = 4;
const WIDTH: f64 = 1100.0;
const HEIGHT: f64 = 860.0;

impl Polar {
    /// Where a sample is drawn.
    pub(crate) fn xy(&self, theta_deg: f64, dev_um: f64) -> (f64, f64) {
        let r = (self.r0 + dev_um / self.scale_um * self.div_px)
            .clamp(0.15 * self.r0, self.r0 + (DIVISIONS as f64 + 0.4) * self.div_px);
        let t = theta_deg.to_radians();
        // Screen y grows downwards.
        let (u, v) = if self.plus_b_right { (t.sin(), t.cos()) } else { (t.cos(), t.sin()) };
        (self.cx + r * u, self.cy - r * v)
    }
}

/// Whether the arc from `a` to `b` (degrees, either way round, less than a
/// turn) meets the arc from `lo` up to `hi`: two arcs meet where one holds
/// the other's start.
fn spans(a: f64, b: f64, lo: f64, hi: f64) -> bool {
    let (from, len) = if b >= a { (a, b - a) } else { (b, a - b) };
    (lo - from).rem_euclid(360.0) <= len || (from - lo).rem_euclid(360.0) <= hi - lo
}

/// A round scale, 1, 2 or 5 × 10ⁿ µm per division, so that the largest
/// deviation spans at most `DIVISIONS − 1` divisions.
pub(crate) fn auto_scale(max_abs_um: f64) -> f64 {
    let want = (max_abs_um / (DIVISIONS as f64 - 1.0)).max(0.1);
    let p = 10f64.powf(want.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= want * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

impl Plot {
    fn scale(&self) -> f64 {
        self.scale_um_per_div.unwrap_or_else(|| {
            let max = self
                .traces
                .iter()
                .flat_map(|t| t.points.iter().map(|p| p.1.abs()))
                .chain(self.tolerance_um.iter().flat_map(|&(lo, hi)| [lo.abs(), hi.abs()]))
                .fold(0.0, f64::max);
            auto_scale(max)
        })
    }

    /// The polar layout of this plot.
    pub(crate) fn polar(&self) -> Polar {
        Polar {
            cx: 420.0,
            cy: 460.0,
            r0: 170.0,
            div_px: 38.0,
            scale_um: self.scale(),
            plus_b_right: self.view == View::PlusBPlusA,
        }
    }

    /// The polar plot as SVG.
    pub(crate) fn polar_svg(&self) -> String {
        let g = self.polar();
        let mut s = header(&self.title, &self.subtitle);
        // Grid rings every division, the nominal circle in black.
        for k in 0..=(2 * DIVISIONS) {
            let off = k as f64 - DIVISIONS as f64;
            let r = g.r0 + off * g.div_px;
            if r <= 0.0 {
                continue;
            }
            let (stroke, w) = if k == DIVISIONS { ("#000", 1.4) } else { ("#c8c8c8", 0.8) };
            let _ = writeln!(
                s,
                r#"<circle cx="{:.1}" cy="{:.1}" r="{r:.1}" fill="none" stroke="{stroke}" stroke-width="{w}"/>"#,
                g.cx, g.cy
            );
        }
        // Axes through the centre with their names.
        let ext = g.r0 + (DIVISIONS as f64 + 0.8) * g.div_px;
        let _ = writeln!(
            s,
            r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#999" stroke-width="0.8"/><line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#999" stroke-width="0.8"/>"##,
            g.cx - ext,
            g.cy,
            g.cx + ext,
            g.cy,
            g.cx,
            g.cy - ext,
            g.cx,
            g.cy + ext
        );
        let (right, up) = if g.plus_b_right {
            (&self.axis_names[1], &self.axis_names[0])
        } else {
            (&self.axis_names[0], &self.axis_names[1])
        };
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" font-size="15" font-weight="bold">+{right}</text><text x="{:.1}" y="{:.1}" font-size="15" font-weight="bold" text-anchor="end">−{right}</text><text x="{:.1}" y="{:.1}" font-size="15" font-weight="bold" text-anchor="middle">+{up}</text><text x="{:.1}" y="{:.1}" font-size="15" font-weight="bold" text-anchor="middle">−{up}</text>"#,
            g.cx + ext + 6.0,
            g.cy + 5.0,
            g.cx - ext - 6.0,
            g.cy + 5.0,
            g.cx,
            g.cy - ext - 8.0,
            g.cx,
            g.cy + ext + 20.0
        );
        // The tolerance band, centred on the measured one.
        if let Some((lo, hi)) = self.tolerance_um {
            for v in [lo, hi] {
                let (x, y) = g.xy(0.0, v);
                let r = (x - g.cx).hypot(y - g.cy);
                let _ = writeln!(
                    s,
                    r##"<circle cx="{:.1}" cy="{:.1}" r="{r:.1}" fill="none" stroke="#e08a00" stroke-width="1.2" stroke-dasharray="7 4"/>"##,
                    g.cx, g.cy
                );
            }
        }
        // The band of the measured deviations: its two circles.
        if let Some((lo, hi)) = self.band_um {
            for (v, anchor) in [(lo, "end"), (hi, "start")] {
                let (x, y) = g.xy(0.0, v);
                let r = (x - g.cx).hypot(y - g.cy);
                let _ = writeln!(
                    s,
                    r##"<circle cx="{:.1}" cy="{:.1}" r="{r:.1}" fill="none" stroke="#2ca02c" stroke-width="0.9" stroke-dasharray="2 3"/>"##,
                    g.cx, g.cy
                );
                let (lx, ly) =
                    (g.cx + r * 45f64.to_radians().cos(), g.cy + r * 45f64.to_radians().sin());
                let _ = writeln!(
                    s,
                    r##"<text x="{lx:.1}" y="{ly:.1}" font-size="10" fill="#2ca02c" text-anchor="{anchor}">{v:+.1}</text>"##
                );
            }
        }
        // Traces.
        for t in &self.traces {
            let pts: Vec<String> = t
                .points
                .iter()
                .map(|&(a, d)| {
                    let (x, y) = g.xy(a, d);
                    format!("{x:.2},{y:.2}")
                })
                .collect();
            let dash = if t.dashed { r#" stroke-dasharray="5 3""# } else { "" };
            let _ = writeln!(
                s,
                r#"<polyline fill="none" stroke="{}" stroke-width="{}"{dash} stroke-linejoin="round" points="{}"><title>{}</title></polyline>"#,
                t.colour,
                t.width,
                pts.join(" "),
                xml(&t.label)
            );
        }
        // Start point of each run (CCW starts at the start angle, CW at the
        // end angle; one point for a full circle) and its direction.
        let arc = if self.arc_deg > 0.0 { self.arc_deg } else { 360.0 };
        let run_start =
            |dir: f64| if dir > 0.0 { self.start_angle_deg } else { self.start_angle_deg + arc };
        let starts: &[f64] = if arc >= 360.0 - 1e-9 { &[1.0] } else { &[1.0, -1.0] };
        for &dir in starts {
            let (sx, sy) = g.xy(run_start(dir), 0.0);
            let _ = writeln!(s, r##"<circle cx="{sx:.1}" cy="{sy:.1}" r="5" fill="#2ca02c"/>"##);
            // Outside the traces: the scale keeps them within DIVISIONS − 1.
            let label = g.xy(run_start(dir), (DIVISIONS as f64 - 0.4) * g.scale_um);
            let _ = writeln!(
                s,
                r##"<text x="{:.1}" y="{:.1}" font-size="11" fill="#2ca02c" text-anchor="middle">{}</text>"##,
                label.0,
                label.1,
                // On a partial arc each run ends where the other starts.
                if starts.len() == 1 {
                    "start"
                } else if dir > 0.0 {
                    "CCW start · CW end"
                } else {
                    "CW start · CCW end"
                }
            );
        }
        let mut arrow_spans: Vec<(f64, f64)> = Vec::new();
        for (dir, colour) in [(1.0, CCW_COLOUR), (-1.0, CW_COLOUR)] {
            if !self.traces.iter().any(|t| t.colour == colour) {
                continue;
            }
            // An arrow just outside the outer ring, from the run's start.
            let r_dev = (DIVISIONS as f64 + if dir > 0.0 { 0.15 } else { 0.35 }) * g.scale_um;
            let a0 = run_start(dir) + dir * 4.0;
            let a1 = run_start(dir) + dir * 22.0;
            // With its name, which ends about 6° past the head.
            arrow_spans.push((a0, a1 + dir * 6.0));
            let pts: Vec<String> = (0..=12)
                .map(|k| {
                    let a = a0 + (a1 - a0) * k as f64 / 12.0;
                    let (x, y) = g.xy(a, r_dev);
                    format!("{x:.1},{y:.1}")
                })
                .collect();
            let (hx, hy) = g.xy(a1, r_dev);
            let (bx, by) = g.xy(a1 - dir * 4.0, r_dev);
            let (nx, ny) = (hx - bx, hy - by);
            let len = nx.hypot(ny).max(1e-9);
            let (ux, uy) = (nx / len * 8.0, ny / len * 8.0);
            let (tx, ty) = g.xy(a1 + dir * 3.0, r_dev + 0.25 * g.scale_um);
            let _ = writeln!(
                s,
                r#"<text x="{tx:.1}" y="{ty:.1}" font-size="12" font-weight="bold" fill="{colour}" text-anchor="middle">{}</text>"#,
                if dir > 0.0 { "CCW" } else { "CW" }
            );
            let _ = writeln!(
                s,
                r#"<polyline fill="none" stroke="{colour}" stroke-width="2" points="{}"/><polygon fill="{colour}" points="{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}"/>"#,
                pts.join(" "),
                hx + ux,
                hy + uy,
                hx - uy * 0.6,
                hy + ux * 0.6,
                hx + uy * 0.6,
                hy - ux * 0.6
            );
        }
        // Every ring's value, last, on a white halo so that no trace hides
        // it; the outer ring's sits where a run's arrow passes when the run
        // starts near the upward axis, and is left out there (the box gives
        // the scale).
        let up_deg = if g.plus_b_right { 0.0 } else { 90.0 };
        let outer_hidden =
            arrow_spans.iter().any(|&(a, b)| spans(a, b, up_deg - 2.0, up_deg + 10.0));
        for k in 0..=(2 * DIVISIONS) {
            if k == 2 * DIVISIONS && outer_hidden {
                continue;
            }
            let off = k as f64 - DIVISIONS as f64;
            let r = g.r0 + off * g.div_px;
            if r <= 0.0 {
                continue;
            }
            let _ = writeln!(
                s,
                r##"<text x="{:.1}" y="{:.1}" font-size="11" fill="#555" stroke="white" stroke-width="3" paint-order="stroke">{:+} µm</text>"##,
                g.cx + 3.0,
                g.cy - r - 2.0,
                off * g.scale_um
            );
        }
        s.push_str(&self.info_box(g.scale_um));
        s.push_str("</svg>\n");
        s
    }

    /// Deviation against angle, as SVG.
    pub(crate) fn linear_svg(&self) -> String {
        let scale = self.scale();
        let (x0, x1, yc) = (80.0, 780.0, 460.0);
        let half = DIVISIONS as f64 * 40.0;
        let mut s = header(&self.title, &self.subtitle);
        let start = self.start_angle_deg;
        let arc = if self.arc_deg > 0.0 { self.arc_deg } else { 360.0 };
        let x = |a: f64| x0 + (x1 - x0) * ((a - start).rem_euclid(360.0).min(arc)) / arc;
        let y = |d: f64| (yc - d / scale * 40.0).clamp(yc - half - 10.0, yc + half + 10.0);
        for k in -(DIVISIONS as i32)..=(DIVISIONS as i32) {
            let yy = yc - k as f64 * 40.0;
            let stroke = if k == 0 { "#000" } else { "#d0d0d0" };
            let _ = writeln!(
                s,
                r##"<line x1="{x0}" y1="{yy}" x2="{x1}" y2="{yy}" stroke="{stroke}"/><text x="{:.1}" y="{:.1}" font-size="11" fill="#555" text-anchor="end">{:+} µm</text>"##,
                x0 - 4.0,
                yy + 4.0,
                k as f64 * scale
            );
        }
        for k in 0..=4 {
            let a = start + arc * k as f64 / 4.0;
            let xx = x0 + (x1 - x0) * k as f64 / 4.0;
            let _ = writeln!(
                s,
                r##"<line x1="{xx:.1}" y1="{:.1}" x2="{xx:.1}" y2="{:.1}" stroke="#d0d0d0"/><text x="{xx:.1}" y="{:.1}" font-size="11" text-anchor="middle">{:.0}°</text>"##,
                yc - half,
                yc + half,
                yc + half + 18.0,
                a.rem_euclid(360.0)
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" font-size="12" text-anchor="middle">angle θ from +{} towards +{}</text>"#,
            0.5 * (x0 + x1),
            yc + half + 38.0,
            self.axis_names[0],
            self.axis_names[1]
        );
        // The bands as lines: the measured one (green, dotted), the
        // tolerance (orange, dashed).
        let bands =
            [(self.band_um, "#2ca02c", "2 3", 0.9), (self.tolerance_um, "#e08a00", "7 4", 1.2)];
        for (band, colour, dash, w) in bands {
            for v in band.iter().flat_map(|&(lo, hi)| [lo, hi]) {
                let _ = writeln!(
                    s,
                    r#"<line x1="{x0}" y1="{yy:.1}" x2="{x1}" y2="{yy:.1}" stroke="{colour}" stroke-width="{w}" stroke-dasharray="{dash}"/>"#,
                    yy = y(v)
                );
            }
        }
        for t in &self.traces {
            // Break the line where the angle wraps within the arc.
            let mut d = String::new();
            let mut last: Option<f64> = None;
            for &(a, v) in &t.points {
                let xx = x(a);
                let cmd =
                    if last.is_none_or(|l| (xx - l).abs() > 0.5 * (x1 - x0)) { 'M' } else { 'L' };
                let _ = write!(d, "{cmd}{xx:.2},{:.2} ", y(v));
                last = Some(xx);
            }
            let dash = if t.dashed { r#" stroke-dasharray="5 3""# } else { "" };
            let _ = writeln!(
                s,
                r#"<path fill="none" stroke="{}" stroke-width="{}"{dash} d="{}"><title>{}</title></path>"#,
                t.colour,
                t.width,
                d.trim_end(),
                xml(&t.label)
            );
        }
        s.push_str(&self.info_box(scale));
        s.push_str("</svg>\n");
        s
    }

    fn info_box(&self, scale: f64) -> String {
        let (x, y0) = (820.0, 100.0);
        let legend: Vec<&Trace> = self.traces.iter().collect();
        let lines = self.info.len() + legend.len() + 2;
        let mut s = format!(
            r##"<rect x="{:.1}" y="{:.1}" width="275" height="{:.1}" fill="#f7f7f7" stroke="#bbb"/>"##,
            x - 10.0,
            y0 - 22.0,
            lines as f64 * 19.0 + 16.0
        );
        let _ = write!(
            s,
            r#"<text x="{x}" y="{y0}" font-size="13" font-weight="bold">Scale {scale} µm/div</text>"#
        );
        let mut y = y0 + 22.0;
        for t in legend {
            let dash = if t.dashed { r#" stroke-dasharray="5 3""# } else { "" };
            let _ = write!(
                s,
                r#"<line x1="{x}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{}" stroke-width="{}"{dash}/><text x="{:.1}" y="{y:.1}" font-size="12">{}</text>"#,
                y - 4.0,
                x + 26.0,
                y - 4.0,
                t.colour,
                t.width.max(2.0),
                x + 32.0,
                xml(&t.label)
            );
            y += 19.0;
        }
        y += 4.0;
        for l in &self.info {
            let _ = write!(s, r#"<text x="{x}" y="{y:.1}" font-size="12">{}</text>"#, xml(l));
            y += 19.0;
        }
        s.push('\n');
        s
    }
}

fn header(title: &str, subtitle: &str) -> String {
    format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="DejaVu Sans, Arial, sans-serif">
<rect width="100%" height="100%" fill="white"/>
<text x="24" y="32" font-size="18" font-weight="bold">{}</text>
<text x="24" y="54" font-size="13" fill="#333">{}</text>
"##,
        xml(title),
        xml(subtitle)
    )
}

/// Text as SVG character data.
pub(crate) fn xml(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Checks a plot's name before any work is spent on it: `.svg`, `.png` or
/// `-` (SVG on standard output), and a place it may be written.
pub(crate) fn check_plot_output(
    path: &Path,
    overwrite: crate::files::Overwrite,
) -> Result<(), crate::Failure> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if !crate::files::is_std(path) && !matches!(ext.as_deref(), Some("svg" | "png")) {
        return Err(crate::input(anyhow::anyhow!(
            "{}: plots are written as .svg or .png (or - for SVG on standard output)",
            path.display()
        )));
    }
    crate::files::check_output(path, overwrite)
}

/// Writes an SVG as `.svg` (or to standard output for `-`), or renders it
/// to `.png`.
pub(crate) fn write_plot(
    path: &Path,
    svg: &str,
    overwrite: crate::files::Overwrite,
) -> Result<(), crate::Failure> {
    check_plot_output(path, overwrite)?;
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if crate::files::is_std(path) {
        return crate::files::write_new(path, svg, overwrite);
    }
    match ext.as_deref() {
        Some("svg") => crate::files::write_new(path, svg, overwrite),
        Some("png") => {
            let png = render_png(svg).map_err(crate::Failure::Analysis)?;
            crate::files::write_new_bytes(path, &png, overwrite)
        }
        _ => Err(crate::input(anyhow::anyhow!(
            "{}: plots are written as .svg or .png",
            path.display()
        ))),
    }
}

/// Renders SVG to PNG with resvg, at its own size.
pub(crate) fn render_png(svg: &str) -> anyhow::Result<Vec<u8>> {
    let pixmap = render(svg)?;
    pixmap.encode_png().context("encoding the PNG")
}

/// Renders SVG to pixels.
pub(crate) fn render(svg: &str) -> anyhow::Result<resvg::tiny_skia::Pixmap> {
    let mut opt = resvg::usvg::Options::default();
    opt.fontdb_mut().load_system_fonts();
    let tree = resvg::usvg::Tree::from_str(svg, &opt).context("the plot is not valid SVG")?;
    let size = tree.size().to_int_size();
    let mut pixmap =
        resvg::tiny_skia::Pixmap::new(size.width(), size.height()).context("plot size")?;
    resvg::render(&tree, resvg::tiny_skia::Transform::default(), &mut pixmap.as_mut());
    Ok(pixmap)
}

#[cfg(test)]
mod tests {
    use ballbar_data::Direction;
    use ballbar_fit::ModelTrace;

    use super::*;
    use crate::plot_data::{MAX_TRACE_POINTS, decimated};

    #[test]
    fn arcs_meet_where_one_holds_the_others_start() {
        // An arrow from −16° to +8° passes the zone 358°–10°; one from 30°
        // to 60° does not; either way round, and across 0°.
        assert!(spans(-16.0, 8.0, -2.0, 10.0));
        assert!(spans(8.0, -16.0, 358.0, 370.0));
        assert!(!spans(30.0, 60.0, -2.0, 10.0));
        assert!(spans(200.0, 172.0, 178.0, 190.0));
        assert!(!spans(200.0, 230.0, 178.0, 190.0));
        assert!(spans(5.0, 6.0, -2.0, 10.0));
    }

    #[test]
    fn decimation_keeps_every_extreme_and_short_traces_whole() {
        let angle: Vec<f64> = (0..1_000_000).map(|i| i as f64 * 3.6e-4).collect();
        let mut value: Vec<f64> = angle.iter().map(|a| (a * 0.1).sin()).collect();
        value[123_457] = 50.0;
        value[876_543] = -70.0;
        let d = decimated(&angle, &value);
        assert!(d.len() <= MAX_TRACE_POINTS, "{}", d.len());
        assert!(d.contains(&(angle[123_457], 50.0)) && d.contains(&(angle[876_543], -70.0)));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "in order");
        let short = decimated(&angle[..10], &value[..10]);
        assert_eq!(short.len(), 10);
    }

    fn colour_near(p: &resvg::tiny_skia::Pixmap, x: f64, y: f64, hex: &str) -> bool {
        let want = u32::from_str_radix(&hex[1..], 16).unwrap();
        let (r, g, b) = ((want >> 16) as u8, (want >> 8) as u8, want as u8);
        for dx in -2i32..=2 {
            for dy in -2i32..=2 {
                let (px, py) = (x as i32 + dx, y as i32 + dy);
                if let Some(c) = p.pixel(px as u32, py as u32) {
                    let close = |a: u8, b: u8| (a as i32 - b as i32).abs() < 40;
                    if close(c.red(), r) && close(c.green(), g) && close(c.blue(), b) {
                        return true;
                    }
                }
            }
        }
        false
    }

    fn plot(view: View) -> Plot {
        // A CCW trace with a 6 µm bump at 30° and a CW trace at −4 µm.
        let ccw: Vec<(f64, f64)> = (0..720)
            .map(|k| k as f64 * 0.5)
            .map(|a| (a, 6.0 * (-((a - 30.0) / 8.0).powi(2)).exp()))
            .collect();
        let cw: Vec<(f64, f64)> = (0..720).map(|k| (360.0 - k as f64 * 0.5, -4.0)).collect();
        Plot {
            title: "t".into(),
            subtitle: "s".into(),
            axis_names: ["X".into(), "Y".into()],
            view,
            start_angle_deg: 0.0,
            arc_deg: 360.0,
            scale_um_per_div: None,
            traces: vec![
                Trace {
                    label: "CCW".into(),
                    colour: CCW_COLOUR,
                    dashed: false,
                    width: 2.0,
                    points: ccw,
                },
                Trace {
                    label: "CW".into(),
                    colour: CW_COLOUR,
                    dashed: false,
                    width: 2.0,
                    points: cw,
                },
            ],
            info: vec!["Circular deviation CCW: 6.0 µm".into()],
            band_um: None,
            tolerance_um: None,
        }
    }

    #[test]
    fn a_circle_offset_from_the_pivot_is_drawn_flat_about_itself() {
        let about = About { centre_a_um: 48.8, centre_b_um: 28.4, radius_um: -5.7 };
        let angle_deg: Vec<f64> = (0..360).map(f64::from).collect();
        let off: Vec<f64> = angle_deg
            .iter()
            .map(|t| {
                let (s, c) = t.to_radians().sin_cos();
                let bump = if (*t - 90.0).abs() < 0.5 { 3.0 } else { 0.0 };
                -5.7 + 48.8 * c + 28.4 * s + bump
            })
            .collect();
        let tr = ModelTrace {
            direction: Direction::Ccw,
            angle_deg: angle_deg.clone(),
            model_um: off.clone(),
            measured_um: off,
        };
        let (lo, hi) = band(std::slice::from_ref(&tr), about).unwrap();
        assert!(lo.abs() < 1e-9 && (hi - 3.0).abs() < 1e-9, "{lo} {hi}");
        let drawn = traces(&[tr], true, [CCW_COLOUR, CW_COLOUR], "", Some(about));
        let flat = |p: &(f64, f64)| p.1.abs() < 1e-9 || (p.0 - 90.0).abs() < 0.5;
        assert!(drawn.iter().all(|t| t.points.iter().all(flat)));
    }

    #[test]
    fn scales_are_round_and_hold_the_data() {
        assert!((auto_scale(6.0) - 2.0).abs() < 1e-12);
        assert!((auto_scale(250.0) - 100.0).abs() < 1e-12);
        assert!((auto_scale(0.9) - 0.5).abs() < 1e-12);
        for m in [0.3, 1.0, 7.7, 42.0, 999.0] {
            assert!(m <= auto_scale(m) * (DIVISIONS as f64 - 1.0) + 1e-9, "{m}");
        }
    }

    #[test]
    fn the_polar_plot_renders_the_traces_where_the_data_put_them() {
        for view in [View::PlusAPlusB, View::PlusBPlusA] {
            let p = plot(view);
            let g = p.polar();
            let px = render(&p.polar_svg()).unwrap();
            // The bump's top at 30°, +6 µm; the CW trace at 200°, −4 µm.
            let (x, y) = g.xy(30.0, 6.0);
            assert!(colour_near(&px, x, y, CCW_COLOUR), "{view:?}: CCW not at ({x}, {y})");
            let (x, y) = g.xy(200.0, -4.0);
            assert!(colour_near(&px, x, y, CW_COLOUR), "{view:?}: CW not at ({x}, {y})");
            // Not where the data are not: the nominal circle at 200° is
            // 4 µm = 2 divisions away from the CW trace.
            let (x, y) = g.xy(200.0, 2.0);
            assert!(!colour_near(&px, x, y, CW_COLOUR));
        }
        // +A+B puts 0° to the right; +B+A puts it at the top.
        let g = plot(View::PlusAPlusB).polar();
        assert!(g.xy(0.0, 0.0).0 > g.cx + 100.0);
        let g = plot(View::PlusBPlusA).polar();
        assert!(g.xy(0.0, 0.0).1 < g.cy - 100.0);
    }

    #[test]
    fn the_linear_plot_renders_and_is_not_blank() {
        let px = render(&plot(View::PlusAPlusB).linear_svg()).unwrap();
        let coloured = px.pixels().iter().filter(|c| c.red() != c.blue()).count();
        assert!(coloured > 1000, "{coloured} coloured pixels");
    }
}
