//! The interface every method implements. Its name, whether it keeps the
//! links and the hardware it flies are the catalogue's (`crate::catalogue`),
//! not the method's to restate.

use crate::catalogue::Options;
use crate::env::{EnvConfig, LaneRule};
use crate::isac::LowerLayer;
use crate::model::Instance;
use crate::outcome::{MethodReport, Progress};
use crate::sim::{Action, Sim};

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

/// Flies `plan` (one simulator action per UAV per slot) on `sim`, then
/// hovers to the end of the horizon: how the methods that run an episode
/// in an environment of their own (the learners, `lane-greedy`) fly it on
/// the simulator the schedule comes from.
pub fn replay(sim: &mut Sim, lower: &mut dyn LowerLayer, plan: &[Vec<Action>]) {
    for acts in plan {
        if sim.done() {
            break;
        }
        sim.step(acts, lower);
    }
    let hover = vec![Action::HOVER; sim.inst.uavs];
    while !sim.done() {
        sim.step(&hover, lower);
    }
}

/// `base` with the MDP's lanes and masks from the options `o` (the
/// learners' and `lane-greedy`'s options of those names).
pub fn masks_config(o: &Options, base: EnvConfig) -> EnvConfig {
    EnvConfig {
        lanes: match o.sym("lanes") {
            "lateral" => LaneRule::Lateral,
            "nearest" => LaneRule::Nearest,
            _ => LaneRule::Best,
        },
        link_reserve: o.num("link_reserve"),
        keep_budget: o.sym("budget_mask") != "off",
        budget_reserve_slots: o.int("budget_reserve"),
        always_collect: o.sym("always_collect") != "off",
        ..base
    }
}
