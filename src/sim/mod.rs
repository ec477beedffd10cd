//! The slot-by-slot environment every method uses: it advances positions
//! (eq. 12), evaluates the MD uplinks with inter-cell interference (eq. 5),
//! updates the collection status (eq. 13) and energy (eq. 10), measures
//! the UAV separation, and asks the lower layer for every inter-UAV link.
//!
//! A slot `t` (0-based) starts with the UAVs at `q[t]`: the uplinks, the
//! links and the separation are evaluated there, then each UAV moves to
//! `q[t+1]`. A UAV is *active* from slot 0 until it reaches the goal, and
//! consumes energy only while active. `step` does not allocate.

use crate::isac::{LinkOutcome, LinkProblem, LowerLayer, steering_matrix};
use crate::limits::MAX_UAVS;
use crate::model::channel::sinr;
use crate::model::geometry::{Zones, closest_unexempt, in_area};
use crate::model::{Instance, dist2};
use num_complex::Complex64 as C;

/// What one UAV does in one slot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Action {
    /// The device it schedules (`b_{m,i}[t] = 1`), if any.
    pub device: Option<u32>,
    pub heading_rad: f64,
    /// 0 (hover) or V; a shorter step only for the final move onto the goal.
    pub speed_m_s: f64,
}

impl Action {
    pub const HOVER: Action = Action { device: None, heading_rad: 0.0, speed_m_s: 0.0 };
}

/// One UAV's record of one slot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UavSlot {
    pub t: usize,
    pub position_m: [f64; 3],
    pub heading_rad: f64,
    pub speed_m_s: f64,
    pub device: Option<u32>,
    /// Uplink SINR of the scheduled device (linear).
    pub sinr: Option<f64>,
    pub collected: bool,
    pub energy_j: f64,
}

/// One link's record of one slot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkSlot {
    pub t: usize,
    pub distance_m: f64,
    pub outcome: LinkOutcome,
}

/// The environment.
pub struct Sim<'a> {
    pub inst: &'a Instance,
    steering: Vec<C>,
    pub t: usize,
    pub pos: Vec<[f64; 3]>,
    /// Slot index at which each UAV reached the goal (`q[arrival] = goal`).
    pub arrival: Vec<Option<usize>>,
    pub energy_j: Vec<f64>,
    pub collected: Vec<bool>,
    /// Links are evaluated only when asked for (connected methods, or to
    /// report them).
    pub evaluate_links: bool,
    /// Keep the full history (for schedules); off inside training loops.
    pub record: bool,
    pub history: Vec<Vec<UavSlot>>,
    pub link_history: Vec<Vec<LinkSlot>>,
    /// This slot's records (valid after `step`).
    pub slot: Vec<UavSlot>,
    pub links: Vec<Option<LinkSlot>>,
    pub min_separation_m: f64,
    gbuf: Vec<C>,
    sched: Vec<Option<u32>>,
    was_active: Vec<bool>,
}

impl<'a> Sim<'a> {
    pub fn new(inst: &'a Instance) -> Self {
        let m = inst.uavs;
        let start = inst.start3();
        let l = inst.link.antennas;
        Sim {
            inst,
            steering: steering_matrix(l, &inst.sense_angles_rad),
            t: 0,
            pos: vec![start; m],
            arrival: vec![None; m],
            energy_j: vec![0.0; m],
            collected: vec![false; inst.devices.len()],
            evaluate_links: true,
            record: true,
            history: vec![Vec::new(); m],
            link_history: vec![Vec::new(); inst.edges.len()],
            slot: vec![
                UavSlot {
                    t: 0,
                    position_m: start,
                    heading_rad: 0.0,
                    speed_m_s: 0.0,
                    device: None,
                    sinr: None,
                    collected: false,
                    energy_j: 0.0
                };
                m
            ],
            links: vec![None; inst.edges.len()],
            min_separation_m: f64::INFINITY,
            gbuf: vec![C::new(0.0, 0.0); l],
            sched: vec![None; m],
            was_active: vec![true; m],
        }
    }

    pub fn active(&self, m: usize) -> bool {
        self.arrival[m].is_none()
    }

    pub fn done(&self) -> bool {
        self.t >= self.inst.slots || self.arrival.iter().all(Option::is_some)
    }

    pub fn steering(&self) -> &[C] {
        &self.steering
    }

    /// Uplink SINR of `device` at UAV `m` when the others schedule `sched`.
    pub fn uplink_sinr(&self, m: usize, device: u32, sched: &[Option<u32>]) -> f64 {
        let inst = self.inst;
        let q = self.pos[m];
        let d = &inst.devices[device as usize];
        let signal = d.tx_power_w * inst.uplink.gain(q, d.position_m);
        let mut interference = 0.0;
        for (k, s) in sched.iter().enumerate() {
            if k == m || !self.active(k) {
                continue;
            }
            if let Some(j) = s {
                let dj = &inst.devices[*j as usize];
                interference += dj.tx_power_w * inst.uplink.gain(q, dj.position_m);
            }
        }
        sinr(signal, interference, inst.md_noise_w)
    }

    /// Drops scheduled devices whose uplink fails, until every remaining
    /// one succeeds (dropping only lowers the others' interference), and a
    /// device scheduled by two UAVs is kept by the first only.
    pub fn resolve_schedule(&self, sched: &mut [Option<u32>]) {
        for m in 0..sched.len() {
            if let Some(i) = sched[m]
                && (!self.active(m) || (0..m).any(|k| sched[k] == Some(i)))
            {
                sched[m] = None;
            }
        }
        loop {
            let mut worst: Option<(usize, f64)> = None;
            for m in 0..sched.len() {
                if let Some(i) = sched[m] {
                    let s = self.uplink_sinr(m, i, sched) / self.inst.md_sinr_threshold;
                    if s < 1.0 && worst.is_none_or(|(_, w)| s < w) {
                        worst = Some((m, s));
                    }
                }
            }
            match worst {
                Some((m, _)) => sched[m] = None,
                None => return,
            }
        }
    }

    /// The lower-layer problem of link `e` at the current positions.
    pub fn link_problem(&mut self, e: usize) -> (f64, LinkProblem<'_>) {
        let [a, b] = self.inst.edges[e];
        let d = dist2(self.pos[a], self.pos[b]).sqrt();
        self.inst.effective_channel(e, self.t, d, &mut self.gbuf);
        let inst = self.inst;
        (
            d,
            LinkProblem {
                antennas: inst.link.antennas,
                steering: &self.steering,
                directions: inst.sense_angles_rad.len(),
                channel: Some(&self.gbuf),
                sinr_threshold: inst.isac_sinr_threshold,
                noise_w: inst.isac_noise_w,
                beampattern_threshold_w: inst.beampattern_threshold_w,
                max_power_w: inst.max_power_w,
            },
        )
    }

    /// The sensing-only problem (every UAV, every slot; independent of positions).
    pub fn sensing_problem(&self) -> LinkProblem<'_> {
        let inst = self.inst;
        LinkProblem {
            antennas: inst.link.antennas,
            steering: &self.steering,
            directions: inst.sense_angles_rad.len(),
            channel: None,
            sinr_threshold: inst.isac_sinr_threshold,
            noise_w: inst.isac_noise_w,
            beampattern_threshold_w: inst.beampattern_threshold_w,
            max_power_w: inst.max_power_w,
        }
    }

    /// Whether link `e` is needed in this slot (both ends active).
    pub fn link_active(&self, e: usize) -> bool {
        let [a, b] = self.inst.edges[e];
        self.active(a) && self.active(b)
    }

    /// Advances one slot with the given actions (one per UAV; ignored for
    /// UAVs that have landed).
    pub fn step(&mut self, actions: &[Action], lower: &mut dyn LowerLayer) {
        let inst = self.inst;
        let m_count = inst.uavs;
        let t = self.t;
        for m in 0..m_count {
            self.was_active[m] = self.active(m);
            self.sched[m] = if self.active(m) { actions[m].device } else { None };
        }
        // Uplinks (eq. 5) and collection (eq. 13).
        for m in 0..m_count {
            let mut rec = UavSlot {
                t,
                position_m: self.pos[m],
                heading_rad: 0.0,
                speed_m_s: 0.0,
                device: None,
                sinr: None,
                collected: false,
                energy_j: 0.0,
            };
            if self.active(m) {
                let a = actions[m];
                rec.heading_rad = a.heading_rad;
                rec.speed_m_s = a.speed_m_s;
                rec.device = self.sched[m];
                if let Some(i) = self.sched[m] {
                    let s = self.uplink_sinr(m, i, &self.sched);
                    rec.sinr = Some(s);
                    rec.collected = s >= inst.md_sinr_threshold;
                }
                rec.energy_j = inst.propulsion.slot_energy(a.speed_m_s > 0.0, inst.speed_m_s, inst.slot_s);
            }
            self.slot[m] = rec;
        }
        for m in 0..m_count {
            if let (true, Some(i)) = (self.slot[m].collected, self.slot[m].device) {
                self.collected[i as usize] = true;
            }
        }
        // Separation (g) at the slot start, over pairs not both in a station zone.
        self.min_separation_m = f64::INFINITY;
        for a in 0..m_count {
            for b in a + 1..m_count {
                if self.active(a) && self.active(b) && !(self.in_station(a) && self.in_station(b)) {
                    self.min_separation_m = self.min_separation_m.min(dist2(self.pos[a], self.pos[b]).sqrt());
                }
            }
        }
        // Inter-UAV links (d, e, f, i).
        for e in 0..inst.edges.len() {
            self.links[e] = None;
            if self.evaluate_links && self.link_active(e) {
                let (d, p) = self.link_problem(e);
                let outcome = lower.solve(&p);
                self.links[e] = Some(LinkSlot { t, distance_m: d, outcome });
            }
        }
        // Energy and motion (eq. 10, eq. 12).
        let goal = inst.goal3();
        for m in 0..m_count {
            if !self.active(m) {
                continue;
            }
            self.energy_j[m] += self.slot[m].energy_j;
            let a = actions[m];
            if a.speed_m_s > 0.0 {
                let step = a.speed_m_s * inst.slot_s;
                let p = &mut self.pos[m];
                p[0] += step * libm::cos(a.heading_rad);
                p[1] += step * libm::sin(a.heading_rad);
                if dist2(*p, goal) <= 1e-12 {
                    *p = goal;
                }
            }
            if self.pos[m] == goal {
                self.arrival[m] = Some(t + 1);
            }
        }
        if self.record {
            for m in 0..m_count {
                if self.was_active[m] {
                    self.history[m].push(self.slot[m]);
                }
            }
            for e in 0..inst.edges.len() {
                if let Some(l) = self.links[e] {
                    self.link_history[e].push(l);
                }
            }
        }
        self.t += 1;
    }

    /// Whether UAV `m` is within the take-off or landing zone (within the
    /// safe distance of the shared start or goal), where (g) is exempt.
    pub fn in_station(&self, m: usize) -> bool {
        in_station(self.inst, self.pos[m])
    }

    /// The action that moves UAV `m` towards `target` at full speed (or
    /// exactly onto it when it is the goal and within one step).
    pub fn towards(&self, m: usize, target: [f64; 2]) -> Action {
        let p = self.pos[m];
        let (dx, dy) = (target[0] - p[0], target[1] - p[1]);
        let d = libm::hypot(dx, dy);
        if d <= 1e-9 {
            return Action::HOVER;
        }
        let step = self.inst.step_m();
        let heading = libm::atan2(dy, dx);
        let goal = self.inst.goal_m;
        let speed = if d <= step && target == goal { d / self.inst.slot_s } else { self.inst.speed_m_s };
        Action { device: None, heading_rad: heading, speed_m_s: speed }
    }

    /// Where UAV `m` would be after `a`.
    pub fn next_position(&self, m: usize, a: &Action) -> [f64; 3] {
        let mut p = self.pos[m];
        if a.speed_m_s > 0.0 && self.active(m) {
            let s = a.speed_m_s * self.inst.slot_s;
            p[0] += s * libm::cos(a.heading_rad);
            p[1] += s * libm::sin(a.heading_rad);
        }
        p
    }

    /// The zones where (g) is exempt for a pair that is in them together.
    pub fn zones(&self) -> Zones {
        let inst = self.inst;
        Zones { start: inst.start3(), goal: inst.goal3(), radius: inst.safe_distance_m }
    }

    /// Whether UAV `m` may fly to `end` this slot, given where the others'
    /// moves end (`others[k]`; `None` for a UAV that is not flying): the
    /// move stays in the area and keeps the safe distance from every other
    /// UAV along the whole slot (segment against segment), except while
    /// both are in the take-off or landing zone. The verifier checks the
    /// same two constraints.
    pub fn safe_move(&self, m: usize, end: [f64; 3], others: &[Option<[f64; 3]>]) -> bool {
        let inst = self.inst;
        if !in_area(end, inst.area_m, 1e-9) {
            return false;
        }
        let z = self.zones();
        let d = inst.safe_distance_m * (1.0 - 1e-9);
        others.iter().enumerate().all(|(k, e)| match e {
            Some(e) if k != m => closest_unexempt(self.pos[m], end, self.pos[k], *e, &z).is_none_or(|x| x >= d),
            _ => true,
        })
    }

    /// Adjusts the moves so that they keep the area and the safe distance
    /// (see [`Sim::safe_move`]): UAVs are taken in order, each checked
    /// against the moves already fixed and the current positions of the
    /// rest; a move that fails turns by up to +-90 degrees in 15-degree
    /// steps, or hovers. Hovering is always safe against moves fixed this
    /// way, so the result is safe whenever the current positions are;
    /// [`Sim::enforce_safety`] then runs as the final gate.
    pub fn separate(&self, actions: &mut [Action]) {
        let inst = self.inst;
        let n = actions.len().min(MAX_UAVS);
        // At most MAX_UAVS UAVs (checked by the compiler): no allocation.
        let mut ends = [None; MAX_UAVS];
        for k in 0..n {
            ends[k] = self.active(k).then_some(self.pos[k]);
        }
        self.take_off_in_turn(&mut actions[..n]);
        for m in 0..n {
            if !self.active(m) {
                continue;
            }
            let mut a = actions[m];
            if !self.safe_move(m, self.next_position(m, &a), &ends[..n]) {
                let base = a.heading_rad;
                let mut found = None;
                'turns: for k in 1..=TURN_STEPS {
                    for sgn in [1.0, -1.0] {
                        let cand = Action {
                            heading_rad: base + sgn * k as f64 * TURN_STEP_RAD,
                            speed_m_s: inst.speed_m_s,
                            ..a
                        };
                        if self.safe_move(m, self.next_position(m, &cand), &ends[..n]) {
                            found = Some(cand);
                            break 'turns;
                        }
                    }
                }
                a = found.unwrap_or(Action { device: a.device, ..Action::HOVER });
                actions[m] = a;
            }
            ends[m] = Some(self.next_position(m, &actions[m]));
        }
        self.enforce_safety(actions);
    }

    /// Take-off in turn when one step cannot leave the take-off zone (slots
    /// shorter than `separation / V`, 0.5 s at the paper's values): UAVs
    /// that leave the pad together end the slot on the zone's edge, closer
    /// than the safe distance, where neither can step out without passing
    /// too close to the other, and all of them would hover to the end of
    /// the horizon. So one UAV leaves the pad per slot, and only once no
    /// other is between the pad and the zone's edge. With longer steps a
    /// UAV clears the zone in one slot and nothing changes.
    fn take_off_in_turn(&self, actions: &mut [Action]) {
        let inst = self.inst;
        if inst.step_m() > inst.safe_distance_m {
            return;
        }
        let start = inst.start3();
        let r2 = inst.safe_distance_m * inst.safe_distance_m;
        let on_pad = |k: usize| self.pos[k] == start;
        let mut busy = (0..actions.len()).any(|k| self.active(k) && !on_pad(k) && dist2(self.pos[k], start) <= r2);
        for (m, a) in actions.iter_mut().enumerate() {
            if self.active(m) && on_pad(m) && a.speed_m_s > 0.0 {
                if busy {
                    *a = Action { device: a.device, ..Action::HOVER };
                } else {
                    busy = true;
                }
            }
        }
    }

    /// The final gate before [`Sim::step`]: while some move leaves the area
    /// or brings two UAVs closer than the safe distance, the offending UAV
    /// that moves (the later one of a pair) hovers instead. Ends after at
    /// most one pass per UAV, since hovering everywhere keeps the current,
    /// safe positions. Methods that change moves after [`Sim::separate`]
    /// call this so they never emit a move the check rejects.
    pub fn enforce_safety(&self, actions: &mut [Action]) {
        let n = actions.len().min(MAX_UAVS);
        self.take_off_in_turn(&mut actions[..n]);
        let mut ends = [None; MAX_UAVS];
        for k in 0..n {
            ends[k] = self.active(k).then(|| self.next_position(k, &actions[k]));
        }
        for _ in 0..=n {
            let mut changed = false;
            for m in (0..n).rev() {
                let Some(end) = ends[m] else { continue };
                if end == self.pos[m] {
                    continue;
                }
                let ok = self.safe_move(m, end, &ends[..n]);
                // A pair where both move: the later one yields; where only
                // this one moves, it yields.
                if !ok {
                    actions[m] = Action { device: actions[m].device, ..Action::HOVER };
                    ends[m] = Some(self.pos[m]);
                    changed = true;
                }
            }
            if !changed {
                return;
            }
        }
    }
}

/// Turns `Sim::separate` tries on each side before hovering, and their step:
/// 15 degrees keeps a turn within the planners' 0.8-radius aim margin
/// after one slot, and six of them reach +-90 degrees (never backwards).
const TURN_STEPS: usize = 6;
const TURN_STEP_RAD: f64 = std::f64::consts::PI / 12.0;

/// Within the safe distance of the start or the goal.
pub fn in_station(inst: &Instance, p: [f64; 3]) -> bool {
    let r2 = inst.safe_distance_m * inst.safe_distance_m;
    dist2(p, inst.start3()) <= r2 || dist2(p, inst.goal3()) <= r2
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::MemoryLoader;

    /// The paper's baseline with three UAVs, compiled in memory.
    fn instance() -> Instance {
        let src = "import \"std/paper/xie2026\"\nscenario t extends xie2026.baseline { fleet { uavs 3 } }\n";
        let out = crate::compile_source("t.dlr", src, &MemoryLoader::default(), &[]);
        assert!(!out.has_errors(), "{:?}", out.diagnostics);
        Instance::from_ir(&out.instances[0])
    }

    #[test]
    fn a_move_out_of_the_area_is_unsafe_and_hovering_is_not() {
        let inst = instance();
        let sim = Sim::new(&inst);
        // From the start corner (0, 2500), west leaves the area at once.
        let west = Action { device: None, heading_rad: std::f64::consts::PI, speed_m_s: inst.speed_m_s };
        let ends = [Some(inst.start3()); 3];
        assert!(!sim.safe_move(0, sim.next_position(0, &west), &ends));
        assert!(sim.safe_move(0, inst.start3(), &ends));
        let mut a = [west; 3];
        sim.separate(&mut a);
        for (m, act) in a.iter().enumerate() {
            assert!(in_area(sim.next_position(m, act), inst.area_m, 1e-9), "UAV {m}: {act:?}");
        }
    }

    #[test]
    fn leaving_together_is_staggered_by_the_gate() {
        let inst = instance();
        let sim = Sim::new(&inst);
        // All three head for the goal at once: one leaves, the others wait
        // or turn, and no pair comes within the safe distance mid-slot.
        let mut a: Vec<Action> = (0..3).map(|m| sim.towards(m, inst.goal_m)).collect();
        sim.separate(&mut a);
        let ends: Vec<[f64; 3]> = (0..3).map(|m| sim.next_position(m, &a[m])).collect();
        let z = sim.zones();
        for i in 0..3 {
            for j in i + 1..3 {
                let d = closest_unexempt(sim.pos[i], ends[i], sim.pos[j], ends[j], &z);
                assert!(d.is_none_or(|d| d >= inst.safe_distance_m * (1.0 - 1e-9)), "{i}-{j}: {d:?}");
            }
        }
        assert!(a.iter().any(|x| x.speed_m_s > 0.0), "someone leaves");
    }

    #[test]
    fn the_final_move_lands_exactly_on_the_goal() {
        let inst = instance();
        let mut sim = Sim::new(&inst);
        let g = inst.goal3();
        sim.pos[0] = [g[0] - 5.0, g[1] + 5.0, g[2]];
        let a = sim.towards(0, inst.goal_m);
        assert!(a.speed_m_s < inst.speed_m_s && a.speed_m_s > 0.0);
        let mut lower = crate::isac::reduced::Reduced::default();
        let acts = [a, Action::HOVER, Action::HOVER];
        sim.evaluate_links = false;
        sim.step(&acts, &mut lower);
        assert_eq!(sim.pos[0], g);
        assert_eq!(sim.arrival[0], Some(1));
        assert!(!sim.active(0));
    }
}
