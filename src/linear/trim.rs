//! Trim: the steady flight condition (straight, climbing or turning) found by Levenberg-Marquardt
//! on the nonlinear plant ([`Plant::evaluate`]).
//!
//! Unknowns: alpha, beta, theta, de_sym, de_asy, dr, thr, and in a turn the bank angle (when
//! the turn rate is given) or the turn rate (when the bank is given). Equations: the six body
//! accelerations u_dot, v_dot, w_dot, p_dot, q_dot, r_dot are zero, the climb rate h_dot is
//! V sin(gamma), and in a turn the lateral specific force ay is zero (a coordinated turn).
//! The body rates of a steady turn at rate psi_dot are psi_dot (-sin theta, sin phi cos theta,
//! cos phi cos theta). Still air.
//!
//! The solve is unconstrained; the surface and throttle limits are checked afterwards, so that a
//! failure can say what would have been needed ("throttle saturated: needs thr = 1.31").

use crate::dynamics::state::{ix, State, StateVec};
use crate::dynamics::{Air, Eval, Plant, Surfaces};
use crate::model::{Aircraft, Coef, Regressor};
use crate::numerics::diff::{central_difference, central_jacobian};
use crate::numerics::lm::{
    levenberg_marquardt, Damping, Factorization, LmOptions, LmProblem, StepLimit,
};
use crate::G0;
use nalgebra::{DMatrix, DVector, Vector3};

/// How the aircraft turns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Turn {
    /// Wings level, straight (phi = 0, psi_dot = 0).
    Straight,
    /// Coordinated turn at this bank angle (rad); the turn rate is solved for.
    Bank(f64),
    /// Coordinated turn at this rate psi_dot (rad/s); the bank is solved for.
    Rate(f64),
}

/// The flight condition to trim at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Condition {
    /// True airspeed (m/s).
    pub speed: f64,
    /// Altitude (m).
    pub altitude: f64,
    /// Flight-path angle (rad), climb positive.
    pub gamma: f64,
    /// Straight flight or a coordinated turn, and which of bank and turn rate is given.
    pub turn: Turn,
    /// Heading (rad).
    pub psi: f64,
}

impl Condition {
    /// Straight and level flight.
    pub fn level(speed: f64, altitude: f64) -> Condition {
        Condition {
            speed,
            altitude,
            gamma: 0.0,
            turn: Turn::Straight,
            psi: 0.0,
        }
    }
}

/// A trimmed flight condition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trim {
    /// The condition that was trimmed.
    pub condition: Condition,
    /// Angle of attack alpha (rad), air-relative (still air: also the inertial one).
    pub alpha: f64,
    /// Sideslip angle beta (rad), positive with the relative wind from the right.
    pub beta: f64,
    /// Pitch angle theta (rad), 3-2-1 Euler angle.
    pub theta: f64,
    /// Bank angle phi (rad), right wing down positive: 0 straight, given or solved for in a turn.
    pub phi: f64,
    /// Heading psi (rad), the condition's heading (not solved for).
    pub psi: f64,
    /// Turn rate psi_dot (rad/s), positive to the right: 0 straight, given or solved for in a turn.
    pub turn_rate: f64,
    /// Symmetric elevator de_sym = (de_l + de_r) / 2 (rad), trailing edge down positive.
    pub de_sym: f64,
    /// Asymmetric elevator de_asy = (de_l - de_r) / 2 (rad), the roll control.
    pub de_asy: f64,
    /// Rudder dr (rad), trailing edge left positive.
    pub dr: f64,
    /// Throttle (0..1 when the trim is feasible; outside when it saturates).
    pub thr: f64,
    /// Largest equation residual (SI: m/s^2, rad/s^2, m/s).
    pub residual: f64,
    /// Levenberg-Marquardt iterations of the start that gave this point.
    pub iterations: usize,
}

impl Trim {
    /// Body rates of the steady turn.
    pub fn rates(&self) -> Vector3<f64> {
        turn_rates(self.turn_rate, self.phi, self.theta)
    }

    /// The trim as a plant state (NED position 0, 0, -altitude).
    pub fn state(&self) -> StateVec {
        State::from_flight(
            self.condition.speed,
            self.alpha,
            self.beta,
            [self.phi, self.theta, self.psi],
            self.rates(),
            Vector3::new(0.0, 0.0, -self.condition.altitude),
            Vector3::zeros(),
        )
        .to_vec()
    }

    /// The trim controls as plant surfaces (de_l, de_r from de_sym, de_asy).
    pub fn surfaces(&self) -> Surfaces {
        Surfaces::from_sym(self.de_sym, self.de_asy, self.dr, self.thr)
    }

    /// Controls de_sym, de_asy, dr (rad), thr: the input order of the linear model.
    pub fn controls(&self) -> [f64; 4] {
        [self.de_sym, self.de_asy, self.dr, self.thr]
    }
}

/// Why no trim was found, and the closest point.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrimError {
    /// The condition itself cannot be trimmed (speed not positive, altitude outside the atmosphere
    /// model, |gamma| >= 1.2 rad, |bank| >= 1.4 rad, a non-finite turn rate); the text says which.
    #[error("{0}")]
    BadCondition(String),
    /// The solve did not converge, or converged to a point that stalls (negative lift-curve slope) or
    /// needs surfaces or throttle beyond their limits.
    #[error("no trim: {}", reasons.join("; "))]
    Failed {
        /// Every reason the point is not a trim, one sentence each (the control and value needed, or the
        /// CL shortfall).
        reasons: Vec<String>,
        /// The best point found (the unconstrained solution when it converged).
        closest: Box<Trim>,
    },
}

/// Largest equation residual (SI: m/s^2, rad/s^2, m/s) below which the trim equations count as
/// solved.
pub const TOLERANCE: f64 = 1e-9;

fn turn_rates(psi_dot: f64, phi: f64, theta: f64) -> Vector3<f64> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    Vector3::new(-st, sf * ct, cf * ct) * psi_dot
}

struct Problem<'a> {
    plant: &'a Plant,
    cond: Condition,
}

impl Problem<'_> {
    fn n(&self) -> usize {
        match self.cond.turn {
            Turn::Straight => 7,
            _ => 8,
        }
    }

    /// z = alpha, beta, theta, de_sym, de_asy, dr, thr, [phi | psi_dot].
    fn point(&self, z: &DVector<f64>) -> Trim {
        let (phi, turn_rate) = match self.cond.turn {
            Turn::Straight => (0.0, 0.0),
            Turn::Bank(phi) => (phi, z[7]),
            Turn::Rate(r) => (z[7], r),
        };
        Trim {
            condition: self.cond,
            alpha: z[0],
            beta: z[1],
            theta: z[2],
            phi,
            psi: self.cond.psi,
            turn_rate,
            de_sym: z[3],
            de_asy: z[4],
            dr: z[5],
            thr: z[6],
            residual: f64::NAN,
            iterations: 0,
        }
    }

    fn eval(&self, t: &Trim) -> Eval {
        self.plant
            .evaluate(&t.state(), &t.surfaces(), &Air::default())
    }

    fn residual(&self, z: &DVector<f64>) -> DVector<f64> {
        let t = self.point(z);
        let e = self.eval(&t);
        let mut r = DVector::zeros(self.n());
        for i in 0..3 {
            r[i] = e.xdot[ix::U + i];
            r[3 + i] = e.xdot[ix::P + i];
        }
        r[6] = -e.xdot[ix::N + 2] - self.cond.speed * self.cond.gamma.sin();
        if self.n() == 8 {
            r[7] = e.specific_force.y;
        }
        r
    }

    /// Levenberg-Marquardt from `z`; returns the best point, its largest residual and the
    /// iterations.
    fn solve(&self, z: DVector<f64>) -> (DVector<f64>, f64, usize) {
        let r0 = self.residual(&z);
        let out = levenberg_marquardt(&mut TrimLm(self), z.as_slice().to_vec(), r0, &SOLVER);
        (DVector::from_vec(out.x), out.at.amax(), out.iterations)
    }

    fn guess(&self, alpha: f64) -> DVector<f64> {
        let mut z = DVector::zeros(self.n());
        z[0] = alpha;
        z[2] = alpha + self.cond.gamma;
        z[6] = 0.5;
        let v = self.cond.speed;
        match self.cond.turn {
            Turn::Straight => {}
            Turn::Bank(phi) => z[7] = G0 * phi.tan() / v,
            Turn::Rate(r) => z[7] = (v * r / G0).atan(),
        }
        z
    }
}

/// Largest |residual| at which the search stops (SI: m/s^2, rad/s^2, m/s).
const SOLVED: f64 = 1e-13;

/// Relative step of the central-difference Jacobian: h_k = JACOBIAN_STEP (1 + |z_k|).
const JACOBIAN_STEP: f64 = 1e-6;

/// The trim search: damping Marquardt-scaled (floored for a zero column), LU, the angle steps
/// (alpha, beta, theta) at most 0.2 rad so that the search does not leave the model's range,
/// stop at a step below 1e-15 of the point.
const SOLVER: LmOptions = LmOptions {
    max_iterations: 200,
    initial_damping: 1e-4,
    min_damping: 1e-12,
    max_damping: 1e12,
    max_tries: usize::MAX,
    damping: Damping::Additive { floor: 1e-12 },
    factorization: Factorization::Lu,
    step_limit: Some(StepLimit {
        start: 0,
        len: 3,
        max: 0.2,
    }),
    min_step: Some(1e-15),
    min_relative_decrease: None,
};

/// The trim equations as a least-squares problem: cost |r|^2, normal equations
/// J^T J dz = -J^T r with J by central differences.
struct TrimLm<'p, 'a>(&'p Problem<'a>);

impl LmProblem for TrimLm<'_, '_> {
    type Point = DVector<f64>;

    fn evaluate(&self, z: &[f64]) -> DVector<f64> {
        self.0.residual(&DVector::from_column_slice(z))
    }

    fn cost(&self, _z: &[f64], r: &DVector<f64>) -> f64 {
        r.norm_squared()
    }

    fn normal_equations(&mut self, z: &[f64], r: &DVector<f64>) -> (DMatrix<f64>, DVector<f64>) {
        let j = central_jacobian(
            |z| self.0.residual(z),
            &DVector::from_column_slice(z),
            |_, zk| JACOBIAN_STEP * (1.0 + zk.abs()),
        );
        let jt = j.transpose();
        (&jt * &j, -(&jt * r))
    }

    fn converged(&self, _z: &[f64], r: &DVector<f64>) -> bool {
        !r.norm_squared().is_finite() || r.amax() < SOLVED
    }
}

/// Trims `aircraft` (its plant `plant`) at `cond`.
pub fn trim(aircraft: &Aircraft, plant: &Plant, cond: &Condition) -> Result<Trim, TrimError> {
    if !(cond.speed > 0.0 && cond.speed.is_finite()) {
        return Err(TrimError::BadCondition(format!(
            "the speed must be positive, got {}",
            cond.speed
        )));
    }
    if let Err(e) = plant.atmosphere.density_checked(cond.altitude) {
        return Err(TrimError::BadCondition(e.to_string()));
    }
    if cond.gamma.is_nan() || cond.gamma.abs() >= 1.2 {
        return Err(TrimError::BadCondition(format!(
            "the flight-path angle {:.1} deg is not a steady flight condition mavid trims (|gamma| < 69 deg)",
            cond.gamma.to_degrees()
        )));
    }
    match cond.turn {
        Turn::Bank(phi) if phi.is_nan() || phi.abs() >= 1.4 => {
            return Err(TrimError::BadCondition(format!(
                "a bank of {:.1} deg is beyond what mavid trims (|phi| < 80 deg)",
                phi.to_degrees()
            )))
        }
        Turn::Rate(r) if !r.is_finite() => {
            return Err(TrimError::BadCondition(
                "the turn rate is not finite".into(),
            ))
        }
        _ => {}
    }
    let pb = Problem { plant, cond: *cond };
    let alpha0 = alpha_for_lift(aircraft, plant, cond);
    let mut best: Option<(DVector<f64>, f64, usize)> = None;
    for a in [alpha0, 0.1, 0.0, 0.25] {
        let (z, res, it) = pb.solve(pb.guess(a));
        let better = best.as_ref().is_none_or(|b| res < b.1);
        if better {
            best = Some((z, res, it));
        }
        if res < TOLERANCE {
            break;
        }
    }
    let (z, res, it) = best.expect("at least one start");
    let mut t = pb.point(&z);
    t.residual = res;
    t.iterations = it;
    let mut reasons = Vec::new();
    let converged = res < TOLERANCE;
    let slope = lift_slope(plant, &pb, &t);
    if converged && slope <= 0.0 {
        reasons.push(format!(
            "past the CL maximum: at alpha = {:.2} deg the lift-curve slope is {:.3} per rad (the speed is below the stall speed)",
            t.alpha.to_degrees(),
            slope
        ));
    }
    let act = aircraft.actuators;
    if t.thr > 1.0 || t.thr < 0.0 {
        reasons.push(format!(
            "throttle saturated: needs thr = {:.4}, outside 0..1",
            t.thr
        ));
    }
    if let Some(l) = act.de_limit {
        let (dl, dr) = (t.de_sym + t.de_asy, t.de_sym - t.de_asy);
        if dl.abs() > l || dr.abs() > l {
            reasons.push(format!(
                "elevator saturated: needs de_sym = {:.4} rad ({:.2} deg), de_asy = {:.4} rad, beyond the limit {:.4} rad",
                t.de_sym,
                t.de_sym.to_degrees(),
                t.de_asy,
                l
            ));
        }
    }
    if let Some(l) = act.dr_limit {
        if t.dr.abs() > l {
            reasons.push(format!(
                "rudder saturated: needs dr = {:.4} rad, beyond the limit {:.4} rad",
                t.dr, l
            ));
        }
    }
    if !converged {
        if let Some((clmax, amax, need)) = lift_shortfall(aircraft, plant, cond, &t) {
            reasons.push(format!(
                "past the CL maximum: the condition needs CL of about {need:.3}, the model's CL peaks at {clmax:.3} (alpha = {:.1} deg)",
                amax.to_degrees()
            ));
        }
        if reasons.is_empty() {
            reasons.push(format!(
                "no solution near the guess (Levenberg-Marquardt stalled at residual {res:.3e})"
            ));
        }
    }
    if reasons.is_empty() {
        Ok(t)
    } else {
        Err(TrimError::Failed {
            reasons,
            closest: Box::new(t),
        })
    }
}

fn regressors_at(plant: &Plant, t: &Trim) -> [f64; Regressor::COUNT] {
    plant
        .evaluate(&t.state(), &t.surfaces(), &Air::default())
        .regressors
}

/// Alpha step of [`lift_slope`] (rad).
const LIFT_SLOPE_STEP: f64 = 1e-6;

/// dCL/dalpha at the trim point, other regressors held.
fn lift_slope(plant: &Plant, _pb: &Problem, t: &Trim) -> f64 {
    let x = regressors_at(plant, t);
    let ia = Regressor::Alpha.index();
    let cl = |x: &[f64; Regressor::COUNT]| plant.aero.coefficient(Coef::CL, x);
    central_difference(cl, &x, ia, LIFT_SLOPE_STEP)
}

/// The largest CL over alpha in -10..40 deg (other regressors of the point `t`), its alpha, and
/// the CL the condition needs; `Some` only when the need exceeds the peak.
fn lift_shortfall(
    aircraft: &Aircraft,
    plant: &Plant,
    cond: &Condition,
    t: &Trim,
) -> Option<(f64, f64, f64)> {
    let mut x = regressors_at(plant, t);
    let (mut clmax, mut amax) = (f64::NEG_INFINITY, 0.0);
    for k in 0..=500 {
        let a = (-10.0 + 50.0 * k as f64 / 500.0_f64).to_radians();
        x[Regressor::Alpha.index()] = a;
        let cl = plant.aero.coefficient(Coef::CL, &x);
        if cl > clmax {
            (clmax, amax) = (cl, a);
        }
    }
    let need = lift_needed(aircraft, plant, cond);
    (need > clmax).then_some((clmax, amax, need))
}

fn lift_needed(aircraft: &Aircraft, plant: &Plant, cond: &Condition) -> f64 {
    let rho = plant.atmosphere.density(cond.altitude);
    let qs = 0.5 * rho * cond.speed * cond.speed * aircraft.geometry.s;
    let load = match cond.turn {
        Turn::Straight => 1.0,
        Turn::Bank(phi) => 1.0 / phi.cos(),
        Turn::Rate(r) => (1.0 + (cond.speed * r / G0).powi(2)).sqrt(),
    };
    aircraft.mass.m * G0 * cond.gamma.cos() * load / qs
}

/// Starting alpha: where CL (other regressors zero) meets the lift needed, scanned over
/// -5..25 deg.
fn alpha_for_lift(aircraft: &Aircraft, plant: &Plant, cond: &Condition) -> f64 {
    let need = lift_needed(aircraft, plant, cond);
    let mut x = [0.0; Regressor::COUNT];
    let (mut best, mut err) = (0.05, f64::INFINITY);
    for k in 0..=300 {
        let a = (-5.0 + 30.0 * k as f64 / 300.0_f64).to_radians();
        x[Regressor::Alpha.index()] = a;
        let e = (plant.aero.coefficient(Coef::CL, &x) - need).abs();
        if e < err {
            (best, err) = (a, e);
        }
    }
    best
}
