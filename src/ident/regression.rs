//! Linear least squares for equation-error identification (Klein & Morelli ch. 5): QR solution
//! (faer), standard errors from the residual variance, corrected for coloured residuals,
//! and prior information as weighted pseudo-observations.

use faer::linalg::solvers::SolveLstsq;
use faer::Mat;
use nalgebra::DMatrix;

/// A least-squares fit y ~ X theta.
#[derive(Debug, Clone)]
pub struct LsFit {
    pub theta: Vec<f64>,
    /// Standard errors, corrected for coloured residuals.
    pub sigma: Vec<f64>,
    /// Standard errors from the white-residual formula s^2 (X^T X)^-1 (for comparison).
    pub sigma_white: Vec<f64>,
    /// Parameter covariance (coloured-residual corrected).
    pub cov: DMatrix<f64>,
    pub residuals: Vec<f64>,
    /// Residual variance RSS / (n - p).
    pub s2: f64,
    pub r2: f64,
    pub n: usize,
    /// Condition number of X with unit-norm columns.
    pub condition: f64,
    /// Block length (samples) of the batch-means correction for coloured residuals.
    pub block: usize,
}

/// A prior on one parameter: value and 1-sigma.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    pub index: usize,
    pub value: f64,
    pub sigma: f64,
}

/// Solves min |X theta - y|^2 (X given column-wise), with optional priors, and the statistics.
pub fn least_squares(cols: &[Vec<f64>], y: &[f64], priors: &[Prior]) -> LsFit {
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
            residuals: y.to_vec(),
            s2,
            r2: 1.0
                - s2 / (y.iter().map(|v| (v - ybar).powi(2)).sum::<f64>() / n.max(1) as f64)
                    .max(f64::MIN_POSITIVE),
            n,
            condition: 1.0,
            block: 1,
        };
    }
    // First pass without priors gives the residual variance that weights the priors.
    let (theta0, r0) = solve(cols, y, &[], 0.0);
    let res0 = residuals(cols, y, &theta0);
    let s2_0 = res0.iter().map(|v| v * v).sum::<f64>() / (n.saturating_sub(p)).max(1) as f64;
    let (theta, r) = if priors.is_empty() {
        (theta0, r0)
    } else {
        solve(cols, y, priors, s2_0.sqrt())
    };
    let res = residuals(cols, y, &theta);
    let rss: f64 = res.iter().map(|v| v * v).sum();
    let s2 = rss / (n.saturating_sub(p)).max(1) as f64;
    let ybar = y.iter().sum::<f64>() / n as f64;
    let tss: f64 = y.iter().map(|v| (v - ybar).powi(2)).sum();
    let r2 = if tss > 0.0 { 1.0 - rss / tss } else { 1.0 };
    // (R^T R)^-1 = R^-1 R^-T: the information of data and priors together.
    let rinv = r
        .clone()
        .try_inverse()
        .unwrap_or_else(|| DMatrix::from_element(p, p, f64::NAN));
    let d = &rinv * rinv.transpose();
    let cov_white = &d * s2;
    // Coloured residuals: Cov = D (sum_i sum_j x_i R_vv(i-j) x_j^T) D (K&M eq. 5.87). The
    // middle sum is estimated by batch means, sum_b g_b g_b^T with g_b = sum_{i in b} x_i v_i
    // over blocks longer than the residual correlation: the same quantity for correlation
    // shorter than a block, at O(n p) cost instead of O(n p^2 lags).
    let block = correlation_block(&res);
    let mut m = DMatrix::<f64>::zeros(p, p);
    let mut start = 0;
    let mut g = vec![0.0; p];
    while start < n {
        let end = (start + block).min(n);
        for (a, ga) in g.iter_mut().enumerate() {
            *ga = cols[a][start..end]
                .iter()
                .zip(&res[start..end])
                .map(|(x, v)| x * v)
                .sum();
        }
        for a in 0..p {
            for b in 0..p {
                m[(a, b)] += g[a] * g[b];
            }
        }
        start = end;
    }
    // A prior row w e_j (w^2 = s0^2 / sigma_j^2) observes w theta0_j with variance s0^2.
    for pr in priors {
        m[(pr.index, pr.index)] += s2_0 * s2_0 / (pr.sigma * pr.sigma);
    }
    let cov = &d * m * &d;
    let sigma: Vec<f64> = (0..p).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
    let sigma_white = (0..p).map(|i| cov_white[(i, i)].sqrt()).collect();
    LsFit {
        theta,
        sigma,
        sigma_white,
        cov,
        residuals: res,
        s2,
        r2,
        n,
        condition: condition_number(cols),
        block,
    }
}

/// QR solution; priors enter as rows (w e_j, w theta0_j) with w = s / sigma_j.
fn solve(cols: &[Vec<f64>], y: &[f64], priors: &[Prior], s: f64) -> (Vec<f64>, DMatrix<f64>) {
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

pub fn residuals(cols: &[Vec<f64>], y: &[f64], theta: &[f64]) -> Vec<f64> {
    let mut r = y.to_vec();
    for (c, t) in cols.iter().zip(theta) {
        for (ri, ci) in r.iter_mut().zip(c) {
            *ri -= t * ci;
        }
    }
    r
}

/// Block length for the batch-means covariance: four times the lag at which the residual
/// autocorrelation falls into its white-noise band 2/sqrt(n), at least 1 (white residuals)
/// and at most n/20.
fn correlation_block(res: &[f64]) -> usize {
    let n = res.len();
    let r0: f64 = res.iter().map(|v| v * v).sum();
    if n < 40 || r0 == 0.0 {
        return 1;
    }
    let band = 2.0 / (n as f64).sqrt();
    let cap = n / 20;
    let rho = |k: usize| {
        res[..n - k]
            .iter()
            .zip(&res[k..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / r0
    };
    if rho(1) < band {
        return 1;
    }
    // Doubling search for the lag where the autocorrelation enters the band, then bisection:
    // O(n log n) for residuals however long their correlation.
    let (mut lo, mut hi) = (1, 2);
    while hi <= cap && rho(hi) >= band {
        lo = hi;
        hi *= 2;
    }
    let hi = hi.min(cap.max(2));
    let (mut a, mut b) = (lo, hi);
    while b - a > 1 {
        let m = (a + b) / 2;
        if rho(m) >= band {
            a = m;
        } else {
            b = m;
        }
    }
    (4 * b).min(cap).max(1)
}

/// 2-norm condition number of X after scaling its columns to unit length.
pub fn condition_number(cols: &[Vec<f64>]) -> f64 {
    let p = cols.len();
    let norms: Vec<f64> = cols
        .iter()
        .map(|c| {
            c.iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt()
                .max(f64::MIN_POSITIVE)
        })
        .collect();
    let mut g = DMatrix::<f64>::zeros(p, p);
    for a in 0..p {
        for b in a..p {
            let s: f64 = cols[a]
                .iter()
                .zip(&cols[b])
                .map(|(u, v)| u * v)
                .sum::<f64>()
                / (norms[a] * norms[b]);
            g[(a, b)] = s;
            g[(b, a)] = s;
        }
    }
    let ev = nalgebra::SymmetricEigen::new(g).eigenvalues;
    let (lo, hi) = (ev.min().max(0.0), ev.max());
    if lo > 0.0 {
        (hi / lo).sqrt()
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_linear_model_with_honest_sigmas() {
        let n = 2000;
        let x1: Vec<f64> = (0..n).map(|i| (i as f64 * 0.01).sin()).collect();
        let x2: Vec<f64> = (0..n).map(|i| (i as f64 * 0.037).cos()).collect();
        let ones = vec![1.0; n];
        let e = crate::ident::smooth::tests_noise(n, 0.05, 3);
        let y: Vec<f64> = (0..n)
            .map(|i| 0.5 + 2.0 * x1[i] - 1.0 * x2[i] + e[i])
            .collect();
        let f = least_squares(&[ones, x1, x2], &y, &[]);
        for (k, truth) in [0.5, 2.0, -1.0].iter().enumerate() {
            assert!(
                (f.theta[k] - truth).abs() < 3.0 * f.sigma[k],
                "{k}: {} +- {}",
                f.theta[k],
                f.sigma[k]
            );
            assert!(f.sigma[k] < 0.01);
        }
        assert!((f.s2.sqrt() - 0.05).abs() < 0.005);
    }

    #[test]
    fn a_prior_pulls_an_unidentifiable_parameter() {
        // x2 = x1 exactly: the data cannot separate them; a prior on the second fixes it.
        let n = 500;
        let x1: Vec<f64> = (0..n).map(|i| i as f64 / n as f64).collect();
        let y: Vec<f64> = x1
            .iter()
            .map(|x| 3.0 * x + 1e-3 * (x * 97.0).sin())
            .collect();
        let f = least_squares(
            &[x1.clone(), x1.iter().map(|v| v * 1.0000001).collect()],
            &y,
            &[Prior {
                index: 1,
                value: 1.0,
                sigma: 0.01,
            }],
        );
        assert!((f.theta[1] - 1.0).abs() < 0.03, "{:?}", f.theta);
        assert!(
            (f.theta[0] + f.theta[1] - 3.0).abs() < 1e-3,
            "{:?}",
            f.theta
        );
    }
}
