//! Data compatibility: sensor biases and air-data scale factors by flight-path reconstruction.

mod common;

use common::flight;
use mavid::ident::compat::{correct, estimate};
use mavid::ingest::{FlightLog, Table};

fn with_errors(log: &FlightLog, errs: &[(&str, f64, f64)]) -> FlightLog {
    let names: Vec<String> = log.table.names().to_vec();
    let cols = names
        .iter()
        .map(|n| {
            let v = log.table.get(n).unwrap();
            match errs.iter().find(|e| e.0 == n) {
                Some(&(_, bias, scale)) => v.iter().map(|x| (1.0 + scale) * x + bias).collect(),
                None => v.to_vec(),
            }
        })
        .collect();
    FlightLog::from_table(Table::from_columns(&log.table.path, names, cols).unwrap()).unwrap()
}

fn param(r: &mavid::ident::compat::CompatResult, n: &str) -> (f64, f64) {
    let p = r.params.iter().find(|p| p.0 == n).unwrap();
    (p.1, p.2)
}

#[test]
fn recovers_known_sensor_errors_and_finds_none_in_clean_data() {
    let log = FlightLog::read(&flight("clean.csv.gz")).unwrap();
    let clean = estimate(&log);
    println!("clean.csv: {:?}", clean.params);
    // Rates and accelerations of the clean log are exact: no bias to speak of.
    for n in ["b_p", "b_q", "b_r"] {
        assert!(
            param(&clean, n).0.abs() < 2e-4,
            "{n} = {}",
            param(&clean, n).0
        );
    }
    for n in ["b_alpha", "b_beta"] {
        assert!(
            param(&clean, n).0.abs() < 1e-3,
            "{n} = {}",
            param(&clean, n).0
        );
    }
    // A gyro bias, an accelerometer bias, an alpha-vane offset and scale error, a beta offset.
    let bad = with_errors(
        &log,
        &[
            ("q", 0.01, 0.0),
            ("ax", 0.15, 0.0),
            ("alpha", 0.02, 0.05),
            ("beta", -0.015, 0.0),
            ("r", -0.008, 0.0),
        ],
    );
    let r = estimate(&bad);
    println!(
        "with errors: {:?}\nresidual rms {:?}",
        r.params, r.residual_rms
    );
    for (n, truth, tol) in [
        ("b_q", 0.01, 5e-4),
        ("b_r", -0.008, 5e-4),
        ("b_ax", 0.15, 0.01),
        ("b_beta", -0.015, 1e-3),
    ] {
        let (v, _) = param(&r, n);
        assert!((v - truth).abs() < tol, "{n}: {v} vs {truth}");
    }
    // The vane's model is alpha_m = (1 + k) alpha + b: a log with alpha_m = 1.05 alpha + 0.02.
    let (b, _) = param(&r, "b_alpha");
    let (k, _) = param(&r, "k_alpha");
    assert!(
        (k - 0.05).abs() < 0.01 && (b - 0.02).abs() < 2e-3,
        "k {k}, b {b}"
    );
    // Correcting the log brings back the clean measurements.
    let fixed = correct(&bad, &r);
    let worst = fixed
        .col("alpha")
        .iter()
        .zip(log.col("alpha"))
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 2e-3,
        "corrected alpha differs from the clean log by {worst}"
    );
}

/// Level-1 sensor noise of flight_logs/avcaaf/README.md on the first `secs` of `log`.
fn with_noise(log: &FlightLog, secs: f64, seed: u64) -> FlightLog {
    let n = log
        .t()
        .iter()
        .take_while(|&&t| t - log.t()[0] <= secs)
        .count();
    let sigma = |c: &str| match c {
        "p" | "q" | "r" | "phi" | "theta" | "psi" => 0.003,
        "ax" | "ay" | "az" => 0.03,
        "alpha" | "beta" => 0.004,
        "V" => 0.1,
        _ => 0.0,
    };
    let mut rng = mavid::numerics::rng::Rng::new(seed);
    let names: Vec<String> = log.table.names().to_vec();
    let cols = names
        .iter()
        .map(|c| {
            let s = sigma(c);
            log.table.get(c).unwrap()[..n]
                .iter()
                .map(|x| x + s * rng.normal())
                .collect()
        })
        .collect();
    FlightLog::from_table(Table::from_columns(&log.table.path, names, cols).unwrap()).unwrap()
}

#[test]
fn sigmas_match_the_scatter_over_noise_realizations() {
    // The same 30 s of the clean flight with sixteen realizations of the README's level-1
    // noise: the reported sigma of each parameter must match the scatter of its estimates.
    // (Cramer-Rao sigmas of the output error, which treats the integrated gyro and
    // accelerometer signals as exact, were up to 28 times too small on the same check with
    // another noise generator.)
    use rayon::prelude::*;
    let log = FlightLog::read(&flight("clean.csv.gz")).unwrap();
    let runs: Vec<Vec<(f64, f64)>> = (0..16u64)
        .into_par_iter()
        .map(|seed| {
            estimate(&with_noise(&log, 30.0, 100 + seed))
                .params
                .iter()
                .map(|p| (p.1, p.2))
                .collect()
        })
        .collect();
    println!("parameter   scatter    mean sigma  ratio");
    for (j, name) in mavid::ident::compat::PARAMS.iter().enumerate() {
        let v: Vec<f64> = runs.iter().map(|r| r[j].0).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let scatter =
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt();
        let sigma = runs.iter().map(|r| r[j].1).sum::<f64>() / runs.len() as f64;
        let ratio = scatter / sigma;
        println!("{name:10} {scatter:10.3e} {sigma:10.3e}  {ratio:.2}");
        // Sixteen samples put the scatter within about +-35% (2 sigma) of its true value.
        assert!(
            (0.5..=2.0).contains(&ratio),
            "{name}: scatter {scatter:.3e} against a reported sigma of {sigma:.3e}"
        );
    }
}

#[test]
fn flights_without_sensor_errors_show_none_beyond_their_sigmas() {
    for f in ["noisy.csv.gz", "no_pitch_damping/flight.csv.gz"] {
        let r = estimate(&FlightLog::read(&flight(f)).unwrap());
        for (name, v, s) in &r.params {
            println!("{f} {name}: {v:+.3e} sigma {s:.3e}");
            assert!(v.abs() < 3.0 * s, "{f} {name}: {v} at {:.1} sigma", v / s);
        }
    }
}
