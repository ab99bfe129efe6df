//! Speed of equation-error identification: smoothing and differentiation, regressors,
//! the six least-squares fits with coloured-residual sigmas, on a 1,000,000-sample log (the
//! JSBSim clean flight tiled 111 times). Ingest is timed separately, and the whole path from
//! the file as `mavid identify --method ee` runs it (read, input-reconstruction choice,
//! preparation, fits).

use criterion::{criterion_group, criterion_main, Criterion};
use mavid::environment::Atmosphere;
use mavid::ident::data::{prepare, surface_regressors, InputModel, Smoother};
use mavid::ident::equation_error::identify;
use mavid::ident::identify::{run, IdentifyConfig, Method};
use mavid::ident::output_error::OeConfig;
use mavid::ingest::{FlightLog, Table};
use mavid::model::Aircraft;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

fn flight(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("flight_logs/avcaaf")
        .join(rel)
}

fn tiled(n_target: usize) -> FlightLog {
    let log = FlightLog::read(&flight("clean.csv.gz")).unwrap();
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

/// Best of three wall-clock times (ms).
fn best_ms<T>(mut f: impl FnMut() -> T) -> f64 {
    (0..3)
        .map(|_| {
            let t = Instant::now();
            black_box(f());
            t.elapsed().as_secs_f64() * 1e3
        })
        .fold(f64::INFINITY, f64::min)
}

/// Where the time of one equation-error identification goes, stage by stage (printed once).
fn stages(truth: &Aircraft, big: &FlightLog) {
    let dt = (big.t()[big.len() - 1] - big.t()[0]) / (big.len() - 1) as f64;
    // The channels prepare smooths, and whether it differentiates them.
    let chans = [
        ("V", false),
        ("alpha", true),
        ("beta", false),
        ("p", true),
        ("q", true),
        ("r", true),
    ];
    let one = best_ms(|| Smoother::Fourier.apply(big.col("p"), dt));
    let one_value = best_ms(|| Smoother::Fourier.apply_with(big.col("V"), dt, false));
    let six = best_ms(|| {
        chans
            .iter()
            .map(|(c, d)| Smoother::Fourier.apply_with(big.col(c), dt, *d).value[1])
            .sum::<f64>()
    });
    let input = InputModel::default();
    let surf = best_ms(|| surface_regressors(truth, big, input));
    let prep = best_ms(|| {
        prepare(
            truth,
            big,
            Smoother::Fourier,
            input,
            Atmosphere::Standard1976,
        )
    });
    let d = prepare(
        truth,
        big,
        Smoother::Fourier,
        input,
        Atmosphere::Standard1976,
    )
    .unwrap();
    let data = std::slice::from_ref(&d);
    let ls = best_ms(|| identify(truth, data, &[]).len());
    let total = best_ms(|| {
        let d = prepare(
            truth,
            big,
            Smoother::Fourier,
            input,
            Atmosphere::Standard1976,
        )
        .unwrap();
        identify(truth, &[d], &[]).len()
    });
    println!(
        "stages of equation-error identification, {} samples (ms, best of 3):",
        big.len()
    );
    println!("  Fourier smoothing + derivative, p   {one:9.1}");
    println!("  Fourier smoothing, V (value only)   {one_value:9.1}");
    println!("  the six channels, one thread        {six:9.1}");
    println!("  surface regressors (both)           {surf:9.1}");
    println!("  prepare (all of the above + rest)   {prep:9.1}");
    println!("  six least-squares fits with sigmas  {ls:9.1}  (joint passes)");
    println!("  total (prepare + identify)          {total:9.1}");
}

fn bench(c: &mut Criterion) {
    let (truth, _) = mavid::model::load(&flight("avcaaf_truth.toml")).unwrap();
    let mut g = c.benchmark_group("identify");
    g.sample_size(10);
    g.bench_function("ingest_clean_csv_9001_rows", |b| {
        b.iter(|| FlightLog::read(&flight("clean.csv.gz")).unwrap().len())
    });
    let big = tiled(1_000_000);
    stages(&truth, &big);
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
    drop(d);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("long.csv");
    std::fs::write(&file, big.table.csv_bytes()).unwrap();
    drop(big);
    g.bench_function("csv_read_1M_samples", |b| {
        b.iter(|| Table::read_csv(black_box(&file)).unwrap().len())
    });
    let cfg = IdentifyConfig {
        method: Method::EquationError,
        smoother: Smoother::Fourier,
        input: None,
        priors: Vec::new(),
        bounds: Vec::new(),
        stepwise: None,
        oe: OeConfig::default(),
        atmosphere: Atmosphere::Standard1976,
        band: None,
    };
    let names = [file.display().to_string()];
    g.bench_function("identify_from_file_1M_samples", |b| {
        b.iter(|| {
            let log = FlightLog::read(black_box(&file)).unwrap();
            run(&truth, &[log], &names, &cfg, "bench").unwrap().ee.len()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
