//! The autopilot's own estimates from its sensors: the airspeed from GPS ground velocity and a
//! wind estimated from it (the AVCAAF has no pitot), and the climb rate from the altimeter.

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

/// Time constant (s) of the wind estimate's exponential forgetting: long against a leg of a
/// small-UAV mission (15-20 s at 13 m/s), so that two or three turns stay in the estimate,
/// short against a change of the steady wind.
pub const WIND_MEMORY: f64 = 30.0;

/// Smallest eigenvalue of the remembered courses' scatter matrix, mean of d d^T over the
/// memory with d the unit course vector, from which the wind estimate is used: 0 on a straight
/// line (the wind along the track cannot be told from the airspeed), 0.5 on a full circle.
/// 0.2 is reached after the first turn of a triangle (at 20 s on the tight triangle).
pub const COURSE_SPREAD_MIN: f64 = 0.2;

/// Time constant (s) of the low-pass on the airspeed estimate: the GPS chord is 1 s long and
/// dead-reckoned between fixes.
pub const AIRSPEED_FILTER: f64 = 1.0;

/// Initial variance of the wind components in the recursive least squares, (m/s)^2: a prior
/// of about 1 m/s, so the first samples of a straight leg do not move it far.
const WIND_PRIOR_VARIANCE: f64 = 1.0;

/// Initial variance of the regression's constant Va^2 - |W|^2, (m/s)^4: loose.
const CONSTANT_PRIOR_VARIANCE: f64 = 100.0;

/// Wind (north, east) and airspeed from the GPS ground velocity alone: with the airspeed
/// steady over the memory, |V_g - W|^2 = V_a^2 gives |V_g|^2 = 2 V_g . W + (V_a^2 - |W|^2),
/// linear in W and the constant, solved by recursive least squares with exponential forgetting
/// (the single-antenna GPS wind triangle of Cho et al., "Wind estimation and airspeed
/// calibration using a UAV with a single-antenna GPS receiver and pitot tube", IEEE TAES
/// 47(1), 2011, without the pitot). The airspeed is then |V_g - W| at each update, low-passed.
/// The wind is observable only once the course has turned: until the courses remembered
/// spread as [`COURSE_SPREAD_MIN`] asks, [`WindEstimator::airspeed`] is None.
#[derive(Debug, Clone)]
pub struct WindEstimator {
    theta: Vector3<f64>,
    p: Matrix3<f64>,
    spread: Matrix2<f64>,
    airspeed: f64,
    observable: bool,
}

impl WindEstimator {
    /// No wind, the airspeed `speed` (m/s), nothing observed.
    pub fn new(speed: f64) -> WindEstimator {
        WindEstimator {
            theta: Vector3::new(0.0, 0.0, speed * speed),
            p: Matrix3::from_diagonal(&Vector3::new(
                WIND_PRIOR_VARIANCE,
                WIND_PRIOR_VARIANCE,
                CONSTANT_PRIOR_VARIANCE,
            )),
            spread: Matrix2::zeros(),
            airspeed: speed,
            observable: false,
        }
    }

    /// One update `dt` s after the last with the ground velocity (north, east), m/s.
    pub fn update(&mut self, ground_velocity: (f64, f64), dt: f64) {
        let vg = Vector2::new(ground_velocity.0, ground_velocity.1);
        let keep = (1.0 - dt / WIND_MEMORY).clamp(0.0, 1.0);
        let phi = Vector3::new(2.0 * vg.x, 2.0 * vg.y, 1.0);
        let pphi = self.p * phi;
        let gain = pphi / (keep + phi.dot(&pphi));
        self.theta += gain * (vg.norm_squared() - phi.dot(&self.theta));
        self.p = bounded_by_prior((self.p - gain * pphi.transpose()) / keep);
        if let Some(d) = vg.try_normalize(1e-6) {
            self.spread = self.spread * keep + d * d.transpose() * (1.0 - keep);
        }
        self.observable = self.spread.symmetric_eigenvalues().min() >= COURSE_SPREAD_MIN;
        let va = (vg - self.wind()).norm();
        self.airspeed += (va - self.airspeed) * (dt / AIRSPEED_FILTER).min(1.0);
    }

    /// The wind estimate (north, east), m/s.
    pub fn wind(&self) -> Vector2<f64> {
        Vector2::new(self.theta.x, self.theta.y)
    }

    /// The airspeed estimate (m/s) once the wind is observable.
    pub fn airspeed(&self) -> Option<f64> {
        self.observable.then_some(self.airspeed)
    }
}

/// `p` scaled down so that no variance exceeds its prior: forgetting divides the covariance by
/// the kept share at every update, so along a direction the data do not excite (the wind
/// across a long straight leg) it would grow without bound, and the first turn after it would
/// throw the estimate about. Bounded, the estimate is never less certain than it started.
fn bounded_by_prior(p: Matrix3<f64>) -> Matrix3<f64> {
    let prior = [
        WIND_PRIOR_VARIANCE,
        WIND_PRIOR_VARIANCE,
        CONSTANT_PRIOR_VARIANCE,
    ];
    let excess = (0..3).map(|i| p[(i, i)] / prior[i]).fold(1.0, f64::max);
    p / excess
}

/// Bandwidth (rad/s) of the climb-rate estimate from the altimeter: the second-order tracking
/// filter's natural frequency, critically damped. The altimeter counts whole metres; at
/// 1 rad/s the count steps average out over about two seconds.
pub const CLIMB_RATE_BANDWIDTH: f64 = 1.0;

/// Altitude and climb rate tracked from the altimeter by a critically damped second-order
/// filter (an alpha-beta tracker in continuous form): h' = hdot + 2 w (z - h),
/// hdot' = w^2 (z - h), w = [`CLIMB_RATE_BANDWIDTH`].
#[derive(Debug, Clone, Copy, Default)]
pub struct ClimbRate {
    state: Option<(f64, f64)>,
}

impl ClimbRate {
    /// The climb-rate estimate (m/s, up positive) after the altimeter reading `z` (m), `dt` s
    /// after the last; 0 at the first reading.
    pub fn update(&mut self, z: f64, dt: f64) -> f64 {
        let w = CLIMB_RATE_BANDWIDTH;
        let (h, rate) = match self.state {
            None => (z, 0.0),
            Some((h, rate)) => {
                let r = z - h;
                (h + (rate + 2.0 * w * r) * dt, rate + w * w * r * dt)
            }
        };
        self.state = Some((h, rate));
        rate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Circling at 13 m/s through a 4 m/s wind toward east: the ground velocity is
    /// Va (cos psi, sin psi) + W; after a few circles the estimate is the wind and the
    /// airspeed; on a straight line it never becomes observable.
    #[test]
    fn the_wind_triangle_from_ground_velocity_alone() {
        let (va, w) = (13.0, Vector2::new(0.0, 4.0));
        let dt = 0.02;
        let mut est = WindEstimator::new(va);
        for k in 0..(60.0 / dt) as usize {
            let psi = 0.2 * k as f64 * dt;
            let vg = Vector2::new(va * psi.cos(), va * psi.sin()) + w;
            est.update((vg.x, vg.y), dt);
        }
        assert!((est.wind() - w).norm() < 1e-3, "{:?}", est.wind());
        assert!((est.airspeed().unwrap() - va).abs() < 1e-3);
        // Ten minutes of straight flight: never observable, and the covariance stays within
        // its prior however long the leg.
        let mut straight = WindEstimator::new(va);
        for _ in 0..30_000 {
            straight.update((va + 4.0, 0.0), dt);
        }
        assert!(straight.airspeed().is_none());
        let p = straight.p;
        assert!(p[(0, 0)] <= WIND_PRIOR_VARIANCE && p[(1, 1)] <= WIND_PRIOR_VARIANCE);
        assert!(p[(2, 2)] <= CONSTANT_PRIOR_VARIANCE);
    }

    /// A steady climb at 1.5 m/s read by a whole-metre altimeter: the estimate settles on the
    /// rate within 0.1 m/s.
    #[test]
    fn climb_rate_from_a_counting_altimeter() {
        let mut c = ClimbRate::default();
        let dt = 0.02;
        let mut rate = 0.0;
        for k in 0..1500 {
            let h = 100.0 + 1.5 * k as f64 * dt;
            rate = c.update(h.round(), dt);
        }
        assert!((rate - 1.5).abs() < 0.1, "{rate}");
    }
}
