//! The MAPPO update: a shared actor with masked categorical heads and a
//! centralised critic, PPO's clipped surrogate with an entropy bonus, the
//! clipped value loss on normalised returns, gradient-norm clipping and
//! Adam. One minibatch update works in buffers allocated once for the
//! minibatch size.

use super::nn::{Adam, Grads, Mlp, Real, Tape};
use faer::MatRef;

/// The update's hyperparameters (the paper's Table I where it gives them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PpoConfig {
    pub clip: f64,
    pub entropy_coef: f64,
    pub value_coef: f64,
    pub max_grad_norm: f64,
    pub actor_lr: f64,
    pub critic_lr: f64,
    /// The critic is trained (and, in the rollouts, evaluated). Off where
    /// nothing reads its values (`advantage rank`): the actor's updates
    /// are then the same, bit for bit, for less work.
    pub critic: bool,
}

impl Default for PpoConfig {
    /// Table I: clip 0.2, entropy 0.01, actor lr 1e-4, critic lr 3e-4; the
    /// reference MAPPO's value coefficient 1 and gradient-norm cap 10.
    fn default() -> Self {
        PpoConfig {
            clip: 0.2,
            entropy_coef: 0.01,
            value_coef: 1.0,
            max_grad_norm: 10.0,
            actor_lr: 1e-4,
            critic_lr: 3e-4,
            critic: true,
        }
    }
}

/// One minibatch, one column (or entry) per sample.
#[derive(Clone, Copy, Debug)]
pub struct Minibatch<'a, T: Real> {
    /// Actor inputs (`actor.inputs() x B`).
    pub obs: MatRef<'a, T>,
    /// Critic inputs (`critic.inputs() x B`).
    pub state: MatRef<'a, T>,
    /// `B x heads`, sample-major: the action taken per head.
    pub actions: &'a [u32],
    /// `B x logits`, sample-major: which logits were allowed.
    pub masks: &'a [bool],
    /// Log-probability of the joint action under the policy that sampled it.
    pub old_logp: &'a [T],
    pub advantages: &'a [T],
    /// Returns in the value normaliser's units.
    pub returns: &'a [T],
    /// The sampling critic's values (normalised units), for the value clip.
    pub old_values: &'a [T],
}

/// What an update measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UpdateStats {
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    /// The mean entropy of each of the first three heads (device,
    /// heading, speed); a head with one allowed entry counts 0.
    pub head_entropy: [f64; 3],
    pub clip_fraction: f64,
    /// The mean of `(r - 1) - ln r` over the minibatch, `r` the
    /// probability ratio (non-negative, unbiased for KL(old || new)).
    pub approx_kl: f64,
    pub actor_grad_norm: f64,
    pub critic_grad_norm: f64,
    /// Minibatch updates made (the KL early stop may end an iteration's
    /// epochs early).
    pub minibatches: usize,
}

/// Masked log-softmax of one head: fills `logp` (invalid entries get
/// `-inf`) and returns the entropy. A head with no allowed entry is treated
/// as deterministic (entropy 0).
pub fn masked_log_softmax<T: Real>(logits: &[T], mask: &[bool], logp: &mut [T]) -> T {
    let mut max = T::neg_infinity();
    for (z, &ok) in logits.iter().zip(mask) {
        if ok && *z > max {
            max = *z;
        }
    }
    if max == T::neg_infinity() {
        logp.fill(T::neg_infinity());
        return T::zero();
    }
    let mut sum = T::zero();
    for (z, &ok) in logits.iter().zip(mask) {
        if ok {
            sum = sum + (*z - max).exp_();
        }
    }
    let lse = max + sum.ln_();
    let mut h = T::zero();
    for ((z, &ok), lp) in logits.iter().zip(mask).zip(logp.iter_mut()) {
        if ok {
            *lp = *z - lse;
            h = h - lp.exp_() * *lp;
        } else {
            *lp = T::neg_infinity();
        }
    }
    h
}

/// The learner: networks, optimisers, and the buffers of one minibatch size.
#[derive(Clone, Debug)]
pub struct Ppo<T: Real> {
    pub actor: Mlp<T>,
    pub critic: Mlp<T>,
    pub actor_opt: Adam<T>,
    pub critic_opt: Adam<T>,
    /// Sizes of the action heads (their logits are stacked in this order).
    pub heads: Vec<usize>,
    pub cfg: PpoConfig,
    actor_tape: Tape<T>,
    critic_tape: Tape<T>,
    actor_grads: Grads<T>,
    critic_grads: Grads<T>,
    logp: Vec<T>,
    col: Vec<T>,
    entropies: Vec<T>,
}

impl<T: Real> Ppo<T> {
    pub fn new(actor: Mlp<T>, critic: Mlp<T>, heads: Vec<usize>, cfg: PpoConfig, batch: usize) -> Self {
        assert_eq!(actor.outputs(), heads.iter().sum::<usize>(), "actor outputs = sum of head sizes");
        assert_eq!(critic.outputs(), 1, "the critic has one output");
        Ppo {
            actor_opt: Adam::new(&actor, cfg.actor_lr),
            critic_opt: Adam::new(&critic, cfg.critic_lr),
            actor_tape: Tape::new(&actor, batch),
            critic_tape: Tape::new(&critic, batch),
            actor_grads: Grads::zeros_like(&actor),
            critic_grads: Grads::zeros_like(&critic),
            logp: vec![T::zero(); actor.outputs()],
            col: vec![T::zero(); actor.outputs()],
            entropies: vec![T::zero(); heads.len()],
            actor,
            critic,
            heads,
            cfg,
        }
    }

    pub fn batch(&self) -> usize {
        self.actor_tape.batch()
    }

    /// The actor loss (clipped surrogate minus the entropy bonus) of the
    /// minibatch, and with `grad` its gradient into the actor's buffers.
    pub fn actor_loss(&mut self, mb: &Minibatch<'_, T>, grad: bool, stats: &mut UpdateStats) -> f64 {
        let b = self.batch();
        self.actor_tape.input().copy_from(mb.obs);
        self.actor.forward(&mut self.actor_tape);
        let nlog = self.actor.outputs();
        let nheads = self.heads.len();
        let inv_b = T::of(1.0 / b as f64);
        let (lo, hi) = (T::of(1.0 - self.cfg.clip), T::of(1.0 + self.cfg.clip));
        let c_ent = T::of(self.cfg.entropy_coef);
        let (mut loss, mut ent, mut clipped, mut kl) = (0.0, 0.0, 0usize, 0.0);
        let mut head_ent = [0.0; 3];
        let logits = &self.actor_tape.acts[self.actor_tape.acts.len() - 1];
        let mut dz = self.actor_tape.grads.pop().unwrap_or_else(|| faer::Mat::zeros(nlog, b));
        let (col, entropies) = (&mut self.col, &mut self.entropies);
        for j in 0..b {
            for (k, c) in col.iter_mut().enumerate() {
                *c = logits[(k, j)];
            }
            let mask = &mb.masks[j * nlog..(j + 1) * nlog];
            let acts = &mb.actions[j * nheads..(j + 1) * nheads];
            let mut lp = T::zero();
            let mut off = 0;
            for (h, &n) in self.heads.iter().enumerate() {
                entropies[h] =
                    masked_log_softmax(&col[off..off + n], &mask[off..off + n], &mut self.logp[off..off + n]);
                let a = acts[h] as usize;
                if a < n && mask[off + a] {
                    lp = lp + self.logp[off + a];
                }
                off += n;
            }
            let h_sum: T = entropies.iter().fold(T::zero(), |s, x| s + *x);
            for (acc, h) in head_ent.iter_mut().zip(entropies.iter()) {
                *acc += h.as_f64() / b as f64;
            }
            let ratio = (lp - mb.old_logp[j]).exp_();
            let adv = mb.advantages[j];
            let s1 = ratio * adv;
            let s2 = ratio.max(lo).min(hi) * adv;
            let unclipped = s1 <= s2;
            loss -= s1.min(s2).as_f64() / b as f64;
            ent += h_sum.as_f64() / b as f64;
            let log_ratio = (lp - mb.old_logp[j]).as_f64();
            kl += (libm::exp(log_ratio) - 1.0 - log_ratio) / b as f64;
            if !unclipped {
                clipped += 1;
            }
            if grad {
                // d loss / d logp: the surrogate's branch that is active.
                let g = if unclipped { -(adv * ratio) * inv_b } else { T::zero() };
                let mut off = 0;
                for (h, &n) in self.heads.iter().enumerate() {
                    let a = acts[h] as usize;
                    for k in 0..n {
                        let v = if mask[off + k] {
                            let lpk = self.logp[off + k];
                            let p = lpk.exp_();
                            let onehot = if k == a { T::one() } else { T::zero() };
                            // Surrogate, then the entropy bonus (-c H / B).
                            g * (onehot - p) + c_ent * inv_b * p * (lpk + entropies[h])
                        } else {
                            T::zero()
                        };
                        dz[(off + k, j)] = v;
                    }
                    off += n;
                }
            }
        }
        self.actor_tape.grads.push(dz);
        stats.policy_loss = loss;
        stats.entropy = ent;
        stats.head_entropy = head_ent;
        stats.clip_fraction = clipped as f64 / b as f64;
        stats.approx_kl = kl;
        let total = loss - self.cfg.entropy_coef * ent;
        if grad {
            self.actor_grads.clear();
            self.actor.backward(&mut self.actor_tape, &mut self.actor_grads);
        }
        total
    }

    /// The clipped value loss (times the value coefficient), and with
    /// `grad` its gradient into the critic's buffers.
    pub fn critic_loss(&mut self, mb: &Minibatch<'_, T>, grad: bool, stats: &mut UpdateStats) -> f64 {
        let b = self.batch();
        self.critic_tape.input().copy_from(mb.state);
        self.critic.forward(&mut self.critic_tape);
        let eps = T::of(self.cfg.clip);
        let k = T::of(self.cfg.value_coef / b as f64);
        let mut loss = 0.0;
        let n = self.critic_tape.acts.len();
        for j in 0..b {
            let v = self.critic_tape.acts[n - 1][(0, j)];
            let (old, ret) = (mb.old_values[j], mb.returns[j]);
            let d = v - old;
            let vc = old + d.max(-eps).min(eps);
            let (e1, e2) = (v - ret, vc - ret);
            let l = if e1 * e1 >= e2 * e2 { e1 * e1 } else { e2 * e2 };
            loss += l.as_f64() / b as f64;
            if grad {
                let two = T::of(2.0);
                let g = if e1 * e1 >= e2 * e2 {
                    two * e1 * k
                } else if d.abs() < eps {
                    two * e2 * k
                } else {
                    T::zero()
                };
                self.critic_tape.output_grad()[(0, j)] = g;
            }
        }
        stats.value_loss = loss;
        if grad {
            self.critic_grads.clear();
            self.critic.backward(&mut self.critic_tape, &mut self.critic_grads);
        }
        self.cfg.value_coef * loss
    }

    /// One PPO update of actor and critic on a minibatch.
    pub fn update(&mut self, mb: &Minibatch<'_, T>) -> UpdateStats {
        let mut stats = UpdateStats::default();
        self.actor_loss(mb, true, &mut stats);
        stats.actor_grad_norm = clip_norm(&mut self.actor_grads, self.cfg.max_grad_norm);
        self.actor_opt.step(&mut self.actor, &self.actor_grads);
        if self.cfg.critic {
            self.critic_loss(mb, true, &mut stats);
            stats.critic_grad_norm = clip_norm(&mut self.critic_grads, self.cfg.max_grad_norm);
            self.critic_opt.step(&mut self.critic, &self.critic_grads);
        } else {
            // No value was fitted: no loss to report (train.csv's
            // `value_loss` reads NaN, and the plots leave it out).
            stats.value_loss = f64::NAN;
        }
        stats
    }

    /// The gradients of the last loss evaluation (for tests).
    pub fn actor_grads(&self) -> &Grads<T> {
        &self.actor_grads
    }
    pub fn critic_grads(&self) -> &Grads<T> {
        &self.critic_grads
    }
}

/// What a PPO learner offers, on any backend (faer here, libtorch with
/// feature `tch`): the losses of a minibatch (with `grad`, their gradients
/// into the backend's buffers), one update, and the exchange of its whole
/// state (weights, Adam's moments and step counts) with the faer learner,
/// which the rollouts and the checkpoints use.
pub trait PpoBackend {
    /// (actor loss with the entropy bonus, critic loss times its
    /// coefficient, statistics).
    fn losses(&mut self, mb: &Minibatch<'_, f32>, grad: bool) -> (f64, f64, UpdateStats);
    fn update(&mut self, mb: &Minibatch<'_, f32>) -> UpdateStats;
    /// Takes the weights, Adam's moments and step counts of `from`.
    fn load(&mut self, from: &Ppo<f32>);
    /// Writes its weights, Adam's moments and step counts into `into`.
    fn store(&self, into: &mut Ppo<f32>);
    /// Where it runs, for reports (`faer`, `libtorch cpu`, `libtorch cuda:0`).
    fn describe(&self) -> String;
}

impl PpoBackend for Ppo<f32> {
    fn losses(&mut self, mb: &Minibatch<'_, f32>, grad: bool) -> (f64, f64, UpdateStats) {
        let mut stats = UpdateStats::default();
        let a = self.actor_loss(mb, grad, &mut stats);
        let c = self.critic_loss(mb, grad, &mut stats);
        (a, c, stats)
    }
    fn update(&mut self, mb: &Minibatch<'_, f32>) -> UpdateStats {
        Ppo::update(self, mb)
    }
    fn load(&mut self, from: &Ppo<f32>) {
        from.store_state(self);
    }
    fn store(&self, into: &mut Ppo<f32>) {
        self.store_state(into);
    }
    fn describe(&self) -> String {
        "faer".into()
    }
}

impl Ppo<f32> {
    fn store_state(&self, into: &mut Ppo<f32>) {
        into.actor.clone_from(&self.actor);
        into.critic.clone_from(&self.critic);
        into.actor_opt.clone_from(&self.actor_opt);
        into.critic_opt.clone_from(&self.critic_opt);
    }
}

/// Scales `g` to norm at most `max`; returns the norm before.
fn clip_norm<T: Real>(g: &mut Grads<T>, max: f64) -> f64 {
    let n = g.norm();
    if n > max && n.is_finite() && max > 0.0 {
        g.scale(T::of(max / n));
    }
    n
}

/// Generalised advantage estimation over one trajectory of `rewards`, with
/// `values` one longer (the bootstrap value last; 0 when the episode ended)
/// and `dones[t]` true when step `t` ended the episode. Returns
/// (advantages, returns = advantages + values).
pub fn gae(rewards: &[f64], values: &[f64], dones: &[bool], gamma: f64, lambda: f64) -> (Vec<f64>, Vec<f64>) {
    let n = rewards.len();
    let mut adv = vec![0.0; n];
    let mut next = 0.0;
    for t in (0..n).rev() {
        let live = if dones[t] { 0.0 } else { 1.0 };
        let delta = rewards[t] + gamma * values[t + 1] * live - values[t];
        next = delta + gamma * lambda * live * next;
        adv[t] = next;
    }
    let ret = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, ret)
}

/// The running normaliser of the value targets (MAPPO's value
/// normalisation): debiased exponential moving mean and mean square.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValueNorm {
    pub beta: f64,
    pub mean: f64,
    pub mean_sq: f64,
    pub debias: f64,
}

impl Default for ValueNorm {
    fn default() -> Self {
        ValueNorm { beta: 0.99999, mean: 0.0, mean_sq: 0.0, debias: 0.0 }
    }
}

impl ValueNorm {
    pub fn update(&mut self, xs: &[f64]) {
        if xs.is_empty() {
            return;
        }
        let n = xs.len() as f64;
        let m = xs.iter().sum::<f64>() / n;
        let sq = xs.iter().map(|x| x * x).sum::<f64>() / n;
        let w = libm::pow(self.beta, n);
        self.mean = w * self.mean + (1.0 - w) * m;
        self.mean_sq = w * self.mean_sq + (1.0 - w) * sq;
        self.debias = w * self.debias + (1.0 - w);
    }
    fn stats(&self) -> (f64, f64) {
        let d = self.debias.max(1e-5);
        let (m, sq) = (self.mean / d, self.mean_sq / d);
        (m, (sq - m * m).max(1e-2).sqrt())
    }
    pub fn normalize(&self, x: f64) -> f64 {
        let (m, s) = self.stats();
        (x - m) / s
    }
    pub fn denormalize(&self, x: f64) -> f64 {
        let (m, s) = self.stats();
        x * s + m
    }
}

/// The libtorch device of `Backend::Tch` (`train::Backend`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TchDevice {
    /// A CUDA device when libtorch sees one, the CPU otherwise.
    #[default]
    Auto,
    Cpu,
    /// A CUDA device, or an error when there is none.
    Cuda,
}
