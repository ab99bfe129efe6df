//! The reconstruction's state vector and its kinematic process model: strapdown equations
//! driven by the IMU (Klein & Morelli 2006, eqs. 10.1-10.3; Jategaonkar 2015, sec. 10.2).

use crate::ingest::kinematics::body_from_ned;
use nalgebra::{SMatrix, SVector, Vector3};

/// Number of states.
pub(crate) const N: usize = 19;
/// Euler angles phi, theta, psi (rad), 3 states from here.
pub(crate) const ATT: usize = 0;
/// Inertial velocity vn, ve, vd (m/s, NED).
pub(crate) const VEL: usize = 3;
/// Position n, e, d (m, NED).
pub(crate) const POS: usize = 6;
/// Wind wn, we, wd (m/s, NED: the velocity of the air over the ground).
pub(crate) const WIND: usize = 9;
/// Gyro biases (rad/s, body axes): measured rate = true rate + bias.
pub(crate) const GYRO: usize = 12;
/// Accelerometer biases (m/s^2, body axes): measured specific force = true + bias.
pub(crate) const ACCEL: usize = 15;
/// Pitot scale factor k: measured airspeed = k * true airspeed.
pub(crate) const PITOT: usize = 18;

/// A state vector.
pub(crate) type X = SVector<f64, N>;
/// A state covariance or transition matrix.
pub(crate) type P = SMatrix<f64, N, N>;

/// One IMU sample: body rates (rad/s) and specific force (m/s^2) as measured.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Imu {
    pub gyro: Vector3<f64>,
    pub accel: Vector3<f64>,
}

/// Three consecutive states from `k`.
pub(crate) fn v3(x: &X, k: usize) -> Vector3<f64> {
    Vector3::new(x[k], x[k + 1], x[k + 2])
}

/// The Euler-rate matrix T(phi, theta): [phi_dot, theta_dot, psi_dot] = T [p, q, r]
/// (3-2-1 angles, thesis eq. 3.3).
pub(crate) fn euler_rate_matrix(phi: f64, theta: f64) -> nalgebra::Matrix3<f64> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    nalgebra::Matrix3::new(
        1.0,
        sf * st / ct,
        cf * st / ct,
        0.0,
        cf,
        -sf,
        0.0,
        sf / ct,
        cf / ct,
    )
}

/// The state derivative with the IMU `imu` as input: Euler kinematics of the de-biased rates,
/// NED acceleration C_nb (f - b_a) + g e_down, position rate = velocity; wind, biases and the
/// pitot scale constant (their random walks enter as process noise).
pub(crate) fn derivative(x: &X, imu: &Imu) -> X {
    let w = imu.gyro - v3(x, GYRO);
    let f = imu.accel - v3(x, ACCEL);
    let (phi, theta, psi) = (x[ATT], x[ATT + 1], x[ATT + 2]);
    let euler = euler_rate_matrix(phi, theta) * w;
    let acc = body_from_ned(phi, theta, psi).transpose() * f + Vector3::new(0.0, 0.0, crate::G0);
    let mut d = X::zeros();
    d.fixed_rows_mut::<3>(ATT).copy_from(&euler);
    d.fixed_rows_mut::<3>(VEL).copy_from(&acc);
    d.fixed_rows_mut::<3>(POS).copy_from(&v3(x, VEL));
    d
}

/// One step of `dt` (s) from the IMU sample at its start, `a`, to the one at its end, `b`
/// (Heun's method: the trapezoid of the two slopes).
pub(crate) fn step(x: &X, a: &Imu, b: &Imu, dt: f64) -> X {
    let k1 = derivative(x, a);
    let k2 = derivative(&(x + k1 * dt), b);
    x + (k1 + k2) * (dt / 2.0)
}

/// The transition matrix d step / d x by central differences (each column of an exactly
/// linear state is exact).
pub(crate) fn transition(x: &X, a: &Imu, b: &Imu, dt: f64) -> P {
    let mut f = P::zeros();
    for j in 0..N {
        let h = 1e-6 * x[j].abs().max(1.0);
        let mut xp = *x;
        let mut xm = *x;
        xp[j] += h;
        xm[j] -= h;
        let col = (step(&xp, a, b, dt) - step(&xm, a, b, dt)) / (2.0 * h);
        f.set_column(j, &col);
    }
    f
}

/// The air-relative velocity in body axes (m/s): C_bn (v - w).
pub(crate) fn air_velocity(x: &X) -> Vector3<f64> {
    body_from_ned(x[ATT], x[ATT + 1], x[ATT + 2]) * (v3(x, VEL) - v3(x, WIND))
}

/// True airspeed V (m/s), angle of attack atan2(w, u) and sideslip asin(v / V) (rad) of the
/// state (conventions.md).
pub(crate) fn air_data(x: &X) -> [f64; 3] {
    let va = air_velocity(x);
    let v = va.norm();
    let beta = if v > 0.0 {
        (va.y / v).clamp(-1.0, 1.0).asin()
    } else {
        0.0
    };
    [v, va.z.atan2(va.x), beta]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_flight_in_trim_stays_put() {
        // Level, nose up 9 deg, north at 13 m/s: the accelerometer reads -g along the
        // vertical rotated into body axes; nothing changes but the position.
        let th = 9f64.to_radians();
        let mut x = X::zeros();
        x[ATT + 1] = th;
        x[VEL] = 13.0;
        x[PITOT] = 1.0;
        let g = body_from_ned(0.0, th, 0.0) * Vector3::new(0.0, 0.0, -crate::G0);
        let imu = Imu {
            gyro: Vector3::zeros(),
            accel: g,
        };
        let y = step(&x, &imu, &imu, 0.01);
        assert!((y[POS] - 0.13).abs() < 1e-12);
        for k in [ATT, ATT + 1, ATT + 2, VEL, VEL + 1, VEL + 2] {
            assert!((y[k] - x[k]).abs() < 1e-12, "state {k}");
        }
        let [v, alpha, beta] = air_data(&x);
        assert!((v - 13.0).abs() < 1e-12 && (alpha - th).abs() < 1e-12 && beta.abs() < 1e-12);
    }

    #[test]
    fn biases_and_wind_act_with_their_signs() {
        // A gyro bias of +0.01 rad/s in p on a still aircraft: the true roll rate is -0.01.
        let mut x = X::zeros();
        x[GYRO] = 0.01;
        let g = Imu {
            gyro: Vector3::zeros(),
            accel: Vector3::new(0.0, 0.0, -crate::G0),
        };
        assert!((derivative(&x, &g)[ATT] + 0.01).abs() < 1e-15);
        // Flying north at 13 m/s with the wind blowing east at 3 m/s (we = +3): relative to
        // the aircraft the air moves west, v_air = (13, -3, 0), so beta = asin(-3 / V).
        let mut x = X::zeros();
        x[VEL] = 13.0;
        x[WIND + 1] = 3.0;
        let [v, _, beta] = air_data(&x);
        assert!((v - (13f64.powi(2) + 9.0).sqrt()).abs() < 1e-12);
        assert!((beta - (-3.0 / v).asin()).abs() < 1e-12);
        // The transition matrix of a linear column is exact: position by velocity is dt.
        let f = transition(&x, &g, &g, 0.01);
        assert!((f[(POS, VEL)] - 0.01).abs() < 1e-9);
    }
}
