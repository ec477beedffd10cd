//! MAPPO training over many environments: rollouts of whole episodes
//! (each environment samples from its own seeded stream, so results do not
//! depend on the thread count), GAE per agent, advantage normalisation,
//! value normalisation, and epochs of shuffled minibatches.

use super::nn::{Mlp, Tape};
pub use super::ppo::TchDevice;
use super::ppo::{Minibatch, Ppo, PpoBackend, PpoConfig, UpdateStats, ValueNorm, gae, masked_log_softmax};
use crate::env::{AgentAction, Env, EnvConfig, RewardTerms};
use crate::sim::Action;
use faer::Mat;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rayon::prelude::*;

/// The learner's options (`solver mappo { ... }`; Table I where it gives them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrainConfig {
    pub hidden: usize,
    pub minibatch: usize,
    pub epochs: usize,
    /// Environments stepped together; one episode each per iteration.
    pub envs: usize,
    pub gamma: f64,
    pub lambda: f64,
    /// The KL early stop: an iteration's epochs end after the minibatch
    /// whose approximate KL to the sampling policy exceeds 1.5 times this
    /// (0: never).
    pub target_kl: f64,
    pub seed: u64,
    pub ppo: PpoConfig,
    pub env: EnvConfig,
    /// Beyond the paper: a logit added at initialisation to the actor's
    /// output bias for "nearest device of my lane" (with target-relative
    /// headings) and for flying at `V`, so that the initial policy leans
    /// towards the lane prior instead of a uniform draw; 0 is the plain
    /// orthogonal initialisation. Training moves the biases as any weight.
    pub prior: f64,
    /// Where the PPO updates run (the rollouts always run on faer).
    pub backend: Backend,
    /// Keep the sampled episodes' simulator actions, so that the best one
    /// can be flown (`flown best`).
    pub keep_sampled: bool,
    /// Where the actor's advantages come from.
    pub advantage: AdvantageKind,
    /// Score every episode by its tour re-flown (`refly scored`):
    /// [`EpisodeStats::reflown`] picks the run flown and, with `advantage
    /// rank`, ranks the iteration's episodes.
    pub score_reflown: bool,
    /// With `advantage rank`: the best episode seen so far (the elite) is
    /// replayed under the current policy every iteration and ranked, and
    /// trained on, beside the iteration's own episodes (`elite on`), so the
    /// policy climbs from the best schedule found instead of drifting from
    /// it (self-imitation; the (1 + lambda) selection of evolution
    /// strategies).
    pub elite: bool,
    /// Improve each UAV's order of a re-flown tour by 2-opt
    /// (`polish`; [`crate::plan::split::polish`]).
    pub polish: Polish,
}

/// Where a re-flown tour's orders are improved by 2-opt, each UAV keeping
/// its devices (`polish`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Polish {
    /// Never: the tour is flown as learned.
    Off,
    /// In the flight flown only (the learned tour and its 2-opt, the
    /// better); training is unchanged.
    Flown,
    /// Also in every episode's score (`refly scored`), so the episodes
    /// are ranked by the polished tour: the policy learns who serves which
    /// devices, and the order is 2-opt's.
    Scored,
}

impl Polish {
    pub fn from_name(s: &str) -> Polish {
        match s {
            "flown" => Polish::Flown,
            "scored" => Polish::Scored,
            _ => Polish::Off,
        }
    }
    /// Whether the episodes' scores are polished.
    pub fn scored(self) -> bool {
        self == Polish::Scored
    }
}

/// The best episode seen (`elite on`): its joint actions, slot-major
/// (`agents` per slot, device, heading and speed indices), and its key in
/// P1's order ([`rank_key`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Elite {
    pub actions: Vec<[u32; 3]>,
    pub key: (usize, f64),
}

/// An episode's place in P1's order: violations (devices and UAVs missed,
/// infeasible link slots), then energy; its re-flown tour's when it was
/// scored so (`refly scored`), else its MDP flight's.
pub fn rank_key(e: &EpisodeStats, devices: usize, agents: usize) -> (usize, f64) {
    let r = e.reflown.unwrap_or_else(|| e.mdp_score(devices, agents));
    (r.missed + r.broken, r.energy_j)
}

/// P1's order of two [`rank_key`]s: fewer violations, then less energy.
fn key_order(a: (usize, f64), b: (usize, f64)) -> std::cmp::Ordering {
    a.0.cmp(&b.0).then(a.1.total_cmp(&b.1))
}

/// Where the actor's advantages come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AdvantageKind {
    /// GAE on the critic's values (MAPPO).
    #[default]
    Gae,
    /// Each episode's rank among the iteration's episodes by P1's order:
    /// fewer violations (devices missed, UAVs not landed, infeasible link
    /// slots) first, then less energy; every sample of an episode gets its
    /// episode's centred, standardised rank (fitness shaping, as in
    /// evolution strategies, with the iteration's episodes as the baseline,
    /// as in REINFORCE with a leave-one-out or a shared baseline). The
    /// environment is deterministic and every episode starts from the same
    /// state, so the episodes of an iteration are draws of one policy on
    /// one problem and their ranking is P1's own, whatever the reward's
    /// weights and discount.
    Rank,
}

impl AdvantageKind {
    pub fn from_name(s: &str) -> Self {
        if s == "rank" { AdvantageKind::Rank } else { AdvantageKind::Gae }
    }
}

/// Centred ranks of the episodes by (violations, energy), standardised to
/// mean 0 and standard deviation 1 (ties share their mean rank; all tied:
/// all 0). An episode scored by its re-flown tour ([`EpisodeStats::reflown`],
/// `refly scored`) is ranked by that flight, the one that would be flown.
pub fn rank_advantages(episodes: &[EpisodeStats], devices: usize, agents: usize) -> Vec<f64> {
    let key = |e: &EpisodeStats| rank_key(e, devices, agents);
    let n = episodes.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| key_order(key(&episodes[a]), key(&episodes[b])));
    // Best first: the best episode gets the highest score.
    let mut score = vec![0.0f64; n];
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && key(&episodes[order[j]]) == key(&episodes[order[i]]) {
            j += 1;
        }
        let mean_rank = (i + j - 1) as f64 / 2.0;
        for &k in &order[i..j] {
            score[k] = -mean_rank;
        }
        i = j;
    }
    let mean = score.iter().sum::<f64>() / n.max(1) as f64;
    let sd = (score.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / n.max(1) as f64).sqrt();
    score.iter().map(|s| if sd > 1e-12 { (s - mean) / sd } else { 0.0 }).collect()
}

/// Where the PPO updates run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    /// Pure Rust on faer: deterministic, bit-identical on resume.
    #[default]
    Faer,
    /// libtorch (feature `tch`), on the device chosen.
    Tch(TchDevice),
}

impl Backend {
    /// From the options `backend` (`faer`, `tch`) and `device` (`auto`,
    /// `cpu`, `cuda`).
    pub fn from_names(backend: &str, device: &str) -> Self {
        match backend {
            "tch" => Backend::Tch(match device {
                "cpu" => TchDevice::Cpu,
                "cuda" => TchDevice::Cuda,
                _ => TchDevice::Auto,
            }),
            _ => Backend::Faer,
        }
    }

    /// The learner that runs the updates off faer, or `None` for faer
    /// itself (the policy's own learner).
    fn learner(self, ppo: &Ppo<f32>) -> Result<Option<Box<dyn PpoBackend + Send>>, String> {
        match self {
            Backend::Faer => Ok(None),
            #[cfg(feature = "tch")]
            Backend::Tch(d) => {
                let device = super::torch::device(d)?;
                Ok(Some(Box::new(super::torch::TchPpo::from_ppo(ppo, device))))
            }
            #[cfg(not(feature = "tch"))]
            Backend::Tch(_) => {
                let _ = ppo;
                Err("`backend tch` needs dlrc built with the `tch` feature (rebuild with `--features tch`)".into())
            }
        }
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            hidden: 256,
            minibatch: 256,
            epochs: 5,
            envs: 4,
            gamma: 0.99,
            lambda: 0.95,
            target_kl: 0.02,
            seed: 1,
            ppo: PpoConfig::default(),
            env: EnvConfig::default(),
            prior: 2.0,
            backend: Backend::Faer,
            keep_sampled: true,
            advantage: AdvantageKind::Rank,
            score_reflown: true,
            elite: true,
            polish: Polish::Flown,
        }
    }
}

impl TrainConfig {
    /// The options of `solver mappo { ... }` (each with its one default in
    /// the registry); the seed is the scenario's, mixed.
    pub fn from_options(o: &crate::catalogue::Options, scenario_seed: u64) -> Self {
        TrainConfig {
            hidden: o.int("hidden").max(1),
            minibatch: o.int("minibatch").max(1),
            epochs: o.int("epochs").max(1),
            envs: o.int("envs").max(1),
            gamma: o.num("discount"),
            lambda: o.num("gae_lambda"),
            target_kl: o.num("target_kl"),
            seed: 1u64.wrapping_add(scenario_seed.wrapping_mul(0x9e37_79b9_7f4a_7c15)),
            ppo: PpoConfig {
                clip: o.num("clip"),
                entropy_coef: o.num("entropy"),
                actor_lr: o.num("actor_lr"),
                critic_lr: o.num("critic_lr"),
                ..PpoConfig::default()
            },
            env: crate::methods::method::masks_config(
                o,
                EnvConfig {
                    target_relative: o.sym("headings") != "compass",
                    tour: if o.sym("headings") == "tour" { o.int("tour_candidates") } else { 0 },
                    collect_reward: o.num("collect_reward"),
                    qos_penalty: o.num("qos_penalty"),
                    energy_penalty_per_kj: o.num("energy_penalty"),
                    distance_penalty_per_km: o.num("distance_penalty"),
                    home_shaping: o.sym("home_shaping") != "off",
                    goal_reward: o.num("goal_reward"),
                    missed_penalty: o.num("missed_penalty"),
                    complete_first: o.sym("complete_first") != "off",
                    gamma: o.num("discount"),
                    ..EnvConfig::default()
                },
            ),
            prior: o.num("prior"),
            backend: Backend::from_names(o.sym("backend"), o.sym("device")),
            keep_sampled: o.sym("flown") != "greedy",
            advantage: AdvantageKind::from_name(o.sym("advantage")),
            score_reflown: o.sym("refly") == "scored",
            elite: crate::ir::elite_on(o.sym("elite"), o.num("prior")),
            polish: Polish::from_name(o.sym("polish")),
        }
    }
}

/// One episode's record.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EpisodeStats {
    pub episode: u64,
    pub reward: RewardTerms,
    pub energy_j: f64,
    pub devices: usize,
    pub landed: usize,
    pub infeasible_link_slots: usize,
    pub slots: usize,
    /// With `refly scored`: the episode's tour re-flown
    /// ([`Env::reflown_score`]).
    pub reflown: Option<crate::plan::pass::Score>,
}

impl EpisodeStats {
    /// The episode's flight in the MDP as the planners score a flight:
    /// devices and UAVs missed of `devices` and `uavs`, infeasible link
    /// slots, energy.
    pub fn mdp_score(&self, devices: usize, uavs: usize) -> crate::plan::pass::Score {
        crate::plan::pass::Score {
            missed: devices.saturating_sub(self.devices) + uavs.saturating_sub(self.landed),
            broken: self.infeasible_link_slots,
            energy_j: self.energy_j,
        }
    }
}

/// One agent-step of a rollout.
struct Sample {
    obs: Vec<f32>,
    state: Vec<f32>,
    action: [u32; 3],
    mask: Vec<bool>,
    logp: f32,
    value: f32,
    /// The UAV was flying and had a choice (some head with two allowed
    /// entries): the sample enters the losses. Landed UAVs and UAVs forced
    /// home stay in the GAE (the team reward flows through them) but not
    /// in the batch (MAPPO's active masks).
    active: bool,
}

/// The policy: actor and critic on f32, with the value normaliser.
#[derive(Clone, Debug)]
pub struct Policy {
    pub ppo: Ppo<f32>,
    pub vnorm: ValueNorm,
}

impl Policy {
    pub fn new(obs_dim: usize, state_dim: usize, heads: [usize; 3], cfg: &TrainConfig) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let h = cfg.hidden;
        let total = heads.iter().sum();
        // The agent id is part of the observation (the actor is shared).
        let mut actor = Mlp::new(&[obs_dim, h, h, total], 0.01, &mut rng);
        let prior = cfg.prior as f32;
        if prior != 0.0
            && let Some(out) = actor.layers.last_mut()
        {
            // Heads: devices, headings (the lane heading first of the
            // target-relative ones, or of the tour's candidates, after the
            // compass), speeds (fly last).
            let after_compass = crate::env::target_headings(&cfg.env);
            if cfg.env.target_relative && heads[1] >= after_compass {
                out.b[heads[0] + heads[1] - after_compass] += prior;
            }
            out.b[heads[0] + heads[1] + 1] += prior;
        }
        let critic = Mlp::new(&[state_dim, h, h, 1], 1.0, &mut rng);
        // Rank advantages read no value: the critic is kept (a checkpoint
        // has one either way) but neither evaluated nor trained.
        let ppo = PpoConfig { critic: cfg.advantage == AdvantageKind::Gae, ..cfg.ppo };
        Policy { ppo: Ppo::new(actor, critic, heads.to_vec(), ppo, cfg.minibatch), vnorm: ValueNorm::default() }
    }
}

/// Samples one head from masked logits: greedy (`None`) or from the
/// stream. A masked entry is never returned.
pub fn sample_head(logits: &[f32], mask: &[bool], rng: Option<&mut ChaCha8Rng>, logp: &mut [f32]) -> (u32, f32) {
    masked_log_softmax(logits, mask, logp);
    let allowed = || logp.iter().enumerate().filter(|(k, _)| mask[*k]);
    let pick = match rng {
        None => allowed().max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0))).map(|(k, _)| k),
        Some(r) => {
            let u = ((r.next_u64() >> 11) as f64 / (1u64 << 53) as f64) as f32;
            let mut acc = 0.0f32;
            let mut last = None;
            let mut chosen = None;
            for (k, lp) in allowed() {
                acc += libm::expf(*lp);
                last = Some(k);
                if chosen.is_none() && u < acc {
                    chosen = Some(k);
                }
            }
            chosen.or(last)
        }
    };
    let k = pick.unwrap_or(0);
    (k as u32, if mask.get(k).copied().unwrap_or(false) { logp[k] } else { 0.0 })
}

/// Runs one episode in `env` with `policy`, sampling from `rng` (or
/// greedily), and returns its samples and stats.
fn episode(env: &mut Env<'_>, policy: &Policy, rng: Option<&mut ChaCha8Rng>, collect: bool, keep: bool) -> Run {
    let mut plan = Vec::new();
    let mut run = episode_with(env, policy, rng, None, collect, &mut |e| {
        if keep {
            plan.extend_from_slice(e.last_actions());
        }
    });
    run.3 = plan;
    run
}

/// An episode's samples per agent, its rewards, its stats and (when kept)
/// its simulator actions, slot-major (`agents` per slot).
type Run = (Vec<Vec<Sample>>, Vec<f64>, EpisodeStats, Vec<Action>);

fn episode_with(
    env: &mut Env<'_>,
    policy: &Policy,
    rng: Option<&mut ChaCha8Rng>,
    force: Option<&[[u32; 3]]>,
    collect: bool,
    after_step: &mut dyn FnMut(&Env<'_>),
) -> Run {
    let mut rng = rng;
    env.reset();
    let m = env.agents();
    let heads = env.heads();
    let total: usize = heads.iter().sum();
    let (od, sd) = (env.obs_dim(), env.state_dim());
    let actor = &policy.ppo.actor;
    let critic = &policy.ppo.critic;
    let mut atape = Tape::new(actor, m);
    let mut ctape = Tape::new(critic, 1);
    let mut state = vec![0.0f64; sd];
    let mut masks = vec![false; total];
    let mut logp = vec![0.0f32; total];
    let mut joint = vec![AgentAction::default(); m];
    let mut per_agent: Vec<Vec<Sample>> = (0..m).map(|_| Vec::new()).collect();
    let mut rewards = Vec::new();
    let mut stats = EpisodeStats::default();
    loop {
        // The state begins with every UAV's observation (`Env::state`):
        // the actor reads them there (observing costs, with the tour
        // head's lookahead aims, more than the rest of a slot).
        env.state(&mut state);
        let sf: Vec<f32> = state.iter().map(|x| *x as f32).collect();
        for u in 0..m {
            for (k, x) in sf[u * od..(u + 1) * od].iter().enumerate() {
                atape.input()[(k, u)] = *x;
            }
        }
        actor.forward(&mut atape);
        let value = if collect && policy.ppo.cfg.critic {
            for (k, x) in sf.iter().enumerate() {
                ctape.input()[(k, 0)] = *x;
            }
            critic.forward(&mut ctape);
            ctape.output()[(0, 0)]
        } else {
            0.0
        };
        // The moves fixed this slot, added in turn (the masks of UAV u
        // see those of the UAVs before it).
        let mut ends = env.slot_ends();
        for u in 0..m {
            let (dm, rest) = masks.split_at_mut(heads[0]);
            let (hm, sm) = rest.split_at_mut(heads[1]);
            env.masks_given(u, &joint[..u], &ends, dm, hm, sm);
            let col: Vec<f32> = (0..total).map(|k| atape.output()[(k, u)]).collect();
            let mut lp = [0.0f32; 3];
            let mut off = 0;
            let mut a = [0u32; 3];
            // A replayed episode's action (`force`), while the masks
            // allow it; else a draw (or the argmax).
            let forced = force.and_then(|f| f.get(stats.slots * m + u));
            for (h, &n) in heads.iter().enumerate() {
                let (k, l) = match forced.map(|f| f[h] as usize) {
                    Some(k) if k < n && masks[off + k] => {
                        masked_log_softmax(&col[off..off + n], &masks[off..off + n], &mut logp[off..off + n]);
                        (k as u32, logp[off + k])
                    }
                    _ => sample_head(
                        &col[off..off + n],
                        &masks[off..off + n],
                        rng.as_deref_mut(),
                        &mut logp[off..off + n],
                    ),
                };
                a[h] = k;
                lp[h] = l;
                off += n;
            }
            joint[u] = AgentAction { device: a[0], heading: a[1], speed: a[2] };
            env.fix_move(u, &joint[u], &mut ends);
            if collect {
                // Hovering, the heading has no effect: the head is stored
                // as one allowed entry (no log-probability, no entropy,
                // no gradient).
                if a[2] == 0 {
                    let hm = &mut masks[heads[0]..heads[0] + heads[1]];
                    hm.fill(false);
                    hm[a[1] as usize] = true;
                    lp[1] = 0.0;
                }
                let mut free = false;
                let mut off = 0;
                for &n in &heads {
                    free |= masks[off..off + n].iter().filter(|x| **x).count() > 1;
                    off += n;
                }
                per_agent[u].push(Sample {
                    obs: sf[u * od..(u + 1) * od].to_vec(),
                    state: sf.clone(),
                    action: a,
                    mask: masks.clone(),
                    logp: lp.iter().sum(),
                    value,
                    active: free && env.sim().active(u),
                });
            }
        }
        let out = env.step(&joint);
        after_step(env);
        stats.slots += 1;
        let r = out.reward;
        stats.reward.collect += r.collect;
        stats.reward.qos += r.qos;
        stats.reward.energy += r.energy;
        stats.reward.distance += r.distance;
        stats.reward.terminal += r.terminal;
        stats.infeasible_link_slots += env.sim().links.iter().flatten().filter(|l| !l.outcome.feasible).count();
        rewards.push(r.total());
        if out.done || out.truncated {
            break;
        }
    }
    let sim = env.sim();
    stats.energy_j = sim.energy_j.iter().sum();
    stats.devices = sim.collected.iter().filter(|c| **c).count();
    stats.landed = sim.arrival.iter().filter(|a| a.is_some()).count();
    (per_agent, rewards, stats, Vec::new())
}

/// An episode's joint actions, slot-major, from its samples per agent.
fn joint_actions(agents: &[Vec<Sample>]) -> Vec<[u32; 3]> {
    let slots = agents.first().map_or(0, Vec::len);
    (0..slots).flat_map(|t| agents.iter().map(move |s| s[t].action)).collect()
}

/// Runs the policy greedily under the masks (for `dlrc solve`) and
/// returns the simulator actions of every slot, to be replayed on the
/// simulator the schedule comes from, and the episode's stats.
pub fn greedy_actions(env: &mut Env<'_>, policy: &Policy) -> (Vec<Vec<crate::sim::Action>>, EpisodeStats) {
    let mut plan = Vec::new();
    let (_, _, s, _) = episode_with(env, policy, None, None, false, &mut |e| plan.push(e.last_actions().to_vec()));
    (plan, s)
}

/// The trainer: the policy, the learner's stream and the episode count.
/// With [`Backend::Tch`] the updates run on libtorch and the weights come
/// back to the policy after each iteration (the rollouts and checkpoints
/// use the policy's faer networks).
pub struct Trainer {
    pub cfg: TrainConfig,
    pub policy: Policy,
    pub episodes: u64,
    pub rng: ChaCha8Rng,
    /// The best episode seen (`elite on`).
    pub elite: Option<Elite>,
    learner: Option<Box<dyn PpoBackend + Send>>,
}

/// What one iteration (a rollout of `envs` episodes and the updates) gives.
#[derive(Clone, Debug, Default)]
pub struct Iteration {
    pub episodes: Vec<EpisodeStats>,
    /// Each episode's simulator actions, slot-major (empty unless
    /// [`TrainConfig::keep_sampled`]).
    pub actions: Vec<Vec<Action>>,
    pub update: UpdateStats,
    /// The elite (`elite on`) was replayed and trained on this iteration.
    pub elite_replayed: bool,
}

impl Trainer {
    /// A fresh trainer for `env`'s sizes; fails when the backend cannot
    /// run here (no `tch` feature, no CUDA device for `device cuda`).
    pub fn new(env: &Env<'_>, cfg: TrainConfig) -> Result<Self, String> {
        let policy = Policy::new(env.obs_dim(), env.state_dim(), env.heads(), &cfg);
        Ok(Trainer {
            learner: cfg.backend.learner(&policy.ppo)?,
            policy,
            episodes: 0,
            rng: ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x5eed_1ea2),
            elite: None,
            cfg,
        })
    }

    /// Where the updates run (`faer`, `libtorch cpu`, `libtorch cuda:0`).
    pub fn backend(&self) -> String {
        self.learner.as_ref().map_or_else(|| "faer".into(), |l| l.describe())
    }

    /// Hands the policy's state to the backend after it was replaced (a
    /// checkpoint loaded).
    pub fn reload_backend(&mut self) {
        if let Some(l) = &mut self.learner {
            l.load(&self.policy.ppo);
        }
    }

    /// One iteration over `envs` (one episode each, in parallel), then the
    /// PPO epochs. Each environment's stream is keyed by (seed, episode
    /// number), so the result does not depend on the threads.
    pub fn iterate(&mut self, envs: &mut [Env<'_>]) -> Iteration {
        let base = self.episodes;
        let seed = self.cfg.seed;
        let policy = &self.policy;
        let (keep, reflown, polish) = (self.cfg.keep_sampled, self.cfg.score_reflown, self.cfg.polish.scored());
        let mut runs: Vec<Run> = envs
            .par_iter_mut()
            .enumerate()
            .map(|(k, env)| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(base + k as u64 + 1);
                let (s, r, mut st, mut a) = episode(env, policy, Some(&mut rng), true, keep || reflown);
                st.episode = base + k as u64 + 1;
                if reflown {
                    st.reflown = Some(env.reflown_score(&a, polish));
                }
                if !keep {
                    a.clear();
                }
                (s, r, st, a)
            })
            .collect();
        self.episodes += envs.len() as u64;
        let own = runs.len();
        // The elite, replayed under the current policy (its samples carry
        // today's log-probabilities and values, so the PPO ratio starts at
        // 1), ranked with the iteration's episodes and trained on.
        let rank = self.cfg.advantage == AdvantageKind::Rank;
        let mut elite_replayed = false;
        if rank
            && self.cfg.elite
            && let (Some(e), Some(env)) = (&self.elite, envs.first_mut())
        {
            let (s, r, mut st, _) = episode_with(env, &self.policy, None, Some(&e.actions), true, &mut |_| {});
            // The simulator is deterministic, so the replay flies the
            // elite's actions again; it is trained on only if it did.
            if joint_actions(&s) == e.actions {
                // Ranked by its own key (its re-flown score, when scored so).
                st.reflown = Some(crate::plan::pass::Score { missed: e.key.0, broken: 0, energy_j: e.key.1 });
                runs.push((s, r, st, Vec::new()));
                elite_replayed = true;
            }
        }
        // GAE per agent over each episode (the team reward, the critic's
        // value in return units), then the normalisers.
        let (g, l) = (self.cfg.gamma, self.cfg.lambda);
        let mut samples: Vec<Sample> = Vec::new();
        let mut advs: Vec<f64> = Vec::new();
        let mut rets: Vec<f64> = Vec::new();
        for (agents, rewards, _, _) in &runs {
            let done_last = true;
            for s in agents {
                let mut values: Vec<f64> =
                    s.iter().map(|x| self.policy.vnorm.denormalize(f64::from(x.value))).collect();
                values.push(0.0);
                let mut dones = vec![false; rewards.len()];
                if let Some(d) = dones.last_mut() {
                    *d = done_last;
                }
                let (a, r) = gae(rewards, &values, &dones, g, l);
                advs.extend(a);
                rets.extend(r);
            }
        }
        let ranked: Vec<EpisodeStats> = runs.iter().map(|r| r.2).collect();
        let episodes: Vec<EpisodeStats> = ranked[..own].to_vec();
        if rank && let Some(env) = envs.first() {
            let (d, m) = (env.devices(), env.agents());
            let ranks = rank_advantages(&ranked, d, m);
            if self.cfg.elite {
                // The iteration's best replaces the elite when it comes
                // strictly before it.
                let best = (0..own).min_by(|&a, &b| key_order(rank_key(&ranked[a], d, m), rank_key(&ranked[b], d, m)));
                if let Some(b) = best {
                    let key = rank_key(&ranked[b], d, m);
                    if self.elite.as_ref().is_none_or(|e| key_order(key, e.key).is_lt()) {
                        self.elite = Some(Elite { actions: joint_actions(&runs[b].0), key });
                    }
                }
            }
            advs.clear();
            for ((agents, _, _, _), r) in runs.iter().zip(&ranks) {
                for s in agents {
                    advs.extend(std::iter::repeat_n(*r, s.len()));
                }
            }
        }
        let mut actions = Vec::with_capacity(runs.len());
        for (k, (agents, _, _, a)) in runs.into_iter().enumerate() {
            for s in agents {
                samples.extend(s);
            }
            if k < own {
                actions.push(a);
            }
        }
        // The active samples alone enter the normalisers and the losses.
        let keep: Vec<bool> = samples.iter().map(|s| s.active).collect();
        let pick =
            |xs: Vec<f64>| -> Vec<f64> { xs.into_iter().zip(&keep).filter(|(_, k)| **k).map(|(x, _)| x).collect() };
        let (advs, rets) = (pick(advs), pick(rets));
        samples.retain(|s| s.active);
        if self.policy.ppo.cfg.critic {
            self.policy.vnorm.update(&rets);
        }
        let adv_n: Vec<f32> = if self.cfg.advantage == AdvantageKind::Rank {
            // Already centred and scaled over the episodes.
            advs.iter().map(|a| *a as f32).collect()
        } else {
            let n = advs.len().max(1) as f64;
            let mean = advs.iter().sum::<f64>() / n;
            let sd = (advs.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / n).sqrt().max(1e-8);
            advs.iter().map(|a| ((a - mean) / sd) as f32).collect()
        };
        let ret_n: Vec<f32> = rets.iter().map(|r| self.policy.vnorm.normalize(*r) as f32).collect();
        let update = self.update(&samples, &adv_n, &ret_n);
        Iteration { episodes, actions, update, elite_replayed }
    }

    fn update(&mut self, samples: &[Sample], adv: &[f32], ret: &[f32]) -> UpdateStats {
        let b = self.cfg.minibatch;
        let Some(first) = samples.first() else { return UpdateStats::default() };
        let (od, sd, total) = (first.obs.len(), first.state.len(), first.mask.len());
        let mut obs = Mat::<f32>::zeros(od, b);
        let mut state = Mat::<f32>::zeros(sd, b);
        let mut actions = vec![0u32; 3 * b];
        let mut masks = vec![false; total * b];
        let (mut lp, mut av, mut rv, mut vv) = (vec![0f32; b], vec![0f32; b], vec![0f32; b], vec![0f32; b]);
        let mut idx: Vec<usize> = (0..samples.len()).collect();
        // Fewer samples than one minibatch: repeat them, so that a short
        // rollout still updates (each sample at most ceil(b / n) times).
        let n = idx.len();
        for k in n..b {
            idx.push(k % n);
        }
        let mut last = UpdateStats::default();
        let mut acc = UpdateStats::default();
        let mut count = 0.0;
        let mut kl = 0.0;
        let mut head_entropy = [0.0; 3];
        let kl_stop = if self.cfg.target_kl > 0.0 { 1.5 * self.cfg.target_kl } else { f64::INFINITY };
        'epochs: for _ in 0..self.cfg.epochs {
            // Fisher-Yates with the learner's stream.
            for i in (1..idx.len()).rev() {
                let j = (self.rng.next_u64() % (i as u64 + 1)) as usize;
                idx.swap(i, j);
            }
            for chunk in idx.chunks_exact(b) {
                for (c, &s) in chunk.iter().enumerate() {
                    let x = &samples[s];
                    for (k, v) in x.obs.iter().enumerate() {
                        obs[(k, c)] = *v;
                    }
                    for (k, v) in x.state.iter().enumerate() {
                        state[(k, c)] = *v;
                    }
                    actions[3 * c..3 * c + 3].copy_from_slice(&x.action);
                    masks[total * c..total * (c + 1)].copy_from_slice(&x.mask);
                    lp[c] = x.logp;
                    av[c] = adv[s];
                    rv[c] = ret[s];
                    vv[c] = x.value;
                }
                let mb = Minibatch {
                    obs: obs.as_ref(),
                    state: state.as_ref(),
                    actions: &actions,
                    masks: &masks,
                    old_logp: &lp,
                    advantages: &av,
                    returns: &rv,
                    old_values: &vv,
                };
                last = match &mut self.learner {
                    Some(l) => l.update(&mb),
                    None => self.policy.ppo.update(&mb),
                };
                acc.policy_loss += last.policy_loss;
                acc.value_loss += last.value_loss;
                acc.entropy += last.entropy;
                acc.clip_fraction += last.clip_fraction;
                for (a, h) in head_entropy.iter_mut().zip(last.head_entropy) {
                    *a += h;
                }
                kl = last.approx_kl;
                count += 1.0;
                if last.approx_kl > kl_stop {
                    break 'epochs;
                }
            }
        }
        if let Some(l) = &self.learner {
            l.store(&mut self.policy.ppo);
        }
        if count > 0.0 {
            last.policy_loss = acc.policy_loss / count;
            last.value_loss = acc.value_loss / count;
            last.entropy = acc.entropy / count;
            last.clip_fraction = acc.clip_fraction / count;
            last.head_entropy = head_entropy.map(|h| h / count);
        }
        // The KL of the last minibatch update (the one the early stop
        // looks at).
        last.approx_kl = kl;
        last.minibatches = count as usize;
        last
    }
}
