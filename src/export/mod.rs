//! Exports of an aircraft model to other simulators: [`mod@jsbsim`] writes a JSBSim 1.3 aircraft
//! (docs/export.md).

pub mod jsbsim;

pub use jsbsim::{
    jsbsim, JsbsimError, JsbsimExport, JsbsimOptions, COMMANDS, DEFAULT_DT,
    DEFAULT_REFERENCE_ALTITUDE, PLANET_RADIUS, POSITIONS,
};
