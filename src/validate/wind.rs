//! The wind along a log, from what the log itself says: the inertial velocity (the Fourier-
//! smoothed derivative of the NED position n, e, d) minus the air-relative velocity (smoothed
//! V, alpha, beta rotated to NED by the smoothed Euler angles):
//!   w_ned = d(n, e, d)/dt - R_nb(phi, theta, psi) (V cos a cos b, V sin b, V sin a cos b).
//! Flying the model through this wind gives it the steady wind and the translational gusts
//! the aircraft flew through, so turbulence no longer counts as model error (the rotational
//! part of turbulence, gust rates, is not observable this way and is left out). In still air
//! the estimate is the air-data and position noise that survives smoothing.

use crate::dynamics::state::{dcm_body_from_ned, quat_from_euler};
use crate::ident::smooth::{fourier, fourier_with};
use crate::ingest::FlightLog;
use nalgebra::Vector3;

/// RMS of the wind's fluctuation about its mean (m/s, the three components together): how
/// much turbulence the log shows. In still air it is the noise of the estimate (about
/// 0.05-0.1 m/s at the reference logs' noise level 1); light turbulence gives about 1 m/s.
pub fn fluctuation_rms(wind: &[Vector3<f64>]) -> f64 {
    let n = wind.len().max(1) as f64;
    let mean = wind.iter().fold(Vector3::zeros(), |a, w| a + w) / n;
    (wind.iter().map(|w| (w - mean).norm_squared()).sum::<f64>() / n).sqrt()
}

/// Wind (NED, m/s) and its rate of change at every sample.
pub type WindHistory = (Vec<Vector3<f64>>, Vec<Vector3<f64>>);

/// Wind (NED, m/s) and its rate of change at every sample, or None when the log has no
/// complete NED position (n, e, d, or n, e and h).
pub fn from_log(log: &FlightLog, dt: f64) -> Option<WindHistory> {
    let finite = |c: &[f64]| c.iter().all(|x| x.is_finite());
    let n = log.table.get("n").filter(|c| finite(c))?;
    let e = log.table.get("e").filter(|c| finite(c))?;
    let d: Vec<f64> = match (log.table.get("d"), log.table.get("h")) {
        (Some(d), _) if finite(d) => d.to_vec(),
        (_, Some(h)) if finite(h) => h.iter().map(|h| -h).collect(),
        _ => return None,
    };
    let vn = fourier(n, dt).derivative;
    let ve = fourier(e, dt).derivative;
    let vd = fourier(&d, dt).derivative;
    let s = |c: &str| fourier_with(log.col(c), dt, false).value;
    let (v, a, b) = (s("V"), s("alpha"), s("beta"));
    let (phi, theta, psi) = (s("phi"), s("theta"), s("psi"));
    let wind: Vec<Vector3<f64>> = (0..vn.len())
        .map(|i| {
            let q = quat_from_euler(phi[i], theta[i], psi[i]);
            let air_b = Vector3::new(
                v[i] * a[i].cos() * b[i].cos(),
                v[i] * b[i].sin(),
                v[i] * a[i].sin() * b[i].cos(),
            );
            let air_n = dcm_body_from_ned(&q).transpose() * air_b;
            Vector3::new(vn[i], ve[i], vd[i]) - air_n
        })
        .collect();
    let m = wind.len();
    let rate = (0..m)
        .map(|i| {
            let (lo, hi) = (i.saturating_sub(1), (i + 1).min(m - 1));
            if hi > lo {
                (wind[hi] - wind[lo]) / ((hi - lo) as f64 * dt)
            } else {
                Vector3::zeros()
            }
        })
        .collect();
    Some((wind, rate))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::Table;

    /// A straight flight at 13 m/s air speed, heading east, through a 3 m/s wind from the
    /// north (blowing south): ground track south-east; the estimate recovers the wind.
    #[test]
    fn steady_wind_is_recovered_from_position_and_air_data() {
        let dt = 0.01;
        let n = 2001;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let (va, alpha) = (13.0, 0.1);
        let wind = Vector3::new(-3.0, 0.0, 0.0);
        // Level with theta = alpha and beta = 0, heading east: the air velocity is (0, V, 0)
        // in NED, the ground velocity that plus the wind.
        let vel = Vector3::new(0.0, va, 0.0) + wind;
        let cols: Vec<(&str, Vec<f64>)> = vec![
            ("t", t.clone()),
            ("V", vec![va; n]),
            ("alpha", vec![alpha; n]),
            ("beta", vec![0.0; n]),
            ("p", vec![0.0; n]),
            ("q", vec![0.0; n]),
            ("r", vec![0.0; n]),
            ("phi", vec![0.0; n]),
            ("theta", vec![alpha; n]),
            ("psi", vec![std::f64::consts::FRAC_PI_2; n]),
            ("ax", vec![0.0; n]),
            ("ay", vec![0.0; n]),
            ("az", vec![-9.8; n]),
            ("de_l", vec![0.0; n]),
            ("de_r", vec![0.0; n]),
            ("dr", vec![0.0; n]),
            ("thr", vec![0.3; n]),
            ("n", t.iter().map(|t| vel.x * t).collect()),
            ("e", t.iter().map(|t| vel.y * t).collect()),
            ("d", vec![-100.0; n]),
        ];
        let table = Table::from_columns(
            std::path::Path::new("wind.csv"),
            cols.iter().map(|c| c.0.to_string()).collect(),
            cols.iter().map(|c| c.1.clone()).collect(),
        )
        .unwrap();
        let log = FlightLog::from_table(table).unwrap();
        let (w, rate) = from_log(&log, dt).expect("the log has positions");
        for i in [10, 1000, 1990] {
            assert!((w[i] - wind).norm() < 1e-6, "at {i}: {:?}", w[i]);
            assert!(rate[i].norm() < 1e-4);
        }
    }
}
