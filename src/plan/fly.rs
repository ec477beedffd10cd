//! The plan every offline method produces and the flyer they share: per
//! UAV an ordered list of devices (and, optionally, a pass point per
//! device inside its collection disk), flown slot by slot through the
//! simulator, collecting each device as soon as its uplink works and
//! finishing at the goal. Greedy-offline, PSO and GA (and the MILP's route
//! model, when it exists) fly their plans through [`fly`].

use super::disk::in_time;
use super::{AIM, dist, ground};
use crate::isac::LowerLayer;
use crate::sim::{Action, Sim};

/// A complete offline plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Per UAV, the devices in visiting order.
    pub routes: Vec<Vec<usize>>,
    /// Per device (by id), where its UAV passes: `c + rho * 0.8 r (cos th, sin th)`.
    pub angle: Vec<f64>,
    pub rho: Vec<f64>,
    /// Pass each device where the way onward crosses its disk, as
    /// Greedy-offline flies (`angle` and `rho` then unused).
    pub adaptive: bool,
    /// Explicit pass points per device (by id), the SOCP's
    /// (`plan::pass`): they override `angle`, `rho` and `adaptive`.
    pub pass: Option<Vec<[f64; 2]>>,
}

/// Slots a UAV spends inside a device's aimed disk without collecting it
/// (interference from the other UAVs' devices) before it gives the device
/// up: 30 s at the paper's 1 s slots, long enough for the interferers to
/// move on at 20 m/s (600 m), short enough not to burn the budget.
pub const STUCK_SLOTS: usize = 30;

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
    let mut flyer = Flyer::new(sim, plan, radius, pass);
    let mut actions = vec![Action::HOVER; sim.inst.uavs];
    while !sim.done() {
        flyer.propose(sim, &mut actions);
        sim.separate(&mut actions);
        sim.step(&actions, lower);
    }
}

/// The plan flyer's state: what is left of each UAV's route and how long
/// it has been stuck at its current device. [`fly`] drives it; a method
/// that adjusts the proposed moves before they are committed (the
/// link-aware `chain-offline`) drives it itself.
pub struct Flyer<'p> {
    queue: Vec<std::collections::VecDeque<usize>>,
    stuck: Vec<usize>,
    sched: Vec<Option<u32>>,
    radius: &'p [f64],
    pass: Option<&'p [[f64; 2]]>,
    budget_slots: usize,
}

impl<'p> Flyer<'p> {
    pub fn new(sim: &Sim, plan: &[Vec<usize>], radius: &'p [f64], pass: Option<&'p [[f64; 2]]>) -> Self {
        let inst = sim.inst;
        Flyer {
            queue: plan.iter().map(|p| p.iter().copied().collect()).collect(),
            stuck: vec![0; inst.uavs],
            sched: vec![None; inst.uavs],
            radius,
            pass,
            budget_slots: inst.budget_slots(),
        }
    }

    /// Whether UAV `u` has devices of its route left.
    pub fn has_work(&self, u: usize) -> bool {
        !self.queue[u].is_empty()
    }

    /// The moves (and the devices scheduled) that follow the plan in this
    /// slot, before the safety gate.
    pub fn propose(&mut self, sim: &Sim, actions: &mut [Action]) {
        let inst = sim.inst;
        let m = inst.uavs;
        let (queue, stuck, sched, radius) = (&mut self.queue, &mut self.stuck, &mut self.sched, self.radius);
        let t = sim.t;
        // The devices first: what each UAV collects in this slot, resolved
        // against the others' interference, so that a UAV collecting its
        // next device now already heads for the one after it.
        for u in 0..m {
            if !sim.active(u) {
                sched[u] = None;
                continue;
            }
            let here = [sim.pos[u][0], sim.pos[u][1]];
            // Drop collected targets, and each target that no flight from
            // here can still collect and land in time (the others stay,
            // however little time is left: see [`in_time`]).
            while queue[u].front().is_some_and(|&i| sim.collected[i]) {
                queue[u].pop_front();
                stuck[u] = 0;
            }
            let left = self.budget_slots.saturating_sub(t);
            // (A device with no disk of its own, heard only from a ring
            // around it, is kept: the ring may lie on the way.)
            queue[u].retain(|&i| radius[i] <= 0.0 || in_time(inst, here, ground(inst, i), radius[i], left));
            // Schedule the best collectable device of this UAV's own list.
            sched[u] = queue[u]
                .iter()
                .copied()
                .filter(|&i| !sim.collected[i])
                .map(|i| (i, sim.uplink_sinr(u, i as u32, &[])))
                .filter(|&(_, s)| s >= inst.md_sinr_threshold)
                .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                .map(|(i, _)| i as u32);
        }
        sim.resolve_schedule(sched);
        for u in 0..m {
            if !sim.active(u) {
                actions[u] = Action::HOVER;
                continue;
            }
            let here = [sim.pos[u][0], sim.pos[u][1]];
            // The front device is collected in this slot (the schedule is
            // resolved, and the simulator collects at these positions): the
            // next one is already the target (the queue drops the front in
            // the next slot, once it is collected).
            let now = queue[u].front().is_some_and(|&i| sched[u] == Some(i as u32));
            if now {
                stuck[u] = 0;
            }
            let mut ahead = queue[u].iter().copied().skip(usize::from(now)).filter(|&i| !sim.collected[i]);
            let target = ahead.next();
            let after = ahead.next();
            actions[u] = match target {
                None => sim.towards(u, inst.goal_m),
                Some(i) => {
                    let c = ground(inst, i);
                    let anchor = after.map(|j| ground(inst, j)).unwrap_or(inst.goal_m);
                    let r = AIM * radius[i];
                    let aim = self.pass.map(|p| p[i]);
                    let step = inst.step_m();
                    if let Some(p) = aim.filter(|p| dist(here, *p) > step) {
                        sim.towards(u, p)
                    } else if dist(here, c) <= r || aim.is_some() {
                        // In range but not collected (interference): close in.
                        stuck[u] += 1;
                        if stuck[u] > STUCK_SLOTS {
                            // Given up: the next device starts afresh.
                            queue[u].pop_front();
                            stuck[u] = 0;
                            Action::HOVER
                        } else if dist(here, c) < step && dist(here, c) <= radius[i] {
                            // Inside the disk: wait for the interferers.
                            Action::HOVER
                        } else {
                            land_on(sim, u, c)
                        }
                    } else if radius[i] > 0.0 && radius[i] < step {
                        // A disk narrower than a step: end a move on it.
                        land_on(sim, u, aim_point(here, c, r, anchor))
                    } else {
                        sim.towards(u, aim_point(here, c, r, anchor))
                    }
                }
            };
        }
        for u in 0..m {
            if sim.active(u) {
                actions[u] = homeward(sim, u, actions[u], self.budget_slots.saturating_sub(t));
            }
            actions[u].device = sched[u];
        }
    }
}

/// The move of UAV `u` towards `x` that ends a later move exactly on it:
/// straight at it from two steps or more, and from nearer the full step
/// that ends one step from `x` (the next move then lands on it; speeds stay
/// in {0, V}).
fn land_on(sim: &Sim, u: usize, x: [f64; 2]) -> Action {
    let step = sim.inst.step_m();
    let p = sim.pos[u];
    let d = dist([p[0], p[1]], x);
    if d >= 2.0 * step || (d - step).abs() <= 1e-9 * step || d <= 1e-9 {
        return sim.towards(u, x);
    }
    // The triangle here, end, x with sides step, step and d.
    let turn = libm::acos((0.5 * d / step).min(1.0));
    let a = sim.towards(u, x);
    Action { heading_rad: a.heading_rad + turn, ..a }
}

/// `a`, unless after it the goal is more steps away than the slots left
/// after this one: then the move straight at the goal, so that a UAV that
/// can still land in time always does (whatever its plan asked; `left`
/// counts this slot).
fn homeward(sim: &Sim, u: usize, a: Action, left: usize) -> Action {
    let inst = sim.inst;
    let end = sim.next_position(u, &a);
    let after = left.saturating_sub(1) as f64 * inst.step_m();
    if dist([end[0], end[1]], inst.goal_m) <= after * (1.0 + 1e-12) + 1e-9 {
        return a;
    }
    sim.towards(u, inst.goal_m)
}
