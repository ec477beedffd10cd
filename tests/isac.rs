//! The lower layer: full SDR (Clarabel) and the exact reduced form agree,
//! feasibility is `p_min <= p_max`, and recovered rank-one beams meet the
//! unrelaxed P2; plus hand-checkable cases and the `dlrc isac` command.
#![allow(clippy::disallowed_methods)]
// The Clarabel forms are compared here: built with the `sdp` feature only.
#![cfg(feature = "sdp")]

mod common;

use dlrc::isac::full::{Form, FullSdr};
use dlrc::isac::reduced::Reduced;
use dlrc::isac::{LinkProblem, LowerLayer, Status, check_beam, steering_matrix};
use dlrc::model::rng::Rng;
use num_complex::Complex64 as C;
use proptest::prelude::*;

/// A random instance: `L` antennas, `K` directions, a Rician-like channel
/// whose strength sets how active the SINR constraint is.
struct Case {
    l: usize,
    steer: Vec<C>,
    k: usize,
    g: Vec<C>,
    gamma: f64,
    sigma2: f64,
    big_gamma: f64,
}

fn case(seed: u64, l: usize, k: usize, link_db: f64) -> Case {
    let mut r = Rng::new(seed);
    let angles: Vec<f64> = (0..k).map(|_| r.range(-60.0, 60.0).to_radians()).collect();
    let amp = libm::pow(10.0, link_db / 20.0) * 1e-6;
    let g: Vec<C> = (0..l).map(|_| (C::new(1.0, 0.0) * 2.0 + r.complex_normal()) * amp).collect();
    Case {
        l,
        steer: steering_matrix(l, &angles),
        k,
        g,
        gamma: libm::pow(10.0, r.range(0.0, 14.0) / 10.0),
        sigma2: libm::pow(10.0, -12.4),
        big_gamma: libm::pow(10.0, r.range(-8.0, -2.0) / 10.0),
    }
}

impl Case {
    fn problem(&self, p_max: f64) -> LinkProblem<'_> {
        LinkProblem {
            antennas: self.l,
            steering: &self.steer,
            directions: self.k,
            channel: Some(&self.g),
            sinr_threshold: self.gamma,
            noise_w: self.sigma2,
            beampattern_threshold_w: self.big_gamma,
            max_power_w: p_max,
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, .. ProptestConfig::default() })]

    /// Full and reduced agree on p_min to 1e-6; both feasibility forms agree
    /// with p_min <= p_max away from the boundary; recovered beams satisfy
    /// the unrelaxed constraints whenever feasible.
    #[test]
    fn full_and_reduced_agree(seed in any::<u64>(), l in 4usize..=16, k in prop::sample::select(vec![1usize, 3, 5]),
                              link_db in -30.0f64..10.0, cap in prop::sample::select(vec![0.5f64, 0.9, 0.999, 1.001, 1.1, 2.0])) {
        let c = case(seed, l, k, link_db);
        let mut red = Reduced::default();
        let probe = red.solve(&c.problem(1.0));
        prop_assert!(matches!(probe.status, Status::Optimal | Status::Inaccurate), "{:?}", probe.status);
        // Place p_max around the minimum: feasible and infeasible, near the boundary.
        let p_max = probe.p_min_w * cap;
        let p = c.problem(p_max);
        let or = red.solve(&p);
        let mut full = FullSdr::new(Form::MinPower, 1e-7, 200);
        let of = full.solve(&p);
        prop_assert!(matches!(of.status, Status::Optimal | Status::Inaccurate), "full: {:?}", of.status);
        // The Clarabel forms are certified: p_min is the power of a feasible
        // design (so never below the reduced form's lower bound), within
        // Clarabel's accuracy of the optimum.
        let rel = (of.p_min_w - or.p_min_w) / or.p_min_w;
        prop_assert!(of.p_min_w >= or.p_lower_w * (1.0 - 1e-12), "full p_min {} below {}", of.p_min_w, or.p_lower_w);
        prop_assert!(rel <= 1e-5, "p_min full {} reduced {} (rel {rel:e})", of.p_min_w, or.p_min_w);
        prop_assert!(of.p_lower_w <= or.p_min_w * (1.0 + 1e-9), "full p_lower {} above {}", of.p_lower_w, or.p_min_w);
        // The span SDR (r x r on Clarabel) agrees too.
        let mut span = FullSdr::new(Form::MinPower, 1e-7, 200);
        span.span = true;
        let os = span.solve(&p);
        let rel = (os.p_min_w - or.p_min_w) / or.p_min_w;
        prop_assert!(os.p_min_w >= or.p_lower_w * (1.0 - 1e-12), "span p_min {} below {}", os.p_min_w, or.p_lower_w);
        prop_assert!(rel <= 1e-5, "p_min span {} reduced {} (rel {rel:e})", os.p_min_w, or.p_min_w);
        prop_assert!(os.p_lower_w <= or.p_min_w * (1.0 + 1e-9), "span p_lower {} above {}", os.p_lower_w, or.p_min_w);
        if os.feasible && cap > 1.05 {
            prop_assert!(check_beam(&p, &span.beam(&p), 1e-5).ok);
        }
        // certified bounds
        prop_assert!(or.p_lower_w <= or.p_min_w * (1.0 + 1e-12));
        prop_assert!(or.p_min_w - or.p_lower_w <= 1e-7 * or.p_min_w);
        // feasibility = p_min <= p_max
        prop_assert_eq!(or.feasible, cap >= 1.0);
        if (cap - 1.0).abs() > 0.05 {
            prop_assert_eq!(of.feasible, cap >= 1.0);
            let mut feas = FullSdr::new(Form::Feasibility, 1e-7, 200);
            let ofe = feas.solve(&p);
            prop_assert_eq!(ofe.feasible, cap >= 1.0, "feasibility form: {:?}", ofe.status);
        }
        // exact beams for the unrelaxed P2
        if or.feasible {
            let chk = check_beam(&p, &red.beam(&p), 1e-7);
            prop_assert!(chk.ok, "reduced beam: {:?}", chk);
        }
        if of.feasible && cap > 1.05 {
            let chk = check_beam(&p, &full.beam(&p), 1e-5);
            prop_assert!(chk.ok, "full beam: {:?}", chk);
        }
    }
}

fn base<'a>(a: &'a [C], k: usize, g: Option<&'a [C]>, l: usize) -> LinkProblem<'a> {
    LinkProblem {
        antennas: l,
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
fn sensing_only_one_direction_is_gamma_over_l_in_both_solvers() {
    for l in [4, 12] {
        let a = steering_matrix(l, &[0.3]);
        let p = base(&a, 1, None, l);
        let want = libm::pow(10.0, -0.4) / l as f64;
        let r = Reduced::default().solve(&p);
        let f = FullSdr::default().solve(&p);
        assert!((r.p_min_w - want).abs() < 1e-9 * want);
        assert!((f.p_min_w - want).abs() < 1e-6 * want, "{} vs {want}", f.p_min_w);
    }
}

#[test]
fn link_only_is_gamma_sigma2_over_norm_g() {
    let g: Vec<C> = (0..8).map(|i| C::new(1e-5, 1e-6 * i as f64)).collect();
    let p = base(&[], 0, Some(&g), 8);
    let n2: f64 = g.iter().map(|x| x.norm_sqr()).sum();
    let want = p.sinr_threshold * p.noise_w / n2;
    let r = Reduced::default().solve(&p);
    let f = FullSdr::default().solve(&p);
    assert!((r.p_min_w - want).abs() < 1e-9 * want);
    assert!((f.p_min_w - want).abs() < 1e-6 * want);
}

#[test]
fn direction_along_the_los_channel_costs_the_larger_of_the_two() {
    // a(0) = 1 and g parallel to 1: one direction serves both constraints.
    let l = 12;
    let a = steering_matrix(l, &[0.0]);
    for amp in [1e-6, 3e-5] {
        let g: Vec<C> = vec![C::new(amp, 0.0); l];
        let p = base(&a, 1, Some(&g), l);
        let n2 = amp * amp * l as f64;
        let want = (p.beampattern_threshold_w / l as f64).max(p.sinr_threshold * p.noise_w / n2);
        let r = Reduced::default().solve(&p);
        let f = FullSdr::default().solve(&p);
        assert!((r.p_min_w - want).abs() < 1e-8 * want, "{} vs {want}", r.p_min_w);
        assert!((f.p_min_w - want).abs() < 1e-6 * want, "{} vs {want}", f.p_min_w);
    }
}

#[test]
fn the_paper_sensing_load_leaves_8_mw() {
    let a = steering_matrix(12, &[-10f64.to_radians(), 0.0, 10f64.to_radians()]);
    let p = base(&a, 3, None, 12);
    let r = Reduced::default().solve(&p);
    assert!((r.p_min_w - 0.092).abs() < 0.001, "{}", r.p_min_w);
    assert!(r.feasible && r.margin > 0.07 && r.margin < 0.09);
}

#[test]
fn isac_command_solves_and_reports_bad_input() {
    use std::process::Command;
    let dir = std::env::temp_dir().join(format!("dlrc-isac-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let l = 4;
    let h_re: Vec<Vec<f64>> = (0..l).map(|i| (0..l).map(|j| 1e-5 * (1.0 + 0.1 * (i + j) as f64)).collect()).collect();
    let h_im: Vec<Vec<f64>> = (0..l).map(|i| (0..l).map(|j| 1e-6 * (i as f64 - j as f64)).collect()).collect();
    let f = vec![0.5; l];
    let inst = serde_json::json!([{
        "id": "a", "L": l, "angles_deg": [-10.0, 0.0, 10.0], "p_max_w": 1.0, "sigma2_w": 3.98e-13,
        "gamma_th_lin": 6.31, "Gamma_w": 0.398, "H": {"re": h_re, "im": h_im}, "f": {"re": f, "im": vec![0.0; 4]},
        "note": "extra fields are ignored"
    }]);
    let input = dir.join("in.json");
    std::fs::write(&input, inst.to_string()).unwrap();
    let run = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_dlrc")).args(args).output().unwrap();
    for method in ["reduced", "span", "full"] {
        let out = dir.join(format!("{method}.json"));
        let o = run(&["isac", input.to_str().unwrap(), "--method", method, "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        let r = &v[0];
        assert_eq!(r["id"], "a");
        assert_eq!(r["feasible"], true);
        assert_eq!(r["beam_ok"], true, "{r}");
        for k in ["status", "p_min_w", "margin", "rank1_ratio", "solve_us"] {
            assert!(r.get(k).is_some(), "{k} missing");
        }
    }
    // Malformed: wrong dimension, non-finite, missing field.
    let bad = serde_json::json!([
        {"id": 1, "L": 4, "angles_deg": [0.0], "p_max_w": 1.0, "sigma2_w": 1e-13, "gamma_th_lin": 1.0, "Gamma_w": 0.1,
         "H": {"re": [[1.0, 0.0], [0.0, 1.0]], "im": [[0.0, 0.0], [0.0, 0.0]]}, "f": {"re": [1.0, 1.0, 1.0, 1.0], "im": [0.0, 0.0, 0.0, 0.0]}},
        {"id": 2, "L": 4, "angles_deg": [0.0], "p_max_w": 1.0, "sigma2_w": 1e-13, "gamma_th_lin": 1.0}
    ]);
    std::fs::write(&input, bad.to_string()).unwrap();
    let o = run(&["isac", input.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("instance 0: `H.re` must have 4 rows"), "{err}");
    assert!(err.contains("instance 1: missing field `Gamma_w`"), "{err}");
    std::fs::write(&input, "[{\"L\": 4, \"angles_deg\": [1e999]}]").unwrap();
    let o = run(&["isac", input.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Inputs the forms cannot handle are refused at parse: a gain to noise
/// beyond 1e15 (at |f| = 1e20 span and full said `optimal` at +9.9 %), and
/// entries beyond 1e15 (at f = 1e300 they said feasible at 0 W).
#[test]
fn extreme_channels_are_refused_at_parse() {
    let l = 4;
    let inst = |f: f64| {
        serde_json::json!([{
            "L": l, "angles_deg": [0.0], "p_max_w": 1.0, "sigma2_w": 3.98e-13, "gamma_th_lin": 6.31, "Gamma_w": 0.398,
            "H": {"re": vec![vec![1e-5; l]; l], "im": vec![vec![0.0; l]; l]},
            "f": {"re": vec![f; l], "im": vec![0.0; l]}
        }])
        .to_string()
    };
    let ok = dlrc::isac::batch::parse(&inst(0.5)).unwrap();
    assert!(ok[0].is_ok(), "{:?}", ok[0].as_ref().err());
    for (f, why) in [(1e12, "gain to noise"), (1e20, "beyond 1e15"), (1e300, "beyond 1e15")] {
        let r = dlrc::isac::batch::parse(&inst(f)).unwrap();
        let e = r[0].as_ref().err().unwrap_or_else(|| panic!("f = {f:e} accepted"));
        assert!(e.contains(why), "{e}");
    }
}
