//! Source files: the database of loaded texts, the embedded stdlib, and the
//! [`Loader`] trait through which the (pure) compiler asks for user files.

use serde::Serialize;

/// Index of a file in a [`SourceDb`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct FileId(pub u32);

/// One loaded source file.
#[derive(Clone, Debug)]
pub struct SourceFile {
    /// The name shown in diagnostics: the path as the user wrote it, or
    /// `std/...` for stdlib files.
    pub name: String,
    pub text: String,
    /// True for files embedded in the binary.
    pub stdlib: bool,
}

/// All files of one compilation, addressed by [`FileId`].
#[derive(Clone, Debug, Default)]
pub struct SourceDb {
    files: Vec<SourceFile>,
}

impl SourceDb {
    pub fn add(&mut self, name: impl Into<String>, text: impl Into<String>, stdlib: bool) -> FileId {
        let id = FileId(self.files.len() as u32);
        self.files.push(SourceFile { name: name.into(), text: text.into(), stdlib });
        id
    }
    pub fn file(&self, id: FileId) -> &SourceFile {
        &self.files[id.0 as usize]
    }
    pub fn find(&self, name: &str) -> Option<FileId> {
        self.files.iter().position(|f| f.name == name).map(|i| FileId(i as u32))
    }
    pub fn len(&self) -> usize {
        self.files.len()
    }
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }
}

/// Why a file could not be loaded.
#[derive(Clone, Debug, PartialEq)]
pub enum LoadError {
    NotFound,
    /// Not UTF-8: the text up to the first bad byte is valid; `lossy` is
    /// the whole file with bad bytes replaced (for showing the location).
    NotUtf8 {
        valid_up_to: usize,
        lossy: String,
    },
    TooLarge {
        bytes: u64,
    },
    Other(String),
}

/// The compiler's only window on the outside world: it asks for files by
/// (normalised, `/`-separated) path. The CLI reads the file system; tests
/// use [`MemoryLoader`].
pub trait Loader {
    fn load(&self, path: &str) -> Result<String, LoadError>;
}

/// Files larger than this are refused with a diagnostic. The densest file
/// at this size (a sum or a list of one-digit numbers) compiles in about
/// 3 s (a list: 7 s) and 470 MB of heap on one core (`tests/compile_memory.rs`).
pub const MAX_SOURCE_BYTES: u64 = 4 * 1024 * 1024;

/// Turns raw bytes into source text, or the reason it cannot be one.
pub fn decode_source(bytes: Vec<u8>) -> Result<String, LoadError> {
    if bytes.len() as u64 > MAX_SOURCE_BYTES {
        return Err(LoadError::TooLarge { bytes: bytes.len() as u64 });
    }
    String::from_utf8(bytes).map_err(|e| {
        let valid_up_to = e.utf8_error().valid_up_to();
        LoadError::NotUtf8 { valid_up_to, lossy: String::from_utf8_lossy(e.as_bytes()).into_owned() }
    })
}

/// An in-memory loader (tests, embedding).
#[derive(Clone, Debug, Default)]
pub struct MemoryLoader {
    pub files: std::collections::BTreeMap<String, String>,
}

impl MemoryLoader {
    pub fn with(mut self, path: &str, text: &str) -> Self {
        self.files.insert(path.to_string(), text.to_string());
        self
    }
}

impl Loader for MemoryLoader {
    fn load(&self, path: &str) -> Result<String, LoadError> {
        self.files.get(path).cloned().ok_or(LoadError::NotFound)
    }
}

/// The stdlib, embedded in the binary: (import path, text).
pub const STDLIB: &[(&str, &str)] = &[
    ("std/uav/zeng2019", include_str!("../stdlib/uav/zeng2019.dlr")),
    ("std/channel/al-hourani", include_str!("../stdlib/channel/al-hourani.dlr")),
    ("std/paper/xie2026", include_str!("../stdlib/paper/xie2026.dlr")),
];

/// Looks up a stdlib module by import path (`std/uav/zeng2019`).
pub fn stdlib(path: &str) -> Option<&'static str> {
    let path = path.strip_suffix(".dlr").unwrap_or(path);
    STDLIB.iter().find(|(p, _)| *p == path).map(|(_, t)| *t)
}

/// Joins a relative import onto the directory of the importing file and
/// normalises `.` and `..` (pure string work, no file system).
pub fn join_relative(importer: &str, import: &str) -> String {
    let mut parts: Vec<&str> = Vec::new();
    let absolute = import.starts_with('/');
    if !absolute {
        let dir = match importer.rfind('/') {
            Some(i) => &importer[..i],
            None => "",
        };
        if importer.starts_with('/') {
            parts.push("");
        }
        parts.extend(dir.split('/').filter(|s| !s.is_empty() && *s != "."));
    } else {
        parts.push("");
    }
    for seg in import.split('/') {
        match seg {
            "" | "." => {}
            ".." => {
                if parts.last().is_some_and(|p| !p.is_empty() && *p != "..") {
                    parts.pop();
                } else if !(parts.len() == 1 && parts[0].is_empty()) {
                    parts.push("..");
                }
            }
            s => parts.push(s),
        }
    }
    let mut out = parts.join("/");
    if absolute && !out.starts_with('/') {
        out.insert(0, '/');
    }
    if !out.ends_with(".dlr") {
        out.push_str(".dlr");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn joins_relative_paths() {
        assert_eq!(join_relative("scenarios/paper/a.dlr", "common"), "scenarios/paper/common.dlr");
        assert_eq!(join_relative("scenarios/paper/a.dlr", "../b.dlr"), "scenarios/b.dlr");
        assert_eq!(join_relative("a.dlr", "./x/y"), "x/y.dlr");
        assert_eq!(join_relative("a.dlr", "../y"), "../y.dlr");
        assert_eq!(join_relative("/abs/a.dlr", "b"), "/abs/b.dlr");
    }
    #[test]
    fn stdlib_lookup() {
        assert!(stdlib("std/uav/zeng2019").is_some());
        assert!(stdlib("std/uav/zeng2019.dlr").is_some());
        assert!(stdlib("std/nope").is_none());
    }
}
