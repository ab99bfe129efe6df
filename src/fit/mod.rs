//! Fitting wind-tunnel sweeps (thesis 5.5.1): least squares by faer QR with the alpha order
//! chosen by the data, robust (Huber) and constrained (clarabel QP) options, anomaly flags.
//! [`synth`] makes the repo's reconstructed AVCAAF sweeps from the thesis' published fits.

pub mod fits_file;
pub(crate) mod ls;
pub(crate) mod stats;
pub(crate) mod summary;
pub(crate) mod sweep;
pub mod synth;

pub use summary::{coef_fit_summary, fit_summary, CoefFitSummary, FitSummary};

pub use sweep::{
    fit_all, fit_coef, fit_files, CoefFit, Constraint, FitError, FitOptions, FitTerm, SweepData,
};
