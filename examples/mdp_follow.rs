//! Chain-offline's own plan flown through the learners' MDP: each UAV
//! picks, at every decision of the tour head, the next device of its
//! route in chain-offline's plan (Greedy-offline's split, each split
//! tried, 2-opt orders) when the masks offer it, else what the lane
//! prior would pick; the env's flyer does the rest (its one-step
//! lookahead aims, the link mask's detours). It separates what DRL-SDR
//! loses in its action abstraction (the flyer) from what it loses in
//! learning: a learned policy at or below this number has learned as good
//! a tour as the reference's, flown the MDP's way.
//!
//!     cargo run --release --example mdp_follow -- scenarios/paper/table3.dlr \
//!         "fleet.uavs=sweep [1, 2, 3, 4, 5]" "devices.count.seed=sweep [7, 8, 9]"
#![allow(clippy::disallowed_methods, clippy::disallowed_macros)]

use dlrc::catalogue::{Options, method};
use dlrc::env::{AgentAction, Env};
use dlrc::methods::mappo::train::TrainConfig;
use dlrc::model::Instance;
use dlrc::plan::split::{Split, plan};
use dlrc::sim::Sim;

struct Fs;
impl dlrc::source::Loader for Fs {
    fn load(&self, p: &str) -> Result<String, dlrc::source::LoadError> {
        std::fs::read_to_string(p).map_err(|_| dlrc::source::LoadError::NotFound)
    }
}

/// Flies `routes` through `env`'s tour head; returns (energy J, devices,
/// landed, decisions off the route).
fn follow(env: &mut Env<'_>, routes: &[Vec<usize>]) -> (f64, usize, usize, usize) {
    env.reset();
    let m = env.agents();
    let [nd, nh, ns] = env.heads();
    let (mut d, mut h, mut s) = (vec![false; nd], vec![false; nh], vec![false; ns]);
    let first = env.instance().headings.max(1);
    let mut off = 0;
    let mut joint: Vec<AgentAction> = Vec::with_capacity(m);
    loop {
        joint.clear();
        for (u, route) in routes.iter().enumerate().take(m) {
            let lane = env.lane_action(u, &joint, &mut d, &mut h, &mut s);
            let next = route.iter().find(|&&i| !env.sim().collected[i]).copied();
            let pick = next.and_then(|n| {
                env.candidates(u)
                    .iter()
                    .enumerate()
                    .find(|(j, c)| c.map(|x| x.0 as usize) == Some(n) && h[first + j])
                    .map(|(j, _)| (first + j) as u32)
            });
            if next.is_some() && pick.is_none() && env.committed(u).is_none() {
                off += 1;
            }
            joint.push(AgentAction { heading: pick.unwrap_or(lane.heading), ..lane });
        }
        let o = env.step(&joint);
        if o.done || o.truncated {
            break;
        }
    }
    let sim = env.sim();
    (
        sim.energy_j.iter().sum(),
        sim.collected.iter().filter(|c| **c).count(),
        sim.arrival.iter().filter(|a| a.is_some()).count(),
        off,
    )
}

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| "scenarios/paper/table3.dlr".into());
    let sets: Vec<dlrc::sema::Override> = match args.map(|a| dlrc::sema::Override::parse(&a)).collect() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let out = dlrc::compile(&path, &Fs, &sets);
    if out.has_errors() {
        eprintln!("error: {path} does not compile (run `dlrc check {path}`)");
        std::process::exit(1);
    }
    println!(
        "| instance | chain-offline | its plan through the MDP (lanes split) | (nearest split) | best, vs chain-offline |"
    );
    println!("|---|---|---|---|---|");
    for ir in &out.instances {
        let inst = Instance::from_ir(ir);
        let spec = method("mappo").expect("mappo is registered");
        let cfg = TrainConfig::from_options(&Options { spec, values: ir.solver.options.get("mappo") }, ir.seed);
        let mut env = Env::new(&inst, dlrc::methods::lower_layer(ir), cfg.env);
        let radius = dlrc::plan::Radii::of(&inst);
        let mut cells = Vec::new();
        let mut best: Option<f64> = None;
        for split in [Split::Lanes, Split::Nearest] {
            let (e, dev, landed, off) = follow(&mut env, &plan(&inst, split, &radius));
            if dev == inst.devices.len() && landed == inst.uavs {
                best = Some(best.map_or(e, |b| b.min(e)));
            }
            cells.push(format!("{:.1} kJ ({dev} MDs, {landed} landed, {off} off the route)", e / 1e3));
        }
        let mut sim = Sim::new(&inst);
        let mut lower = dlrc::methods::lower_layer(ir);
        match dlrc::methods::method(ir, "chain-offline") {
            Ok(mut co) => {
                co.run(&mut sim, lower.as_mut());
            }
            Err(e) => {
                eprintln!("error: chain-offline: {e:?}");
                std::process::exit(2);
            }
        }
        let co: f64 = sim.energy_j.iter().sum();
        let vs = best.map_or("-".into(), |b| format!("{:.1} kJ, {:+.1} %", b / 1e3, 100.0 * (b / co - 1.0)));
        println!("| {} | {:.1} kJ | {} | {} | {vs} |", dlrc::runs::label_of(ir), co / 1e3, cells[0], cells[1]);
    }
}
