//! Solves random link instances with the Clarabel forms (span and full
//! SDR) and the exact reduced form, and counts what certification
//! promises: every `p_min` is achieved by a design that passes
//! `check_beam`, no `p_min` falls below the reduced form's certified lower
//! bound, no `p_lower` rises above the reduced optimum, and feasibility
//! labels differ only where a form says `inaccurate`.
//!
//!     cargo run --release --example isac_agreement -- 480
//!     cargo run --release --example isac_agreement -- 60 128   # L = 128, span form only
#![allow(clippy::disallowed_macros)]

use dlrc::isac::full::{Form, FullSdr};
use dlrc::isac::reduced::Reduced;
use dlrc::isac::{LinkProblem, LowerLayer, Status, check_beam, steering_matrix};
use dlrc::model::channel::LinkChannel;
use dlrc::model::rng::Rng;
use num_complex::Complex64 as C;

#[derive(Default)]
struct Tally {
    worst_above: f64,
    below_bound: usize,
    lower_above: usize,
    beams_bad: usize,
    labels_differ: usize,
    labels_differ_unflagged: usize,
    inaccurate: usize,
    /// Solved by the reduced form, but not by this one.
    failed: usize,
    /// `p_min` more than 1e-4 above the optimum, and of those labelled optimal.
    loose: usize,
    loose_optimal: usize,
}

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(100);
    let mut rng = Rng::new(2026);
    let fixed_l: Option<usize> = std::env::args().nth(2).and_then(|s| s.parse().ok());
    let mut tallies = vec![("span", Tally::default())];
    // The full form takes L <= 32 (`limits::MAX_FULL_SDR_ANTENNAS`).
    if fixed_l.is_none_or(|l| l <= 32) {
        tallies.push(("full", Tally::default()));
    }
    let mut reduced_bad = 0;
    for _ in 0..n {
        let l = 4 + (rng.uniform() * 13.0) as usize;
        let l = fixed_l.unwrap_or(l);
        let k = [1usize, 3, 5][(rng.uniform() * 3.0) as usize % 3];
        let spread = if fixed_l.is_some() { 80.0 } else { 60.0 };
        let angles: Vec<f64> = (0..k).map(|_| rng.range(-spread, spread).to_radians()).collect();
        let amp = libm::pow(10.0, rng.range(-30.0, 10.0) / 20.0) * 1e-6;
        let mut g: Vec<C> = (0..l).map(|_| (C::new(2.0, 0.0) + rng.complex_normal()) * amp).collect();
        if fixed_l.is_some() {
            // Large arrays: the paper's Rician link (eq. 8) at 0.5..4 km.
            let ch = LinkChannel {
                antennas: l,
                rician_k: rng.range(1.0, 20.0),
                beta: 1e-6,
                seed: (rng.uniform() * 1e9) as u64,
            };
            ch.effective_channel(0, 0, rng.range(500.0, 4000.0), &mut g);
        }
        let steer = steering_matrix(l, &angles);
        let mut p = LinkProblem {
            antennas: l,
            steering: &steer,
            directions: k,
            channel: Some(&g),
            sinr_threshold: libm::pow(10.0, rng.range(0.0, 14.0) / 10.0),
            noise_w: libm::pow(10.0, -12.4),
            beampattern_threshold_w: libm::pow(10.0, rng.range(-8.0, -2.0) / 10.0),
            max_power_w: 1.0,
        };
        let mut red = Reduced::default();
        let base = red.solve(&p);
        // Caps on both sides of the optimum, some within 1e-6 of it.
        let offsets = [-0.2, -1e-6, 1e-6, 0.2];
        p.max_power_w = base.p_min_w * (1.0 + offsets[(rng.uniform() * 4.0) as usize % 4]);
        let or = red.solve(&p);
        if or.feasible && !check_beam(&p, &red.beam(&p), 1e-7).ok {
            reduced_bad += 1;
        }
        for (name, t) in tallies.iter_mut() {
            let mut f = FullSdr::new(Form::MinPower, 1e-7, 200);
            f.span = *name == "span";
            let o = f.solve(&p);
            if o.status == Status::Inaccurate {
                t.inaccurate += 1;
            }
            if !matches!(o.status, Status::Optimal | Status::Inaccurate) {
                if matches!(base.status, Status::Optimal) {
                    t.failed += 1;
                }
                continue;
            }
            let above = (o.p_min_w - or.p_min_w) / or.p_min_w;
            t.worst_above = t.worst_above.max(above);
            if above > 1e-4 {
                t.loose += 1;
                if o.status == Status::Optimal {
                    t.loose_optimal += 1;
                }
            }
            if o.p_min_w < or.p_lower_w * (1.0 - 1e-12) {
                t.below_bound += 1;
            }
            if o.p_lower_w > or.p_min_w * (1.0 + 1e-12) {
                t.lower_above += 1;
            }
            let at_min = LinkProblem { max_power_w: o.p_min_w * (1.0 + 1e-9), ..p };
            if !check_beam(&at_min, &f.beam(&p), 1e-9).ok {
                t.beams_bad += 1;
            }
            if o.feasible != or.feasible {
                t.labels_differ += 1;
                if o.status != Status::Inaccurate {
                    t.labels_differ_unflagged += 1;
                }
            }
        }
    }
    let ls = fixed_l.map_or("L = 4..16".to_string(), |l| format!("L = {l}"));
    println!("{n} instances ({ls}, K = 1, 3, 5; p_max at -20 %, -1e-6, +1e-6 or +20 % of p_min)");
    println!("reduced: recovered beams failing a constraint: {reduced_bad}");
    for (name, t) in &tallies {
        println!(
            "{name}: p_min at most {:.2e} above the optimum; below a certified bound: {}; p_lower above the optimum: {}; \
             designs failing check_beam at p_min: {}; labels differing from reduced: {} ({} not flagged inaccurate); inaccurate: {}; \
             unsolved where reduced solved: {}; more than 1e-4 above: {} ({} labelled optimal)",
            t.worst_above,
            t.below_bound,
            t.lower_above,
            t.beams_bad,
            t.labels_differ,
            t.labels_differ_unflagged,
            t.inaccurate,
            t.failed,
            t.loose,
            t.loose_optimal
        );
    }
}
