//! Reading measured and computed data: CSV tables, flight logs, control schedules, and the
//! characterization importers (Tornado, AVL, CAD mass properties).

pub mod avl;
pub mod derivs;
pub mod log;
pub mod mass;
pub mod table;
pub mod tornado;

pub use log::{ControlSchedule, FlightLog};
pub use table::{Table, TableError};
