//! Levenberg-Marquardt minimisation of a least-squares cost (Marquardt 1963; Klein & Morelli
//! section 6.3): at each iteration the problem gives its normal equations M dx = b (the
//! Gauss-Newton step), the driver damps M and tries the step, raising the damping by
//! [`DAMPING_RATIO`] until the cost falls, then lowering it by the same ratio for the next
//! iteration.
//!
//! What a problem is (residuals, weights, priors, its Jacobian or sensitivities) stays with
//! the problem ([`LmProblem`]); how the step is damped, solved, limited and when to stop is
//! [`LmOptions`]. The driver does nothing but the arithmetic it is told, so a caller's
//! results are exactly those of its own loop written out.

use nalgebra::{DMatrix, DVector};

/// Factor by which the damping rises after a rejected step and falls after an accepted one.
pub const DAMPING_RATIO: f64 = 10.0;

/// How the damping lambda enters the normal matrix M.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Damping {
    /// M + lambda diag(max(M_kk, floor)): Marquardt's scaling, the floor keeping a zero
    /// column of the Jacobian damped.
    Additive {
        /// Smallest diagonal entry the damping scales (units of M_kk).
        floor: f64,
    },
    /// M_kk (1 + lambda).
    Multiplicative,
}

/// How the damped normal equations are solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Factorization {
    /// LU with partial pivoting (M need not be positive definite).
    Lu,
    /// Cholesky (M symmetric positive definite; a failed factorization counts as a rejected
    /// step).
    Cholesky,
}

/// A bound on part of the step: when the largest |dx_k| over components start..start + len
/// exceeds `max`, the whole step is scaled down so that it equals `max` (units of those
/// components).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepLimit {
    /// First component limited.
    pub start: usize,
    /// Number of components limited.
    pub len: usize,
    /// Largest step of those components.
    pub max: f64,
}

/// The damping schedule and the stopping rules of [`levenberg_marquardt`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// Iterations (normal equations formed) at most.
    pub max_iterations: usize,
    /// Damping of the first step tried.
    pub initial_damping: f64,
    /// Floor of the damping after an accepted step.
    pub min_damping: f64,
    /// No step is tried at a damping at or above this (an iteration without one stops).
    pub max_damping: f64,
    /// Steps tried per iteration at most (rising damping).
    pub max_tries: usize,
    /// How the damping enters M.
    pub damping: Damping,
    /// How the damped equations are solved.
    pub factorization: Factorization,
    /// Bound on part of the step, if any.
    pub step_limit: Option<StepLimit>,
    /// Stop after an accepted step with max |dx_k| below this times (1 + max |x_k|).
    pub min_step: Option<f64>,
    /// Stop after an accepted step that lowers the cost by less than this fraction of it.
    pub min_relative_decrease: Option<f64>,
}

/// A least-squares problem for [`levenberg_marquardt`], over a parameter vector x.
pub trait LmProblem {
    /// What an evaluation at x keeps (outputs, residuals): the driver holds the one of the
    /// current point and hands it back.
    type Point;

    /// Evaluates the problem at x.
    fn evaluate(&self, x: &[f64]) -> Self::Point;

    /// The cost at x (evaluated as `at`); a step is accepted when it is finite and lower.
    fn cost(&self, x: &[f64], at: &Self::Point) -> f64;

    /// The normal equations (M, b) at x: the undamped step dx solves M dx = b.
    fn normal_equations(&mut self, x: &[f64], at: &Self::Point) -> (DMatrix<f64>, DVector<f64>);

    /// Whether x is already a solution (checked before each iteration; none by default).
    fn converged(&self, _x: &[f64], _at: &Self::Point) -> bool {
        false
    }

    /// Called at the end of every iteration, at the current point, with whether a step was
    /// accepted in it (re-weighting, progress records).
    fn iteration_done(&mut self, _x: &[f64], _at: &Self::Point, _accepted: bool) {}
}

/// Where [`levenberg_marquardt`] stopped.
#[derive(Debug, Clone)]
pub struct LmResult<P> {
    /// The final parameters.
    pub x: Vec<f64>,
    /// The problem's evaluation at them.
    pub at: P,
    /// Iterations run (normal equations formed).
    pub iterations: usize,
}

/// An accepted step: the relative cost decrease and whether the step was below `min_step`.
struct Accepted {
    decrease: f64,
    tiny: bool,
}

/// M damped by lambda as `damping` says.
fn damped(m: &DMatrix<f64>, lambda: f64, damping: Damping) -> DMatrix<f64> {
    let mut md = m.clone();
    for k in 0..m.nrows() {
        match damping {
            Damping::Additive { floor } => md[(k, k)] += lambda * m[(k, k)].max(floor),
            Damping::Multiplicative => md[(k, k)] *= 1.0 + lambda,
        }
    }
    md
}

/// The solution of md dx = b, None when the factorization fails.
fn solve(md: DMatrix<f64>, b: &DVector<f64>, f: Factorization) -> Option<DVector<f64>> {
    match f {
        Factorization::Lu => md.lu().solve(b),
        Factorization::Cholesky => md.cholesky().map(|c| c.solve(b)),
    }
}

/// The step scaled down to the limit, if it exceeds it.
fn limited(step: DVector<f64>, limit: Option<StepLimit>) -> DVector<f64> {
    let Some(l) = limit else {
        return step;
    };
    let big = step.rows(l.start, l.len).amax();
    if big > l.max {
        step * (l.max / big)
    } else {
        step
    }
}

/// Minimises the problem's cost from `x0` (`at0` the problem's evaluation there, which the
/// caller usually needs first, e.g. for its initial weights) by Levenberg-Marquardt under
/// `opts`. The damping carries over from one iteration to the next. An iteration without an
/// accepted step ends the search, as do the options' stopping rules and the problem's
/// [`LmProblem::converged`].
pub fn levenberg_marquardt<P: LmProblem>(
    problem: &mut P,
    x0: Vec<f64>,
    at0: P::Point,
    opts: &LmOptions,
) -> LmResult<P::Point> {
    let mut x = DVector::from_vec(x0);
    let mut at = at0;
    let mut lambda = opts.initial_damping;
    let mut iterations = 0;
    while iterations < opts.max_iterations {
        if problem.converged(x.as_slice(), &at) {
            break;
        }
        iterations += 1;
        let cost = problem.cost(x.as_slice(), &at);
        let (m, b) = problem.normal_equations(x.as_slice(), &at);
        let mut accepted = None;
        for _ in 0..opts.max_tries {
            if lambda >= opts.max_damping {
                break;
            }
            let Some(step) = solve(damped(&m, lambda, opts.damping), &b, opts.factorization) else {
                lambda *= DAMPING_RATIO;
                continue;
            };
            let step = limited(step, opts.step_limit);
            let trial = &x + &step;
            let trial_at = problem.evaluate(trial.as_slice());
            let trial_cost = problem.cost(trial.as_slice(), &trial_at);
            if trial_cost.is_finite() && trial_cost < cost {
                let tiny = opts
                    .min_step
                    .is_some_and(|s| step.amax() < s * (1.0 + x.amax()));
                accepted = Some(Accepted {
                    decrease: (cost - trial_cost) / cost,
                    tiny,
                });
                x = trial;
                at = trial_at;
                lambda = (lambda / DAMPING_RATIO).max(opts.min_damping);
                break;
            }
            lambda *= DAMPING_RATIO;
        }
        problem.iteration_done(x.as_slice(), &at, accepted.is_some());
        let Some(step) = accepted else {
            break;
        };
        let small = opts
            .min_relative_decrease
            .is_some_and(|d| step.decrease < d);
        if step.tiny || small {
            break;
        }
    }
    LmResult {
        x: x.as_slice().to_vec(),
        at,
        iterations,
    }
}

/// Gauss-Newton normal equations of a weighted multi-output fit (Klein & Morelli eq. 6.14):
/// M = sum_i S_i^T W^-1 S_i and g = sum_i S_i^T W^-1 r_i, from the sensitivities
/// `sens[j][i][k]` = d y_i,k / d theta_j, the residuals r_i = z_i - y_i and the output weights
/// (variances) w_k. The undamped step solves M dtheta = g.
pub fn weighted_normal_equations<const K: usize>(
    sens: &[Vec<[f64; K]>],
    r: &[[f64; K]],
    w: &[f64; K],
) -> (DMatrix<f64>, DVector<f64>) {
    let np = sens.len();
    let mut m = DMatrix::<f64>::zeros(np, np);
    let mut g = DVector::<f64>::zeros(np);
    for (i, ri) in r.iter().enumerate() {
        for a in 0..np {
            let sa = &sens[a][i];
            g[a] += (0..K).map(|k| sa[k] * ri[k] / w[k]).sum::<f64>();
            for b in a..np {
                let sb = &sens[b][i];
                m[(a, b)] += (0..K).map(|k| sa[k] * sb[k] / w[k]).sum::<f64>();
            }
        }
    }
    for a in 0..np {
        for b in 0..a {
            m[(a, b)] = m[(b, a)];
        }
    }
    (m, g)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock's function as residuals (10 (x1 - x0^2), 1 - x0), Jacobian analytic.
    struct Rosenbrock;

    impl LmProblem for Rosenbrock {
        type Point = DVector<f64>;
        fn evaluate(&self, x: &[f64]) -> DVector<f64> {
            DVector::from_vec(vec![10.0 * (x[1] - x[0] * x[0]), 1.0 - x[0]])
        }
        fn cost(&self, _x: &[f64], r: &DVector<f64>) -> f64 {
            r.norm_squared()
        }
        fn normal_equations(
            &mut self,
            x: &[f64],
            r: &DVector<f64>,
        ) -> (DMatrix<f64>, DVector<f64>) {
            let j = DMatrix::from_row_slice(2, 2, &[-20.0 * x[0], 10.0, -1.0, 0.0]);
            let jt = j.transpose();
            (&jt * &j, -(&jt * r))
        }
        fn converged(&self, _x: &[f64], r: &DVector<f64>) -> bool {
            r.amax() < 1e-13
        }
    }

    #[test]
    fn finds_the_rosenbrock_minimum_with_either_damping() {
        for (damping, factorization) in [
            (Damping::Additive { floor: 1e-12 }, Factorization::Lu),
            (Damping::Multiplicative, Factorization::Cholesky),
        ] {
            let opts = LmOptions {
                max_iterations: 200,
                initial_damping: 1e-3,
                min_damping: 1e-12,
                max_damping: 1e12,
                max_tries: 30,
                damping,
                factorization,
                step_limit: Some(StepLimit {
                    start: 0,
                    len: 2,
                    max: 0.5,
                }),
                min_step: Some(1e-15),
                min_relative_decrease: None,
            };
            let x0 = vec![-1.2, 1.0];
            let at0 = Rosenbrock.evaluate(&x0);
            let out = levenberg_marquardt(&mut Rosenbrock, x0, at0, &opts);
            assert!(
                (out.x[0] - 1.0).abs() < 1e-9 && (out.x[1] - 1.0).abs() < 1e-9,
                "{:?} after {}",
                out.x,
                out.iterations
            );
        }
    }
}
