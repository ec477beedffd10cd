//! GA-offline (the paper's genetic baseline, disconnected).
//!
//! A chromosome is a permutation of the devices with `M-1` cut points that
//! split it into the UAVs' routes, plus a pass angle and radius fraction
//! per device. Order crossover (OX) on the permutation, cut points and pass
//! genes from either parent, mutation by swap or segment reversal, a cut
//! shift and pass-point noise; tournament selection and elitism. Fitness is
//! the simulated energy plus penalties; individual 0 starts at the
//! Greedy-offline plan, individuals 1 and 2 at its order under each
//! split with the SOCP's pass points (`plan::pass`), the others at random.

use super::method::Method;
use super::offline::{History, Plan, Problem, Search, Searched};
use crate::catalogue::Options;
use crate::model::rng::{Rng, mix};
use crate::outcome::Progress;
use std::f64::consts::TAU;

/// Uniform crossover of the UAV cuts and the pass points: each gene from
/// either parent with even odds.
pub const UNIFORM_CROSSOVER: f64 = 0.5;
/// A permutation mutation is a swap or a segment reversal, evenly.
pub const SWAP_SHARE: f64 = 0.5;
/// A cut moves by up to three devices either way.
pub const CUT_SHIFT: i64 = 3;
/// A pass-point mutation touches a fifth of the devices...
pub const PASS_MUTATION_SHARE: f64 = 0.2;
/// ...turning the pass angle by N(0, 0.5 rad) (about 30 degrees)...
pub const ANGLE_SIGMA: f64 = 0.5;
/// ...and moving its radius fraction by N(0, 0.2).
pub const RHO_SIGMA: f64 = 0.2;
#[derive(Clone, Debug)]
pub struct Ga {
    pub population: usize,
    pub generations: usize,
    pub crossover: f64,
    pub mutation: f64,
    pub tournament: usize,
    pub elite: usize,
    pub miss_penalty: f64,
}

#[derive(Clone, Debug)]
struct Chrom {
    perm: Vec<usize>,
    cuts: Vec<usize>,
    angle: Vec<f64>,
    rho: Vec<f64>,
}

impl Chrom {
    fn plan(&self, m: usize) -> Plan {
        let mut routes = Vec::with_capacity(m);
        let mut start = 0;
        for u in 0..m {
            let end = if u + 1 < m { self.cuts[u] } else { self.perm.len() };
            routes.push(self.perm[start..end.max(start)].to_vec());
            start = end.max(start);
        }
        Plan { routes, angle: self.angle.clone(), rho: self.rho.clone(), adaptive: false, pass: None }
    }

    fn from_plan(p: &Plan) -> Chrom {
        let perm: Vec<usize> = p.routes.iter().flatten().copied().collect();
        let mut cuts = Vec::new();
        let mut acc = 0;
        for r in &p.routes[..p.routes.len().saturating_sub(1)] {
            acc += r.len();
            cuts.push(acc);
        }
        Chrom { perm, cuts, angle: p.angle.clone(), rho: p.rho.clone() }
    }

    fn random(n: usize, m: usize, rng: &mut Rng) -> Chrom {
        let mut perm: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let j = (rng.uniform() * (i + 1) as f64) as usize;
            perm.swap(i, j.min(i));
        }
        let mut cuts: Vec<usize> =
            (0..m.saturating_sub(1)).map(|_| (rng.uniform() * (n + 1) as f64) as usize).collect();
        cuts.iter_mut().for_each(|c| *c = (*c).min(n));
        cuts.sort_unstable();
        Chrom {
            perm,
            cuts,
            angle: (0..n).map(|_| rng.range(0.0, TAU)).collect(),
            rho: (0..n).map(|_| rng.uniform()).collect(),
        }
    }
}

/// Order crossover: a slice of `a` in place, the rest in `b`'s order.
fn ox(a: &[usize], b: &[usize], rng: &mut Rng) -> Vec<usize> {
    let n = a.len();
    if n < 2 {
        return a.to_vec();
    }
    let mut i = (rng.uniform() * n as f64) as usize % n;
    let mut j = (rng.uniform() * n as f64) as usize % n;
    if i > j {
        std::mem::swap(&mut i, &mut j);
    }
    let mut child = vec![usize::MAX; n];
    let mut used = vec![false; n];
    for k in i..=j {
        child[k] = a[k];
        used[a[k]] = true;
    }
    let mut pos = (j + 1) % n;
    for k in 0..n {
        let g = b[(j + 1 + k) % n];
        if !used[g] {
            child[pos] = g;
            used[g] = true;
            pos = (pos + 1) % n;
        }
    }
    child
}

impl Search for Ga {
    const CURVE: (&'static str, &'static str) = ("best fitness per generation", "generation");
    fn miss_penalty(&self) -> f64 {
        self.miss_penalty
    }
    fn optimize(&self, prob: &Problem, progress: Option<&Progress>) -> (Plan, History) {
        let inst = prob.inst;
        let (n, m) = (inst.devices.len(), inst.uavs);
        if n == 0 {
            return (prob.seed_plan(), vec![prob.fitness(&prob.seed_plan())]);
        }
        let mut rng = Rng::new(mix(inst.seed, 0x4741));
        let socp = prob.socp_seed_plans();
        let mut pop: Vec<Chrom> = (0..self.population)
            .map(|k| match k {
                0 => Chrom::from_plan(&prob.seed_plan()),
                k if k <= socp.len() => Chrom::from_plan(&socp[k - 1]),
                _ => Chrom::random(n, m, &mut rng),
            })
            .collect();
        let mut fit = prob.fitness_all(&pop.iter().map(|c| c.plan(m)).collect::<Vec<_>>());
        let mut history = vec![fit.iter().copied().fold(f64::INFINITY, f64::min)];
        // The best individual ever seen: with `elite 0` the last
        // generation may have lost it, and the history reports it.
        let mut best_ever = (f64::INFINITY, pop[0].clone());
        let keep_best = |pop: &[Chrom], fit: &[f64], best: &mut (f64, Chrom)| {
            for (c, &f) in pop.iter().zip(fit) {
                if f < best.0 {
                    *best = (f, c.clone());
                }
            }
        };
        keep_best(&pop, &fit, &mut best_ever);
        for _ in 0..self.generations {
            let mut idx: Vec<usize> = (0..pop.len()).collect();
            idx.sort_by(|&a, &b| fit[a].total_cmp(&fit[b]).then(a.cmp(&b)));
            let mut next: Vec<Chrom> = idx.iter().take(self.elite.min(pop.len())).map(|&i| pop[i].clone()).collect();
            let pick = |rng: &mut Rng| {
                let mut best = (rng.uniform() * pop.len() as f64) as usize % pop.len();
                for _ in 1..self.tournament {
                    let c = (rng.uniform() * pop.len() as f64) as usize % pop.len();
                    if fit[c] < fit[best] {
                        best = c;
                    }
                }
                best
            };
            while next.len() < self.population {
                let (a, b) = (pick(&mut rng), pick(&mut rng));
                let mut child = pop[a].clone();
                if rng.uniform() < self.crossover {
                    child.perm = ox(&pop[a].perm, &pop[b].perm, &mut rng);
                    for (k, c) in child.cuts.iter_mut().enumerate() {
                        if rng.uniform() < UNIFORM_CROSSOVER {
                            *c = pop[b].cuts[k];
                        }
                    }
                    child.cuts.sort_unstable();
                    for i in 0..n {
                        if rng.uniform() < UNIFORM_CROSSOVER {
                            child.angle[i] = pop[b].angle[i];
                            child.rho[i] = pop[b].rho[i];
                        }
                    }
                }
                if rng.uniform() < self.mutation {
                    let i = (rng.uniform() * n as f64) as usize % n;
                    let j = (rng.uniform() * n as f64) as usize % n;
                    if rng.uniform() < SWAP_SHARE {
                        child.perm.swap(i, j);
                    } else {
                        let (lo, hi) = (i.min(j), i.max(j));
                        child.perm[lo..=hi].reverse();
                    }
                }
                if rng.uniform() < self.mutation && !child.cuts.is_empty() {
                    let k = (rng.uniform() * child.cuts.len() as f64) as usize % child.cuts.len();
                    let shift = (rng.uniform() * (2 * CUT_SHIFT + 1) as f64) as i64 - CUT_SHIFT;
                    child.cuts[k] = (child.cuts[k] as i64 + shift).clamp(0, n as i64) as usize;
                    child.cuts.sort_unstable();
                }
                if rng.uniform() < self.mutation {
                    for i in 0..n {
                        if rng.uniform() < PASS_MUTATION_SHARE {
                            let (a, b) = rng.normal_pair();
                            child.angle[i] = (child.angle[i] + ANGLE_SIGMA * a).rem_euclid(TAU);
                            child.rho[i] = (child.rho[i] + RHO_SIGMA * b).clamp(0.0, 1.0);
                        }
                    }
                }
                next.push(child);
            }
            pop = next;
            fit = prob.fitness_all(&pop.iter().map(|c| c.plan(m)).collect::<Vec<_>>());
            keep_best(&pop, &fit, &mut best_ever);
            let best = fit.iter().copied().fold(f64::INFINITY, f64::min);
            history.push(best.min(*history.last().unwrap_or(&f64::INFINITY)));
            if let Some(p) = progress {
                p(history.len() as f64 / (self.generations + 1) as f64);
            }
        }
        let (bi, bf) =
            fit.iter().enumerate().fold((0, f64::INFINITY), |(bi, bf), (i, &f)| if f < bf { (i, f) } else { (bi, bf) });
        // The last generation's best, unless an earlier one was better
        // (only without elitism): the plan flown is the one the curve ends at.
        if best_ever.0 < bf { (best_ever.1.plan(m), history) } else { (pop[bi].plan(m), history) }
    }
}

impl Ga {
    /// GA's search with these options.
    pub fn from_options(o: &Options) -> Ga {
        Ga {
            population: o.int("population").max(2),
            generations: o.int("generations"),
            crossover: o.num("crossover"),
            mutation: o.num("mutation"),
            tournament: o.int("tournament").max(1),
            elite: o.int("elite"),
            miss_penalty: o.num("miss_penalty"),
        }
    }
}

/// Builds GA from its options (the catalogue's entry).
pub fn build(o: &Options) -> Box<dyn Method> {
    Searched::boxed(Ga::from_options(o), crate::plan::pass::PassMode::from_sym(o.sym("passes")))
}
