//! The lane prior of the MDP without learning (`Env::lane_action`, the
//! `lane-greedy` method): every UAV always flies "nearest device of my
//! lane" at speed V and collects whatever it can, under the masks, on the
//! paper's corridor for M = 1..5 and each lane rule. Prints the energy,
//! devices, landings and link-slots lost.
//!
//!     cargo run --release --example lane_prior
#![allow(clippy::disallowed_methods, clippy::disallowed_macros)]

use dlrc::env::{AgentAction, Env, EnvConfig, LaneRule};

fn main() {
    for m in 1..=5 {
        let text = format!(
            "import \"std/paper/xie2026\"\nscenario lanes extends xie2026.baseline {{ fleet {{ uavs {m} }} }}\n"
        );
        let out = dlrc::compile_source("lanes.dlr", &text, &dlrc::source::MemoryLoader::default(), &[]);
        let ir = &out.instances[0];
        let inst = dlrc::model::Instance::from_ir(ir);
        for rule in [LaneRule::Lateral, LaneRule::Nearest, LaneRule::Best] {
            let cfg = EnvConfig { lanes: rule, ..EnvConfig::default() };
            let started = std::time::Instant::now();
            let mut env = Env::new(&inst, dlrc::methods::lower_layer(ir), cfg);
            let built = started.elapsed().as_secs_f64();
            let [nd, nh, ns] = env.heads();
            let (mut d, mut h, mut s) = (vec![false; nd], vec![false; nh], vec![false; ns]);
            let mut broken = 0;
            loop {
                let mut joint: Vec<AgentAction> = Vec::new();
                for u in 0..m {
                    let a = env.lane_action(u, &joint, &mut d, &mut h, &mut s);
                    joint.push(a);
                }
                let o = env.step(&joint);
                broken += env.sim().links.iter().flatten().filter(|l| !l.outcome.feasible).count();
                if o.done || o.truncated {
                    break;
                }
            }
            let sim = env.sim();
            println!(
                "M={m} {rule:?}: {:.0} J, {} devices, {} landed, {broken} link-slots lost, slot {} (env built in {built:.2} s)",
                sim.energy_j.iter().sum::<f64>(),
                sim.collected.iter().filter(|c| **c).count(),
                sim.arrival.iter().filter(|a| a.is_some()).count(),
                sim.t
            );
        }
    }
}
