//! Reading measured and computed data: CSV tables, flight logs, control schedules.

pub mod colmap;
pub mod kinematics;
pub mod load;
pub mod log;
pub mod px4;
pub mod table;
pub mod ulog;

pub use log::{Between, ControlSchedule, FlightLog};
pub use table::{Table, TableError};
