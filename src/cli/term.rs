//! Standard output and error that never panic: a write that fails (a full
//! disk, a closed pipe, `/dev/full`) is remembered, later writes are
//! skipped, and the command exits with code 2 (see `EXIT_CODES`).

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

static OUT_FAILED: AtomicBool = AtomicBool::new(false);
static ERR_FAILED: AtomicBool = AtomicBool::new(false);

/// Writes `s` to standard output.
pub fn out(s: &str) {
    if OUT_FAILED.load(Ordering::Relaxed) {
        return;
    }
    let mut o = std::io::stdout().lock();
    if o.write_all(s.as_bytes()).and_then(|_| o.flush()).is_err() {
        OUT_FAILED.store(true, Ordering::Relaxed);
    }
}

/// Writes `s` to standard error.
pub fn err(s: &str) {
    if ERR_FAILED.load(Ordering::Relaxed) {
        return;
    }
    let mut e = std::io::stderr().lock();
    if e.write_all(s.as_bytes()).and_then(|_| e.flush()).is_err() {
        ERR_FAILED.store(true, Ordering::Relaxed);
    }
}

/// Whether a write to standard output or error failed.
pub fn failed() -> bool {
    OUT_FAILED.load(Ordering::Relaxed) || ERR_FAILED.load(Ordering::Relaxed)
}

/// `println!` to standard output, without the panic.
macro_rules! outln {
    ($($t:tt)*) => { $crate::cli::term::out(&format!("{}\n", format_args!($($t)*))) };
}

/// `eprintln!` to standard error, without the panic.
macro_rules! errln {
    ($($t:tt)*) => { $crate::cli::term::err(&format!("{}\n", format_args!($($t)*))) };
}
