//! Finite-difference derivatives. The step is always the caller's: each caller keeps the step
//! rule its accuracy was judged with (relative, absolute, scaled per variable).
//!
//! Central difference (error O(h^2)):
//!   df/dx_k ~ (f(x + h e_k) - f(x - h e_k)) / (2 h).
//! Forward difference (error O(h), one evaluation per variable beyond the base point):
//!   df/dx_k ~ (f(x + h e_k) - f(x)) / h.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use std::ops::{Div, IndexMut, Sub};

/// Central difference of `f` at the scalar `x` with step `h` (units of x):
/// (f(x + h) - f(x - h)) / (2 h).
pub fn central_derivative(f: impl Fn(f64) -> f64, x: f64, h: f64) -> f64 {
    (f(x + h) - f(x - h)) / (2.0 * h)
}

/// Central difference of `f` along component `k` of `x` with step `h` (units of x_k):
/// (f(x + h e_k) - f(x - h e_k)) / (2 h). `V` is a scalar or a vector value (nalgebra
/// vectors divide elementwise).
pub fn central_difference<X, V>(f: impl Fn(&X) -> V, x: &X, k: usize, h: f64) -> V
where
    X: Clone + IndexMut<usize, Output = f64>,
    V: Sub<Output = V> + Div<f64, Output = V>,
{
    let mut xp = x.clone();
    let mut xm = x.clone();
    xp[k] += h;
    xm[k] -= h;
    (f(&xp) - f(&xm)) / (2.0 * h)
}

/// Jacobian df/dx (rows: components of f, columns: components of x) of a vector function by
/// central differences, the step of column k being `step(k, x_k)`.
pub fn central_jacobian(
    f: impl Fn(&DVector<f64>) -> DVector<f64>,
    x: &DVector<f64>,
    step: impl Fn(usize, f64) -> f64,
) -> DMatrix<f64> {
    let n = x.len();
    let mut j = DMatrix::zeros(0, n);
    for k in 0..n {
        let d = central_difference(&f, x, k, step(k, x[k]));
        if k == 0 {
            j = DMatrix::zeros(d.len(), n);
        }
        j.set_column(k, &d);
    }
    j
}

/// Forward-difference sensitivities of a sampled output: `y` is `run(theta)`, a series of
/// `K`-vectors, and the result is `sens[j][i][k]` = d y_i,k / d theta_j
/// ~ (run(theta + h_j e_j)_i,k - y_i,k) / h_j, with h_j = `step(j, theta_j)`. One run per
/// parameter, the parameters in parallel (the result does not depend on the thread count).
pub fn forward_sensitivities<const K: usize>(
    theta: &[f64],
    y: &[[f64; K]],
    step: impl Fn(usize, f64) -> f64,
    run: &(dyn Fn(&[f64]) -> Vec<[f64; K]> + Sync),
) -> Vec<Vec<[f64; K]>> {
    let steps: Vec<f64> = theta.iter().enumerate().map(|(j, v)| step(j, *v)).collect();
    (0..theta.len())
        .into_par_iter()
        .map(|j| {
            let mut th = theta.to_vec();
            th[j] += steps[j];
            let yj = run(&th);
            yj.iter()
                .zip(y)
                .map(|(a, b)| std::array::from_fn(|k| (a[k] - b[k]) / steps[j]))
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn central_differences_are_exact_on_quadratics() {
        let f = |x: &[f64; 2]| x[0] * x[0] + 3.0 * x[0] * x[1];
        let d = central_difference(f, &[2.0, -1.0], 0, 1e-3);
        assert!((d - (2.0 * 2.0 - 3.0)).abs() < 1e-9, "{d}");
        let s = central_derivative(|x| x * x * x, 1.0, 1e-4);
        assert!((s - 3.0).abs() < 1e-7, "{s}");
        let x = DVector::from_vec(vec![1.0, 2.0]);
        let j = central_jacobian(
            |x| DVector::from_vec(vec![x[0] * x[1], x[1] * x[1], x[0]]),
            &x,
            |_, v| 1e-6 * (1.0 + v.abs()),
        );
        let want = DMatrix::from_row_slice(3, 2, &[2.0, 1.0, 0.0, 4.0, 1.0, 0.0]);
        assert!((j - want).amax() < 1e-8);
    }

    #[test]
    fn forward_sensitivities_of_a_linear_map_are_its_coefficients() {
        let run = |th: &[f64]| -> Vec<[f64; 2]> {
            (0..5)
                .map(|i| [th[0] * i as f64, th[0] + 2.0 * th[1]])
                .collect()
        };
        let theta = [0.5, -1.0];
        let y = run(&theta);
        let s = forward_sensitivities(&theta, &y, |_, _| 1e-3, &run);
        assert!((s[0][3][0] - 3.0).abs() < 1e-9 && (s[1][2][1] - 2.0).abs() < 1e-9);
    }
}
