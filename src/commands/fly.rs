//! `mavid fly AIRCRAFT --mission M.toml [--gains G.toml] [--out track.csv] [--json]
//! [--monte-carlo N --seed S] [--design-gains OUT.toml]`

use super::trim::load_aircraft;
use super::{g6, print_json, table, unusable, Status};
use crate::atmosphere::Atmosphere;
use crate::closed_loop::controller::Gains;
use crate::closed_loop::design::{design, gains_toml, Choices};
use crate::closed_loop::mission::{Mission, Turbulence};
use crate::closed_loop::rng::Rng;
use crate::closed_loop::sensors::Noise;
use crate::closed_loop::{fly, FlightOptions, FlightResult};
use crate::dynamics::Plant;
use crate::model::Aircraft;
use clap::Args;
use rayon::prelude::*;
use serde_json::json;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Fly a waypoint mission closed-loop: the AVCAAF camera/GPS/altimeter, servos and autopilot,
/// trimmed at the mission's start. Exit 0 when every lap is flown without a crash (in Monte
/// Carlo: every run), 1 otherwise, 2 unusable input.
#[derive(Debug, Args)]
pub struct FlyArgs {
    /// Aircraft file (mavid-aircraft TOML).
    pub aircraft: PathBuf,
    /// Mission file (TOML: laps, [start], [[waypoint]], optional [wind] and seed).
    #[arg(long, required_unless_present = "design_gains")]
    pub mission: Option<PathBuf>,
    /// Gains file (mavid-gains TOML); without it the gains are designed for this aircraft at
    /// the start condition.
    #[arg(long)]
    pub gains: Option<PathBuf>,
    /// Design gains from the linearized model (at 13 m/s, 50 m, or the mission's start) and
    /// write them to this file.
    #[arg(long)]
    pub design_gains: Option<PathBuf>,
    /// Write the track (CSV) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Run this many dispersed flights in parallel (parameters by their sigmas, wind,
    /// turbulence, sensor noise).
    #[arg(long)]
    pub monte_carlo: Option<usize>,
    /// Seed of the Monte Carlo dispersions (and of the flight when the mission has none).
    #[arg(long)]
    pub seed: Option<u64>,
}

pub fn run(a: &FlyArgs) -> Status {
    let aircraft = match load_aircraft(&a.aircraft) {
        Ok(x) => x,
        Err(s) => return s,
    };
    let plant = Plant::new(&aircraft, Atmosphere::Standard1976);
    let mission = match &a.mission {
        None => None,
        Some(p) => match std::fs::read_to_string(p)
            .map_err(|e| e.to_string())
            .and_then(|t| Mission::parse(&t))
        {
            Ok(mut m) => {
                if let Some(s) = a.seed {
                    m.seed = Some(s);
                }
                Some(m)
            }
            Err(e) => return unusable(format!("{}: {e}", p.display())),
        },
    };
    let (speed, altitude) = mission
        .as_ref()
        .map_or((13.0, 50.0), |m| (m.start.speed, m.start.altitude));
    let gains = if let Some(p) = &a.gains {
        match std::fs::read_to_string(p)
            .map_err(|e| e.to_string())
            .and_then(|t| Gains::from_toml(&t))
        {
            Ok(g) => g,
            Err(e) => return unusable(format!("{}: {e}", p.display())),
        }
    } else {
        let d = match design(&aircraft, &plant, speed, altitude, &Choices::default()) {
            Ok(d) => d,
            Err(e) => return unusable(e),
        };
        if let Some(out) = &a.design_gains {
            if let Err(e) = std::fs::write(out, gains_toml(&d, &aircraft.name)) {
                return unusable(format!("{}: {e}", out.display()));
            }
            eprintln!("mavid: gains written to {}", out.display());
            for (re, im) in &d.eigenvalues {
                eprintln!("  closed-loop eigenvalue {} {:+}i", g6(*re), g6(*im));
            }
        }
        d.gains
    };
    let Some(mission) = mission else {
        return Status::Success;
    };
    let opts = FlightOptions {
        record_every: if a.out.is_some() { 5 } else { 0 },
        ..FlightOptions::default()
    };
    if let Some(n) = a.monte_carlo {
        return monte_carlo(&aircraft, &mission, &gains, n, a.seed.unwrap_or(1), a.json);
    }
    let r = match fly(&aircraft, &plant, &mission, &gains, &opts) {
        Ok(r) => r,
        Err(e) => return unusable(e),
    };
    if let Some(out) = &a.out {
        if let Err(e) = write_track(out, &r) {
            return unusable(format!("{}: {e}", out.display()));
        }
    }
    if a.json {
        print_json(&json!({
            "waypoints_reached": r.waypoints_reached,
            "laps_completed": r.laps_completed,
            "max_altitude_error": r.max_altitude_error,
            "crashed": r.crashed,
            "success": r.success,
            "flight_time": r.flight_time,
            "miss_distances": r.miss_distances,
            "miss_distance": Quantiles::of(r.miss_distances.clone()).json(),
            "capture_distances": r.capture_distances,
            "cross_track_max": r.cross_track_max,
            "cross_track": Quantiles::of(r.cross_track_max.clone()).json(),
            "cross_track_rms": r.cross_track_rms,
        }));
    } else {
        print!(
            "{}",
            table(
                &["quantity", "value"],
                &[
                    vec!["waypoints reached".into(), r.waypoints_reached.to_string()],
                    vec![
                        "laps completed".into(),
                        format!("{} of {}", r.laps_completed, mission.laps)
                    ],
                    vec!["max altitude error (m)".into(), g6(r.max_altitude_error)],
                    vec!["crashed".into(), r.crashed.to_string()],
                    vec![
                        "miss distance, closest approach per pass (m)".into(),
                        Quantiles::of(r.miss_distances.clone()).human()
                    ],
                    vec![
                        "largest cross-track error per leg (m)".into(),
                        Quantiles::of(r.cross_track_max.clone()).human()
                    ],
                    vec!["cross-track rms (m)".into(), g6(r.cross_track_rms)],
                    vec!["flight time (s)".into(), g6(r.flight_time)],
                ]
            )
        );
    }
    if r.success {
        Status::Success
    } else {
        Status::Failed
    }
}

/// Writes the track CSV (`t,n,e,h,V,phi,theta,psi,pitch_percentage,altimeter,de_l,de_r,waypoint`).
pub fn write_track(path: &PathBuf, r: &FlightResult) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        f,
        "t,n,e,h,V,phi,theta,psi,pitch_percentage,altimeter,de_l,de_r,waypoint"
    )?;
    for s in &r.track {
        writeln!(
            f,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            s.t,
            s.n,
            s.e,
            s.h,
            s.v,
            s.phi,
            s.theta,
            s.psi,
            s.pitch_percentage,
            s.altimeter,
            s.de_l,
            s.de_r,
            s.waypoint
        )?;
    }
    f.flush()
}

/// One dispersed case: every aero term with a sigma drawn from N(value, sigma); a steady wind
/// of up to 3 m/s from a random direction; light turbulence; sensor noise (pitch percentage
/// 0.01, roll 1 deg, GPS 2 m, altimeter 0.5 m).
pub fn dispersed(
    aircraft: &Aircraft,
    mission: &Mission,
    seed: u64,
) -> (Aircraft, Mission, FlightOptions) {
    let mut rng = Rng::new(seed);
    let mut a = aircraft.clone();
    for t in a.aero.iter_mut() {
        if let Some(s) = t.sigma {
            t.value += s * rng.normal();
        }
    }
    let mut m = mission.clone();
    let w = 3.0 * rng.uniform();
    let dir = std::f64::consts::TAU * rng.uniform();
    m.wind.north += w * dir.cos();
    m.wind.east += w * dir.sin();
    if m.wind.turbulence == Turbulence::None {
        m.wind.turbulence = Turbulence::Light;
    }
    m.seed = Some(rng.next_u64());
    let opts = FlightOptions {
        noise: Noise {
            pitch_percentage: 0.01,
            roll: 1f64.to_radians(),
            gps: 2.0,
            altimeter: 0.5,
        },
        record_every: 0,
        ..FlightOptions::default()
    };
    (a, m, opts)
}

fn monte_carlo(
    aircraft: &Aircraft,
    mission: &Mission,
    gains: &Gains,
    n: usize,
    seed: u64,
    json_out: bool,
) -> Status {
    let done = AtomicUsize::new(0);
    let results: Vec<Result<FlightResult, String>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let (a, m, o) = dispersed(
                aircraft,
                mission,
                seed.wrapping_mul(1_000_003).wrapping_add(i as u64),
            );
            let plant = Plant::new(&a, Atmosphere::Standard1976);
            let r = fly(&a, &plant, &m, gains, &o);
            let k = done.fetch_add(1, Ordering::Relaxed) + 1;
            let bar = 30 * k / n.max(1);
            eprint!("\r[{}{}] {k}/{n}", "#".repeat(bar), " ".repeat(30 - bar));
            r
        })
        .collect();
    eprintln!();
    let ok: Vec<&FlightResult> = results.iter().filter_map(|r| r.as_ref().ok()).collect();
    let untrimmed = n - ok.len();
    let successes = ok.iter().filter(|r| r.success).count();
    let pool = |f: &dyn Fn(&FlightResult) -> &Vec<f64>| {
        Quantiles::of(ok.iter().flat_map(|r| f(r).iter().cloned()).collect())
    };
    let miss = pool(&|r| &r.miss_distances);
    let capture = pool(&|r| &r.capture_distances);
    let xt = pool(&|r| &r.cross_track_max);
    let rate = successes as f64 / n.max(1) as f64;
    if json_out {
        print_json(&json!({
            "runs": n,
            "successes": successes,
            "success_rate": rate,
            "untrimmable": untrimmed,
            "crashes": ok.iter().filter(|r| r.crashed).count(),
            "miss_distance": miss.json(),
            "capture_distance": capture.json(),
            "cross_track": xt.json(),
        }));
    } else {
        println!("success rate {successes}/{n} ({:.1} %)", 100.0 * rate);
        println!(
            "miss distance, closest approach to each waypoint per pass (m): {}",
            miss.human()
        );
        println!("largest cross-track error of each leg (m): {}", xt.human());
    }
    if successes == n {
        Status::Success
    } else {
        Status::Failed
    }
}

/// Quantiles of a sample (NaN when empty): nearest rank on the sorted values.
#[derive(Debug, Clone)]
pub struct Quantiles(Vec<f64>);

impl Quantiles {
    pub fn of(mut v: Vec<f64>) -> Quantiles {
        v.retain(|x| x.is_finite());
        v.sort_by(f64::total_cmp);
        Quantiles(v)
    }

    pub fn q(&self, p: f64) -> f64 {
        let v = &self.0;
        if v.is_empty() {
            f64::NAN
        } else {
            v[((v.len() - 1) as f64 * p).round() as usize]
        }
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// `{n, min, median, p50, p90, p95, p99, max}` (p50 is the median, kept for old readers).
    pub fn json(&self) -> serde_json::Value {
        json!({
            "n": self.len(),
            "min": self.q(0.0),
            "median": self.q(0.5),
            "p50": self.q(0.5),
            "p90": self.q(0.9),
            "p95": self.q(0.95),
            "p99": self.q(0.99),
            "max": self.q(1.0),
        })
    }

    pub fn human(&self) -> String {
        format!(
            "median {} p95 {} max {} (n = {})",
            g6(self.q(0.5)),
            g6(self.q(0.95)),
            g6(self.q(1.0)),
            self.len()
        )
    }
}
