//! `ballbar plot FILE -o OUT.svg|OUT.png`: the polar (or linear) plot.

use std::path::Path;

use crate::analyse::{analyse_file, plot_of, tolerances};
use crate::files::remember_input;
use crate::plot::{check_plot_output, write_plot};
use crate::{AnalysisOpts, Failure, PlotKind, input, overwrite};

pub(crate) fn run(
    file: &Path,
    output: &Path,
    kind: PlotKind,
    model: bool,
    scale: Option<f64>,
    opts: &AnalysisOpts,
) -> Result<(), Failure> {
    if let Some(s) = scale.filter(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(input(anyhow::anyhow!("--scale {s} is not a positive µm per division")));
    }
    remember_input(file);
    let tol = tolerances(opts.tolerances.as_deref())?;
    check_plot_output(output, overwrite(opts.force))?;
    let a = analyse_file(file, &opts.csv, &tol)?;
    let p = plot_of(&a, model, scale);
    let svg = match kind {
        PlotKind::Polar => p.polar_svg(),
        PlotKind::Linear => p.linear_svg(),
    };
    write_plot(output, &svg, overwrite(opts.force))
}
