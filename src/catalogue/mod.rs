//! The method catalogue, as plain data: every upper-layer method a
//! scenario may name, with its options and their documented defaults
//! (docs/defaults.md lists the same table), whether it keeps the links,
//! the hardware it flies, and whether this build has it. The compiler
//! checks scenarios against it, the verifier takes from it which
//! constraints a method must meet, and `methods::build` constructs a
//! method from its entry. It links no method: adding one is its own file
//! in `src/methods/` plus one entry here and one arm in `methods::build`.

use crate::ir::{OptionValue, ScenarioIr};
use crate::units::Dim;
use std::collections::BTreeMap;

/// The kind and range of an option value.
#[derive(Clone, Copy, Debug)]
pub enum OptKind {
    Int {
        min: i64,
        max: i64,
    },
    Float {
        min: f64,
        max: f64,
    },
    Quantity {
        dim: Dim,
        min: f64,
        max: f64,
    },
    Symbol(&'static [&'static str]),
    /// A string literal (a path, say); empty when not given.
    Text,
}

#[derive(Clone, Copy, Debug)]
pub enum OptDefault {
    Int(i64),
    Float(f64),
    Symbol(&'static str),
}

#[derive(Clone, Copy, Debug)]
pub struct OptSpec {
    pub name: &'static str,
    pub kind: OptKind,
    pub default: OptDefault,
    pub doc: &'static str,
    /// When the method reads the option: every condition holds (empty:
    /// always). Setting an option its other options leave inactive is an
    /// error at `check` (E0409), and run keys leave it out.
    pub active_when: &'static [When],
    /// Values the method reads only under a condition (`polish scored`
    /// needs `refly scored`): setting one where it fails is E0409 too.
    pub value_when: &'static [(&'static str, When)],
}

/// A condition on another option of the same method: its value is one of
/// `values` (symbol options only).
#[derive(Clone, Copy, Debug)]
pub struct When {
    pub option: &'static str,
    pub values: &'static [&'static str],
}

impl When {
    /// `option` reads as one of `values` in `given` (the registry's
    /// default where `given` lacks it).
    fn holds(&self, spec: &'static MethodSpec, given: Option<&BTreeMap<String, OptionValue>>) -> bool {
        let o = Options { spec, values: given };
        self.values.contains(&o.sym(self.option))
    }
    /// `advantage gae`, `refly flown or scored`.
    pub fn describe(&self) -> String {
        format!("`{} {}`", self.option, self.values.join("` or `"))
    }
}

impl OptSpec {
    /// The option, read only under `c`.
    const fn when(self, c: &'static [When]) -> OptSpec {
        OptSpec { active_when: c, ..self }
    }
    /// The option, whose values in `v` are read only under their
    /// conditions.
    const fn values_when(self, v: &'static [(&'static str, When)]) -> OptSpec {
        OptSpec { value_when: v, ..self }
    }
}

/// Why a method's options leave a set option unread: the option (or its
/// value) and the conditions that fail.
#[derive(Clone, Debug, PartialEq)]
pub struct Inactive {
    /// `discount`, or `polish scored` for a value.
    pub what: String,
    /// What would make it read (`advantage gae`), each as the scenario
    /// has it now (`advantage rank`).
    pub needs: Vec<(String, String)>,
}

#[derive(Clone, Copy, Debug)]
pub struct MethodSpec {
    pub name: &'static str,
    pub aliases: &'static [&'static str],
    /// Keeps the inter-UAV links (checks ISAC every slot)?
    pub connected: bool,
    pub doc: &'static str,
    pub options: &'static [OptSpec],
    /// Whether this build has the method.
    pub availability: Availability,
    /// The hardware the method flies.
    pub hardware: Hardware,
}

/// Whether a method is in this build.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Availability {
    /// Built: `methods::build` constructs it.
    Built,
    /// Provided by a Cargo feature this build lacks.
    Feature(&'static str),
    /// A name the language reserves for a method not written yet.
    Reserved,
}

/// The hardware a method flies an instance on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hardware {
    /// The scenario's own: one ISAC array that senses and communicates.
    OwnArray,
    /// A separate radar (the paper's DRL-S&C): the array only
    /// communicates (no beampattern rows), the radar's mass (the option
    /// `mass`, SI) joins the payload and its power (the option `power`)
    /// the circuit power.
    SeparateRadar { mass: &'static str, power: &'static str },
}

impl MethodSpec {
    /// Whether this build can run the method.
    pub fn available(&self) -> bool {
        self.availability == Availability::Built
    }
    /// Whether the method trains on the instance (its runs take minutes to
    /// hours; `dlrc reproduce` runs it with `--learners` only).
    pub fn learns(&self) -> bool {
        crate::ir::LEARNERS.contains(&self.name)
    }
    /// Why the method cannot run here, if it cannot.
    pub fn unavailable_reason(&self) -> Option<String> {
        match self.availability {
            Availability::Built => None,
            Availability::Feature(f) => Some(format!("it needs the `{f}` feature (rebuild with `--features {f}`)")),
            Availability::Reserved => {
                Some("the name is reserved; the method is not implemented in this version".into())
            }
        }
    }
    /// The scenario as this method flies it: the scenario itself on its
    /// own array; with a separate radar, the array only communicates (the
    /// sensing angles go), the radar's mass joins the payload and its
    /// power the circuit power. The schedule carries this instance, and is
    /// verified against it.
    pub fn flown<'a>(&'static self, ir: &'a ScenarioIr) -> std::borrow::Cow<'a, ScenarioIr> {
        match self.hardware {
            Hardware::OwnArray => std::borrow::Cow::Borrowed(ir),
            Hardware::SeparateRadar { mass, power } => {
                let o = Options { spec: self, values: ir.solver.options.get(self.name) };
                let mut x = ir.clone();
                x.fleet.payload_kg += o.num(mass);
                x.fleet.circuit_power_w += o.num(power);
                x.isac.sense_angles_rad.clear();
                std::borrow::Cow::Owned(x)
            }
        }
    }
    /// Whether this method flies other hardware than the scenario's own.
    pub fn own_hardware(&self) -> bool {
        self.hardware == Hardware::OwnArray
    }
    /// Why the scenario's options for the method cannot run in this build
    /// (`backend tch` without the `tch` feature), if they cannot.
    pub fn options_unavailable(&'static self, values: Option<&BTreeMap<String, OptionValue>>) -> Option<String> {
        let o = Options { spec: self, values };
        let tch = self.spec("backend").is_some() && o.sym("backend") == "tch";
        (tch && !cfg!(feature = "tch")).then(|| {
            format!("`solver {} {{ backend tch }}` needs the `tch` feature (rebuild with `--features tch`)", self.name)
        })
    }
    fn spec(&self, name: &str) -> Option<&'static OptSpec> {
        self.options.iter().find(|o| o.name == name)
    }
    /// Whether the method reads option `name` under the options `given`
    /// (the registry's defaults for the rest).
    pub fn reads(&'static self, name: &str, given: Option<&BTreeMap<String, OptionValue>>) -> bool {
        self.spec(name).is_some_and(|o| o.active_when.iter().all(|c| c.holds(self, given)))
    }
    /// Why option `name`, set to `value`, is not read under `given`: the
    /// option's own conditions, then its value's; `None` when it is read.
    pub fn inactive(
        &'static self,
        name: &str,
        value: &OptionValue,
        given: Option<&BTreeMap<String, OptionValue>>,
    ) -> Option<Inactive> {
        let o = self.spec(name)?;
        let now = |c: &When| {
            (c.describe(), format!("`{} {}`", c.option, Options { spec: self, values: given }.sym(c.option)))
        };
        let failing: Vec<_> = o.active_when.iter().filter(|c| !c.holds(self, given)).map(now).collect();
        if !failing.is_empty() {
            return Some(Inactive { what: format!("`{name}`"), needs: failing });
        }
        let v = value.as_str();
        let failing: Vec<_> =
            o.value_when.iter().filter(|(x, c)| *x == v && !c.holds(self, given)).map(|(_, c)| now(c)).collect();
        (!failing.is_empty()).then(|| Inactive { what: format!("`{name} {v}`"), needs: failing })
    }
}

/// A method's options as the scenario gives them, every value falling back
/// to the registry's default, so each option has exactly one default.
pub struct Options<'a> {
    pub spec: &'static MethodSpec,
    pub values: Option<&'a BTreeMap<String, OptionValue>>,
}

impl Options<'_> {
    /// A numeric option (integer, float or quantity, SI).
    pub fn num(&self, name: &str) -> f64 {
        let given = self.values.and_then(|v| v.get(name)).map(|v| v.as_f64()).filter(|x| x.is_finite());
        given.unwrap_or_else(|| match self.spec.spec(name).map(|o| o.default) {
            Some(OptDefault::Int(i)) => i as f64,
            Some(OptDefault::Float(f)) => f,
            _ => f64::NAN,
        })
    }
    /// An integer option, at least 0.
    pub fn int(&self, name: &str) -> usize {
        self.num(name).max(0.0) as usize
    }
    /// A symbol option.
    pub fn sym(&self, name: &str) -> &str {
        let given = self.values.and_then(|v| v.get(name)).map(|v| v.as_str()).filter(|s| !s.is_empty());
        given.unwrap_or_else(|| match self.spec.spec(name).map(|o| o.default) {
            Some(OptDefault::Symbol(s)) => s,
            _ => "",
        })
    }
}

const fn int(name: &'static str, d: i64, min: i64, max: i64, doc: &'static str) -> OptSpec {
    OptSpec {
        name,
        kind: OptKind::Int { min, max },
        default: OptDefault::Int(d),
        doc,
        active_when: &[],
        value_when: &[],
    }
}
const fn float(name: &'static str, d: f64, min: f64, max: f64, doc: &'static str) -> OptSpec {
    OptSpec {
        name,
        kind: OptKind::Float { min, max },
        default: OptDefault::Float(d),
        doc,
        active_when: &[],
        value_when: &[],
    }
}
const fn qty(name: &'static str, dim: Dim, d: f64, min: f64, max: f64, doc: &'static str) -> OptSpec {
    OptSpec {
        name,
        kind: OptKind::Quantity { dim, min, max },
        default: OptDefault::Float(d),
        doc,
        active_when: &[],
        value_when: &[],
    }
}
const fn text(name: &'static str, doc: &'static str) -> OptSpec {
    OptSpec { name, kind: OptKind::Text, default: OptDefault::Symbol(""), doc, active_when: &[], value_when: &[] }
}
const fn sym(name: &'static str, d: &'static str, allowed: &'static [&'static str], doc: &'static str) -> OptSpec {
    OptSpec {
        name,
        kind: OptKind::Symbol(allowed),
        default: OptDefault::Symbol(d),
        doc,
        active_when: &[],
        value_when: &[],
    }
}

mod learners;
use learners::{ALWAYS_COLLECT, BUDGET_MASK, BUDGET_RESERVE, DRL_SC_OPTIONS, ENV_LINK_RESERVE, LANES, MAPPO_OPTIONS};

const MILP_TIME_LIMIT: OptSpec = qty(
    "time_limit",
    Dim::TIME,
    600.0,
    0.0,
    1e7,
    "wall-clock safety net per MIP, reported when it binds (the node limit is the deterministic stop)",
);
const MILP_NODES: OptSpec = int(
    "nodes",
    NODES_DEFAULT,
    1,
    1_000_000_000,
    "HiGHS branch-and-bound node limit per MIP: the deterministic stop (the same plan under any load)",
);
/// The MILP's default node limit (docs/milp.md, "Deterministic limits").
const NODES_DEFAULT: i64 = 20_000;
const MILP_GAP: OptSpec = float("gap", 1e-3, 0.0, 1.0, "relative optimality gap at which HiGHS stops");
const MILP_THREADS: OptSpec = int("threads", 1, 1, 256, "HiGHS threads (1: deterministic)");
const MILP_CANDIDATES: OptSpec = int("candidates", 3, 1, 16, "pass points per MD in the route model");
const MILP_NEIGHBOURS: OptSpec =
    int("neighbours", 8, 1, 10_000, "arcs kept from each pass point, to its nearest candidates");
/// The share of the line-of-sight link reach a connected planner keeps the
/// chain links within (chain-offline, milp-connected).
const LEASH: OptSpec = float(
    "leash",
    0.9,
    0.05,
    1.0,
    "share of the line-of-sight link reach the chain links are kept within (the Rician draw moves the reach by a few per cent)",
);

/// The order bound's SOCP-solve limit (`dlrc bound`, the comparisons'
/// certified gaps; docs/milp.md, "The order bound"). The bound alone reads
/// it, so it is no part of a milp run's fingerprint (`ir::BOUND_ONLY`).
const MILP_ORDER_SOLVES: OptSpec = int(
    "order_solves",
    20_000,
    0,
    100_000_000,
    "SOCP solves of the proven bound's branch and bound over visiting orders: its deterministic stop (it ends exact far sooner on the paper's scenarios); the bound only",
);

/// The options of the MILP models (`milp`, `milp-connected`, `dlrc bound`).
pub const MILP_OPTIONS: &[OptSpec] =
    &[MILP_TIME_LIMIT, MILP_NODES, MILP_GAP, MILP_THREADS, MILP_CANDIDATES, MILP_NEIGHBOURS, MILP_ORDER_SOLVES];

/// Route-model solves of the MILP methods: the first centred on the best
/// heuristic plan's SOCP pass points, each later one on the last order's.
const MILP_ROUNDS: OptSpec = int(
    "rounds",
    1,
    1,
    16,
    "route-model solves: the first centred on the best heuristic plan's SOCP pass points, each later one on the last MIP order's (until the order stops changing)",
);

/// The plans `milp` starts from: the best is the route model's centre and
/// HiGHS's first incumbent, and each is a candidate for the plan flown.
const MILP_INCUMBENTS: OptSpec = sym(
    "incumbents",
    "searches",
    &["searches", "greedy"],
    "the plans milp starts from and flies if none is beaten: Greedy-offline's and the round-robin split's, plus GA's and PSO's at their defaults (searches), or only the first two (greedy)",
);

/// The order bound's shortest cover, flown as one more candidate by
/// `milp` (`methods::milp::cover`).
const MILP_COVER: OptSpec = int(
    "cover",
    20_000,
    0,
    100_000_000,
    "SOCP solves of the search for the order bound's shortest cover (the relaxation's own routes), flown as one more candidate with the SOCP's pass points; 0: not searched",
);

/// Passes of the per-device pass-point tuning of the plan `milp` flies
/// (`plan::shares`).
const MILP_REFINE: OptSpec = int(
    "refine",
    2,
    0,
    16,
    "passes over the devices tuning each one's pass point (the SOCP's disk at a share of its radius from 0.8 to 0.97) to the slots by scratch flights, kept only where the flight improves; 0: none",
);

const MILP_METHOD_OPTIONS: &[OptSpec] = &[
    MILP_TIME_LIMIT,
    MILP_NODES,
    MILP_GAP,
    MILP_THREADS,
    MILP_CANDIDATES,
    MILP_NEIGHBOURS,
    MILP_ROUNDS,
    MILP_INCUMBENTS,
    PASSES,
    MILP_ORDER_SOLVES,
    MILP_COVER,
    MILP_REFINE,
];

const MILP_CONNECTED_OPTIONS: &[OptSpec] = &[
    MILP_TIME_LIMIT,
    MILP_NODES,
    MILP_GAP,
    MILP_THREADS,
    MILP_CANDIDATES,
    MILP_NEIGHBOURS,
    MILP_ROUNDS,
    LEASH,
    PASSES,
];

/// The learners are pure Rust (faer) and always built; `backend tch`
/// needs the `tch` feature.
const MAPPO: Availability = Availability::Built;

#[cfg(feature = "milp")]
const MILP: Availability = Availability::Built;
#[cfg(not(feature = "milp"))]
const MILP: Availability = Availability::Feature("milp");

/// How the offline plans share the devices among the UAVs.
const SPLIT: OptSpec = sym(
    "split",
    "lanes",
    &["lanes", "nearest"],
    "how devices are shared among UAVs: lateral lanes of the corridor, or round-robin nearest neighbour",
);

/// How the offline plans pass their devices: the SOCP's shortest pass
/// points for the plan's order (`plan::pass`), the method's own, or the
/// better of both in a scratch flight.
const PASSES: OptSpec = sym(
    "passes",
    "best",
    &["best", "socp", "own"],
    "pass points: the better of the method's own and the SOCP's shortest for its order (each flown once in a scratch simulation), the SOCP's, or the method's own",
);

/// Every method, in a fixed order.
pub const METHODS: &[MethodSpec] = &[
    MethodSpec {
        name: "greedy-offline",
        aliases: &[],
        connected: false,
        doc: "plans each UAV's device order up front, then flies it (paper baseline, disconnected)",
        options: &[SPLIT, PASSES],
        availability: Availability::Built,
        hardware: Hardware::OwnArray,
    },
    MethodSpec {
        name: "greedy-online",
        aliases: &[],
        connected: true,
        doc: "decides slot by slot, checking the ISAC links before each move (paper baseline, connected)",
        options: &[
            int("headings_tried", 8, 1, 360, "alternative headings tried when a move would break a link"),
            float(
                "link_reserve",
                0.1,
                0.0,
                1.0,
                "links are checked this share further away than the move takes them (beyond the paper: a reserve against the next Rician draws)",
            ),
        ],
        availability: Availability::Built,
        hardware: Hardware::OwnArray,
    },
    MethodSpec {
        name: "chain-offline",
        aliases: &["chain"],
        connected: true,
        doc: "flies Greedy-offline's plan keeping every chain link within a leash of its line-of-sight reach (dlrc, connected)",
        options: &[
            LEASH,
            sym(
                "split",
                "best",
                &["best", "lanes", "nearest"],
                "Greedy-offline's split to fly: lanes, round-robin nearest neighbour, or the better of both (each flown once in a scratch simulation)",
            ),
            PASSES,
        ],
        availability: Availability::Built,
        hardware: Hardware::OwnArray,
    },
    MethodSpec {
        name: "pso",
        aliases: &["pso-offline"],
        connected: false,
        doc: "particle swarm over assignment, order and pass points (paper baseline, disconnected)",
        options: &[
            int("particles", 40, 2, 100_000, "swarm size"),
            int("iterations", 150, 1, 1_000_000, "iterations"),
            float("inertia", 0.72, 0.0, 2.0, "inertia weight"),
            float("cognitive", 1.49, 0.0, 10.0, "pull towards a particle's own best"),
            float("social", 1.49, 0.0, 10.0, "pull towards the swarm's best"),
            qty("miss_penalty", Dim::ENERGY, 1e5, 0.0, 1e15, "fitness penalty per missed device"),
            PASSES,
        ],
        availability: Availability::Built,
        hardware: Hardware::OwnArray,
    },
    MethodSpec {
        name: "ga",
        aliases: &["ga-offline"],
        connected: false,
        doc: "genetic algorithm with permutation encoding and a UAV split (paper baseline, disconnected)",
        options: &[
            int("population", 60, 2, 100_000, "population size"),
            int("generations", 150, 1, 1_000_000, "generations"),
            float("crossover", 0.9, 0.0, 1.0, "order-crossover probability"),
            float("mutation", 0.2, 0.0, 1.0, "mutation probability"),
            int("tournament", 3, 1, 1000, "tournament size"),
            int("elite", 2, 0, 1000, "individuals copied unchanged"),
            qty("miss_penalty", Dim::ENERGY, 1e5, 0.0, 1e15, "fitness penalty per missed device"),
            PASSES,
        ],
        availability: Availability::Built,
        hardware: Hardware::OwnArray,
    },
    MethodSpec {
        name: "lane-greedy",
        aliases: &[],
        connected: true,
        doc: "the MDP's scripted lane policy: each UAV heads for the nearest device of its lane under the learners' masks (the prior DRL-SDR starts from)",
        options: &[LANES, ENV_LINK_RESERVE, BUDGET_MASK, BUDGET_RESERVE, ALWAYS_COLLECT],
        availability: Availability::Built,
        hardware: Hardware::OwnArray,
    },
    MethodSpec {
        name: "mappo",
        aliases: &["drl-sdr"],
        connected: true,
        doc: "MAPPO upper layer with the SDR lower layer (the paper's DRL-SDR)",
        options: MAPPO_OPTIONS,
        availability: MAPPO,
        hardware: Hardware::OwnArray,
    },
    MethodSpec {
        name: "drl-sc",
        aliases: &[],
        connected: true,
        doc: "MAPPO with a separate radar (the paper's DRL-S&C): the array only communicates, the radar adds payload and circuit power",
        options: DRL_SC_OPTIONS,
        availability: MAPPO,
        hardware: Hardware::SeparateRadar { mass: "radar_mass", power: "radar_power" },
    },
    MethodSpec {
        name: "milp",
        aliases: &[],
        connected: false,
        doc: "MILP route model over pass points in the MDs' disks (good_lp + HiGHS), flown as a plan (disconnected)",
        options: MILP_METHOD_OPTIONS,
        availability: MILP,
        hardware: Hardware::OwnArray,
    },
    MethodSpec {
        name: "milp-connected",
        aliases: &[],
        connected: true,
        doc: "the MILP route plan flown with every chain link kept within a leash of its reach (connected)",
        options: MILP_CONNECTED_OPTIONS,
        availability: MILP,
        hardware: Hardware::OwnArray,
    },
];

/// Looks a method up by name or alias; returns its canonical spec.
pub fn method(name: &str) -> Option<&'static MethodSpec> {
    METHODS.iter().find(|m| m.name == name || m.aliases.contains(&name))
}

/// The methods this build can run, in registry order.
pub fn available() -> impl Iterator<Item = &'static MethodSpec> {
    METHODS.iter().filter(|m| m.available())
}

/// All names and aliases, for "did you mean".
pub fn method_names() -> impl Iterator<Item = &'static str> {
    METHODS.iter().flat_map(|m| std::iter::once(m.name).chain(m.aliases.iter().copied()))
}

/// Lower-layer forms.
pub const LOWER_FORMS: &[&str] = &["reduced", "span", "full"];
