//! `dlrc train`: trains MAPPO on each instance of a scenario, with a
//! progress bar, and every `--every` episodes and at the end writes the
//! checkpoint (`policy.safetensors` and `state.json`), `train.csv` and the
//! convergence plot, atomically. `--resume` goes on from the checkpoint:
//! the weights are those of an uninterrupted run, bit for bit.

use super::io::{read_text, write_atomic};
use super::{EXIT_CANNOT_RUN, EXIT_INTERRUPTED, EXIT_INVALID, EXIT_OK, STOP, compile_file, report};
use dlrc::learn::checkpoint;
use dlrc::learn::env::VecEnv;
use dlrc::learn::train::{EpisodeStats, TrainConfig, Trainer};
use dlrc::solve::{MethodReport, Series};
use std::io::IsTerminal;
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

const HEADER: &str = "episode,reward,collect,qos,energy_term,distance,terminal,value_loss,policy_loss,entropy,energy_j,devices,landed,infeasible_link_slots,wall_s";

fn row(e: &EpisodeStats, u: &dlrc::learn::ppo::UpdateStats, wall: f64) -> String {
    let r = &e.reward;
    format!(
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.3}",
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
        wall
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
    let name = dlrc::solve::registry::method(&args.method).map_or(args.method.as_str(), |s| s.name);
    for (option, value) in [("backend", &args.backend), ("device", &args.device)] {
        if let Some(v) = value {
            set.push(format!("solver.{name}.{option}={v}"));
        }
    }
    let res = match compile_file(&args.file, &set) {
        Ok(r) => r,
        Err(code) => return code,
    };
    report(&res);
    if res.has_errors() {
        return EXIT_INVALID;
    }
    let Some(spec) = dlrc::solve::registry::method(&args.method) else {
        errln!("error: no `{}` in the method registry", args.method);
        return EXIT_CANNOT_RUN;
    };
    if let Some(why) = res.instances.first().and_then(|ir| spec.options_unavailable(ir.solver.options.get(spec.name))) {
        errln!("error: {why}");
        return EXIT_CANNOT_RUN;
    }
    for ir in &res.instances {
        // The instance as the method flies it (drl-sc: the radar's hardware).
        let ir = &*dlrc::solve::method_ir(ir, spec.name);
        let inst = dlrc::model::Instance::from_ir(ir);
        let o = dlrc::solve::registry::Options { spec, values: ir.solver.options.get(spec.name) };
        let episodes = args.episodes.unwrap_or(o.int("episodes") as u64).max(1);
        let mut base = args.out.join(&ir.scenario);
        if !ir.instance_dir().is_empty() {
            base = base.join(ir.instance_dir());
        }
        let seeds = args.seeds.max(1);
        let mut curves: Vec<Curves> = Vec::new();
        for k in 0..seeds {
            let cfg = TrainConfig::from_options(&o, inst.seed.wrapping_add(k));
            let dir = if seeds > 1 { base.join(format!("seed-{}", k + 1)) } else { base.clone() };
            let key = dlrc::learn::checkpoint::learn_key(ir, spec.name);
            let mut envs = VecEnv::new(&inst, cfg.envs, || dlrc::solve::lower_layer(ir), cfg.env);
            let mut t = match Trainer::new(&envs[0], cfg) {
                Ok(t) => t,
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
                    let st = std::fs::read(dir.join("policy.safetensors")).map_err(|e| e.to_string())?;
                    checkpoint::load(&mut t, &st, &json, &key)?;
                    let csv = read_text(&dir.join("train.csv"))?;
                    for line in csv.lines().skip(1) {
                        let f: Vec<&str> = line.split(',').collect();
                        let ep: u64 = f.first().and_then(|x| x.parse().ok()).unwrap_or(u64::MAX);
                        if ep <= t.episodes {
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
                errln!("resuming {} at episode {} (updates on {})", dir.display(), t.episodes, t.backend());
            }
            let bar = if std::io::stderr().is_terminal() {
                indicatif::ProgressBar::new(episodes)
            } else {
                indicatif::ProgressBar::hidden()
            };
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} episodes {elapsed_precise} {msg}")
                    .unwrap_or(indicatif::ProgressStyle::default_bar()),
            );
            bar.set_position(t.episodes.min(episodes));
            let started = Instant::now();
            let write = |t: &Trainer, rows: &[String], reward: &[[f64; 2]], vloss: &[[f64; 2]]| -> Result<(), String> {
                let (st, json) = checkpoint::save(t, &key)?;
                let mut csv = String::from(HEADER);
                csv.push('\n');
                for r in rows {
                    csv.push_str(r);
                    csv.push('\n');
                }
                let mut m = MethodReport::finished();
                m.history.push(Series {
                    name: "episode reward (20-episode mean)".into(),
                    x_label: "episode".into(),
                    y_label: "reward".into(),
                    points: smooth(reward, 20),
                });
                m.history.push(Series {
                    name: "value loss (20-episode mean)".into(),
                    x_label: "episode".into(),
                    y_label: "value loss".into(),
                    points: smooth(vloss, 20),
                });
                let title = format!("{}: MAPPO training", ir.scenario);
                let mut files: Vec<(&str, Vec<u8>)> = vec![
                    ("policy.safetensors", st),
                    ("state.json", json.into_bytes()),
                    ("train.csv", csv.into_bytes()),
                ];
                if let Some(f) = dlrc::report::convergence(&title, &m) {
                    files.push(("convergence.svg", f.svg.into_bytes()));
                    files.push(("convergence.png", f.png));
                }
                for (name, bytes) in files {
                    write_atomic(&dir.join(name), &bytes).map_err(|e| format!("{}: {e}", dir.join(name).display()))?;
                }
                Ok(())
            };
            while t.episodes < episodes {
                if STOP.load(Ordering::SeqCst) {
                    let _ = write(&t, &rows, &reward, &vloss);
                    bar.finish_and_clear();
                    errln!("interrupted at episode {}; `dlrc train --resume` goes on from there", t.episodes);
                    return EXIT_INTERRUPTED;
                }
                let before = t.episodes;
                let it = t.iterate(&mut envs);
                let wall = started.elapsed().as_secs_f64();
                for e in &it.episodes {
                    rows.push(row(e, &it.update, wall));
                    reward.push([e.episode as f64, e.reward.total()]);
                    vloss.push([e.episode as f64, it.update.value_loss]);
                }
                let n = it.episodes.len().max(1) as f64;
                bar.set_position(t.episodes.min(episodes));
                bar.set_message(format!(
                    "reward {:.1}, energy {:.0} J, devices {:.1}",
                    it.episodes.iter().map(|e| e.reward.total()).sum::<f64>() / n,
                    it.episodes.iter().map(|e| e.energy_j).sum::<f64>() / n,
                    it.episodes.iter().map(|e| e.devices as f64).sum::<f64>() / n
                ));
                let crossed = args.every > 0 && before / args.every != t.episodes / args.every;
                if crossed || t.episodes >= episodes {
                    if let Err(e) = write(&t, &rows, &reward, &vloss) {
                        errln!("error: cannot write the checkpoint: {e}");
                        return EXIT_CANNOT_RUN;
                    }
                }
            }
            bar.finish_and_clear();
            let last = reward.iter().rev().take(20).map(|p| p[1]).sum::<f64>() / reward.len().clamp(1, 20) as f64;
            outln!(
                "{}: trained {} episodes in {:.1} s (updates on {}); mean reward of the last 20: {last:.1} -> {}",
                if ir.instance.is_empty() { ir.scenario.clone() } else { format!("{} [{}]", ir.scenario, ir.instance) },
                t.episodes,
                started.elapsed().as_secs_f64(),
                t.backend(),
                dir.display()
            );
            curves.push((smooth(&reward, 20), smooth(&vloss, 20)));
        }
        if seeds > 1 {
            for (name, value, label) in
                [("convergence", true, "episode reward"), ("convergence-value-loss", false, "value loss")]
            {
                let f = band(&curves, value, &format!("{}: MAPPO training over {seeds} seeds", ir.scenario), label);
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
