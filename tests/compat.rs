//! Data compatibility: sensor biases and air-data scale factors by flight-path reconstruction.

mod common;

use common::shared;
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
    let log = FlightLog::read(&shared("flight_tests/clean.csv")).unwrap();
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
