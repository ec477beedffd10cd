//! The reward `Rc + Rq + Pe + Pd` with its terminal terms, and the step
//! that computes it: the schedule resolved, the moves made safe, the
//! simulator stepped.

use super::{Env, EnvConfig, RewardTerms, StepOutcome};
use crate::model::Instance;
use crate::sim::Sim;

impl Env<'_> {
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
    pub(super) fn advance(&mut self) -> StepOutcome {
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
pub(super) fn completion_bonus(inst: &Instance, cfg: &EnvConfig) -> f64 {
    let p = &inst.propulsion;
    let slot_j =
        p.slot_energy(true, inst.speed_m_s, inst.slot_s).max(p.slot_energy(false, inst.speed_m_s, inst.slot_s));
    cfg.energy_penalty_per_kj * 1e-3 * slot_j * (inst.uavs * inst.budget_slots()) as f64 + 1.0
}
