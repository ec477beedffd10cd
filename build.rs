//! Links the system OpenBLAS (BLAS + LAPACK) that Clarabel's SDP support
//! calls, when the `sdp` feature (default) is on.
//!
//! `openblas-src`'s `system` mode would do the same, but its build helper
//! compiles an HTTPS downloader even when nothing is downloaded, and that
//! fails to build without a TLS feature. Linking directly keeps the default
//! build to Rust, a C linker and `libopenblas-dev` (whose `libopenblas0`
//! brings the gfortran runtime).
//!
//! The library is looked for first, so a machine without it fails here, in
//! seconds, with the command that installs it, instead of at the final
//! link after the whole build.
#![allow(clippy::disallowed_methods, clippy::disallowed_macros)]

use std::path::{Path, PathBuf};

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=DLRC_OPENBLAS_LIB_DIR");
    if std::env::var_os("CARGO_FEATURE_SDP").is_none() {
        return;
    }
    let mut dirs: Vec<PathBuf> = Vec::new();
    if let Some(dir) = std::env::var_os("DLRC_OPENBLAS_LIB_DIR") {
        let dir = PathBuf::from(dir);
        println!("cargo:rustc-link-search=native={}", dir.display());
        dirs.push(dir);
    }
    for var in ["LIBRARY_PATH", "LD_LIBRARY_PATH"] {
        if let Some(v) = std::env::var_os(var) {
            dirs.extend(std::env::split_paths(&v));
        }
    }
    let arch = std::env::var("CARGO_CFG_TARGET_ARCH").unwrap_or_default();
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    for d in [
        format!("/usr/lib/{arch}-linux-gnu"),
        format!("/usr/lib/{arch}-linux-gnu/openblas-pthread"),
        "/usr/lib64".into(),
        "/usr/lib".into(),
        "/usr/local/lib".into(),
        "/opt/homebrew/opt/openblas/lib".into(),
        "/usr/local/opt/openblas/lib".into(),
    ] {
        dirs.push(PathBuf::from(d));
    }
    let names: &[&str] = if os == "macos" { &["libopenblas.dylib"] } else { &["libopenblas.so"] };
    let found = dirs.iter().find(|d| names.iter().any(|n| Path::new(d).join(n).exists()));
    match found {
        Some(d) => println!("cargo:rustc-link-search=native={}", d.display()),
        None => {
            // Not found where a linker looks by default: say how to get it.
            eprintln!(
                "\n\ndlrc: the system OpenBLAS (libopenblas) was not found; the `sdp` feature \
                 (Clarabel's span and full SDR forms) links it.\n\
                 Install it:             apt-get install libopenblas-dev   (Debian/Ubuntu)\n\
                 \x20                       dnf install openblas-devel         (Fedora)\n\
                 \x20                       brew install openblas              (macOS)\n\
                 or point to it:         DLRC_OPENBLAS_LIB_DIR=/path/to/lib cargo build\n\
                 or build without it:    cargo build --no-default-features (the exact reduced form only)\n"
            );
            std::process::exit(1);
        }
    }
    println!("cargo:rustc-link-lib=dylib=openblas");
}
