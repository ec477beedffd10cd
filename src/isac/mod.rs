//! The ISAC lower layer (P2.1): for one transmitting UAV, a communication
//! beam and a sensing covariance that meet the beampattern threshold in
//! every sensing direction (eq. 7) and the inter-UAV SINR threshold (eq. 9)
//! within the power budget.
//!
//! Every solve is the **minimum-power** problem; the link is feasible when
//! the minimum is at most `p_max`. Two solvers give the same minimum:
//!
//! - [`full::FullSdr`]: the semidefinite relaxation of P2.1 over `L x L`
//!   Hermitian `Rc`, `Rs`, on Clarabel (the reference);
//! - [`reduced::Reduced`]: the exact reduced form, a `K+1`-variable dual
//!   solved by a dedicated barrier method (microseconds, no allocation);
//! - [`full::FullSdr`] with `span`: the same SDR restricted to
//!   `span{a_1..a_K, g}` on Clarabel (`r x r`, about a millisecond).
//!
//! [`recover`] turns either solution into a rank-one beam `w` and a
//! sensing covariance `Rs` that satisfy the *unrelaxed* P2, re-checked
//! directly. docs/isac.md has the derivations.

pub mod batch;
pub mod certify;
#[cfg(feature = "sdp")]
pub mod full;
pub mod linalg;
pub mod reduced;
pub mod select;

use crate::model::channel::{quad, steering};
use num_complex::Complex64 as C;
use serde::{Deserialize, Serialize};

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Solved to tolerance.
    Optimal,
    /// The solver reports reduced accuracy ("almost solved"): the number is
    /// surfaced, never silently taken as optimal.
    Inaccurate,
    /// The problem has no solution (for the feasibility form: the power cap
    /// cannot be met; for the minimum-power form: a required direction or
    /// channel is zero).
    Infeasible,
    IterationLimit,
    NumericalTrouble,
}

/// One lower-layer problem: sensing directions (steering vectors, `K x L`
/// row-major) and optionally an inter-UAV link (effective channel `g`).
#[derive(Clone, Copy, Debug)]
pub struct LinkProblem<'a> {
    pub antennas: usize,
    pub steering: &'a [C],
    pub directions: usize,
    /// `g = H^H f`; `None` for the sensing-only problem.
    pub channel: Option<&'a [C]>,
    pub sinr_threshold: f64,
    pub noise_w: f64,
    pub beampattern_threshold_w: f64,
    pub max_power_w: f64,
}

/// The outcome of one solve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkOutcome {
    pub status: Status,
    /// Minimum total transmit power (W), achieved by the returned design.
    pub p_min_w: f64,
    /// A certified lower bound on the minimum (the dual value), W.
    pub p_lower_w: f64,
    /// `status` is optimal (or inaccurate) and `p_min <= p_max`.
    pub feasible: bool,
    /// `(p_max - p_min) / p_max`.
    pub margin: f64,
    pub iterations: u32,
}

impl LinkOutcome {
    pub fn new(status: Status, p_min: f64, p_lower: f64, p_max: f64, iterations: u32) -> Self {
        let solved = matches!(status, Status::Optimal | Status::Inaccurate);
        LinkOutcome {
            status,
            p_min_w: p_min,
            p_lower_w: p_lower,
            feasible: solved && p_min <= p_max * (1.0 + 1e-9),
            margin: if solved { (p_max - p_min) / p_max } else { f64::NAN },
            iterations,
        }
    }
}

/// A lower-layer solver, called for every link in every slot.
pub trait LowerLayer {
    fn solve(&mut self, p: &LinkProblem) -> LinkOutcome;
    /// A design for the unrelaxed P2 recovered from the last solve.
    fn beam(&self, p: &LinkProblem) -> Beam;
    /// `lambda_max(Rc) / tr(Rc)` of the last relaxed solution.
    fn rank_one_ratio(&self, p: &LinkProblem) -> f64;
}

/// The steering vectors of the sensing directions (`K x L`, row-major).
pub fn steering_matrix(antennas: usize, angles: &[f64]) -> Vec<C> {
    let mut out = vec![C::new(0.0, 0.0); angles.len() * antennas];
    for (k, &phi) in angles.iter().enumerate() {
        steering(antennas, phi, &mut out[k * antennas..(k + 1) * antennas]);
    }
    out
}

/// A design for the unrelaxed P2: rank-one beam `w` and sensing covariance.
#[derive(Clone, Debug, PartialEq)]
pub struct Beam {
    pub w: Vec<C>,
    /// `Rs`, row-major `L x L`.
    pub rs: Vec<C>,
}

/// What [`check_beam`] measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BeamCheck {
    pub power_w: f64,
    pub min_beampattern_w: f64,
    /// `None` for sensing-only problems.
    pub sinr: Option<f64>,
    pub rs_psd: bool,
    pub ok: bool,
}

/// Exact rank-one recovery (docs/isac.md, section 4), in factored form. With
/// `Rc = F F^H` (`F` is `L x r`, row-major) and `u = F^H g`:
/// `w = F u / |u|` (so `w w^H = Rc g g^H Rc / g^H Rc g`), and
/// `Rs' = Rs + F (I - u u^H/|u|^2) F^H`, which is PSD by construction, sends
/// nothing towards `g` from `Rc`'s part, and keeps `Rc + Rs` unchanged.
pub fn recover(p: &LinkProblem, f: &[C], r: usize, rs: Option<&[C]>) -> Beam {
    let l = p.antennas;
    let mut rs_out = match rs {
        Some(x) => x.to_vec(),
        None => vec![C::new(0.0, 0.0); l * l],
    };
    let mut w = vec![C::new(0.0, 0.0); l];
    let u: Vec<C> = match p.channel {
        Some(g) => (0..r).map(|c| (0..l).map(|i| f[i * r + c].conj() * g[i]).sum()).collect(),
        None => vec![C::new(0.0, 0.0); r],
    };
    let un2: f64 = u.iter().map(|x| x.norm_sqr()).sum();
    // fp = F (I - uhat uhat^H)
    let mut fp = f.to_vec();
    if un2 > 0.0 {
        let un = un2.sqrt();
        for i in 0..l {
            let fu: C = (0..r).map(|c| f[i * r + c] * u[c]).sum();
            w[i] = fu / un;
            for c in 0..r {
                fp[i * r + c] -= fu * u[c].conj() / un2;
            }
        }
    }
    for i in 0..l {
        for j in 0..l {
            let s: C = (0..r).map(|c| fp[i * r + c] * fp[j * r + c].conj()).sum();
            rs_out[i * l + j] += s;
        }
    }
    Beam { w, rs: rs_out }
}

/// Eigen-decomposition of a Hermitian `L x L` matrix (row-major): the
/// eigenvalues, ascending.
pub fn hermitian_eigenvalues(r: &[C], l: usize) -> Vec<f64> {
    let m = nalgebra::DMatrix::from_fn(l, l, |i, j| (r[i * l + j] + r[j * l + i].conj()) * 0.5);
    let mut ev: Vec<f64> = m.symmetric_eigenvalues().iter().copied().collect();
    ev.sort_by(f64::total_cmp);
    ev
}

/// A factor `F` (`L x L`, row-major) with `F F^H = R` for Hermitian PSD `R`,
/// negative eigenvalues (solver noise) clipped to zero.
pub fn psd_factor(r: &[C], l: usize) -> Vec<C> {
    let m = nalgebra::DMatrix::from_fn(l, l, |i, j| (r[i * l + j] + r[j * l + i].conj()) * 0.5);
    let e = m.symmetric_eigen();
    let mut f = vec![C::new(0.0, 0.0); l * l];
    for c in 0..l {
        let s = e.eigenvalues[c].max(0.0).sqrt();
        for i in 0..l {
            f[i * l + c] = e.eigenvectors[(i, c)] * s;
        }
    }
    f
}

/// Evaluates eq. 7, eq. 9 and the power of a design directly.
pub fn check_beam(p: &LinkProblem, b: &Beam, rel_tol: f64) -> BeamCheck {
    let l = p.antennas;
    let wpow: f64 = b.w.iter().map(|x| x.norm_sqr()).sum();
    let rs_tr: f64 = (0..l).map(|i| b.rs[i * l + i].re).sum();
    let power = wpow + rs_tr;
    let mut min_bp = f64::INFINITY;
    for k in 0..p.directions {
        let a = &p.steering[k * l..(k + 1) * l];
        let aw: C = a.iter().zip(&b.w).map(|(x, y)| x.conj() * y).sum();
        min_bp = min_bp.min(aw.norm_sqr() + quad(a, &b.rs, l));
    }
    let sinr = p.channel.map(|g| {
        let gw: C = g.iter().zip(&b.w).map(|(x, y)| x.conj() * y).sum();
        gw.norm_sqr() / (quad(g, &b.rs, l).max(0.0) + p.noise_w)
    });
    let tr = rs_tr.abs().max(power * 1e-3).max(f64::MIN_POSITIVE);
    let rs_psd = min_eigenvalue_bound(p, &b.rs, power).is_none_or(|e| e >= -1e-9 * tr);
    let bp_ok = p.directions == 0 || min_bp >= p.beampattern_threshold_w * (1.0 - rel_tol);
    let sinr_ok = sinr.is_none_or(|s| s >= p.sinr_threshold * (1.0 - rel_tol));
    let power_ok = power <= p.max_power_w * (1.0 + rel_tol);
    BeamCheck {
        power_w: power,
        min_beampattern_w: if p.directions == 0 { f64::NAN } else { min_bp },
        sinr,
        rs_psd,
        ok: bp_ok && sinr_ok && power_ok && rs_psd,
    }
}

/// A lower bound on the smallest eigenvalue of the Hermitian `rs`
/// (`None` for an empty matrix). Every form returns designs in
/// `span{a_1..a_K, g}` (dimension `r <= K + 1`), so with `U` an orthonormal
/// basis of the span, `S = U^H Rs U` and `E = Rs - U S U^H`, Weyl's
/// inequality gives `lambda_min(Rs) >= min(lambda_min(S), 0) - |E|_F`: an
/// `r x r` eigenproblem and an `O(L^2 r)` residual instead of an `L x L`
/// eigendecomposition (6.8 ms at L = 128). A design outside the span has a
/// large residual and is checked in full. An `rs` that is rounding noise
/// against the design's `power` (its Frobenius norm below 1e-12 of it) is
/// zero to within that norm, `lambda_min >= -|Rs|_F`: no eigenproblem at
/// all (a recovered beam often leaves such an `Rs`, whose in-span test,
/// relative to the noise itself, fails).
pub fn min_eigenvalue_bound(p: &LinkProblem, rs: &[C], power: f64) -> Option<f64> {
    let l = p.antennas;
    if l == 0 {
        return None;
    }
    let norm: f64 = rs.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
    if power.is_finite() && norm <= 1e-12 * power {
        return Some(-norm);
    }
    let mut vs: Vec<&[C]> = (0..p.directions).map(|k| &p.steering[k * l..(k + 1) * l]).collect();
    if let Some(g) = p.channel {
        vs.push(g);
    }
    let (u, r) = span_basis(&vs, l);
    if r < l {
        let sm = certify::project_matrix(&u, r, rs, l);
        let mut e2 = 0.0;
        let mut ur = vec![C::new(0.0, 0.0); r];
        for i in 0..l {
            for (b, x) in ur.iter_mut().enumerate() {
                *x = (0..r).map(|a| u[i * r + a] * sm[a * r + b]).sum();
            }
            for j in 0..l {
                let v: C = (0..r).map(|b| ur[b] * u[j * r + b].conj()).sum();
                e2 += (rs[i * l + j] - v).norm_sqr();
            }
        }
        let scale: f64 = rs.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        let e = e2.sqrt();
        if e <= 1e-9 * scale.max(f64::MIN_POSITIVE) {
            // An empty span (no sensing directions, no channel) leaves
            // nothing to decompose: Rs is zero to within e.
            let lo = if r == 0 { 0.0 } else { hermitian_eigenvalues(&sm, r).first().copied().unwrap_or(0.0).min(0.0) };
            return Some(lo - e);
        }
    }
    hermitian_eigenvalues(rs, l).first().copied()
}

/// An orthonormal basis (`L x r`, row-major) of the span of `vs`, by
/// modified Gram-Schmidt (twice) with a relative rank tolerance.
pub fn span_basis(vs: &[&[C]], l: usize) -> (Vec<C>, usize) {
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

/// `lambda_max(Rc) / tr(Rc)`: 1 when the relaxed solution is already rank one.
pub fn rank_one_ratio(rc: &[C], l: usize) -> f64 {
    let tr: f64 = (0..l).map(|i| rc[i * l + i].re).sum();
    if tr <= 0.0 { 1.0 } else { hermitian_eigenvalues(rc, l).last().copied().unwrap_or(0.0) / tr }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An `Rs` of rounding noise outside the span (as beam recovery leaves
    /// it) takes the fast path: the bound is minus its norm, with no L x L
    /// eigendecomposition (15-33 ms at L = 128 before), and the beam passes.
    #[test]
    fn a_numerically_zero_rs_is_zero() {
        let l = 128;
        let angles: Vec<f64> = [-10.0f64, 0.0, 10.0].iter().map(|a| a.to_radians()).collect();
        let steering = steering_matrix(l, &angles);
        let g: Vec<C> = (0..l).map(|i| C::new(1e-4 * (1.0 + 0.01 * i as f64), 0.0)).collect();
        let p = LinkProblem {
            antennas: l,
            steering: &steering,
            directions: 3,
            channel: Some(&g),
            sinr_threshold: 1.0,
            noise_w: 1e-13,
            beampattern_threshold_w: 1e-30,
            max_power_w: 1.0,
        };
        // Noise of 1e-20 in every entry, Hermitian, outside the span.
        let mut rs = vec![C::new(0.0, 0.0); l * l];
        for i in 0..l {
            for j in 0..=i {
                let x = C::new(1e-20 * ((i * 7 + j * 3) % 11) as f64, if i == j { 0.0 } else { 1e-20 });
                rs[i * l + j] = x;
                rs[j * l + i] = x.conj();
            }
        }
        let norm: f64 = rs.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        assert_eq!(min_eigenvalue_bound(&p, &rs, 0.05), Some(-norm));
        let w: Vec<C> = g.iter().map(|x| x * 200.0).collect();
        assert!(check_beam(&p, &Beam { w, rs }, 1e-6).rs_psd);
    }
}
