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

mod config;
mod masks;
mod observe;
mod reward;
mod tour;
mod vec;
pub use config::{EnvConfig, LaneRule};
pub use observe::{obs_dim, state_dim, target_headings};
pub use vec::VecEnv;

use reward::completion_bonus;

use crate::isac::LowerLayer;
use crate::model::Instance;
use crate::plan::Radii;
use crate::plan::leash::choose;
use crate::plan::links::los_reach;
use crate::plan::split::{self, Split};
use crate::sim::{Action, Sim};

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

    /// What flying an episode's tour as the planners fly a plan needs of
    /// this environment: the instance, its lower layer, the collection
    /// radii and the kept link reach (infinite: no link mask).
    pub fn planner_parts(&mut self) -> (&'a Instance, &mut dyn LowerLayer, &[f64], f64) {
        (self.inst, self.lower.as_mut(), &self.radius, self.keep_m)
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
}

/// Where each UAV ends its move this slot (`None`: not flying), as the
/// masks and the flyer see the moves fixed before a UAV's.
pub type Ends = [Option<[f64; 3]>; crate::limits::MAX_UAVS];

/// The most candidates of the "next MD to visit" head.
pub const MAX_TOUR: usize = 16;
