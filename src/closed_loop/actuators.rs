//! Actuators of thesis section 6.2 as a swappable part: +-20 deg on each elevator, +-25 deg on
//! the rudder, 260 deg/s on every servo, an optional pure delay. Built on
//! [`crate::dynamics::ActuatorModel`].

use crate::dynamics::{ActuatorModel, Surfaces};
use crate::model::Actuators as Spec;

/// The actuator part of the closed loop: turns the controller's servo commands into the
/// surface positions the plant sees, one plant step at a time.
pub trait Actuators {
    /// Advances the surfaces over a plant step `dt` under the servo command `cmd` issued at `t`.
    fn step(&mut self, t: f64, cmd: Surfaces, dt: f64) -> Surfaces;
}

/// Section 6.2's limits.
pub fn avcaaf_spec(delay: Option<f64>) -> Spec {
    Spec {
        de_limit: Some(20f64.to_radians()),
        dr_limit: Some(25f64.to_radians()),
        rate_limit: Some(260f64.to_radians()),
        delay,
        lag: None,
    }
}

/// Servos with position and rate limits and delay.
#[derive(Debug, Clone)]
pub struct Servos(pub ActuatorModel);

impl Servos {
    /// Servos with the limits of `spec`, the surfaces at the (limited) `initial` command at
    /// time `t0` (s).
    pub fn new(spec: Spec, t0: f64, initial: Surfaces) -> Servos {
        Servos(ActuatorModel::new(spec, t0, initial))
    }
}

impl Actuators for Servos {
    fn step(&mut self, t: f64, cmd: Surfaces, dt: f64) -> Surfaces {
        self.0.step(t, cmd, dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn section_6_2_limits() {
        let mut s = Servos::new(avcaaf_spec(None), 0.0, Surfaces::default());
        let cmd = Surfaces {
            de_l: 1.0,
            de_r: -1.0,
            dr: 1.0,
            thr: 0.3,
        };
        let p = s.step(0.0, cmd, 0.01);
        // 260 deg/s over 10 ms: 2.6 deg.
        assert!((p.de_l - 2.6f64.to_radians()).abs() < 1e-12);
        let mut p = p;
        for k in 1..200 {
            p = s.step(k as f64 * 0.01, cmd, 0.01);
        }
        assert!((p.de_l - 20f64.to_radians()).abs() < 1e-12);
        assert!((p.de_r + 20f64.to_radians()).abs() < 1e-12);
        assert!((p.dr - 25f64.to_radians()).abs() < 1e-12);
    }
}
