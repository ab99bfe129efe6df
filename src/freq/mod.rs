//! Frequency-domain analysis of flight data: finite Fourier transforms on any grid
//! ([`transform`]), frequency responses with coherence and random error ([`response`]; at a
//! periodic input's own harmonics, [`periodic`]),
//! a model's response beside a measured one ([`mod@compare`]), low-order equivalent systems with
//! a time delay ([`loes`]) and orthogonal multisine inputs
//! of low peak factor ([`multisine`]). Frequencies in Hz everywhere outside the formulas.

pub mod channels;
pub mod compare;
pub mod loes;
pub mod multisine;
pub mod periodic;
pub mod response;
pub mod transform;

pub use channels::Record;
pub use compare::{
    agreement, compare, held_model_response, model_condition, model_points, response_pair,
    Agreement, Comparison, ModelPoint, ModelTrim, DEFAULT_POINTS,
};
pub use loes::{fit as fit_loes, Loes, LoesError, Method as LoesMethod, Spec as LoesSpec};
pub use multisine::{design as design_multisine, relative_peak_factor, Design, DesignError};
pub use periodic::{periodic_response, Periodic, PeriodicError, PeriodicResponse};
pub use response::{
    bandwidth, frequency_response, model_response, multi_input_response, Bandwidth, Options, Point,
};
pub use transform::{
    dft, dft_at, harmonic_grid, linear_response, log_grid, reconstruction_factor, C64,
};
