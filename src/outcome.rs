//! What a run of a method produces besides its schedule: how it ended,
//! the curves it recorded, the bounds it proved, its notes and its files;
//! and a finished solve (the verified schedule with both reports). The
//! report writers and the reproduction read these; no method is linked.

use crate::schedule::Schedule;
use crate::verify::Report;
use serde::Serialize;

/// How a method's run ended (the schedule's verdict is the verifier's).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// The method ran to its own end.
    Finished,
    /// Its iteration budget ended the search (PSO, GA).
    IterationLimit,
    /// Its time limit ended the search.
    TimeLimit,
    /// It stopped early for a stated reason.
    GaveUp(String),
}

impl RunStatus {
    /// The status as the results file writes it (`finished`,
    /// `iteration_limit`, `gave_up: why`).
    pub fn label(&self) -> String {
        match self {
            RunStatus::Finished => "finished".into(),
            RunStatus::IterationLimit => "iteration_limit".into(),
            RunStatus::TimeLimit => "time_limit".into(),
            RunStatus::GaveUp(why) => format!("gave_up: {why}"),
        }
    }
}

/// One curve a method records (e.g. best fitness per iteration).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Series {
    pub name: String,
    pub x_label: String,
    pub y_label: String,
    pub points: Vec<[f64; 2]>,
}

impl Series {
    pub fn new(name: &str, x_label: &str, y_label: &str, points: Vec<[f64; 2]>) -> Self {
        Series { name: name.into(), x_label: x_label.into(), y_label: y_label.into(), points }
    }
}

/// A bound a method proves or reports (e.g. a MIP's dual bound).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NamedBound {
    pub name: String,
    pub value: f64,
    pub unit: String,
}

/// A file a method wants written beside its schedule (a checkpoint, a
/// solver log); the CLI writes it into the instance directory.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Artefact {
    /// A plain file name (no directories).
    pub name: String,
    #[serde(skip)]
    pub bytes: Vec<u8>,
}

/// What a method returns besides the schedule it flew.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MethodReport {
    pub status: RunStatus,
    pub history: Vec<Series>,
    pub bounds: Vec<NamedBound>,
    pub notes: Vec<String>,
    pub artefacts: Vec<Artefact>,
    /// What a learning method started from and where the flown policy was
    /// found (`None` for the other methods).
    pub learning: Option<Learning>,
    /// Whose plan was flown when it is not the method's own (`GA's plan`:
    /// the MILP's own plan flew no better than its incumbent), so every
    /// output can say so; `None` when the method flew its own.
    pub flew: Option<String>,
    /// Why the run is incomplete, one line per cause (which MDs or UAVs,
    /// and why: `precheck::shortfall`); empty when every MD was collected
    /// and every UAV landed.
    pub causes: Vec<String>,
}

/// A learning method's account of what it flies: the initial policy's
/// greedy run (the same simulator as the flown one, so its energy is the
/// energy its schedule would verify with) beside the flown run, and the
/// episode whose policy flew it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Learning {
    /// Episodes trained when the initial policy was evaluated (0, or a
    /// checkpoint's count).
    pub initial_episode: u64,
    pub initial_energy_j: f64,
    pub initial_devices: usize,
    pub initial_landed: usize,
    /// The episode count of the policy whose greedy run is flown.
    pub found_at_episode: u64,
    /// Episodes trained in all.
    pub episodes: u64,
    /// The flown run is a sampled training episode of that policy, not
    /// its greedy run.
    #[serde(default)]
    pub sampled: bool,
    /// With `refly flown`: the flown run's tour re-flown as the planners
    /// fly a plan (absent without it, so records from before it read and
    /// seal as they did).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refly: Option<Refly>,
    /// The trained policy's own flight: its last greedy run in the MDP,
    /// with no re-flight, no polish and no sampled episode (absent in
    /// records from before it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_flight: Option<PolicyFlight>,
    /// With `control on`: the frozen-policy control's flight (the same run
    /// with the actor's learning rate 0), flown on a simulator of its own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<ControlFlight>,
}

/// The frozen-policy control's flight (`control on`): what the same
/// search flies with a policy that never moves.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct ControlFlight {
    pub energy_j: f64,
    pub devices: usize,
    pub landed: usize,
    /// Every device collected and every UAV landed.
    pub complete: bool,
}

/// A policy's greedy run in the MDP, as the policy alone flies it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct PolicyFlight {
    /// Episodes trained when it was evaluated.
    pub episode: u64,
    pub energy_j: f64,
    pub devices: usize,
    pub landed: usize,
    /// Every device collected and every UAV landed.
    pub complete: bool,
}

/// What re-flying the learned tour gave (`refly flown`,
/// `plan::refly`): the flown run's own flight in the MDP, its tour
/// re-flown with the planners' pass points and leash, whether the re-flown
/// flight is the one flown (it scores better: devices and landings, link
/// slots, then energy), and the initial policy's greedy run flown by the
/// same rule, the better of its two flights (the baseline the learning is
/// measured against).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Refly {
    pub mdp_energy_j: f64,
    pub reflown_energy_j: f64,
    pub flown: bool,
    pub initial_energy_j: Option<f64>,
    /// The flight flown is the initial policy's tour re-flown: it beat the
    /// flown run's both flights (the learning added nothing there).
    #[serde(default)]
    pub from_initial: bool,
    /// With `polish`: the tour flown has each UAV's order improved by
    /// 2-opt (its devices as learned), which flew better than the learned
    /// order (absent when false, so older records seal as they did).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub polished: bool,
}

impl Learning {
    /// The initial policy's energy on the flown run's footing: re-flown
    /// by the same rule when the flown run was (`refly`), else its greedy
    /// run in the MDP.
    pub fn initial_flown_j(&self) -> f64 {
        self.refly.and_then(|r| r.initial_energy_j).unwrap_or(self.initial_energy_j)
    }

    /// One line for reports: `flown: the policy after episode 320 of 2000;
    /// the initial policy (episode 0) flew 88012 J, 30 devices, 3 landed`.
    pub fn line(&self) -> String {
        let mut line = format!(
            "flown: {} of the policy after episode {} of {}; the initial policy (episode {}) flew {:.0} J with {} devices and {} UAVs landed",
            if self.sampled { "a sampled episode" } else { "the greedy run" },
            self.found_at_episode,
            self.episodes,
            self.initial_episode,
            self.initial_energy_j,
            self.initial_devices,
            self.initial_landed
        );
        if let Some(r) = &self.refly {
            line.push_str(&format!(
                "; its tour re-flown with the planners' pass points and leash{}: {:.0} J against {:.0} J in the MDP ({}){}",
                if r.polished { ", each UAV's order improved by 2-opt" } else { "" },
                r.reflown_energy_j,
                r.mdp_energy_j,
                if r.from_initial {
                    "the initial policy's tour re-flown beats both and is flown"
                } else if r.flown {
                    "the re-flown flight is flown"
                } else {
                    "the MDP's flight is flown"
                },
                r.initial_energy_j.map_or(String::new(), |e| format!("; the initial policy flown by the same rule {e:.0} J"))
            ));
        }
        if let Some(c) = &self.control {
            line.push_str(&format!(
                "; the frozen-policy control (the same search, `actor_lr 0`) flew {:.0} J with {} devices and {} UAVs landed{}",
                c.energy_j,
                c.devices,
                c.landed,
                if c.complete { "" } else { " (incomplete)" }
            ));
        }
        line
    }
}

impl MethodReport {
    pub fn finished() -> Self {
        MethodReport {
            status: RunStatus::Finished,
            history: Vec::new(),
            bounds: Vec::new(),
            notes: Vec::new(),
            artefacts: Vec::new(),
            learning: None,
            flew: None,
            causes: Vec::new(),
        }
    }
}

/// A progress callback: the fraction done, in `[0, 1]`.
pub type Progress = std::sync::Arc<dyn Fn(f64) + Send + Sync>;

/// A finished solve: the verified schedule, the verifier's report and the
/// method's own report.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub schedule: Schedule,
    pub report: Report,
    pub method: MethodReport,
}

/// A proven lower bound on the energy of every feasible schedule of an
/// instance (the order bound, or the MILP bound model), with its status
/// (`exact`: the order bound's relaxation solved; `MIP optimal`, ...) and gap.
#[derive(Clone, Debug, PartialEq)]
pub struct LowerBound {
    pub value_j: f64,
    pub status: String,
    pub gap: f64,
    /// The models tried (`order bound (800 SOCPs, ...): 63776.4 J (exact)`).
    pub models: String,
}

/// What one finished run comes to: the numbers a comparison, a results
/// file and a results page are made of (`report::Row` and
/// `reproduce::RunRecord` carry one, with what each adds).
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct RunSummary {
    /// The instance's name (its sweep values), or the scenario's without a sweep.
    pub instance: String,
    pub method: String,
    pub connected: bool,
    pub energy_j: f64,
    pub mission_time_s: Option<f64>,
    pub devices_collected: usize,
    pub devices_total: usize,
    /// Violations the verifier found (0: every constraint required holds).
    pub violations: usize,
    /// Link-slots the lower layer found infeasible (required only of
    /// connected methods).
    #[serde(default)]
    pub infeasible_link_slots: usize,
    pub straight_line_j: f64,
    /// The mission-time target (reported, not enforced).
    pub target_s: Option<f64>,
    /// How the method's run ended ([`RunStatus::label`]; empty when the
    /// method's report is not at hand, as in a merge).
    #[serde(default)]
    pub status: String,
    /// A learning method's initial policy and the episode flown.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub learning: Option<Learning>,
    /// Whose plan was flown when not the method's own
    /// ([`MethodReport::flew`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flew: Option<String>,
}

impl RunSummary {
    /// The summary of a verified schedule; `status` from the method's
    /// report when there is one.
    pub fn of(s: &Schedule, r: &Report, method: Option<&MethodReport>) -> RunSummary {
        RunSummary {
            instance: if s.instance_name.is_empty() { s.scenario.clone() } else { s.instance_name.clone() },
            method: s.method.clone(),
            connected: s.connected,
            energy_j: s.summary.total_energy_j,
            mission_time_s: s.summary.mission_time_s,
            devices_collected: s.summary.devices_collected,
            devices_total: s.summary.devices_total,
            violations: r.violations.len(),
            infeasible_link_slots: r.infeasible_link_slots,
            straight_line_j: s.summary.straight_line_energy_j,
            target_s: s.instance.target_s,
            status: method.map(|m| m.status.label()).unwrap_or_default(),
            learning: method.and_then(|m| m.learning),
            flew: method.and_then(|m| m.flew.clone()),
        }
    }
    pub fn verified(&self) -> bool {
        self.violations == 0
    }
    /// Whether the mission met its time target (`None` without one).
    pub fn target_met(&self) -> Option<bool> {
        self.target_s.map(|t| self.mission_time_s.is_some_and(|m| m <= t))
    }

    /// The CSV columns of a summary, after the instance (every CSV that
    /// lists runs writes these, in this order).
    pub const CSV_COLUMNS: [&'static str; 13] = [
        "method",
        "connected",
        "energy_j",
        "mission_time_s",
        "devices_collected",
        "devices_total",
        "violations",
        "infeasible_link_slots",
        "straight_line_j",
        "target_s",
        "target_met",
        "status",
        "flew",
    ];

    /// The values of [`Self::CSV_COLUMNS`].
    pub fn csv_values(&self) -> [String; 13] {
        [
            self.method.clone(),
            self.connected.to_string(),
            self.energy_j.to_string(),
            self.mission_time_s.map(|t| t.to_string()).unwrap_or_default(),
            self.devices_collected.to_string(),
            self.devices_total.to_string(),
            self.violations.to_string(),
            self.infeasible_link_slots.to_string(),
            self.straight_line_j.to_string(),
            self.target_s.map(|t| t.to_string()).unwrap_or_default(),
            self.target_met().map(|m| m.to_string()).unwrap_or_default(),
            self.status.clone(),
            self.flew.clone().unwrap_or_default(),
        ]
    }
}
