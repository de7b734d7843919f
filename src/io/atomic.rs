//! Outputs written all or none: each file goes to a short temporary name beside its final
//! name first, flushed; only when every file of a set is written are they renamed, under
//! one lock. Temporaries are registered while they exist, so that an interrupted process
//! can remove them ([`abandon_pending`], called by the binary on SIGINT/SIGTERM).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard};

/// Temporaries of this process not yet renamed.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
static COUNTER: AtomicUsize = AtomicUsize::new(0);

fn pending() -> MutexGuard<'static, Vec<PathBuf>> {
    PENDING.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes every registered temporary and keeps the lock for ever, so that no set is
/// renamed afterwards: for a signal handler that then exits. A set whose renames had
/// begun is completed first (they run under the same lock).
pub fn abandon_pending() {
    let mut guard = pending();
    for p in guard.drain(..) {
        let _ = fs::remove_file(p);
    }
    std::mem::forget(guard);
}

/// The folder of `path` (`.` for a bare name).
fn folder(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    }
}

/// A temporary file in a folder, `.regionmap-<pid>-<n>.tmp` (short: it fits NAME_MAX
/// whatever the final name), removed when dropped unless renamed by [`commit`].
#[derive(Debug)]
pub struct Temporary {
    path: PathBuf,
    file: Option<std::io::BufWriter<fs::File>>,
}

impl Temporary {
    /// Creates and registers a temporary in `dir`.
    pub fn create(dir: &Path) -> std::io::Result<Self> {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let path = dir.join(format!(".regionmap-{}-{n}.tmp", std::process::id()));
        let mut reg = pending();
        let file = fs::File::create(&path)?;
        reg.push(path.clone());
        Ok(Self {
            path,
            file: Some(std::io::BufWriter::new(file)),
        })
    }

    /// The temporary beside `final_path`.
    pub fn beside(final_path: &Path) -> std::io::Result<Self> {
        Self::create(&folder(final_path))
    }

    /// Its writer.
    pub fn writer(&mut self) -> &mut dyn Write {
        self.file.as_mut().expect("open until committed")
    }

    /// Flushes and syncs it.
    fn finish(&mut self) -> std::io::Result<()> {
        if let Some(f) = self.file.take() {
            let f = f.into_inner().map_err(|e| e.into_error())?;
            f.sync_all()?;
        }
        Ok(())
    }
}

impl Drop for Temporary {
    fn drop(&mut self) {
        let mut reg = pending();
        if let Some(i) = reg.iter().position(|p| *p == self.path) {
            reg.swap_remove(i);
            drop(self.file.take());
            let _ = fs::remove_file(&self.path);
        }
    }
}

/// Where one output goes at [`commit`].
#[derive(Debug)]
pub enum Sink {
    /// Renamed over this path (a regular file, or none yet).
    Replace(PathBuf),
    /// Written into this open special file (a device, a pipe): it is never replaced.
    Through(fs::File),
}

/// One output of a set, staged: its content and where it goes.
#[derive(Debug)]
pub enum Staged {
    /// A temporary to rename over its path.
    Renamed(Temporary, PathBuf),
    /// Bytes to write into a special file.
    Written(Vec<u8>, fs::File),
}

impl Staged {
    /// Stages the content `fill` writes, for `sink`.
    pub fn new(
        sink: Sink,
        fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> std::io::Result<Self> {
        match sink {
            Sink::Replace(path) => {
                let mut tmp = Temporary::beside(&path)?;
                fill(tmp.writer())?;
                tmp.finish()?;
                Ok(Staged::Renamed(tmp, path))
            }
            Sink::Through(file) => {
                let mut bytes = Vec::new();
                fill(&mut bytes)?;
                Ok(Staged::Written(bytes, file))
            }
        }
    }
}

/// Puts a staged set in place: writes the special files, then renames every temporary,
/// all under the lock that [`abandon_pending`] takes, so that a signal cannot stop the
/// set half-way.
pub fn commit(set: Vec<Staged>) -> std::io::Result<()> {
    let mut reg = pending();
    let mut result = Ok(());
    for s in &set {
        if let Staged::Written(bytes, file) = s {
            let mut f: &fs::File = file;
            if let Err(e) = f.write_all(bytes).and_then(|_| f.flush()) {
                result = Err(e);
                break;
            }
        }
    }
    if result.is_ok() {
        for s in &set {
            if let Staged::Renamed(tmp, path) = s {
                if let Err(e) = fs::rename(&tmp.path, path) {
                    result = Err(e);
                    break;
                }
                reg.retain(|p| *p != tmp.path);
            }
        }
    }
    drop(reg);
    // Dropping the set removes the temporaries that were not renamed.
    drop(set);
    result
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, flushed, then
/// renamed over `path`. An interrupted run leaves no partial file under `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// [`write_atomic`] for content produced by `fill` into a buffered writer.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    commit(vec![Staged::new(Sink::Replace(path.to_owned()), fill)?])
}

/// Writes a set of files all or none: each to a temporary first; only when all were
/// written are they renamed. On a failure before the renames no file of the set is
/// touched and the temporaries are removed.
pub fn write_set(files: &[(PathBuf, &[u8])]) -> std::io::Result<()> {
    let staged = files
        .iter()
        .map(|(path, bytes)| Staged::new(Sink::Replace(path.clone()), |w| w.write_all(bytes)))
        .collect::<std::io::Result<Vec<_>>>()?;
    commit(staged)
}

/// Removes the temporaries that an interrupted writer left in `dir` (names starting
/// with `.regionmap-` and ending in `.tmp`), except this process's own.
pub fn remove_temporaries(dir: &Path) -> std::io::Result<()> {
    let own = format!(".regionmap-{}-", std::process::id());
    for entry in fs::read_dir(dir)? {
        let entry = entry?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with(".regionmap-") && name.ends_with(".tmp") && !name.starts_with(&own) {
            fs::remove_file(entry.path())?;
        }
    }
    Ok(())
}

/// The most bytes [`read_small_text`] reads.
pub const MAX_INPUT_BYTES: u64 = 1 << 20;

/// Reads a small text input (a params or study file): only a regular file (checked before
/// it is opened, so that a FIFO or a device cannot block or flood the reader), at most
/// [`MAX_INPUT_BYTES`], UTF-8.
pub fn read_small_text(path: &Path) -> std::io::Result<String> {
    use std::io::{Error, ErrorKind, Read};
    let meta = fs::metadata(path)?;
    if !meta.is_file() {
        return Err(Error::new(ErrorKind::InvalidInput, "not a regular file"));
    }
    let mut text = String::new();
    fs::File::open(path)?
        .take(MAX_INPUT_BYTES + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > MAX_INPUT_BYTES {
        return Err(Error::new(
            ErrorKind::InvalidData,
            format!("larger than {MAX_INPUT_BYTES} bytes"),
        ));
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_set_leaves_nothing_and_touches_no_file() {
        let d = tempfile::tempdir().unwrap();
        let a = d.path().join("a.csv");
        std::fs::write(&a, b"old").unwrap();
        let missing = d.path().join("no-such-folder").join("b.csv");
        let r = write_set(&[(a.clone(), b"new"), (missing, b"x")]);
        assert!(r.is_err());
        assert_eq!(std::fs::read(&a).unwrap(), b"old");
        let names: Vec<_> = std::fs::read_dir(d.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "a temporary was left: {names:?}");
        assert!(pending().iter().all(|p| !p.starts_with(d.path())));
    }

    #[test]
    fn a_long_legal_name_is_written() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join(format!("{}.csv", "x".repeat(250)));
        write_atomic(&p, b"ok").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"ok");
    }
}
