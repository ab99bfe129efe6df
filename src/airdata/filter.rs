//! The extended Kalman filter over the kinematic model and the Rauch-Tung-Striebel smoother
//! behind it (Klein & Morelli 2006, sec. 10.3 and app. B; Jategaonkar 2015, sec. 10.3).
//! Measurements are processed one scalar at a time.

use super::measure::{predict, wrap, Channel, Context, SideForceModel};
use super::state::{
    euler_rate_matrix, step, transition, Imu, ACCEL, ATT, GYRO, N, P, PITOT, POS, VEL, WIND, X,
};
use crate::ingest::kinematics::body_from_ned;
use nalgebra::{Matrix3, RowSVector};

/// One sample: the IMU over it, what the nonlinear measurements need, and the measured values
/// present at it.
#[derive(Debug, Clone)]
pub(crate) struct Sample {
    pub t: f64,
    pub imu: Imu,
    pub ctx: Context,
    pub measured: Vec<(Channel, f64)>,
}

/// Process-noise levels: IMU white noise per sample and the random walks of the slow states.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ProcessNoise {
    /// Gyro white noise per axis (rad/s, per sample).
    pub gyro: [f64; 3],
    /// Accelerometer white noise per axis (m/s^2, per sample).
    pub accel: [f64; 3],
    /// Horizontal wind random walk (m/s per sqrt(s)).
    pub wind: f64,
    /// Vertical wind random walk (m/s per sqrt(s)).
    pub vertical_wind: f64,
    /// Gyro bias random walk (rad/s per sqrt(s)).
    pub gyro_bias: f64,
    /// Accelerometer bias random walk (m/s^2 per sqrt(s)).
    pub accel_bias: f64,
    /// Pitot scale random walk (per sqrt(s)).
    pub pitot: f64,
}

/// Position random walk (m per sqrt(s)): keeps the position block from becoming exactly
/// deterministic (the IMU's white noise integrates into it only at second order).
const POSITION_WALK: f64 = 1e-3;

impl ProcessNoise {
    /// The process-noise covariance of a step of `dt` from state `x`: the IMU's white noise
    /// carried through the Euler-rate matrix (attitude) and the body-to-NED rotation
    /// (velocity), each sample's noise acting for dt; the random walks' variance grows by
    /// walk^2 dt.
    fn covariance(&self, x: &X, dt: f64) -> P {
        let mut q = P::zeros();
        let (phi, theta, psi) = (x[ATT], x[ATT + 1], x[ATT + 2]);
        let t = euler_rate_matrix(phi, theta);
        let sg = Matrix3::from_diagonal(&self.gyro.map(|s| s * s).into());
        q.fixed_view_mut::<3, 3>(ATT, ATT)
            .copy_from(&(t * sg * t.transpose() * (dt * dt)));
        let c = body_from_ned(phi, theta, psi).transpose();
        let sa = Matrix3::from_diagonal(&self.accel.map(|s| s * s).into());
        q.fixed_view_mut::<3, 3>(VEL, VEL)
            .copy_from(&(c * sa * c.transpose() * (dt * dt)));
        for i in 0..3 {
            q[(POS + i, POS + i)] = POSITION_WALK * POSITION_WALK * dt;
            q[(GYRO + i, GYRO + i)] = self.gyro_bias * self.gyro_bias * dt;
            q[(ACCEL + i, ACCEL + i)] = self.accel_bias * self.accel_bias * dt;
        }
        q[(WIND, WIND)] = self.wind * self.wind * dt;
        q[(WIND + 1, WIND + 1)] = self.wind * self.wind * dt;
        q[(WIND + 2, WIND + 2)] = self.vertical_wind * self.vertical_wind * dt;
        q[(PITOT, PITOT)] = self.pitot * self.pitot * dt;
        q
    }
}

/// What the filter is run with.
pub(crate) struct Setup<'a> {
    pub samples: &'a [Sample],
    pub noise: ProcessNoise,
    /// Measurement-noise variance of a channel.
    pub variance: &'a dyn Fn(Channel) -> f64,
    pub side: Option<&'a SideForceModel>,
}

/// The smoothed states and covariances, and the filter's innovations.
pub(crate) struct Smoothed {
    pub x: Vec<X>,
    pub p: Vec<P>,
    /// Per channel: the sum of squared innovations and their number.
    pub innovations: Vec<(Channel, f64, usize)>,
    /// Covariance of the wind averaged over the log ((m/s)^2): every pair of samples'
    /// smoothed cross-covariance, not only each sample's own.
    pub wind_mean_cov: Matrix3<f64>,
}

/// One scalar measurement update (Kalman gain, state and covariance).
fn update(x: &mut X, p: &mut P, h: &RowSVector<f64, N>, innovation: f64, r: f64) {
    let ph = *p * h.transpose();
    let s = (h * ph)[0] + r;
    if s.is_finite() && s > 0.0 {
        let k = ph / s;
        *x += k * innovation;
        *p -= k * ph.transpose();
    }
}

/// The prediction from sample `k` to `k + 1`: state, transition matrix, covariance.
fn predict_step(setup: &Setup, x: &X, p: &P, k: usize) -> (X, P, P) {
    let (a, b) = (&setup.samples[k], &setup.samples[k + 1]);
    let dt = b.t - a.t;
    let f = transition(x, &a.imu, &b.imu, dt);
    let xp = step(x, &a.imu, &b.imu, dt);
    let pp = f * p * f.transpose() + setup.noise.covariance(x, dt);
    (xp, f, pp)
}

/// Runs the filter forward from (x0, p0) and the smoother back over every sample.
pub(crate) fn run(setup: &Setup, x0: X, p0: P) -> Smoothed {
    let n = setup.samples.len();
    let mut xs = Vec::with_capacity(n);
    let mut ps = Vec::with_capacity(n);
    let mut innovations: Vec<(Channel, f64, usize)> = Vec::new();
    let (mut x, mut p) = (x0, p0);
    for k in 0..n {
        let dt = if k > 0 {
            setup.samples[k].t - setup.samples[k - 1].t
        } else {
            setup
                .samples
                .get(1)
                .map_or(1.0, |b| b.t - setup.samples[0].t)
        };
        if k > 0 {
            let (xp, _, pp) = predict_step(setup, &xs[k - 1], &ps[k - 1], k - 1);
            (x, p) = (xp, pp);
        }
        let s = &setup.samples[k];
        for &(ch, y) in &s.measured {
            let pr = predict(ch, &x, &s.ctx, setup.side);
            let mut e = y - pr.value;
            if ch.is_angle() {
                e = wrap(e);
            }
            match innovations.iter_mut().find(|(c, _, _)| *c == ch) {
                Some(acc) => {
                    acc.1 += e * e;
                    acc.2 += 1;
                }
                None => innovations.push((ch, e * e, 1)),
            }
            let model = match (ch, setup.side) {
                (Channel::SideForce, Some(m)) => m.model_variance(&s.ctx, dt),
                _ => 0.0,
            };
            update(&mut x, &mut p, &pr.h, e, (setup.variance)(ch) + model);
        }
        p = (p + p.transpose()) * 0.5;
        xs.push(x);
        ps.push(p);
    }
    let wind_mean_cov = smooth(setup, &mut xs, &mut ps);
    Smoothed {
        x: xs,
        p: ps,
        innovations,
        wind_mean_cov,
    }
}

/// The Rauch-Tung-Striebel pass, in place: on entry the filtered estimates, on return the
/// smoothed ones. C_k = P_k F_k^T P_{k+1|k}^-1, x_k += C_k (x_{k+1|n} - x_{k+1|k}),
/// P_k += C_k (P_{k+1|n} - P_{k+1|k}) C_k^T. Returns the covariance of the log-mean wind:
/// with Cov(x_k, x_j | n) = C_k Cov(x_{k+1}, x_j | n) for j > k, the sums
/// S_k = sum_{j >= k} Cov(x_k, w_j) = P_k E + C_k S_{k+1} (E the wind columns) give
/// sum_{k,j} Cov(w_k, w_j) = sum_k (S_k,w + S_k,w^T - P_k,ww) in one backward pass.
fn smooth(setup: &Setup, xs: &mut [X], ps: &mut [P]) -> Matrix3<f64> {
    let n = xs.len();
    if n == 0 {
        return Matrix3::zeros();
    }
    let wind_cols = |p: &P| -> nalgebra::SMatrix<f64, N, 3> { p.fixed_columns::<3>(WIND).into() };
    let mut s = wind_cols(&ps[n - 1]);
    let own = |p: &P| -> Matrix3<f64> { p.fixed_view::<3, 3>(WIND, WIND).into() };
    let mut total = own(&ps[n - 1]);
    for k in (0..n - 1).rev() {
        let (xp, f, pp) = predict_step(setup, &xs[k], &ps[k], k);
        let fp = f * ps[k];
        // C^T = P_{k+1|k}^-1 F P_k (both covariances symmetric).
        let ct = match pp.cholesky() {
            Some(ch) => ch.solve(&fp),
            None => match pp.lu().solve(&fp) {
                Some(c) => c,
                None => continue,
            },
        };
        let c = ct.transpose();
        let dx = xs[k + 1] - xp;
        let dp = ps[k + 1] - pp;
        xs[k] += c * dx;
        let pk = ps[k] + c * dp * ct;
        ps[k] = (pk + pk.transpose()) * 0.5;
        s = wind_cols(&ps[k]) + c * s;
        let sw: Matrix3<f64> = s.fixed_rows::<3>(WIND).into();
        total += sw + sw.transpose() - own(&ps[k]);
    }
    total / (n * n) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::rng::Rng;
    use nalgebra::Vector3;

    /// A still aircraft on the ground-frame axes with a gyro bias: the smoother finds the
    /// bias from the attitude measurements.
    #[test]
    fn a_gyro_bias_is_found_from_the_attitude() {
        let bias = [0.01, -0.02, 0.005];
        let mut rng = Rng::new(1);
        let samples: Vec<Sample> = (0..2000)
            .map(|i| Sample {
                t: i as f64 * 0.01,
                imu: Imu {
                    gyro: Vector3::from(bias) + Vector3::from_fn(|_, _| 0.002 * rng.normal()),
                    accel: Vector3::new(0.0, 0.0, -crate::G0),
                },
                ctx: Context {
                    gyro: Vector3::zeros(),
                    controls: [0.0; 4],
                    rho: 1.2,
                    airspeed: 0.0,
                },
                measured: (0..3)
                    .map(|j| (Channel::Attitude(j), 0.003 * rng.normal()))
                    .chain((0..3).map(|j| (Channel::Velocity(j), 0.0)))
                    .collect(),
            })
            .collect();
        let var = |c: Channel| match c {
            Channel::Attitude(_) => 0.003f64.powi(2),
            _ => 0.01f64.powi(2),
        };
        let setup = Setup {
            samples: &samples,
            noise: ProcessNoise {
                gyro: [0.002; 3],
                accel: [0.01; 3],
                wind: 0.0,
                vertical_wind: 0.0,
                gyro_bias: 1e-5,
                accel_bias: 1e-5,
                pitot: 0.0,
            },
            variance: &var,
            side: None,
        };
        let mut p0 = P::identity() * 1e-4;
        for i in 0..3 {
            p0[(GYRO + i, GYRO + i)] = 0.05f64.powi(2);
        }
        let mut x0 = X::zeros();
        x0[PITOT] = 1.0;
        let out = run(&setup, x0, p0);
        for (i, b) in bias.iter().enumerate() {
            let (est, sd) = (out.x[0][GYRO + i], out.p[0][(GYRO + i, GYRO + i)].sqrt());
            assert!((est - b).abs() < 4.0 * sd, "axis {i}: {est} +- {sd}");
            assert!(sd < 2e-4, "axis {i}: sigma {sd}");
        }
    }
}
