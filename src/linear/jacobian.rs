//! The linear model of the full nonlinear plant at a trim point.
//!
//! **State (12, Euler angles).** y = (u, v, w, p, q, r, phi, theta, psi, n, e, h): body-axis
//! velocity of the CG (m/s; air-relative too, the air being still), body rates (rad/s), 3-2-1
//! Euler angles (rad), NED north and east position and altitude h = -d (m).
//! **Inputs (4).** de_sym, de_asy, dr (rad), thr.
//!
//! y_dot is built from [`Plant::evaluate`] alone: y is mapped to the plant's 13-state (attitude
//! quaternion from the Euler angles), the plant gives x_dot, and the Euler-angle rates are the
//! derivative of `euler_from_quat` along the plant's quaternion rate. No equation of motion is
//! written here.
//!
//! **Derivatives.** Central differences with a step per variable, h_j = 2^-17 s_j (about
//! 7.6e-6 s_j) with scales s_j: V for velocities, 2V/b for p and r, 2V/c for q, 1 rad for angles
//! and surfaces, 1 for throttle, 1000 m for positions. The estimate returned is the Richardson
//! extrapolation (4 D(h/2) - D(h)) / 3 (error O(h^4)); its difference from the central
//! difference D(h/2) is the reported error estimate, relative to the largest entry of A or B.

use crate::dynamics::state::{euler_from_quat, ix, quat_from_euler, StateVec};
use crate::dynamics::{Air, Plant, Surfaces};
use crate::linear::trim::Trim;
use crate::numerics::diff::central_difference;
use nalgebra::{DMatrix, Matrix3, SMatrix, SVector, Vector3};

/// Number of states of the linear model: u, v, w, p, q, r, phi, theta, psi, n, e, h ([`STATES`]).
pub const NY: usize = 12;
/// Number of inputs of the linear model: de_sym, de_asy, dr, thr ([`INPUTS`]).
pub const NU: usize = 4;
/// A 12-state vector in the order of [`STATES`] (indices in [`iy`]), SI: m/s, rad/s, rad, m.
pub type Y = SVector<f64, NY>;
/// A control vector (de_sym, de_asy, dr in rad; thr 0..1), the order of [`INPUTS`].
pub type Ctl = SVector<f64, NU>;

/// State names of the 12-state model, in order.
pub const STATES: [&str; NY] = [
    "u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "n", "e", "h",
];
/// Input names, in order.
pub const INPUTS: [&str; NU] = ["de_sym", "de_asy", "dr", "thr"];

/// Indices into [`Y`].
pub mod iy {
    /// Body-axis velocity u (m/s), forward.
    pub const U: usize = 0;
    /// Body-axis velocity v (m/s), right.
    pub const V: usize = 1;
    /// Body-axis velocity w (m/s), down.
    pub const W: usize = 2;
    /// Roll rate p (rad/s).
    pub const P: usize = 3;
    /// Pitch rate q (rad/s).
    pub const Q: usize = 4;
    /// Yaw rate r (rad/s).
    pub const R: usize = 5;
    /// Bank angle phi (rad), 3-2-1 Euler angle.
    pub const PHI: usize = 6;
    /// Pitch angle theta (rad), 3-2-1 Euler angle.
    pub const THETA: usize = 7;
    /// Heading psi (rad), 3-2-1 Euler angle, kept in (-pi, pi].
    pub const PSI: usize = 8;
    /// North position n (m), NED.
    pub const N: usize = 9;
    /// East position e (m), NED.
    pub const E: usize = 10;
    /// Altitude h = -d (m), up positive.
    pub const H: usize = 11;
}

/// The plant's 13-state vector of a 12-state vector (attitude quaternion from the Euler angles,
/// down position d = -h).
pub fn plant_state(y: &Y) -> StateVec {
    let q = quat_from_euler(y[iy::PHI], y[iy::THETA], y[iy::PSI]);
    let mut x = StateVec::zeros();
    x[ix::N] = y[iy::N];
    x[ix::N + 1] = y[iy::E];
    x[ix::N + 2] = -y[iy::H];
    for i in 0..3 {
        x[ix::U + i] = y[iy::U + i];
        x[ix::P + i] = y[iy::P + i];
    }
    for i in 0..4 {
        x[ix::Q0 + i] = q[i];
    }
    x
}

/// The 12-state vector of a plant state (psi kept in (-pi, pi] so deviations stay small).
pub fn euler_state(x: &StateVec) -> Y {
    let q = [x[ix::Q0], x[ix::Q0 + 1], x[ix::Q0 + 2], x[ix::Q0 + 3]];
    let n = (q.iter().map(|v| v * v).sum::<f64>()).sqrt();
    let qn = [q[0] / n, q[1] / n, q[2] / n, q[3] / n];
    let [phi, theta, mut psi] = euler_from_quat(&qn);
    if psi > std::f64::consts::PI {
        psi -= std::f64::consts::TAU;
    }
    let mut y = Y::zeros();
    for i in 0..3 {
        y[iy::U + i] = x[ix::U + i];
        y[iy::P + i] = x[ix::P + i];
    }
    y[iy::PHI] = phi;
    y[iy::THETA] = theta;
    y[iy::PSI] = psi;
    y[iy::N] = x[ix::N];
    y[iy::E] = x[ix::N + 1];
    y[iy::H] = -x[ix::N + 2];
    y
}

/// Surfaces of a control vector (de_sym, de_asy, dr, thr).
pub fn surfaces(u: &Ctl) -> Surfaces {
    Surfaces::from_sym(u[0], u[1], u[2], u[3])
}

/// y_dot of the 12-state model at `y`, `u` in still air, from [`Plant::evaluate`]; the Euler
/// rates are the derivative of `euler_from_quat` along the plant's quaternion rate.
pub fn derivative(plant: &Plant, y: &Y, u: &Ctl) -> Y {
    let x = plant_state(y);
    let xd = plant.evaluate(&x, &surfaces(u), &Air::default()).xdot;
    let mut yd = Y::zeros();
    for i in 0..3 {
        yd[iy::U + i] = xd[ix::U + i];
        yd[iy::P + i] = xd[ix::P + i];
    }
    yd[iy::N] = xd[ix::N];
    yd[iy::E] = xd[ix::N + 1];
    yd[iy::H] = -xd[ix::N + 2];
    // Euler rates: the derivative of euler_from_quat along q_dot.
    let [q0, q1, q2, q3] = [x[ix::Q0], x[ix::Q0 + 1], x[ix::Q0 + 2], x[ix::Q0 + 3]];
    let [d0, d1, d2, d3] = [xd[ix::Q0], xd[ix::Q0 + 1], xd[ix::Q0 + 2], xd[ix::Q0 + 3]];
    let a = 2.0 * (q0 * q1 + q2 * q3);
    let b = 1.0 - 2.0 * (q1 * q1 + q2 * q2);
    let ad = 2.0 * (d0 * q1 + q0 * d1 + d2 * q3 + q2 * d3);
    let bd = -4.0 * (q1 * d1 + q2 * d2);
    yd[iy::PHI] = (b * ad - a * bd) / (a * a + b * b);
    let c = 2.0 * (q0 * q2 - q3 * q1);
    let cd = 2.0 * (d0 * q2 + q0 * d2 - d3 * q1 - q3 * d1);
    yd[iy::THETA] = cd / (1.0 - c * c).sqrt();
    let e = 2.0 * (q0 * q3 + q1 * q2);
    let f = 1.0 - 2.0 * (q2 * q2 + q3 * q3);
    let ed = 2.0 * (d0 * q3 + q0 * d3 + d1 * q2 + q1 * d2);
    let fd = -4.0 * (q2 * d2 + q3 * d3);
    yd[iy::PSI] = (f * ed - e * fd) / (e * e + f * f);
    yd
}

/// Full linear model y_dot = A y + B u about a trim.
#[derive(Debug, Clone)]
pub struct Linear {
    /// The 12-state linearization point (the trim, psi in (-pi, pi]).
    pub y0: Y,
    /// The controls at the linearization point (de_sym, de_asy, dr, thr).
    pub u0: Ctl,
    /// State matrix A = d(y_dot)/dy (Richardson-extrapolated central differences), body axes.
    pub a: SMatrix<f64, NY, NY>,
    /// Input matrix B = d(y_dot)/du, body axes.
    pub b: SMatrix<f64, NY, NU>,
    /// Largest |Richardson - central difference| over A and B, relative to the largest entry.
    pub check: f64,
    /// Steps used (states then inputs), at the finest level h/2 is half these.
    pub steps: [f64; NY + NU],
    /// y_dot at the linearization point: zero but for the positions (and psi in a turn).
    pub ydot0: Y,
    /// Largest |y_dot| at the linearization point over the states that must be steady
    /// (velocities, rates, phi, theta): the trim residual.
    pub residual: f64,
}

/// Default step scales (see the module docs).
fn scales(plant: &Plant, v: f64) -> [f64; NY + NU] {
    let g = plant.geometry;
    let v = v.max(1.0);
    let mut s = [1.0; NY + NU];
    for i in 0..3 {
        s[iy::U + i] = v;
    }
    s[iy::P] = 2.0 * v / g.b;
    s[iy::R] = 2.0 * v / g.b;
    s[iy::Q] = 2.0 * v / g.c;
    for i in [iy::N, iy::E, iy::H] {
        s[i] = 1000.0;
    }
    s
}

/// Linearizes the plant about `y0`, `u0`; `step_factor` scales every step (1 = default).
pub fn linearize_at(plant: &Plant, y0: &Y, u0: &Ctl, step_factor: f64) -> Linear {
    let v = (y0[0].powi(2) + y0[1].powi(2) + y0[2].powi(2)).sqrt();
    let sc = scales(plant, v);
    let mut steps = [0.0; NY + NU];
    let base = 2f64.powi(-17) * step_factor;
    let f = |y: &Y, u: &Ctl| derivative(plant, y, u);
    let mut a = SMatrix::<f64, NY, NY>::zeros();
    let mut b = SMatrix::<f64, NY, NU>::zeros();
    let mut diff: f64 = 0.0;
    for k in 0..NY + NU {
        let h = base * sc[k];
        steps[k] = h;
        let central = |h: f64| -> Y {
            if k < NY {
                central_difference(|y: &Y| f(y, u0), y0, k, h)
            } else {
                central_difference(|u: &Ctl| f(y0, u), u0, k - NY, h)
            }
        };
        let d1 = central(h);
        let d2 = central(h / 2.0);
        let rich = (d2 * 4.0 - d1) / 3.0;
        diff = diff.max((rich - d2).amax());
        if k < NY {
            a.set_column(k, &rich);
        } else {
            b.set_column(k - NY, &rich);
        }
    }
    let big = a.amax().max(b.amax()).max(1e-300);
    let ydot0 = f(y0, u0);
    Linear {
        y0: *y0,
        u0: *u0,
        a,
        b,
        check: diff / big,
        steps,
        residual: ydot0.rows(0, 8).amax(),
        ydot0,
    }
}

/// Linearizes the plant about a trim (its 12-state point and controls) with the default steps.
pub fn linearize(plant: &Plant, t: &Trim) -> Linear {
    let y0 = euler_state(&t.state());
    linearize_at(plant, &y0, &Ctl::from(t.controls()), 1.0)
}

/// E(phi, theta): body rates from Euler-angle rates, omega = E (phi_dot, theta_dot, psi_dot).
fn euler_rate_matrix(phi: f64, theta: f64) -> Matrix3<f64> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    Matrix3::new(1.0, 0.0, -st, 0.0, cf, sf * ct, 0.0, -sf, cf * ct)
}

impl Linear {
    /// The state matrix A as a dynamically sized matrix (what [`crate::linear::modes::analyze`] takes).
    pub fn a_dyn(&self) -> DMatrix<f64> {
        DMatrix::from_fn(NY, NY, |i, j| self.a[(i, j)])
    }

    /// Trim angle of attack alpha0 = atan2(w, u) (rad) of the linearization point.
    pub fn alpha0(&self) -> f64 {
        self.y0[iy::W].atan2(self.y0[iy::U])
    }

    /// Trim airspeed V0 = |(u, v, w)| (m/s) of the linearization point.
    pub fn v0(&self) -> f64 {
        self.y0.rows(0, 3).norm()
    }

    /// T with y_stab = T y: velocities and rates rotated by alpha0 about body y into stability
    /// axes; Euler angles of the stability frame (to first order about the trim); positions kept.
    pub fn stability_transform(&self) -> SMatrix<f64, NY, NY> {
        let a0 = self.alpha0();
        let (sa, ca) = a0.sin_cos();
        // Stability from body: x_s = R x_b.
        let r = Matrix3::new(ca, 0.0, sa, 0.0, 1.0, 0.0, -sa, 0.0, ca);
        let (phi, theta, psi) = (self.y0[iy::PHI], self.y0[iy::THETA], self.y0[iy::PSI]);
        let qb = quat_from_euler(phi, theta, psi);
        let cbn = crate::dynamics::state::dcm_body_from_ned(&qb);
        let csn = r * cbn;
        // Euler angles of the stability frame from its DCM (3-2-1).
        let th_s = (-csn[(0, 2)]).clamp(-1.0, 1.0).asin();
        let ph_s = csn[(1, 2)].atan2(csn[(2, 2)]);
        // A small body rotation delta_b (body axes) is R delta_b in stability axes;
        // Euler increments map to it by E.
        let eb = euler_rate_matrix(phi, theta);
        let es = euler_rate_matrix(ph_s, th_s);
        let k = es
            .try_inverse()
            .expect("stability frame not at +-90 deg pitch")
            * r
            * eb;
        let mut t = SMatrix::<f64, NY, NY>::identity();
        for i in 0..3 {
            for j in 0..3 {
                t[(iy::U + i, iy::U + j)] = r[(i, j)];
                t[(iy::P + i, iy::P + j)] = r[(i, j)];
                t[(iy::PHI + i, iy::PHI + j)] = k[(i, j)];
            }
        }
        t
    }

    /// A and B in stability axes (same state names; u, v, w, p, q, r, phi, theta, psi of the
    /// stability frame), and the trim state in those axes.
    pub fn stability(&self) -> (SMatrix<f64, NY, NY>, SMatrix<f64, NY, NU>, Y) {
        let t = self.stability_transform();
        let ti = t
            .try_inverse()
            .expect("rotation-based transform is invertible");
        let mut y0s = t * self.y0;
        // The stability frame's own attitude, not T times the body angles.
        let a0 = self.alpha0();
        let (sa, ca) = a0.sin_cos();
        let r = Matrix3::new(ca, 0.0, sa, 0.0, 1.0, 0.0, -sa, 0.0, ca);
        let q = quat_from_euler(self.y0[iy::PHI], self.y0[iy::THETA], self.y0[iy::PSI]);
        let csn = r * crate::dynamics::state::dcm_body_from_ned(&q);
        y0s[iy::THETA] = (-csn[(0, 2)]).clamp(-1.0, 1.0).asin();
        y0s[iy::PHI] = csn[(1, 2)].atan2(csn[(2, 2)]);
        y0s[iy::PSI] = csn[(0, 1)].atan2(csn[(0, 0)]);
        (t * self.a * ti, t * self.b, y0s)
    }

    /// Deviation of a plant state at time `t` from the trim flight (y0 + ydot0 t: the trim
    /// moves along its path), in the 12 states, the psi difference wrapped to (-pi, pi].
    pub fn deviation(&self, x: &StateVec, t: f64) -> Y {
        let mut d = euler_state(x) - self.y0 - self.ydot0 * t;
        let w = d[iy::PSI].rem_euclid(std::f64::consts::TAU);
        d[iy::PSI] = if w > std::f64::consts::PI {
            w - std::f64::consts::TAU
        } else {
            w
        };
        d
    }
}

/// Body-axis velocity (u, v, w) (m/s) of a 12-state vector.
pub fn body_velocity(y: &Y) -> Vector3<f64> {
    Vector3::new(y[iy::U], y[iy::V], y[iy::W])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::environment::atmosphere::Atmosphere;
    use std::path::Path;

    fn plant() -> Plant {
        let p = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/flight_logs/avcaaf/avcaaf_truth.toml"
        );
        let (a, _) = crate::model::load(Path::new(p)).unwrap();
        Plant::new(&a, Atmosphere::Standard1976)
    }

    #[test]
    fn euler_rates_from_the_quaternion_match_the_kinematic_equations() {
        let pl = plant();
        let mut y = Y::zeros();
        y[iy::U] = 12.5;
        y[iy::V] = 0.7;
        y[iy::W] = 1.9;
        let (p, q, r) = (0.3, -0.2, 0.45);
        y[iy::P] = p;
        y[iy::Q] = q;
        y[iy::R] = r;
        let (phi, theta) = (0.4, -0.25);
        y[iy::PHI] = phi;
        y[iy::THETA] = theta;
        y[iy::PSI] = 2.0;
        y[iy::H] = 120.0;
        assert!((euler_state(&plant_state(&y)) - y).amax() < 1e-12);
        let yd = derivative(&pl, &y, &Ctl::new(0.01, 0.02, -0.01, 0.4));
        let (sf, cf) = phi.sin_cos();
        let (tt, ct) = (theta.tan(), theta.cos());
        assert!((yd[iy::PHI] - (p + (q * sf + r * cf) * tt)).abs() < 1e-12);
        assert!((yd[iy::THETA] - (q * cf - r * sf)).abs() < 1e-12);
        assert!((yd[iy::PSI] - (q * sf + r * cf) / ct).abs() < 1e-12);
    }
}
