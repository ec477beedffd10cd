//! The interface every method implements. Its name, whether it keeps the
//! links and the hardware it flies are the catalogue's (`crate::catalogue`),
//! not the method's to restate.

use crate::isac::LowerLayer;
use crate::model::Instance;
use crate::outcome::{MethodReport, Progress};
use crate::sim::Sim;

/// A method of the upper layer.
pub trait Method {
    /// Drives `sim` slot by slot until it is done, with `lower` for every
    /// link; says how it ended and what it learnt on the way.
    fn run(&mut self, sim: &mut Sim, lower: &mut dyn LowerLayer) -> MethodReport;
    /// Long-running methods report the fraction of their work done here.
    fn set_progress(&mut self, _progress: Progress) {}
    /// Starts from a trained policy (`solver mappo { checkpoint }`); `key`
    /// identifies the instance and options it must have been trained on.
    fn set_checkpoint(&mut self, _inst: &Instance, _c: &Checkpoint, _key: &str) -> Result<(), String> {
        Err("the method takes no checkpoint".into())
    }
}

/// A trained policy to start from: the bytes of the `policy.safetensors`
/// and `state.json` that `dlrc train` writes (the CLI reads them; the core
/// does no IO).
#[derive(Clone, Debug)]
pub struct Checkpoint {
    pub policy: Vec<u8>,
    pub state: String,
}
