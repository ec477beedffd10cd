//! Simulator throughput: slots per second for 3 UAVs and 30 devices, the
//! ISAC optimiser excluded (links off), and with the reduced lower layer on
//! both chain links.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dlrc::isac::reduced::Reduced;
use dlrc::model::Instance;
use dlrc::sim::{Action, Sim};
use dlrc::source::MemoryLoader;

fn instance_with(uavs: usize) -> Instance {
    let text = format!(
        "import \"std/paper/xie2026\"\nscenario bench extends xie2026.baseline {{ fleet {{ uavs {uavs} }} }}\n"
    );
    let out = dlrc::compile_source("bench.dlr", &text, &MemoryLoader::default(), &[]);
    Instance::from_ir(&out.instances[0])
}

fn instance() -> Instance {
    instance_with(3)
}

fn bench(c: &mut Criterion) {
    let inst = instance();
    let mut lower = Reduced::default();
    let mut group = c.benchmark_group("sim");
    group.throughput(Throughput::Elements(100));
    for links in [false, true] {
        let name = if links {
            "100 slots, 3 UAVs, 30 MDs, 2 ISAC links (reduced)"
        } else {
            "100 slots, 3 UAVs, 30 MDs, no ISAC"
        };
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut sim = Sim::new(&inst);
                sim.record = false;
                sim.evaluate_links = links;
                let mut actions = [Action::HOVER; 3];
                for t in 0..100 {
                    for (m, a) in actions.iter_mut().enumerate() {
                        *a = Action {
                            device: Some(((t + 7 * m) % 30) as u32),
                            heading_rad: -0.785 + 0.3 * m as f64 + 0.01 * t as f64,
                            speed_m_s: 20.0,
                        };
                    }
                    sim.step(&actions, &mut lower);
                }
                sim.energy_j[0]
            })
        });
    }
    group.finish();
    // The safety gate every move passes (area and the segment separation
    // of (g)), for five UAVs taking off together: the worst case, where
    // most moves are rejected and turned or held.
    let inst5 = instance_with(5);
    let sim = Sim::new(&inst5);
    let mut g = c.benchmark_group("safety");
    g.bench_function("separate, 5 UAVs leaving the start together", |b| {
        b.iter(|| {
            let mut a: Vec<Action> = (0..5).map(|m| sim.towards(m, inst5.goal_m)).collect();
            sim.separate(&mut a);
            a[4].speed_m_s
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
