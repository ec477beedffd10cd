//! `dlrc train`: trains MAPPO on each instance of a scenario, with a
//! progress bar, and every `--every` episodes and at the end writes the
//! checkpoint (`policy.safetensors` and `state.json`), `train.csv` and the
//! convergence plot, atomically. `--resume` goes on from the checkpoint:
//! the weights are those of an uninterrupted run, bit for bit. A directory
//! that holds a training is never trained into afresh without `--force`,
//! and a checkpoint whose pieces do not belong together is refused
//! ([`super::ckpt`]).

use super::ckpt::{self, Start};
use super::io::write_atomic;
use super::{EXIT_CANNOT_RUN, EXIT_INTERRUPTED, EXIT_OK, STOP, compile_checked};
use dlrc::catalogue;
use dlrc::methods::mappo::checkpoint;
use dlrc::methods::mappo::log::{self, TrainRow};
use dlrc::methods::mappo::session::Session;
use dlrc::methods::mappo::train::{AdvantageKind, EpisodeStats};
use dlrc::outcome::{MethodReport, Series};
use std::io::IsTerminal;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// The arguments of `dlrc train`.
pub struct TrainArgs {
    pub file: PathBuf,
    pub out: PathBuf,
    pub episodes: Option<u64>,
    pub seed: Option<u64>,
    /// `--resume` or `--force` (neither: [`Start::Fresh`]).
    pub start: Start,
    pub every: u64,
    /// Independent learner seeds (`DIR/seed-k` each, and the band plot).
    pub seeds: u64,
    /// `mappo` or `drl-sc` (an alias is resolved).
    pub method: String,
    /// `--backend` and `--device`: the method's options of those names.
    pub backend: Option<String>,
    pub device: Option<String>,
    pub set: Vec<String>,
}

/// A train.csv row's column `name` as a number, if it has one (the
/// curves' reader; every column is read by its name).
fn column(r: &TrainRow, name: &str) -> Option<f64> {
    match name {
        "reward" => r.reward,
        "value_loss" => r.value_loss,
        _ => None,
    }
    .filter(|x| x.is_finite())
}

/// One seed's curves, per episode: the smoothed reward and value loss,
/// and the energy of the last greedy run at or before the episode.
pub(super) struct Curves {
    reward: Vec<[f64; 2]>,
    value_loss: Vec<[f64; 2]>,
    greedy_j: Vec<[f64; 2]>,
    /// The sampled episodes' energy as it would be flown (20-episode mean).
    sampled_j: Vec<[f64; 2]>,
}

/// Which of [`Curves`] a band plots.
#[derive(Clone, Copy)]
pub(super) enum Curve {
    Reward,
    ValueLoss,
    GreedyEnergy,
    SampledEnergy,
}

/// Per episode row of train.csv, the last greedy run's energy (J), where
/// there has been one ([`TrainRow::greedy_energy`]).
pub(super) fn greedy_curve(rows: &[TrainRow]) -> Vec<[f64; 2]> {
    rows.iter().filter_map(|r| Some([r.episode as f64, r.greedy_energy()?])).collect()
}

/// Per episode row of train.csv, the sampled episode's energy as it would
/// be flown ([`TrainRow::episode_energy`]), unsmoothed.
pub(super) fn sampled_curve(rows: &[TrainRow]) -> Vec<[f64; 2]> {
    rows.iter().map(|r| [r.episode as f64, r.episode_energy()]).collect()
}

/// Per episode row, column `name` where it has a value ([`column`]).
fn curve_of(rows: &[TrainRow], name: &str) -> Vec<[f64; 2]> {
    rows.iter().filter_map(|r| Some([r.episode as f64, column(r, name)?])).collect()
}

/// A run's energy as it would be flown: its tour re-flown where it was
/// scored so, else its MDP flight.
fn flown_energy(s: &EpisodeStats) -> f64 {
    s.reflown.map_or(s.energy_j, |r| r.energy_j)
}

/// Moving mean over `w` points.
fn smooth(points: &[[f64; 2]], w: usize) -> Vec<[f64; 2]> {
    (0..points.len())
        .map(|i| {
            let lo = i.saturating_sub(w - 1);
            let s: f64 = points[lo..=i].iter().map(|p| p[1]).sum();
            [points[i][0], s / (i + 1 - lo) as f64]
        })
        .collect()
}

pub fn run(args: TrainArgs) -> i32 {
    let mut set = args.set.clone();
    if let Some(s) = args.seed {
        set.push(format!("seed={s}"));
    }
    let Some(spec) = catalogue::method(&args.method) else {
        errln!("error: no `{}` in the method catalogue", args.method);
        return EXIT_CANNOT_RUN;
    };
    for (option, value) in [("backend", &args.backend), ("device", &args.device)] {
        if let Some(v) = value {
            set.push(format!("solver.{}.{option}={v}", spec.name));
        }
    }
    let res = match compile_checked(&args.file, &set) {
        Ok(r) => r,
        Err(code) => return code,
    };
    if let Some(why) = res.instances.first().and_then(|ir| spec.options_unavailable(ir.solver.options.get(spec.name))) {
        errln!("error: {why}");
        return EXIT_CANNOT_RUN;
    }
    for ir in &res.instances {
        // The instance as the method flies it (drl-sc: the radar's hardware).
        let ir = &*spec.flown(ir);
        let inst = dlrc::model::Instance::from_ir(ir);
        let o = catalogue::Options { spec, values: ir.solver.options.get(spec.name) };
        let episodes = args.episodes.unwrap_or(o.int("episodes") as u64).max(1);
        let base = dlrc::runs::instance_dir(&args.out, ir);
        let label = dlrc::runs::label_of(ir);
        let seeds = args.seeds.max(1);
        let mut curves: Vec<Curves> = Vec::new();
        for k in 0..seeds {
            let dir = if seeds > 1 { base.join(format!("seed-{}", k + 1)) } else { base.clone() };
            let terminal = std::io::stderr().is_terminal();
            let bar = if terminal { indicatif::ProgressBar::new(episodes) } else { indicatif::ProgressBar::hidden() };
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} episodes {elapsed_precise} {msg}")
                    .unwrap_or(indicatif::ProgressStyle::default_bar()),
            );
            let mut last_note = Instant::now();
            let job = SeedJob {
                inst: &inst,
                options: &o,
                ir,
                seed: k,
                dir: &dir,
                title: &format!("{}: {} training", ir.scenario, spec.name),
                episodes,
                start: args.start,
                every: args.every,
            };
            let run = train_seed(&job, &mut |done, msg| {
                bar.set_position(done.min(episodes));
                bar.set_message(msg.to_string());
                if !terminal && last_note.elapsed() >= PROGRESS_EVERY {
                    last_note = Instant::now();
                    errln!("{label}: episode {done}/{episodes}: {msg}");
                }
            });
            bar.finish_and_clear();
            let run = match run {
                Ok(r) => r,
                Err(SeedError::Interrupted(at)) => {
                    errln!("interrupted at episode {at}; `dlrc train --resume` goes on from there");
                    return EXIT_INTERRUPTED;
                }
                Err(SeedError::Failed(e)) => {
                    errln!("error: {e}");
                    return EXIT_CANNOT_RUN;
                }
            };
            let reward = curve_of(&run.rows, "reward");
            let n = reward.len().clamp(1, 20);
            let last = reward.iter().rev().take(20).map(|p| p[1]).sum::<f64>() / n as f64;
            // The reward is returned (and worth printing) with `advantage
            // gae` only.
            let said = if reward.is_empty() {
                String::new()
            } else {
                format!("; mean reward of the last {n} episodes: {last:.1}")
            };
            outln!(
                "{label}: trained {} episodes ({} in this run) in {:.1} s (updates on {}){said}; best greedy run {:.0} J, {}/{} devices (after episode {}) -> {}",
                run.episodes,
                run.trained,
                run.secs,
                run.backend,
                flown_energy(&run.best.stats),
                run.best.stats.devices,
                inst.devices.len(),
                run.best.episode,
                dir.display()
            );
            curves.push(run.curves());
        }
        if seeds > 1 {
            for (name, curve, label) in [
                // The energy flown always; the reward and the value loss
                // where they are trained on (`advantage gae`).
                ("convergence", Curve::GreedyEnergy, "greedy run energy (J)"),
                ("convergence-reward", Curve::Reward, "episode reward (20-episode mean)"),
                ("convergence-value-loss", Curve::ValueLoss, "value loss (20-episode mean)"),
            ] {
                let f = band(
                    &curves,
                    curve,
                    &format!("{}: {} training over {seeds} seeds", ir.scenario, spec.name),
                    label,
                    dlrc::report::method_style(spec.name).unwrap_or(0),
                );
                if let Some(f) = f {
                    for (ext, bytes) in [("svg", f.svg.into_bytes()), ("png", f.png)] {
                        let p = base.join(format!("{name}.{ext}"));
                        if let Err(e) = write_atomic(&p, &bytes) {
                            errln!("error: cannot write {}: {e}", p.display());
                            return EXIT_CANNOT_RUN;
                        }
                    }
                }
            }
            outln!("{}: the band over {seeds} seeds -> {}", ir.scenario, base.join("convergence.svg").display());
        }
    }
    EXIT_OK
}

/// One learner seed's training, as `dlrc train` and `dlrc reproduce fig2`
/// run it: its instance, options, seed, directory and episodes.
pub(super) struct SeedJob<'a> {
    pub inst: &'a dlrc::model::Instance,
    pub options: &'a catalogue::Options<'a>,
    pub ir: &'a dlrc::ir::ScenarioIr,
    /// The learner seed's index (0-based; `seed-{k + 1}`).
    pub seed: u64,
    pub dir: &'a std::path::Path,
    pub title: &'a str,
    pub episodes: u64,
    /// Afresh, or on from the checkpoint in `dir` ([`ckpt::prepare`]).
    pub start: Start,
    /// Write the checkpoint every this many episodes (0: at the end only).
    pub every: u64,
}

/// Why a seed's training stopped early.
pub(super) enum SeedError {
    /// Ctrl-C, at this episode (the checkpoint is written).
    Interrupted(u64),
    Failed(String),
}

/// What one seed's training left: train.csv's rows and the best greedy
/// run.
pub(super) struct SeedRun {
    pub rows: Vec<TrainRow>,
    /// Episodes trained in all, and in this run.
    pub episodes: u64,
    pub trained: u64,
    pub secs: f64,
    pub backend: String,
    pub best: dlrc::methods::mappo::session::Best,
}

impl SeedRun {
    pub(super) fn curves(&self) -> Curves {
        Curves {
            reward: smooth(&curve_of(&self.rows, "reward"), 20),
            value_loss: smooth(&curve_of(&self.rows, "value_loss"), 20),
            greedy_j: greedy_curve(&self.rows),
            sampled_j: smooth(&sampled_curve(&self.rows), 20),
        }
    }
}

/// Trains one seed to `job.episodes` (from its checkpoint with
/// `job.resume`), writing the checkpoint, train.csv and the convergence
/// plot every `job.every` episodes and at the end; `progress` hears the
/// episodes done and a line of news after every iteration.
pub(super) fn train_seed(job: &SeedJob, progress: &mut dyn FnMut(u64, &str)) -> Result<SeedRun, SeedError> {
    let (ir, dir) = (job.ir, job.dir);
    let key = checkpoint::learn_key(ir, job.options.spec.name);
    let mut s = Session::new(job.inst, job.options, &ir.solver.lower, key, job.seed).map_err(SeedError::Failed)?;
    let mut rows: Vec<TrainRow> = Vec::new();
    if ckpt::prepare(dir, job.start).map_err(SeedError::Failed)? {
        let loaded = (|| -> Result<bool, String> {
            let c = ckpt::read_committed(dir, true)?;
            s.restore(&c.policy, &c.state_json)?;
            rows = ckpt::read_rows(dir, &c.state)?;
            Ok(c.legacy)
        })();
        match loaded {
            Err(e) => return Err(SeedError::Failed(format!("cannot resume from {}: {e}", dir.display()))),
            Ok(true) => errln!(
                "note: {} is an older checkpoint (`{}`) that names no digests: its policy and train.csv were not checked against its state; the next checkpoint names them",
                dir.display(),
                dlrc::methods::mappo::checkpoint::LEGACY_FORMAT
            ),
            Ok(false) => {}
        }
        errln!("resuming {} at episode {} (updates on {})", dir.display(), s.episodes(), s.trainer.backend());
    }
    progress(s.episodes(), "");
    let started = Instant::now();
    let write = |s: &Session, rows: &[TrainRow]| write_checkpoint(dir, job.title, s, rows);
    let mut failed: Option<SeedError> = None;
    s.train_to(job.episodes, |s, it| {
        let before = s.log.len().checked_sub(2).map_or(s.started_at, |p| s.log[p].episodes);
        let wall = started.elapsed().as_secs_f64();
        for e in &it.episodes {
            rows.push(TrainRow::of(e, it, s.evaluations.last(), wall, &s.cfg));
        }
        let l = s.log.last().copied();
        let best = s.evaluations.iter().map(|(_, st)| flown_energy(st)).fold(f64::INFINITY, f64::min);
        let gae = s.cfg.advantage == AdvantageKind::Gae;
        let msg = l.map_or(String::new(), |l| {
            let reward = if gae { format!("reward {:.1}, ", l.mean_reward) } else { String::new() };
            format!(
                "{reward}energy {:.0} J, devices {:.1}; best greedy run {best:.0} J",
                l.mean_energy_j, l.mean_devices
            )
        });
        progress(s.episodes(), &msg);
        if STOP.load(Ordering::SeqCst) {
            let _ = write(s, &rows);
            failed = Some(SeedError::Interrupted(s.episodes()));
            return ControlFlow::Break(());
        }
        let crossed = job.every > 0 && before / job.every != s.episodes() / job.every;
        if (crossed || s.episodes() >= job.episodes)
            && let Err(e) = write(s, &rows)
        {
            failed = Some(SeedError::Failed(format!("cannot write the checkpoint: {e}")));
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    });
    if let Some(e) = failed {
        return Err(e);
    }
    // Nothing to train (already at the target): still leave the files.
    if s.log.is_empty() {
        write(&s, &rows).map_err(|e| SeedError::Failed(format!("cannot write the checkpoint: {e}")))?;
    }
    let best = s.best().clone();
    Ok(SeedRun {
        episodes: s.episodes(),
        trained: s.episodes() - s.started_at,
        secs: started.elapsed().as_secs_f64(),
        backend: s.trainer.backend(),
        best,
        rows,
    })
}

/// How often a plain progress line is printed when standard error is not a
/// terminal (there is no bar then).
const PROGRESS_EVERY: std::time::Duration = std::time::Duration::from_secs(10);

/// The checkpoint, train.csv and the convergence plot, each atomically.
fn write_checkpoint(dir: &std::path::Path, title: &str, s: &Session, rows: &[TrainRow]) -> Result<(), String> {
    let csv = log::encode(rows)?;
    let (st, json) = s.save(&csv)?;
    let mut m = MethodReport::finished();
    // The reward and the value loss where they are trained on (`advantage
    // gae`): no panel of a quantity the learner never reads.
    for (name, y, col) in [
        ("episode reward (20-episode mean)", "reward", "reward"),
        ("value loss (20-episode mean)", "value loss", "value_loss"),
    ] {
        let c = curve_of(rows, col);
        if !c.is_empty() {
            m.history.push(Series::new(name, "episode", y, smooth(&c, 20)));
        }
    }
    // The energy panel, from the rows (so that a resumed run's curve is
    // whole): the sampled episodes' energy and the greedy runs'.
    // Each the tour re-flown where it was scored so: what would be flown.
    let sampled = sampled_curve(rows);
    let mut greedy: Vec<[f64; 2]> =
        rows.iter().filter_map(|r| Some([r.greedy_episode? as f64, r.greedy_energy()?])).collect();
    greedy.dedup_by(|a, b| a[0] == b[0]);
    m.history.push(Series::new(
        "sampled episode energy (20-episode mean)",
        "episode",
        "energy (J)",
        smooth(&sampled, 20),
    ));
    let reflown = rows.iter().any(|r| r.greedy_reflown_energy_j.is_some());
    let name = if reflown { "greedy run energy, tour re-flown" } else { "greedy run energy" };
    m.history.push(Series::new(name, "episode", "energy (J)", greedy));
    // The state last (the commit point, naming the policy and the rows by
    // their digests): a kill before it leaves the last committed
    // checkpoint, whose rows are train.csv's first ones.
    let fig = dlrc::report::convergence(title, &m);
    let mut before: Vec<(&str, &[u8])> = vec![(ckpt::TRAIN_CSV, csv.as_bytes())];
    if let Some(f) = &fig {
        before.push(("convergence.svg", f.svg.as_bytes()));
        before.push(("convergence.png", &f.png));
    }
    ckpt::write(dir, &before, &st, &json)
}

/// The mean over seeds of a curve, with the range over seeds, every 20
/// episodes (of the episodes every seed has).
pub(super) fn band(
    curves: &[Curves],
    curve: Curve,
    title: &str,
    y: &str,
    style: usize,
) -> Option<dlrc::report::Figure> {
    let s = band_series(curves, curve, "mean over seeds", style)?;
    dlrc::report::line_plot(title, "episode", y, "range over seeds", &[s])
}

/// [`band`]'s curve, named `name`, in `style` (`report::method_style`),
/// to plot beside others; `None` for a curve never recorded (the value
/// loss where no critic is trained).
pub(super) fn band_series(
    curves: &[Curves],
    curve: Curve,
    name: &str,
    style: usize,
) -> Option<dlrc::report::PlotSeries> {
    fn pick(c: &Curves, curve: Curve) -> &[[f64; 2]] {
        match curve {
            Curve::Reward => &c.reward,
            Curve::ValueLoss => &c.value_loss,
            Curve::GreedyEnergy => &c.greedy_j,
            Curve::SampledEnergy => &c.sampled_j,
        }
    }
    let pick = |c| pick(c, curve);
    let n = curves.iter().map(|c| pick(c).len()).min().unwrap_or(0);
    if n == 0 {
        return None;
    }
    let mut points = Vec::new();
    for i in (0..n).step_by(20).chain(n.checked_sub(1)) {
        let v: Vec<f64> = curves.iter().map(|c| pick(c)[i][1]).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let (lo, hi) =
            (v.iter().copied().fold(f64::INFINITY, f64::min), v.iter().copied().fold(f64::NEG_INFINITY, f64::max));
        points.push([pick(&curves[0])[i][0], mean, lo, hi]);
    }
    points.dedup_by(|a, b| a[0] == b[0]);
    if points.iter().all(|p| !p[1].is_finite()) {
        return None;
    }
    Some(dlrc::report::PlotSeries { name: name.into(), style, points, invalid: Vec::new() })
}
