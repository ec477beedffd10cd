//! Re-flying a schedule's tour: each UAV's devices in the order the
//! schedule collected them, flown as the offline planners fly a plan (the
//! SOCP's pass points for that order, or the flyer's own aim, and the
//! leash on the chain links; [`best_flight`]). The learners decide the
//! tour in the MDP, whose flyer aims one device ahead and detours around
//! the link mask by a fixed rule; re-flying keeps the learned tour (who
//! collects which device, in which order) and replaces only the geometry.

use super::leash::{Choice, Hold, best_flight, fly_chain};
use super::pass::{PassMode, SHARES, Score, optimal, scratch};
use super::split::Split;
use crate::isac::LowerLayer;
use crate::model::Instance;
use crate::sim::Action;

/// Each UAV's devices in the order `plan` (simulator actions, slot by
/// slot, one per UAV) first serves them; a device is listed once, with the
/// UAV that served it first.
pub fn routes_of<'p>(plan: impl IntoIterator<Item = &'p [Action]>, uavs: usize, devices: usize) -> Vec<Vec<usize>> {
    let mut routes = vec![Vec::new(); uavs];
    let mut seen = vec![false; devices];
    for slot in plan {
        for (u, a) in slot.iter().enumerate().take(uavs) {
            if let Some(d) = a.device.map(|d| d as usize)
                && d < devices
                && !seen[d]
            {
                seen[d] = true;
                routes[u].push(d);
            }
        }
    }
    routes
}

/// The best flight of `plan`'s tour ([`routes_of`]) with `leash` (none:
/// no link kept), with the routes it flies. With `polish`, the tour with
/// each UAV's order improved by 2-opt ([`super::split::polish`]) is flown
/// too, and flown instead where it scores better (the third value: the
/// routes are 2-opt's).
pub fn refly(
    inst: &Instance,
    lower: &mut dyn LowerLayer,
    radius: &[f64],
    leash: Option<f64>,
    plan: &[Vec<Action>],
    polish: bool,
) -> (Vec<Vec<usize>>, Choice, bool) {
    let routes = routes_of(plan.iter().map(Vec::as_slice), inst.uavs, inst.devices.len());
    let c = best_flight(inst, lower, radius, leash, &routes, PassMode::Best, Split::Lanes);
    if polish {
        let p = super::split::polish(inst, &routes, radius);
        if p != routes {
            let cp = best_flight(inst, lower, radius, leash, &p, PassMode::Best, Split::Lanes);
            if cp.score.beats(&c.score) {
                return (p, cp, true);
            }
        }
    }
    (routes, c, false)
}

/// One flight of `routes` as a score for training (`refly scored`): the
/// SOCP's pass points at the first of [`SHARES`], the end pulling away
/// held, links evaluated. [`refly`] tries every passing for the flight
/// that is flown. With `polish`, the routes are first improved by 2-opt
/// ([`super::split::polish`]), as [`refly`] flies them.
pub fn quick_score(
    inst: &Instance,
    lower: &mut dyn LowerLayer,
    radius: &[f64],
    leash: Option<f64>,
    routes: &[Vec<usize>],
    polish: bool,
) -> Score {
    let polished;
    let routes = if polish {
        polished = super::split::polish(inst, routes, radius);
        &polished
    } else {
        routes
    };
    let pass = optimal(inst, routes, radius, SHARES[0]).points;
    let mut s = scratch(inst, true);
    fly_chain(&mut s, lower, routes, radius, Some(&pass), leash, Hold::PullingAway);
    Score::of(&s)
}
