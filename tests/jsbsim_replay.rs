//! Agreement with an independent engine: flight_logs/avcaaf/clean.csv.gz was flown by JSBSim
//! from avcaaf_truth.toml. Replaying its logged surface positions and throttle from its first
//! row, mavid must track the logged states. A failure here means a sign, frame or unit error.

mod common;

use common::flight;
use mavid::controls::{Between, ControlSchedule};
use mavid::dynamics::{simulate, InitialCondition, SimConfig};
use mavid::environment::Atmosphere;
use mavid::ingest::FlightLog;
use nalgebra::Vector3;

/// Replays the first 10 s; returns the worst error as a share of the channel's swing.
fn replay(between: Between, bypass_actuators: bool, limit: f64) -> f64 {
    let log_path = flight("clean.csv.gz");
    let (aircraft, warnings) = mavid::model::load(&flight("avcaaf_truth.toml")).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let log = FlightLog::read(&log_path).unwrap();
    let mut inputs = ControlSchedule::from_table(&log.table).unwrap();
    inputs.between = between;
    let init = InitialCondition::from_log(&log, 0, 100.0);
    let cfg = SimConfig {
        dt: 1e-3,
        rate: 100.0,
        duration: 10.0,
        atmosphere: Atmosphere::Standard1976,
        wind_ned: Vector3::zeros(),
        bypass_actuators,
    };
    let sim = simulate(&aircraft, &init, &mut inputs, &cfg).unwrap();
    assert_eq!(sim.samples.len(), 1001);
    let t = log.t();
    let n = t.iter().take_while(|&&x| x <= 10.0 + 1e-9).count();
    assert_eq!(n, 1001);
    println!(
        "surfaces between samples: {}{}",
        between.name(),
        if bypass_actuators {
            ", no actuator model"
        } else {
            ", through the file's actuator model"
        }
    );
    println!("channel   max |mavid - JSBSim|   log swing   error/swing");
    let mut worst: f64 = 0.0;
    for ch in [
        "p", "q", "r", "phi", "theta", "V", "alpha", "beta", "ax", "ay", "az",
    ] {
        let logged = &log.col(ch)[..n];
        let swing = logged.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - logged.iter().cloned().fold(f64::INFINITY, f64::min);
        let mut err: f64 = 0.0;
        for (i, s) in sim.samples.iter().enumerate() {
            assert!((s.t - t[i]).abs() < 1e-9);
            let v = match ch {
                "p" => s.p,
                "q" => s.q,
                "r" => s.r,
                "phi" => s.phi,
                "theta" => s.theta,
                "V" => s.v,
                "alpha" => s.alpha,
                "beta" => s.beta,
                "ax" => s.ax,
                "ay" => s.ay,
                _ => s.az,
            };
            err = err.max((v - logged[i]).abs());
        }
        let rel = err / swing;
        println!(
            "{ch:<8}  {err:>20.3e}  {swing:>10.4}  {:>10.2}%",
            100.0 * rel
        );
        worst = worst.max(rel);
        // JSBSim's own integrator differs from plain RK4 by about 0.4% of the swing over 10 s
        // (flight_tests/README.md); rebuilding its 1 kHz surface motion from 100 Hz samples
        // adds about as much again. A sign, frame or unit error gives tens of percent.
        assert!(
            rel < limit,
            "{ch}: max error {err:.3e} is {:.1}% of the swing {swing:.3e}",
            100.0 * rel
        );
    }
    // Heading: psi is wrapped to [0, 2 pi) in mavid and continuous in the log.
    let mut psi_err: f64 = 0.0;
    for (i, s) in sim.samples.iter().enumerate() {
        let d = (s.psi - log.col("psi")[i]).rem_euclid(std::f64::consts::TAU);
        psi_err = psi_err.max(d.min(std::f64::consts::TAU - d));
    }
    println!("psi       {psi_err:>20.3e}   (wrapped difference)");
    assert!(psi_err < 0.01);
    println!("worst channel: {:.2}% of its swing\n", 100.0 * worst);
    worst
}

#[test]
fn replay_of_clean_log_tracks_jsbsim() {
    // JSBSim's own integrator differs from plain RK4 by about 0.4% of the swing over 10 s
    // (flight_tests/README.md); a sign, frame or unit error gives tens of percent.
    // Linear interpolation of the 100 Hz surface samples (the simulate default) adds the error
    // of guessing the 1 kHz surface motion between samples:
    let linear = replay(Between::Linear, true, 0.025);
    // JSBSim moved each surface to a new position once per 100 Hz sample, at its rate limit,
    // and logged it on arrival: each sample is the position over the interval that ends at it.
    // Rebuilt that way, through the truth's actuator model, the replay comes closer still.
    let next = replay(Between::Next, false, 0.015);
    assert!(next < linear);
}
