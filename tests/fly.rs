//! The example mission (thesis Figure 1-8's three waypoints, three laps) flown closed-loop by
//! the AVCAAF model with the shipped gains: calm air, a steady 3 m/s wind, light turbulence;
//! with the default path-following guidance and with the thesis' heading law.

use mavid::closed_loop::Gains;
use mavid::closed_loop::{fly, FlightOptions};
use mavid::closed_loop::{Law, Mission};
use mavid::dynamics::Plant;
use mavid::environment::Atmosphere;
use mavid::environment::Turbulence;
use std::path::Path;

fn run(edit: impl Fn(&mut Mission)) -> mavid::closed_loop::FlightResult {
    run_with(edit, |_| {})
}

fn run_with(
    edit: impl Fn(&mut Mission),
    edit_gains: impl Fn(&mut Gains),
) -> mavid::closed_loop::FlightResult {
    let (a, _) = mavid::model::load(Path::new("models/avcaaf.toml")).unwrap();
    let plant = Plant::new(&a, Atmosphere::Standard1976);
    let mut m =
        Mission::parse(&std::fs::read_to_string("missions/avcaaf_triangle.toml").unwrap()).unwrap();
    edit(&mut m);
    let mut g = Gains::from_toml(&std::fs::read_to_string("gains/avcaaf.toml").unwrap()).unwrap();
    edit_gains(&mut g);
    let opts = FlightOptions {
        record_every: 1,
        ..FlightOptions::default()
    };
    fly(&a, &plant, &m, &g, &opts).unwrap()
}

/// The thesis' heading-to-waypoint law instead of the default path following.
fn heading(m: &mut Mission) {
    m.guidance.law = Law::Heading;
}

#[test]
fn calm_air_path_following_tracks_the_legs() {
    let r = run(|_| {});
    assert!(!r.crashed && r.success);
    assert_eq!((r.waypoints_reached, r.laps_completed), (9, 3));
    // The altitude reference ramps along the legs: the aircraft stays within a few metres of
    // it (the error from the waypoint's altitude includes the 5 m step to waypoint 2).
    assert!(
        r.max_altitude_reference_error < 4.0,
        "{}",
        r.max_altitude_reference_error
    );
    // The turns start before the waypoints and cut the corners: the aircraft stays within
    // about half a turn radius of the path, 3.4 m RMS.
    assert!(r.cross_track_path_max < 20.0, "{}", r.cross_track_path_max);
    assert!(r.cross_track_path_rms < 6.0, "{}", r.cross_track_path_rms);
    // Shorter than the heading law's flight (each turn is flown once, at the corner).
    let h = run(heading);
    assert!(
        r.flight_time < h.flight_time,
        "{} {}",
        r.flight_time,
        h.flight_time
    );
    assert!(r.cross_track_path_rms < 0.5 * h.cross_track_path_rms);
}

#[test]
fn calm_air_flies_every_lap() {
    let r = run(heading);
    assert!(!r.crashed && r.success);
    assert_eq!((r.waypoints_reached, r.laps_completed), (9, 3));
    // The second waypoint is 5 m higher: the error is that step, and little more.
    assert!(
        r.max_altitude_error > 4.9 && r.max_altitude_error < 7.0,
        "{}",
        r.max_altitude_error
    );
    // Each capture happens at the 35 m radius; the pass goes on to within a few metres of the
    // centre (the roll loop takes a while to bank after the capture), except the first, which
    // starts the turn earliest.
    assert_eq!(r.capture_distances.len(), 9);
    assert!(r.capture_distances.iter().all(|&d| d <= 35.0 && d > 30.0));
    assert_eq!(r.miss_distances.len(), 9);
    let mut miss = r.miss_distances.clone();
    miss.sort_by(f64::total_cmp);
    assert!(miss[4] < 6.0 && miss[8] < 20.0, "{miss:?}");
    // Heading-to-waypoint guidance overshoots each leg after the turn: the largest distance
    // from each leg's line stays under one turn diameter, 2 x 30 m at 13 m/s and 30 deg.
    assert_eq!(r.cross_track_max.len(), 9);
    assert!(
        r.cross_track_max.iter().all(|&x| x < 60.0),
        "{:?}",
        r.cross_track_max
    );
    assert!(r.cross_track_rms > 0.0 && r.cross_track_rms < 40.0);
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
    assert!(r.cross_track_path_rms < 6.0, "{}", r.cross_track_path_rms);
    // A 3 m/s crosswind on a 13 m/s aircraft: the laps take longer than in calm air.
    let calm = run(|_| {});
    assert!(r.flight_time > calm.flight_time);
}

#[test]
fn light_dryden_turbulence() {
    let r = run(|m| m.wind.turbulence = Turbulence::Light);
    assert!(r.success && r.laps_completed == 3);
    // Light Dryden turbulence at 50 m (sigma_u = 1.2 m/s, sigma_w = 0.77 m/s) with the
    // altitude-error throttle: about 8 m at worst (seed 7), 5 m of it the step to waypoint 2.
    assert!(r.max_altitude_error < 12.0, "{}", r.max_altitude_error);
    // The gusts move the aircraft: altitude wanders more than in calm air.
    let calm = run(|_| {});
    assert!(r.max_altitude_error > calm.max_altitude_error);
}

#[test]
fn turbulence_altitude_loss_is_energy_the_elevators_cannot_supply() {
    // The thesis' elevator-only autopilot (k_thr_h = 0) in the same gusts: at the trim
    // throttle the AVCAAF has almost no excess power, so altitude lost to a gust stays lost
    // (20.5 m at seed 7, 37.7 m at seed 4). The throttle loop cuts that to under 12 m on every
    // seed tried, and more than halves it on seed 4.
    for seed in [7u64, 4] {
        let turb = |m: &mut Mission| {
            heading(m);
            m.wind.turbulence = Turbulence::Light;
            m.seed = Some(seed);
        };
        let with = run(turb);
        let without = run_with(turb, |g| g.k_thr_h = 0.0);
        assert!(with.success, "seed {seed}");
        assert!(
            with.max_altitude_error < 12.0,
            "seed {seed}: {}",
            with.max_altitude_error
        );
        assert!(
            without.max_altitude_error > 1.7 * with.max_altitude_error,
            "seed {seed}: {} without the throttle, {} with",
            without.max_altitude_error,
            with.max_altitude_error
        );
    }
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
    for k in ["median", "p50", "p95", "max"] {
        assert!(v["miss_distance"][k].is_number(), "miss_distance.{k}");
        assert!(v["cross_track"][k].is_number(), "cross_track.{k}");
    }
    assert_eq!(v["miss_distances"].as_array().unwrap().len(), 9);
    assert!(v["cross_track_rms"].is_number());
    let csv = std::fs::read_to_string(&track).unwrap();
    assert!(
        csv.starts_with("t,n,e,h,V,phi,theta,psi,pitch_percentage,altimeter,de_l,de_r,waypoint")
    );
    // One row every 5 controller updates (0.1 s) over a ~120 s flight.
    assert!(csv.lines().count() > 1000, "{}", csv.lines().count());
    // The throttle: the level trim's 0.284 at 13 m/s at the start (docs/closed_loop.md),
    // within the motor's 0..1 throughout; then the wind, none in the calm triangle.
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .ends_with(",thr,wind_n,wind_e,wind_d"));
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let thr = |r: &Vec<f64>| r[r.len() - 4];
    assert!(
        (thr(&rows[0]) - 0.284).abs() < 0.01,
        "start throttle {}",
        thr(&rows[0])
    );
    assert!(rows.iter().all(|r| (0.0..=1.0).contains(&thr(r))));
    assert!(rows.iter().all(|r| r[r.len() - 3..] == [0.0, 0.0, 0.0]));
}

#[test]
fn monte_carlo_reports_the_miss_distance_distribution() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mavid"))
        .args([
            "fly",
            "models/avcaaf.toml",
            "--mission",
            "missions/avcaaf_triangle.toml",
        ])
        .args(["--gains", "gains/avcaaf.toml", "--json"])
        .args(["--monte-carlo", "4", "--seed", "3"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["runs"], 4);
    for key in ["miss_distance", "capture_distance", "cross_track"] {
        for q in ["min", "median", "p50", "p90", "p95", "p99", "max"] {
            assert!(v[key][q].is_number(), "{key}.{q}");
        }
    }
    assert_eq!(v["successes"], 4);
    // Path following turns onto the next leg before the waypoint: with up to 3 m/s of wind
    // the leg's end (R tan(60 deg) before a 120 deg corner, R from the ground speed) often
    // comes before the 35 m circle, and the corner is cut by about the turn radius.
    let miss = v["miss_distance"]["median"].as_f64().unwrap();
    let capture = v["capture_distance"]["median"].as_f64().unwrap();
    assert!(miss > 25.0 && miss < 70.0, "{miss}");
    assert!(capture >= miss && capture < 80.0, "{miss} {capture}");
    // One figure per run for the whole-flight path and altitude figures.
    for key in [
        "cross_track_rms_m",
        "cross_track_max_m",
        "max_altitude_reference_error_m",
    ] {
        assert_eq!(v[key]["n"], 4, "{key}");
        let (lo, hi) = (
            v[key]["min"].as_f64().unwrap(),
            v[key]["max"].as_f64().unwrap(),
        );
        assert!(lo > 0.0 && lo <= hi, "{key}");
    }
    // Measured: path RMS 5.6-7.7 m, path max 19.7-30.8 m, altitude error 5.1-11.2 m.
    let max_of = |k: &str| v[k]["max"].as_f64().unwrap();
    assert!(max_of("cross_track_rms_m") < 10.0, "{v}");
    assert!(max_of("cross_track_max_m") < 40.0, "{v}");
    assert!(max_of("max_altitude_reference_error_m") < 15.0, "{v}");
}
