//! Flight-log identification (thesis 4.5; Klein & Morelli, "Aircraft System Identification").

pub mod compat;
pub mod consider;
pub mod data;
pub mod equation_error;
pub mod filter_error;
pub mod frequency_domain;
pub mod frequency_output_error;
pub mod identifiability;
pub mod identify;
pub mod output_error;
pub mod regression;
pub mod smooth;
pub mod stepwise;
pub(crate) mod summary;
pub mod turbulence;

pub use summary::{summary, Asked, IdentifySummary};
