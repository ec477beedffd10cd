//! `dlrc reproduce fig2 --learners`: the paper's Fig. 2, DRL-SDR's
//! training on Table III's corridor at M = 3 (layout seed 7) over
//! [`FIG2_SEEDS`] learner seeds, each beside its frozen-policy control
//! (the same seed and run with the actor frozen), in parallel on the
//! worker pool. Each run keeps its checkpoint, train.csv and convergence
//! plot in `OUT/fig2/seed-k/` and `OUT/fig2/control-k/`, so regenerating
//! the page trains no further than the episodes asked for (`--retrain`
//! starts every run afresh). The page plots the greedy run's energy and the
//! sampled episodes' (and, with `advantage gae`, the reward), learning and
//! control each as the mean over the seeds with the range; it tabulates
//! each seed's initial, best, last and flown energy beside its control's
//! and chain-offline's and lane-greedy's schedules of the instance, and
//! states learning's share of the gain.

use super::ckpt::Start;
use super::io::write_atomic;
use super::train::{Curve, SeedError, SeedJob, SeedRun, band_series, train_seed};
use super::{EXIT_CANNOT_RUN, EXIT_INTERRUPTED, EXIT_OK};
use dlrc::catalogue;
use dlrc::methods::mappo::log::TrainRow;
use dlrc::reproduce::{self, GridError, Target};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::time::Instant;

/// Learner seeds of Fig. 2.
pub const FIG2_SEEDS: u64 = 5;

/// Checkpoints are written every this many episodes (a killed run goes on
/// from the last one).
const EVERY: u64 = 200;

/// One seed's greedy runs from its train.csv rows: (episode, energy J,
/// devices, landed) per evaluation.
fn greedy_runs(rows: &[TrainRow]) -> Vec<(u64, f64, usize, usize)> {
    let mut out: Vec<(u64, f64, usize, usize)> = Vec::new();
    for r in rows {
        if let (Some(ep), Some(e), Some(d), Some(l)) =
            (r.greedy_episode, r.greedy_energy(), r.greedy_devices, r.greedy_landed)
        {
            let run = (ep, e, d, l);
            if out.last().is_none_or(|x| x.0 != run.0) {
                out.push(run);
            }
        }
    }
    out
}

/// How Fig. 2 may get its seeds' training.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Fig2Mode {
    /// Train what the checkpoints lack (`--learners`).
    Train,
    /// Every seed afresh (`--learners --retrain`).
    Retrain,
    /// Only from finished checkpoints (no `--learners`): the page is
    /// regenerated without training, or not written.
    Reuse,
}

/// The least-energy sampled episode that collected all `devices` and
/// landed all `uavs` (episode, J), from train.csv's rows.
fn sampled_best(rows: &[TrainRow], devices: usize, uavs: usize) -> Option<(u64, f64)> {
    rows.iter()
        .filter(|r| r.devices == devices && r.landed == uavs)
        .map(|r| (r.episode, r.episode_energy()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// Runs Fig. 2 and returns the page's text; `Ok(Err(why))` when `Reuse`
/// finds a seed without a finished checkpoint (or the exit code of a
/// failure).
pub fn run_fig2(
    out: &std::path::Path,
    quick: bool,
    mode: Fig2Mode,
    pool: &rayon::ThreadPool,
) -> Result<Result<(i32, String), String>, i32> {
    let retrain = mode == Fig2Mode::Retrain;
    let exp = reproduce::experiments(Target::Fig2, quick, true).into_iter().next().ok_or(EXIT_CANNOT_RUN)?;
    let (jobs, _) = match reproduce::jobs(&exp) {
        Ok(j) => j,
        Err(GridError::Compile(o)) => {
            super::report(&o);
            return Err(EXIT_CANNOT_RUN);
        }
        Err(GridError::Override(e)) => {
            errln!("error: fig2: {e}");
            return Err(EXIT_CANNOT_RUN);
        }
    };
    let Some(job) = jobs.iter().find(|j| j.method == "mappo") else {
        errln!("error: fig2: no mappo run in its grid");
        return Err(EXIT_CANNOT_RUN);
    };
    let spec = catalogue::method("mappo").ok_or(EXIT_CANNOT_RUN)?;
    let ir = &*spec.flown(&job.ir);
    let inst = dlrc::model::Instance::from_ir(ir);
    let o = catalogue::Options { spec, values: ir.solver.options.get(spec.name) };
    let episodes = (o.int("episodes") as u64).max(1);
    // Every seed twice: learning, and its frozen-policy control (the same
    // run with the actor frozen), so the page can say what learning adds
    // to the search.
    let control_ir = dlrc::methods::mappo::frozen(ir, spec.name);
    let oc = catalogue::Options { spec, values: control_ir.solver.options.get(spec.name) };
    let arms: [(&str, &dlrc::ir::ScenarioIr, &catalogue::Options); 2] =
        [("seed", ir, &o), ("control", &control_ir, &oc)];
    let dir = out.join("fig2");
    let title = format!("{}: {} training (Fig. 2)", ir.scenario, spec.name);
    if mode == Fig2Mode::Reuse {
        for (arm, arm_ir, _) in arms {
            for k in 0..FIG2_SEEDS {
                if let Err(why) = finished(&dir.join(format!("{arm}-{}", k + 1)), arm_ir, spec.name, episodes) {
                    return Ok(Err(why));
                }
            }
        }
    }
    let started = Instant::now();
    errln!(
        "fig2: {FIG2_SEEDS} learner seeds x {episodes} episodes at M = {}, each beside its frozen-policy control (checkpoints in {})",
        inst.uavs,
        dir.display()
    );
    let jobs: Vec<(usize, u64)> = (0..arms.len()).flat_map(|a| (0..FIG2_SEEDS).map(move |k| (a, k))).collect();
    let runs: Vec<Result<SeedRun, SeedError>> = pool.install(|| {
        jobs.par_iter()
            .map(|&(a, k)| {
                let (arm, arm_ir, arm_o) = arms[a];
                let d = dir.join(format!("{arm}-{}", k + 1));
                if retrain {
                    let _ = std::fs::remove_dir_all(&d);
                }
                if let Err(e) = std::fs::create_dir_all(&d) {
                    return Err(SeedError::Failed(format!("cannot create {}: {e}", d.display())));
                }
                let mut last = Instant::now();
                let mut progress = |done: u64, msg: &str| {
                    if last.elapsed().as_secs() >= 30 {
                        last = Instant::now();
                        errln!("fig2 {arm} {}: episode {done}/{episodes}: {msg}", k + 1);
                    }
                };
                let mut sj = SeedJob {
                    inst: &inst,
                    options: arm_o,
                    ir: arm_ir,
                    seed: k,
                    dir: &d,
                    title: &title,
                    episodes,
                    start: Start::Resume,
                    every: EVERY,
                };
                match train_seed(&sj, &mut progress) {
                    // A checkpoint of other options (or a torn one): afresh.
                    Err(SeedError::Failed(e)) if e.starts_with("cannot resume") && mode != Fig2Mode::Reuse => {
                        errln!("note: fig2 {arm} {}: {e}; training afresh", k + 1);
                        sj.start = Start::Force;
                        train_seed(&sj, &mut progress)
                    }
                    r => r,
                }
            })
            .collect()
    });
    let mut done: Vec<SeedRun> = Vec::new();
    for r in runs {
        match r {
            Ok(r) => done.push(r),
            Err(SeedError::Interrupted(at)) => {
                errln!("interrupted at episode {at}: the checkpoints are kept; run the same command again to go on");
                return Err(EXIT_INTERRUPTED);
            }
            Err(SeedError::Failed(e)) => {
                errln!("error: fig2: {e}");
                return Err(EXIT_CANNOT_RUN);
            }
        }
    }
    let control = done.split_off(FIG2_SEEDS as usize);
    // What learning must beat on this instance.
    let mut refs: Vec<(&str, Option<f64>)> = Vec::new();
    for m in ["lane-greedy", "chain-offline"] {
        let e =
            dlrc::methods::solve(&job.ir, m).ok().filter(|s| s.report.ok()).map(|s| s.schedule.summary.total_energy_j);
        refs.push((m, e));
    }
    let curves: Vec<_> = done.iter().map(SeedRun::curves).collect();
    let control_curves: Vec<_> = control.iter().map(SeedRun::curves).collect();
    // Trained with `refly scored`: every energy is the tour re-flown.
    let reflown = done.iter().any(|r| r.rows.iter().any(|x| x.greedy_reflown_energy_j.is_some()));
    let energy_label = if reflown { "greedy run energy, tour re-flown (J)" } else { "greedy run energy (J)" };
    let sampled_label = if reflown {
        "sampled episode energy, tour re-flown (J, 20-episode mean)"
    } else {
        "sampled episode energy (J, 20-episode mean)"
    };
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    for (name, curve, y) in [
        ("fig2-energy", Curve::GreedyEnergy, energy_label),
        ("fig2-sampled", Curve::SampledEnergy, sampled_label),
        ("fig2-reward", Curve::Reward, "episode reward (20-episode mean)"),
    ] {
        let t = format!("DRL-SDR at M = {} over {FIG2_SEEDS} learner seeds", inst.uavs);
        // Learning in DRL-SDR's (mappo's) style, as in every other figure;
        // the control in a style no method has.
        let learning = dlrc::report::method_style("mappo").unwrap_or(0);
        let series: Vec<_> = [
            (&curves, "learning", learning),
            (&control_curves, "frozen-policy control (actor_lr 0)", dlrc::report::CONTROL_STYLE),
        ]
        .into_iter()
        .filter_map(|(c, n, st)| band_series(c, curve, n, st))
        .collect();
        if let Some(f) = dlrc::report::line_plot(&t, "episode", y, "range over seeds", &series) {
            files.push((format!("{name}.svg"), f.svg.into_bytes()));
            files.push((format!("{name}.png"), f.png));
        } else {
            // No such curve (no reward under `advantage rank`): a plot of
            // an earlier run must not stay beside this page.
            for ext in ["svg", "png"] {
                let _ = std::fs::remove_file(dir.join(format!("{name}.{ext}")));
            }
        }
    }
    let mut page = String::new();
    let _ = writeln!(page, "## {}\n", Target::Fig2.title());
    let _ = writeln!(
        page,
        "`scenarios/paper/table3.dlr` at M = {} (layout seed 7), `mappo`{}, {episodes} episodes, learner \
         seeds 1 to {FIG2_SEEDS}, each trained apart (`fig2/seed-k/`: checkpoint, `train.csv`, convergence plot) and each \
         beside its frozen-policy control (`fig2/control-k/`: the same seed and run with `actor_lr 0`, so the same \
         sampling, selection, re-flight and polish with a policy that never moves). The energy is the last greedy run's \
         at or before each episode{}, what the policy would fly; the sampled energy is the mean of each 20 training \
         episodes, what the ranks are taken over.{} Lines: the mean over the seeds; bars: their range.\n",
        inst.uavs,
        if quick { " (the quick grid's network and episodes)" } else { " with its defaults" },
        if reflown { ", its tour re-flown (`refly scored`; every energy on this page is so)" } else { "" },
        if curves.iter().all(|c| band_series(std::slice::from_ref(c), Curve::Reward, "", 0).is_none()) {
            " The default `advantage rank` returns no reward, so there is no reward curve: the paper's Fig. 2 plots the \
             reward of its GAE learner."
        } else {
            " The reward is the mean of each 20 episodes."
        }
    );
    for (file, alt) in [
        ("fig2-energy", "greedy run energy"),
        ("fig2-sampled", "sampled episode energy"),
        ("fig2-reward", "episode reward"),
    ] {
        if files.iter().any(|(f, _)| *f == format!("{file}.svg")) {
            let _ = writeln!(page, "![{alt}]({file}.svg)\n");
        }
    }
    let _ = writeln!(
        page,
        "| learner seed | initial policy (greedy, episode 0) | best greedy run (episode) | last greedy run | flown (`flown best`: the best of both and the sampled episodes) | frozen-policy control, flown |"
    );
    let _ = writeln!(page, "|---|---|---|---|---|---|");
    let kj = |e: f64| format!("{:.1} kJ", e / 1e3);
    let n = inst.devices.len();
    let mut change: Vec<f64> = Vec::new();
    let (mut learned, mut frozen, mut initial) = (Vec::new(), Vec::new(), Vec::new());
    for (k, (r, c)) in done.iter().zip(&control).enumerate() {
        let g = greedy_runs(&r.rows);
        let complete = |x: &&(u64, f64, usize, usize)| x.2 == n && x.3 == inst.uavs;
        let first = g.first();
        let best = g.iter().filter(complete).min_by(|a, b| a.1.total_cmp(&b.1));
        let last = g.last();
        let cell = |x: Option<&(u64, f64, usize, usize)>, ep: bool| {
            x.map_or("-".into(), |x| {
                let miss = if x.2 < n || x.3 < inst.uavs {
                    format!(", {}/{n} MDs, {} landed", x.2, x.3)
                } else {
                    String::new()
                };
                if ep { format!("{} ({}{miss})", kj(x.1), x.0) } else { format!("{}{miss}", kj(x.1)) }
            })
        };
        if let (Some(f), Some(b)) = (first, best) {
            change.push(b.1 / f.1 - 1.0);
        }
        let fl = flown(&g, &r.rows, n, inst.uavs);
        let fc = flown(&greedy_runs(&c.rows), &c.rows, n, inst.uavs);
        if let (Some(f), Some((l, _)), Some((c, _))) = (first, &fl, &fc) {
            initial.push(f.1);
            learned.push(*l);
            frozen.push(*c);
        }
        let show = |x: &Option<(f64, String)>| {
            x.as_ref().map_or("- (no complete run)".into(), |(e, how)| format!("{} ({how})", kj(*e)))
        };
        let _ = writeln!(
            page,
            "| {} | {} | {} | {} | {} | {} |",
            k + 1,
            cell(first, false),
            cell(best, true),
            cell(last, false),
            show(&fl),
            show(&fc)
        );
    }
    let _ = writeln!(page);
    if !change.is_empty() {
        let mean = change.iter().sum::<f64>() / change.len() as f64;
        let (lo, hi) = change.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &c| (a.min(c), b.max(c)));
        let _ = writeln!(
            page,
            "Best greedy run against the initial policy: {:+.1} % on the mean over the seeds ({:+.1} to {:+.1} %).\n",
            100.0 * mean,
            100.0 * lo,
            100.0 * hi
        );
    }
    if !learned.is_empty() {
        let _ = writeln!(page, "{}\n", learning_share(&initial, &learned, &frozen));
    }
    let r: Vec<String> =
        refs.iter().map(|(m, e)| format!("`{m}` {}", e.map_or("no verified schedule".into(), kj))).collect();
    let _ = writeln!(page, "The same instance: {}.\n", r.join(", "));
    let trained: u64 = done.iter().chain(&control).map(|r| r.trained).sum();
    errln!("fig2: {trained} episodes trained in {:.1} s", started.elapsed().as_secs_f64());
    files.push(("fig2.md".into(), page.replacen("## ", "# ", 1).into_bytes()));
    for (name, body) in &files {
        let p = dir.join(name);
        if let Err(e) = write_atomic(&p, body) {
            errln!("error: cannot write {}: {e}", p.display());
            return Err(EXIT_CANNOT_RUN);
        }
    }
    errln!("fig2: {}", dir.join("fig2.md").display());
    Ok(Ok((EXIT_OK, page)))
}

/// Whether `d` holds a finished checkpoint of `ir`'s learner `method` at
/// `episodes` and today's key; else what to run.
fn finished(d: &std::path::Path, ir: &dlrc::ir::ScenarioIr, method: &str, episodes: u64) -> Result<(), String> {
    let trained = std::fs::read_to_string(d.join("train.csv"))
        .ok()
        .and_then(|t| dlrc::methods::mappo::log::decode(&t).ok()?.last().map(|r| r.episode));
    if !d.join("state.json").is_file() || trained.is_none_or(|e| e < episodes) {
        return Err(format!("{} has no finished checkpoint: `dlrc reproduce fig2 --learners` trains it", d.display()));
    }
    // A checkpoint of other options or of older code (another learner
    // revision) is not today's Fig. 2.
    let key = std::fs::read_to_string(d.join("state.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<dlrc::methods::mappo::checkpoint::State>(&t).ok())
        .map(|s| s.instance);
    if key.as_deref() != Some(dlrc::methods::mappo::checkpoint::learn_key(ir, method).as_str()) {
        return Err(format!(
            "the checkpoint in {} was trained with other options or an older learner: `dlrc reproduce fig2 --learners` retrains it",
            d.display()
        ));
    }
    Ok(())
}

/// What `flown best` flies, from a seed's rows: the better of the best
/// complete greedy run and the best complete sampled episode (from the
/// rows, so a regenerated page says the same), with which it was.
/// `greedy` is [`greedy_runs`] of the rows.
fn flown(greedy: &[(u64, f64, usize, usize)], rows: &[TrainRow], devices: usize, uavs: usize) -> Option<(f64, String)> {
    let best = greedy.iter().copied().filter(|x| x.2 == devices && x.3 == uavs).min_by(|a, b| a.1.total_cmp(&b.1));
    match (best, sampled_best(rows, devices, uavs)) {
        (Some(b), Some(e)) if e.1 < b.1 => Some((e.1, format!("sampled episode {}", e.0))),
        (Some(b), _) => Some((b.1, format!("the greedy run after episode {}", b.0))),
        (None, Some(e)) => Some((e.1, format!("sampled episode {}", e.0))),
        (None, None) => None,
    }
}

/// The sentence on learning's share: the flown energy learned and frozen
/// (means and ranges over the seeds), the gain over the initial policy of
/// each, and plainly whether learning added more than the spread.
fn learning_share(initial: &[f64], learned: &[f64], frozen: &[f64]) -> String {
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let range = |v: &[f64]| {
        (v.iter().copied().fold(f64::INFINITY, f64::min), v.iter().copied().fold(f64::NEG_INFINITY, f64::max))
    };
    let kj = |e: f64| format!("{:.2} kJ", e / 1e3);
    let (l, c, i) = (mean(learned), mean(frozen), mean(initial));
    let ((l0, l1), (c0, c1)) = (range(learned), range(frozen));
    let diffs: Vec<f64> = frozen.iter().zip(learned).map(|(c, l)| c - l).collect();
    let spread = (l1 - l0).max(c1 - c0);
    let gain = i - l;
    let share = if gain > 0.0 { format!("{:.0} %", 100.0 * (c - l) / gain) } else { "nothing (no gain)".into() };
    let verdict = if i - l.min(c) <= 1e-9 * i.abs() {
        "Neither learning nor its control flies below the initial policy's greedy run on this instance: training changed nothing that is flown.".to_string()
    } else if (c - l).abs() <= spread {
        format!(
            "Learning's effect ({}) is within the spread over the learner seeds ({}): on this instance the gain over the initial policy is the search's (sampling, selection, re-flight, polish), not learning's.",
            kj(c - l),
            kj(spread)
        )
    } else if c > l {
        format!(
            "Learning flies {} less than its control, beyond the spread over the learner seeds ({}).",
            kj(c - l),
            kj(spread)
        )
    } else {
        format!(
            "Learning flies {} more than its control, beyond the spread over the learner seeds ({}).",
            kj(l - c),
            kj(spread)
        )
    };
    format!(
        "Learning against its frozen-policy control: the run flown averages {} learned ({} to {}) and {} frozen ({} to {}) over the seeds; the initial policy's greedy run {}. Of the gain over the initial policy ({}), learning's share is {}; per seed, control minus learned: {}. {verdict}",
        kj(l),
        kj(l0),
        kj(l1),
        kj(c),
        kj(c0),
        kj(c1),
        kj(i),
        kj(gain),
        share,
        diffs.iter().map(|d| kj(*d)).collect::<Vec<_>>().join(", ")
    )
}
