//! The propulsion's force and moment on the airframe: the conventions' thrust polynomial and
//! mavid's optional `[propulsion]` geometry (thrust line, motor torque, rotor gyroscopics), see
//! [`crate::model::Propulsion`]. One rule, used by the equations of motion ([`super::Plant`])
//! and by identification, which takes the propulsion out of the measured forces and moments.

use crate::model::Propulsion;
use nalgebra::Vector3;

/// The propulsion compiled for evaluation: the thrust direction's sines and cosines taken once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thruster {
    /// T0, T1, T2 (N, N s/m, N s^2/m^2).
    t: [f64; 3],
    /// Unit thrust direction d in body axes.
    dir: Vector3<f64>,
    /// A point of the thrust line from the CG, body axes (m).
    offset: Vector3<f64>,
    /// Reaction torque per newton of thrust (m).
    torque_per_thrust: f64,
    /// Reaction torque polynomial Q0, Q1, Q2 (N m, N s, N s^2/m), times thr.
    q: [f64; 3],
    /// Rotor angular momentum per unit throttle, rotor_inertia rotor_speed (kg m^2/s).
    h_per_thr: f64,
    /// No optional key set: the thrust along body x through the CG, no moment.
    axial: bool,
}

/// What the propulsion does to the airframe at one instant, body axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PropulsionLoad {
    /// Thrust magnitude T = thr (T0 + T1 V + T2 V^2) (N).
    pub thrust: f64,
    /// Thrust force T d (N).
    pub force: Vector3<f64>,
    /// Moment about the CG (N m): r x T d + Q d - omega x h.
    pub moment: Vector3<f64>,
}

impl Thruster {
    /// The propulsion `p` compiled.
    pub fn new(p: &Propulsion) -> Thruster {
        let (se, ce) = p.angle.sin_cos();
        let (sy, cy) = p.yaw.sin_cos();
        Thruster {
            t: [p.t0, p.t1, p.t2],
            dir: Vector3::new(ce * cy, ce * sy, -se),
            offset: Vector3::from(p.offset),
            torque_per_thrust: p.torque_per_thrust,
            q: p.torque,
            h_per_thr: p.rotor_inertia * p.rotor_speed,
            axial: !p.has_geometry(),
        }
    }

    /// Force and moment at throttle `thr`, airspeed `v` (m/s) and body rates `omega` (rad/s):
    /// F = T d; M = r x F + Q d - omega x h with Q = torque_per_thrust T + thr (Q0 + Q1 V +
    /// Q2 V^2) and h = rotor_inertia thr rotor_speed d (the rigid body carrying a spinning
    /// rotor: J omega_dot + omega x (J omega + h) = M_ext, spin-up torque neglected). With
    /// none of the optional keys this is T along body x and no moment, exactly.
    #[inline]
    pub fn load(&self, thr: f64, v: f64, omega: &Vector3<f64>) -> PropulsionLoad {
        let [t0, t1, t2] = self.t;
        let thrust = thr * (t0 + v * (t1 + v * t2));
        if self.axial {
            // The conventions' model, without the geometry's arithmetic (every evaluation of
            // the plant and every sample of identification's coefficient pass comes here).
            return PropulsionLoad {
                thrust,
                force: Vector3::new(thrust, 0.0, 0.0),
                moment: Vector3::zeros(),
            };
        }
        let force = self.dir * thrust;
        let [q0, q1, q2] = self.q;
        let torque = self.torque_per_thrust * thrust + thr * (q0 + v * (q1 + v * q2));
        let h = self.dir * (self.h_per_thr * thr);
        let moment = self.offset.cross(&force) + self.dir * torque - omega.cross(&h);
        PropulsionLoad {
            thrust,
            force,
            moment,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Propulsion {
        Propulsion::polynomial(2.0, -0.05, -0.001)
    }

    #[test]
    fn without_geometry_the_thrust_is_along_body_x_through_the_cg() {
        let p = base();
        let l = Thruster::new(&p).load(0.6, 13.0, &Vector3::new(0.3, -0.2, 0.1));
        assert_eq!(l.thrust, p.thrust(0.6, 13.0));
        assert_eq!(l.force, Vector3::new(l.thrust, 0.0, 0.0));
        assert_eq!(l.moment, Vector3::zeros());
    }

    #[test]
    fn a_thrust_line_below_the_cg_pitches_the_nose_up_by_t_times_the_offset() {
        // M = r x F with r = (0, 0, z), F = (T, 0, 0): (0, z T, 0), nose up for z > 0 (below).
        let mut p = base();
        p.offset = [0.0, 0.0, 0.046];
        let l = Thruster::new(&p).load(1.0, 0.0, &Vector3::zeros());
        assert_eq!(l.thrust, 2.0);
        assert!((l.moment - Vector3::new(0.0, 0.046 * 2.0, 0.0)).norm() < 1e-15);
        // An offset along the line itself moves nothing.
        p.offset = [0.2, 0.0, 0.0];
        let l = Thruster::new(&p).load(1.0, 0.0, &Vector3::zeros());
        assert_eq!(l.moment, Vector3::zeros());
    }

    #[test]
    fn a_tilted_thrust_line_splits_the_thrust_by_its_angles() {
        let mut p = base();
        p.angle = 0.1;
        p.yaw = -0.05;
        let l = Thruster::new(&p).load(0.5, 10.0, &Vector3::zeros());
        let t = p.thrust(0.5, 10.0);
        let want = Vector3::new(
            t * 0.1f64.cos() * 0.05f64.cos(),
            -t * 0.1f64.cos() * 0.05f64.sin(),
            -t * 0.1f64.sin(),
        );
        assert!((l.force - want).norm() < 1e-14);
        assert!((l.force.norm() - t).abs() < 1e-14);
        assert_eq!(l.moment, Vector3::zeros());
        // Through a point x ahead of the CG: r x F = (0, -x Fz, x Fy), nose up for a line
        // tilted up (Fz < 0).
        p.offset = [0.3, 0.0, 0.0];
        let l = Thruster::new(&p).load(0.5, 10.0, &Vector3::zeros());
        let m = Vector3::new(0.0, -0.3 * l.force.z, 0.3 * l.force.y);
        assert!((l.moment - m).norm() < 1e-14);
    }

    #[test]
    fn the_motor_torque_acts_about_the_thrust_line() {
        let mut p = base();
        p.torque_per_thrust = -0.01;
        p.torque = [-0.02, 0.001, 0.0];
        let (thr, v) = (0.7, 12.0);
        let l = Thruster::new(&p).load(thr, v, &Vector3::zeros());
        let q = -0.01 * p.thrust(thr, v) + thr * (-0.02 + 0.001 * v);
        assert!((l.moment - Vector3::new(q, 0.0, 0.0)).norm() < 1e-15);
        // Tilted up by e, the torque follows d = (cos e, 0, -sin e).
        p.angle = 0.2;
        let l = Thruster::new(&p).load(thr, v, &Vector3::zeros());
        let want = Vector3::new(q * 0.2f64.cos(), 0.0, -q * 0.2f64.sin());
        assert!((l.moment - want).norm() < 1e-15);
    }

    #[test]
    fn a_right_handed_rotor_yaws_the_nose_right_when_pitching_up() {
        // h = (I Omega, 0, 0); -omega x h with omega = (0, q, 0) is (0, 0, q I Omega): a
        // propeller turning clockwise seen from behind yaws a pitching-up aircraft right.
        let mut p = base();
        p.rotor_inertia = 2.0e-5;
        p.rotor_speed = 1000.0;
        let (thr, q) = (0.5, 0.8);
        let l = Thruster::new(&p).load(thr, 0.0, &Vector3::new(0.0, q, 0.0));
        let h = 2.0e-5 * 1000.0 * thr;
        assert!((l.moment - Vector3::new(0.0, 0.0, q * h)).norm() < 1e-15);
        // Yawing right pitches it down; rolling about the spin axis does nothing.
        let l = Thruster::new(&p).load(thr, 0.0, &Vector3::new(0.0, 0.0, q));
        assert!((l.moment - Vector3::new(0.0, -q * h, 0.0)).norm() < 1e-15);
        let l = Thruster::new(&p).load(thr, 0.0, &Vector3::new(q, 0.0, 0.0));
        assert_eq!(l.moment, Vector3::zeros());
    }
}
