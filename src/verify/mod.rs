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
/// Metres of slack for the start and the area's edges.
pub const POS_TOL: f64 = 1e-6;
/// Metres between where a move ends and where the next row starts: the
/// verifier recomputes each move with the simulator's arithmetic, so
/// recorded tracks agree to the bit; this is what float arithmetic needs.
pub const STEP_TOL_M: f64 = 1e-9;
/// Metres within which a move ends at the goal (the simulator snaps a
/// final move that ends this close onto it).
pub const GOAL_TOL_M: f64 = 1e-6;
/// Relative tolerance on the full speed `V`.
pub const SPEED_REL: f64 = 1e-9;

/// The most a schedule's tracks can gain over exact flight through the
/// verifier's tolerances (m, all UAVs together): every row may start
/// [`STEP_TOL_M`] from the previous move's end and move
/// [`SPEED_REL`]` V tau` too far, the start may be [`POS_TOL`] off and the
/// end [`GOAL_TOL_M`] short of the goal. A proven bound on path length
/// gives up this much (`methods::milp::bound`), so that no schedule the
/// verifier accepts lies below it.
pub fn drift_slack_m(uavs: usize, slots: usize, step_m: f64) -> f64 {
    uavs as f64 * ((slots as f64 + 1.0) * (STEP_TOL_M + SPEED_REL * step_m) + POS_TOL + GOAL_TOL_M)
}
/// Relative tolerance between a recorded lower-layer number and its
/// recomputation (the methods may use another exact form of the same SDR).
const LINK_REL: f64 = 1e-5;

fn db(x: f64) -> f64 {
    10.0 * libm::log10(x)
}

/// Verifies `s`, its verdict stamp included. With `expected` (the instance
/// compiled from the scenario), the schedule's instance section must match
/// it. Which constraints are required comes from the method catalogue
/// (`crate::catalogue`), never from the schedule's own `connected` flag.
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
    match crate::catalogue::method(&s.method) {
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

mod tracks;

mod uplinks;

mod separation;

mod isac;

mod time;

mod summary;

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
