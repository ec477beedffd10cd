//! The `tch` backend (feature `tch`): the same actor and critic on
//! libtorch, for GPUs and as the gradient oracle of the hand-written
//! backward passes (`tests/tch_parity.rs`). It implements [`PpoBackend`]
//! as the faer learner does: the same losses (clipped surrogate with the
//! entropy bonus on masked heads, clipped value loss), the same gradient
//! clipping and Adam (eps 1e-5), on weights copied from an [`Mlp`].

use super::nn::{Grads, Mlp};
use super::ppo::{Minibatch, Ppo, PpoBackend, PpoConfig, TchDevice, UpdateStats};
use tch::{Device, Kind, Tensor};

/// The libtorch device of a choice: `cuda` needs a CUDA device that
/// libtorch sees; `auto` takes one when there is one, the CPU otherwise.
pub fn device(choice: TchDevice) -> Result<Device, String> {
    match choice {
        TchDevice::Cpu => Ok(Device::Cpu),
        TchDevice::Auto => Ok(Device::cuda_if_available()),
        TchDevice::Cuda if tch::Cuda::is_available() => Ok(Device::Cuda(0)),
        TchDevice::Cuda => {
            Err("`device cuda`: libtorch sees no CUDA device (`device auto` falls back to the CPU)".into())
        }
    }
}

/// A faer matrix as a row-major `[rows, cols]` tensor on `device`.
fn tensor_of(m: &faer::Mat<f32>, device: Device) -> Tensor {
    let (o, i) = (m.nrows(), m.ncols());
    let mut w = Vec::with_capacity(o * i);
    for r in 0..o {
        for c in 0..i {
            w.push(m[(r, c)]);
        }
    }
    Tensor::from_slice(&w).reshape([o as i64, i as i64]).to_device(device)
}

/// A tensor's values, row-major, on the host.
fn host(t: &Tensor) -> Vec<f32> {
    let t = t.detach().to_device(Device::Cpu).to_kind(Kind::Float).reshape([-1]);
    Vec::<f32>::try_from(&t).unwrap_or_default()
}

/// Copies a row-major tensor into a faer matrix of its shape.
fn into_mat(t: &Tensor, m: &mut faer::Mat<f32>) {
    let xs = host(t);
    let c = m.ncols();
    for (k, x) in xs.into_iter().enumerate() {
        m[(k / c, k % c)] = x;
    }
}

/// Overwrites tensor `dst` (in place, keeping its gradient flag) with `src`.
fn assign(dst: &Tensor, src: &Tensor) {
    tch::no_grad(|| {
        let mut d = dst.shallow_clone();
        d.copy_(src);
    });
}

/// The parameter-ordered tensors of a faer gradient-shaped set
/// (`w0, b0, w1, b1, ...`).
fn tensors_of(g: &Grads<f32>, device: Device) -> Vec<Tensor> {
    g.w.iter().zip(&g.b).flat_map(|(w, b)| [tensor_of(w, device), Tensor::from_slice(b).to_device(device)]).collect()
}

fn store_set(ts: &[Tensor], g: &mut Grads<f32>) {
    for (l, pair) in ts.chunks_exact(2).enumerate() {
        into_mat(&pair[0], &mut g.w[l]);
        g.b[l] = host(&pair[1]);
    }
}

/// A dense ReLU network on libtorch: `(w [out, in], b [out])` per layer.
pub struct TchNet {
    pub layers: Vec<(Tensor, Tensor)>,
}

impl TchNet {
    /// The network of `m` (f32), on `device`, with gradients on.
    pub fn from_mlp(m: &Mlp<f32>, device: Device) -> Self {
        let layers = m
            .layers
            .iter()
            .map(|l| {
                let w = tensor_of(&l.w, device).set_requires_grad(true);
                let b = Tensor::from_slice(&l.b).to_device(device).set_requires_grad(true);
                (w, b)
            })
            .collect();
        TchNet { layers }
    }

    /// Overwrites the weights with those of `m` (same shapes).
    fn load(&self, m: &Mlp<f32>) {
        for ((w, b), l) in self.layers.iter().zip(&m.layers) {
            assign(w, &tensor_of(&l.w, w.device()));
            assign(b, &Tensor::from_slice(&l.b).to_device(b.device()));
        }
    }

    /// Writes the weights into `m` (same shapes).
    fn store(&self, m: &mut Mlp<f32>) {
        for ((w, b), l) in self.layers.iter().zip(&mut m.layers) {
            into_mat(w, &mut l.w);
            l.b = host(b);
        }
    }

    /// `x` is `[batch, in]`; returns `[batch, out]`.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let n = self.layers.len();
        let mut h = x.shallow_clone();
        for (k, (w, b)) in self.layers.iter().enumerate() {
            h = h.matmul(&w.tr()) + b;
            if k + 1 < n {
                h = h.relu();
            }
        }
        h
    }

    fn parameters(&self) -> Vec<&Tensor> {
        self.layers.iter().flat_map(|(w, b)| [w, b]).collect()
    }

    /// Each layer's weight gradient (row-major `[out, in]`) and bias
    /// gradient, after a backward pass.
    pub fn grads(&self) -> Vec<(Vec<f32>, Vec<f32>)> {
        self.layers.iter().map(|(w, b)| (host(&w.grad()), host(&b.grad()))).collect()
    }

    fn zero_grad(&self) {
        for p in self.parameters() {
            let mut g = p.grad();
            if g.defined() {
                let _ = g.zero_();
            }
        }
    }
}

/// Adam as `nn::Adam` does it (bias-corrected, `eps` 1e-5), on the raw
/// parameter tensors.
struct TchAdam {
    lr: f64,
    t: u64,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
}

impl TchAdam {
    fn new(net: &TchNet, lr: f64) -> Self {
        let z = || net.parameters().iter().map(|p| p.zeros_like()).collect::<Vec<_>>();
        TchAdam { lr, t: 0, m: z(), v: z() }
    }

    /// Takes the moments and step count of the faer optimiser.
    fn load(&mut self, from: &super::nn::Adam<f32>, device: Device) {
        self.t = from.t;
        self.m = tensors_of(&from.m, device);
        self.v = tensors_of(&from.v, device);
    }

    fn store(&self, into: &mut super::nn::Adam<f32>) {
        into.t = self.t;
        store_set(&self.m, &mut into.m);
        store_set(&self.v, &mut into.v);
    }

    fn step(&mut self, net: &TchNet) {
        self.t += 1;
        let (b1, b2, eps) = (0.9f64, 0.999f64, 1e-5f64);
        let t = i32::try_from(self.t).unwrap_or(i32::MAX);
        let c1 = 1.0 - b1.powi(t);
        let c2 = 1.0 - b2.powi(t);
        let step = self.lr * c2.sqrt() / c1;
        let e = eps * c2.sqrt();
        tch::no_grad(|| {
            for ((p, m), v) in net.parameters().into_iter().zip(&mut self.m).zip(&mut self.v) {
                let g = p.grad();
                *m = &*m * b1 + &g * (1.0 - b1);
                *v = &*v * b2 + (&g * &g) * (1.0 - b2);
                let upd = &*m / (v.sqrt() + e) * step;
                let mut p = p.shallow_clone();
                let _ = p.g_sub_(&upd);
            }
        });
    }
}

/// The PPO learner on libtorch.
pub struct TchPpo {
    pub actor: TchNet,
    pub critic: TchNet,
    pub heads: Vec<usize>,
    pub cfg: PpoConfig,
    pub device: Device,
    actor_opt: TchAdam,
    critic_opt: TchAdam,
}

impl TchPpo {
    /// From the faer learner's networks, on `device` (`Device::cuda_if_available()`
    /// for a GPU).
    pub fn from_mlps(actor: &Mlp<f32>, critic: &Mlp<f32>, heads: Vec<usize>, cfg: PpoConfig, device: Device) -> Self {
        let (actor, critic) = (TchNet::from_mlp(actor, device), TchNet::from_mlp(critic, device));
        TchPpo {
            actor_opt: TchAdam::new(&actor, cfg.actor_lr),
            critic_opt: TchAdam::new(&critic, cfg.critic_lr),
            actor,
            critic,
            heads,
            cfg,
            device,
        }
    }

    /// The faer learner's whole state (weights, Adam's moments and steps)
    /// on `device`.
    pub fn from_ppo(p: &Ppo<f32>, device: Device) -> Self {
        let mut t = TchPpo::from_mlps(&p.actor, &p.critic, p.heads.clone(), p.cfg, device);
        t.load(p);
        t
    }

    fn columns(&self, m: faer::MatRef<'_, f32>) -> Tensor {
        // faer is column-major with one sample per column: [in, batch].
        let (r, c) = (m.nrows(), m.ncols());
        let mut x = Vec::with_capacity(r * c);
        for j in 0..c {
            for i in 0..r {
                x.push(m[(i, j)]);
            }
        }
        Tensor::from_slice(&x).reshape([c as i64, r as i64]).to_device(self.device)
    }

    /// The actor's logits `[batch, outputs]` and the critic's values `[batch]`.
    pub fn forward(&self, mb: &Minibatch<'_, f32>) -> (Tensor, Tensor) {
        (self.actor.forward(&self.columns(mb.obs)), self.critic.forward(&self.columns(mb.state)).reshape([-1]))
    }

    /// The two losses as tensors (with the graph), and their statistics.
    fn loss_tensors(&self, mb: &Minibatch<'_, f32>) -> (Tensor, Tensor, UpdateStats) {
        let b = mb.obs.ncols() as i64;
        let (logits, values) = self.forward(mb);
        let total: usize = self.heads.iter().sum();
        let dev = self.device;
        let masks = Tensor::from_slice(mb.masks).reshape([b, total as i64]).to_device(dev);
        let actions: Vec<i64> = mb.actions.iter().map(|a| i64::from(*a)).collect();
        let actions = Tensor::from_slice(&actions).reshape([b, self.heads.len() as i64]).to_device(dev);
        let mut lp = Tensor::zeros([b], (Kind::Float, dev));
        let mut ent = Tensor::zeros([b], (Kind::Float, dev));
        let mut head_entropy = [0.0; 3];
        let mut off = 0i64;
        for (h, &n) in self.heads.iter().enumerate() {
            let n = n as i64;
            let z = logits.narrow(1, off, n);
            let m = masks.narrow(1, off, n);
            // Masked entries get no probability: exp(-1e9) is 0 in f32.
            let z = z.masked_fill(&m.logical_not(), -1e9);
            let logp = z.log_softmax(1, Kind::Float);
            let p = logp.exp();
            let a = actions.narrow(1, h as i64, 1);
            lp += logp.gather(1, &a, false).reshape([-1]);
            let h_ent =
                -(p * logp.masked_fill(&m.logical_not(), 0.0)).sum_dim_intlist([1i64].as_slice(), false, Kind::Float);
            if let Some(e) = head_entropy.get_mut(h) {
                *e = h_ent.mean(Kind::Float).double_value(&[]);
            }
            ent += h_ent;
            off += n;
        }
        let t = |x: &[f32]| Tensor::from_slice(x).to_device(dev);
        let (old_lp, adv, ret, old_v) = (t(mb.old_logp), t(mb.advantages), t(mb.returns), t(mb.old_values));
        let ratio = (&lp - &old_lp).exp();
        let s1 = &ratio * &adv;
        let (lo, hi) = (1.0 - self.cfg.clip, 1.0 + self.cfg.clip);
        let s2 = ratio.clamp(lo, hi) * &adv;
        let policy_loss = -s1.minimum(&s2).mean(Kind::Float);
        let entropy = ent.mean(Kind::Float);
        let actor_total = &policy_loss - &entropy * self.cfg.entropy_coef;
        let eps = self.cfg.clip;
        let vc = &old_v + (&values - &old_v).clamp(-eps, eps);
        let e1 = (&values - &ret).square();
        let e2 = (vc - &ret).square();
        let value_loss = e1.maximum(&e2).mean(Kind::Float);
        let critic_total = &value_loss * self.cfg.value_coef;
        let scalar = |x: &Tensor| x.double_value(&[]);
        let stats = UpdateStats {
            policy_loss: scalar(&policy_loss),
            value_loss: scalar(&value_loss),
            entropy: scalar(&entropy),
            clip_fraction: scalar(&s1.gt_tensor(&s2).to_kind(Kind::Float).mean(Kind::Float)),
            approx_kl: scalar(&{
                let log_ratio = &lp - &old_lp;
                (log_ratio.exp() - 1.0 - log_ratio).mean(Kind::Float)
            }),
            head_entropy,
            ..UpdateStats::default()
        };
        (actor_total, critic_total, stats)
    }
}

/// Scales the gradients of `net` to norm at most `max`; returns the norm.
fn clip_grads(net: &TchNet, max: f64) -> f64 {
    let ps = net.parameters();
    let n = ps.iter().map(|p| p.grad().square().sum(Kind::Double).double_value(&[])).sum::<f64>().sqrt();
    if n > max && n.is_finite() && max > 0.0 {
        tch::no_grad(|| {
            for p in ps {
                let mut g = p.grad();
                let _ = g.g_mul_scalar_(max / n);
            }
        });
    }
    n
}

impl PpoBackend for TchPpo {
    fn losses(&mut self, mb: &Minibatch<'_, f32>, grad: bool) -> (f64, f64, UpdateStats) {
        let (a, c, stats) = self.loss_tensors(mb);
        if grad {
            self.actor.zero_grad();
            self.critic.zero_grad();
            a.backward();
            // No critic trained (`advantage rank`): no gradient for it.
            if self.cfg.critic {
                c.backward();
            }
        }
        (a.double_value(&[]), c.double_value(&[]), stats)
    }

    fn update(&mut self, mb: &Minibatch<'_, f32>) -> UpdateStats {
        let (_, _, mut stats) = self.losses(mb, true);
        stats.actor_grad_norm = clip_grads(&self.actor, self.cfg.max_grad_norm);
        self.actor_opt.step(&self.actor);
        if self.cfg.critic {
            stats.critic_grad_norm = clip_grads(&self.critic, self.cfg.max_grad_norm);
            self.critic_opt.step(&self.critic);
        } else {
            stats.value_loss = f64::NAN;
        }
        stats
    }

    fn load(&mut self, from: &Ppo<f32>) {
        self.actor.load(&from.actor);
        self.critic.load(&from.critic);
        self.actor_opt.load(&from.actor_opt, self.device);
        self.critic_opt.load(&from.critic_opt, self.device);
    }

    fn store(&self, into: &mut Ppo<f32>) {
        self.actor.store(&mut into.actor);
        self.critic.store(&mut into.critic);
        self.actor_opt.store(&mut into.actor_opt);
        self.critic_opt.store(&mut into.critic_opt);
    }

    fn describe(&self) -> String {
        match self.device {
            Device::Cpu => "libtorch cpu".into(),
            Device::Cuda(k) => format!("libtorch cuda:{k}"),
            d => format!("libtorch {d:?}"),
        }
    }
}
