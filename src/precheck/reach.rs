//! Where each device can be collected from and how long the shortest
//! complete flight takes: the one computation behind E0407, W0006, the
//! causes of an incomplete run and the proven bound's infeasibility
//! (`methods::milp::bound`).
//!
//! A device's *outer disk* holds every point at flight altitude where it
//! is collectable (`plan::outer_radius`, with the bound's relative safety
//! of 1e-9). Every schedule that collects it passes a slot start inside
//! that disk, so its UAV flies at least the shortest path from the start
//! through the disk to the goal; [`DeviceReach::detour_m`] is a certified
//! lower bound on that path (weak duality on the one-disk SOCP, and never
//! below the triangle bound). A flight of `k` slots covers at most `k` steps
//! of `V tau`, so the least horizon in whole slots follows.

use crate::model::Instance;
use crate::plan::pass::length_lower_bound;
use crate::plan::{collectable, collection_radius, dist, ground, outer_radius};

/// One device's reach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeviceReach {
    /// The planners' interference-free collection radius (m): they aim
    /// inside it.
    pub radius_m: f64,
    /// Every point where the device is collectable lies within it (m).
    pub outer_m: f64,
    /// The disks prove it collectable from nowhere at flight altitude.
    pub nowhere: bool,
    /// A certified lower bound on every flight start -> collected -> goal
    /// (m); infinite when collectable from nowhere.
    pub detour_m: f64,
}

/// The bound's disk of device `i`: [`outer_radius`] with a relative safety
/// of 1e-9 (`methods::milp::radii` is this, for every device).
pub fn outer_disk(inst: &Instance, i: usize) -> f64 {
    outer_radius(inst, i) * (1.0 + 1e-9)
}

/// Device `i`'s reach.
pub fn device(inst: &Instance, i: usize) -> DeviceReach {
    let outer = outer_disk(inst, i);
    let c = ground(inst, i);
    let (s, g) = (inst.start_m, inst.goal_m);
    // Not collectable at the centre, and nowhere beyond 0 m, or no
    // interval of the disk reaching the threshold: nowhere.
    let nowhere = (outer == 0.0 && !collectable(inst, i, 0.0, 1.0)) || proven_nowhere(inst, i, outer);
    let detour_m = if nowhere {
        f64::INFINITY
    } else if !outer.is_finite() {
        dist(s, g)
    } else {
        let triangle = (dist(s, c) - outer).max(0.0) + (dist(c, g) - outer).max(0.0);
        let socp = length_lower_bound(s, g, &[c], &[outer]).map_or(0.0, |(l, _)| l);
        triangle.max(socp).max(dist(s, g))
    };
    DeviceReach { radius_m: collection_radius(inst, i, 1.0), outer_m: outer, nowhere, detour_m }
}

/// Intervals of [`proven_nowhere`]'s scan.
const PROOF_INTERVALS: usize = 2048;

/// Whether the SNR of device `i` provably stays below its threshold at
/// every horizontal distance in `[0, outer]` (beyond `outer` nothing is
/// collectable): a device above the flight altitude, whose disk is only
/// the envelope's. The elevation angle is monotone in the distance, so are
/// the LoS probability and the amplitude `p + (1 - p) kappa`; on an
/// interval `[a, b]` the gain is at most `max(amp(a)^2, amp(b)^2) beta /
/// d(a)^2`, and the amplitudes follow from the gains at the ends. Every
/// interval's bound below the threshold proves it.
fn proven_nowhere(inst: &Instance, i: usize, outer: f64) -> bool {
    if !outer.is_finite() || outer <= 0.0 {
        return false;
    }
    let d = &inst.devices[i];
    let p = d.position_m;
    let scale = d.tx_power_w / (inst.md_noise_w * inst.md_sinr_threshold);
    // The gain and the squared distance at horizontal distance r.
    let at = |r: f64| {
        let q = [p[0] + r, p[1], inst.altitude_m];
        let d2 = crate::model::channel::dist2(q, p).max(1e-12);
        (inst.uplink.gain(q, p), d2)
    };
    let mut lo = at(0.0);
    for k in 1..=PROOF_INTERVALS {
        let hi = at(outer * k as f64 / PROOF_INTERVALS as f64);
        let bound = (lo.0 * lo.1).max(hi.0 * hi.1) / lo.1;
        if (bound * scale).is_nan() || bound * scale >= 1.0 {
            return false;
        }
        lo = hi;
    }
    true
}

/// Every device's reach, by index.
pub fn devices(inst: &Instance) -> Vec<DeviceReach> {
    (0..inst.devices.len()).map(|i| device(inst, i)).collect()
}

/// The least horizon every device's flight needs (the straight flight at
/// least), from the reaches: what binds and how many whole slots it takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeastHorizon {
    /// The longest of the straight flight and the devices' least flights (m).
    pub length_m: f64,
    /// The device whose least flight binds (`None`: the straight flight).
    pub binding: Option<usize>,
    /// The whole slots that length needs at `V tau` per slot.
    pub slots: usize,
    /// `slots` in seconds.
    pub seconds: f64,
}

/// The least horizon over the straight flight and every device that is
/// collectable from somewhere (a device collectable from nowhere needs no
/// time: no horizon collects it).
pub fn least_horizon(inst: &Instance, reach: &[DeviceReach]) -> LeastHorizon {
    let mut length_m = dist(inst.start_m, inst.goal_m);
    let mut binding = None;
    for (i, r) in reach.iter().enumerate() {
        if !r.nowhere && r.detour_m > length_m {
            length_m = r.detour_m;
            binding = Some(i);
        }
    }
    let slots = slots_for(inst, length_m);
    LeastHorizon { length_m, binding, slots, seconds: slots as f64 * inst.slot_s }
}

/// The whole slots a flight of `length_m` needs (a move covers at most one
/// step; the relative 1e-9 keeps a flight of exactly `k` steps at `k`).
pub fn slots_for(inst: &Instance, length_m: f64) -> usize {
    let steps = length_m / inst.step_m() * (1.0 - 1e-9);
    if steps.is_finite() { steps.ceil().max(0.0) as usize } else { usize::MAX }
}

/// The distance the budget's whole slots allow one UAV to fly (m): the
/// reach of the bound's routing models, and the limit the pre-checks test.
pub fn budget_m(inst: &Instance) -> f64 {
    inst.budget_slots() as f64 * inst.step_m()
}

/// Whether linked UAVs leaving their common start cannot keep a link of
/// line-of-sight `reach` (m): the first slot that one of them moves, it
/// ends a full step from the other if that one hovers, and if both move
/// they leave the take-off zone (radius: the separation) together, where
/// they must be the separation apart, so their ends are at least a step
/// apart. A reach below one step (a step longer than the zone's radius)
/// is then broken in that slot by every schedule, up to the Rician draw.
pub fn link_unkeepable(inst: &Instance, reach: f64) -> bool {
    inst.uavs >= 2 && !inst.edges.is_empty() && inst.step_m() > inst.safe_distance_m && reach < inst.step_m()
}

/// `x` and `threshold` in dB, each with the fewest decimals (1 to 12) that
/// print them apart, so that "below the threshold" never reads as equal.
pub fn db_pair(x: f64, threshold: f64) -> (String, String) {
    let db = |v: f64| 10.0 * libm::log10(v);
    let (a, b) = (db(x), db(threshold));
    for p in 1..=12 {
        let (sa, sb) = (format!("{a:.p$}"), format!("{b:.p$}"));
        if sa != sb {
            return (sa, sb);
        }
    }
    (format!("{a:.12}"), format!("{b:.12}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_below_its_threshold_never_prints_equal() {
        let lin = |db: f64| libm::pow(10.0, db / 10.0);
        for (x, t) in [(9.93, 9.95), (9.92, 9.9), (3.0, 8.0), (9.9, 9.9000001), (-4.04, -4.0)] {
            let (a, b) = db_pair(lin(x), lin(t));
            assert_ne!(a, b, "{x} {t}");
            let (pa, pb): (f64, f64) = (a.parse().unwrap(), b.parse().unwrap());
            assert_eq!(pa < pb, x < t, "{a} {b}");
        }
        assert_eq!(db_pair(lin(3.0), lin(8.0)), ("3.0".into(), "8.0".into()));
    }
}
