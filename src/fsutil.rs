//! Writing files so that they appear whole or not at all, even when the process is interrupted:
//! every temporary file is registered until it is renamed into place, and `remove_temporaries`
//! (called on SIGINT/SIGTERM) deletes those still pending.

use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Temporary files not yet renamed into place, and whether the process is stopping (then no new
/// one may be made: it could outlive the clean-up).
static PENDING: Mutex<(Vec<PathBuf>, bool)> = Mutex::new((Vec::new(), false));

/// A temporary file in `dir` named `prefix…suffix`, registered until [`persist`].
pub fn temporary_in(dir: &Path, prefix: &str, suffix: &str) -> io::Result<tempfile::NamedTempFile> {
    let tmp =
        tempfile::Builder::new().prefix(prefix).suffix(suffix).tempfile_in(dir).map_err(without_temporary_name)?;
    let mut pending = PENDING.lock().unwrap_or_else(|e| e.into_inner());
    if pending.1 {
        return Err(io::Error::new(io::ErrorKind::Interrupted, "interrupted"));
    }
    pending.0.push(tmp.path().to_path_buf());
    Ok(tmp)
}

/// tempfile's error names the temporary file ("… at path \"/out/.tmpX\""), which the user never
/// chose: keep the OS's cause alone (the caller names the final path).
fn without_temporary_name(e: io::Error) -> io::Error {
    let message = e.to_string();
    match message.split_once(" at path ") {
        Some((cause, _)) => io::Error::new(e.kind(), cause.to_string()),
        None => e,
    }
}

/// Deletes every temporary file still pending and refuses new ones (an interrupted run leaves
/// none behind).
pub fn remove_temporaries() {
    let mut pending = PENDING.lock().unwrap_or_else(|e| e.into_inner());
    pending.1 = true;
    for path in pending.0.drain(..) {
        let _ = std::fs::remove_file(path);
    }
}

fn unregister(path: &Path) {
    PENDING.lock().unwrap_or_else(|e| e.into_inner()).0.retain(|p| p != path);
}

/// Writes through `fill` into a temporary file beside `path`, then renames it into place; on any
/// error the temporary file is removed and `path` is left as it was.
pub fn write_atomically(path: &Path, fill: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        // Not the temporary file's name, which the user never chose.
        return Err(io::Error::new(io::ErrorKind::NotFound, format!("the folder {} does not exist", dir.display())));
    }
    let tmp = temporary_in(dir, ".tmp", "")?;
    let written = (|| {
        let mut w = BufWriter::new(tmp.as_file());
        fill(&mut w)?;
        w.flush()
    })();
    if let Err(e) = written {
        unregister(tmp.path());
        return Err(e);
    }
    persist(tmp, path)
}

/// Renames a finished temporary file into place as an ordinary file (temporary files are private,
/// 0600; the result is 0644).
pub fn persist(tmp: tempfile::NamedTempFile, path: &Path) -> io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file().set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    let temporary = tmp.path().to_path_buf();
    let result = tmp.persist(path).map_err(|e| e.error);
    unregister(&temporary);
    result?;
    Ok(())
}
