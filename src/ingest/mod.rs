//! Reading measured and computed data: CSV tables, flight logs (CSV, column maps, PX4 ULog,
//! ArduPilot DataFlash, MAT files), log listings, control schedules, and the characterization
//! importers (Tornado, AVL, CAD mass properties, MAT parameter sets).

pub(crate) mod ardupilot;
pub mod avl;
pub mod avl_input;
pub(crate) mod colmap;
pub mod dataflash;
pub(crate) mod derivs;
pub(crate) mod kinematics;
pub(crate) mod listing;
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

pub use listing::{list_log, ListedField, ListedTopic, LogListing};
pub use summary::{log_summary, LogSummary};

pub use ardupilot::{dataflash_flight_log, density};
pub use colmap::{read_mapped_csv, ColumnMap, ColumnRef, MapError};
pub use dataflash::{is_dataflash, DataFlash, DataflashError, DfField, DfFormat};
pub use derivs::{
    transfer_to_cg, Absent, AngleUnit, ControlMap, Derivative, DerivativeSet, Reference,
};
pub use kinematics::quat_to_euler;
pub use load::{
    load_log, load_log_detailed, load_logs, LoadError, LoadOptions, LoadedLog, LogKind, LogSpec,
};
pub use log::{
    layout_columns, ColumnsRead, FlightLog, AIR_ANGLES, INERTIAL_VELOCITY,
    OPTIONAL as OPTIONAL_COLUMNS, POSITION, REQUIRED as REQUIRED_COLUMNS,
};
pub use mat::{is_mat, MatColumns, MatError, MatFile, MatValue, MatVar, NumClass};
pub use params::{read_parameters, ParamError, ParameterSet, SetMass};
pub use px4::{
    read_ulog, ulog_flight_log, LogFamily, Px4Error, ServoChannel, ServoMap, TopicReport,
    UlogFlightLog, UlogOptions,
};
pub use table::{is_gzip, read_text, Table, TableError};
