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

use super::certify::{Relaxed, certify, project, project_matrix};
use super::{Beam, LinkOutcome, LinkProblem, LowerLayer, Status, rank_one_ratio, span_basis};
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
    /// The relaxed `Rc` of the last solve, in span coordinates (`r x r`).
    last_rc: Vec<C>,
    last_r: usize,
    /// The certified design of the last solve (see [`super::certify`]).
    last_beam: Beam,
}

/// What Clarabel returned, before certification.
struct Raw {
    status: Status,
    iterations: u32,
    /// `Rc` and `Rs` (`n x n` for the problem solved, in watts).
    rc: Vec<C>,
    rs: Option<Vec<C>>,
    /// Multipliers `lambda_1..lambda_K`, `nu` in the units of the dual.
    duals: Vec<f64>,
}

impl FullSdr {
    /// `tolerance` is Clarabel's gap and feasibility tolerance. Below about
    /// 1e-6 Clarabel stalls on these problems (the split of `Rc + Rs` is not
    /// unique) and reports "almost solved"; [`FullSdr::from_tolerance`]
    /// clamps a scenario's tolerance accordingly.
    pub fn new(form: Form, tolerance: f64, max_iterations: u32) -> Self {
        FullSdr {
            form,
            span: false,
            tolerance,
            max_iterations,
            last_rc: Vec::new(),
            last_r: 0,
            last_beam: Beam { w: Vec::new(), rs: Vec::new() },
        }
    }
    pub fn from_tolerance(form: Form, tolerance: f64, max_iterations: u32) -> Self {
        FullSdr::new(form, tolerance.max(1e-6), max_iterations)
    }
    /// `Rs` of the last solve's certified design (`L x L`).
    pub fn sensing_covariance(&self) -> &[C] {
        &self.last_beam.rs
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

impl FullSdr {
    /// Solves the relaxation (in the span when `span` is set, else as
    /// stated), then certifies it: every form returns a minimum achieved by
    /// a design that passes `check_beam` and a proven lower bound.
    fn solve_certified(&mut self, p: &LinkProblem) -> LinkOutcome {
        let l = p.antennas;
        let mut vs: Vec<&[C]> = (0..p.directions).map(|k| &p.steering[k * l..(k + 1) * l]).collect();
        if let Some(g) = p.channel {
            vs.push(g);
        }
        let (u, r) = span_basis(&vs, l);
        let zero = Beam { w: vec![C::new(0.0, 0.0); l], rs: vec![C::new(0.0, 0.0); l * l] };
        self.last_r = r;
        self.last_rc = vec![C::new(0.0, 0.0); r * r];
        self.last_beam = zero;
        if r == 0 {
            return LinkOutcome::new(Status::Optimal, 0.0, 0.0, p.max_power_w, 0);
        }
        let raw = if self.span {
            let steer: Vec<C> =
                (0..p.directions).flat_map(|k| project(&u, r, &p.steering[k * l..(k + 1) * l])).collect();
            let g = p.channel.map(|g| project(&u, r, g));
            let pp = LinkProblem { antennas: r, steering: &steer, channel: g.as_deref(), ..*p };
            self.solve_embedded(&pp)
        } else {
            let mut raw = self.solve_embedded(p);
            // Projecting onto the span keeps every constraint and never
            // raises the power.
            if raw.rc.len() == l * l {
                raw.rc = project_matrix(&u, r, &raw.rc, l);
                raw.rs = raw.rs.filter(|x| x.len() == l * l).map(|x| project_matrix(&u, r, &x, l));
            }
            raw
        };
        if !matches!(raw.status, Status::Optimal | Status::Inaccurate) || raw.rc.len() != r * r {
            return LinkOutcome::new(raw.status, f64::NAN, f64::NAN, p.max_power_w, raw.iterations);
        }
        let relaxed = Relaxed {
            rc: &raw.rc,
            rs: raw.rs.as_deref(),
            duals: &raw.duals,
            status: raw.status,
            iterations: raw.iterations,
            tolerance: self.tolerance,
        };
        let (o, beam) = certify(p, &u, r, relaxed);
        self.last_rc = raw.rc;
        self.last_beam = beam;
        o
    }
}

impl LowerLayer for FullSdr {
    fn solve(&mut self, p: &LinkProblem) -> LinkOutcome {
        self.solve_certified(p)
    }

    fn beam(&self, _p: &LinkProblem) -> Beam {
        self.last_beam.clone()
    }

    fn rank_one_ratio(&self, _p: &LinkProblem) -> f64 {
        rank_one_ratio(&self.last_rc, self.last_r)
    }
}

impl FullSdr {
    /// The SDR in the real embedding, as stated (`L x L` matrices).
    fn solve_embedded(&mut self, p: &LinkProblem) -> Raw {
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
        let fail = |status: Status| Raw { status, iterations: 0, rc: Vec::new(), rs: None, duals: Vec::new() };
        if has_link {
            if gn2.is_nan() || gn2 <= 0.0 {
                return fail(Status::Infeasible);
            }
            scale = scale.max(p.sinr_threshold * p.noise_w / gn2);
        }
        if !scale.is_finite() {
            // A requirement beyond floating point: no power meets it.
            return fail(Status::Infeasible);
        }
        if scale <= 0.0 {
            let z = vec![C::new(0.0, 0.0); l * l];
            return Raw {
                status: Status::Optimal,
                iterations: 0,
                rc: z.clone(),
                rs: has_link.then_some(z),
                duals: vec![],
            };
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
            Err(_) => return fail(Status::NumericalTrouble),
        };
        let mut solver = match DefaultSolver::new(&pm, &q, &a, &rhs, &cones, settings) {
            Ok(s) => s,
            Err(_) => return fail(Status::NumericalTrouble),
        };
        solver.solve();
        let sol = &solver.solution;
        let iters = sol.iterations;
        let status = match sol.status {
            SolverStatus::Solved => Status::Optimal,
            SolverStatus::AlmostSolved => Status::Inaccurate,
            // The min-power relaxation always has a solution (`Rc = c I`
            // for a large c meets every row once g and each a_k are nonzero,
            // which the checks above ensure), so an infeasibility claim there
            // is the solver's numerical trouble, not a property of the link:
            // at L = 128 Clarabel said so of links with margins of +0.75.
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible if self.form == Form::MinPower => {
                Status::NumericalTrouble
            }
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
        // Multipliers of the beampattern rows and the SINR row, in the
        // units of the unscaled dual (module docs of `certify`).
        let mut duals: Vec<f64> = (0..p.directions).map(|k| sol.z.get(k).copied().unwrap_or(0.0) / norms[k]).collect();
        if has_link {
            duals.push(sol.z.get(p.directions).copied().unwrap_or(0.0) / gn2);
        }
        Raw { status, iterations: iters, rc, rs: has_link.then_some(rs), duals }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{check_beam, reduced::Reduced, steering_matrix};
    use super::*;

    #[test]
    fn full_and_reduced_agree_on_a_link() {
        let a = steering_matrix(8, &[-10f64.to_radians(), 0.0, 10f64.to_radians()]);
        let g: Vec<C> = (0..8).map(|i| C::new(2e-5 + 1e-6 * i as f64, 3e-6 * libm::cos(i as f64))).collect();
        let p = LinkProblem {
            antennas: 8,
            steering: &a,
            directions: 3,
            channel: Some(&g),
            sinr_threshold: libm::pow(10.0, 0.8),
            noise_w: libm::pow(10.0, -12.4),
            beampattern_threshold_w: libm::pow(10.0, -0.4),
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
