//! Chain-offline (dlrc's link-aware connected planner, beyond the paper):
//! flies Greedy-offline's plan while keeping every chain link inside a
//! leash, a share (`leash`, default 0.9) of the line-of-sight reach of a
//! link under the scenario's ISAC requirements (`links::los_reach`).
//!
//! Each slot it takes the plan flyer's moves and, for every link whose
//! ends would end the slot beyond the leash, holds back the end that pulls
//! away: that UAV turns by the least angle (15-degree steps, up to a full
//! turn back) that keeps it inside the leash, so it slides along the leash
//! instead of stopping; if no heading does, it flies straight at its
//! partner. The moves then pass the safety gate, and each link is checked
//! with the lower layer on the next slot's channel (the Rician draw moves
//! the reach by a few per cent): a link that would still fail closes in,
//! both ends flying towards each other. Hovering cannot repair a link, as
//! the next draw differs; closing in shrinks the gap by up to `2 V tau`.
//!
//! It is the connected reference for DRL-SDR: the same plan as the
//! disconnected Greedy-offline, with the links kept.

use super::greedy_offline::{self, Split};
use super::links::{broken_link, close_in, los_reach, next_gap};
use super::plan::Flyer;
use super::registry::Options;
use super::{Method, MethodReport, RunStatus, collection_radius, dist};
use crate::isac::LowerLayer;
use crate::sim::{Action, Sim};
use num_complex::Complex64 as C;

#[derive(Clone, Debug)]
pub struct ChainOffline {
    /// Share of the line-of-sight reach the links are kept within.
    pub leash: f64,
    pub split: Split,
}

/// Turn steps the leash tries on each side of the planned heading: 12 of
/// 15 degrees reach a full turn back.
const TURN_STEPS: usize = 12;
const TURN_STEP_RAD: f64 = std::f64::consts::PI / 12.0;

impl Method for ChainOffline {
    fn name(&self) -> &'static str {
        "chain-offline"
    }
    fn connected(&self) -> bool {
        true
    }
    fn run(&mut self, sim: &mut Sim, lower: &mut dyn LowerLayer) -> MethodReport {
        let inst = sim.inst;
        let radius: Vec<f64> = (0..inst.devices.len()).map(|i| collection_radius(inst, i, 1.0)).collect();
        let plan = greedy_offline::plan(inst, self.split, &radius);
        let mut report = MethodReport::finished();
        let reach = los_reach(sim, lower);
        let leash = reach.map_or(0.0, |r| self.leash * r);
        match reach {
            Some(r) => report.notes.push(format!(
                "line-of-sight link reach {r:.1} m at the SINR threshold; links kept within {leash:.1} m ({} of it)",
                self.leash
            )),
            None => {
                report.status = RunStatus::GaveUp(
                    "no link meets the ISAC requirements even at 1 m (the sensing beams alone exceed the power cap)"
                        .into(),
                );
            }
        }
        let mut flyer = Flyer::new(sim, &plan, &radius, None);
        let mut actions = vec![Action::HOVER; inst.uavs];
        let mut g = vec![C::new(0.0, 0.0); inst.link.antennas];
        let (mut held, mut closed, mut broken) = (0usize, 0usize, 0usize);
        while !sim.done() {
            flyer.propose(sim, &mut actions);
            if reach.is_some() {
                held += hold_within(sim, &mut actions, leash);
            }
            sim.separate(&mut actions);
            if reach.is_some() {
                let mut tries = 0;
                let mut pulled = [None; crate::limits::MAX_UAVS];
                while let Some(e) = broken_link(sim, lower, &actions, 0.0, &mut g) {
                    tries += 1;
                    if tries > 2 * inst.edges.len().max(1) || !close_in(sim, &mut actions, e, &mut pulled) {
                        break;
                    }
                    closed += 1;
                }
                sim.enforce_safety(&mut actions);
                if broken_link(sim, lower, &actions, 0.0, &mut g).is_some() {
                    broken += 1;
                }
            }
            sim.step(&actions, lower);
        }
        report.notes.push(format!(
            "the leash redirected {held} UAV-slots; {closed} link repairs closed in; {broken} slots with a link left infeasible"
        ));
        report
    }
}

/// Builds Chain-offline from its options (the registry's entry).
pub fn build(o: &Options) -> Box<dyn Method> {
    let split = if o.sym("split") == "nearest" { Split::Nearest } else { Split::Lanes };
    Box::new(ChainOffline { leash: o.num("leash"), split })
}

/// Redirects the moves that would take a link beyond `leash` (see the
/// module doc); returns how many moves it changed. Each pass holds back
/// one end of every overlong link; a held end then closes the gap, so the
/// other end is held in the next pass if the gap still grows.
fn hold_within(sim: &Sim, actions: &mut [Action], leash: f64) -> usize {
    let inst = sim.inst;
    let mut changed_moves = 0;
    for _pass in 0..2 * inst.uavs + 2 {
        let mut changed = false;
        for e in 0..inst.edges.len() {
            if next_gap(sim, actions, e).is_none_or(|gap| gap <= leash) {
                continue;
            }
            let [a, b] = inst.edges[e];
            let flat = |p: [f64; 3]| [p[0], p[1]];
            let now = dist(flat(sim.pos[a]), flat(sim.pos[b]));
            let grow = |u: usize, v: usize| dist(flat(sim.next_position(u, &actions[u])), flat(sim.pos[v])) - now;
            let (u, v) = if grow(a, b) >= grow(b, a) { (a, b) } else { (b, a) };
            let target = flat(sim.next_position(v, &actions[v]));
            actions[u] = within(sim, u, actions[u], target, leash);
            changed = true;
            changed_moves += 1;
        }
        if !changed {
            break;
        }
    }
    changed_moves
}

/// The move of UAV `u` closest in heading to `base` that ends within
/// `leash` of `target`; straight at `target` when none does.
fn within(sim: &Sim, u: usize, base: Action, target: [f64; 2], leash: f64) -> Action {
    let inst = sim.inst;
    let heading = if base.speed_m_s > 0.0 {
        base.heading_rad
    } else {
        let p = sim.pos[u];
        libm::atan2(target[1] - p[1], target[0] - p[0])
    };
    for k in 0..=TURN_STEPS {
        for sgn in [1.0, -1.0] {
            let cand =
                Action { heading_rad: heading + sgn * k as f64 * TURN_STEP_RAD, speed_m_s: inst.speed_m_s, ..base };
            let n = sim.next_position(u, &cand);
            if dist([n[0], n[1]], target) <= leash {
                return cand;
            }
            if k == 0 || k == TURN_STEPS {
                break;
            }
        }
    }
    Action { device: base.device, ..sim.towards(u, target) }
}
