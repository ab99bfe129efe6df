//! Identification from logs as a small UAV records them (flight_logs/avcaaf/real: no vanes,
//! steady wind, IMU biases, servo commands through a 30 ms delay): the air data reconstructed
//! first, then equation error and output error from the truth's term list with every value
//! zero ([actuators] kept).

mod common;

use common::accuracy::{assert_within, ee_primaries, identify_logs, primaries, print_table, Row};
use common::flight;
use mavid::airdata::{complete_logs, Options};
use mavid::ident::consider::add_consider_covariance;
use mavid::ident::identify::Method;
use mavid::ingest::FlightLog;
use mavid::model::Aircraft;

fn truth() -> Aircraft {
    mavid::model::load(&flight("real/truth.toml")).unwrap().0
}

/// The primaries of `method` on real/wind.csv.gz, printed.
fn wind_log_rows(method: Method) -> Vec<Row> {
    let log = FlightLog::read(&flight("real/wind.csv.gz")).unwrap();
    let t = truth();
    let start = common::accuracy::zeroed(&t);
    let done = complete_logs(vec![log], Some(&start), false, &Options::default()).unwrap();
    assert_eq!(done.summaries.len(), 1);
    assert_eq!(done.wind_perturbed.len(), 3);
    let mut r = identify_logs(&t, &done.logs, &["real/wind.csv.gz".to_string()], method);
    let cfg = common::accuracy::config(method);
    let consider = add_consider_covariance(&mut r, &done.logs, &done.wind_perturbed, &cfg).unwrap();
    for (c, m, s) in &consider {
        eprintln!("{c} {m}: sigma from the wind {s:.3e}");
    }
    let rows = match method {
        Method::EquationError => ee_primaries(&t, &r),
        _ => primaries(&t, &r),
    };
    print_table(&format!("real/wind.csv, {method:?}"), &r, &rows);
    rows
}

#[test]
fn wind_log_equation_error_within_10_percent_and_3_sigma() {
    assert_within(&wind_log_rows(Method::EquationError), 0.10, 3.0);
}

#[test]
fn wind_log_output_error_within_10_percent_and_3_sigma() {
    assert_within(&wind_log_rows(Method::OutputError), 0.10, 3.0);
}

#[test]
fn testflight_in_a_crosswind_output_error_within_10_percent_and_3_sigma() {
    use mavid::testflight::{fly_standard, FlightOptions, LoggedSurfaces, Sensors};
    let t = truth();
    let opts = FlightOptions {
        noise_level: 1.0,
        seed: 11,
        surfaces: LoggedSurfaces::Commands,
        wind: [0.5, 3.5, 0.0],
        sensors: Sensors::SmallUav,
        ..FlightOptions::default()
    };
    let log = fly_standard(&t, &opts).unwrap().flight_log();
    let start = common::accuracy::zeroed(&t);
    let done = complete_logs(vec![log], Some(&start), false, &Options::default()).unwrap();
    let mut r = identify_logs(
        &t,
        &done.logs,
        &["testflight".to_string()],
        Method::OutputError,
    );
    let cfg = common::accuracy::config(Method::OutputError);
    add_consider_covariance(&mut r, &done.logs, &done.wind_perturbed, &cfg).unwrap();
    let rows = primaries(&t, &r);
    print_table("testflight, 3.5 m/s crosswind, output error", &r, &rows);
    assert_within(&rows, 0.10, 3.0);
}
