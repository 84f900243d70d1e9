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

/// Where writing to an output path leads, so that nothing but the file named changes: a device
/// or FIFO is written through (never replaced by a plain file), a symbolic link keeps pointing
/// where it did and its target is replaced, `-` is standard output.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Destination {
    /// `-`: standard output.
    Stdout,
    /// A device, FIFO or socket: written in place.
    Stream(PathBuf),
    /// A regular file, existing or not (the end of any chain of links): replaced atomically.
    File(PathBuf),
}

impl Destination {
    /// Resolves `path`; a folder, or a link chain that does not end, is an error.
    pub fn of(path: &Path) -> io::Result<Destination> {
        if path.as_os_str() == "-" {
            return Ok(Destination::Stdout);
        }
        // The kernel follows every link, magic ones (/dev/stdout → /proc/self/fd/1 → a pipe) too.
        match std::fs::metadata(path) {
            Ok(meta) if meta.is_dir() => Err(io::Error::new(io::ErrorKind::IsADirectory, "is a folder, not a file")),
            Ok(meta) if meta.is_file() => Ok(Destination::File(std::fs::canonicalize(path)?)),
            Ok(_) => Ok(Destination::Stream(path.to_path_buf())),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Destination::File(dangling_target(path)?)),
            Err(e) => Err(e),
        }
    }
}

/// Where a path that names nothing leads: itself, or the end of the chain of links it starts.
fn dangling_target(path: &Path) -> io::Result<PathBuf> {
    let mut at = path.to_path_buf();
    // Linux gives up on a chain of links after 40 (ELOOP); so do we.
    for _ in 0..40 {
        match std::fs::symlink_metadata(&at) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let target = std::fs::read_link(&at)?;
                at = match at.parent() {
                    Some(dir) if target.is_relative() => dir.join(target),
                    _ => target,
                };
            }
            _ => return Ok(at),
        }
    }
    Err(io::Error::other("too many levels of symbolic links"))
}

/// The folder that holds `path` (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// A temporary file for what will become `path` (see [`persist`]): beside the file it replaces,
/// or, for standard output and devices, in the system's temporary folder.
pub fn temporary_for(path: &Path, prefix: &str, suffix: &str) -> io::Result<tempfile::NamedTempFile> {
    match Destination::of(path)? {
        Destination::File(file) => {
            let dir = folder_of(&file);
            if !dir.is_dir() {
                return Err(missing_folder(dir));
            }
            temporary_in(dir, prefix, suffix)
        }
        Destination::Stdout | Destination::Stream(_) => temporary_in(&std::env::temp_dir(), prefix, suffix),
    }
}

/// Not the temporary file's name, which the user never chose.
fn missing_folder(dir: &Path) -> io::Error {
    io::Error::new(io::ErrorKind::NotFound, format!("the folder {} does not exist", dir.display()))
}

/// Writes through `fill` to `path`: a regular file (or a link's target) through a temporary file
/// beside it, renamed into place, so that on any error it is left as it was; a device, FIFO or
/// `-` (standard output) directly.
pub fn write_atomically(path: &Path, fill: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    let file = match Destination::of(path)? {
        Destination::Stdout => return write_stream(&mut io::stdout().lock(), fill),
        Destination::Stream(device) => {
            return write_stream(&mut std::fs::OpenOptions::new().write(true).open(device)?, fill);
        }
        Destination::File(file) => file,
    };
    let tmp = temporary_for(&file, ".tmp", "")?;
    let written = (|| {
        let mut w = BufWriter::new(tmp.as_file());
        fill(&mut w)?;
        w.flush()
    })();
    if let Err(e) = written {
        unregister(tmp.path());
        return Err(e);
    }
    rename_into_place(tmp, &file)
}

fn write_stream(stream: &mut dyn Write, fill: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    let mut w = BufWriter::new(stream);
    fill(&mut w)?;
    w.flush()
}

/// Puts a finished temporary file (from [`temporary_for`] or [`temporary_in`]) at `path`: renamed
/// over a regular file as an ordinary file (temporary files are private, 0600; the result is
/// 0644), or copied into a device, FIFO or standard output.
pub fn persist(tmp: tempfile::NamedTempFile, path: &Path) -> io::Result<()> {
    let copy_into = |tmp: tempfile::NamedTempFile, out: &mut dyn Write| {
        let result = io::copy(&mut std::fs::File::open(tmp.path())?, out).and_then(|_| out.flush());
        unregister(tmp.path());
        result
    };
    match Destination::of(path)? {
        Destination::File(file) => rename_into_place(tmp, &file),
        Destination::Stdout => copy_into(tmp, &mut io::stdout().lock()),
        Destination::Stream(device) => copy_into(tmp, &mut std::fs::OpenOptions::new().write(true).open(device)?),
    }
}

fn rename_into_place(tmp: tempfile::NamedTempFile, file: &Path) -> io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file().set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    let temporary = tmp.path().to_path_buf();
    let result = tmp.persist(file).map_err(|e| e.error);
    unregister(&temporary);
    result?;
    Ok(())
}

/// What a path names, so that two spellings of one file compare equal: the device and inode of
/// what exists, the canonical folder and name of what does not yet.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FileIdentity {
    Stdout,
    Inode { device: u64, inode: u64 },
    Planned(PathBuf),
}

impl FileIdentity {
    /// The identity of `path`, or `None` for a device or FIFO (writing to `/dev/null` twice is
    /// no loss). A path in a folder that does not exist is an error naming the folder.
    pub fn of(path: &Path) -> io::Result<Option<FileIdentity>> {
        let target = match Destination::of(path) {
            Ok(Destination::Stdout) => return Ok(Some(FileIdentity::Stdout)),
            Ok(Destination::Stream(_)) => return Ok(None),
            Ok(Destination::File(target)) => target,
            // A folder: an output folder, or an input one.
            Err(e) if e.kind() == io::ErrorKind::IsADirectory => path.to_path_buf(),
            Err(e) => return Err(e),
        };
        match std::fs::metadata(&target) {
            Ok(meta) => Ok(Some(inode(&meta))),
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                let dir = folder_of(&target);
                let canonical = std::fs::canonicalize(dir).map_err(|_| missing_folder(dir))?;
                let name = target.file_name().map_or_else(PathBuf::new, PathBuf::from);
                Ok(Some(FileIdentity::Planned(canonical.join(name))))
            }
            Err(e) => Err(e),
        }
    }
}

#[cfg(unix)]
fn inode(meta: &std::fs::Metadata) -> FileIdentity {
    use std::os::unix::fs::MetadataExt;
    FileIdentity::Inode { device: meta.dev(), inode: meta.ino() }
}
