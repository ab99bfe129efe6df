//! Speed of equation-error identification (issue 5): smoothing and differentiation, regressors,
//! the six least-squares fits with coloured-residual sigmas, on a 1,000,000-sample log (the
//! JSBSim clean flight tiled 111 times). Ingest is timed separately.

use criterion::{criterion_group, criterion_main, Criterion};
use mavid::atmosphere::Atmosphere;
use mavid::ident::data::{prepare, InputModel, Smoother};
use mavid::ident::equation_error::identify;
use mavid::ingest::{FlightLog, Table};
use std::hint::black_box;
use std::path::Path;

fn shared(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared")
        .join(rel)
}

fn tiled(n_target: usize) -> FlightLog {
    let log = FlightLog::read(&shared("flight_tests/clean.csv")).unwrap();
    let names: Vec<String> = log.table.names().to_vec();
    let n = log.len();
    let span = log.t()[n - 1] - log.t()[0] + 0.01;
    let reps = n_target.div_ceil(n);
    let cols: Vec<Vec<f64>> = names
        .iter()
        .map(|c| {
            let v = log.table.get(c).unwrap();
            let mut out = Vec::with_capacity(n_target);
            'outer: for r in 0..reps {
                for &x in v {
                    if out.len() == n_target {
                        break 'outer;
                    }
                    out.push(if c == "t" { x + r as f64 * span } else { x });
                }
            }
            out
        })
        .collect();
    FlightLog::from_table(Table::from_columns(Path::new("tiled.csv"), names, cols).unwrap())
        .unwrap()
}

fn bench(c: &mut Criterion) {
    let (truth, _) = mavid::model::load(&shared("flight_tests/avcaaf_truth.toml")).unwrap();
    let mut g = c.benchmark_group("identify");
    g.sample_size(10);
    g.bench_function("ingest_clean_csv_9001_rows", |b| {
        b.iter(|| {
            FlightLog::read(&shared("flight_tests/clean.csv"))
                .unwrap()
                .len()
        })
    });
    let big = tiled(1_000_000);
    let input = InputModel::default();
    g.bench_function("equation_error_1M_samples", |b| {
        b.iter(|| {
            let d = prepare(
                &truth,
                black_box(&big),
                Smoother::Fourier,
                input,
                Atmosphere::Standard1976,
            )
            .unwrap();
            identify(&truth, &[d], &[]).len()
        })
    });
    let d = prepare(
        &truth,
        &big,
        Smoother::Fourier,
        input,
        Atmosphere::Standard1976,
    )
    .unwrap();
    g.bench_function("six_fits_only_1M_samples", |b| {
        b.iter(|| identify(&truth, black_box(std::slice::from_ref(&d)), &[]).len())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
