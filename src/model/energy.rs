//! Rotary-wing propulsion power (Zeng, Xu, Zhang 2019, eq. 12 there) and the
//! per-slot energy of eq. 10.

use crate::ir::{RotaryWing, STANDARD_GRAVITY};
use serde::{Deserialize, Serialize};

/// The derived constants of the propulsion model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Propulsion {
    /// Blade profile power in hover, `P0 = delta/8 rho s A Omega^3 R^3` (W).
    pub p0_w: f64,
    /// Induced power in hover, `Pi = (1+k) W^1.5 / sqrt(2 rho A)` (W).
    pub pi_w: f64,
    /// Mean rotor induced velocity in hover, `v0 = sqrt(W / (2 rho A))` (m/s).
    pub v0_m_s: f64,
    /// Rotor blade tip speed, `U_tip = Omega R` (m/s).
    pub u_tip_m_s: f64,
    /// Fuselage drag ratio, `d0 = S_FP / (s A)`.
    pub d0: f64,
    pub rho: f64,
    pub solidity: f64,
    pub disc_area_m2: f64,
    /// Constant extra power (circuits, a separate radar), W.
    pub circuit_w: f64,
}

impl Propulsion {
    /// Derives the constants from the physical parameters; `payload_kg` adds
    /// its weight to W.
    pub fn new(m: &RotaryWing, payload_kg: f64, circuit_w: f64) -> Self {
        let w = m.weight_n + payload_kg * STANDARD_GRAVITY;
        let (rho, s, a, omega, r) =
            (m.air_density_kg_m3, m.solidity, m.disc_area_m2, m.blade_angular_velocity_rad_s, m.rotor_radius_m);
        Propulsion {
            p0_w: m.profile_drag / 8.0 * rho * s * a * omega * omega * omega * r * r * r,
            pi_w: (1.0 + m.induced_correction) * w * w.sqrt() / (2.0 * rho * a).sqrt(),
            v0_m_s: (w / (2.0 * rho * a)).sqrt(),
            u_tip_m_s: omega * r,
            d0: m.fuselage_area_m2 / (s * a),
            rho,
            solidity: s,
            disc_area_m2: a,
            circuit_w,
        }
    }

    /// Propulsion power at horizontal speed `v` (W), circuit power included.
    pub fn power(&self, v: f64) -> f64 {
        let blade = self.p0_w * (1.0 + 3.0 * v * v / (self.u_tip_m_s * self.u_tip_m_s));
        let v0 = self.v0_m_s;
        let ratio = v * v / (2.0 * v0 * v0);
        // sqrt(1 + V^4/(4 v0^4)) - V^2/(2 v0^2), computed without cancellation:
        // for x = ratio, sqrt(1 + x^2) - x = 1 / (sqrt(1 + x^2) + x).
        let induced = self.pi_w * (1.0 / ((1.0 + ratio * ratio).sqrt() + ratio)).sqrt();
        let parasite = 0.5 * self.d0 * self.rho * self.solidity * self.disc_area_m2 * v * v * v;
        blade + induced + parasite + self.circuit_w
    }

    /// Hover power `P_b + P_r` (W), circuit power included.
    pub fn hover_power(&self) -> f64 {
        self.p0_w + self.pi_w + self.circuit_w
    }

    /// Energy of one slot (eq. 10): flying at `v` for `tau` seconds, or hovering.
    pub fn slot_energy(&self, flying: bool, v: f64, tau: f64) -> f64 {
        if flying { self.power(v) * tau } else { self.hover_power() * tau }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn zeng() -> RotaryWing {
        RotaryWing {
            name: "zeng".into(),
            weight_n: 20.0,
            air_density_kg_m3: 1.225,
            rotor_radius_m: 0.4,
            disc_area_m2: 0.503,
            blade_angular_velocity_rad_s: 300.0,
            solidity: 0.05,
            fuselage_area_m2: 0.0151,
            induced_correction: 0.1,
            profile_drag: 0.012,
        }
    }

    #[test]
    fn zeng_2019_derived_constants() {
        let p = Propulsion::new(&zeng(), 0.0, 0.0);
        assert!((p.p0_w - 79.86).abs() < 0.005, "P0 = {}", p.p0_w);
        assert!((p.pi_w - 88.63).abs() < 0.005, "Pi = {}", p.pi_w);
        assert!((p.v0_m_s - 4.03).abs() < 0.005, "v0 = {}", p.v0_m_s);
        assert!((p.u_tip_m_s - 120.0).abs() < 1e-12);
        assert!((p.d0 - 0.6).abs() < 0.001);
    }

    #[test]
    fn zeng_2019_power_at_20_m_s_and_hover() {
        let p = Propulsion::new(&zeng(), 0.0, 0.0);
        assert!((p.power(20.0) - 178.34).abs() < 0.005, "P(20) = {}", p.power(20.0));
        assert!((p.hover_power() - 168.48).abs() < 0.005, "P(0) = {}", p.hover_power());
        assert!((p.power(0.0) - p.hover_power()).abs() < 1e-9);
    }

    #[test]
    fn straight_flight_energy_from_the_notes() {
        // (0, 2500) -> (2500, 0): 3535.5 m, 176.8 s, 31.5 kJ at 20 m/s.
        let p = Propulsion::new(&zeng(), 0.0, 0.0);
        let d = (2.0f64).sqrt() * 2500.0;
        let e = d / 20.0 * p.power(20.0);
        assert!((e - 31_526.0).abs() < 1.0, "{e}");
    }

    #[test]
    fn payload_and_circuit_power_raise_the_cost() {
        let base = Propulsion::new(&zeng(), 0.0, 0.0);
        let heavy = Propulsion::new(&zeng(), 0.2, 2.0);
        assert!(heavy.hover_power() > base.hover_power() + 2.0);
        assert!(heavy.power(20.0) > base.power(20.0) + 2.0);
        let e = heavy.slot_energy(false, 0.0, 1.0);
        assert_eq!(e, heavy.hover_power());
    }
}
