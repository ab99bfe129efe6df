//! The aircraft model: file format, terms, validation, revisions and diffs.

pub mod aircraft;
pub mod diff;
pub mod load;
pub mod revision;
pub mod term;

pub use aircraft::{Actuators, AeroTerm, Aircraft, Geometry, HistoryEntry, MassProps, Propulsion};
pub use load::{check_str, load, ModelError, Report};
pub use term::{Coef, Monomial, Regressor};
