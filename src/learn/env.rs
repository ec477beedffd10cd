//! The paper's MDP (section IV) over the simulator: per-UAV observations
//! and the centralised state, a compound action per UAV (device, heading,
//! speed) with a mask per head, and the reward `Rc + Rq + Pe + Pd` with
//! terminal terms. The state sits behind methods; the simulator and the
//! lower layer are owned per environment, so many step in parallel.

use crate::isac::LowerLayer;
use crate::model::Instance;
use crate::sim::{Action, Sim};

/// The environment's options (`solver mappo { ... }`; docs/methods.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvConfig {
    /// Beyond the paper: two more heading choices, towards the chosen
    /// device and towards the goal (a compass alone costs path length).
    pub target_relative: bool,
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
    /// Terminal: reward per UAV that lands, penalty per device missed.
    pub goal_reward: f64,
    pub missed_penalty: f64,
    /// The discount the shaping uses (the learner's gamma).
    pub gamma: f64,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            target_relative: true,
            collect_reward: 10.0,
            qos_penalty: 1.0,
            energy_penalty_per_kj: 0.1,
            distance_penalty_per_km: 1.0,
            goal_reward: 10.0,
            missed_penalty: 10.0,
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
}

impl<'a> Env<'a> {
    pub fn new(inst: &'a Instance, lower: Box<dyn LowerLayer + Send + 'a>, cfg: EnvConfig) -> Self {
        let mut sim = Sim::new(inst);
        sim.record = false;
        let budget_slots = ((inst.mission_budget_s / inst.slot_s).floor() as usize).min(inst.slots);
        Env {
            inst,
            sim,
            lower,
            cfg,
            budget_slots,
            actions: vec![Action::HOVER; inst.uavs],
            sched: vec![None; inst.uavs],
        }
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
        [self.devices() + 1, self.inst.headings + if self.cfg.target_relative { 2 } else { 0 }, 2]
    }
    pub fn obs_dim(&self) -> usize {
        let (m, n) = (self.agents(), self.devices());
        2 + 2 + 1 + 3 * n + 2 + 2 * m.saturating_sub(1) + 1 + m
    }
    pub fn state_dim(&self) -> usize {
        self.agents() * self.obs_dim() + 3 * self.devices()
    }

    /// UAV `u`'s observation, normalised to O(1): heading (cos, sin),
    /// position, residual energy, every device's relative position and
    /// collected flag, the landing point, the other UAVs, time, agent id.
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
        for v in 0..inst.uavs {
            put(if v == u { 1.0 } else { 0.0 });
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
    /// stays); headings whose move leaves the area or breaks the safe
    /// distance are excluded, and flying when no heading is safe. A UAV
    /// that has landed may only hover.
    pub fn masks(
        &self,
        u: usize,
        before: &[AgentAction],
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
        // The moves already fixed this slot, the others where they are.
        let mut ends = [None; crate::limits::MAX_UAVS];
        for v in 0..inst.uavs.min(ends.len()) {
            ends[v] = self.sim.active(v).then_some(self.sim.pos[v]);
        }
        for (v, a) in before.iter().enumerate() {
            if self.sim.active(v) {
                ends[v] = Some(self.sim.next_position(v, &self.to_action(v, a)));
            }
        }
        let m = inst.uavs.min(ends.len());
        for (k, ok) in heading.iter_mut().enumerate() {
            let a = self.to_action(u, &AgentAction { device: n as u32, heading: k as u32, speed: 1 });
            *ok = self.sim.safe_move(u, self.sim.next_position(u, &a), &ends[..m]);
        }
        speed[1] = heading.iter().any(|x| *x);
        if !speed[1] {
            heading[0] = true;
        }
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
        let mv = if k < h && !near_goal {
            Action { device: None, heading_rad: std::f64::consts::TAU * k as f64 / h as f64, speed_m_s: inst.speed_m_s }
        } else if k == h && (a.device as usize) < n && !near_goal {
            let d = inst.devices[a.device as usize].position_m;
            self.sim.towards(u, [d[0], d[1]])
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
        for (u, a) in joint.iter().enumerate().take(m) {
            self.actions[u] = self.to_action(u, a);
        }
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
        r.collect = self.cfg.collect_reward * (collected - collected_before) as f64;
        let infeasible = self.sim.links.iter().flatten().filter(|l| !l.outcome.feasible).count();
        r.qos = -self.cfg.qos_penalty * infeasible as f64;
        let energy: f64 = self.sim.energy_j.iter().sum();
        r.energy = -self.cfg.energy_penalty_per_kj * (energy - energy_before) * 1e-3;
        let after_phi = -phi(&self.sim);
        r.distance = self.cfg.distance_penalty_per_km * (self.cfg.gamma * after_phi - before_phi);
        let arrived = self.sim.arrival.iter().filter(|a| a.is_some()).count();
        r.terminal = self.cfg.goal_reward * (arrived - arrived_before) as f64;
        let done = arrived == m;
        let truncated = !done && (self.sim.t >= self.budget_slots || self.sim.done());
        if done || truncated {
            r.terminal -= self.cfg.missed_penalty * (self.devices() - collected) as f64;
        }
        StepOutcome { reward: r, done, truncated }
    }
}
