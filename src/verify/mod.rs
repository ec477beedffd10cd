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

mod validate;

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
    /// Every position inside the area.
    Area,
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
            Kind::Area => "inside the area",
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
    /// Whether the method must keep the inter-UAV links (from the catalogue).
    pub links_required: bool,
    /// Link-slots the lower layer found infeasible (recomputed).
    pub infeasible_link_slots: usize,
    /// Constraints checked but not required of this method.
    pub not_required: Vec<&'static str>,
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
/// Metres of slack for positions (area, goal, start, steps).
const POS_TOL: f64 = 1e-6;
/// Relative tolerance between a recorded lower-layer number and its
/// recomputation (the methods may use another exact form of the same SDR).
const LINK_REL: f64 = 1e-5;

fn db(x: f64) -> f64 {
    10.0 * x.log10()
}

/// Verifies `s`, its verdict stamp included. With `expected` (the instance
/// compiled from the scenario), the schedule's instance section must match
/// it. Which constraints are required comes from the method catalogue
/// (`sema::methods`), never from the schedule's own `connected` flag.
pub fn verify(s: &Schedule, expected: Option<&InstanceData>) -> Report {
    check(s, expected, true)
}

/// [`verify`] without the verdict stamp (`summary.constraints_ok` and
/// `summary.violations`): for a schedule that has not been stamped yet.
pub fn verify_unstamped(s: &Schedule, expected: Option<&InstanceData>) -> Report {
    check(s, expected, false)
}

fn check(s: &Schedule, expected: Option<&InstanceData>, stamp: bool) -> Report {
    let mut r = Report { worst_link_excess: f64::NEG_INFINITY, ..Report::default() };
    if s.format != SCHEDULE_FORMAT {
        r.add(Kind::Format, None, None, format!("format `{}` is not `{SCHEDULE_FORMAT}`", s.format));
        return r;
    }
    let problems = validate::validate(s);
    if !problems.is_empty() {
        for p in problems {
            r.add(Kind::Format, None, None, p);
        }
        return r;
    }
    if let Some(e) = expected {
        compare_instances(e, &s.instance, &mut r);
    }
    required(s, &mut r);
    let tracks = tracks::check(s, &mut r);
    let collected = uplinks::check(s, &tracks, &mut r);
    r.devices_collected = collected;
    separation::check(s, &tracks, &mut r);
    isac::check(s, &tracks, &mut r);
    time::check(s, &tracks, &mut r);
    summary::check(s, &tracks, &mut r);
    if r.worst_link_excess == f64::NEG_INFINITY {
        r.worst_link_excess = f64::NAN;
    }
    if stamp {
        let (ok, n) = (r.ok(), r.violations.len());
        let sm = &s.summary;
        if sm.constraints_ok != ok || sm.violations != n {
            r.add(
                Kind::Summary,
                None,
                None,
                format!(
                    "the verdict stamp says constraints_ok = {}, violations = {}; recomputed {ok}, {n}",
                    sm.constraints_ok, sm.violations
                ),
            );
        }
    }
    r
}

/// Which constraints the schedule's method must meet (from the catalogue).
fn required(s: &Schedule, r: &mut Report) {
    match crate::sema::methods::method(&s.method) {
        Some(spec) => {
            r.links_required = spec.connected;
            if spec.connected != s.connected {
                r.add(
                    Kind::Summary,
                    None,
                    None,
                    format!(
                        "the schedule says connected = {}, but `{}` is a {} method",
                        s.connected,
                        spec.name,
                        if spec.connected { "connected" } else { "disconnected" }
                    ),
                );
            }
        }
        None => {
            // Unknown methods are held to every constraint.
            r.links_required = true;
            r.add(
                Kind::Format,
                None,
                None,
                format!("unknown method `{}`: checked against every constraint, links included", s.method),
            );
        }
    }
    if !r.links_required {
        r.not_required.push(Kind::Link.name());
    }
}

/// Each UAV's positions, segment ends and schedule per slot, from its rows.
pub(crate) struct Tracks {
    /// Slots covered by some track (at most the horizon).
    pub slots: usize,
    /// `pos[t][m]`: where UAV `m` starts slot `t` (when it is flying then).
    pub pos: Vec<Vec<Option<[f64; 3]>>>,
    /// `end[t][m]`: where that slot's move ends.
    pub end: Vec<Vec<Option<[f64; 3]>>>,
    pub sched: Vec<Vec<Option<u32>>>,
    pub energy: Vec<f64>,
    pub arrival: Vec<Option<usize>>,
}

mod tracks {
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
                    r.add(
                        Kind::Step,
                        Some(m),
                        Some(row.t),
                        format!("slot {} follows slot {}", row.t, k.saturating_sub(1)),
                    );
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
                if !in_area(p, inst.area_m, POS_TOL) {
                    out_of_area += 1;
                    // One message per excursion, not one per slot.
                    if out_of_area == 1 || (k > 0 && tr.pos[k - 1][m].is_some_and(|q| in_area(q, inst.area_m, POS_TOL)))
                    {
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
                    let full = (row.speed_m_s - v).abs() <= 1e-9 * v;
                    let onto_goal = last && dist2(next, goal) <= 1e-9 && row.speed_m_s > 0.0 && row.speed_m_s < v;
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
                tr.energy[m] += e;
                tr.pos[k][m] = Some(p);
                tr.end[k][m] = Some(next);
                tr.sched[k][m] = row.device;
                if let Some(d) = row.device {
                    if d as usize >= n_dev {
                        r.add(
                            Kind::UnknownDevice,
                            Some(m),
                            Some(row.t),
                            format!("device {d} does not exist ({n_dev} devices)"),
                        );
                        tr.sched[k][m] = None;
                    }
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
            if dist2(here, goal) <= 1e-9 {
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
}

mod uplinks {
    use super::*;

    /// (b), (h), (c), and the recorded SINR. Returns the devices collected.
    pub(super) fn check(s: &Schedule, tr: &Tracks, r: &mut Report) -> usize {
        let inst = &s.instance;
        let ch = UplinkChannel {
            los_a: inst.channel.los_a,
            los_b: inst.channel.los_b,
            los_fixed: inst.channel.los_probability,
            kappa: inst.channel.nlos_attenuation,
            beta: inst.channel.reference_gain,
        };
        let mut collected = vec![false; inst.devices.len()];
        for t in 0..tr.slots {
            for m in 0..inst.uavs {
                let Some(i) = tr.sched[t][m] else { continue };
                if let Some(k) = (0..m).find(|&k| tr.sched[t][k] == Some(i)) {
                    r.add(
                        Kind::DeviceTwice,
                        Some(m),
                        Some(t),
                        format!("device {i} is also scheduled by UAV {}", k + 1),
                    );
                }
                let Some(q) = tr.pos[t][m] else { continue };
                let dev = &inst.devices[i as usize];
                let signal = dev.tx_power_w * ch.gain(q, dev.position_m);
                let mut interf = 0.0;
                for k in 0..inst.uavs {
                    if k == m {
                        continue;
                    }
                    if let Some(j) = tr.sched[t][k] {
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
            // A SINR recorded without a scheduled device.
            for m in 0..inst.uavs {
                if tr.sched[t][m].is_none() {
                    if let Some(x) = s.uavs[m].slots.get(t).and_then(|row| row.sinr) {
                        r.add(
                            Kind::SinrRecord,
                            Some(m),
                            Some(t),
                            format!("SINR {x} recorded, but no device is scheduled"),
                        );
                    }
                }
            }
        }
        for (i, c) in collected.iter().enumerate() {
            if !c {
                r.add(Kind::DeviceMissed, None, None, format!("device {i} is never collected"));
            }
        }
        collected.iter().filter(|c| **c).count()
    }
}

mod separation {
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
                    let (Some(a0), Some(a1), Some(b0), Some(b1)) =
                        (tr.pos[t][a], tr.end[t][a], tr.pos[t][b], tr.end[t][b])
                    else {
                        continue;
                    };
                    if let Some(d) = closest_unexempt(a0, a1, b0, b1, &zones) {
                        if d < dmin * (1.0 - REL) - 1e-9 {
                            r.add(
                                Kind::SafeDistance,
                                Some(a),
                                Some(t),
                                format!(
                                    "UAV {} and UAV {} come within {d:.3} m of each other (< {dmin} m)",
                                    a + 1,
                                    b + 1
                                ),
                            );
                        }
                    }
                }
            }
        }
    }
}

mod isac {
    use super::*;

    /// Sensing for every UAV; every link in every slot where both ends fly
    /// (d, e, f, i): required of connected methods, recomputed and compared
    /// with the record for all.
    pub(super) fn check(s: &Schedule, tr: &Tracks, r: &mut Report) {
        let inst = &s.instance;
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
        compare_record(&s.sensing, &sense, None, None, "sensing", r);
        let link = LinkChannel {
            antennas: isac.antennas,
            rician_k: isac.rician_k,
            beta: isac.reference_gain,
            seed: isac.nlos_seed,
        };
        let mut g = vec![C::new(0.0, 0.0); isac.antennas];
        for (e, &[a, b]) in isac.edges.iter().enumerate() {
            let track = s.links.iter().find(|l| l.from == a && l.to == b);
            let name = format!("link UAV {} -> UAV {}", a + 1, b + 1);
            // Records for slots where the link does not exist.
            if let Some(tk) = track {
                for x in &tk.slots {
                    let live = x.t < tr.slots && tr.pos[x.t][a].is_some() && tr.pos[x.t][b].is_some();
                    if !live {
                        r.add(
                            Kind::LinkRecord,
                            Some(a),
                            Some(x.t),
                            format!("{name} has a record in a slot where one end is not flying"),
                        );
                    }
                }
            }
            for t in 0..tr.slots {
                let (Some(pa), Some(pb)) = (tr.pos[t][a], tr.pos[t][b]) else { continue };
                let d = dist2(pa, pb).sqrt();
                link.effective_channel(e, t, d, &mut g);
                let p = LinkProblem { channel: Some(&g), ..base };
                let o = solver.solve(&p);
                r.checked_links += 1;
                if !o.feasible {
                    r.infeasible_link_slots += 1;
                }
                let rec = track.and_then(|tk| tk.slots.iter().find(|x| x.t == t));
                if r.links_required {
                    let beam_ok = o.feasible && check_beam(&p, &solver.beam(&p), 1e-6).ok;
                    r.worst_link_excess = r.worst_link_excess.max((o.p_min_w - isac.max_power_w) / isac.max_power_w);
                    if !beam_ok {
                        r.add(
                            Kind::Link,
                            Some(a),
                            Some(t),
                            format!(
                                "{name} at {d:.1} m needs {:.4} W (p_max {} W, status {:?})",
                                o.p_min_w, isac.max_power_w, o.status
                            ),
                        );
                    }
                }
                // The recorded outcome must be the recomputed one (and, for a
                // connected method, be there at all).
                match rec {
                    None if r.links_required => {
                        r.add(Kind::LinkRecord, Some(a), Some(t), format!("no record for {name}"))
                    }
                    None => {}
                    Some(x) => {
                        if x.record.feasible != o.feasible {
                            r.add(
                                Kind::LinkRecord,
                                Some(a),
                                Some(t),
                                format!("{name} recorded feasible = {}, recomputed {}", x.record.feasible, o.feasible),
                            );
                        }
                        if (x.distance_m - d).abs() > POS_TOL.max(1e-9 * d) {
                            r.add(
                                Kind::LinkRecord,
                                Some(a),
                                Some(t),
                                format!("{name} recorded at {} m, the positions give {d} m", x.distance_m),
                            );
                        }
                        compare_record(&x.record, &o, Some(a), Some(t), &name, r);
                    }
                }
            }
        }
    }

    /// The recorded minimum power and margin against the recomputed ones
    /// (`null` stands for a number the lower layer could not give).
    fn compare_record(
        x: &crate::schedule::LinkRecord,
        o: &crate::isac::LinkOutcome,
        uav: Option<usize>,
        slot: Option<usize>,
        name: &str,
        r: &mut Report,
    ) {
        let close = |rec: Option<f64>, want: f64, scale: f64| match rec {
            Some(x) => want.is_finite() && (x - want).abs() <= LINK_REL * scale.max(want.abs()),
            None => !want.is_finite(),
        };
        if !close(x.p_min_w, o.p_min_w, 0.0) {
            r.add(
                Kind::LinkRecord,
                uav,
                slot,
                format!("{name}: minimum power recorded as {:?} W, recomputed {} W", x.p_min_w, o.p_min_w),
            );
        }
        if !close(x.margin, o.margin, 1.0) {
            r.add(
                Kind::LinkRecord,
                uav,
                slot,
                format!("{name}: margin recorded as {:?}, recomputed {}", x.margin, o.margin),
            );
        }
    }
}

mod time {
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
        if let Some(mt) = mission {
            if mt > inst.mission_budget_s * (1.0 + REL) {
                r.add(
                    Kind::Budget,
                    None,
                    None,
                    format!("mission time {mt} s exceeds the budget of {} s", inst.mission_budget_s),
                );
            }
        }
    }
}

mod summary {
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
