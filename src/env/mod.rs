//! The paper's MDP (section IV) over the simulator: per-UAV observations
//! and the centralised state, a compound action per UAV (device, heading,
//! speed) with a mask per head, and the reward `Rc + Rq + Pe + Pd` with
//! terminal terms. The state sits behind methods; the simulator and the
//! lower layer are owned per environment, so many step in parallel
//! ([`VecEnv`]).
//!
//! Its public surface is what a learner (or a Python binding) needs:
//! [`Env::reset`], [`Env::observe`], [`Env::state`], [`Env::masks`],
//! [`Env::step`], and the spaces' sizes ([`Env::obs_dim`],
//! [`Env::state_dim`], [`Env::heads`], [`Env::agents`]). It sits beside
//! the simulator and imports nothing above the planner kit.

mod vec;
pub use vec::VecEnv;

use crate::isac::LowerLayer;
use crate::model::Instance;
use crate::plan::leash::choose;
use crate::plan::links::los_reach;
use crate::plan::split::{self, Split};
use crate::plan::{AIM, Radii};
use crate::sim::{Action, Sim};

/// The environment's options (`solver mappo { ... }`; docs/methods.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvConfig {
    /// Beyond the paper: three more heading choices (a compass alone costs
    /// path length, and the nearest device is what most moves want):
    /// towards the nearest uncollected device of the UAV's own lane that no
    /// other UAV is heading for, towards the nearest such device of any
    /// lane (each the nearest point of the device's collection disk), and
    /// towards the goal. The lanes are those of `lanes`.
    pub target_relative: bool,
    /// Beyond the paper: the "next MD to visit" head (`headings tour`),
    /// with this many candidates (0: off, the slot-level headings of
    /// `target_relative`). The target-relative headings become a choice
    /// among candidate devices, the first the nearest of the UAV's own
    /// lane, the others the nearest of any lane, then the goal. A UAV
    /// that picks one commits to it until it is collected: while
    /// committed, its one choice is to fly on (the flyer, `Env::resolve`,
    /// makes the move safe), so the policy decides at each device, a few
    /// dozen times per episode, and controls the tour order.
    pub tour: usize,
    /// How the devices are shared into the UAVs' lanes.
    pub lanes: LaneRule,
    /// Beyond the paper: mask the moves after which a chain link would be
    /// longer than its line-of-sight reach shrunk by this share (0.1: kept
    /// within 90 % of the reach, a reserve for the Rician draw); negative
    /// turns the mask off and leaves the links to the `Rq` penalty. The
    /// paper's constraint (links feasible every slot) is a constraint of
    /// P1, and masking what breaks it is what the safe-distance mask does
    /// for (g).
    pub link_reserve: f64,
    /// Mask the moves after which the goal can no longer be reached within
    /// the mission budget (a constraint of P1); a UAV with no slack left
    /// may only head for the goal.
    pub keep_budget: bool,
    /// Slots of the budget kept back until a UAV heads home, for the
    /// turns and waits of UAVs converging on the goal.
    pub budget_reserve_slots: usize,
    /// Beyond the paper: "none" is masked while a device is collectable
    /// (collecting costs no energy, and a schedule whose uplinks interfere
    /// is thinned by the simulator), so that the greedy policy never
    /// passes a device it could take.
    pub always_collect: bool,
    /// `Rc`: reward per device collected.
    pub collect_reward: f64,
    /// `Rq`: penalty per inter-UAV link the lower layer finds infeasible.
    pub qos_penalty: f64,
    /// `Pe`: penalty per kJ of propulsion energy.
    pub energy_penalty_per_kj: f64,
    /// `Pd`: potential-based shaping on the distance to the goal, per km
    /// (gamma * phi(s') - phi(s), phi = -sum of distances; beyond the paper
    /// in form, not in intent).
    pub distance_penalty_per_km: f64,
    /// Potential-based shaping on the energy of flying straight home:
    /// `phi = -energy_penalty * sum over the UAVs of P(V) * distance / V`
    /// (the least energy any schedule still spends). With `gamma` 1 it
    /// telescopes to a constant for every schedule that lands, and the
    /// shaped reward of a slot is minus the energy spent beyond what it
    /// brought the UAVs nearer home: heading home costs nothing, waiting
    /// costs a slot's energy. Without it, heading home early pays only
    /// once a UAV lands, and PPO did not find it (docs/drl-sdr.md).
    pub home_shaping: bool,
    /// Terminal: reward per UAV that lands, penalty per device missed.
    pub goal_reward: f64,
    pub missed_penalty: f64,
    /// Each device collected and each UAV landed also earns the energy
    /// term of the costliest episode the budget allows
    /// ([`Env::completion_bonus`]), paid when it happens, so that with
    /// `gamma` 1 every complete schedule returns more than every
    /// incomplete one, whatever their energies (docs/drl-sdr.md, "The
    /// return").
    pub complete_first: bool,
    /// The discount the shaping uses (the learner's gamma).
    pub gamma: f64,
}

/// How the devices are shared into lanes, one per UAV (beyond the paper:
/// the prior of the "nearest device of my lane" heading).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneRule {
    /// By their side of the start-goal axis, in equal contiguous groups in
    /// chain order (Greedy-offline's lanes), so that neighbours in the
    /// chain work neighbouring lanes.
    Lateral,
    /// Greedy-offline's round-robin nearest-neighbour split: each UAV in
    /// turn takes the device nearest its last one, so the UAVs sweep the
    /// corridor together (for a link reach shorter than the lanes' spread).
    Nearest,
    /// The split chain-offline picks: each flown once in a scratch
    /// simulation with the links kept within the env's kept reach; the one
    /// that misses fewest devices and landings, then uses least energy.
    Best,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            target_relative: true,
            tour: 0,
            lanes: LaneRule::Best,
            link_reserve: 0.1,
            keep_budget: true,
            budget_reserve_slots: 10,
            always_collect: true,
            collect_reward: 10.0,
            qos_penalty: 1.0,
            energy_penalty_per_kj: 0.1,
            distance_penalty_per_km: 1.0,
            home_shaping: false,
            goal_reward: 10.0,
            missed_penalty: 10.0,
            complete_first: false,
            gamma: 0.99,
        }
    }
}

/// The reward of one step, by term (summed over the UAVs: a team reward).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RewardTerms {
    pub collect: f64,
    pub qos: f64,
    pub energy: f64,
    pub distance: f64,
    pub terminal: f64,
}

impl RewardTerms {
    pub fn total(&self) -> f64 {
        self.collect + self.qos + self.energy + self.distance + self.terminal
    }
}

/// What a step returns.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepOutcome {
    pub reward: RewardTerms,
    /// Every UAV landed.
    pub done: bool,
    /// The budget ran out first.
    pub truncated: bool,
}

/// One UAV's compound action: indices into the three heads.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AgentAction {
    /// `0..n` a device, `n` none.
    pub device: u32,
    pub heading: u32,
    /// 0 hover, 1 fly at `V`.
    pub speed: u32,
}

/// The environment.
pub struct Env<'a> {
    inst: &'a Instance,
    sim: Sim<'a>,
    lower: Box<dyn LowerLayer + Send + 'a>,
    cfg: EnvConfig,
    budget_slots: usize,
    actions: Vec<Action>,
    sched: Vec<Option<u32>>,
    /// Per device, the radius its uplink SINR meets the threshold within.
    radius: Vec<f64>,
    /// The chain links' line-of-sight reach shrunk by `link_reserve`
    /// (infinite with the mask off).
    keep_m: f64,
    /// The device each UAV last headed for with "nearest device" (with
    /// `tour`, the device it is committed to).
    targets: Vec<Option<u32>>,
    /// Per device, the lane (the UAV) it belongs to.
    lane: Vec<usize>,
    /// The bonus per device collected and per UAV landed
    /// ([`EnvConfig::complete_first`]).
    completion: f64,
    /// The shaping's weight per km: `distance_penalty_per_km`, plus the
    /// energy term of a km flown at `V` with `home_shaping`.
    home_per_km: f64,
}

/// What every environment of one instance and options shares, computed
/// once: the collection radii, the chain links' line-of-sight reach shrunk
/// by `link_reserve` (infinite with the link mask off), and the devices'
/// lanes.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub radius: Radii,
    pub keep_m: f64,
    /// Per device, the lane (the UAV) it belongs to.
    pub lanes: Vec<usize>,
}

impl Layout {
    /// The layout of `inst` under `cfg`: the reach by bisection on
    /// `lower`, and the lanes of `cfg.lanes` (`best` flies chain-offline's
    /// splits in scratch simulations, once).
    pub fn new(inst: &Instance, lower: &mut dyn LowerLayer, cfg: &EnvConfig) -> Layout {
        let sim = Sim::new(inst);
        let keep_m = if cfg.link_reserve >= 0.0 && !inst.edges.is_empty() {
            los_reach(&sim, lower).map_or(0.0, |r| r / (1.0 + cfg.link_reserve))
        } else {
            f64::INFINITY
        };
        let radius = Radii::of(inst);
        let split = match cfg.lanes {
            LaneRule::Lateral => Split::Lanes,
            LaneRule::Nearest => Split::Nearest,
            LaneRule::Best if inst.uavs > 1 && keep_m.is_finite() && keep_m > 0.0 => {
                choose(inst, lower, &radius, keep_m, &[Split::Lanes, Split::Nearest]).0
            }
            LaneRule::Best => Split::Lanes,
        };
        let lanes = split::lanes_of(inst, split, &radius);
        Layout { radius, keep_m, lanes }
    }
}

impl<'a> Env<'a> {
    /// An environment of `inst` on `lower`, computing its [`Layout`].
    pub fn new(inst: &'a Instance, lower: Box<dyn LowerLayer + Send + 'a>, cfg: EnvConfig) -> Self {
        let mut lower = lower;
        let layout = Layout::new(inst, lower.as_mut(), &cfg);
        Env::with_layout(inst, lower, cfg, layout)
    }

    /// An environment of `inst` on `lower` with a layout computed before
    /// (shared by every environment of a training run).
    pub fn with_layout(
        inst: &'a Instance,
        lower: Box<dyn LowerLayer + Send + 'a>,
        cfg: EnvConfig,
        layout: Layout,
    ) -> Self {
        let mut sim = Sim::new(inst);
        sim.record = false;
        Env {
            inst,
            sim,
            lower,
            cfg,
            budget_slots: inst.budget_slots(),
            actions: vec![Action::HOVER; inst.uavs],
            sched: vec![None; inst.uavs],
            radius: layout.radius.into_vec(),
            keep_m: layout.keep_m,
            targets: vec![None; inst.uavs],
            lane: layout.lanes,
            completion: if cfg.complete_first { completion_bonus(inst, &cfg) } else { 0.0 },
            home_per_km: cfg.distance_penalty_per_km
                + if cfg.home_shaping {
                    // P(V) / V in J/m is kJ/km.
                    cfg.energy_penalty_per_kj * inst.propulsion.slot_energy(true, inst.speed_m_s, inst.slot_s)
                        / (inst.speed_m_s * inst.slot_s).max(1e-9)
                } else {
                    0.0
                },
        }
    }

    /// The layout this environment was built with.
    pub fn layout(&self) -> Layout {
        Layout { radius: Radii::from_vec(self.radius.clone()), keep_m: self.keep_m, lanes: self.lane.clone() }
    }

    /// Another environment of the same instance and options on `lower`,
    /// sharing what `new` computed once (its layout), at the start of an
    /// episode.
    pub fn sibling(&self, lower: Box<dyn LowerLayer + Send + 'a>) -> Self {
        let mut e = Env::with_layout(self.inst, lower, self.cfg, self.layout());
        e.sim.record = self.sim.record;
        e.sim.evaluate_links = self.sim.evaluate_links;
        e
    }

    /// The lane (UAV) of every device.
    pub fn lanes(&self) -> &[usize] {
        &self.lane
    }

    pub fn instance(&self) -> &Instance {
        self.inst
    }
    pub fn sim(&self) -> &Sim<'a> {
        &self.sim
    }
    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }

    /// Starts an episode. The simulator is deterministic given the instance
    /// (its NLoS draws are keyed by the scenario's seed), so `reset` takes
    /// no seed; the learner's sampling carries the randomness.
    pub fn reset(&mut self) {
        let record = self.sim.record;
        let links = self.sim.evaluate_links;
        self.sim = Sim::new(self.inst);
        self.sim.record = record;
        self.sim.evaluate_links = links;
        self.targets.fill(None);
    }

    /// The slots UAV `u` needs to reach the goal from `p`.
    fn slots_to_goal(&self, p: [f64; 3]) -> usize {
        let g = self.inst.goal_m;
        (libm::hypot(g[0] - p[0], g[1] - p[1]) / self.inst.step_m()).ceil() as usize
    }

    /// Slots to spare after heading straight for the goal from here (can be
    /// negative: late).
    fn slack(&self, u: usize) -> f64 {
        self.budget_slots as f64 - self.sim.t as f64 - self.slots_to_goal(self.sim.pos[u]) as f64
    }

    /// The uncollected device nearest to UAV `u` (by the distance to its
    /// collection disk) that no other UAV heads for, of its own lane first
    /// when `own_lane`, and the point of the disk to aim at.
    pub fn nearest_device(&self, u: usize, own_lane: bool) -> Option<(u32, [f64; 2])> {
        if own_lane && let Some(x) = self.nearest_in(u, Some(u)) {
            return Some(x);
        }
        self.nearest_in(u, None)
    }

    fn nearest_in(&self, u: usize, lane: Option<usize>) -> Option<(u32, [f64; 2])> {
        let p = self.sim.pos[u];
        let mut best: Option<(f64, usize)> = None;
        for (i, d) in self.inst.devices.iter().enumerate() {
            let taken = self.targets.iter().enumerate().any(|(v, t)| v != u && *t == Some(i as u32));
            if self.sim.collected[i] || taken || lane.is_some_and(|l| self.lane[i] != l) {
                continue;
            }
            let gap = libm::hypot(d.position_m[0] - p[0], d.position_m[1] - p[1]) - AIM * self.radius[i];
            if best.is_none_or(|(b, _)| gap < b) {
                best = Some((gap, i));
            }
        }
        let (_, i) = best?;
        Some((i as u32, self.aim(u, i)))
    }

    /// The point UAV `u` aims at to collect device `i`: the nearest point
    /// of the disk of `AIM` times its collection radius (the device itself
    /// from inside).
    fn aim(&self, u: usize, i: usize) -> [f64; 2] {
        let p = self.sim.pos[u];
        let d = self.inst.devices[i].position_m;
        let (dx, dy) = (d[0] - p[0], d[1] - p[1]);
        let r = libm::hypot(dx, dy);
        let gap = r - AIM * self.radius[i];
        if gap <= 0.0 || r <= 1e-9 { [d[0], d[1]] } else { [p[0] + dx * gap / r, p[1] + dy * gap / r] }
    }

    /// The point UAV `u` aims at on its way to device `i` with `tour`: the
    /// point of the disk of `AIM` times its radius that makes the path
    /// from the UAV through it to the next stop shortest. The next stop is
    /// the nearest point of the disk of the uncollected device nearest to
    /// `i`, of `u`'s own lane while it has one (the goal when none is
    /// left): a one-step lookahead of the pass points an offline planner
    /// optimises over the whole tour.
    fn tour_aim(&self, u: usize, i: usize) -> [f64; 2] {
        let p = self.sim.pos[u];
        let c = self.inst.devices[i].position_m;
        let r = AIM * self.radius[i];
        let mut next: Option<(bool, f64, usize)> = None;
        for (j, d) in self.inst.devices.iter().enumerate() {
            if j == i || self.sim.collected[j] {
                continue;
            }
            let other = self.lane[j] != u;
            let g = libm::hypot(d.position_m[0] - c[0], d.position_m[1] - c[1]) - AIM * self.radius[j];
            if next.is_none_or(|(o, b, _)| (other, g) < (o, b)) {
                next = Some((other, g, j));
            }
        }
        let q = match next {
            Some((_, g, j)) if g > 0.0 => {
                let d = self.inst.devices[j].position_m;
                let k = g / libm::hypot(d[0] - c[0], d[1] - c[1]).max(1e-9);
                [c[0] + (d[0] - c[0]) * k, c[1] + (d[1] - c[1]) * k]
            }
            Some(_) => [c[0], c[1]],
            None => self.inst.goal_m,
        };
        crate::plan::pass::through_disk([p[0], p[1]], [c[0], c[1]], r, q)
    }

    /// The device UAV `u` is committed to (`tour`), while uncollected.
    pub fn committed(&self, u: usize) -> Option<u32> {
        self.targets[u].filter(|&t| !self.sim.collected[t as usize])
    }

    /// UAV `u`'s candidates of the "next MD to visit" head (`tour`), each
    /// a device and the point aimed at: first its committed device, or,
    /// uncommitted, the nearest uncollected device of its own lane (of any
    /// lane when its lane is done) that no other UAV is committed to; then
    /// the next nearest such devices of any lane, by the distance to their
    /// collection disks. (The masks offer a committed UAV its first
    /// candidate alone, while that move is allowed.)
    pub fn candidates(&self, u: usize) -> [Option<(u32, [f64; 2])>; MAX_TOUR] {
        self.candidate_ids(u).map(|c| c.map(|i| (i, self.tour_aim(u, i as usize))))
    }

    /// The devices of [`Env::candidates`] without their aim points (the
    /// masks and the steps need one aim at most).
    fn candidate_ids(&self, u: usize) -> [Option<u32>; MAX_TOUR] {
        let mut out = [None; MAX_TOUR];
        let k = self.cfg.tour.min(MAX_TOUR);
        if k == 0 || !self.sim.active(u) {
            return out;
        }
        let Some(first) = self.committed(u).or_else(|| self.nearest_device(u, true).map(|x| x.0)) else {
            return out;
        };
        out[0] = Some(first);
        // The k - 1 nearest others, by insertion into a sorted prefix.
        let p = self.sim.pos[u];
        let mut gaps = [f64::INFINITY; MAX_TOUR];
        let mut filled = 1;
        for (i, d) in self.inst.devices.iter().enumerate().filter(|_| k > 1) {
            let taken = self.targets.iter().enumerate().any(|(v, t)| v != u && *t == Some(i as u32));
            if self.sim.collected[i] || taken || i as u32 == first {
                continue;
            }
            let gap = libm::hypot(d.position_m[0] - p[0], d.position_m[1] - p[1]) - AIM * self.radius[i];
            let mut j = filled;
            if j == k {
                if gap >= gaps[k - 1] {
                    continue;
                }
                j = k - 1;
            } else {
                filled += 1;
            }
            while j > 1 && gaps[j - 1] > gap {
                gaps[j] = gaps[j - 1];
                out[j] = out[j - 1];
                j -= 1;
            }
            gaps[j] = gap;
            out[j] = Some(i as u32);
        }
        out
    }

    /// The tour of `plan` (simulator actions, slot-major, one per UAV per
    /// slot: an episode of this environment) re-flown once as the
    /// planners fly a plan, with the kept link reach as the leash
    /// ([`crate::plan::refly::quick_score`]), on this environment's lower
    /// layer.
    pub fn reflown_score(&mut self, plan: &[Action], polish: bool) -> crate::plan::pass::Score {
        let inst = self.inst;
        let m = self.agents().max(1);
        let routes = crate::plan::refly::routes_of(plan.chunks(m), inst.uavs, inst.devices.len());
        let leash = (self.keep_m.is_finite() && self.keep_m > 0.0).then_some(self.keep_m);
        crate::plan::refly::quick_score(inst, self.lower.as_mut(), &self.radius, leash, &routes, polish)
    }

    /// The simulator actions the last step applied (after the schedule was
    /// resolved and the moves made safe).
    pub fn last_actions(&self) -> &[Action] {
        &self.actions
    }

    /// Keep the history (to build a schedule from the episode).
    pub fn set_recording(&mut self, on: bool) {
        self.sim.record = on;
    }

    pub fn agents(&self) -> usize {
        self.inst.uavs
    }
    pub fn devices(&self) -> usize {
        self.inst.devices.len()
    }
    /// Sizes of the three action heads.
    pub fn heads(&self) -> [usize; 3] {
        [self.devices() + 1, self.inst.headings + target_headings(&self.cfg), 2]
    }
    pub fn obs_dim(&self) -> usize {
        obs_dim(self.agents(), self.devices(), self.tour())
    }
    pub fn state_dim(&self) -> usize {
        state_dim(self.agents(), self.devices(), self.tour())
    }

    /// The candidates of the "next MD to visit" head (0: off).
    pub fn tour(&self) -> usize {
        if self.cfg.target_relative { self.cfg.tour.min(MAX_TOUR) } else { 0 }
    }

    /// UAV `u`'s observation, normalised to O(1): heading (cos, sin),
    /// position, residual energy, every device's relative position and
    /// collected flag, the landing point, the other UAVs, time, the slack
    /// to the budget, agent id; with `tour`, each candidate's aim point
    /// (relative), whether it is there and whether it is of the UAV's own
    /// lane, and whether the UAV is committed.
    pub fn observe(&self, u: usize, out: &mut [f64]) {
        let inst = self.inst;
        let [w, h] = inst.area_m;
        let s = w.max(h);
        let p = self.sim.pos[u];
        let heading = self.sim.slot[u].heading_rad;
        let mut k = 0;
        let mut put = |x: f64| {
            out[k] = x;
            k += 1;
        };
        put(libm::cos(heading));
        put(libm::sin(heading));
        put(p[0] / w);
        put(p[1] / h);
        put(if inst.battery_j.is_finite() && inst.battery_j > 0.0 {
            1.0 - self.sim.energy_j[u] / inst.battery_j
        } else {
            1.0
        });
        for (i, d) in inst.devices.iter().enumerate() {
            put((d.position_m[0] - p[0]) / s);
            put((d.position_m[1] - p[1]) / s);
            put(if self.sim.collected[i] { 1.0 } else { 0.0 });
        }
        put((inst.goal_m[0] - p[0]) / s);
        put((inst.goal_m[1] - p[1]) / s);
        for v in 0..inst.uavs {
            if v != u {
                put((self.sim.pos[v][0] - p[0]) / s);
                put((self.sim.pos[v][1] - p[1]) / s);
            }
        }
        put(self.sim.t as f64 / self.budget_slots.max(1) as f64);
        put(self.slack(u) / self.budget_slots.max(1) as f64);
        for v in 0..inst.uavs {
            put(if v == u { 1.0 } else { 0.0 });
        }
        let k = self.tour();
        if k > 0 {
            let cands = self.candidates(u);
            for c in &cands[..k] {
                match c {
                    Some((i, aim)) => {
                        put((aim[0] - p[0]) / s);
                        put((aim[1] - p[1]) / s);
                        put(1.0);
                        put(if self.lane[*i as usize] == u { 1.0 } else { 0.0 });
                    }
                    None => {
                        for _ in 0..4 {
                            put(0.0);
                        }
                    }
                }
            }
            put(if self.committed(u).is_some() { 1.0 } else { 0.0 });
        }
    }

    /// The centralised state: every observation, then each device's
    /// position and flag.
    pub fn state(&self, out: &mut [f64]) {
        let d = self.obs_dim();
        for u in 0..self.agents() {
            self.observe(u, &mut out[u * d..(u + 1) * d]);
        }
        let [w, h] = self.inst.area_m;
        let mut k = self.agents() * d;
        for (i, dv) in self.inst.devices.iter().enumerate() {
            out[k] = dv.position_m[0] / w;
            out[k + 1] = dv.position_m[1] / h;
            out[k + 2] = if self.sim.collected[i] { 1.0 } else { 0.0 };
            k += 3;
        }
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
    fn ends_of(&self, before: &[AgentAction]) -> Ends {
        let mut ends = self.flying_positions();
        for (v, a) in before.iter().enumerate() {
            self.fix_move(v, a, &mut ends);
        }
        ends
    }

    /// Where every flying UAV is (`None` for one that is not).
    fn flying_positions(&self) -> Ends {
        let mut ends = [None; crate::limits::MAX_UAVS];
        for v in 0..self.inst.uavs.min(ends.len()) {
            ends[v] = self.sim.active(v).then_some(self.sim.pos[v]);
        }
        ends
    }

    /// Whether UAV `u` is in the late phase of its budget (heading home),
    /// and the slots it may spend before it must be home: out of the late
    /// phase the reserve is kept back; in it the whole budget counts.
    fn budget_phase(&self, u: usize) -> (bool, usize) {
        let remaining = self.budget_slots.saturating_sub(self.sim.t + 1);
        let late = self.cfg.keep_budget && self.slack(u) <= self.cfg.budget_reserve_slots as f64 + 1.0;
        (late, if late { remaining } else { remaining.saturating_sub(self.cfg.budget_reserve_slots) })
    }

    /// Whether UAV `u` may end its move at `end`, the others at `ends`:
    /// safe, home within `keep` slots (with the budget mask), and with its
    /// chain links within the kept reach (when `links`); landing is always
    /// allowed but for safety.
    fn move_allowed(&self, u: usize, end: [f64; 3], ends: &[Option<[f64; 3]>], keep: usize, links: bool) -> bool {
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
    fn goal_heading(&self, u: usize) -> usize {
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
    fn keeps_links(&self, u: usize, end: [f64; 3], ends: &[Option<[f64; 3]>]) -> bool {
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

    /// Applies the joint action and returns the reward terms.
    pub fn step(&mut self, joint: &[AgentAction]) -> StepOutcome {
        let inst = self.inst;
        let m = inst.uavs;
        // Every move from the targets of the last slot (those the masks
        // saw), then the new targets.
        let h = inst.headings.max(1);
        let tour = self.tour();
        let mut targets = [None; crate::limits::MAX_UAVS];
        let mut ends = self.flying_positions();
        for (u, a) in joint.iter().enumerate().take(m.min(targets.len())) {
            self.actions[u] = self.resolve(u, a, &ends);
            if self.sim.active(u) {
                ends[u] = Some(self.sim.next_position(u, &self.actions[u]));
            }
            let k = a.heading as usize;
            targets[u] = if tour > 0 {
                // A candidate picked commits to it; a compass move or a
                // hover keeps the commitment; the goal drops it.
                // Two UAVs picking one device in a slot: the first keeps it.
                let t = match (a.speed, k.checked_sub(h)) {
                    (1, Some(j)) if j < tour => self.candidate_ids(u)[j],
                    (1, Some(_)) => None,
                    _ => self.committed(u),
                };
                t.filter(|i| !targets[..u].contains(&Some(*i)))
            } else if self.cfg.target_relative && a.speed == 1 && (k == h || k == h + 1) {
                self.nearest_device(u, k == h).map(|(i, _)| i)
            } else {
                None
            };
        }
        for (t, n) in self.targets.iter_mut().zip(targets) {
            *t = n;
        }
        let out = self.advance();
        for t in self.targets.iter_mut() {
            if t.is_some_and(|i| self.sim.collected[i as usize]) {
                *t = None;
            }
        }
        out
    }

    /// Applies simulator actions directly, one per UAV (a schedule
    /// replayed, a scripted policy), with the same schedule resolution,
    /// separation and reward as [`Env::step`]; the "nearest device"
    /// targets are cleared.
    pub fn step_actions(&mut self, actions: &[Action]) -> StepOutcome {
        for (a, b) in self.actions.iter_mut().zip(actions) {
            *a = *b;
        }
        self.targets.fill(None);
        self.advance()
    }

    /// The bonus per device collected and per UAV landed (0 with
    /// `complete_first` off): the energy term of an episode in which every
    /// UAV spends the whole budget at its costliest power, plus one. No
    /// two schedules' energy terms differ by as much, so completion comes
    /// first in the return. It is paid when earned, not as a terminal
    /// penalty, so that the credit of a collection is where it happens (a
    /// terminal penalty of that size, reaching the early slots only
    /// through the critic, drove PPO away from collecting: 21 to 9 MDs
    /// in 160 episodes at M = 2).
    pub fn completion_bonus(&self) -> f64 {
        self.completion
    }

    /// Resolves the schedule of `self.actions`, makes the moves safe,
    /// steps the simulator and computes the reward.
    fn advance(&mut self) -> StepOutcome {
        let inst = self.inst;
        let m = inst.uavs;
        for (s, a) in self.sched.iter_mut().zip(&self.actions) {
            *s = a.device;
        }
        self.sim.resolve_schedule(&mut self.sched);
        for (a, s) in self.actions.iter_mut().zip(&self.sched) {
            a.device = *s;
        }
        self.sim.separate(&mut self.actions);
        let km = 1e-3;
        let phi = |sim: &Sim| -> f64 {
            (0..m)
                .map(|u| libm::hypot(inst.goal_m[0] - sim.pos[u][0], inst.goal_m[1] - sim.pos[u][1]) * km)
                .sum::<f64>()
        };
        let before_phi = -phi(&self.sim);
        let collected_before = self.sim.collected.iter().filter(|c| **c).count();
        let energy_before: f64 = self.sim.energy_j.iter().sum();
        let arrived_before = self.sim.arrival.iter().filter(|a| a.is_some()).count();
        self.sim.step(&self.actions, self.lower.as_mut());
        let mut r = RewardTerms::default();
        let collected = self.sim.collected.iter().filter(|c| **c).count();
        r.collect = (self.cfg.collect_reward + self.completion) * (collected - collected_before) as f64;
        let infeasible = self.sim.links.iter().flatten().filter(|l| !l.outcome.feasible).count();
        r.qos = -self.cfg.qos_penalty * infeasible as f64;
        let energy: f64 = self.sim.energy_j.iter().sum();
        r.energy = -self.cfg.energy_penalty_per_kj * (energy - energy_before) * 1e-3;
        let after_phi = -phi(&self.sim);
        r.distance = self.home_per_km * (self.cfg.gamma * after_phi - before_phi);
        let arrived = self.sim.arrival.iter().filter(|a| a.is_some()).count();
        r.terminal = (self.cfg.goal_reward + self.completion) * (arrived - arrived_before) as f64;
        let done = arrived == m;
        let truncated = !done && (self.sim.t >= self.budget_slots || self.sim.done());
        if done || truncated {
            r.terminal -= self.cfg.missed_penalty * (self.devices() - collected) as f64;
        }
        StepOutcome { reward: r, done, truncated }
    }
}

/// [`Env::completion_bonus`] of `inst` under `cfg`.
fn completion_bonus(inst: &Instance, cfg: &EnvConfig) -> f64 {
    let p = &inst.propulsion;
    let slot_j =
        p.slot_energy(true, inst.speed_m_s, inst.slot_s).max(p.slot_energy(false, inst.speed_m_s, inst.slot_s));
    cfg.energy_penalty_per_kj * 1e-3 * slot_j * (inst.uavs * inst.budget_slots()) as f64 + 1.0
}

/// Where each UAV ends its move this slot (`None`: not flying), as the
/// masks and the flyer see the moves fixed before a UAV's.
pub type Ends = [Option<[f64; 3]>; crate::limits::MAX_UAVS];

/// The most candidates of the "next MD to visit" head.
pub const MAX_TOUR: usize = 16;

/// The entries of the heading head after the compass: none, the three
/// target-relative ones, or the tour's candidates and the goal.
pub fn target_headings(cfg: &EnvConfig) -> usize {
    match (cfg.target_relative, cfg.tour.min(MAX_TOUR)) {
        (false, _) => 0,
        (true, 0) => 3,
        (true, k) => k + 1,
    }
}

/// The length of one UAV's observation with `m` UAVs, `n` devices and
/// `tour` candidates ([`Env::observe`]).
pub fn obs_dim(m: usize, n: usize, tour: usize) -> usize {
    2 + 2 + 1 + 3 * n + 2 + 2 * m.saturating_sub(1) + 2 + m + if tour > 0 { 4 * tour + 1 } else { 0 }
}

/// The length of the centralised critic's input ([`Env::state`]).
pub fn state_dim(m: usize, n: usize, tour: usize) -> usize {
    m * obs_dim(m, n, tour) + 3 * n
}
