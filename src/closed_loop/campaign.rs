//! What a flight or a Monte Carlo campaign of flights leaves: the track CSV, the dispersed
//! cases of a campaign, and quantiles of the figures pooled over its runs.

use super::mission::{Mission, Turbulence};
use super::sensors::Noise;
use super::{FlightOptions, FlightResult};
use crate::format::g6;
use crate::model::Aircraft;
use crate::numerics::rng::Rng;
use serde_json::json;
use std::io::Write;
use std::path::Path;

/// Writes the track CSV (`t,n,e,h,V,phi,theta,psi,pitch_percentage,altimeter,de_l,de_r,waypoint`)
/// atomically ([`crate::io::write_atomic`]): a failed write leaves the old file as it was.
pub fn write_track(path: &Path, r: &FlightResult) -> std::io::Result<()> {
    let mut f = Vec::with_capacity(120 * (r.track.len() + 1));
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
    crate::io::write_atomic(path, &f)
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

/// The figures of one flight that `mavid fly --json` and the pipeline's `fly.json` both report:
/// waypoints, laps, altitude error, crash, success, flight time, and the quantiles of the miss
/// distances and of the legs' largest cross-track errors.
pub fn flight_figures(r: &FlightResult) -> serde_json::Map<String, serde_json::Value> {
    let v = json!({
        "waypoints_reached": r.waypoints_reached,
        "laps_completed": r.laps_completed,
        "max_altitude_error": r.max_altitude_error,
        "crashed": r.crashed,
        "success": r.success,
        "flight_time": r.flight_time,
        "miss_distance": Quantiles::of(r.miss_distances.clone()).json(),
        "cross_track": Quantiles::of(r.cross_track_max.clone()).json(),
        "cross_track_rms": r.cross_track_rms,
    });
    match v {
        serde_json::Value::Object(m) => m,
        _ => unreachable!("json! of an object literal"),
    }
}
