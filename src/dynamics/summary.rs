//! What `mavid simulate --json` prints, as a typed summary with stable keys (SI, radians).

use super::simulate::{Sample, SimResult};
use serde::Serialize;
use std::path::Path;

/// The last sample's state.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct FinalState {
    /// Time (s).
    pub t: f64,
    /// Airspeed (m/s).
    #[serde(rename = "V")]
    pub v: f64,
    /// Angle of attack (rad).
    pub alpha: f64,
    /// Sideslip (rad).
    pub beta: f64,
    /// Roll rate (rad/s).
    pub p: f64,
    /// Pitch rate (rad/s).
    pub q: f64,
    /// Yaw rate (rad/s).
    pub r: f64,
    /// Bank (rad).
    pub phi: f64,
    /// Pitch (rad).
    pub theta: f64,
    /// Heading (rad).
    pub psi: f64,
    /// North (m).
    pub n: f64,
    /// East (m).
    pub e: f64,
    /// Down (m).
    pub d: f64,
    /// Altitude, -d (m).
    pub h: f64,
}

impl From<&Sample> for FinalState {
    fn from(s: &Sample) -> FinalState {
        FinalState {
            t: s.t,
            v: s.v,
            alpha: s.alpha,
            beta: s.beta,
            p: s.p,
            q: s.q,
            r: s.r,
            phi: s.phi,
            theta: s.theta,
            psi: s.psi,
            n: s.n,
            e: s.e,
            d: s.d,
            h: -s.d,
        }
    }
}

/// What `mavid simulate --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct SimulateSummary {
    /// The aircraft file.
    pub aircraft: String,
    /// The CSV written, if any.
    pub out: Option<String>,
    /// Simulated time (s).
    pub duration: f64,
    /// Integration steps.
    pub steps: usize,
    /// Step (s).
    pub dt: f64,
    /// Output samples.
    pub samples: usize,
    /// Smallest angle of attack (rad).
    pub alpha_min: f64,
    /// Largest angle of attack (rad).
    pub alpha_max: f64,
    /// The last sample.
    #[serde(rename = "final")]
    pub final_state: FinalState,
}

/// The summary of a simulation of `aircraft` at step `dt` (s), written to `out` if given.
pub fn simulate_summary(
    aircraft: &Path,
    out: Option<&Path>,
    res: &SimResult,
    dt: f64,
) -> SimulateSummary {
    let last = res.samples.last().copied().unwrap_or_default();
    let (alpha_min, alpha_max) = res
        .samples
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            (lo.min(s.alpha), hi.max(s.alpha))
        });
    SimulateSummary {
        aircraft: aircraft.display().to_string(),
        out: out.map(|p| p.display().to_string()),
        duration: res.duration,
        steps: res.steps,
        dt,
        samples: res.samples.len(),
        alpha_min,
        alpha_max,
        final_state: (&last).into(),
    }
}
