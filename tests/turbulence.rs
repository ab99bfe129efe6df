//! Identification in turbulence: the JSBSim flight in light Dryden turbulence
//! (flight_logs/avcaaf/turbulent.csv.gz, vanes), from the truth's term list with every value
//! zero ([actuators] kept), and the choice of method by the logs' wind history.

mod common;

use common::accuracy::{ee_primaries, identify_logs, primaries, print_table, Row};
use common::flight;
use mavid::airdata::{complete_logs, Options, TURBULENT_WIND_WALK};
use mavid::airdata::{gust_rms, TURBULENT_GUST_RMS};
use mavid::ident::identify::Method;
use mavid::ident::turbulence::choose_method;
use mavid::ingest::FlightLog;
use mavid::model::Aircraft;

fn truth(rel: &str) -> Aircraft {
    mavid::model::load(&flight(rel)).unwrap().0
}

fn read(rel: &str) -> FlightLog {
    FlightLog::read(&flight(rel)).unwrap()
}

fn error(rows: &[Row], name: &str) -> f64 {
    let x = rows.iter().find(|r| r.name == name).unwrap();
    (x.value - x.truth).abs() / x.truth.abs()
}

#[test]
fn the_wind_history_tells_turbulent_logs_from_still_and_steady_air() {
    let level = |log: &FlightLog| gust_rms(log).unwrap().into_iter().fold(0.0, f64::max);
    for still in [
        "clean.csv.gz",
        "noisy.csv.gz",
        "no_pitch_damping/flight.csv.gz",
    ] {
        let log = read(still);
        assert!(
            level(&log) < TURBULENT_GUST_RMS / 3.0,
            "{still}: {}",
            level(&log)
        );
        assert_eq!(choose_method(&[log]).0, Method::OutputError, "{still}");
    }
    let turbulent = read("turbulent.csv.gz");
    assert!(level(&turbulent) > 3.0 * TURBULENT_GUST_RMS);
    let (m, why) = choose_method(&[read("noisy.csv.gz"), turbulent]);
    assert_eq!(m, Method::FilterError);
    assert!(why.starts_with("turbulence"), "{why}");
    // As a small UAV logs it: the reconstructed air data in a steady wind and in turbulence.
    let t = truth("real/truth.toml");
    let start = common::accuracy::zeroed(&t);
    for (f, turbulent) in [("real/wind.csv.gz", false), ("real/turbulent.csv.gz", true)] {
        let done = complete_logs(vec![read(f)], Some(&start), false, &Options::default()).unwrap();
        let g = level(&done.logs[0]);
        assert_eq!(g >= TURBULENT_GUST_RMS, turbulent, "{f}: {g}");
        // In turbulence the wind is reconstructed as a faster random walk; its mean over the
        // log is then within 0.5 m/s of the truth's (gusts included).
        let s = &done.summaries[0];
        let walk = if turbulent {
            TURBULENT_WIND_WALK
        } else {
            Options::default().wind_walk
        };
        assert_eq!(s.wind_walk, walk, "{f}");
        let answers = f.replace(".csv.gz", "_truth.csv.gz");
        let truth = mavid::ingest::Table::read_csv(&flight(&answers)).unwrap();
        for (k, c) in ["wn", "we", "wd"].iter().enumerate() {
            let w = truth.get(c).unwrap();
            let mean = w.iter().sum::<f64>() / w.len() as f64;
            assert!(
                (s.wind[k] - mean).abs() < 0.5,
                "{f} {c}: {} vs {mean}",
                s.wind[k]
            );
        }
    }
    // Without inertial velocity or position nothing can be seen: output error, said so.
    let noisy = read("noisy.csv.gz");
    let keep: Vec<String> = noisy
        .table
        .names()
        .iter()
        .filter(|n| !["n", "e", "d"].contains(&n.as_str()))
        .cloned()
        .collect();
    let cols = keep
        .iter()
        .map(|n| noisy.table.get(n).unwrap().to_vec())
        .collect();
    let table = mavid::ingest::Table::from_columns(&noisy.table.path, keep, cols).unwrap();
    let bare = FlightLog::from_table(table).unwrap();
    let (m, why) = choose_method(&[bare]);
    assert_eq!(m, Method::OutputError);
    assert!(why.contains("cannot be seen"), "{why}");
}

#[test]
fn the_filter_error_method_gets_every_primary_within_15_percent_in_turbulence() {
    let t = truth("avcaaf_truth.toml");
    let logs = [read("turbulent.csv.gz")];
    let names = ["turbulent.csv".to_string()];
    let ee = identify_logs(&t, &logs, &names, Method::EquationError);
    let ee_rows = ee_primaries(&t, &ee);
    print_table("turbulent.csv, equation error", &ee, &ee_rows);
    let fem = identify_logs(&t, &logs, &names, Method::Auto);
    assert_eq!(fem.method, Method::FilterError, "{}", fem.method_reason);
    let rows = primaries(&t, &fem);
    print_table("turbulent.csv, filter error", &fem, &rows);
    let o = fem.oe.as_ref().unwrap();
    println!("process noise {:?}", o.process_noise);
    assert_eq!(o.process_noise.len(), 8);
    assert!(o.process_noise[..6]
        .iter()
        .all(|(_, v)| v.is_finite() && *v > 0.0));
    // Equation error misses roll damping and dihedral by far more than half; the filter
    // error method brings every primary within 15% (the sigmas are still too small: up to
    // 3.8 sigmas in yaw), the pitch derivatives within 2% and 3 sigmas (the pitch gust follows
    // the vertical gust).
    for name in ["Cl beta", "Cl p_hat"] {
        assert!(
            error(&ee_rows, name) > 0.5,
            "{name}: {}",
            error(&ee_rows, name)
        );
    }
    common::accuracy::assert_within(&rows, 0.15, f64::INFINITY);
    let pitch: Vec<Row> = rows
        .iter()
        .filter(|r| r.name.starts_with("Cm") || r.name.starts_with("dC"))
        .cloned()
        .collect();
    assert_eq!(pitch.len(), 4);
    common::accuracy::assert_within(&pitch, 0.02, 3.0);
    for r in &rows {
        assert!(r.sigma.is_finite() && r.sigma > 0.0, "{}", r.name);
    }
}
