//! The aircraft model: file format, terms, validation, revisions and diffs.

pub(crate) mod aircraft;
pub(crate) mod diff;
pub(crate) mod load;
pub(crate) mod revision;
pub(crate) mod summary;
pub(crate) mod term;

pub use summary::{
    aircraft_summary, inspect_summary, AircraftSummary, DiffSummary, InspectSummary,
};

pub use aircraft::{
    Actuators, AeroTerm, Aircraft, Geometry, HistoryEntry, MassProps, Propulsion,
    PROPULSION_OPTIONAL,
};
pub use diff::diff;
pub use load::{check_str, load, ModelError, Report};
pub use revision::{child_of, content_hash, rebuilt, save};
pub use term::{Coef, Monomial, Regressor};
