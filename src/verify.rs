//! The independent verifier: re-checks a schedule against every constraint
//! of P1 by recomputing from the model, never from what the method or the
//! simulator wrote down.

use crate::isac::reduced::Reduced;
use crate::isac::{LinkProblem, LowerLayer, check_beam, steering_matrix};
use crate::model::channel::{LinkChannel, UplinkChannel, dist2, sinr};
use crate::schedule::{InstanceData, SCHEDULE_FORMAT, Schedule};
use num_complex::Complex64 as C;
use serde::Serialize;
use std::fmt;

/// The constraint a violation breaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    Format,
    InstanceMismatch,
    /// eq. 1, start.
    Start,
    /// eq. 1, goal.
    Goal,
    Altitude,
    /// speed in {0, V}.
    Speed,
    /// eq. 12: the step from one slot to the next.
    Step,
    UnknownDevice,
    /// (b): a device served by two UAVs in one slot.
    DeviceTwice,
    /// (c): a device never collected.
    DeviceMissed,
    /// (h): the uplink SINR of a scheduled device.
    UplinkSinr,
    /// The recorded SINR differs from the recomputed one.
    SinrRecord,
    /// (d, e, f) for sensing alone.
    Sensing,
    /// (d, e, f, i) for an inter-UAV link.
    Link,
    /// The recorded link outcome differs from the recomputed one.
    LinkRecord,
    /// (g).
    SafeDistance,
    /// The mission-time budget.
    Budget,
    /// The horizon T.
    Horizon,
    /// eq. 10 and the energy totals.
    Energy,
    /// Summary fields that disagree with the rows.
    Summary,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Format => "format",
            Kind::InstanceMismatch => "instance mismatch",
            Kind::Start => "start position (eq. 1)",
            Kind::Goal => "goal position (eq. 1)",
            Kind::Altitude => "altitude",
            Kind::Speed => "speed in {0, V}",
            Kind::Step => "step length (eq. 12)",
            Kind::UnknownDevice => "unknown device",
            Kind::DeviceTwice => "one UAV per device per slot (b)",
            Kind::DeviceMissed => "every device collected (c)",
            Kind::UplinkSinr => "uplink SINR (h)",
            Kind::SinrRecord => "recorded uplink SINR",
            Kind::Sensing => "sensing beampattern and power (d, e, f)",
            Kind::Link => "inter-UAV link: power, beampattern, SINR (d, e, f, i)",
            Kind::LinkRecord => "recorded link outcome",
            Kind::SafeDistance => "safe distance (g)",
            Kind::Budget => "mission-time budget",
            Kind::Horizon => "horizon",
            Kind::Energy => "energy (eq. 10)",
            Kind::Summary => "summary",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Violation {
    pub kind: Kind,
    pub uav: Option<usize>,
    pub slot: Option<usize>,
    pub message: String,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.kind.name())?;
        match (self.uav, self.slot) {
            (Some(u), Some(t)) => write!(f, " [UAV {}, slot {t}]", u + 1)?,
            (Some(u), None) => write!(f, " [UAV {}]", u + 1)?,
            (None, Some(t)) => write!(f, " [slot {t}]")?,
            (None, None) => {}
        }
        write!(f, ": {}", self.message)
    }
}

/// What the verifier found.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Report {
    pub violations: Vec<Violation>,
    pub checked_slots: usize,
    pub checked_links: usize,
    pub recomputed_energy_j: f64,
    pub recomputed_mission_time_s: Option<f64>,
    pub devices_collected: usize,
    /// Largest (p_min - p_max)/p_max over required links (negative = slack).
    pub worst_link_excess: f64,
}

impl Report {
    pub fn ok(&self) -> bool {
        self.violations.is_empty()
    }
    fn add(&mut self, kind: Kind, uav: Option<usize>, slot: Option<usize>, message: String) {
        self.violations.push(Violation { kind, uav, slot, message });
    }
}

const REL: f64 = 1e-9;

fn db(x: f64) -> f64 {
    10.0 * x.log10()
}

/// Verifies `s`. With `expected` (the instance compiled from the scenario),
/// the schedule's instance section must match it.
pub fn verify(s: &Schedule, expected: Option<&InstanceData>) -> Report {
    let mut r = Report { worst_link_excess: f64::NEG_INFINITY, ..Report::default() };
    if s.format != SCHEDULE_FORMAT {
        r.add(Kind::Format, None, None, format!("format `{}` is not `{SCHEDULE_FORMAT}`", s.format));
        return r;
    }
    let inst = &s.instance;
    if let Some(e) = expected {
        compare_instances(e, inst, &mut r);
    }
    if s.uavs.len() != inst.uavs {
        r.add(Kind::Format, None, None, format!("{} UAV tracks for {} UAVs", s.uavs.len(), inst.uavs));
        return r;
    }
    let tau = s.slot_s;
    let v = inst.speed_m_s;
    let step = v * tau;
    let start = [inst.start_m[0], inst.start_m[1], inst.altitude_m];
    let goal = [inst.goal_m[0], inst.goal_m[1], inst.altitude_m];
    let ch = UplinkChannel {
        los_a: inst.channel.los_a,
        los_b: inst.channel.los_b,
        los_fixed: inst.channel.los_probability,
        kappa: inst.channel.nlos_attenuation,
        beta: inst.channel.reference_gain,
    };
    let n_dev = inst.devices.len();
    let horizon = inst.slots;
    // Positions and schedules per slot, indexed [t][m].
    let mut pos: Vec<Vec<Option<[f64; 3]>>> = vec![vec![None; inst.uavs]; horizon + 1];
    let mut sched: Vec<Vec<Option<u32>>> = vec![vec![None; inst.uavs]; horizon + 1];
    let mut energy = vec![0.0; inst.uavs];
    let mut arrival = vec![None; inst.uavs];
    // --- trajectories: eq. 1, eq. 12, speed, energy (eq. 10) ---
    for (m, u) in s.uavs.iter().enumerate() {
        let rows = &u.slots;
        if rows.is_empty() {
            r.add(Kind::Start, Some(m), None, "the track has no slots".into());
            continue;
        }
        if rows[0].t != 0 || dist2(rows[0].position_m, start) > 1e-12 {
            r.add(
                Kind::Start,
                Some(m),
                Some(rows[0].t),
                format!("starts at {:?} in slot {}, not at {:?} in slot 0", rows[0].position_m, rows[0].t, start),
            );
        }
        let mut here = rows[0].position_m;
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
            if dist2(row.position_m, here) > 1e-9 {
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
            let mut next = p;
            let last = k + 1 == rows.len();
            if row.speed_m_s != 0.0 {
                next[0] += row.speed_m_s * tau * libm::cos(row.heading_rad);
                next[1] += row.speed_m_s * tau * libm::sin(row.heading_rad);
                let full = (row.speed_m_s - v).abs() <= 1e-9 * v;
                let onto_goal = last && dist2(next, goal) <= 1e-9 && row.speed_m_s > 0.0 && row.speed_m_s < v;
                if !full && !onto_goal {
                    r.add(
                        Kind::Speed,
                        Some(m),
                        Some(row.t),
                        format!("speed {} m/s is neither 0 nor V = {v} m/s (only the final step onto the goal may be shorter)", row.speed_m_s),
                    );
                }
                if dist2(next, goal) <= 1e-9 {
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
            energy[m] += e;
            pos[row.t][m] = Some(p);
            sched[row.t][m] = row.device;
            if let Some(d) = row.device {
                if d as usize >= n_dev {
                    r.add(
                        Kind::UnknownDevice,
                        Some(m),
                        Some(row.t),
                        format!("device {d} does not exist ({n_dev} devices)"),
                    );
                    sched[row.t][m] = None;
                }
            }
            here = next;
            let _ = step;
        }
        if dist2(here, goal) <= 1e-9 {
            arrival[m] = Some(rows.len());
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
        }
        if (u.energy_j - energy[m]).abs() > 1e-6 * energy[m].max(1.0) {
            r.add(Kind::Energy, Some(m), None, format!("track energy {} J, the rows give {} J", u.energy_j, energy[m]));
        }
    }
    // --- scheduling and uplinks: (b), (h), (c) ---
    let mut collected = vec![false; n_dev];
    for t in 0..horizon {
        for m in 0..inst.uavs {
            let Some(i) = sched[t][m] else { continue };
            if let Some(k) = (0..m).find(|&k| sched[t][k] == Some(i)) {
                r.add(Kind::DeviceTwice, Some(m), Some(t), format!("device {i} is also scheduled by UAV {}", k + 1));
            }
            let Some(q) = pos[t][m] else { continue };
            let dev = &inst.devices[i as usize];
            let signal = dev.tx_power_w * ch.gain(q, dev.position_m);
            let mut interf = 0.0;
            for k in 0..inst.uavs {
                if k == m {
                    continue;
                }
                if let Some(j) = sched[t][k] {
                    let dj = &inst.devices[j as usize];
                    interf += dj.tx_power_w * ch.gain(q, dj.position_m);
                }
            }
            let g = sinr(signal, interf, inst.md_noise_w);
            if g < inst.md_sinr_threshold * (1.0 - REL) {
                r.add(
                    Kind::UplinkSinr,
                    Some(m),
                    Some(t),
                    format!("device {i}: SINR {:.3} dB < {:.3} dB", db(g), db(inst.md_sinr_threshold)),
                );
            } else {
                collected[i as usize] = true;
            }
            let rec = s.uavs[m].slots.get(t).and_then(|row| row.sinr);
            match rec {
                Some(x) if (x - g).abs() <= 1e-6 * g => {}
                other => r.add(
                    Kind::SinrRecord,
                    Some(m),
                    Some(t),
                    format!("device {i}: recorded SINR {other:?}, recomputed {g}"),
                ),
            }
        }
    }
    for (i, c) in collected.iter().enumerate() {
        if !c {
            r.add(Kind::DeviceMissed, None, None, format!("device {i} is never collected"));
        }
    }
    r.devices_collected = collected.iter().filter(|c| **c).count();
    // --- separation (g) ---
    let d2min = inst.safe_distance_m * inst.safe_distance_m;
    let station = |p: [f64; 3]| dist2(p, start) <= d2min || dist2(p, goal) <= d2min;
    for (t, row) in pos.iter().enumerate().take(horizon) {
        for a in 0..inst.uavs {
            for b in a + 1..inst.uavs {
                if let (Some(pa), Some(pb)) = (row[a], row[b]) {
                    if !station(pa) && !station(pb) && dist2(pa, pb) < d2min * (1.0 - REL) {
                        r.add(
                            Kind::SafeDistance,
                            Some(a),
                            Some(t),
                            format!(
                                "UAV {} and UAV {} are {:.3} m apart (< {} m)",
                                a + 1,
                                b + 1,
                                dist2(pa, pb).sqrt(),
                                inst.safe_distance_m
                            ),
                        );
                    }
                }
            }
        }
    }
    // --- ISAC: sensing for every UAV; links when connected (d, e, f, i) ---
    let isac = &inst.isac;
    let steer = steering_matrix(isac.antennas, &isac.sense_angles_rad);
    let mut solver = Reduced::default();
    let base = LinkProblem {
        antennas: isac.antennas,
        steering: &steer,
        directions: isac.sense_angles_rad.len(),
        channel: None,
        sinr_threshold: isac.sinr_threshold,
        noise_w: isac.noise_w,
        beampattern_threshold_w: isac.beampattern_threshold_w,
        max_power_w: isac.max_power_w,
    };
    let sense = solver.solve(&base);
    let sense_ok = sense.feasible && check_beam(&base, &solver.beam(&base), 1e-6).ok;
    if !sense_ok {
        r.add(
            Kind::Sensing,
            None,
            None,
            format!(
                "sensing alone needs {:.4} W (> p_max = {} W) in every slot of every UAV",
                sense.p_min_w, isac.max_power_w
            ),
        );
    }
    if s.sensing.feasible != sense.feasible {
        r.add(
            Kind::LinkRecord,
            None,
            None,
            format!("sensing recorded as feasible = {}, recomputed {}", s.sensing.feasible, sense.feasible),
        );
    }
    let link = LinkChannel {
        antennas: isac.antennas,
        rician_k: isac.rician_k,
        beta: isac.reference_gain,
        seed: isac.nlos_seed,
    };
    let mut g = vec![C::new(0.0, 0.0); isac.antennas];
    for (e, &[a, b]) in isac.edges.iter().enumerate() {
        let track = s.links.iter().find(|l| l.from == a && l.to == b);
        for t in 0..horizon {
            let (Some(pa), Some(pb)) = (pos[t][a], pos[t][b]) else { continue };
            let d = dist2(pa, pb).sqrt();
            link.effective_channel(e, t, d, &mut g);
            let p = LinkProblem { channel: Some(&g), ..base };
            let o = solver.solve(&p);
            r.checked_links += 1;
            let rec = track.and_then(|tr| tr.slots.iter().find(|x| x.t == t));
            if s.connected {
                let beam_ok = o.feasible && check_beam(&p, &solver.beam(&p), 1e-6).ok;
                r.worst_link_excess = r.worst_link_excess.max((o.p_min_w - isac.max_power_w) / isac.max_power_w);
                if !beam_ok {
                    r.add(
                        Kind::Link,
                        Some(a),
                        Some(t),
                        format!(
                            "link UAV {} -> UAV {} at {:.1} m needs {:.4} W (p_max {} W, status {:?})",
                            a + 1,
                            b + 1,
                            d,
                            o.p_min_w,
                            isac.max_power_w,
                            o.status
                        ),
                    );
                }
            }
            // The recorded outcome must be the recomputed one (and, for a
            // connected method, be there at all).
            match rec {
                None if s.connected => r.add(
                    Kind::LinkRecord,
                    Some(a),
                    Some(t),
                    format!("no record for link UAV {} -> UAV {}", a + 1, b + 1),
                ),
                Some(x) if x.record.feasible != o.feasible => r.add(
                    Kind::LinkRecord,
                    Some(a),
                    Some(t),
                    format!(
                        "link UAV {} -> UAV {} recorded feasible = {}, recomputed {}",
                        a + 1,
                        b + 1,
                        x.record.feasible,
                        o.feasible
                    ),
                ),
                _ => {}
            }
        }
    }
    // --- time: budget and horizon ---
    let mission = if arrival.iter().all(Option::is_some) {
        arrival.iter().flatten().max().map(|&k| k as f64 * tau)
    } else {
        None
    };
    r.recomputed_mission_time_s = mission;
    match mission {
        Some(mt) if mt > inst.mission_budget_s * (1.0 + REL) => r.add(
            Kind::Budget,
            None,
            None,
            format!("mission time {mt} s exceeds the budget of {} s", inst.mission_budget_s),
        ),
        _ => {}
    }
    // --- summary ---
    let total: f64 = energy.iter().sum();
    r.recomputed_energy_j = total;
    let sm = &s.summary;
    if (sm.total_energy_j - total).abs() > 1e-6 * total.max(1.0) {
        r.add(Kind::Energy, None, None, format!("summary energy {} J, recomputed {} J", sm.total_energy_j, total));
    }
    if sm.energy_per_uav_j.len() != energy.len()
        || sm.energy_per_uav_j.iter().zip(&energy).any(|(a, b)| (a - b).abs() > 1e-6 * b.max(1.0))
    {
        r.add(
            Kind::Energy,
            None,
            None,
            format!("per-UAV energy {:?} J, recomputed {:?} J", sm.energy_per_uav_j, energy),
        );
    }
    if sm.mission_time_s != mission {
        r.add(Kind::Summary, None, None, format!("mission time {:?} s, recomputed {:?} s", sm.mission_time_s, mission));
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
    if r.worst_link_excess == f64::NEG_INFINITY {
        r.worst_link_excess = f64::NAN;
    }
    r
}

fn compare_instances(e: &InstanceData, s: &InstanceData, r: &mut Report) {
    let a = serde_json::to_value(e).unwrap_or_default();
    let b = serde_json::to_value(s).unwrap_or_default();
    if let (serde_json::Value::Object(a), serde_json::Value::Object(b)) = (&a, &b) {
        for (k, va) in a {
            if b.get(k) != Some(va) {
                r.add(Kind::InstanceMismatch, None, None, format!("`instance.{k}` differs from the scenario"));
            }
        }
    }
}

/// Marks a schedule's summary with the verifier's verdict.
pub fn stamp(s: &mut Schedule, r: &Report) {
    s.summary.constraints_ok = r.ok();
    s.summary.violations = r.violations.len();
}
