//! The measurement equations of the reconstruction (attitude, GPS/EKF velocity and position,
//! barometric height, pitot airspeed, side force or a sideslip prior) and the white-noise
//! level of a logged channel.

use super::state::{air_data, v3, ATT, GYRO, N, PITOT, POS, VEL, WIND, X};
use crate::dynamics::AeroModel;
use crate::model::{Aircraft, Coef, Regressor};
pub(crate) use crate::numerics::noise::{white_noise_sigma, wrap};
use nalgebra::{RowSVector, Vector3};

/// A measured quantity, one scalar update of the filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Channel {
    /// An Euler angle (0 phi, 1 theta, 2 psi), rad.
    Attitude(usize),
    /// Inertial velocity (0 vn, 1 ve, 2 vd), m/s.
    Velocity(usize),
    /// Position (0 n, 1 e, 2 d), m.
    Position(usize),
    /// Barometric height h = -d, m.
    Height,
    /// Pitot airspeed k |v - w|, m/s.
    Airspeed,
    /// Lateral specific force ay = b_ay + qbar S CY / m, m/s^2.
    SideForce,
    /// The sideslip prior beta = 0, rad.
    SideslipPrior,
}

impl Channel {
    /// The log column the channel compares with (the prior's name for the prior).
    pub fn name(self) -> &'static str {
        match self {
            Channel::Attitude(i) => ["phi", "theta", "psi"][i],
            Channel::Velocity(i) => ["vn", "ve", "vd"][i],
            Channel::Position(i) => ["n", "e", "d"][i],
            Channel::Height => "h",
            Channel::Airspeed => "V",
            Channel::SideForce => "ay",
            Channel::SideslipPrior => "beta_prior",
        }
    }

    /// Whether innovations are angles, wrapped to (-pi, pi].
    pub fn is_angle(self) -> bool {
        matches!(self, Channel::Attitude(_))
    }
}

/// What a sample gives the nonlinear measurement equations besides the state: the measured
/// body rates, the controls, the air density and the pitot's airspeed.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Context {
    pub gyro: Vector3<f64>,
    /// de_sym, de_asy, dr (rad), thr (0..1).
    pub controls: [f64; 4],
    pub rho: f64,
    /// The pitot's airspeed (m/s): the side force's dynamic pressure, so that the side force
    /// tells the sideslip and not the airspeed (which the aircraft model would then set).
    pub airspeed: f64,
}

/// The aircraft's side-force model: ay = qbar S CY(alpha, beta, p_hat, q_hat, r_hat,
/// controls) / m, with CY from the aircraft file.
#[derive(Debug, Clone)]
pub struct SideForceModel {
    aero: AeroModel,
    s: f64,
    b: f64,
    c: f64,
    m: f64,
    /// dCY/dbeta of the file's linear beta term (1/rad).
    pub cy_beta: f64,
}

/// How well an aircraft file's side-force model is taken to hold, as an equivalent sideslip
/// (rad, 0.5 deg): the side force is no better a sideslip sensor than that.
const MODEL_SIDESLIP_SIGMA: f64 = 0.5 * crate::RAD_PER_DEG;

/// Correlation time of the side-force model's error (s): a manoeuvre's length.
const MODEL_ERROR_TIME: f64 = 0.5;

/// The smallest |CY_beta| (1/rad) that makes the side force a usable sideslip sensor: below
/// it, 1 deg of sideslip moves ay by under about 0.02 m/s^2 on a small UAV, less than an
/// IMU's noise.
const MIN_CY_BETA: f64 = 0.05;

impl SideForceModel {
    /// The side-force model of `ac`, or None when its CY has no beta term of at least
    /// `MIN_CY_BETA` in magnitude (then the side force says nothing about sideslip).
    pub fn of(ac: &Aircraft) -> Option<SideForceModel> {
        let beta = crate::model::Monomial::of(&[(Regressor::Beta, 1)]);
        let cy_beta = ac.term(Coef::CY, &beta).map_or(0.0, |t| t.value);
        (cy_beta.abs() >= MIN_CY_BETA).then(|| SideForceModel {
            aero: AeroModel::new(ac),
            s: ac.geometry.s,
            b: ac.geometry.b,
            c: ac.geometry.c,
            m: ac.mass.m,
            cy_beta,
        })
    }

    /// The lateral specific force (m/s^2) of state `x` without the accelerometer bias, at the
    /// measured dynamic pressure: only the flow angles come from the state.
    fn ay(&self, x: &X, ctx: &Context) -> f64 {
        let [_, alpha, beta] = air_data(x);
        let v = ctx.airspeed;
        if v.is_nan() || v <= 0.0 {
            return 0.0;
        }
        let w = ctx.gyro - v3(x, GYRO);
        let mut reg = [0.0; Regressor::COUNT];
        reg[Regressor::Alpha.index()] = alpha;
        reg[Regressor::Beta.index()] = beta;
        reg[Regressor::PHat.index()] = w.x * self.b / (2.0 * v);
        reg[Regressor::QHat.index()] = w.y * self.c / (2.0 * v);
        reg[Regressor::RHat.index()] = w.z * self.b / (2.0 * v);
        reg[Regressor::DeSym.index()] = ctx.controls[0];
        reg[Regressor::DeAsy.index()] = ctx.controls[1];
        reg[Regressor::Dr.index()] = ctx.controls[2];
        reg[Regressor::Thr.index()] = ctx.controls[3];
        self.scale(ctx) * self.aero.coefficient(Coef::CY, &reg)
    }

    /// qbar S / m (m/s^2 per unit CY) at the sample's measured airspeed.
    fn scale(&self, ctx: &Context) -> f64 {
        0.5 * ctx.rho * ctx.airspeed * ctx.airspeed * self.s / self.m
    }

    /// The side force's error variance ((m/s^2)^2) beyond the accelerometer's noise, per
    /// sample of interval `dt` (s): the model's, the side force of [`MODEL_SIDESLIP_SIGMA`] of
    /// sideslip, correlated over [`MODEL_ERROR_TIME`] and so counted as white noise of
    /// 2 tau / dt times its variance (a correlated error averages out no faster than that).
    pub(crate) fn model_variance(&self, ctx: &Context, dt: f64) -> f64 {
        let white = 2.0 * MODEL_ERROR_TIME / dt.max(1e-6);
        (self.scale(ctx) * self.cy_beta * MODEL_SIDESLIP_SIGMA).powi(2) * white.max(1.0)
    }
}

/// A measurement's predicted value and its row of the measurement matrix.
pub(crate) struct Predicted {
    pub value: f64,
    pub h: RowSVector<f64, N>,
}

/// The row with a one at state `k`.
fn unit(k: usize) -> RowSVector<f64, N> {
    let mut h = RowSVector::<f64, N>::zeros();
    h[k] = 1.0;
    h
}

/// The row d f / d x of a scalar function of the state, by central differences.
fn numeric_row(f: impl Fn(&X) -> f64, x: &X) -> RowSVector<f64, N> {
    let mut h = RowSVector::<f64, N>::zeros();
    for j in 0..N {
        let d = 1e-6 * x[j].abs().max(1.0);
        let (mut a, mut b) = (*x, *x);
        a[j] += d;
        b[j] -= d;
        h[j] = (f(&a) - f(&b)) / (2.0 * d);
    }
    h
}

/// The prediction of channel `ch` at state `x`.
pub(crate) fn predict(
    ch: Channel,
    x: &X,
    ctx: &Context,
    side: Option<&SideForceModel>,
) -> Predicted {
    match ch {
        Channel::Attitude(i) => lin(x, ATT + i, 1.0),
        Channel::Velocity(i) => lin(x, VEL + i, 1.0),
        Channel::Position(i) => lin(x, POS + i, 1.0),
        Channel::Height => lin(x, POS + 2, -1.0),
        Channel::Airspeed => {
            let rel = v3(x, VEL) - v3(x, WIND);
            let v = rel.norm().max(1e-9);
            let k = x[PITOT];
            let mut h = RowSVector::<f64, N>::zeros();
            for i in 0..3 {
                h[VEL + i] = k * rel[i] / v;
                h[WIND + i] = -k * rel[i] / v;
            }
            h[PITOT] = v;
            Predicted { value: k * v, h }
        }
        Channel::SideForce => {
            let m = side.expect("side force channel only with a model");
            let bias = super::state::ACCEL + 1;
            let f = |x: &X| m.ay(x, ctx) + x[bias];
            Predicted {
                value: f(x),
                h: numeric_row(f, x),
            }
        }
        Channel::SideslipPrior => {
            let f = |x: &X| air_data(x)[2];
            Predicted {
                value: f(x),
                h: numeric_row(f, x),
            }
        }
    }
}

fn lin(x: &X, k: usize, sign: f64) -> Predicted {
    Predicted {
        value: sign * x[k],
        h: unit(k) * sign,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::rng::Rng;

    #[test]
    fn white_noise_level_is_found_under_a_manoeuvre() {
        // A 0.2 Hz, 5 rad swing sampled at 100 Hz plus white noise of 0.01: the estimate
        // finds the noise, not the swing.
        let mut rng = Rng::new(3);
        let y: Vec<f64> = (0..9000)
            .map(|i| {
                let t = i as f64 * 0.01;
                5.0 * (0.4 * std::f64::consts::PI * t).sin() + 0.01 * rng.normal()
            })
            .collect();
        let s = white_noise_sigma(&y, false).unwrap();
        assert!((s / 0.01 - 1.0).abs() < 0.05, "sigma {s}");
        assert!(white_noise_sigma(&[1.0, f64::NAN], false).is_none());
    }

    #[test]
    fn wrapped_angles_and_the_pitot_row() {
        assert!((wrap(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap(-0.1 + std::f64::consts::TAU) + 0.1).abs() < 1e-12);
        let mut x = X::zeros();
        x[VEL] = 12.0;
        x[WIND + 1] = 5.0;
        x[PITOT] = 1.1;
        let ctx = Context {
            gyro: Vector3::zeros(),
            controls: [0.0; 4],
            rho: 1.2,
            airspeed: 13.0,
        };
        let p = predict(Channel::Airspeed, &x, &ctx, None);
        assert!((p.value - 1.1 * 13.0).abs() < 1e-12);
        let f = |x: &X| x[PITOT] * (v3(x, VEL) - v3(x, WIND)).norm();
        let num = numeric_row(f, &x);
        assert!((p.h - num).norm() < 1e-6);
    }
}
