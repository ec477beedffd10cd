//! One MAPPO minibatch update (actor and critic, hidden 256, minibatch
//! 256) on the default pure-Rust backend, f32, one core. The target
//! is 8 ms (tch: 7.96 ms). Sizes: 3 UAVs and 30 MDs (actor input 134:
//! heading, position, energy, 30 MDs x (relative position, flag), landing
//! point, 2 other UAVs, the collection vector, the agent id; critic input
//! 492: the joint observations and the MD information); heads 31 MDs-or-none,
//! 8 headings, 2 speeds. With `--features tch`, the same update on
//! libtorch's CPU with one thread beside it.

use criterion::{Criterion, criterion_group, criterion_main};
use dlrc::methods::mappo::nn::Mlp;
use dlrc::methods::mappo::ppo::{Minibatch, Ppo, PpoConfig};
use faer::Mat;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

fn update(c: &mut Criterion) {
    let (b, obs_dim, state_dim) = (256, 134, 492);
    let heads = vec![31, 8, 2];
    let total: usize = heads.iter().sum();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let actor = Mlp::<f32>::new(&[obs_dim, 256, 256, total], 0.01, &mut rng);
    let critic = Mlp::<f32>::new(&[state_dim, 256, 256, 1], 1.0, &mut rng);
    let mut p = Ppo::new(actor, critic, heads.clone(), PpoConfig::default(), b);
    let obs = Mat::from_fn(obs_dim, b, |i, j| ((i * 7 + j * 13) % 17) as f32 / 17.0 - 0.5);
    let state = Mat::from_fn(state_dim, b, |i, j| ((i * 5 + j * 11) % 19) as f32 / 19.0 - 0.5);
    let actions: Vec<u32> = (0..b).flat_map(|j| [(j % 31) as u32, (j % 8) as u32, (j % 2) as u32]).collect();
    let masks: Vec<bool> = (0..b * total).map(|k| k % 5 != 3).collect();
    let masks: Vec<bool> = masks
        .iter()
        .enumerate()
        .map(|(k, &m)| {
            let (j, off) = (k / total, k % total);
            let a = [actions[j * 3] as usize, 31 + actions[j * 3 + 1] as usize, 39 + actions[j * 3 + 2] as usize];
            m || a.contains(&off)
        })
        .collect();
    let old_logp = vec![-6.0f32; b];
    let adv: Vec<f32> = (0..b).map(|j| (j % 7) as f32 / 7.0 - 0.5).collect();
    let ret: Vec<f32> = (0..b).map(|j| (j % 5) as f32 / 5.0 - 0.5).collect();
    let old_v = vec![0.0f32; b];
    let mb = Minibatch {
        obs: obs.as_ref(),
        state: state.as_ref(),
        actions: &actions,
        masks: &masks,
        old_logp: &old_logp,
        advantages: &adv,
        returns: &ret,
        old_values: &old_v,
    };
    #[cfg(feature = "tch")]
    {
        // The same update on libtorch's CPU, one thread (feature `tch`).
        use dlrc::methods::mappo::ppo::PpoBackend;
        tch::set_num_threads(1);
        let mut t = dlrc::methods::mappo::torch::TchPpo::from_ppo(&p, tch::Device::Cpu);
        c.bench_function("mappo update on libtorch cpu, one thread: minibatch 256, hidden 256 (f32)", |bch| {
            bch.iter(|| t.update(&mb))
        });
    }
    c.bench_function("mappo update: minibatch 256, hidden 256, actor + critic (f32)", |bch| bch.iter(|| p.update(&mb)));
}

/// The MDP's throughput: 100 joint steps of 3 UAVs on the paper's 30-MD
/// corridor (masks, observations, the centralised state, both chain links
/// through the reduced lower layer), the actions drawn uniformly under the
/// masks. Elements are UAV-slots.
fn env_steps(c: &mut Criterion) {
    use dlrc::env::{AgentAction, Env, EnvConfig};
    use dlrc::methods::mappo::train::sample_head;
    let text = "import \"std/paper/xie2026\"\nscenario bench extends xie2026.baseline { fleet { uavs 3 } }\n";
    let out = dlrc::compile_source("bench.dlr", text, &dlrc::source::MemoryLoader::default(), &[]);
    let ir = &out.instances[0];
    let inst = dlrc::model::Instance::from_ir(ir);
    let mut group = c.benchmark_group("mappo env");
    group.throughput(criterion::Throughput::Elements(300));
    // The slot-level target headings, and the learners' default, the tour
    // head (`headings tour`, 4 candidates: what `dlrc.VecEnv` steps).
    for (name, cfg) in [
        ("100 joint steps, 3 UAVs, 30 MDs, masks + observations + 2 ISAC links", EnvConfig::default()),
        (
            "100 joint steps, 3 UAVs, 30 MDs, masks + observations + 2 ISAC links, the tour head",
            EnvConfig { tour: 4, ..EnvConfig::default() },
        ),
    ] {
        let mut env = Env::new(&inst, dlrc::methods::lower_layer(ir), cfg);
        let [nd, nh, ns] = env.heads();
        let (mut d, mut h, mut s) = (vec![false; nd], vec![false; nh], vec![false; ns]);
        let (zd, zh, zs) = (vec![0.0f32; nd], vec![0.0f32; nh], vec![0.0f32; ns]);
        let mut lp = vec![0.0f32; nd.max(nh)];
        let mut obs = vec![0.0; env.obs_dim()];
        let mut state = vec![0.0; env.state_dim()];
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        group.bench_function(name, |b| {
            b.iter(|| {
                env.reset();
                for _ in 0..100 {
                    env.state(&mut state);
                    let mut joint: Vec<AgentAction> = Vec::with_capacity(3);
                    let mut ends = env.slot_ends();
                    for u in 0..3 {
                        env.observe(u, &mut obs);
                        env.masks_given(u, &joint, &ends, &mut d, &mut h, &mut s);
                        let (dev, _) = sample_head(&zd, &d, Some(&mut rng), &mut lp[..nd]);
                        let (hd, _) = sample_head(&zh, &h, Some(&mut rng), &mut lp[..nh]);
                        let (sp, _) = sample_head(&zs, &s, Some(&mut rng), &mut lp[..ns]);
                        joint.push(AgentAction { device: dev, heading: hd, speed: sp });
                        env.fix_move(u, &joint[u], &mut ends);
                    }
                    if env.step(&joint).done {
                        env.reset();
                    }
                }
            })
        });
    }
    group.finish();
}

/// The whole training loop, one core: one `Trainer::iterate` (a rollout of
/// 8 episodes of 3 UAVs on the paper's 30-MD corridor through the reduced
/// lower layer, rank advantages (no critic), then the PPO epochs on the
/// active samples) with the
/// registry's defaults (hidden 256, minibatch 256, 5 epochs, KL stop 0.02,
/// the lane prior). The policy moves between iterations, as in training,
/// so an iteration's sample count varies a little; the samples per second
/// are printed beside criterion's time per iteration.
#[allow(clippy::disallowed_macros)] // a bench reports on the terminal
fn train_iteration(c: &mut Criterion) {
    use dlrc::env::Env;
    use dlrc::methods::mappo::train::{TrainConfig, Trainer};
    use std::time::{Duration, Instant};
    let text = "import \"std/paper/xie2026\"\nscenario bench extends xie2026.baseline { fleet { uavs 3 } }\n";
    let out = dlrc::compile_source("bench.dlr", text, &dlrc::source::MemoryLoader::default(), &[]);
    let ir = &out.instances[0];
    let inst = dlrc::model::Instance::from_ir(ir);
    let spec = dlrc::catalogue::method("mappo").expect("mappo is registered");
    let cfg = TrainConfig::from_options(&dlrc::catalogue::Options { spec, values: None }, inst.seed);
    let mut envs: Vec<Env<'_>> =
        (0..cfg.envs).map(|_| Env::new(&inst, dlrc::methods::lower_layer(ir), cfg.env)).collect();
    let mut trainer = Trainer::new(&envs[0], cfg).expect("the faer backend always builds");
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a one-thread pool");
    let (mut samples, mut spent) = (0usize, Duration::ZERO);
    let mut group = c.benchmark_group("mappo training");
    group.sample_size(10);
    group.bench_function("one iteration: 8 episodes x 3 UAVs, 30 MDs, then 5 epochs (one core)", |b| {
        b.iter_custom(|n| {
            let t = Instant::now();
            for _ in 0..n {
                let it = pool.install(|| trainer.iterate(&mut envs));
                samples += it.episodes.iter().map(|e| e.slots * inst.uavs).sum::<usize>();
            }
            let d = t.elapsed();
            spent += d;
            d
        })
    });
    group.finish();
    if !spent.is_zero() {
        println!(
            "mappo training: {samples} UAV-slots in {:.1} s: {:.0} samples/s on one core (rollout and update)",
            spent.as_secs_f64(),
            samples as f64 / spent.as_secs_f64()
        );
    }
}

criterion_group!(benches, update, env_steps, train_iteration);
criterion_main!(benches);
