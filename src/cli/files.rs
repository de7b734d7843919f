//! Output paths: checked before any work, written all or none.
//!
//! Every output of a command is planned first ([`Outputs::plan`]): its folder must exist
//! and be writable, it must not be a folder or a dangling link, and no two outputs may
//! name the same file. A regular file (or a new one) is written to a temporary beside it
//! and renamed; a symbolic link is followed and its target replaced (the link stays); a
//! special file (`/dev/null`, a terminal, a pipe such as `/dev/stdout`) is opened at once
//! and written into, never replaced. [`Outputs::commit`] puts the whole set in place.

use std::fs;
use std::path::{Path, PathBuf};

use super::CliError;
use crate::io::atomic::{Sink, Staged, commit};
use crate::plot::{self, Format};

/// The longest file name (bytes) of common file systems.
const NAME_MAX: usize = 255;

/// What identifies a file: its device and inode when it exists, else its canonical path.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Identity {
    Inode(u64, u64),
    Path(PathBuf),
}

/// One planned output.
#[derive(Debug)]
struct Plan {
    flag: String,
    path: PathBuf,
    identity: Identity,
    sink: Option<Sink>,
}

/// The outputs of one command.
#[derive(Debug, Default)]
pub struct Outputs {
    plans: Vec<Plan>,
    staged: Vec<Staged>,
}

fn usage(flag: &str, path: &Path, why: impl std::fmt::Display) -> CliError {
    CliError::usage(format!("{flag} {}: {why}", path.display()))
}

/// Opens a special file for writing without blocking (a FIFO without a reader is an
/// error, not a hang), then makes it blocking again for the writes.
fn open_special(flag: &str, path: &Path) -> Result<fs::File, CliError> {
    use std::os::unix::fs::OpenOptionsExt;
    use std::os::unix::io::AsRawFd;
    let file = fs::OpenOptions::new()
        .write(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| match e.raw_os_error() {
            Some(libc::ENXIO) => usage(flag, path, "a pipe that no process reads"),
            _ => usage(flag, path, format!("cannot open it for writing: {e}")),
        })?;
    // SAFETY: fcntl on a descriptor this function owns, with integer arguments.
    unsafe {
        let fd = file.as_raw_fd();
        let flags = libc::fcntl(fd, libc::F_GETFL);
        if flags >= 0 {
            libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK);
        }
    }
    Ok(file)
}

/// Can a file be created in `dir`?
fn probe(flag: &str, path: &Path, dir: &Path) -> Result<(), CliError> {
    let probe = dir.join(format!(".regionmap-probe-{}", std::process::id()));
    match fs::File::create(&probe) {
        Ok(_) => {
            let _ = fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(usage(
            flag,
            path,
            format!("cannot write in {}: {e}", dir.display()),
        )),
    }
}

/// Checks one output path and decides how it is written.
fn plan_one(flag: &str, path: &Path) -> Result<Plan, CliError> {
    use std::os::unix::fs::MetadataExt;
    if path.as_os_str().is_empty() {
        return Err(CliError::usage(format!("{flag}: an empty path")));
    }
    if path.file_name().is_some_and(|n| n.len() > NAME_MAX) {
        return Err(usage(flag, path, "the file name is longer than 255 bytes"));
    }
    let link = fs::symlink_metadata(path).ok();
    let meta = fs::metadata(path);
    let (identity, sink) = match (&link, &meta) {
        (Some(l), Err(_)) if l.file_type().is_symlink() => {
            return Err(usage(flag, path, "a symbolic link to nothing"));
        }
        (_, Ok(m)) if m.is_dir() => return Err(usage(flag, path, "is a folder, not a file")),
        (_, Ok(m)) if !m.is_file() => (
            Identity::Inode(m.dev(), m.ino()),
            Sink::Through(open_special(flag, path)?),
        ),
        (_, Ok(m)) => {
            // A regular file, perhaps behind links: replace the file, keep the links.
            let real = fs::canonicalize(path).map_err(|e| usage(flag, path, e))?;
            let dir = real.parent().unwrap_or(Path::new("/")).to_owned();
            probe(flag, path, &dir)?;
            (Identity::Inode(m.dev(), m.ino()), Sink::Replace(real))
        }
        (_, Err(_)) => {
            let dir = match path.parent() {
                Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
                _ => PathBuf::from("."),
            };
            if !dir.is_dir() {
                return Err(usage(
                    flag,
                    path,
                    format!("the folder {} does not exist", dir.display()),
                ));
            }
            probe(flag, path, &dir)?;
            let canon = fs::canonicalize(&dir).map_err(|e| usage(flag, path, e))?;
            let name = path
                .file_name()
                .ok_or_else(|| usage(flag, path, "names no file"))?;
            (
                Identity::Path(canon.join(name)),
                Sink::Replace(path.to_owned()),
            )
        }
    };
    Ok(Plan {
        flag: flag.to_owned(),
        path: path.to_owned(),
        identity,
        sink: Some(sink),
    })
}

impl Outputs {
    /// No outputs yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Plans the output `path` of `flag` (checked now, before any work).
    pub fn plan(&mut self, flag: &str, path: &Path) -> Result<(), CliError> {
        let p = plan_one(flag, path)?;
        if let Some(other) = self.plans.iter().find(|o| o.identity == p.identity) {
            return Err(CliError::usage(format!(
                "{flag} {} and {} {} name the same file: each output needs its own",
                path.display(),
                other.flag,
                other.path.display()
            )));
        }
        self.plans.push(p);
        Ok(())
    }

    /// Plans a figure output, checking its extension (`.gif` only where `gif`).
    pub fn plan_figure(&mut self, flag: &str, path: &Path, gif: bool) -> Result<Format, CliError> {
        let format =
            Format::from_path(path, gif).map_err(|e| CliError::usage(format!("{flag} {e}")))?;
        self.plan(flag, path)?;
        Ok(format)
    }

    /// Stages the content of `flag`'s output (written to its temporary now).
    pub fn stage(
        &mut self,
        flag: &str,
        fill: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
    ) -> Result<(), CliError> {
        let plan = self
            .plans
            .iter_mut()
            .find(|p| p.flag == flag)
            .expect("an output is planned before it is staged");
        let sink = plan.sink.take().expect("staged once");
        let staged = Staged::new(sink, fill).map_err(|e| {
            CliError::usage(format!("{flag} {}: cannot write: {e}", plan.path.display()))
        })?;
        self.staged.push(staged);
        Ok(())
    }

    /// Stages bytes.
    pub fn stage_bytes(&mut self, flag: &str, bytes: &[u8]) -> Result<(), CliError> {
        self.stage(flag, |w| w.write_all(bytes))
    }

    /// Puts every staged output in place, all or none; returns their paths.
    pub fn commit(self) -> Result<Vec<PathBuf>, CliError> {
        let paths: Vec<PathBuf> = self.plans.iter().map(|p| p.path.clone()).collect();
        commit(self.staged).map_err(|e| {
            CliError::usage(format!(
                "cannot put the outputs in place ({}): {e}",
                paths
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        Ok(paths)
    }
}

/// A drawing failure.
pub fn render_error(e: plot::PlotError) -> CliError {
    CliError::failed(e.to_string())
}

/// `FIG.svg` → `FIG.csv` and `FIG-boundary.csv`.
pub fn beside(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    out.with_file_name(format!("{stem}{suffix}"))
}

/// Installs the SIGINT/SIGTERM handling of the binary: the temporaries of unfinished
/// outputs are removed and the process exits with 128 + the signal's number.
pub fn install_signal_cleanup() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            crate::io::atomic::abandon_pending();
            std::process::exit(128 + sig);
        }
    });
}
