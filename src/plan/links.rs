//! What the connected planners share about the inter-UAV links: the
//! line-of-sight reach of a link under the scenario's ISAC requirements,
//! the check of every chain link at the positions a set of moves leads to,
//! and the move that closes a gap.

use crate::isac::{LinkProblem, LowerLayer};
use crate::model::{Instance, dist2};
use crate::sim::{Action, Sim};
use num_complex::Complex64 as C;

/// Bisection steps of [`los_reach`]: 60 halvings of [1 m, 1e7 m] leave an
/// interval far below a millimetre.
const REACH_STEPS: usize = 60;
/// The reach search spans 1 m to 10 000 km: beyond any link of the area
/// limits.
const REACH_MAX_M: f64 = 1e7;

/// The effective channel of the link's line-of-sight part alone at distance
/// `d`: `g_j = sqrt(beta) / (d sqrt(L)) sqrt(K/(K+1)) L` (eq. 8 without the
/// Rician draw; the draw moves the reach by a few per cent).
pub fn los_channel(inst: &Instance, d: f64, out: &mut [C]) {
    let l = inst.link.antennas as f64;
    let k = inst.link.rician_k;
    let v = inst.link.beta.sqrt() / (d.max(1e-9) * l.sqrt()) * (k / (k + 1.0)).sqrt() * l;
    for o in out.iter_mut().take(inst.link.antennas) {
        *o = C::new(v, 0.0);
    }
}

/// The largest distance at which the line-of-sight link meets the ISAC
/// requirements (SINR, beampattern, power) in `lower`; `None` when it does
/// not even at 1 m (sensing alone exceeds the power cap, say).
pub fn los_reach(sim: &Sim, lower: &mut dyn LowerLayer) -> Option<f64> {
    let inst = sim.inst;
    let mut g = vec![C::new(0.0, 0.0); inst.link.antennas];
    let mut feasible = |d: f64| {
        los_channel(inst, d, &mut g);
        lower.solve(&LinkProblem { channel: Some(&g), ..sim.sensing_problem() }).feasible
    };
    if !feasible(1.0) {
        return None;
    }
    if feasible(REACH_MAX_M) {
        return Some(REACH_MAX_M);
    }
    let (mut lo, mut hi) = (1.0f64, REACH_MAX_M);
    for _ in 0..REACH_STEPS {
        let mid = (lo * hi).sqrt();
        if feasible(mid) { lo = mid } else { hi = mid }
    }
    Some(lo)
}

/// Whether a UAV's move ends at the goal (it needs no link afterwards).
fn lands(sim: &Sim, u: usize, next: [f64; 3]) -> bool {
    !sim.active(u) || dist2(next, sim.inst.goal3()) <= 1e-12
}

/// The first chain link that the lower layer finds infeasible at the
/// positions after `actions`, with the channel of the next slot, at the
/// link distance stretched by `reserve` (0.1: checked 10 % further away
/// than it will be, a reserve against the slots after it); links whose end
/// lands with this move are not needed and are skipped.
pub fn broken_link(
    sim: &Sim,
    lower: &mut dyn LowerLayer,
    actions: &[Action],
    reserve: f64,
    g: &mut [C],
) -> Option<usize> {
    let inst = sim.inst;
    for (e, &[a, b]) in inst.edges.iter().enumerate() {
        let (na, nb) = (sim.next_position(a, &actions[a]), sim.next_position(b, &actions[b]));
        if lands(sim, a, na) || lands(sim, b, nb) {
            continue;
        }
        let d = dist2(na, nb).sqrt() * (1.0 + reserve);
        inst.effective_channel(e, sim.t + 1, d, g);
        let p = LinkProblem { channel: Some(g), ..sim.sensing_problem() };
        if !lower.solve(&p).feasible {
            return Some(e);
        }
    }
    None
}

/// The distance of link `e` after `actions`, or `None` when the link is not
/// needed afterwards (an end lands or has landed).
pub fn next_gap(sim: &Sim, actions: &[Action], e: usize) -> Option<f64> {
    let [a, b] = sim.inst.edges[e];
    let (na, nb) = (sim.next_position(a, &actions[a]), sim.next_position(b, &actions[b]));
    if lands(sim, a, na) || lands(sim, b, nb) {
        return None;
    }
    Some(dist2(na, nb).sqrt())
}

/// Closes link `e` in: each end flies straight at the other at full speed
/// (the repair that shrinks the gap fastest, by up to `2 V tau` a slot),
/// keeping its scheduled device. An end that a repair of another link
/// already pulled in this slot (`pulled[u]`, the link that pulled it)
/// hovers instead, so that a UAV between two tense links waits while both
/// neighbours come to it rather than being pulled back and forth. Ends
/// closer than two steps hover, since the speed is 0 or V. Returns false
/// when the link was already being closed in (nothing more to do).
pub fn close_in(sim: &Sim, actions: &mut [Action], e: usize, pulled: &mut [Option<usize>]) -> bool {
    let [a, b] = sim.inst.edges[e];
    if pulled[a] == Some(e) && pulled[b] == Some(e) {
        return false;
    }
    let (pa, pb) = (sim.pos[a], sim.pos[b]);
    let near = dist2(pa, pb).sqrt() < 2.0 * sim.inst.step_m();
    for (u, other) in [(a, pb), (b, pa)] {
        if sim.active(u) {
            let held = pulled[u].is_some_and(|f| f != e);
            let act = if near || held { Action::HOVER } else { sim.towards(u, [other[0], other[1]]) };
            actions[u] = Action { device: actions[u].device, ..act };
            if !held {
                pulled[u] = Some(e);
            }
        }
    }
    true
}

/// Each UAV's distance along the links from the leader: the first active
/// UAV that still has devices to visit (or the first active one). When a
/// link binds, its end farther from the leader is held, so the leader
/// always advances and the fleet cannot deadlock.
pub fn ranks(sim: &Sim, has_work: impl Fn(usize) -> bool, rank: &mut [usize]) {
    let m = sim.inst.uavs;
    let leader = (0..m).find(|&u| sim.active(u) && has_work(u)).or_else(|| (0..m).find(|&u| sim.active(u)));
    rank.fill(usize::MAX);
    let Some(l) = leader else { return };
    rank[l] = 0;
    // Breadth-first over the links (at most M rounds).
    for _ in 0..m {
        let mut changed = false;
        for &[a, b] in &sim.inst.edges {
            for (x, y) in [(a, b), (b, a)] {
                if rank[x] != usize::MAX && rank[x] + 1 < rank[y] {
                    rank[y] = rank[x] + 1;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
}
