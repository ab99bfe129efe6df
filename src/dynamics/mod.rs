//! Flight dynamics: state, equations of motion, integrator, actuators, open-loop simulation.

pub mod actuators;
pub mod eom;
pub mod integrator;
pub mod simulate;
pub mod state;

pub use actuators::ActuatorModel;
pub use eom::{AeroModel, Air, Eval, Plant, Surfaces};
pub use integrator::rk4_step;
pub use simulate::{simulate, InitialCondition, Sample, SimConfig, SimError, SimResult};
pub use state::{State, StateVec, NX};
