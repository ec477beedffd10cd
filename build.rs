//! Links the system OpenBLAS (BLAS + LAPACK) that Clarabel's SDP support calls.
//!
//! `openblas-src`'s `system` mode would do the same, but its build helper
//! compiles an HTTPS downloader even when nothing is downloaded, and that
//! fails to build without a TLS feature. Linking directly keeps the default
//! build to Rust plus `libopenblas-dev` (and the gfortran runtime it needs).
#![allow(clippy::disallowed_methods, clippy::disallowed_macros)]

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=DLRC_OPENBLAS_LIB_DIR");
    if let Ok(dir) = std::env::var("DLRC_OPENBLAS_LIB_DIR") {
        println!("cargo:rustc-link-search=native={dir}");
    }
    println!("cargo:rustc-link-lib=dylib=openblas");
}
