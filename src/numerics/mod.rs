//! Numerics that no vehicle model owns (as JSBSim keeps `src/math/`): a reproducible random
//! generator.

pub mod rng;
