//! mavid's own test flights (src/testflight) against the independent engine: the same truth,
//! manoeuvre and pilot flown by JSBSim make ../shared/flight_tests/clean.csv.

mod common;

use common::shared;
use mavid::dynamics::simulate::COLUMNS;
use mavid::ingest::FlightLog;
use mavid::testflight::{fly, fly_standard, EdgeTiming, FlightOptions, StandardManoeuvre};

fn truth() -> mavid::model::Aircraft {
    mavid::model::load(&shared("flight_tests/avcaaf_truth.toml"))
        .unwrap()
        .0
}

/// Per channel: (name, max |a - b| / swing, rms |a - b| / swing, swing of b).
fn compare(a: &FlightLog, b: &FlightLog) -> Vec<(String, f64, f64, f64)> {
    assert_eq!(a.len(), b.len());
    COLUMNS[1..]
        .iter()
        .map(|&c| {
            let (x, y) = (a.col(c), b.col(c));
            let lo = y.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = y.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let swing = hi - lo;
            let (mut mx, mut ss) = (0.0f64, 0.0);
            for (p, q) in x.iter().zip(y) {
                mx = mx.max((p - q).abs());
                ss += (p - q).powi(2);
            }
            let rms = (ss / x.len() as f64).sqrt();
            (c.to_string(), mx / swing, rms / swing, swing)
        })
        .collect()
}

fn print(rows: &[(String, f64, f64, f64)]) {
    println!("channel   swing        max/swing   rms/swing");
    for (c, m, r, s) in rows {
        println!("{c:<8}  {s:<11.5}  {m:<10.3e}  {r:.3e}");
    }
}

#[test]
fn clean_flight_tracks_jsbsim() {
    let reference = FlightLog::read(&shared("flight_tests/clean.csv")).unwrap();
    let ac = truth();
    for timing in [EdgeTiming::Exact, EdgeTiming::Reference] {
        let m = StandardManoeuvre::new().with_timing(timing);
        let f = fly(&ac, &m, &FlightOptions::default()).unwrap();
        println!("{timing:?}");
        print(&compare(&f.flight_log(), &reference));
    }
}
