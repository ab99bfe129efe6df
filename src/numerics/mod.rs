//! Numerics that no vehicle model owns (as JSBSim keeps `src/math/`): finite-difference
//! derivatives ([`diff`]), the Levenberg-Marquardt driver ([`lm`]), least-squares kernels
//! ([`lstsq`]), white-noise levels ([`noise`]), interpolation in sampled signals ([`interp`]) and a reproducible random
//! generator ([`rng`]), and the [`rms`] of a signal. Nothing here depends on the vehicle modules.

pub mod diff;
pub mod interp;
pub mod lm;
pub mod lstsq;
pub mod noise;
pub mod rng;

/// Root mean square of a signal (0 for an empty one).
pub fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
}
