//! Path-following guidance on a tight, windy mission: `missions/avcaaf_tight_triangle.toml`
//! (15 m capture radii, waypoints at 95-110 m, light turbulence) flown by the AVCAAF truth
//! model with a 3.2 and a 4.0 m/s wind from four directions and two seeds, with the shipped
//! gains and with the gains `fly` designs for the truth model at the mission's start.

use mavid::closed_loop::{design, fly, Choices, FlightOptions, FlightResult, Gains, Law, Mission};
use mavid::dynamics::Plant;
use mavid::environment::Atmosphere;
use mavid::model::Aircraft;
use std::path::Path;

/// Steady wind speeds of the sweep (m/s).
const WINDS: [f64; 2] = [3.2, 4.0];
/// Directions the wind blows toward (deg from north) and the seeds of the sweep.
const DIRECTIONS: [f64; 4] = [0.0, 90.0, 180.0, 270.0];
const SEEDS: [u64; 2] = [7, 4];
/// Bounds every flight of the sweep keeps (m): distance from the path (RMS) and altitude
/// error from the reference (max). The worst flights measured: 8.4 m RMS (seed 7, 3.2 m/s
/// toward 0 deg), 6.6 m altitude (seed 4, 4.0 m/s toward 90 and 180 deg).
const PATH_RMS_MAX: f64 = 10.0;
const ALTITUDE_ERROR_MAX: f64 = 10.0;

fn truth() -> (Aircraft, Plant) {
    let (a, _) = mavid::model::load(Path::new("flight_logs/avcaaf/avcaaf_truth.toml")).unwrap();
    let plant = Plant::new(&a, Atmosphere::Standard1976);
    (a, plant)
}

fn mission(speed: f64, direction_deg: f64, seed: u64) -> Mission {
    let text = std::fs::read_to_string("missions/avcaaf_tight_triangle.toml").unwrap();
    let mut m = Mission::parse(&text).unwrap();
    let d = direction_deg.to_radians();
    m.wind.north = speed * d.cos();
    m.wind.east = speed * d.sin();
    m.seed = Some(seed);
    m
}

fn sweep(a: &Aircraft, plant: &Plant, gains: &Gains, label: &str) -> Vec<FlightResult> {
    let opts = FlightOptions {
        record_every: 0,
        ..FlightOptions::default()
    };
    let mut out = Vec::new();
    for wind in WINDS {
        for dir in DIRECTIONS {
            for seed in SEEDS {
                let r = fly(a, plant, &mission(wind, dir, seed), gains, &opts).unwrap();
                println!(
                    "| {label} | {wind} | {dir} | {seed} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} |",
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
    let m = mission(WINDS[0], 0.0, 7);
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
    let mut m = mission(WINDS[0], 90.0, 7);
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
    let dir = tempfile::tempdir().unwrap();
    let track = dir.path().join("track.csv");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mavid"))
        .args(["fly", "flight_logs/avcaaf/avcaaf_truth.toml"])
        .args(["--mission", "missions/avcaaf_tight_triangle.toml"])
        .args(["--gains", "gains/avcaaf.toml", "--json", "--out"])
        .arg(&track)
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
    track_wind_is_the_missions_wind_with_light_turbulence(&track);
}

/// The track's wind columns over the tight triangle (3.2 m/s toward east, light turbulence):
/// the vertical gust's standard deviation is light Dryden turbulence's sigma_w = 0.1 W20 =
/// 0.77 m/s (MIL-F-8785C, W20 15 kt) and the east wind's mean the steady 3.2 m/s. The record
/// is short (about 70 s, 900 m: some 9 vertical and 2 longitudinal scale lengths at 100 m), so
/// the bounds are wide: sigma_w within 30%, the mean within sigma_u (1.2 m/s) of the wind.
fn track_wind_is_the_missions_wind_with_light_turbulence(track: &std::path::Path) {
    let csv = std::fs::read_to_string(track).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (e, d) = (col("wind_e"), col("wind_d"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let n = rows.len() as f64;
    let mean = |k: usize| rows.iter().map(|r| r[k]).sum::<f64>() / n;
    let (mean_e, mean_d) = (mean(e), mean(d));
    let sd_d = (rows.iter().map(|r| (r[d] - mean_d).powi(2)).sum::<f64>() / n).sqrt();
    assert!((sd_d - 0.77).abs() < 0.3 * 0.77, "vertical gust sd {sd_d}");
    assert!((mean_e - 3.2).abs() < 1.2, "mean east wind {mean_e}");
}

/// The airspeed with the altitude-only loops (the design with `energy_weight = 0` and no
/// climb-rate term) and with the energy split, on the flight where it runs away: seed 11,
/// 3.2 m/s toward 180 deg. Holding its altitude on the altitude error alone, the aircraft
/// speeds up in the second lap until its 30 deg turns (radius V^2 / (g tan 30 deg): 30 m at
/// 13 m/s, 68 m at 19.7 m/s) no longer fit the legs; with the throttle on the total energy
/// and the pitch on the balance the airspeed stays near the trim's 13 m/s. Measured, mean
/// airspeed over the second half: 17.2 m/s (path RMS 13.9 m) against 13.6 m/s (5.2 m).
#[test]
fn the_energy_split_holds_the_airspeed_the_altitude_loops_let_run_away() {
    let (a, plant) = truth();
    let m = mission(WINDS[0], 180.0, 11);
    let designed = |ch: &Choices| {
        design(&a, &plant, m.start.speed, m.start.altitude, ch)
            .unwrap()
            .gains
    };
    let altitude_only = Choices {
        energy_weight: 0.0,
        climb_rate_lead: 0.0,
        ..Choices::default()
    };
    let opts = FlightOptions {
        record_every: 5,
        ..FlightOptions::default()
    };
    // Mean airspeed over the second half of the flight, and the distance from the path.
    let flown = |g: &Gains| {
        let r = fly(&a, &plant, &m, g, &opts).unwrap();
        let late = &r.track[r.track.len() / 2..];
        let v = late.iter().map(|s| s.v).sum::<f64>() / late.len() as f64;
        println!(
            "mean airspeed {v:.2} m/s, path RMS {:.2} m",
            r.cross_track_path_rms
        );
        (v, r.cross_track_path_rms)
    };
    let (v_alt, rms_alt) = flown(&designed(&altitude_only));
    let (v_energy, rms_energy) = flown(&designed(&Choices::default()));
    assert!(v_alt > 16.0 && rms_alt > PATH_RMS_MAX, "{v_alt} {rms_alt}");
    assert!(
        (v_energy - 13.0).abs() < 1.0 && rms_energy < PATH_RMS_MAX,
        "{v_energy} {rms_energy}"
    );
}
