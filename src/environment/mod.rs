//! The air the vehicle flies through, apart from the vehicle (as JSBSim keeps
//! `models/atmosphere/`): the atmosphere (density, temperature, pressure with altitude) and
//! turbulence (Dryden linear and rotational gusts), and [`Air`], the wind and gusts the aircraft
//! meets at one instant.

use nalgebra::Vector3;

pub(crate) mod atmosphere;
pub(crate) mod turbulence;

pub use atmosphere::{Atmosphere, OutOfRange};
pub use turbulence::{Dryden, Gusts, Turbulence};

/// The air the aircraft flies through at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Air {
    /// Wind velocity in the earth frame (m/s, NED).
    pub wind_ned: Vector3<f64>,
    /// Time derivative of the wind seen by the aircraft (m/s^2, NED); zero for a steady wind.
    pub wind_ned_dot: Vector3<f64>,
    /// Rotational gust (rad/s, body): the aerodynamic rates are the body rates minus these.
    pub gust_rates: Vector3<f64>,
}
