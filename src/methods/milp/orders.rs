//! The order bound: branch and bound over visiting orders, each node's
//! value a certified SOCP relaxation (docs/milp.md, "The order bound").
//!
//! A node gives each UAV a sequence of MDs. Its value is the sum over the
//! UAVs of a lower bound on the shortest path from the start through one
//! point of each of its MDs' disks, in that order, to the goal
//! ([`length_lower_bound`]: weak duality, valid whatever the solver's
//! accuracy). Every schedule whose UAVs collect their node's MDs in those
//! orders (among others) flies at least that far, since a path through more
//! disks passes through these ones in order too. Branching on an MD that no
//! UAV's path passes inserts it at every position of every UAV's sequence:
//! every schedule collects it somewhere, so the children cover their
//! parent's schedules. The bound is the least value among the open nodes
//! (best first, so it rises); it is exact when the least node's paths pass
//! every disk. A fixed number of SOCP solves ends it: the same bound under
//! any load.
//!
//! Each UAV flies whole slots (a slot's move covers at most one step
//! `V tau`, and a shorter final move costs the full `P(V) tau`), so a path
//! bound of `l` metres is worth `ceil(l / step)` steps: every value is
//! rounded up per UAV to whole steps ([`Tour::steps`]), less the metres the
//! verifier's tolerances could give each UAV. Rounding is monotone, so
//! children stay at or above their parent and the bound stays valid.

use crate::model::Instance;
use crate::plan::dist;
use crate::plan::pass::{length_lower_bound, path_length};
use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};
use std::rc::Rc;

/// How the order bound ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OrderStatus {
    /// The least node's paths pass every disk: the bound is the relaxation's
    /// optimum (to the SOCP's accuracy; the value stays a proven bound).
    Exact,
    /// The SOCP-solve limit ended it; the bound is the least open node's.
    SolveLimit,
    /// No assignment of the MDs fits the budget.
    Infeasible,
}

impl OrderStatus {
    pub fn name(self) -> &'static str {
        match self {
            OrderStatus::Exact => "exact",
            OrderStatus::SolveLimit => "solve limit",
            OrderStatus::Infeasible => "infeasible",
        }
    }
}

/// The order bound of an instance: a lower bound (m) on the total flight of
/// every schedule that collects every MD inside its disk, each UAV within
/// the budget, each UAV's path rounded up to whole steps (when the tour
/// has a step: [`Tour::step_m`]); `P(V)/V` times it bounds the energy.
#[derive(Clone, Debug, PartialEq)]
pub struct OrderBound {
    pub lower_m: f64,
    pub status: OrderStatus,
    /// SOCPs solved.
    pub solves: u64,
    /// Nodes expanded.
    pub expanded: u64,
    /// The most MDs in one node (all UAVs together).
    pub deepest: usize,
    /// SOCPs Clarabel could not solve (their node kept its parent's value
    /// for that UAV, still a bound).
    pub troubled: u64,
    /// The shortest cover found (m): a node whose SOCP paths pass every
    /// disk (their points as Clarabel returns them, to its tolerance).
    pub incumbent_m: Option<f64>,
    /// That cover's routes: per UAV its sequence's MDs and, where its
    /// path passes them on the way, the other MDs, in the order along the
    /// path (empty without a cover).
    pub incumbent_routes: Vec<Vec<usize>>,
}

impl OrderBound {
    /// The relative gap between the shortest cover found and the bound
    /// (0 when exact, infinite without a cover).
    pub fn gap(&self) -> f64 {
        match (self.status, self.incumbent_m) {
            (OrderStatus::Exact, _) => 0.0,
            (_, Some(i)) if i > 0.0 && self.lower_m.is_finite() => ((i - self.lower_m) / i).max(0.0),
            _ => f64::INFINITY,
        }
    }
}

/// One UAV's sequence, its path bound (m) and the SOCP's points.
struct Leg {
    seq: Vec<u16>,
    lower: f64,
    points: Vec<[f64; 2]>,
}

struct Node {
    lower: f64,
    id: u64,
    legs: Vec<Rc<Leg>>,
}

impl PartialEq for Node {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Node {
    /// The heap's greatest is the least value, then the earliest node.
    fn cmp(&self, other: &Self) -> Ordering {
        other.lower.total_cmp(&self.lower).then(other.id.cmp(&self.id))
    }
}

/// Distance from `c` to the segment `a`-`b`.
fn to_segment(c: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 { (((c[0] - a[0]) * dx + (c[1] - a[1]) * dy) / l2).clamp(0.0, 1.0) } else { 0.0 };
    dist(c, [a[0] + t * dx, a[1] + t * dy])
}

/// The MD (not in any sequence) farthest outside every UAV's SOCP path,
/// by more than a millimetre (ties: the lower index), with its distance
/// outside (m); `None` when the paths pass every disk.
fn farthest_outside(
    legs: &[Rc<Leg>],
    active: &[usize],
    centres: &[[f64; 2]],
    radius: &[f64],
    start: [f64; 2],
    goal: [f64; 2],
) -> Option<(usize, f64)> {
    let mut worst: Option<(usize, f64)> = None;
    for &j in active {
        if legs.iter().any(|l| l.seq.contains(&(j as u16))) {
            continue;
        }
        let mut near = f64::INFINITY;
        for l in legs {
            let mut at = start;
            for &p in l.points.iter().chain(std::iter::once(&goal)) {
                near = near.min(to_segment(centres[j], at, p));
                at = p;
            }
        }
        let excess = near - radius[j];
        if excess > 1e-3 && worst.is_none_or(|(_, e)| excess > e) {
            worst = Some((j, excess));
        }
    }
    worst
}

/// The routes of a cover: each leg's sequence with every other active MD
/// inserted where the nearest leg's path passes it (by segment, then by
/// the place along the segment).
fn cover_routes(
    legs: &[Rc<Leg>],
    active: &[usize],
    centres: &[[f64; 2]],
    start: [f64; 2],
    goal: [f64; 2],
) -> Vec<Vec<usize>> {
    // Per leg, per segment, the MDs passed there with their place on it.
    let mut passed: Vec<Vec<Vec<(f64, usize)>>> = legs.iter().map(|l| vec![Vec::new(); l.points.len() + 1]).collect();
    for &j in active {
        if legs.iter().any(|l| l.seq.contains(&(j as u16))) {
            continue;
        }
        let mut best = (f64::INFINITY, 0, 0, 0.0);
        for (u, l) in legs.iter().enumerate() {
            let mut at = start;
            for (k, &p) in l.points.iter().chain(std::iter::once(&goal)).enumerate() {
                let d = to_segment(centres[j], at, p);
                if d < best.0 {
                    let (dx, dy) = (p[0] - at[0], p[1] - at[1]);
                    let l2 = dx * dx + dy * dy;
                    let along =
                        if l2 > 0.0 { ((centres[j][0] - at[0]) * dx + (centres[j][1] - at[1]) * dy) / l2 } else { 0.0 };
                    best = (d, u, k, along);
                }
                at = p;
            }
        }
        passed[best.1][best.2].push((best.3, j));
    }
    legs.iter()
        .zip(passed)
        .map(|(l, mut segs)| {
            let mut route = Vec::new();
            for (k, seg) in segs.iter_mut().enumerate() {
                seg.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                route.extend(seg.iter().map(|&(_, j)| j));
                if let Some(&m) = l.seq.get(k) {
                    route.push(usize::from(m));
                }
            }
            route
        })
        .collect()
}

/// The order bound over the MDs with a finite radius (an MD heard
/// everywhere constrains no path), ending after `solve_limit` SOCPs.
pub fn order_bound(inst: &Instance, radius: &[f64], solve_limit: u64) -> OrderBound {
    let centres: Vec<[f64; 2]> = (0..inst.devices.len()).map(|i| crate::plan::ground(inst, i)).collect();
    let reach_m = crate::precheck::reach::budget_m(inst);
    let step_m = inst.step_m();
    // The most path the verifier's tolerances give one UAV.
    let slack_m = crate::verify::drift_slack_m(1, inst.slots, step_m);
    let tour = Tour {
        start: inst.start_m,
        goal: inst.goal_m,
        centres: &centres,
        radius,
        uavs: inst.uavs,
        reach_m,
        step_m,
        slack_m,
    };
    order_bound_on(&tour, solve_limit)
}

/// A close-enough routing instance: `uavs` vehicles from `start` to `goal`,
/// each path at most `reach_m` long, through one point of each disk.
pub struct Tour<'a> {
    pub start: [f64; 2],
    pub goal: [f64; 2],
    pub centres: &'a [[f64; 2]],
    pub radius: &'a [f64],
    pub uavs: usize,
    pub reach_m: f64,
    /// One slot's step (m): each UAV's path is worth whole steps; 0 for
    /// none (path lengths as they are).
    pub step_m: f64,
    /// Metres one UAV may gain through the verifier's tolerances: given up
    /// before rounding.
    pub slack_m: f64,
}

impl Tour<'_> {
    /// A path bound of `l` metres in whole steps (m): `step * ceil((l -
    /// slack) / step)`, the relative 2e-9 keeping a path of exactly `k`
    /// steps at `k`; `l` itself without a step, never below 0.
    pub fn steps(&self, l: f64) -> f64 {
        if self.step_m <= 0.0 || !l.is_finite() {
            return l;
        }
        let n = ((l - self.slack_m).max(0.0) / self.step_m * (1.0 - 2e-9)).ceil();
        (n * self.step_m).max(0.0)
    }
}

/// [`order_bound`] of a close-enough routing instance.
pub fn order_bound_on(t: &Tour, solve_limit: u64) -> OrderBound {
    let (start, goal, centres, radius, reach_m) = (t.start, t.goal, t.centres, t.radius, t.reach_m);
    let active: Vec<usize> = (0..centres.len()).filter(|&i| radius[i].is_finite()).collect();
    let m = t.uavs.max(1);
    let direct = dist(start, goal);
    let mut out = OrderBound {
        lower_m: m as f64 * t.steps(direct),
        status: OrderStatus::Exact,
        solves: 0,
        expanded: 0,
        deepest: 0,
        troubled: 0,
        incumbent_m: None,
        incumbent_routes: Vec::new(),
    };
    // Sequences hold MD indices as u16: beyond that, the straight line
    // (unexpanded, so the MIP runs too).
    if centres.len() > usize::from(u16::MAX) {
        out.status = OrderStatus::SolveLimit;
        return out;
    }
    if direct > reach_m * (1.0 + 1e-9) {
        out.status = OrderStatus::Infeasible;
        out.lower_m = f64::INFINITY;
        return out;
    }
    let empty = Rc::new(Leg { seq: Vec::new(), lower: direct, points: Vec::new() });
    let mut cache: HashMap<Vec<u16>, Rc<Leg>> = HashMap::new();
    let mut heap = BinaryHeap::new();
    let mut next_id = 0u64;
    heap.push(Node { lower: m as f64 * t.steps(direct), id: next_id, legs: vec![empty; m] });
    next_id += 1;
    while let Some(node) = heap.pop() {
        let worst = farthest_outside(&node.legs, &active, centres, radius, start, goal);
        let Some((j, _)) = worst else {
            out.lower_m = node.lower;
            out.status = OrderStatus::Exact;
            return out;
        };
        if out.solves >= solve_limit {
            out.lower_m = node.lower;
            out.status = OrderStatus::SolveLimit;
            return out;
        }
        out.expanded += 1;
        for u in 0..m {
            // UAVs with the same sequence are interchangeable in the
            // relaxation (one start, one goal, one speed): insert into the
            // first of them only.
            if (0..u).any(|v| node.legs[v].seq == node.legs[u].seq) {
                continue;
            }
            let parent = &node.legs[u];
            for pos in 0..=parent.seq.len() {
                let mut seq = parent.seq.clone();
                seq.insert(pos, j as u16);
                let leg = match cache.get(&seq) {
                    Some(l) => l.clone(),
                    None => {
                        let c: Vec<[f64; 2]> = seq.iter().map(|&k| centres[k as usize]).collect();
                        let r: Vec<f64> = seq.iter().map(|&k| radius[k as usize]).collect();
                        out.solves += 1;
                        let leg = match length_lower_bound(start, goal, &c, &r) {
                            // A longer sequence's paths pass the shorter's
                            // disks in order: never below the parent.
                            Ok((lower, points)) => Leg { seq: seq.clone(), lower: lower.max(parent.lower), points },
                            Err(_) => {
                                out.troubled += 1;
                                let mut points = parent.points.clone();
                                points.insert(pos, c[pos]);
                                Leg { seq: seq.clone(), lower: parent.lower, points }
                            }
                        };
                        let leg = Rc::new(leg);
                        cache.insert(seq, leg.clone());
                        leg
                    }
                };
                // A UAV's path longer than the budget allows: no schedule.
                if leg.lower > reach_m * (1.0 + 1e-9) {
                    continue;
                }
                let mut legs = node.legs.clone();
                legs[u] = leg;
                let lower: f64 = legs.iter().map(|l| t.steps(l.lower)).sum();
                if farthest_outside(&legs, &active, centres, radius, start, goal).is_none() {
                    let length: f64 = legs.iter().map(|l| t.steps(path_length(start, goal, &l.points))).sum();
                    if out.incumbent_m.is_none_or(|i| length < i) {
                        out.incumbent_m = Some(length);
                        out.incumbent_routes = cover_routes(&legs, &active, centres, start, goal);
                    }
                }
                out.deepest = out.deepest.max(legs.iter().map(|l| l.seq.len()).sum());
                heap.push(Node { lower: lower.max(node.lower), id: next_id, legs });
                next_id += 1;
            }
        }
    }
    out.status = OrderStatus::Infeasible;
    out.lower_m = f64::INFINITY;
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::pass::shortest_through;
    use proptest::prelude::*;

    /// The shortest cover by brute force: every way to give the disks to
    /// `m` UAVs, in every order, each path the SOCP's shortest for its
    /// order (the instance far inside the SOCP's box, which never binds).
    fn brute(t: &Tour) -> f64 {
        fn go(t: &Tour, left: &[usize], routes: &mut Vec<Vec<usize>>, best: &mut f64) {
            let Some((&j, rest)) = left.split_first() else {
                let mut total = 0.0;
                for r in routes.iter() {
                    let c: Vec<[f64; 2]> = r.iter().map(|&k| t.centres[k]).collect();
                    let rad: Vec<f64> = r.iter().map(|&k| t.radius[k]).collect();
                    let (_, l) = shortest_through(t.start, t.goal, &c, &rad, [1e9, 1e9]).unwrap();
                    if l > t.reach_m {
                        return;
                    }
                    total += t.steps(l);
                }
                *best = best.min(total);
                return;
            };
            for u in 0..routes.len() {
                for pos in 0..=routes[u].len() {
                    routes[u].insert(pos, j);
                    go(t, rest, routes, best);
                    routes[u].remove(pos);
                }
            }
        }
        let all: Vec<usize> = (0..t.centres.len()).collect();
        let mut best = f64::INFINITY;
        go(t, &all, &mut vec![Vec::new(); t.uavs], &mut best);
        best
    }

    /// On random instances of 2 to 5 disks and 1 or 2 UAVs the order bound
    /// is never above the brute-force shortest cover, at any solve limit;
    /// once exact it equals it (to the SOCP's accuracy).
    #[test]
    fn the_order_bound_is_below_brute_force_and_exact_when_it_says_so() {
        use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
        let config = Config { cases: 48, ..Config::default() };
        let mut runner = TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
        let disk = ((0.0f64..1000.0, 0.0f64..1000.0), 0.0f64..150.0);
        let cases = (proptest::collection::vec(disk, 2..=5), 1usize..=2, 0.0f64..1.0);
        runner
            .run(&cases, |(disks, uavs, tight)| {
                let o = 1e6;
                let centres: Vec<[f64; 2]> = disks.iter().map(|((x, y), _)| [o + *x, o + *y]).collect();
                let radius: Vec<f64> = disks.iter().map(|(_, r)| *r).collect();
                // A budget from generous down to about the brute force's
                // longest path, so that it prunes.
                let (start, goal) = ([o, o], [o + 1000.0, o + 1000.0]);
                let mut t = Tour {
                    start,
                    goal,
                    centres: &centres,
                    radius: &radius,
                    uavs,
                    reach_m: 1e9,
                    step_m: 0.0,
                    slack_m: 0.0,
                };
                let free = brute(&t);
                t.reach_m = 1500.0 + tight * 2500.0;
                let want = brute(&t);
                for limit in [0, 3, 10, 1_000_000] {
                    let b = order_bound_on(&t, limit);
                    prop_assert!(b.lower_m <= want * (1.0 + 1e-9) + 1e-9, "limit {limit}: {b:?} above {want}");
                    if b.status == OrderStatus::Exact {
                        prop_assert!(b.lower_m >= want * (1.0 - 1e-5), "exact {b:?} below brute force {want}");
                    }
                    if limit == 1_000_000 {
                        prop_assert!(b.status != OrderStatus::SolveLimit, "{b:?}");
                        prop_assert_eq!(b.status == OrderStatus::Infeasible, want.is_infinite(), "{:?} {}", b, want);
                    }
                }
                prop_assert!(free <= want);
                // In whole steps of 50 m: never above the stepped brute
                // force, and at or above the unstepped bound.
                let stepped = Tour { step_m: 50.0, slack_m: 1e-6, ..t };
                let want_steps = brute(&stepped);
                for limit in [0, 3, 1_000_000] {
                    let b = order_bound_on(&stepped, limit);
                    prop_assert!(
                        b.lower_m <= want_steps * (1.0 + 1e-9) + 1e-9,
                        "stepped, limit {limit}: {b:?} above {want_steps}"
                    );
                    if limit == 1_000_000 && b.lower_m.is_finite() {
                        prop_assert!(b.lower_m >= order_bound_on(&t, limit).lower_m - 1e-4, "{b:?}");
                    }
                }
                Ok(())
            })
            .unwrap();
    }
}
