//! Optimal pass points for a given order, by second-order cone programming
//! on Clarabel (the lower layer's own solver).
//!
//! For one UAV with its devices in a fixed order, the shortest path from
//! the start through one point of each device's aimed disk to the goal is
//!
//! ```text
//! minimise   sum_j t_j                         (j = 0..n, n + 1 legs)
//! subject to ||P_{j+1} - P_j|| <= t_j          (P_0 = start, P_{n+1} = goal)
//!            ||p_k - c_k||    <= AIM r_k       (k = 1..n)
//!            0 <= p_k <= area                  (inside the corridor)
//! ```
//!
//! a convex problem, so its optimum is the shortest such path (up to the
//! solver's tolerance). The flyer gets what it needs from the aimed disk:
//! `AIM` leaves room for the `V tau` step, so a slot lands inside the
//! collection disk; speeds stay in {0, V} and separation is the safety
//! gate's, as for every plan. Propulsion at the constant speed V costs
//! `P(V)/V` per metre, so a shorter path is less energy unless
//! interference makes a UAV wait; every method therefore flies the SOCP's
//! points only when a scratch flight says they beat its own ([`Passes`]
//! and `Score`).

pub use super::disk::through_disk;
use super::fly::fly;
use super::{AIM, dist, ground};
use crate::isac::LowerLayer;
use crate::isac::reduced::Reduced;
use crate::model::Instance;
use crate::sim::Sim;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};

/// Coordinates go to Clarabel in kilometres (better scaled than metres).
const SCALE_M: f64 = 1000.0;

/// Why a route's SOCP gave no points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PassTrouble {
    /// Clarabel stopped at its iteration limit.
    IterationLimit,
    /// Clarabel reported numerical trouble (or, impossibly for this
    /// always-feasible problem, infeasibility).
    NumericalTrouble,
}

/// The shortest path from `start` through one point of each disk
/// (`centres[k]`, `radii[k]`, in this order) to `goal`, inside the box
/// `[0, area]` where a centre lies in it: the points and the path length
/// (m). A zero radius pins the point at the centre.
pub fn shortest_through(
    start: [f64; 2],
    goal: [f64; 2],
    centres: &[[f64; 2]],
    radii: &[f64],
    area: [f64; 2],
) -> Result<(Vec<[f64; 2]>, f64), PassTrouble> {
    let n = centres.len();
    if n == 0 {
        return Ok((Vec::new(), dist(start, goal)));
    }
    let raw = socp(start, goal, centres, radii, Some(area))?;
    let inside = |c: [f64; 2]| (0.0..=area[0]).contains(&c[0]) && (0.0..=area[1]).contains(&c[1]);
    // Each point projected into its disk and the box (the interior-point
    // solution may sit a tolerance outside), and the length measured on
    // the projected points.
    let mut points: Vec<[f64; 2]> = Vec::with_capacity(n);
    for (k, &p) in raw.points.iter().enumerate() {
        let (c, r) = (centres[k], radii[k].max(0.0));
        let d = dist(p, c);
        let mut p = p;
        if d > r {
            p = if d > 0.0 { [c[0] + (p[0] - c[0]) * r / d, c[1] + (p[1] - c[1]) * r / d] } else { c };
        }
        if inside(c) {
            p = [p[0].clamp(0.0, area[0]), p[1].clamp(0.0, area[1])];
        }
        points.push(p);
    }
    let length = path_length(start, goal, &points);
    Ok((points, length))
}

/// The length of the path `start`, `points` in order, `goal`.
pub fn path_length(start: [f64; 2], goal: [f64; 2], points: &[[f64; 2]]) -> f64 {
    let mut length = 0.0;
    let mut at = start;
    for &p in points {
        length += dist(at, p);
        at = p;
    }
    length + dist(at, goal)
}

/// The SOCP's solution as Clarabel returns it: the points (m, not
/// projected: they may sit a tolerance outside their disks) and, per leg
/// `j` (from point `j` to point `j + 1`, the start and goal at the ends),
/// the vector part of its cone's dual.
pub struct RawPath {
    pub points: Vec<[f64; 2]>,
    pub leg_duals: Vec<[f64; 2]>,
}

/// A certified lower bound on the length of every path from `start`
/// through one point of each disk (in this order) to `goal`, by weak
/// duality: for any vectors `u_0..u_n` of norm at most 1 (one per leg),
/// every such path is at least
/// `u_n . goal - u_0 . start + sum_k (u_{k-1} - u_k) . c_k - r_k |u_{k-1} - u_k|`
/// (each leg is at least `u_j . (P_{j+1} - P_j)`, and the sum regrouped per
/// point is least on each disk at the value given). So the bound holds
/// whatever the solver's accuracy; the SOCP only proposes the `u`: its
/// legs' duals (either sign) and the directions of its own legs, the best
/// of the three, and never below the straight line (all `u` the start-goal
/// direction). Returns the bound (m) and the SOCP's points.
pub fn length_lower_bound(
    start: [f64; 2],
    goal: [f64; 2],
    centres: &[[f64; 2]],
    radii: &[f64],
) -> Result<(f64, Vec<[f64; 2]>), PassTrouble> {
    let direct = dist(start, goal);
    if centres.is_empty() {
        return Ok((direct, Vec::new()));
    }
    let raw = socp(start, goal, centres, radii, None)?;
    let unit = |v: [f64; 2]| {
        let l = libm::hypot(v[0], v[1]);
        if l > 1.0 { [v[0] / l, v[1] / l] } else { v }
    };
    let neg: Vec<[f64; 2]> = raw.leg_duals.iter().map(|&z| unit([-z[0], -z[1]])).collect();
    let pos: Vec<[f64; 2]> = raw.leg_duals.iter().map(|&z| unit(z)).collect();
    let mut at = start;
    let mut dirs = Vec::with_capacity(centres.len() + 1);
    for &p in raw.points.iter().chain(std::iter::once(&goal)) {
        let l = dist(at, p);
        dirs.push(if l > 0.0 { [(p[0] - at[0]) / l, (p[1] - at[1]) / l] } else { [0.0, 0.0] });
        at = p;
    }
    let best = [&neg, &pos, &dirs].iter().map(|u| dual_length(start, goal, centres, radii, u)).fold(direct, f64::max);
    Ok((best, raw.points))
}

/// The weak-duality bound of [`length_lower_bound`] for the leg vectors
/// `u` (one per leg, each of norm at most 1).
pub fn dual_length(start: [f64; 2], goal: [f64; 2], centres: &[[f64; 2]], radii: &[f64], u: &[[f64; 2]]) -> f64 {
    let n = centres.len();
    debug_assert_eq!(u.len(), n + 1);
    let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
    let mut v = dot(u[n], goal) - dot(u[0], start);
    for k in 0..n {
        let w = [u[k][0] - u[k + 1][0], u[k][1] - u[k + 1][1]];
        v += dot(w, centres[k]) - radii[k].max(0.0) * libm::hypot(w[0], w[1]);
    }
    v
}

/// The SOCP on Clarabel, inside the box `area` where given (and where a
/// centre lies in it).
fn socp(
    start: [f64; 2],
    goal: [f64; 2],
    centres: &[[f64; 2]],
    radii: &[f64],
    area: Option<[f64; 2]>,
) -> Result<RawPath, PassTrouble> {
    let n = centres.len();
    let s = SCALE_M;
    let np = 2 * n;
    let vars = np + n + 1;
    let (mut ri, mut ci, mut vi): (Vec<usize>, Vec<usize>, Vec<f64>) = (Vec::new(), Vec::new(), Vec::new());
    let mut b: Vec<f64> = Vec::new();
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    let mut row = 0usize;
    let inside =
        |c: [f64; 2]| area.is_some_and(|area| (0.0..=area[0]).contains(&c[0]) && (0.0..=area[1]).contains(&c[1]));
    // The box, where the centre is inside it (a device outside the area
    // keeps its point free rather than making the problem infeasible).
    let boxed: Vec<usize> = (0..n).filter(|&k| radii[k] > 0.0 && inside(centres[k])).collect();
    if let (false, Some(area)) = (boxed.is_empty(), area) {
        for &k in &boxed {
            for d in 0..2 {
                // p >= 0: s = p.
                ri.push(row);
                ci.push(2 * k + d);
                vi.push(-1.0);
                b.push(0.0);
                row += 1;
                // p <= area: s = area - p.
                ri.push(row);
                ci.push(2 * k + d);
                vi.push(1.0);
                b.push(area[d] / s);
                row += 1;
            }
        }
        cones.push(NonnegativeConeT(4 * boxed.len()));
    }
    // Pinned points: p = c.
    let pinned: Vec<usize> = (0..n).filter(|&k| radii[k] <= 0.0).collect();
    if !pinned.is_empty() {
        for &k in &pinned {
            for d in 0..2 {
                ri.push(row);
                ci.push(2 * k + d);
                vi.push(1.0);
                b.push(centres[k][d] / s);
                row += 1;
            }
        }
        cones.push(ZeroConeT(2 * pinned.len()));
    }
    // Legs: (t_j, P_{j+1} - P_j) in the second-order cone.
    for j in 0..=n {
        ri.push(row);
        ci.push(np + j);
        vi.push(-1.0);
        b.push(0.0);
        row += 1;
        for d in 0..2 {
            let mut rhs = 0.0;
            // + P_{j+1}
            if j < n {
                ri.push(row);
                ci.push(2 * j + d);
                vi.push(-1.0);
            } else {
                rhs += goal[d] / s;
            }
            // - P_j
            if j > 0 {
                ri.push(row);
                ci.push(2 * (j - 1) + d);
                vi.push(1.0);
            } else {
                rhs -= start[d] / s;
            }
            b.push(rhs);
            row += 1;
        }
        cones.push(SecondOrderConeT(3));
    }
    // Disks: (r_k, p_k - c_k) in the second-order cone.
    for k in (0..n).filter(|&k| radii[k] > 0.0) {
        b.push(radii[k] / s);
        row += 1;
        for d in 0..2 {
            ri.push(row);
            ci.push(2 * k + d);
            vi.push(-1.0);
            b.push(-centres[k][d] / s);
            row += 1;
        }
        cones.push(SecondOrderConeT(3));
    }
    let a = CscMatrix::new_from_triplets(row, vars, ri, ci, vi);
    let p = CscMatrix::zeros((vars, vars));
    let mut q = vec![0.0; vars];
    q[np..].iter_mut().for_each(|v| *v = 1.0);
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .max_threads(1)
        .presolve_enable(false)
        .build()
        .map_err(|_| PassTrouble::NumericalTrouble)?;
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).map_err(|_| PassTrouble::NumericalTrouble)?;
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        SolverStatus::MaxIterations | SolverStatus::MaxTime => return Err(PassTrouble::IterationLimit),
        _ => return Err(PassTrouble::NumericalTrouble),
    }
    // Back to metres; the legs' cones are the first after the box and the
    // pins (their dual vectors are unit-free).
    let points: Vec<[f64; 2]> = (0..n).map(|k| [sol.x[2 * k] * s, sol.x[2 * k + 1] * s]).collect();
    if points.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(PassTrouble::NumericalTrouble);
    }
    let first_leg = 4 * boxed.len() + 2 * pinned.len();
    let leg_duals = (0..=n).map(|j| [sol.z[first_leg + 3 * j + 1], sol.z[first_leg + 3 * j + 2]]).collect();
    Ok(RawPath { points, leg_duals })
}

/// The SOCP's pass points of a plan: per device (by id) where its UAV
/// passes (a device in no route: its centre), the plan's total path
/// length, and how many routes the solver could not do (those keep their
/// devices' centres).
#[derive(Clone, Debug, PartialEq)]
pub struct Passes {
    pub points: Vec<[f64; 2]>,
    pub length_m: f64,
    pub failed: Vec<(usize, PassTrouble)>,
}

/// The shares of the collection radius the SOCP's disks are drawn with,
/// each tried by the methods (`passes best` and `socp`): 0.9 first, then
/// the planners' [`AIM`]. The flyer collects a device in the first slot
/// inside its full disk and then already heads on, so a path tangent to
/// 0.9 r still has a chord of 0.87 r inside the disk, a slot for any
/// r >= 23 m at 20 m/s; on table3 (layout seeds 7, 11 and 13,
/// Greedy-offline's order, M = 1..5) 0.9 flew less energy than 0.8 in 12
/// of 15 instances, and on seed 7 0.7 and 0.95 flew more than both.
pub const SHARES: [f64; 2] = [0.9, AIM];

/// The shortest pass points of `routes` (per UAV, the devices in order)
/// inside the disks `share * radius`.
pub fn optimal(inst: &Instance, routes: &[Vec<usize>], radius: &[f64], share: f64) -> Passes {
    let mut points: Vec<[f64; 2]> = (0..inst.devices.len()).map(|i| ground(inst, i)).collect();
    let mut length_m = 0.0;
    let mut failed = Vec::new();
    for (u, route) in routes.iter().enumerate() {
        let centres: Vec<[f64; 2]> = route.iter().map(|&i| ground(inst, i)).collect();
        let radii: Vec<f64> = route.iter().map(|&i| share * radius[i]).collect();
        match shortest_through(inst.start_m, inst.goal_m, &centres, &radii, inst.area_m) {
            Ok((ps, l)) => {
                for (&i, p) in route.iter().zip(ps) {
                    points[i] = p;
                }
                length_m += l;
            }
            Err(t) => {
                failed.push((u, t));
                let mut at = inst.start_m;
                for c in &centres {
                    length_m += dist(at, *c);
                    at = *c;
                }
                length_m += dist(at, inst.goal_m);
            }
        }
    }
    length_m += inst.uavs.saturating_sub(routes.len()) as f64 * dist(inst.start_m, inst.goal_m);
    Passes { points, length_m, failed }
}

/// How the offline methods pass their devices (option `passes`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PassMode {
    /// The method's own passing and the SOCP's points, each flown once in
    /// a scratch simulation; the better one is flown.
    Best,
    /// The SOCP's points.
    Socp,
    /// The method's own passing only (Greedy-offline's aim at the way
    /// onward, the searches' angles, the MILP's candidates).
    Own,
}

impl PassMode {
    /// The option's value (`best`, `socp`, `own`).
    pub fn from_sym(s: &str) -> PassMode {
        match s {
            "socp" => PassMode::Socp,
            "own" => PassMode::Own,
            _ => PassMode::Best,
        }
    }
}

/// How a scratch flight went, as the planners rank candidate flights:
/// fewer devices missed and UAVs not landed, then fewer infeasible
/// link-slots, then less energy (ties: the earlier candidate).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Score {
    pub missed: usize,
    pub broken: usize,
    pub energy_j: f64,
}

impl Score {
    pub fn of(sim: &Sim) -> Score {
        let missed = sim.collected.iter().filter(|c| !**c).count() + sim.arrival.iter().filter(|a| a.is_none()).count();
        let broken = sim.link_history.iter().flatten().filter(|l| !l.outcome.feasible).count();
        Score { missed, broken, energy_j: sim.energy_j.iter().sum() }
    }

    /// Strictly better than `other`.
    pub fn beats(&self, other: &Score) -> bool {
        (self.missed, self.broken) < (other.missed, other.broken)
            || ((self.missed, self.broken) == (other.missed, other.broken) && self.energy_j < other.energy_j)
    }
}

/// A simulation for a scratch flight: nothing recorded, and the links
/// evaluated only when `links`.
pub fn scratch(inst: &Instance, links: bool) -> Sim<'_> {
    let mut s = Sim::new(inst);
    s.record = links;
    s.evaluate_links = links;
    s
}

/// A disconnected plan flown in a scratch simulation (no links).
pub fn free_score(inst: &Instance, routes: &[Vec<usize>], radius: &[f64], pass: Option<&[[f64; 2]]>) -> Score {
    let mut s = scratch(inst, false);
    fly(&mut s, &mut Reduced::default(), routes, radius, pass);
    Score::of(&s)
}

/// A plan to fly: its name, per UAV the devices in order, and its pass
/// points (`None`: the flyer's own aim).
#[derive(Clone, Debug)]
pub struct Candidate {
    pub name: String,
    pub routes: Vec<Vec<usize>>,
    pub pass: Option<Vec<[f64; 2]>>,
}

/// The candidates of one plan under `mode`: its own passing (`own`; not
/// with `Socp`), then the SOCP's pass points for its order at each of
/// [`SHARES`] (not with `Own`).
pub fn candidates(
    inst: &Instance,
    radius: &[f64],
    name: &str,
    routes: &[Vec<usize>],
    own: Option<Vec<[f64; 2]>>,
    mode: PassMode,
) -> Vec<Candidate> {
    let mut out = Vec::new();
    if mode != PassMode::Socp {
        out.push(Candidate { name: format!("{name} with its own pass points"), routes: routes.to_vec(), pass: own });
    }
    if mode != PassMode::Own {
        for share in SHARES {
            let p = optimal(inst, routes, radius, share);
            let trouble =
                if p.failed.is_empty() { String::new() } else { format!(", {} route(s) unsolved", p.failed.len()) };
            out.push(Candidate {
                name: format!("{name} with the SOCP's at {share} r ({:.0} m of path{trouble})", p.length_m),
                routes: routes.to_vec(),
                pass: Some(p.points),
            });
        }
    }
    out
}

/// Flies each disconnected candidate once in a scratch simulation: the
/// index of the best by [`Score`] (ties: the earlier) and a note naming
/// what each flew and which is flown.
pub fn pick_free(inst: &Instance, radius: &[f64], cands: &[Candidate]) -> (usize, String) {
    let scores: Vec<Score> = cands.iter().map(|c| free_score(inst, &c.routes, radius, c.pass.as_deref())).collect();
    let mut best = 0;
    for k in 1..scores.len() {
        if scores[k].beats(&scores[best]) {
            best = k;
        }
    }
    let listed: Vec<String> = cands
        .iter()
        .zip(&scores)
        .map(|(c, s)| format!("{} {:.1} J ({} missed)", c.name, s.energy_j, s.missed))
        .collect();
    (best, format!("scratch flights: {}; flew {}", listed.join(", "), cands.get(best).map_or("nothing", |c| &c.name)))
}

/// Flies a disconnected method's `routes` in `sim` with its own passing
/// (`own`: its pass points, `None` for Greedy-offline's aim) or the SOCP's,
/// as `mode` says, the best of the [`candidates`] by a scratch flight
/// ([`pick_free`]); the note says what each flew.
pub fn fly_free(
    sim: &mut Sim,
    lower: &mut dyn LowerLayer,
    routes: &[Vec<usize>],
    radius: &[f64],
    own: Option<&[[f64; 2]]>,
    mode: PassMode,
) -> String {
    if mode == PassMode::Own {
        fly(sim, lower, routes, radius, own);
        return "pass points: the method's own (passes own)".into();
    }
    let cands = candidates(sim.inst, radius, "the plan", routes, own.map(<[_]>::to_vec), mode);
    let (best, note) = pick_free(sim.inst, radius, &cands);
    fly(sim, lower, routes, radius, cands[best].pass.as_deref());
    note
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_disk_on_the_way_costs_nothing_and_one_beside_it_its_distance() {
        // A disk the straight line crosses: the straight line.
        let (p, l) = shortest_through([0.0, 0.0], [1000.0, 0.0], &[[500.0, 30.0]], &[50.0], [2000.0, 2000.0]).unwrap();
        assert!((l - 1000.0).abs() < 1e-3, "{l}");
        assert!(dist(p[0], [500.0, 30.0]) <= 50.0 + 1e-9);
        // A disk 300 m off the line, radius 100: the path touches it at
        // (500, 200), so l = 2 * hypot(500, 200).
        let (p, l) =
            shortest_through([0.0, 0.0], [1000.0, 0.0], &[[500.0, 300.0]], &[100.0], [2000.0, 2000.0]).unwrap();
        let want = 2.0 * libm::hypot(500.0, 200.0);
        assert!((l - want).abs() < 1e-2, "{l} against {want}");
        assert!(dist(p[0], [500.0, 200.0]) < 0.5, "{p:?}");
        // A zero radius pins the point.
        let (p, _) = shortest_through([0.0, 0.0], [1000.0, 0.0], &[[500.0, 300.0]], &[0.0], [2000.0, 2000.0]).unwrap();
        assert!(dist(p[0], [500.0, 300.0]) < 1e-9);
    }

    /// The duality bound is below the SOCP's own path (projected into its
    /// disks, so a real path) and within 1e-5 of it: the bound is
    /// valid whatever the solver's accuracy, and tight when it converged.
    #[test]
    fn the_length_bound_is_below_the_socp_path_and_tight() {
        use proptest::prelude::*;
        let mut runner = proptest::test_runner::TestRunner::deterministic();
        let disk = ((-500.0f64..1500.0, -500.0f64..1500.0), 0.0f64..300.0);
        runner
            .run(&proptest::collection::vec(disk, 1..8), |disks| {
                // Far inside the box, which the bound does not have.
                let o = 1e6;
                let c: Vec<[f64; 2]> = disks.iter().map(|((x, y), _)| [o + *x, o + *y]).collect();
                let r: Vec<f64> = disks.iter().map(|(_, r)| *r).collect();
                let (s, g) = ([o, o], [o + 1000.0, o + 1000.0]);
                let (_, path) = shortest_through(s, g, &c, &r, [1e9, 1e9]).unwrap();
                let (lower, _) = length_lower_bound(s, g, &c, &r).unwrap();
                prop_assert!(lower <= path * (1.0 + 1e-12), "bound {lower} above a path of {path}");
                prop_assert!(lower >= path * (1.0 - 1e-5), "bound {lower} loose against {path}");
                prop_assert!(lower >= dist(s, g) - 1e-9);
                Ok(())
            })
            .unwrap();
    }

    /// Against brute force: for two disks, every pair of points on a fine
    /// grid of their boundaries and interiors gives a path no shorter than
    /// the SOCP's.
    #[test]
    fn no_sampled_pass_points_beat_the_socp() {
        use proptest::prelude::*;
        let mut runner = proptest::test_runner::TestRunner::deterministic();
        let coord = 0.0f64..1000.0;
        let cases = ((coord.clone(), coord.clone()), (coord.clone(), coord), 0.0f64..200.0, 0.0f64..200.0);
        runner
            .run(&cases, |((ax, ay), (bx, by), ra, rb)| {
                let (s, g) = ([0.0, 0.0], [1000.0, 1000.0]);
                let (c, r) = ([[ax, ay], [bx, by]], [ra, rb]);
                let (p, l) = shortest_through(s, g, &c, &r, [1000.0, 1000.0]).unwrap();
                for k in 0..2 {
                    prop_assert!(dist(p[k], c[k]) <= r[k] + 1e-9);
                }
                let at = |k: usize, i: usize, j: usize| {
                    let (rr, th) = (r[k] * i as f64 / 4.0, std::f64::consts::TAU * j as f64 / 48.0);
                    let q = [c[k][0] + rr * libm::cos(th), c[k][1] + rr * libm::sin(th)];
                    [q[0].clamp(0.0, 1000.0), q[1].clamp(0.0, 1000.0)]
                };
                for (i, j) in (0..=4).flat_map(|i| (0..48).map(move |j| (i, j))) {
                    for (i2, j2) in (0..=4).flat_map(|i| (0..48).map(move |j| (i, j))) {
                        let (x, y) = (at(0, i, j), at(1, i2, j2));
                        let brute = dist(s, x) + dist(x, y) + dist(y, g);
                        prop_assert!(l <= brute + 1e-3 * (1.0 + l), "socp {l} m, sampled {brute} m");
                    }
                }
                Ok(())
            })
            .unwrap();
    }
}
