//! Greedy-offline (the paper's baseline, "disconnected"): plan each UAV's
//! devices and their order up front, then fly the plan, collecting each
//! device as soon as its uplink works, and finish at the goal. It keeps the
//! sensing requirement but not the inter-UAV links.
//!
//! Planning: the devices are split among the UAVs (lateral lanes of the
//! corridor, or round-robin nearest neighbour), each UAV's group
//! is ordered by nearest neighbour and improved by 2-opt on the path
//! start -> devices -> goal. Flying: each UAV heads for the point of its
//! next device's collection disk that lies closest to its way onward, so
//! it collects in passing; if interference keeps a device from being
//! collected it closes in on the device itself.

use super::{AIM, Method, collection_radius, dist, ground};
use crate::isac::LowerLayer;
use crate::model::Instance;
use crate::sim::{Action, Sim};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    /// Lateral lanes: devices sorted by their side of the start-goal axis
    /// and cut into equal contiguous groups, one lane per UAV.
    Lanes,
    /// Round-robin nearest neighbour from the start.
    Nearest,
}

#[derive(Clone, Debug)]
pub struct GreedyOffline {
    pub split: Split,
}

impl Method for GreedyOffline {
    fn name(&self) -> &'static str {
        "greedy-offline"
    }
    fn connected(&self) -> bool {
        false
    }
    fn run(&mut self, sim: &mut Sim, lower: &mut dyn LowerLayer) {
        let inst = sim.inst;
        let radius: Vec<f64> = (0..inst.devices.len()).map(|i| collection_radius(inst, i, 1.0)).collect();
        let plan = plan(inst, self.split, &radius);
        fly(sim, lower, &plan, &radius, None);
    }
}

/// Each UAV's devices, in visiting order.
pub fn plan(inst: &Instance, split: Split, radius: &[f64]) -> Vec<Vec<usize>> {
    let m = inst.uavs;
    let n = inst.devices.len();
    let (s, g) = (inst.start_m, inst.goal_m);
    let axis = [g[0] - s[0], g[1] - s[1]];
    let alen2 = (axis[0] * axis[0] + axis[1] * axis[1]).max(1e-12);
    let proj = |i: usize| {
        let p = ground(inst, i);
        ((p[0] - s[0]) * axis[0] + (p[1] - s[1]) * axis[1]) / alen2
    };
    let mut groups: Vec<Vec<usize>> = vec![Vec::new(); m];
    match split {
        Split::Lanes => {
            // Every UAV flies the whole corridor, so cutting it along the
            // axis would waste flight; lanes across it share the detours.
            let side = |i: usize| {
                let p = ground(inst, i);
                ((p[0] - s[0]) * axis[1] - (p[1] - s[1]) * axis[0]) / alen2.sqrt()
            };
            let mut by_side: Vec<usize> = (0..n).collect();
            by_side.sort_by(|&a, &b| side(a).total_cmp(&side(b)).then(a.cmp(&b)));
            for (k, &i) in by_side.iter().enumerate() {
                groups[k * m / n.max(1)].push(i);
            }
            for gr in &mut groups {
                gr.sort_by(|&a, &b| proj(a).total_cmp(&proj(b)).then(a.cmp(&b)));
            }
        }
        Split::Nearest => {
            let mut left: Vec<usize> = (0..n).collect();
            let mut cursor = vec![s; m];
            let mut k = 0;
            while !left.is_empty() {
                let u = k % m;
                let (j, _) = left
                    .iter()
                    .enumerate()
                    .map(|(j, &i)| (j, (dist(cursor[u], ground(inst, i)) - radius[i]).max(0.0)))
                    .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
                    .expect("non-empty");
                let i = left.remove(j);
                cursor[u] = ground(inst, i);
                groups[u].push(i);
                k += 1;
            }
        }
    }
    for gr in &mut groups {
        two_opt(inst, gr, radius);
    }
    groups
}

/// Length of start -> devices (each shortened by its radius) -> goal.
fn route_len(inst: &Instance, order: &[usize], radius: &[f64]) -> f64 {
    let mut p = inst.start_m;
    let mut len = 0.0;
    for &i in order {
        let q = ground(inst, i);
        len += (dist(p, q) - AIM * radius[i]).max(0.0);
        p = q;
    }
    len + dist(p, inst.goal_m)
}

fn two_opt(inst: &Instance, order: &mut [usize], radius: &[f64]) {
    let n = order.len();
    if n < 3 {
        return;
    }
    let mut best = route_len(inst, order, radius);
    let mut improved = true;
    let mut rounds = 0;
    while improved && rounds < 50 {
        improved = false;
        rounds += 1;
        for i in 0..n - 1 {
            for j in i + 1..n {
                order[i..=j].reverse();
                let l = route_len(inst, order, radius);
                if l + 1e-9 < best {
                    best = l;
                    improved = true;
                } else {
                    order[i..=j].reverse();
                }
            }
        }
    }
}

/// The point to head for: towards `anchor` (the next device or the goal)
/// straight through device `i`'s disk of radius `r` when the segment
/// crosses it, otherwise the disk point closest to the segment.
fn aim_point(p: [f64; 2], c: [f64; 2], r: f64, anchor: [f64; 2]) -> [f64; 2] {
    let (dx, dy) = (anchor[0] - p[0], anchor[1] - p[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 { (((c[0] - p[0]) * dx + (c[1] - p[1]) * dy) / l2).clamp(0.0, 1.0) } else { 0.0 };
    let q = [p[0] + t * dx, p[1] + t * dy];
    let d = dist(q, c);
    if d <= r {
        // The segment passes through the disk: go to where it enters it
        // no further than the closest point (collection happens on the way).
        return q;
    }
    [c[0] + (q[0] - c[0]) * r / d, c[1] + (q[1] - c[1]) * r / d]
}

/// Flies the plan slot by slot through the simulator. With `pass`, each
/// device's pass point (inside its collection disk) is the aim instead of
/// the greedy aim point.
pub fn fly(sim: &mut Sim, lower: &mut dyn LowerLayer, plan: &[Vec<usize>], radius: &[f64], pass: Option<&[[f64; 2]]>) {
    let inst = sim.inst;
    let m = inst.uavs;
    let mut queue: Vec<std::collections::VecDeque<usize>> = plan.iter().map(|p| p.iter().copied().collect()).collect();
    let mut stuck = vec![0usize; m];
    let budget_slots = (inst.mission_budget_s / inst.slot_s).floor() as usize;
    let mut actions = vec![Action::HOVER; m];
    let mut sched = vec![None; m];
    while !sim.done() {
        let t = sim.t;
        for u in 0..m {
            if !sim.active(u) {
                actions[u] = Action::HOVER;
                sched[u] = None;
                continue;
            }
            let here = [sim.pos[u][0], sim.pos[u][1]];
            // Drop collected targets; abandon the rest when time runs out.
            while queue[u].front().is_some_and(|&i| sim.collected[i]) {
                queue[u].pop_front();
                stuck[u] = 0;
            }
            let to_goal = (dist(here, inst.goal_m) / inst.step_m()).ceil() as usize;
            let limit = budget_slots.min(inst.slots);
            if t + to_goal + 1 >= limit {
                queue[u].clear();
            }
            // Schedule the best collectable device of this UAV's own list.
            sched[u] = queue[u]
                .iter()
                .copied()
                .filter(|&i| !sim.collected[i])
                .map(|i| (i, sim.uplink_sinr(u, i as u32, &[])))
                .filter(|&(_, s)| s >= inst.md_sinr_threshold)
                .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                .map(|(i, _)| i as u32);
            actions[u] = match queue[u].front().copied() {
                None => sim.towards(u, inst.goal_m),
                Some(i) => {
                    let c = ground(inst, i);
                    let anchor = queue[u].get(1).map(|&j| ground(inst, j)).unwrap_or(inst.goal_m);
                    let r = AIM * radius[i];
                    let aim = pass.map(|p| p[i]);
                    if let Some(p) = aim.filter(|p| dist(here, *p) > inst.step_m()) {
                        sim.towards(u, p)
                    } else if dist(here, c) <= r || aim.is_some() {
                        // In range but not collected (interference): close in.
                        stuck[u] += 1;
                        if stuck[u] > 30 || dist(here, c) < inst.step_m() {
                            if stuck[u] > 30 {
                                queue[u].pop_front();
                            }
                            Action::HOVER
                        } else {
                            sim.towards(u, c)
                        }
                    } else {
                        sim.towards(u, aim_point(here, c, r, anchor))
                    }
                }
            };
        }
        sim.resolve_schedule(&mut sched);
        for u in 0..m {
            actions[u].device = sched[u];
        }
        sim.separate(&mut actions);
        sim.step(&actions, lower);
    }
}
