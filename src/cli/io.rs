//! File-system access for the CLI: the reads it shares with the other
//! edges (`dlrc::fs`), and atomic writes of files and of whole instance
//! directories.

pub use dlrc::fs::{FsLoader, MAX_CHECKPOINT_BYTES, ReadError, kind_of, path_key, read_bounded, read_text};
use std::io::Write;
use std::path::{Path, PathBuf};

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
