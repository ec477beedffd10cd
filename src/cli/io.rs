//! File-system access for the CLI: the loader and atomic writes.

use dlrc::source::{LoadError, Loader, decode_source};
use std::io::Write;
use std::path::Path;

/// Reads source files from the file system.
pub struct FsLoader;

impl Loader for FsLoader {
    fn load(&self, path: &str) -> Result<String, LoadError> {
        let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => LoadError::NotFound,
            _ => LoadError::Other(e.to_string()),
        })?;
        if meta.is_dir() {
            return Err(LoadError::Other("it is a directory".into()));
        }
        if meta.len() > dlrc::source::MAX_SOURCE_BYTES {
            return Err(LoadError::TooLarge { bytes: meta.len() });
        }
        let bytes = std::fs::read(path).map_err(|e| LoadError::Other(e.to_string()))?;
        decode_source(bytes)
    }
}

/// The path as the compiler sees it: `/`-separated, as the user wrote it.
pub fn path_key(p: &Path) -> String {
    p.to_string_lossy().replace('\\', "/")
}

/// Writes a file atomically: a temporary file in the same directory, then
/// a rename over the target.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}
