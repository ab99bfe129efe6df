//! Speed of the nonlinear plant: one RK4 step and a 60 s flight at 1 kHz of the AVCAAF model.
//! Target: at least 2,000,000 RK4 steps per second on one core.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use mavid::controls::ControlSchedule;
use mavid::dynamics::{rk4_step, simulate, Air, InitialCondition, Plant, SimConfig, Surfaces};
use mavid::environment::Atmosphere;
use mavid::ingest::Table;
use nalgebra::Vector3;
use std::hint::black_box;
use std::path::Path;

fn aircraft() -> mavid::model::Aircraft {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/avcaaf/aircraft.toml");
    mavid::model::load(&p).unwrap().0
}

fn trim_init() -> InitialCondition {
    InitialCondition {
        alpha: 9.2411f64.to_radians(),
        theta: 9.2411f64.to_radians(),
        ..InitialCondition::default()
    }
}

fn bench(c: &mut Criterion) {
    let a = aircraft();
    let plant = Plant::new(&a, Atmosphere::Standard1976);
    let x0 = trim_init().state(Vector3::zeros()).to_vec();
    let s = Surfaces::from_sym(-0.041453, 0.01, 0.02, 0.28301);
    let air = Air::default();

    let mut g = c.benchmark_group("plant");
    g.throughput(Throughput::Elements(1));
    g.bench_function("rk4_step", |b| {
        let mut x = x0;
        b.iter(|| {
            x = rk4_step(&plant, black_box(&x), black_box(&s), &air, 1e-3);
            x
        })
    });
    g.bench_function("derivative", |b| {
        b.iter(|| plant.derivative(black_box(&x0), black_box(&s), &air))
    });
    g.finish();

    // 60 s at 1 kHz through the whole open-loop simulator (actuators, input interpolation,
    // 100 Hz output samples).
    let path = Path::new("bench.csv");
    let t: Vec<f64> = (0..=600).map(|i| i as f64 * 0.1).collect();
    let de: Vec<f64> = t
        .iter()
        .map(|t| -0.041453 + 0.02 * (t * 2.0).sin())
        .collect();
    let zero = vec![0.0; t.len()];
    let thr = vec![0.28301; t.len()];
    let tab = Table::from_columns(
        path,
        ["t", "de_l", "de_r", "dr", "thr"]
            .map(String::from)
            .to_vec(),
        vec![t.clone(), de.clone(), de, zero, thr],
    )
    .unwrap();
    let cfg = SimConfig {
        dt: 1e-3,
        rate: 100.0,
        duration: 60.0,
        atmosphere: Atmosphere::Standard1976,
        wind_ned: Vector3::zeros(),
        bypass_actuators: false,
    };
    let mut g = c.benchmark_group("flight");
    g.throughput(Throughput::Elements(60_000));
    g.sample_size(20);
    g.bench_function("60s_at_1kHz", |b| {
        b.iter(|| {
            let mut inputs = ControlSchedule::from_table(&tab).unwrap();
            simulate(&a, &trim_init(), &mut inputs, &cfg).unwrap().steps
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
