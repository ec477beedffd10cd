//! The problem instance of P1 built from one [`ScenarioIr`]: concrete
//! towers, lines and devices (seeded, identical on every machine), the UAV
//! and channel parameters, and the time grid.

use super::channel::{LinkChannel, LinkDraws, UplinkChannel};
use super::energy::Propulsion;
use super::rng::Rng;
use crate::ir::{Lines, Placement, ScenarioIr, Towers};
use num_complex::Complex64 as C;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A monitoring device.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Device {
    /// 0-based id (schedules show it as given here).
    pub id: u32,
    pub position_m: [f64; 3],
    pub tx_power_w: f64,
}

/// Everything the simulator, the methods and the verifier need.
#[derive(Clone, Debug)]
pub struct Instance {
    pub scenario: String,
    pub instance: String,
    /// The swept values that define this instance (empty without sweeps).
    pub sweep: Vec<crate::ir::SweepPoint>,
    pub seed: u64,
    pub area_m: [f64; 2],
    pub towers_m: Vec<[f64; 2]>,
    pub lines: Vec<[usize; 2]>,
    pub devices: Vec<Device>,
    pub uplink: UplinkChannel,
    pub md_noise_w: f64,
    pub md_sinr_threshold: f64,
    pub uavs: usize,
    pub altitude_m: f64,
    pub speed_m_s: f64,
    pub start_m: [f64; 2],
    pub goal_m: [f64; 2],
    pub safe_distance_m: f64,
    pub battery_j: f64,
    pub headings: usize,
    pub propulsion: Propulsion,
    pub link: LinkChannel,
    pub edges: Vec<[usize; 2]>,
    pub isac_sinr_threshold: f64,
    pub isac_noise_w: f64,
    pub max_power_w: f64,
    pub sense_angles_rad: Vec<f64>,
    pub beampattern_threshold_w: f64,
    pub slot_s: f64,
    pub slots: usize,
    pub mission_budget_s: f64,
    /// A mission time to report as met or missed (not a constraint).
    pub target_s: Option<f64>,
    /// The geodetic origin of the local frame, for exports.
    pub origin: Option<crate::ir::GeoOrigin>,
    /// The links' NLoS draws, kept once drawn (shared by clones;
    /// [`Instance::effective_channel`]).
    pub draws: Arc<LinkDraws>,
}

impl Instance {
    pub fn from_ir(ir: &ScenarioIr) -> Instance {
        let area = ir.corridor.area_m;
        let towers = realise_towers(&ir.corridor.towers, area);
        let lines: Vec<[usize; 2]> = match &ir.corridor.lines {
            Lines::Chain => (1..towers.len()).map(|i| [i - 1, i]).collect(),
            Lines::Ring => {
                let n = towers.len();
                let mut l: Vec<[usize; 2]> = (1..n).map(|i| [i - 1, i]).collect();
                if n > 2 {
                    l.push([n - 1, 0]);
                }
                l
            }
            Lines::Explicit { pairs } => pairs
                .iter()
                .filter(|p| (p[0] as usize) < towers.len() && (p[1] as usize) < towers.len())
                .map(|p| [p[0] as usize, p[1] as usize])
                .collect(),
        };
        let positions = match &ir.devices.placement {
            Placement::Explicit { positions_m } => positions_m.clone(),
            Placement::NearLines { count, within_m, height_m, seed } => {
                place_near_lines(&towers, &lines, *count as usize, *within_m, *height_m, *seed, area)
            }
        };
        let devices = positions
            .into_iter()
            .enumerate()
            .map(|(i, p)| Device { id: i as u32, position_m: p, tx_power_w: ir.devices.tx_power_w })
            .collect();
        let f = &ir.fleet;
        Instance {
            scenario: ir.scenario.clone(),
            instance: ir.instance.clone(),
            sweep: ir.sweep.clone(),
            seed: ir.seed,
            area_m: area,
            towers_m: towers,
            lines,
            devices,
            uplink: UplinkChannel {
                los_a: ir.channel.los_a,
                los_b: ir.channel.los_b,
                los_fixed: ir.channel.los_probability,
                kappa: ir.channel.nlos_attenuation,
                beta: ir.channel.reference_gain,
            },
            md_noise_w: ir.devices.noise_w,
            md_sinr_threshold: ir.devices.sinr_threshold,
            uavs: f.uavs as usize,
            altitude_m: f.altitude_m,
            speed_m_s: f.speed_m_s,
            start_m: f.start_m,
            goal_m: f.goal_m,
            safe_distance_m: f.safe_distance_m,
            battery_j: f.battery_j,
            headings: f.headings as usize,
            propulsion: Propulsion::new(&f.model, f.payload_kg, f.circuit_power_w),
            link: LinkChannel {
                antennas: f.antennas as usize,
                rician_k: ir.isac.rician_k,
                beta: ir.isac.reference_gain,
                seed: ir.isac.seed,
            },
            edges: ir.isac.edges.iter().map(|e| [e[0] as usize, e[1] as usize]).collect(),
            isac_sinr_threshold: ir.isac.sinr_threshold,
            isac_noise_w: ir.isac.noise_w,
            max_power_w: ir.isac.max_power_w,
            sense_angles_rad: ir.isac.sense_angles_rad.clone(),
            beampattern_threshold_w: ir.isac.beampattern_threshold_w,
            slot_s: ir.objective.slot_s,
            slots: ir.objective.slots as usize,
            mission_budget_s: ir.objective.mission_budget_s,
            target_s: ir.objective.target_s,
            origin: ir.corridor.origin,
            draws: Arc::default(),
        }
    }

    /// The effective channel of chain link `link` in slot `slot` at
    /// distance `d` ([`LinkChannel::effective_channel`], the same numbers),
    /// from the draws kept in [`Instance::draws`].
    pub fn effective_channel(&self, link: usize, slot: usize, d: f64, out: &mut [C]) {
        self.draws.effective_channel(&self.link, self.edges.len(), self.slots + 2, [link, slot], d, out);
    }

    /// The length of one full step, `V tau`.
    pub fn step_m(&self) -> f64 {
        self.speed_m_s * self.slot_s
    }

    /// Start and goal at flight altitude.
    pub fn start3(&self) -> [f64; 3] {
        [self.start_m[0], self.start_m[1], self.altitude_m]
    }
    /// The mission budget in whole slots, at most the horizon: the slot
    /// by which every UAV must have landed.
    pub fn budget_slots(&self) -> usize {
        ((self.mission_budget_s / self.slot_s).floor() as usize).min(self.slots)
    }

    pub fn goal3(&self) -> [f64; 3] {
        [self.goal_m[0], self.goal_m[1], self.altitude_m]
    }

    /// The heading angles the methods may choose (evenly spaced from 0).
    pub fn heading(&self, k: usize) -> f64 {
        2.0 * std::f64::consts::PI * k as f64 / self.headings as f64
    }

    /// The straight-line reference: every UAV flies start -> goal at V
    /// without hovering (continuous time). No schedule can use less
    /// propulsion energy or time.
    pub fn straight_line_bound(&self) -> StraightLine {
        let d = ((self.goal_m[0] - self.start_m[0]).powi(2) + (self.goal_m[1] - self.start_m[1]).powi(2)).sqrt();
        let t = d / self.speed_m_s;
        let e = t * self.propulsion.power(self.speed_m_s);
        StraightLine { distance_m: d, time_s: t, energy_per_uav_j: e, energy_total_j: e * self.uavs as f64 }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StraightLine {
    pub distance_m: f64,
    pub time_s: f64,
    pub energy_per_uav_j: f64,
    pub energy_total_j: f64,
}

fn clamp_area(p: [f64; 2], area: [f64; 2]) -> [f64; 2] {
    [p[0].clamp(0.0, area[0]), p[1].clamp(0.0, area[1])]
}

/// Towers: explicit, or `count` evenly spaced by arc length along the
/// polyline, each moved by a uniform offset in `[-jitter, jitter]^2`.
pub fn realise_towers(t: &Towers, area: [f64; 2]) -> Vec<[f64; 2]> {
    match t {
        Towers::Explicit { positions_m } => positions_m.clone(),
        Towers::Along { count, polyline_m, jitter_m, seed } => {
            let n = *count as usize;
            let seg: Vec<f64> = polyline_m.windows(2).map(|w| len2(w[0], w[1])).collect();
            let total: f64 = seg.iter().sum();
            let mut rng = Rng::new(*seed);
            let closed = polyline_m.len() > 2 && polyline_m.first() == polyline_m.last();
            let gaps = if closed { n } else { n.saturating_sub(1) };
            (0..n)
                .map(|i| {
                    let s = if gaps == 0 { 0.0 } else { total * i as f64 / gaps as f64 };
                    let p = point_at(polyline_m, &seg, s);
                    let j = [rng.range(-jitter_m, *jitter_m), rng.range(-jitter_m, *jitter_m)];
                    clamp_area([p[0] + j[0], p[1] + j[1]], area)
                })
                .collect()
        }
    }
}

fn len2(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt()
}

fn point_at(poly: &[[f64; 2]], seg: &[f64], mut s: f64) -> [f64; 2] {
    for (i, &l) in seg.iter().enumerate() {
        if s <= l || i == seg.len() - 1 {
            let t = if l > 0.0 { (s / l).clamp(0.0, 1.0) } else { 0.0 };
            let (a, b) = (poly[i], poly[i + 1]);
            return [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        }
        s -= l;
    }
    poly[0]
}

/// Devices placed uniformly along the lines (by length), offset to either
/// side by up to `within`, at a uniform height; clamped to the area.
pub fn place_near_lines(
    towers: &[[f64; 2]],
    lines: &[[usize; 2]],
    count: usize,
    within: f64,
    height: [f64; 2],
    seed: u64,
    area: [f64; 2],
) -> Vec<[f64; 3]> {
    let segs: Vec<([f64; 2], [f64; 2])> = lines.iter().map(|l| (towers[l[0]], towers[l[1]])).collect();
    let lens: Vec<f64> = segs.iter().map(|(a, b)| len2(*a, *b)).collect();
    let total: f64 = lens.iter().sum();
    let mut rng = Rng::new(seed);
    (0..count)
        .map(|_| {
            let (u, side, h) = (rng.uniform(), rng.range(-within, within), rng.range(height[0], height[1]));
            if segs.is_empty() || total <= 0.0 {
                let p = towers.first().copied().unwrap_or([0.0, 0.0]);
                let c = clamp_area([p[0] + side, p[1]], area);
                return [c[0], c[1], h];
            }
            let mut s = u * total;
            let mut k = 0;
            while k + 1 < lens.len() && s > lens[k] {
                s -= lens[k];
                k += 1;
            }
            let (a, b) = segs[k];
            let l = lens[k].max(1e-12);
            let t = (s / l).clamp(0.0, 1.0);
            let (dx, dy) = ((b[0] - a[0]) / l, (b[1] - a[1]) / l);
            let p = [a[0] + t * (b[0] - a[0]) - dy * side, a[1] + t * (b[1] - a[1]) + dx * side];
            let c = clamp_area(p, area);
            [c[0], c[1], h]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn towers_follow_the_polyline() {
        let t = Towers::Along { count: 5, polyline_m: vec![[0.0, 0.0], [400.0, 0.0]], jitter_m: 0.0, seed: 1 };
        let p = realise_towers(&t, [1000.0, 1000.0]);
        assert_eq!(p, vec![[0.0, 0.0], [100.0, 0.0], [200.0, 0.0], [300.0, 0.0], [400.0, 0.0]]);
    }

    #[test]
    fn devices_stay_near_the_lines_and_in_range() {
        let towers = vec![[100.0, 500.0], [900.0, 500.0]];
        let d = place_near_lines(&towers, &[[0, 1]], 200, 50.0, [0.0, 30.0], 7, [1000.0, 1000.0]);
        assert_eq!(d.len(), 200);
        for p in &d {
            assert!((p[1] - 500.0).abs() <= 50.0 + 1e-9);
            assert!((100.0..=900.0).contains(&p[0]));
            assert!((0.0..=30.0).contains(&p[2]));
        }
        assert_eq!(d, place_near_lines(&towers, &[[0, 1]], 200, 50.0, [0.0, 30.0], 7, [1000.0, 1000.0]));
        assert_ne!(d, place_near_lines(&towers, &[[0, 1]], 200, 50.0, [0.0, 30.0], 8, [1000.0, 1000.0]));
    }
}
