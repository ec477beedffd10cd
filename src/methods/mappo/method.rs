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

/// What learning adds over the frozen-policy control, in words.
fn control_note(flown_j: f64, c: &crate::outcome::ControlFlight) -> String {
    let gain = c.energy_j - flown_j;
    let pct = 100.0 * gain / c.energy_j.max(f64::MIN_POSITIVE);
    if !c.complete {
        format!(
            "learning's gain over its frozen-policy control: the control's flight is incomplete ({} devices, {} UAVs landed)",
            c.devices, c.landed
        )
    } else if gain.abs() < 0.5 {
        format!(
            "learning's gain over its frozen-policy control: none; the control flies the same energy ({:.0} J): the search without learning does as well here",
            c.energy_j
        )
    } else if gain > 0.0 {
        format!(
            "learning's gain over its frozen-policy control: {gain:.0} J ({pct:.2} % of the control's {:.0} J); one learner seed is one sample (docs/drl-sdr.md, The control)",
            c.energy_j
        )
    } else {
        format!(
            "learning's gain over its frozen-policy control: none; the control flies {:.0} J less ({:.2} %): the search without learning does as well here",
            -gain, -pct
        )
    }
}

fn hover_to_end(sim: &mut Sim, lower: &mut dyn LowerLayer) {
    crate::methods::method::replay(sim, lower, &[]);
}

impl Mappo {
    /// The frozen-policy control of this run (`control on`): the same
    /// options with `actor_lr 0`, from the initial policy (no checkpoint),
    /// flown on a simulator of its own like `sim`.
    fn control_flight(&self, sim: &Sim) -> crate::outcome::ControlFlight {
        let mut values = self.values.clone().unwrap_or_default();
        values.insert("actor_lr".into(), ir::OptionValue::Float(0.0));
        values.insert("control".into(), ir::OptionValue::Text("off".into()));
        values.remove("checkpoint");
        let progress = self.progress.clone().map(|p| -> Progress { std::sync::Arc::new(move |x| p(0.5 + 0.49 * x)) });
        let mut control = Mappo {
            spec: self.spec,
            values: Some(values),
            lower: self.lower.clone(),
            episodes: self.episodes,
            progress,
            checkpoint: None,
        };
        let inst = sim.inst;
        let mut own = Sim::new(inst);
        own.evaluate_links = sim.evaluate_links;
        own.record = false;
        let mut lower = crate::isac::select::lower_layer(&self.lower);
        control.run(&mut own, lower.as_mut());
        let devices = own.collected.iter().filter(|c| **c).count();
        let landed = own.arrival.iter().filter(|a| a.is_some()).count();
        crate::outcome::ControlFlight {
            energy_j: own.energy_j.iter().sum(),
            devices,
            landed,
            complete: devices == inst.devices.len() && landed == inst.uavs,
        }
    }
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
        // With the control, this run is the first half of the work.
        let with_control = o.sym("control") == "on";
        let share = if with_control { 0.5 } else { 0.99 };
        let progress = self.progress.clone();
        let mut done = 0u64;
        session.train_to(self.episodes, |_, _| {
            done += 1;
            if let Some(p) = &progress {
                p(done as f64 / iterations as f64 * share);
            }
            ControlFlow::Continue(())
        });
        let best = session.best().clone();
        let refly = if o.sym("refly") != "off" {
            Some(super::select::fly_reflown(
                sim,
                lower_layer,
                session.keep_m(),
                session.initial_run(),
                session.cfg.polish,
                &best,
            ))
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
                policy_flight: session.evaluations.last().map(|(e, s)| crate::outcome::PolicyFlight {
                    episode: *e,
                    energy_j: s.energy_j,
                    devices: s.devices,
                    landed: s.landed,
                    complete: s.devices == inst.devices.len() && s.landed == inst.uavs,
                }),
                control: None,
            });
        }
        if with_control && let Some(l) = &mut report.learning {
            let c = self.control_flight(sim);
            let flown: f64 = sim.energy_j.iter().sum();
            report.notes.push(control_note(flown, &c));
            l.control = Some(c);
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
