//! `mappo` (alias `drl-sdr`), the paper's DRL-SDR: MAPPO trained on the
//! instance (`learn::train`), then run greedily under the masks; its
//! actions are replayed on the simulator the schedule comes from, so the
//! schedule and its verification are those of every other method.

use super::registry::Options;
use super::{Checkpoint, Method, MethodReport, Progress, RunStatus, Series};
use crate::isac::LowerLayer;
use crate::isac::reduced::{DEFAULT_MAX_ITERATIONS, DEFAULT_TOLERANCE, Reduced};
use crate::learn::checkpoint;
use crate::learn::env::{Env, VecEnv};
use crate::learn::train::{EpisodeStats, TrainConfig, Trainer, greedy_actions};
use crate::model::Instance;
use crate::sim::{Action, Sim};

/// Iterations between evaluations of the greedy policy.
pub const EVAL_EVERY_ITERATIONS: usize = 10;

/// Whether greedy run `a` beats `b`: every UAV landed, then more devices,
/// then fewer infeasible link-slots, then less energy.
fn better(a: &EpisodeStats, b: &EpisodeStats, uavs: usize) -> bool {
    let key = |s: &EpisodeStats| (s.landed == uavs, s.devices, std::cmp::Reverse(s.infeasible_link_slots));
    match key(a).cmp(&key(b)) {
        std::cmp::Ordering::Equal => a.energy_j < b.energy_j,
        o => o == std::cmp::Ordering::Greater,
    }
}

pub struct Mappo {
    name: &'static str,
    cfg: TrainConfig,
    episodes: usize,
    progress: Option<Progress>,
    /// A trainer restored from a checkpoint.
    restored: Option<Trainer>,
}

/// Builds `mappo` from the scenario's `solver mappo { ... }`.
pub fn build(o: &Options) -> Box<dyn Method> {
    build_named("mappo", o)
}

/// Builds `drl-sc` from `solver drl-sc { ... }`: the same learner, run on
/// the instance of the separate-radar hardware ([`super::method_ir`]).
pub fn build_drl_sc(o: &Options) -> Box<dyn Method> {
    build_named("drl-sc", o)
}

fn build_named(name: &'static str, o: &Options) -> Box<dyn Method> {
    Box::new(Mappo {
        name,
        cfg: TrainConfig::from_options(o, 0),
        episodes: o.int("episodes").max(1),
        progress: None,
        restored: None,
    })
}

/// The lower layer the environments use (the exact reduced form).
fn lower() -> Box<dyn LowerLayer + Send> {
    Box::new(Reduced::new(DEFAULT_TOLERANCE, DEFAULT_MAX_ITERATIONS))
}

impl Mappo {
    /// The learner's options, keyed by the scenario's seed (initialisation,
    /// sampling, minibatch order), so that `--seed` changes the training
    /// too; `dlrc train` keys the same way.
    fn config(&self, inst: &Instance) -> TrainConfig {
        TrainConfig { seed: 1u64.wrapping_add(inst.seed.wrapping_mul(0x9e37_79b9_7f4a_7c15)), ..self.cfg }
    }
}

impl Method for Mappo {
    fn name(&self) -> &'static str {
        self.name
    }
    fn connected(&self) -> bool {
        true
    }
    fn set_progress(&mut self, p: Progress) {
        self.progress = Some(p);
    }
    fn set_checkpoint(&mut self, inst: &Instance, c: &Checkpoint, key: &str) -> Result<(), String> {
        let cfg = self.config(inst);
        let mut t = Trainer::new(&Env::new(inst, lower(), cfg.env), cfg)?;
        checkpoint::load(&mut t, &c.policy, &c.state, key)?;
        self.restored = Some(t);
        Ok(())
    }
    fn run(&mut self, sim: &mut Sim, lower_layer: &mut dyn LowerLayer) -> MethodReport {
        let inst = sim.inst;
        let cfg = self.config(inst);
        let mk = lower;
        let mut envs = VecEnv::new(inst, cfg.envs, mk, cfg.env);
        let restored = self.restored.take();
        let from = restored.as_ref().map(|t| t.episodes);
        let mut trainer = match restored.map_or_else(|| Trainer::new(&envs[0], cfg), Ok) {
            Ok(t) => t,
            Err(why) => {
                let hover = vec![Action::HOVER; inst.uavs];
                while !sim.done() {
                    sim.step(&hover, lower_layer);
                }
                let mut report = MethodReport::finished();
                report.status = RunStatus::GaveUp(why);
                return report;
            }
        };
        let left = (self.episodes as u64).saturating_sub(trainer.episodes) as usize;
        let iterations = left.div_ceil(cfg.envs);
        let mut reward = Vec::with_capacity(iterations);
        let mut value_loss = Vec::with_capacity(iterations);
        let mut greedy = Vec::new();
        let mut eval = envs[0].sibling(mk());
        // The greedy policy is evaluated before training (the initial
        // policy, or the checkpoint's), every few iterations and at the
        // end, and the best greedy run is the one flown (PPO's last policy
        // is not always its best; the simulator is deterministic, so the
        // run evaluated is the run flown).
        let (plan, stats) = greedy_actions(&mut eval, &trainer.policy);
        greedy.push([trainer.episodes as f64, stats.energy_j]);
        let mut best = (plan, stats, trainer.episodes);
        for it in 0..iterations {
            let r = trainer.iterate(&mut envs);
            let n = r.episodes.len().max(1) as f64;
            let x = trainer.episodes as f64;
            reward.push([x, r.episodes.iter().map(|e| e.reward.total()).sum::<f64>() / n]);
            value_loss.push([x, r.update.value_loss]);
            if (it + 1) % EVAL_EVERY_ITERATIONS == 0 || it + 1 == iterations {
                let (plan, stats) = greedy_actions(&mut eval, &trainer.policy);
                greedy.push([x, stats.energy_j]);
                if better(&stats, &best.1, inst.uavs) {
                    best = (plan, stats, trainer.episodes);
                }
            }
            if let Some(p) = &self.progress {
                p((it + 1) as f64 / iterations as f64 * 0.99);
            }
        }
        let (plan, stats, at) = best;
        for acts in &plan {
            if sim.done() {
                break;
            }
            sim.step(acts, lower_layer);
        }
        let hover = vec![Action::HOVER; inst.uavs];
        while !sim.done() {
            sim.step(&hover, lower_layer);
        }
        let mut report = MethodReport::finished();
        report.history.push(Series {
            name: "episode reward".into(),
            x_label: "episode".into(),
            y_label: "reward".into(),
            points: reward,
        });
        report.history.push(Series {
            name: "greedy run energy".into(),
            x_label: "episode".into(),
            y_label: "energy (J)".into(),
            points: greedy,
        });
        report.history.push(Series {
            name: "value loss".into(),
            x_label: "episode".into(),
            y_label: "value loss".into(),
            points: value_loss,
        });
        if let Some(e) = from {
            report.notes.push(format!(
                "started from the checkpoint (trained {e} episodes); {} more trained here",
                trainer.episodes - e
            ));
        }
        report.notes.push(format!(
            "trained {} episodes in {} environments ({} iterations, hidden {}, {} actor and {} critic parameters, updates on {}); the greedy run flown is the best of those evaluated before training and every {} iterations (after episode {at}): {} of {} devices, {} of {} UAVs landed",
            trainer.episodes,
            cfg.envs,
            iterations,
            cfg.hidden,
            trainer.policy.ppo.actor.parameters(),
            trainer.policy.ppo.critic.parameters(),
            trainer.backend(),
            EVAL_EVERY_ITERATIONS,
            stats.devices,
            inst.devices.len(),
            stats.landed,
            inst.uavs
        ));
        if stats.landed < inst.uavs {
            report.status = RunStatus::GaveUp(format!(
                "the trained policy landed {} of {} UAVs within the budget (train longer: `solver mappo {{ episodes N }}`)",
                stats.landed, inst.uavs
            ));
        }
        report
    }
}
