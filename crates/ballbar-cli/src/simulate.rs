//! `ballbar simulate`: run a named scenario of the simulator, with its own
//! test or the test a part program runs (`--program`).

use std::io::Write;
use std::path::Path;

use crate::files::{Overwrite, check_output, format_of, write_new};
use crate::{Failure, input};

pub(crate) fn list(out: &mut impl Write) -> Result<(), Failure> {
    for s in ballbar_sim::scenarios() {
        writeln!(out, "{:<28} {}", s.name, s.description)?;
    }
    Ok(())
}

/// A part program to run instead of the scenario's test, with the
/// overshoot the ballbar software is set to.
pub(crate) struct FromProgram<'a> {
    pub(crate) path: &'a Path,
    pub(crate) dialect: ballbar_sim::program::Dialect,
    pub(crate) overshoot_deg: f64,
}

/// A drive file for the scenario's servo axes, and the axis it is for.
pub(crate) struct Drive<'a> {
    pub(crate) path: &'a Path,
    pub(crate) axis: Option<&'a str>,
}

/// The scenario's machine with `drive`'s axis (or both) driven by the
/// drive file: its motor, controller and friction.
fn driven(
    mut s: ballbar_sim::Scenario,
    drive: &Drive<'_>,
) -> Result<ballbar_sim::Scenario, Failure> {
    crate::files::remember_input(drive.path);
    let opts = crate::tune::options(Some(drive.path))?;
    let axis = ballbar_sim::ServoAxis {
        controller: opts
            .current
            .unwrap_or_else(|| ballbar_sim::Controller::paper_uncompensated(&opts.params)),
        params: opts.params,
        friction: opts.friction,
        load_force_n: 0.0,
    };
    let (a, b) = s.test.plane.machine_axes();
    let names = [a.as_str(), b.as_str()];
    let which = match drive.axis {
        None => [true, true],
        Some(n) if n.eq_ignore_ascii_case(names[0]) => [true, false],
        Some(n) if n.eq_ignore_ascii_case(names[1]) => [false, true],
        Some(n) => {
            return Err(input(anyhow::anyhow!(
                "--drive-axis {}: the scenario's test is in {} with axes {} and {}",
                crate::text::printable(n),
                s.test.plane.as_str(),
                names[0],
                names[1]
            )));
        }
    };
    for (on, d) in which.into_iter().zip([&mut s.machine.a, &mut s.machine.b]) {
        if on {
            *d = ballbar_sim::AxisDrive::Servo(axis.clone());
        }
    }
    s.machine.validate().map_err(|e| input(anyhow::anyhow!("{}: {e}", drive.path.display())))?;
    Ok(s)
}

#[allow(clippy::too_many_arguments)] // the subcommand's flags, one each
pub(crate) fn run(
    name: &str,
    seed: Option<u64>,
    program: Option<FromProgram<'_>>,
    drive: Option<Drive<'_>>,
    output: &Path,
    to: Option<ballbar_data::Format>,
    overwrite: Overwrite,
) -> Result<(), Failure> {
    let format = format_of(output, to)?;
    check_output(output, overwrite)?;
    let mut s = ballbar_sim::scenario(name).map_err(input)?;
    if let Some(d) = &drive {
        s = driven(s, d)?;
    }
    let mut cfg = match &program {
        None => s.test.clone(),
        Some(p) => crate::program::read_path(p.path, p.dialect)?
            .circular_test(p.overshoot_deg, &s.test)
            .map_err(|e| input(anyhow::anyhow!("{}: {e}", p.path.display())))?,
    };
    if let Some(seed) = seed {
        cfg.seed = seed;
    }
    let mut t = ballbar_sim::simulate(&s.machine, &cfg).map_err(|e| Failure::Analysis(e.into()))?;
    // The volumetric scenarios are three planes of one machine, and say so.
    t.machine = if name.starts_with("volumetric-") {
        "ballbar-sim volumetric example machine".to_string()
    } else {
        format!("ballbar-sim scenario {name}")
    };
    t.comment = s.description.to_string();
    if let Some(p) = &program {
        t.comment = format!("{}; the test of {}", s.description, p.path.display());
    }
    if let Some(d) = &drive {
        t.comment = format!("{}; driven by {}", t.comment, d.path.display());
    }
    let text = format.write_string(&t).map_err(input)?;
    write_new(output, &text, overwrite)
}
