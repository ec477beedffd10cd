//! Chain-offline (dlrc's link-aware connected planner, beyond the paper):
//! flies Greedy-offline's plan while keeping every chain link inside a
//! leash, a share (`leash`, default 0.9) of the line-of-sight reach of a
//! link under the scenario's ISAC requirements (`links::los_reach`).
//!
//! Each slot it takes the plan flyer's moves and, for every link whose
//! ends would end the slot beyond the leash, holds back one end (the one
//! pulling away, or the one farther along the chain from the leader; see
//! `Hold`): that UAV turns by the least angle (15-degree steps, up to a full
//! turn back) that keeps it inside the leash, so it slides along the leash
//! instead of stopping; if no heading does, it flies straight at its
//! partner. The moves then pass the safety gate, and each link is checked
//! with the lower layer on the next slot's channel (the Rician draw moves
//! the reach by a few per cent): a link that would still fail closes in,
//! both ends flying towards each other. Hovering cannot repair a link, as
//! the next draw differs; closing in shrinks the gap by up to `2 V tau`.
//!
//! The plan's pass points (`passes`, default `best`): its own aim, or
//! the SOCP's shortest for its order (`plan::pass`), each flown once with
//! the leash in a scratch simulation beside the splits and hold rules.
//!
//! It is the connected reference for DRL-SDR: the same plan as the
//! disconnected Greedy-offline, with the links kept.

use super::method::Method;
use crate::catalogue::Options;
use crate::isac::LowerLayer;
use crate::outcome::{MethodReport, RunStatus};
use crate::plan::Radii;
use crate::plan::leash::{Hold, choose_passing, fly_chain};
use crate::plan::links::los_reach;
use crate::plan::pass::PassMode;
use crate::plan::split::{self, Split};
use crate::sim::Sim;

#[derive(Clone, Debug)]
pub struct ChainOffline {
    /// Share of the line-of-sight reach the links are kept within.
    pub leash: f64,
    /// The split of Greedy-offline's plan; `None`: the better of both.
    pub split: Option<Split>,
    /// The plan's own aim, the SOCP's pass points, or the better.
    pub passes: PassMode,
}

impl Method for ChainOffline {
    fn run(&mut self, sim: &mut Sim, lower: &mut dyn LowerLayer) -> MethodReport {
        let inst = sim.inst;
        let radius = Radii::of(inst);
        let mut report = MethodReport::finished();
        let reach = los_reach(sim, lower);
        let mut leash = reach.map(|r| self.leash * r);
        if let Some(r) = reach.filter(|&r| crate::precheck::reach::link_unkeepable(inst, r)) {
            // No connected schedule exists: fly the plan without the
            // leash, so that every MD is collected and every UAV lands,
            // and say why the links break (a leash would hold the UAVs at
            // the start for the whole horizon).
            leash = None;
            report.status = RunStatus::GaveUp(format!(
                "the link reaches {r:.1} m, less than one step ({} m): no connected schedule leaves the start with it kept; flew the plan without the leash",
                inst.step_m()
            ));
        }
        match reach {
            Some(r) if leash.is_none() => {
                report.notes.push(format!("line-of-sight link reach {r:.1} m at the SINR threshold; no leash"))
            }
            Some(r) => report.notes.push(format!(
                "line-of-sight link reach {r:.1} m at the SINR threshold; links kept within {:.1} m ({} of it)",
                self.leash * r,
                self.leash
            )),
            None => {
                report.status = RunStatus::GaveUp(
                    "no link meets the ISAC requirements even at 1 m (the sensing beams alone exceed the power cap)"
                        .into(),
                );
            }
        }
        // With `split best`, each split is flown in a scratch simulation
        // and the best one is flown for real (see `choose`).
        let splits = match self.split {
            Some(s) => vec![s],
            None => vec![Split::Lanes, Split::Nearest],
        };
        let (split, hold, pass, passing) = match leash {
            Some(l) => {
                let c = choose_passing(inst, lower, &radius, l, &splits, self.passes);
                (c.split, c.hold, c.pass, c.passing)
            }
            None => (splits[0], Hold::PullingAway, None, "its own aim".to_string()),
        };
        let plan = split::plan(inst, split, &radius);
        let c = fly_chain(sim, lower, &plan, &radius, pass.as_deref(), leash, hold);
        report.notes.push(format!(
            "split {}, pass points {passing}, holding the end {}; the leash redirected {} UAV-slots; {} link repairs closed in; {} slots with a link left infeasible",
            if split == Split::Lanes { "lanes" } else { "nearest" },
            if hold == Hold::PullingAway { "pulling away" } else { "farther from the leader" },
            c.held,
            c.closed,
            c.broken
        ));
        report
    }
}

/// Builds Chain-offline from its options (the catalogue's entry).
pub fn build(o: &Options) -> Box<dyn Method> {
    let split = match o.sym("split") {
        "lanes" => Some(Split::Lanes),
        "nearest" => Some(Split::Nearest),
        _ => None,
    };
    Box::new(ChainOffline { leash: o.num("leash"), split, passes: PassMode::from_sym(o.sym("passes")) })
}
