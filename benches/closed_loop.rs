//! Closed-loop flights per second: the example mission (three laps of the Figure 1-8 triangle,
//! about 150 s of flight, 150 000 plant steps at 1 ms, 7 500 autopilot updates at 50 Hz) flown
//! by the AVCAAF model with the shipped gains, in calm air and in light turbulence; and Monte
//! Carlo throughput: 8 dispersed flights (`mavid fly --monte-carlo`'s dispersions) in parallel
//! on rayon's pool (all cores).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use mavid::closed_loop::dispersed;
use mavid::closed_loop::Gains;
use mavid::closed_loop::Mission;
use mavid::closed_loop::{fly, FlightOptions};
use mavid::dynamics::Plant;
use mavid::environment::Atmosphere;
use mavid::environment::Turbulence;
use rayon::prelude::*;
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let (a, _) = mavid::model::load(Path::new("models/avcaaf.toml")).unwrap();
    let plant = Plant::new(&a, Atmosphere::Standard1976);
    let m =
        Mission::parse(&std::fs::read_to_string("missions/avcaaf_triangle.toml").unwrap()).unwrap();
    let g = Gains::from_toml(&std::fs::read_to_string("gains/avcaaf.toml").unwrap()).unwrap();
    let opts = FlightOptions {
        record_every: 0,
        ..FlightOptions::default()
    };
    let mut group = c.benchmark_group("closed_loop");
    group.throughput(Throughput::Elements(1));
    group.sample_size(10);
    group.bench_function("avcaaf_triangle_calm", |b| {
        b.iter(|| {
            let r = fly(&a, &plant, black_box(&m), &g, &opts).unwrap();
            assert!(r.success);
            r.flight_time
        })
    });
    let mut mt = m.clone();
    mt.wind.turbulence = Turbulence::Light;
    group.bench_function("avcaaf_triangle_light_turbulence", |b| {
        b.iter(|| {
            fly(&a, &plant, black_box(&mt), &g, &opts)
                .unwrap()
                .flight_time
        })
    });
    group.finish();
    let mut mc = c.benchmark_group("monte_carlo");
    let n = 8;
    mc.throughput(Throughput::Elements(n));
    mc.sample_size(10);
    mc.bench_function("avcaaf_triangle_dispersed_x8_rayon", |b| {
        b.iter(|| {
            (0..n)
                .into_par_iter()
                .map(|i| {
                    let (da, dm, o) = dispersed(&a, &m, 1_000_003 + i);
                    let p = Plant::new(&da, Atmosphere::Standard1976);
                    fly(&da, &p, black_box(&dm), &g, &o)
                        .map(|r| r.flight_time)
                        .unwrap_or(0.0)
                })
                .sum::<f64>()
        })
    });
    mc.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
