//! The full SDR of P2.1 on Clarabel: `Rc`, `Rs` are `L x L` Hermitian,
//! each embedded as the real symmetric `2L x 2L` matrix
//! `[[Re X, -Im X], [Im X, Re X]]` in a PSD cone (docs/isac.md, section 2).
//!
//! Variables: for each of `Rc`, `Rs`, the upper triangle of `Re X`
//! (`L(L+1)/2`) and the strict upper triangle of `Im X` (`L(L-1)/2`), so
//! `2 L^2` in all. Before solving, power is measured in units of the largest
//! single-constraint cost and each row is normalised (the beampattern rows
//! by `|a|^2 = L`, the SINR row by `|g|^2`), which removes the twelve orders
//! of magnitude between noise and thresholds.

use super::{Beam, LinkOutcome, LinkProblem, LowerLayer, Status, psd_factor, rank_one_ratio, recover};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, PSDTriangleConeT, SolverStatus, SupportedConeT,
};
use num_complex::Complex64 as C;

/// Which problem the full SDR solves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Form {
    /// Minimise `tr(Rc) + tr(Rs)` under the beampattern and SINR rows.
    MinPower,
    /// Find any design within `p_max` (objective zero).
    Feasibility,
}

/// The full SDR solver. Keeps the last solution for beam recovery.
#[derive(Clone, Debug)]
pub struct FullSdr {
    pub form: Form,
    /// Solve the same SDR restricted to `span{a_1..a_K, g}` (`r x r`
    /// matrices, `r <= K+1`), then lift: exact, since an optimum lies in
    /// the span (docs/isac.md, section 3).
    pub span: bool,
    pub tolerance: f64,
    pub max_iterations: u32,
    last_rc: Vec<C>,
    last_rs: Vec<C>,
}

impl FullSdr {
    /// `tolerance` is Clarabel's gap and feasibility tolerance. Below about
    /// 1e-6 Clarabel stalls on these problems (the split of `Rc + Rs` is not
    /// unique) and reports "almost solved"; [`FullSdr::from_tolerance`]
    /// clamps a scenario's tolerance accordingly.
    pub fn new(form: Form, tolerance: f64, max_iterations: u32) -> Self {
        FullSdr { form, span: false, tolerance, max_iterations, last_rc: Vec::new(), last_rs: Vec::new() }
    }
    pub fn from_tolerance(form: Form, tolerance: f64, max_iterations: u32) -> Self {
        FullSdr::new(form, tolerance.max(1e-6), max_iterations)
    }
    /// `Rs` of the last solve.
    pub fn sensing_covariance(&self) -> &[C] {
        &self.last_rs
    }
}

impl Default for FullSdr {
    fn default() -> Self {
        FullSdr::new(Form::MinPower, 1e-6, 200)
    }
}

/// Index of `Re X[i][j]` (i <= j) and `Im X[i][j]` (i < j) in one matrix block.
struct Layout {
    l: usize,
}

impl Layout {
    fn n(&self) -> usize {
        self.l * self.l
    }
    fn re(&self, i: usize, j: usize) -> usize {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        // upper triangle, column-major
        j * (j + 1) / 2 + i
    }
    fn im(&self, i: usize, j: usize) -> usize {
        debug_assert!(i < j);
        self.l * (self.l + 1) / 2 + j * (j - 1) / 2 + i
    }
    /// Coefficients of `x^H X x` in the variables of one block.
    fn quad_coeffs(&self, x: &[C], out: &mut Vec<(usize, f64)>) {
        let l = self.l;
        for i in 0..l {
            for j in i..l {
                let cij = x[i].conj() * x[j]; // p + i q
                if i == j {
                    out.push((self.re(i, i), cij.re));
                } else {
                    out.push((self.re(i, j), 2.0 * cij.re));
                    out.push((self.im(i, j), -2.0 * cij.im));
                }
            }
        }
    }
    /// The entry `E[r][c]` of the real embedding as (variable, sign), or None for 0.
    fn embed(&self, r: usize, c: usize) -> Option<(usize, f64)> {
        let l = self.l;
        let (bi, i) = (r / l, r % l);
        let (bj, j) = (c / l, c % l);
        match (bi, bj) {
            (0, 0) | (1, 1) => Some((self.re(i, j), 1.0)),
            // top-right block is -Im X, bottom-left is Im X
            (0, 1) | (1, 0) => {
                let sign = if bi == 0 { -1.0 } else { 1.0 };
                match i.cmp(&j) {
                    std::cmp::Ordering::Equal => None,
                    std::cmp::Ordering::Less => Some((self.im(i, j), sign)),
                    std::cmp::Ordering::Greater => Some((self.im(j, i), -sign)),
                }
            }
            _ => None,
        }
    }
    fn extract(&self, x: &[f64], out: &mut [C]) {
        let l = self.l;
        for i in 0..l {
            for j in 0..l {
                let re = x[self.re(i, j)];
                let im = match i.cmp(&j) {
                    std::cmp::Ordering::Equal => 0.0,
                    std::cmp::Ordering::Less => x[self.im(i, j)],
                    std::cmp::Ordering::Greater => -x[self.im(j, i)],
                };
                out[i * l + j] = C::new(re, im);
            }
        }
    }
}

/// An orthonormal basis (`L x r`, row-major) of the span of `vs` by modified
/// Gram-Schmidt with a relative rank tolerance.
fn span_basis(vs: &[&[C]], l: usize) -> (Vec<C>, usize) {
    let mut cols: Vec<Vec<C>> = Vec::new();
    let scale = vs.iter().map(|v| v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt()).fold(0.0, f64::max);
    for v in vs {
        let mut w: Vec<C> = v.to_vec();
        for _ in 0..2 {
            for c in &cols {
                let d: C = c.iter().zip(&w).map(|(a, b)| a.conj() * b).sum();
                for (wi, ci) in w.iter_mut().zip(c) {
                    *wi -= ci * d;
                }
            }
        }
        let n = w.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        let vn = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        if n > 1e-10 * vn.max(1e-300) && n > 1e-14 * scale {
            cols.push(w.iter().map(|x| x / n).collect());
        }
    }
    let r = cols.len();
    let mut u = vec![C::new(0.0, 0.0); l * r];
    for (c, col) in cols.iter().enumerate() {
        for i in 0..l {
            u[i * r + c] = col[i];
        }
    }
    (u, r)
}

impl FullSdr {
    /// The span form: project onto `U`, solve the `r x r` SDR, lift back.
    fn solve_span(&mut self, p: &LinkProblem) -> LinkOutcome {
        let l = p.antennas;
        let mut vs: Vec<&[C]> = (0..p.directions).map(|k| &p.steering[k * l..(k + 1) * l]).collect();
        if let Some(g) = p.channel {
            vs.push(g);
        }
        let (u, r) = span_basis(&vs, l);
        let proj = |v: &[C]| -> Vec<C> { (0..r).map(|c| (0..l).map(|i| u[i * r + c].conj() * v[i]).sum()).collect() };
        let steer: Vec<C> = (0..p.directions).flat_map(|k| proj(&p.steering[k * l..(k + 1) * l])).collect();
        let g = p.channel.map(proj);
        let pp = LinkProblem { antennas: r.max(1), steering: &steer, channel: g.as_deref(), ..*p };
        let o = if r == 0 {
            LinkOutcome::new(Status::Optimal, 0.0, 0.0, p.max_power_w, 0)
        } else {
            self.solve_embedded(&pp)
        };
        // Lift X (r x r) to U X U^H (L x L).
        let lift = |x: &[C]| -> Vec<C> {
            let mut out = vec![C::new(0.0, 0.0); l * l];
            if x.len() < r * r {
                return out;
            }
            for i in 0..l {
                for j in 0..l {
                    let mut v = C::new(0.0, 0.0);
                    for a in 0..r {
                        for b in 0..r {
                            v += u[i * r + a] * x[a * r + b] * u[j * r + b].conj();
                        }
                    }
                    out[i * l + j] = v;
                }
            }
            out
        };
        self.last_rc = lift(&self.last_rc);
        self.last_rs = lift(&self.last_rs);
        o
    }
}

impl LowerLayer for FullSdr {
    fn solve(&mut self, p: &LinkProblem) -> LinkOutcome {
        if self.span { self.solve_span(p) } else { self.solve_embedded(p) }
    }

    fn beam(&self, p: &LinkProblem) -> Beam {
        let l = p.antennas;
        // An interior-point solution sits in the cones only up to its
        // residuals: clip the (tiny) negative eigenvalues of both parts.
        let f = psd_factor(&self.last_rc, l);
        let fs = psd_factor(&self.last_rs, l);
        let mut rs = vec![C::new(0.0, 0.0); l * l];
        for i in 0..l {
            for j in 0..l {
                rs[i * l + j] = (0..l).map(|c| fs[i * l + c] * fs[j * l + c].conj()).sum();
            }
        }
        recover(p, &f, l, Some(&rs))
    }

    fn rank_one_ratio(&self, p: &LinkProblem) -> f64 {
        rank_one_ratio(&self.last_rc, p.antennas)
    }
}

impl FullSdr {
    /// The SDR in the real embedding, as stated (`L x L` matrices).
    fn solve_embedded(&mut self, p: &LinkProblem) -> LinkOutcome {
        let l = p.antennas;
        let lay = Layout { l };
        let nb = lay.n();
        let has_link = p.channel.is_some();
        // Power unit: the largest single-constraint cost.
        let mut scale: f64 = 0.0;
        let mut norms = Vec::new();
        for k in 0..p.directions {
            let a = &p.steering[k * l..(k + 1) * l];
            let n2: f64 = a.iter().map(|x| x.norm_sqr()).sum();
            norms.push(n2);
            scale = scale.max(p.beampattern_threshold_w / n2);
        }
        let gn2 = p.channel.map(|g| g.iter().map(|x| x.norm_sqr()).sum::<f64>()).unwrap_or(0.0);
        if has_link {
            if gn2.is_nan() || gn2 <= 0.0 {
                return LinkOutcome::new(Status::Infeasible, f64::INFINITY, f64::INFINITY, p.max_power_w, 0);
            }
            scale = scale.max(p.sinr_threshold * p.noise_w / gn2);
        }
        if !(scale > 0.0 && scale.is_finite()) {
            self.last_rc = vec![C::new(0.0, 0.0); l * l];
            self.last_rs = self.last_rc.clone();
            return LinkOutcome::new(Status::Optimal, 0.0, 0.0, p.max_power_w, 0);
        }
        // Variables: [Rc block | Rs block]; Rs is present only with a link
        // (without one, Rc alone is the sensing covariance).
        let blocks = if has_link { 2 } else { 1 };
        let n = blocks * nb;
        let mut q = vec![0.0; n];
        if self.form == Form::MinPower {
            for b in 0..blocks {
                for i in 0..l {
                    q[b * nb + lay.re(i, i)] = 1.0;
                }
            }
        }
        let (mut ri, mut ci, mut vi) = (Vec::new(), Vec::new(), Vec::new());
        let mut rhs = Vec::new();
        let mut row = 0;
        let mut coeffs = Vec::new();
        // Beampattern rows: a^H (Rc + Rs) a / L >= Gamma / (L scale).
        for k in 0..p.directions {
            let a = &p.steering[k * l..(k + 1) * l];
            coeffs.clear();
            lay.quad_coeffs(a, &mut coeffs);
            for b in 0..blocks {
                for &(v, c) in &coeffs {
                    ri.push(row);
                    ci.push(b * nb + v);
                    vi.push(-c / norms[k]);
                }
            }
            rhs.push(-p.beampattern_threshold_w / (norms[k] * scale));
            row += 1;
        }
        // SINR row: ghat^H Rc ghat - gamma ghat^H Rs ghat >= gamma sigma^2 / (|g|^2 scale).
        if let Some(g) = p.channel {
            let gh: Vec<C> = g.iter().map(|x| x / gn2.sqrt()).collect();
            coeffs.clear();
            lay.quad_coeffs(&gh, &mut coeffs);
            for &(v, c) in &coeffs {
                ri.push(row);
                ci.push(v);
                vi.push(-c);
                ri.push(row);
                ci.push(nb + v);
                vi.push(p.sinr_threshold * c);
            }
            rhs.push(-p.sinr_threshold * p.noise_w / (gn2 * scale));
            row += 1;
        }
        if self.form == Form::Feasibility {
            for b in 0..blocks {
                for i in 0..l {
                    ri.push(row);
                    ci.push(b * nb + lay.re(i, i));
                    vi.push(1.0);
                }
            }
            rhs.push(p.max_power_w / scale);
            row += 1;
        }
        let nonneg = row;
        // PSD cones: s = svec(E(X)), i.e. -svec(E) x + s = 0.
        let s2 = std::f64::consts::SQRT_2;
        for b in 0..blocks {
            for c in 0..2 * l {
                for r in 0..=c {
                    if let Some((v, sign)) = lay.embed(r, c) {
                        let w = if r == c { 1.0 } else { s2 };
                        ri.push(row);
                        ci.push(b * nb + v);
                        vi.push(-sign * w);
                    }
                    rhs.push(0.0);
                    row += 1;
                }
            }
        }
        let a = CscMatrix::new_from_triplets(row, n, ri, ci, vi);
        let pm = CscMatrix::zeros((n, n));
        let mut cones: Vec<SupportedConeT<f64>> = vec![NonnegativeConeT(nonneg)];
        for _ in 0..blocks {
            cones.push(PSDTriangleConeT(2 * l));
        }
        let settings = match DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(self.max_iterations)
            .tol_gap_abs(self.tolerance)
            .tol_gap_rel(self.tolerance)
            .tol_feas(self.tolerance)
            .direct_solve_method("faer".to_string())
            .max_threads(1)
            // Refinement doubles the time and changes p_min by < 1e-12 here.
            .iterative_refinement_enable(false)
            .chordal_decomposition_enable(false)
            .presolve_enable(false)
            .build()
        {
            Ok(s) => s,
            Err(_) => return LinkOutcome::new(Status::NumericalTrouble, f64::NAN, f64::NAN, p.max_power_w, 0),
        };
        let mut solver = match DefaultSolver::new(&pm, &q, &a, &rhs, &cones, settings) {
            Ok(s) => s,
            Err(_) => return LinkOutcome::new(Status::NumericalTrouble, f64::NAN, f64::NAN, p.max_power_w, 0),
        };
        solver.solve();
        let sol = &solver.solution;
        let iters = sol.iterations;
        let status = match sol.status {
            SolverStatus::Solved => Status::Optimal,
            SolverStatus::AlmostSolved => Status::Inaccurate,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Status::Infeasible,
            SolverStatus::MaxIterations | SolverStatus::MaxTime => Status::IterationLimit,
            _ => Status::NumericalTrouble,
        };
        let mut rc = vec![C::new(0.0, 0.0); l * l];
        let mut rs = vec![C::new(0.0, 0.0); l * l];
        if matches!(status, Status::Optimal | Status::Inaccurate) {
            lay.extract(&sol.x[..nb], &mut rc);
            if has_link {
                lay.extract(&sol.x[nb..], &mut rs);
            }
            for v in rc.iter_mut().chain(rs.iter_mut()) {
                *v *= scale;
            }
        }
        let trace: f64 = (0..l).map(|i| rc[i * l + i].re + rs[i * l + i].re).sum();
        self.last_rc = rc;
        self.last_rs = rs;
        match (self.form, status) {
            (Form::MinPower, Status::Optimal | Status::Inaccurate) => {
                LinkOutcome::new(status, sol.obj_val * scale, sol.obj_val_dual * scale, p.max_power_w, iters)
            }
            (Form::Feasibility, Status::Optimal | Status::Inaccurate) => {
                LinkOutcome::new(status, trace, f64::NAN, p.max_power_w, iters)
            }
            _ => LinkOutcome::new(status, f64::NAN, f64::NAN, p.max_power_w, iters),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{check_beam, reduced::Reduced, steering_matrix};
    use super::*;

    #[test]
    fn full_and_reduced_agree_on_a_link() {
        let a = steering_matrix(8, &[-10f64.to_radians(), 0.0, 10f64.to_radians()]);
        let g: Vec<C> = (0..8).map(|i| C::new(2e-5 + 1e-6 * i as f64, 3e-6 * (i as f64).cos())).collect();
        let p = LinkProblem {
            antennas: 8,
            steering: &a,
            directions: 3,
            channel: Some(&g),
            sinr_threshold: 10f64.powf(0.8),
            noise_w: 10f64.powf(-12.4),
            beampattern_threshold_w: 10f64.powf(-0.4),
            max_power_w: 0.3,
        };
        let mut full = FullSdr::default();
        let of = full.solve(&p);
        let mut red = Reduced::default();
        let or = red.solve(&p);
        assert_eq!(of.status, Status::Optimal);
        assert!((of.p_min_w - or.p_min_w).abs() <= 1e-6 * or.p_min_w, "{} vs {}", of.p_min_w, or.p_min_w);
        let beam = full.beam(&p);
        assert!(check_beam(&p, &beam, 1e-6).ok, "{:?}", check_beam(&p, &beam, 1e-6));
        let mut feas = FullSdr::new(Form::Feasibility, 1e-8, 200);
        assert_eq!(feas.solve(&p).feasible, or.feasible);
    }
}
