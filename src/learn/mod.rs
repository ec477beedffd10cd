//! The learning upper layer (MAPPO, the paper's DRL-SDR), pure Rust on
//! faer: dense networks with hand-written backward passes (`nn`), and the
//! PPO update with masked categorical heads, GAE and value normalisation
//! (`ppo`). Deterministic: every random draw comes from a seeded ChaCha
//! stream passed in.

pub mod checkpoint;
pub mod env;
pub mod nn;
pub mod ppo;
#[cfg(feature = "tch")]
pub mod torch;
pub mod train;
