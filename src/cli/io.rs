//! File-system access for the CLI: the loader, bounded reads of regular
//! files only, and atomic writes of files and of whole instance
//! directories.

use dlrc::source::{LoadError, Loader, decode_source};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// Reads source files from the file system.
pub struct FsLoader;

impl Loader for FsLoader {
    fn load(&self, path: &str) -> Result<String, LoadError> {
        match read_bounded(Path::new(path), dlrc::source::MAX_SOURCE_BYTES) {
            Ok(bytes) => decode_source(bytes),
            Err(ReadError::NotFound) => Err(LoadError::NotFound),
            Err(ReadError::TooLarge(n)) => Err(LoadError::TooLarge { bytes: n }),
            Err(ReadError::Other(m)) => Err(LoadError::Other(m)),
        }
    }
}

/// Why a file could not be read.
#[derive(Debug)]
pub enum ReadError {
    NotFound,
    /// At least this many bytes (the read stopped there).
    TooLarge(u64),
    Other(String),
}

impl std::fmt::Display for ReadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReadError::NotFound => write!(f, "no such file"),
            ReadError::TooLarge(n) => write!(f, "it is larger than the limit (read {n} bytes)"),
            ReadError::Other(m) => write!(f, "{m}"),
        }
    }
}

/// Reads a regular file of at most `limit` bytes. Anything else (a
/// directory, a FIFO, a device such as `/dev/zero`) is refused before it is
/// opened, and the read itself stops at the limit whatever size the file
/// system reports.
pub fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, ReadError> {
    let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => ReadError::NotFound,
        _ => ReadError::Other(e.to_string()),
    })?;
    if !meta.is_file() {
        return Err(ReadError::Other(format!("it is {}, not a regular file", kind_of(&meta))));
    }
    let f = std::fs::File::open(path).map_err(|e| ReadError::Other(e.to_string()))?;
    let mut buf = Vec::new();
    f.take(limit + 1).read_to_end(&mut buf).map_err(|e| ReadError::Other(e.to_string()))?;
    if buf.len() as u64 > limit {
        return Err(ReadError::TooLarge(buf.len() as u64));
    }
    Ok(buf)
}

/// A regular text file for `dlrc verify` and `dlrc isac` (at most 1 GiB).
pub fn read_text(path: &Path) -> Result<String, String> {
    let bytes = read_bounded(path, MAX_INPUT_BYTES).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    String::from_utf8(bytes).map_err(|_| format!("cannot read {}: it is not UTF-8 text", path.display()))
}

/// The largest checkpoint file `solve` and `train --resume` read (the
/// weights of the largest network the catalogue allows, with room).
pub const MAX_CHECKPOINT_BYTES: u64 = 1 << 32;

/// Largest JSON input `verify` and `isac` read.
pub const MAX_INPUT_BYTES: u64 = 1 << 30;

fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_symlink() {
        "a symbolic link"
    } else {
        "not a regular file"
    }
}

/// The path as the compiler sees it: `/`-separated, as the user wrote it.
pub fn path_key(p: &Path) -> String {
    p.to_string_lossy().replace('\\', "/")
}

/// Refuses a target that exists and is not a regular file (a device, a
/// FIFO, a symbolic link, a directory): writing would replace it.
fn check_target(path: &Path) -> std::io::Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if !m.file_type().is_file() => {
            Err(std::io::Error::other(format!("{} is {}; refusing to replace it", path.display(), kind_of(&m))))
        }
        _ => Ok(()),
    }
}

/// Removes temporaries of earlier runs that were killed mid-write:
/// `.{name}.{pid}.tmp` and `.{name}.{pid}.old` beside `name`.
fn remove_stale(dir: &Path, name: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let prefix = format!(".{name}.");
    for e in entries.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = n.strip_prefix(&prefix) else { continue };
        let stale = [".tmp", ".old"].iter().any(|suf| {
            rest.strip_suffix(suf).is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
        });
        if stale {
            let p = e.path();
            let _ = if p.is_dir() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
        }
    }
}

fn temp_name(dir: &Path, name: &str, suffix: &str) -> PathBuf {
    dir.join(format!(".{name}.{}.{suffix}", std::process::id()))
}

/// Writes a file atomically: a temporary file in the same directory, then
/// a rename over the target. Refuses targets that are not regular files.
/// An exclusive lock on an output directory, held while the value lives:
/// a second `dlrc` writing to the same directory is refused at once,
/// instead of racing the first for its files. The lock is the operating
/// system's (`flock`), so it ends with the process however it ends.
pub struct OutputLock {
    _file: std::fs::File,
}

/// The lock file's name inside the output directory.
pub const LOCK_FILE: &str = ".dlrc.lock";

/// Locks `dir` (created if missing) for this process.
pub fn lock_output(dir: &Path) -> Result<OutputLock, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let path = dir.join(LOCK_FILE);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| format!("cannot open {}: {e}", path.display()))?;
    match file.try_lock() {
        Ok(()) => Ok(OutputLock { _file: file }),
        Err(std::fs::TryLockError::WouldBlock) => Err(format!(
            "another dlrc is writing to {} (it holds {LOCK_FILE}); wait for it to finish, or choose another --out",
            dir.display()
        )),
        Err(std::fs::TryLockError::Error(e)) => Err(format!("cannot lock {}: {e}", path.display())),
    }
}

pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    check_target(path)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    remove_stale(dir, &name);
    let tmp = temp_name(dir, &name, "tmp");
    let res = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if res.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    res
}

/// Writes a set of files as one directory, atomically: they are written
/// into a temporary sibling directory, which is then renamed into place,
/// so `dir` holds either the old set or the new one, never a mix (a kill or
/// a full disk leaves only a temporary, which the next run removes). When
/// `dir` already holds other entries too (say, per-method directories of
/// an earlier comparison), they are kept and the new files are renamed in
/// one by one. `owned` names the files an earlier write of this kind may
/// have left (replaced with the directory even when this write lacks them).
pub fn write_dir_atomic(dir: &Path, files: &[(&str, &[u8])], owned: &[&str]) -> std::io::Result<()> {
    let parent = dir.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent)?;
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    remove_stale(parent, &name);
    match std::fs::symlink_metadata(dir) {
        Ok(m) if !m.file_type().is_dir() => {
            return Err(std::io::Error::other(format!(
                "{} is {}, not a directory; refusing to replace it",
                dir.display(),
                kind_of(&m)
            )));
        }
        _ => {}
    }
    let stage = temp_name(parent, &name, "tmp");
    let res = (|| {
        std::fs::create_dir_all(&stage)?;
        for (f, bytes) in files {
            let mut h = std::fs::File::create(stage.join(f))?;
            h.write_all(bytes)?;
            h.sync_all()?;
        }
        if !dir.exists() {
            return std::fs::rename(&stage, dir);
        }
        let ours = |n: &str| files.iter().any(|(f, _)| *f == n) || owned.contains(&n);
        let only_ours = std::fs::read_dir(dir)?.flatten().all(|e| ours(&e.file_name().to_string_lossy()));
        if only_ours {
            let old = temp_name(parent, &name, "old");
            std::fs::rename(dir, &old)?;
            std::fs::rename(&stage, dir)?;
            let _ = std::fs::remove_dir_all(&old);
            Ok(())
        } else {
            for (f, _) in files {
                check_target(&dir.join(f))?;
                std::fs::rename(stage.join(f), dir.join(f))?;
            }
            std::fs::remove_dir(&stage)
        }
    })();
    if res.is_err() {
        let _ = std::fs::remove_dir_all(&stage);
    }
    res
}

/// Why a schedule file could not be read.
pub enum ScheduleFileError {
    /// The file cannot be read (missing, not a regular file, not UTF-8).
    Unreadable(String),
    /// It is read but is not a dlrc schedule.
    Malformed(String),
}

/// Reads and parses a `schedule.json`.
pub fn read_schedule(path: &Path) -> Result<dlrc::schedule::Schedule, ScheduleFileError> {
    let text = read_text(path).map_err(ScheduleFileError::Unreadable)?;
    serde_json::from_str(&text)
        .map_err(|e| ScheduleFileError::Malformed(format!("{} is not a dlrc schedule: {e}", path.display())))
}
