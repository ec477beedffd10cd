//! The learner's core: gradients against finite differences (f64), masked
//! heads, GAE, Adam, determinism, and a PPO update that learns a bandit.

mod common;

use dlrc::methods::mappo::nn::{Mlp, Real};
use dlrc::methods::mappo::ppo::{Ppo, PpoConfig, UpdateStats, gae, masked_log_softmax};
use faer::Mat;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{RngCore, SeedableRng};

fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

type Data = common::Data<f64>;

const HEADS: [usize; 3] = [4, 3, 2];

fn learner(seed: u64, batch: usize) -> Ppo<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let actor = Mlp::new(&[6, 8, 8, HEADS.iter().sum()], 1.0, &mut rng);
    let critic = Mlp::new(&[7, 8, 1], 1.0, &mut rng);
    Ppo::new(actor, critic, HEADS.to_vec(), PpoConfig { entropy_coef: 0.05, ..PpoConfig::default() }, batch)
}

/// A batch with random inputs and masks (each head keeps at least one
/// allowed entry, the action taken among them), and old log-probabilities
/// near the current ones so that both surrogate branches occur.
fn data(p: &mut Ppo<f64>, seed: u64) -> Data {
    let b = p.batch();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut r = || uniform(&mut rng);
    let obs = Mat::from_fn(6, b, |_, _| 2.0 * r() - 1.0);
    let state = Mat::from_fn(7, b, |_, _| 2.0 * r() - 1.0);
    let (masks, actions) = common::masks_and_actions(b, &HEADS, &mut r);
    let adv: Vec<f64> = (0..b).map(|_| 2.0 * r() - 1.0).collect();
    let ret: Vec<f64> = (0..b).map(|_| 2.0 * r() - 1.0).collect();
    let old_v: Vec<f64> = (0..b).map(|_| 2.0 * r() - 1.0).collect();
    let shift: Vec<f64> = (0..b).map(|_| 0.6 * (r() - 0.5)).collect();
    let mut d = Data { obs, state, actions, masks, old_logp: vec![0.0; b], adv, ret, old_v };
    // The current joint log-probabilities, shifted.
    let lp = joint_logp(p, &d);
    d.old_logp = lp.iter().zip(&shift).map(|(a, s)| a + s).collect();
    d
}

fn joint_logp(p: &mut Ppo<f64>, d: &Data) -> Vec<f64> {
    let b = p.batch();
    let total: usize = HEADS.iter().sum();
    let mut tape = dlrc::methods::mappo::nn::Tape::new(&p.actor, b);
    tape.input().copy_from(d.obs.as_ref());
    p.actor.forward(&mut tape);
    let mut out = vec![0.0; b];
    let mut logp = vec![0.0; total];
    for (j, o) in out.iter_mut().enumerate() {
        let col: Vec<f64> = (0..total).map(|k| tape.output()[(k, j)]).collect();
        let mut off = 0;
        for (h, &n) in HEADS.iter().enumerate() {
            masked_log_softmax(
                &col[off..off + n],
                &d.masks[j * total + off..j * total + off + n],
                &mut logp[off..off + n],
            );
            *o += logp[off + d.actions[j * HEADS.len() + h] as usize];
            off += n;
        }
    }
    out
}

/// Central differences over every parameter of a network.
fn check(p: &mut Ppo<f64>, d: &Data, actor: bool) {
    let mut st = UpdateStats::default();
    if actor {
        p.actor_loss(&d.mb(), true, &mut st);
    } else {
        p.critic_loss(&d.mb(), true, &mut st);
    }
    assert!(actor || st.value_loss > 0.0);
    let g = if actor { p.actor_grads().clone() } else { p.critic_grads().clone() };
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    let nl = if actor { p.actor.layers.len() } else { p.critic.layers.len() };
    for l in 0..nl {
        let (rows, cols) = {
            let net = if actor { &p.actor } else { &p.critic };
            (net.layers[l].w.nrows(), net.layers[l].w.ncols())
        };
        // Weights, then biases (column `cols` stands for the bias).
        for i in 0..rows {
            for j in 0..=cols {
                let at = |p: &mut Ppo<f64>, delta: f64| {
                    let net = if actor { &mut p.actor } else { &mut p.critic };
                    if j < cols {
                        net.layers[l].w[(i, j)] += delta;
                    } else {
                        net.layers[l].b[i] += delta;
                    }
                    let mut s = UpdateStats::default();
                    if actor { p.actor_loss(&d.mb(), false, &mut s) } else { p.critic_loss(&d.mb(), false, &mut s) }
                };
                let up = at(p, h);
                let down = at(p, -2.0 * h);
                at(p, h);
                let fd = (up - down) / (2.0 * h);
                let an = if j < cols { g.w[l][(i, j)] } else { g.b[l][i] };
                let err = (fd - an).abs() / (1e-6 + fd.abs().max(an.abs()));
                worst = worst.max(err.min((fd - an).abs() * 1e4));
            }
        }
    }
    assert!(worst < 1e-4, "{} gradient: worst relative error {worst:e}", if actor { "actor" } else { "critic" });
}

#[test]
fn actor_and_critic_gradients_match_finite_differences() {
    for seed in [1, 2, 3] {
        let mut p = learner(seed, 5);
        let d = data(&mut p, seed + 10);
        check(&mut p, &d, true);
        check(&mut p, &d, false);
    }
}

#[test]
fn masked_entries_get_no_probability() {
    let logits = [1.0f64, 5.0, -2.0, 0.5];
    let mask = [true, false, true, true];
    let mut lp = [0.0; 4];
    let h = masked_log_softmax(&logits, &mask, &mut lp);
    assert_eq!(lp[1], f64::NEG_INFINITY);
    let sum: f64 = lp.iter().map(|x| libm::exp(*x)).sum();
    assert!((sum - 1.0).abs() < 1e-12);
    let want_h: f64 = -lp.iter().filter(|x| x.is_finite()).map(|x| libm::exp(*x) * x).sum::<f64>();
    assert!((h - want_h).abs() < 1e-12 && h > 0.0);
    // One allowed entry: certain, no entropy.
    let h1 = masked_log_softmax(&logits, &[false, false, true, false], &mut lp);
    assert_eq!((lp[2], h1), (0.0, 0.0));
}

#[test]
fn gae_matches_a_hand_computation() {
    let (g, l) = (0.9, 0.5);
    let r = [1.0, 0.0, 2.0];
    let v = [0.5, 0.4, 0.3, 0.7];
    let (adv, ret) = gae(&r, &v, &[false, false, true], g, l);
    let d2 = 2.0 - 0.3;
    let d1 = 0.0 + g * 0.3 - 0.4;
    let d0 = 1.0 + g * 0.4 - 0.5;
    let a2 = d2;
    let a1 = d1 + g * l * a2;
    let a0 = d0 + g * l * a1;
    for (x, y) in adv.iter().zip([a0, a1, a2]) {
        assert!((x - y).abs() < 1e-12);
    }
    assert!((ret[0] - (a0 + 0.5)).abs() < 1e-12);
}

#[test]
fn the_same_seed_gives_bit_identical_learners() {
    let run = || {
        let mut p = learner(7, 16);
        let d = data(&mut p, 8);
        for _ in 0..5 {
            p.update(&d.mb());
        }
        p.actor.clone()
    };
    assert_eq!(run(), run());
}

/// A contextual bandit: in context +1 action 0 of head 0 pays, in context
/// -1 action 1 does. PPO updates raise the probability of the paying action.
#[test]
fn ppo_updates_learn_a_bandit() {
    let b = 64;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let actor = Mlp::new(&[6, 16, HEADS.iter().sum()], 0.01, &mut rng);
    let critic = Mlp::new(&[7, 16, 1], 1.0, &mut rng);
    let cfg = PpoConfig { actor_lr: 3e-3, critic_lr: 3e-3, ..PpoConfig::default() };
    let mut p = Ppo::new(actor, critic, HEADS.to_vec(), cfg, b);
    let total: usize = HEADS.iter().sum();
    let ctx = |j: usize| if j.is_multiple_of(2) { 1.0 } else { -1.0 };
    let obs = Mat::from_fn(6, b, |i, j| if i == 0 { ctx(j) } else { 0.0 });
    let state = Mat::from_fn(7, b, |i, j| if i == 0 { ctx(j) } else { 0.0 });
    let masks = vec![true; b * total];
    let good = |j: usize| if ctx(j) > 0.0 { 0 } else { 1 };
    let prob_good = |p: &mut Ppo<f64>| {
        let mut d = Data {
            obs: obs.clone(),
            state: state.clone(),
            actions: (0..b).flat_map(|j| [good(j) as u32, 0, 0]).collect(),
            masks: masks.clone(),
            old_logp: vec![0.0; b],
            adv: vec![0.0; b],
            ret: vec![0.0; b],
            old_v: vec![0.0; b],
        };
        d.old_logp = joint_logp(p, &d);
        // P(head 0 = good) with heads 1, 2 at their sampled values.
        let mut tape = dlrc::methods::mappo::nn::Tape::new(&p.actor, b);
        tape.input().copy_from(obs.as_ref());
        p.actor.forward(&mut tape);
        let mut lp = [0.0; 4];
        (0..b)
            .map(|j| {
                let col: Vec<f64> = (0..4).map(|k| tape.output()[(k, j)]).collect();
                masked_log_softmax(&col, &[true; 4], &mut lp);
                libm::exp(lp[good(j)])
            })
            .sum::<f64>()
            / b as f64
    };
    let before = prob_good(&mut p);
    let mut draw = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..120 {
        // Uniformly explored actions, rewarded 1 when head 0 is the good one.
        let actions: Vec<u32> = (0..b).flat_map(|_| [(draw.next_u32() % 4), 0, 0]).collect();
        let adv: Vec<f64> = (0..b).map(|j| if actions[j * 3] as usize == good(j) { 1.0 } else { -1.0 / 3.0 }).collect();
        let mut d = Data {
            obs: obs.clone(),
            state: state.clone(),
            actions,
            masks: masks.clone(),
            old_logp: vec![0.0; b],
            ret: adv.clone(),
            adv,
            old_v: vec![0.0; b],
        };
        d.old_logp = joint_logp(&mut p, &d);
        p.update(&d.mb());
    }
    let after = prob_good(&mut p);
    assert!(before < 0.35 && after > 0.8, "P(good) {before} -> {after}");
    let _ = f64::of(0.0);
}
