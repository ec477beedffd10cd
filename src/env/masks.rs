//! The action masks and the flyer: which moves each head allows given the
//! moves fixed before a UAV's this slot (safety, links, budget), and the
//! simulator action an agent action flies as.

use super::{AgentAction, Ends, Env, target_headings};
use crate::sim::Action;

impl Env<'_> {
    /// The slots UAV `u` needs to reach the goal from `p`.
    pub(super) fn slots_to_goal(&self, p: [f64; 3]) -> usize {
        let g = self.inst.goal_m;
        (libm::hypot(g[0] - p[0], g[1] - p[1]) / self.inst.step_m()).ceil() as usize
    }

    /// Slots to spare after heading straight for the goal from here (can be
    /// negative: late).
    pub(super) fn slack(&self, u: usize) -> f64 {
        self.budget_slots as f64 - self.sim.t as f64 - self.slots_to_goal(self.sim.pos[u]) as f64
    }

    /// The masks of UAV `u`, given the actions of the UAVs before it this
    /// slot (`before[v]` for `v < u`): devices collected, taken by an
    /// earlier UAV, or below the SINR threshold now are excluded ("none"
    /// stays, unless `always_collect` and a device is left). Moves are excluded when they leave the area or break the
    /// safe distance; when a chain link would end longer than its kept
    /// reach (`link_reserve`; against the moves already fixed this slot and
    /// the others where they are); and when the goal could no longer be
    /// reached in the budget (`keep_budget`). Hovering is allowed unless it
    /// would make the UAV late and a move is left; a UAV without slack may
    /// only head for the goal (landing in time comes
    /// before the link mask), and a UAV that has landed may only hover.
    pub fn masks(
        &self,
        u: usize,
        before: &[AgentAction],
        device: &mut [bool],
        heading: &mut [bool],
        speed: &mut [bool],
    ) {
        let ends = self.ends_of(before);
        self.masks_given(u, before, &ends, device, heading, speed);
    }

    /// Where every flying UAV is at the start of the slot: the moves
    /// fixed this slot are added to it in turn ([`Env::fix_move`]), for
    /// [`Env::masks_given`].
    pub fn slot_ends(&self) -> Ends {
        self.flying_positions()
    }

    /// Adds UAV `v`'s move this slot (its agent action, resolved as
    /// [`Env::step`] resolves it) to `ends`.
    pub fn fix_move(&self, v: usize, a: &AgentAction, ends: &mut Ends) {
        if v < ends.len() && self.sim.active(v) {
            let act = self.resolve(v, a, ends);
            ends[v] = Some(self.sim.next_position(v, &act));
        }
    }

    /// [`Env::masks`] with the moves of `before` already resolved into
    /// `ends` (`slot_ends`, then `fix_move` for each UAV before `u`): a
    /// slot's masks in O(M) flyer calls instead of O(M^2).
    pub fn masks_given(
        &self,
        u: usize,
        before: &[AgentAction],
        ends: &Ends,
        device: &mut [bool],
        heading: &mut [bool],
        speed: &mut [bool],
    ) {
        let inst = self.inst;
        let n = self.devices();
        device.fill(false);
        device[n] = true;
        heading.fill(false);
        speed[0] = true;
        speed[1] = false;
        if !self.sim.active(u) {
            heading[0] = true;
            return;
        }
        for i in 0..n {
            let taken = before.iter().any(|a| a.device as usize == i);
            if !self.sim.collected[i] && !taken && self.sim.uplink_sinr(u, i as u32, &[]) >= inst.md_sinr_threshold {
                device[i] = true;
            }
        }
        if self.cfg.always_collect && device[..n].iter().any(|x| *x) {
            device[n] = false;
        }
        let m = inst.uavs.min(ends.len());
        let slack = self.slack(u);
        let (late, keep) = self.budget_phase(u);
        // A target of the tour head is offered: the flyer picks the move,
        // and flying is the one speed.
        let mut tour_move = false;
        let allow = |k: usize, links: bool| -> bool {
            let a = self.to_action(u, &AgentAction { device: n as u32, heading: k as u32, speed: 1 });
            self.move_allowed(u, self.sim.next_position(u, &a), &ends[..m], keep, links)
        };
        if late {
            // Home: straight for the goal; a turn (or hovering, while
            // there is slack) only when that move is unsafe. Landing in
            // time comes before the link mask.
            let to_goal = self.goal_heading(u);
            heading[to_goal] = allow(to_goal, false);
            if !heading[to_goal] {
                for k in 0..heading.len() {
                    heading[k] = allow(k, false);
                }
            }
        } else if self.tour() > 0 {
            // A committed UAV flies on; an uncommitted one picks the next
            // device to visit, or the goal once its own lane is done. The
            // flyer makes the move safe (`resolve`), so the masks offer
            // targets, not moves; a compass move only if no target is
            // left (never, since the goal is then offered).
            let cands = self.candidate_ids(u);
            let h = inst.headings.max(1);
            let k = self.tour();
            let on = self.committed(u).is_some();
            for j in 0..k {
                heading[h + j] = cands[j].is_some() && (j == 0 || !on);
            }
            heading[h + k] = !on && self.nearest_in(u, Some(u)).is_none();
            tour_move = heading[h..].iter().any(|x| *x);
            if !tour_move {
                for k in 0..h {
                    heading[k] = allow(k, true);
                }
            }
        } else {
            for k in 0..heading.len() {
                heading[k] = allow(k, true);
            }
        }
        speed[1] = heading.iter().any(|x| *x);
        if !speed[1] {
            heading[0] = true;
        } else if self.cfg.keep_budget && (slack < 1.0 || late && heading.iter().filter(|x| **x).count() == 1) {
            // Home without a detour: hovering would eat slack that a
            // conflict later may need (or leave too few slots).
            speed[0] = slack >= 1.0 && !heading[self.goal_heading(u)];
        }
        if tour_move {
            speed[0] = false;
        }
    }

    /// The scripted lane policy (the `lane-greedy` method, and the argmax
    /// the learner's `prior` starts near): collect the first device the
    /// masks allow, head for the nearest device of the UAV's own lane (the
    /// first allowed heading when that move is masked), and fly whenever
    /// flying is allowed. The masks are filled as [`Env::masks`] fills
    /// them; `before` are the actions of the UAVs before `u` this slot.
    pub fn lane_action(
        &self,
        u: usize,
        before: &[AgentAction],
        device: &mut [bool],
        heading: &mut [bool],
        speed: &mut [bool],
    ) -> AgentAction {
        self.masks(u, before, device, heading, speed);
        let none = device.len() - 1;
        let d = device.iter().position(|x| *x).unwrap_or(none);
        let mine = if self.cfg.target_relative { self.inst.headings.max(1) } else { self.goal_heading(u) };
        let h = if heading.get(mine).copied().unwrap_or(false) {
            mine
        } else {
            heading.iter().position(|x| *x).unwrap_or(0)
        };
        AgentAction { device: d as u32, heading: h as u32, speed: u32::from(speed[1]) }
    }

    /// The moves of the UAVs before `before.len()` this slot resolved
    /// ([`Env::resolve`]), in turn, and the others where they are.
    pub(super) fn ends_of(&self, before: &[AgentAction]) -> Ends {
        let mut ends = self.flying_positions();
        for (v, a) in before.iter().enumerate() {
            self.fix_move(v, a, &mut ends);
        }
        ends
    }

    /// Where every flying UAV is (`None` for one that is not).
    pub(super) fn flying_positions(&self) -> Ends {
        let mut ends = [None; crate::limits::MAX_UAVS];
        for v in 0..self.inst.uavs.min(ends.len()) {
            ends[v] = self.sim.active(v).then_some(self.sim.pos[v]);
        }
        ends
    }

    /// Whether UAV `u` is in the late phase of its budget (heading home),
    /// and the slots it may spend before it must be home: out of the late
    /// phase the reserve is kept back; in it the whole budget counts.
    pub(super) fn budget_phase(&self, u: usize) -> (bool, usize) {
        let remaining = self.budget_slots.saturating_sub(self.sim.t + 1);
        let late = self.cfg.keep_budget && self.slack(u) <= self.cfg.budget_reserve_slots as f64 + 1.0;
        (late, if late { remaining } else { remaining.saturating_sub(self.cfg.budget_reserve_slots) })
    }

    /// Whether UAV `u` may end its move at `end`, the others at `ends`:
    /// safe, home within `keep` slots (with the budget mask), and with its
    /// chain links within the kept reach (when `links`); landing is always
    /// allowed but for safety.
    pub(super) fn move_allowed(
        &self,
        u: usize,
        end: [f64; 3],
        ends: &[Option<[f64; 3]>],
        keep: usize,
        links: bool,
    ) -> bool {
        let lands = crate::model::dist2(end, self.inst.goal3()) <= 1e-12;
        self.sim.safe_move(u, end, ends)
            && (lands || !self.cfg.keep_budget || self.slots_to_goal(end) <= keep)
            && (lands || !links || self.keeps_links(u, end, ends))
    }

    /// The simulator action of UAV `u`'s agent action, the UAVs before it
    /// this slot ending at `ends`: [`Env::to_action`], except that a target
    /// of the tour head out of the late phase is flown by the flyer: the
    /// straight move when the masks would allow it, else the allowed
    /// compass move nearest the bearing of the goal (a link that holds a
    /// UAV back is mostly to a UAV ahead along the corridor, as
    /// `lane-greedy` finds), else a hover.
    pub fn resolve(&self, u: usize, a: &AgentAction, ends: &[Option<[f64; 3]>]) -> Action {
        let direct = self.to_action(u, a);
        let h = self.inst.headings.max(1);
        let target = a.heading as usize >= h && a.speed == 1;
        if self.tour() == 0 || !target || !self.sim.active(u) || direct.speed_m_s <= 0.0 {
            return direct;
        }
        let (late, keep) = self.budget_phase(u);
        let m = self.inst.uavs.min(ends.len());
        if late || self.move_allowed(u, self.sim.next_position(u, &direct), &ends[..m], keep, true) {
            return direct;
        }
        let p = self.sim.pos[u];
        let home = libm::atan2(self.inst.goal_m[1] - p[1], self.inst.goal_m[0] - p[0]);
        let mut best: Option<(f64, Action)> = None;
        for k in 0..h {
            let th = std::f64::consts::TAU * k as f64 / h as f64;
            let mv = Action { device: direct.device, heading_rad: th, speed_m_s: self.inst.speed_m_s };
            if self.move_allowed(u, self.sim.next_position(u, &mv), &ends[..m], keep, true) {
                let c = libm::cos(th - home);
                if best.is_none_or(|(b, _)| c > b) {
                    best = Some((c, mv));
                }
            }
        }
        best.map_or(Action { device: direct.device, ..Action::HOVER }, |(_, mv)| mv)
    }

    /// The heading index that flies at the goal: the target-relative one,
    /// or the compass heading nearest the goal's bearing.
    pub(super) fn goal_heading(&self, u: usize) -> usize {
        let inst = self.inst;
        let h = inst.headings.max(1);
        if self.cfg.target_relative {
            return h + target_headings(&self.cfg) - 1;
        }
        let p = self.sim.pos[u];
        let b = libm::atan2(inst.goal_m[1] - p[1], inst.goal_m[0] - p[0]).rem_euclid(std::f64::consts::TAU);
        ((b / std::f64::consts::TAU * h as f64).round() as usize) % h
    }

    /// Whether every chain link of UAV `u` stays within the kept reach when
    /// it ends at `end` and the others at `ends` (a link whose other end
    /// is not flying is not needed).
    pub(super) fn keeps_links(&self, u: usize, end: [f64; 3], ends: &[Option<[f64; 3]>]) -> bool {
        if !self.keep_m.is_finite() {
            return true;
        }
        let keep2 = self.keep_m * self.keep_m;
        self.inst.edges.iter().all(|&[a, b]| {
            let other = if a == u {
                b
            } else if b == u {
                a
            } else {
                return true;
            };
            match ends.get(other).copied().flatten() {
                Some(q) if crate::model::dist2(q, self.inst.goal3()) > 1e-12 => crate::model::dist2(end, q) <= keep2,
                _ => true,
            }
        })
    }

    /// The simulator action of an agent action.
    pub fn to_action(&self, u: usize, a: &AgentAction) -> Action {
        let inst = self.inst;
        let n = self.devices();
        let device = ((a.device as usize) < n).then_some(a.device);
        if a.speed == 0 || !self.sim.active(u) {
            return Action { device, ..Action::HOVER };
        }
        let h = inst.headings.max(1);
        let k = a.heading as usize;
        let p = self.sim.pos[u];
        let near_goal = libm::hypot(inst.goal_m[0] - p[0], inst.goal_m[1] - p[1]) <= inst.step_m();
        let tour = self.tour();
        let mv = if k < h && !near_goal {
            Action { device: None, heading_rad: std::f64::consts::TAU * k as f64 / h as f64, speed_m_s: inst.speed_m_s }
        } else if tour > 0 && k < h + tour && !near_goal {
            match self.candidate_ids(u)[k - h] {
                Some(i) => self.sim.towards(u, self.tour_aim(u, i as usize)),
                None => self.sim.towards(u, inst.goal_m),
            }
        } else if tour == 0 && (k == h || k == h + 1) && !near_goal {
            match self.nearest_device(u, k == h) {
                Some((_, aim)) => self.sim.towards(u, aim),
                None => self.sim.towards(u, inst.goal_m),
            }
        } else {
            // Towards the goal, and onto it within one step (a compass move
            // within one step of the goal lands too).
            self.sim.towards(u, inst.goal_m)
        };
        Action { device, ..mv }
    }
}
