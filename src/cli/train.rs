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
use dlrc::methods::mappo::session::Session;
use dlrc::methods::mappo::train::{EpisodeStats, Iteration};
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

const HEADER: &str = "episode,reward,collect,qos,energy_term,distance,terminal,value_loss,policy_loss,entropy,energy_j,devices,landed,infeasible_link_slots,wall_s,approx_kl,clip_fraction,entropy_device,entropy_heading,entropy_speed,minibatches,sampled_mean_energy_j,sampled_min_energy_j,greedy_episode,greedy_energy_j,greedy_devices,greedy_landed,reflown_energy_j,greedy_reflown_energy_j";

/// One episode's row: its own terms, then its iteration's (the update's
/// statistics, the sampled episodes' mean and least energy, and the last
/// greedy evaluation at or before the iteration's end).
fn row(e: &EpisodeStats, it: &Iteration, greedy: Option<&(u64, EpisodeStats)>, wall: f64) -> String {
    let r = &e.reward;
    let u = &it.update;
    let n = it.episodes.len().max(1) as f64;
    let mean_e = it.episodes.iter().map(|x| x.energy_j).sum::<f64>() / n;
    let min_e = it.episodes.iter().map(|x| x.energy_j).fold(f64::INFINITY, f64::min);
    // The re-flown tour's energy (`score reflown`), empty otherwise.
    let reflown = |s: &EpisodeStats| s.reflown.map_or_else(String::new, |r| r.energy_j.to_string());
    let g =
        greedy.map_or_else(|| ",,,".to_string(), |(ep, s)| format!("{ep},{},{},{}", s.energy_j, s.devices, s.landed));
    let gr = greedy.map_or_else(String::new, |(_, s)| reflown(s));
    let g = format!("{g},{},{gr}", reflown(e));
    format!(
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.3},{},{},{},{},{},{},{},{},{g}",
        e.episode,
        r.total(),
        r.collect,
        r.qos,
        r.energy,
        r.distance,
        r.terminal,
        u.value_loss,
        u.policy_loss,
        u.entropy,
        e.energy_j,
        e.devices,
        e.landed,
        e.infeasible_link_slots,
        wall,
        u.approx_kl,
        u.clip_fraction,
        u.head_entropy[0],
        u.head_entropy[1],
        u.head_entropy[2],
        u.minibatches,
        mean_e,
        min_e,
    )
}

/// Column `k` of a train.csv row ([`HEADER`]) as a number, if it has one.
pub(super) fn field(row: &str, k: usize) -> Option<f64> {
    row.split(',').nth(k).and_then(|x| x.parse::<f64>().ok())
}

/// One seed's curves, per episode: the smoothed reward and value loss,
/// and the energy of the last greedy run at or before the episode.
pub(super) struct Curves {
    reward: Vec<[f64; 2]>,
    value_loss: Vec<[f64; 2]>,
    greedy_j: Vec<[f64; 2]>,
}

/// Which of [`Curves`] a band plots.
#[derive(Clone, Copy)]
pub(super) enum Curve {
    Reward,
    ValueLoss,
    GreedyEnergy,
}

/// A train.csv row's episode energy (J): its tour re-flown where it was
/// scored so (`score reflown`, what would be flown), else its MDP flight.
pub(super) fn episode_energy(row: &str) -> Option<f64> {
    field(row, 27).or_else(|| field(row, 10))
}

/// A train.csv row's last greedy run's energy (J), re-flown where it was
/// scored so, where there has been a greedy run.
pub(super) fn greedy_energy(row: &str) -> Option<f64> {
    field(row, 23)?;
    field(row, 28).or_else(|| field(row, 24))
}

/// Per episode row of train.csv, the last greedy run's energy (J), where
/// there has been one ([`greedy_energy`]).
pub(super) fn greedy_curve(rows: &[String]) -> Vec<[f64; 2]> {
    rows.iter().filter_map(|r| Some([field(r, 0)?, greedy_energy(r)?])).collect()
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
            let last =
                run.reward.iter().rev().take(20).map(|p| p[1]).sum::<f64>() / run.reward.len().clamp(1, 20) as f64;
            outln!(
                "{label}: trained {} episodes ({} in this run) in {:.1} s (updates on {}); mean reward of the last {} episodes: {last:.1}; best greedy run {:.0} J, {}/{} devices (after episode {}) -> {}",
                run.episodes,
                run.trained,
                run.secs,
                run.backend,
                run.reward.len().clamp(1, 20),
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
                ("convergence", Curve::Reward, "episode reward (20-episode mean)"),
                ("convergence-energy", Curve::GreedyEnergy, "greedy run energy (J)"),
                ("convergence-value-loss", Curve::ValueLoss, "value loss (20-episode mean)"),
            ] {
                let f =
                    band(&curves, curve, &format!("{}: {} training over {seeds} seeds", ir.scenario, spec.name), label);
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

/// What one seed's training left: train.csv's rows, the reward and value
/// loss per episode, and the best greedy run.
pub(super) struct SeedRun {
    pub rows: Vec<String>,
    pub reward: Vec<[f64; 2]>,
    pub vloss: Vec<[f64; 2]>,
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
            reward: smooth(&self.reward, 20),
            value_loss: smooth(&self.vloss, 20),
            greedy_j: greedy_curve(&self.rows),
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
    let mut rows: Vec<String> = Vec::new();
    let mut reward: Vec<[f64; 2]> = Vec::new();
    let mut vloss: Vec<[f64; 2]> = Vec::new();
    if ckpt::prepare(dir, job.start).map_err(SeedError::Failed)? {
        let loaded = (|| -> Result<bool, String> {
            let c = ckpt::read_committed(dir, true)?;
            s.restore(&c.policy, &c.state_json)?;
            for line in ckpt::read_rows(dir, &c.state)? {
                let f: Vec<&str> = line.split(',').collect();
                let ep: f64 = f.first().and_then(|x| x.parse().ok()).unwrap_or(f64::NAN);
                reward.push([ep, f.get(1).and_then(|x| x.parse().ok()).unwrap_or(f64::NAN)]);
                vloss.push([ep, f.get(7).and_then(|x| x.parse().ok()).unwrap_or(f64::NAN)]);
                rows.push(line);
            }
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
    let write = |s: &Session, rows: &[String], reward: &[[f64; 2]], vloss: &[[f64; 2]]| {
        write_checkpoint(dir, job.title, s, rows, reward, vloss)
    };
    let mut failed: Option<SeedError> = None;
    s.train_to(job.episodes, |s, it| {
        let before = s.log.len().checked_sub(2).map_or(s.started_at, |p| s.log[p].episodes);
        let wall = started.elapsed().as_secs_f64();
        for e in &it.episodes {
            rows.push(row(e, it, s.evaluations.last(), wall));
            reward.push([e.episode as f64, e.reward.total()]);
            vloss.push([e.episode as f64, it.update.value_loss]);
        }
        let l = s.log.last().copied();
        let best = s.evaluations.iter().map(|(_, st)| flown_energy(st)).fold(f64::INFINITY, f64::min);
        let msg = l.map_or(String::new(), |l| {
            format!(
                "reward {:.1}, energy {:.0} J, devices {:.1}; best greedy run {best:.0} J",
                l.mean_reward, l.mean_energy_j, l.mean_devices
            )
        });
        progress(s.episodes(), &msg);
        if STOP.load(Ordering::SeqCst) {
            let _ = write(s, &rows, &reward, &vloss);
            failed = Some(SeedError::Interrupted(s.episodes()));
            return ControlFlow::Break(());
        }
        let crossed = job.every > 0 && before / job.every != s.episodes() / job.every;
        if (crossed || s.episodes() >= job.episodes)
            && let Err(e) = write(s, &rows, &reward, &vloss)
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
        write(&s, &rows, &reward, &vloss)
            .map_err(|e| SeedError::Failed(format!("cannot write the checkpoint: {e}")))?;
    }
    let best = s.best().clone();
    Ok(SeedRun {
        episodes: s.episodes(),
        trained: s.episodes() - s.started_at,
        secs: started.elapsed().as_secs_f64(),
        backend: s.trainer.backend(),
        best,
        rows,
        reward,
        vloss,
    })
}

/// How often a plain progress line is printed when standard error is not a
/// terminal (there is no bar then).
const PROGRESS_EVERY: std::time::Duration = std::time::Duration::from_secs(10);

/// The checkpoint, train.csv and the convergence plot, each atomically.
fn write_checkpoint(
    dir: &std::path::Path,
    title: &str,
    s: &Session,
    rows: &[String],
    reward: &[[f64; 2]],
    vloss: &[[f64; 2]],
) -> Result<(), String> {
    let mut csv = String::from(HEADER);
    csv.push('\n');
    for r in rows {
        csv.push_str(r);
        csv.push('\n');
    }
    let (st, json) = s.save(&csv)?;
    let mut m = MethodReport::finished();
    m.history.push(Series::new("episode reward (20-episode mean)", "episode", "reward", smooth(reward, 20)));
    m.history.push(Series::new("value loss (20-episode mean)", "episode", "value loss", smooth(vloss, 20)));
    // The energy panel, from the rows (so that a resumed run's curve is
    // whole): the sampled episodes' energy and the greedy runs'.
    // Each the tour re-flown where it was scored so: what would be flown.
    let sampled: Vec<[f64; 2]> = rows.iter().filter_map(|r| Some([field(r, 0)?, episode_energy(r)?])).collect();
    let mut greedy: Vec<[f64; 2]> = rows.iter().filter_map(|r| Some([field(r, 23)?, greedy_energy(r)?])).collect();
    greedy.dedup_by(|a, b| a[0] == b[0]);
    m.history.push(Series::new(
        "sampled episode energy (20-episode mean)",
        "episode",
        "energy (J)",
        smooth(&sampled, 20),
    ));
    let reflown = rows.iter().any(|r| field(r, 28).is_some());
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
pub(super) fn band(curves: &[Curves], curve: Curve, title: &str, y: &str) -> Option<dlrc::report::Figure> {
    fn pick(c: &Curves, curve: Curve) -> &[[f64; 2]] {
        match curve {
            Curve::Reward => &c.reward,
            Curve::ValueLoss => &c.value_loss,
            Curve::GreedyEnergy => &c.greedy_j,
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
    // A curve never recorded (the value loss where no critic is trained).
    if points.iter().all(|p| !p[1].is_finite()) {
        return None;
    }
    let s = dlrc::report::PlotSeries { name: "mean over seeds".into(), points, invalid: Vec::new() };
    dlrc::report::line_plot(title, "episode", y, "range over seeds", &[s])
}
