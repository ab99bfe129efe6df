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
    /// Residual sum of squares.
    pub rss: f64,
    /// Residual variance RSS / (n - p).
    pub s2: f64,
    pub r2: f64,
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
    pub index: usize,
    pub value: f64,
    pub sigma: f64,
}

/// Solves min |X theta - y|^2 (X given column-wise), with optional priors, and the statistics.
pub fn least_squares<C: AsRef<[f64]> + Sync>(cols: &[C], y: &[f64], priors: &[Prior]) -> LsFit {
    least_squares_scaled(cols, y, priors, None)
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

/// Samples per parallel work item.
pub(crate) const CHUNK: usize = 1 << 14;

/// Dot product with eight independent partial sums (so that the compiler can keep them in
/// vector registers instead of one serial chain); with AVX2 and FMA where the processor has
/// them (detected at run time).
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the features the function is compiled for are present.
        return unsafe { dot_avx2(a, b) };
    }
    dot_plain(a, b)
}

fn dot_plain(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dot_avx2(a: &[f64], b: &[f64]) -> f64 {
    use std::arch::x86_64::*;
    let n = a.len().min(b.len());
    let (pa, pb) = (a.as_ptr(), b.as_ptr());
    let mut acc = [_mm256_setzero_pd(); 4];
    let mut i = 0;
    while i + 16 <= n {
        for (k, c) in acc.iter_mut().enumerate() {
            // SAFETY: i + 4 k + 3 < n <= both lengths.
            let (x, y) = unsafe {
                (
                    _mm256_loadu_pd(pa.add(i + 4 * k)),
                    _mm256_loadu_pd(pb.add(i + 4 * k)),
                )
            };
            *c = _mm256_fmadd_pd(x, y, *c);
        }
        i += 16;
    }
    let v = _mm256_add_pd(_mm256_add_pd(acc[0], acc[1]), _mm256_add_pd(acc[2], acc[3]));
    let mut lanes = [0.0f64; 4];
    // SAFETY: four doubles into a four-double array.
    unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), v) };
    let mut s = (lanes[0] + lanes[2]) + (lanes[1] + lanes[3]);
    for j in i..n {
        s += a[j] * b[j];
    }
    s
}

/// out[q] += a . bs[q] for up to eight columns bs of a's length: one load of a serves them all
/// (AVX2 and FMA where the processor has them, detected at run time; else [`dot`]).
pub(crate) fn dots_add(a: &[f64], bs: &[&[f64]], out: &mut [f64]) {
    assert!(bs.len() <= 8 && out.len() >= bs.len());
    assert!(bs.iter().all(|b| b.len() == a.len()));
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the features are present; every column has a's length (asserted).
        unsafe { dots_add_avx2(a, bs, out) };
        return;
    }
    for (o, b) in out.iter_mut().zip(bs) {
        *o += dot(a, b);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dots_add_avx2(a: &[f64], bs: &[&[f64]], out: &mut [f64]) {
    // SAFETY (all): the caller's guarantees, passed on; a fixed count per instance keeps the
    // accumulators in registers.
    unsafe {
        // U independent accumulator sets: few columns leave the FMA latency (4 cycles) as
        // the bound unless several rows' sums run side by side (U Q + U + 1 <= 16 registers).
        match bs.len() {
            0 => {}
            1 => dots_fixed::<1, 4>(a, bs, out),
            2 => dots_fixed::<2, 4>(a, bs, out),
            3 => dots_fixed::<3, 2>(a, bs, out),
            4 => dots_fixed::<4, 2>(a, bs, out),
            5 => dots_fixed::<5, 2>(a, bs, out),
            6 => dots_fixed::<6, 2>(a, bs, out),
            7 => dots_fixed::<7, 1>(a, bs, out),
            _ => dots_fixed::<8, 1>(a, bs, out),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dots_fixed<const Q: usize, const U: usize>(a: &[f64], bs: &[&[f64]], out: &mut [f64]) {
    use std::arch::x86_64::*;
    let n = a.len();
    let ptrs: [*const f64; Q] = std::array::from_fn(|l| bs[l].as_ptr());
    let pa = a.as_ptr();
    let mut acc = [[_mm256_setzero_pd(); Q]; U];
    let mut i = 0;
    while i + 4 * U <= n {
        // SAFETY: i + 4 U - 1 < n = the length of a and of every column.
        unsafe {
            for (u, set) in acc.iter_mut().enumerate() {
                let x = _mm256_loadu_pd(pa.add(i + 4 * u));
                for (a, p) in set.iter_mut().zip(&ptrs) {
                    *a = _mm256_fmadd_pd(x, _mm256_loadu_pd(p.add(i + 4 * u)), *a);
                }
            }
        }
        i += 4 * U;
    }
    while i + 4 <= n {
        // SAFETY: as above, one set of four rows.
        unsafe {
            let x = _mm256_loadu_pd(pa.add(i));
            for l in 0..Q {
                acc[0][l] = _mm256_fmadd_pd(x, _mm256_loadu_pd(ptrs[l].add(i)), acc[0][l]);
            }
        }
        i += 4;
    }
    for l in 0..Q {
        let mut v = acc[0][l];
        for set in &acc[1..] {
            v = _mm256_add_pd(v, set[l]);
        }
        let mut lanes = [0.0f64; 4];
        // SAFETY: four doubles into a four-double array.
        unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), v) };
        let mut s = (lanes[0] + lanes[2]) + (lanes[1] + lanes[3]);
        for j in i..n {
            s += a[j] * bs[l][j];
        }
        out[l] += s;
    }
}

/// r = y - sum_j theta_j x_j in one sweep (AVX2 and FMA where the processor has them).
pub(crate) fn residual_into(y: &[f64], cols: &[&[f64]], theta: &[f64], r: &mut [f64]) {
    let n = r.len();
    assert!(y.len() == n && cols.iter().all(|c| c.len() == n) && theta.len() >= cols.len());
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the features are present; all slices have r's length (asserted).
        unsafe { residual_avx2(y, cols, theta, r) };
        return;
    }
    r.copy_from_slice(y);
    for (x, t) in cols.iter().zip(theta) {
        for (ri, xi) in r.iter_mut().zip(x.iter()) {
            *ri -= t * xi;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn residual_avx2(y: &[f64], cols: &[&[f64]], theta: &[f64], r: &mut [f64]) {
    // Eight columns at a time (a fixed count per instance keeps the column pointers and
    // coefficients in registers): the first group from y, the next ones from r so far. The
    // same operations in the same order as one sweep over all the columns.
    let pr = r.as_mut_ptr();
    let mut src = y.as_ptr();
    if cols.is_empty() {
        r.copy_from_slice(y);
    }
    for (cs, ts) in cols.chunks(8).zip(theta.chunks(8)) {
        // SAFETY (all): the caller's guarantees (every slice of r's length), passed on; src
        // is y or r itself, read at each index before that index is written.
        unsafe {
            match cs.len() {
                1 => residual_fixed::<1>(src, cs, ts, pr, r.len()),
                2 => residual_fixed::<2>(src, cs, ts, pr, r.len()),
                3 => residual_fixed::<3>(src, cs, ts, pr, r.len()),
                4 => residual_fixed::<4>(src, cs, ts, pr, r.len()),
                5 => residual_fixed::<5>(src, cs, ts, pr, r.len()),
                6 => residual_fixed::<6>(src, cs, ts, pr, r.len()),
                7 => residual_fixed::<7>(src, cs, ts, pr, r.len()),
                _ => residual_fixed::<8>(src, cs, ts, pr, r.len()),
            }
        }
        src = pr;
    }
}

/// r = src - sum_l theta_l x_l over n values for exactly P columns (src may be r itself).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn residual_fixed<const P: usize>(
    src: *const f64,
    cols: &[&[f64]],
    theta: &[f64],
    pr: *mut f64,
    n: usize,
) {
    use std::arch::x86_64::*;
    let ptrs: [*const f64; P] = std::array::from_fn(|l| cols[l].as_ptr());
    let th: [__m256d; P] = std::array::from_fn(|l| _mm256_set1_pd(theta[l]));
    let mut i = 0;
    while i + 4 <= n {
        // SAFETY: i + 3 < n = the length behind every pointer (the caller's bound).
        unsafe {
            let mut v = _mm256_loadu_pd(src.add(i));
            for l in 0..P {
                v = _mm256_fnmadd_pd(th[l], _mm256_loadu_pd(ptrs[l].add(i)), v);
            }
            _mm256_storeu_pd(pr.add(i), v);
        }
        i += 4;
    }
    for j in i..n {
        // SAFETY: j < n, as above.
        unsafe {
            let mut v = *src.add(j);
            for l in 0..P {
                v = (-theta[l]).mul_add(*ptrs[l].add(j), v);
            }
            *pr.add(j) = v;
        }
    }
}

/// out[l] = sum_{i < ms[l]} a[i] a[i + lags[l]] (a residual series against itself shifted),
/// four lags per sweep over `a` with AVX2 and FMA where the processor has them (detected at
/// run time): one load of a[i] serves the four products. An empty sum (ms[l] = 0) is 0.
pub(crate) fn lag_dots(a: &[f64], lags: &[usize], ms: &[usize], out: &mut [f64]) {
    for ((ls, mg), o) in lags.chunks(4).zip(ms.chunks(4)).zip(out.chunks_mut(4)) {
        #[cfg(target_arch = "x86_64")]
        if ls.len() == 4
            && mg.iter().all(|&m| m > 0)
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            let m = *mg.iter().min().expect("four lags");
            let k = [ls[0], ls[1], ls[2], ls[3]];
            assert!(mg.iter().zip(ls).all(|(m, k)| m + k <= a.len()));
            // SAFETY: the features are present; m + k_l <= ms_l + k_l <= a.len() for every lag.
            let head = unsafe { lag4_avx2(a, k, m) };
            for l in 0..4 {
                o[l] = head[l] + dot(&a[m..mg[l]], &a[m + k[l]..mg[l] + k[l]]);
            }
            continue;
        }
        for l in 0..ls.len() {
            o[l] = if mg[l] == 0 {
                0.0
            } else {
                dot(&a[..mg[l]], &a[ls[l]..mg[l] + ls[l]])
            };
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn lag4_avx2(a: &[f64], k: [usize; 4], m: usize) -> [f64; 4] {
    use std::arch::x86_64::*;
    let p = a.as_ptr();
    let mut acc = [[_mm256_setzero_pd(); 4]; 2];
    let mut i = 0;
    while i + 8 <= m {
        // SAFETY: i + 7 + k_l < m + k_l <= a.len() (the caller's bound).
        unsafe {
            let x0 = _mm256_loadu_pd(p.add(i));
            let x1 = _mm256_loadu_pd(p.add(i + 4));
            for l in 0..4 {
                acc[0][l] = _mm256_fmadd_pd(x0, _mm256_loadu_pd(p.add(i + k[l])), acc[0][l]);
                acc[1][l] = _mm256_fmadd_pd(x1, _mm256_loadu_pd(p.add(i + 4 + k[l])), acc[1][l]);
            }
        }
        i += 8;
    }
    let mut out = [0.0; 4];
    for l in 0..4 {
        let v = _mm256_add_pd(acc[0][l], acc[1][l]);
        let mut lanes = [0.0f64; 4];
        // SAFETY: four doubles into a four-double array.
        unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), v) };
        out[l] = (lanes[0] + lanes[2]) + (lanes[1] + lanes[3]);
        for j in i..m {
            out[l] += a[j] * a[j + k[l]];
        }
    }
    out
}

/// [`least_squares`] with the priors' weighting residual variance given (`prior_scale`)
/// instead of taken from the fit without priors. Two passes over the samples
/// ([`super::joint::fit_all`]) where the conditioning allows, else the materialized passes of
/// [`least_squares_materialized`].
pub fn least_squares_scaled<C: AsRef<[f64]> + Sync>(
    cols: &[C],
    y: &[f64],
    priors: &[Prior],
    prior_scale: Option<f64>,
) -> LsFit {
    let bases: Vec<&[f64]> = cols.iter().map(|c| c.as_ref()).collect();
    let spec = super::joint::FitSpec {
        y: 0,
        cols: (0..bases.len()).map(|j| vec![(j, 1)]).collect(),
        priors: priors.to_vec(),
        prior_scale,
    };
    super::joint::fit_all(&bases, &[y], std::slice::from_ref(&spec))
        .pop()
        .expect("one fit")
}

/// [`least_squares_scaled`] on stored columns, pass by pass: the normal equations with up to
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
    let (g, xty, _, tss) = super::joint::gram_of(cols, y);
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
    let mut m = batch_means(cols, &res, block);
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

/// a + b elementwise (an ordered reduction of per-chunk partial sums: the same result
/// whatever the number of threads).
pub(crate) fn add_vec(mut a: Vec<f64>, b: Vec<f64>) -> Vec<f64> {
    for (x, y) in a.iter_mut().zip(&b) {
        *x += y;
    }
    a
}

/// Dot product in parallel chunks.
fn par_dot(a: &[f64], b: &[f64]) -> f64 {
    use rayon::prelude::*;
    let parts: Vec<f64> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(x, y)| dot(x, y))
        .collect();
    parts.iter().sum()
}

/// Sum of f(i) over 0..n in parallel chunks (each chunk summed in order).
fn par_sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    use rayon::prelude::*;
    let parts: Vec<f64> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| (c * CHUNK..((c + 1) * CHUNK).min(n)).map(&f).sum::<f64>())
        .collect();
    parts.iter().sum()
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
fn residual_pass(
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

/// Batch-means middle matrix sum_b g_b g_b^T, g_b = sum_{i in block b} x_i v_i: the scores of
/// every unit block (chunks in parallel), then their sums per block, as the joint passes do.
fn batch_means(cols: &[&[f64]], res: &[f64], block: usize) -> DMatrix<f64> {
    use rayon::prelude::*;
    let p = cols.len();
    let n = res.len();
    let unit = match block_unit(n) {
        u if block.is_multiple_of(u) => u,
        _ => 1,
    };
    let mut scores = vec![0.0; n.div_ceil(unit) * p];
    scores
        .par_chunks_mut((CHUNK / unit * p).max(1))
        .enumerate()
        .for_each(|(c, out)| {
            let (s, e) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
            let part: Vec<&[f64]> = cols.iter().map(|x| &x[s..e]).collect();
            unit_scores(&part, &res[s..e], unit, out, &mut vec![0.0; p]);
        });
    middle_from_scores(&scores, p, block / unit)
}

/// Scores of the unit blocks of `r`: out[k p + j] = sum over block k of x_j r, and their sums
/// added to `xtr` (the last block may be short). With AVX2 and FMA for 16-sample units where
/// the processor has them (detected at run time).
pub(crate) fn unit_scores(
    cols: &[&[f64]],
    r: &[f64],
    unit: usize,
    out: &mut [f64],
    xtr: &mut [f64],
) {
    let p = cols.len();
    let full = if unit == 16 { r.len() / 16 } else { 0 };
    #[cfg(target_arch = "x86_64")]
    if full > 0
        && std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
    {
        // SAFETY: the features the function is compiled for are present; every column and
        // `out` cover the blocks it reads and writes.
        unsafe { unit_scores_16_avx2(cols, r, full, out) };
    } else {
        unit_scores_plain(cols, &r[..16 * full], 16, &mut out[..full * p]);
    }
    #[cfg(not(target_arch = "x86_64"))]
    unit_scores_plain(cols, &r[..16 * full], 16, &mut out[..full * p]);
    // The rest (other units, or the short last block).
    let done = 16 * full;
    if done < r.len() {
        let tail: Vec<&[f64]> = cols.iter().map(|x| &x[done..r.len()]).collect();
        unit_scores_plain(&tail, &r[done..], unit, &mut out[full * p..]);
    }
    for u in out.chunks_exact(p.max(1)) {
        for (x, v) in xtr.iter_mut().zip(u) {
            *x += v;
        }
    }
}

fn unit_scores_plain(cols: &[&[f64]], r: &[f64], unit: usize, out: &mut [f64]) {
    let p = cols.len();
    for (k, rb) in r.chunks(unit).enumerate() {
        let o = k * unit;
        for (j, x) in cols.iter().enumerate() {
            out[k * p + j] = x[o..o + rb.len()].iter().zip(rb).map(|(u, v)| u * v).sum();
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn unit_scores_16_avx2(cols: &[&[f64]], r: &[f64], blocks: usize, out: &mut [f64]) {
    use std::arch::x86_64::*;
    let p = cols.len();
    assert!(r.len() >= 16 * blocks && out.len() >= p * blocks);
    assert!(cols.iter().all(|x| x.len() >= 16 * blocks));
    let rp = r.as_ptr();
    for k in 0..blocks {
        let o = 16 * k;
        // SAFETY (all loads and stores): o + 15 < 16 blocks <= the lengths asserted above.
        let rv = unsafe {
            [
                _mm256_loadu_pd(rp.add(o)),
                _mm256_loadu_pd(rp.add(o + 4)),
                _mm256_loadu_pd(rp.add(o + 8)),
                _mm256_loadu_pd(rp.add(o + 12)),
            ]
        };
        for (j, x) in cols.iter().enumerate() {
            let xp = x.as_ptr();
            let v = unsafe {
                let a = _mm256_mul_pd(_mm256_loadu_pd(xp.add(o)), rv[0]);
                let b = _mm256_mul_pd(_mm256_loadu_pd(xp.add(o + 4)), rv[1]);
                let a = _mm256_fmadd_pd(_mm256_loadu_pd(xp.add(o + 8)), rv[2], a);
                let b = _mm256_fmadd_pd(_mm256_loadu_pd(xp.add(o + 12)), rv[3], b);
                _mm256_add_pd(a, b)
            };
            let h = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd(v, 1));
            let sum = _mm_cvtsd_f64(_mm_add_sd(h, _mm_unpackhi_pd(h, h)));
            out[k * p + j] = sum;
        }
    }
}

/// Batch-means middle matrix sum_b g_b g_b^T from the unit-block scores (`block` a multiple
/// of the unit): g_b sums the scores of the unit blocks in block b.
pub(crate) fn middle_from_scores(scores: &[f64], p: usize, per: usize) -> DMatrix<f64> {
    let mut m = DMatrix::<f64>::zeros(p, p);
    let mut g = vec![0.0; p];
    for blk in scores.chunks(per * p) {
        g.fill(0.0);
        for u in blk.chunks_exact(p) {
            for (gj, uj) in g.iter_mut().zip(u) {
                *gj += uj;
            }
        }
        for a in 0..p {
            for c in a..p {
                m[(a, c)] += g[a] * g[c];
            }
        }
    }
    for a in 0..p {
        for c in 0..a {
            m[(a, c)] = m[(c, a)];
        }
    }
    m
}

/// 2-norm condition number from a column-scaled Gram matrix.
pub(crate) fn scaled_condition(gs: &DMatrix<f64>) -> f64 {
    let ev = nalgebra::SymmetricEigen::new(gs.clone()).eigenvalues;
    let (lo, hi) = (ev.min().max(0.0), ev.max());
    if lo > 0.0 {
        (hi / lo).sqrt()
    } else {
        f64::INFINITY
    }
}

/// QR solution; priors enter as rows (w e_j, w theta0_j) with w = s / sigma_j.
fn solve(cols: &[&[f64]], y: &[f64], priors: &[Prior], s: f64) -> (Vec<f64>, DMatrix<f64>) {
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

pub fn residuals<C: AsRef<[f64]> + Sync>(cols: &[C], y: &[f64], theta: &[f64]) -> Vec<f64> {
    let cols: Vec<&[f64]> = cols.iter().map(|c| c.as_ref()).collect();
    let mut r = vec![0.0; y.len()];
    residual_pass(&cols, Some(y), theta, &mut r, false);
    r
}

/// Lags the joint passes test in their second pass (see [`block_rule`]); longer correlation
/// is tested on materialized residuals.
pub(crate) const LOOK: usize = 64;

/// Batch-means blocks are a whole number of units of this many samples (16 for records of
/// 6400 samples or more, else 1): the joint passes keep the scores X^T r of every unit block
/// and add them up for the block length the residuals ask for.
pub(crate) fn block_unit(n: usize) -> usize {
    if n >= 6400 {
        16
    } else {
        1
    }
}

/// The lags at which [`block_rule`] tests the residual autocorrelation, ascending, up to
/// `max`: every lag to 8, then four evenly spaced per octave (2^m + j 2^(m-2), j = 1..4: the
/// powers of two among them).
pub(crate) fn lag_grid(max: usize) -> Vec<usize> {
    let mut v: Vec<usize> = (1..=8.min(max)).collect();
    'octaves: for m in 3..usize::BITS - 2 {
        for j in 1..=4 {
            let k = (1usize << m) + j * (1usize << (m - 2));
            if k > max {
                break 'octaves;
            }
            v.push(k);
        }
    }
    v
}

/// Block length for the batch-means covariance from the residual autocorrelation rho at the
/// lags of [`lag_grid`] (ascending, from the first). The first power of two where rho falls
/// into its white-noise band 2/sqrt(n) brackets the decorrelation lag with the power below;
/// the lag is the first grid lag of that octave in the band (the power itself if none is).
/// The block is four times the lag (one sample if rho(1) is already in the band), rounded up
/// to the [`block_unit`], at most n/20 (rounded down to the unit). None when no power of two
/// given is in the band and `complete` is false (the rest of the grid is still to be tested).
pub(crate) fn block_rule(n: usize, rho: &[(usize, f64)], complete: bool) -> Option<usize> {
    if n < 40 {
        return Some(1);
    }
    let unit = block_unit(n);
    let band = 2.0 / (n as f64).sqrt();
    let top = (n / 20 / unit * unit).max(unit);
    let round = |b: usize| (b.div_ceil(unit) * unit).clamp(unit, top);
    let hi = rho
        .iter()
        .find(|(k, r)| k.is_power_of_two() && *r < band)
        .map(|(k, _)| *k);
    match hi {
        None => complete.then_some(top),
        Some(1) => Some(round(1)),
        Some(hi) => {
            let lag = rho
                .iter()
                .find(|(k, r)| *k > hi / 2 && *k < hi && *r < band)
                .map_or(hi, |(k, _)| *k);
            Some(round(4 * lag))
        }
    }
}

/// [`block_rule`] on stored residuals (`r0` their sum of squares): the lags to `LOOK` in one
/// pass, the rest of the grid in another only if those do not decide.
fn correlation_block(res: &[f64], r0: f64) -> usize {
    let n = res.len();
    if n < 40 || r0 == 0.0 {
        return block_unit(n);
    }
    let near = lag_grid((n / 20).min(LOOK));
    let rho: Vec<(usize, f64)> = near
        .iter()
        .zip(lag_products(res, &near))
        .map(|(&k, v)| (k, v / r0))
        .collect();
    block_from_near(n, rho, r0, || res.into())
}

/// [`block_rule`] from the autocorrelation at the grid lags to `LOOK` (`rho`), and if those do
/// not decide, the rest of the grid on the residuals `res` gives (computed only then; `r0`
/// their sum of squares).
pub(crate) fn block_from_near<'r>(
    n: usize,
    mut rho: Vec<(usize, f64)>,
    r0: f64,
    res: impl FnOnce() -> std::borrow::Cow<'r, [f64]>,
) -> usize {
    let far: Vec<usize> = lag_grid(n / 20).into_iter().filter(|&k| k > LOOK).collect();
    if let Some(b) = block_rule(n, &rho, far.is_empty()) {
        return b;
    }
    let res = res();
    rho.extend(
        far.iter()
            .zip(lag_products(&res, &far))
            .map(|(&k, v)| (k, v / r0)),
    );
    block_rule(n, &rho, true).expect("the whole grid decides")
}

/// sum_i res[i] res[i + k] for each lag k, all lags in one pass over the residuals (parallel
/// chunks; each lag's shifted window streams beside the chunk).
pub(crate) fn lag_products(res: &[f64], lags: &[usize]) -> Vec<f64> {
    use rayon::prelude::*;
    let n = res.len();
    if lags.is_empty() {
        return Vec::new();
    }
    (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let start = c * CHUNK;
            let ms: Vec<usize> = lags
                .iter()
                .map(|&k| {
                    ((c + 1) * CHUNK)
                        .min(n.saturating_sub(k))
                        .saturating_sub(start)
                })
                .collect();
            let mut out = vec![0.0; lags.len()];
            lag_dots(&res[start..], lags, &ms, &mut out);
            out
        })
        .collect::<Vec<Vec<f64>>>()
        .into_iter()
        .fold(vec![0.0; lags.len()], add_vec)
}

/// 2-norm condition number of X after scaling its columns to unit length.
pub fn condition_number<C: AsRef<[f64]>>(cols: &[C]) -> f64 {
    let cols: Vec<&[f64]> = cols.iter().map(|c| c.as_ref()).collect();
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
            let s: f64 = cols[a].iter().zip(cols[b]).map(|(u, v)| u * v).sum::<f64>()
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

/// Bounds on one parameter; an open side is infinite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    pub index: usize,
    pub lo: f64,
    pub hi: f64,
}

/// Where a parameter of a bounded fit ended up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoundState {
    Free,
    /// Held on its lower bound.
    Lower,
    /// Held on its upper bound.
    Upper,
}

impl BoundState {
    pub fn name(self) -> Option<&'static str> {
        match self {
            BoundState::Free => None,
            BoundState::Lower => Some("lower"),
            BoundState::Upper => Some("upper"),
        }
    }
}

/// A bounded fit and the unconstrained one it started from.
#[derive(Debug, Clone)]
pub struct BoundedFit {
    /// theta within the bounds. The free parameters carry the statistics of the fit with the
    /// held ones fixed (their sigmas are conditional on the bounds); a parameter held on its
    /// bound is not estimated by the data, and reports the unconstrained fit's sigma (how far
    /// the data alone would place it) with no covariance with the others.
    pub fit: LsFit,
    pub state: Vec<BoundState>,
    pub unconstrained: LsFit,
}

/// Gram matrix [X y]^T [X y] in one pass over the samples (the first joint pass,
/// [`super::joint::gram_of`]): X^T X (p x p), X^T y and y^T y.
pub fn gram<C: AsRef<[f64]> + Sync>(cols: &[C], y: &[f64]) -> (DMatrix<f64>, Vec<f64>, f64) {
    let cols: Vec<&[f64]> = cols.iter().map(|c| c.as_ref()).collect();
    let (xtx, xty, yty, _) = super::joint::gram_of(&cols, y);
    (xtx, xty, yty)
}

/// The interval [lo_j, hi_j] of every parameter from the bounds (-inf, inf without one),
/// checked: indices in range, no NaN, lower below upper, overlapping when one parameter has
/// several.
fn intervals(p: usize, bounds: &[Bound]) -> Result<(Vec<f64>, Vec<f64>), String> {
    for b in bounds {
        if b.index >= p {
            return Err(format!("bound on parameter {} of {p}", b.index));
        }
        if b.lo.is_nan() || b.hi.is_nan() || b.lo > b.hi {
            return Err(format!(
                "bound on parameter {}: lower {} above upper {}",
                b.index, b.lo, b.hi
            ));
        }
    }
    let mut lo = vec![f64::NEG_INFINITY; p];
    let mut hi = vec![f64::INFINITY; p];
    for b in bounds {
        lo[b.index] = lo[b.index].max(b.lo);
        hi[b.index] = hi[b.index].min(b.hi);
    }
    if (0..lo.len()).any(|j| lo[j] > hi[j]) {
        return Err("bounds on one parameter do not overlap".into());
    }
    Ok((lo, hi))
}

/// The active set of the QP 1/2 theta^T P theta + q^T theta in the box: taken from the QP's
/// solution `theta_qp` (on a bound to a relative tolerance), then polished by exact re-fits of
/// the free set, moving parameters in or out until the KKT conditions hold (a few passes at
/// most: the QP's set is right but for ties).
fn active_set(
    pm: &DMatrix<f64>,
    q: &[f64],
    theta_qp: &[f64],
    unc: &LsFit,
    lo: &[f64],
    hi: &[f64],
) -> Vec<BoundState> {
    let p = q.len();
    // Active set from the QP: on a bound to a relative tolerance.
    let scale: Vec<f64> = (0..p)
        .map(|j| unc.sigma_white[j].max(1e-12 * (1.0 + unc.theta[j].abs())))
        .collect();
    let mut state: Vec<BoundState> = (0..p)
        .map(|j| {
            if theta_qp[j] - lo[j] <= 1e-6 * scale[j] {
                BoundState::Lower
            } else if hi[j] - theta_qp[j] <= 1e-6 * scale[j] {
                BoundState::Upper
            } else {
                BoundState::Free
            }
        })
        .collect();
    for _ in 0..(2 * p + 2) {
        let theta = polished(pm, q, &state, lo, hi);
        let grad: Vec<f64> = (0..p)
            .map(|j| (0..p).map(|k| pm[(j, k)] * theta[k]).sum::<f64>() + q[j])
            .collect();
        let gscale: Vec<f64> = (0..p)
            .map(|j| 1e-9 * (pm[(j, j)] * scale[j] + q[j].abs()).max(f64::MIN_POSITIVE))
            .collect();
        // A free parameter outside its bounds is held; a held one whose gradient would pull
        // it inside is freed.
        let mut changed = false;
        for j in 0..p {
            let new = match state[j] {
                BoundState::Free if theta[j] < lo[j] => BoundState::Lower,
                BoundState::Free if theta[j] > hi[j] => BoundState::Upper,
                BoundState::Lower if grad[j] < -gscale[j] => BoundState::Free,
                BoundState::Upper if grad[j] > gscale[j] => BoundState::Free,
                s => s,
            };
            if new != state[j] {
                state[j] = new;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    state
}

/// The bounded fit's statistics: the held parameters exactly on their bounds (with the
/// unconstrained sigmas), the free ones re-fitted by least squares with the held ones' part
/// taken out of y, under the same prior weights as the QP's.
fn refit_with_held<C: AsRef<[f64]> + Sync>(
    cols: &[C],
    y: &[f64],
    priors: &[Prior],
    state: &[BoundState],
    lo: &[f64],
    hi: &[f64],
    unc: &LsFit,
) -> LsFit {
    let p = cols.len();
    let held: Vec<usize> = (0..p).filter(|&j| state[j] != BoundState::Free).collect();
    let free: Vec<usize> = (0..p).filter(|&j| state[j] == BoundState::Free).collect();
    let at = |j: usize| {
        if state[j] == BoundState::Lower {
            lo[j]
        } else {
            hi[j]
        }
    };
    let mut y_adj = y.to_vec();
    for &j in &held {
        let v = at(j);
        for (r, x) in y_adj.iter_mut().zip(cols[j].as_ref()) {
            *r -= v * x;
        }
    }
    let sub_cols: Vec<&[f64]> = free.iter().map(|&j| cols[j].as_ref()).collect();
    let sub_priors: Vec<Prior> = priors
        .iter()
        .filter_map(|pr| {
            free.iter().position(|&j| j == pr.index).map(|index| Prior {
                index,
                value: pr.value,
                sigma: pr.sigma,
            })
        })
        .collect();
    // The same prior weights as the QP's (those of the unconstrained fit).
    let sub = least_squares_scaled(&sub_cols, &y_adj, &sub_priors, Some(unc.prior_scale));
    let mut theta = vec![0.0; p];
    let mut sigma = vec![0.0; p];
    let mut sigma_white = vec![0.0; p];
    let mut cov = DMatrix::<f64>::zeros(p, p);
    for &j in &held {
        theta[j] = at(j);
        sigma[j] = unc.sigma[j];
        sigma_white[j] = unc.sigma_white[j];
        cov[(j, j)] = unc.sigma[j] * unc.sigma[j];
    }
    for (a, &j) in free.iter().enumerate() {
        theta[j] = sub.theta[a];
        sigma[j] = sub.sigma[a];
        sigma_white[j] = sub.sigma_white[a];
        for (b, &k) in free.iter().enumerate() {
            cov[(j, k)] = sub.cov[(a, b)];
        }
    }
    let n = y.len();
    let ybar = y.iter().sum::<f64>() / n.max(1) as f64;
    let tss: f64 = y.iter().map(|v| (v - ybar).powi(2)).sum();
    let rss = sub.rss;
    LsFit {
        theta,
        sigma,
        sigma_white,
        cov,
        s2: rss / n.saturating_sub(free.len()).max(1) as f64,
        r2: if tss > 0.0 { 1.0 - rss / tss } else { 1.0 },
        n,
        condition: unc.condition,
        block: sub.block,
        prior_scale: unc.prior_scale,
        rss,
    }
}

/// Least squares with priors and bounds: minimises |X theta - y|^2 plus the prior penalty
/// sum_j (s0 / sigma_j)^2 (theta_j - prior_j)^2 (the same weighting as [`least_squares`])
/// subject to lo_j <= theta_j <= hi_j. The QP is formed from X^T X once (column-scaled) and
/// solved by clarabel; its active set is then polished: the held parameters are set exactly on
/// their bounds, the free ones re-fitted by least squares with them fixed, and the active set
/// corrected until the KKT conditions hold (free ones inside, held ones pushing outward).
pub fn bounded_least_squares<C: AsRef<[f64]> + Sync>(
    cols: &[C],
    y: &[f64],
    priors: &[Prior],
    bounds: &[Bound],
) -> Result<BoundedFit, String> {
    let p = cols.len();
    let unc = least_squares(cols, y, priors);
    let (lo, hi) = intervals(p, bounds)?;
    let inside = |t: &[f64]| (0..p).all(|j| t[j] >= lo[j] && t[j] <= hi[j]);
    if inside(&unc.theta) {
        return Ok(BoundedFit {
            fit: unc.clone(),
            state: vec![BoundState::Free; p],
            unconstrained: unc,
        });
    }
    // The QP: 1/2 theta^T P theta + q^T theta, P = X^T X + W, q = -(X^T y + W prior).
    let (mut pm, xty, _) = gram(cols, y);
    let mut q: Vec<f64> = xty.iter().map(|v| -v).collect();
    for pr in priors {
        let w2 = unc.prior_scale / (pr.sigma * pr.sigma);
        pm[(pr.index, pr.index)] += w2;
        q[pr.index] -= w2 * pr.value;
    }
    let theta_qp = crate::fit::ls::box_qp(&pm, &q, &lo, &hi)?;
    let state = active_set(&pm, &q, &theta_qp, &unc, &lo, &hi);
    let fit = refit_with_held(cols, y, priors, &state, &lo, &hi, &unc);
    Ok(BoundedFit {
        fit,
        state,
        unconstrained: unc,
    })
}

/// Minimiser of the QP with the `state` parameters held on their bounds (normal equations of
/// the free block; the polished solution's statistics come from a least-squares re-fit).
fn polished(
    pm: &DMatrix<f64>,
    q: &[f64],
    state: &[BoundState],
    lo: &[f64],
    hi: &[f64],
) -> Vec<f64> {
    let p = q.len();
    let mut theta = vec![0.0; p];
    for j in 0..p {
        match state[j] {
            BoundState::Lower => theta[j] = lo[j],
            BoundState::Upper => theta[j] = hi[j],
            BoundState::Free => {}
        }
    }
    let free: Vec<usize> = (0..p).filter(|&j| state[j] == BoundState::Free).collect();
    if free.is_empty() {
        return theta;
    }
    let a = DMatrix::from_fn(free.len(), free.len(), |r, c| pm[(free[r], free[c])]);
    let rhs = nalgebra::DVector::from_fn(free.len(), |r, _| {
        -q[free[r]]
            - (0..p)
                .filter(|&k| state[k] != BoundState::Free)
                .map(|k| pm[(free[r], k)] * theta[k])
                .sum::<f64>()
    });
    let sol = a
        .clone()
        .cholesky()
        .map(|c| c.solve(&rhs))
        .or_else(|| a.lu().solve(&rhs));
    if let Some(sol) = sol {
        for (r, &j) in free.iter().enumerate() {
            theta[j] = sol[r];
        }
    }
    theta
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
    #[test]
    fn a_bound_holds_a_violating_parameter_and_refits_the_rest() {
        // y = 0.2 + 1.5 x1 + 0.4 x2 + noise, x2 correlated with x1; bound theta_2 <= 0.
        let n = 3000;
        let e = crate::ident::smooth::tests_noise(n, 0.05, 5);
        let z = crate::ident::smooth::tests_noise(n, 1.0, 6);
        let x1: Vec<f64> = (0..n).map(|i| (i as f64 * 0.011).sin()).collect();
        let x2: Vec<f64> = (0..n).map(|i| 0.6 * x1[i] + 0.8 * z[i]).collect();
        let x3: Vec<f64> = (0..n).map(|i| (i as f64 * 0.023).cos()).collect();
        let ones = vec![1.0; n];
        let y: Vec<f64> = (0..n)
            .map(|i| 0.2 + 1.5 * x1[i] + 0.4 * x2[i] - 0.7 * x3[i] + e[i])
            .collect();
        let cols = vec![ones.clone(), x1.clone(), x2.clone(), x3.clone()];
        let bounds = [
            Bound {
                index: 2,
                lo: f64::NEG_INFINITY,
                hi: 0.0,
            },
            // Inactive: x3's coefficient stays free.
            Bound {
                index: 3,
                lo: -5.0,
                hi: 5.0,
            },
        ];
        let b = bounded_least_squares(&cols, &y, &[], &bounds).unwrap();
        assert!(
            b.unconstrained.theta[2] > 0.3,
            "{:?}",
            b.unconstrained.theta
        );
        assert_eq!(
            b.state,
            vec![
                BoundState::Free,
                BoundState::Free,
                BoundState::Upper,
                BoundState::Free
            ]
        );
        assert_eq!(b.fit.theta[2], 0.0);
        // Analytic: theta_2 fixed at 0, the rest by least squares on the remaining columns.
        let exact = least_squares(&[ones.clone(), x1.clone(), x3.clone()], &y, &[]);
        for (k, j) in [0, 1, 3].iter().enumerate() {
            let (a, b_) = (b.fit.theta[*j], exact.theta[k]);
            assert!(
                (a - b_).abs() < 1e-10 * (1.0 + b_.abs()),
                "{j}: {a} vs {b_}"
            );
            assert!((b.fit.sigma[*j] - exact.sigma[k]).abs() < 1e-9 * exact.sigma[k]);
        }
        // x1 absorbs what x2 was not allowed to carry: 1.5 + 0.4 * 0.6.
        assert!((b.fit.theta[1] - 1.74).abs() < 0.05, "{}", b.fit.theta[1]);
        // The held parameter reports its unconstrained sigma and no covariance.
        assert_eq!(b.fit.sigma[2], b.unconstrained.sigma[2]);
        assert_eq!(b.fit.cov[(1, 2)], 0.0);
        assert!((b.fit.r2 - exact.r2).abs() < 1e-12);
        // A bound at the unconstrained side changes nothing.
        let loose = bounded_least_squares(
            &cols,
            &y,
            &[],
            &[Bound {
                index: 2,
                lo: 0.0,
                hi: f64::INFINITY,
            }],
        )
        .unwrap();
        assert_eq!(loose.state, vec![BoundState::Free; 4]);
        assert_eq!(loose.fit.theta, loose.unconstrained.theta);
    }

    #[test]
    fn bounds_with_priors_match_the_fixed_parameter_solution() {
        // Two bounds active at once, and a prior on a free parameter: the bounded solution is
        // the prior-weighted least squares of the free parameters with the held ones fixed.
        let n = 2000;
        let e = crate::ident::smooth::tests_noise(n, 0.02, 8);
        let x1: Vec<f64> = (0..n).map(|i| (i as f64 * 0.007).sin()).collect();
        let x2: Vec<f64> = (0..n).map(|i| (i as f64 * 0.019).cos()).collect();
        let x3: Vec<f64> = (0..n).map(|i| x1[i] * x2[i]).collect();
        let y: Vec<f64> = (0..n)
            .map(|i| 1.0 * x1[i] - 2.0 * x2[i] + 0.5 * x3[i] + e[i])
            .collect();
        let cols = vec![x1.clone(), x2.clone(), x3.clone()];
        let priors = [Prior {
            index: 2,
            value: 0.45,
            sigma: 0.01,
        }];
        let bounds = [
            Bound {
                index: 0,
                lo: f64::NEG_INFINITY,
                hi: 0.8,
            },
            Bound {
                index: 1,
                lo: -1.5,
                hi: f64::INFINITY,
            },
        ];
        let b = bounded_least_squares(&cols, &y, &priors, &bounds).unwrap();
        assert_eq!(
            b.state,
            vec![BoundState::Upper, BoundState::Lower, BoundState::Free]
        );
        assert_eq!((b.fit.theta[0], b.fit.theta[1]), (0.8, -1.5));
        let y_adj: Vec<f64> = (0..n).map(|i| y[i] - 0.8 * x1[i] + 1.5 * x2[i]).collect();
        // The prior's weight is set by the residual variance of the full unconstrained fit.
        let w2 = b.unconstrained.prior_scale / (0.01 * 0.01);
        let sxx: f64 = x3.iter().map(|v| v * v).sum();
        let sxy: f64 = x3.iter().zip(&y_adj).map(|(a, b)| a * b).sum();
        let expect = (sxy + w2 * 0.45) / (sxx + w2);
        assert!(
            (b.fit.theta[2] - expect).abs() < 1e-10,
            "{} vs {expect}",
            b.fit.theta[2]
        );
    }
    /// The search of the first version: one sequential pass per lag.
    /// The block rule evaluated the plain way: doubling, then every lag of the octave found.
    fn correlation_block_reference(res: &[f64]) -> usize {
        let n = res.len();
        let r0: f64 = res.iter().map(|v| v * v).sum();
        let unit = if n >= 6400 { 16 } else { 1 };
        let band = 2.0 / (n as f64).sqrt();
        let cap = n / 20;
        let top = (cap / unit * unit).max(unit);
        let rho = |k: usize| {
            res[..n - k]
                .iter()
                .zip(&res[k..])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / r0
        };
        let round = |b: usize| (b.div_ceil(unit) * unit).clamp(unit, top);
        let mut hi = 1;
        while hi <= cap && rho(hi) >= band {
            hi *= 2;
        }
        if hi > cap {
            return top;
        }
        if hi == 1 {
            return round(1);
        }
        let grid = lag_grid(cap);
        let lag = grid
            .into_iter()
            .find(|&k| k > hi / 2 && k < hi && rho(k) < band)
            .unwrap_or(hi);
        round(4 * lag)
    }

    #[test]
    fn lag_grid_is_the_documented_one() {
        let g = lag_grid(100_000);
        let start: Vec<usize> = (1..=8)
            .chain([10, 12, 14, 16, 20, 24, 28, 32, 40])
            .collect();
        assert_eq!(&g[..start.len()], &start[..]);
        assert!(g.windows(2).all(|w| w[0] < w[1]));
        // Four per octave above 8, the powers of two among them.
        for m in 4..16 {
            let octave: Vec<usize> = g
                .iter()
                .copied()
                .filter(|&k| k > 1 << (m - 1) && k <= 1 << m)
                .collect();
            assert_eq!(octave.len(), 4, "{octave:?}");
            assert_eq!(*octave.last().unwrap(), 1 << m);
        }
        assert_eq!(lag_grid(13), vec![1, 2, 3, 4, 5, 6, 7, 8, 10, 12]);
        assert_eq!(lag_grid(5), vec![1, 2, 3, 4, 5]);
    }

    #[test]
    fn staged_lag_search_finds_the_same_block() {
        // AR(1) residuals of correlation lengths from none to thousands of samples: the
        // two-stage evaluation (lags to LOOK, then the rest) gives the plain rule's block.
        for (k, &phi) in [0.0, 0.5, 0.9, 0.99, 0.999, 0.9999].iter().enumerate() {
            let n = 200_000;
            let e = crate::ident::smooth::tests_noise(n, 1.0, 40 + k as u64);
            let mut r = vec![0.0; n];
            for i in 1..n {
                r[i] = phi * r[i - 1] + e[i];
            }
            let a = correlation_block(&r, dot(&r, &r));
            let b = correlation_block_reference(&r);
            assert_eq!(a, b, "phi {phi}");
            assert_eq!(a % 16, 0);
            // White residuals: one unit; correlation of ~1/(1 - phi) samples: blocks beyond it
            // (up to the cap n/20).
            if phi == 0.0 {
                assert_eq!(a, 16);
            } else {
                let want = (1.0 / (1.0 - phi)).min((n / 20) as f64) * 0.999;
                assert!(a as f64 >= want, "phi {phi}: block {a}");
            }
        }
    }

    #[test]
    fn residuals_match_a_plain_sweep_for_any_column_count() {
        // Counts below, at and above one group of eight, lengths with and without a tail.
        let mut seed = 11u64;
        let mut u = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for p in [0, 1, 5, 8, 9, 17] {
            for n in [3, 64, 1027] {
                let cols: Vec<Vec<f64>> = (0..p).map(|_| (0..n).map(|_| u()).collect()).collect();
                let y: Vec<f64> = (0..n).map(|_| u()).collect();
                let theta: Vec<f64> = (0..p).map(|_| 4.0 * u()).collect();
                let refs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
                let mut r = vec![f64::NAN; n];
                residual_into(&y, &refs, &theta, &mut r);
                for i in 0..n {
                    let want = (0..p).fold(y[i], |v, l| v - theta[l] * cols[l][i]);
                    assert!((r[i] - want).abs() <= 1e-14, "p {p} n {n} i {i}");
                }
            }
        }
    }

    #[test]
    fn normal_equations_agree_with_qr() {
        // Well conditioned (direct Cholesky), and a cubic in a narrow alpha range (refined):
        // theta, sigmas and residuals as the QR solution gives them.
        let n = 50_000;
        let e = crate::ident::smooth::tests_noise(n, 0.01, 77);
        let a: Vec<f64> = (0..n)
            .map(|i| 0.15 + 0.05 * (i as f64 * 0.0007).sin())
            .collect();
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.0031).cos()).collect();
        let ones = vec![1.0; n];
        let a2: Vec<f64> = a.iter().map(|x| x * x).collect();
        let a3: Vec<f64> = a.iter().map(|x| x * x * x).collect();
        for cols in [
            vec![ones.clone(), a.clone(), b.clone()],
            vec![ones.clone(), a.clone(), a2.clone(), a3.clone(), b.clone()],
            vec![
                ones.clone(),
                a.clone(),
                a2.clone(),
                a3.clone(),
                a.iter().map(|x| x.powi(4)).collect(),
                b.clone(),
            ],
        ] {
            let y: Vec<f64> = (0..n)
                .map(|i| 0.1 - 0.8 * a[i] + 3.0 * a2[i] - 20.0 * a3[i] + 0.4 * b[i] + e[i])
                .collect();
            let priors = [Prior {
                index: 1,
                value: -0.7,
                sigma: 0.5,
            }];
            for pr in [&[][..], &priors[..]] {
                let f = least_squares(&cols, &y, pr);
                let refs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
                let (t0, _) = solve(&refs, &y, &[], 0.0);
                let res0 = residuals(&cols, &y, &t0);
                let s0 = res0.iter().map(|v| v * v).sum::<f64>() / (n - cols.len()) as f64;
                let (tq, rq) = if pr.is_empty() {
                    (t0, solve(&refs, &y, &[], 0.0).1)
                } else {
                    solve(&refs, &y, pr, s0.sqrt())
                };
                let rinv = rq.try_inverse().unwrap();
                let dq = &rinv * rinv.transpose();
                println!("condition {:.3e}", f.condition);
                for j in 0..cols.len() {
                    let scale = dq[(j, j)].sqrt() * 1e-6;
                    assert!(
                        (f.theta[j] - tq[j]).abs() < scale.max(1e-12),
                        "cond {:.1e}, theta {j}: {} vs {}",
                        f.condition,
                        f.theta[j],
                        tq[j]
                    );
                    let white = (dq[(j, j)] * f.s2).sqrt();
                    assert!((f.sigma_white[j] - white).abs() < 1e-7 * white);
                }
            }
        }
    }
}
