//! A training directory on disk: which of a checkpoint's pieces it holds,
//! reading the committed checkpoint, and writing one in commit order.
//!
//! `state.json` is the commit point. A checkpoint is written as train.csv,
//! the plots, the policy and last the state; while the new policy is
//! written, the one the old state names is kept as [`KEPT`], so that a
//! kill between the policy and the state leaves the old state with its own
//! policy. [`read_committed`] finds the policy the state names in either
//! file, and refuses pieces that do not belong together
//! (`checkpoint::policy_belongs`, `checkpoint::train_rows`).

use super::io::{MAX_CHECKPOINT_BYTES, read_bounded, read_text, write_atomic};
use dlrc::methods::mappo::checkpoint::{self, State};
use dlrc::methods::mappo::log::TrainRow;
use std::path::Path;

pub(super) const STATE: &str = "state.json";
pub(super) const POLICY: &str = "policy.safetensors";
/// The committed policy, kept while a newer one is written.
pub(super) const KEPT: &str = "policy.kept.safetensors";
pub(super) const TRAIN_CSV: &str = "train.csv";

/// Every file `dlrc train` writes into a seed's directory.
const PIECES: [&str; 6] = [STATE, POLICY, KEPT, TRAIN_CSV, "convergence.svg", "convergence.png"];

/// How a training starts in its directory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Start {
    /// Into a directory that holds no training (else an error).
    Fresh,
    /// From the committed checkpoint, or afresh where the directory holds
    /// none of a training's files (else an error).
    Resume,
    /// Afresh, the training there removed first.
    Force,
}

/// The pieces of a training `dir` holds.
pub(super) fn pieces(dir: &Path) -> Vec<&'static str> {
    PIECES.into_iter().filter(|p| dir.join(p).exists()).collect()
}

/// Readies `dir` for a training that starts as `start`: `Ok(true)` where
/// it goes on from a committed checkpoint, `Ok(false)` where it starts
/// afresh; an error (with what to do) where the directory holds a training
/// it would overwrite or mix with.
pub(super) fn prepare(dir: &Path, start: Start) -> Result<bool, String> {
    let found = pieces(dir);
    match start {
        _ if found.is_empty() => Ok(false),
        Start::Force => {
            for p in found {
                std::fs::remove_file(dir.join(p))
                    .map_err(|e| format!("cannot remove {}: {e}", dir.join(p).display()))?;
            }
            Ok(false)
        }
        Start::Fresh => {
            let what = read_text(&dir.join(STATE))
                .ok()
                .and_then(|j| checkpoint::parse_state(&j).ok())
                .map_or_else(|| found.join(", "), |s| format!("a checkpoint of {} episodes", s.episodes));
            Err(format!(
                "{} already holds a training ({what}): `--resume` goes on from it, `--force` replaces it",
                dir.display()
            ))
        }
        Start::Resume if !found.contains(&STATE) => Err(format!(
            "cannot resume from {}: it holds {} but no {STATE}, the checkpoint's commit point (a training cut off before its first checkpoint, or a state removed); `--force` trains afresh",
            dir.display(),
            found.join(", ")
        )),
        Start::Resume => Ok(true),
    }
}

/// The committed checkpoint in `dir`.
pub(super) struct Committed {
    pub policy: Vec<u8>,
    pub state_json: String,
    pub state: State,
    /// Whether it is of [`checkpoint::LEGACY_FORMAT`], whose pieces name
    /// no digests (so that they were not checked).
    pub legacy: bool,
}

/// Reads the committed checkpoint of `dir`: its state and the policy that
/// state was written with, from [`POLICY`] or, after a training cut off
/// between the two, from [`KEPT`] (`repair` then puts it back as
/// [`POLICY`], so that the next checkpoint keeps it again).
pub(super) fn read_committed(dir: &Path, repair: bool) -> Result<Committed, String> {
    let state_json = read_text(&dir.join(STATE))?;
    let state = checkpoint::parse_state(&state_json).map_err(|e| format!("{}: {e}", dir.join(STATE).display()))?;
    let read = |f: &str| {
        read_bounded(&dir.join(f), MAX_CHECKPOINT_BYTES).map_err(|e| format!("{}: {e}", dir.join(f).display()))
    };
    let policy = match read(POLICY) {
        Ok(p) if checkpoint::policy_belongs(&state, &p).is_ok() => p,
        first => {
            let kept = read(KEPT).ok().filter(|k| checkpoint::policy_belongs(&state, k).is_ok());
            match (kept, first) {
                (Some(k), _) => {
                    if repair {
                        std::fs::rename(dir.join(KEPT), dir.join(POLICY))
                            .map_err(|e| format!("cannot restore {}: {e}", dir.join(POLICY).display()))?;
                    }
                    k
                }
                (None, Ok(p)) => return Err(checkpoint::policy_belongs(&state, &p).err().unwrap_or_default()),
                (None, Err(e)) => return Err(e),
            }
        }
    };
    let legacy = state.format == checkpoint::LEGACY_FORMAT;
    Ok(Committed { policy, state_json, state, legacy })
}

/// train.csv's rows that belong to the committed `state` of `dir`.
pub(super) fn read_rows(dir: &Path, state: &State) -> Result<Vec<TrainRow>, String> {
    let csv = read_text(&dir.join(TRAIN_CSV))?;
    checkpoint::train_rows(state, &csv)
}

/// Writes a checkpoint into `dir` in commit order: `before` (train.csv and
/// the plots), then the policy (the committed one kept as [`KEPT`] until
/// the new state is written), then the state; each atomically.
pub(super) fn write(dir: &Path, before: &[(&str, &[u8])], policy: &[u8], state_json: &str) -> Result<(), String> {
    let at = |f: &str| dir.join(f);
    let fail = |f: &str, e: std::io::Error| format!("{}: {e}", at(f).display());
    for (name, bytes) in before {
        write_atomic(&at(name), bytes).map_err(|e| fail(name, e))?;
    }
    if at(POLICY).is_file() && at(STATE).is_file() {
        std::fs::rename(at(POLICY), at(KEPT)).map_err(|e| fail(KEPT, e))?;
    }
    write_atomic(&at(POLICY), policy).map_err(|e| fail(POLICY, e))?;
    write_atomic(&at(STATE), state_json.as_bytes()).map_err(|e| fail(STATE, e))?;
    match std::fs::remove_file(at(KEPT)) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(fail(KEPT, e)),
        _ => Ok(()),
    }
}
