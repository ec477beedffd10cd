//! Every lower-layer form reports certified numbers: `p_min` is achieved by
//! a design that passes `check_beam`, `p_lower` is a proven lower bound,
//! and a cap between the two is `inaccurate`, never a wrong label. The
//! reduced form is the reference.
#![allow(clippy::disallowed_methods)]
// The Clarabel forms are compared here: built with the `sdp` feature only.
#![cfg(feature = "sdp")]

use dlrc::isac::full::{Form, FullSdr};
use dlrc::isac::reduced::Reduced;
use dlrc::isac::{LinkProblem, LowerLayer, Status, check_beam, steering_matrix};
use dlrc::model::channel::LinkChannel;
use dlrc::model::rng::Rng;
use num_complex::Complex64 as C;
use proptest::prelude::*;

fn forms() -> Vec<(&'static str, Box<dyn LowerLayer>)> {
    let mut span = FullSdr::new(Form::MinPower, 1e-6, 200);
    span.span = true;
    vec![
        ("reduced", Box::new(Reduced::default())),
        ("span", Box::new(span)),
        ("full", Box::new(FullSdr::new(Form::MinPower, 1e-6, 200))),
    ]
}

fn problem<'a>(l: usize, steer: &'a [C], k: usize, g: Option<&'a [C]>, p_max: f64) -> LinkProblem<'a> {
    LinkProblem {
        antennas: l,
        steering: steer,
        directions: k,
        channel: g,
        sinr_threshold: libm::pow(10.0, 0.8),
        noise_w: libm::pow(10.0, -12.4),
        beampattern_threshold_w: libm::pow(10.0, -0.4),
        max_power_w: p_max,
    }
}

/// The LoS part of the effective channel at `d` metres (eq. 8 with
/// `K -> infinity`): `g_j = sqrt(beta) sqrt(L) / d`, beta = -60 dB.
fn los(l: usize, d: f64) -> Vec<C> {
    vec![C::new(1e-3 * (l as f64).sqrt() / d, 0.0); l]
}

/// The checks every solved outcome must pass.
fn certified(name: &str, lower: &mut dyn LowerLayer, p: &LinkProblem, reference: (f64, f64)) {
    let o = lower.solve(p);
    assert!(
        matches!(o.status, Status::Optimal | Status::Inaccurate | Status::Infeasible),
        "{name}: status {:?}",
        o.status
    );
    if o.status == Status::Infeasible {
        return;
    }
    assert!(o.p_lower_w <= o.p_min_w, "{name}: lower {} above p_min {}", o.p_lower_w, o.p_min_w);
    let (ref_min, ref_lower) = reference;
    assert!(o.p_lower_w <= ref_min * (1.0 + 1e-9), "{name}: lower {} above the optimum {ref_min}", o.p_lower_w);
    assert!(o.p_min_w >= ref_lower * (1.0 - 1e-9), "{name}: p_min {} below a certified bound {ref_lower}", o.p_min_w);
    // The design achieving p_min meets every constraint of the unrelaxed P2.
    let big = LinkProblem { max_power_w: o.p_min_w * (1.0 + 1e-9), ..*p };
    let b = lower.beam(p);
    let c = check_beam(&big, &b, 1e-9);
    assert!(c.ok, "{name}: the design of p_min fails: {c:?}");
    // The label follows from the certified bracket.
    if o.feasible {
        assert!(ref_lower <= p.max_power_w * (1.0 + 1e-9), "{name}: feasible above a certified bound");
    } else if o.status == Status::Optimal {
        assert!(ref_min >= p.max_power_w * (1.0 - 1e-6), "{name}: infeasible below a feasible design");
    }
}

#[test]
fn span_beams_pass_on_plain_line_of_sight() {
    // Was beam_ok = false on 50 of 50 copies.
    let l = 12;
    let steer = steering_matrix(l, &[-10f64.to_radians(), 0.0, 10f64.to_radians()]);
    for k in 0..50 {
        let g = los(l, 200.0 + 25.0 * k as f64);
        let p = problem(l, &steer, 3, Some(&g), 0.1);
        let mut span = FullSdr::new(Form::MinPower, 1e-6, 200);
        span.span = true;
        let o = span.solve(&p);
        if o.feasible {
            assert!(check_beam(&p, &span.beam(&p), 1e-6).ok, "copy {k}: {o:?}");
        }
    }
}

#[test]
fn dependent_directions_are_exact_in_the_reduced_form() {
    // L = 1; L = 2 with five angles; L = 12 with one angle four times.
    let cases: Vec<(usize, Vec<f64>)> =
        vec![(1, vec![0.0]), (1, vec![-0.3, 0.3]), (2, vec![-0.7, -0.35, 0.0, 0.35, 0.7]), (12, vec![0.0; 4])];
    for (l, angles) in cases {
        let steer = steering_matrix(l, &angles);
        let g = los(l, 600.0);
        for ch in [None, Some(g.as_slice())] {
            let p = problem(l, &steer, angles.len(), ch, 10.0);
            let mut red = Reduced::default();
            let r = red.solve(&p);
            // A degenerate optimum (R proportional to I with five active
            // directions in two dimensions) may stop at a gap of 1e-7:
            // certified, and labelled inaccurate rather than optimal.
            assert!(matches!(r.status, Status::Optimal | Status::Inaccurate), "L = {l}, {angles:?}: {r:?}");
            assert!(r.p_min_w - r.p_lower_w <= 1e-6 * r.p_min_w, "L = {l}: {r:?}");
            for (name, mut f) in forms() {
                certified(name, f.as_mut(), &p, (r.p_min_w, r.p_lower_w));
            }
        }
    }
}

#[test]
fn a_requirement_beyond_floating_point_is_infeasible_in_every_form() {
    // sigma^2 = 1e300 was "feasible at 0 W" in span and full.
    let l = 12;
    let steer = steering_matrix(l, &[0.0]);
    let g = los(l, 500.0);
    let p = LinkProblem { noise_w: 1e300, ..problem(l, &steer, 1, Some(&g), 0.1) };
    for (name, mut f) in forms() {
        let o = f.solve(&p);
        assert!(!o.feasible, "{name}: {o:?}");
    }
}

#[test]
fn large_arrays_with_off_axis_directions_are_certified() {
    // L = 128 with off-axis directions: beams missed the SINR target by up
    // to 49 % in the span form.
    let l = 128;
    let steer = steering_matrix(l, &[-50f64.to_radians(), 20f64.to_radians(), 65f64.to_radians()]);
    let ch = LinkChannel { antennas: l, rician_k: 10.0, beta: 1e-6, seed: 9 };
    let mut g = vec![C::new(0.0, 0.0); l];
    for slot in 0..4 {
        ch.effective_channel(0, slot, 3000.0 + 500.0 * slot as f64, &mut g);
        let p = problem(l, &steer, 3, Some(&g), 1.0);
        let mut red = Reduced::default();
        let r = red.solve(&p);
        assert!(matches!(r.status, Status::Optimal | Status::Inaccurate), "{r:?}");
        let mut span = FullSdr::new(Form::MinPower, 1e-6, 200);
        span.span = true;
        certified("span", &mut span, &p, (r.p_min_w, r.p_lower_w));
        certified("reduced", &mut red, &p, (r.p_min_w, r.p_lower_w));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, failure_persistence: None, .. ProptestConfig::default() })]

    /// Random links, caps within 1e-6 of the optimum: every form brackets
    /// the reference optimum and never mislabels.
    #[test]
    fn every_form_is_certified(seed in 0u64..1_000_000, l in 2usize..20, k in 1usize..5,
                               link_db in -10.0f64..30.0, cap in prop::sample::select(vec![-1e-6, 0.0, 1e-6, 0.3]),
                               dup in any::<bool>()) {
        let mut r = Rng::new(seed);
        let mut angles: Vec<f64> = (0..k).map(|_| r.range(-60.0, 60.0).to_radians()).collect();
        if dup { angles.push(angles[0]); }
        let steer = steering_matrix(l, &angles);
        let amp = libm::pow(10.0, link_db / 20.0) * 1e-6;
        let g: Vec<C> = (0..l).map(|_| (C::new(2.0, 0.0) + r.complex_normal()) * amp).collect();
        let base = problem(l, &steer, angles.len(), Some(&g), 1.0);
        let mut red = Reduced::default();
        let o = red.solve(&base);
        prop_assume!(o.status == Status::Optimal);
        let p = LinkProblem { max_power_w: o.p_min_w * (1.0 + cap), ..base };
        for (name, mut f) in forms() {
            certified(name, f.as_mut(), &p, (o.p_min_w, o.p_lower_w));
        }
    }
}
