//! The learner's selection: how an episode is scored (its MDP flight, or
//! its tour re-flown as the planners fly a plan), P1's order over scores
//! and the iteration's rank advantages, the elite (the best episode seen),
//! which greedy or sampled run is kept, and how the run kept is flown
//! (`refly`).

use super::config::Polish;
use super::rollout::EpisodeStats;
use crate::env::Env;
use crate::isac::LowerLayer;
use crate::plan::pass::Score;
use crate::sim::{Action, Sim};

/// The best run seen: its actions slot by slot, its stats, the episode
/// count of the policy that flew it, and whether it was a sampled
/// training episode (`flown best`) rather than a greedy run.
#[derive(Clone, Debug)]
pub struct Best {
    pub actions: Vec<Vec<Action>>,
    pub stats: EpisodeStats,
    pub episode: u64,
    pub sampled: bool,
}

/// The tour of `plan` (simulator actions, slot-major, one per UAV per
/// slot: an episode of `env`) re-flown once as the planners fly a plan,
/// with the kept link reach as the leash
/// ([`crate::plan::refly::quick_score`]), on the environment's lower
/// layer: an episode's score with `refly scored`.
pub fn reflown_score(env: &mut Env<'_>, plan: &[Action], polish: bool) -> Score {
    let m = env.agents().max(1);
    let (inst, lower, radius, keep_m) = env.planner_parts();
    let routes = crate::plan::refly::routes_of(plan.chunks(m), inst.uavs, inst.devices.len());
    let leash = (keep_m.is_finite() && keep_m > 0.0).then_some(keep_m);
    crate::plan::refly::quick_score(inst, lower, radius, leash, &routes, polish)
}

/// The best episode seen (`elite on`): its joint actions, slot-major
/// (`agents` per slot, device, heading and speed indices), and its key in
/// P1's order ([`rank_key`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Elite {
    pub actions: Vec<[u32; 3]>,
    pub key: (usize, f64),
}

/// An episode's place in P1's order: violations (devices and UAVs missed,
/// infeasible link slots), then energy; its re-flown tour's when it was
/// scored so (`refly scored`), else its MDP flight's.
pub fn rank_key(e: &EpisodeStats, devices: usize, agents: usize) -> (usize, f64) {
    let r = e.reflown.unwrap_or_else(|| e.mdp_score(devices, agents));
    (r.missed + r.broken, r.energy_j)
}

/// P1's order of two [`rank_key`]s: fewer violations, then less energy.
pub(super) fn key_order(a: (usize, f64), b: (usize, f64)) -> std::cmp::Ordering {
    a.0.cmp(&b.0).then(a.1.total_cmp(&b.1))
}

/// Centred ranks of the episodes by (violations, energy), standardised to
/// mean 0 and standard deviation 1 (ties share their mean rank; all tied:
/// all 0). An episode scored by its re-flown tour ([`EpisodeStats::reflown`],
/// `refly scored`) is ranked by that flight, the one that would be flown.
pub fn rank_advantages(episodes: &[EpisodeStats], devices: usize, agents: usize) -> Vec<f64> {
    let key = |e: &EpisodeStats| rank_key(e, devices, agents);
    let n = episodes.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| key_order(key(&episodes[a]), key(&episodes[b])));
    // Best first: the best episode gets the highest score.
    let mut score = vec![0.0f64; n];
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && key(&episodes[order[j]]) == key(&episodes[order[i]]) {
            j += 1;
        }
        let mean_rank = (i + j - 1) as f64 / 2.0;
        for &k in &order[i..j] {
            score[k] = -mean_rank;
        }
        i = j;
    }
    let mean = score.iter().sum::<f64>() / n.max(1) as f64;
    let sd = (score.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / n.max(1) as f64).sqrt();
    score.iter().map(|s| if sd > 1e-12 { (s - mean) / sd } else { 0.0 }).collect()
}

/// Whether greedy run `a` beats `b`: every UAV landed, then more devices,
/// then fewer infeasible link-slots, then less energy.
pub fn better(a: &EpisodeStats, b: &EpisodeStats, uavs: usize) -> bool {
    if let (Some(x), Some(y)) = (a.reflown, b.reflown) {
        return x.beats(&y);
    }
    let key = |s: &EpisodeStats| (s.landed == uavs, s.devices, std::cmp::Reverse(s.infeasible_link_slots));
    match key(a).cmp(&key(b)) {
        std::cmp::Ordering::Equal => a.energy_j < b.energy_j,
        o => o == std::cmp::Ordering::Greater,
    }
}

/// `refly flown` or `scored`: re-flies the tour of the best run (and of the initial
/// policy's greedy run) as the planners fly a plan ([`crate::plan::refly`]),
/// with the MDP's link reach as the leash, and flies on `sim` whichever of
/// the MDP's flight and the re-flight scores better (devices and landings
/// missed, infeasible link slots, then energy; ties: the MDP's), or the
/// initial policy's tour re-flown when it beats both.
pub(super) fn fly_reflown(
    sim: &mut Sim,
    lower: &mut dyn LowerLayer,
    keep_m: f64,
    initial: Option<(&EpisodeStats, &[Vec<Action>])>,
    polish: Polish,
    best: &Best,
) -> crate::outcome::Refly {
    let inst = sim.inst;
    let radius = crate::plan::Radii::of(inst);
    let keep = keep_m;
    let leash = (keep.is_finite() && keep > 0.0).then_some(keep);
    let score = |s: &EpisodeStats| s.mdp_score(inst.devices.len(), inst.uavs);
    let mdp = score(&best.stats);
    let polish = polish != Polish::Off;
    let (routes, c, polished) = crate::plan::refly::refly(inst, lower, &radius, leash, &best.actions, polish);
    // The initial policy's greedy run, flown by the same rule: the
    // baseline, and a candidate (the training scores tours by one flight,
    // the flight flown tries every passing).
    let initial = initial.map(|(s0, actions0)| {
        let own = score(s0);
        let (routes0, c0, _) = crate::plan::refly::refly(inst, lower, &radius, leash, actions0, polish);
        (own, routes0, c0)
    });
    let initial_reflown = initial.as_ref().filter(|(own, _, c0)| c0.score.beats(own) && c0.score.beats(&c.score));
    let from_initial = initial_reflown.is_some_and(|(_, _, c0)| c0.score.beats(&mdp));
    let flown = from_initial || c.score.beats(&mdp);
    match initial_reflown {
        Some((_, r0, c0)) if from_initial => {
            crate::plan::leash::fly_chain(sim, lower, r0, &radius, c0.pass.as_deref(), leash, c0.hold);
        }
        _ if flown => {
            crate::plan::leash::fly_chain(sim, lower, &routes, &radius, c.pass.as_deref(), leash, c.hold);
        }
        _ => crate::methods::method::replay(sim, lower, &best.actions),
    }
    let initial_energy_j =
        initial.map(|(own, _, c0)| if c0.score.beats(&own) { c0.score.energy_j } else { own.energy_j });
    crate::outcome::Refly {
        mdp_energy_j: best.stats.energy_j,
        reflown_energy_j: c.score.energy_j,
        flown,
        initial_energy_j,
        from_initial,
        polished: polished && flown && !from_initial,
    }
}
