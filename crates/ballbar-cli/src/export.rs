//! `ballbar export`: format conversion.

use std::path::Path;

use crate::files::{Overwrite, write_new};
use crate::{CsvArgs, Failure, input, read_test};

pub(crate) fn run(
    file: &Path,
    to: ballbar_data::Format,
    output: &Path,
    overwrite: Overwrite,
    csv: &CsvArgs,
) -> Result<(), Failure> {
    let t = read_test(file, csv)?;
    let text =
        to.write_string(&t).map_err(|e| input(anyhow::anyhow!("{}: {e}", file.display())))?;
    write_new(output, &text, overwrite)
}
