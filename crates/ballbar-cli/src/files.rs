//! Writing output files: never over an existing file unless asked.

use std::path::Path;

use anyhow::{Context, bail};

use crate::{Failure, input};

/// Whether an existing file may be replaced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Overwrite {
    /// Refuse (the default).
    Refuse,
    /// Replace (`--force`).
    Allow,
}

/// Writes `text` to `path`, refusing to replace a file unless allowed.
pub(crate) fn write_new(path: &Path, text: &str, overwrite: Overwrite) -> Result<(), Failure> {
    write_new_bytes(path, text.as_bytes(), overwrite)
}

/// Writes `bytes` to `path`, refusing to replace a file unless allowed.
pub(crate) fn write_new_bytes(
    path: &Path,
    bytes: &[u8],
    overwrite: Overwrite,
) -> Result<(), Failure> {
    let write = || -> anyhow::Result<()> {
        if overwrite == Overwrite::Refuse && path.exists() {
            bail!("{}: the file exists (give --force to replace it)", path.display());
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
        }
        std::fs::write(path, bytes).with_context(|| format!("{}: cannot write", path.display()))
    };
    write().map_err(input)
}

/// The data format named by an output file's extension.
pub(crate) fn format_of(path: &Path) -> Result<ballbar_data::Format, Failure> {
    ballbar_data::Format::from_extension(path).ok_or_else(|| {
        input(anyhow::anyhow!(
            "{}: unknown output format (use .b5r, .csv or .json)",
            path.display()
        ))
    })
}
