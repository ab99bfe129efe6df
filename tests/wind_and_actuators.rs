//! A constant wind changes only the ground track; a pure delay only shifts the response.

mod common;

use common::flight;
use mavid::controls::ControlSchedule;
use mavid::dynamics::{simulate, InitialCondition, SimConfig};
use mavid::environment::Atmosphere;
use mavid::ingest::Table;
use nalgebra::Vector3;
use std::path::Path;

fn doublet_inputs(shift: f64) -> ControlSchedule {
    // Trim of avcaaf_truth at 13 m/s (flight_tests/README.md) plus elevator and rudder doublets.
    let (de0, thr) = (-0.041453, 0.28301);
    let mut rows: Vec<[f64; 5]> = vec![[0.0, de0, de0, 0.0, thr]];
    for (t0, dde, ddr) in [
        (1.0, 0.03, 0.0),
        (1.5, -0.03, 0.0),
        (2.0, 0.0, 0.0),
        (3.0, 0.0, 0.06),
        (3.3, 0.0, -0.06),
        (3.6, 0.0, 0.0),
    ] {
        let prev = *rows.last().unwrap();
        rows.push([t0 + shift, prev[1], prev[2], prev[3], thr]);
        rows.push([t0 + shift + 1e-3, de0 + dde, de0 + dde, ddr, thr]);
    }
    rows.push([8.0, de0, de0, 0.0, thr]);
    let cols: Vec<Vec<f64>> = (0..5)
        .map(|j| rows.iter().map(|r| r[j]).collect())
        .collect();
    let names = ["t", "de_l", "de_r", "dr", "thr"]
        .map(String::from)
        .to_vec();
    ControlSchedule::from_table(&Table::from_columns(Path::new("doublets"), names, cols).unwrap())
        .unwrap()
}

fn trim() -> InitialCondition {
    InitialCondition {
        alpha: 9.2411f64.to_radians(),
        theta: 9.2411f64.to_radians(),
        ..InitialCondition::default()
    }
}

fn cfg(wind: Vector3<f64>) -> SimConfig {
    SimConfig {
        dt: 1e-3,
        rate: 100.0,
        duration: 6.0,
        atmosphere: Atmosphere::Standard1976,
        wind_ned: wind,
        bypass_actuators: false,
    }
}

#[test]
fn constant_wind_only_moves_the_ground_track() {
    let (a, _) = mavid::model::load(&flight("avcaaf_truth.toml")).unwrap();
    let still = simulate(
        &a,
        &trim(),
        &mut doublet_inputs(0.0),
        &cfg(Vector3::zeros()),
    )
    .unwrap();
    let wind = Vector3::new(-3.0, 2.0, 0.0);
    let windy = simulate(&a, &trim(), &mut doublet_inputs(0.0), &cfg(wind)).unwrap();
    let mut worst: f64 = 0.0;
    let mut worst_track: f64 = 0.0;
    for (s, w) in still.samples.iter().zip(&windy.samples) {
        for (x, y) in [
            (s.v, w.v),
            (s.alpha, w.alpha),
            (s.beta, w.beta),
            (s.p, w.p),
            (s.q, w.q),
            (s.r, w.r),
            (s.phi, w.phi),
            (s.theta, w.theta),
            (s.az, w.az),
        ] {
            worst = worst.max((x - y).abs());
        }
        let drift = Vector3::new(w.n - s.n, w.e - s.e, w.d - s.d) - wind * s.t;
        worst_track = worst_track.max(drift.norm());
    }
    assert!(
        still.samples.iter().any(|s| s.r.abs() > 0.2),
        "the doublets should excite the aircraft"
    );
    assert!(worst < 1e-9, "air-relative motion changed by {worst:e}");
    assert!(
        worst_track < 1e-9,
        "ground track is not still-air track + wind t: {worst_track:e}"
    );
}

#[test]
fn a_pure_delay_shifts_the_response() {
    let (mut a, _) = mavid::model::load(&flight("avcaaf_truth.toml")).unwrap();
    let base = simulate(
        &a,
        &trim(),
        &mut doublet_inputs(0.06),
        &cfg(Vector3::zeros()),
    )
    .unwrap();
    a.actuators.delay = Some(0.06);
    let delayed = simulate(
        &a,
        &trim(),
        &mut doublet_inputs(0.0),
        &cfg(Vector3::zeros()),
    )
    .unwrap();
    let mut worst: f64 = 0.0;
    let mut swing: f64 = 0.0;
    for (s, d) in base.samples.iter().zip(&delayed.samples) {
        worst = worst.max((s.q - d.q).abs()).max((s.r - d.r).abs());
        swing = swing.max(s.q.abs()).max(s.r.abs());
    }
    // Same response to rounding: 60 ms is a whole number of 1 ms steps.
    assert!(swing > 0.2);
    assert!(
        worst < 1e-6 * swing,
        "delayed response differs by {worst:e} (swing {swing})"
    );
    // ... and it is really delayed: without the shift the responses differ.
    let undelayed = simulate(
        &{
            a.actuators.delay = None;
            a
        },
        &trim(),
        &mut doublet_inputs(0.0),
        &cfg(Vector3::zeros()),
    )
    .unwrap();
    let diff = undelayed
        .samples
        .iter()
        .zip(&delayed.samples)
        .map(|(u, d)| (u.q - d.q).abs())
        .fold(0.0, f64::max);
    assert!(diff > 0.05 * swing, "delay had no effect: {diff}");
}
