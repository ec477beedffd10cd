//! The section fields as data: for every plain quantity field of a
//! scenario, its path, dimension, bound, comparison, default and doc, in
//! one table. `elaborate` reads each of these fields through its entry
//! (`Cx::field`), and a test checks that docs/defaults.md states every
//! default given here. Fields with structure (points, lists, modifiers,
//! defaults derived from other fields) are read by their section's code.

use super::units::Dim;
use crate::syntax::ast::Cmp;

/// What a value must satisfy besides its dimension.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    Any,
    Positive,
    NonNegative,
    Probability,
}

/// One plain quantity field.
#[derive(Clone, Copy, Debug)]
pub struct FieldSpec {
    /// `section.field` (or `model.field` for rotary-wing definitions).
    pub path: &'static str,
    pub dim: Dim,
    pub bound: Bound,
    /// The comparison the field is written with (`sinr >= 8 dB`).
    pub cmp: Option<Cmp>,
    /// The default in SI, `None` when the field is required.
    pub default: Option<f64>,
    /// The default as docs/defaults.md writes it.
    pub default_doc: &'static str,
    pub doc: &'static str,
}

impl FieldSpec {
    /// The field's name within its section.
    pub fn name(&self) -> &'static str {
        self.path.rsplit('.').next().unwrap_or(self.path)
    }
}

const fn req(path: &'static str, dim: Dim, bound: Bound, cmp: Option<Cmp>, doc: &'static str) -> FieldSpec {
    FieldSpec { path, dim, bound, cmp, default: None, default_doc: "", doc }
}

const fn opt(
    path: &'static str,
    dim: Dim,
    bound: Bound,
    default: f64,
    default_doc: &'static str,
    doc: &'static str,
) -> FieldSpec {
    FieldSpec { path, dim, bound, cmp: None, default: Some(default), default_doc, doc }
}

pub const DEVICES_POWER: FieldSpec = req("devices.power", Dim::POWER, Bound::Positive, None, "MD transmit power");
pub const DEVICES_SINR: FieldSpec =
    req("devices.sinr", Dim::NONE, Bound::Positive, Some(Cmp::Ge), "MD uplink SINR threshold (eq. 5, h)");
pub const DEVICES_NOISE: FieldSpec = req("devices.noise", Dim::POWER, Bound::Positive, None, "MD uplink noise power");
pub const CHANNEL_NLOS: FieldSpec = opt(
    "channel.nlos_attenuation",
    Dim::NONE,
    Bound::Probability,
    0.2,
    "0.2",
    "NLoS amplitude attenuation kappa (eq. 4)",
);
pub const CHANNEL_BETA: FieldSpec = opt(
    "channel.reference_gain",
    Dim::NONE,
    Bound::Positive,
    1e-6,
    "-60 dB",
    "MD channel power gain at 1 m, beta (eq. 4)",
);
pub const FLEET_PAYLOAD: FieldSpec =
    opt("fleet.payload", Dim::MASS, Bound::NonNegative, 0.0, "0 kg", "extra payload mass, added to the weight");
pub const FLEET_CIRCUIT: FieldSpec =
    opt("fleet.circuit_power", Dim::POWER, Bound::NonNegative, 0.0, "0 W", "constant circuit power");
pub const FLEET_ALTITUDE: FieldSpec = req("fleet.altitude", Dim::LENGTH, Bound::Positive, None, "flight altitude H");
pub const FLEET_SPEED: FieldSpec = req("fleet.speed", Dim::SPEED, Bound::Positive, None, "flight speed V");
pub const FLEET_SEPARATION: FieldSpec =
    req("fleet.separation", Dim::LENGTH, Bound::NonNegative, Some(Cmp::Ge), "safe distance d_min (g)");
pub const FLEET_BATTERY: FieldSpec =
    opt("fleet.battery", Dim::ENERGY, Bound::Positive, 300e3, "300 kJ", "battery energy E_total");
pub const MODEL_AIR_DENSITY: FieldSpec =
    req("model.air_density", Dim::DENSITY, Bound::Positive, None, "air density rho");
pub const MODEL_ROTOR_RADIUS: FieldSpec =
    req("model.rotor_radius", Dim::LENGTH, Bound::Positive, None, "rotor radius R");
pub const MODEL_DISC_AREA: FieldSpec = req("model.disc_area", Dim::AREA, Bound::Positive, None, "rotor disc area A");
pub const MODEL_OMEGA: FieldSpec =
    req("model.blade_angular_velocity", Dim::ANGULAR_VELOCITY, Bound::Positive, None, "blade angular velocity Omega");
pub const MODEL_SOLIDITY: FieldSpec = req("model.solidity", Dim::NONE, Bound::Probability, None, "rotor solidity s");
pub const MODEL_FUSELAGE: FieldSpec =
    req("model.fuselage_area", Dim::AREA, Bound::NonNegative, None, "fuselage equivalent flat-plate area S_FP");
pub const MODEL_INDUCED: FieldSpec =
    req("model.induced_correction", Dim::NONE, Bound::NonNegative, None, "induced power correction k");
pub const MODEL_DRAG: FieldSpec =
    req("model.profile_drag", Dim::NONE, Bound::NonNegative, None, "profile drag coefficient delta");
pub const ISAC_SINR: FieldSpec =
    req("isac.sinr", Dim::NONE, Bound::Positive, Some(Cmp::Ge), "inter-UAV SINR threshold gamma_th (eq. 9, i)");
pub const ISAC_NOISE: FieldSpec = req("isac.noise", Dim::POWER, Bound::Positive, None, "inter-UAV noise power sigma^2");
pub const ISAC_POWER: FieldSpec =
    req("isac.power", Dim::POWER, Bound::Positive, Some(Cmp::Le), "transmit power budget p_max (f)");
pub const ISAC_RICIAN: FieldSpec =
    opt("isac.rician", Dim::NONE, Bound::NonNegative, 10.0, "10 dB", "Rician factor K of the inter-UAV link (eq. 8)");
pub const ISAC_BETA: FieldSpec = opt(
    "isac.reference_gain",
    Dim::NONE,
    Bound::Positive,
    1e-6,
    "-60 dB",
    "inter-UAV channel power gain at 1 m (eq. 8)",
);
pub const LOWER_TOLERANCE: FieldSpec = opt(
    "solver.lower.tolerance",
    Dim::NONE,
    Bound::Positive,
    crate::isac::reduced::DEFAULT_TOLERANCE,
    "tolerance 1e-8",
    "relative gap of the lower-layer solve",
);

/// Every tabled field.
pub const FIELDS: &[FieldSpec] = &[
    DEVICES_POWER,
    DEVICES_SINR,
    DEVICES_NOISE,
    CHANNEL_NLOS,
    CHANNEL_BETA,
    FLEET_PAYLOAD,
    FLEET_CIRCUIT,
    FLEET_ALTITUDE,
    FLEET_SPEED,
    FLEET_SEPARATION,
    FLEET_BATTERY,
    MODEL_AIR_DENSITY,
    MODEL_ROTOR_RADIUS,
    MODEL_DISC_AREA,
    MODEL_OMEGA,
    MODEL_SOLIDITY,
    MODEL_FUSELAGE,
    MODEL_INDUCED,
    MODEL_DRAG,
    ISAC_SINR,
    ISAC_NOISE,
    ISAC_POWER,
    ISAC_RICIAN,
    ISAC_BETA,
    LOWER_TOLERANCE,
];

/// One whole-number field (a count), read exactly (not through f64).
#[derive(Clone, Copy, Debug)]
pub struct CountSpec {
    pub path: &'static str,
    pub min: u64,
    pub max: u64,
    /// `None` when the field is required.
    pub default: Option<u64>,
    pub doc: &'static str,
}

impl CountSpec {
    pub fn name(&self) -> &'static str {
        self.path.rsplit('.').next().unwrap_or(self.path)
    }
}

pub const SEED: CountSpec =
    CountSpec { path: "seed", min: 0, max: u64::MAX, default: Some(1), doc: "the master seed of every random stream" };
pub const FLEET_UAVS: CountSpec =
    CountSpec { path: "fleet.uavs", min: 1, max: crate::limits::MAX_UAVS as u64, default: None, doc: "UAVs M" };
pub const FLEET_ANTENNAS: CountSpec = CountSpec {
    path: "fleet.antennas",
    min: 1,
    max: crate::limits::MAX_ANTENNAS as u64,
    default: None,
    doc: "ULA antennas L",
};
pub const FLEET_HEADINGS: CountSpec = CountSpec {
    path: "fleet.headings",
    min: 2,
    max: 360,
    default: Some(16),
    doc: "discrete headings (DRL action set)",
};
pub const LOWER_MAX_ITERATIONS: CountSpec = CountSpec {
    path: "solver.lower.max_iterations",
    min: 1,
    max: 100_000,
    default: Some(crate::isac::reduced::DEFAULT_MAX_ITERATIONS as u64),
    doc: "Newton-step budget of the lower-layer solve",
};

/// Every tabled count.
pub const COUNTS: &[CountSpec] = &[SEED, FLEET_UAVS, FLEET_ANTENNAS, FLEET_HEADINGS, LOWER_MAX_ITERATIONS];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_unique_and_documented() {
        for (k, f) in FIELDS.iter().enumerate() {
            assert!(!f.doc.is_empty(), "{}", f.path);
            assert!(FIELDS[..k].iter().all(|g| g.path != f.path), "{} twice", f.path);
            assert_eq!(f.default.is_some(), !f.default_doc.is_empty(), "{}", f.path);
        }
    }
}
