//! Flight dynamics: state, equations of motion, integrator, actuators, open-loop simulation.

pub(crate) mod actuators;
pub(crate) mod eom;
pub(crate) mod integrator;
pub(crate) mod propulsion;
pub(crate) mod simulate;
pub(crate) mod state;
pub(crate) mod summary;

pub use summary::{simulate_summary, SimulateSummary};

pub use actuators::ActuatorModel;
pub use eom::{AeroModel, Air, Eval, Plant, Surfaces};
pub use integrator::rk4_step;
pub use propulsion::{PropulsionLoad, Thruster};
pub use simulate::{
    simulate, write_csv, InitialCondition, Sample, SimConfig, SimError, SimResult, COLUMNS,
};
pub use state::{dcm_body_from_ned, euler_from_quat, ix, quat_from_euler, State, StateVec, NX};
