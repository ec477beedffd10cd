//! The MDP's return is P1's objective: on real schedules of the paper
//! corridor (GA's, chain-offline's, greedy-online's, greedy-offline's and
//! the scripted lane policy's, each replayed through the environment slot
//! by slot) and on variants of them that miss a device or land late, the
//! P1 return (`discount 1`, `energy_penalty 1`, `complete_first on`,
//! `home_shaping on`, `distance_penalty 0`) gives every complete,
//! link-feasible schedule more than every incomplete one, and ranks the
//! complete ones exactly by energy (a constant less the energy term). The
//! default return (the paper's discount 0.99, the paper-style weights)
//! ranks them otherwise; it stays the default because PPO learns it and
//! does not yet learn the P1 return reliably (docs/drl-sdr.md, "The
//! return"). `advantage rank` orders them as P1 does whatever the return.
#![allow(clippy::disallowed_methods)]

use dlrc::env::{Env, EnvConfig};
use dlrc::methods::mappo::select::rank_advantages;
use dlrc::methods::mappo::train::EpisodeStats;
mod common;

use common::{flown, paper};
use dlrc::model::Instance;
use dlrc::sim::Action;

/// One schedule's account after the replay.
#[derive(Clone, Debug)]
struct Scored {
    name: String,
    ret: f64,
    energy_j: f64,
    complete: bool,
    feasible: bool,
    /// The episode's record, as the trainer keeps it.
    stats: EpisodeStats,
}

/// Replays `actions` (hovering after them) through `env` and returns the
/// discounted return under `gamma`.
fn replay(env: &mut Env<'_>, name: &str, actions: &[Vec<Action>], gamma: f64) -> Scored {
    env.reset();
    let m = env.agents();
    let hover = vec![Action::HOVER; m];
    let (mut ret, mut discount, mut broken) = (0.0, 1.0, 0usize);
    for t in 0.. {
        let out = env.step_actions(actions.get(t).unwrap_or(&hover));
        broken += env.sim().links.iter().flatten().filter(|l| !l.outcome.feasible).count();
        ret += discount * out.reward.total();
        discount *= gamma;
        if out.done || out.truncated {
            break;
        }
    }
    let sim = env.sim();
    let complete = sim.collected.iter().all(|c| *c) && sim.arrival.iter().all(|a| a.is_some());
    let stats = EpisodeStats {
        energy_j: sim.energy_j.iter().sum(),
        devices: sim.collected.iter().filter(|c| **c).count(),
        landed: sim.arrival.iter().filter(|a| a.is_some()).count(),
        infeasible_link_slots: broken,
        ..EpisodeStats::default()
    };
    Scored { name: name.into(), ret, energy_j: stats.energy_j, complete, feasible: broken == 0, stats }
}

/// `actions` without the collection of the first device collected.
fn missing_one(actions: &[Vec<Action>], first: u32) -> Vec<Vec<Action>> {
    actions
        .iter()
        .map(|slot| slot.iter().map(|a| Action { device: a.device.filter(|d| *d != first), ..*a }).collect())
        .collect()
}

/// `actions` with UAV 0 hovering `k` slots first.
fn delayed(actions: &[Vec<Action>], k: usize) -> Vec<Vec<Action>> {
    let m = actions.first().map_or(0, Vec::len);
    let mut own: Vec<Action> = vec![Action::HOVER; k];
    own.extend(actions.iter().map(|s| s[0]));
    let slots = own.len().max(actions.len());
    (0..slots)
        .map(|t| {
            (0..m)
                .map(|u| if u == 0 { own.get(t).copied() } else { actions.get(t).map(|s| s[u]) })
                .map(|a| a.unwrap_or(Action::HOVER))
                .collect()
        })
        .collect()
}

/// Every method's schedule of the paper corridor with `uavs` UAVs, and
/// their variants, scored under `cfg`.
fn scored(uavs: usize, cfg: EnvConfig, gamma: f64) -> Vec<Scored> {
    let ir = paper(uavs);
    let inst = Instance::from_ir(&ir);
    let mut env = Env::new(&inst, dlrc::methods::lower_layer(&ir), cfg);
    let mut out = Vec::new();
    for method in ["ga", "chain-offline", "greedy-online", "greedy-offline", "lane-greedy"] {
        let (actions, energy, landed) = flown(&ir, &inst, method);
        let s = replay(&mut env, method, &actions, gamma);
        assert!(
            (s.energy_j - energy).abs() < 1e-6,
            "{method}: the replay flew {} J, the method {energy} J",
            s.energy_j
        );
        out.push(s);
        let first = actions.iter().flatten().find_map(|a| a.device).unwrap();
        out.push(replay(&mut env, &format!("{method} missing device {first}"), &missing_one(&actions, first), gamma));
        let late = inst.budget_slots() + 1 - landed.min(inst.budget_slots());
        out.push(replay(&mut env, &format!("{method} late by {late} slots"), &delayed(&actions, late), gamma));
    }
    out
}

/// The pairs `(a, b)` whose returns rank against (complete and feasible,
/// energy): a must come first and does not return more.
fn misranked(s: &[Scored]) -> Vec<String> {
    let good = |x: &Scored| x.complete && x.feasible;
    let mut bad = Vec::new();
    for a in s {
        for b in s {
            let first = good(a) && (!b.complete || good(b) && a.energy_j < b.energy_j - 1e-6);
            if first && a.ret <= b.ret {
                bad.push(format!(
                    "{} ({:.0} J, return {:.3}) below {} ({:.0} J, complete {}, return {:.3})",
                    a.name, a.energy_j, a.ret, b.name, b.energy_j, b.complete, b.ret
                ));
            }
        }
    }
    bad
}

/// The options of the P1 return.
fn p1_return() -> EnvConfig {
    EnvConfig {
        gamma: 1.0,
        energy_penalty_per_kj: 1.0,
        complete_first: true,
        home_shaping: true,
        distance_penalty_per_km: 0.0,
        ..EnvConfig::default()
    }
}

#[test]
fn the_p1_return_ranks_real_schedules_as_p1_does() {
    for uavs in [2, 3] {
        let cfg = p1_return();
        let s = scored(uavs, cfg, 1.0);
        let good: Vec<&Scored> = s.iter().filter(|x| x.complete && x.feasible).collect();
        assert!(good.len() >= 3, "M = {uavs}: too few complete feasible schedules: {s:#?}");
        assert!(s.iter().filter(|x| !x.complete).count() >= 8, "M = {uavs}: the variants must be incomplete: {s:#?}");
        let bad = misranked(&s);
        assert!(bad.is_empty(), "M = {uavs}: {}", bad.join("\n"));
        // Exactly a constant less the energy term.
        let c = good[0].ret + cfg.energy_penalty_per_kj * good[0].energy_j * 1e-3;
        for g in &good {
            let d = g.ret + cfg.energy_penalty_per_kj * g.energy_j * 1e-3 - c;
            assert!(d.abs() < 1e-6, "M = {uavs}: {} is off the line by {d}", g.name);
        }
    }
}

#[test]
fn the_default_return_misranks_them() {
    let cfg = EnvConfig::default();
    assert_eq!(cfg.gamma, 0.99, "the default discount moved: revisit this test and docs/drl-sdr.md");
    let s = scored(2, cfg, cfg.gamma);
    assert!(!misranked(&s).is_empty(), "the default return ranked every schedule right: {s:#?}");
}

/// `advantage rank` scores the same schedules, as one iteration's
/// episodes, in P1's order whatever the return: every complete, feasible
/// one above every incomplete one, the complete ones by energy.
#[test]
fn the_rank_advantage_orders_them_as_p1_does() {
    for uavs in [2, 3] {
        let s = scored(uavs, EnvConfig::default(), 0.99);
        let stats: Vec<EpisodeStats> = s.iter().map(|x| x.stats).collect();
        let devices = Instance::from_ir(&paper(uavs)).devices.len();
        let adv = rank_advantages(&stats, devices, uavs);
        let ranked: Vec<Scored> = s.iter().zip(&adv).map(|(x, a)| Scored { ret: *a, ..x.clone() }).collect();
        let bad = misranked(&ranked);
        assert!(bad.is_empty(), "M = {uavs}: {}", bad.join("\n"));
        let n = adv.len() as f64;
        let mean = adv.iter().sum::<f64>() / n;
        let var = adv.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / n;
        assert!(mean.abs() < 1e-12 && (var - 1.0).abs() < 1e-9, "centred and scaled: {mean} {var}");
    }
    // Ties share their rank; one policy flying one schedule gets nothing.
    let e = EpisodeStats { energy_j: 1.0, devices: 30, landed: 2, ..EpisodeStats::default() };
    assert_eq!(rank_advantages(&[e; 4], 30, 2), vec![0.0; 4]);
}
