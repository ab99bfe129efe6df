//! The air the vehicle flies through, apart from the vehicle (as JSBSim keeps
//! `models/atmosphere/`): the atmosphere (density, temperature, pressure with altitude) and
//! turbulence (Dryden linear and rotational gusts).

pub mod atmosphere;
pub mod turbulence;
