//! Reading inputs and writing outputs so that nothing a user gave is lost.
//!
//! Inputs are regular files, or `-` for standard input, read within the
//! input limit (`--max-input-mib`); each one read is remembered by its
//! identity (device and inode), so that an output that is the same file as
//! an input, under any name (`./v.b5r`, a symlink, a hard link), is refused
//! even with `--force`. Every output is written to a temporary file beside
//! it and renamed into place: a reader never sees a torn file, and without
//! `--force` the rename is exclusive, so of two writers only one succeeds.
//! `-` as an output is standard output. A missing folder is an error.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use anyhow::anyhow;
use ballbar_data::{ReadLimits, Test};

use crate::{CsvArgs, Failure, input};

/// Whether an existing file may be replaced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Overwrite {
    /// Refuse (the default).
    Refuse,
    /// Replace (`--force`).
    Allow,
}

static LIMITS: OnceLock<ReadLimits> = OnceLock::new();

/// Sets the input limit once, from `--max-input-mib`.
pub(crate) fn set_input_limit_mib(mib: u64) {
    let _ = LIMITS.set(ReadLimits { max_bytes: mib.saturating_mul(1 << 20) });
}

fn limits() -> ReadLimits {
    LIMITS.get().copied().unwrap_or_default()
}

/// True for `-`, standard input or output.
pub(crate) fn is_std(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// What makes two names one file.
#[derive(Clone, Debug, PartialEq, Eq)]
enum FileId {
    #[cfg(unix)]
    Inode { dev: u64, ino: u64 },
    #[cfg(not(unix))]
    Path(PathBuf),
}

#[cfg(unix)]
fn id_of(meta: &std::fs::Metadata, _path: &Path) -> Option<FileId> {
    use std::os::unix::fs::MetadataExt;
    Some(FileId::Inode { dev: meta.dev(), ino: meta.ino() })
}

#[cfg(not(unix))]
fn id_of(_meta: &std::fs::Metadata, path: &Path) -> Option<FileId> {
    std::fs::canonicalize(path).ok().map(FileId::Path)
}

/// The identity of the file a name leads to (symlinks followed), if any.
fn identity(path: &Path) -> Option<FileId> {
    let meta = std::fs::metadata(path).ok()?;
    id_of(&meta, path)
}

/// Every input named so far, with its identity.
static INPUTS: Mutex<Vec<(FileId, PathBuf)>> = Mutex::new(Vec::new());

/// Remembers an input, so that no output may replace it.
pub(crate) fn remember_input(path: &Path) {
    let id = if is_std(path) { stdin_identity() } else { identity(path) };
    if let (Some(id), Ok(mut inputs)) = (id, INPUTS.lock()) {
        inputs.push((id, path.to_path_buf()));
    }
}

#[cfg(unix)]
fn stdin_identity() -> Option<FileId> {
    use std::os::fd::AsFd;
    let fd = std::io::stdin().as_fd().try_clone_to_owned().ok()?;
    let meta = std::fs::File::from(fd).metadata().ok()?;
    // A pipe or terminal cannot be an output file; only a redirected file matters.
    if meta.is_file() { id_of(&meta, Path::new("-")) } else { None }
}

#[cfg(not(unix))]
fn stdin_identity() -> Option<FileId> {
    None
}

/// Refuses an output that is one of the inputs, under whatever name.
pub(crate) fn refuse_input(output: &Path) -> Result<(), Failure> {
    if is_std(output) {
        return Ok(());
    }
    let Some(id) = identity(output) else { return Ok(()) };
    let inputs = INPUTS.lock().map_err(|_| input(anyhow!("the input list is poisoned")))?;
    match inputs.iter().find(|(i, _)| *i == id) {
        Some((_, p)) => Err(input(anyhow!(
            "{}: the output is the input {} (not replaced, even with --force)",
            output.display(),
            p.display()
        ))),
        None => Ok(()),
    }
}

/// Reads an input within the limit: a regular file, or standard input for `-`.
pub(crate) fn read_input(path: &Path) -> Result<Vec<u8>, Failure> {
    remember_input(path);
    let limits = limits();
    let hint = |e: ballbar_data::Error| {
        let raise = matches!(e.kind(), ballbar_data::ErrorKind::TooLarge { .. });
        let e = anyhow!("{e}");
        input(if raise { e.context("--max-input-mib raises the limit") } else { e })
    };
    if is_std(path) {
        let stdin = std::io::stdin().lock();
        return ballbar_data::read_bounded(stdin, limits)
            .map_err(|e| hint(e.with_path("standard input")));
    }
    ballbar_data::read_file_bounded(path, limits).map_err(hint)
}

/// The first `n` bytes of a regular file (all of it where it is shorter),
/// for a look at its head before [`read_input`] reads it whole.
pub(crate) fn read_head(path: &Path, n: usize) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    // Not a pipe or a device, whose read could wait for ever.
    if !std::fs::metadata(path)?.is_file() {
        return Err(std::io::Error::other("not a regular file"));
    }
    let mut head = Vec::with_capacity(n);
    std::fs::File::open(path)?.take(n as u64).read_to_end(&mut head)?;
    Ok(head)
}

/// Reads a text input (tolerances, drive files): UTF-8, within the limit.
pub(crate) fn read_text(path: &Path) -> Result<String, Failure> {
    String::from_utf8(read_input(path)?)
        .map_err(|_| input(anyhow!("{}: the file is not UTF-8 text", path.display())))
}

/// Reads a test file of any supported format (`-`: standard input, told
/// apart by its content).
pub(crate) fn read_test(path: &Path, csv: &CsvArgs) -> Result<Test, Failure> {
    let bytes = read_input(path)?;
    let name = if is_std(path) { Path::new("standard input") } else { path };
    ballbar_data::read_slice(name, &bytes, &csv.options())
        .map_err(|e| input(e.with_path(name.to_path_buf())))
}

/// Writes `text` to `path` (see [`write_new_bytes`]).
pub(crate) fn write_new(path: &Path, text: &str, overwrite: Overwrite) -> Result<(), Failure> {
    write_new_bytes(path, text.as_bytes(), overwrite)
}

/// Writes `bytes` to `path`, or to standard output for `-`: never over an
/// input, over an existing file only when allowed, and atomically.
pub(crate) fn write_new_bytes(
    path: &Path,
    bytes: &[u8],
    overwrite: Overwrite,
) -> Result<(), Failure> {
    if is_std(path) {
        let mut out = std::io::stdout().lock();
        out.write_all(bytes)?;
        return out.flush().map_err(Failure::from);
    }
    let mut file = NewFile::create(path, overwrite)?;
    file.write_all(bytes).map_err(|e| input(anyhow!("{}: cannot write: {e}", path.display())))?;
    file.commit()
}

/// An output file being written: a temporary file beside its name, renamed
/// into place by [`NewFile::commit`] (and removed if never committed).
pub(crate) struct NewFile {
    tmp: tempfile::NamedTempFile,
    path: PathBuf,
    overwrite: Overwrite,
}

impl NewFile {
    /// Starts an output after the checks of [`check_output`].
    pub(crate) fn create(path: &Path, overwrite: Overwrite) -> Result<NewFile, Failure> {
        check_output(path, overwrite)?;
        let tmp = temporary_in(parent(path), path)?;
        Ok(NewFile { tmp, path: path.to_path_buf(), overwrite })
    }

    /// Puts the file in place: over an existing one only when allowed, and
    /// never over an input (checked again: an input may have appeared).
    pub(crate) fn commit(self) -> Result<(), Failure> {
        let path = self.path;
        refuse_input(&path)?;
        self.tmp
            .as_file()
            .sync_all()
            .map_err(|e| input(anyhow!("{}: cannot write: {e}", path.display())))?;
        let done = match self.overwrite {
            Overwrite::Allow => self.tmp.persist(&path).map(drop),
            Overwrite::Refuse => self.tmp.persist_noclobber(&path).map(drop),
        };
        done.map_err(|e| {
            if e.error.kind() == std::io::ErrorKind::AlreadyExists {
                exists(&path)
            } else {
                input(anyhow!("{}: cannot write: {}", path.display(), e.error))
            }
        })
    }
}

impl Write for NewFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.tmp.as_file_mut().write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.tmp.as_file_mut().flush()
    }
}

fn exists(path: &Path) -> Failure {
    input(anyhow!("{}: the file exists (give --force to replace it)", path.display()))
}

/// The folder an output goes in (`.` for a bare name).
fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// The checks an output passes before any work is spent on it: not an
/// input, not an existing file without `--force`, its folder exists.
pub(crate) fn check_output(path: &Path, overwrite: Overwrite) -> Result<(), Failure> {
    if is_std(path) {
        return Ok(());
    }
    refuse_input(path)?;
    // A rename over a device or a folder would replace it (as root, even
    // /dev/null): outputs are regular files.
    if let Ok(meta) = std::fs::metadata(path)
        && !meta.is_file()
    {
        return Err(input(anyhow!(
            "{}: not a regular file; outputs are written to regular files, or - for standard output",
            path.display()
        )));
    }
    if overwrite == Overwrite::Refuse && std::fs::symlink_metadata(path).is_ok() {
        return Err(exists(path));
    }
    let dir = parent(path);
    if !dir.is_dir() {
        return Err(input(anyhow!(
            "{}: the folder {} does not exist",
            path.display(),
            dir.display()
        )));
    }
    Ok(())
}

/// A temporary file beside the output, readable as a new file would be.
fn temporary_in(dir: &Path, path: &Path) -> Result<tempfile::NamedTempFile, Failure> {
    let mut b = tempfile::Builder::new();
    b.prefix(".ballbar-").suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // The creation mode is masked by the umask, as for any new file.
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir).map_err(|e| input(anyhow!("{}: cannot write: {e}", path.display())))
}

/// The data format of an output: its extension's, which an explicit
/// `--to` must agree with; `-` and names without a known extension take
/// `--to`.
pub(crate) fn format_of(
    path: &Path,
    to: Option<ballbar_data::Format>,
) -> Result<ballbar_data::Format, Failure> {
    let named = if is_std(path) { None } else { ballbar_data::Format::from_extension(path) };
    match (named, to) {
        (Some(n), Some(t)) if n != t => Err(input(anyhow!(
            "{}: the extension says {} but --to says {}",
            path.display(),
            format_name(n),
            format_name(t)
        ))),
        (Some(n), _) => Ok(n),
        (None, Some(t)) => Ok(t),
        (None, None) => Err(input(anyhow!(
            "{}: unknown output format (use .b5r, .csv or .json, or give --to)",
            path.display()
        ))),
    }
}

fn format_name(f: ballbar_data::Format) -> &'static str {
    match f {
        ballbar_data::Format::B5r => "b5r",
        ballbar_data::Format::Csv => "csv",
        ballbar_data::Format::Json => "json",
    }
}

/// Creates a new folder, exclusively: of two runs only one gets it.
pub(crate) fn create_new_dir(dir: &Path) -> std::io::Result<()> {
    std::fs::create_dir(dir)
}
