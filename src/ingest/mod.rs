//! Reading measured and computed data: CSV tables, flight logs, control schedules.

pub mod log;
pub mod table;

pub use log::{Between, ControlSchedule, FlightLog};
pub use table::{Table, TableError};
