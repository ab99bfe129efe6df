//! What a flight or a Monte Carlo campaign of flights leaves: the track CSV, the dispersed
//! cases of a campaign, and quantiles of the figures pooled over its runs.

use super::mission::Mission;
use super::monte_carlo::RunRecord;
use super::sensors::Noise;
use super::{FlightOptions, FlightResult};
use crate::environment::Turbulence;
use crate::format::g6;
use crate::model::Aircraft;
use crate::numerics::rng::Rng;
use serde::Serialize;
use std::io::Write;
use std::path::Path;

/// Writes the track CSV
/// (`t,n,e,h,V,phi,theta,psi,pitch_percentage,altimeter,de_l,de_r,waypoint,h_ref,path_distance,thr,wind_n,wind_e,wind_d`)
/// through [`crate::io::write_output`]: atomic (a failed write leaves the old file as it was),
/// an existing file replaced only with `force`.
pub fn write_track(
    path: &Path,
    r: &FlightResult,
    force: bool,
) -> Result<(), crate::io::OutputError> {
    crate::io::write_output_with(path, force, |f| track_csv(f, r))
}

/// The track CSV of `r` into `f`.
fn track_csv(f: &mut dyn Write, r: &FlightResult) -> std::io::Result<()> {
    writeln!(
        f,
        "t,n,e,h,V,phi,theta,psi,pitch_percentage,altimeter,de_l,de_r,waypoint,h_ref,path_distance,thr,wind_n,wind_e,wind_d"
    )?;
    for s in &r.track {
        writeln!(
            f,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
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
            s.waypoint,
            s.h_ref,
            s.path_distance,
            s.thr,
            s.wind[0],
            s.wind[1],
            s.wind[2]
        )?;
    }
    Ok(())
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
    /// The quantiles of the finite values of `v` (NaN and infinities dropped).
    pub fn of(mut v: Vec<f64>) -> Quantiles {
        v.retain(|x| x.is_finite());
        v.sort_by(f64::total_cmp);
        Quantiles(v)
    }

    /// The `p` quantile (p in 0..1: 0 the minimum, 1 the maximum), the value at rank
    /// round((n - 1) p); NaN when there are no values.
    pub fn q(&self, p: f64) -> f64 {
        let v = &self.0;
        if v.is_empty() {
            f64::NAN
        } else {
            v[((v.len() - 1) as f64 * p).round() as usize]
        }
    }

    /// Number of finite values.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether there is no finite value.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The quantiles' summary.
    pub fn summary(&self) -> QuantileSummary {
        QuantileSummary {
            n: self.len(),
            min: self.q(0.0),
            median: self.q(0.5),
            p50: self.q(0.5),
            p90: self.q(0.9),
            p95: self.q(0.95),
            p99: self.q(0.99),
            max: self.q(1.0),
        }
    }

    /// One line for people: median, 95th percentile, maximum and count.
    pub fn human(&self) -> String {
        self.summary().human()
    }
}

/// Quantiles of a sample, in the sample's units (NaN, which JSON shows as null, when empty).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct QuantileSummary {
    /// Sample size.
    pub n: usize,
    /// Smallest value.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// The median again (for readers of the older key).
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest value.
    pub max: f64,
}

impl QuantileSummary {
    /// "median M p95 P max X (n = N)".
    pub fn human(&self) -> String {
        format!(
            "median {} p95 {} max {} (n = {})",
            g6(self.median),
            g6(self.p95),
            g6(self.max),
            self.n
        )
    }
}

/// The figures of one flight that `mavid fly --json` and the pipeline's `fly.json` both report:
/// waypoints, laps, altitude error (m), crash, success, flight time (s), and the quantiles of
/// the miss distances and of the legs' largest cross-track errors (m).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct FlightFigures {
    /// Waypoints reached.
    pub waypoints_reached: usize,
    /// Laps completed.
    pub laps_completed: u32,
    /// Largest altitude error (m).
    pub max_altitude_error: f64,
    /// The flight ended in the ground.
    pub crashed: bool,
    /// Every lap flown without a crash.
    pub success: bool,
    /// Flight time (s).
    pub flight_time: f64,
    /// Closest approach to each waypoint per pass (m).
    pub miss_distance: QuantileSummary,
    /// Largest cross-track error of each leg (m).
    pub cross_track: QuantileSummary,
    /// RMS cross-track error (m).
    pub cross_track_rms: f64,
    /// RMS distance from the mission's path over the whole flight (m;
    /// [`FlightResult::cross_track_path_rms`]).
    pub cross_track_rms_m: f64,
    /// Largest distance from the mission's path over the whole flight (m).
    pub cross_track_max_m: f64,
    /// Largest |h - altitude reference| (m; [`FlightResult::max_altitude_reference_error`]).
    pub max_altitude_reference_error_m: f64,
}

/// The figures of `r`.
pub fn flight_figures(r: &FlightResult) -> FlightFigures {
    FlightFigures {
        waypoints_reached: r.waypoints_reached,
        laps_completed: r.laps_completed,
        max_altitude_error: r.max_altitude_error,
        crashed: r.crashed,
        success: r.success,
        flight_time: r.flight_time,
        miss_distance: Quantiles::of(r.miss_distances.clone()).summary(),
        cross_track: Quantiles::of(r.cross_track_max.clone()).summary(),
        cross_track_rms: r.cross_track_rms,
        cross_track_rms_m: r.cross_track_path_rms,
        cross_track_max_m: r.cross_track_path_max,
        max_altitude_reference_error_m: r.max_altitude_reference_error,
    }
}

/// What `mavid fly --json` prints for one flight: its figures and the raw distances (m).
#[derive(Debug, Clone, Serialize)]
pub struct FlySummary<'a> {
    /// The flight's figures.
    #[serde(flatten)]
    pub figures: FlightFigures,
    /// Closest approach to each waypoint per pass (m).
    pub miss_distances: &'a [f64],
    /// Distance at which each waypoint was captured (m).
    pub capture_distances: &'a [f64],
    /// Largest cross-track error of each leg (m).
    pub cross_track_max: &'a [f64],
}

/// The summary of `r`.
pub fn fly_summary(r: &FlightResult) -> FlySummary<'_> {
    FlySummary {
        figures: flight_figures(r),
        miss_distances: &r.miss_distances,
        capture_distances: &r.capture_distances,
        cross_track_max: &r.cross_track_max,
    }
}

/// One mission's entry in the pipeline's `fly.json`.
#[derive(Debug, Clone, Serialize)]
pub struct MissionFlight {
    /// The flight's figures.
    #[serde(flatten)]
    pub figures: FlightFigures,
    /// The mission file.
    pub mission: String,
    /// The aircraft flown.
    pub aircraft: String,
}

/// What `mavid fly --monte-carlo N --json` prints: success counts and the distances (m) pooled
/// over the runs that trimmed.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct CampaignSummary {
    /// Runs asked.
    pub runs: usize,
    /// Runs flown to the end without a crash.
    pub successes: usize,
    /// successes / runs.
    pub success_rate: f64,
    /// Runs whose dispersed aircraft did not trim.
    pub untrimmable: usize,
    /// Runs that crashed.
    pub crashes: usize,
    /// Closest approach to each waypoint per pass (m).
    pub miss_distance: QuantileSummary,
    /// Distance at which each waypoint was captured (m).
    pub capture_distance: QuantileSummary,
    /// Largest cross-track error of each leg (m).
    pub cross_track: QuantileSummary,
    /// Each run's RMS distance from the mission's path (m;
    /// [`FlightResult::cross_track_path_rms`]).
    pub cross_track_rms_m: QuantileSummary,
    /// Each run's largest distance from the mission's path (m).
    pub cross_track_max_m: QuantileSummary,
    /// Each run's largest |h - altitude reference| (m;
    /// [`FlightResult::max_altitude_reference_error`]).
    pub max_altitude_reference_error_m: QuantileSummary,
}

/// The summary of a campaign's runs ([`super::monte_carlo::RunRecord`]s: the whole campaign's,
/// or the shards' pooled by [`super::monte_carlo::merge`]).
pub fn campaign_summary(runs: &[RunRecord]) -> CampaignSummary {
    let n = runs.len();
    let ok: Vec<&RunRecord> = runs.iter().filter(|r| r.error.is_none()).collect();
    let successes = ok.iter().filter(|r| r.success).count();
    let pool = |f: fn(&RunRecord) -> &Vec<f64>| {
        Quantiles::of(ok.iter().flat_map(|r| f(r).iter().cloned()).collect()).summary()
    };
    let per_run = |f: fn(&RunRecord) -> Option<f64>| {
        Quantiles::of(ok.iter().filter_map(|r| f(r)).collect()).summary()
    };
    CampaignSummary {
        runs: n,
        successes,
        success_rate: successes as f64 / n.max(1) as f64,
        untrimmable: n - ok.len(),
        crashes: ok.iter().filter(|r| r.crashed).count(),
        miss_distance: pool(|r| &r.miss_distances),
        capture_distance: pool(|r| &r.capture_distances),
        cross_track: pool(|r| &r.cross_track_max),
        cross_track_rms_m: per_run(|r| r.cross_track_rms_m),
        cross_track_max_m: per_run(|r| r.cross_track_max_m),
        max_altitude_reference_error_m: per_run(|r| r.max_altitude_reference_error_m),
    }
}
