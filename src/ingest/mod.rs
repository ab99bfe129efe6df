//! Reading measured and computed data: CSV tables, flight logs (CSV, column maps, PX4 ULog),
//! control schedules, and the characterization importers (Tornado, AVL, CAD mass properties).

pub mod avl;
pub mod colmap;
pub mod derivs;
pub mod kinematics;
pub mod load;
pub mod log;
pub mod mass;
pub mod px4;
pub mod table;
pub mod tornado;
pub mod ulog;

pub use log::{Between, ControlSchedule, FlightLog};
pub use table::{Table, TableError};
