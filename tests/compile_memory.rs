//! The compiler's memory on the densest source the size limit admits: a
//! file of `0+0+0+...` (two bytes per operand) or of a list `[1,1,1,...]`.
//! A tracking global allocator measures the peak of live heap bytes, so the
//! number does not depend on the machine. Before the flat expression
//! grammar and the shared sequences, a 4 MiB chain peaked at 1.5 GB (three
//! copies of the statement in the compiler, and ten parser tokens per
//! operand); it now peaks at 472 MB (the sum) and 455 MB (the list), about
//! 115 bytes per source byte, most of it the parser's token queue. The
//! bound below leaves room for the queue's growth steps.
#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, manifest_dir};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Peak;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grew(by: usize) {
    let now = LIVE.fetch_add(by, Ordering::SeqCst) + by;
    PEAK.fetch_max(now, Ordering::SeqCst);
}

unsafe impl GlobalAlloc for Peak {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        grew(layout.size());
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::SeqCst);
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size >= layout.size() {
            grew(new_size - layout.size());
        } else {
            LIVE.fetch_sub(layout.size() - new_size, Ordering::SeqCst);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Peak = Peak;

/// The quickstart with `from` replaced by `to`, padded to just under the
/// source limit by `repeat` copies of `unit`.
fn at_the_limit(from: &str, to: impl Fn(&str) -> String, unit: &str) -> String {
    let base = std::fs::read_to_string(manifest_dir().join("scenarios/quickstart.dlr")).unwrap();
    let room = dlrc::source::MAX_SOURCE_BYTES as usize - base.len() - 64;
    let text = base.replace(from, &to(&unit.repeat(room / unit.len())));
    assert!(text.len() as u64 <= dlrc::source::MAX_SOURCE_BYTES && text.len() > 4_000_000);
    text
}

/// Peak live heap bytes while compiling `text`, and its error count.
fn peak_of(text: &str) -> (usize, usize) {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let name = manifest_dir().join("scenarios/dense.dlr");
    let before = LIVE.load(Ordering::SeqCst);
    PEAK.store(before, Ordering::SeqCst);
    let out = dlrc::compile_source(name.to_str().unwrap(), text, &loader, &[]);
    let errors = out.diagnostics.iter().filter(|d| d.is_error()).count();
    drop(out);
    (PEAK.load(Ordering::SeqCst) - before, errors)
}

#[test]
fn the_densest_source_at_the_limit_compiles_in_bounded_memory() {
    const MB: usize = 1 << 20;
    // A 4 MiB sum: one instance, the horizon 199 s + 0 + 0 + ... = 199 s.
    let sum = at_the_limit("horizon   200 s", |zeros| format!("horizon   (199{zeros}) * 1 s"), "+0");
    let (peak, errors) = peak_of(&sum);
    assert_eq!(errors, 0);
    assert!(peak < 640 * MB, "a 4 MiB sum peaked at {} MB", peak / MB);
    // A 4 MiB sweep list: refused for its length, after the parse.
    let list = at_the_limit("uavs 2", |ones| format!("uavs sweep [1{ones}]"), ",1");
    let (peak, errors) = peak_of(&list);
    assert_eq!(errors, 1);
    assert!(peak < 640 * MB, "a 4 MiB list peaked at {} MB", peak / MB);
}
