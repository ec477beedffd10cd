//! `mappo` and `drl-sc` as methods.

use super::session::{EVAL_EVERY_ITERATIONS, Session};
use crate::catalogue::{MethodSpec, Options};
use crate::ir;
use crate::isac::LowerLayer;
use crate::methods::method::{Checkpoint, Method};
use crate::model::Instance;
use crate::outcome::{MethodReport, Progress, RunStatus, Series};
use crate::sim::Sim;
use std::ops::ControlFlow;

pub struct Mappo {
    spec: &'static MethodSpec,
    values: Option<std::collections::BTreeMap<String, ir::OptionValue>>,
    lower: ir::LowerLayer,
    episodes: u64,
    progress: Option<Progress>,
    /// A checkpoint to start from, with its key.
    checkpoint: Option<(Checkpoint, String)>,
}

/// Builds `mappo` or `drl-sc` from the scenario's `solver <name> { ... }`
/// and its lower layer (the environments train on it).
pub fn build(o: &Options, lower: &ir::LowerLayer) -> Box<dyn Method> {
    Box::new(Mappo {
        spec: o.spec,
        values: o.values.cloned(),
        lower: lower.clone(),
        episodes: o.int("episodes").max(1) as u64,
        progress: None,
        checkpoint: None,
    })
}

/// `refly flown` or `scored`: re-flies the tour of the best run (and of the initial
/// policy's greedy run) as the planners fly a plan ([`crate::plan::refly`]),
/// with the MDP's link reach as the leash, and flies on `sim` whichever of
/// the MDP's flight and the re-flight scores better (devices and landings
/// missed, infeasible link slots, then energy; ties: the MDP's), or the
/// initial policy's tour re-flown when it beats both.
fn fly_reflown(
    sim: &mut Sim,
    lower: &mut dyn LowerLayer,
    session: &Session<'_>,
    best: &super::session::Best,
) -> crate::outcome::Refly {
    let inst = sim.inst;
    let radius = crate::plan::Radii::of(inst);
    let keep = session.keep_m();
    let leash = (keep.is_finite() && keep > 0.0).then_some(keep);
    let score = |s: &super::train::EpisodeStats| s.mdp_score(inst.devices.len(), inst.uavs);
    let mdp = score(&best.stats);
    let polish = session.cfg.polish != super::train::Polish::Off;
    let (routes, c, polished) = crate::plan::refly::refly(inst, lower, &radius, leash, &best.actions, polish);
    // The initial policy's greedy run, flown by the same rule: the
    // baseline, and a candidate (the training scores tours by one flight,
    // the flight flown tries every passing).
    let initial = session.evaluations.first().filter(|_| !session.initial_actions.is_empty()).map(|(_, s0)| {
        let own = score(s0);
        let (routes0, c0, _) = crate::plan::refly::refly(inst, lower, &radius, leash, &session.initial_actions, polish);
        (own, routes0, c0)
    });
    let initial_reflown = initial.as_ref().filter(|(own, _, c0)| c0.score.beats(own) && c0.score.beats(&c.score));
    let from_initial = initial_reflown.is_some_and(|(_, _, c0)| c0.score.beats(&mdp));
    let flown = from_initial || c.score.beats(&mdp);
    match initial_reflown {
        Some((_, r0, c0)) if from_initial => {
            crate::plan::leash::fly_chain(sim, lower, r0, &radius, c0.pass.as_deref(), leash, c0.hold);
        }
        _ if flown => {
            crate::plan::leash::fly_chain(sim, lower, &routes, &radius, c.pass.as_deref(), leash, c.hold);
        }
        _ => crate::methods::method::replay(sim, lower, &best.actions),
    }
    let initial_energy_j =
        initial.map(|(own, _, c0)| if c0.score.beats(&own) { c0.score.energy_j } else { own.energy_j });
    crate::outcome::Refly {
        mdp_energy_j: best.stats.energy_j,
        reflown_energy_j: c.score.energy_j,
        flown,
        initial_energy_j,
        from_initial,
        polished: polished && flown && !from_initial,
    }
}

fn hover_to_end(sim: &mut Sim, lower: &mut dyn LowerLayer) {
    crate::methods::method::replay(sim, lower, &[]);
}

impl Method for Mappo {
    fn set_progress(&mut self, p: Progress) {
        self.progress = Some(p);
    }
    fn set_checkpoint(&mut self, inst: &Instance, c: &Checkpoint, key: &str) -> Result<(), String> {
        // Checked now, so that a checkpoint that does not fit is an error
        // of the solve, not a run that gives up.
        let o = Options { spec: self.spec, values: self.values.as_ref() };
        Session::check(inst, &o, &self.lower, key, &c.policy, &c.state)?;
        self.checkpoint = Some((c.clone(), key.to_string()));
        Ok(())
    }
    fn run(&mut self, sim: &mut Sim, lower_layer: &mut dyn LowerLayer) -> MethodReport {
        let inst = sim.inst;
        let o = Options { spec: self.spec, values: self.values.as_ref() };
        let key = self.checkpoint.as_ref().map(|c| c.1.clone()).unwrap_or_default();
        let mut session = match Session::new(inst, &o, &self.lower, key, 0) {
            Ok(s) => s,
            Err(why) => {
                hover_to_end(sim, lower_layer);
                let mut report = MethodReport::finished();
                report.status = RunStatus::GaveUp(why);
                return report;
            }
        };
        if let Some((c, _)) = &self.checkpoint
            && let Err(why) = session.restore(&c.policy, &c.state)
        {
            hover_to_end(sim, lower_layer);
            let mut report = MethodReport::finished();
            report.status = RunStatus::GaveUp(why);
            return report;
        }
        let from = self.checkpoint.as_ref().map(|_| session.started_at);
        let iterations = self.episodes.saturating_sub(session.episodes()).div_ceil(session.cfg.envs as u64).max(1);
        let progress = self.progress.clone();
        let mut done = 0u64;
        session.train_to(self.episodes, |_, _| {
            done += 1;
            if let Some(p) = &progress {
                p(done as f64 / iterations as f64 * 0.99);
            }
            ControlFlow::Continue(())
        });
        let best = session.best().clone();
        let refly = if o.sym("refly") != "off" {
            Some(fly_reflown(sim, lower_layer, &session, &best))
        } else {
            crate::methods::method::replay(sim, lower_layer, &best.actions);
            None
        };
        let mut report = MethodReport::finished();
        let curve = |f: fn(&super::session::Logged) -> f64| -> Vec<[f64; 2]> {
            session.log.iter().map(|l| [l.episodes as f64, f(l)]).collect()
        };
        // Each greedy run as it would be flown: its tour re-flown where it
        // was scored so (`refly scored`).
        let greedy = session
            .evaluations
            .iter()
            .map(|(e, s)| [*e as f64, s.reflown.map_or(s.energy_j, |r| r.energy_j)])
            .collect();
        let greedy_name =
            if session.cfg.score_reflown { "greedy run energy, tour re-flown" } else { "greedy run energy" };
        // The reward and the value loss only where they are trained on
        // (`advantage gae`: a reward returned, a critic fitted).
        let gae = session.cfg.advantage == super::train::AdvantageKind::Gae;
        if gae {
            report.history.push(Series::new("episode reward", "episode", "reward", curve(|l| l.mean_reward)));
        }
        report.history.push(Series::new(greedy_name, "episode", "energy (J)", greedy));
        if gae {
            report.history.push(Series::new("value loss", "episode", "value loss", curve(|l| l.value_loss)));
        }
        let trainer = &session.trainer;
        if let Some(e) = from {
            report.notes.push(format!(
                "started from the checkpoint (trained {e} episodes); {} more trained here",
                trainer.episodes - e
            ));
        }
        if let Some((e0, s0)) = session.evaluations.first() {
            report.learning = Some(crate::outcome::Learning {
                initial_episode: *e0,
                initial_energy_j: s0.energy_j,
                initial_devices: s0.devices,
                initial_landed: s0.landed,
                found_at_episode: best.episode,
                episodes: trainer.episodes,
                sampled: best.sampled,
                refly,
            });
        }
        let stats = best.stats;
        report.notes.push(format!(
            "trained {} episodes in {} environments ({} iterations, hidden {}, {} actor and {} critic parameters, updates on {}); the run flown is the best of the greedy runs evaluated before training and every {} iterations{}: {} of the policy after episode {}, {} of {} devices, {} of {} UAVs landed",
            trainer.episodes,
            session.cfg.envs,
            session.log.len(),
            session.cfg.hidden,
            trainer.policy.ppo.actor.parameters(),
            trainer.policy.ppo.critic.parameters(),
            trainer.backend(),
            EVAL_EVERY_ITERATIONS,
            if session.cfg.keep_sampled { " and of the sampled training episodes (`flown best`)" } else { "" },
            if best.sampled { "a sampled episode" } else { "the greedy run" },
            best.episode,
            stats.devices,
            inst.devices.len(),
            stats.landed,
            inst.uavs
        ));
        if stats.landed < inst.uavs {
            report.status = RunStatus::GaveUp(format!(
                "the trained policy landed {} of {} UAVs within the budget (train longer: `solver {} {{ episodes N }}`)",
                stats.landed, inst.uavs, self.spec.name
            ));
        }
        report
    }
}
