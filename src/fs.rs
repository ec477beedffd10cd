//! The edges' reads of the file system (the CLI and the Python binding):
//! the compiler's loader and bounded reads of regular files only. No
//! module of the core imports it (the core does no IO); the CLI's writes
//! are in `cli/io.rs`.
#![allow(clippy::disallowed_methods)]

use crate::source::{LoadError, Loader, decode_source};
use std::io::Read;
use std::path::Path;

/// Reads source files from the file system.
pub struct FsLoader;

impl Loader for FsLoader {
    fn load(&self, path: &str) -> Result<String, LoadError> {
        match read_bounded(Path::new(path), crate::source::MAX_SOURCE_BYTES) {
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

pub fn kind_of(meta: &std::fs::Metadata) -> &'static str {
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
