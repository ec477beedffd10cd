//! The planner kit every method shares: the flyer of an ordered plan
//! (`fly`), the connected planners' link tools (`links`), the device split
//! with its 2-opt and the lanes (`split`), and the leash that keeps a chain
//! of links within reach (`leash`). Below it: the model and the
//! simulator; above it: the MDP (`env`) and the methods.

pub mod fly;
pub mod leash;
pub mod links;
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
    let d = &inst.devices[device];
    let ok = |r: f64| {
        let q = [d.position_m[0] + r, d.position_m[1], inst.altitude_m];
        d.tx_power_w * inst.uplink.gain(q, d.position_m) / inst.md_noise_w >= inst.md_sinr_threshold * margin
    };
    if !ok(0.0) {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, MAX_COLLECTION_RADIUS_M);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if ok(mid) { lo = mid } else { hi = mid }
    }
    lo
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
}
