//! mavid: characterize micro air vehicles and identify their flight-dynamics models.
//!
//! The library mirrors the pipeline: [`model`] (aircraft file), [`environment`] (atmosphere, turbulence), [`dynamics`]
//! (equations of motion, integrator, actuators, simulation), [`ingest`] (CSV tables, flight
//! logs, importers), [`airdata`] (flight-path reconstruction of logs without air-flow vanes),
//! [`fit`] and [`build`] (characterization), [`linear`] (trim, Jacobian,
//! modes), [`export`] (other simulators' model files), [`ident`] (identification), [`validate`] and [`discover`], [`closed_loop`] (sensors,
//! autopilot, missions), [`testflight`], [`report`] and [`pipeline`]. It never sees the command
//! line: the `mavid` binary (`src/main.rs`, `src/cli/`) parses arguments, prints results and
//! sets the exit status. Frames, units and signs follow `docs/conventions.md` (SI inside; NED
//! earth frame; body x forward, y right, z down).

#![warn(missing_docs)]

pub mod airdata;
pub mod build;
pub mod closed_loop;
pub mod controls;
pub mod discover;
pub mod dynamics;
pub mod environment;
pub mod export;
pub mod fit;
pub mod format;
pub mod freq;
pub mod ingest;
pub mod io;
pub mod limits;
pub mod linear;
pub mod model;
pub mod numerics;
pub mod pipeline;
pub mod progress;
pub mod report;
pub mod testflight;
pub(crate) mod toml_file;
pub mod validate;

/// Standard gravity (m/s^2), conventions.md.
pub const G0: f64 = 9.80665;

/// Degrees per radian (180 / pi): the factor of an angle shown or read in degrees.
pub const DEG_PER_RAD: f64 = 180.0 / std::f64::consts::PI;

/// Radians per degree (pi / 180).
pub const RAD_PER_DEG: f64 = std::f64::consts::PI / 180.0;
pub mod ident;
