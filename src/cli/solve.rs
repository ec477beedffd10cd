//! `dlrc solve`, `dlrc verify` and `dlrc isac`.

use super::io::write_atomic;
use super::{compile_file, report};
use dlrc::ir::ScenarioIr;
use dlrc::schedule::{InstanceData, Schedule};
use dlrc::solve::{self, Outcome, SolveError};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

struct Job {
    ir: ScenarioIr,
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
}

pub fn run(args: SolveArgs) -> i32 {
    let SolveArgs { file, method, methods, compare, out, seed, set, threads } = args;
    let (file, out) = (file.as_path(), out.as_path());
    let mut set = set.to_vec();
    if let Some(s) = seed {
        set.push(format!("seed={s}"));
    }
    let Some(res) = compile_file(file, &set) else { return 2 };
    report(&res);
    if res.has_errors() {
        return 1;
    }
    let mut jobs = Vec::new();
    for ir in &res.instances {
        let list: Vec<String> = if let Some(m) = &method {
            vec![m.clone()]
        } else if compare {
            let (ok, later): (Vec<String>, Vec<String>) =
                ir.solver.compare.iter().cloned().partition(|m| dlrc::solve::AVAILABLE.contains(&m.as_str()));
            if !later.is_empty() && std::ptr::eq(ir, &res.instances[0]) {
                eprintln!("note: skipping {} (not available in this build yet)", later.join(", "));
            }
            ok
        } else if !methods.is_empty() {
            methods.clone()
        } else {
            vec![ir.solver.method.clone()]
        };
        for m in list {
            let Some(spec) = dlrc::sema::methods::method(&m) else {
                eprintln!(
                    "error: unknown method `{m}`; methods: {}",
                    dlrc::sema::methods::method_names().collect::<Vec<_>>().join(", ")
                );
                return 2;
            };
            let mut dir = out.join(&ir.scenario);
            let inst_dir = ir.instance_dir();
            if !inst_dir.is_empty() {
                dir = dir.join(inst_dir);
            }
            if method.is_none() && (compare || methods.len() > 1) {
                dir = dir.join(spec.name);
            }
            jobs.push(Job { ir: ir.clone(), method: spec.name.to_string(), dir });
        }
    }
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: cannot start worker threads: {e}");
            return 2;
        }
    };
    // One bar over all runs: each run owns 1000 ticks and reports its
    // fraction done (PSO and GA per iteration, the others when finished).
    let bar = indicatif::ProgressBar::new(1000 * jobs.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {percent:>3}% {elapsed_precise} {msg}")
            .unwrap_or(indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(format!("{} run{}", jobs.len(), if jobs.len() == 1 { "" } else { "s" }));
    let done: Vec<std::sync::Arc<std::sync::atomic::AtomicU64>> =
        (0..jobs.len()).map(|_| std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0))).collect();
    let started = Instant::now();
    let results: Vec<Result<(Outcome, f64), SolveError>> = pool.install(|| {
        jobs.par_iter()
            .zip(&done)
            .map(|(j, d)| {
                let t = Instant::now();
                let (b, d2) = (bar.clone(), d.clone());
                let report: solve::Progress = std::sync::Arc::new(move |f: f64| {
                    let ticks = (f.clamp(0.0, 1.0) * 1000.0) as u64;
                    let before = d2.fetch_max(ticks, std::sync::atomic::Ordering::Relaxed);
                    if ticks > before {
                        b.inc(ticks - before);
                    }
                });
                report(0.0);
                let r = solve::solve_with_progress(&j.ir, &j.method, Some(report.clone()))
                    .map(|o| (o, t.elapsed().as_secs_f64()));
                report(1.0);
                r
            })
            .collect()
    });
    bar.finish_and_clear();
    let mut code = 0;
    let mut rows: Vec<dlrc::report::Row> = Vec::new();
    for (j, r) in jobs.iter().zip(results) {
        let label = if j.ir.instance.is_empty() {
            j.ir.scenario.clone()
        } else {
            format!("{} [{}]", j.ir.scenario, j.ir.instance)
        };
        match r {
            Err(e) => {
                eprintln!("{label} {}: {e}", j.method);
                code = code.max(2);
            }
            Ok((o, secs)) => {
                if let Err(e) = write_outputs(&j.dir, &o) {
                    eprintln!("error: cannot write {}: {e}", j.dir.display());
                    return 1;
                }
                let sm = &o.schedule.summary;
                let time = sm.mission_time_s.map(|t| format!("{t} s")).unwrap_or_else(|| "unfinished".into());
                let verdict = if o.report.ok() {
                    "all constraints hold".to_string()
                } else {
                    format!("{} VIOLATIONS", o.report.violations.len())
                };
                println!(
                    "{label} {}: {:.3}e5 J, {time}, {}/{} devices, {verdict} ({:.2} s) -> {}",
                    j.method,
                    sm.total_energy_j / 1e5,
                    sm.devices_collected,
                    sm.devices_total,
                    secs,
                    j.dir.display()
                );
                if !o.report.ok() {
                    code = code.max(3);
                }
                rows.push(dlrc::report::Row::from_schedule(&o.schedule, &o.report));
            }
        }
    }
    if jobs.len() > 1 {
        let scenario = jobs.first().map(|j| j.ir.scenario.clone()).unwrap_or_default();
        let dir = out.join(&scenario);
        let files = [
            ("comparison.md", dlrc::report::comparison_markdown(&scenario, &rows)),
            ("comparison.csv", dlrc::report::comparison_csv(&rows)),
            ("comparison.svg", dlrc::report::comparison_svg(&scenario, &rows)),
        ];
        for (name, text) in files {
            if let Err(e) = write_atomic(&dir.join(name), text.as_bytes()) {
                eprintln!("error: cannot write {}: {e}", dir.join(name).display());
                return 1;
            }
        }
        eprintln!(
            "{} runs in {:.2} s; comparison in {}",
            jobs.len(),
            started.elapsed().as_secs_f64(),
            dir.join("comparison.md").display()
        );
    }
    code
}

fn write_outputs(dir: &Path, o: &Outcome) -> std::io::Result<()> {
    write_atomic(&dir.join("schedule.json"), o.schedule.to_json().as_bytes())?;
    write_atomic(&dir.join("schedule.csv"), o.schedule.to_csv().as_bytes())?;
    write_atomic(&dir.join("report.md"), dlrc::report::markdown(&o.schedule, &o.report).as_bytes())?;
    write_atomic(&dir.join("trajectory.svg"), dlrc::report::trajectory_svg(&o.schedule).as_bytes())?;
    Ok(())
}

pub fn verify(path: &Path, scenario: Option<&Path>, set: &[String]) -> i32 {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: cannot read {}: {e}", path.display());
            return 2;
        }
    };
    let sched: Schedule = match serde_json::from_str(&text) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {} is not a dlrc schedule: {e}", path.display());
            return 2;
        }
    };
    let expected = match scenario {
        None => None,
        Some(f) => {
            let Some(res) = compile_file(f, set) else { return 2 };
            report(&res);
            if res.has_errors() {
                return 1;
            }
            let Some(ir) =
                res.instances.iter().find(|i| i.scenario == sched.scenario && i.instance == sched.instance_name)
            else {
                eprintln!(
                    "error: {} has no instance `{}` of scenario `{}`",
                    f.display(),
                    sched.instance_name,
                    sched.scenario
                );
                return 1;
            };
            Some(InstanceData::from_instance(&dlrc::model::Instance::from_ir(ir)))
        }
    };
    let r = dlrc::verify::verify(&sched, expected.as_ref());
    for v in &r.violations {
        println!("violation: {v}");
    }
    if r.ok() {
        println!(
            "ok: {} ({}) satisfies every constraint: {} UAV-slots, {} link-slots checked; energy {:.1} J",
            path.display(),
            sched.method,
            r.checked_slots,
            r.checked_links,
            r.recomputed_energy_j
        );
        0
    } else {
        println!("{} violation(s)", r.violations.len());
        1
    }
}

pub fn isac(path: &Path, method: &str, out: Option<&Path>) -> i32 {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: cannot read {}: {e}", path.display());
            return 2;
        }
    };
    let parsed = match dlrc::isac::batch::parse(&text) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {}: {e}", path.display());
            return 1;
        }
    };
    let mut bad = false;
    for p in &parsed {
        if let Err(e) = p {
            eprintln!("error: {}: {e}", path.display());
            bad = true;
        }
    }
    if bad {
        return 1;
    }
    let mut lower = dlrc::isac::batch::solver(method);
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
            eprintln!("error: {e}");
            return 1;
        }
    };
    match out {
        None => {
            print!("{json}");
            0
        }
        Some(p) => match write_atomic(p, json.as_bytes()) {
            Ok(()) => 0,
            Err(e) => {
                eprintln!("error: cannot write {}: {e}", p.display());
                1
            }
        },
    }
}
