//! Solves random link instances with the full SDR (Clarabel) and the exact
//! reduced form and prints the largest disagreement in p_min.
//!
//!     cargo run --release --example isac_agreement -- 200
#![allow(clippy::disallowed_macros)]

use dlrc::isac::full::{Form, FullSdr};
use dlrc::isac::reduced::Reduced;
use dlrc::isac::{LinkProblem, LowerLayer, Status, check_beam, steering_matrix};
use dlrc::model::rng::Rng;
use num_complex::Complex64 as C;

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(100);
    let mut rng = Rng::new(2026);
    let (mut worst, mut worst_case) = (0.0f64, String::new());
    let (mut feas_disagree, mut beams_bad, mut inaccurate) = (0, 0, 0);
    for case in 0..n {
        let l = 4 + (rng.uniform() * 13.0) as usize;
        let k = [1usize, 3, 5][(rng.uniform() * 3.0) as usize % 3];
        let angles: Vec<f64> = (0..k).map(|_| rng.range(-60.0, 60.0).to_radians()).collect();
        let amp = 10f64.powf(rng.range(-30.0, 10.0) / 20.0) * 1e-6;
        let g: Vec<C> = (0..l).map(|_| (C::new(2.0, 0.0) + rng.complex_normal()) * amp).collect();
        let steer = steering_matrix(l, &angles);
        let mut p = LinkProblem {
            antennas: l,
            steering: &steer,
            directions: k,
            channel: Some(&g),
            sinr_threshold: 10f64.powf(rng.range(0.0, 14.0) / 10.0),
            noise_w: 10f64.powf(-12.4),
            beampattern_threshold_w: 10f64.powf(rng.range(-8.0, -2.0) / 10.0),
            max_power_w: 1.0,
        };
        let mut red = Reduced::default();
        let base = red.solve(&p);
        p.max_power_w = base.p_min_w * rng.range(0.8, 1.2);
        let or = red.solve(&p);
        let mut full = FullSdr::new(Form::MinPower, 1e-7, 200);
        let of = full.solve(&p);
        if of.status == Status::Inaccurate {
            inaccurate += 1;
        }
        let rel = (of.p_min_w - or.p_min_w).abs() / or.p_min_w;
        if rel > worst {
            worst = rel;
            worst_case = format!("case {case}: L={l} K={k}, full {:.12e} reduced {:.12e}", of.p_min_w, or.p_min_w);
        }
        if of.feasible != or.feasible {
            feas_disagree += 1;
        }
        if or.feasible && !check_beam(&p, &red.beam(&p), 1e-7).ok {
            beams_bad += 1;
        }
    }
    println!("{n} instances (L = 4..16, K = 1, 3, 5, p_max within 20% of p_min)");
    println!("largest relative disagreement in p_min: {worst:.3e} ({worst_case})");
    println!("feasibility labels that differ (within solver tolerance of the boundary): {feas_disagree}");
    println!("full SDR 'almost solved' (reported as inaccurate): {inaccurate}");
    println!("recovered reduced beams failing a constraint: {beams_bad}");
}
