//! The leash: flies a plan while keeping every chain link inside a share
//! of the line-of-sight reach of a link (chain-offline, milp-connected,
//! and the MDP's "best" lanes use it). Each slot it takes the plan
//! flyer's moves and, for every link whose ends would end the slot beyond
//! the leash, holds back one end (see [`Hold`]): that UAV turns by the
//! least angle (15-degree steps, up to a full turn back) that keeps it
//! inside the leash, so it slides along the leash instead of stopping; if
//! no heading does, it flies straight at its partner. The moves then pass
//! the safety gate, and each link is checked with the lower layer on the
//! next slot's channel: a link that would still fail closes in, both ends
//! flying towards each other.

use super::dist;
use super::fly::Flyer;
use super::links::{broken_link, close_in, next_gap, ranks};
use super::pass::{PassMode, SHARES, Score, optimal, scratch};
use super::split::{self, Split};
use crate::isac::LowerLayer;
use crate::sim::{Action, Sim};
use num_complex::Complex64 as C;

/// Turn steps the leash tries on each side of the planned heading: 12 of
/// 15 degrees reach a full turn back.
const TURN_STEPS: usize = 12;
const TURN_STEP_RAD: f64 = std::f64::consts::PI / 12.0;

/// The split of Greedy-offline's plan and the hold rule chain-offline
/// flies with `leash`, over the plan's own aim alone: see
/// [`choose_passing`].
pub fn choose(
    inst: &crate::model::Instance,
    lower: &mut dyn LowerLayer,
    radius: &[f64],
    leash: f64,
    splits: &[Split],
) -> (Split, Hold) {
    let c = choose_passing(inst, lower, radius, leash, splits, PassMode::Own);
    (c.split, c.hold)
}

/// What [`choose_passing`] picked: the split, the hold rule, the pass
/// points (`None`: the flyer's own aim), how the passing is named, and how
/// its scratch flight went.
pub struct Choice {
    pub split: Split,
    pub hold: Hold,
    pub pass: Option<Vec<[f64; 2]>>,
    pub passing: String,
    pub score: Score,
}

/// The split of Greedy-offline's plan, its pass points and the hold rule
/// chain-offline flies with `leash`: per split, the plan's own aim (unless
/// `mode` is `Socp`) and, unless it is `Own`, the SOCP's pass points for
/// the plan's order at each of [`SHARES`], each with both hold rules, are
/// flown once in a scratch simulation with the links evaluated; the best
/// by [`Score`] (devices and landings missed, then infeasible link-slots,
/// then energy; ties: the earlier) wins. Lanes suit a long leash, the
/// round-robin split (the UAVs stay together) a short one. Which end of a
/// binding link is held: the one pulling away (best while the leash binds
/// now and then), or the one farther from the leader (the fleet then
/// cannot deadlock under a short leash).
pub fn choose_passing(
    inst: &crate::model::Instance,
    lower: &mut dyn LowerLayer,
    radius: &[f64],
    leash: f64,
    splits: &[Split],
    mode: PassMode,
) -> Choice {
    let mut best: Option<Choice> = None;
    for &split in splits {
        let plan = split::plan(inst, split, radius);
        let c = best_flight(inst, lower, radius, Some(leash), &plan, mode, split);
        if best.as_ref().is_none_or(|b| c.score.beats(&b.score)) {
            best = Some(c);
        }
    }
    best.unwrap_or(Choice {
        split: Split::Lanes,
        hold: Hold::PullingAway,
        pass: None,
        passing: "its own aim".into(),
        score: Score { missed: 0, broken: 0, energy_j: 0.0 },
    })
}

/// The best way to fly `plan` (each UAV's devices in order) with `leash`
/// (none: no link kept): its own aim (unless `mode` is `Socp`) and, unless
/// it is `Own`, the SOCP's pass points for its order at each of
/// [`SHARES`], each with both hold rules, flown once in a scratch
/// simulation with the links evaluated; the best by [`Score`] wins (ties:
/// the earlier). `split` only labels the result.
pub fn best_flight(
    inst: &crate::model::Instance,
    lower: &mut dyn LowerLayer,
    radius: &[f64],
    leash: Option<f64>,
    plan: &[Vec<usize>],
    mode: PassMode,
    split: Split,
) -> Choice {
    let mut passings: Vec<(Option<Vec<[f64; 2]>>, String)> = Vec::new();
    if mode != PassMode::Socp {
        passings.push((None, "its own aim".into()));
    }
    if mode != PassMode::Own {
        for share in SHARES {
            passings.push((Some(optimal(inst, plan, radius, share).points), format!("the SOCP's at {share} r")));
        }
    }
    // Without a leash the hold rule does nothing: one flight per passing.
    let holds: &[Hold] = if leash.is_some() { &[Hold::PullingAway, Hold::FromLeader] } else { &[Hold::PullingAway] };
    let mut best: Option<Choice> = None;
    for (pass, passing) in passings {
        for &hold in holds {
            let mut s = scratch(inst, true);
            fly_chain(&mut s, lower, plan, radius, pass.as_deref(), leash, hold);
            let score = Score::of(&s);
            if best.as_ref().is_none_or(|b| score.beats(&b.score)) {
                best = Some(Choice { split, hold, pass: pass.clone(), passing: passing.clone(), score });
            }
        }
    }
    best.unwrap_or(Choice {
        split,
        hold: Hold::PullingAway,
        pass: None,
        passing: "its own aim".into(),
        score: Score { missed: usize::MAX, broken: usize::MAX, energy_j: f64::INFINITY },
    })
}

/// Which end of a binding link the leash holds back.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hold {
    /// The end whose move grows the gap more.
    PullingAway,
    /// The end farther from the leader along the links ([`ranks`](super::links::ranks)).
    FromLeader,
}

/// What one flight of the chain did.
pub struct Counts {
    pub held: usize,
    pub closed: usize,
    pub broken: usize,
}

/// Flies `plan` (with its pass points, if any) with every chain link kept
/// within `leash` (no leash: the plan as it is).
pub fn fly_chain(
    sim: &mut Sim,
    lower: &mut dyn LowerLayer,
    plan: &[Vec<usize>],
    radius: &[f64],
    pass: Option<&[[f64; 2]]>,
    leash: Option<f64>,
    hold: Hold,
) -> Counts {
    let inst = sim.inst;
    let mut flyer = Flyer::new(sim, plan, radius, pass);
    let mut actions = vec![Action::HOVER; inst.uavs];
    let mut g = vec![C::new(0.0, 0.0); inst.link.antennas];
    let mut rank = vec![0usize; inst.uavs];
    let mut c = Counts { held: 0, closed: 0, broken: 0 };
    while !sim.done() {
        flyer.propose(sim, &mut actions);
        if let Some(leash) = leash {
            if hold == Hold::FromLeader {
                ranks(sim, |u| flyer.has_work(u), &mut rank);
            }
            c.held += hold_within(sim, &mut actions, leash, &rank);
        }
        sim.separate(&mut actions);
        if leash.is_some() {
            let mut tries = 0;
            let mut pulled = [None; crate::limits::MAX_UAVS];
            while let Some(e) = broken_link(sim, lower, &actions, 0.0, &mut g) {
                tries += 1;
                if tries > 2 * inst.edges.len().max(1) || !close_in(sim, &mut actions, e, &mut pulled) {
                    break;
                }
                c.closed += 1;
            }
            sim.enforce_safety(&mut actions);
            if broken_link(sim, lower, &actions, 0.0, &mut g).is_some() {
                c.broken += 1;
            }
        }
        sim.step(&actions, lower);
    }
    c
}

/// Redirects the moves that would take a link beyond `leash` (see the
/// module doc); returns how many moves it changed. Each pass holds back
/// one end of every overlong link (the one pulling away, or the one
/// farther from the leader); a held end closes the gap, and the passes repeat while a
/// link is still overlong.
fn hold_within(sim: &Sim, actions: &mut [Action], leash: f64, rank: &[usize]) -> usize {
    let inst = sim.inst;
    let mut changed_moves = 0;
    for _pass in 0..2 * inst.uavs + 2 {
        let mut changed = false;
        for e in 0..inst.edges.len() {
            if next_gap(sim, actions, e).is_none_or(|gap| gap <= leash) {
                continue;
            }
            let [a, b] = inst.edges[e];
            let flat = |p: [f64; 3]| [p[0], p[1]];
            let now = dist(flat(sim.pos[a]), flat(sim.pos[b]));
            let grow = |u: usize, v: usize| dist(flat(sim.next_position(u, &actions[u])), flat(sim.pos[v])) - now;
            // The end farther from the leader is held; between equals, the
            // one whose move grows the gap more.
            let (u, v) = match rank[a].cmp(&rank[b]) {
                std::cmp::Ordering::Greater => (a, b),
                std::cmp::Ordering::Less => (b, a),
                std::cmp::Ordering::Equal if grow(a, b) >= grow(b, a) => (a, b),
                std::cmp::Ordering::Equal => (b, a),
            };
            let target = flat(sim.next_position(v, &actions[v]));
            actions[u] = within(sim, u, actions[u], target, leash);
            changed = true;
            changed_moves += 1;
        }
        if !changed {
            break;
        }
    }
    changed_moves
}

/// The move of UAV `u` closest in heading to `base` that ends within
/// `leash` of `target`; straight at `target` when none does.
fn within(sim: &Sim, u: usize, base: Action, target: [f64; 2], leash: f64) -> Action {
    let inst = sim.inst;
    let heading = if base.speed_m_s > 0.0 {
        base.heading_rad
    } else {
        let p = sim.pos[u];
        libm::atan2(target[1] - p[1], target[0] - p[0])
    };
    for k in 0..=TURN_STEPS {
        for sgn in [1.0, -1.0] {
            let cand =
                Action { heading_rad: heading + sgn * k as f64 * TURN_STEP_RAD, speed_m_s: inst.speed_m_s, ..base };
            let n = sim.next_position(u, &cand);
            if dist([n[0], n[1]], target) <= leash {
                return cand;
            }
            if k == 0 || k == TURN_STEPS {
                break;
            }
        }
    }
    Action { device: base.device, ..sim.towards(u, target) }
}
