//! Atomic file writes: a temporary file beside the target, flushed, then renamed.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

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
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::io::BufWriter::new(fs::File::create(&tmp)?);
        fill(&mut f)?;
        let f = f.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// The temporary name of the `k`-th file of a set written by this process: short (so that
/// it fits NAME_MAX whatever the final name) and recognisable by [`remove_temporaries`].
fn temporary(dir: &Path, k: usize) -> PathBuf {
    dir.join(format!(".regionmap-{}-{k}.tmp", std::process::id()))
}

/// Writes a set of files all or none: each to a temporary name first, flushed; only when
/// all were written are they renamed to their names. On a failure before the renames the
/// temporaries are removed and no file of the set is touched.
pub fn write_set(files: &[(PathBuf, &[u8])]) -> std::io::Result<()> {
    let mut temps = Vec::with_capacity(files.len());
    let result = (|| {
        for (k, (path, bytes)) in files.iter().enumerate() {
            let dir = match path.parent() {
                Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
                _ => PathBuf::from("."),
            };
            let tmp = temporary(&dir, k);
            temps.push(tmp.clone());
            let mut f = fs::File::create(&tmp)?;
            f.write_all(bytes)?;
            f.sync_all()?;
        }
        for ((path, _), tmp) in files.iter().zip(&temps) {
            fs::rename(tmp, path)?;
        }
        Ok(())
    })();
    if result.is_err() {
        for tmp in &temps {
            let _ = fs::remove_file(tmp);
        }
    }
    result
}

/// Removes the temporaries that an interrupted writer left in `dir` (names starting
/// with `.regionmap-` and ending in `.tmp`).
pub fn remove_temporaries(dir: &Path) -> std::io::Result<()> {
    for entry in fs::read_dir(dir)? {
        let entry = entry?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with(".regionmap-") && name.ends_with(".tmp") {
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
