//! `dlrc solve`: the run grid (`dlrc::runs`), solved on the streamed
//! runner: each run is written and printed as it finishes (in completion
//! order; the files and the comparison do not depend on it), a write
//! error is reported without stopping the other runs, and Ctrl-C stops
//! starting new runs, lets the ones in progress finish and be written, and
//! says what was completed. `--shard` runs one shard, `--merge` merges.

use super::io::{ReadError, read_bounded, read_schedule, write_atomic, write_dir_atomic};
use super::{EXIT_CANNOT_RUN, EXIT_INTERRUPTED, EXIT_OK, EXIT_VIOLATIONS, compile_checked, runner, worker_pool};
use dlrc::methods::{self, Checkpoint, SolveError};
use dlrc::model::Instance;
use dlrc::outcome::{Outcome, Progress};
use dlrc::report::{NotRun, Row};
use dlrc::runs::{self, Run, Selection};
use dlrc::schedule::InstanceData;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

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
    /// Write the comparison without the proven lower bounds.
    pub no_bound: bool,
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

impl SolveArgs {
    /// Which methods the grid runs.
    pub fn selection(&self) -> Selection {
        match (&self.method, self.compare, self.methods.len()) {
            (Some(m), ..) => Selection::One(m.clone()),
            (None, true, _) => Selection::Compare,
            (None, false, 0) => Selection::Scenario,
            (None, false, _) => Selection::Several(self.methods.clone()),
        }
    }
}

/// The checkpoint a learning run starts from, read through the bounded
/// reader; `None` without the option.
fn checkpoint_of(r: &Run) -> Result<Option<Checkpoint>, SolveError> {
    let Some(d) = r.checkpoint_dir() else { return Ok(None) };
    // The policy its state was written with (a policy file of another
    // checkpoint is refused); the directory is only read.
    let c = super::ckpt::read_committed(&d, false).map_err(SolveError::Checkpoint)?;
    Ok(Some(Checkpoint { policy: c.policy, state: c.state_json }))
}

/// The largest `run.json` read.
const MAX_RUN_RECORD_BYTES: u64 = 1 << 16;

/// Whether the run's directory already holds its finished result: its
/// `run.json`, and a `schedule.json` that parses and is this run's (a torn
/// or foreign schedule makes the shard solve the run again).
fn finished_run(r: &Run) -> bool {
    finished_schedule(r).is_ok()
}

/// The schedule of a finished run, read once: `Err` says why the run is
/// not finished (no matching `run.json`; for a schedule that parses but is
/// another run's, why).
fn finished_schedule(r: &Run) -> Result<dlrc::schedule::Schedule, Option<String>> {
    let recorded = match read_bounded(&r.dir.join("run.json"), MAX_RUN_RECORD_BYTES) {
        Ok(b) => r.is_record(&String::from_utf8_lossy(&b)),
        Err(ReadError::NotFound | ReadError::TooLarge(_) | ReadError::Other(_)) => false,
    };
    let sched = read_schedule(&r.dir.join("schedule.json")).map_err(|_| None)?;
    match foreign_schedule(r, &sched) {
        Some(why) => Err(Some(why)),
        None if recorded => Ok(sched),
        None => Err(None),
    }
}

/// Why a schedule found in a run's directory is not that run's: another
/// method's, instance's or seed's (None when it is the run's own).
fn foreign_schedule(r: &Run, s: &dlrc::schedule::Schedule) -> Option<String> {
    let (method, instance, scenario) = (r.method.name, &r.ir.instance, &r.ir.scenario);
    if s.method != method {
        return Some(format!("it holds a schedule of `{}`, not of `{method}`", s.method));
    }
    if s.scenario != *scenario || s.instance_name != *instance || s.seed != r.flown.seed {
        return Some(format!(
            "it holds a schedule of {} [{}] (seed {}), not of {scenario} [{instance}] (seed {})",
            s.scenario, s.instance_name, s.seed, r.flown.seed
        ));
    }
    None
}

/// How often a plain progress line is printed when standard error is not a
/// terminal (there is no bar then).
const PROGRESS_EVERY: Duration = Duration::from_secs(10);

/// The grid of runs of `dlrc solve`; `Err` is the exit code after the
/// message.
pub(crate) fn grid(args: &SolveArgs) -> Result<(Vec<Run>, Vec<NotRun>), i32> {
    let mut set = args.set.to_vec();
    if let Some(s) = args.seed {
        set.push(format!("seed={s}"));
    }
    let res = compile_checked(&args.file, &set)?;
    let g = runs::grid(&res.instances, &args.selection(), &args.out).map_err(|e| {
        errln!("error: {e}");
        EXIT_CANNOT_RUN
    })?;
    for (m, why) in &g.skipped {
        errln!("note: skipping {m}: {why}");
    }
    let not_run = g.skipped.iter().map(|(m, why)| NotRun { method: m.clone(), why: why.clone() }).collect();
    Ok((g.runs, not_run))
}

pub fn run(args: SolveArgs) -> i32 {
    let out = args.out.as_path();
    let (jobs, not_run) = match grid(&args) {
        Ok(j) => j,
        Err(code) => return code,
    };
    let comparison = Comparison { not_run, bound: !args.no_bound };
    // A local solve and a merge own the output directory; the shards of a
    // cluster sweep write disjoint runs into it together, unlocked.
    let _lock = match args.shard {
        Some(_) => None,
        None => match super::io::lock_output(out) {
            Ok(l) => Some(l),
            Err(e) => {
                errln!("error: {e}");
                return EXIT_CANNOT_RUN;
            }
        },
    };
    if args.merge {
        return merge(&jobs, out, &comparison);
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
        indicatif::ProgressStyle::with_template("{bar:30} {percent:>3}% {elapsed_precise}, about {eta} left {msg}")
            .unwrap_or(indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(format!("{} run{}", todo.len(), if todo.len() == 1 { "" } else { "s" }));
    let started = Instant::now();
    let mut code = EXIT_OK;
    let mut rows: Vec<Option<Row>> = vec![None; jobs.len()];
    let finished = std::cell::Cell::new(0usize);
    let (mut written, mut violated) = (0usize, false);
    let mut last_note = Instant::now();
    let task = |k: usize| {
        let j = &jobs[todo[k]];
        let t = Instant::now();
        let done = Arc::new(AtomicU64::new(0));
        let b = bar.clone();
        let report: Progress = Arc::new(move |f: f64| {
            let ticks = (f.clamp(0.0, 1.0) * 1000.0) as u64;
            let before = done.fetch_max(ticks, Ordering::Relaxed);
            if ticks > before {
                b.inc(ticks - before);
            }
        });
        report(0.0);
        let r = checkpoint_of(j)
            .and_then(|c| methods::solve_with(&j.ir, j.method.name, Some(report.clone()), c.as_ref()))
            .map(|o| (o, t.elapsed().as_secs_f64()));
        report(1.0);
        r
    };
    runner::stream(
        &pool,
        todo.len(),
        task,
        |k, r| {
            finished.set(finished.get() + 1);
            let i = todo[k];
            let j = &jobs[i];
            let (label, name) = (j.label(), j.method.name);
            let line = match r {
                Err(e) => {
                    code = code.max(EXIT_CANNOT_RUN);
                    format!("{label} {name}: {e}")
                }
                Ok((o, secs)) => match write_outputs(&j.dir, &o, &j.record(&o.method.status.label(), &o.method)) {
                    Err(e) => {
                        code = code.max(EXIT_CANNOT_RUN);
                        format!("{label} {name}: solved, but cannot write {}: {e}", j.dir.display())
                    }
                    Ok(()) => {
                        written += 1;
                        violated |= !o.report.ok();
                        rows[i] = Some(Row::of(&o.schedule, &o.report, Some(&o.method)));
                        result_line(&label, name, &o, secs, j)
                    }
                },
            };
            if terminal {
                bar.println(&line);
            } else {
                outln!("{line}");
            }
        },
        || {
            if !terminal && last_note.elapsed() >= PROGRESS_EVERY {
                last_note = Instant::now();
                // The share of the work done counts the runs in flight
                // (a learner's episodes, a search's iterations).
                // A hidden bar (no terminal) has no length: the total is
                // the runs' (it printed "300000 %" when read from the bar).
                let share = bar.position() as f64 / (1000 * todo.len()).max(1) as f64;
                let elapsed = started.elapsed().as_secs_f64();
                errln!(
                    "progress: {}/{} runs done, {:.0} % of the work, {elapsed:.0} s, {}",
                    finished.get(),
                    todo.len(),
                    100.0 * share,
                    eta(elapsed, share)
                );
            }
        },
    );
    bar.finish_and_clear();
    let finished = finished.get();
    if runner::stopped() && finished < todo.len() {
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
    if jobs.len() > 1 && written < todo.len() {
        // A comparison missing runs never replaces the last complete one.
        errln!(
            "not writing the comparison: {} of {} runs could not be solved or written",
            todo.len() - written,
            todo.len()
        );
    } else if jobs.len() > 1 {
        code = code.max(write_comparison(&jobs, rows.into_iter().flatten().collect(), out, &comparison));
        errln!("{} runs in {:.2} s", jobs.len(), started.elapsed().as_secs_f64());
    }
    code
}

/// `--merge`: the finished runs of every shard, re-verified against the
/// scenario, into the comparison a local run writes (byte for byte).
fn merge(jobs: &[Run], out: &Path, comparison: &Comparison) -> i32 {
    let mut rows = Vec::new();
    let mut missing = Vec::new();
    let mut code = EXIT_OK;
    for (i, j) in jobs.iter().enumerate() {
        let sched = match finished_schedule(j) {
            Ok(s) => s,
            Err(why) => {
                let why = why.map(|w| format!(": {w}")).unwrap_or_default();
                missing.push(format!("{} {} (run {i}, in {}){why}", j.label(), j.method.name, j.dir.display()));
                continue;
            }
        };
        let expected = InstanceData::from_instance(&dlrc::model::Instance::from_ir(&j.flown));
        let r = dlrc::verify::verify(&sched, Some(&expected));
        if !r.ok() {
            code = EXIT_VIOLATIONS;
        }
        let mut row = Row::from_schedule(&sched, &r);
        if let Ok(b) = read_bounded(&j.dir.join("run.json"), MAX_RUN_RECORD_BYTES) {
            let text = String::from_utf8_lossy(&b);
            row.run.status = Run::recorded_status(&text);
            row.run.flew = Run::recorded_flew(&text);
        }
        rows.push(row);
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
        code = code.max(write_comparison(jobs, rows, out, comparison));
    }
    code
}

/// The comparison of several runs: the proven bound once per instance and
/// hardware (when several methods are compared), then
/// comparison.{md,csv,svg}.
/// What a comparison shows beyond the runs.
struct Comparison {
    /// The methods asked for that this grid does not run.
    not_run: Vec<NotRun>,
    /// Whether to compute the proven lower bounds (`--no-bound`: not).
    bound: bool,
}

fn write_comparison(jobs: &[Run], mut rows: Vec<Row>, out: &Path, comparison: &Comparison) -> i32 {
    let mut code = EXIT_OK;
    let methods: std::collections::BTreeSet<&str> = jobs.iter().map(|j| j.method.name).collect();
    if methods.len() > 1 && cfg!(feature = "milp") && comparison.bound {
        let t = Instant::now();
        let (bounds, notes) = runs::bounds(jobs, &runner::stopped);
        if runner::stopped() {
            // Interrupted while bounding: the runs are written; the
            // comparison (which would lack bounds) is not.
            errln!("interrupted while computing the lower bounds; no comparison written (the runs are)");
            return EXIT_INTERRUPTED;
        }
        for n in notes {
            errln!("note: no lower bound: {n}");
        }
        for r in &mut rows {
            r.lower_bound = runs::bound_of(jobs, &bounds, &r.instance, &r.method).cloned();
        }
        errln!("lower bounds of {} instance-hardware pair(s) in {:.2} s", bounds.len(), t.elapsed().as_secs_f64());
        // A verified schedule below its proven bound means a defect in the
        // bound or the verifier: say so, never print it as a plain gap.
        for r in rows.iter().filter(|r| r.below_bound()) {
            errln!(
                "warning: {} {}: the verified energy {:.1} J is below the proven lower bound {:.1} J; this is a defect in dlrc (the bound or the verifier), please report it with the scenario",
                r.instance,
                r.method,
                r.energy_j,
                r.lower_bound.as_ref().map_or(f64::NAN, |b| b.value_j)
            );
        }
    }
    let scenario = jobs.first().map(|j| j.ir.scenario.clone()).unwrap_or_default();
    let dir = out.join(&scenario);
    let chart = dlrc::report::comparison(&scenario, &rows);
    let mut files: Vec<(String, Vec<u8>)> = vec![
        ("comparison.md".into(), dlrc::report::comparison_markdown(&scenario, &rows, &comparison.not_run).into_bytes()),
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

/// The time left at `share` of the work after `elapsed` seconds, at the
/// rate so far (a run that reports no fraction until it ends, as the MIP,
/// makes the estimate coarse: it says so until a tenth is done).
pub(crate) fn eta(elapsed: f64, share: f64) -> String {
    if share <= 0.0 || elapsed <= 0.0 {
        return "no estimate yet".into();
    }
    let left = elapsed * (1.0 - share.min(1.0)) / share;
    let rough = if share < 0.1 { ", rough" } else { "" };
    match left {
        l if l < 90.0 => format!("about {l:.0} s left{rough}"),
        l if l < 5400.0 => format!("about {:.0} min left{rough}", l / 60.0),
        l => format!("about {:.1} h left{rough}", l / 3600.0),
    }
}

/// What a run's verification says on its line: a disconnected method's
/// schedule that breaks links holds every constraint it has, and says that
/// its links were not kept.
pub(crate) fn verdict(ok: bool, violations: usize, connected: bool, infeasible_link_slots: usize) -> String {
    if !ok {
        format!("{violations} VIOLATIONS")
    } else if !connected && infeasible_link_slots > 0 {
        let s = if infeasible_link_slots == 1 { "" } else { "s" };
        format!("constraints hold, links not kept ({infeasible_link_slots} link-slot{s} infeasible)")
    } else {
        "all constraints hold".to_string()
    }
}

fn result_line(label: &str, method: &str, o: &Outcome, secs: f64, run: &Run) -> String {
    let sm = &o.schedule.summary;
    let mut time = sm.mission_time_s.map(|t| format!("{t} s")).unwrap_or_else(|| "unfinished".into());
    if let Some(t) = o.schedule.instance.target_s {
        let met = sm.mission_time_s.is_some_and(|m| m <= t);
        time += if met { " (target met)" } else { " (target missed)" };
    }
    let verdict =
        verdict(o.report.ok(), o.report.violations.len(), o.schedule.connected, o.report.infeasible_link_slots);
    // A run that could not finish says why, when the pre-checks know.
    let failed = !o.report.ok() || sm.mission_time_s.is_none() || sm.devices_collected < sm.devices_total;
    // The run's own causes (which MDs or UAVs, and why), then the
    // pre-checks' findings that they do not already say.
    let mut causes = if failed { o.method.causes.clone() } else { Vec::new() };
    if failed && causes.is_empty() {
        causes = dlrc::precheck::causes(&Instance::from_ir(&run.flown));
    }
    let cause = if causes.is_empty() { String::new() } else { format!("; cause: {}", causes.join("; ")) };
    let flew = o.method.flew.as_ref().map(|f| format!(", flew {f}")).unwrap_or_default();
    format!(
        "{label} {method}: {}, {time}, {}/{} devices, {verdict}{cause}{flew} ({secs:.2} s) -> {}",
        dlrc::report::kj(sm.total_energy_j),
        sm.devices_collected,
        sm.devices_total,
        run.dir.display()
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
