//! Numerics that no vehicle model owns (as JSBSim keeps `src/math/`): finite-difference
//! derivatives ([`diff`]), the Levenberg-Marquardt driver ([`lm`]), least-squares kernels
//! ([`lstsq`]), interpolation in sampled signals ([`interp`]) and a reproducible random
//! generator ([`rng`]). Nothing here depends on the vehicle modules.

pub mod diff;
pub mod interp;
pub mod lm;
pub mod lstsq;
pub mod rng;
