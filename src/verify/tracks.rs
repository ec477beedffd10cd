//! Trajectories: eq. 1, eq. 12, speed, altitude, area, energy (eq. 10)
//! and the recorded final position and arrival.

use super::*;
use crate::model::geometry::in_area;

/// eq. 1, eq. 12, speed, altitude, area, energy (eq. 10), final position.
pub(super) fn check(s: &Schedule, r: &mut Report) -> Tracks {
    let inst = &s.instance;
    let tau = s.slot_s;
    let v = inst.speed_m_s;
    let start = [inst.start_m[0], inst.start_m[1], inst.altitude_m];
    let goal = [inst.goal_m[0], inst.goal_m[1], inst.altitude_m];
    let horizon = inst.slots;
    let slots = s.uavs.iter().map(|u| u.slots.len()).max().unwrap_or(0).min(horizon);
    let m_count = inst.uavs;
    let mut tr = Tracks {
        slots,
        pos: vec![vec![None; m_count]; slots],
        end: vec![vec![None; m_count]; slots],
        sched: vec![vec![None; m_count]; slots],
        energy: vec![0.0; m_count],
        arrival: vec![None; m_count],
    };
    let n_dev = inst.devices.len();
    for (m, u) in s.uavs.iter().enumerate() {
        let rows = &u.slots;
        if rows.is_empty() {
            r.add(Kind::Start, Some(m), None, "the track has no slots".into());
            continue;
        }
        if rows[0].t != 0 || dist2(rows[0].position_m, start) > POS_TOL * POS_TOL {
            r.add(
                Kind::Start,
                Some(m),
                Some(rows[0].t),
                format!("starts at {:?} in slot {}, not at {:?} in slot 0", rows[0].position_m, rows[0].t, start),
            );
        }
        let mut here = rows[0].position_m;
        let mut out_of_area = 0usize;
        for (k, row) in rows.iter().enumerate() {
            r.checked_slots += 1;
            if row.t != k {
                r.add(Kind::Step, Some(m), Some(row.t), format!("slot {} follows slot {}", row.t, k.saturating_sub(1)));
                break;
            }
            if row.t >= horizon {
                r.add(
                    Kind::Horizon,
                    Some(m),
                    Some(row.t),
                    format!("slot {} is beyond the horizon of {horizon} slots", row.t),
                );
                break;
            }
            if dist2(row.position_m, here) > STEP_TOL_M * STEP_TOL_M {
                r.add(
                    Kind::Step,
                    Some(m),
                    Some(row.t),
                    format!("is at {:?}, but the previous move ends at {:?}", row.position_m, here),
                );
            }
            if (row.position_m[2] - inst.altitude_m).abs() > 1e-9 {
                r.add(
                    Kind::Altitude,
                    Some(m),
                    Some(row.t),
                    format!("flies at {} m, not {} m", row.position_m[2], inst.altitude_m),
                );
            }
            let p = row.position_m;
            if !in_area(p, inst.area_m, POS_TOL) {
                out_of_area += 1;
                // One message per excursion, not one per slot.
                if out_of_area == 1 || (k > 0 && tr.pos[k - 1][m].is_some_and(|q| in_area(q, inst.area_m, POS_TOL))) {
                    r.add(
                        Kind::Area,
                        Some(m),
                        Some(row.t),
                        format!(
                            "at ({:.1} m, {:.1} m), outside the area [0, {}] m x [0, {}] m",
                            p[0], p[1], inst.area_m[0], inst.area_m[1]
                        ),
                    );
                }
            }
            let mut next = p;
            let last = k + 1 == rows.len();
            if row.speed_m_s != 0.0 {
                next[0] += row.speed_m_s * tau * libm::cos(row.heading_rad);
                next[1] += row.speed_m_s * tau * libm::sin(row.heading_rad);
                let full = (row.speed_m_s - v).abs() <= SPEED_REL * v;
                let onto_goal =
                    last && dist2(next, goal) <= GOAL_TOL_M * GOAL_TOL_M && row.speed_m_s > 0.0 && row.speed_m_s < v;
                if !full && !onto_goal {
                    r.add(
                        Kind::Speed,
                        Some(m),
                        Some(row.t),
                        format!(
                            "speed {} m/s is neither 0 nor V = {v} m/s (only the final step onto the goal may be shorter)",
                            row.speed_m_s
                        ),
                    );
                }
                if dist2(next, goal) <= GOAL_TOL_M * GOAL_TOL_M {
                    next = goal;
                }
            }
            let e = if row.speed_m_s > 0.0 { inst.flight_power_w * tau } else { inst.hover_power_w * tau };
            if (row.energy_j - e).abs() > REL * e.max(1.0) * 1e3 {
                r.add(
                    Kind::Energy,
                    Some(m),
                    Some(row.t),
                    format!("slot energy {} J, the model gives {e} J", row.energy_j),
                );
            }
            tr.energy[m] += e;
            tr.pos[k][m] = Some(p);
            tr.end[k][m] = Some(next);
            tr.sched[k][m] = row.device;
            if let Some(d) = row.device
                && d as usize >= n_dev
            {
                r.add(
                    Kind::UnknownDevice,
                    Some(m),
                    Some(row.t),
                    format!(
                        "device index {d} does not exist ({n_dev} devices, indices 0 to {})",
                        n_dev.saturating_sub(1)
                    ),
                );
                tr.sched[k][m] = None;
            }
            here = next;
        }
        if !in_area(here, inst.area_m, POS_TOL) && in_area(tr_last(&tr, m), inst.area_m, POS_TOL) {
            r.add(
                Kind::Area,
                Some(m),
                None,
                format!("the track ends at ({:.1} m, {:.1} m), outside the area", here[0], here[1]),
            );
        }
        if dist2(here, u.final_position_m) > POS_TOL * POS_TOL {
            r.add(
                Kind::Summary,
                Some(m),
                None,
                format!("final position recorded as {:?}, the rows give {:?}", u.final_position_m, here),
            );
        }
        if dist2(here, goal) <= GOAL_TOL_M * GOAL_TOL_M {
            tr.arrival[m] = Some(rows.len());
            if u.arrival_slot != Some(rows.len()) {
                r.add(
                    Kind::Summary,
                    Some(m),
                    None,
                    format!("arrival slot recorded as {:?}, the rows give {}", u.arrival_slot, rows.len()),
                );
            }
        } else {
            r.add(Kind::Goal, Some(m), None, format!("ends at {:?}, not at the goal {:?}", here, goal));
            if u.arrival_slot.is_some() {
                r.add(
                    Kind::Summary,
                    Some(m),
                    None,
                    format!("arrival slot recorded as {:?}, but the UAV never reaches the goal", u.arrival_slot),
                );
            }
        }
        if (u.energy_j - tr.energy[m]).abs() > 1e-6 * tr.energy[m].max(1.0) {
            r.add(
                Kind::Energy,
                Some(m),
                None,
                format!("track energy {} J, the rows give {} J", u.energy_j, tr.energy[m]),
            );
        }
    }
    tr
}

/// The start of UAV `m`'s last recorded slot (the start when none).
fn tr_last(tr: &Tracks, m: usize) -> [f64; 3] {
    tr.pos.iter().rev().find_map(|row| row[m]).unwrap_or([0.0; 3])
}
