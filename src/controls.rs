//! The control inputs in conventions.md's terms: elevator, rudder and throttle. A base module
//! that the flight-log reader ([`crate::ingest`]) and the equations of motion
//! ([`crate::dynamics`]) both use.

/// Surface positions and throttle the aerodynamics see (after the actuators).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Surfaces {
    /// Left elevator, trailing edge down positive (rad).
    pub de_l: f64,
    /// Right elevator, trailing edge down positive (rad).
    pub de_r: f64,
    /// Rudder, trailing edge left positive (rad).
    pub dr: f64,
    /// Throttle 0..1.
    pub thr: f64,
}

impl Surfaces {
    /// de_sym = (de_l + de_r) / 2 (conventions.md).
    pub fn de_sym(&self) -> f64 {
        0.5 * (self.de_l + self.de_r)
    }
    /// de_asy = (de_l - de_r) / 2 (conventions.md).
    pub fn de_asy(&self) -> f64 {
        0.5 * (self.de_l - self.de_r)
    }
    /// From symmetric and anti-symmetric elevator: de_l = de_sym + de_asy, de_r = de_sym - de_asy.
    pub fn from_sym(de_sym: f64, de_asy: f64, dr: f64, thr: f64) -> Surfaces {
        Surfaces {
            de_l: de_sym + de_asy,
            de_r: de_sym - de_asy,
            dr,
            thr,
        }
    }
}
