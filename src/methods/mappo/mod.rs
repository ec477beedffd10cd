//! MAPPO, the paper's DRL-SDR (`mappo`, alias `drl-sdr`) and DRL-S&C
//! (`drl-sc`, the same learner on the separate radar's hardware): pure
//! Rust on faer, deterministic, every random draw from a seeded ChaCha
//! stream passed in.
//!
//! - `nn`: dense networks with hand-written backward passes, Adam;
//! - `ppo`: masked categorical heads, the clipped surrogate and value
//!   losses, GAE, value normalisation, the `PpoBackend` trait;
//! - `config`: the learner's options as a configuration;
//! - `rollout`: the policy and one episode of it (sampled, greedy, replayed);
//! - `train`: an iteration over many environments in parallel: rollout,
//!   score, elite, advantages, the update epochs;
//! - `torch` (feature `tch`): the same networks and losses on libtorch;
//! - `checkpoint`: safetensors weights and moments, JSON state, the key;
//! - `log`: `train.csv`'s row, read and written by column name;
//! - `select`: an episode's score (MDP or re-flown), P1's order and the
//!   rank advantages, the elite, the run kept and how it is flown;
//! - `session`: the one training loop `dlrc solve` and `dlrc train` run.
//!
//! The method trains on the instance through a
//! [`session::Session`], then replays the best greedy run on the
//! simulator the schedule comes from, so the schedule and its
//! verification are those of every other method.

pub mod checkpoint;
pub mod config;
pub mod log;
pub mod nn;
pub mod ppo;
pub mod rollout;
pub mod select;
pub mod session;
#[cfg(feature = "tch")]
pub mod torch;
pub mod train;

pub use method::build;

mod method;

/// The frozen-policy control of learner `method`'s run on `ir`: the same
/// scenario with the actor's learning rate 0, so the same sampling,
/// selection, re-flight and polish with a policy that never moves: what
/// the search flies without learning (docs/drl-sdr.md, "The control").
pub fn frozen(ir: &crate::ir::ScenarioIr, method: &str) -> crate::ir::ScenarioIr {
    let mut x = ir.clone();
    if let Some(o) = x.solver.options.get_mut(method) {
        o.insert("actor_lr".into(), crate::ir::OptionValue::Float(0.0));
    }
    x
}
