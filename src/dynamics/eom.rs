//! The nonlinear equations of motion (thesis ch. 3, for an asymmetric aircraft) with the
//! conventions.md aerodynamic and thrust model. `Plant::evaluate` is the one pure function
//! `state, surfaces, air -> derivative` that every stage (simulation, trim, linearization,
//! identification) uses.

use super::propulsion::Thruster;
use super::state::{dcm_body_from_ned, ix, StateVec};
use crate::environment::atmosphere::Atmosphere;
use crate::model::term::{Coef, Regressor};
use crate::model::{Aircraft, Geometry, MassProps};
use crate::G0;
use nalgebra::{Matrix3, Vector3};

pub use crate::controls::Surfaces;
pub use crate::environment::Air;

/// Most factors a compiled term may have (products of more regressors are evaluated by
/// splitting powers: alpha^2*beta counts as one factor alpha^2 and one beta).
const MAX_FACTORS: usize = 4;
/// Highest power kept in the table of regressor powers.
const MAX_POWER: usize = 4;
/// Slot of the constant 1 in the power table.
const ONE: u8 = 0;

/// One compiled term of coefficient `coef`: value times the product of power-table entries.
#[derive(Debug, Clone, Copy)]
struct CTerm {
    coef: u8,
    value: f64,
    idx: [u8; MAX_FACTORS],
}

/// The aerodynamic model compiled for fast evaluation: one flat, branch-free list of terms
/// over a table of regressor powers x_r^k (k = 1..=4), computed once per evaluation.
#[derive(Debug, Clone)]
pub struct AeroModel {
    /// Sum of the constant terms of each coefficient.
    constants: [f64; 6],
    /// Terms linear in one regressor: (coefficient, regressor, value), the common case.
    linear: Vec<(u8, u8, f64)>,
    terms: Vec<CTerm>,
    /// Highest power each regressor is used at.
    max_power: [u8; Regressor::COUNT],
    /// Terms that do not fit the compact form (more factors or higher powers).
    general: Vec<(usize, crate::model::Monomial, f64)>,
    uses_alpha_dot: bool,
}

/// Slot of x_r^k in the power table.
#[inline]
fn slot(r: usize, k: usize) -> u8 {
    (1 + r * MAX_POWER + (k - 1)) as u8
}

impl AeroModel {
    /// Compiles the `[[aero]]` terms of `a`: constants summed, single linear terms in a flat
    /// list, other products over the power table, terms beyond 4 factors or power 4 kept general.
    pub fn new(a: &Aircraft) -> AeroModel {
        let mut terms = Vec::new();
        let mut constants = [0.0; 6];
        let mut linear = Vec::new();
        let mut general = Vec::new();
        let mut max_power = [0u8; Regressor::COUNT];
        let mut uses_alpha_dot = false;
        for t in &a.aero {
            let f = t.term.factors();
            uses_alpha_dot |= f.iter().any(|(r, _)| *r == Regressor::AlphaDotHat);
            if f.is_empty() {
                constants[t.coef.index()] += t.value;
                continue;
            }
            if f.len() == 1 && f[0].1 == 1 {
                linear.push((t.coef.index() as u8, f[0].0.index() as u8, t.value));
                continue;
            }
            if f.len() > MAX_FACTORS || f.iter().any(|(_, p)| *p as usize > MAX_POWER) {
                general.push((t.coef.index(), t.term.clone(), t.value));
                continue;
            }
            let mut idx = [ONE; MAX_FACTORS];
            for (i, &(r, p)) in f.iter().enumerate() {
                idx[i] = slot(r.index(), p as usize);
                max_power[r.index()] = max_power[r.index()].max(p as u8);
            }
            terms.push(CTerm {
                coef: t.coef.index() as u8,
                value: t.value,
                idx,
            });
        }
        AeroModel {
            constants,
            linear,
            terms,
            max_power,
            general,
            uses_alpha_dot,
        }
    }

    /// Whether any term uses alpha_dot_hat (the force equations are then implicit).
    pub fn uses_alpha_dot(&self) -> bool {
        self.uses_alpha_dot
    }

    /// The six coefficients (CL, CD, CY, Cl, Cm, Cn) at regressor values `x`.
    #[inline]
    pub fn coefficients(&self, x: &[f64; Regressor::COUNT]) -> [f64; 6] {
        let mut c = self.constants;
        for &(k, r, v) in &self.linear {
            c[k as usize] += v * x[r as usize];
        }
        if self.terms.is_empty() && self.general.is_empty() {
            return c;
        }
        let mut pw = [0.0; 1 + Regressor::COUNT * MAX_POWER];
        pw[ONE as usize] = 1.0;
        for r in 0..Regressor::COUNT {
            let mut v = 1.0;
            for k in 1..=self.max_power[r] as usize {
                v *= x[r];
                pw[slot(r, k) as usize] = v;
            }
        }
        for t in &self.terms {
            let [a, b, d, e] = t.idx;
            c[t.coef as usize] +=
                t.value * pw[a as usize] * pw[b as usize] * pw[d as usize] * pw[e as usize];
        }
        for (k, m, v) in &self.general {
            c[*k] += v * m.eval(x);
        }
        c
    }

    /// One coefficient (`coef`) at regressor values `x`; computes all six and keeps one.
    pub fn coefficient(&self, coef: Coef, x: &[f64; Regressor::COUNT]) -> f64 {
        self.coefficients(x)[coef.index()]
    }
}

/// Everything the plant computes at one state: the derivative and the quantities that
/// outputs, trim and identification read.
#[derive(Debug, Clone, Copy)]
pub struct Eval {
    /// State derivative, in the [`StateVec`] order.
    pub xdot: StateVec,
    /// Air-relative velocity in body axes (m/s).
    pub v_air: Vector3<f64>,
    /// True airspeed V = |v_air| (m/s).
    pub airspeed: f64,
    /// Angle of attack atan2(w, u) of the air-relative velocity (rad); 0 below 1e-6 m/s.
    pub alpha: f64,
    /// Sideslip asin(v / V) of the air-relative velocity (rad); 0 below 1e-6 m/s.
    pub beta: f64,
    /// Rate of change of alpha (rad/s), from the air-relative acceleration (wind and its
    /// rate included).
    pub alpha_dot: f64,
    /// Air density at the state's altitude -d (kg/m^3).
    pub rho: f64,
    /// Dynamic pressure rho V^2 / 2 (Pa).
    pub qbar: f64,
    /// Regressor values (alpha, beta, p_hat, ..., thr), indexed by `Regressor::index`.
    pub regressors: [f64; Regressor::COUNT],
    /// CL, CD, CY, Cl, Cm, Cn.
    pub coefficients: [f64; 6],
    /// Thrust magnitude (N), conventions.md: thr (T0 + T1 V + T2 V^2), along the thrust line.
    pub thrust: f64,
    /// Aerodynamic plus thrust force in body axes (N).
    pub force: Vector3<f64>,
    /// Aerodynamic plus propulsion moment about the CG in body axes (N m).
    pub moment: Vector3<f64>,
    /// Specific force at the CG in body axes: (aero + thrust) / m, what an accelerometer reads.
    pub specific_force: Vector3<f64>,
}

/// The aircraft as the equations of motion need it.
#[derive(Debug, Clone)]
pub struct Plant {
    /// Reference area S, span b and chord c of the aircraft file.
    pub geometry: Geometry,
    /// Mass and inertias about the CG of the aircraft file.
    pub mass: MassProps,
    /// The aircraft file's propulsion, compiled.
    pub propulsion: Thruster,
    /// The aerodynamic model, compiled.
    pub aero: AeroModel,
    /// Atmosphere that gives the density at the state's altitude.
    pub atmosphere: Atmosphere,
    /// Inertia tensor about the CG in body axes (kg m^2), thesis eqs. 3.22-3.24.
    pub inertia: Matrix3<f64>,
    /// Inverse of [`Plant::inertia`].
    pub inertia_inv: Matrix3<f64>,
}

/// Below this airspeed (m/s) angles and non-dimensional rates are set to zero (no division by 0).
const V_MIN: f64 = 1e-6;

impl Plant {
    /// The plant of aircraft `a` flying in `atmosphere`. Panics when the inertia tensor is
    /// singular, which a validated aircraft's is not.
    pub fn new(a: &Aircraft, atmosphere: Atmosphere) -> Plant {
        let inertia = a.mass.tensor();
        let inertia_inv = inertia
            .try_inverse()
            .expect("a validated inertia tensor is positive definite");
        Plant {
            geometry: a.geometry,
            mass: a.mass,
            propulsion: Thruster::new(&a.propulsion),
            aero: AeroModel::new(a),
            atmosphere,
            inertia,
            inertia_inv,
        }
    }

    /// The state derivative (the equations of motion): [`Plant::evaluate`]'s `xdot`.
    #[inline]
    pub fn derivative(&self, x: &StateVec, s: &Surfaces, air: &Air) -> StateVec {
        self.evaluate(x, s, air).xdot
    }

    /// Forces, moments and the state derivative at state `x`.
    ///
    /// alpha_dot_hat terms make the equations implicit: alpha_dot depends on w_dot, which
    /// depends on the lift, which depends on alpha_dot. Instead of using a stale alpha_dot (the
    /// previous step's, as JSBSim and Simulink memory blocks do), mavid solves the scalar
    /// equation alpha_dot = f(alpha_dot) at every evaluation by secant iteration from 0. The
    /// forces are affine in alpha_dot when alpha_dot_hat enters linearly, so one secant step is
    /// exact; higher powers take a few more. Models without alpha_dot_hat skip this entirely.
    pub fn evaluate(&self, x: &StateVec, s: &Surfaces, air: &Air) -> Eval {
        if !self.aero.uses_alpha_dot() {
            return self.evaluate_with(x, s, air, 0.0);
        }
        let g = |ad: f64| {
            let e = self.evaluate_with(x, s, air, ad);
            (e.alpha_dot - ad, e)
        };
        let (mut a0, (mut g0, mut e)) = (0.0, g(0.0));
        let mut a1 = e.alpha_dot;
        for _ in 0..8 {
            let (g1, e1) = g(a1);
            e = e1;
            if g1.abs() <= 1e-12 * (1.0 + a1.abs()) || g1 == g0 {
                break;
            }
            let a2 = a1 - g1 * (a1 - a0) / (g1 - g0);
            (a0, g0, a1) = (a1, g1, a2);
        }
        e
    }

    /// Evaluation with `alpha_dot_in` (rad/s) as the alpha_dot of the aerodynamic regressor
    /// alpha_dot_hat; the returned `alpha_dot` is the one the resulting forces imply.
    pub fn evaluate_with(&self, x: &StateVec, s: &Surfaces, air: &Air, alpha_dot_in: f64) -> Eval {
        let quat = [x[ix::Q0], x[ix::Q0 + 1], x[ix::Q0 + 2], x[ix::Q0 + 3]];
        let vel = Vector3::new(x[ix::U], x[ix::U + 1], x[ix::U + 2]);
        let omega = Vector3::new(x[ix::P], x[ix::P + 1], x[ix::P + 2]);
        let cbn = dcm_body_from_ned(&quat);
        let wind_b = cbn * air.wind_ned;
        let v_air = vel - wind_b;
        let airspeed = v_air.norm();
        let (alpha, beta) = if airspeed > V_MIN {
            (
                v_air.z.atan2(v_air.x),
                (v_air.y / airspeed).clamp(-1.0, 1.0).asin(),
            )
        } else {
            (0.0, 0.0)
        };
        let rho = self.atmosphere.density(-x[ix::N + 2]);
        let qbar = 0.5 * rho * airspeed * airspeed;
        let Geometry { s: area, b, c } = self.geometry;

        // Non-dimensional rates (conventions.md) from the aerodynamic (air-relative) rates.
        let w_aero = omega - air.gust_rates;
        let (kb, kc) = if airspeed > V_MIN {
            (b / (2.0 * airspeed), c / (2.0 * airspeed))
        } else {
            (0.0, 0.0)
        };
        let mut reg = [0.0; Regressor::COUNT];
        reg[Regressor::Alpha.index()] = alpha;
        reg[Regressor::Beta.index()] = beta;
        reg[Regressor::PHat.index()] = w_aero.x * kb;
        reg[Regressor::QHat.index()] = w_aero.y * kc;
        reg[Regressor::RHat.index()] = w_aero.z * kb;
        reg[Regressor::AlphaDotHat.index()] = alpha_dot_in * kc;
        reg[Regressor::DeSym.index()] = s.de_sym();
        reg[Regressor::DeAsy.index()] = s.de_asy();
        reg[Regressor::Dr.index()] = s.dr;
        reg[Regressor::Thr.index()] = s.thr;
        let coefficients = self.aero.coefficients(&reg);
        let [cl, cd, cy, croll, cm, cn] = coefficients;

        // Forces (conventions.md): CL, CD in stability axes, CY along body y; the propulsion's
        // force and moment from its thrust line, torque and rotor (crate::model::Propulsion).
        // sin and cos of alpha = atan2(w, u) straight from the velocity.
        let uw = (v_air.x * v_air.x + v_air.z * v_air.z).sqrt();
        let (sa, ca) = if uw > V_MIN {
            (v_air.z / uw, v_air.x / uw)
        } else {
            (0.0, 1.0)
        };
        let prop = self.propulsion.load(s.thr, airspeed, &omega);
        let thrust = prop.thrust;
        let qs = qbar * area;
        let force =
            Vector3::new(qs * (cl * sa - cd * ca), qs * cy, -qs * (cl * ca + cd * sa)) + prop.force;
        let moment = Vector3::new(qs * b * croll, qs * c * cm, qs * b * cn) + prop.moment;

        let m = self.mass.m;
        let specific_force = force / m;
        // Thesis eqs. 3.7-3.9: F = m (v_dot + omega x v), plus gravity in body axes.
        let g_body = cbn.column(2) * G0;
        let vdot = specific_force + g_body - omega.cross(&vel);
        // Thesis eqs. 3.25-3.30: M = J omega_dot + omega x J omega.
        let h = self.inertia * omega;
        let wdot = self.inertia_inv * (moment - omega.cross(&h));
        // Quaternion kinematics: q_dot = q (x) (0, omega) / 2.
        let [q0, q1, q2, q3] = quat;
        let (p, q, r) = (omega.x, omega.y, omega.z);
        let qdot = [
            0.5 * (-q1 * p - q2 * q - q3 * r),
            0.5 * (q0 * p + q2 * r - q3 * q),
            0.5 * (q0 * q - q1 * r + q3 * p),
            0.5 * (q0 * r + q1 * q - q2 * p),
        ];
        // Position: body velocity rotated into NED.
        let pdot = cbn.transpose() * vel;

        // alpha_dot from the air-relative acceleration: d/dt(v - C W) = v_dot + omega x (C W) - C W_dot.
        let vair_dot = vdot + omega.cross(&wind_b) - cbn * air.wind_ned_dot;
        let uw2 = v_air.x * v_air.x + v_air.z * v_air.z;
        let alpha_dot = if uw2 > V_MIN * V_MIN {
            (v_air.x * vair_dot.z - v_air.z * vair_dot.x) / uw2
        } else {
            0.0
        };

        let mut xdot = StateVec::zeros();
        xdot.fixed_rows_mut::<3>(ix::N).copy_from(&pdot);
        xdot.fixed_rows_mut::<3>(ix::U).copy_from(&vdot);
        for i in 0..4 {
            xdot[ix::Q0 + i] = qdot[i];
        }
        xdot.fixed_rows_mut::<3>(ix::P).copy_from(&wdot);
        Eval {
            xdot,
            v_air,
            airspeed,
            alpha,
            beta,
            alpha_dot,
            rho,
            qbar,
            regressors: reg,
            coefficients,
            thrust,
            force,
            moment,
            specific_force,
        }
    }
}
