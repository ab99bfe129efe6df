//! The example mission (thesis Figure 1-8's three waypoints, three laps) flown closed-loop by
//! the AVCAAF model with the shipped gains: calm air, a steady 3 m/s wind, light turbulence.

use mavid::atmosphere::Atmosphere;
use mavid::closed_loop::controller::Gains;
use mavid::closed_loop::mission::{Mission, Turbulence};
use mavid::closed_loop::{fly, FlightOptions};
use mavid::dynamics::Plant;
use std::path::Path;

fn run(edit: impl Fn(&mut Mission)) -> mavid::closed_loop::FlightResult {
    let (a, _) = mavid::model::load(Path::new("models/avcaaf.toml")).unwrap();
    let plant = Plant::new(&a, Atmosphere::Standard1976);
    let mut m =
        Mission::parse(&std::fs::read_to_string("missions/avcaaf_triangle.toml").unwrap()).unwrap();
    edit(&mut m);
    let g = Gains::from_toml(&std::fs::read_to_string("gains/avcaaf.toml").unwrap()).unwrap();
    let opts = FlightOptions {
        record_every: 1,
        ..FlightOptions::default()
    };
    fly(&a, &plant, &m, &g, &opts).unwrap()
}

#[test]
fn calm_air_flies_every_lap() {
    let r = run(|_| {});
    assert!(!r.crashed && r.success);
    assert_eq!((r.waypoints_reached, r.laps_completed), (9, 3));
    // The second waypoint is 5 m higher: the error includes that step, and little more.
    assert!(
        r.max_altitude_error > 5.0 && r.max_altitude_error < 7.0,
        "{}",
        r.max_altitude_error
    );
    // Each capture happens at the 35 m radius.
    assert!(r.miss_distances.iter().all(|&d| d <= 35.0 && d > 30.0));
    // Three laps of a 200 + 197 + 197 m triangle at about 13 m/s: 137 s of straight legs.
    assert!(
        r.flight_time > 120.0 && r.flight_time < 200.0,
        "{}",
        r.flight_time
    );
    // Roll stays within the autopilot's 30 deg limit plus overshoot; surfaces within 20 deg.
    let max_roll = r.track.iter().map(|s| s.phi.abs()).fold(0.0, f64::max);
    assert!(max_roll < 40f64.to_radians(), "{}", max_roll.to_degrees());
    assert!(r
        .track
        .iter()
        .all(|s| s.de_l.abs() <= 20f64.to_radians() + 1e-12));
    // The trimmed start: the first second is level at the trim pitch (9.24 deg).
    let early = &r.track[..50];
    assert!(early
        .iter()
        .all(|s| (s.theta - 9.2412f64.to_radians()).abs() < 0.5f64.to_radians()));
    assert!(early.iter().all(|s| (s.h - 50.0).abs() < 0.5));
}

#[test]
fn steady_3_m_per_s_crosswind() {
    let r = run(|m| m.wind.east = 3.0);
    assert!(r.success && r.laps_completed == 3);
    assert!(r.max_altitude_error < 7.0, "{}", r.max_altitude_error);
    // A 3 m/s crosswind on a 13 m/s aircraft: the laps take longer than in calm air.
    let calm = run(|_| {});
    assert!(r.flight_time > calm.flight_time);
}

#[test]
fn light_dryden_turbulence() {
    let r = run(|m| m.wind.turbulence = Turbulence::Light);
    assert!(r.success && r.laps_completed == 3);
    // Light Dryden turbulence at 50 m is sigma_u = 1.4 m/s on a 13 m/s aircraft whose throttle
    // the autopilot does not move: the altitude excursions reach about 20 m (seed 7).
    assert!(r.max_altitude_error < 25.0, "{}", r.max_altitude_error);
    // The gusts move the aircraft: altitude wanders more than in calm air.
    let calm = run(|_| {});
    assert!(r.max_altitude_error > calm.max_altitude_error);
}

#[test]
fn fly_command_prints_the_issue_json_and_writes_the_track() {
    let dir = tempfile::tempdir().unwrap();
    let track = dir.path().join("track.csv");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mavid"))
        .args([
            "fly",
            "models/avcaaf.toml",
            "--mission",
            "missions/avcaaf_triangle.toml",
        ])
        .args(["--gains", "gains/avcaaf.toml", "--json", "--out"])
        .arg(&track)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["waypoints_reached"], 9);
    assert_eq!(v["laps_completed"], 3);
    assert_eq!(v["crashed"], false);
    assert!(v["max_altitude_error"].as_f64().unwrap() < 7.0);
    let csv = std::fs::read_to_string(&track).unwrap();
    assert!(
        csv.starts_with("t,n,e,h,V,phi,theta,psi,pitch_percentage,altimeter,de_l,de_r,waypoint")
    );
    // One row every 5 controller updates (0.1 s) over a ~150 s flight.
    assert!(csv.lines().count() > 1200, "{}", csv.lines().count());
}
