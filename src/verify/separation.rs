//! (g): the closest approach of every pair along each slot's segments.

use super::*;
use crate::model::geometry::{Zones, closest_unexempt};

/// (g): the closest approach of every pair along each slot's segments,
/// exempt only while both UAVs are in the take-off or landing zone.
pub(super) fn check(s: &Schedule, tr: &Tracks, r: &mut Report) {
    let inst = &s.instance;
    let zones = Zones {
        start: [inst.start_m[0], inst.start_m[1], inst.altitude_m],
        goal: [inst.goal_m[0], inst.goal_m[1], inst.altitude_m],
        radius: inst.safe_distance_m,
    };
    let dmin = inst.safe_distance_m;
    for t in 0..tr.slots {
        for a in 0..inst.uavs {
            for b in a + 1..inst.uavs {
                let (Some(a0), Some(a1), Some(b0), Some(b1)) = (tr.pos[t][a], tr.end[t][a], tr.pos[t][b], tr.end[t][b])
                else {
                    continue;
                };
                if let Some(d) = closest_unexempt(a0, a1, b0, b1, &zones)
                    && d < dmin * (1.0 - REL) - 1e-9
                {
                    r.add(
                        Kind::SafeDistance,
                        Some(a),
                        Some(t),
                        format!("UAV {} and UAV {} come within {d:.3} m of each other (< {dmin} m)", a + 1, b + 1),
                    );
                }
            }
        }
    }
}
