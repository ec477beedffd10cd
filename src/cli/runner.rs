//! The streamed runner `dlrc solve` and `dlrc reproduce` share: runs
//! independent tasks on a worker pool and hands each result to the
//! calling thread as it finishes (in completion order; what is written
//! from them does not depend on it). Ctrl-C stops starting new tasks; the
//! ones in progress finish and are handed over.

use super::STOP;
use rayon::prelude::*;
use std::sync::atomic::Ordering;
use std::sync::mpsc;
use std::time::Duration;

/// How often `idle` is called while no result arrives.
const TICK: Duration = Duration::from_millis(500);

/// Runs `task(i)` for every `i` in `0..n` on `pool`; calls `each(i,
/// result)` on this thread as each finishes and `idle()` every half second
/// in between. Returns how many finished.
pub fn stream<T: Send>(
    pool: &rayon::ThreadPool,
    n: usize,
    task: impl Fn(usize) -> T + Sync,
    mut each: impl FnMut(usize, T),
    mut idle: impl FnMut(),
) -> usize {
    let (tx, rx) = mpsc::channel::<(usize, T)>();
    let mut finished = 0usize;
    std::thread::scope(|sc| {
        let task = &task;
        sc.spawn(move || {
            pool.install(|| {
                (0..n).into_par_iter().for_each_with(tx, |tx, i| {
                    if STOP.load(Ordering::SeqCst) {
                        return;
                    }
                    let _ = tx.send((i, task(i)));
                });
            });
        });
        loop {
            match rx.recv_timeout(TICK) {
                Ok((i, r)) => {
                    finished += 1;
                    each(i, r);
                }
                Err(mpsc::RecvTimeoutError::Timeout) => idle(),
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
    });
    finished
}

/// Whether Ctrl-C was pressed.
pub fn stopped() -> bool {
    STOP.load(Ordering::SeqCst)
}
