//! The mission-time budget.

use super::*;

/// The horizon is checked per row; the mission time must meet the budget.
pub(super) fn check(s: &Schedule, tr: &Tracks, r: &mut Report) {
    let inst = &s.instance;
    let mission = if tr.arrival.iter().all(Option::is_some) {
        tr.arrival.iter().flatten().max().map(|&k| k as f64 * s.slot_s)
    } else {
        None
    };
    r.recomputed_mission_time_s = mission;
    if let Some(mt) = mission
        && mt > inst.mission_budget_s * (1.0 + REL)
    {
        r.add(
            Kind::Budget,
            None,
            None,
            format!("mission time {mt} s exceeds the budget of {} s", inst.mission_budget_s),
        );
    }
}
