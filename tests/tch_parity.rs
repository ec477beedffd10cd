//! The libtorch backend against the hand-written faer learner (feature
//! `tch`): the same weights give the same logits, values, losses and
//! gradients to 1e-4 relative, and one update moves both to the same
//! weights; training with the updates on libtorch follows the faer
//! learner, resumes from its checkpoint, and runs from `dlrc train
//! --backend tch`. Runs on the CPU; with CUDA present (`DLRC_TCH_CUDA=1`)
//! the libtorch side runs on the GPU.
#![cfg(feature = "tch")]
#![allow(clippy::disallowed_methods)]

mod common;

use dlrc::env::VecEnv;
use dlrc::methods::mappo::checkpoint;
use dlrc::methods::mappo::nn::Mlp;
use dlrc::methods::mappo::ppo::{Ppo, PpoBackend, PpoConfig, masked_log_softmax};
use dlrc::methods::mappo::torch::TchPpo;
use dlrc::methods::mappo::train::{Backend, TchDevice, TrainConfig, Trainer};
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
    let mut tape = dlrc::methods::mappo::nn::Tape::new(&p.actor, B);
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

fn grads_of(g: &dlrc::methods::mappo::nn::Grads<f32>) -> Vec<(Vec<f32>, Vec<f32>)> {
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
        let mut tape = dlrc::methods::mappo::nn::Tape::new(&p.actor, B);
        tape.input().copy_from(d.obs.as_ref());
        p.actor.forward(&mut tape);
        let fl: Vec<f32> =
            (0..B).flat_map(|j| (0..total).map(move |k| (j, k))).map(|(j, k)| tape.output()[(k, j)]).collect();
        assert!(rel(&tl, &fl) < 1e-4, "logits differ: {}", rel(&tl, &fl));
        let mut ctape = dlrc::methods::mappo::nn::Tape::new(&p.critic, B);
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
        let after = |n: &dlrc::methods::mappo::torch::TchNet| -> Vec<(Vec<f32>, Vec<f32>)> {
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

/// The quickstart scenario's instance (1 UAV, 3 devices) and small
/// learner options on `backend`.
fn small_training(backend: Backend) -> (dlrc::ir::ScenarioIr, TrainConfig) {
    let loader = common::DirLoader { root: common::manifest_dir().to_path_buf() };
    let sets: Vec<dlrc::Override> =
        ["fleet.uavs=1", "devices.count=3"].iter().map(|s| dlrc::Override::parse(s).unwrap()).collect();
    let out = dlrc::compile("scenarios/quickstart.dlr", &loader, &sets);
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    let cfg = TrainConfig {
        hidden: 32,
        envs: 2,
        minibatch: 64,
        epochs: 2,
        seed: 5,
        backend,
        env: dlrc::env::EnvConfig::default(),
        ..TrainConfig::default()
    };
    (out.instances[0].clone(), cfg)
}

fn tch_backend() -> Backend {
    Backend::Tch(if device() == tch::Device::Cpu { TchDevice::Cpu } else { TchDevice::Auto })
}

/// Every weight and Adam moment of a trainer's policy, flattened.
fn state_of(t: &Trainer) -> Vec<f32> {
    let p = &t.policy.ppo;
    let mut v: Vec<f32> = Vec::new();
    for net in [&p.actor, &p.critic] {
        for (w, b) in flat(net) {
            v.extend(w);
            v.extend(b);
        }
    }
    for opt in [&p.actor_opt, &p.critic_opt] {
        for g in [&opt.m, &opt.v] {
            for (w, b) in grads_of(g) {
                v.extend(w);
                v.extend(b);
            }
        }
    }
    v
}

/// Training with the updates on libtorch: one iteration (a rollout of two
/// episodes, then two epochs of minibatch updates) leaves the policy's
/// weights and Adam moments where the faer learner leaves them, to 1e-4
/// relative, and the step counts equal.
#[test]
fn training_on_libtorch_follows_the_faer_learner() {
    let mut out = Vec::new();
    for backend in [Backend::Faer, tch_backend()] {
        let (ir, cfg) = small_training(backend);
        let inst = dlrc::model::Instance::from_ir(&ir);
        let mut envs = VecEnv::new(&inst, cfg.envs, || dlrc::methods::lower_layer(&ir), cfg.env);
        let mut t = Trainer::new(&envs[0], cfg).expect("the backend runs here");
        t.iterate(&mut envs);
        assert!(t.policy.ppo.actor_opt.t > 0, "{}: no update", t.backend());
        out.push((t.backend(), t.policy.ppo.actor_opt.t, state_of(&t)));
    }
    assert_eq!(out[0].0, "faer");
    assert!(out[1].0.starts_with("libtorch"), "{}", out[1].0);
    assert_eq!(out[0].1, out[1].1, "Adam step counts");
    let r = rel(&out[1].2, &out[0].2);
    assert!(r < 1e-4, "weights and moments after one iteration: {r:.2e} relative");
}

/// A libtorch run checkpointed after one iteration and resumed (a fresh
/// trainer, the checkpoint's bytes loaded, the moments handed to libtorch)
/// ends where the uninterrupted run ends. On the CPU, bit for bit.
#[test]
fn a_libtorch_run_resumes_from_its_checkpoint() {
    let (ir, cfg) = small_training(tch_backend());
    let inst = dlrc::model::Instance::from_ir(&ir);
    let mk = || VecEnv::new(&inst, cfg.envs, || dlrc::methods::lower_layer(&ir), cfg.env);
    let mut envs = mk();
    let mut whole = Trainer::new(&envs[0], cfg).unwrap();
    whole.iterate(&mut envs);
    whole.iterate(&mut envs);
    let mut envs = mk();
    let mut first = Trainer::new(&envs[0], cfg).unwrap();
    first.iterate(&mut envs);
    let (st, json) = checkpoint::save(&first, "key", "header\n").unwrap();
    drop(first);
    let mut envs = mk();
    let mut resumed = Trainer::new(&envs[0], cfg).unwrap();
    checkpoint::load(&mut resumed, &st, &json, "key").unwrap();
    resumed.iterate(&mut envs);
    assert_eq!(resumed.episodes, whole.episodes);
    let (a, b) = (state_of(&resumed), state_of(&whole));
    if device() == tch::Device::Cpu {
        assert!(a == b, "resumed and uninterrupted runs differ ({:.2e} relative)", rel(&a, &b));
    } else {
        assert!(rel(&a, &b) < 1e-4, "resumed and uninterrupted runs differ: {:.2e}", rel(&a, &b));
    }
}

/// `dlrc train --backend tch` trains with the updates on libtorch and says
/// so; `--device cuda` without a CUDA device is refused (exit 2).
#[test]
fn dlrc_train_runs_its_updates_on_libtorch() {
    let out = std::env::temp_dir().join(format!("dlrc-tch-train-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = out.to_string_lossy().to_string();
    let dev = if device() == tch::Device::Cpu { "cpu" } else { "auto" };
    let args = [
        "train",
        "scenarios/quickstart.dlr",
        "--episodes",
        "8",
        "--out",
        &o,
        "--backend",
        "tch",
        "--device",
        dev,
        "--set",
        "solver.mappo.hidden=16",
        "--set",
        "solver.mappo.envs=4",
        "--set",
        "solver.mappo.minibatch=64",
    ];
    let (code, stdout, stderr) = common::run_dlrc(&args);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("updates on libtorch"), "{stdout}");
    assert!(out.join("quickstart").join("policy.safetensors").is_file());
    if !tch::Cuda::is_available() {
        let mut args = args.to_vec();
        args[9] = "cuda";
        let (code, _, stderr) = common::run_dlrc(&args);
        assert_eq!(code, 2, "{stderr}");
        assert!(stderr.contains("no CUDA device"), "{stderr}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
