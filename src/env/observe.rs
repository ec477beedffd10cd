//! The spaces and what the agents see: each UAV's observation, the
//! centralised state, the heads' sizes.

use super::{Env, EnvConfig, MAX_TOUR};

impl Env<'_> {
    pub fn agents(&self) -> usize {
        self.inst.uavs
    }
    pub fn devices(&self) -> usize {
        self.inst.devices.len()
    }
    /// Sizes of the three action heads.
    pub fn heads(&self) -> [usize; 3] {
        [self.devices() + 1, self.inst.headings + target_headings(&self.cfg), 2]
    }
    pub fn obs_dim(&self) -> usize {
        obs_dim(self.agents(), self.devices(), self.tour())
    }
    pub fn state_dim(&self) -> usize {
        state_dim(self.agents(), self.devices(), self.tour())
    }

    /// The candidates of the "next MD to visit" head (0: off).
    pub fn tour(&self) -> usize {
        if self.cfg.target_relative { self.cfg.tour.min(MAX_TOUR) } else { 0 }
    }

    /// UAV `u`'s observation, normalised to O(1): heading (cos, sin),
    /// position, residual energy, every device's relative position and
    /// collected flag, the landing point, the other UAVs, time, the slack
    /// to the budget, agent id; with `tour`, each candidate's aim point
    /// (relative), whether it is there and whether it is of the UAV's own
    /// lane, and whether the UAV is committed.
    pub fn observe(&self, u: usize, out: &mut [f64]) {
        let inst = self.inst;
        let [w, h] = inst.area_m;
        let s = w.max(h);
        let p = self.sim.pos[u];
        let heading = self.sim.slot[u].heading_rad;
        let mut k = 0;
        let mut put = |x: f64| {
            out[k] = x;
            k += 1;
        };
        put(libm::cos(heading));
        put(libm::sin(heading));
        put(p[0] / w);
        put(p[1] / h);
        put(if inst.battery_j.is_finite() && inst.battery_j > 0.0 {
            1.0 - self.sim.energy_j[u] / inst.battery_j
        } else {
            1.0
        });
        for (i, d) in inst.devices.iter().enumerate() {
            put((d.position_m[0] - p[0]) / s);
            put((d.position_m[1] - p[1]) / s);
            put(if self.sim.collected[i] { 1.0 } else { 0.0 });
        }
        put((inst.goal_m[0] - p[0]) / s);
        put((inst.goal_m[1] - p[1]) / s);
        for v in 0..inst.uavs {
            if v != u {
                put((self.sim.pos[v][0] - p[0]) / s);
                put((self.sim.pos[v][1] - p[1]) / s);
            }
        }
        put(self.sim.t as f64 / self.budget_slots.max(1) as f64);
        put(self.slack(u) / self.budget_slots.max(1) as f64);
        for v in 0..inst.uavs {
            put(if v == u { 1.0 } else { 0.0 });
        }
        let k = self.tour();
        if k > 0 {
            let cands = self.candidates(u);
            for c in &cands[..k] {
                match c {
                    Some((i, aim)) => {
                        put((aim[0] - p[0]) / s);
                        put((aim[1] - p[1]) / s);
                        put(1.0);
                        put(if self.lane[*i as usize] == u { 1.0 } else { 0.0 });
                    }
                    None => {
                        for _ in 0..4 {
                            put(0.0);
                        }
                    }
                }
            }
            put(if self.committed(u).is_some() { 1.0 } else { 0.0 });
        }
    }

    /// The centralised state: every observation, then each device's
    /// position and flag.
    pub fn state(&self, out: &mut [f64]) {
        let d = self.obs_dim();
        for u in 0..self.agents() {
            self.observe(u, &mut out[u * d..(u + 1) * d]);
        }
        let [w, h] = self.inst.area_m;
        let mut k = self.agents() * d;
        for (i, dv) in self.inst.devices.iter().enumerate() {
            out[k] = dv.position_m[0] / w;
            out[k + 1] = dv.position_m[1] / h;
            out[k + 2] = if self.sim.collected[i] { 1.0 } else { 0.0 };
            k += 3;
        }
    }
}

/// The entries of the heading head after the compass: none, the three
/// target-relative ones, or the tour's candidates and the goal.
pub fn target_headings(cfg: &EnvConfig) -> usize {
    match (cfg.target_relative, cfg.tour.min(MAX_TOUR)) {
        (false, _) => 0,
        (true, 0) => 3,
        (true, k) => k + 1,
    }
}

/// The length of one UAV's observation with `m` UAVs, `n` devices and
/// `tour` candidates ([`Env::observe`]).
pub fn obs_dim(m: usize, n: usize, tour: usize) -> usize {
    2 + 2 + 1 + 3 * n + 2 + 2 * m.saturating_sub(1) + 2 + m + if tour > 0 { 4 * tour + 1 } else { 0 }
}

/// The length of the centralised critic's input ([`Env::state`]).
pub fn state_dim(m: usize, n: usize, tour: usize) -> usize {
    m * obs_dim(m, n, tour) + 3 * n
}
