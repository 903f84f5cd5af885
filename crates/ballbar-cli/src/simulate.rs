//! `ballbar simulate`: run a named scenario of the simulator.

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

pub(crate) fn run(
    name: &str,
    seed: Option<u64>,
    output: &Path,
    to: Option<ballbar_data::Format>,
    overwrite: Overwrite,
) -> Result<(), Failure> {
    let format = format_of(output, to)?;
    check_output(output, overwrite)?;
    let s = ballbar_sim::scenario(name).map_err(input)?;
    let mut cfg = s.test.clone();
    if let Some(seed) = seed {
        cfg.seed = seed;
    }
    let mut t = ballbar_sim::simulate(&s.machine, &cfg).map_err(|e| Failure::Analysis(e.into()))?;
    t.machine = format!("ballbar-sim scenario {name}");
    t.comment = s.description.to_string();
    let text = format.write_string(&t).map_err(input)?;
    write_new(output, &text, overwrite)
}
