//! The plant state: NED position, body-axis inertial velocity, attitude quaternion, body rates.

use nalgebra::{Matrix3, SVector, Vector3};

/// Number of integrated states: n, e, d, u, v, w, q0, q1, q2, q3, p, q, r.
pub const NX: usize = 13;
/// The integrated state as a vector, in the order of [`NX`] (indices in [`ix`]): NED position
/// (m), body-axis inertial velocity (m/s), attitude quaternion (scalar first), body rates (rad/s).
pub type StateVec = SVector<f64, NX>;

/// Index of each state in [`StateVec`]: the first of each block, the block's other components
/// following in order.
pub mod ix {
    /// North position n (m); east e and down d follow.
    pub const N: usize = 0;
    /// Body-axis inertial velocity u (m/s); v and w follow.
    pub const U: usize = 3;
    /// Scalar part q0 of the attitude quaternion; q1, q2, q3 follow.
    pub const Q0: usize = 6;
    /// Roll rate p (rad/s); pitch rate q and yaw rate r follow.
    pub const P: usize = 10;
}

/// Typed view of the state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Position in the earth frame (north, east, down), m.
    pub pos: Vector3<f64>,
    /// Velocity of the CG relative to the earth, in body axes, m/s.
    pub vel: Vector3<f64>,
    /// Unit quaternion (scalar first) of the body attitude relative to NED.
    pub quat: [f64; 4],
    /// Body angular rates p, q, r (rad/s).
    pub omega: Vector3<f64>,
}

impl State {
    /// The state packed into a [`StateVec`] in the [`ix`] order.
    pub fn to_vec(&self) -> StateVec {
        let mut x = StateVec::zeros();
        x.fixed_rows_mut::<3>(ix::N).copy_from(&self.pos);
        x.fixed_rows_mut::<3>(ix::U).copy_from(&self.vel);
        for i in 0..4 {
            x[ix::Q0 + i] = self.quat[i];
        }
        x.fixed_rows_mut::<3>(ix::P).copy_from(&self.omega);
        x
    }

    /// The typed view of a [`StateVec`] (the quaternion is taken as it is, not renormalised).
    pub fn from_vec(x: &StateVec) -> State {
        State {
            pos: x.fixed_rows::<3>(ix::N).into_owned(),
            vel: x.fixed_rows::<3>(ix::U).into_owned(),
            quat: [x[ix::Q0], x[ix::Q0 + 1], x[ix::Q0 + 2], x[ix::Q0 + 3]],
            omega: x.fixed_rows::<3>(ix::P).into_owned(),
        }
    }

    /// State from flight-condition quantities: air-relative V, alpha, beta in a wind `wind_ned`
    /// (m/s), Euler angles (3-2-1), body rates and NED position.
    #[allow(clippy::too_many_arguments)]
    pub fn from_flight(
        v: f64,
        alpha: f64,
        beta: f64,
        euler: [f64; 3],
        omega: Vector3<f64>,
        pos: Vector3<f64>,
        wind_ned: Vector3<f64>,
    ) -> State {
        let quat = quat_from_euler(euler[0], euler[1], euler[2]);
        let air = Vector3::new(
            v * alpha.cos() * beta.cos(),
            v * beta.sin(),
            v * alpha.sin() * beta.cos(),
        );
        let vel = air + dcm_body_from_ned(&quat) * wind_ned;
        State {
            pos,
            vel,
            quat,
            omega,
        }
    }

    /// Euler angles (phi, theta, psi), psi in [0, 2 pi).
    pub fn euler(&self) -> [f64; 3] {
        euler_from_quat(&self.quat)
    }
}

/// Quaternion of a 3-2-1 rotation (yaw psi, pitch theta, roll phi), thesis eq. 3.1.
pub fn quat_from_euler(phi: f64, theta: f64, psi: f64) -> [f64; 4] {
    let (sf, cf) = (phi / 2.0).sin_cos();
    let (st, ct) = (theta / 2.0).sin_cos();
    let (sp, cp) = (psi / 2.0).sin_cos();
    [
        cf * ct * cp + sf * st * sp,
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
    ]
}

/// Euler angles (phi, theta, psi) of a unit quaternion; psi wrapped to [0, 2 pi) as the
/// thesis' Angle Limiter does, theta in [-pi/2, pi/2], phi in (-pi, pi].
pub fn euler_from_quat(q: &[f64; 4]) -> [f64; 3] {
    let [phi, theta, psi] = euler_321(q);
    [phi, theta, wrap_2pi(psi)]
}

/// Euler angles (phi, theta, psi) of a unit quaternion (scalar first, body to NED), each as
/// atan2 or asin gives it: phi and psi in (-pi, pi], theta in [-pi/2, pi/2].
pub fn euler_321(q: &[f64; 4]) -> [f64; 3] {
    let [q0, q1, q2, q3] = *q;
    let phi = (2.0 * (q0 * q1 + q2 * q3)).atan2(1.0 - 2.0 * (q1 * q1 + q2 * q2));
    let theta = (2.0 * (q0 * q2 - q3 * q1)).clamp(-1.0, 1.0).asin();
    let psi = (2.0 * (q0 * q3 + q1 * q2)).atan2(1.0 - 2.0 * (q2 * q2 + q3 * q3));
    [phi, theta, psi]
}

/// Angle wrapped to [0, 2 pi).
pub fn wrap_2pi(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w >= std::f64::consts::TAU {
        0.0
    } else {
        w
    }
}

/// Direction cosine matrix from NED to body axes (thesis eq. 3.1's E_B), from a unit quaternion.
#[inline]
pub fn dcm_body_from_ned(q: &[f64; 4]) -> Matrix3<f64> {
    let [q0, q1, q2, q3] = *q;
    Matrix3::new(
        q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3,
        2.0 * (q1 * q2 + q0 * q3),
        2.0 * (q1 * q3 - q0 * q2),
        2.0 * (q1 * q2 - q0 * q3),
        q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3,
        2.0 * (q2 * q3 + q0 * q1),
        2.0 * (q1 * q3 + q0 * q2),
        2.0 * (q2 * q3 - q0 * q1),
        q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trip_and_dcm_matches_eq_3_1() {
        let (phi, theta, psi) = (0.3_f64, -0.4_f64, 2.5_f64);
        let q = quat_from_euler(phi, theta, psi);
        let e = euler_from_quat(&q);
        assert!(
            (e[0] - phi).abs() < 1e-12
                && (e[1] - theta).abs() < 1e-12
                && (e[2] - psi).abs() < 1e-12
        );
        // Thesis eq. 3.1, written out.
        let (sf, cf) = phi.sin_cos();
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = psi.sin_cos();
        let eb = Matrix3::new(
            ct * cp,
            ct * sp,
            -st,
            cp * sf * st - cf * sp,
            sf * st * sp + cp * cf,
            sf * ct,
            cf * st * cp + sf * sp,
            cf * st * sp - cp * sf,
            cf * ct,
        );
        assert!((dcm_body_from_ned(&q) - eb).abs().max() < 1e-12);
    }

    #[test]
    fn psi_is_wrapped_to_0_2pi() {
        let e = euler_from_quat(&quat_from_euler(0.0, 0.0, -0.5));
        assert!((e[2] - (std::f64::consts::TAU - 0.5)).abs() < 1e-12);
        assert_eq!(wrap_2pi(std::f64::consts::TAU), 0.0);
    }
}
