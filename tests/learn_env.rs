//! The MDP over the simulator: masks (no masked action is ever sampled;
//! collected devices, unsafe moves and landed UAVs are masked), observation
//! sizes and scales, and the trained method's
//! verified schedule, independent of the thread count.
#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, manifest_dir};
use dlrc::env::{AgentAction, Env, EnvConfig, VecEnv};
use dlrc::methods::mappo::train::sample_head;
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
    let mut env = Env::new(&inst, dlrc::methods::lower_layer(&ir), EnvConfig::default());
    env.reset();
    let [nd, nh, ns] = env.heads();
    assert_eq!((nd, ns), (inst.devices.len() + 1, 2));
    assert_eq!(
        nh,
        inst.headings + 3,
        "compass headings plus the nearest device of the lane, of any lane, and the goal"
    );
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
            assert!(d.iter().any(|x| *x) && (s[0] || s[1]), "some device choice and some speed are always allowed");
            assert_eq!(d[nd - 1], !d[..nd - 1].iter().any(|x| *x), "\"none\" only when no device is collectable");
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

#[test]
fn mappo_trains_and_its_schedule_verifies_on_any_thread_count() {
    let ir = quickstart(&["solver.mappo.episodes=400", "solver.mappo.hidden=64"]);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| dlrc::methods::solve(&ir, "mappo").unwrap())
    };
    let a = run(1);
    assert!(a.report.ok(), "{:#?}", a.report.violations);
    assert!(a.schedule.connected);
    assert_eq!(a.schedule.summary.devices_collected, a.schedule.summary.devices_total);
    // `advantage rank` (the default) returns no reward and fits no value.
    let names: Vec<&str> = a.method.history.iter().map(|h| h.name.as_str()).collect();
    assert!(!names.iter().any(|n| n.contains("reward") || n.contains("value loss")), "{names:?}");
    let b = run(2);
    assert_eq!(a.schedule.to_json(), b.schedule.to_json(), "thread count changed the schedule");
}

/// The budget mask lands every UAV in time whatever the policy does, and
/// the link mask keeps every chain link feasible: uniformly random
/// policies under the masks on the paper's corridor, 2 to 5 UAVs.
#[test]
fn a_random_policy_under_the_masks_lands_in_time_and_keeps_the_links() {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    for (uavs, seed) in [(2, 1u64), (3, 2), (3, 3), (4, 4), (5, 5)] {
        let sets = [dlrc::Override::parse(&format!("fleet.uavs={uavs}")).unwrap()];
        let out = dlrc::compile("scenarios/paper/table3.dlr", &loader, &sets);
        assert!(!out.has_errors(), "{:?}", out.diagnostics);
        let ir = &out.instances[0];
        let inst = dlrc::model::Instance::from_ir(ir);
        for cfg in [EnvConfig::default(), EnvConfig { tour: 4, ..EnvConfig::default() }] {
            let mut env = Env::new(&inst, dlrc::methods::lower_layer(ir), cfg);
            env.reset();
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut broken = 0;
            loop {
                let joint = random_joint(&env, &mut rng);
                let out = env.step(&joint);
                broken += env.sim().links.iter().flatten().filter(|l| !l.outcome.feasible).count();
                if out.done || out.truncated {
                    let sim = env.sim();
                    let p: Vec<_> = sim.pos.iter().map(|p| (p[0].round(), p[1].round())).collect();
                    assert!(out.done, "{uavs} UAVs: not every UAV landed by slot {} (positions {p:?})", sim.t);
                    break;
                }
            }
            // The reserve is a margin for the Rician draw, not a guarantee;
            // the tour head flies the leash at its limit more often than the
            // headings do (one of 1,000 link-slots broke at 5 UAVs).
            let allowed = if cfg.tour == 0 { 0 } else { inst.edges.len() * env.sim().t / 200 };
            assert!(broken <= allowed, "{uavs} UAVs, tour {}: the link mask let {broken} link-slots break", cfg.tour);
        }
    }
}

/// The "next MD to visit" head (`headings tour`): the candidates are the
/// nearest device of the UAV's own lane, then the next nearest of any lane
/// by the distance to their disks, none of them another UAV's; a UAV that
/// picks one is committed to it (its one choice, flown on by the flyer)
/// until it is collected or the UAV must head home; and the lane prior
/// flown through it (with the flyer's lookahead pass points) collects every
/// device, lands, and spends no more than `lane-greedy`.
#[test]
#[allow(clippy::needless_range_loop)]
fn the_tour_head_commits_to_the_next_device_until_it_is_collected() {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    for uavs in [2, 3] {
        let sets = [dlrc::Override::parse(&format!("fleet.uavs={uavs}")).unwrap()];
        let out = dlrc::compile("scenarios/paper/table3.dlr", &loader, &sets);
        let ir = &out.instances[0];
        let inst = dlrc::model::Instance::from_ir(ir);
        let cfg = EnvConfig { tour: 4, ..EnvConfig::default() };
        let mut env = Env::new(&inst, dlrc::methods::lower_layer(ir), cfg);
        assert_eq!(env.heads()[1], inst.headings + 5, "the compass, 4 candidates and the goal");
        assert_eq!(env.obs_dim(), dlrc::env::obs_dim(uavs, inst.devices.len(), 0) + 17);
        env.reset();
        let radius = dlrc::plan::Radii::of(&inst).into_vec();
        let mut rng = ChaCha8Rng::seed_from_u64(uavs as u64);
        let (mut decisions, mut commits, mut on) = (0, 0, 0);
        loop {
            let before: Vec<Option<u32>> = (0..uavs).map(|u| env.committed(u)).collect();
            for u in 0..uavs {
                let c = env.candidates(u);
                if !env.sim().active(u) {
                    continue;
                }
                let p = env.sim().pos[u];
                let gap = |i: u32| {
                    let d = inst.devices[i as usize].position_m;
                    libm::hypot(d[0] - p[0], d[1] - p[1]) - dlrc::plan::AIM * radius[i as usize]
                };
                let ids: Vec<u32> = c.iter().flatten().map(|x| x.0).collect();
                for (k, &i) in ids.iter().enumerate() {
                    assert!(!env.sim().collected[i as usize]);
                    assert!(!ids[..k].contains(&i), "a candidate twice");
                    assert!((0..uavs).all(|v| v == u || env.committed(v) != Some(i)), "another UAV's device");
                    if k >= 2 {
                        assert!(gap(ids[k - 1]) <= gap(i), "candidates out of order");
                    }
                }
                if let Some(t) = before[u] {
                    assert_eq!(ids.first(), Some(&t), "the committed device comes first");
                    // Flying on is the one choice out of the late phase
                    // (the flyer makes the move safe).
                    let [nd, nh, ns] = env.heads();
                    let (mut d, mut h, mut s) = (vec![false; nd], vec![false; nh], vec![false; ns]);
                    env.masks(u, &[], &mut d, &mut h, &mut s);
                    if h[inst.headings] {
                        assert_eq!(h.iter().filter(|x| **x).count(), 1, "a committed UAV flies on");
                        assert!(!s[0], "and does not hover");
                        on += 1;
                    }
                } else if let Some(&first) = ids.first() {
                    let own = env.lanes()[first as usize] == u;
                    let any_own = (0..inst.devices.len()).any(|i| {
                        env.lanes()[i] == u
                            && !env.sim().collected[i]
                            && (0..uavs).all(|v| v == u || env.committed(v) != Some(i as u32))
                    });
                    assert_eq!(own, any_own, "the first candidate is of the UAV's own lane while it has one");
                }
            }
            let joint = random_joint(&env, &mut rng);
            let out = env.step(&joint);
            for u in 0..uavs {
                match (before[u], env.committed(u)) {
                    // Left uncollected only when heading home late.
                    (Some(t), now) if now != Some(t) => assert!(
                        env.sim().collected[t as usize] || joint[u].heading as usize == inst.headings + 4,
                        "UAV {u} left device {t} uncollected"
                    ),
                    (None, Some(_)) => commits += 1,
                    _ => {}
                }
                decisions += usize::from(before[u].is_none());
            }
            if out.done || out.truncated {
                break;
            }
        }
        assert!(commits > 0 && commits < decisions, "{commits} commitments in {decisions} uncommitted slots");
        assert!(on > decisions / 4, "{on} committed slots flying on");
        let plan = dlrc::methods::lane_greedy::lane_actions(&mut env);
        assert!(env.sim().collected.iter().all(|c| *c), "{uavs} UAVs: the lane prior through the tour head");
        assert!(env.sim().arrival.iter().all(Option::is_some));
        let tour_j: f64 = env.sim().energy_j.iter().sum();
        let mut lane = Env::new(&inst, dlrc::methods::lower_layer(ir), EnvConfig::default());
        dlrc::methods::lane_greedy::lane_actions(&mut lane);
        let lane_j: f64 = lane.sim().energy_j.iter().sum();
        // 82.0 against 82.4 kJ at 2 UAVs, 103.4 against 106.6 kJ at 3.
        assert!(tour_j <= lane_j, "{uavs} UAVs: {tour_j:.0} J through the tour head, {lane_j:.0} J lane-greedy");
        assert!(!plan.is_empty());
    }
}

/// A small learning test: one UAV and three devices. From a fixed seed,
/// PPO learns within 240 episodes a greedy policy that collects all three
/// and lands, with a higher return and far less energy than the
/// (near-uniform) initial policy's mean over 8 episodes.
#[test]
fn one_uav_learns_to_collect_three_devices_and_land() {
    use dlrc::methods::mappo::train::{TrainConfig, Trainer, greedy_actions};
    let ir = quickstart(&["fleet.uavs=1", "devices.count=3"]);
    let inst = dlrc::model::Instance::from_ir(&ir);
    assert_eq!(inst.devices.len(), 3);
    // From the plain initialisation (no lane prior): learning from scratch.
    // PPO on the MDP's own return (GAE, episodes scored by their MDP
    // flight): the default learner scores the tour re-flown instead, which
    // on this corridor is the straight flight whatever the tour.
    let cfg = TrainConfig {
        hidden: 64,
        envs: 8,
        minibatch: 64,
        seed: 7,
        prior: 0.0,
        advantage: dlrc::methods::mappo::train::AdvantageKind::Gae,
        score_reflown: false,
        elite: false,
        // The slot-level heading head (the environment's own default).
        env: EnvConfig::default(),
        ..TrainConfig::default()
    };
    let mut envs = VecEnv::new(&inst, cfg.envs, || dlrc::methods::lower_layer(&ir), cfg.env);
    let mut t = Trainer::new(&envs[0], cfg).expect("the faer backend");
    let first = t.iterate(&mut envs);
    let n = first.episodes.len() as f64;
    let random: f64 = first.episodes.iter().map(|e| e.reward.total()).sum::<f64>() / n;
    let random_j: f64 = first.episodes.iter().map(|e| e.energy_j).sum::<f64>() / n;
    while t.episodes < 240 {
        t.iterate(&mut envs);
    }
    let mut eval = envs[0].sibling(dlrc::methods::lower_layer(&ir));
    let (_, s) = greedy_actions(&mut eval, &t.policy);
    let learned = s.reward.total();
    assert_eq!((s.devices, s.landed), (3, 1), "the learned policy collects every device and lands");
    // Under the masks even the initial policy collects most devices and
    // lands (2.75 of 3 on average, 24.4 kJ), so the margin is in the
    // energy: the learned run takes at most 60 % of the initial policy's
    // mean energy (12.8 kJ here) and its return is at least 4 higher.
    assert!(learned > random + 4.0, "learned return {learned:.1} does not beat the initial policy's {random:.1} by 4");
    assert!(s.energy_j < 0.6 * random_j, "learned {:.0} J against the initial policy's {random_j:.0} J", s.energy_j);
}

/// With `elite on` the trainer keeps the best episode seen in P1's order
/// (its re-flown tour's violations, then energy): its key is that of the
/// best episode of every iteration so far, so it never gets worse, and
/// each later iteration replays it under the current policy, flying the
/// same actions, and trains on it.
#[test]
fn the_elite_is_the_best_episode_seen_and_is_replayed() {
    use dlrc::methods::mappo::select::rank_key;
    use dlrc::methods::mappo::train::{AdvantageKind, TrainConfig, Trainer};
    // The paper corridor with one UAV: its tours differ in energy (on the
    // quickstart corridor the straight flight collects every device).
    let ir = common::paper(1);
    let inst = dlrc::model::Instance::from_ir(&ir);
    let cfg = TrainConfig {
        hidden: 32,
        envs: 4,
        minibatch: 64,
        seed: 3,
        advantage: AdvantageKind::Rank,
        score_reflown: true,
        elite: true,
        env: EnvConfig::default(),
        ..TrainConfig::default()
    };
    let mut envs = VecEnv::new(&inst, cfg.envs, || dlrc::methods::lower_layer(&ir), cfg.env);
    let (d, m) = (envs[0].devices(), envs[0].agents());
    let mut t = Trainer::new(&envs[0], cfg).expect("the faer backend");
    let mut best: Option<(usize, f64)> = None;
    let mut improved = 0;
    for k in 0..8 {
        let it = t.iterate(&mut envs);
        assert_eq!(it.elite_replayed, k > 0, "iteration {k}: the elite is replayed from the second iteration on");
        for e in &it.episodes {
            let key = rank_key(e, d, m);
            if best.is_none_or(|b| key.0 < b.0 || (key.0 == b.0 && key.1 < b.1)) {
                best = Some(key);
                improved += 1;
            }
        }
        assert_eq!(t.elite.as_ref().map(|e| e.key), best, "iteration {k}: the elite is the best episode seen");
    }
    assert!(improved > 1, "the best episode improved only {improved} time(s) in 8 iterations");
}

/// The MDP's weights and switches are options of `solver mappo { ... }`
/// whose registry defaults are the environment's defaults, and a scenario
/// changes them.
#[test]
fn the_mdp_options_come_from_the_scenario() {
    use dlrc::catalogue::{Options, method};
    use dlrc::methods::mappo::train::TrainConfig;
    for name in ["mappo", "drl-sc"] {
        let spec = method(name).unwrap();
        let c = TrainConfig::from_options(&Options { spec, values: None }, 0);
        // The learners' default heading head is the tour head; the
        // environment's own default (and lane-greedy's) is the slot-level one.
        assert_eq!(c.env, EnvConfig { tour: 4, ..EnvConfig::default() }, "{name}");
    }
    let ir = quickstart(&[
        "solver.mappo.headings=compass",
        "solver.mappo.advantage=gae",
        "solver.mappo.energy_penalty=0.5",
        "solver.mappo.link_reserve=-1",
    ]);
    let spec = method("mappo").unwrap();
    let c = TrainConfig::from_options(&Options { spec, values: ir.solver.options.get("mappo") }, 0);
    assert!(!c.env.target_relative);
    assert_eq!(c.env.energy_penalty_per_kj, 0.5);
    let inst = dlrc::model::Instance::from_ir(&ir);
    let env = Env::new(&inst, dlrc::methods::lower_layer(&ir), c.env);
    assert_eq!(env.heads()[1], inst.headings, "the compass alone");
}

/// DRL-S&C's hardware: the array only communicates (no sensing
/// directions), the radar's mass joins the payload and its power the
/// circuit power; every other method flies the scenario as written.
#[test]
fn drl_sc_flies_the_separate_radar_hardware() {
    let ir = quickstart(&["solver.drl-sc.radar_mass=0.25kg"]);
    let sc = dlrc::catalogue::method("drl-sc").unwrap().flown(&ir);
    assert!(sc.isac.sense_angles_rad.is_empty() && !ir.isac.sense_angles_rad.is_empty());
    assert_eq!(sc.fleet.payload_kg, ir.fleet.payload_kg + 0.25);
    assert_eq!(sc.fleet.circuit_power_w, ir.fleet.circuit_power_w + 2.0);
    assert_eq!(*dlrc::catalogue::method("mappo").unwrap().flown(&ir), ir);
}

#[test]
fn drl_sc_trains_and_its_schedule_verifies_connected() {
    let ir = quickstart(&["solver.drl-sc.episodes=400", "solver.drl-sc.hidden=64"]);
    let o = dlrc::methods::solve(&ir, "drl-sc").unwrap();
    assert!(o.report.ok(), "{:#?}", o.report.violations);
    assert!(o.schedule.connected);
    assert_eq!(o.schedule.summary.devices_collected, o.schedule.summary.devices_total);
}

/// A `VecEnv` steps its environments on rayon's pool: the outcomes and
/// the simulators' states are the same on 1 and 4 threads, and those of
/// the environments stepped one by one; its siblings share the first
/// environment's lanes.
#[test]
fn a_vec_env_steps_alike_on_any_thread_count() {
    let ir = quickstart(&["fleet.uavs=3"]);
    let inst = dlrc::model::Instance::from_ir(&ir);
    let cfg = EnvConfig::default();
    let n = 5;
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut v = VecEnv::new(&inst, n, || dlrc::methods::lower_layer(&ir), cfg);
            assert_eq!(v.len(), n);
            assert!(v.iter().all(|e| e.lanes() == v[0].lanes()));
            v.reset();
            let mut rngs: Vec<ChaCha8Rng> = (0..n as u64).map(ChaCha8Rng::seed_from_u64).collect();
            let mut log = Vec::new();
            let mut out = vec![dlrc::env::StepOutcome::default(); n];
            for _ in 0..60 {
                let mut joint = Vec::new();
                for (e, rng) in v.iter().zip(&mut rngs) {
                    joint.extend(random_joint(e, rng));
                }
                v.step(&joint, &mut out);
                log.push((out.clone(), v.iter().map(|e| e.sim().pos.clone()).collect::<Vec<_>>()));
            }
            log
        })
    };
    let one = run(1);
    assert_eq!(one, run(4), "1 and 4 threads");
    // One by one, outside the VecEnv.
    let mut envs: Vec<Env> = (0..n).map(|_| Env::new(&inst, dlrc::methods::lower_layer(&ir), cfg)).collect();
    let mut rngs: Vec<ChaCha8Rng> = (0..n as u64).map(ChaCha8Rng::seed_from_u64).collect();
    for (t, (outs, pos)) in one.iter().enumerate() {
        for (k, (e, rng)) in envs.iter_mut().zip(&mut rngs).enumerate() {
            let joint = random_joint(e, rng);
            assert_eq!(e.step(&joint), outs[k], "slot {t}, env {k}");
            assert_eq!(&e.sim().pos, &pos[k]);
        }
    }
}

/// A joint action drawn uniformly under the masks.
fn random_joint(env: &Env, rng: &mut ChaCha8Rng) -> Vec<AgentAction> {
    let [nd, nh, ns] = env.heads();
    let (mut d, mut h, mut s) = (vec![false; nd], vec![false; nh], vec![false; ns]);
    let (zd, zh, zs) = (vec![0.0f32; nd], vec![0.0f32; nh], vec![0.0f32; ns]);
    let mut lp = vec![0.0f32; nd.max(nh)];
    let mut joint: Vec<AgentAction> = Vec::new();
    for u in 0..env.agents() {
        env.masks(u, &joint, &mut d, &mut h, &mut s);
        let device = sample_head(&zd, &d, Some(rng), &mut lp[..nd]).0;
        let heading = sample_head(&zh, &h, Some(rng), &mut lp[..nh]).0;
        let speed = sample_head(&zs, &s, Some(rng), &mut lp[..ns]).0;
        joint.push(AgentAction { device, heading, speed });
    }
    joint
}

#[test]
fn elite_auto_is_on_with_a_prior_and_off_from_scratch_key_and_all() {
    for m in ["mappo", "drl-sc"] {
        let set = |v: &[&str]| {
            let o: Vec<String> = v.iter().map(|x| format!("solver.{m}.{x}")).collect();
            quickstart(&o.iter().map(String::as_str).collect::<Vec<_>>())
        };
        // The default is `auto`, and a run key names what it flies as.
        let auto = set(&["prior=2"]);
        assert_eq!(auto.solver.options[m]["elite"].as_str(), "auto", "{m}");
        assert_eq!(auto.run_fingerprint(m), set(&["elite=on"]).run_fingerprint(m), "{m}");
        assert_ne!(auto.run_fingerprint(m), set(&["elite=off"]).run_fingerprint(m), "{m}");
        let scratch = set(&["prior=0"]);
        assert_eq!(scratch.run_fingerprint(m), set(&["prior=0", "elite=off"]).run_fingerprint(m), "{m}");
        assert_ne!(scratch.run_fingerprint(m), set(&["prior=0", "elite=on"]).run_fingerprint(m), "{m}");
        // And the trainer keeps the elite exactly then.
        let cfg = |ir: &dlrc::ir::ScenarioIr| {
            let spec = dlrc::catalogue::method(m).unwrap();
            let o = dlrc::catalogue::Options { spec, values: ir.solver.options.get(m) };
            dlrc::methods::mappo::train::TrainConfig::from_options(&o, 0).elite
        };
        assert!(cfg(&auto) && !cfg(&scratch) && cfg(&set(&["prior=0", "elite=on"])), "{m}");
    }
}

/// Rank advantages read no value, so the trainer neither evaluates nor
/// trains the critic under them; the actor trains to the same bits as with
/// the critic trained beside it, and so flies the same.
#[test]
fn rank_advantages_train_the_same_actor_without_the_critic() {
    use dlrc::methods::mappo::train::{AdvantageKind, TrainConfig, Trainer};
    let ir = common::paper(2);
    let inst = dlrc::model::Instance::from_ir(&ir);
    let cfg = TrainConfig {
        hidden: 32,
        envs: 4,
        minibatch: 64,
        seed: 5,
        env: EnvConfig::default(),
        ..TrainConfig::default()
    };
    assert_eq!(cfg.advantage, AdvantageKind::Rank);
    let run = |critic: bool| {
        let mut envs = VecEnv::new(&inst, cfg.envs, || dlrc::methods::lower_layer(&ir), cfg.env);
        let mut t = Trainer::new(&envs[0], cfg).expect("the faer backend");
        assert!(!t.policy.ppo.cfg.critic, "no critic under rank advantages");
        t.policy.ppo.cfg.critic = critic;
        let mut stats = Vec::new();
        for _ in 0..3 {
            let it = t.iterate(&mut envs);
            assert_eq!(it.update.value_loss.is_nan(), !critic);
            stats.push((it.episodes, it.update.policy_loss, it.update.approx_kl));
        }
        let weights: Vec<Vec<f32>> = t
            .policy
            .ppo
            .actor
            .layers
            .iter()
            .map(|l| l.w.col_iter().flat_map(|c| c.iter().copied()).collect())
            .collect();
        (stats, weights)
    };
    let (with, without) = (run(true), run(false));
    assert!(with == without, "the actor trained otherwise without the critic");
}
