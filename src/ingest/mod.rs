//! Reading measured and computed data: CSV tables, flight logs (CSV, column maps, PX4 ULog,
//! MAT files), control schedules, and the characterization importers (Tornado, AVL, CAD mass
//! properties, MAT parameter sets).

pub mod avl;
pub(crate) mod colmap;
pub(crate) mod derivs;
pub(crate) mod kinematics;
pub(crate) mod load;
pub(crate) mod log;
pub mod mass;
pub mod mat;
pub(crate) mod numeric_csv;
pub mod params;
pub mod plausibility;
pub(crate) mod px4;
pub(crate) mod summary;
pub(crate) mod table;
pub mod tornado;
pub mod ulog;

pub use summary::{log_summary, LogSummary};

pub use colmap::{read_mapped_csv, ColumnMap, ColumnRef, MapError};
pub use derivs::{transfer_to_cg, AngleUnit, ControlMap, Derivative, DerivativeSet, Reference};
pub use kinematics::quat_to_euler;
pub use load::{
    load_log, load_log_detailed, load_logs, LoadError, LoadOptions, LoadedLog, LogKind, LogSpec,
};
pub use log::{
    layout_columns, FlightLog, AIR_ANGLES, INERTIAL_VELOCITY, OPTIONAL as OPTIONAL_COLUMNS,
    POSITION, REQUIRED as REQUIRED_COLUMNS,
};
pub use mat::{is_mat, MatColumns, MatError, MatFile, MatValue, MatVar, NumClass};
pub use params::{read_parameters, ParamError, ParameterSet, SetMass};
pub use px4::{
    read_ulog, ulog_flight_log, Px4Error, ServoChannel, ServoMap, TopicReport, UlogFlightLog,
    UlogOptions,
};
pub use table::{is_gzip, read_text, Table, TableError};
