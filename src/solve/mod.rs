//! The upper layer: methods that decide trajectories and scheduling, run
//! through the simulator, and are then checked by the verifier.

pub mod chain_offline;
pub mod ga;
pub mod greedy_offline;
pub mod greedy_online;
pub mod links;
#[cfg(feature = "mappo")]
pub mod mappo;
#[cfg(feature = "milp")]
pub mod milp;
pub mod offline;
pub mod plan;
pub mod pso;
pub mod registry;

use crate::ir::ScenarioIr;
#[cfg(feature = "sdp")]
use crate::isac::full::{Form, FullSdr};
use crate::isac::reduced::Reduced;
use crate::isac::{LinkOutcome, LowerLayer};
use crate::model::Instance;
use crate::schedule::{InstanceData, Schedule};
use crate::sim::Sim;
use crate::verify::{self, Report};
use serde::Serialize;

/// A method of the upper layer.
pub trait Method {
    fn name(&self) -> &'static str;
    /// Keeps the inter-UAV links (the verifier then requires them).
    fn connected(&self) -> bool;
    /// Drives `sim` slot by slot until it is done, with `lower` for every
    /// link; says how it ended and what it learnt on the way.
    fn run(&mut self, sim: &mut Sim, lower: &mut dyn LowerLayer) -> MethodReport;
    /// Long-running methods report the fraction of their work done here.
    fn set_progress(&mut self, _progress: Progress) {}
    /// Starts from a trained policy (`solver mappo { checkpoint }`); `key`
    /// identifies the instance and options it must have been trained on.
    fn set_checkpoint(&mut self, _inst: &Instance, _c: &Checkpoint, _key: &str) -> Result<(), String> {
        Err(format!("`{}` takes no checkpoint", self.name()))
    }
}

/// A trained policy to start from: the bytes of the `policy.safetensors`
/// and `state.json` that `dlrc train` writes (the CLI reads them; the core
/// does no IO).
#[derive(Clone, Debug)]
pub struct Checkpoint {
    pub policy: Vec<u8>,
    pub state: String,
}

/// How a method's run ended (the schedule's verdict is the verifier's).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// The method ran to its own end.
    Finished,
    /// Its iteration budget ended the search (PSO, GA).
    IterationLimit,
    /// Its time limit ended the search.
    TimeLimit,
    /// It stopped early for a stated reason.
    GaveUp(String),
}

/// One curve a method records (e.g. best fitness per iteration).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Series {
    pub name: String,
    pub x_label: String,
    pub y_label: String,
    pub points: Vec<[f64; 2]>,
}

/// A bound a method proves or reports (e.g. a MIP's dual bound).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NamedBound {
    pub name: String,
    pub value: f64,
    pub unit: String,
}

/// A file a method wants written beside its schedule (a checkpoint, a
/// solver log); the CLI writes it into the instance directory.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Artefact {
    /// A plain file name (no directories).
    pub name: String,
    #[serde(skip)]
    pub bytes: Vec<u8>,
}

/// What a method returns besides the schedule it flew.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MethodReport {
    pub status: RunStatus,
    pub history: Vec<Series>,
    pub bounds: Vec<NamedBound>,
    pub notes: Vec<String>,
    pub artefacts: Vec<Artefact>,
}

impl MethodReport {
    pub fn finished() -> Self {
        MethodReport {
            status: RunStatus::Finished,
            history: Vec::new(),
            bounds: Vec::new(),
            notes: Vec::new(),
            artefacts: Vec::new(),
        }
    }
}

/// A progress callback: the fraction done, in `[0, 1]`.
pub type Progress = std::sync::Arc<dyn Fn(f64) + Send + Sync>;

/// Why a solve could not run.
#[derive(Clone, Debug, PartialEq)]
pub enum SolveError {
    /// The method exists in the language but not in this build: its name
    /// and why (a Cargo feature, or not implemented yet).
    Unavailable(String, String),
    UnknownMethod(String),
    /// A checkpoint that does not fit the method or the instance, and why.
    Checkpoint(String),
}

impl std::fmt::Display for SolveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolveError::Unavailable(m, why) => write!(f, "`{m}` cannot run in this build: {why}"),
            SolveError::UnknownMethod(m) => write!(f, "unknown method `{m}`"),
            SolveError::Checkpoint(why) => write!(f, "cannot use the checkpoint: {why}"),
        }
    }
}

/// Builds the method `name` with its options from the IR (defaults from
/// the registry).
pub fn method(ir: &ScenarioIr, name: &str) -> Result<Box<dyn Method>, SolveError> {
    let spec = registry::method(name).ok_or_else(|| SolveError::UnknownMethod(name.to_string()))?;
    match spec.build {
        registry::Build::Ready(build) => {
            Ok(build(&registry::Options { spec, values: ir.solver.options.get(spec.name) }))
        }
        _ => Err(SolveError::Unavailable(spec.name.to_string(), spec.unavailable_reason().unwrap_or_default())),
    }
}

/// The lower layer the scenario asks for. The compiler refuses `span` and
/// `full` in a build without the `sdp` feature, so the fallback to the
/// exact reduced form only serves IR written by hand.
pub fn lower_layer(ir: &ScenarioIr) -> Box<dyn LowerLayer + Send> {
    use crate::ir::LowerForm;
    let l = &ir.solver.lower;
    match l.form {
        #[cfg(feature = "sdp")]
        LowerForm::Full => Box::new(FullSdr::from_tolerance(Form::MinPower, l.tolerance, l.max_iterations)),
        #[cfg(feature = "sdp")]
        LowerForm::Span => {
            let mut f = FullSdr::from_tolerance(Form::MinPower, l.tolerance, l.max_iterations);
            f.span = true;
            Box::new(f)
        }
        #[cfg(not(feature = "sdp"))]
        LowerForm::Full | LowerForm::Span => Box::new(Reduced::new(l.tolerance, l.max_iterations)),
        LowerForm::Reduced => Box::new(Reduced::new(l.tolerance, l.max_iterations)),
    }
}

/// A finished solve: the verified schedule, the verifier's report and the
/// method's own report.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub schedule: Schedule,
    pub report: Report,
    pub method: MethodReport,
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
    solve_with(ir, method_name, progress, None)
}

/// [`solve_with_progress`], starting from `checkpoint` (for the learning
/// methods).
pub fn solve_with(
    ir: &ScenarioIr,
    method_name: &str,
    progress: Option<Progress>,
    checkpoint: Option<&Checkpoint>,
) -> Result<Outcome, SolveError> {
    let ir = &method_ir(ir, method_name);
    let inst = Instance::from_ir(ir);
    let mut m = method(ir, method_name)?;
    if let Some(p) = progress {
        m.set_progress(p);
    }
    if let Some(c) = checkpoint {
        let key = crate::learn::checkpoint::learn_key(ir, m.name());
        m.set_checkpoint(&inst, c, &key).map_err(SolveError::Checkpoint)?;
    }
    let mut lower = lower_layer(ir);
    let sensing = {
        let sim = Sim::new(&inst);
        lower.solve(&sim.sensing_problem())
    };
    let mut sim = Sim::new(&inst);
    let method = m.run(&mut sim, lower.as_mut());
    Ok(finish(&sim, m.name(), m.connected(), sensing, method))
}

/// The scenario as the method flies it: the scenario itself, except for
/// `drl-sc` (DRL-S&C), whose separate radar changes the hardware. Its
/// array only communicates (no beampattern rows: the sensing angles go),
/// the radar's mass joins the payload and its power the circuit power
/// (`solver drl-sc { radar_mass, radar_power }`). The schedule carries
/// this instance, and is verified against it.
pub fn method_ir<'a>(ir: &'a ScenarioIr, method_name: &str) -> std::borrow::Cow<'a, ScenarioIr> {
    match registry::method(method_name) {
        Some(spec) if spec.name == "drl-sc" => {
            let o = registry::Options { spec, values: ir.solver.options.get(spec.name) };
            let mut x = ir.clone();
            x.fleet.payload_kg += o.num("radar_mass");
            x.fleet.circuit_power_w += o.num("radar_power");
            x.isac.sense_angles_rad.clear();
            std::borrow::Cow::Owned(x)
        }
        _ => std::borrow::Cow::Borrowed(ir),
    }
}

/// Turns a finished simulation into a verified schedule.
pub fn finish(sim: &Sim, name: &str, connected: bool, sensing: LinkOutcome, method: MethodReport) -> Outcome {
    let mut schedule = Schedule::from_sim(sim, name, connected, sensing);
    let expected = InstanceData::from_instance(sim.inst);
    let report = verify::verify_unstamped(&schedule, Some(&expected));
    verify::stamp(&mut schedule, &report);
    Outcome { schedule, report, method }
}

/// The search cap of [`collection_radius`]: 10 km, far beyond any uplink
/// of the readings (159 m in the suburban case); a device collectable
/// further away is given this radius.
pub const MAX_COLLECTION_RADIUS_M: f64 = 10_000.0;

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
    let (mut lo, mut hi) = (0.0, MAX_COLLECTION_RADIUS_M);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::MemoryLoader;

    fn ir() -> ScenarioIr {
        let src = "import \"std/paper/xie2026\"\nscenario t extends xie2026.baseline { fleet { uavs 2 } }\n";
        let out = crate::compile_source("t.dlr", src, &MemoryLoader::default(), &[]);
        assert!(!out.has_errors(), "{:?}", out.diagnostics);
        out.instances[0].clone()
    }

    #[test]
    fn the_registry_says_why_a_method_cannot_run() {
        let ir = ir();
        assert!(matches!(method(&ir, "nope"), Err(SolveError::UnknownMethod(_))));
        let e = method(&ir, "mappo").err().unwrap();
        assert!(matches!(e, SolveError::Unavailable(..)) && e.to_string().contains("mappo"), "{e}");
        assert_eq!(method(&ir, "pso-offline").unwrap().name(), "pso");
    }

    #[test]
    fn the_collection_radius_shrinks_with_the_margin_and_is_capped() {
        let inst = Instance::from_ir(&ir());
        let r1 = collection_radius(&inst, 0, 1.0);
        let r2 = collection_radius(&inst, 0, 2.0);
        assert!(r1 > r2 && r2 > 0.0, "{r1} {r2}");
        assert!(r1 < MAX_COLLECTION_RADIUS_M);
        assert_eq!(collection_radius(&inst, 0, 1e30), 0.0);
    }
}
