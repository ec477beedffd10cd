//! MAPPO training over many environments: each iteration a rollout of
//! whole episodes (each environment samples from its own seeded stream, so
//! results do not depend on the thread count), their scores, the elite,
//! the advantages (GAE per agent, or ranks in P1's order), and epochs of
//! shuffled minibatches.

pub use super::config::{AdvantageKind, Backend, Polish, TchDevice, TrainConfig};
use super::ppo::{Minibatch, PpoBackend, UpdateStats, gae};
pub use super::rollout::{EpisodeStats, Policy, greedy_actions, sample_head};
use super::rollout::{Rollout, Sample, episode, episode_with, joint_actions};
use super::select::{self, Elite};
use crate::env::Env;
use crate::sim::Action;
use faer::Mat;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rayon::prelude::*;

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
    /// PPO epochs: rollout, score, elite, advantages, update. Each
    /// environment's stream is keyed by (seed, episode number), so the
    /// result does not depend on the threads.
    pub fn iterate(&mut self, envs: &mut [Env<'_>]) -> Iteration {
        let mut runs = self.rollout(envs);
        let own = runs.len();
        let elite_replayed = self.replay_elite(envs, &mut runs);
        let (advantages, returns) = self.advantages(envs, &runs);
        self.keep_elite(envs, &runs[..own]);
        let episodes = runs[..own].iter().map(|r| r.stats).collect();
        let mut actions = Vec::with_capacity(own);
        let mut samples: Vec<Sample> = Vec::new();
        for (k, r) in runs.into_iter().enumerate() {
            for s in r.samples {
                samples.extend(s);
            }
            if k < own {
                actions.push(r.actions);
            }
        }
        let update = self.update_on(samples, advantages, returns);
        Iteration { episodes, actions, update, elite_replayed }
    }

    /// The rollout: one sampled episode per environment, in parallel,
    /// each scored by its tour re-flown with `refly scored`.
    fn rollout(&mut self, envs: &mut [Env<'_>]) -> Vec<Rollout> {
        let base = self.episodes;
        let seed = self.cfg.seed;
        let policy = &self.policy;
        let (keep, reflown, polish) = (self.cfg.keep_sampled, self.cfg.score_reflown, self.cfg.polish.scored());
        let runs = envs
            .par_iter_mut()
            .enumerate()
            .map(|(k, env)| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(base + k as u64 + 1);
                let mut run = episode(env, policy, Some(&mut rng), true, keep || reflown);
                run.stats.episode = base + k as u64 + 1;
                if reflown {
                    run.stats.reflown = Some(select::reflown_score(env, &run.actions, polish));
                }
                if !keep {
                    run.actions.clear();
                }
                run
            })
            .collect();
        self.episodes += envs.len() as u64;
        runs
    }

    /// With `advantage rank` and `elite on`: the elite replayed under the
    /// current policy (its samples carry today's log-probabilities and
    /// values, so the PPO ratio starts at 1), to be ranked with the
    /// iteration's episodes and trained on. Whether it was.
    fn replay_elite(&self, envs: &mut [Env<'_>], runs: &mut Vec<Rollout>) -> bool {
        if self.cfg.advantage != AdvantageKind::Rank || !self.cfg.elite {
            return false;
        }
        let (Some(e), Some(env)) = (&self.elite, envs.first_mut()) else { return false };
        let mut run = episode_with(env, &self.policy, None, Some(&e.actions), true, &mut |_| {});
        // The simulator is deterministic, so the replay flies the elite's
        // actions again; it is trained on only if it did.
        if joint_actions(&run.samples) != e.actions {
            return false;
        }
        // Ranked by its own key (its re-flown score, when scored so).
        run.stats.reflown = Some(crate::plan::pass::Score { missed: e.key.0, broken: 0, energy_j: e.key.1 });
        runs.push(run);
        true
    }

    /// Every sample's advantage and return, in the order of `runs`, its
    /// agents and its slots: GAE per agent over each episode (the team
    /// reward, the critic's value in return units); with `advantage rank`
    /// the advantage is the episode's rank instead
    /// ([`select::rank_advantages`]).
    fn advantages(&self, envs: &[Env<'_>], runs: &[Rollout]) -> (Vec<f64>, Vec<f64>) {
        let (g, l) = (self.cfg.gamma, self.cfg.lambda);
        let mut advs: Vec<f64> = Vec::new();
        let mut rets: Vec<f64> = Vec::new();
        for run in runs {
            for s in &run.samples {
                let mut values: Vec<f64> =
                    s.iter().map(|x| self.policy.vnorm.denormalize(f64::from(x.value))).collect();
                values.push(0.0);
                let mut dones = vec![false; run.rewards.len()];
                if let Some(d) = dones.last_mut() {
                    *d = true;
                }
                let (a, r) = gae(&run.rewards, &values, &dones, g, l);
                advs.extend(a);
                rets.extend(r);
            }
        }
        if self.cfg.advantage == AdvantageKind::Rank
            && let Some(env) = envs.first()
        {
            let stats: Vec<EpisodeStats> = runs.iter().map(|r| r.stats).collect();
            let ranks = select::rank_advantages(&stats, env.devices(), env.agents());
            advs.clear();
            for (run, r) in runs.iter().zip(&ranks) {
                for s in &run.samples {
                    advs.extend(std::iter::repeat_n(*r, s.len()));
                }
            }
        }
        (advs, rets)
    }

    /// With `advantage rank` and `elite on`: the iteration's best episode
    /// (of `own`, the sampled ones) replaces the elite when it comes
    /// strictly before it in P1's order.
    fn keep_elite(&mut self, envs: &[Env<'_>], own: &[Rollout]) {
        if self.cfg.advantage != AdvantageKind::Rank || !self.cfg.elite {
            return;
        }
        let Some(env) = envs.first() else { return };
        let (d, m) = (env.devices(), env.agents());
        let key = |r: &Rollout| select::rank_key(&r.stats, d, m);
        let Some(best) = own.iter().min_by(|a, b| select::key_order(key(a), key(b))) else { return };
        let k = key(best);
        if self.elite.as_ref().is_none_or(|e| select::key_order(k, e.key).is_lt()) {
            self.elite = Some(Elite { actions: joint_actions(&best.samples), key: k });
        }
    }

    /// The update on the active samples (those alone enter the
    /// normalisers and the losses): the value normaliser (with a critic),
    /// the advantages standardised (GAE; ranks already are), the PPO
    /// epochs.
    fn update_on(&mut self, mut samples: Vec<Sample>, advs: Vec<f64>, rets: Vec<f64>) -> UpdateStats {
        let keep: Vec<bool> = samples.iter().map(|s| s.active).collect();
        let pick =
            |xs: Vec<f64>| -> Vec<f64> { xs.into_iter().zip(&keep).filter(|(_, k)| **k).map(|(x, _)| x).collect() };
        let (advs, rets) = (pick(advs), pick(rets));
        samples.retain(|s| s.active);
        if self.policy.ppo.cfg.critic {
            self.policy.vnorm.update(&rets);
        }
        let adv_n: Vec<f32> = if self.cfg.advantage == AdvantageKind::Rank {
            advs.iter().map(|a| *a as f32).collect()
        } else {
            let n = advs.len().max(1) as f64;
            let mean = advs.iter().sum::<f64>() / n;
            let sd = (advs.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / n).sqrt().max(1e-8);
            advs.iter().map(|a| ((a - mean) / sd) as f32).collect()
        };
        let ret_n: Vec<f32> = rets.iter().map(|r| self.policy.vnorm.normalize(*r) as f32).collect();
        self.update(&samples, &adv_n, &ret_n)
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
