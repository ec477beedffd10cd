//! Compile time of a paper scenario, parse to IR (all five instances).

use criterion::{Criterion, criterion_group, criterion_main};
use dlrc::source::MemoryLoader;

fn bench(c: &mut Criterion) {
    let text = include_str!("../scenarios/paper/table3.dlr");
    let loader = MemoryLoader::default();
    c.bench_function("compile table3.dlr (parse to 5 IR instances)", |b| {
        b.iter(|| {
            let out = dlrc::compile_source("scenarios/paper/table3.dlr", text, &loader, &[]);
            assert_eq!(out.instances.len(), 5);
            out
        })
    });
    c.bench_function("parse table3.dlr", |b| {
        b.iter(|| dlrc::syntax::parse(dlrc::source::FileId(0), std::hint::black_box(text)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
