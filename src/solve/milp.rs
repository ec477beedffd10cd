//! The MILP upper layer (feature `milp`): multi-vehicle close-enough
//! routing over the MDs' collection disks, built with good_lp and solved by
//! HiGHS. One formulation ([`Routing`], [`solve`]) serves two models:
//!
//! - the **bound model** ([`bound`]): one node per MD, arc costs the least
//!   distance between two disks (centre distance minus both radii, at
//!   least 0). Every P1-feasible schedule flies at least this far, so the
//!   MIP's dual bound times `P(V)/V` is a lower bound on the propulsion
//!   energy of every feasible schedule (docs/milp.md proves it);
//! - the **route model** ([`Milp`]): `candidates` pass points per MD
//!   inside its disk, arcs to the `neighbours` nearest candidates, flown
//!   through the shared plan flyer (`milp`, disconnected) or with the
//!   links kept by chain-offline's leash (`milp-connected`).
//!
//! Subtours are eliminated by a single-commodity flow (the start sends one
//! unit per MD, each visited node keeps one), which needs O(arcs)
//! constraints and gives a tighter LP relaxation than MTZ's big-M
//! ordering; per-UAV time is bounded by arrival-time variables along the
//! arcs (big-M, bounded by the budget), each UAV's path from the start to
//! the goal within the budget.

use super::registry::Options;
use super::{AIM, Method, MethodReport, NamedBound, RunStatus, collection_radius, dist, ground};
use crate::isac::LowerLayer;
use crate::model::Instance;
use crate::sim::Sim;
use good_lp::{Expression, ProblemVariables, SolverModel, Variable, constraint, variable};

/// HiGHS's settings for one solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MipSettings {
    pub time_limit_s: f64,
    pub gap: f64,
    pub threads: u32,
}

/// A close-enough routing instance: `m` vehicles from the start to the
/// goal, nodes grouped per MD (exactly one node of each group is visited).
#[derive(Clone, Debug)]
pub struct Routing {
    pub vehicles: usize,
    /// Per MD, its nodes.
    pub groups: Vec<Vec<usize>>,
    /// Node-to-node arcs kept, with their length (m).
    pub arcs: Vec<(usize, usize, f64)>,
    /// Per node, the length from the start and to the goal (m).
    pub from_start: Vec<f64>,
    pub to_goal: Vec<f64>,
    /// The start-goal length (m).
    pub direct: f64,
    /// Speed (m/s) and time budget (s): each vehicle's path length / speed
    /// must fit the budget.
    pub speed_m_s: f64,
    pub budget_s: f64,
}

/// How a MIP solve ended.
#[derive(Clone, Debug, PartialEq)]
pub enum MipStatus {
    /// Optimal within the relative gap.
    Optimal,
    /// The time limit ended it; the incumbent and the bound are valid.
    TimeLimit,
    /// No cover fits the budget.
    Infeasible,
    /// HiGHS failed, or found no incumbent in time.
    Failed(String),
}

impl MipStatus {
    pub fn name(&self) -> String {
        match self {
            MipStatus::Optimal => "optimal".into(),
            MipStatus::TimeLimit => "time limit".into(),
            MipStatus::Infeasible => "infeasible".into(),
            MipStatus::Failed(w) => format!("failed ({w})"),
        }
    }
}

/// A solved routing instance.
#[derive(Clone, Debug, PartialEq)]
pub struct Solved {
    pub status: MipStatus,
    /// The incumbent's total length (m), if any.
    pub objective_m: Option<f64>,
    /// HiGHS's dual bound on the total length (m): no cover is shorter.
    pub bound_m: f64,
    pub gap: f64,
    /// Per vehicle, its nodes in order (vehicles that fly straight: empty).
    pub routes: Vec<Vec<usize>>,
    pub columns: usize,
    pub rows: usize,
}

/// Solves a routing instance.
pub fn solve(r: &Routing, s: &MipSettings) -> Solved {
    let nodes = r.from_start.len();
    // Every vehicle flies at least start -> goal: the tightest constraint.
    if r.direct / r.speed_m_s > r.budget_s * (1.0 + 1e-12) {
        return Solved {
            status: MipStatus::Infeasible,
            objective_m: None,
            bound_m: f64::INFINITY,
            gap: f64::INFINITY,
            routes: Vec::new(),
            columns: 0,
            rows: 0,
        };
    }
    let n_md = r.groups.len();
    let m = r.vehicles as f64;
    let mut vars = ProblemVariables::new();
    // Columns are HiGHS columns in creation order; `col` keeps the count.
    let mut col = 0usize;
    let mut add = |vars: &mut ProblemVariables, v: good_lp::VariableDefinition| {
        col += 1;
        vars.add(v)
    };
    let x: Vec<Variable> = r.arcs.iter().map(|_| add(&mut vars, variable().binary())).collect();
    let xs: Vec<Variable> = (0..nodes).map(|_| add(&mut vars, variable().binary())).collect();
    let xg: Vec<Variable> = (0..nodes).map(|_| add(&mut vars, variable().binary())).collect();
    let y = add(&mut vars, variable().integer().min(0.0).max(m));
    let z: Vec<Variable> = (0..nodes).map(|_| add(&mut vars, variable().binary())).collect();
    let cap = n_md as f64;
    let f: Vec<Variable> = r.arcs.iter().map(|_| add(&mut vars, variable().min(0.0).max(cap))).collect();
    let fs: Vec<Variable> = (0..nodes).map(|_| add(&mut vars, variable().min(0.0).max(cap))).collect();
    let budget = r.budget_s.max(0.0);
    let t: Vec<Variable> = (0..nodes).map(|_| add(&mut vars, variable().min(0.0).max(budget))).collect();
    let columns = col;
    let mut objective: Expression = r.direct * y;
    for (k, a) in r.arcs.iter().enumerate() {
        objective += a.2 * x[k];
    }
    for c in 0..nodes {
        objective += r.from_start[c] * xs[c] + r.to_goal[c] * xg[c];
    }
    let mut p = vars.minimise(objective.clone()).using(good_lp::highs);
    let mut rows = 0usize;
    let mut with = |p: &mut good_lp::solvers::highs::HighsProblem, c: good_lp::Constraint| {
        rows += 1;
        p.add_constraint(c);
    };
    // Degree: in = out = visited, one node per MD, M vehicles.
    let mut ins: Vec<Expression> = (0..nodes).map(|c| Expression::from(xs[c])).collect();
    let mut outs: Vec<Expression> = (0..nodes).map(|c| Expression::from(xg[c])).collect();
    let mut fin: Vec<Expression> = (0..nodes).map(|c| Expression::from(fs[c])).collect();
    let mut fout: Vec<Expression> = (0..nodes).map(|_| Expression::from(0.0)).collect();
    for (k, &(a, b, _)) in r.arcs.iter().enumerate() {
        outs[a] += x[k];
        ins[b] += x[k];
        fout[a] += f[k];
        fin[b] += f[k];
    }
    for c in 0..nodes {
        with(&mut p, constraint!(ins[c].clone() == z[c]));
        with(&mut p, constraint!(outs[c].clone() == z[c]));
        // Flow: each visited node keeps one unit.
        with(&mut p, constraint!(fin[c].clone() - fout[c].clone() == z[c]));
        with(&mut p, constraint!(fs[c] <= cap * xs[c]));
        // Time: from the start, and to the goal within the budget.
        with(&mut p, constraint!(t[c] >= (r.from_start[c] / r.speed_m_s) * xs[c]));
        let tg = r.to_goal[c] / r.speed_m_s;
        with(&mut p, constraint!(t[c] + tg * xg[c] <= budget));
    }
    for g in &r.groups {
        let sum: Expression = g.iter().map(|&c| z[c]).sum();
        with(&mut p, constraint!(sum == 1.0));
    }
    let starts: Expression = xs.iter().copied().sum::<Expression>() + y;
    let goals: Expression = xg.iter().copied().sum::<Expression>() + y;
    with(&mut p, constraint!(starts == m));
    with(&mut p, constraint!(goals == m));
    let sent: Expression = fs.iter().copied().sum();
    with(&mut p, constraint!(sent == cap));
    for (k, &(a, b, len)) in r.arcs.iter().enumerate() {
        with(&mut p, constraint!(f[k] <= cap * x[k]));
        let tt = len / r.speed_m_s;
        // t_b >= t_a + tt when the arc is used (big-M: budget + tt).
        with(&mut p, constraint!(t[b] - t[a] - (budget + tt) * x[k] >= -budget));
    }
    // Solve through HiGHS directly, to read its dual bound.
    let mut model = p.into_inner();
    model.make_quiet();
    model.set_option("time_limit", s.time_limit_s.max(0.0));
    model.set_option("mip_rel_gap", s.gap.max(0.0));
    model.set_option("threads", s.threads.max(1) as i32);
    // One thread and a fixed seed: the same model gives the same answer.
    model.set_option("random_seed", 0);
    let solved = match model.try_solve() {
        Ok(x) => x,
        Err(e) => return failed(format!("{e:?}"), columns, rows),
    };
    use highs::{HighsModelStatus as H, HighsSolutionStatus};
    let status = match solved.status() {
        H::Optimal => MipStatus::Optimal,
        H::ReachedTimeLimit | H::ReachedIterationLimit | H::ReachedSolutionLimit | H::ReachedInterrupt => {
            MipStatus::TimeLimit
        }
        H::Infeasible | H::UnboundedOrInfeasible => MipStatus::Infeasible,
        other => MipStatus::Failed(format!("{other:?}")),
    };
    let bound_m = solved.double_info_value(c"mip_dual_bound").unwrap_or(f64::NEG_INFINITY);
    let has = solved.primal_solution_status() == HighsSolutionStatus::Feasible;
    if !has {
        let status = if status == MipStatus::Infeasible { status } else { MipStatus::Failed("no incumbent".into()) };
        return Solved { status, objective_m: None, bound_m, gap: f64::INFINITY, routes: Vec::new(), columns, rows };
    }
    let sol = solved.get_solution();
    let v = sol.columns();
    let on = |var: usize| v.get(var).is_some_and(|&x| x > 0.5);
    // Column indices follow creation order: x, xs, xg, y, ...
    let (x0, xs0, xg0) = (0, r.arcs.len(), r.arcs.len() + nodes);
    let mut next = vec![None; nodes];
    for (k, &(a, b, _)) in r.arcs.iter().enumerate() {
        if on(x0 + k) {
            next[a] = Some(b);
        }
    }
    let mut routes = Vec::new();
    for c in 0..nodes {
        if on(xs0 + c) {
            let mut route = vec![c];
            let mut cur = c;
            while !on(xg0 + cur) {
                match next[cur] {
                    Some(n) if route.len() <= nodes => {
                        route.push(n);
                        cur = n;
                    }
                    _ => break,
                }
            }
            routes.push(route);
        }
    }
    while routes.len() < r.vehicles {
        routes.push(Vec::new());
    }
    let objective_m = solved.objective_value();
    let gap = if objective_m.abs() > 0.0 { ((objective_m - bound_m) / objective_m.abs()).max(0.0) } else { 0.0 };
    Solved { status, objective_m: Some(objective_m), bound_m, gap, routes, columns, rows }
}

fn failed(why: String, columns: usize, rows: usize) -> Solved {
    Solved {
        status: MipStatus::Failed(why),
        objective_m: None,
        bound_m: f64::NEG_INFINITY,
        gap: f64::INFINITY,
        routes: Vec::new(),
        columns,
        rows,
    }
}

/// The least distance between a point of disk `(a, ra)` and one of `(b, rb)`.
pub fn clearance(a: [f64; 2], ra: f64, b: [f64; 2], rb: f64) -> f64 {
    (dist(a, b) - ra - rb).max(0.0)
}

/// Each MD's collection disk radius (interference-free, at flight altitude)
/// with a relative safety of 1e-9 so that the disk contains the region.
pub fn radii(inst: &Instance) -> Vec<f64> {
    (0..inst.devices.len()).map(|i| collection_radius(inst, i, 1.0) * (1.0 + 1e-9)).collect()
}

/// The bound model of an instance (one node per MD, clearance costs).
pub fn bound_model(inst: &Instance, radius: &[f64]) -> Routing {
    let all: Vec<usize> = (0..inst.devices.len()).collect();
    bound_model_on(inst, radius, &all)
}

/// The bound model over a subset of the MDs (docs/milp.md: any subset
/// gives a valid bound, since a feasible schedule visits the subset too and
/// its path between two of them is at least their clearance).
pub fn bound_model_on(inst: &Instance, radius: &[f64], subset: &[usize]) -> Routing {
    let c: Vec<[f64; 2]> = subset.iter().map(|&i| ground(inst, i)).collect();
    let r: Vec<f64> = subset.iter().map(|&i| radius[i]).collect();
    let n = subset.len();
    let mut arcs = Vec::with_capacity(n * n.saturating_sub(1));
    for a in 0..n {
        for b in 0..n {
            if a != b {
                arcs.push((a, b, clearance(c[a], r[a], c[b], r[b])));
            }
        }
    }
    Routing {
        vehicles: inst.uavs,
        groups: (0..n).map(|i| vec![i]).collect(),
        arcs,
        from_start: (0..n).map(|i| clearance(inst.start_m, 0.0, c[i], r[i])).collect(),
        to_goal: (0..n).map(|i| clearance(c[i], r[i], inst.goal_m, 0.0)).collect(),
        direct: dist(inst.start_m, inst.goal_m),
        speed_m_s: inst.speed_m_s,
        budget_s: inst.mission_budget_s.min(inst.slots as f64 * inst.slot_s),
    }
}

/// MDs whose disks are pairwise at least `gap` apart (clearance), picked
/// farthest first: the MD that forces the longest detour from the start to
/// the goal, then each time the MD farthest (by least clearance) from those
/// picked, while it is at least `gap` from all of them. Ties go to the
/// lower index, so the subset is deterministic.
pub fn separated_subset(inst: &Instance, radius: &[f64], gap: f64) -> Vec<usize> {
    let n = inst.devices.len();
    let c: Vec<[f64; 2]> = (0..n).map(|i| ground(inst, i)).collect();
    let detour =
        |i: usize| clearance(inst.start_m, 0.0, c[i], radius[i]) + clearance(c[i], radius[i], inst.goal_m, 0.0);
    let Some(first) = (0..n).max_by(|&a, &b| detour(a).total_cmp(&detour(b)).then(b.cmp(&a))) else {
        return Vec::new();
    };
    let mut picked = vec![first];
    let mut near: Vec<f64> = (0..n).map(|i| clearance(c[i], radius[i], c[first], radius[first])).collect();
    loop {
        let best = (0..n).filter(|i| !picked.contains(i)).max_by(|&a, &b| near[a].total_cmp(&near[b]).then(b.cmp(&a)));
        match best {
            Some(k) if near[k] >= gap && near[k] > 0.0 => {
                picked.push(k);
                for i in 0..n {
                    near[i] = near[i].min(clearance(c[i], radius[i], c[k], radius[k]));
                }
            }
            _ => break,
        }
    }
    picked.sort_unstable();
    picked
}

/// The separations (in mean disk radii) of the subsets the bound tries;
/// the bound is the largest of their dual bounds. The first (any positive
/// clearance) is the full set when no two disks overlap.
pub const BOUND_SEPARATIONS: [f64; 8] = [0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0];

/// The lower bound on the propulsion energy of every P1-feasible schedule
/// of `inst` (J), with the MIP's status and gap.
#[derive(Clone, Debug, PartialEq)]
pub struct Bound {
    pub lower_bound_j: f64,
    pub status: MipStatus,
    /// The bound model's best cover (J), if found; the bound is below it.
    pub incumbent_j: Option<f64>,
    pub gap: f64,
    pub columns: usize,
    pub rows: usize,
    /// How many MDs the model that gave the bound holds (all, or a
    /// separated subset).
    pub devices: usize,
    /// Every model tried: (MDs, its bound in J, its status).
    pub tries: Vec<(usize, f64, MipStatus)>,
}

/// Energy per metre at the fleet speed: `P(V) / V`.
pub fn joules_per_metre(inst: &Instance) -> f64 {
    inst.propulsion.power(inst.speed_m_s) / inst.speed_m_s
}

/// The proven lower bound of an instance (docs/milp.md): the bound model
/// over every MD and over separated subsets of them, the largest dual
/// bound, and never below the straight-line bound.
pub fn bound(inst: &Instance, s: &MipSettings) -> Bound {
    let radius = radii(inst);
    let n = inst.devices.len();
    let mean_r = if n == 0 { 0.0 } else { radius.iter().sum::<f64>() / n as f64 };
    // Two overlapping disks cost nothing to hop between, so the full set is
    // weak (and slow) where disks overlap: the subsets keep the MDs whose
    // disks are apart (docs/milp.md, "Separated subsets").
    let mut subsets: Vec<Vec<usize>> = Vec::new();
    for g in BOUND_SEPARATIONS {
        let sub = separated_subset(inst, &radius, g * mean_r);
        if !sub.is_empty() && !subsets.contains(&sub) {
            subsets.push(sub);
        }
    }
    let k = joules_per_metre(inst);
    let floor = inst.uavs as f64 * dist(inst.start_m, inst.goal_m);
    let mut best: Option<Bound> = None;
    let mut tries = Vec::new();
    for sub in &subsets {
        let r = bound_model_on(inst, &radius, sub);
        let out = solve(&r, s);
        // Every UAV flies at least start -> goal: the bound is never below it.
        let lower = match out.status {
            MipStatus::Infeasible => f64::INFINITY,
            _ => out.bound_m.max(floor),
        };
        let b = Bound {
            lower_bound_j: k * lower,
            status: out.status,
            incumbent_j: out.objective_m.map(|o| k * o),
            gap: out.gap,
            columns: out.columns,
            rows: out.rows,
            devices: sub.len(),
            tries: Vec::new(),
        };
        tries.push((sub.len(), b.lower_bound_j, b.status.clone()));
        if best.as_ref().is_none_or(|x| b.lower_bound_j > x.lower_bound_j) {
            best = Some(b);
        }
        if best.as_ref().is_some_and(|x| x.lower_bound_j.is_infinite()) {
            break;
        }
    }
    let mut b = best.unwrap_or(Bound {
        lower_bound_j: k * floor,
        status: MipStatus::Optimal,
        incumbent_j: None,
        gap: 0.0,
        columns: 0,
        rows: 0,
        devices: 0,
        tries: Vec::new(),
    });
    b.tries = tries;
    b
}

/// The route model's candidates: per MD `k` pass points inside its aimed
/// disk (the one nearest the straight start-goal line, then towards its
/// nearest neighbours), and arcs to the `neighbours` nearest candidates.
pub fn route_model(
    inst: &Instance,
    radius: &[f64],
    k: usize,
    neighbours: usize,
) -> (Routing, Vec<[f64; 2]>, Vec<usize>) {
    let n = inst.devices.len();
    let c: Vec<[f64; 2]> = (0..n).map(|i| ground(inst, i)).collect();
    let (s, g) = (inst.start_m, inst.goal_m);
    let mut points = Vec::new();
    let mut owner = Vec::new();
    let mut groups = Vec::new();
    for i in 0..n {
        let r = AIM * radius[i];
        let toward = |p: [f64; 2]| {
            let d = dist(c[i], p);
            if d <= r || d == 0.0 {
                p
            } else {
                [c[i][0] + (p[0] - c[i][0]) * r / d, c[i][1] + (p[1] - c[i][1]) * r / d]
            }
        };
        let mut mine = Vec::new();
        // Nearest point of the start-goal segment.
        let (dx, dy) = (g[0] - s[0], g[1] - s[1]);
        let l2 = (dx * dx + dy * dy).max(1e-12);
        let tt = (((c[i][0] - s[0]) * dx + (c[i][1] - s[1]) * dy) / l2).clamp(0.0, 1.0);
        let mut cand = vec![toward([s[0] + tt * dx, s[1] + tt * dy])];
        let mut near: Vec<usize> = (0..n).filter(|&j| j != i).collect();
        near.sort_by(|&a, &b| dist(c[i], c[a]).total_cmp(&dist(c[i], c[b])).then(a.cmp(&b)));
        for &j in near.iter().take(k.saturating_sub(1)) {
            cand.push(toward(c[j]));
        }
        for p in cand {
            if !points.iter().zip(&owner).any(|(q, &o): (&[f64; 2], &usize)| o == i && dist(*q, p) < 1e-6) {
                mine.push(points.len());
                points.push(p);
                owner.push(i);
            }
        }
        groups.push(mine);
    }
    let nodes = points.len();
    let mut arcs = Vec::new();
    for a in 0..nodes {
        let mut others: Vec<usize> = (0..nodes).filter(|&b| owner[b] != owner[a]).collect();
        others.sort_by(|&x, &y| dist(points[a], points[x]).total_cmp(&dist(points[a], points[y])).then(x.cmp(&y)));
        for &b in others.iter().take(neighbours.max(1)) {
            arcs.push((a, b, dist(points[a], points[b])));
        }
    }
    // Keep arcs in both directions where either end chose the other.
    let kept: std::collections::HashSet<(usize, usize)> = arcs.iter().map(|&(a, b, _)| (a, b)).collect();
    let mut both: Vec<(usize, usize, f64)> = arcs.clone();
    for &(a, b, l) in &arcs {
        if !kept.contains(&(b, a)) {
            both.push((b, a, l));
        }
    }
    both.sort_by_key(|p| (p.0, p.1));
    both.dedup_by(|p, q| p.0 == q.0 && p.1 == q.1);
    let routing = Routing {
        vehicles: inst.uavs,
        groups,
        arcs: both,
        from_start: points.iter().map(|p| dist(s, *p)).collect(),
        to_goal: points.iter().map(|p| dist(*p, g)).collect(),
        direct: dist(s, g),
        speed_m_s: inst.speed_m_s,
        // A slot of slack per MD for the discrete steps.
        budget_s: (inst.mission_budget_s.min(inst.slots as f64 * inst.slot_s) - n as f64 * inst.slot_s).max(0.0),
    };
    (routing, points, owner)
}

/// The MILP route model flown as a plan (`milp`) or with the links kept
/// (`milp-connected`).
#[derive(Clone, Debug)]
pub struct Milp {
    pub settings: MipSettings,
    pub candidates: usize,
    pub neighbours: usize,
    /// `Some(leash)`: keep the links (milp-connected).
    pub connected: Option<f64>,
}

impl Method for Milp {
    fn name(&self) -> &'static str {
        if self.connected.is_some() { "milp-connected" } else { "milp" }
    }
    fn connected(&self) -> bool {
        self.connected.is_some()
    }
    fn run(&mut self, sim: &mut Sim, lower: &mut dyn LowerLayer) -> MethodReport {
        let inst = sim.inst;
        let radius = radii(inst);
        let (routing, points, owner) = route_model(inst, &radius, self.candidates, self.neighbours);
        let out = solve(&routing, &self.settings);
        let mut report = MethodReport::finished();
        let k = joules_per_metre(inst);
        report.notes.push(format!(
            "route model: {} pass points, {} arcs, {} columns, {} rows; {}, gap {:.2e}",
            points.len(),
            routing.arcs.len(),
            out.columns,
            out.rows,
            out.status.name(),
            out.gap
        ));
        if let Some(o) = out.objective_m {
            report.bounds.push(NamedBound { name: "route_model_flight_j".into(), value: k * o, unit: "J".into() });
        }
        match out.status {
            MipStatus::TimeLimit => report.status = RunStatus::TimeLimit,
            MipStatus::Infeasible => {
                let direct = routing.direct / inst.speed_m_s;
                report.status = RunStatus::GaveUp(if direct > routing.budget_s {
                    format!(
                        "the route model is infeasible: the straight flight from the start to the goal takes {direct:.1} s, beyond the {} s budget",
                        routing.budget_s
                    )
                } else {
                    format!(
                        "the route model is infeasible: no cover of the {} MDs by {} UAVs fits the {} s budget at {} m/s with these pass points",
                        inst.devices.len(),
                        inst.uavs,
                        routing.budget_s,
                        inst.speed_m_s
                    )
                })
            }
            MipStatus::Failed(ref w) => report.status = RunStatus::GaveUp(format!("HiGHS: {w}")),
            MipStatus::Optimal => {}
        }
        // The plan: per UAV its MDs in order and the chosen pass points.
        let mut pass: Vec<[f64; 2]> = (0..inst.devices.len()).map(|i| ground(inst, i)).collect();
        let mut routes: Vec<Vec<usize>> = vec![Vec::new(); inst.uavs];
        // Longer routes first, to the UAVs in index order (deterministic).
        let mut rs = out.routes.clone();
        rs.sort_by(|a, b| b.len().cmp(&a.len()).then(a.cmp(b)));
        for (u, r) in rs.into_iter().take(inst.uavs).enumerate() {
            for c in r {
                routes[u].push(owner[c]);
                pass[owner[c]] = points[c];
            }
        }
        if out.objective_m.is_none() {
            // No incumbent: fly Greedy-offline's plan so that a schedule exists.
            routes = super::greedy_offline::plan(inst, super::greedy_offline::Split::Lanes, &radius);
            pass = (0..inst.devices.len()).map(|i| ground(inst, i)).collect();
            report.notes.push("no MIP incumbent: flew Greedy-offline's plan instead".into());
        }
        match self.connected {
            None => super::plan::fly(sim, lower, &routes, &radius, Some(&pass)),
            Some(leash) => {
                // The repair's cost: the plan flown without the links first.
                let mut free = Sim::new(inst);
                free.record = false;
                free.evaluate_links = false;
                super::plan::fly(&mut free, lower, &routes, &radius, Some(&pass));
                let e_free: f64 = free.energy_j.iter().sum();
                let reach = super::links::los_reach(sim, lower);
                let c = super::chain_offline::fly_chain(
                    sim,
                    lower,
                    &routes,
                    &radius,
                    Some(&pass),
                    reach.map(|r| leash * r),
                    super::chain_offline::Hold::FromLeader,
                );
                let e: f64 = sim.energy_j.iter().sum();
                report.notes.push(format!(
                    "link repair: {:+.2} % energy over the same plan flown without the links ({} UAV-slots held, {} closings in)",
                    100.0 * (e / e_free - 1.0),
                    c.held,
                    c.closed
                ));
            }
        }
        report
    }
}

/// The HiGHS settings of a method's options.
pub fn settings(o: &Options) -> MipSettings {
    MipSettings { time_limit_s: o.num("time_limit"), gap: o.num("gap"), threads: o.int("threads").max(1) as u32 }
}

/// Builds `milp` (the registry's entry).
pub fn build(o: &Options) -> Box<dyn Method> {
    Box::new(Milp {
        settings: settings(o),
        candidates: o.int("candidates").max(1),
        neighbours: o.int("neighbours").max(1),
        connected: None,
    })
}

/// Builds `milp-connected` (the registry's entry).
pub fn build_connected(o: &Options) -> Box<dyn Method> {
    Box::new(Milp {
        settings: settings(o),
        candidates: o.int("candidates").max(1),
        neighbours: o.int("neighbours").max(1),
        connected: Some(o.num("leash")),
    })
}
