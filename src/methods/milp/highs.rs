//! The HiGHS backend of the routing MIP: the formulation built with
//! good_lp, solved by HiGHS directly so that its dual bound can be read.

use super::routing::{MipBackend, MipSettings, MipStatus, Routing, Solved};
use good_lp::{Expression, ProblemVariables, SolverModel, Variable, constraint, variable};

/// HiGHS (one thread by default, a fixed seed).
pub struct Highs;

impl MipBackend for Highs {
    fn name(&self) -> &'static str {
        "HiGHS"
    }
    fn solve(&self, r: &Routing, s: &MipSettings) -> Solved {
        solve(r, s)
    }
}

/// Solves a routing instance with the default backend (HiGHS).
pub fn solve_default(r: &Routing, s: &MipSettings) -> Solved {
    Highs.solve(r, s)
}

/// Solves a routing instance.
fn solve(r: &Routing, s: &MipSettings) -> Solved {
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
            nodes: 0,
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
    // The deterministic stop (HiGHS reads it as an int).
    model.set_option("mip_max_nodes", s.node_limit.clamp(1, i32::MAX as u64) as i32);
    model.set_option("mip_rel_gap", s.gap.max(0.0));
    model.set_option("threads", s.threads.max(1) as i32);
    // One thread and a fixed seed: the same model gives the same answer.
    model.set_option("random_seed", 0);
    if let Some(cols) = warm_columns(r, columns) {
        // A start HiGHS checks and drops when it does not fit (the
        // heuristic's flight can exceed the model's budget): harmless.
        let _ = model.try_set_solution(Some(&cols), None, None, None);
    }
    let solved = match model.try_solve() {
        Ok(x) => x,
        Err(e) => return failed(format!("{e:?}"), columns, rows),
    };
    use highs::{HighsModelStatus as H, HighsSolutionStatus};
    let status = match solved.status() {
        H::Optimal => MipStatus::Optimal,
        // HiGHS reports its node limit as a solution limit.
        H::ReachedSolutionLimit | H::ReachedIterationLimit => MipStatus::NodeLimit,
        H::ReachedTimeLimit | H::ReachedInterrupt => MipStatus::TimeLimit,
        H::Infeasible | H::UnboundedOrInfeasible => MipStatus::Infeasible,
        other => MipStatus::Failed(format!("{other:?}")),
    };
    let bound_m = solved.double_info_value(c"mip_dual_bound").unwrap_or(f64::NEG_INFINITY);
    let nodes_used = node_count(&solved);
    let has = solved.primal_solution_status() == HighsSolutionStatus::Feasible;
    if !has {
        let status = if status == MipStatus::Infeasible { status } else { MipStatus::Failed("no incumbent".into()) };
        return Solved {
            status,
            objective_m: None,
            bound_m,
            gap: f64::INFINITY,
            routes: Vec::new(),
            columns,
            rows,
            nodes: nodes_used,
        };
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
    Solved { status, objective_m: Some(objective_m), bound_m, gap, routes, columns, rows, nodes: nodes_used }
}

/// The columns of `r.warm_start` (in the creation order above: x, xs, xg,
/// y, z, f, fs, t), or `None` when there is none or it uses an arc the
/// model does not keep. Each route's flow carries one unit per node still to
/// visit; its times are the arc times from the start.
fn warm_columns(r: &Routing, columns: usize) -> Option<Vec<f64>> {
    if r.warm_start.iter().all(|w| w.is_empty()) || r.warm_start.len() > r.vehicles {
        return None;
    }
    let nodes = r.from_start.len();
    let arcs = r.arcs.len();
    let arc_of: std::collections::HashMap<(usize, usize), usize> =
        r.arcs.iter().enumerate().map(|(k, &(a, b, _))| ((a, b), k)).collect();
    let (xs0, xg0, y0) = (arcs, arcs + nodes, arcs + 2 * nodes);
    let (z0, f0) = (y0 + 1, y0 + 1 + nodes);
    let (fs0, t0) = (f0 + arcs, f0 + arcs + nodes);
    if t0 + nodes != columns {
        return None;
    }
    let mut v = vec![0.0; columns];
    let mut straight = r.vehicles;
    for route in r.warm_start.iter().filter(|w| !w.is_empty()) {
        straight -= 1;
        let (first, last) = (route[0], route[route.len() - 1]);
        if route.iter().any(|&c| c >= nodes || v[z0 + c] > 0.5) {
            return None;
        }
        v[xs0 + first] = 1.0;
        v[xg0 + last] = 1.0;
        v[fs0 + first] = route.len() as f64;
        let mut t = r.from_start[first] / r.speed_m_s;
        v[t0 + first] = t;
        v[z0 + first] = 1.0;
        for (i, w) in route.windows(2).enumerate() {
            let k = *arc_of.get(&(w[0], w[1]))?;
            v[k] = 1.0;
            v[f0 + k] = (route.len() - 1 - i) as f64;
            t += r.arcs[k].2 / r.speed_m_s;
            v[t0 + w[1]] = t;
            v[z0 + w[1]] = 1.0;
        }
    }
    v[y0] = straight as f64;
    Some(v)
}

/// HiGHS's `mip_node_count` (an int64 info, which the wrapper's
/// `int_info_value` cannot read).
fn node_count(solved: &highs::SolvedModel) -> u64 {
    let mut n: i64 = 0;
    // SAFETY: the pointer is the live Highs instance of `solved`, the name a
    // NUL-terminated info key, and `n` outlives the call.
    let status = unsafe { highs_sys::Highs_getInt64InfoValue(solved.as_ptr(), c"mip_node_count".as_ptr(), &mut n) };
    if status == highs_sys::STATUS_OK { n.max(0) as u64 } else { 0 }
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
        nodes: 0,
    }
}
