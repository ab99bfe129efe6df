//! The reconstruction as the `--json` outputs give it (stable keys).

use super::{Reconstruction, Sideslip};
use crate::numerics::rms;
use serde::Serialize;
use std::collections::BTreeMap;

/// IMU biases and the pitot scale factor.
#[derive(Debug, Clone, Serialize)]
pub struct Biases {
    /// Gyro biases x, y, z (rad/s; measured = true + bias).
    pub gyro: [f64; 3],
    /// Accelerometer biases x, y, z (m/s^2).
    pub accel: [f64; 3],
    /// Pitot scale factor (measured airspeed / true airspeed).
    pub pitot_scale: f64,
}

/// `air_data`: what the reconstruction of one log found.
#[derive(Debug, Clone, Serialize)]
pub struct AirDataSummary {
    /// The log.
    pub log: String,
    /// Mean wind over the log, n, e, d (m/s; the air's velocity over the ground).
    pub wind: [f64; 3],
    /// 1-sigma of the mean wind, n, e, d (m/s).
    pub wind_sigma: [f64; 3],
    /// The IMU biases and the pitot scale factor.
    pub biases: Biases,
    /// Their 1-sigma.
    pub biases_sigma: Biases,
    /// Innovation RMS per measured channel (its unit: rad, m/s, m, m/s^2).
    pub rms: BTreeMap<&'static str, f64>,
    /// White-noise level assumed per channel (from the log's second differences).
    pub noise: BTreeMap<&'static str, f64>,
    /// How the sideslip was made observable: "side force" or "prior".
    pub sideslip: &'static str,
    /// CY_beta of the side-force model (1/rad), or the prior's 1-sigma (rad).
    pub sideslip_value: f64,
    /// RMS of the reconstructed alpha's and beta's 1-sigma over the log (rad).
    pub alpha_sigma_rms: f64,
    /// See `alpha_sigma_rms`.
    pub beta_sigma_rms: f64,
    /// How the vertical wind was treated.
    pub vertical_wind: String,
    /// The horizontal wind's random walk (m/s per sqrt(s)): the default, or the faster one of
    /// a log in turbulence.
    pub wind_walk: f64,
}

/// The summary of the reconstruction `r` of log `log`, made with the settings `o`.
pub fn air_data_summary(log: &str, r: &Reconstruction, o: &super::Options) -> AirDataSummary {
    let vertical_sigma = o.vertical_wind_sigma;
    let c = &r.constants;
    let (sideslip, sideslip_value) = match r.sideslip {
        Sideslip::SideForce(cy) => ("side force", cy),
        Sideslip::Prior(s) => ("prior", s),
    };
    AirDataSummary {
        log: log.to_string(),
        wind: c.wind,
        wind_sigma: c.wind_sigma,
        biases: Biases {
            gyro: c.gyro,
            accel: c.accel,
            pitot_scale: c.pitot_scale,
        },
        biases_sigma: Biases {
            gyro: c.gyro_sigma,
            accel: c.accel_sigma,
            pitot_scale: c.pitot_scale_sigma,
        },
        rms: r.rms.iter().copied().collect(),
        noise: r.noise.iter().copied().collect(),
        sideslip,
        sideslip_value,
        alpha_sigma_rms: rms(&r.sigma[1]),
        beta_sigma_rms: rms(&r.sigma[2]),
        vertical_wind: format!(
            "constant, prior 0 +- {vertical_sigma} m/s (a pitot cannot tell it from angle of attack)"
        ),
        wind_walk: o.wind_walk,
    }
}
