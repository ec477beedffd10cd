//! One MAPPO minibatch update (actor and critic, hidden 256, minibatch
//! 256) on the default pure-Rust backend, f32, one core. The target
//! is 8 ms (tch: 7.96 ms). Sizes: 3 UAVs and 30 MDs (actor input 134:
//! heading, position, energy, 30 MDs x (relative position, flag), landing
//! point, 2 other UAVs, the collection vector, the agent id; critic input
//! 492: the joint observations and the MD information); heads 31 MDs-or-none,
//! 8 headings, 2 speeds.

use criterion::{Criterion, criterion_group, criterion_main};
use dlrc::learn::nn::Mlp;
use dlrc::learn::ppo::{Minibatch, Ppo, PpoConfig};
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
    c.bench_function("mappo update: minibatch 256, hidden 256, actor + critic (f32)", |bch| bch.iter(|| p.update(&mb)));
}

criterion_group!(benches, update);
criterion_main!(benches);
