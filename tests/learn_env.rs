//! The MDP over the simulator: masks (no masked action is ever sampled;
//! collected devices, unsafe moves and landed UAVs are masked), observation
//! sizes and scales, and (with `--features mappo`) the trained method's
//! verified schedule, independent of the thread count.
#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, manifest_dir};
use dlrc::learn::env::{AgentAction, Env, EnvConfig};
use dlrc::learn::train::sample_head;
use proptest::prelude::*;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

fn quickstart(sets: &[&str]) -> dlrc::ir::ScenarioIr {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let sets: Vec<dlrc::Override> = sets.iter().map(|s| dlrc::Override::parse(s).unwrap()).collect();
    let out = dlrc::compile("scenarios/quickstart.dlr", &loader, &sets);
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    out.instances[0].clone()
}

proptest! {
    #[test]
    fn a_masked_action_is_never_sampled(
        logits in prop::collection::vec(-20.0f32..20.0, 1..12),
        bits in prop::collection::vec(any::<bool>(), 12),
        seed in any::<u64>(),
    ) {
        let n = logits.len();
        let mut mask: Vec<bool> = bits[..n].to_vec();
        mask[seed as usize % n] = true;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut lp = vec![0.0f32; n];
        for _ in 0..50 {
            let (k, l) = sample_head(&logits, &mask, Some(&mut rng), &mut lp);
            prop_assert!(mask[k as usize], "sampled masked entry {k}");
            prop_assert!(l.is_finite() && l <= 0.0);
        }
        let (g, _) = sample_head(&logits, &mask, None, &mut lp);
        prop_assert!(mask[g as usize]);
    }
}

#[test]
fn masks_follow_the_simulator() {
    let ir = quickstart(&[]);
    let inst = dlrc::model::Instance::from_ir(&ir);
    let mut env = Env::new(&inst, dlrc::solve::lower_layer(&ir), EnvConfig::default());
    env.reset();
    let [nd, nh, ns] = env.heads();
    assert_eq!((nd, ns), (inst.devices.len() + 1, 2));
    assert_eq!(nh, inst.headings + 2, "compass headings plus towards the device and towards the goal");
    let (mut d, mut h, mut s) = (vec![false; nd], vec![false; nh], vec![false; ns]);
    // Observations are O(1) and the sizes add up.
    let mut obs = vec![0.0; env.obs_dim()];
    env.observe(0, &mut obs);
    assert!(obs.iter().all(|x| x.is_finite() && x.abs() <= 2.0), "{obs:?}");
    let mut state = vec![0.0; env.state_dim()];
    env.state(&mut state);
    // Fly towards the goal with everyone and check the masks on the way.
    let mut steps = 0;
    loop {
        let mut joint = Vec::new();
        for u in 0..env.agents() {
            env.masks(u, &joint, &mut d, &mut h, &mut s);
            assert!(d[nd - 1] && s[0], "\"none\" and hovering are always allowed");
            for (i, allowed) in d.iter().enumerate().take(inst.devices.len()) {
                if env.sim().collected[i] || joint.iter().any(|a: &AgentAction| a.device as usize == i) {
                    assert!(!allowed, "device {i} is collected or taken but allowed");
                }
            }
            if !env.sim().active(u) {
                assert!(!s[1] && !d[..nd - 1].iter().any(|x| *x), "a landed UAV may only hover");
            }
            // The first allowed device, towards the goal.
            let dev = (0..nd).find(|&i| d[i]).unwrap() as u32;
            joint.push(AgentAction { device: dev, heading: (nh - 1) as u32, speed: u32::from(s[1]) });
        }
        let out = env.step(&joint);
        steps += 1;
        if out.done || out.truncated {
            assert!(out.done, "flying to the goal lands every UAV");
            break;
        }
        assert!(steps < 1000);
    }
}

#[cfg(feature = "mappo")]
#[test]
fn mappo_trains_and_its_schedule_verifies_on_any_thread_count() {
    let ir = quickstart(&["solver.mappo.episodes=400", "solver.mappo.hidden=64"]);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| dlrc::solve::solve(&ir, "mappo").unwrap())
    };
    let a = run(1);
    assert!(a.report.ok(), "{:#?}", a.report.violations);
    assert!(a.schedule.connected);
    assert_eq!(a.schedule.summary.devices_collected, a.schedule.summary.devices_total);
    assert!(a.method.history.iter().any(|h| h.name == "episode reward"));
    let b = run(2);
    assert_eq!(a.schedule.to_json(), b.schedule.to_json(), "thread count changed the schedule");
}
