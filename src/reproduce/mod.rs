//! `dlrc reproduce`: the paper's evaluation (Table III, Fig. 3, Fig. 4,
//! and Fig. 2 once DRL-SDR exists) and a sensitivity study, as
//! experiments over the shipped scenarios (`scenarios/paper/*.dlr`,
//! embedded), several layout seeds, and every method this build runs.
//!
//! This module is pure: it builds the grid of runs ([`jobs`]), runs one
//! ([`run`]), and turns the records into tables, plots and pages
//! ([`pages`]). The CLI owns the results file (JSONL, appended as each run
//! finishes, so a killed run loses nothing), the threads and the writing.

mod cannot;
pub mod controls;
pub mod gaps;
pub mod pages;
mod units;

pub use units::{run_unit, units};

use crate::catalogue as registry;
use crate::ir::ScenarioIr;
use crate::methods::{self, SolveError};
use crate::outcome::{Outcome, RunSummary};
use crate::sema::{CompileOutput, Override};
use crate::source::MemoryLoader;
use serde::{Deserialize, Serialize};

/// What `dlrc reproduce` can regenerate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Target {
    Table3,
    Fig2,
    Fig3,
    Fig4,
    Sensitivity,
}

impl Target {
    pub const ALL: [Target; 5] = [Target::Table3, Target::Fig2, Target::Fig3, Target::Fig4, Target::Sensitivity];

    pub fn name(self) -> &'static str {
        match self {
            Target::Table3 => "table3",
            Target::Fig2 => "fig2",
            Target::Fig3 => "fig3",
            Target::Fig4 => "fig4",
            Target::Sensitivity => "sensitivity",
        }
    }

    pub fn title(self) -> &'static str {
        match self {
            Target::Table3 => "Table III: energy and mission time against the number of UAVs (30 MDs, 8 dB)",
            Target::Fig2 => "Fig. 2: DRL-SDR training convergence",
            Target::Fig3 => "Fig. 3: total energy against the number of MDs (3 UAVs, 8 dB)",
            Target::Fig4 => "Fig. 4: total energy against the inter-UAV SINR threshold (3 UAVs, 30 MDs)",
            Target::Sensitivity => "Sensitivity: Fig. 4 under the other readings of the paper",
        }
    }

    pub fn parse(s: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|t| t.name() == s)
    }

    /// The method whose training curve the target needs, when it needs one.
    pub fn needs(self) -> Option<&'static str> {
        match self {
            Target::Fig2 => Some("mappo"),
            _ => None,
        }
    }
}

/// A reading of what the paper leaves open (docs/defaults.md), as overrides of
/// the baseline scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    pub name: &'static str,
    /// A few words for a figure's title (empty for the baseline).
    pub title: &'static str,
    pub doc: &'static str,
    pub overrides: &'static [&'static str],
}

/// The documented readings (docs/defaults.md).
pub const BASELINE: Reading = Reading {
    name: "baseline",
    title: "",
    doc: "the documented readings: Gamma in dBW, K = 10 dB, beta = -60 dB",
    overrides: &[],
};

/// The other readings the sensitivity page runs.
pub const READINGS: &[Reading] = &[
    BASELINE,
    Reading {
        name: "gamma-dbm",
        title: "Gamma in dBm",
        doc: "the beampattern threshold Gamma = -4 dB read as dBm (sensing is then nearly free)",
        overrides: &["isac.sense=[-10 deg, 0 deg, 10 deg] gain >= -4 dBm"],
    },
    Reading {
        name: "rician-0db",
        title: "K = 0 dB",
        doc: "Rician K = 0 dB for the inter-UAV channel (as much scattered power as line of sight)",
        overrides: &["isac.rician=0 dB"],
    },
    Reading {
        name: "beta-65db",
        title: "beta = -65 dB",
        doc: "inter-UAV reference gain beta = -65 dB (the link reach shrinks by sqrt(10^0.5), to 56 %)",
        overrides: &["isac.reference_gain=-65 dB"],
    },
];

/// The layout seeds (`devices.count.seed`, the MD placement): 7 is the
/// baseline's layout. One seed is one sample, not a result.
pub const SEEDS: &[u64] = &[7, 8, 9];
/// `--quick` runs the baseline layout alone.
pub const QUICK_SEEDS: &[u64] = &[7];

/// The methods the sensitivity page runs: the cheap deterministic ones,
/// a disconnected and two connected planners.
pub const SENSITIVITY_METHODS: &[&str] = &["greedy-offline", "greedy-online", "chain-offline"];

/// Smaller searches for `--quick` (the defaults are in docs/defaults.md).
const QUICK_SEARCH: &[&str] = &[
    "solver.pso.particles=8",
    "solver.pso.iterations=8",
    "solver.ga.population=8",
    "solver.ga.generations=8",
    // A node limit, not a clock: the quick grid gives the same bytes under
    // any load (a 5 s wall-clock limit here made a resumed reproduction
    // differ from a clean one once milp joined Fig. 4).
    "solver.milp.nodes=200",
    "solver.milp-connected.nodes=200",
    // The learners train briefly: `--quick` is a first look, not a result.
    "solver.mappo.episodes=40",
    "solver.drl-sc.episodes=40",
];

/// The shipped paper scenarios, embedded so that `dlrc reproduce` runs
/// from anywhere.
pub const TABLE3_DLR: &str = include_str!("../../scenarios/paper/table3.dlr");
pub const FIG3_DLR: &str = include_str!("../../scenarios/paper/fig3-devices.dlr");
pub const FIG4_DLR: &str = include_str!("../../scenarios/paper/fig4-sinr.dlr");

/// One experiment: a scenario, a reading, the grid and the methods.
#[derive(Clone, Debug)]
pub struct Experiment {
    pub target: Target,
    pub reading: Reading,
    /// The scenario's path in the repository (its source is embedded).
    pub scenario: &'static str,
    pub source: &'static str,
    /// The swept parameter on the x axis, and how to label it.
    pub x_param: &'static str,
    pub x_label: &'static str,
    /// `--set` overrides that shape the grid (seeds, quick sweeps).
    pub overrides: Vec<String>,
    /// The methods (canonical names), or the scenario's compare list.
    pub methods: Option<&'static [&'static str]>,
    pub quick: bool,
    /// Whether the learning methods run ([`registry::MethodSpec::learns`]).
    pub learners: bool,
}

/// The experiments behind `target`.
pub fn experiments(target: Target, quick: bool, learners: bool) -> Vec<Experiment> {
    let seeds = if quick { QUICK_SEEDS } else { SEEDS };
    let seed_sweep =
        format!("devices.count.seed=sweep [{}]", seeds.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", "));
    let mut base = vec![seed_sweep];
    if quick {
        base.extend(QUICK_SEARCH.iter().map(|s| s.to_string()));
    }
    let with = |extra: &[&str]| {
        let mut o = base.clone();
        if quick {
            o.extend(extra.iter().map(|s| s.to_string()));
        }
        o
    };
    let fig4 = |reading: Reading, methods: Option<&'static [&'static str]>, quick_grid: &[&str]| {
        let mut overrides = with(quick_grid);
        overrides.extend(reading.overrides.iter().map(|s| s.to_string()));
        Experiment {
            target,
            reading,
            scenario: "scenarios/paper/fig4-sinr.dlr",
            source: FIG4_DLR,
            x_param: "isac.sinr",
            x_label: "inter-UAV SINR threshold (dB)",
            overrides,
            methods,
            quick,
            learners,
        }
    };
    let table3 = |overrides: Vec<String>, methods: Option<&'static [&'static str]>| Experiment {
        target,
        reading: BASELINE,
        scenario: "scenarios/paper/table3.dlr",
        source: TABLE3_DLR,
        x_param: "fleet.uavs",
        x_label: "number of UAVs",
        overrides,
        methods,
        quick,
        learners,
    };
    match target {
        Target::Table3 => vec![table3(with(&["fleet.uavs=sweep [1, 3]"]), None)],
        Target::Fig3 => vec![Experiment {
            target,
            reading: BASELINE,
            scenario: "scenarios/paper/fig3-devices.dlr",
            source: FIG3_DLR,
            x_param: "devices.count",
            x_label: "number of MDs",
            overrides: with(&["devices.count=sweep [10, 50]"]),
            methods: None,
            quick,
            learners,
        }],
        Target::Fig4 => vec![fig4(BASELINE, None, &["isac.sinr=>= sweep [0 dB, 14 dB]"])],
        Target::Sensitivity => READINGS
            .iter()
            .map(|r| fig4(*r, Some(SENSITIVITY_METHODS), &["isac.sinr=>= sweep [0 dB, 8 dB, 14 dB]"]))
            .collect(),
        // DRL-SDR's training at M = 3 on Table III's corridor (layout seed
        // 7), one instance; the learner seeds are the CLI's (`dlrc
        // reproduce fig2`). Nothing without the learners.
        Target::Fig2 if !learners => Vec::new(),
        Target::Fig2 => {
            let mut overrides = vec!["devices.count.seed=7".to_string(), "fleet.uavs=3".to_string()];
            if quick {
                overrides.extend(["solver.mappo.episodes=16", "solver.mappo.hidden=16"].map(String::from));
            }
            vec![table3(overrides, Some(&["mappo"]))]
        }
    }
}

/// One run of an experiment's grid.
#[derive(Clone, Debug)]
pub struct Job {
    /// Identifies the run in the results file: target, reading, instance,
    /// method and the run's fingerprint (the compiled instance with the
    /// method's options, and the dlrc version), so a changed scenario or
    /// option is never taken for a finished run, and another method's
    /// options do not matter.
    pub key: String,
    pub target: Target,
    pub reading: &'static str,
    pub ir: ScenarioIr,
    pub method: &'static str,
    pub x: f64,
    pub seed: u64,
    /// The frozen-policy control of a learner's run (`method` with the
    /// actor frozen, [`crate::methods::mappo::frozen`]): the same search
    /// without learning, beside every learner run.
    pub control: bool,
}

impl Job {
    /// The row the run goes to: its method, or `mappo (control)`.
    pub fn label(&self) -> String {
        label(self.method, self.control)
    }
}

/// The row of `method`'s runs, or of its frozen-policy controls.
pub fn label(method: &str, control: bool) -> String {
    if control { format!("{method} (control)") } else { method.to_string() }
}

/// Why an experiment's grid could not be built.
#[derive(Debug)]
pub enum GridError {
    /// The scenario (with the experiment's overrides) does not compile.
    Compile(Box<CompileOutput>),
    /// An override is malformed (a bug in the experiment table).
    Override(String),
}

/// Compiles the experiment's scenario with its overrides.
pub fn compile(exp: &Experiment) -> Result<CompileOutput, GridError> {
    let overrides: Vec<Override> =
        exp.overrides.iter().map(|s| Override::parse(s)).collect::<Result<_, _>>().map_err(GridError::Override)?;
    let out = crate::compile_source(exp.scenario, exp.source, &MemoryLoader::default(), &overrides);
    if out.has_errors() {
        return Err(GridError::Compile(Box::new(out)));
    }
    Ok(out)
}

/// A method the experiment names that this build cannot run, and why.
pub type Skipped = (String, String);

/// The methods of `exp` that this build runs (canonical names), in the
/// scenario's order, and those it cannot (with the reason).
pub fn methods(exp: &Experiment, ir: &ScenarioIr) -> (Vec<&'static str>, Vec<Skipped>) {
    let names: Vec<String> = match exp.methods {
        Some(m) => m.iter().map(|s| s.to_string()).collect(),
        None => ir.solver.compare.clone(),
    };
    let (mut ok, mut skipped) = (Vec::new(), Vec::new());
    for n in names {
        match registry::method(&n) {
            Some(s) if s.learns() && !exp.learners => skipped
                .push((s.name.to_string(), "it trains on every instance: `dlrc reproduce --learners` runs it".into())),
            Some(s) if s.available() => {
                if !ok.contains(&s.name) {
                    ok.push(s.name)
                }
            }
            Some(s) => skipped.push((s.name.to_string(), s.unavailable_reason().unwrap_or_default())),
            None => skipped.push((n, "unknown method".into())),
        }
    }
    (ok, skipped)
}

/// Without `--learners`: the learning methods' runs of `full` (the same
/// grid with the learners) that have finished before (their keys in
/// `have`) join `jobs`, in the grid's order; a method joins only when
/// every one of its runs has, the others stay skipped. So regenerating the
/// pages shows what `--learners` trained and trains nothing.
pub fn reuse_learners(
    jobs: Vec<Job>,
    skipped: Vec<Skipped>,
    full: Vec<Job>,
    have: &std::collections::HashSet<String>,
) -> (Vec<Job>, Vec<Skipped>) {
    let reused: Vec<&'static str> = skipped
        .iter()
        .filter_map(|(m, _)| {
            let mine: Vec<&Job> = full.iter().filter(|j| j.method == m.as_str()).collect();
            (!mine.is_empty() && mine.iter().all(|j| have.contains(&j.key))).then(|| mine[0].method)
        })
        .collect();
    if reused.is_empty() {
        return (jobs, skipped);
    }
    let keep: std::collections::HashSet<&str> = jobs.iter().map(|j| j.key.as_str()).collect();
    let jobs = full.into_iter().filter(|j| keep.contains(j.key.as_str()) || reused.contains(&j.method)).collect();
    (jobs, skipped.into_iter().filter(|(m, _)| !reused.contains(&m.as_str())).collect())
}

/// The grid of an experiment: every instance (sweep point x layout seed)
/// and every method, in a fixed order.
pub fn jobs(exp: &Experiment) -> Result<(Vec<Job>, Vec<Skipped>), GridError> {
    let out = compile(exp)?;
    let mut jobs = Vec::new();
    let mut skipped = Vec::new();
    for ir in &out.instances {
        let (ms, sk) = methods(exp, ir);
        if skipped.is_empty() {
            skipped = sk;
        }
        let x = sweep_value(ir, exp.x_param).unwrap_or(f64::NAN);
        let seed = sweep_value(ir, "devices.count.seed").map(|s| s as u64).unwrap_or(0);
        for m in ms {
            // A learner's run is paired with its frozen-policy control
            // (Fig. 2 trains its own, with the learner seeds).
            let learns = registry::method(m).is_some_and(|s| s.learns()) && exp.target != Target::Fig2;
            for control in [false, true].into_iter().filter(|c| !c || learns) {
                let ir = if control { crate::methods::mappo::frozen(ir, m) } else { ir.clone() };
                let fingerprint = ir.run_fingerprint(m);
                let name = if control { format!("{m}:control") } else { m.to_string() };
                jobs.push(Job {
                    key: format!(
                        "{}|{}|{}|{name}|{fingerprint:016x}",
                        exp.target.name(),
                        exp.reading.name,
                        ir.instance
                    ),
                    target: exp.target,
                    reading: exp.reading.name,
                    ir,
                    method: m,
                    x,
                    seed,
                    control,
                });
            }
        }
    }
    Ok((jobs, skipped))
}

/// The swept value of `param` as written (dB stay dB, counts stay counts).
pub fn sweep_value(ir: &ScenarioIr, param: &str) -> Option<f64> {
    ir.sweep.iter().find(|p| p.parameter == param).map(|p| crate::report::written_number(p).0)
}

/// One finished run, as the results file stores it: where it sits in the
/// grid, and its summary (which it derefs to).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub key: String,
    pub target: Target,
    pub reading: String,
    pub x: f64,
    pub seed: u64,
    /// A learner's frozen-policy control ([`Job::control`]).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub control: bool,
    #[serde(flatten)]
    pub run: RunSummary,
    /// A checksum of the line's other fields, written with the run: a
    /// value edited by hand no longer matches, and the run is done again
    /// rather than published (it catches edits, not forgeries).
    #[serde(default)]
    pub seal: String,
}

/// The seal of a record: FNV-1a (64 bits) of its JSON line without the seal.
pub fn seal_of(r: &RunRecord) -> String {
    let mut unsealed = r.clone();
    unsealed.seal.clear();
    fnv(&serde_json::to_string(&unsealed).unwrap_or_default())
}

fn fnv(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The proven lower bound of one instance of a grid (`dlrc bound`,
/// docs/milp.md), as `<target>/bounds.jsonl` stores it: the certified
/// gaps of the pages are each run's energy against it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoundRecord {
    /// Target, reading, instance and the fingerprint of the instance with
    /// the MILP options the bound model reads (`ScenarioIr::bound_fingerprint`).
    pub key: String,
    pub instance: String,
    pub x: f64,
    pub seed: u64,
    pub lower_bound_j: f64,
    /// The MIP's status and relative gap (the bound is its dual bound).
    pub status: String,
    pub mip_gap: f64,
    /// The models tried (all MDs, separated subsets).
    pub models: String,
    #[serde(default)]
    pub seal: String,
}

impl BoundRecord {
    fn sealed(mut self) -> BoundRecord {
        self.seal.clear();
        self.seal = fnv(&serde_json::to_string(&self).unwrap_or_default());
        self
    }
}

/// One job per instance of `jobs` (its first), with the key of its bound.
pub fn bound_jobs(jobs: &[Job]) -> Vec<(String, &Job)> {
    let mut out: Vec<(String, &Job)> = Vec::new();
    for j in jobs {
        let key =
            format!("{}|{}|{}|bound|{:016x}", j.target.name(), j.reading, j.ir.instance, j.ir.bound_fingerprint());
        if !out.iter().any(|(k, _)| *k == key) {
            out.push((key, j));
        }
    }
    out
}

/// The bound of `job`'s instance (an error where this build has no MILP).
pub fn bound_record(key: &str, job: &Job) -> Result<BoundRecord, String> {
    let b = crate::runs::bound(&job.ir)?;
    Ok(BoundRecord {
        key: key.to_string(),
        instance: job.ir.instance.clone(),
        x: job.x,
        seed: job.seed,
        lower_bound_j: b.value_j,
        status: b.status,
        mip_gap: b.gap,
        models: b.models,
        seal: String::new(),
    }
    .sealed())
}

/// Parses a bounds file as [`parse_results`] does a results file.
pub fn parse_bounds(text: &str) -> Vec<BoundRecord> {
    text.lines()
        .filter_map(|l| serde_json::from_str::<BoundRecord>(l).ok())
        .filter(|b| b.clone().sealed().seal == b.seal)
        .collect()
}

/// A bound as one line of the bounds file (with its newline).
pub fn bound_line(b: &BoundRecord) -> String {
    serde_json::to_string(b).unwrap_or_default() + "\n"
}

impl RunRecord {
    /// The row the run goes to ([`Job::label`]).
    pub fn label(&self) -> String {
        label(&self.run.method, self.control)
    }
}

impl std::ops::Deref for RunRecord {
    type Target = RunSummary;
    fn deref(&self) -> &RunSummary {
        &self.run
    }
}

/// Solves and verifies one run.
pub fn run(job: &Job) -> Result<RunRecord, SolveError> {
    let o = methods::solve(&job.ir, job.method)?;
    Ok(record(job, &o))
}

/// The record of a finished run of `job`.
pub fn record(job: &Job, o: &Outcome) -> RunRecord {
    let mut r = RunRecord {
        key: job.key.clone(),
        target: job.target,
        reading: job.reading.to_string(),
        x: job.x,
        seed: job.seed,
        control: job.control,
        run: RunSummary {
            instance: job.ir.instance.clone(),
            ..RunSummary::of(&o.schedule, &o.report, Some(&o.method))
        },
        seal: String::new(),
    };
    r.seal = seal_of(&r);
    r
}

/// Parses a results file: one record per line; a line that does not parse
/// (the tail of a run killed while writing) or does not match its seal
/// (edited by hand) is dropped and counted, and its run is done again.
pub fn parse_results(text: &str) -> (Vec<RunRecord>, usize) {
    let mut bad = 0;
    let mut out = Vec::new();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        match serde_json::from_str::<RunRecord>(line) {
            Ok(r) if r.seal == seal_of(&r) => out.push(r),
            _ => bad += 1,
        }
    }
    (out, bad)
}

/// A record as one line of the results file (with its newline).
pub fn record_line(r: &RunRecord) -> String {
    serde_json::to_string(r).unwrap_or_default() + "\n"
}

/// The records of `jobs`, in the jobs' order, taken from `done` (the
/// results file, in completion order); `None` for runs not done yet.
pub fn in_job_order<'a>(jobs: &[Job], done: &'a [RunRecord]) -> Vec<Option<&'a RunRecord>> {
    let by_key: std::collections::HashMap<&str, &RunRecord> = done.iter().map(|r| (r.key.as_str(), r)).collect();
    jobs.iter().map(|j| by_key.get(j.key.as_str()).copied()).collect()
}

#[cfg(test)]
mod tests;
