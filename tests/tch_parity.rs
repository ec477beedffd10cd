//! The libtorch backend against the hand-written faer learner (feature
//! `tch`): the same weights give the same logits, values, losses and
//! gradients to 1e-4 relative, and one update moves both to the same
//! weights. Runs on the CPU; with CUDA present (`DLRC_TCH_CUDA=1`) the
//! libtorch side runs on the GPU.
#![cfg(feature = "tch")]
#![allow(clippy::disallowed_methods)]

mod common;

use dlrc::learn::nn::Mlp;
use dlrc::learn::ppo::{Ppo, PpoBackend, PpoConfig, masked_log_softmax};
use dlrc::learn::torch::TchPpo;
use faer::Mat;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{RngCore, SeedableRng};

const HEADS: [usize; 3] = [9, 7, 2];
const B: usize = 64;

fn device() -> tch::Device {
    if std::env::var("DLRC_TCH_CUDA").is_ok_and(|v| v == "1") {
        tch::Device::cuda_if_available()
    } else {
        tch::Device::Cpu
    }
}

type Data = common::Data<f32>;

fn setup(seed: u64) -> (Ppo<f32>, Data) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (od, sd, h) = (20, 30, 32);
    let total: usize = HEADS.iter().sum();
    let actor = Mlp::new(&[od, h, h, total], 1.0, &mut rng);
    let critic = Mlp::new(&[sd, h, h, 1], 1.0, &mut rng);
    let cfg = PpoConfig { entropy_coef: 0.05, ..PpoConfig::default() };
    let p = Ppo::new(actor, critic, HEADS.to_vec(), cfg, B);
    let mut r = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let obs = Mat::from_fn(od, B, |_, _| (2.0 * r() - 1.0) as f32);
    let state = Mat::from_fn(sd, B, |_, _| (2.0 * r() - 1.0) as f32);
    let (masks, actions) = common::masks_and_actions(B, &HEADS, &mut r);
    let v = |r: &mut dyn FnMut() -> f64| (0..B).map(|_| (2.0 * r() - 1.0) as f32).collect::<Vec<f32>>();
    let (adv, ret, old_v) = (v(&mut r), v(&mut r), v(&mut r));
    let shift: Vec<f32> = (0..B).map(|_| (0.6 * (r() - 0.5)) as f32).collect();
    let mut d = Data { obs, state, actions, masks, old_logp: vec![0.0; B], adv, ret, old_v };
    // Old log-probabilities near the current ones, so both surrogate
    // branches (and both value branches) occur.
    let mut tape = dlrc::learn::nn::Tape::new(&p.actor, B);
    tape.input().copy_from(d.obs.as_ref());
    p.actor.forward(&mut tape);
    let mut lp = vec![0.0f32; total];
    for j in 0..B {
        let col: Vec<f32> = (0..total).map(|k| tape.output()[(k, j)]).collect();
        let mut off = 0;
        let mut sum = 0.0;
        for (k, &n) in HEADS.iter().enumerate() {
            masked_log_softmax(
                &col[off..off + n],
                &d.masks[j * total + off..j * total + off + n],
                &mut lp[off..off + n],
            );
            sum += lp[off + d.actions[j * HEADS.len() + k] as usize];
            off += n;
        }
        d.old_logp[j] = sum + shift[j];
    }
    (p, d)
}

fn rel(a: &[f32], b: &[f32]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| f64::from(x - y).powi(2)).sum::<f64>().sqrt();
    let den: f64 = b.iter().map(|y| f64::from(*y).powi(2)).sum::<f64>().sqrt().max(1e-12);
    num / den
}

fn flat(m: &Mlp<f32>) -> Vec<(Vec<f32>, Vec<f32>)> {
    m.layers
        .iter()
        .map(|l| {
            let mut w = Vec::new();
            for r in 0..l.w.nrows() {
                for c in 0..l.w.ncols() {
                    w.push(l.w[(r, c)]);
                }
            }
            (w, l.b.clone())
        })
        .collect()
}

fn grads_of(g: &dlrc::learn::nn::Grads<f32>) -> Vec<(Vec<f32>, Vec<f32>)> {
    g.w.iter()
        .zip(&g.b)
        .map(|(w, b)| {
            let mut v = Vec::new();
            for r in 0..w.nrows() {
                for c in 0..w.ncols() {
                    v.push(w[(r, c)]);
                }
            }
            (v, b.clone())
        })
        .collect()
}

#[test]
fn libtorch_matches_the_faer_learner() {
    for seed in [1u64, 2, 3] {
        let (mut p, d) = setup(seed);
        let mut t = TchPpo::from_mlps(&p.actor, &p.critic, HEADS.to_vec(), p.cfg, device());
        // Logits and values.
        let (tl, tv) = t.forward(&d.mb());
        let tl: Vec<f32> = Vec::try_from(tl.to_device(tch::Device::Cpu).reshape([-1])).unwrap();
        let tv: Vec<f32> = Vec::try_from(tv.to_device(tch::Device::Cpu)).unwrap();
        let total: usize = HEADS.iter().sum();
        let mut tape = dlrc::learn::nn::Tape::new(&p.actor, B);
        tape.input().copy_from(d.obs.as_ref());
        p.actor.forward(&mut tape);
        let fl: Vec<f32> =
            (0..B).flat_map(|j| (0..total).map(move |k| (j, k))).map(|(j, k)| tape.output()[(k, j)]).collect();
        assert!(rel(&tl, &fl) < 1e-4, "logits differ: {}", rel(&tl, &fl));
        let mut ctape = dlrc::learn::nn::Tape::new(&p.critic, B);
        ctape.input().copy_from(d.state.as_ref());
        p.critic.forward(&mut ctape);
        let fv: Vec<f32> = (0..B).map(|j| ctape.output()[(0, j)]).collect();
        assert!(rel(&tv, &fv) < 1e-4, "values differ: {}", rel(&tv, &fv));
        // Losses and gradients.
        let (fa, fc, fs) = PpoBackend::losses(&mut p, &d.mb(), true);
        let (ta, tc, ts) = t.losses(&d.mb(), true);
        for (name, x, y) in [
            ("actor loss", ta, fa),
            ("critic loss", tc, fc),
            ("policy loss", ts.policy_loss, fs.policy_loss),
            ("value loss", ts.value_loss, fs.value_loss),
            ("entropy", ts.entropy, fs.entropy),
        ] {
            assert!((x - y).abs() <= 1e-4 * y.abs().max(1e-3), "{name}: libtorch {x}, faer {y}");
        }
        assert!(fs.clip_fraction > 0.0, "the clipped branch occurs");
        for (net, tg, fg) in [
            ("actor", t.actor.grads(), grads_of(p.actor_grads())),
            ("critic", t.critic.grads(), grads_of(p.critic_grads())),
        ] {
            for (l, ((tw, tb), (fw, fb))) in tg.iter().zip(&fg).enumerate() {
                assert!(rel(tw, fw) < 1e-4, "{net} layer {l} weight gradient: {}", rel(tw, fw));
                assert!(rel(tb, fb) < 1e-4, "{net} layer {l} bias gradient: {}", rel(tb, fb));
            }
        }
        // One update (clipping and Adam) on each side: the same weights.
        let (_, d2) = setup(seed);
        PpoBackend::update(&mut p, &d2.mb());
        t.update(&d2.mb());
        let after = |n: &dlrc::learn::torch::TchNet| -> Vec<(Vec<f32>, Vec<f32>)> {
            n.layers
                .iter()
                .map(|(w, b)| {
                    let v = |x: &tch::Tensor| {
                        Vec::<f32>::try_from(x.detach().to_device(tch::Device::Cpu).reshape([-1])).unwrap()
                    };
                    (v(w), v(b))
                })
                .collect()
        };
        for (net, tw, fw) in [("actor", after(&t.actor), flat(&p.actor)), ("critic", after(&t.critic), flat(&p.critic))]
        {
            for (l, ((a, b), (c, e))) in tw.iter().zip(&fw).enumerate() {
                assert!(rel(a, c) < 1e-4 && rel(b, e) < 1e-4, "{net} layer {l} after one update");
            }
        }
    }
}
