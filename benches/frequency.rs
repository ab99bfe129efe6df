//! Frequency-domain analysis of a 90 s, 100 Hz log (the noisy JSBSim flight): the frequency
//! response of q / de_sym on 100 log-spaced frequencies (0.1-5 Hz, the default composite of
//! windows; target < 10 ms) and a LOES fit q / de_sym with a delay over the multisine
//! (numerator 1, denominator 2, output error; target < 50 ms).

use criterion::{criterion_group, criterion_main, Criterion};
use mavid::freq::{fit_loes, frequency_response, log_grid, LoesMethod, LoesSpec, Options, Record};
use mavid::ingest::LogSpec;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/flight_logs/avcaaf/noisy.csv.gz"
    );
    let whole = Record::read(&LogSpec::parse(path), None, None).expect("log");
    let (x, y) = (
        whole.channel("de_sym").unwrap(),
        whole.channel("q").unwrap(),
    );
    let opts = Options {
        freqs: log_grid(0.1, 5.0, 100),
        windows: Vec::new(),
    };
    c.bench_function("frequency response, 90 s log, 100 frequencies", |b| {
        b.iter(|| black_box(frequency_response(black_box(&x), &y, whole.dt, &opts).len()))
    });
    let seg = Record::read(&LogSpec::parse(path), Some(45.0), Some(75.0)).expect("log");
    let (u, q) = (seg.channel("de_sym").unwrap(), seg.channel("q").unwrap());
    let spec = LoesSpec {
        num: 1,
        den: 2,
        delay: true,
        method: LoesMethod::OutputError,
    };
    c.bench_function("LOES q/de_sym with delay, output error", |b| {
        b.iter(|| {
            black_box(
                fit_loes(black_box(&u), &q, seg.dt, (0.3, 3.0), &[], spec)
                    .unwrap()
                    .tau,
            )
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
