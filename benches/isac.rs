//! Time per lower-layer solve: the full SDR on Clarabel against the exact
//! reduced form, on a fixed set of paper-like link instances (L = 12,
//! three sensing directions, links from 20 m to 600 m, 8 dB).

use criterion::{Criterion, criterion_group, criterion_main};
use dlrc::isac::full::{Form, FullSdr};
use dlrc::isac::reduced::Reduced;
use dlrc::isac::{LinkProblem, LowerLayer, check_beam, steering_matrix};
use dlrc::model::channel::LinkChannel;
use num_complex::Complex64 as C;

fn instances(l: usize, far: bool) -> (Vec<C>, Vec<Vec<C>>) {
    let steer = steering_matrix(l, &[-10f64.to_radians(), 0.0, 10f64.to_radians()]);
    let ch = LinkChannel { antennas: l, rician_k: 10.0, beta: 1e-6, seed: 42 };
    let gs = (0..16)
        .map(|k| {
            let mut g = vec![C::new(0.0, 0.0); l];
            let d = if far { 1500.0 + 200.0 * k as f64 } else { 20.0 + 40.0 * k as f64 };
            ch.effective_channel(0, k, d, &mut g);
            g
        })
        .collect();
    (steer, gs)
}

fn problem<'a>(l: usize, steer: &'a [C], g: &'a [C]) -> LinkProblem<'a> {
    LinkProblem {
        antennas: l,
        steering: steer,
        directions: 3,
        channel: Some(g),
        sinr_threshold: libm::pow(10.0, 0.8),
        noise_w: libm::pow(10.0, -12.4),
        beampattern_threshold_w: libm::pow(10.0, -0.4),
        max_power_w: 0.1,
    }
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("isac");
    {
        // Long links: the SINR row is active, so the shortcut cannot answer.
        let l = 12;
        let (steer, gs) = instances(l, true);
        let mut red = Reduced::default();
        let mut k = 0;
        group.bench_function("reduced L=12, SINR active (direct solve)", |b| {
            b.iter(|| {
                k = (k + 1) % gs.len();
                red.solve(&problem(l, &steer, &gs[k]))
            })
        });
    }
    for l in [4usize, 12] {
        let (steer, gs) = instances(l, false);
        let mut red = Reduced::default();
        let mut k = 0;
        group.bench_function(format!("reduced L={l}"), |b| {
            b.iter(|| {
                k = (k + 1) % gs.len();
                red.solve(&problem(l, &steer, &gs[k]))
            })
        });
        let mut full = FullSdr::new(Form::MinPower, 1e-6, 200);
        let mut k = 0;
        group.sample_size(10);
        group.bench_function(format!("full SDR (Clarabel) L={l}"), |b| {
            b.iter(|| {
                k = (k + 1) % gs.len();
                full.solve(&problem(l, &steer, &gs[k]))
            })
        });
        let mut span = FullSdr::new(Form::MinPower, 1e-6, 200);
        span.span = true;
        let mut k = 0;
        group.bench_function(format!("span SDR (Clarabel, r x r) L={l}"), |b| {
            b.iter(|| {
                k = (k + 1) % gs.len();
                span.solve(&problem(l, &steer, &gs[k]))
            })
        });
        group.sample_size(100);
    }
    {
        // L = 128: the solve and the independent check of its beam (the
        // check works in the r x r span, not on the 128 x 128 matrix).
        let l = 128;
        let (steer, gs) = instances(l, true);
        let mut red = Reduced::default();
        let mut k = 0;
        group.bench_function("reduced L=128, SINR active", |b| {
            b.iter(|| {
                k = (k + 1) % gs.len();
                red.solve(&problem(l, &steer, &gs[k]))
            })
        });
        let p = problem(l, &steer, &gs[3]);
        red.solve(&p);
        let beam = red.beam(&p);
        group.bench_function("check_beam L=128", |b| b.iter(|| check_beam(&p, &beam, 1e-6)));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
