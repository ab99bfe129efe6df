//! Flight-path reconstruction on the JSBSim flights logged as a small UAV logs them
//! (flight_logs/avcaaf/real: no vanes, steady wind, IMU biases, servo commands), against the
//! truth beside them.

mod common;

use mavid::airdata::{complete_log, Options, Sideslip};
use mavid::ingest::{FlightLog, Table};

/// The reconstruction of real/wind.csv.gz against wind_truth.csv.gz: RMS errors of alpha and
/// beta (rad) and the error of the mean wind (m/s).
fn errors(aircraft: Option<&mavid::model::Aircraft>) -> (f64, f64, [f64; 3], Sideslip) {
    let log = FlightLog::read(&common::flight("real/wind.csv.gz")).unwrap();
    assert!(!log.has_air_angles());
    let done = complete_log(&log, aircraft, &Options::default()).unwrap();
    let truth = Table::read_csv(&common::flight("real/wind_truth.csv.gz")).unwrap();
    let rms = |name: &str| {
        let (a, b) = (done.log.col(name), truth.get(name).unwrap());
        (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
    };
    let c = &done.reconstruction.constants;
    let wind_err = [c.wind[0] - 1.5, c.wind[1] + 3.0, c.wind[2]];
    eprintln!(
        "alpha rms {:.3} deg, beta rms {:.3} deg, V rms {:.3} m/s, wind {:?} +- {:?}, gyro {:?} accel {:?} pitot {:.4}, rms {:?}",
        rms("alpha").to_degrees(),
        rms("beta").to_degrees(),
        rms("V"),
        c.wind,
        c.wind_sigma,
        c.gyro,
        c.accel,
        c.pitot_scale,
        done.reconstruction.rms
    );
    (
        rms("alpha"),
        rms("beta"),
        wind_err,
        done.reconstruction.sideslip,
    )
}

#[test]
fn wind_log_air_data_within_half_a_degree_and_the_wind_within_0_3_m_s() {
    let (a, b, w, s) = errors(None);
    assert_eq!(s, Sideslip::Prior(0.2));
    assert!(
        a.to_degrees() < 0.5 && b.to_degrees() < 0.5,
        "alpha {a} beta {b}"
    );
    assert!(w.iter().all(|e| e.abs() < 0.3), "wind error {w:?}");
}

/// A flight made by mavid's own simulator from the real/ truth (30 ms servo delay), logged
/// as a small UAV logs it (commands, no vanes, IMU biases, GPS), in a steady wind.
fn small_uav_flight(wind: [f64; 3], seed: u64) -> mavid::testflight::TestFlight {
    use mavid::testflight::{fly_standard, FlightOptions, LoggedSurfaces, Sensors};
    let truth = mavid::model::load(&common::flight("real/truth.toml"))
        .unwrap()
        .0;
    let opts = FlightOptions {
        noise_level: 1.0,
        seed,
        surfaces: LoggedSurfaces::Commands,
        wind,
        sensors: Sensors::SmallUav,
        ..FlightOptions::default()
    };
    fly_standard(&truth, &opts).unwrap()
}

#[test]
fn testflights_in_other_winds_reconstruct_within_half_a_degree_and_3_sigma_of_the_wind() {
    let truth = mavid::model::load(&common::flight("real/truth.toml"))
        .unwrap()
        .0;
    let start = common::accuracy::zeroed(&truth);
    for (wind, seed) in [
        ([-2.5, 2.5, 0.0], 7),
        ([0.0, -4.0, 0.0], 8),
        ([3.0, 1.0, 0.0], 9),
    ] {
        let f = small_uav_flight(wind, seed);
        let log = f.flight_log();
        assert!(!log.has_air_angles());
        let done = complete_log(&log, Some(&start), &Options::default()).unwrap();
        let rms = |a: &[f64], b: &dyn Fn(usize) -> f64| {
            (a.iter()
                .enumerate()
                .map(|(i, x)| (x - b(i)).powi(2))
                .sum::<f64>()
                / a.len() as f64)
                .sqrt()
        };
        let ea = rms(done.log.col("alpha"), &|i| f.truth[i].alpha);
        let eb = rms(done.log.col("beta"), &|i| f.truth[i].beta);
        let c = &done.reconstruction.constants;
        eprintln!(
            "wind {wind:?}: alpha rms {:.3} deg, beta rms {:.3} deg, wind {:?} +- {:?}",
            ea.to_degrees(),
            eb.to_degrees(),
            c.wind,
            c.wind_sigma
        );
        assert!(ea.to_degrees() < 0.5 && eb.to_degrees() < 0.5);
        for i in 0..3 {
            let err = c.wind[i] - wind[i];
            assert!(
                err.abs() < 3.0 * c.wind_sigma[i],
                "wind {wind:?} axis {i}: {err}"
            );
        }
    }
}

#[test]
fn the_aircraft_side_force_model_makes_the_sideslip_observable() {
    let truth = mavid::model::load(&common::flight("real/truth.toml"))
        .unwrap()
        .0;
    let (a, b, w, s) = errors(Some(&truth));
    assert_eq!(s, Sideslip::SideForce(-0.7121));
    assert!(
        a.to_degrees() < 0.5 && b.to_degrees() < 0.5,
        "alpha {a} beta {b}"
    );
    assert!(w.iter().all(|e| e.abs() < 0.3), "wind error {w:?}");
}
