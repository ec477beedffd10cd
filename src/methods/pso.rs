//! PSO-offline (the paper's particle-swarm baseline, disconnected).
//!
//! A particle is `3N` numbers for `N` devices: a random key per device in
//! `[0, M)` (its integer part picks the UAV, the key orders the UAV's
//! route), and a pass angle and radius fraction per device. Fitness is the
//! simulated energy plus penalties (`offline::Problem::fitness`). The swarm
//! is global-best PSO with inertia and velocity clamping; particle 0 starts
//! at the Greedy-offline plan, particles 1 and 2 at its order under each
//! split with the SOCP's pass points (`plan::pass`), the others at random.

use super::method::Method;
use super::offline::{History, Plan, Problem, Search, Searched};
use crate::catalogue::Options;
use crate::model::rng::{Rng, mix};
use crate::outcome::Progress;
use std::f64::consts::TAU;

#[derive(Clone, Debug)]
pub struct Pso {
    pub particles: usize,
    pub iterations: usize,
    pub inertia: f64,
    pub cognitive: f64,
    pub social: f64,
    pub miss_penalty: f64,
}

/// Velocity clamp: a fifth of each coordinate's range per iteration, the
/// usual 10-20 % that keeps a swarm from overshooting its box.
pub const VMAX_SHARE: f64 = 0.2;
/// Initial velocities: a tenth of the clamp, so the swarm starts by
/// exploring near its seeds.
pub const V0_SHARE: f64 = 0.1;
/// A particle that hits its box bounces back at half its speed (a damped
/// reflecting wall).
pub const WALL_REBOUND: f64 = -0.5;

fn decode(x: &[f64], n: usize, m: usize) -> Plan {
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]).then(a.cmp(&b)));
    let mut routes = vec![Vec::new(); m];
    for i in order {
        let u = (x[i].max(0.0) as usize).min(m - 1);
        routes[u].push(i);
    }
    Plan { routes, angle: x[n..2 * n].to_vec(), rho: x[2 * n..3 * n].to_vec(), adaptive: false, pass: None }
}

fn encode(p: &Plan, n: usize) -> Vec<f64> {
    let mut x = vec![0.0; 3 * n];
    for (u, r) in p.routes.iter().enumerate() {
        for (k, &i) in r.iter().enumerate() {
            x[i] = u as f64 + (k as f64 + 0.5) / (r.len() as f64 + 1.0);
        }
    }
    x[n..2 * n].copy_from_slice(&p.angle);
    x[2 * n..3 * n].copy_from_slice(&p.rho);
    x
}

impl Search for Pso {
    const CURVE: (&'static str, &'static str) = ("best fitness per iteration", "iteration");
    fn miss_penalty(&self) -> f64 {
        self.miss_penalty
    }
    /// Runs the swarm; returns the best plan and the best-so-far history.
    fn optimize(&self, prob: &Problem, progress: Option<&Progress>) -> (Plan, History) {
        let inst = prob.inst;
        let (n, m) = (inst.devices.len(), inst.uavs);
        if n == 0 {
            return (prob.seed_plan(), vec![prob.fitness(&prob.seed_plan())]);
        }
        let d = 3 * n;
        let lo: Vec<f64> = vec![0.0; d];
        let hi: Vec<f64> = (0..d)
            .map(|k| {
                if k < n {
                    m as f64 - 1e-9
                } else if k < 2 * n {
                    TAU
                } else {
                    1.0
                }
            })
            .collect();
        let vmax: Vec<f64> = (0..d).map(|k| VMAX_SHARE * (hi[k] - lo[k])).collect();
        let mut rng = Rng::new(mix(inst.seed, 0x0050_534f));
        let socp = prob.socp_seed_plans();
        let mut xs: Vec<Vec<f64>> = (0..self.particles)
            .map(|p| {
                if p == 0 {
                    encode(&prob.seed_plan(), n)
                } else if p <= socp.len() {
                    encode(&socp[p - 1], n)
                } else {
                    (0..d).map(|k| rng.range(lo[k], hi[k])).collect()
                }
            })
            .collect();
        let mut vs: Vec<Vec<f64>> =
            (0..self.particles).map(|_| (0..d).map(|k| rng.range(-vmax[k], vmax[k]) * V0_SHARE).collect()).collect();
        let plans: Vec<Plan> = xs.iter().map(|x| decode(x, n, m)).collect();
        let mut fit = prob.fitness_all(&plans);
        let mut pbest = xs.clone();
        let mut pfit = fit.clone();
        let (mut gi, _) = argmin(&pfit);
        let mut gbest = pbest[gi].clone();
        let mut gfit = pfit[gi];
        let mut history = vec![gfit];
        for _ in 0..self.iterations {
            for p in 0..self.particles {
                for k in 0..d {
                    let (r1, r2) = (rng.uniform(), rng.uniform());
                    let v = self.inertia * vs[p][k]
                        + self.cognitive * r1 * (pbest[p][k] - xs[p][k])
                        + self.social * r2 * (gbest[k] - xs[p][k]);
                    vs[p][k] = v.clamp(-vmax[k], vmax[k]);
                    let mut x = xs[p][k] + vs[p][k];
                    if (n..2 * n).contains(&k) {
                        x = x.rem_euclid(TAU);
                    } else if x < lo[k] || x > hi[k] {
                        x = x.clamp(lo[k], hi[k]);
                        vs[p][k] *= WALL_REBOUND;
                    }
                    xs[p][k] = x;
                }
            }
            let plans: Vec<Plan> = xs.iter().map(|x| decode(x, n, m)).collect();
            fit = prob.fitness_all(&plans);
            for p in 0..self.particles {
                if fit[p] < pfit[p] {
                    pfit[p] = fit[p];
                    pbest[p] = xs[p].clone();
                }
            }
            let (i, f) = argmin(&pfit);
            if f < gfit {
                gi = i;
                gfit = f;
                gbest = pbest[gi].clone();
            }
            history.push(gfit);
            if let Some(p) = progress {
                p(history.len() as f64 / (self.iterations + 1) as f64);
            }
        }
        (decode(&gbest, n, m), history)
    }
}

fn argmin(v: &[f64]) -> (usize, f64) {
    v.iter().enumerate().fold((0, f64::INFINITY), |(bi, bf), (i, &f)| if f < bf { (i, f) } else { (bi, bf) })
}

impl Pso {
    /// PSO's search with these options.
    pub fn from_options(o: &Options) -> Pso {
        Pso {
            particles: o.int("particles").max(2),
            iterations: o.int("iterations"),
            inertia: o.num("inertia"),
            cognitive: o.num("cognitive"),
            social: o.num("social"),
            miss_penalty: o.num("miss_penalty"),
        }
    }
}

/// Builds PSO from its options (the catalogue's entry).
pub fn build(o: &Options) -> Box<dyn Method> {
    Searched::boxed(Pso::from_options(o), crate::plan::pass::PassMode::from_sym(o.sym("passes")))
}
