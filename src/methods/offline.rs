//! What PSO-offline and GA-offline share: the plan they search over (which
//! UAV serves which device, in which order, and where it passes each
//! device inside its collection disk), its fitness by simulation, the
//! heuristic seed individual, Greedy-offline's plan as the incumbent, and
//! the one `Method` both are run as ([`Searched`]).

use super::method::Method;
use crate::isac::LowerLayer;
use crate::isac::reduced::Reduced;
use crate::model::Instance;
use crate::outcome::{MethodReport, Progress, RunStatus, Series};
pub use crate::plan::fly::Plan;
use crate::plan::pass::PassMode;
use crate::plan::split::{self, Split};
use crate::sim::Sim;
use rayon::prelude::*;

/// Pass points lie inside the aimed share of the collection radius.
use crate::plan::AIM as PASS;

/// Best fitness after each iteration (index 0: the initial population).
pub type History = Vec<f64>;

/// A search over plans (PSO, GA): what [`Searched`] needs of it.
pub trait Search {
    /// The curve's name and its x axis (`best fitness per iteration`,
    /// `iteration`).
    const CURVE: (&'static str, &'static str);
    /// The fitness penalty per missed device.
    fn miss_penalty(&self) -> f64;
    /// The best plan found and the best-so-far curve, reporting the
    /// fraction done to `progress`.
    fn optimize(&self, prob: &Problem, progress: Option<&Progress>) -> (Plan, History);
}

/// A search run as a method: search a plan, fly it with the scenario's
/// lower layer, and report the curve.
pub struct Searched<S: Search> {
    pub search: S,
    pub passes: PassMode,
    pub progress: Option<Progress>,
    /// The plan the last run flew (what `search_plan` returns for the
    /// same instance): another method's incumbent without searching again.
    pub flown: Option<Plan>,
}

impl<S: Search> Searched<S> {
    pub fn boxed(search: S, passes: PassMode) -> Box<dyn Method>
    where
        S: 'static,
    {
        Box::new(Searched::new(search, passes))
    }

    pub fn new(search: S, passes: PassMode) -> Self {
        Searched { search, passes, progress: None, flown: None }
    }
}

impl<S: Search> Method for Searched<S> {
    fn set_progress(&mut self, progress: Progress) {
        self.progress = Some(progress);
    }
    fn run(&mut self, sim: &mut Sim, lower: &mut dyn LowerLayer) -> MethodReport {
        let (search, progress) = (&self.search, self.progress.as_ref());
        let (report, plan) =
            search_and_fly(sim, lower, search.miss_penalty(), S::CURVE, self.passes, |p| search.optimize(p, progress));
        self.flown = Some(plan);
        report
    }
}

/// Optimises a plan for `sim`'s instance with `optimize`, then flies the
/// best plan in `sim` with the scenario's lower layer (what PSO and GA do
/// in `Method::run`).
pub fn fly_best(sim: &mut Sim, lower: &mut dyn LowerLayer, miss_penalty: f64, optimize: impl FnOnce(&Problem) -> Plan) {
    fly_best_with(sim, lower, Problem::new(sim.inst, miss_penalty), optimize);
}

/// [`fly_best`] on a prepared problem.
fn fly_best_with(
    sim: &mut Sim,
    lower: &mut dyn LowerLayer,
    prob: Problem,
    optimize: impl FnOnce(&Problem) -> Plan,
) -> Plan {
    let best = optimize(&prob);
    prob.fly(sim, lower, &best);
    best
}

/// `plan`'s routes with the SOCP's pass points (`plan::pass`), at each of
/// its radius shares, the fittest first (ties: the earlier share), with
/// their fitness.
pub fn with_socp_passes(prob: &Problem, plan: &Plan) -> (Plan, f64) {
    let variant = |share: f64| {
        let socp = crate::plan::pass::optimal(prob.inst, &plan.routes, &prob.radius, share);
        let q = Plan { pass: Some(socp.points), ..plan.clone() };
        let f = prob.fitness(&q);
        (q, f)
    };
    let [first, rest @ ..] = crate::plan::pass::SHARES;
    rest.iter().fold(variant(first), |best, &share| {
        let v = variant(share);
        if v.1 < best.1 { v } else { best }
    })
}

/// The data a fitness evaluation needs, computed once.
pub struct Problem<'a> {
    pub inst: &'a Instance,
    pub radius: Vec<f64>,
    pub miss_penalty: f64,
    /// Seed the search with [`Problem::socp_seed_plans`] too (not with
    /// `passes own`).
    pub socp_seeds: bool,
}

impl<'a> Problem<'a> {
    pub fn new(inst: &'a Instance, miss_penalty: f64) -> Self {
        let radius = crate::plan::Radii::of(inst).into_vec();
        Problem { inst, radius, miss_penalty, socp_seeds: true }
    }

    pub fn pass_points(&self, plan: &Plan) -> Vec<[f64; 2]> {
        self.inst
            .devices
            .iter()
            .enumerate()
            .map(|(i, d)| {
                let r = plan.rho[i].clamp(0.0, 1.0) * PASS * self.radius[i];
                [d.position_m[0] + r * libm::cos(plan.angle[i]), d.position_m[1] + r * libm::sin(plan.angle[i])]
            })
            .collect()
    }

    /// The pass points `plan` flies through, as [`Problem::fly`] flies it;
    /// `None` for Greedy-offline's adaptive aim.
    pub fn flown_passes(&self, plan: &Plan) -> Option<Vec<[f64; 2]>> {
        match &plan.pass {
            Some(pass) => Some(pass.clone()),
            None if plan.adaptive => None,
            None => Some(self.pass_points(plan)),
        }
    }

    /// Flies `plan` in `sim`; `lower` evaluates the links the simulation
    /// records (the offline methods do not keep them).
    pub fn fly(&self, sim: &mut Sim, lower: &mut dyn LowerLayer, plan: &Plan) {
        let pass = self.flown_passes(plan);
        crate::plan::fly::fly(sim, lower, &plan.routes, &self.radius, pass.as_deref());
    }

    /// Simulated energy plus penalties: each missed device, each UAV that
    /// never lands, and each second beyond the budget.
    pub fn fitness(&self, plan: &Plan) -> f64 {
        let mut sim = Sim::new(self.inst);
        sim.record = false;
        // Fitness ignores the links, so no lower-layer solve runs here.
        sim.evaluate_links = false;
        self.fly(&mut sim, &mut Reduced::default(), plan);
        let energy: f64 = sim.energy_j.iter().sum();
        let missed = sim.collected.iter().filter(|c| !**c).count() as f64;
        let unfinished = sim.arrival.iter().filter(|a| a.is_none()).count() as f64;
        let mission = sim.arrival.iter().flatten().max().copied().unwrap_or(self.inst.slots) as f64 * self.inst.slot_s;
        let late = (mission - self.inst.mission_budget_s).max(0.0);
        energy + self.miss_penalty * (missed + unfinished) + self.miss_penalty * 0.01 * late
    }

    /// Fitness of many plans, in parallel; the order of the results is the
    /// order of the plans, whatever the number of threads.
    pub fn fitness_all(&self, plans: &[Plan]) -> Vec<f64> {
        plans.par_iter().map(|p| self.fitness(p)).collect()
    }

    /// The heuristic individual: Greedy-offline's lanes and order, passing
    /// each device on the side facing the start-goal line.
    pub fn seed_plan(&self) -> Plan {
        let inst = self.inst;
        let routes = split::plan(inst, Split::Lanes, &self.radius);
        let (s, g) = (inst.start_m, inst.goal_m);
        let axis = [g[0] - s[0], g[1] - s[1]];
        let l2 = (axis[0] * axis[0] + axis[1] * axis[1]).max(1e-12);
        let angle = inst
            .devices
            .iter()
            .map(|d| {
                let p = [d.position_m[0], d.position_m[1]];
                let t = ((p[0] - s[0]) * axis[0] + (p[1] - s[1]) * axis[1]) / l2;
                let foot = [s[0] + t * axis[0], s[1] + t * axis[1]];
                libm::atan2(foot[1] - p[1], foot[0] - p[0])
            })
            .collect();
        Plan { routes, angle, rho: vec![1.0; inst.devices.len()], adaptive: false, pass: None }
    }

    /// The SOCP seeds of every search: Greedy-offline's order under each
    /// split (lanes, then round-robin nearest neighbour) with the SOCP's
    /// shortest pass points (`plan::pass`, at the planners' aimed share),
    /// written as pass angles and radius fractions. None without
    /// `socp_seeds`.
    pub fn socp_seed_plans(&self) -> Vec<Plan> {
        if !self.socp_seeds {
            return Vec::new();
        }
        [Split::Lanes, Split::Nearest]
            .map(|split| {
                let mut plan = self.seed_plan();
                plan.routes = split::plan(self.inst, split, &self.radius);
                let socp = crate::plan::pass::optimal(self.inst, &plan.routes, &self.radius, PASS);
                for (i, d) in self.inst.devices.iter().enumerate() {
                    let (p, r) = (socp.points[i], PASS * self.radius[i]);
                    let (dx, dy) = (p[0] - d.position_m[0], p[1] - d.position_m[1]);
                    plan.angle[i] = libm::atan2(dy, dx).rem_euclid(std::f64::consts::TAU);
                    plan.rho[i] = if r > 0.0 { (libm::hypot(dx, dy) / r).clamp(0.0, 1.0) } else { 0.0 };
                }
                plan
            })
            .to_vec()
    }

    /// Greedy-offline's plan exactly as Greedy-offline flies it with
    /// `passes own` (its lanes and order, adaptive passing); with its SOCP
    /// variant, the incumbent every search starts from, so that no search
    /// ends above Greedy-offline.
    pub fn greedy_plan(&self) -> Plan {
        let n = self.inst.devices.len();
        let routes = split::plan(self.inst, Split::Lanes, &self.radius);
        Plan { routes, angle: vec![0.0; n], rho: vec![1.0; n], adaptive: true, pass: None }
    }
}

/// What PSO's and GA's `Method::run` do: search a plan with `optimize`
/// (which returns the best plan and its best-so-far curve), fly it with the
/// scenario's lower layer, and report the curve.
pub fn search_and_fly(
    sim: &mut Sim,
    lower: &mut dyn LowerLayer,
    miss_penalty: f64,
    curve: (&str, &str),
    passes: PassMode,
    optimize: impl FnOnce(&Problem) -> (Plan, Vec<f64>),
) -> (MethodReport, Plan) {
    let mut history = Vec::new();
    let mut note = String::new();
    let mut prob = Problem::new(sim.inst, miss_penalty);
    prob.socp_seeds = passes != PassMode::Own;
    let mut greedy = false;
    let plan = fly_best_with(sim, lower, prob, |p| {
        let f = flown_plan(p, optimize(p), passes);
        (history, note, greedy) = (f.history, f.note, f.greedy);
        f.plan
    });
    let mut report = search_report(curve.0, curve.1, &history);
    report.notes.push(note);
    if greedy {
        report.flew = Some("Greedy-offline's plan".into());
    }
    (report, plan)
}

/// What a search flies ([`flown_plan`]).
pub struct Flown {
    pub plan: Plan,
    /// The best-so-far curve, Greedy-offline's plan the incumbent from
    /// iteration 0.
    pub history: Vec<f64>,
    pub note: String,
    /// Greedy-offline's plan is flown: the search found none better.
    pub greedy: bool,
}

/// The plan a search flies, given what it found (its best plan and curve):
/// Greedy-offline's plan unless the search's is strictly better, with the
/// pass points `passes` says; also the curve (with Greedy-offline's plan as
/// the incumbent from iteration 0) and a note on what was chosen.
pub fn flown_plan(p: &Problem, found: (Plan, Vec<f64>), passes: PassMode) -> Flown {
    let (plan, h) = found;
    // Greedy-offline's own plan is the incumbent from iteration 0: the
    // curve includes it, and the search's best replaces it only when
    // strictly better.
    let (greedy, f_greedy) = {
        let own = p.greedy_plan();
        let f_own = p.fitness(&own);
        if passes == PassMode::Own {
            (own, f_own)
        } else {
            // Greedy-offline flies the better of its aim and the SOCP's
            // points (`passes best`): so does the incumbent.
            let (socp, f_socp) = with_socp_passes(p, &own);
            if f_socp < f_own { (socp, f_socp) } else { (own, f_own) }
        }
    };
    let mut history: Vec<f64> = h.iter().map(|&f| f.min(f_greedy)).collect();
    if history.is_empty() {
        history.push(f_greedy);
    }
    // A search's curve ends at its plan's fitness (GA: its best ever,
    // tested; PSO: its global best), so the plan is not simulated again.
    let searched = h.last().copied().unwrap_or_else(|| p.fitness(&plan));
    let won = searched < f_greedy;
    let (own, f_own, whose) =
        if won { (plan, searched, "the search's") } else { (greedy, f_greedy, "Greedy-offline's") };
    let (flown, note) = match passes {
        PassMode::Own => (own, format!("pass points: the method's own (passes own); flew {whose} plan")),
        PassMode::Socp => {
            (with_socp_passes(p, &own).0, format!("pass points: the SOCP's for {whose} plan (passes socp)"))
        }
        PassMode::Best => {
            // The SOCP's points for the winner's order, flown once: the
            // better of the two flies (fitness, ties to the plan's own).
            let (socp, f_socp) = with_socp_passes(p, &own);
            let take = f_socp < f_own;
            let note = format!(
                "pass points: {whose} plan flies {f_own:.1} (fitness, J + penalties) with its own, {f_socp:.1} with the SOCP's: flew {} ({:+.2} %)",
                if take { "the SOCP's" } else { "its own" },
                100.0 * (f_socp / f_own - 1.0)
            );
            (if take { socp } else { own }, note)
        }
    };
    Flown { plan: flown, history, note, greedy: !won }
}

/// The plan `search` flies on `inst` with `passes`, exactly as its method
/// (`Searched`) flies it, without flying it: what another method (the
/// MILP) takes as an incumbent.
pub fn search_plan<S: Search>(inst: &Instance, search: &S, passes: PassMode) -> Plan {
    let mut prob = Problem::new(inst, search.miss_penalty());
    prob.socp_seeds = passes != PassMode::Own;
    let found = search.optimize(&prob, None);
    flown_plan(&prob, found, passes).plan
}

/// The method report of a search: its best-so-far curve, ended by the
/// iteration budget.
pub fn search_report(name: &str, x_label: &str, history: &[f64]) -> MethodReport {
    MethodReport {
        status: RunStatus::IterationLimit,
        history: vec![Series {
            name: name.to_string(),
            x_label: x_label.to_string(),
            y_label: "fitness (J + penalties)".to_string(),
            points: history.iter().enumerate().map(|(k, &f)| [k as f64, f]).collect(),
        }],
        bounds: Vec::new(),
        notes: Vec::new(),
        artefacts: Vec::new(),
        learning: None,
        flew: None,
        causes: Vec::new(),
    }
}
