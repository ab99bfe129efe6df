//! Path-following guidance on a tight, windy mission: `missions/avcaaf_tight_triangle.toml`
//! (15 m capture radii, waypoints at 95-110 m, light turbulence) flown by the AVCAAF truth
//! model with a 3.2 m/s wind from four directions and two seeds, with the shipped gains and
//! with the gains `fly` designs for the truth model at the mission's start.

use mavid::closed_loop::{design, fly, Choices, FlightOptions, FlightResult, Gains, Law, Mission};
use mavid::dynamics::Plant;
use mavid::environment::Atmosphere;
use mavid::model::Aircraft;
use std::path::Path;

/// Steady wind speed of the sweep (m/s).
const WIND: f64 = 3.2;
/// Directions the wind blows toward (deg from north) and the seeds of the sweep.
const DIRECTIONS: [f64; 4] = [0.0, 90.0, 180.0, 270.0];
const SEEDS: [u64; 2] = [7, 4];
/// Bounds every flight of the sweep keeps (m): distance from the path (RMS) and altitude
/// error from the reference (max). The worst flights measured: 8.3 m RMS (seed 7, wind toward
/// 0 deg), 7.9 m altitude (seed 4, wind toward 90 deg).
const PATH_RMS_MAX: f64 = 10.0;
const ALTITUDE_ERROR_MAX: f64 = 10.0;

fn truth() -> (Aircraft, Plant) {
    let (a, _) = mavid::model::load(Path::new("flight_logs/avcaaf/avcaaf_truth.toml")).unwrap();
    let plant = Plant::new(&a, Atmosphere::Standard1976);
    (a, plant)
}

fn mission(direction_deg: f64, seed: u64) -> Mission {
    let text = std::fs::read_to_string("missions/avcaaf_tight_triangle.toml").unwrap();
    let mut m = Mission::parse(&text).unwrap();
    let d = direction_deg.to_radians();
    m.wind.north = WIND * d.cos();
    m.wind.east = WIND * d.sin();
    m.seed = Some(seed);
    m
}

fn sweep(a: &Aircraft, plant: &Plant, gains: &Gains, label: &str) -> Vec<FlightResult> {
    let opts = FlightOptions {
        record_every: 0,
        ..FlightOptions::default()
    };
    let mut out = Vec::new();
    for dir in DIRECTIONS {
        for seed in SEEDS {
            let r = fly(a, plant, &mission(dir, seed), gains, &opts).unwrap();
            println!(
                "| {label} | {dir} | {seed} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} |",
                r.laps_completed,
                r.waypoints_reached,
                r.max_altitude_reference_error,
                r.max_altitude_error,
                r.cross_track_path_rms,
                r.cross_track_path_max
            );
            out.push(r);
        }
    }
    out
}

fn assert_every_lap(results: &[FlightResult], label: &str) {
    for (i, r) in results.iter().enumerate() {
        let case = format!("{label}, case {i}");
        assert!(r.success && !r.crashed, "{case}: {r:?}");
        assert_eq!((r.laps_completed, r.waypoints_reached), (2, 6), "{case}");
        assert!(
            r.cross_track_path_rms < PATH_RMS_MAX,
            "{case}: {}",
            r.cross_track_path_rms
        );
        assert!(
            r.max_altitude_reference_error < ALTITUDE_ERROR_MAX,
            "{case}: {}",
            r.max_altitude_reference_error
        );
    }
}

#[test]
fn tight_triangle_flies_every_lap_in_wind_from_every_direction_shipped_gains() {
    let (a, plant) = truth();
    let text = std::fs::read_to_string("gains/avcaaf.toml").unwrap();
    let gains = Gains::from_toml(&text).unwrap();
    assert_every_lap(&sweep(&a, &plant, &gains, "shipped"), "shipped");
}

#[test]
fn tight_triangle_flies_every_lap_in_wind_from_every_direction_designed_gains() {
    let (a, plant) = truth();
    let m = mission(0.0, 7);
    let d = design(
        &a,
        &plant,
        m.start.speed,
        m.start.altitude,
        &Choices::default(),
    )
    .unwrap();
    assert_every_lap(&sweep(&a, &plant, &d.gains, "designed"), "designed");
}

#[test]
fn heading_law_misses_the_tight_triangle() {
    // The thesis' heading-to-waypoint law on the same mission (wind toward east, seed 7):
    // it overshoots the 15 m circles after each turn and orbits them.
    let (a, plant) = truth();
    let text = std::fs::read_to_string("gains/avcaaf.toml").unwrap();
    let gains = Gains::from_toml(&text).unwrap();
    let mut m = mission(90.0, 7);
    m.guidance.law = Law::Heading;
    let opts = FlightOptions {
        record_every: 0,
        ..FlightOptions::default()
    };
    let r = fly(&a, &plant, &m, &gains, &opts).unwrap();
    assert!(!r.success && r.laps_completed < 2, "{r:?}");
    assert!(
        r.cross_track_path_rms > 2.0 * PATH_RMS_MAX,
        "{}",
        r.cross_track_path_rms
    );
}

#[test]
fn fly_json_reports_the_path_and_reference_figures() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mavid"))
        .args(["fly", "flight_logs/avcaaf/avcaaf_truth.toml"])
        .args(["--mission", "missions/avcaaf_tight_triangle.toml"])
        .args(["--gains", "gains/avcaaf.toml", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["laps_completed"], 2);
    for k in [
        "cross_track_rms_m",
        "cross_track_max_m",
        "max_altitude_reference_error_m",
        "cross_track_rms",
        "max_altitude_error",
    ] {
        assert!(v[k].is_number(), "{k}");
    }
    assert!(v["cross_track_rms_m"].as_f64().unwrap() < PATH_RMS_MAX);
}
