//! Fixed-step classical Runge-Kutta (RK4) over the plant, with the quaternion renormalised
//! after each step (its norm drifts by O(dt^5) per step otherwise).

use super::eom::{Air, Plant, Surfaces};
use super::state::{ix, StateVec};

/// One RK4 step of length `dt` with the surfaces and air held over the step.
#[inline]
pub fn rk4_step(plant: &Plant, x: &StateVec, s: &Surfaces, air: &Air, dt: f64) -> StateVec {
    let k1 = plant.derivative(x, s, air);
    let k2 = plant.derivative(&(x + k1 * (0.5 * dt)), s, air);
    let k3 = plant.derivative(&(x + k2 * (0.5 * dt)), s, air);
    let k4 = plant.derivative(&(x + k3 * dt), s, air);
    let mut next = x + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0);
    normalize_quat(&mut next);
    next
}

/// Scales the quaternion part of the state back to unit length.
#[inline]
pub fn normalize_quat(x: &mut StateVec) {
    let n = (x[ix::Q0] * x[ix::Q0]
        + x[ix::Q0 + 1] * x[ix::Q0 + 1]
        + x[ix::Q0 + 2] * x[ix::Q0 + 2]
        + x[ix::Q0 + 3] * x[ix::Q0 + 3])
        .sqrt();
    for i in 0..4 {
        x[ix::Q0 + i] /= n;
    }
}
