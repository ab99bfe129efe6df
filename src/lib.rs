//! mavid: characterize micro air vehicles and identify their flight-dynamics models.
//!
//! The library mirrors the pipeline: [`model`] (aircraft file), [`atmosphere`], [`dynamics`]
//! (equations of motion, integrator, actuators, simulation), [`ingest`] (CSV tables, flight
//! logs), [`commands`] (what each `mavid` subcommand does). Frames, units and signs follow
//! `conventions.md` (SI inside; NED earth frame; body x forward, y right, z down).

pub mod atmosphere;
pub mod build;
pub mod closed_loop;
pub mod commands;
pub mod discover;
pub mod dynamics;
pub mod fit;
pub mod ingest;
pub mod linear;
pub mod model;
pub mod pipeline;
pub mod report;
pub mod testflight;
pub mod validate;

/// Standard gravity (m/s^2), conventions.md.
pub const G0: f64 = 9.80665;
pub mod ident;
