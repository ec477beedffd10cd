//! The take-off and landing pads of an exported fleet, and its climb and
//! descent rates.

use crate::schedule::Schedule;

/// Where each UAV takes off and lands, and how fast it climbs and
/// descends (docs/export.md, "Pads and the climb"). The schedule starts
/// every UAV at the flight altitude over the one start and ends it over the
/// one goal; a fleet on the ground stands on pads side by side. UAV `m`
/// (of `M`) has its take-off pad at `start + spacing (m - (M-1)/2) n` and
/// its landing pad at `goal` plus the same offset, `n` the unit vector
/// square to the start-goal line (to its left). The first leg of each
/// plan leaves from its pad and the last ends over its landing pad, so a
/// plan departs from the schedule's track only there, by at most
/// `spacing (M-1)/2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pads {
    pub spacing_m: f64,
    /// Vertical speeds of the take-off climb and the landing descent.
    pub climb_m_s: f64,
    pub descent_m_s: f64,
}

impl Pads {
    /// PX4's defaults for automatic climbs and descents
    /// (`MPC_Z_V_AUTO_UP`, `MPC_Z_V_AUTO_DN`).
    pub const CLIMB_M_S: f64 = 3.0;
    pub const DESCENT_M_S: f64 = 1.5;
    /// The default spacing is the scenario's separation, but no less.
    pub const MIN_DEFAULT_SPACING_M: f64 = 5.0;

    /// The defaults for a schedule: spaced by its separation (at least 5 m).
    pub fn for_schedule(s: &Schedule) -> Pads {
        let d = s.instance.safe_distance_m;
        let spacing_m = if d.is_finite() { d.clamp(Self::MIN_DEFAULT_SPACING_M, 1000.0) } else { 5.0 };
        Pads { spacing_m, climb_m_s: Self::CLIMB_M_S, descent_m_s: Self::DESCENT_M_S }
    }

    /// The vertical speeds a climb or a descent may be given (m/s): from a
    /// slow 0.1 m/s (a 100 m climb in under 17 minutes) to 20 m/s, beyond
    /// any multirotor's automatic climb (PX4 allows up to 8 m/s).
    pub const RATES_M_S: std::ops::RangeInclusive<f64> = 0.1..=20.0;

    /// `self` with the values given, each checked: a spacing in [0, 1000] m,
    /// speeds in [`Pads::RATES_M_S`].
    pub fn with(
        self,
        spacing_m: Option<f64>,
        climb_m_s: Option<f64>,
        descent_m_s: Option<f64>,
    ) -> Result<Pads, String> {
        let spacing_m = spacing_m.unwrap_or(self.spacing_m);
        let climb_m_s = climb_m_s.unwrap_or(self.climb_m_s);
        let descent_m_s = descent_m_s.unwrap_or(self.descent_m_s);
        if !(0.0..=1000.0).contains(&spacing_m) {
            return Err(format!("the pad spacing lies in [0, 1000] m, not {spacing_m}"));
        }
        let rates = Self::RATES_M_S;
        for (what, v) in [("climb", climb_m_s), ("descent", descent_m_s)] {
            if !rates.contains(&v) {
                return Err(format!("the {what} rate lies in [{}, {}] m/s, not {v}", rates.start(), rates.end()));
            }
        }
        Ok(Pads { spacing_m, climb_m_s, descent_m_s })
    }

    /// UAV `uav`'s offset from the start (and from the goal).
    pub fn offset(&self, inst: &crate::schedule::InstanceData, uav: usize) -> [f64; 2] {
        let (dx, dy) = (inst.goal_m[0] - inst.start_m[0], inst.goal_m[1] - inst.start_m[1]);
        let len = (dx * dx + dy * dy).sqrt();
        let n = if len > 1e-9 { [-dy / len, dx / len] } else { [0.0, 1.0] };
        let k = self.spacing_m * (uav as f64 - (inst.uavs.max(1) as f64 - 1.0) / 2.0);
        [k * n[0], k * n[1]]
    }

    /// The pads that lie outside the scenario's area (by more than a
    /// millimetre): per pad the UAV, `take-off` or `landing`, and how far
    /// outside (m).
    pub fn outside(&self, inst: &crate::schedule::InstanceData) -> Vec<(usize, &'static str, f64)> {
        let beyond = |p: [f64; 2]| {
            let dx = (-p[0]).max(p[0] - inst.area_m[0]).max(0.0);
            let dy = (-p[1]).max(p[1] - inst.area_m[1]).max(0.0);
            (dx * dx + dy * dy).sqrt()
        };
        let mut out = Vec::new();
        for u in 0..inst.uavs {
            for (what, p) in [("take-off", self.takeoff(inst, u)), ("landing", self.landing(inst, u))] {
                let d = beyond(p);
                if d > 1e-3 {
                    out.push((u, what, d));
                }
            }
        }
        out
    }

    pub fn takeoff(&self, inst: &crate::schedule::InstanceData, uav: usize) -> [f64; 2] {
        let o = self.offset(inst, uav);
        [inst.start_m[0] + o[0], inst.start_m[1] + o[1]]
    }

    pub fn landing(&self, inst: &crate::schedule::InstanceData, uav: usize) -> [f64; 2] {
        let o = self.offset(inst, uav);
        [inst.goal_m[0] + o[0], inst.goal_m[1] + o[1]]
    }
}
