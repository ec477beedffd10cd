//! The planner kit every method shares: the flyer of an ordered plan
//! (`fly`), the connected planners' link tools (`links`), the device split
//! with its 2-opt and the lanes (`split`), and the leash that keeps a chain
//! of links within reach (`leash`), and the re-flight of a learned tour
//! (`refly`). Below it: the model and the
//! simulator; above it: the MDP (`env`) and the methods.

pub mod disk;
pub mod fly;
pub mod leash;
pub mod links;
pub mod pass;
pub mod refly;
pub mod shares;
pub mod split;

use crate::model::Instance;

/// Share of a device's interference-free collection radius that the
/// planners aim inside (the rest absorbs the `V tau` step).
pub const AIM: f64 = 0.8;

/// The search cap of [`collection_radius`]: 10 km, far beyond any uplink
/// of the readings (159 m in the suburban case); a device collectable
/// further away is given this radius.
pub const MAX_COLLECTION_RADIUS_M: f64 = 10_000.0;

/// The largest horizontal distance at which `device` is collectable from
/// flight altitude without interference, with SNR `margin` (linear) to spare.
pub fn collection_radius(inst: &Instance, device: usize, margin: f64) -> f64 {
    if !collectable(inst, device, 0.0, margin) {
        return 0.0;
    }
    bisect_edge(inst, device, margin, MAX_COLLECTION_RADIUS_M, 60).0
}

/// Whether `device` is collectable without interference from flight
/// altitude at horizontal distance `r`, with SNR `margin` (linear) to spare.
pub fn collectable(inst: &Instance, device: usize, r: f64, margin: f64) -> bool {
    let d = &inst.devices[device];
    let q = [d.position_m[0] + r, d.position_m[1], inst.altitude_m];
    d.tx_power_w * inst.uplink.gain(q, d.position_m) / inst.md_noise_w >= inst.md_sinr_threshold * margin
}

/// `[lo, hi]` after `iterations` bisection steps on `[0, hi]` for the edge
/// of the collectable distances (collectable at 0 assumed).
fn bisect_edge(inst: &Instance, device: usize, margin: f64, hi: f64, iterations: usize) -> (f64, f64) {
    let (mut lo, mut hi) = (0.0, hi);
    for _ in 0..iterations {
        let mid = 0.5 * (lo + hi);
        if collectable(inst, device, mid, margin) { lo = mid } else { hi = mid }
    }
    (lo, hi)
}

/// A radius beyond which `device` is provably not collectable from flight
/// altitude without interference: every point where it is collectable lies
/// within it, whatever the channel's parameters (docs/milp.md, "The
/// disks"). The bound model needs this; the planners aim inside
/// [`collection_radius`].
///
/// - Where the gain falls with the horizontal distance, the collectable
///   points form a disk and the bisection of [`collection_radius`] finds
///   its edge (the upper end of the last bisection step). It falls when the LoS probability is fixed, or when the UAV
///   is at or above the device (the elevation angle falls with distance),
///   the sigmoid rises with the angle (`los_b >= 0`) and NLoS is no
///   stronger than LoS (`kappa <= 1`): then the amplitude
///   `p + (1 - p) kappa` falls too, and so does `amp^2 beta / d^2`.
/// - Otherwise (a device above the flight altitude, `kappa > 1`, a falling
///   sigmoid), the envelope `max(1, |kappa|)^2 beta / d^2 >= gain` gives the
///   radius in closed form: no point beyond it is collectable.
/// - No cap: the bisection runs inside the envelope's radius (the planners'
///   10 km cap once made the bound model's disk smaller than the region).
pub fn outer_radius(inst: &Instance, device: usize) -> f64 {
    let d = &inst.devices[device];
    let up = &inst.uplink;
    let dz = inst.altitude_m - d.position_m[2];
    // The envelope: amp = p + (1 - p) kappa <= max(1, |kappa|), so the gain
    // is at most max(1, |kappa|)^2 beta / d^2, and collectable needs
    // d <= d_out.
    let amp = up.kappa.abs().max(1.0);
    let d_out2 = amp * amp * up.beta * d.tx_power_w / (inst.md_noise_w * inst.md_sinr_threshold);
    if d_out2.is_nan() {
        // Nothing is provable from a NaN: no disk at all.
        return f64::INFINITY;
    }
    let envelope = (d_out2 - dz * dz).max(0.0).sqrt();
    let falls = up.los_fixed.is_some() || up.kappa == 1.0 || (dz >= 0.0 && up.los_b >= 0.0 && up.kappa <= 1.0);
    if !falls || !envelope.is_finite() {
        return envelope;
    }
    // The gain falls with distance: the edge of the disk, by bisection
    // inside the envelope (so no cap binds).
    if !collectable(inst, device, 0.0, 1.0) {
        return 0.0;
    }
    if collectable(inst, device, envelope, 1.0) {
        return envelope;
    }
    bisect_edge(inst, device, 1.0, envelope, 100).1
}

/// Every device's interference-free collection radius (no margin): the
/// one value the planners, the MDP and the route models share.
#[derive(Clone, Debug, PartialEq)]
pub struct Radii(Vec<f64>);

impl Radii {
    pub fn of(inst: &Instance) -> Radii {
        Radii((0..inst.devices.len()).map(|i| collection_radius(inst, i, 1.0)).collect())
    }
    pub fn from_vec(r: Vec<f64>) -> Radii {
        Radii(r)
    }
    pub fn into_vec(self) -> Vec<f64> {
        self.0
    }
}

impl std::ops::Deref for Radii {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.0
    }
}

/// Ground position of device `i`.
pub fn ground(inst: &Instance, i: usize) -> [f64; 2] {
    let p = inst.devices[i].position_m;
    [p[0], p[1]]
}

/// Horizontal distance.
pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    libm::hypot(a[0] - b[0], a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::MemoryLoader;

    #[test]
    fn the_collection_radius_shrinks_with_the_margin_and_is_capped() {
        let src = "import \"std/paper/xie2026\"\nscenario t extends xie2026.baseline { fleet { uavs 2 } }\n";
        let out = crate::compile_source("t.dlr", src, &MemoryLoader::default(), &[]);
        assert!(!out.has_errors(), "{:?}", out.diagnostics);
        let inst = Instance::from_ir(&out.instances[0]);
        let r1 = collection_radius(&inst, 0, 1.0);
        let r2 = collection_radius(&inst, 0, 2.0);
        assert!(r1 > r2 && r2 > 0.0, "{r1} {r2}");
        assert!(r1 < MAX_COLLECTION_RADIUS_M);
        assert_eq!(collection_radius(&inst, 0, 1e30), 0.0);
        assert_eq!(Radii::of(&inst)[0], r1);
    }

    /// The bound's disk holds every collectable point, for any channel the
    /// language accepts: sampled on a fine grid of horizontal distances,
    /// no collectable distance lies beyond `outer_radius`. The two holes an
    /// audit found are among the cases: a device heard beyond 10 km, and a
    /// device above the flight altitude with `nlos_attenuation 0` (heard
    /// only away from its vertical, where the old bisection said 0 m).
    #[test]
    fn the_outer_radius_holds_every_collectable_point() {
        use proptest::prelude::*;
        let src = "import \"std/paper/xie2026\"\nscenario t extends xie2026.baseline { fleet { uavs 1 } }\n";
        let out = crate::compile_source("t.dlr", src, &MemoryLoader::default(), &[]);
        let base = Instance::from_ir(&out.instances[0]);
        let mut runner = proptest::test_runner::TestRunner::deterministic();
        let cases = (0.0f64..2.0, -0.3f64..0.5, 0.0f64..200.0, -9.0f64..4.0, any::<bool>(), 1.0f64..20.0);
        runner
            .run(&cases, |(kappa, los_b, height, log_power, fixed, a)| {
                let mut inst = base.clone();
                inst.uplink.kappa = kappa;
                inst.uplink.los_b = los_b;
                inst.uplink.los_a = a;
                inst.uplink.los_fixed = fixed.then_some(0.3);
                inst.devices[0].position_m[2] = height;
                inst.devices[0].tx_power_w = libm::pow(10.0, log_power);
                let outer = outer_radius(&inst, 0);
                let ok = |r: f64| collectable(&inst, 0, r, 1.0);
                // Out to 50 km, finer near the device.
                for k in 0..4000 {
                    let r = 50_000.0 * (k as f64 / 4000.0).powi(2);
                    prop_assert!(!ok(r) || r <= outer * (1.0 + 1e-9), "collectable at {r} m, outer {outer} m");
                }
                Ok(())
            })
            .unwrap();
        // The two holes, by name: a 1 kW device (heard at 15.8 km, past the
        // planners' 10 km cap), and a device at 150 m under 80 m with
        // kappa = 0 (not heard overhead, heard from about 1 km).
        let mut far = base.clone();
        far.devices[0].tx_power_w = 1000.0;
        assert!(outer_radius(&far, 0) > 15_000.0, "{}", outer_radius(&far, 0));
        let mut above = base.clone();
        above.uplink.kappa = 0.0;
        above.devices[0].position_m[2] = 150.0;
        above.devices[0].tx_power_w = 1.0;
        assert_eq!(collection_radius(&above, 0, 1.0), 0.0, "the planners' radius");
        assert!(outer_radius(&above, 0) > 100.0, "{}", outer_radius(&above, 0));
    }
}
