//! `lane-greedy`: the MDP's scripted lane policy as a method. Every UAV,
//! every slot, under the learners' masks (`env::Env::masks`): collect the
//! first collectable device, head for the nearest uncollected device of
//! its own lane (the lanes are chain-offline's pick, `lanes best`), and
//! fly at `V` whenever flying is allowed. It is what DRL-SDR's `prior`
//! starts near; what learning adds is measured against the frozen-policy
//! control (`mappo::frozen`), not against it: the learners also search.
//! The episode runs in an environment of its own; its simulator actions
//! are replayed on the simulator the schedule comes from.

use super::method::{Method, masks_config, replay};
use crate::catalogue::Options;
use crate::env::{AgentAction, Env, EnvConfig};
use crate::ir;
use crate::isac::LowerLayer;
use crate::outcome::{MethodReport, RunStatus};
use crate::sim::{Action, Sim};

pub struct LaneGreedy {
    cfg: EnvConfig,
    lower: ir::LowerLayer,
}

/// Builds `lane-greedy` from its options and the scenario's lower layer
/// (the environment flies on it).
pub fn build(o: &Options, lower: &ir::LowerLayer) -> Box<dyn Method> {
    Box::new(LaneGreedy { cfg: masks_config(o, EnvConfig::default()), lower: lower.clone() })
}

/// The simulator actions of every slot of one episode of the lane policy
/// in `env` (from its start), after the schedule was resolved and the
/// moves made safe.
pub fn lane_actions(env: &mut Env<'_>) -> Vec<Vec<Action>> {
    env.reset();
    let m = env.agents();
    let [nd, nh, ns] = env.heads();
    let (mut d, mut h, mut s) = (vec![false; nd], vec![false; nh], vec![false; ns]);
    let mut joint: Vec<AgentAction> = Vec::with_capacity(m);
    let mut plan = Vec::new();
    loop {
        joint.clear();
        for u in 0..m {
            let a = env.lane_action(u, &joint, &mut d, &mut h, &mut s);
            joint.push(a);
        }
        let out = env.step(&joint);
        plan.push(env.last_actions().to_vec());
        if out.done || out.truncated {
            return plan;
        }
    }
}

impl Method for LaneGreedy {
    fn run(&mut self, sim: &mut Sim, lower: &mut dyn LowerLayer) -> MethodReport {
        let inst = sim.inst;
        let mut env = Env::new(inst, crate::isac::select::lower_layer(&self.lower), self.cfg);
        let plan = lane_actions(&mut env);
        replay(sim, lower, &plan);
        let mut report = MethodReport::finished();
        let landed = sim.arrival.iter().filter(|a| a.is_some()).count();
        report.notes.push(format!(
            "the lane policy under the learners' masks (lanes {:?}, link reserve {}): {} of {} devices, {landed} of {} UAVs landed",
            env.config().lanes,
            env.config().link_reserve,
            sim.collected.iter().filter(|c| **c).count(),
            inst.devices.len(),
            inst.uavs
        ));
        if landed < inst.uavs {
            report.status =
                RunStatus::GaveUp(format!("the lane policy landed {landed} of {} UAVs within the budget", inst.uavs));
        }
        report
    }
}
