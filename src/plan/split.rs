//! The split of the devices among the UAVs and each UAV's visiting order:
//! lateral lanes of the corridor or a round-robin nearest-neighbour split,
//! each group ordered along the axis (or by nearest neighbour) and
//! improved by 2-opt on the path start -> devices -> goal, priced in O(1)
//! per move. Greedy-offline flies it as it is, chain-offline on a leash,
//! the MILP and the search methods start from it, and the MDP's lanes are
//! its groups.

use super::{AIM, dist, ground};
use crate::model::Instance;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    /// Lateral lanes: devices sorted by their side of the start-goal axis
    /// and cut into equal contiguous groups, one lane per UAV.
    Lanes,
    /// Round-robin nearest neighbour from the start.
    Nearest,
}

/// Rounds of 2-opt at most: each round is `O(n^2)` route evaluations, and
/// on the paper's instances it settles within a handful; the cap bounds
/// the worst case on large device sets.
pub const TWO_OPT_ROUNDS: usize = 50;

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
            for (i, &l) in lanes(inst).iter().enumerate() {
                groups[l].push(i);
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

/// The lane of every device: the devices sorted by their signed offset
/// from the start-goal axis and cut into one equal contiguous group per
/// UAV (ties by index), lane 0 on the left of the axis. Every UAV flies
/// the whole corridor, so cutting it along the axis would waste flight;
/// lanes across it share the detours.
pub fn lanes(inst: &Instance) -> Vec<usize> {
    let (s, g) = (inst.start_m, inst.goal_m);
    let axis = [g[0] - s[0], g[1] - s[1]];
    let alen2 = (axis[0] * axis[0] + axis[1] * axis[1]).max(1e-12);
    let side = |i: usize| {
        let p = ground(inst, i);
        ((p[0] - s[0]) * axis[1] - (p[1] - s[1]) * axis[0]) / alen2.sqrt()
    };
    let n = inst.devices.len();
    let m = inst.uavs.max(1);
    let mut by_side: Vec<usize> = (0..n).collect();
    by_side.sort_by(|&a, &b| side(a).total_cmp(&side(b)).then(a.cmp(&b)));
    let mut lane = vec![0; n];
    for (k, &i) in by_side.iter().enumerate() {
        lane[i] = k * m / n.max(1);
    }
    lane
}

/// The lane of every device under `split`: the UAV whose route of the
/// plan visits it.
pub fn lanes_of(inst: &Instance, split: Split, radius: &[f64]) -> Vec<usize> {
    if split == Split::Lanes {
        return lanes(inst);
    }
    let mut lane = vec![0; inst.devices.len()];
    for (u, route) in plan(inst, split, radius).iter().enumerate() {
        for &i in route {
            if let Some(l) = lane.get_mut(i) {
                *l = u;
            }
        }
    }
    lane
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

/// The legs of a route, for O(1) evaluation of a 2-opt reversal. Legs are
/// directed (a leg is shortened by its *destination's* radius), so a
/// reversed segment is priced by its backward legs: prefix sums of both
/// directions make each candidate O(1), and only an accepted move costs
/// O(n). A round is O(n^2), not O(n^3) as with a full re-evaluation.
struct Legs {
    /// Positions: start, the devices in order, goal.
    pos: Vec<[f64; 2]>,
    /// Radii shortening a leg into each position (0 at the start and goal).
    rad: Vec<f64>,
    /// `fwd[k]`: sum of forward legs before position k (`pos[j] -> pos[j+1]`, j < k).
    fwd: Vec<f64>,
    /// `bwd[k]`: sum of backward legs (`pos[j+1] -> pos[j]`, j < k).
    bwd: Vec<f64>,
}

impl Legs {
    fn leg(&self, a: usize, b: usize) -> f64 {
        (dist(self.pos[a], self.pos[b]) - AIM * self.rad[b]).max(0.0)
    }
    fn build(inst: &Instance, order: &[usize], radius: &[f64], legs: &mut Legs) {
        legs.pos.clear();
        legs.rad.clear();
        legs.pos.push(inst.start_m);
        legs.rad.push(0.0);
        for &i in order {
            legs.pos.push(ground(inst, i));
            legs.rad.push(radius[i]);
        }
        legs.pos.push(inst.goal_m);
        legs.rad.push(0.0);
        let n = legs.pos.len();
        legs.fwd.clear();
        legs.bwd.clear();
        legs.fwd.push(0.0);
        legs.bwd.push(0.0);
        for k in 0..n - 1 {
            let f = legs.leg(k, k + 1);
            let b = legs.leg(k + 1, k);
            legs.fwd.push(legs.fwd[k] + f);
            legs.bwd.push(legs.bwd[k] + b);
        }
    }
    /// Change in length from reversing devices `i..=j` (0-based in the order).
    fn delta(&self, i: usize, j: usize) -> f64 {
        // Devices i..=j sit at positions i+1..=j+1.
        let (a, b) = (i + 1, j + 1);
        let old = self.fwd[b + 1] - self.fwd[a - 1];
        let inner = self.bwd[b] - self.bwd[a];
        let new = self.leg(a - 1, b) + inner + self.leg(a, b + 1);
        new - old
    }
}

/// Each route improved by 2-opt on its path length (as the planners'
/// orders are), its devices kept: the same UAV serves them, in a better
/// order where one is found.
pub fn polish(inst: &Instance, routes: &[Vec<usize>], radius: &[f64]) -> Vec<Vec<usize>> {
    let mut out = routes.to_vec();
    for r in &mut out {
        two_opt(inst, r, radius);
    }
    out
}

fn two_opt(inst: &Instance, order: &mut [usize], radius: &[f64]) {
    let n = order.len();
    if n < 3 {
        return;
    }
    let mut legs = Legs { pos: Vec::new(), rad: Vec::new(), fwd: Vec::new(), bwd: Vec::new() };
    Legs::build(inst, order, radius, &mut legs);
    let mut improved = true;
    let mut rounds = 0;
    while improved && rounds < TWO_OPT_ROUNDS {
        improved = false;
        rounds += 1;
        for i in 0..n - 1 {
            for j in i + 1..n {
                if legs.delta(i, j) < -1e-9 {
                    order[i..=j].reverse();
                    Legs::build(inst, order, radius, &mut legs);
                    improved = true;
                }
            }
        }
    }
    debug_assert!((legs.fwd[n + 1] - route_len(inst, order, radius)).abs() < 1e-6);
}
