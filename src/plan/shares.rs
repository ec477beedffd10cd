//! Pass points tuned to the slots: the SOCP's shortest path through each
//! device's disk drawn at a share of its collection radius, the share
//! chosen per device by scratch flights.
//!
//! The SOCP (`plan::pass`) gives the shortest path through disks of one
//! share of every radius, but the UAV flies whole steps of `V tau` and
//! collects at a slot's position, so what a pass point costs depends on
//! where the steps fall: a disk passed at its rim may cost a slot, one
//! passed a little deeper none. [`refine`] starts from the best uniform
//! share of [`GRID`] and then, device by device along the routes, tries each
//! share of the grid for that device alone (re-solving only its route),
//! keeping a change only when the scratch flight ([`Score`]) strictly
//! improves. A fixed number of passes ends it: the result depends on the
//! instance alone, never on time.

use super::pass::{Score, free_score, shortest_through};
use super::{dist, ground};
use crate::model::Instance;

/// The shares of the collection radius tried per device.
pub const GRID: [f64; 6] = [0.8, 0.85, 0.9, 0.93, 0.95, 0.97];

/// The pass points [`refine`] found, with their scratch flight.
#[derive(Clone, Debug, PartialEq)]
pub struct Refined {
    pub points: Vec<[f64; 2]>,
    pub score: Score,
    /// Per device, the share of its radius its pass point was drawn in.
    pub shares: Vec<f64>,
    /// Scratch flights flown.
    pub flights: usize,
    /// Passes over the devices that changed a share.
    pub improving_passes: usize,
}

/// The pass points of one route at per-device shares (`None`: Clarabel
/// could not solve it).
fn route_points(inst: &Instance, route: &[usize], radius: &[f64], shares: &[f64]) -> Option<Vec<[f64; 2]>> {
    let c: Vec<[f64; 2]> = route.iter().map(|&i| ground(inst, i)).collect();
    let r: Vec<f64> = route.iter().map(|&i| shares[i] * radius[i]).collect();
    shortest_through(inst.start_m, inst.goal_m, &c, &r, inst.area_m).ok().map(|(p, _)| p)
}

/// Every route's pass points at `shares` into `points` (`false` when a
/// route's SOCP failed; its devices keep what they had).
fn all_points(inst: &Instance, routes: &[Vec<usize>], radius: &[f64], shares: &[f64], points: &mut [[f64; 2]]) -> bool {
    let mut ok = true;
    for route in routes {
        match route_points(inst, route, radius, shares) {
            Some(ps) => route.iter().zip(ps).for_each(|(&i, p)| points[i] = p),
            None => ok = false,
        }
    }
    ok
}

/// The per-device shares of [`GRID`] whose SOCP pass points fly `routes`
/// best in a scratch flight (disconnected, no links), after at most
/// `passes` passes over the devices; `None` with no pass or no route
/// solved.
pub fn refine(inst: &Instance, radius: &[f64], routes: &[Vec<usize>], passes: usize) -> Option<Refined> {
    if passes == 0 || routes.iter().all(Vec::is_empty) {
        return None;
    }
    let n = inst.devices.len();
    let mut points: Vec<[f64; 2]> = (0..n).map(|i| ground(inst, i)).collect();
    let mut best: Option<Refined> = None;
    let mut flights = 0;
    for g in GRID {
        let shares = vec![g; n];
        if !all_points(inst, routes, radius, &shares, &mut points) {
            continue;
        }
        let score = free_score(inst, routes, radius, Some(&points));
        flights += 1;
        if best.as_ref().is_none_or(|b| score.beats(&b.score)) {
            best = Some(Refined { points: points.clone(), score, shares, flights: 0, improving_passes: 0 });
        }
    }
    let mut best = best?;
    for _ in 0..passes {
        let mut improved = false;
        for route in routes {
            for &i in route {
                for g in GRID {
                    if g == best.shares[i] {
                        continue;
                    }
                    let mut shares = best.shares.clone();
                    shares[i] = g;
                    let Some(ps) = route_points(inst, route, radius, &shares) else { continue };
                    // Only this route moves: skip a share whose points are
                    // those already flown.
                    if route.iter().zip(&ps).all(|(&k, p)| dist(*p, best.points[k]) <= 1e-9) {
                        continue;
                    }
                    let mut trial = best.points.clone();
                    route.iter().zip(ps).for_each(|(&k, p)| trial[k] = p);
                    let score = free_score(inst, routes, radius, Some(&trial));
                    flights += 1;
                    if score.beats(&best.score) {
                        best = Refined { points: trial, score, shares, ..best };
                        improved = true;
                    }
                }
            }
        }
        if !improved {
            break;
        }
        best.improving_passes += 1;
    }
    best.flights = flights;
    Some(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::pass::optimal;

    /// Table III's one-UAV instance of layout seed 9, compiled in memory.
    fn instance() -> Instance {
        let src = "import \"std/paper/xie2026\"\nscenario t extends xie2026.baseline {\n  devices { count 30 near lines within 200 m seed 9 }\n  fleet { uavs 1 }\n}\n";
        let out = crate::compile_source("t.dlr", src, &crate::source::MemoryLoader::default(), &[]);
        assert!(!out.has_errors(), "{:?}", out.diagnostics);
        Instance::from_ir(&out.instances[0])
    }

    /// The order bound's shortest cover of Table III's one-UAV instance
    /// (seed 9; `methods::milp::OrderBound::incumbent_routes`): the refined
    /// points fly strictly better than every uniform share of the grid
    /// (58.14 kJ against 58.67 kJ at best), and the result is the same
    /// twice.
    #[test]
    fn refining_never_loses_to_a_uniform_share_and_repeats() {
        let inst = instance();
        let radius = crate::plan::Radii::of(&inst).into_vec();
        let routes = vec![vec![
            13, 17, 26, 24, 7, 8, 19, 12, 21, 23, 29, 0, 5, 18, 1, 9, 11, 15, 14, 10, 28, 3, 25, 27, 16, 2, 22, 4, 20,
            6,
        ]];
        let r = refine(&inst, &radius, &routes, 2).expect("routes solved");
        for g in GRID {
            let p = optimal(&inst, &routes, &radius, g);
            let s = free_score(&inst, &routes, &radius, Some(&p.points));
            assert!(r.score.beats(&s), "share {g} flies {s:?}, refined {:?}", r.score);
        }
        assert_eq!(refine(&inst, &radius, &routes, 2), Some(r.clone()));
        assert!(refine(&inst, &radius, &routes, 0).is_none());
        for (i, s) in r.shares.iter().enumerate() {
            assert!(GRID.contains(s), "device {i}: share {s}");
        }
    }
}
