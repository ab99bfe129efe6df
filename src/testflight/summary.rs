//! What `mavid testflight --json` prints, as a typed summary with stable keys (SI, radians).

use super::{range, TestFlight};
use crate::dynamics::Sample;
use crate::linear::TrimBrief;
use serde::Serialize;
use std::path::Path;

/// The trim the flight started from.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct StartTrim {
    /// Airspeed (m/s).
    #[serde(rename = "V")]
    pub v: f64,
    /// Altitude (m).
    pub h: f64,
    /// Heading (rad).
    pub psi: f64,
    /// The trimmed attitude, surfaces, throttle and residual (keys flattened in).
    #[serde(flatten)]
    pub trim: TrimBrief,
}

/// Smallest and largest value of a noise-free channel.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Range {
    /// Smallest value (SI).
    pub min: f64,
    /// Largest value (SI).
    pub max: f64,
    /// Whether the channel is an angle (rad), for display in degrees.
    #[serde(skip)]
    pub angle: bool,
}

/// The noise-free ranges: alpha, beta, V, phi, theta, h, thr.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Ranges {
    /// Angle of attack (rad).
    pub alpha: Range,
    /// Sideslip (rad).
    pub beta: Range,
    /// Airspeed (m/s).
    #[serde(rename = "V")]
    pub v: Range,
    /// Bank (rad).
    pub phi: Range,
    /// Pitch (rad).
    pub theta: Range,
    /// Altitude (m).
    pub h: Range,
    /// Throttle (0..1).
    pub thr: Range,
}

impl Ranges {
    /// The ranges by name, in the order alpha, beta, V, phi, theta, h, thr.
    pub fn named(&self) -> [(&'static str, Range); 7] {
        [
            ("alpha", self.alpha),
            ("beta", self.beta),
            ("V", self.v),
            ("phi", self.phi),
            ("theta", self.theta),
            ("h", self.h),
            ("thr", self.thr),
        ]
    }
}

/// What `mavid testflight --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct TestflightSummary {
    /// The truth model's file.
    pub truth: String,
    /// The log written.
    pub out: String,
    /// Rows logged.
    pub rows: usize,
    /// Flight length (s).
    pub duration: f64,
    /// Log rate (Hz).
    pub log_rate: f64,
    /// Plant integration rate (Hz).
    pub plant_rate: f64,
    /// Noise level (1 = the reference sigmas).
    pub noise: f64,
    /// Seed of noise and turbulence.
    pub seed: u64,
    /// Turbulence ("none", "light", "moderate").
    pub turbulence: String,
    /// What the surface columns hold ("positions", "commands").
    pub surfaces: String,
    /// Steady wind n, e, d (m/s).
    pub wind: [f64; 3],
    /// What the log records ("research": vanes; "small-uav": no vanes, IMU biases, GPS).
    pub sensors: &'static str,
    /// The start trim.
    pub trim: StartTrim,
    /// Noise-free ranges.
    pub ranges: Ranges,
}

/// The summary of a test flight of the truth model in `truth`, logged to `out`.
pub fn testflight_summary(truth: &Path, out: &Path, f: &TestFlight) -> TestflightSummary {
    let s = &f.truth;
    let r = |angle: bool, g: fn(&Sample) -> f64| {
        let (min, max) = range(s, g);
        Range { min, max, angle }
    };
    let o = &f.options;
    let tr = &f.trim;
    TestflightSummary {
        truth: truth.display().to_string(),
        out: out.display().to_string(),
        rows: f.samples.len(),
        duration: o.duration,
        log_rate: o.log_rate,
        plant_rate: o.plant_rate,
        noise: o.noise_level,
        seed: o.seed,
        turbulence: format!("{:?}", o.turbulence).to_lowercase(),
        surfaces: format!("{:?}", o.surfaces).to_lowercase(),
        wind: o.wind,
        sensors: match o.sensors {
            super::Sensors::Research => "research",
            super::Sensors::SmallUav => "small-uav",
        },
        trim: StartTrim {
            v: tr.condition.speed,
            h: tr.condition.altitude,
            psi: tr.psi,
            trim: TrimBrief::from(tr),
        },
        ranges: Ranges {
            alpha: r(true, |x| x.alpha),
            beta: r(true, |x| x.beta),
            v: r(false, |x| x.v),
            phi: r(true, |x| x.phi),
            theta: r(true, |x| x.theta),
            h: r(false, |x| -x.d),
            thr: r(false, |x| x.surfaces.thr),
        },
    }
}
