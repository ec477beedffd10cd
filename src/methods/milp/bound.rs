//! The bound model: one node per MD, arc costs the least distance between
//! two collection disks. Every P1-feasible schedule flies at least this
//! far, so the MIP's dual bound times `P(V)/V` is a lower bound on the
//! propulsion energy of every feasible schedule (docs/milp.md proves it).

use super::highs::solve_default as solve;
use super::orders::{OrderStatus, order_bound};
use super::routing::{MipSettings, MipStatus, Routing, clearance};
use crate::model::Instance;
use crate::plan::{dist, ground};
use crate::precheck::reach::{self, outer_disk};

/// Each MD's disk: a radius that contains every point where it is
/// collectable ([`outer_radius`]), with a relative safety of 1e-9. It is the
/// planners' collection radius where the gain falls with distance, and the
/// gain's envelope elsewhere (a device above the flight altitude, or one
/// heard beyond the planners' 10 km search).
pub fn radii(inst: &Instance) -> Vec<f64> {
    (0..inst.devices.len()).map(|i| outer_disk(inst, i)).collect()
}

/// The bound model of an instance (one node per MD, clearance costs).
pub fn bound_model(inst: &Instance, radius: &[f64]) -> Routing {
    let all: Vec<usize> = (0..inst.devices.len()).collect();
    bound_model_on(inst, radius, &all)
}

/// The bound model over a subset of the MDs (docs/milp.md: any subset
/// gives a valid bound, since a feasible schedule visits the subset too and
/// its path between two of them is at least their clearance).
pub fn bound_model_on(inst: &Instance, radius: &[f64], subset: &[usize]) -> Routing {
    let c: Vec<[f64; 2]> = subset.iter().map(|&i| ground(inst, i)).collect();
    let r: Vec<f64> = subset.iter().map(|&i| radius[i]).collect();
    let n = subset.len();
    let mut arcs = Vec::with_capacity(n * n.saturating_sub(1));
    for a in 0..n {
        for b in 0..n {
            if a != b {
                arcs.push((a, b, clearance(c[a], r[a], c[b], r[b])));
            }
        }
    }
    Routing {
        vehicles: inst.uavs,
        groups: (0..n).map(|i| vec![i]).collect(),
        arcs,
        from_start: (0..n).map(|i| clearance(inst.start_m, 0.0, c[i], r[i])).collect(),
        to_goal: (0..n).map(|i| clearance(c[i], r[i], inst.goal_m, 0.0)).collect(),
        direct: dist(inst.start_m, inst.goal_m),
        speed_m_s: inst.speed_m_s,
        budget_s: inst.mission_budget_s.min(inst.slots as f64 * inst.slot_s),
        warm_start: Vec::new(),
    }
}

/// MDs whose disks are pairwise at least `gap` apart (clearance), picked
/// farthest first: the MD that forces the longest detour from the start to
/// the goal, then each time the MD farthest (by least clearance) from those
/// picked, while it is at least `gap` from all of them. Ties go to the
/// lower index, so the subset is deterministic.
pub fn separated_subset(inst: &Instance, radius: &[f64], gap: f64) -> Vec<usize> {
    let n = inst.devices.len();
    let c: Vec<[f64; 2]> = (0..n).map(|i| ground(inst, i)).collect();
    let detour =
        |i: usize| clearance(inst.start_m, 0.0, c[i], radius[i]) + clearance(c[i], radius[i], inst.goal_m, 0.0);
    let Some(first) = (0..n).max_by(|&a, &b| detour(a).total_cmp(&detour(b)).then(b.cmp(&a))) else {
        return Vec::new();
    };
    let mut picked = vec![first];
    let mut near: Vec<f64> = (0..n).map(|i| clearance(c[i], radius[i], c[first], radius[first])).collect();
    loop {
        let best = (0..n).filter(|i| !picked.contains(i)).max_by(|&a, &b| near[a].total_cmp(&near[b]).then(b.cmp(&a)));
        match best {
            Some(k) if near[k] >= gap && near[k] > 0.0 => {
                picked.push(k);
                for i in 0..n {
                    near[i] = near[i].min(clearance(c[i], radius[i], c[k], radius[k]));
                }
            }
            _ => break,
        }
    }
    picked.sort_unstable();
    picked
}

/// The separations (in mean disk radii) of the subsets the bound tries;
/// the bound is the largest of their dual bounds. The first (any positive
/// clearance) is the full set when no two disks overlap.
pub const BOUND_SEPARATIONS: [f64; 8] = [0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0];

/// The lower bound on the propulsion energy of every P1-feasible schedule
/// of `inst` (J), with the status and gap of the model that gave it.
#[derive(Clone, Debug, PartialEq)]
pub struct Bound {
    pub lower_bound_j: f64,
    /// The model that gave the bound: `order bound` or `MIP`.
    pub model: &'static str,
    /// Its status: optimal (the order bound exact, or the MIP solved), a
    /// node or solve limit, infeasible.
    pub status: MipStatus,
    /// The bound model's best cover (J), if found; the bound is below it.
    pub incumbent_j: Option<f64>,
    pub gap: f64,
    pub columns: usize,
    pub rows: usize,
    /// How many MDs the model that gave the bound holds (all, or a
    /// separated subset).
    pub devices: usize,
    /// Every model tried: what it is, its bound in J, its status.
    pub tries: Vec<(String, f64, String)>,
    /// Why no schedule exists, when the status is infeasible: the device
    /// or the flight that proves it (the numbers `dlrc check` gives).
    pub cause: Option<String>,
}

/// The bound's relative slack for floating-point rounding: the simulator
/// sums a schedule's energy slot by slot, the bound multiplies metres by
/// `P(V)/V`, and the two differ by a few ulps. Without it a schedule that
/// flies the bound's path exactly (the straight line, when every disk lies
/// on it) read 9e-11 J below its bound.
pub const ROUNDING_SLACK: f64 = 1e-9;

/// The metres a verified schedule may gain through the verifier's
/// tolerances ([`crate::verify::drift_slack_m`]); the bound gives them up.
fn drift_m(inst: &Instance) -> f64 {
    crate::verify::drift_slack_m(inst.uavs, inst.slots, inst.step_m())
}

/// Energy per metre at the fleet speed: `P(V) / V`.
pub fn joules_per_metre(inst: &Instance) -> f64 {
    inst.propulsion.power(inst.speed_m_s) / inst.speed_m_s
}

/// The order bound's default SOCP-solve limit (option
/// `solver.milp.order_solves`): on every shipped scenario it ends exact
/// long before (at most 800 solves on table3).
pub const ORDER_SOLVES_DEFAULT: u64 = 20_000;

/// The proven lower bound of an instance (docs/milp.md): the order bound
/// (branch and bound over visiting orders, [`order_bound`]) and, unless it
/// is exact, the MIP's bound model over every MD and over separated
/// subsets of them; the largest, never below the straight line.
pub fn bound(inst: &Instance, s: &MipSettings, order_solves: u64) -> Bound {
    let radius = radii(inst);
    let k = joules_per_metre(inst) * (1.0 - ROUNDING_SLACK);
    if let Some(cause) = infeasible_alone(inst) {
        return Bound {
            lower_bound_j: f64::INFINITY,
            model: "device reach",
            status: MipStatus::Infeasible,
            incumbent_j: None,
            gap: f64::INFINITY,
            columns: 0,
            rows: 0,
            devices: inst.devices.len(),
            tries: vec![(format!("device reach: {cause}"), f64::INFINITY, "infeasible".into())],
            cause: Some(cause),
        };
    }
    let o = order_bound(inst, &radius, order_solves);
    let status = match o.status {
        OrderStatus::Exact => MipStatus::Optimal,
        OrderStatus::SolveLimit => MipStatus::NodeLimit,
        OrderStatus::Infeasible => MipStatus::Infeasible,
    };
    let mut b = Bound {
        lower_bound_j: k * o.lower_m - k * drift_m(inst),
        model: "order bound",
        status,
        incumbent_j: o.incumbent_m.map(|m| k * m),
        gap: o.gap(),
        columns: 0,
        rows: 0,
        devices: (0..inst.devices.len()).filter(|&i| radius[i].is_finite()).count(),
        tries: Vec::new(),
        cause: (o.status == OrderStatus::Infeasible).then(|| {
            format!(
                "no split of the {} MDs among {} UAV(s) fits the {} s allowed (the order bound's relaxation)",
                inst.devices.len(),
                inst.uavs,
                inst.budget_slots() as f64 * inst.slot_s
            )
        }),
    };
    let said = format!(
        "order bound ({} SOCPs, {} nodes, {} MDs deepest{})",
        o.solves,
        o.expanded,
        o.deepest,
        if o.troubled > 0 { format!(", {} unsolved", o.troubled) } else { String::new() }
    );
    b.tries.push((said, b.lower_bound_j, o.status.name().to_string()));
    // Exact or infeasible: the order bound is the relaxation's optimum,
    // which no MIP bound of the clearance model exceeds.
    if o.status != OrderStatus::SolveLimit {
        return b;
    }
    let mip = mip_bound_on(inst, s, &radius);
    let tries = [b.tries.clone(), mip.tries.clone()].concat();
    if mip.lower_bound_j > b.lower_bound_j {
        b = mip;
    }
    b.tries = tries;
    b
}

/// The MIP's bound model over every MD and over separated subsets of them,
/// the largest dual bound, never below the straight-line bound.
pub fn mip_bound(inst: &Instance, s: &MipSettings) -> Bound {
    mip_bound_on(inst, s, &radii(inst))
}

/// [`mip_bound`] on the disks `radius` ([`radii`], computed once by [`bound`]).
fn mip_bound_on(inst: &Instance, s: &MipSettings, radius: &[f64]) -> Bound {
    let n = inst.devices.len();
    let mean_r = if n == 0 { 0.0 } else { radius.iter().sum::<f64>() / n as f64 };
    // Two overlapping disks cost nothing to hop between, so the full set is
    // weak (and slow) where disks overlap: the subsets keep the MDs whose
    // disks are apart (docs/milp.md, "Separated subsets").
    let mut subsets: Vec<Vec<usize>> = Vec::new();
    for g in BOUND_SEPARATIONS {
        let sub = separated_subset(inst, radius, g * mean_r);
        if !sub.is_empty() && !subsets.contains(&sub) {
            subsets.push(sub);
        }
    }
    let k = joules_per_metre(inst) * (1.0 - ROUNDING_SLACK);
    let floor = inst.uavs as f64 * dist(inst.start_m, inst.goal_m);
    let mut best: Option<Bound> = None;
    let mut tries = Vec::new();
    for sub in &subsets {
        let r = bound_model_on(inst, radius, sub);
        let out = solve(&r, s);
        // Every UAV flies at least start -> goal: the bound is never below it.
        let lower = match out.status {
            MipStatus::Infeasible => f64::INFINITY,
            _ => out.bound_m.max(floor),
        };
        let b = Bound {
            lower_bound_j: k * lower - k * drift_m(inst),
            model: "MIP",
            status: out.status.clone(),
            incumbent_j: out.objective_m.map(|o| k * o),
            gap: out.gap,
            columns: out.columns,
            rows: out.rows,
            devices: sub.len(),
            tries: Vec::new(),
            cause: (out.status == MipStatus::Infeasible).then(|| {
                format!("no cover of {} MDs fits the {} s allowed (the MIP bound model)", sub.len(), r.budget_s)
            }),
        };
        tries.push((format!("MIP over {} MDs", sub.len()), b.lower_bound_j, b.status.name()));
        if best.as_ref().is_none_or(|x| b.lower_bound_j > x.lower_bound_j) {
            best = Some(b);
        }
        if best.as_ref().is_some_and(|x| x.lower_bound_j.is_infinite()) {
            break;
        }
    }
    let mut b = best.unwrap_or(Bound {
        lower_bound_j: k * floor - k * drift_m(inst),
        model: "MIP",
        status: MipStatus::Optimal,
        incumbent_j: None,
        gap: 0.0,
        columns: 0,
        rows: 0,
        devices: 0,
        tries: Vec::new(),
        cause: None,
    });
    b.tries = tries;
    b
}

/// The cause when one device alone proves that no schedule exists (the
/// same numbers as `dlrc check`'s W0006 and E0407, from
/// [`crate::precheck::reach`]): collectable from nowhere, or a least
/// flight through its disk longer than the whole slots allowed.
pub fn infeasible_alone(inst: &Instance) -> Option<String> {
    let all = reach::devices(inst);
    if let Some(i) = all.iter().position(|r| r.nowhere) {
        return Some(format!("MD {} is collectable from nowhere at flight altitude", i + 1));
    }
    let least = reach::least_horizon(inst, &all);
    if least.slots <= inst.budget_slots() {
        return None;
    }
    let allowed = inst.budget_slots() as f64 * inst.slot_s;
    Some(match least.binding {
        None => format!(
            "the straight flight from start to goal ({:.0} m) needs {} s in whole slots, more than the {allowed} s allowed",
            least.length_m, least.seconds
        ),
        Some(i) => format!(
            "MD {}: start -> in range -> goal is at least {:.0} m, {} s in whole slots, more than the {allowed} s allowed",
            i + 1,
            least.length_m,
            least.seconds
        ),
    })
}
