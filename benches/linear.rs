//! Trim + linearize + modes of the AVCAAF truth model at 13 m/s, 100 m (target: < 10 ms).

use criterion::{criterion_group, criterion_main, Criterion};
use mavid::environment::Atmosphere;
use mavid::linear::decoupled::Axes;
use mavid::linear::trim::Condition;
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/flight_logs/avcaaf/avcaaf_truth.toml"
    );
    let (ac, _) = mavid::model::load(Path::new(path)).expect("truth model");
    let cond = Condition::level(13.0, 100.0);
    c.bench_function("trim + linearize + modes (AVCAAF, 13 m/s)", |b| {
        b.iter(|| {
            let r = mavid::linear::analyze(
                black_box(&ac),
                Atmosphere::Standard1976,
                black_box(&cond),
                Axes::Stability,
            )
            .expect("trims");
            black_box(r.full.modes.len())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
