//! `ballbar export`: format conversion.

use std::path::Path;

use crate::files::{Overwrite, check_output, format_of, remember_input, write_new};
use crate::{CsvArgs, Failure, input, read_test};

pub(crate) fn run(
    file: &Path,
    to: Option<ballbar_data::Format>,
    output: &Path,
    overwrite: Overwrite,
    csv: &CsvArgs,
) -> Result<(), Failure> {
    let to = format_of(output, to)?;
    remember_input(file);
    check_output(output, overwrite)?;
    let t = read_test(file, csv)?;
    let text =
        to.write_string(&t).map_err(|e| input(anyhow::anyhow!("{}: {e}", file.display())))?;
    write_new(output, &text, overwrite)
}
