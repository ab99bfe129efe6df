//! How gusty a log's air was, from its own columns: the wind history is the
//! inertial velocity minus the air-relative velocity rotated to NED (the kinematic
//! compatibility residual of the velocity). A steady or slowly changing wind leaves it nearly
//! constant; gusts make it vary. Its variation about a running mean (over
//! [`TREND_WINDOW`], which keeps a slowly turning or changing wind out), averaged over
//! [`NOISE_WINDOW`] (which keeps the sensors' white noise out), is the gust level.

use crate::ingest::FlightLog;
use nalgebra::{Rotation3, Vector3};

/// Gust level (m/s RMS, the largest NED component) from which a log counts as turbulent:
/// 0.003-0.015 m/s on the still-air and steady-wind logs of flight_logs/avcaaf (sensor
/// noise), 0.12-0.42 m/s on the ones in light turbulence.
pub const TURBULENT_GUST_RMS: f64 = 0.05;

/// Length of the running mean the gusts are measured about (s).
pub const TREND_WINDOW: f64 = 10.0;

/// Length of the running mean that averages the sensors' noise away (s).
pub const NOISE_WINDOW: f64 = 0.5;

/// Running mean of `y` over `w` samples, centred (shorter at the ends).
fn running_mean(y: &[f64], w: usize) -> Vec<f64> {
    let mut sum = vec![0.0; y.len() + 1];
    for (i, v) in y.iter().enumerate() {
        sum[i + 1] = sum[i] + v;
    }
    let half = w / 2;
    (0..y.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(y.len()));
            (sum[b] - sum[a]) / (b - a) as f64
        })
        .collect()
}

/// Central difference of `y` over the sample times `t` (one-sided at the ends).
fn derivative(y: &[f64], t: &[f64]) -> Vec<f64> {
    let n = y.len();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            (y[b] - y[a]) / (t[b] - t[a])
        })
        .collect()
}

/// The inertial NED velocity of a log: its vn, ve, vd, or the derivative of n, e, d.
fn inertial_velocity(log: &FlightLog) -> Option<[Vec<f64>; 3]> {
    let get = |c: &str| log.table.get(c).map(<[f64]>::to_vec);
    if let (Some(n), Some(e), Some(d)) = (get("vn"), get("ve"), get("vd")) {
        return Some([n, e, d]);
    }
    let t = log.t();
    let (n, e, d) = (get("n")?, get("e")?, get("d")?);
    Some([derivative(&n, t), derivative(&e, t), derivative(&d, t)])
}

/// The gust level of a log per NED component (m/s RMS, see the module doc); None when it
/// has neither inertial velocity nor position, or no air angles, or too few samples.
pub fn gust_rms(log: &FlightLog) -> Option<[f64; 3]> {
    let t = log.t();
    let n = t.len();
    if n < 10 || !log.has_air_angles() {
        return None;
    }
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    let vi = inertial_velocity(log)?;
    let (v, a, b) = (log.col("V"), log.col("alpha"), log.col("beta"));
    let (phi, th, psi) = (log.col("phi"), log.col("theta"), log.col("psi"));
    let mut wind = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    for i in 0..n {
        let air_body = Vector3::new(
            v[i] * a[i].cos() * b[i].cos(),
            v[i] * b[i].sin(),
            v[i] * a[i].sin() * b[i].cos(),
        );
        let air_ned = Rotation3::from_euler_angles(phi[i], th[i], psi[i]) * air_body;
        for k in 0..3 {
            wind[k][i] = vi[k][i] - air_ned[k];
        }
    }
    let trend = ((TREND_WINDOW / dt).round() as usize).max(1);
    let noise = ((NOISE_WINDOW / dt).round() as usize).max(1);
    let rms = wind.map(|w| {
        let slow = running_mean(&w, trend);
        let gust: Vec<f64> = w.iter().zip(&slow).map(|(a, b)| a - b).collect();
        crate::numerics::rms(&running_mean(&gust, noise))
    });
    rms.iter().all(|v| v.is_finite()).then_some(rms)
}

/// The largest component of [`gust_rms`] (m/s).
pub fn gust_level(log: &FlightLog) -> Option<f64> {
    gust_rms(log).map(|g| g.into_iter().fold(0.0, f64::max))
}
