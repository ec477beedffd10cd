//! The upper layer: methods that decide trajectories and scheduling, run
//! through the simulator, and are then checked by the verifier.

pub mod ga;
pub mod greedy_offline;
pub mod greedy_online;
pub mod offline;
pub mod pso;

use crate::ir::ScenarioIr;
#[cfg(feature = "sdp")]
use crate::isac::full::{Form, FullSdr};
use crate::isac::reduced::Reduced;
use crate::isac::{LinkOutcome, LowerLayer};
use crate::model::Instance;
use crate::schedule::{InstanceData, Schedule};
use crate::sim::Sim;
use crate::verify::{self, Report};

/// A method of the upper layer.
pub trait Method {
    fn name(&self) -> &'static str;
    /// Keeps the inter-UAV links (the verifier then requires them).
    fn connected(&self) -> bool;
    /// Drives `sim` slot by slot until it is done.
    fn run(&mut self, sim: &mut Sim, lower: &mut dyn LowerLayer);
    /// Long-running methods report the fraction of their work done here.
    fn set_progress(&mut self, _progress: Progress) {}
}

/// A progress callback: the fraction done, in `[0, 1]`.
pub type Progress = std::sync::Arc<dyn Fn(f64) + Send + Sync>;

/// Why a solve could not run.
#[derive(Clone, Debug, PartialEq)]
pub enum SolveError {
    /// The method exists in the language but is not built yet.
    Unavailable(String),
    UnknownMethod(String),
}

impl std::fmt::Display for SolveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolveError::Unavailable(m) => write!(f, "the method `{m}` is not available in this build yet"),
            SolveError::UnknownMethod(m) => write!(f, "unknown method `{m}`"),
        }
    }
}

/// The methods this build can run.
pub const AVAILABLE: &[&str] = &["greedy-offline", "greedy-online", "pso", "ga"];

/// Builds the method `name` with its options from the IR.
pub fn method(ir: &ScenarioIr, name: &str) -> Result<Box<dyn Method>, SolveError> {
    let spec = crate::sema::methods::method(name).ok_or_else(|| SolveError::UnknownMethod(name.to_string()))?;
    let opts = ir.solver.options.get(spec.name);
    let opt = |k: &str| opts.and_then(|o| o.get(k));
    // Options are filled with their defaults by the compiler; the fallback
    // here only serves IR written by hand.
    let num = |k: &str, d: f64| opt(k).map(|v| v.as_f64()).filter(|x| x.is_finite()).unwrap_or(d);
    match spec.name {
        "greedy-offline" => {
            let split = match opt("split").map(|v| v.as_str()) {
                Some("nearest") => greedy_offline::Split::Nearest,
                _ => greedy_offline::Split::Lanes,
            };
            Ok(Box::new(greedy_offline::GreedyOffline { split }))
        }
        "greedy-online" => {
            Ok(Box::new(greedy_online::GreedyOnline { headings_tried: num("headings_tried", 8.0) as usize }))
        }
        "pso" => Ok(Box::new(pso::Pso {
            particles: num("particles", 40.0) as usize,
            iterations: num("iterations", 150.0) as usize,
            inertia: num("inertia", 0.72),
            cognitive: num("cognitive", 1.49),
            social: num("social", 1.49),
            miss_penalty: num("miss_penalty", 1e5),
            progress: None,
        })),
        "ga" => Ok(Box::new(ga::Ga {
            population: num("population", 60.0) as usize,
            generations: num("generations", 150.0) as usize,
            crossover: num("crossover", 0.9),
            mutation: num("mutation", 0.2),
            tournament: num("tournament", 3.0) as usize,
            elite: num("elite", 2.0) as usize,
            miss_penalty: num("miss_penalty", 1e5),
            progress: None,
        })),
        other => Err(SolveError::Unavailable(other.to_string())),
    }
}

/// The lower layer the scenario asks for. The compiler refuses `span` and
/// `full` in a build without the `sdp` feature, so the fallback to the
/// exact reduced form only serves IR written by hand.
pub fn lower_layer(ir: &ScenarioIr) -> Box<dyn LowerLayer> {
    let l = &ir.solver.lower;
    match l.form.as_str() {
        #[cfg(feature = "sdp")]
        "full" => Box::new(FullSdr::from_tolerance(Form::MinPower, l.tolerance, l.max_iterations)),
        #[cfg(feature = "sdp")]
        "span" => {
            let mut f = FullSdr::from_tolerance(Form::MinPower, l.tolerance, l.max_iterations);
            f.span = true;
            Box::new(f)
        }
        _ => Box::new(Reduced::new(l.tolerance, l.max_iterations)),
    }
}

/// A finished solve: the verified schedule and the verifier's report.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub schedule: Schedule,
    pub report: Report,
}

/// Compiles the instance, runs `method`, records, verifies.
pub fn solve(ir: &ScenarioIr, method_name: &str) -> Result<Outcome, SolveError> {
    solve_with_progress(ir, method_name, None)
}

/// [`solve`], reporting progress to `progress`.
pub fn solve_with_progress(
    ir: &ScenarioIr,
    method_name: &str,
    progress: Option<Progress>,
) -> Result<Outcome, SolveError> {
    let inst = Instance::from_ir(ir);
    let mut m = method(ir, method_name)?;
    if let Some(p) = progress {
        m.set_progress(p);
    }
    let mut lower = lower_layer(ir);
    let sensing = {
        let sim = Sim::new(&inst);
        lower.solve(&sim.sensing_problem())
    };
    let mut sim = Sim::new(&inst);
    m.run(&mut sim, lower.as_mut());
    Ok(finish(&sim, m.name(), m.connected(), sensing))
}

/// Turns a finished simulation into a verified schedule.
pub fn finish(sim: &Sim, name: &str, connected: bool, sensing: LinkOutcome) -> Outcome {
    let mut schedule = Schedule::from_sim(sim, name, connected, sensing);
    let expected = InstanceData::from_instance(sim.inst);
    let report = verify::verify_unstamped(&schedule, Some(&expected));
    verify::stamp(&mut schedule, &report);
    Outcome { schedule, report }
}

/// The largest horizontal distance at which `device` is collectable from
/// flight altitude without interference, with SNR `margin` (linear) to spare.
pub fn collection_radius(inst: &Instance, device: usize, margin: f64) -> f64 {
    let d = &inst.devices[device];
    let ok = |r: f64| {
        let q = [d.position_m[0] + r, d.position_m[1], inst.altitude_m];
        d.tx_power_w * inst.uplink.gain(q, d.position_m) / inst.md_noise_w >= inst.md_sinr_threshold * margin
    };
    if !ok(0.0) {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, 10_000.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if ok(mid) { lo = mid } else { hi = mid }
    }
    lo
}

/// Share of a device's interference-free collection radius that the
/// planners aim inside (the rest absorbs the `V tau` step).
pub const AIM: f64 = 0.8;

/// Ground position of device `i`.
pub(crate) fn ground(inst: &Instance, i: usize) -> [f64; 2] {
    let p = inst.devices[i].position_m;
    [p[0], p[1]]
}

/// Horizontal distance.
pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    libm::hypot(a[0] - b[0], a[1] - b[1])
}
