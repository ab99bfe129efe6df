//! The least-squares solution on stored columns and its statistics: the normal equations with
//! iterative refinement, or the QR of X (faer), by the conditioning; standard errors from the
//! residual variance, corrected for coloured residuals (batch means, [`super::stats`]); prior
//! information as weighted pseudo-observations.

use super::moments::gram_of;
use super::stats::{batch_means, correlation_block, SHORT_RECORD};
use crate::numerics::lstsq::autocorrelation_middle;

/// A short record's autocorrelation window, in batch-means blocks (a block is four
/// decorrelation lags): wide enough for the correlation the block rule saw, narrow enough
/// that the far lags' sampling noise stays out.
const SHORT_LAGS_PER_BLOCK: usize = 2;
use crate::numerics::lstsq::{
    add_vec, dot, par_dot, par_sum, residual_into, scaled_condition, CHUNK,
};
use faer::linalg::solvers::SolveLstsq;
use faer::Mat;
use nalgebra::DMatrix;

/// A least-squares fit y ~ X theta.
#[derive(Debug, Clone)]
pub struct LsFit {
    /// The estimated parameters, in column order.
    pub theta: Vec<f64>,
    /// Standard errors, corrected for coloured residuals.
    pub sigma: Vec<f64>,
    /// Standard errors from the white-residual formula s^2 (X^T X)^-1 (for comparison).
    pub sigma_white: Vec<f64>,
    /// Parameter covariance (coloured-residual corrected).
    pub cov: DMatrix<f64>,
    /// Residual sum of squares.
    pub rss: f64,
    /// Residual variance RSS / (n - p).
    pub s2: f64,
    /// Coefficient of determination 1 - RSS / TSS.
    pub r2: f64,
    /// Number of samples.
    pub n: usize,
    /// Condition number of X with unit-norm columns.
    pub condition: f64,
    /// Block length (samples) of the batch-means correction for coloured residuals.
    pub block: usize,
    /// Residual variance of the fit without priors: a prior of sigma_j enters as a
    /// pseudo-observation of weight prior_scale / sigma_j^2 (0 without priors).
    pub prior_scale: f64,
}

/// A prior on one parameter: value and 1-sigma.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    /// Index of the parameter (column).
    pub index: usize,
    /// Prior value.
    pub value: f64,
    /// Prior 1-sigma (units of the parameter).
    pub sigma: f64,
}

/// Column-scaled condition numbers that choose the solver. Below `COND_DIRECT` the normal
/// equations X^T X theta = X^T y (formed in one parallel pass) are solved by Cholesky: their
/// error, of order cond^2 eps, is below 1e-10. Up to `COND_QR` steps of iterative refinement
/// on the residual (the corrected semi-normal equations) bring the error to QR's. Above, the
/// Householder QR of X itself.
pub(crate) const COND_DIRECT: f64 = 1e3;
const COND_QR: f64 = 1e6;

/// Refinement steps for a column-scaled condition number: each step multiplies the error by
/// about cond^2 eps (1e-6 at 1e5, 1e-4 at 1e6).
fn refinement_steps(condition: f64) -> usize {
    if condition < COND_DIRECT {
        0
    } else if condition < 1e5 {
        1
    } else {
        2
    }
}

/// [`super::least_squares_scaled`] on stored columns, pass by pass: the normal equations with up to
/// two steps of iterative refinement on the residual, or the QR of X (see `COND_DIRECT`),
/// then the residuals and their statistics. The joint passes finish here what they cannot.
pub(crate) fn least_squares_materialized<C: AsRef<[f64]> + Sync>(
    cols: &[C],
    y: &[f64],
    priors: &[Prior],
    prior_scale: Option<f64>,
) -> LsFit {
    let n = y.len();
    let p = cols.len();
    if p == 0 {
        let ybar = y.iter().sum::<f64>() / n.max(1) as f64;
        let s2 = y.iter().map(|v| v * v).sum::<f64>() / n.max(1) as f64;
        return LsFit {
            theta: vec![],
            sigma: vec![],
            sigma_white: vec![],
            cov: DMatrix::zeros(0, 0),
            rss: y.iter().map(|v| v * v).sum(),
            s2,
            r2: 1.0
                - s2 / (y.iter().map(|v| (v - ybar).powi(2)).sum::<f64>() / n.max(1) as f64)
                    .max(f64::MIN_POSITIVE),
            n,
            condition: 1.0,
            block: 1,
            prior_scale: 0.0,
        };
    }
    let cols: Vec<&[f64]> = cols.iter().map(|c| c.as_ref()).collect();
    let cols = cols.as_slice();
    let (g, xty, _, tss) = gram_of(cols, y);
    let d: Vec<f64> = (0..p)
        .map(|j| g[(j, j)].sqrt().max(f64::MIN_POSITIVE))
        .collect();
    let gs = DMatrix::from_fn(p, p, |a, b| g[(a, b)] / (d[a] * d[b]));
    let condition = scaled_condition(&gs);
    let dof = (n.saturating_sub(p)).max(1) as f64;
    // theta, the information inverse D = (X^T X + W)^-1 and s0^2, by the normal equations
    // where the conditioning allows, else by QR; then the residuals.
    let normal = if condition < COND_QR {
        solve_normal(
            cols,
            y,
            &gs,
            &d,
            &xty,
            priors,
            prior_scale,
            refinement_steps(condition),
        )
    } else {
        None
    };
    let (theta, dinv, s2_0, res, rss) = match normal {
        Some(x) => x,
        None => {
            let (theta, r, s2_0) = match prior_scale {
                Some(s2_0) if !priors.is_empty() => {
                    let (t, r) = solve(cols, y, priors, s2_0.sqrt());
                    (t, r, s2_0)
                }
                _ => {
                    let (theta0, r0) = solve(cols, y, &[], 0.0);
                    let res0 = residuals(cols, y, &theta0);
                    let s2_0 = res0.iter().map(|v| v * v).sum::<f64>() / dof;
                    if priors.is_empty() {
                        (theta0, r0, s2_0)
                    } else {
                        let (t, r) = solve(cols, y, priors, s2_0.sqrt());
                        (t, r, s2_0)
                    }
                }
            };
            // (R^T R)^-1 = R^-1 R^-T: the information of data and priors together.
            let rinv = r
                .clone()
                .try_inverse()
                .unwrap_or_else(|| DMatrix::from_element(p, p, f64::NAN));
            let dinv = &rinv * rinv.transpose();
            let res = residuals(cols, y, &theta);
            let rss = par_dot(&res, &res);
            (theta, dinv, s2_0, res, rss)
        }
    };
    let s2 = rss / dof;
    let r2 = if tss > 0.0 { 1.0 - rss / tss } else { 1.0 };
    let cov_white = &dinv * s2;
    // Coloured residuals: Cov = D (sum_i sum_j x_i R_vv(i-j) x_j^T) D (K&M eq. 5.87). The
    // middle sum is estimated by batch means, sum_b g_b g_b^T with g_b = sum_{i in b} x_i v_i
    // over blocks longer than the residual correlation: the same quantity for correlation
    // shorter than a block, at O(n p) cost instead of O(n p^2 lags).
    let block = correlation_block(&res, rss);
    let mut m = if n < SHORT_RECORD {
        autocorrelation_middle(cols, &res, SHORT_LAGS_PER_BLOCK * block, true)
    } else {
        batch_means(cols, &res, block)
    };
    // A prior row w e_j (w^2 = s0^2 / sigma_j^2) observes w theta0_j with variance s0^2.
    for pr in priors {
        m[(pr.index, pr.index)] += s2_0 * s2_0 / (pr.sigma * pr.sigma);
    }
    let cov = &dinv * m * &dinv;
    let sigma: Vec<f64> = (0..p).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
    let sigma_white = (0..p).map(|i| cov_white[(i, i)].sqrt()).collect();
    LsFit {
        theta,
        sigma,
        sigma_white,
        cov,
        rss,
        s2,
        r2,
        n,
        condition,
        block,
        prior_scale: if priors.is_empty() { 0.0 } else { s2_0 },
    }
}

/// theta, (X^T X + W)^-1, s0^2, the residuals and their sum of squares.
type NormalSolution = (Vec<f64>, DMatrix<f64>, f64, Vec<f64>, f64);

/// The normal-equation solution (see `COND_DIRECT`): theta, (X^T X + W)^-1, s0^2 and the
/// residuals; None if the scaled Gram matrix is not numerically positive definite.
#[allow(clippy::too_many_arguments)]
fn solve_normal(
    cols: &[&[f64]],
    y: &[f64],
    gs: &DMatrix<f64>,
    d: &[f64],
    xty: &[f64],
    priors: &[Prior],
    prior_scale: Option<f64>,
    refine: usize,
) -> Option<NormalSolution> {
    let p = d.len();
    let n = y.len();
    let dof = (n.saturating_sub(p)).max(1) as f64;
    let rhs0 = nalgebra::DVector::from_fn(p, |j, _| xty[j] / d[j]);
    let chol0 = gs.clone().cholesky()?;
    let unscale = |z: &nalgebra::DVector<f64>| (0..p).map(|j| z[j] / d[j]).collect::<Vec<f64>>();
    // Weights of the priors (w^2 = s0^2 / sigma^2), from the residual variance without them.
    let s2_0 = match prior_scale {
        Some(s) if !priors.is_empty() => s,
        _ if priors.is_empty() => 0.0,
        _ => {
            let theta0 = unscale(&chol0.solve(&rhs0));
            par_sum(n, |i| {
                let mut r = y[i];
                for (c, t) in cols.iter().zip(&theta0) {
                    r -= t * c[i];
                }
                r * r
            }) / dof
        }
    };
    let mut a = gs.clone();
    let mut rhs = rhs0;
    let mut w2 = vec![0.0; p];
    let mut v = vec![0.0; p];
    for pr in priors {
        let w = s2_0 / (pr.sigma * pr.sigma);
        w2[pr.index] += w;
        v[pr.index] = pr.value;
        a[(pr.index, pr.index)] += w / (d[pr.index] * d[pr.index]);
        rhs[pr.index] += w * pr.value / d[pr.index];
    }
    let chol = if priors.is_empty() {
        chol0
    } else {
        a.cholesky()?
    };
    let mut theta = unscale(&chol.solve(&rhs));
    let mut res = vec![0.0; n];
    let (mut xtr, mut rss) = residual_pass(cols, Some(y), &theta, &mut res, refine > 0);
    for step in 0..refine {
        // Refinement: the correction from the gradient of the (prior-augmented) objective at
        // theta, X^T r + W (prior - theta).
        let grad =
            nalgebra::DVector::from_fn(p, |j, _| (xtr[j] + w2[j] * (v[j] - theta[j])) / d[j]);
        let delta = unscale(&chol.solve(&grad));
        for (t, dl) in theta.iter_mut().zip(&delta) {
            *t += dl;
        }
        (xtr, rss) = residual_pass(cols, None, &delta, &mut res, step + 1 < refine);
    }
    let ai = chol.inverse();
    let dinv = DMatrix::from_fn(p, p, |r, c| ai[(r, c)] / (d[r] * d[c]));
    Some((theta, dinv, s2_0, res, rss))
}

/// res = y - X theta (`y` given) or res -= X theta (`y` None), in parallel chunks; returns
/// X^T res (with `xtr`, else zeros) and res^T res.
pub(super) fn residual_pass(
    cols: &[&[f64]],
    y: Option<&[f64]>,
    theta: &[f64],
    res: &mut [f64],
    xtr: bool,
) -> (Vec<f64>, f64) {
    use rayon::prelude::*;
    let p = cols.len();
    let acc = res
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(c, out)| {
            let start = c * CHUNK;
            let end = start + out.len();
            let part: Vec<&[f64]> = cols.iter().map(|c| &c[start..end]).collect();
            match y {
                Some(y) => residual_into(&y[start..end], &part, theta, out),
                None => {
                    for (col, t) in part.iter().zip(theta) {
                        for (o, x) in out.iter_mut().zip(col.iter()) {
                            *o -= t * x;
                        }
                    }
                }
            }
            let mut acc = vec![0.0; p + 1];
            if xtr {
                for (a, col) in acc.iter_mut().zip(cols) {
                    *a = dot(&col[start..end], out);
                }
            }
            acc[p] = dot(out, out);
            acc
        })
        .collect::<Vec<Vec<f64>>>()
        .into_iter()
        .fold(vec![0.0; p + 1], add_vec);
    let rss = acc[p];
    (acc[..p].to_vec(), rss)
}

/// QR solution; priors enter as rows (w e_j, w theta0_j) with w = s / sigma_j.
pub(super) fn solve(
    cols: &[&[f64]],
    y: &[f64],
    priors: &[Prior],
    s: f64,
) -> (Vec<f64>, DMatrix<f64>) {
    let n = y.len();
    let p = cols.len();
    let rows = n + priors.len();
    let mut x = Mat::<f64>::zeros(rows, p);
    for (j, c) in cols.iter().enumerate() {
        let col = x.col_mut(j);
        let dst = col
            .try_as_col_major_mut()
            .expect("faer columns are contiguous");
        dst.as_slice_mut()[..n].copy_from_slice(c);
    }
    let mut rhs = Mat::<f64>::zeros(rows, 1);
    for (i, v) in y.iter().enumerate() {
        rhs[(i, 0)] = *v;
    }
    for (k, pr) in priors.iter().enumerate() {
        let w = s / pr.sigma;
        x[(n + k, pr.index)] = w;
        rhs[(n + k, 0)] = w * pr.value;
    }
    // Tall, narrow problems gain nothing from faer's parallel kernels, and on a busy machine
    // their barriers spin: factor sequentially (the setting only changes speed).
    let par = faer::get_global_parallelism();
    faer::set_global_parallelism(faer::Par::Seq);
    let qr = x.qr();
    let sol = qr.solve_lstsq(&rhs);
    faer::set_global_parallelism(par);
    let theta = (0..p).map(|j| sol[(j, 0)]).collect();
    let rr = qr.thin_R();
    let r = DMatrix::from_fn(p, p, |i, j| if j >= i { rr[(i, j)] } else { 0.0 });
    (theta, r)
}

/// The residuals y - X theta (X given column-wise).
pub fn residuals<C: AsRef<[f64]> + Sync>(cols: &[C], y: &[f64], theta: &[f64]) -> Vec<f64> {
    let cols: Vec<&[f64]> = cols.iter().map(|c| c.as_ref()).collect();
    let mut r = vec![0.0; y.len()];
    residual_pass(&cols, Some(y), theta, &mut r, false);
    r
}
