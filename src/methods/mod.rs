//! The upper layer: methods that decide trajectories and scheduling, run
//! through the simulator, and are then checked by the verifier. One file
//! per method (its `Method` impl and its builder); the search loop PSO and
//! GA share is `offline`; no method imports another. What they share sits
//! below, in `crate::plan`; what they are is the catalogue's.

pub mod chain_offline;
pub mod ga;
pub mod greedy_offline;
pub mod greedy_online;
pub mod lane_greedy;
pub mod mappo;
pub mod method;
#[cfg(feature = "milp")]
pub mod milp;
pub mod offline;
pub mod pso;
#[cfg(feature = "milp")]
pub mod shared;

pub use method::{Checkpoint, Method};

use crate::catalogue::{self, MethodSpec, Options};
use crate::ir::ScenarioIr;
use crate::isac::{LinkOutcome, LowerLayer};
use crate::model::Instance;
use crate::outcome::{MethodReport, Outcome, Progress};
use crate::schedule::{InstanceData, Schedule};
use crate::sim::Sim;
use crate::verify;

/// Why a solve could not run.
#[derive(Clone, Debug, PartialEq)]
pub enum SolveError {
    /// The method exists in the language but not in this build: its name
    /// and why (a Cargo feature, or not implemented yet).
    Unavailable(String, String),
    UnknownMethod(String),
    /// A checkpoint that does not fit the method or the instance, and why.
    Checkpoint(String),
    /// The method runs no MDP ([`mdp`]): its name.
    NoMdp(String),
}

impl std::fmt::Display for SolveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolveError::Unavailable(m, why) => write!(f, "`{m}` cannot run in this build: {why}"),
            SolveError::UnknownMethod(m) => write!(f, "unknown method `{m}`"),
            SolveError::Checkpoint(why) => write!(f, "cannot use the checkpoint: {why}"),
            SolveError::NoMdp(m) => {
                write!(f, "`{m}` runs no MDP; the environment is that of `mappo`, `drl-sc` or `lane-greedy`")
            }
        }
    }
}

/// Constructs the catalogue's method `spec` from its options; `None` when
/// this build lacks it.
fn construct(spec: &'static MethodSpec, o: &Options, ir: &ScenarioIr) -> Option<Box<dyn Method>> {
    Some(match spec.name {
        "greedy-offline" => greedy_offline::build(o),
        "greedy-online" => greedy_online::build(o),
        "chain-offline" => chain_offline::build(o),
        "pso" => pso::build(o),
        "ga" => ga::build(o),
        "lane-greedy" => lane_greedy::build(o, &ir.solver.lower),
        "mappo" | "drl-sc" => mappo::build(o, &ir.solver.lower),
        #[cfg(feature = "milp")]
        "milp" => milp::build(o, ir),
        #[cfg(feature = "milp")]
        "milp-connected" => milp::build_connected(o),
        _ => return None,
    })
}

/// Builds the method `name` with its options from the IR (defaults from
/// the catalogue).
pub fn method(ir: &ScenarioIr, name: &str) -> Result<Box<dyn Method>, SolveError> {
    let spec = catalogue::method(name).ok_or_else(|| SolveError::UnknownMethod(name.to_string()))?;
    let unavailable = || SolveError::Unavailable(spec.name.to_string(), spec.unavailable_reason().unwrap_or_default());
    if !spec.available() {
        return Err(unavailable());
    }
    construct(spec, &Options { spec, values: ir.solver.options.get(spec.name) }, ir).ok_or_else(unavailable)
}

/// The lower layer the scenario asks for ([`crate::isac::select`]).
pub fn lower_layer(ir: &ScenarioIr) -> Box<dyn LowerLayer + Send> {
    crate::isac::select::lower_layer(&ir.solver.lower)
}

/// Compiles the instance, runs `method`, records, verifies.
pub fn solve(ir: &ScenarioIr, method_name: &str) -> Result<Outcome, SolveError> {
    solve_with(ir, method_name, None, None)
}

/// [`solve`], reporting progress to `progress` and starting from
/// `checkpoint` (for the learning methods). The method flies the instance
/// on its own hardware ([`MethodSpec::flown`]).
pub fn solve_with(
    ir: &ScenarioIr,
    method_name: &str,
    progress: Option<Progress>,
    checkpoint: Option<&Checkpoint>,
) -> Result<Outcome, SolveError> {
    let spec = catalogue::method(method_name).ok_or_else(|| SolveError::UnknownMethod(method_name.to_string()))?;
    let ir = &spec.flown(ir);
    let inst = Instance::from_ir(ir);
    let mut m = method(ir, spec.name)?;
    if let Some(p) = progress {
        m.set_progress(p);
    }
    if let Some(c) = checkpoint {
        let key = mappo::checkpoint::learn_key(ir, spec.name);
        m.set_checkpoint(&inst, c, &key).map_err(SolveError::Checkpoint)?;
    }
    Ok(run_built(ir, &inst, spec, m.as_mut()))
}

/// Runs the built method `m` of `spec` on `inst` (the instance of `ir` as
/// the method flies it), records and verifies.
pub fn run_built(ir: &ScenarioIr, inst: &Instance, spec: &MethodSpec, m: &mut dyn Method) -> Outcome {
    let mut lower = lower_layer(ir);
    let sensing = {
        let sim = Sim::new(inst);
        lower.solve(&sim.sensing_problem())
    };
    let mut sim = Sim::new(inst);
    let method = m.run(&mut sim, lower.as_mut());
    finish(&sim, spec, sensing, method)
}

/// The MDP of a method that runs one, as that method builds it: the
/// instance on the method's hardware ([`MethodSpec::flown`]) and the
/// environment's options from the scenario's options for it (`mappo`,
/// `drl-sc`: what `dlrc train` trains in; `lane-greedy`: what it scripts).
/// What a policy from outside dlrc (the Python binding) runs in.
#[derive(Clone, Debug)]
pub struct Mdp {
    pub spec: &'static MethodSpec,
    /// The instance on the method's hardware.
    pub ir: ScenarioIr,
    pub env: crate::env::EnvConfig,
}

/// [`Mdp`] of `method` on `ir`.
pub fn mdp(ir: &ScenarioIr, method: &str) -> Result<Mdp, SolveError> {
    let spec = catalogue::method(method).ok_or_else(|| SolveError::UnknownMethod(method.to_string()))?;
    let flown = spec.flown(ir).into_owned();
    let o = Options { spec, values: flown.solver.options.get(spec.name) };
    let env = match spec.name {
        "mappo" | "drl-sc" => mappo::train::TrainConfig::from_options(&o, flown.seed).env,
        "lane-greedy" => method::masks_config(&o, crate::env::EnvConfig::default()),
        _ => return Err(SolveError::NoMdp(spec.name.to_string())),
    };
    Ok(Mdp { spec, ir: flown, env })
}

/// The verified schedule of an episode flown elsewhere (an environment of
/// [`mdp`] driven by a policy outside dlrc): its simulator actions, one
/// per UAV per slot, replayed on a fresh simulator of `mdp`'s instance,
/// recorded under `mdp`'s method (so that it is verified against what
/// that method must meet), with `report` as its method report.
pub fn fly_plan(mdp: &Mdp, plan: &[Vec<crate::sim::Action>], report: MethodReport) -> Outcome {
    let inst = Instance::from_ir(&mdp.ir);
    let mut lower = lower_layer(&mdp.ir);
    let sensing = lower.solve(&Sim::new(&inst).sensing_problem());
    let mut sim = Sim::new(&inst);
    method::replay(&mut sim, lower.as_mut(), plan);
    finish(&sim, mdp.spec, sensing, report)
}

/// Turns a finished simulation into a verified schedule.
pub fn finish(sim: &Sim, spec: &MethodSpec, sensing: LinkOutcome, mut method: MethodReport) -> Outcome {
    method.causes = crate::precheck::shortfall::causes(sim.inst, &sim.collected, &sim.arrival, spec.connected);
    let mut schedule = Schedule::from_sim(sim, spec.name, spec.connected, sensing);
    let expected = InstanceData::from_instance(sim.inst);
    let report = verify::verify_unstamped(&schedule, Some(&expected));
    verify::stamp(&mut schedule, &report);
    Outcome { schedule, report, method }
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
    fn the_catalogue_says_why_a_method_cannot_run() {
        let ir = ir();
        assert!(matches!(method(&ir, "nope"), Err(SolveError::UnknownMethod(_))));
        assert!(method(&ir, "pso-offline").is_ok());
        for spec in catalogue::METHODS {
            let built = construct(spec, &Options { spec, values: None }, &ir).is_some();
            assert_eq!(built, spec.available(), "{}: the catalogue and the builders disagree", spec.name);
        }
    }
}
