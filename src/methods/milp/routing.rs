//! The routing formulation both MILP models share: a close-enough
//! routing instance over groups of nodes, how a MIP solve ended, and the
//! backend that solves it ([`MipBackend`]; HiGHS through good_lp is the
//! one in `highs.rs`).

use crate::plan::dist;

/// HiGHS's settings for one solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MipSettings {
    /// A wall-clock safety net only: when it binds, the result depends on
    /// the machine's load, and the status says so (`time limit`).
    pub time_limit_s: f64,
    /// The deterministic stop: HiGHS's branch-and-bound node limit
    /// (`mip_max_nodes`). With one thread and a fixed seed, the same model
    /// gives the same answer under any load.
    pub node_limit: u64,
    pub gap: f64,
    pub threads: u32,
}

/// A close-enough routing instance: `m` vehicles from the start to the
/// goal, nodes grouped per MD (exactly one node of each group is visited).
#[derive(Clone, Debug)]
pub struct Routing {
    pub vehicles: usize,
    /// Per MD, its nodes.
    pub groups: Vec<Vec<usize>>,
    /// Node-to-node arcs kept, with their length (m).
    pub arcs: Vec<(usize, usize, f64)>,
    /// Per node, the length from the start and to the goal (m).
    pub from_start: Vec<f64>,
    pub to_goal: Vec<f64>,
    /// The start-goal length (m).
    pub direct: f64,
    /// Speed (m/s) and time budget (s): each vehicle's path length / speed
    /// must fit the budget.
    pub speed_m_s: f64,
    pub budget_s: f64,
    /// A known cover to start from (per vehicle, its nodes in order; empty:
    /// none). The backend hands it to the solver as its first incumbent
    /// when it fits the model, so every solve has one from the start.
    pub warm_start: Vec<Vec<usize>>,
}

/// How a MIP solve ended.
#[derive(Clone, Debug, PartialEq)]
pub enum MipStatus {
    /// Optimal within the relative gap.
    Optimal,
    /// The node limit ended it (deterministic); the incumbent and the
    /// bound are valid.
    NodeLimit,
    /// The wall-clock safety net ended it; the incumbent and the bound are
    /// valid, but depend on the machine's load.
    TimeLimit,
    /// No cover fits the budget.
    Infeasible,
    /// HiGHS failed, or found no incumbent in time.
    Failed(String),
}

impl MipStatus {
    pub fn name(&self) -> String {
        match self {
            MipStatus::Optimal => "optimal".into(),
            MipStatus::NodeLimit => "node limit".into(),
            MipStatus::TimeLimit => "time limit (the wall-clock safety net: depends on the load)".into(),
            MipStatus::Infeasible => "infeasible".into(),
            MipStatus::Failed(w) => format!("failed ({w})"),
        }
    }
}

/// A solved routing instance.
#[derive(Clone, Debug, PartialEq)]
pub struct Solved {
    pub status: MipStatus,
    /// The incumbent's total length (m), if any.
    pub objective_m: Option<f64>,
    /// HiGHS's dual bound on the total length (m): no cover is shorter.
    pub bound_m: f64,
    pub gap: f64,
    /// Per vehicle, its nodes in order (vehicles that fly straight: empty).
    pub routes: Vec<Vec<usize>>,
    pub columns: usize,
    pub rows: usize,
    /// Branch-and-bound nodes HiGHS explored.
    pub nodes: u64,
}

/// A MIP solver for a routing instance.
pub trait MipBackend {
    /// The solver's name, for reports.
    fn name(&self) -> &'static str;
    /// Solves `r` with the settings `s`.
    fn solve(&self, r: &Routing, s: &MipSettings) -> Solved;
}

/// The least distance between a point of disk `(a, ra)` and one of `(b, rb)`.
pub fn clearance(a: [f64; 2], ra: f64, b: [f64; 2], rb: f64) -> f64 {
    (dist(a, b) - ra - rb).max(0.0)
}
