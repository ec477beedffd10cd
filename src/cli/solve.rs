//! `dlrc solve`, `dlrc verify` and `dlrc isac`.
//!
//! `solve` streams: each run is written and printed as it finishes (in
//! completion order; the files and the comparison do not depend on it), a
//! write error is reported without stopping the other runs, and Ctrl-C
//! stops starting new runs, lets the ones in progress finish and be
//! written, and says what was completed.

use super::io::{ScheduleFileError, read_schedule, read_text, write_atomic, write_dir_atomic};
use super::term;
use super::{
    EXIT_CANNOT_RUN, EXIT_INTERRUPTED, EXIT_INVALID, EXIT_OK, EXIT_VIOLATIONS, STOP, compile_file, report, worker_pool,
};
use dlrc::ir::ScenarioIr;
use dlrc::schedule::InstanceData;
use dlrc::solve::{self, Outcome, SolveError};
use rayon::prelude::*;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

pub(crate) struct Job {
    pub(crate) ir: ScenarioIr,
    method: String,
    dir: PathBuf,
}

/// The arguments of `dlrc solve`.
pub struct SolveArgs {
    pub file: PathBuf,
    pub method: Option<String>,
    pub methods: Vec<String>,
    pub compare: bool,
    pub out: PathBuf,
    pub seed: Option<u64>,
    pub set: Vec<String>,
    pub threads: Option<usize>,
    /// Run only shard `i` of `k` of the instance x method grid (`i/k`,
    /// 0-based), skipping runs already finished in `out`; no comparison.
    pub shard: Option<Shard>,
    /// Solve nothing: merge the finished runs in `out` into the comparison.
    pub merge: bool,
}

/// A shard of the run grid: runs `j` with `j % count == index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// `i/k` with `0 <= i < k`.
    pub fn parse(s: &str) -> Result<Shard, String> {
        let bad = || format!("`{s}` is not a shard: write `i/k` with 0 <= i < k, e.g. `0/8`");
        let (i, k) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) =
            (i.trim().parse::<usize>().map_err(|_| bad())?, k.trim().parse::<usize>().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    pub fn owns(&self, job: usize) -> bool {
        job % self.count == self.index
    }
}

/// The key a finished run leaves in its directory (`run.json`): scenario,
/// instance, method and the run's fingerprint (the compiled IR with the
/// method's options, and the dlrc version), so a shard resubmitted after a
/// change never keeps a stale run.
fn run_key(j: &Job) -> String {
    let name = solve::registry::method(&j.method).map_or(j.method.as_str(), |s| s.name);
    format!("{}|{}|{}|{:016x}", j.ir.scenario, j.ir.instance, j.method, j.ir.run_fingerprint(name))
}

/// The checkpoint a learning run starts from, `solver <method> {
/// checkpoint "DIR" }`: `DIR/<scenario>/[instance]/`, as `dlrc train
/// --out DIR` writes it (DIR relative to the working directory, like
/// `--out`); `None` without the option.
fn checkpoint_of(j: &Job) -> Result<Option<solve::Checkpoint>, SolveError> {
    let name = solve::registry::method(&j.method).map_or(j.method.as_str(), |s| s.name);
    let dir = j.ir.solver.options.get(name).and_then(|o| o.get("checkpoint")).map(|v| v.as_str().to_string());
    let Some(dir) = dir.filter(|d| !d.is_empty()) else { return Ok(None) };
    let mut d = PathBuf::from(dir).join(&j.ir.scenario);
    if !j.ir.instance_dir().is_empty() {
        d = d.join(j.ir.instance_dir());
    }
    let read =
        |f: &str| std::fs::read(d.join(f)).map_err(|e| SolveError::Checkpoint(format!("{}: {e}", d.join(f).display())));
    let policy = read("policy.safetensors")?;
    let state = String::from_utf8(read("state.json")?)
        .map_err(|_| SolveError::Checkpoint(format!("{}: not UTF-8", d.join("state.json").display())))?;
    Ok(Some(solve::Checkpoint { policy, state }))
}

fn run_record(j: &Job) -> String {
    serde_json::to_string_pretty(&serde_json::json!({ "format": "dlrc-run/1", "key": run_key(j) })).unwrap_or_default()
        + "\n"
}

/// Whether the run's directory already holds its finished result.
fn finished_run(j: &Job) -> bool {
    let Ok(text) = std::fs::read_to_string(j.dir.join("run.json")) else { return false };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else { return false };
    v["key"].as_str() == Some(run_key(j).as_str()) && j.dir.join("schedule.json").is_file()
}

/// How often a plain progress line is printed when standard error is not a
/// terminal (there is no bar then).
const PROGRESS_EVERY: Duration = Duration::from_secs(10);

/// The methods to run for one instance, canonical and each once.
fn method_list(ir: &ScenarioIr, args: &SolveArgs, first: bool) -> Result<Vec<&'static str>, String> {
    let names: Vec<String> = if let Some(m) = &args.method {
        vec![m.clone()]
    } else if args.compare {
        let (ok, later): (Vec<String>, Vec<String>) = ir
            .solver
            .compare
            .iter()
            .cloned()
            .partition(|m| dlrc::solve::registry::method(m).is_some_and(|s| s.available()));
        if first {
            for m in &later {
                let why = dlrc::solve::registry::method(m).and_then(|s| s.unavailable_reason()).unwrap_or_default();
                errln!("note: skipping {m}: {why}");
            }
        }
        ok
    } else if !args.methods.is_empty() {
        args.methods.clone()
    } else {
        vec![ir.solver.method.clone()]
    };
    let mut out: Vec<&'static str> = Vec::new();
    for m in names {
        let Some(spec) = dlrc::sema::methods::method(m.trim()) else {
            return Err(format!(
                "unknown method `{m}`; methods: {}",
                dlrc::sema::methods::method_names().collect::<Vec<_>>().join(", ")
            ));
        };
        if out.contains(&spec.name) {
            return Err(format!("`{}` is listed twice in --methods (aliases included)", spec.name));
        }
        if let Some(why) = spec.options_unavailable(ir.solver.options.get(spec.name)) {
            return Err(why);
        }
        out.push(spec.name);
    }
    Ok(out)
}

/// The grid of runs of `dlrc solve`: every instance with every method, in
/// a fixed order (shards and the merge index into it); `Err` is the exit
/// code after the message.
pub(crate) fn grid(args: &SolveArgs) -> Result<Vec<Job>, i32> {
    let mut set = args.set.to_vec();
    if let Some(s) = args.seed {
        set.push(format!("seed={s}"));
    }
    let res = compile_file(&args.file, &set)?;
    report(&res);
    if res.has_errors() {
        return Err(EXIT_INVALID);
    }
    let mut jobs = Vec::new();
    for (k, ir) in res.instances.iter().enumerate() {
        let list = method_list(ir, args, k == 0).map_err(|e| {
            errln!("error: {e}");
            EXIT_CANNOT_RUN
        })?;
        for m in list {
            let mut dir = args.out.join(&ir.scenario);
            let inst_dir = ir.instance_dir();
            if !inst_dir.is_empty() {
                dir = dir.join(inst_dir);
            }
            if args.method.is_none() && (args.compare || args.methods.len() > 1) {
                dir = dir.join(m);
            }
            jobs.push(Job { ir: ir.clone(), method: m.to_string(), dir });
        }
    }
    Ok(jobs)
}

pub fn run(args: SolveArgs) -> i32 {
    let out = args.out.as_path();
    let jobs = match grid(&args) {
        Ok(j) => j,
        Err(code) => return code,
    };
    if args.merge {
        return merge(&jobs, out);
    }
    // The runs this invocation does: all, or one shard's that are not
    // finished yet (a resubmitted shard loses nothing and repeats nothing).
    let mut skipped = 0usize;
    let todo: Vec<usize> = (0..jobs.len())
        .filter(|&i| match args.shard {
            None => true,
            Some(sh) if !sh.owns(i) => false,
            Some(_) if finished_run(&jobs[i]) => {
                skipped += 1;
                false
            }
            Some(_) => true,
        })
        .collect();
    let pool = match worker_pool(args.threads) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let terminal = std::io::stderr().is_terminal();
    // One bar over all runs: each run owns 1000 ticks and reports its
    // fraction done (PSO and GA per iteration, the others when finished).
    let bar =
        if terminal { indicatif::ProgressBar::new(1000 * todo.len() as u64) } else { indicatif::ProgressBar::hidden() };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {percent:>3}% {elapsed_precise} {msg}")
            .unwrap_or(indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(format!("{} run{}", todo.len(), if todo.len() == 1 { "" } else { "s" }));
    let started = Instant::now();
    let (tx, rx) = mpsc::channel::<(usize, Result<(Outcome, f64), SolveError>)>();
    let mut code = EXIT_OK;
    let mut rows: Vec<Option<dlrc::report::Row>> = vec![None; jobs.len()];
    let mut finished = 0usize;
    let mut written = 0usize;
    let mut violated = false;
    std::thread::scope(|sc| {
        let (jobs, bar, todo) = (&jobs, &bar, &todo);
        let pool = &pool;
        sc.spawn(move || {
            pool.install(|| {
                todo.par_iter().for_each_with(tx, |tx, &i| {
                    if STOP.load(Ordering::SeqCst) {
                        return;
                    }
                    let j = &jobs[i];
                    let t = Instant::now();
                    let done = Arc::new(AtomicU64::new(0));
                    let b = bar.clone();
                    let report: solve::Progress = Arc::new(move |f: f64| {
                        let ticks = (f.clamp(0.0, 1.0) * 1000.0) as u64;
                        let before = done.fetch_max(ticks, Ordering::Relaxed);
                        if ticks > before {
                            b.inc(ticks - before);
                        }
                    });
                    report(0.0);
                    let r = checkpoint_of(j)
                        .and_then(|c| solve::solve_with(&j.ir, &j.method, Some(report.clone()), c.as_ref()))
                        .map(|o| (o, t.elapsed().as_secs_f64()));
                    report(1.0);
                    let _ = tx.send((i, r));
                });
            });
        });
        let mut last_note = Instant::now();
        loop {
            let (i, r) = match rx.recv_timeout(Duration::from_millis(500)) {
                Ok(x) => x,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if !terminal && last_note.elapsed() >= PROGRESS_EVERY {
                        last_note = Instant::now();
                        errln!(
                            "progress: {finished}/{} runs done, {:.0} s",
                            todo.len(),
                            started.elapsed().as_secs_f64()
                        );
                    }
                    continue;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            };
            finished += 1;
            let j = &jobs[i];
            let label = label_of(&j.ir);
            let line = match r {
                Err(e) => {
                    code = code.max(EXIT_CANNOT_RUN);
                    format!("{label} {}: {e}", j.method)
                }
                Ok((o, secs)) => match write_outputs(&j.dir, &o, &run_record(j)) {
                    Err(e) => {
                        code = code.max(EXIT_CANNOT_RUN);
                        format!("{label} {}: solved, but cannot write {}: {e}", j.method, j.dir.display())
                    }
                    Ok(()) => {
                        written += 1;
                        violated |= !o.report.ok();
                        rows[i] = Some(dlrc::report::Row::from_schedule(&o.schedule, &o.report));
                        result_line(&label, &j.method, &o, secs, &j.dir)
                    }
                },
            };
            if terminal {
                bar.println(&line);
            } else {
                outln!("{line}");
            }
        }
    });
    bar.finish_and_clear();
    if STOP.load(Ordering::SeqCst) && finished < todo.len() {
        errln!(
            "interrupted: {finished} of {} runs completed ({written} written); {} not started; no comparison written",
            todo.len(),
            todo.len() - finished
        );
        return EXIT_INTERRUPTED;
    }
    if let Some(sh) = args.shard {
        // A shard's violations are results, not failures: the merge
        // reports them (and exits 3), so a dependent merge job still runs.
        errln!(
            "shard {}/{}: {written} run(s) written, {skipped} already finished, of {} in the grid ({:.2} s)",
            sh.index,
            sh.count,
            jobs.len(),
            started.elapsed().as_secs_f64()
        );
        return code;
    }
    if violated {
        code = code.max(EXIT_VIOLATIONS);
    }
    if jobs.len() > 1 {
        let rows: Vec<dlrc::report::Row> = rows.into_iter().flatten().collect();
        code = code.max(write_comparison(&jobs, rows, out));
        errln!("{} runs in {:.2} s", jobs.len(), started.elapsed().as_secs_f64());
    }
    code
}

fn label_of(ir: &ScenarioIr) -> String {
    if ir.instance.is_empty() { ir.scenario.clone() } else { format!("{} [{}]", ir.scenario, ir.instance) }
}

/// `--merge`: the finished runs of every shard, re-verified against the
/// scenario, into the comparison a local run writes (byte for byte).
fn merge(jobs: &[Job], out: &Path) -> i32 {
    let mut rows = Vec::new();
    let mut missing = Vec::new();
    let mut code = EXIT_OK;
    for (i, j) in jobs.iter().enumerate() {
        if !finished_run(j) {
            missing.push(format!("{} {} (run {i}, in {})", label_of(&j.ir), j.method, j.dir.display()));
            continue;
        }
        let sched = match read_schedule(&j.dir.join("schedule.json")) {
            Ok(s) => s,
            Err(ScheduleFileError::Unreadable(e) | ScheduleFileError::Malformed(e)) => {
                errln!("error: {e}");
                return EXIT_CANNOT_RUN;
            }
        };
        let expected =
            InstanceData::from_instance(&dlrc::model::Instance::from_ir(&solve::method_ir(&j.ir, &j.method)));
        let r = dlrc::verify::verify(&sched, Some(&expected));
        if !r.ok() {
            code = EXIT_VIOLATIONS;
        }
        rows.push(dlrc::report::Row::from_schedule(&sched, &r));
    }
    if !missing.is_empty() {
        errln!("error: {} of {} runs are not finished in {}:", missing.len(), jobs.len(), out.display());
        for m in missing.iter().take(20) {
            errln!("  {m}");
        }
        errln!("run the shards that own them again (`dlrc solve ... --shard i/k`; finished runs are skipped)");
        return EXIT_CANNOT_RUN;
    }
    errln!("merged {} runs", jobs.len());
    if jobs.len() > 1 {
        code = code.max(write_comparison(jobs, rows, out));
    }
    code
}

/// The hardware a method flies an instance on: "" for the scenario's own,
/// the method's name when `solve::method_ir` changes it (drl-sc's radar).
fn hardware_of(ir: &ScenarioIr, method: &str) -> String {
    match dlrc::solve::method_ir(ir, method) {
        std::borrow::Cow::Borrowed(_) => String::new(),
        std::borrow::Cow::Owned(_) => method.to_string(),
    }
}

/// The comparison of several runs: the proven bound once per instance and
/// hardware (when several methods are compared; drl-sc's separate radar
/// has its own, heavier, bound), then comparison.{md,csv,svg}.
fn write_comparison(jobs: &[Job], mut rows: Vec<dlrc::report::Row>, out: &Path) -> i32 {
    let mut code = EXIT_OK;
    let methods: std::collections::BTreeSet<&str> = jobs.iter().map(|j| j.method.as_str()).collect();
    if methods.len() > 1 && cfg!(feature = "milp") {
        let t = Instant::now();
        let mut done: Vec<((String, String), dlrc::report::LowerBound)> = Vec::new();
        for j in jobs {
            let key = (j.ir.instance.clone(), hardware_of(&j.ir, &j.method));
            if done.iter().any(|(k, _)| *k == key) {
                continue;
            }
            match instance_bound(&dlrc::solve::method_ir(&j.ir, &j.method)) {
                Ok(b) => done.push((key, b)),
                Err(e) => errln!("note: no lower bound: {e}"),
            }
        }
        for r in &mut rows {
            let key = jobs
                .iter()
                .find(|j| j.ir.instance == r.instance || j.ir.scenario == r.instance)
                .map(|j| (j.ir.instance.clone(), hardware_of(&j.ir, &r.method)));
            r.lower_bound = key.and_then(|k| done.iter().find(|(i, _)| *i == k)).map(|(_, b)| b.clone());
        }
        errln!("lower bounds of {} instance-hardware pair(s) in {:.2} s", done.len(), t.elapsed().as_secs_f64());
    }
    let scenario = jobs.first().map(|j| j.ir.scenario.clone()).unwrap_or_default();
    let dir = out.join(&scenario);
    let chart = dlrc::report::comparison(&scenario, &rows);
    let mut files: Vec<(String, Vec<u8>)> = vec![
        ("comparison.md".into(), dlrc::report::comparison_markdown(&scenario, &rows).into_bytes()),
        ("comparison.csv".into(), dlrc::report::comparison_csv(&rows).into_bytes()),
        ("comparison.svg".into(), chart.svg.into_bytes()),
        ("comparison.png".into(), chart.png),
    ];
    for (name, f) in dlrc::report::sweep_plots(&scenario, &rows) {
        files.push((format!("{name}.svg"), f.svg.into_bytes()));
        files.push((format!("{name}.png"), f.png));
    }
    for (name, bytes) in &files {
        if let Err(e) = write_atomic(&dir.join(name), bytes) {
            errln!("error: cannot write {}: {e}", dir.join(name).display());
            code = code.max(EXIT_CANNOT_RUN);
        }
    }
    errln!("comparison in {}", dir.join("comparison.md").display());
    code
}

fn result_line(label: &str, method: &str, o: &Outcome, secs: f64, dir: &Path) -> String {
    let sm = &o.schedule.summary;
    let mut time = sm.mission_time_s.map(|t| format!("{t} s")).unwrap_or_else(|| "unfinished".into());
    if let Some(t) = o.schedule.instance.target_s {
        let met = sm.mission_time_s.is_some_and(|m| m <= t);
        time += if met { " (target met)" } else { " (target missed)" };
    }
    let verdict = if o.report.ok() {
        "all constraints hold".to_string()
    } else {
        format!("{} VIOLATIONS", o.report.violations.len())
    };
    format!(
        "{label} {method}: {:.3}e5 J, {time}, {}/{} devices, {verdict} ({secs:.2} s) -> {}",
        sm.total_energy_j / 1e5,
        sm.devices_collected,
        sm.devices_total,
        dir.display()
    )
}

/// An instance's files, as one directory written atomically: the schedule
/// (JSON and CSV), the report, the trajectory plot, and the convergence
/// plot when the method recorded curves (PSO, GA).
fn write_outputs(dir: &Path, o: &Outcome, run: &str) -> std::io::Result<()> {
    let json = o.schedule.to_json();
    let csv = o.schedule.to_csv();
    let md = dlrc::report::markdown(&o.schedule, &o.report, &o.method);
    let traj = dlrc::report::trajectory(&o.schedule);
    let timeline = dlrc::report::timeline(&o.schedule);
    let title = format!("{}: {}", o.schedule.scenario, o.schedule.method);
    let conv = dlrc::report::convergence(&title, &o.method);
    let mut files: Vec<(&str, &[u8])> = vec![
        ("schedule.json", json.as_bytes()),
        ("schedule.csv", csv.as_bytes()),
        ("report.md", md.as_bytes()),
        ("trajectory.svg", traj.svg.as_bytes()),
        ("trajectory.png", traj.png.as_slice()),
        ("timeline.svg", timeline.svg.as_bytes()),
        ("timeline.png", timeline.png.as_slice()),
        ("run.json", run.as_bytes()),
    ];
    if let Some(c) = &conv {
        files.push(("convergence.svg", c.svg.as_bytes()));
        files.push(("convergence.png", c.png.as_slice()));
    }
    // A method's own files, under plain names that cannot leave the directory.
    for a in &o.method.artefacts {
        let plain = !a.name.is_empty() && !a.name.starts_with('.') && !a.name.contains(['/', '\\']);
        if plain && !files.iter().any(|(n, _)| *n == a.name) {
            files.push((a.name.as_str(), a.bytes.as_slice()));
        }
    }
    write_dir_atomic(dir, &files, &OWNED)
}

/// The files `write_outputs` may leave in a run's directory.
const OWNED: [&str; 10] = [
    "schedule.json",
    "schedule.csv",
    "report.md",
    "trajectory.svg",
    "trajectory.png",
    "timeline.svg",
    "timeline.png",
    "convergence.svg",
    "convergence.png",
    "run.json",
];

/// The MILP bound of an instance with the scenario's `milp` options, or
/// why there is none in this build.
pub fn instance_bound(ir: &ScenarioIr) -> Result<dlrc::report::LowerBound, String> {
    #[cfg(feature = "milp")]
    {
        let spec = dlrc::solve::registry::method("milp").ok_or("no milp in the registry")?;
        let o = dlrc::solve::registry::Options { spec, values: ir.solver.options.get("milp") };
        let inst = dlrc::model::Instance::from_ir(ir);
        let b = dlrc::solve::milp::bound(&inst, &dlrc::solve::milp::settings(&o));
        let models = b
            .tries
            .iter()
            .map(|(n, j, st)| format!("{n} MDs: {j:.1} J ({})", st.name()))
            .collect::<Vec<_>>()
            .join("; ");
        Ok(dlrc::report::LowerBound { value_j: b.lower_bound_j, status: b.status.name(), gap: b.gap, models })
    }
    #[cfg(not(feature = "milp"))]
    {
        let _ = ir;
        Err("the bound needs the `milp` feature (rebuild with `--features milp`)".into())
    }
}

/// `dlrc bound FILE [--method NAME]`: the proven lower bound of every
/// instance, on the hardware `method` flies it with.
pub fn bound(file: &Path, method: Option<&str>, set: &[String]) -> i32 {
    if let Some(m) = method
        && dlrc::solve::registry::method(m).is_none()
    {
        errln!(
            "error: unknown method `{m}`; methods: {}",
            dlrc::sema::methods::method_names().collect::<Vec<_>>().join(", ")
        );
        return EXIT_CANNOT_RUN;
    }
    let res = match compile_file(file, set) {
        Ok(r) => r,
        Err(code) => return code,
    };
    report(&res);
    if res.has_errors() {
        return EXIT_INVALID;
    }
    for ir in &res.instances {
        let ir = &*dlrc::solve::method_ir(ir, method.unwrap_or(""));
        let t = Instant::now();
        let label =
            if ir.instance.is_empty() { ir.scenario.clone() } else { format!("{} [{}]", ir.scenario, ir.instance) };
        let straight = dlrc::model::Instance::from_ir(ir).straight_line_bound().energy_total_j;
        match instance_bound(ir) {
            Ok(b) => outln!(
                "{label}: lower bound {:.1} J ({:.4}e5 J; MIP {}, gap {:.2e}); straight line {:.1} J ({:.2} s)\n  models: {}",
                b.value_j,
                b.value_j / 1e5,
                b.status,
                b.gap,
                straight,
                t.elapsed().as_secs_f64(),
                b.models
            ),
            Err(e) => {
                errln!("error: {e}");
                return EXIT_CANNOT_RUN;
            }
        }
    }
    EXIT_OK
}

pub fn verify(path: &Path, scenario: Option<&Path>, set: &[String]) -> i32 {
    let sched = match read_schedule(path) {
        Ok(s) => s,
        Err(ScheduleFileError::Unreadable(e)) => {
            errln!("error: {e}");
            return EXIT_CANNOT_RUN;
        }
        Err(ScheduleFileError::Malformed(e)) => {
            outln!("violation: format: {e}");
            outln!("1 violation(s)");
            return EXIT_INVALID;
        }
    };
    let expected = match scenario {
        None => None,
        Some(f) => {
            let res = match compile_file(f, set) {
                Ok(r) => r,
                Err(code) => return code,
            };
            report(&res);
            if res.has_errors() {
                return EXIT_INVALID;
            }
            let Some(ir) =
                res.instances.iter().find(|i| i.scenario == sched.scenario && i.instance == sched.instance_name)
            else {
                errln!(
                    "error: {} has no instance `{}` of scenario `{}`",
                    f.display(),
                    sched.instance_name,
                    sched.scenario
                );
                return EXIT_INVALID;
            };
            Some(InstanceData::from_instance(&dlrc::model::Instance::from_ir(&solve::method_ir(ir, &sched.method))))
        }
    };
    let r = dlrc::verify::verify(&sched, expected.as_ref());
    for v in &r.violations {
        outln!("violation: {v}");
    }
    if r.ok() {
        let kind = if r.links_required { "a connected method" } else { "a disconnected method" };
        outln!(
            "ok: {} ({}, {kind}) satisfies every constraint required of it: {} UAV-slots, {} link-slots checked; energy {:.1} J",
            path.display(),
            sched.method,
            r.checked_slots,
            r.checked_links,
            r.recomputed_energy_j
        );
        if !r.not_required.is_empty() {
            outln!(
                "not required of {}: {} ({} of {} link-slots infeasible)",
                sched.method,
                r.not_required.join("; "),
                r.infeasible_link_slots,
                r.checked_links
            );
        }
        EXIT_OK
    } else {
        outln!("{} violation(s)", r.violations.len());
        EXIT_INVALID
    }
}

pub fn isac(path: &Path, method: &str, out: Option<&Path>) -> i32 {
    let text = match read_text(path) {
        Ok(t) => t,
        Err(e) => {
            errln!("error: {e}");
            return EXIT_CANNOT_RUN;
        }
    };
    let parsed = match dlrc::isac::batch::parse(&text) {
        Ok(p) => p,
        Err(e) => {
            errln!("error: {}: {e}", path.display());
            return EXIT_INVALID;
        }
    };
    let mut bad = false;
    for p in &parsed {
        if let Err(e) = p {
            errln!("error: {}: {e}", path.display());
            bad = true;
        } else if let Ok(inst) = p {
            if let Err(e) = dlrc::isac::batch::fits(inst, method) {
                errln!("error: {}: {e}", path.display());
                bad = true;
            }
        }
    }
    if bad {
        return EXIT_INVALID;
    }
    let mut lower = match dlrc::isac::batch::solver(method) {
        Ok(l) => l,
        Err(e) => {
            errln!("error: {e}");
            return EXIT_CANNOT_RUN;
        }
    };
    let mut results = Vec::new();
    for inst in parsed.into_iter().flatten() {
        let t = Instant::now();
        let mut r = dlrc::isac::batch::solve(&inst, lower.as_mut());
        r.solve_us = t.elapsed().as_secs_f64() * 1e6;
        results.push(r);
    }
    let json = match serde_json::to_string_pretty(&results) {
        Ok(j) => j + "\n",
        Err(e) => {
            errln!("error: {e}");
            return EXIT_CANNOT_RUN;
        }
    };
    match out {
        None => {
            term::out(&json);
            EXIT_OK
        }
        Some(p) => match write_atomic(p, json.as_bytes()) {
            Ok(()) => EXIT_OK,
            Err(e) => {
                errln!("error: cannot write {}: {e}", p.display());
                EXIT_CANNOT_RUN
            }
        },
    }
}
