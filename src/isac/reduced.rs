//! The exact reduced form of P2.1 (docs/isac.md, section 3).
//!
//! With `b_k = a(phi_k)`, `c_k = Gamma` for the sensing directions and
//! `b_{K+1} = g`, `c_{K+1} = gamma_th sigma^2` for the link, the relaxed
//! problem has the same minimum as
//!
//! ```text
//!   min tr(R)  s.t.  b_j^H R b_j >= c_j,  R >= 0,
//! ```
//!
//! whose optimum lies in `span{b_j}`; its dual has `m = K+1` variables:
//!
//! ```text
//!   max c^T y  s.t.  sum_j y_j b_j b_j^H <= I,  y >= 0.
//! ```
//!
//! Everything is computed in an orthonormal basis of `span{b_j}` (of
//! dimension `r <= m`, from a pivoted Cholesky of the Gram matrix), so the
//! cost does not depend on `L` beyond forming the Gram matrix, and
//! dependent directions (`m > L`, or `g` along a sensing direction) are
//! handled exactly. The dual is solved by a barrier method with Newton
//! steps; at the end the central-path primal `R = S^{-1}/t`
//! (`S = I - sum y_j beta_j beta_j^H` in that basis) is scaled onto the
//! feasible set, so the returned minimum is achieved by a feasible design
//! and the dual value is a certified lower bound.

use super::linalg::{cholesky, cholesky_inverse, solve_spd};
use super::{Beam, LinkOutcome, LinkProblem, LowerLayer, Status, recover};
use num_complex::Complex64 as C;

/// Most constraints (sensing directions + 1).
pub const MAX_M: usize = crate::limits::MAX_SENSE_DIRECTIONS + 1;
const MM: usize = MAX_M * MAX_M;

/// The reduced solver with its workspace; reuse one per thread.
#[derive(Clone, Debug)]
pub struct Reduced {
    pub tolerance: f64,
    pub max_iterations: u32,
    m: usize,
    /// Rank of the Gram matrix (dimension of span{b_j}).
    r: usize,
    norm: [f64; MAX_M],
    c: [f64; MAX_M],
    y: [f64; MAX_M],
    y_try: [f64; MAX_M],
    scale: f64,
    g: [C; MM],
    /// Pivoted Cholesky factor of G (m x r, rows in pivot order).
    lg: [C; MM],
    piv: [usize; MAX_M],
    /// Problem vector of each kept constraint (parallel ones are merged).
    map: [usize; MAX_M],
    /// beta_j in the orthonormal basis of the span: `beta[j * r + c]`.
    beta: [C; MM],
    /// S = I_r - sum_j y_j beta_j beta_j^H, then its Cholesky factor.
    s: [C; MM],
    sinv: [C; MM],
    tmp: [C; MM],
    h: [C; MM],
    hess: [f64; MM],
    grad: [f64; MAX_M],
    /// `sigma / t` of the final primal point.
    zscale: f64,
    /// The sensing-only optimum of the last steering set (see `solve`).
    sense: Option<SenseCache>,
    /// The last solve was answered from `sense`.
    from_cache: bool,
}

/// The optimum of the sensing-only problem, kept to answer link problems
/// whose SINR constraint it already meets.
#[derive(Clone, Debug)]
struct SenseCache {
    antennas: usize,
    steering: Vec<C>,
    threshold: f64,
    outcome: LinkOutcome,
    /// `F` with `F F^H = R_sense`, `L x r`.
    factor: Vec<C>,
    r: usize,
}

/// The default relative gap of the reduced solve (`solver.lower.tolerance`).
pub const DEFAULT_TOLERANCE: f64 = 1e-8;
/// The default Newton-step budget (`solver.lower.max_iterations`).
pub const DEFAULT_MAX_ITERATIONS: u32 = 200;

impl Default for Reduced {
    /// The scenario defaults of `solver.lower` (one default per option).
    fn default() -> Self {
        Reduced::new(DEFAULT_TOLERANCE, DEFAULT_MAX_ITERATIONS)
    }
}

impl Reduced {
    pub fn new(tolerance: f64, max_iterations: u32) -> Self {
        let z = C::new(0.0, 0.0);
        Reduced {
            tolerance,
            max_iterations,
            m: 0,
            r: 0,
            norm: [0.0; MAX_M],
            c: [0.0; MAX_M],
            y: [0.0; MAX_M],
            y_try: [0.0; MAX_M],
            scale: 1.0,
            g: [z; MM],
            lg: [z; MM],
            piv: [0; MAX_M],
            map: [0; MAX_M],
            beta: [z; MM],
            s: [z; MM],
            sinv: [z; MM],
            tmp: [z; MM],
            h: [z; MM],
            hess: [0.0; MM],
            grad: [0.0; MAX_M],
            zscale: 0.0,
            sense: None,
            from_cache: false,
        }
    }

    fn vector<'p>(p: &'p LinkProblem, j: usize) -> &'p [C] {
        let l = p.antennas;
        if j < p.directions { &p.steering[j * l..(j + 1) * l] } else { p.channel.unwrap_or(&[]) }
    }

    /// Pivoted Cholesky of the Gram matrix: `G[piv][piv] = L L^H` with `L`
    /// `m x r`; sets `r` and the coordinates `beta_j` of each `bhat_j` in an
    /// orthonormal basis of the span (`beta_{piv(i)} = conj(L[i, :])`).
    fn factor_gram(&mut self) {
        let m = self.m;
        let mut a = self.g;
        for i in 0..m {
            self.piv[i] = i;
        }
        let mut r = 0;
        let tol = 1e-13;
        for k in 0..m {
            // pick the largest remaining diagonal
            let (mut best, mut bv) = (k, a[self.piv[k] * m + self.piv[k]].re);
            for i in k + 1..m {
                let v = a[self.piv[i] * m + self.piv[i]].re;
                if v > bv {
                    best = i;
                    bv = v;
                }
            }
            if bv <= tol {
                break;
            }
            self.piv.swap(k, best);
            // The rows of L follow the permutation.
            for c in 0..k {
                self.lg.swap(k * MAX_M + c, best * MAX_M + c);
            }
            let pk = self.piv[k];
            let d = bv.sqrt();
            // column k of L: L[i][k] = a[pi][pk] / d for i >= k
            for i in k..m {
                let pi = self.piv[i];
                self.lg[i * MAX_M + k] = if i == k { C::new(d, 0.0) } else { a[pi * m + pk] / d };
            }
            // Schur update of the remaining block
            for i in k + 1..m {
                let pi = self.piv[i];
                for j in k + 1..m {
                    let pj = self.piv[j];
                    let u = self.lg[i * MAX_M + k] * self.lg[j * MAX_M + k].conj();
                    a[pi * m + pj] -= u;
                }
            }
            r += 1;
        }
        self.r = r;
        for i in 0..m {
            let j = self.piv[i];
            for c in 0..r {
                self.beta[j * MAX_M + c] = if c <= i { self.lg[i * MAX_M + c].conj() } else { C::new(0.0, 0.0) };
            }
        }
    }

    /// Cholesky of `S(y) = I - sum y_j beta_j beta_j^H`; false when `y` is
    /// outside the domain (`y <= 0` or `S` not positive definite).
    fn factor_s(&mut self, use_try: bool) -> bool {
        let (m, r) = (self.m, self.r);
        let y = if use_try { &self.y_try } else { &self.y };
        if y[..m].iter().any(|v| v.is_nan() || *v <= 0.0) {
            return false;
        }
        for a in 0..r {
            for b in 0..r {
                let mut v = if a == b { C::new(1.0, 0.0) } else { C::new(0.0, 0.0) };
                for j in 0..m {
                    v -= self.beta[j * MAX_M + a] * self.beta[j * MAX_M + b].conj() * y[j];
                }
                self.s[a * r + b] = v;
            }
        }
        cholesky(&mut self.s, r)
    }

    /// `t c^T y + log det S + sum log y` (after `factor_s` for `y`).
    fn barrier(&self, t: f64, y: &[f64; MAX_M]) -> f64 {
        let (m, r) = (self.m, self.r);
        let mut f = 0.0;
        for (j, yj) in y.iter().enumerate().take(m) {
            f += t * self.c[j] * yj + libm::log(*yj);
        }
        for a in 0..r {
            f += 2.0 * libm::log(self.s[a * r + a].re);
        }
        f
    }

    /// `H_ij = beta_i^H S^{-1} beta_j`, from the factor in `s`.
    fn compute_h(&mut self) {
        let (m, r) = (self.m, self.r);
        cholesky_inverse(&self.s, r, &mut self.sinv, &mut self.tmp);
        for i in 0..m {
            for j in 0..m {
                let mut v = C::new(0.0, 0.0);
                for a in 0..r {
                    let bi = self.beta[i * MAX_M + a].conj();
                    if bi == C::new(0.0, 0.0) {
                        continue;
                    }
                    let mut row = C::new(0.0, 0.0);
                    for b in 0..r {
                        row += self.sinv[a * r + b] * self.beta[j * MAX_M + b];
                    }
                    v += bi * row;
                }
                self.h[i * m + j] = v;
            }
        }
    }

    /// The feasible primal from the current point: `R = sigma/t S^{-1}` in
    /// the span, scaled so that every constraint holds; returns its trace.
    fn primal(&mut self, t: f64) -> f64 {
        let (m, r) = (self.m, self.r);
        let mut sigma: f64 = 0.0;
        for j in 0..m {
            let v = self.h[j * m + j].re / t;
            sigma = sigma.max(self.c[j] / v);
        }
        self.zscale = sigma / t;
        (0..r).map(|a| self.sinv[a * r + a].re).sum::<f64>() * self.zscale
    }

    fn run(&mut self) -> (Status, f64, f64, u32) {
        let m = self.m;
        // Start well inside: sum_j y_j |beta_j|^2 = 1/2.
        for i in 0..m {
            self.y[i] = 0.5 / m as f64;
        }
        if !self.factor_s(false) {
            return (Status::NumericalTrouble, f64::NAN, f64::NAN, 0);
        }
        let mut t = 1.0;
        let mut iters = 0u32;
        let nu = (m + self.r) as f64; // barrier parameter
        // The best certified bounds along the path, and where the upper one was.
        let mut best_upper = f64::INFINITY;
        let mut best_lower: f64 = 0.0;
        let mut best_y = self.y;
        let mut best_t = t;
        // When Newton breaks down (a degenerate optimum: more active
        // constraints than the span can separate, so S -> 0), the best
        // certified pair found so far is still returned, labelled by its gap.
        'path: loop {
            // Centering by damped Newton.
            for _ in 0..80 {
                if iters >= self.max_iterations {
                    break;
                }
                iters += 1;
                self.compute_h();
                for i in 0..m {
                    self.grad[i] = t * self.c[i] - self.h[i * m + i].re + 1.0 / self.y[i];
                    for j in 0..m {
                        self.hess[i * m + j] = self.h[i * m + j].norm_sqr();
                    }
                    self.hess[i * m + i] += 1.0 / (self.y[i] * self.y[i]);
                }
                // Newton step, scaled by diag(y) so the system is well
                // conditioned even when some y_j are near zero.
                let mut step = self.grad;
                let mut hess = self.hess;
                for i in 0..m {
                    step[i] *= self.y[i];
                    for j in 0..m {
                        hess[i * m + j] *= self.y[i] * self.y[j];
                    }
                }
                if !solve_spd(&mut hess, &mut step, m) {
                    break 'path;
                }
                for i in 0..m {
                    step[i] *= self.y[i];
                }
                let dec: f64 = (0..m).map(|i| self.grad[i] * step[i]).sum();
                if dec.is_nan() {
                    break 'path;
                }
                if dec < 1e-10 {
                    break;
                }
                let y0 = self.y;
                let f0 = self.barrier(t, &y0);
                let mut alpha = 1.0;
                let mut accepted = false;
                while alpha > 1e-12 {
                    for i in 0..m {
                        self.y_try[i] = self.y[i] + alpha * step[i];
                    }
                    if self.factor_s(true) {
                        let yt = self.y_try;
                        let f1 = self.barrier(t, &yt);
                        if f1 >= f0 + 0.25 * alpha * dec {
                            accepted = true;
                            break;
                        }
                    }
                    alpha *= 0.5;
                }
                if !accepted {
                    break;
                }
                self.y = self.y_try;
                if dec < 1e-7 && alpha == 1.0 {
                    // quadratic convergence: one more full step is enough
                    continue;
                }
            }
            if !self.factor_s(false) {
                break 'path;
            }
            self.compute_h();
            let upper = self.primal(t);
            let lower: f64 = (0..m).map(|i| self.c[i] * self.y[i]).sum();
            if upper < best_upper {
                best_upper = upper;
                best_y = self.y;
                best_t = t;
            }
            best_lower = best_lower.max(lower);
            let gap = best_upper - best_lower;
            if gap <= self.tolerance * best_upper {
                break;
            }
            if nu / t < 1e-3 * self.tolerance * best_lower || iters >= self.max_iterations {
                // The central path is exhausted at this precision.
                break;
            }
            t *= 30.0;
        }
        if !best_upper.is_finite() {
            return (Status::NumericalTrouble, f64::NAN, f64::NAN, iters);
        }
        // Restore the point of the best upper bound (for the beam).
        self.y = best_y;
        if !self.factor_s(false) {
            return (Status::NumericalTrouble, f64::NAN, f64::NAN, iters);
        }
        self.compute_h();
        let upper = self.primal(best_t);
        let gap = upper - best_lower;
        let status = if gap <= self.tolerance * upper {
            Status::Optimal
        } else if gap <= 1e-5 * upper {
            Status::Inaccurate
        } else if iters >= self.max_iterations {
            Status::IterationLimit
        } else {
            Status::NumericalTrouble
        };
        (status, upper, best_lower, iters)
    }
}

impl LowerLayer for Reduced {
    /// Exact shortcut first: if the optimum of the sensing-only problem
    /// (computed once per steering set and cached) already meets the SINR
    /// row, it is optimal for the link problem too (adding a constraint that
    /// holds cannot lower the minimum). Otherwise the full reduced solve.
    fn solve(&mut self, p: &LinkProblem) -> LinkOutcome {
        self.from_cache = false;
        if let Some(g) = p.channel
            && p.directions > 0
        {
            let hit = self.sense.as_ref().is_some_and(|c| {
                c.antennas == p.antennas
                    && c.threshold == p.beampattern_threshold_w
                    && c.steering.as_slice() == &p.steering[..p.directions * p.antennas]
            });
            if !hit {
                self.cache_sensing(p);
            }
            if let Some(c) = &self.sense
                && matches!(c.outcome.status, Status::Optimal)
            {
                let l = p.antennas;
                let mut v = 0.0;
                for col in 0..c.r {
                    let mut s = C::new(0.0, 0.0);
                    for i in 0..l {
                        s += c.factor[i * c.r + col].conj() * g[i];
                    }
                    v += s.norm_sqr();
                }
                if v >= p.sinr_threshold * p.noise_w * (1.0 + 1e-9) {
                    self.from_cache = true;
                    return LinkOutcome::new(
                        c.outcome.status,
                        c.outcome.p_min_w,
                        c.outcome.p_lower_w,
                        p.max_power_w,
                        0,
                    );
                }
            }
        }
        self.solve_direct(p)
    }

    fn beam(&self, p: &LinkProblem) -> Beam {
        let (f, r) = self.factor(p);
        recover(p, &f, r, None)
    }

    fn rank_one_ratio(&self, p: &LinkProblem) -> f64 {
        let (f, r) = self.factor(p);
        let l = p.antennas;
        // The nonzero eigenvalues of F F^H are those of F^H F (r x r).
        let mut ff = vec![C::new(0.0, 0.0); r * r];
        for a in 0..r {
            for b in 0..r {
                ff[a * r + b] = (0..l).map(|i| f[i * r + a].conj() * f[i * r + b]).sum();
            }
        }
        let tr: f64 = (0..r).map(|a| ff[a * r + a].re).sum();
        if tr <= 0.0 { 1.0 } else { super::linalg::lambda_max(&ff, r) / tr }
    }
}

impl Reduced {
    fn cache_sensing(&mut self, p: &LinkProblem) {
        let sp = LinkProblem { channel: None, ..*p };
        let outcome = self.solve_direct(&sp);
        let (factor, r) = self.factor(&sp);
        self.sense = Some(SenseCache {
            antennas: p.antennas,
            steering: p.steering[..p.directions * p.antennas].to_vec(),
            threshold: p.beampattern_threshold_w,
            outcome,
            factor,
            r,
        });
    }

    /// The reduced solve without the shortcut.
    pub fn solve_direct(&mut self, p: &LinkProblem) -> LinkOutcome {
        self.from_cache = false;
        let m = p.directions + usize::from(p.channel.is_some());
        self.m = m;
        self.r = 0;
        if m == 0 {
            self.scale = 0.0;
            return LinkOutcome::new(Status::Optimal, 0.0, 0.0, p.max_power_w, 0);
        }
        if m > MAX_M {
            return LinkOutcome::new(Status::NumericalTrouble, f64::NAN, f64::NAN, p.max_power_w, 0);
        }
        let l = p.antennas;
        // Normalise b_j to unit norm; c_j follows. Parallel vectors (the
        // same direction twice, any direction when L = 1, g along a
        // sensing direction) are one constraint with the larger
        // requirement: merging them is exact and keeps the dual's Newton
        // systems non-singular.
        let mut scale: f64 = 0.0;
        let mut kept = 0;
        for j in 0..m {
            let b = Self::vector(p, j);
            let n2: f64 = b.iter().take(l).map(|x| x.norm_sqr()).sum();
            let c = if j < p.directions { p.beampattern_threshold_w } else { p.sinr_threshold * p.noise_w };
            if !(n2 > 0.0 && n2.is_finite() && c.is_finite()) {
                self.scale = 0.0;
                return LinkOutcome::new(Status::Infeasible, f64::INFINITY, f64::INFINITY, p.max_power_w, 0);
            }
            let n = n2.sqrt();
            let cj = c / n2;
            let twin = (0..kept).find(|&k| {
                let bk = Self::vector(p, self.map[k]);
                let s: C = bk.iter().zip(b).take(l).map(|(x, y)| x.conj() * y).sum();
                s.norm() >= (1.0 - 1e-12) * self.norm[k] * n
            });
            match twin {
                Some(k) => self.c[k] = self.c[k].max(cj),
                None => {
                    self.map[kept] = j;
                    self.norm[kept] = n;
                    self.c[kept] = cj;
                    kept += 1;
                }
            }
            scale = scale.max(cj);
        }
        let m = kept;
        self.m = m;
        if scale <= 0.0 {
            self.scale = 0.0;
            return LinkOutcome::new(Status::Optimal, 0.0, 0.0, p.max_power_w, 0);
        }
        if !scale.is_finite() {
            // A requirement beyond floating point: no power can meet it.
            self.scale = 0.0;
            return LinkOutcome::new(Status::Infeasible, f64::INFINITY, f64::INFINITY, p.max_power_w, 0);
        }
        // Measure power in units of the largest single-constraint cost.
        for j in 0..m {
            self.c[j] /= scale;
        }
        self.scale = scale;
        for i in 0..m {
            let bi = Self::vector(p, self.map[i]);
            for j in 0..m {
                let bj = Self::vector(p, self.map[j]);
                let s: C = bi.iter().zip(bj).take(l).map(|(x, y)| x.conj() * y).sum();
                self.g[i * m + j] = s / (self.norm[i] * self.norm[j]);
            }
            self.g[i * m + i] = C::new(1.0, 0.0);
        }
        self.factor_gram();
        let (status, upper, lower, iters) = self.run();
        LinkOutcome::new(status, upper * scale, lower * scale, p.max_power_w, iters)
    }
}

impl Reduced {
    /// `F` (`L x r`, row-major) with `F F^H = R`, the optimal total covariance
    /// of the last solve: `F = sqrt(scale sigma / t) U L_S^{-H}` with `U` the
    /// orthonormal basis of the span and `S = L_S L_S^H`. PSD by construction.
    pub fn factor(&self, p: &LinkProblem) -> (Vec<C>, usize) {
        if let (true, Some(c)) = (self.from_cache, &self.sense) {
            return (c.factor.clone(), c.r);
        }
        let l = p.antennas;
        let r = self.r;
        if self.scale == 0.0 || r == 0 {
            return (vec![C::new(0.0, 0.0); l], 1);
        }
        let inv_lower = |lm: &dyn Fn(usize, usize) -> C, n: usize| -> Vec<C> {
            let mut inv = vec![C::new(0.0, 0.0); n * n];
            for c in 0..n {
                for i in 0..n {
                    let mut s = if i == c { C::new(1.0, 0.0) } else { C::new(0.0, 0.0) };
                    for k in 0..i {
                        s -= lm(i, k) * inv[k * n + c];
                    }
                    inv[i * n + c] = s / lm(i, i).re;
                }
            }
            inv
        };
        // U = Bhat_J L1^{-H} (L1: the leading r x r block of the Gram factor).
        let l1inv = inv_lower(&|i, k| self.lg[i * MAX_M + k], r);
        let mut u = vec![C::new(0.0, 0.0); l * r];
        for i in 0..r {
            let j = self.piv[i];
            let b = Self::vector(p, self.map[j]);
            let nb = self.norm[j];
            for c in 0..r {
                // (L1^{-H})[i][c] = conj(L1^{-1}[c][i])
                let coef = l1inv[c * r + i].conj() / nb;
                if coef == C::new(0.0, 0.0) {
                    continue;
                }
                for x in 0..l {
                    u[x * r + c] += b[x] * coef;
                }
            }
        }
        // F = k U L_S^{-H}
        let lsinv = inv_lower(&|i, k| self.s[i * r + k], r);
        let k = (self.scale * self.zscale).sqrt();
        let mut f = vec![C::new(0.0, 0.0); l * r];
        for x in 0..l {
            for c in 0..r {
                let mut v = C::new(0.0, 0.0);
                for a in 0..r {
                    v += u[x * r + a] * lsinv[c * r + a].conj();
                }
                f[x * r + c] = v * k;
            }
        }
        (f, r)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{check_beam, steering_matrix};
    use super::*;

    fn problem<'a>(a: &'a [C], k: usize, g: Option<&'a [C]>) -> LinkProblem<'a> {
        LinkProblem {
            antennas: 12,
            steering: a,
            directions: k,
            channel: g,
            sinr_threshold: libm::pow(10.0, 0.8),
            noise_w: libm::pow(10.0, -12.4),
            beampattern_threshold_w: libm::pow(10.0, -0.4),
            max_power_w: 0.1,
        }
    }

    #[test]
    fn sensing_one_direction_costs_gamma_over_l() {
        let a = steering_matrix(12, &[0.2]);
        let p = problem(&a, 1, None);
        let mut s = Reduced::default();
        let o = s.solve(&p);
        assert_eq!(o.status, Status::Optimal);
        let want = libm::pow(10.0, -0.4) / 12.0;
        assert!((o.p_min_w - want).abs() < 1e-8 * want, "{} vs {want}", o.p_min_w);
    }

    #[test]
    fn link_only_costs_gamma_sigma_over_norm_g() {
        let g: Vec<C> = (0..12).map(|i| C::new(1e-5 * (1.0 + 0.1 * i as f64), 2e-6 * i as f64)).collect();
        let p = problem(&[], 0, Some(&g));
        let mut s = Reduced::default();
        let o = s.solve(&p);
        let n2: f64 = g.iter().map(|x| x.norm_sqr()).sum();
        let want = p.sinr_threshold * p.noise_w / n2;
        assert!((o.p_min_w - want).abs() < 1e-8 * want);
    }

    #[test]
    fn three_directions_need_about_92_mw() {
        let a = steering_matrix(12, &[-10f64.to_radians(), 0.0, 10f64.to_radians()]);
        let p = problem(&a, 3, None);
        let mut s = Reduced::default();
        let o = s.solve(&p);
        assert!(o.p_min_w > 0.085 && o.p_min_w < 0.1, "{}", o.p_min_w);
        assert!(o.feasible);
        assert!((o.p_min_w - o.p_lower_w) <= 1e-8 * o.p_min_w);
    }

    #[test]
    fn recovered_beam_meets_the_unrelaxed_constraints() {
        let a = steering_matrix(12, &[-10f64.to_radians(), 0.0, 10f64.to_radians()]);
        let g: Vec<C> = (0..12).map(|i| C::new(3e-5 + 1e-6 * i as f64, -1e-6 * libm::sin(i as f64))).collect();
        let mut p = problem(&a, 3, Some(&g));
        p.max_power_w = 1.0;
        let mut s = Reduced::default();
        let o = s.solve(&p);
        assert_eq!(o.status, Status::Optimal);
        let beam = s.beam(&p);
        let chk = check_beam(&p, &beam, 1e-7);
        assert!(chk.ok, "{chk:?}");
        assert!((chk.power_w - o.p_min_w).abs() < 1e-9 * o.p_min_w);
    }
}
