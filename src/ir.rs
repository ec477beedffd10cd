//! The scenario IR: one fully elaborated instance of a scenario, every value
//! in SI units (metres, seconds, watts, joules, radians, linear ratios).
//! It is what `dlrc compile` emits and what the model builds a problem
//! instance from. Indices are 0-based here (the language is 1-based).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The IR format tag; bumped when the IR changes incompatibly.
pub const IR_FORMAT: &str = "dlrc-ir/1";

/// Standard gravity (m/s^2), to turn a mass into a weight.
pub const STANDARD_GRAVITY: f64 = 9.806_65;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScenarioIr {
    pub format: String,
    /// The scenario's name.
    pub scenario: String,
    /// The instance's name within the scenario (`fleet.uavs=3`); empty when
    /// the scenario has no sweep.
    pub instance: String,
    /// The swept values that define this instance.
    pub sweep: Vec<SweepPoint>,
    /// The master seed: every random stream not seeded explicitly derives from it.
    pub seed: u64,
    pub description: String,
    pub corridor: Corridor,
    pub devices: Devices,
    pub channel: Channel,
    pub fleet: Fleet,
    pub isac: Isac,
    pub objective: Objective,
    pub solver: Solver,
}

/// The methods whose runs read other methods' options, with those
/// methods: `milp` runs GA and PSO for its incumbents (their options are
/// part of a milp run's fingerprint, [`ScenarioIr::run_fingerprint`]).
pub const RUN_READS: &[(&str, &[&str])] = &[("milp", &["ga", "pso"])];

/// The `milp` options the bound reads (`methods::milp::settings` and
/// `order_solves`): a bound is keyed on these alone
/// ([`ScenarioIr::bound_fingerprint`]).
pub const BOUND_READS: &[&str] = &["time_limit", "nodes", "gap", "threads", "order_solves"];

/// The `milp` options that only the bound reads: no part of a milp run's
/// fingerprint ([`ScenarioIr::run_fingerprint`]), so that the bound's
/// limit never reruns a plan.
pub const BOUND_ONLY: &[&str] = &["order_solves"];

/// The methods that train (`mappo`, `drl-sc`).
pub const LEARNERS: &[&str] = &["mappo", "drl-sc"];

/// The learners' revision, part of their run keys: raised when a change of
/// dlrc's code (not of an option) makes the learners train to other bits,
/// so that no kept run or checkpoint of the old code is taken for today's.
/// 2: transcendental functions from `libm` in the learner and the MDP's
/// tour aim, Box-Muller weights at initialisation (1: before). 3: the
/// planners' flyer (which re-flies and scores the learners' tours) keeps a
/// device while it can still be collected in time and always heads home in
/// time (table3 M = 2, seed 7: 73.8 kJ, where revision 2 flew 75.2 kJ).
pub const LEARNER_REVISION: u32 = 3;

/// Whether a learner keeps the elite (`elite`): `on`, `off`, or with
/// `auto` exactly when the policy starts from a prior (`prior` not 0);
/// from scratch the elite would hold the policy to its first, random
/// tours (docs/drl-sdr.md, "The elite from scratch").
pub fn elite_on(elite: &str, prior: f64) -> bool {
    match elite {
        "on" => true,
        "off" => false,
        _ => prior != 0.0,
    }
}

impl ScenarioIr {
    /// A stable fingerprint of the compiled instance and the dlrc version
    /// (FNV-1a, 64 bit, of the version and the IR's JSON; not a security
    /// hash): results keyed by it are never taken for another scenario,
    /// option or release.
    pub fn fingerprint(&self) -> u64 {
        fnv1a(&format!("{}{}", env!("CARGO_PKG_VERSION"), serde_json::to_string(self).unwrap_or_default()))
    }

    /// The fingerprint of the instance's proven bound: [`ScenarioIr::fingerprint`]
    /// of the IR with only the `milp` options the bound model reads
    /// ([`BOUND_READS`]), so that a plan option of the MILP (its pass
    /// points, incumbents, rounds) never recomputes a bound.
    pub fn bound_fingerprint(&self) -> u64 {
        let mut ir = self.clone();
        ir.solver.options.retain(|k, _| k == "milp");
        if let Some(o) = ir.solver.options.get_mut("milp") {
            o.retain(|k, _| BOUND_READS.contains(&k.as_str()));
        }
        ir.solver.method.clear();
        ir.solver.compare.clear();
        ir.fingerprint()
    }

    /// A file-system friendly name of the instance (`uavs-3`), or `""`.
    pub fn instance_dir(&self) -> String {
        self.sweep
            .iter()
            .map(|p| {
                let short = p.parameter.rsplit('.').next().unwrap_or(&p.parameter);
                let v: String = p
                    .display
                    .chars()
                    .filter_map(|c| match c {
                        ' ' => None,
                        c if c.is_ascii_alphanumeric() || c == '.' || c == '-' => Some(c),
                        _ => Some('_'),
                    })
                    .collect();
                format!("{short}-{v}")
            })
            .collect::<Vec<_>>()
            .join("_")
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// Where the sweep stands (`fleet.uavs`).
    pub parameter: String,
    /// The value in SI units (linear for dB).
    pub value: f64,
    /// The value as written (`8 dB`, `3`).
    pub display: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Corridor {
    /// Width (x) and height (y) of the area, from the origin.
    pub area_m: [f64; 2],
    pub towers: Towers,
    pub lines: Lines,
    /// Where the local frame sits on the Earth (`origin (lat, lon[, alt])`):
    /// x is metres east and y metres north of it. Only exports use it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<GeoOrigin>,
}

/// A geodetic origin on WGS84: latitude and longitude in radians, the
/// height of the local frame's ground above mean sea level (EGM96) in
/// metres, as maps give it (exports add the geoid height where a format
/// wants the ellipsoidal one).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GeoOrigin {
    pub lat_rad: f64,
    pub lon_rad: f64,
    pub alt_m: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Towers {
    /// Towers at the given ground positions.
    Explicit { positions_m: Vec<[f64; 2]> },
    /// `count` towers evenly spaced (by arc length) along a polyline (a
    /// closed one, first vertex = last, gets no duplicate tower), each
    /// displaced by a uniform offset in `[-jitter, jitter]` on both axes.
    Along { count: u32, polyline_m: Vec<[f64; 2]>, jitter_m: f64, seed: u64 },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Lines {
    /// A line between each pair of consecutive towers.
    Chain,
    /// A chain closed into a loop (the last tower joins the first).
    Ring,
    /// Lines between the given tower pairs (0-based).
    Explicit { pairs: Vec<[u32; 2]> },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Devices {
    pub placement: Placement,
    pub tx_power_w: f64,
    pub noise_w: f64,
    /// The MD-UAV uplink SINR threshold (linear).
    pub sinr_threshold: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Placement {
    Explicit {
        positions_m: Vec<[f64; 3]>,
    },
    /// `count` devices placed uniformly along the lines (by length), each
    /// offset laterally by up to `within_m`, at a uniform height in `height_m`.
    NearLines {
        count: u32,
        within_m: f64,
        height_m: [f64; 2],
        seed: u64,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Channel {
    /// The named environment the LoS parameters came from, if any.
    pub environment: Option<String>,
    /// Al-Hourani's `a` (the paper's C), elevation angle in degrees.
    pub los_a: f64,
    /// Al-Hourani's `b` (the paper's D), per degree.
    pub los_b: f64,
    /// When set, the LoS probability is this constant instead of eq. 3.
    pub los_probability: Option<f64>,
    /// kappa: NLoS amplitude attenuation.
    pub nlos_attenuation: f64,
    /// beta: power gain at the 1 m reference distance (linear).
    pub reference_gain: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RotaryWing {
    pub name: String,
    /// W: aircraft weight (N), payload excluded.
    pub weight_n: f64,
    pub air_density_kg_m3: f64,
    pub rotor_radius_m: f64,
    pub disc_area_m2: f64,
    pub blade_angular_velocity_rad_s: f64,
    pub solidity: f64,
    pub fuselage_area_m2: f64,
    /// k: incremental correction to induced power.
    pub induced_correction: f64,
    /// delta: profile drag coefficient.
    pub profile_drag: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fleet {
    pub uavs: u32,
    pub model: RotaryWing,
    /// Extra payload mass (kg) that adds its weight to W.
    pub payload_kg: f64,
    /// Constant extra power drawn all the time (W).
    pub circuit_power_w: f64,
    pub altitude_m: f64,
    pub speed_m_s: f64,
    pub start_m: [f64; 2],
    pub goal_m: [f64; 2],
    pub safe_distance_m: f64,
    /// L: ULA elements.
    pub antennas: u32,
    pub battery_j: f64,
    /// Number of discrete headings (evenly spaced from 0 rad).
    pub headings: u32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Links {
    /// UAV m sends to UAV m+1.
    Chain,
    /// Directed links (from, to), 0-based.
    Explicit { edges: Vec<[u32; 2]> },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Receiver {
    /// f = 1_L / sqrt(L).
    Uniform,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Isac {
    pub links: Links,
    /// Resolved directed links (0-based), for convenience.
    pub edges: Vec<[u32; 2]>,
    /// gamma_th^U (linear).
    pub sinr_threshold: f64,
    pub noise_w: f64,
    pub max_power_w: f64,
    pub sense_angles_rad: Vec<f64>,
    /// Gamma: beampattern gain threshold, in watts of a^H R a.
    pub beampattern_threshold_w: f64,
    /// Rician K (linear).
    pub rician_k: f64,
    pub receiver: Receiver,
    /// beta for inter-UAV links (linear).
    pub reference_gain: f64,
    /// Seed of the per-link, per-slot NLoS draws.
    pub seed: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Objective {
    pub minimize: String,
    pub horizon_s: f64,
    pub slot_s: f64,
    pub slots: u32,
    /// The mission must end (every UAV at the goal) within this time: the
    /// objective's `within`, or the horizon when it has none (P1).
    pub mission_budget_s: f64,
    /// A mission time reported as met or missed, never enforced (the
    /// objective's `target`: the paper's 5-minute DLR timescale).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_s: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum OptionValue {
    Int(i64),
    Float(f64),
    Text(String),
}

impl OptionValue {
    pub fn as_f64(&self) -> f64 {
        match self {
            OptionValue::Int(i) => *i as f64,
            OptionValue::Float(f) => *f,
            OptionValue::Text(_) => f64::NAN,
        }
    }
    pub fn as_str(&self) -> &str {
        match self {
            OptionValue::Text(s) => s,
            _ => "",
        }
    }
}

/// The form of the lower layer (docs/isac.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LowerForm {
    /// The exact reduced dual (no system library).
    Reduced,
    /// The SDR restricted to the span, on Clarabel (feature `sdp`).
    Span,
    /// The full `L x L` SDR on Clarabel (feature `sdp`).
    Full,
}

impl LowerForm {
    pub fn name(self) -> &'static str {
        match self {
            LowerForm::Reduced => "reduced",
            LowerForm::Span => "span",
            LowerForm::Full => "full",
        }
    }
    pub fn from_name(s: &str) -> Option<LowerForm> {
        [LowerForm::Reduced, LowerForm::Span, LowerForm::Full].into_iter().find(|f| f.name() == s)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LowerLayer {
    pub form: LowerForm,
    pub tolerance: f64,
    pub max_iterations: u32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Solver {
    /// The method `dlrc solve` runs when none is named.
    pub method: String,
    /// The methods a comparison runs.
    pub compare: Vec<String>,
    /// Options of every method, defaults filled in.
    pub options: BTreeMap<String, BTreeMap<String, OptionValue>>,
    pub lower: LowerLayer,
}

/// FNV-1a, 64 bit.
pub(crate) fn fnv1a(text: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}
