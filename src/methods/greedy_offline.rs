//! Greedy-offline (the paper's baseline, "disconnected"): plan each UAV's
//! devices and their order up front, then fly the plan, collecting each
//! device as soon as its uplink works, and finish at the goal. It keeps the
//! sensing requirement but not the inter-UAV links.
//!
//! Planning: the devices are split among the UAVs (lateral lanes of the
//! corridor, or round-robin nearest neighbour), each UAV's group
//! is ordered by nearest neighbour and improved by 2-opt on the path
//! start -> devices -> goal. Flying: each UAV heads for the point of its
//! next device's collection disk that lies closest to its way onward, so
//! it collects in passing; if interference keeps a device from being
//! collected it closes in on the device itself. With `passes best`
//! (default) the plan's order is also flown through the SOCP's shortest
//! pass points (`plan::pass`) in a scratch simulation, and the better of
//! the two flights is flown; `passes own` is the paper's rule alone.

use super::method::Method;
use crate::catalogue::Options;
use crate::isac::LowerLayer;
use crate::outcome::MethodReport;
use crate::plan::Radii;
use crate::plan::pass::{PassMode, fly_free};
use crate::plan::split::{Split, plan};
use crate::sim::Sim;

#[derive(Clone, Debug)]
pub struct GreedyOffline {
    pub split: Split,
    pub passes: PassMode,
}

impl Method for GreedyOffline {
    fn run(&mut self, sim: &mut Sim, lower: &mut dyn LowerLayer) -> MethodReport {
        let inst = sim.inst;
        let radius = Radii::of(inst);
        let plan = plan(inst, self.split, &radius);
        let mut report = MethodReport::finished();
        report.notes.push(fly_free(sim, lower, &plan, &radius, None, self.passes));
        report
    }
}

/// Builds Greedy-offline from its options (the catalogue's entry).
pub fn build(o: &Options) -> Box<dyn Method> {
    let split = if o.sym("split") == "nearest" { Split::Nearest } else { Split::Lanes };
    Box::new(GreedyOffline { split, passes: PassMode::from_sym(o.sym("passes")) })
}
