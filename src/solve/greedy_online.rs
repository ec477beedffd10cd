//! Greedy-online (the paper's "Greedy & SDR" baseline, connected): decides
//! slot by slot. Each UAV heads for the nearest uncollected device that no
//! other UAV is targeting, aiming at the nearest point of its collection
//! disk; schedules the best collectable device each slot; and heads for
//! the goal when nothing is left or the time budget requires it. Before
//! committing the moves it checks every chain link at the positions the
//! moves lead to (with the channel of the next slot) through the lower
//! layer; when a move would break a link, the UAV tries other headings and
//! otherwise hovers.

use super::registry::Options;
use super::{AIM, Method, MethodReport, collection_radius, dist, ground};
use crate::isac::{LinkProblem, LowerLayer};
use crate::model::dist2;
use crate::sim::{Action, Sim};
use num_complex::Complex64 as C;

#[derive(Clone, Debug)]
pub struct GreedyOnline {
    pub headings_tried: usize,
}

impl Method for GreedyOnline {
    fn name(&self) -> &'static str {
        "greedy-online"
    }
    fn connected(&self) -> bool {
        true
    }
    fn run(&mut self, sim: &mut Sim, lower: &mut dyn LowerLayer) -> MethodReport {
        let inst = sim.inst;
        let m = inst.uavs;
        let radius: Vec<f64> = (0..inst.devices.len()).map(|i| collection_radius(inst, i, 1.0)).collect();
        let budget_slots = ((inst.mission_budget_s / inst.slot_s).floor() as usize).min(inst.slots);
        let mut target: Vec<Option<usize>> = vec![None; m];
        let mut stuck = vec![0usize; m];
        let mut actions = vec![Action::HOVER; m];
        let mut sched = vec![None; m];
        let mut g = vec![C::new(0.0, 0.0); inst.link.antennas];
        while !sim.done() {
            let t = sim.t;
            for u in 0..m {
                if !sim.active(u) {
                    actions[u] = Action::HOVER;
                    target[u] = None;
                    continue;
                }
                let here = [sim.pos[u][0], sim.pos[u][1]];
                let to_goal = (dist(here, inst.goal_m) / inst.step_m()).ceil() as usize;
                let late = t + to_goal + 2 >= budget_slots;
                if target[u].is_some_and(|i| sim.collected[i]) || late {
                    target[u] = None;
                    stuck[u] = 0;
                }
                if target[u].is_none() && !late {
                    // nearest uncollected device no other UAV targets
                    target[u] = (0..inst.devices.len())
                        .filter(|&i| !sim.collected[i] && !target.contains(&Some(i)))
                        .map(|i| (i, (dist(here, ground(inst, i)) - AIM * radius[i]).max(0.0)))
                        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
                        .map(|(i, _)| i);
                }
                actions[u] = match target[u] {
                    None => sim.towards(u, inst.goal_m),
                    Some(i) => {
                        let c = ground(inst, i);
                        let r = AIM * radius[i];
                        let d = dist(here, c);
                        if d <= r {
                            stuck[u] += 1;
                            if stuck[u] > GIVE_UP_SLOTS {
                                target[u] = None;
                            }
                            if d < inst.step_m() { Action::HOVER } else { sim.towards(u, c) }
                        } else {
                            let p = [c[0] + (here[0] - c[0]) * r / d, c[1] + (here[1] - c[1]) * r / d];
                            sim.towards(u, p)
                        }
                    }
                };
            }
            // Schedule: each UAV its best collectable uncollected device.
            for u in 0..m {
                sched[u] = if sim.active(u) {
                    (0..inst.devices.len())
                        .filter(|&i| !sim.collected[i])
                        .map(|i| (i, sim.uplink_sinr(u, i as u32, &[])))
                        .filter(|&(_, s)| s >= inst.md_sinr_threshold)
                        .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                        .map(|(i, _)| i as u32)
                } else {
                    None
                };
                // two UAVs on one device: the later one looks for another
                if let Some(i) = sched[u] {
                    if (0..u).any(|k| sched[k] == Some(i)) {
                        sched[u] = None;
                    }
                }
            }
            sim.resolve_schedule(&mut sched);
            for u in 0..m {
                actions[u].device = sched[u];
            }
            sim.separate(&mut actions);
            self.keep_links(sim, lower, &mut actions, &mut g);
            // The link repair may undo a separation turn: the final gate.
            sim.enforce_safety(&mut actions);
            sim.step(&actions, lower);
        }
        MethodReport::finished()
    }
}

/// Builds Greedy-online from its options (the registry's entry).
pub fn build(o: &Options) -> Box<dyn Method> {
    Box::new(GreedyOnline { headings_tried: o.int("headings_tried").max(1) })
}

/// Slots inside a target's aimed disk without collecting it before the
/// target is dropped for another: 20 s at 1 s slots. Online targeting
/// re-plans every slot, so it gives up sooner than the offline flyer's
/// `plan::STUCK_SLOTS`.
pub const GIVE_UP_SLOTS: usize = 20;

impl GreedyOnline {
    /// Whether every chain link holds at the positions after `actions`.
    fn links_hold(sim: &Sim, lower: &mut dyn LowerLayer, actions: &[Action], g: &mut [C]) -> Option<usize> {
        let inst = sim.inst;
        let next: Vec<[f64; 3]> = (0..inst.uavs).map(|u| sim.next_position(u, &actions[u])).collect();
        let goal = inst.goal3();
        for (e, &[a, b]) in inst.edges.iter().enumerate() {
            // A UAV that lands with this move needs no link afterwards.
            let lands = |u: usize| !sim.active(u) || dist2(next[u], goal) <= 1e-12;
            if lands(a) || lands(b) {
                continue;
            }
            let d = dist2(next[a], next[b]).sqrt();
            inst.link.effective_channel(e, sim.t + 1, d, g);
            let p = LinkProblem { channel: Some(g), ..sim.sensing_problem() };
            if !lower.solve(&p).feasible {
                return Some(e);
            }
        }
        None
    }

    /// Turns or stops moves that would break a link in the next slot.
    fn keep_links(&self, sim: &Sim, lower: &mut dyn LowerLayer, actions: &mut [Action], g: &mut [C]) {
        let inst = sim.inst;
        let mut guard = 0;
        while let Some(e) = Self::links_hold(sim, lower, actions, g) {
            guard += 1;
            if guard > 4 * inst.uavs {
                break;
            }
            let [a, b] = inst.edges[e];
            // Move the end that is drifting away: the one whose move grows the gap more.
            let gap = |u: usize, act: &Action, other: [f64; 3]| dist2(sim.next_position(u, act), other).sqrt();
            let (pa, pb) = (sim.pos[a], sim.pos[b]);
            let grow_a = gap(a, &actions[a], pb) - dist2(pa, pb).sqrt();
            let grow_b = gap(b, &actions[b], pa) - dist2(pa, pb).sqrt();
            let u = if grow_a >= grow_b { a } else { b };
            let v = if u == a { b } else { a };
            let base = actions[u];
            let mut fixed = false;
            for k in 1..=self.headings_tried {
                let turn = (k as f64 / self.headings_tried as f64) * std::f64::consts::PI;
                for sgn in [1.0, -1.0] {
                    let cand = Action { heading_rad: base.heading_rad + sgn * turn, speed_m_s: inst.speed_m_s, ..base };
                    let mut trial = actions.to_vec();
                    trial[u] = cand;
                    if gap(u, &cand, sim.pos[v]) < dist2(pa, pb).sqrt() + inst.step_m()
                        && Self::links_hold(sim, lower, &trial, g) != Some(e)
                    {
                        actions[u] = cand;
                        fixed = true;
                        break;
                    }
                }
                if fixed {
                    break;
                }
            }
            if !fixed {
                actions[u] = Action { device: base.device, ..Action::HOVER };
                if Self::links_hold(sim, lower, actions, g) == Some(e) {
                    // both ends hover: the distance stays as it is now
                    actions[v] = Action { device: actions[v].device, ..Action::HOVER };
                }
            }
        }
    }
}
