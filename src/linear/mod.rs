//! Trim, linearization and modal analysis (thesis section 5.6).
//!
//! [`trim`] finds the steady flight condition on the nonlinear plant, [`jacobian`] linearizes
//! the plant there (12-state Euler-angle model), [`decoupled`] takes the thesis' longitudinal
//! and lateral-directional models out of it with the dimensional derivatives of Tables 5-5 and
//! 5-8, [`modes`] finds and names the modes, [`check`] compares them with a spec of bands.

pub mod check;
pub mod decoupled;
pub mod export;
pub mod jacobian;
pub mod modes;
pub(crate) mod summary;
pub mod trim;

pub use summary::{
    analysis_summary, linearize_summary, modes_summary, AnalysisSummary, CheckResult, CheckSummary,
    LinearizeSummary, ModesSummary, TrimBrief, TrimFailure, TrimSummary, TrimValues,
};

use crate::dynamics::Plant;
use crate::environment::atmosphere::Atmosphere;
use crate::model::Aircraft;
use decoupled::{Axes, Model};
use jacobian::Linear;
use modes::{Analysis, Scales};
use trim::{Condition, Trim, TrimError};

/// Everything `mavid linearize` reports for one flight condition.
#[derive(Debug, Clone)]
pub struct Report {
    /// The trim the models are taken at.
    pub trim: Trim,
    /// The full 12-state linear model (body axes) about the trim.
    pub linear: Linear,
    /// Modes of the full 12-state model.
    pub full: Analysis,
    /// The decoupled longitudinal model (u, w, q, theta; de_sym) in `axes`.
    pub lon: Model,
    /// Modes of the longitudinal model.
    pub lon_modes: Analysis,
    /// The decoupled lateral-directional model (beta, p, r, phi, psi; de_asy, dr) in `axes`.
    pub lat: Model,
    /// Modes of the lateral-directional model.
    pub lat_modes: Analysis,
    /// The axes of the decoupled models (stability or body).
    pub axes: Axes,
}

/// Why [`analyze`] could not finish.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalyzeError {
    /// No trim at the condition (the reasons and the closest point).
    #[error(transparent)]
    Trim(#[from] TrimError),
    /// The modal analysis of one of the linear models failed.
    #[error("modal analysis of the linear model: {0}")]
    Modes(#[from] modes::ModesError),
}

/// Trims, linearizes and finds the modes of the full and the decoupled models (the scales of
/// the eigenvectors from the condition's speed and the aircraft's b, c); errors when the trim or
/// a modal analysis fails.
pub fn analyze(
    aircraft: &Aircraft,
    atmosphere: Atmosphere,
    cond: &Condition,
    axes: Axes,
) -> Result<Report, AnalyzeError> {
    let plant = Plant::new(aircraft, atmosphere);
    let t = trim::trim(aircraft, &plant, cond)?;
    let lin = jacobian::linearize(&plant, &t);
    let scales = Scales {
        v0: Some(cond.speed),
        b: Some(aircraft.geometry.b),
        c: Some(aircraft.geometry.c),
    };
    let full_names: Vec<String> = jacobian::STATES.iter().map(|s| s.to_string()).collect();
    let full = modes::analyze(&lin.a_dyn(), &full_names, &scales)?;
    let lon = decoupled::longitudinal(&lin, axes);
    let lon_modes = modes::analyze(&lon.a, &lon.states, &scales)?;
    let lat = decoupled::lateral(&lin, axes);
    let lat_modes = modes::analyze(&lat.a, &lat.states, &scales)?;
    Ok(Report {
        trim: t,
        linear: lin,
        full,
        lon,
        lon_modes,
        lat,
        lat_modes,
        axes,
    })
}
