//! `dlrc train`: trains MAPPO on each instance of a scenario, with a
//! progress bar, and every `--every` episodes and at the end writes the
//! checkpoint (`policy.safetensors` and `state.json`), `train.csv` and the
//! convergence plot, atomically. `--resume` goes on from the checkpoint:
//! the weights are those of an uninterrupted run, bit for bit.

use super::io::{read_bounded, read_text, write_atomic};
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
    pub resume: bool,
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

const HEADER: &str = "episode,reward,collect,qos,energy_term,distance,terminal,value_loss,policy_loss,entropy,energy_j,devices,landed,infeasible_link_slots,wall_s,approx_kl,clip_fraction,entropy_device,entropy_heading,entropy_speed,minibatches,sampled_mean_energy_j,sampled_min_energy_j,greedy_episode,greedy_energy_j,greedy_devices,greedy_landed";

/// One episode's row: its own terms, then its iteration's (the update's
/// statistics, the sampled episodes' mean and least energy, and the last
/// greedy evaluation at or before the iteration's end).
fn row(e: &EpisodeStats, it: &Iteration, greedy: Option<&(u64, EpisodeStats)>, wall: f64) -> String {
    let r = &e.reward;
    let u = &it.update;
    let n = it.episodes.len().max(1) as f64;
    let mean_e = it.episodes.iter().map(|x| x.energy_j).sum::<f64>() / n;
    let min_e = it.episodes.iter().map(|x| x.energy_j).fold(f64::INFINITY, f64::min);
    let g =
        greedy.map_or_else(|| ",,,".to_string(), |(ep, s)| format!("{ep},{},{},{}", s.energy_j, s.devices, s.landed));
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

/// One seed's smoothed (reward, value loss) curves.
type Curves = (Vec<[f64; 2]>, Vec<[f64; 2]>);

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
            let key = checkpoint::learn_key(ir, spec.name);
            let mut s = match Session::new(&inst, &o, &ir.solver.lower, key, k) {
                Ok(s) => s,
                Err(e) => {
                    errln!("error: {e}");
                    return EXIT_CANNOT_RUN;
                }
            };
            let mut rows: Vec<String> = Vec::new();
            let mut reward: Vec<[f64; 2]> = Vec::new();
            let mut vloss: Vec<[f64; 2]> = Vec::new();
            if args.resume && dir.join("state.json").is_file() {
                let loaded = (|| -> Result<(), String> {
                    let json = read_text(&dir.join("state.json"))?;
                    let st = read_bounded(&dir.join("policy.safetensors"), super::io::MAX_CHECKPOINT_BYTES)
                        .map_err(|e| format!("{}: {e}", dir.join("policy.safetensors").display()))?;
                    s.restore(&st, &json)?;
                    let csv = read_text(&dir.join("train.csv"))?;
                    for line in csv.lines().skip(1) {
                        let f: Vec<&str> = line.split(',').collect();
                        let ep: u64 = f.first().and_then(|x| x.parse().ok()).unwrap_or(u64::MAX);
                        if ep <= s.episodes() {
                            reward.push([ep as f64, f.get(1).and_then(|x| x.parse().ok()).unwrap_or(f64::NAN)]);
                            vloss.push([ep as f64, f.get(7).and_then(|x| x.parse().ok()).unwrap_or(f64::NAN)]);
                            rows.push(line.to_string());
                        }
                    }
                    Ok(())
                })();
                if let Err(e) = loaded {
                    errln!("error: cannot resume from {}: {e}", dir.display());
                    return EXIT_CANNOT_RUN;
                }
                errln!("resuming {} at episode {} (updates on {})", dir.display(), s.episodes(), s.trainer.backend());
            }
            let terminal = std::io::stderr().is_terminal();
            let bar = if terminal { indicatif::ProgressBar::new(episodes) } else { indicatif::ProgressBar::hidden() };
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} episodes {elapsed_precise} {msg}")
                    .unwrap_or(indicatif::ProgressStyle::default_bar()),
            );
            bar.set_position(s.episodes().min(episodes));
            let started = Instant::now();
            let mut last_note = Instant::now();
            let title = format!("{}: {} training", ir.scenario, spec.name);
            let write = |s: &Session, rows: &[String], reward: &[[f64; 2]], vloss: &[[f64; 2]]| {
                write_checkpoint(&dir, &title, s, rows, reward, vloss)
            };
            let mut failed: Option<i32> = None;
            s.train_to(episodes, |s, it| {
                let before = s.log.len().checked_sub(2).map_or(s.started_at, |p| s.log[p].episodes);
                let wall = started.elapsed().as_secs_f64();
                for e in &it.episodes {
                    rows.push(row(e, it, s.evaluations.last(), wall));
                    reward.push([e.episode as f64, e.reward.total()]);
                    vloss.push([e.episode as f64, it.update.value_loss]);
                }
                let l = s.log.last().copied();
                let best = s.evaluations.iter().map(|(_, st)| st.energy_j).fold(f64::INFINITY, f64::min);
                let msg = l.map_or(String::new(), |l| {
                    format!(
                        "reward {:.1}, energy {:.0} J, devices {:.1}; best greedy run {best:.0} J",
                        l.mean_reward, l.mean_energy_j, l.mean_devices
                    )
                });
                bar.set_position(s.episodes().min(episodes));
                bar.set_message(msg.clone());
                if !terminal && last_note.elapsed() >= PROGRESS_EVERY {
                    last_note = Instant::now();
                    errln!("{label}: episode {}/{episodes}: {msg}", s.episodes());
                }
                if STOP.load(Ordering::SeqCst) {
                    let _ = write(s, &rows, &reward, &vloss);
                    failed = Some(EXIT_INTERRUPTED);
                    return ControlFlow::Break(());
                }
                let crossed = args.every > 0 && before / args.every != s.episodes() / args.every;
                if (crossed || s.episodes() >= episodes)
                    && let Err(e) = write(s, &rows, &reward, &vloss)
                {
                    errln!("error: cannot write the checkpoint: {e}");
                    failed = Some(EXIT_CANNOT_RUN);
                    return ControlFlow::Break(());
                }
                ControlFlow::Continue(())
            });
            bar.finish_and_clear();
            match failed {
                Some(EXIT_INTERRUPTED) => {
                    errln!("interrupted at episode {}; `dlrc train --resume` goes on from there", s.episodes());
                    return EXIT_INTERRUPTED;
                }
                Some(code) => return code,
                None => {}
            }
            // Nothing to train (already at the target): still leave the files.
            if s.log.is_empty()
                && let Err(e) = write(&s, &rows, &reward, &vloss)
            {
                errln!("error: cannot write the checkpoint: {e}");
                return EXIT_CANNOT_RUN;
            }
            let last = reward.iter().rev().take(20).map(|p| p[1]).sum::<f64>() / reward.len().clamp(1, 20) as f64;
            let trained = s.episodes() - s.started_at;
            let best = s.best().clone();
            outln!(
                "{label}: trained {} episodes ({trained} in this run) in {:.1} s (updates on {}); mean reward of the last {} episodes: {last:.1}; best greedy run {:.0} J, {}/{} devices (after episode {}) -> {}",
                s.episodes(),
                started.elapsed().as_secs_f64(),
                s.trainer.backend(),
                reward.len().clamp(1, 20),
                best.stats.energy_j,
                best.stats.devices,
                inst.devices.len(),
                best.episode,
                dir.display()
            );
            curves.push((smooth(&reward, 20), smooth(&vloss, 20)));
        }
        if seeds > 1 {
            for (name, value, label) in
                [("convergence", true, "episode reward"), ("convergence-value-loss", false, "value loss")]
            {
                let f =
                    band(&curves, value, &format!("{}: {} training over {seeds} seeds", ir.scenario, spec.name), label);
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
    let (st, json) = s.save()?;
    let mut csv = String::from(HEADER);
    csv.push('\n');
    for r in rows {
        csv.push_str(r);
        csv.push('\n');
    }
    let mut m = MethodReport::finished();
    m.history.push(Series::new("episode reward (20-episode mean)", "episode", "reward", smooth(reward, 20)));
    m.history.push(Series::new("value loss (20-episode mean)", "episode", "value loss", smooth(vloss, 20)));
    // The energy panel, from the rows (so that a resumed run's curve is
    // whole): the sampled episodes' energy and the greedy runs'.
    let field = |r: &str, k: usize| r.split(',').nth(k).and_then(|x| x.parse::<f64>().ok());
    let sampled: Vec<[f64; 2]> = rows.iter().filter_map(|r| Some([field(r, 0)?, field(r, 10)?])).collect();
    let mut greedy: Vec<[f64; 2]> = rows.iter().filter_map(|r| Some([field(r, 23)?, field(r, 24)?])).collect();
    greedy.dedup_by(|a, b| a[0] == b[0]);
    m.history.push(Series::new(
        "sampled episode energy (20-episode mean)",
        "episode",
        "energy (J)",
        smooth(&sampled, 20),
    ));
    m.history.push(Series::new("greedy run energy", "episode", "energy (J)", greedy));
    let mut files: Vec<(&str, Vec<u8>)> =
        vec![("policy.safetensors", st), ("state.json", json.into_bytes()), ("train.csv", csv.into_bytes())];
    if let Some(f) = dlrc::report::convergence(title, &m) {
        files.push(("convergence.svg", f.svg.into_bytes()));
        files.push(("convergence.png", f.png));
    }
    for (name, bytes) in files {
        write_atomic(&dir.join(name), &bytes).map_err(|e| format!("{}: {e}", dir.join(name).display()))?;
    }
    Ok(())
}

/// The mean over seeds of the smoothed curves, with the range over seeds,
/// every 20 episodes.
fn band(curves: &[Curves], reward: bool, title: &str, y: &str) -> Option<dlrc::report::Figure> {
    let pick = |c: &Curves| if reward { c.0.clone() } else { c.1.clone() };
    let n = curves.iter().map(|c| pick(c).len()).min().unwrap_or(0);
    let mut points = Vec::new();
    for i in (0..n).step_by(20).chain(n.checked_sub(1)) {
        let v: Vec<f64> = curves.iter().map(|c| pick(c)[i][1]).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let (lo, hi) =
            (v.iter().copied().fold(f64::INFINITY, f64::min), v.iter().copied().fold(f64::NEG_INFINITY, f64::max));
        points.push([pick(&curves[0])[i][0], mean, lo, hi]);
    }
    points.dedup_by(|a, b| a[0] == b[0]);
    let s = dlrc::report::PlotSeries { name: "20-episode mean".into(), points, invalid: Vec::new() };
    dlrc::report::line_plot(title, "episode", y, "range over seeds", &[s])
}
