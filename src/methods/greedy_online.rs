//! Greedy-online (the paper's "Greedy & SDR" baseline, connected): decides
//! slot by slot. Each UAV heads for the nearest uncollected device that no
//! other UAV is targeting, aiming at the nearest point of its collection
//! disk; schedules the best collectable device each slot; and heads for
//! the goal when nothing is left or the time budget requires it; a UAV with
//! nothing left stays near the closest chain neighbour that still works
//! (flying home would stretch the chain and hold that neighbour back). Before
//! committing the moves it checks every chain link at the positions the
//! moves lead to (with the channel of the next slot) through the lower
//! layer; when a move would break a link, the UAV tries other headings and
//! otherwise both ends of the link close in.

use super::method::Method;
use crate::catalogue::Options;
use crate::isac::LowerLayer;
use crate::model::dist2;
use crate::outcome::{MethodReport, RunStatus};
use crate::plan::links::{broken_link, close_in, los_reach};
use crate::plan::{AIM, Radii, dist, ground};
use crate::sim::{Action, Sim};
use num_complex::Complex64 as C;

#[derive(Clone, Debug)]
pub struct GreedyOnline {
    pub headings_tried: usize,
    /// The links are checked this much further away than the moves take
    /// them (beyond the paper, which gives no margin: without one the next
    /// slot's Rician draw breaks links the one-slot look-ahead accepted).
    pub reserve: f64,
}

impl Method for GreedyOnline {
    fn run(&mut self, sim: &mut Sim, lower: &mut dyn LowerLayer) -> MethodReport {
        let inst = sim.inst;
        let m = inst.uavs;
        let radius = Radii::of(inst);
        let budget_slots = inst.budget_slots();
        let mut target: Vec<Option<usize>> = vec![None; m];
        let mut stuck = vec![0usize; m];
        let mut actions = vec![Action::HOVER; m];
        let mut sched = vec![None; m];
        let mut g = vec![C::new(0.0, 0.0); inst.link.antennas];
        let mut broken = 0usize;
        let mut late = vec![false; m];
        let escort = los_reach(sim, lower);
        while !sim.done() {
            let t = sim.t;
            for u in 0..m {
                if !sim.active(u) {
                    target[u] = None;
                    continue;
                }
                let here = [sim.pos[u][0], sim.pos[u][1]];
                let to_goal = (dist(here, inst.goal_m) / inst.step_m()).ceil() as usize;
                late[u] = t + to_goal + 2 >= budget_slots;
                if target[u].is_some_and(|i| sim.collected[i]) || late[u] {
                    target[u] = None;
                    stuck[u] = 0;
                }
                if target[u].is_none() && !late[u] {
                    // The nearest uncollected device no other UAV targets,
                    // among those within the links' line-of-sight reach
                    // (less the reserve) of this UAV's chain neighbours where
                    // there are any: a target beyond it would stall the chain.
                    let within = |i: usize| {
                        escort.is_none_or(|r| {
                            let c = ground(inst, i);
                            inst.edges.iter().all(|&[a, b]| {
                                let k = if a == u {
                                    b
                                } else if b == u {
                                    a
                                } else {
                                    return true;
                                };
                                !sim.active(k) || dist(c, [sim.pos[k][0], sim.pos[k][1]]) <= r / (1.0 + self.reserve)
                            })
                        })
                    };
                    let pick = |near: bool| {
                        (0..inst.devices.len())
                            .filter(|&i| !sim.collected[i] && !target.contains(&Some(i)) && (!near || within(i)))
                            .map(|i| (i, (dist(here, ground(inst, i)) - AIM * radius[i]).max(0.0)))
                            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
                            .map(|(i, _)| i)
                    };
                    target[u] = pick(true).or_else(|| pick(false));
                }
            }
            for u in 0..m {
                if !sim.active(u) {
                    actions[u] = Action::HOVER;
                    continue;
                }
                let here = [sim.pos[u][0], sim.pos[u][1]];
                actions[u] = match target[u] {
                    None => match escort
                        .filter(|_| !late[u])
                        .and_then(|r| working_neighbour(sim, &target, u).map(|w| (w, r)))
                    {
                        // Nothing left to target while a chain neighbour still
                        // works: stay with it (flying home would stretch the
                        // chain and hold the neighbour back).
                        Some((w, r)) => {
                            let p = [sim.pos[w][0], sim.pos[w][1]];
                            if dist(here, p) > ESCORT_SHARE * r { sim.towards(u, p) } else { Action::HOVER }
                        }
                        None => sim.towards(u, inst.goal_m),
                    },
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
                if let Some(i) = sched[u]
                    && (0..u).any(|k| sched[k] == Some(i))
                {
                    sched[u] = None;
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
            if broken_link(sim, lower, &actions, 0.0, &mut g).is_some() {
                broken += 1;
            }
            sim.step(&actions, lower);
        }
        let mut report = MethodReport::finished();
        if broken > 0 {
            report
                .notes
                .push(format!("{broken} slots began with a chain link that no turn or closing-in kept feasible"));
        }
        let unlanded: Vec<String> = (0..m).filter(|&u| sim.arrival[u].is_none()).map(|u| (u + 1).to_string()).collect();
        if !unlanded.is_empty() {
            report.status = RunStatus::GaveUp(format!(
                "UAV {} did not reach the goal within the horizon (link repairs held it back)",
                unlanded.join(", ")
            ));
        }
        report
    }
}

/// Builds Greedy-online from its options (the catalogue's entry).
pub fn build(o: &Options) -> Box<dyn Method> {
    Box::new(GreedyOnline { headings_tried: o.int("headings_tried").max(1), reserve: o.num("link_reserve") })
}

/// How close an idle UAV stays to a working chain neighbour, as a share of
/// the line-of-sight link reach: half leaves the neighbour room to move
/// on before the link binds.
pub const ESCORT_SHARE: f64 = 0.5;

/// The nearest UAV along the chain from `u` (either side) that is active
/// and has a target, if any.
fn working_neighbour(sim: &Sim, target: &[Option<usize>], u: usize) -> Option<usize> {
    let m = sim.inst.uavs;
    (1..m).find_map(|k| {
        let below = u.checked_sub(k).filter(|&w| sim.active(w) && target[w].is_some());
        let above = Some(u + k).filter(|&w| w < m && sim.active(w) && target[w].is_some());
        below.or(above)
    })
}

/// Slots inside a target's aimed disk without collecting it before the
/// target is dropped for another: 20 s at 1 s slots. Online targeting
/// re-plans every slot, so it gives up sooner than the offline flyer's
/// `plan::STUCK_SLOTS`.
pub const GIVE_UP_SLOTS: usize = 20;

impl GreedyOnline {
    /// Turns moves that would break a link in the next slot; when no turn
    /// keeps it, both ends close in (hovering cannot repair a link: the
    /// next slot's Rician draw differs). Returns the number of repairs.
    fn keep_links(&self, sim: &Sim, lower: &mut dyn LowerLayer, actions: &mut [Action], g: &mut [C]) -> usize {
        let inst = sim.inst;
        let mut guard = 0;
        let mut pulled = [None; crate::limits::MAX_UAVS];
        while let Some(e) = broken_link(sim, lower, actions, self.reserve, g) {
            guard += 1;
            if guard > 4 * inst.uavs {
                return guard;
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
            'turns: for k in 1..=self.headings_tried {
                let turn = (k as f64 / self.headings_tried as f64) * std::f64::consts::PI;
                for sgn in [1.0, -1.0] {
                    let cand = Action { heading_rad: base.heading_rad + sgn * turn, speed_m_s: inst.speed_m_s, ..base };
                    let mut trial = actions.to_vec();
                    trial[u] = cand;
                    if gap(u, &cand, sim.pos[v]) < dist2(pa, pb).sqrt() + inst.step_m()
                        && broken_link(sim, lower, &trial, self.reserve, g) != Some(e)
                    {
                        actions[u] = cand;
                        fixed = true;
                        break 'turns;
                    }
                }
            }
            if !fixed && !close_in(sim, actions, e, &mut pulled) {
                return guard;
            }
        }
        guard
    }
}
