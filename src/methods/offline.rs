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
    pub progress: Option<Progress>,
}

impl<S: Search> Searched<S> {
    pub fn boxed(search: S) -> Box<dyn Method>
    where
        S: 'static,
    {
        Box::new(Searched { search, progress: None })
    }
}

impl<S: Search> Method for Searched<S> {
    fn set_progress(&mut self, progress: Progress) {
        self.progress = Some(progress);
    }
    fn run(&mut self, sim: &mut Sim, lower: &mut dyn LowerLayer) -> MethodReport {
        let (search, progress) = (&self.search, self.progress.as_ref());
        search_and_fly(sim, lower, search.miss_penalty(), S::CURVE, |p| search.optimize(p, progress))
    }
}

/// Optimises a plan for `sim`'s instance with `optimize`, then flies the
/// best plan in `sim` with the scenario's lower layer (what PSO and GA do
/// in `Method::run`).
pub fn fly_best(sim: &mut Sim, lower: &mut dyn LowerLayer, miss_penalty: f64, optimize: impl FnOnce(&Problem) -> Plan) {
    let prob = Problem::new(sim.inst, miss_penalty);
    let best = optimize(&prob);
    prob.fly(sim, lower, &best);
}

/// The data a fitness evaluation needs, computed once.
pub struct Problem<'a> {
    pub inst: &'a Instance,
    pub radius: Vec<f64>,
    pub miss_penalty: f64,
}

impl<'a> Problem<'a> {
    pub fn new(inst: &'a Instance, miss_penalty: f64) -> Self {
        let radius = crate::plan::Radii::of(inst).into_vec();
        Problem { inst, radius, miss_penalty }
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

    /// Flies `plan` in `sim`; `lower` evaluates the links the simulation
    /// records (the offline methods do not keep them).
    pub fn fly(&self, sim: &mut Sim, lower: &mut dyn LowerLayer, plan: &Plan) {
        if plan.adaptive {
            crate::plan::fly::fly(sim, lower, &plan.routes, &self.radius, None);
        } else {
            let pass = self.pass_points(plan);
            crate::plan::fly::fly(sim, lower, &plan.routes, &self.radius, Some(&pass));
        }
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
        Plan { routes, angle, rho: vec![1.0; inst.devices.len()], adaptive: false }
    }

    /// Greedy-offline's plan exactly as Greedy-offline flies it (its lanes
    /// and order, adaptive passing): the incumbent every search starts
    /// from, so that no search ends above Greedy-offline.
    pub fn greedy_plan(&self) -> Plan {
        let n = self.inst.devices.len();
        let routes = split::plan(self.inst, Split::Lanes, &self.radius);
        Plan { routes, angle: vec![0.0; n], rho: vec![1.0; n], adaptive: true }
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
    optimize: impl FnOnce(&Problem) -> (Plan, Vec<f64>),
) -> MethodReport {
    let mut history = Vec::new();
    fly_best(sim, lower, miss_penalty, |p| {
        let (plan, h) = optimize(p);
        // Greedy-offline's own plan is the incumbent from iteration 0: the
        // curve includes it, and the search's best replaces it only when
        // strictly better.
        let greedy = p.greedy_plan();
        let f_greedy = p.fitness(&greedy);
        history = h.iter().map(|&f| f.min(f_greedy)).collect();
        if history.is_empty() {
            history.push(f_greedy);
        }
        // A search's curve ends at its plan's fitness (GA: its best ever,
        // tested; PSO: its global best), so the plan is not simulated again.
        let searched = h.last().copied().unwrap_or_else(|| p.fitness(&plan));
        if searched < f_greedy { plan } else { greedy }
    });
    search_report(curve.0, curve.1, &history)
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
    }
}
