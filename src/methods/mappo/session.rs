//! The one training loop: `dlrc solve --method mappo` (and drl-sc) and
//! `dlrc train` both run a [`Session`]. It owns the environments (one
//! layout computed once, on the scenario's lower layer), the trainer and
//! the greedy evaluations: the greedy policy is run before training (the
//! initial policy, or the checkpoint's), every [`EVAL_EVERY_ITERATIONS`]
//! iterations and at the end, and the best greedy run is kept (PPO's last
//! policy is not always its best; the simulator is deterministic, so the
//! run evaluated is the run flown). With `flown best` a sampled training
//! episode better than every run so far is kept too. Checkpoints go out and come in as
//! bytes; the caller does the IO.

use super::checkpoint;
use super::train::{EpisodeStats, Iteration, TrainConfig, Trainer, greedy_actions};
use crate::catalogue::Options;
use crate::env::{Env, Layout, VecEnv};
use crate::ir;
use crate::isac::select::lower_layer;
use crate::model::Instance;
use crate::plan::Radii;
use crate::sim::Action;
use std::ops::ControlFlow;

/// Iterations between evaluations of the greedy policy.
pub const EVAL_EVERY_ITERATIONS: usize = 10;

pub use super::select::Best;

/// One iteration's summary: episodes trained after it, the mean episode
/// reward and the value loss.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Logged {
    pub episodes: u64,
    pub mean_reward: f64,
    pub mean_energy_j: f64,
    pub mean_devices: f64,
    pub value_loss: f64,
}

/// A training session on one instance.
pub struct Session<'a> {
    pub inst: &'a Instance,
    /// The checkpoint key ([`checkpoint::learn_key`]).
    pub key: String,
    pub cfg: TrainConfig,
    pub envs: VecEnv<'a>,
    eval: Env<'a>,
    pub trainer: Trainer,
    /// The episode count the session started from (0, or a checkpoint's).
    pub started_at: u64,
    /// Every iteration of this session, in order.
    pub log: Vec<Logged>,
    /// Every greedy evaluation: (episodes trained, energy, stats).
    pub evaluations: Vec<(u64, EpisodeStats)>,
    /// The first evaluation's simulator actions (the initial policy's
    /// greedy run), slot by slot.
    pub initial_actions: Vec<Vec<Action>>,
    best: Option<Best>,
    since_eval: usize,
}

impl<'a> Session<'a> {
    /// A fresh session: the learner's options `o`, the scenario's lower
    /// layer `lower` (every environment gets its own), the checkpoint key,
    /// and the learner seed's offset (`dlrc train --seeds`: 0, 1, ...). The
    /// seed is the scenario's, so `--seed` changes the training too.
    pub fn new(
        inst: &'a Instance,
        o: &Options,
        lower: &ir::LowerLayer,
        key: String,
        seed_offset: u64,
    ) -> Result<Self, String> {
        let cfg = TrainConfig::from_options(o, inst.seed.wrapping_add(seed_offset));
        let layout = Layout::new(inst, lower_layer(lower).as_mut(), &cfg.env);
        let settings = lower.clone();
        let mk = move || lower_layer(&settings);
        let envs = VecEnv::with_layout(inst, cfg.envs, &mk, cfg.env, &layout);
        let eval = Env::with_layout(inst, mk(), cfg.env, layout);
        let trainer = Trainer::new(&envs[0], cfg)?;
        Ok(Session {
            inst,
            key,
            cfg,
            envs,
            eval,
            trainer,
            started_at: 0,
            log: Vec::new(),
            evaluations: Vec::new(),
            initial_actions: Vec::new(),
            best: None,
            since_eval: 0,
        })
    }

    /// The initial policy's greedy run (its stats and simulator actions,
    /// slot by slot), once evaluated.
    pub fn initial_run(&self) -> Option<(&EpisodeStats, &[Vec<Action>])> {
        let (_, s0) = self.evaluations.first()?;
        (!self.initial_actions.is_empty()).then_some((s0, &self.initial_actions[..]))
    }

    /// The reach the MDP keeps each chain link within (infinite: no link
    /// mask).
    pub fn keep_m(&self) -> f64 {
        self.eval.layout().keep_m
    }

    /// Whether a checkpoint fits `inst` and the options `o` under `key`,
    /// without the session's layout (no scratch flights): the networks'
    /// sizes depend on the instance and the options only.
    pub fn check(
        inst: &Instance,
        o: &Options,
        lower: &ir::LowerLayer,
        key: &str,
        policy: &[u8],
        state: &str,
    ) -> Result<(), String> {
        let cfg = TrainConfig::from_options(o, inst.seed);
        let bare = Layout { radius: Radii::of(inst), keep_m: f64::INFINITY, lanes: vec![0; inst.devices.len()] };
        let env = Env::with_layout(inst, lower_layer(lower), cfg.env, bare);
        let mut t = Trainer::new(&env, cfg)?;
        checkpoint::load(&mut t, policy, state, key)
    }

    /// Goes on from a checkpoint (`policy.safetensors` and `state.json`
    /// bytes) trained under this session's key.
    pub fn restore(&mut self, policy: &[u8], state: &str) -> Result<(), String> {
        checkpoint::load(&mut self.trainer, policy, state, &self.key)?;
        self.started_at = self.trainer.episodes;
        self.best = None;
        self.evaluations.clear();
        Ok(())
    }

    /// The checkpoint's bytes: (`policy.safetensors`, `state.json`), the
    /// state naming the policy and `train_csv` (the train.csv written
    /// with them) by their digests.
    pub fn save(&self, train_csv: &str) -> Result<(Vec<u8>, String), String> {
        checkpoint::save(&self.trainer, &self.key, train_csv)
    }

    /// Episodes trained (a checkpoint's included).
    pub fn episodes(&self) -> u64 {
        self.trainer.episodes
    }

    /// Runs the greedy policy once and keeps the run when it is the best.
    pub fn evaluate(&mut self) -> EpisodeStats {
        let (actions, mut stats) = greedy_actions(&mut self.eval, &self.trainer.policy);
        if self.cfg.score_reflown {
            let flat: Vec<Action> = actions.iter().flatten().copied().collect();
            stats.reflown = Some(super::select::reflown_score(&mut self.eval, &flat, self.cfg.polish.scored()));
        }
        if self.evaluations.is_empty() {
            self.initial_actions = actions.clone();
        }
        self.evaluations.push((self.trainer.episodes, stats));
        if self.best.as_ref().is_none_or(|b| super::select::better(&stats, &b.stats, self.inst.uavs)) {
            self.best = Some(Best { actions, stats, episode: self.trainer.episodes, sampled: false });
        }
        self.since_eval = 0;
        stats
    }

    /// One iteration (a rollout in every environment, then the updates),
    /// logged.
    pub fn iterate(&mut self) -> Iteration {
        let before = self.trainer.episodes;
        let it = self.trainer.iterate(&mut self.envs);
        // A sampled episode better than the best run so far is kept (its
        // actions replay to the same schedule: the simulator is
        // deterministic). The policy that sampled it is the one before
        // this iteration's update.
        let m = self.inst.uavs.max(1);
        for (st, a) in it.episodes.iter().zip(&it.actions) {
            if !a.is_empty() && self.best.as_ref().is_some_and(|b| super::select::better(st, &b.stats, self.inst.uavs))
            {
                let actions = a.chunks(m).map(<[Action]>::to_vec).collect();
                self.best = Some(Best { actions, stats: *st, episode: before, sampled: true });
            }
        }
        let n = it.episodes.len().max(1) as f64;
        let mean = |f: &dyn Fn(&EpisodeStats) -> f64| it.episodes.iter().map(f).sum::<f64>() / n;
        self.log.push(Logged {
            episodes: self.trainer.episodes,
            mean_reward: mean(&|e| e.reward.total()),
            mean_energy_j: mean(&|e| e.energy_j),
            mean_devices: mean(&|e| e.devices as f64),
            value_loss: it.update.value_loss,
        });
        self.since_eval += 1;
        it
    }

    /// Trains until `episodes` are done: a greedy evaluation first (when
    /// none was made yet), every [`EVAL_EVERY_ITERATIONS`] iterations and
    /// after the last. `each` sees every iteration and may stop the loop
    /// (then no final evaluation is made).
    pub fn train_to(&mut self, episodes: u64, mut each: impl FnMut(&Session<'a>, &Iteration) -> ControlFlow<()>) {
        if self.evaluations.is_empty() {
            self.evaluate();
        }
        while self.trainer.episodes < episodes {
            let it = self.iterate();
            let last = self.trainer.episodes >= episodes;
            if self.since_eval >= EVAL_EVERY_ITERATIONS || last {
                self.evaluate();
            }
            if each(self, &it).is_break() {
                return;
            }
        }
    }

    /// The best greedy run evaluated (the first evaluation runs now when
    /// none was made).
    pub fn best(&mut self) -> &Best {
        if self.best.is_none() {
            self.evaluate();
        }
        self.best.as_ref().expect("an evaluation was made")
    }
}
