//! The run grid of `dlrc solve` (and `dlrc sweep`): every instance with
//! every method, in a fixed order that shards and the merge index into;
//! each run's flown instance (the method's hardware, computed once), its
//! directory, its key; and the comparison's proven bounds, one per
//! instance and hardware. Pure: the CLI reads and writes the files.

use crate::catalogue::{self, MethodSpec, Options};
use crate::ir::ScenarioIr;
use crate::outcome::LowerBound;
use std::path::{Path, PathBuf};

/// One run: an instance as a method flies it.
#[derive(Clone, Debug)]
pub struct Run {
    /// The scenario's instance, as compiled.
    pub ir: ScenarioIr,
    /// The instance on the method's hardware ([`MethodSpec::flown`]).
    pub flown: ScenarioIr,
    pub method: &'static MethodSpec,
    /// Where its files go.
    pub dir: PathBuf,
}

impl Run {
    pub fn new(ir: &ScenarioIr, method: &'static MethodSpec, dir: PathBuf) -> Run {
        Run { flown: method.flown(ir).into_owned(), ir: ir.clone(), method, dir }
    }

    /// The key a finished run leaves in its directory (`run.json`):
    /// scenario, instance, method and the run's fingerprint (the compiled
    /// IR with the method's options, and the dlrc version), so a shard
    /// resubmitted after a change never keeps a stale run.
    pub fn key(&self) -> String {
        let ir = &self.ir;
        format!("{}|{}|{}|{:016x}", ir.scenario, ir.instance, self.method.name, ir.run_fingerprint(self.method.name))
    }

    /// The `run.json` a finished run leaves: its key, and how the
    /// method's run ended (which a merge reports).
    pub fn record(&self, status: &str, method: &crate::outcome::MethodReport) -> String {
        let mut v = serde_json::json!({ "format": RUN_FORMAT, "key": self.key(), "status": status });
        if let Some(l) = &method.learning {
            v["learning"] = serde_json::to_value(l).unwrap_or_default();
        }
        if let Some(f) = &method.flew {
            v["flew"] = serde_json::Value::String(f.clone());
        }
        if !method.causes.is_empty() {
            v["incomplete"] = serde_json::to_value(&method.causes).unwrap_or_default();
        }
        serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
    }

    /// The status a `run.json` records ("" when it records none).
    pub fn recorded_status(text: &str) -> String {
        serde_json::from_str::<serde_json::Value>(text)
            .ok()
            .and_then(|v| v["status"].as_str().map(String::from))
            .unwrap_or_default()
    }

    /// Whose plan a `run.json` records as flown, when not the method's own.
    pub fn recorded_flew(text: &str) -> Option<String> {
        serde_json::from_str::<serde_json::Value>(text).ok().and_then(|v| v["flew"].as_str().map(String::from))
    }

    /// Whether `text` (a `run.json`) is this run's record.
    pub fn is_record(&self, text: &str) -> bool {
        serde_json::from_str::<serde_json::Value>(text).is_ok_and(|v| v["key"].as_str() == Some(self.key().as_str()))
    }

    /// `scenario [instance]`, for messages.
    pub fn label(&self) -> String {
        label_of(&self.ir)
    }

    /// The directory `solver <method> { checkpoint "DIR" }` names for this
    /// run, `DIR/<scenario>/[instance]/` as `dlrc train --out DIR` writes
    /// it (relative to the working directory, like `--out`); `None`
    /// without the option.
    pub fn checkpoint_dir(&self) -> Option<PathBuf> {
        let o = self.ir.solver.options.get(self.method.name).and_then(|o| o.get("checkpoint"));
        let dir = o.map(|v| v.as_str().to_string()).filter(|d| !d.is_empty())?;
        Some(instance_dir(Path::new(&dir), &self.ir))
    }

    /// Which hardware the run flies ("" for the scenario's own): the runs
    /// that share an instance and a hardware share a bound.
    pub fn hardware(&self) -> &'static str {
        if self.method.own_hardware() { "" } else { self.method.name }
    }
}

/// The format of `run.json`.
pub const RUN_FORMAT: &str = "dlrc-run/1";

/// `scenario [instance]`, for messages.
pub fn label_of(ir: &ScenarioIr) -> String {
    if ir.instance.is_empty() { ir.scenario.clone() } else { format!("{} [{}]", ir.scenario, ir.instance) }
}

/// `base/<scenario>/[instance]`.
pub fn instance_dir(base: &Path, ir: &ScenarioIr) -> PathBuf {
    let mut d = base.join(&ir.scenario);
    if !ir.instance_dir().is_empty() {
        d = d.join(ir.instance_dir());
    }
    d
}

/// A method a compare list names that this build cannot run, and why.
pub type Skipped = (String, String);

/// The bounds of a comparison, keyed by (instance, hardware).
pub type Bounds = Vec<((String, &'static str), LowerBound)>;

/// Which methods a grid runs.
#[derive(Clone, Debug, Default)]
pub enum Selection {
    /// The scenario's `solver { method }`.
    #[default]
    Scenario,
    /// One method (`--method`).
    One(String),
    /// Several (`--methods`).
    Several(Vec<String>),
    /// The scenario's `compare` list, less what this build lacks.
    Compare,
}

/// A built grid, and the methods the compare list names that this build
/// cannot run (with the reason).
#[derive(Clone, Debug, Default)]
pub struct Grid {
    pub runs: Vec<Run>,
    pub skipped: Vec<Skipped>,
}

/// The methods to run for one instance, canonical and each once, and those
/// skipped.
fn method_list(ir: &ScenarioIr, sel: &Selection) -> Result<(Vec<&'static MethodSpec>, Vec<Skipped>), String> {
    let mut skipped = Vec::new();
    let names: Vec<String> = match sel {
        Selection::One(m) => vec![m.clone()],
        Selection::Several(ms) => ms.clone(),
        Selection::Scenario => vec![ir.solver.method.clone()],
        Selection::Compare => {
            let mut ok = Vec::new();
            for m in &ir.solver.compare {
                match catalogue::method(m) {
                    Some(s) if s.available() => ok.push(m.clone()),
                    Some(s) => skipped.push((s.name.to_string(), s.unavailable_reason().unwrap_or_default())),
                    None => skipped.push((m.clone(), "unknown method".into())),
                }
            }
            ok
        }
    };
    let mut out: Vec<&'static MethodSpec> = Vec::new();
    for m in names {
        let Some(spec) = catalogue::method(m.trim()) else {
            return Err(format!(
                "unknown method `{m}`; methods: {}",
                catalogue::method_names().collect::<Vec<_>>().join(", ")
            ));
        };
        if out.iter().any(|s| s.name == spec.name) {
            return Err(format!("`{}` is listed twice in --methods (aliases included)", spec.name));
        }
        if let Some(why) = spec.options_unavailable(ir.solver.options.get(spec.name)) {
            return Err(why);
        }
        out.push(spec);
    }
    Ok((out, skipped))
}

/// The grid of runs over `instances`: every instance with every method
/// `sel` picks, in a fixed order, under `out`. With several methods each
/// run gets its own directory (`out/<scenario>/[instance]/<method>`).
pub fn grid(instances: &[ScenarioIr], sel: &Selection, out: &Path) -> Result<Grid, String> {
    let mut g = Grid::default();
    let per_method = matches!(sel, Selection::Compare) || matches!(sel, Selection::Several(m) if m.len() > 1);
    for (k, ir) in instances.iter().enumerate() {
        let (list, skipped) = method_list(ir, sel)?;
        if k == 0 {
            g.skipped = skipped;
        }
        for m in list {
            let mut dir = instance_dir(out, ir);
            if per_method {
                dir = dir.join(m.name);
            }
            g.runs.push(Run::new(ir, m, dir));
        }
    }
    Ok(g)
}

/// The MILP bound of an instance (as a method flies it) with the
/// scenario's `milp` options, or why there is none in this build.
pub fn bound(ir: &ScenarioIr) -> Result<LowerBound, String> {
    #[cfg(feature = "milp")]
    {
        let spec = catalogue::method("milp").ok_or("no milp in the catalogue")?;
        let o = Options { spec, values: ir.solver.options.get("milp") };
        let inst = crate::model::Instance::from_ir(ir);
        let solves = o.int("order_solves") as u64;
        let b = crate::methods::milp::bound(&inst, &crate::methods::milp::settings(&o), solves);
        let models = b.tries.iter().map(|(n, j, st)| format!("{n}: {j:.1} J ({st})")).collect::<Vec<_>>().join("; ");
        use crate::methods::milp::MipStatus;
        let n = inst.devices.len();
        // `exact` only where `check` expects every MD collectable: beside
        // a W0006 finding the relaxation's optimum is still a valid bound,
        // but no schedule is expected to meet it.
        let warned: Vec<String> = crate::precheck::check(&inst)
            .into_iter()
            .filter(|f| f.code == crate::diag::Code::Uncollectable)
            .map(|f| f.cause)
            .collect();
        let status = match b.status {
            MipStatus::Optimal if b.model == "order bound" && !warned.is_empty() => {
                format!("the relaxation's optimum, though `check` warns: {}", warned.join("; "))
            }
            MipStatus::Optimal if b.model == "order bound" => "exact".into(),
            MipStatus::Infeasible => match &b.cause {
                Some(c) => format!("infeasible: {c}"),
                None => "infeasible".into(),
            },
            MipStatus::NodeLimit if b.model == "order bound" => "order bound solve limit".into(),
            // A MIP bound, solved or not, is a relaxation over some of the
            // MDs: say over how many, never as if tight.
            MipStatus::Optimal => format!("MIP relaxation over {} of {n} MDs solved", b.devices),
            ref st => format!("MIP relaxation over {} of {n} MDs, {}", b.devices, st.name()),
        };
        Ok(LowerBound { value_j: b.lower_bound_j, status, gap: b.gap, models })
    }
    #[cfg(not(feature = "milp"))]
    {
        let _ = (ir, Options { spec: &catalogue::METHODS[0], values: None });
        Err("the bound needs the `milp` feature (rebuild with `--features milp`)".into())
    }
}

/// The bounds a comparison of `runs` needs: one per instance and hardware
/// (drl-sc's separate radar has its own, heavier, bound), in run order,
/// keyed by (instance, hardware); and a note for each that failed.
pub fn bounds(runs: &[Run], stop: &dyn Fn() -> bool) -> (Bounds, Vec<String>) {
    let mut done: Bounds = Vec::new();
    let mut tried: Vec<(String, &'static str)> = Vec::new();
    let mut notes = Vec::new();
    for r in runs {
        // Asked to stop (Ctrl-C): the bounds done so far, no more.
        if stop() {
            break;
        }
        let key = (r.ir.instance.clone(), r.hardware());
        if tried.contains(&key) {
            continue;
        }
        tried.push(key.clone());
        match bound(&r.flown) {
            Ok(b) => done.push((key, b)),
            Err(e) => notes.push(e),
        }
    }
    (done, notes)
}

/// The bound of the run that produced `row` (by its instance and method).
pub fn bound_of<'a>(runs: &[Run], bounds: &'a Bounds, instance: &str, method: &str) -> Option<&'a LowerBound> {
    let r =
        runs.iter().find(|r| (r.ir.instance == instance || r.ir.scenario == instance) && r.method.name == method)?;
    let key = (r.ir.instance.clone(), r.hardware());
    bounds.iter().find(|(k, _)| *k == key).map(|(_, b)| b)
}
