//! The schedule file, `dlrc-schedule/2` (docs/schedule.md): a method's
//! trajectories and scheduling, self-contained (it carries the instance
//! data needed to re-check it) and versioned.

use crate::isac::{LinkOutcome, Status};
use crate::model::{Device, Instance};
use crate::sim::Sim;
use serde::{Deserialize, Serialize};

pub const SCHEDULE_FORMAT: &str = "dlrc-schedule/2";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    pub format: String,
    pub scenario: String,
    /// The sweep instance (`fleet.uavs=3`), empty without sweeps.
    pub instance_name: String,
    /// The swept values of the instance, as numbers (empty without sweeps).
    pub sweep: Vec<crate::ir::SweepPoint>,
    pub method: String,
    /// Whether the method keeps the inter-UAV links (the verifier then
    /// requires every link in every slot).
    pub connected: bool,
    pub seed: u64,
    pub slot_s: f64,
    pub instance: InstanceData,
    pub uavs: Vec<UavTrack>,
    pub links: Vec<LinkTrack>,
    /// The sensing-only lower-layer problem (every UAV, every slot).
    pub sensing: LinkRecord,
    pub summary: Summary,
}

/// What the verifier needs to recompute everything.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InstanceData {
    pub area_m: [f64; 2],
    pub start_m: [f64; 2],
    pub goal_m: [f64; 2],
    pub altitude_m: f64,
    pub towers_m: Vec<[f64; 2]>,
    pub lines: Vec<[usize; 2]>,
    pub devices: Vec<Device>,
    pub channel: ChannelData,
    pub uavs: usize,
    pub speed_m_s: f64,
    pub flight_power_w: f64,
    pub hover_power_w: f64,
    pub safe_distance_m: f64,
    pub md_noise_w: f64,
    pub md_sinr_threshold: f64,
    pub isac: IsacData,
    pub slots: usize,
    pub mission_budget_s: f64,
    /// The mission-time target reported as met or missed (the DLR
    /// timescale); not a constraint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_s: Option<f64>,
    /// The geodetic origin of the local frame (x east, y north), when the
    /// scenario gives one; exports need it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<crate::ir::GeoOrigin>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChannelData {
    pub los_a: f64,
    pub los_b: f64,
    pub los_probability: Option<f64>,
    pub nlos_attenuation: f64,
    pub reference_gain: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IsacData {
    pub edges: Vec<[usize; 2]>,
    pub antennas: usize,
    pub rician_k: f64,
    pub reference_gain: f64,
    pub nlos_seed: u64,
    pub sinr_threshold: f64,
    pub noise_w: f64,
    pub max_power_w: f64,
    pub sense_angles_rad: Vec<f64>,
    pub beampattern_threshold_w: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UavTrack {
    pub id: usize,
    /// Slot at which the UAV is at the goal (`null` if it never gets there).
    pub arrival_slot: Option<usize>,
    pub final_position_m: [f64; 3],
    pub energy_j: f64,
    pub slots: Vec<SlotRow>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlotRow {
    pub t: usize,
    /// Position at the start of the slot, `[x, y, z]` in metres.
    pub position_m: [f64; 3],
    pub heading_rad: f64,
    pub speed_m_s: f64,
    /// The scheduled device, or `null`.
    pub device: Option<u32>,
    /// Uplink SINR of the scheduled device (linear), or `null`.
    pub sinr: Option<f64>,
    pub energy_j: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkTrack {
    pub from: usize,
    pub to: usize,
    pub slots: Vec<LinkRow>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkRow {
    pub t: usize,
    pub distance_m: f64,
    #[serde(flatten)]
    pub record: LinkRecord,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkRecord {
    pub status: Status,
    pub feasible: bool,
    /// Minimum total transmit power (W); `null` when the lower layer gave
    /// no number (an infeasible or failed solve).
    pub p_min_w: Option<f64>,
    /// `(p_max - p_min) / p_max`; `null` with `p_min_w`.
    pub margin: Option<f64>,
}

impl From<LinkOutcome> for LinkRecord {
    fn from(o: LinkOutcome) -> Self {
        let fin = |x: f64| x.is_finite().then_some(x);
        LinkRecord { status: o.status, feasible: o.feasible, p_min_w: fin(o.p_min_w), margin: fin(o.margin) }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub total_energy_j: f64,
    pub energy_per_uav_j: Vec<f64>,
    /// When the last UAV reaches the goal (`null` if one never does).
    pub mission_time_s: Option<f64>,
    pub devices_collected: usize,
    pub devices_total: usize,
    /// Slots with a link that the lower layer found infeasible.
    pub infeasible_link_slots: usize,
    pub straight_line_energy_j: f64,
    pub straight_line_time_s: f64,
    /// Set by the verifier: every constraint the method claims holds.
    pub constraints_ok: bool,
    pub violations: usize,
}

impl InstanceData {
    pub fn from_instance(inst: &Instance) -> Self {
        InstanceData {
            area_m: inst.area_m,
            start_m: inst.start_m,
            goal_m: inst.goal_m,
            altitude_m: inst.altitude_m,
            towers_m: inst.towers_m.clone(),
            lines: inst.lines.clone(),
            devices: inst.devices.clone(),
            channel: ChannelData {
                los_a: inst.uplink.los_a,
                los_b: inst.uplink.los_b,
                los_probability: inst.uplink.los_fixed,
                nlos_attenuation: inst.uplink.kappa,
                reference_gain: inst.uplink.beta,
            },
            uavs: inst.uavs,
            speed_m_s: inst.speed_m_s,
            flight_power_w: inst.propulsion.power(inst.speed_m_s),
            hover_power_w: inst.propulsion.hover_power(),
            safe_distance_m: inst.safe_distance_m,
            md_noise_w: inst.md_noise_w,
            md_sinr_threshold: inst.md_sinr_threshold,
            isac: IsacData {
                edges: inst.edges.clone(),
                antennas: inst.link.antennas,
                rician_k: inst.link.rician_k,
                reference_gain: inst.link.beta,
                nlos_seed: inst.link.seed,
                sinr_threshold: inst.isac_sinr_threshold,
                noise_w: inst.isac_noise_w,
                max_power_w: inst.max_power_w,
                sense_angles_rad: inst.sense_angles_rad.clone(),
                beampattern_threshold_w: inst.beampattern_threshold_w,
            },
            slots: inst.slots,
            mission_budget_s: inst.mission_budget_s,
            target_s: inst.target_s,
            origin: inst.origin,
        }
    }
}

impl UavTrack {
    /// The slots flown: up to the arrival at the goal (all of them if the
    /// UAV never arrives).
    pub fn flown(&self) -> &[SlotRow] {
        &self.slots[..self.arrival_slot.unwrap_or(self.slots.len()).min(self.slots.len())]
    }
}

impl Schedule {
    /// Which UAV collected each device, and at which slot: the first slot
    /// whose uplink met the threshold (ties to the lower UAV id).
    pub fn collections(&self) -> Vec<Option<(usize, usize)>> {
        let mut out: Vec<Option<(usize, usize)>> = vec![None; self.instance.devices.len()];
        let th = self.instance.md_sinr_threshold;
        for u in &self.uavs {
            for r in &u.slots {
                if let (Some(d), Some(x)) = (r.device, r.sinr) {
                    let d = d as usize;
                    if x >= th && d < out.len() && out[d].is_none_or(|(_, t)| r.t < t) {
                        out[d] = Some((u.id, r.t));
                    }
                }
            }
        }
        out
    }

    /// The schedule of a finished simulation (with `record` on).
    pub fn from_sim(sim: &Sim, method: &str, connected: bool, sensing: LinkOutcome) -> Schedule {
        let inst = sim.inst;
        let uavs: Vec<UavTrack> = (0..inst.uavs)
            .map(|m| UavTrack {
                id: m,
                arrival_slot: sim.arrival[m],
                final_position_m: sim.pos[m],
                energy_j: sim.energy_j[m],
                slots: sim.history[m]
                    .iter()
                    .map(|r| SlotRow {
                        t: r.t,
                        position_m: r.position_m,
                        heading_rad: r.heading_rad,
                        speed_m_s: r.speed_m_s,
                        device: r.device,
                        sinr: r.sinr,
                        energy_j: r.energy_j,
                    })
                    .collect(),
            })
            .collect();
        let links: Vec<LinkTrack> = inst
            .edges
            .iter()
            .enumerate()
            .map(|(e, [a, b])| LinkTrack {
                from: *a,
                to: *b,
                slots: sim.link_history[e]
                    .iter()
                    .map(|l| LinkRow { t: l.t, distance_m: l.distance_m, record: l.outcome.into() })
                    .collect(),
            })
            .collect();
        let bound = inst.straight_line_bound();
        let energy: Vec<f64> = sim.energy_j.clone();
        let mission = if sim.arrival.iter().all(Option::is_some) {
            sim.arrival.iter().flatten().max().map(|&t| t as f64 * inst.slot_s)
        } else {
            None
        };
        let infeasible = links.iter().flat_map(|l| &l.slots).filter(|r| !r.record.feasible).count();
        Schedule {
            format: SCHEDULE_FORMAT.to_string(),
            scenario: inst.scenario.clone(),
            instance_name: inst.instance.clone(),
            sweep: inst.sweep.clone(),
            method: method.to_string(),
            connected,
            seed: inst.seed,
            slot_s: inst.slot_s,
            instance: InstanceData::from_instance(inst),
            uavs,
            links,
            sensing: sensing.into(),
            summary: Summary {
                total_energy_j: energy.iter().sum(),
                energy_per_uav_j: energy,
                mission_time_s: mission,
                devices_collected: sim.collected.iter().filter(|c| **c).count(),
                devices_total: inst.devices.len(),
                infeasible_link_slots: infeasible,
                straight_line_energy_j: bound.energy_total_j,
                straight_line_time_s: bound.time_s,
                constraints_ok: false,
                violations: 0,
            },
        }
    }

    /// The per-slot rows as CSV (one row per UAV per slot; empty cells for
    /// no device and no SINR).
    pub fn to_csv(&self) -> String {
        #[derive(Serialize)]
        struct Row {
            uav: usize,
            t: usize,
            x_m: f64,
            y_m: f64,
            z_m: f64,
            heading_rad: f64,
            speed_m_s: f64,
            device: Option<u32>,
            sinr: Option<f64>,
            sinr_db: Option<f64>,
            energy_j: f64,
        }
        let mut w = csv::Writer::from_writer(Vec::new());
        for u in &self.uavs {
            for r in &u.slots {
                let row = Row {
                    uav: u.id,
                    t: r.t,
                    x_m: r.position_m[0],
                    y_m: r.position_m[1],
                    z_m: r.position_m[2],
                    heading_rad: r.heading_rad,
                    speed_m_s: r.speed_m_s,
                    device: r.device,
                    sinr: r.sinr,
                    sinr_db: r.sinr.map(|s| 10.0 * libm::log10(s)),
                    energy_j: r.energy_j,
                };
                // Writing plain numbers to memory cannot fail.
                let _ = w.serialize(row);
            }
        }
        if self.uavs.iter().all(|u| u.slots.is_empty()) {
            let _ = w.write_record([
                "uav",
                "t",
                "x_m",
                "y_m",
                "z_m",
                "heading_rad",
                "speed_m_s",
                "device",
                "sinr",
                "sinr_db",
                "energy_j",
            ]);
        }
        String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
    }

    /// JSON text (two-space indent, trailing newline): byte-identical for
    /// identical schedules.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("schedules serialise");
        s.push('\n');
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_lower_layer_numbers_are_null_not_sentinels() {
        let o = LinkOutcome::new(Status::NumericalTrouble, f64::NAN, f64::NAN, 0.1, 3);
        let r = LinkRecord::from(o);
        assert_eq!((r.p_min_w, r.margin), (None, None));
        let json = serde_json::to_string(&r).unwrap();
        assert!(json.contains("\"p_min_w\":null"), "{json}");
        let back: LinkRecord = serde_json::from_str(&json).unwrap();
        assert_eq!(back, r);
        let ok = LinkRecord::from(LinkOutcome::new(Status::Optimal, 0.05, 0.05, 0.1, 3));
        assert_eq!(ok.p_min_w, Some(0.05));
        assert!((ok.margin.unwrap() - 0.5).abs() < 1e-12);
    }
}
