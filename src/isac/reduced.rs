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
//! Everything is computed in the `m x m` Gram domain (`G = B^H B`), so the
//! cost does not depend on `L` beyond forming `G`. The dual is solved by a
//! barrier method with Newton steps; at the end the central-path primal
//! `R = B Z B^H`, `Z = Q^{-1}/t` (`Q = Y^{-1} - G`) is scaled onto the
//! feasible set, so the returned minimum is achieved by a feasible design
//! and the dual value is a certified lower bound.

use super::linalg::{cholesky, cholesky_inverse, solve_spd};
use super::{Beam, LinkOutcome, LinkProblem, LowerLayer, Status, recover};
use num_complex::Complex64 as C;

/// Most constraints (sensing directions + 1).
pub const MAX_M: usize = 17;
const MM: usize = MAX_M * MAX_M;

/// The reduced solver with its workspace; reuse one per thread.
#[derive(Clone, Debug)]
pub struct Reduced {
    pub tolerance: f64,
    pub max_iterations: u32,
    m: usize,
    norm: [f64; MAX_M],
    c: [f64; MAX_M],
    y: [f64; MAX_M],
    y_try: [f64; MAX_M],
    scale: f64,
    g: [C; MM],
    q: [C; MM],
    qinv: [C; MM],
    tmp: [C; MM],
    h: [C; MM],
    z: [C; MM],
    hess: [f64; MM],
    grad: [f64; MAX_M],
    /// `sigma / t` of the final primal point.
    zscale: f64,
}

impl Default for Reduced {
    fn default() -> Self {
        Reduced::new(1e-8, 200)
    }
}

impl Reduced {
    pub fn new(tolerance: f64, max_iterations: u32) -> Self {
        let z = C::new(0.0, 0.0);
        Reduced {
            tolerance,
            max_iterations,
            m: 0,
            norm: [0.0; MAX_M],
            c: [0.0; MAX_M],
            y: [0.0; MAX_M],
            y_try: [0.0; MAX_M],
            scale: 1.0,
            g: [z; MM],
            q: [z; MM],
            qinv: [z; MM],
            tmp: [z; MM],
            h: [z; MM],
            z: [z; MM],
            hess: [0.0; MM],
            grad: [0.0; MAX_M],
            zscale: 0.0,
        }
    }

    fn vector<'p>(p: &'p LinkProblem, j: usize) -> &'p [C] {
        let l = p.antennas;
        if j < p.directions { &p.steering[j * l..(j + 1) * l] } else { p.channel.unwrap_or(&[]) }
    }

    /// Cholesky of `Q = diag(1/y) - G`; false when `y` is outside the domain.
    fn factor_q(&mut self, y_try: bool) -> bool {
        let m = self.m;
        let y = if y_try { &self.y_try } else { &self.y };
        for i in 0..m {
            if y[i].is_nan() || y[i] <= 0.0 {
                return false;
            }
            for j in 0..m {
                self.q[i * m + j] = -self.g[i * m + j];
            }
            self.q[i * m + i] += C::new(1.0 / y[i], 0.0);
        }
        cholesky(&mut self.q, m)
    }

    /// The barrier function at `y` (after `factor_q`):
    /// `t c^T y + log det(I - Y G) + sum log y = t c^T y + log det Q + 2 sum log y`.
    fn barrier(&self, t: f64, y: &[f64; MAX_M]) -> f64 {
        let m = self.m;
        let mut f = 0.0;
        for i in 0..m {
            f += t * self.c[i] * y[i] + 2.0 * y[i].ln() + 2.0 * self.q[i * m + i].re.ln();
        }
        f
    }

    /// `H = G + G Q^{-1} G` (so `H_ij = b_i^H (I - M)^{-1} b_j`), from the factor in `q`.
    fn compute_h(&mut self) {
        let m = self.m;
        cholesky_inverse(&self.q, m, &mut self.qinv, &mut self.tmp);
        // tmp = Q^{-1} G
        for i in 0..m {
            for j in 0..m {
                let mut s = C::new(0.0, 0.0);
                for k in 0..m {
                    s += self.qinv[i * m + k] * self.g[k * m + j];
                }
                self.tmp[i * m + j] = s;
            }
        }
        for i in 0..m {
            for j in 0..m {
                let mut s = self.g[i * m + j];
                for k in 0..m {
                    s += self.g[i * m + k] * self.tmp[k * m + j];
                }
                self.h[i * m + j] = s;
            }
        }
    }

    /// A feasible primal `Z` (scaled) and its trace, from the current point.
    fn primal(&mut self, t: f64) -> f64 {
        let m = self.m;
        // Z = Q^{-1} / t; v_j = (G Z G)_jj
        let mut sigma: f64 = 0.0;
        for j in 0..m {
            let mut v = C::new(0.0, 0.0);
            for a in 0..m {
                for b in 0..m {
                    v += self.g[j * m + a] * self.qinv[a * m + b] * self.g[b * m + j];
                }
            }
            let v = v.re / t;
            sigma = sigma.max(self.c[j] / v);
        }
        self.zscale = sigma / t;
        let mut tr = 0.0;
        for a in 0..m {
            for b in 0..m {
                let zab = self.qinv[a * m + b] * (sigma / t);
                self.z[a * m + b] = zab;
                tr += (zab * self.g[b * m + a]).re;
            }
        }
        tr
    }

    fn run(&mut self) -> (Status, f64, f64, u32) {
        let m = self.m;
        for i in 0..m {
            self.y[i] = 0.5 / m as f64;
        }
        if !self.factor_q(false) {
            return (Status::NumericalTrouble, f64::NAN, f64::NAN, 0);
        }
        let mut t = 1.0;
        let mut iters = 0u32;
        let nu = 2.0 * m as f64; // barrier parameter
        loop {
            // Centering by damped Newton.
            for _ in 0..60 {
                if iters >= self.max_iterations {
                    return (Status::IterationLimit, f64::NAN, f64::NAN, iters);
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
                let mut step = self.grad;
                let mut hess = self.hess;
                if !solve_spd(&mut hess, &mut step, m) {
                    return (Status::NumericalTrouble, f64::NAN, f64::NAN, iters);
                }
                let dec: f64 = (0..m).map(|i| self.grad[i] * step[i]).sum();
                if dec.is_nan() {
                    return (Status::NumericalTrouble, f64::NAN, f64::NAN, iters);
                }
                if dec < 1e-12 {
                    break;
                }
                let f0 = self.barrier(t, &self.y.clone());
                let mut alpha = 1.0;
                let mut accepted = false;
                while alpha > 1e-16 {
                    for i in 0..m {
                        self.y_try[i] = self.y[i] + alpha * step[i];
                    }
                    if self.factor_q(true) {
                        let f1 = self.barrier(t, &self.y_try.clone());
                        if f1 >= f0 + 0.25 * alpha * dec || (f1 - f0).abs() <= 1e-14 * f0.abs() {
                            accepted = true;
                            break;
                        }
                    }
                    alpha *= 0.5;
                }
                if !accepted {
                    // No progress possible at this precision: keep the point.
                    let _ = self.factor_q(false);
                    break;
                }
                self.y = self.y_try;
                if dec < 1e-9 && alpha == 1.0 {
                    break;
                }
            }
            if !self.factor_q(false) {
                return (Status::NumericalTrouble, f64::NAN, f64::NAN, iters);
            }
            self.compute_h();
            let upper = self.primal(t);
            let lower: f64 = (0..m).map(|i| self.c[i] * self.y[i]).sum();
            if upper - lower <= self.tolerance * upper.abs().max(1e-300) || nu / t <= 1e-15 * lower {
                return (Status::Optimal, upper, lower, iters);
            }
            t *= 12.0;
        }
    }
}

impl LowerLayer for Reduced {
    fn solve(&mut self, p: &LinkProblem) -> LinkOutcome {
        let m = p.directions + usize::from(p.channel.is_some());
        self.m = m;
        if m == 0 {
            self.scale = 0.0;
            return LinkOutcome::new(Status::Optimal, 0.0, 0.0, p.max_power_w, 0);
        }
        if m > MAX_M {
            return LinkOutcome::new(Status::NumericalTrouble, f64::NAN, f64::NAN, p.max_power_w, 0);
        }
        let l = p.antennas;
        // Normalise b_j to unit norm; c_j follows.
        let mut scale: f64 = 0.0;
        for j in 0..m {
            let b = Self::vector(p, j);
            let n2: f64 = b.iter().take(l).map(|x| x.norm_sqr()).sum();
            let c = if j < p.directions { p.beampattern_threshold_w } else { p.sinr_threshold * p.noise_w };
            if !(n2 > 0.0 && n2.is_finite() && c.is_finite()) {
                return LinkOutcome::new(Status::Infeasible, f64::INFINITY, f64::INFINITY, p.max_power_w, 0);
            }
            self.norm[j] = n2.sqrt();
            self.c[j] = c / n2;
            scale = scale.max(self.c[j]);
        }
        if scale <= 0.0 {
            self.scale = 0.0;
            return LinkOutcome::new(Status::Optimal, 0.0, 0.0, p.max_power_w, 0);
        }
        // Measure power in units of the largest single-constraint cost.
        for j in 0..m {
            self.c[j] /= scale;
        }
        self.scale = scale;
        for i in 0..m {
            let bi = Self::vector(p, i);
            for j in 0..m {
                let bj = Self::vector(p, j);
                let s: C = bi.iter().zip(bj).take(l).map(|(x, y)| x.conj() * y).sum();
                self.g[i * m + j] = s / (self.norm[i] * self.norm[j]);
            }
            self.g[i * m + i] = C::new(1.0, 0.0);
        }
        let (status, upper, lower, iters) = self.run();
        LinkOutcome::new(status, upper * scale, lower * scale, p.max_power_w, iters)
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
    /// `F` (`L x m`, row-major) with `F F^H = R`, the optimal total covariance
    /// of the last solve: `F = sqrt(scale sigma / t) Bhat L^{-H}`, where
    /// `Q = L L^H`. PSD by construction, whatever the conditioning of `Q`.
    pub fn factor(&self, p: &LinkProblem) -> (Vec<C>, usize) {
        let l = p.antennas;
        let m = self.m;
        let mut f = vec![C::new(0.0, 0.0); l * m];
        if self.scale == 0.0 || m == 0 {
            return (f, m.max(1));
        }
        // Linv = L^{-1} by forward substitution (the factor is in `q`).
        let mut linv = vec![C::new(0.0, 0.0); m * m];
        for c in 0..m {
            for i in 0..m {
                let mut s = if i == c { C::new(1.0, 0.0) } else { C::new(0.0, 0.0) };
                for k in 0..i {
                    s -= self.q[i * m + k] * linv[k * m + c];
                }
                linv[i * m + c] = s / self.q[i * m + i].re;
            }
        }
        let k = (self.scale * self.zscale).sqrt();
        for a in 0..m {
            let b = Self::vector(p, a);
            let na = self.norm[a];
            for c in 0..m {
                // (L^{-H})_{a c} = conj(Linv_{c a})
                let coef = linv[c * m + a].conj() * (k / na);
                if coef == C::new(0.0, 0.0) {
                    continue;
                }
                for i in 0..l {
                    f[i * m + c] += b[i] * coef;
                }
            }
        }
        (f, m)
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
            sinr_threshold: 10f64.powf(0.8),
            noise_w: 10f64.powf(-12.4),
            beampattern_threshold_w: 10f64.powf(-0.4),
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
        let want = 10f64.powf(-0.4) / 12.0;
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
        let g: Vec<C> = (0..12).map(|i| C::new(3e-5 + 1e-6 * i as f64, -1e-6 * (i as f64).sin())).collect();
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
