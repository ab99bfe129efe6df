//! Attitude and air-data relations used when a log gives quaternions or earth-frame velocities
//! instead of the conventions.md channels (Euler 3-2-1, body x fwd / y right / z down, NED).

/// Euler angles (phi, theta, psi) of a body-to-NED attitude quaternion (Hamilton, scalar
/// first: q0 = w, q1..q3 = x, y, z, the PX4 `vehicle_attitude.q` convention). The
/// quaternion is normalised first; NaN in, NaN out; psi in (-pi, pi], as atan2 gives it.
pub fn quat_to_euler(q: [f64; 4]) -> (f64, f64, f64) {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if n.is_nan() || n <= 0.0 || !n.is_finite() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let [phi, theta, psi] = crate::dynamics::state::euler_321(&q.map(|c| c / n));
    (phi, theta, psi)
}

/// The rotation from NED to body axes of the 3-2-1 Euler angles: R^T with R = Rz(psi)
/// Ry(theta) Rx(phi) the body-to-NED rotation (thesis eq. 3.1's E_B).
pub fn body_from_ned(phi: f64, theta: f64, psi: f64) -> nalgebra::Matrix3<f64> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
    nalgebra::Matrix3::new(
        ct * cp,
        ct * sp,
        -st,
        sf * st * cp - cf * sp,
        sf * st * sp + cf * cp,
        sf * ct,
        cf * st * cp + sf * sp,
        cf * st * sp - sf * cp,
        cf * ct,
    )
}

/// A NED vector expressed in body axes: [`body_from_ned`] applied to `v`.
pub fn ned_to_body(v: [f64; 3], phi: f64, theta: f64, psi: f64) -> [f64; 3] {
    let b = body_from_ned(phi, theta, psi) * nalgebra::Vector3::from(v);
    [b.x, b.y, b.z]
}

/// V, alpha, beta of the air-relative body velocity (u, v, w), conventions.md:
/// V = |(u,v,w)|, alpha = atan2(w, u), beta = asin(v / V). NaN when V = 0.
pub fn air_angles(u: f64, v: f64, w: f64) -> (f64, f64, f64) {
    let vt = (u * u + v * v + w * w).sqrt();
    if vt.is_nan() || vt <= 0.0 {
        return (vt, f64::NAN, f64::NAN);
    }
    (vt, w.atan2(u), (v / vt).clamp(-1.0, 1.0).asin())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_and_quaternion_round_trip() {
        for &(f, t, p) in &[(0.3, -0.2, 2.9), (-1.2, 0.7, -3.0), (0.0, 0.0, 0.0)] {
            let (f2, t2, p2) = quat_to_euler(crate::dynamics::quat_from_euler(f, t, p));
            assert!((f - f2).abs() < 1e-12 && (t - t2).abs() < 1e-12 && (p - p2).abs() < 1e-12);
        }
        // q and -q are the same attitude; scale does not matter.
        let q = crate::dynamics::quat_from_euler(0.1, 0.2, 0.3).map(|c| -3.0 * c);
        let (f, t, p) = quat_to_euler(q);
        assert!((f - 0.1).abs() < 1e-12 && (t - 0.2).abs() < 1e-12 && (p - 0.3).abs() < 1e-12);
        assert!(quat_to_euler([0.0; 4]).0.is_nan());
    }

    #[test]
    fn body_velocity_of_a_pitched_aircraft() {
        // Nose up 10 deg, flying level north at 10 m/s: the air comes from 10 deg below the
        // nose, alpha = +10 deg.
        let th = 10f64.to_radians();
        let [u, v, w] = ned_to_body([10.0, 0.0, 0.0], 0.0, th, 0.0);
        let (vt, a, b) = air_angles(u, v, w);
        assert!((vt - 10.0).abs() < 1e-12);
        assert!((a - th).abs() < 1e-12 && b.abs() < 1e-12);
        // Heading east (psi = 90 deg), wind-free flight east: u = V; rolled right 30 deg
        // with a 1 m/s flow from the right (v > 0 means beta > 0).
        let [u, v, w] = ned_to_body([0.0, 10.0, 0.0], 0.0, 0.0, 90f64.to_radians());
        assert!((u - 10.0).abs() < 1e-12 && v.abs() < 1e-12 && w.abs() < 1e-12);
        let phi = 30f64.to_radians();
        // Down in NED is, in body axes of a right-rolled aircraft, partly along +y.
        let [_, v, w] = ned_to_body([0.0, 0.0, 1.0], phi, 0.0, 0.0);
        assert!((v - phi.sin()).abs() < 1e-12 && (w - phi.cos()).abs() < 1e-12);
        let (_, _, b) = air_angles(10.0, 1.0, 0.0);
        assert!(b > 0.0);
    }
}
