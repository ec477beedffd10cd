//! Every summary number against its recomputation.

use super::*;

/// Every summary number against its recomputation.
pub(super) fn check(s: &Schedule, tr: &Tracks, r: &mut Report) {
    let inst = &s.instance;
    let n_dev = inst.devices.len();
    let total: f64 = tr.energy.iter().sum();
    r.recomputed_energy_j = total;
    let sm = &s.summary;
    if (sm.total_energy_j - total).abs() > 1e-6 * total.max(1.0) {
        r.add(Kind::Energy, None, None, format!("summary energy {} J, recomputed {} J", sm.total_energy_j, total));
    }
    if sm.energy_per_uav_j.len() != tr.energy.len()
        || sm.energy_per_uav_j.iter().zip(&tr.energy).any(|(a, b)| (a - b).abs() > 1e-6 * b.max(1.0))
    {
        r.add(
            Kind::Energy,
            None,
            None,
            format!("per-UAV energy {:?} J, recomputed {:?} J", sm.energy_per_uav_j, tr.energy),
        );
    }
    if sm.mission_time_s != r.recomputed_mission_time_s {
        r.add(
            Kind::Summary,
            None,
            None,
            format!("mission time {:?} s, recomputed {:?} s", sm.mission_time_s, r.recomputed_mission_time_s),
        );
    }
    if sm.devices_collected != r.devices_collected || sm.devices_total != n_dev {
        r.add(
            Kind::Summary,
            None,
            None,
            format!(
                "{} of {} devices claimed, recomputed {} of {n_dev}",
                sm.devices_collected, sm.devices_total, r.devices_collected
            ),
        );
    }
    if sm.infeasible_link_slots != r.infeasible_link_slots {
        r.add(
            Kind::Summary,
            None,
            None,
            format!(
                "{} infeasible link-slots claimed, recomputed {}",
                sm.infeasible_link_slots, r.infeasible_link_slots
            ),
        );
    }
    // The straight-line bound: every UAV flies start -> goal at V.
    let d = libm::hypot(inst.goal_m[0] - inst.start_m[0], inst.goal_m[1] - inst.start_m[1]);
    let time = d / inst.speed_m_s;
    let energy = time * inst.flight_power_w * inst.uavs as f64;
    let off = |a: f64, b: f64| (a - b).abs() > 1e-9 * b.abs().max(1.0);
    if off(sm.straight_line_time_s, time) || off(sm.straight_line_energy_j, energy) {
        r.add(
            Kind::Summary,
            None,
            None,
            format!(
                "straight-line bound recorded as {} J / {} s, recomputed {energy} J / {time} s",
                sm.straight_line_energy_j, sm.straight_line_time_s
            ),
        );
    }
}
