//! Certified numbers from an approximate SDR solution (the `span` and
//! `full` forms on Clarabel): an interior-point solver stops slightly
//! infeasible, so its primal objective is not achieved by any design and
//! its dual objective is not a proven bound. Here both are made exact:
//!
//! - **Upper bound.** The relaxed solution is projected onto
//!   `span{a_1..a_K, g}` (which keeps every constraint and does not raise
//!   the power), recovered to a rank-one beam `w` and a PSD `Rs'`
//!   (`recover`), and scaled by the smallest factor that meets every
//!   constraint exactly. `p_min` is the power of that design, which passes
//!   `check_beam`.
//! - **Lower bound.** The dual of P2.1's relaxation is
//!   `max Gamma sum(lambda) + gamma sigma^2 nu` subject to
//!   `M = sum lambda_k a_k a_k^H + nu g g^H <= I`, `lambda, nu >= 0`
//!   (docs/isac.md). For *any* `lambda, nu >= 0`, dividing by
//!   `lambda_max(M)` gives a feasible dual point, so
//!   `p_lower = (Gamma sum(lambda) + gamma sigma^2 nu) / lambda_max(M)` is
//!   a certified lower bound, whatever the solver's accuracy. The solver's
//!   multipliers are the candidate; `lambda_max` is computed in the
//!   `m x m` Gram form (`m = K + 1`).
//! - **Status.** When the cap `p_max` lies between the two bounds the
//!   feasibility label is not decided by them: the outcome is `inaccurate`
//!   (and not feasible).

use super::{Beam, LinkOutcome, LinkProblem, Status, hermitian_eigenvalues, psd_factor, recover};
use num_complex::Complex64 as C;

/// `U^H v` for an `L x r` row-major `U`.
pub fn project(u: &[C], r: usize, v: &[C]) -> Vec<C> {
    let l = v.len();
    (0..r).map(|c| (0..l).map(|i| u[i * r + c].conj() * v[i]).sum()).collect()
}

/// `U^H X U` (`r x r`) for an `L x L` row-major `X`.
pub fn project_matrix(u: &[C], r: usize, x: &[C], l: usize) -> Vec<C> {
    // T = X U (L x r), then U^H T.
    let mut t = vec![C::new(0.0, 0.0); l * r];
    for i in 0..l {
        for k in 0..l {
            let xik = x[i * l + k];
            if xik == C::new(0.0, 0.0) {
                continue;
            }
            for c in 0..r {
                t[i * r + c] += xik * u[k * r + c];
            }
        }
    }
    let mut out = vec![C::new(0.0, 0.0); r * r];
    for a in 0..r {
        for b in 0..r {
            out[a * r + b] = (0..l).map(|i| u[i * r + a].conj() * t[i * r + b]).sum();
        }
    }
    out
}

/// A relaxed solution in span coordinates, as a solver returned it.
#[derive(Clone, Copy, Debug)]
pub struct Relaxed<'a> {
    /// `Rc` (`r x r`).
    pub rc: &'a [C],
    /// `Rs` (`r x r`), `None` for the sensing-only problem.
    pub rs: Option<&'a [C]>,
    pub duals: &'a [f64],
    pub status: Status,
    pub iterations: u32,
    /// The form's relative tolerance: a certified bracket `[p_lower, p_min]`
    /// wider than this is `inaccurate`, whatever the solver said.
    pub tolerance: f64,
}

/// The certified outcome and design for the relaxed solution `(rc, rs)`
/// given in the coordinates of the orthonormal basis `u` (`L x r`) of the
/// span of the problem's vectors. `duals` holds the solver's multipliers
/// `lambda_1..lambda_K` (and `nu` with a link) in the units of the dual
/// above; `status` is the solver's (`Optimal` or `Inaccurate`).
pub fn certify(p: &LinkProblem, u: &[C], r: usize, x: Relaxed) -> (LinkOutcome, Beam) {
    let Relaxed { rc, rs, duals, status, iterations, tolerance } = x;
    let l = p.antennas;
    let zero = Beam { w: vec![C::new(0.0, 0.0); l], rs: vec![C::new(0.0, 0.0); l * l] };
    let fail = |st: Status| (LinkOutcome::new(st, f64::NAN, f64::NAN, p.max_power_w, iterations), zero.clone());
    if r == 0 {
        return (LinkOutcome::new(status, 0.0, 0.0, p.max_power_w, iterations), zero);
    }
    // The problem in span coordinates.
    let steer: Vec<C> = (0..p.directions).flat_map(|k| project(u, r, &p.steering[k * l..(k + 1) * l])).collect();
    let g = p.channel.map(|g| project(u, r, g));
    let pr = LinkProblem { antennas: r, steering: &steer, channel: g.as_deref(), ..*p };
    // Two recoveries, each scaled to meet every constraint exactly; the
    // cheaper one is the certified design.
    // - The solver's split (Rc, Rs), each clipped of its (tiny) negative
    //   eigenvalues.
    // - The total covariance R = Rc + Rs split as (R, 0): the beampattern
    //   and the power depend on R alone, and the recovery puts all of R's
    //   power along g into the beam, so the SINR is g^H R g / sigma^2, the
    //   best any split of R achieves. Clarabel's split is not unique: at
    //   L = 128 it put power along g into Rs, and the solver's split alone
    //   then left a design far above the optimum, or none at all.
    // On well-conditioned links the two agree to about 1e-6 either way.
    let split = {
        let f = psd_factor(rc, r);
        let rs_clean = rs.map(|x| {
            let fs = psd_factor(x, r);
            let mut out = vec![C::new(0.0, 0.0); r * r];
            for i in 0..r {
                for j in 0..r {
                    out[i * r + j] = (0..r).map(|c| fs[i * r + c] * fs[j * r + c].conj()).sum();
                }
            }
            out
        });
        let beam = recover(&pr, &f, r, rs_clean.as_deref());
        scaled(&pr, &beam).map(|(t, power)| (t, power, beam))
    };
    let total = rs.map(|x| {
        let sum: Vec<C> = rc.iter().zip(x).map(|(a, b)| a + b).collect();
        let zero = vec![C::new(0.0, 0.0); r * r];
        let beam = recover(&pr, &psd_factor(&sum, r), r, Some(&zero));
        scaled(&pr, &beam).map(|(t, power)| (t, power, beam))
    });
    let best = match (split, total.flatten()) {
        (Some(a), Some(b)) => Some(if b.0 * b.1 < a.0 * a.1 { b } else { a }),
        (a, b) => a.or(b),
    };
    let Some((t, power, beam_r)) = best else {
        return fail(Status::NumericalTrouble);
    };
    let p_min = t * power;
    // Lift the scaled design: w = U w_r sqrt(t), Rs = t U Rs_r U^H.
    let st = t.sqrt();
    let w: Vec<C> = (0..l).map(|i| (0..r).map(|c| u[i * r + c] * beam_r.w[c]).sum::<C>() * st).collect();
    let mut ur = vec![C::new(0.0, 0.0); l * r];
    for i in 0..l {
        for b in 0..r {
            ur[i * r + b] = (0..r).map(|a| u[i * r + a] * beam_r.rs[a * r + b]).sum();
        }
    }
    let mut rs_l = vec![C::new(0.0, 0.0); l * l];
    for i in 0..l {
        for j in 0..l {
            rs_l[i * l + j] = (0..r).map(|b| ur[i * r + b] * u[j * r + b].conj()).sum::<C>() * t;
        }
    }
    // The certified lower bound from the solver's multipliers.
    let p_lower = dual_bound(p, duals).min(p_min);
    let cap = p.max_power_w;
    let undecided = p_lower <= cap * (1.0 + 1e-9) && cap * (1.0 + 1e-9) < p_min;
    // One meaning of `inaccurate` in every form: the certified bracket is
    // wider than the tolerance (the reduced form labels its own gap the same
    // way), or the cap lies inside it. Clarabel once said `optimal` with its
    // own certified gap at 51 %.
    let loose = p_min - p_lower > tolerance * p_min;
    let status = if undecided || loose { Status::Inaccurate } else { status };
    (LinkOutcome::new(status, p_min, p_lower, cap, iterations), Beam { w, rs: rs_l })
}

/// The factor `t` that scales the design `beam` (in the coordinates of
/// `p`) to meet every constraint of `p` exactly, with the design's power:
/// `(t, power)`, or `None` when no scaling can (a direction or the link
/// gets nothing).
fn scaled(p: &LinkProblem, beam: &Beam) -> Option<(f64, f64)> {
    let r = p.antennas;
    let quad = |v: &[C], m: &[C]| -> f64 {
        let mut s = C::new(0.0, 0.0);
        for i in 0..r {
            for j in 0..r {
                s += v[i].conj() * m[i * r + j] * v[j];
            }
        }
        s.re
    };
    let dot = |a: &[C], b: &[C]| -> C { a.iter().zip(b).map(|(x, y)| x.conj() * y).sum() };
    let power = beam.w.iter().map(|x| x.norm_sqr()).sum::<f64>() + (0..r).map(|i| beam.rs[i * r + i].re).sum::<f64>();
    let mut t: f64 = 0.0;
    for k in 0..p.directions {
        let a = &p.steering[k * r..(k + 1) * r];
        let bp = dot(a, &beam.w).norm_sqr() + quad(a, &beam.rs);
        if bp.is_nan() || bp <= 0.0 {
            return None;
        }
        t = t.max(p.beampattern_threshold_w / bp);
    }
    if let Some(g) = p.channel {
        let s = dot(g, &beam.w).norm_sqr();
        let i = quad(g, &beam.rs).max(0.0);
        let room = s - p.sinr_threshold * i;
        if room.is_nan() || room <= 0.0 {
            return None;
        }
        t = t.max(p.sinr_threshold * p.noise_w / room);
    }
    // A hair above the exact factor, so rounding never leaves a constraint
    // short.
    let t = t * (1.0 + 1e-12);
    (t.is_finite() && power.is_finite()).then_some((t, power))
}

/// `(Gamma sum(lambda) + gamma sigma^2 nu) / lambda_max(sum lambda a a^H + nu g g^H)`
/// for multipliers clipped at zero: a certified lower bound on P2.1.
pub fn dual_bound(p: &LinkProblem, duals: &[f64]) -> f64 {
    let l = p.antennas;
    let mut vs: Vec<&[C]> = (0..p.directions).map(|k| &p.steering[k * l..(k + 1) * l]).collect();
    let mut cs: Vec<f64> = vec![p.beampattern_threshold_w; p.directions];
    if let Some(g) = p.channel {
        vs.push(g);
        cs.push(p.sinr_threshold * p.noise_w);
    }
    let m = vs.len();
    let y: Vec<f64> = (0..m).map(|j| duals.get(j).copied().unwrap_or(0.0).max(0.0)).collect();
    let value: f64 = y.iter().zip(&cs).map(|(a, b)| a * b).sum();
    if !(value > 0.0 && value.is_finite()) {
        return 0.0;
    }
    // Nonzero eigenvalues of B Y B^H are those of Y^1/2 B^H B Y^1/2.
    let mut gm = vec![C::new(0.0, 0.0); m * m];
    for i in 0..m {
        for j in 0..m {
            let s: C = vs[i].iter().zip(vs[j]).map(|(a, b)| a.conj() * b).sum();
            gm[i * m + j] = s * (y[i] * y[j]).sqrt();
        }
    }
    let lmax = hermitian_eigenvalues(&gm, m).last().copied().unwrap_or(0.0);
    if !(lmax > 0.0 && lmax.is_finite()) {
        return 0.0;
    }
    // Guard the eigenvalue's own rounding: a bound, not an estimate.
    value / (lmax * (1.0 + 1e-12))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::isac::{span_basis, steering_matrix};

    /// One sensing direction: the minimum is Gamma / L. With the exact
    /// multiplier the bracket closes and the solver's `optimal` stands; with
    /// a zero multiplier the certified lower bound is 0, the bracket is wide
    /// open, and the outcome is `inaccurate` although the solver said
    /// `optimal`.
    #[test]
    fn a_loose_bracket_is_inaccurate_whatever_the_solver_said() {
        let l = 8;
        let steering = steering_matrix(l, &[0.0]);
        let p = LinkProblem {
            antennas: l,
            steering: &steering,
            directions: 1,
            channel: None,
            sinr_threshold: 1.0,
            noise_w: 1e-13,
            beampattern_threshold_w: 0.4,
            max_power_w: 1.0,
        };
        let (u, r) = span_basis(&[&steering[..]], l);
        let rc = vec![C::new(0.05, 0.0); r * r];
        let run = |duals: &[f64]| {
            let x = Relaxed { rc: &rc, rs: None, duals, status: Status::Optimal, iterations: 1, tolerance: 1e-6 };
            certify(&p, &u, r, x).0
        };
        let tight = run(&[1.0]);
        assert_eq!(tight.status, Status::Optimal, "{tight:?}");
        assert!((tight.p_min_w - 0.4 / l as f64).abs() < 1e-9, "{tight:?}");
        let loose = run(&[0.0]);
        assert_eq!(loose.status, Status::Inaccurate, "{loose:?}");
    }

    /// A relaxed solution whose split puts half the power along the link's
    /// channel into `Rs` (the channel is parallel to the sensing direction):
    /// the recovered beam from `Rc` alone leaves the link's SINR at a tenth
    /// of its target with nothing to scale (numerical trouble before). The
    /// split `(Rc + Rs, 0)` meets everything at the optimum, 0.05 W.
    #[test]
    fn power_along_the_channel_in_rs_is_certified_from_the_total() {
        let l = 8;
        let steering = steering_matrix(l, &[0.0]);
        let g: Vec<C> = steering.iter().map(|a| a * 1e-3).collect();
        let p = LinkProblem {
            antennas: l,
            steering: &steering,
            directions: 1,
            channel: Some(&g),
            sinr_threshold: 10.0,
            noise_w: 1e-13,
            beampattern_threshold_w: 0.4,
            max_power_w: 1.0,
        };
        let (u, r) = span_basis(&[&steering[..], &g[..]], l);
        assert_eq!(r, 1);
        let half = vec![C::new(0.025, 0.0)];
        let x = Relaxed {
            rc: &half,
            rs: Some(&half),
            duals: &[0.125, 0.0],
            status: Status::Optimal,
            iterations: 1,
            tolerance: 1e-6,
        };
        let (o, beam) = certify(&p, &u, r, x);
        assert_eq!(o.status, Status::Optimal, "{o:?}");
        assert!((o.p_min_w - 0.05).abs() < 1e-9, "{o:?}");
        let at_min = LinkProblem { max_power_w: o.p_min_w * (1.0 + 1e-9), ..p };
        assert!(crate::isac::check_beam(&at_min, &beam, 1e-9).ok);
    }
}
