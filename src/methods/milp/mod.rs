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

mod bound;
mod cover;
mod highs;
mod orders;
mod routing;

pub use bound::{
    BOUND_SEPARATIONS, Bound, ORDER_SOLVES_DEFAULT, bound, bound_model, bound_model_on, joules_per_metre, mip_bound,
    radii, separated_subset,
};
pub use highs::{Highs, solve_default as solve};
pub use orders::{OrderBound, OrderStatus, order_bound};
pub use routing::{MipBackend, MipSettings, MipStatus, Routing, Solved, clearance};

use super::chain_offline::ChainOffline;
use super::ga::Ga;
use super::method::Method;
use super::offline::{Plan, Problem, search_plan};
use super::pso::Pso;
use crate::catalogue::Options;
use crate::ir::ScenarioIr;
use crate::isac::LowerLayer;
use crate::model::Instance;
use crate::outcome::{MethodReport, NamedBound, RunStatus};
use crate::plan::fly::fly;
use crate::plan::leash::{Hold, fly_chain};
use crate::plan::links::los_reach;
use crate::plan::pass::{Candidate, PassMode, Score, candidates, free_score, pick_free, scratch};
use crate::plan::split::{self, Split};
use crate::plan::{AIM, dist, ground};
use crate::sim::Sim;

/// The route model's candidates: per MD `k` pass points inside its aimed
/// disk (the one nearest the straight start-goal line, then towards its
/// nearest neighbours), and arcs to the `neighbours` nearest candidates.
/// With `centred`, each MD's first candidate is its point there (the SOCP's
/// pass point of the best heuristic plan: the model is re-centred on it).
pub fn route_model(
    inst: &Instance,
    radius: &[f64],
    k: usize,
    neighbours: usize,
    centred: Option<&[[f64; 2]]>,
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
        let mut cand: Vec<[f64; 2]> = centred.and_then(|c| c.get(i)).copied().into_iter().collect();
        cand.push(toward([s[0] + tt * dx, s[1] + tt * dy]));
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
        warm_start: Vec::new(),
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
    /// Route-model solves: the first centred on the best heuristic plan,
    /// each later one on the last order's SOCP points.
    pub rounds: usize,
    /// The MIP's candidate pass points, the SOCP's for its order, or the
    /// better (`plan::pass`).
    pub passes: PassMode,
    /// Start from GA's and PSO's plans too (`incumbents searches`), not
    /// only from Greedy-offline's and the round-robin split's.
    pub searches: Option<Searches>,
    /// SOCP solves of the search for the order bound's shortest cover,
    /// flown as a candidate (`cover`; 0: none; `milp` only).
    pub cover: u64,
    /// Passes of the per-device pass-point tuning of the plan flown
    /// (`refine`; 0: none; `milp` only).
    pub refine: usize,
}

/// GA and PSO as the scenario sets them (their options, or the catalogue's
/// defaults), whose plans are the MILP's incumbents beside
/// Greedy-offline's.
#[derive(Clone, Debug)]
pub struct Searches {
    pub ga: (Ga, PassMode),
    pub pso: (Pso, PassMode),
    /// GA's and PSO's plans when their own runs flew them already
    /// (`methods::shared`): taken as they are, not searched again.
    pub given: Option<[Plan; 2]>,
}

impl Searches {
    /// GA and PSO with the scenario's options for them (`None` in a
    /// catalogue without them).
    pub fn of(ir: &ScenarioIr) -> Option<Searches> {
        let options = |name| {
            crate::catalogue::method(name).map(|spec| Options { spec, values: ir.solver.options.get(spec.name) })
        };
        let (ga, pso) = (options("ga")?, options("pso")?);
        Some(Searches {
            ga: (Ga::from_options(&ga), PassMode::from_sym(ga.sym("passes"))),
            pso: (Pso::from_options(&pso), PassMode::from_sym(pso.sym("passes"))),
            given: None,
        })
    }

    /// Their plans, each exactly as that method flies it (its order, and
    /// its pass points or Greedy-offline's aim).
    pub fn plans(&self, inst: &Instance) -> Vec<Candidate> {
        let [ga, pso] = match &self.given {
            Some(given) => given.clone(),
            None => [search_plan(inst, &self.ga.0, self.ga.1), search_plan(inst, &self.pso.0, self.pso.1)],
        };
        let plans = [("GA's plan", ga), ("PSO's plan", pso)];
        let prob = Problem::new(inst, 0.0);
        plans
            .into_iter()
            .map(|(name, plan)| Candidate { name: name.into(), pass: prob.flown_passes(&plan), routes: plan.routes })
            .collect()
    }
}

impl Method for Milp {
    fn run(&mut self, sim: &mut Sim, lower: &mut dyn LowerLayer) -> MethodReport {
        let inst = sim.inst;
        // The planners' radius (the bound's disks may be wider: `radii`).
        let radius = crate::plan::Radii::of(inst).into_vec();
        // The best heuristic plan: Greedy-offline's order under each split
        // with the SOCP's pass points, by a scratch flight. The route model
        // is centred on its pass points, and it is HiGHS's first incumbent
        // there: every solve has one from the start.
        let greedy = split::plan(inst, Split::Lanes, &radius);
        let nearest = split::plan(inst, Split::Nearest, &radius);
        let mut seeds = candidates(inst, &radius, "Greedy-offline's plan", &greedy, None, PassMode::Socp);
        seeds.extend(candidates(inst, &radius, "the round-robin split's plan", &nearest, None, PassMode::Socp));
        // GA's and PSO's plans, each exactly as that method flies it
        // (`incumbents searches`): centre and first incumbent when best, and
        // candidates for the plan flown, so `milp` never ends above them.
        let searched = self.searches.as_ref().map(|s| s.plans(inst)).unwrap_or_default();
        seeds.extend(searched.iter().cloned());
        let (best_seed, _) = pick_free(inst, &radius, &seeds);
        let seed = &seeds[best_seed];
        let (mut routing, points, owner) =
            route_model(inst, &radius, self.candidates, self.neighbours, seed.pass.as_deref());
        let (warm, warm_length) = warm_routes(&mut routing, &points, inst.start_m, &seed.routes, true);
        routing.warm_start = warm;
        // The model's budget keeps a slot per MD for the discrete steps; a
        // seed that flies complete in the simulator fits whatever that
        // slack says, so the budget is never below its longest UAV's time
        // (on a tight horizon the model then still has its incumbent).
        let floor_s = match warm_length {
            Some((_, s))
                if s > routing.budget_s
                    && free_score(inst, &seed.routes, &radius, seed.pass.as_deref()).missed == 0 =>
            {
                s
            }
            _ => 0.0,
        };
        routing.budget_s = routing.budget_s.max(floor_s);
        let out = solve(&routing, &self.settings);
        let mut report = MethodReport::finished();
        report.notes.push(match warm_length {
            Some((m, s)) if s <= routing.budget_s => {
                format!("warm start and centre: {}, {m:.0} m, {s:.1} s for its longest UAV", seed.name)
            }
            Some((m, s)) => format!(
                "no warm start: {} ({m:.0} m) needs {s:.1} s for its longest UAV, beyond the model's {:.1} s",
                seed.name, routing.budget_s
            ),
            None => format!("no warm start: {} covers no MD", seed.name),
        });
        let k = joules_per_metre(inst);
        report.notes.push(format!(
            "route model: {} pass points, {} arcs, {} columns, {} rows; {}, gap {:.2e}, {} nodes",
            points.len(),
            routing.arcs.len(),
            out.columns,
            out.rows,
            out.status.name(),
            out.gap,
            out.nodes
        ));
        if let Some(o) = out.objective_m {
            report.bounds.push(NamedBound { name: "route_model_flight_j".into(), value: k * o, unit: "J".into() });
        }
        match out.status {
            MipStatus::NodeLimit => report.status = RunStatus::IterationLimit,
            MipStatus::TimeLimit => {
                report.status = RunStatus::TimeLimit;
                report.notes.push(format!(
                    "the wall-clock safety net ({} s) ended the MIP before its node limit: this plan depends on the machine's load",
                    self.settings.time_limit_s
                ));
            }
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
        let (mut routes, mut pass) = decode(inst, &out, &points, &owner);
        // Re-centring (`rounds`): the MIP's order on the SOCP's points is
        // the next model's centre and incumbent, until the order stops
        // changing; every round's plan is a candidate below.
        let mut later: Vec<Candidate> = Vec::new();
        let mut centre = routes.clone();
        for round in 2..=self.rounds {
            if out.objective_m.is_none() {
                break;
            }
            let socp = candidates(inst, &radius, "", &centre, None, PassMode::Socp);
            let (b, _) = pick_free(inst, &radius, &socp);
            let (mut r2, p2, o2) =
                route_model(inst, &radius, self.candidates, self.neighbours, socp[b].pass.as_deref());
            r2.budget_s = r2.budget_s.max(floor_s);
            let (w2, _) = warm_routes(&mut r2, &p2, inst.start_m, &centre, true);
            r2.warm_start = w2;
            let out2 = solve(&r2, &self.settings);
            if out2.objective_m.is_none() {
                break;
            }
            let (routes2, pass2) = decode(inst, &out2, &p2, &o2);
            let changed = routes2 != centre;
            report.notes.push(format!(
                "round {round}: centred on the last order's SOCP points; {}, {} nodes, {:.0} m{}",
                out2.status.name(),
                out2.nodes,
                out2.objective_m.unwrap_or(f64::NAN),
                if changed { "" } else { "; the order stopped changing" }
            ));
            later.push(Candidate {
                name: format!("round {round}'s MIP plan"),
                routes: routes2.clone(),
                pass: Some(pass2),
            });
            if !changed {
                break;
            }
            centre = routes2;
        }
        if out.objective_m.is_none() {
            // No incumbent: fly Greedy-offline's plan so that a schedule exists.
            routes = split::plan(inst, Split::Lanes, &radius);
            pass = (0..inst.devices.len()).map(|i| ground(inst, i)).collect();
            report.notes.push(
                "no MIP incumbent: milp-connected flies Greedy-offline's order aimed at the device centres, milp the best of its incumbents below"
                    .into(),
            );
        }
        match self.connected {
            None => {
                // The MIP's plan (with its candidates' pass points, or the
                // SOCP's for its order) flies only when it beats
                // Greedy-offline's as Greedy-offline flies it, each in a
                // scratch simulation: `milp` never ends above
                // Greedy-offline (nor above GA, PSO or the searches' SOCP
                // seeds). Without a MIP incumbent there is no MIP plan: the
                // best incumbent flies, exactly as its method flies it.
                let mut cands = Vec::new();
                if out.objective_m.is_some() {
                    cands = candidates(inst, &radius, "the MIP's plan", &routes, Some(pass.clone()), self.passes);
                    for c in &later {
                        cands.extend(candidates(inst, &radius, &c.name, &c.routes, c.pass.clone(), self.passes));
                    }
                }
                // Whose plan each candidate is: the MIP's own above, the
                // incumbents' below.
                let mut whose: Vec<Option<String>> = vec![None; cands.len()];
                let mut add = |name: &str, more: Vec<Candidate>| {
                    whose.extend(std::iter::repeat_n(Some(name.to_string()), more.len()));
                    cands.extend(more);
                };
                add(
                    "Greedy-offline's plan",
                    candidates(inst, &radius, "Greedy-offline's plan", &greedy, None, self.passes),
                );
                // The round-robin split's order too (chain-offline's and
                // the searches' other seed).
                add(
                    "the round-robin split's plan",
                    candidates(inst, &radius, "the round-robin split's plan", &nearest, None, self.passes),
                );
                for c in &searched {
                    add(&c.name, vec![c.clone()]);
                }
                // The relaxation's own routes (`cover`), then the pick's
                // pass points tuned to the slots (`refine`).
                let (cover, cover_note) = cover::cover_candidates(inst, &radius, self.cover, self.passes);
                report.notes.push(cover_note);
                add("the order bound's cover", cover);
                let (best, note) = pick_free(inst, &radius, &cands);
                report.notes.push(note);
                report.flew = whose[best].clone();
                let mut c = cands[best].clone();
                let score = free_score(inst, &c.routes, &radius, c.pass.as_deref());
                if let Some((tuned, note)) = cover::refined(inst, &radius, &c, &score, self.refine) {
                    report.notes.push(note);
                    c = tuned;
                }
                fly(sim, lower, &c.routes, &radius, c.pass.as_deref());
            }
            Some(leash) => {
                // The MIP's plan flies with the links kept only when it
                // beats chain-offline (both in scratch simulations, links
                // evaluated: fewer MDs missed, then fewer infeasible
                // link-slots, then less energy): `milp-connected` never ends
                // above chain-offline.
                let reach = los_reach(sim, lower);
                // The MIP's pass points or the SOCP's for its order, as
                // `passes` says, the better with the links kept.
                let mut mine: Option<(Candidate, Score)> = None;
                let mut cands = candidates(inst, &radius, "the MIP's plan", &routes, Some(pass.clone()), self.passes);
                for c in &later {
                    cands.extend(candidates(inst, &radius, &c.name, &c.routes, c.pass.clone(), self.passes));
                }
                for c in cands {
                    let mut s = scratch(inst, true);
                    let p = c.pass.clone().unwrap_or_else(|| pass.clone());
                    fly_chain(&mut s, lower, &c.routes, &radius, Some(&p), reach.map(|r| leash * r), Hold::FromLeader);
                    let score = Score::of(&s);
                    if mine.as_ref().is_none_or(|m| score.beats(&m.1)) {
                        mine = Some((Candidate { pass: Some(p), ..c }, score));
                    }
                }
                let (routes, pass, passing) = match mine {
                    Some((c, _)) => (c.routes, c.pass.unwrap_or_else(|| pass.clone()), c.name),
                    None => (routes.clone(), pass.clone(), "the MIP's plan with its own pass points".into()),
                };
                report.notes.push(format!("with the links kept, flies best as {passing}"));
                let ours = |s: &mut Sim, lower: &mut dyn LowerLayer| {
                    fly_chain(s, lower, &routes, &radius, Some(&pass), reach.map(|r| leash * r), Hold::FromLeader)
                };
                let theirs = |s: &mut Sim, lower: &mut dyn LowerLayer| {
                    let mut chain = ChainOffline { leash, split: None, passes: self.passes };
                    chain.run(s, lower)
                };
                let mut a = scratch(inst, true);
                ours(&mut a, lower);
                let mine = Score::of(&a);
                let mut b = scratch(inst, true);
                theirs(&mut b, lower);
                let chain = Score::of(&b);
                let better = chain.beats(&mine);
                if better {
                    report.flew = Some("chain-offline's plan".into());
                    report.notes.push(format!(
                        "flew chain-offline's plan: the MIP's plan with the links kept flies {:.1} J ({} MD(s) or landings missed, {} link-slots infeasible), chain-offline's {:.1} J ({}, {})",
                        mine.energy_j, mine.missed, mine.broken, chain.energy_j, chain.missed, chain.broken
                    ));
                    let r = theirs(sim, lower);
                    report.notes.extend(r.notes);
                } else {
                    // The repair's cost: the plan flown without the links first.
                    let mut free = scratch(inst, false);
                    fly(&mut free, lower, &routes, &radius, Some(&pass));
                    let e_free: f64 = free.energy_j.iter().sum();
                    let c = ours(sim, lower);
                    let e: f64 = sim.energy_j.iter().sum();
                    report.notes.push(format!(
                        "link repair: {:+.2} % energy over the same plan flown without the links ({} UAV-slots held, {} closings in)",
                        100.0 * (e / e_free - 1.0),
                        c.held,
                        c.closed
                    ));
                }
            }
        }
        report
    }
}

/// The MIP's routes as a plan: per UAV its MDs in order (longer routes
/// first, to the UAVs in index order: deterministic) and per MD the chosen
/// pass point (an MD in no route: its centre).
fn decode(inst: &Instance, out: &Solved, points: &[[f64; 2]], owner: &[usize]) -> (Vec<Vec<usize>>, Vec<[f64; 2]>) {
    let mut pass: Vec<[f64; 2]> = (0..inst.devices.len()).map(|i| ground(inst, i)).collect();
    let mut routes: Vec<Vec<usize>> = vec![Vec::new(); inst.uavs];
    let mut rs = out.routes.clone();
    rs.sort_by(|a, b| b.len().cmp(&a.len()).then(a.cmp(b)));
    for (u, r) in rs.into_iter().take(inst.uavs).enumerate() {
        for c in r {
            routes[u].push(owner[c]);
            pass[owner[c]] = points[c];
        }
    }
    (routes, pass)
}

/// A plan's device orders as route-model nodes, each MD's pass point the
/// nearest to the previous one (to the start for the first), or with
/// `first` its first candidate (the centre of a centred model); the arcs
/// the model lacks for it are added (the route model only gains routes). Also
/// the start's total length (m) and its longest UAV's time (s), `None`
/// when it covers no MD (then the routes are empty).
pub fn warm_routes(
    r: &mut Routing,
    points: &[[f64; 2]],
    start: [f64; 2],
    plan: &[Vec<usize>],
    first: bool,
) -> (Vec<Vec<usize>>, Option<(f64, f64)>) {
    let mut kept: std::collections::HashSet<(usize, usize)> = r.arcs.iter().map(|&(a, b, _)| (a, b)).collect();
    let mut out = Vec::with_capacity(plan.len());
    let (mut total, mut longest) = (0.0, 0.0f64);
    for route in plan {
        let mut nodes: Vec<usize> = Vec::with_capacity(route.len());
        let mut length = 0.0;
        for &d in route {
            let Some(group) = r.groups.get(d) else { return (Vec::new(), None) };
            let from = nodes.last().map_or(start, |&p| points[p]);
            let pick = if first {
                group.first()
            } else {
                group.iter().min_by(|&&a, &&b| dist(from, points[a]).total_cmp(&dist(from, points[b])).then(a.cmp(&b)))
            };
            let Some(&c) = pick else {
                return (Vec::new(), None);
            };
            match nodes.last() {
                None => length += r.from_start[c],
                Some(&p) => {
                    length += dist(points[p], points[c]);
                    if kept.insert((p, c)) {
                        r.arcs.push((p, c, dist(points[p], points[c])));
                    }
                }
            }
            nodes.push(c);
        }
        length = match nodes.last() {
            Some(&last) => length + r.to_goal[last],
            None => r.direct,
        };
        total += length;
        longest = longest.max(length / r.speed_m_s);
        out.push(nodes);
    }
    total += r.vehicles.saturating_sub(plan.len()) as f64 * r.direct;
    let covers = out.iter().any(|w| !w.is_empty());
    if covers { (out, Some((total, longest))) } else { (Vec::new(), None) }
}

/// The HiGHS settings of a method's options (the bound reads only these
/// and `order_solves`: `ir::BOUND_READS` lists them, and keys the bound on
/// them).
pub fn settings(o: &Options) -> MipSettings {
    MipSettings {
        time_limit_s: o.num("time_limit"),
        node_limit: o.int("nodes").max(1) as u64,
        gap: o.num("gap"),
        threads: o.int("threads").max(1) as u32,
    }
}

/// Builds `milp` (the catalogue's entry); GA and PSO, its incumbents, with
/// the scenario's options for them.
pub fn build(o: &Options, ir: &ScenarioIr) -> Box<dyn Method> {
    build_given(o, ir, None)
}

/// [`build`], with GA's and PSO's plans given (`Searches::given`) when
/// their runs on the same instance flew them.
pub fn build_given(o: &Options, ir: &ScenarioIr, given: Option<[Plan; 2]>) -> Box<dyn Method> {
    Box::new(Milp {
        settings: settings(o),
        candidates: o.int("candidates").max(1),
        neighbours: o.int("neighbours").max(1),
        connected: None,
        rounds: o.int("rounds").max(1),
        passes: PassMode::from_sym(o.sym("passes")),
        searches: if o.sym("incumbents") == "searches" {
            Searches::of(ir).map(|s| Searches { given, ..s })
        } else {
            None
        },
        cover: o.int("cover") as u64,
        refine: o.int("refine"),
    })
}

/// Builds `milp-connected` (the catalogue's entry).
pub fn build_connected(o: &Options) -> Box<dyn Method> {
    Box::new(Milp {
        settings: settings(o),
        candidates: o.int("candidates").max(1),
        neighbours: o.int("neighbours").max(1),
        connected: Some(o.num("leash")),
        rounds: o.int("rounds").max(1),
        passes: PassMode::from_sym(o.sym("passes")),
        searches: None,
        cover: 0,
        refine: 0,
    })
}
