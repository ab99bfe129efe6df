//! Least squares: weighted linear least squares by faer's Householder QR (with column scaling),
//! Huber IRLS for robust fits, and bound-constrained least squares as a QP solved by clarabel.

use faer::prelude::*;
use faer::Mat;

/// A solved linear least-squares problem.
#[derive(Debug, Clone)]
pub struct Solution {
    /// The parameters, one per column, in the columns' units.
    pub beta: Vec<f64>,
    /// 1-sigma standard errors (from s^2 (X'WX)^-1).
    pub sigma: Vec<f64>,
    /// Residuals y - X beta (unweighted).
    pub resid: Vec<f64>,
    /// Weights used (all 1 unless robust).
    pub weights: Vec<f64>,
    /// Weighted residual sum of squares.
    pub rss: f64,
    /// Parameters held at a bound by a constraint (sigma is then the unconstrained one).
    pub at_bound: Vec<bool>,
}

/// Why a least-squares problem has no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LsError {
    /// Not more points than parameters (no residual degree of freedom).
    #[error("{n} points are too few for {p} terms (need at least {})", p + 1)]
    TooFewPoints {
        /// Number of points.
        n: usize,
        /// Number of parameters.
        p: usize,
    },
    /// The column of this term (1-based) is zero, not finite, or (within 1e-10 of the largest
    /// pivot of the QR) a combination of the others.
    #[error("term #{0} cannot be separated from the others in this data (its column is zero or a combination of the other columns)")]
    Collinear(usize),
    /// clarabel did not solve the bound-constrained QP; its status or setup error.
    #[error("the constrained fit failed: {0}")]
    Qp(String),
}

/// A bound on one parameter: beta[index] <= value (upper) or >= value (lower).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// Index of the parameter (its column).
    pub index: usize,
    /// True for an upper bound, false for a lower one.
    pub upper: bool,
    /// The bound.
    pub value: f64,
}

/// Column-major design matrix helper: `cols[j][i]` is regressor j at point i.
pub type Columns = Vec<Vec<f64>>;

fn col_norms(cols: &Columns, w: &[f64]) -> Vec<f64> {
    cols.iter()
        .map(|c| {
            c.iter()
                .zip(w)
                .map(|(x, wi)| wi * x * x)
                .sum::<f64>()
                .sqrt()
        })
        .collect()
}

/// Weighted least squares with weights `w`. Columns are scaled to unit norm before the QR, so
/// the answer does not depend on the units of the regressors. Errors when there are not more
/// points than columns, or a column is zero or collinear with the others.
pub fn wls(cols: &Columns, y: &[f64], w: &[f64]) -> Result<Solution, LsError> {
    let n = y.len();
    let p = cols.len();
    if n <= p {
        return Err(LsError::TooFewPoints { n, p });
    }
    let d = col_norms(cols, w);
    if let Some(j) = d.iter().position(|v| v.is_nan() || *v <= 0.0) {
        return Err(LsError::Collinear(j + 1));
    }
    let sw: Vec<f64> = w.iter().map(|v| v.sqrt()).collect();
    let x = Mat::from_fn(n, p, |i, j| sw[i] * cols[j][i] / d[j]);
    let yw = Mat::from_fn(n, 1, |i, _| sw[i] * y[i]);
    let qr = x.qr();
    let r = qr.thin_R();
    let rmax = (0..p).map(|j| r[(j, j)].abs()).fold(0.0, f64::max);
    for j in 0..p {
        if r[(j, j)].abs() < 1e-10 * rmax {
            return Err(LsError::Collinear(j + 1));
        }
    }
    let z = qr.solve_lstsq(&yw);
    let beta: Vec<f64> = (0..p).map(|j| z[(j, 0)] / d[j]).collect();
    let resid: Vec<f64> = (0..n)
        .map(|i| y[i] - (0..p).map(|j| cols[j][i] * beta[j]).sum::<f64>())
        .collect();
    let rss: f64 = resid.iter().zip(w).map(|(r, wi)| wi * r * r).sum();
    let s2 = rss / (n - p) as f64;
    // (X'WX)^-1 = D^-1 R^-1 R^-T D^-1; R^-1 by back substitution.
    let mut rinv = vec![vec![0.0; p]; p];
    for k in 0..p {
        for i in (0..=k).rev() {
            let mut s = if i == k { 1.0 } else { 0.0 };
            for (j, row) in rinv.iter().enumerate().take(k + 1).skip(i + 1) {
                s -= r[(i, j)] * row[k];
            }
            rinv[i][k] = s / r[(i, i)];
        }
    }
    let sigma: Vec<f64> = (0..p)
        .map(|i| {
            let v: f64 = (i..p).map(|k| rinv[i][k] * rinv[i][k]).sum();
            (s2 * v).sqrt() / d[i]
        })
        .collect();
    Ok(Solution {
        beta,
        sigma,
        resid,
        weights: w.to_vec(),
        rss,
        at_bound: vec![false; p],
    })
}

/// Median of a slice (copied).
pub fn median(v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// Huber M-estimate by iteratively reweighted least squares: weight 1 inside k = 1.345 robust
/// standard deviations (MAD / 0.6745), k/|u| outside; at most 50 iterations.
pub fn huber(cols: &Columns, y: &[f64]) -> Result<Solution, LsError> {
    const K: f64 = 1.345;
    let n = y.len();
    let mut w = vec![1.0; n];
    let mut sol = wls(cols, y, &w)?;
    for _ in 0..50 {
        let abs: Vec<f64> = sol.resid.iter().map(|r| r.abs()).collect();
        let scale = median(&abs) / 0.6745;
        if scale.is_nan() || scale <= 0.0 {
            break;
        }
        let new_w: Vec<f64> = sol
            .resid
            .iter()
            .map(|r| {
                let u = (r / scale).abs();
                if u <= K {
                    1.0
                } else {
                    K / u
                }
            })
            .collect();
        let change = new_w
            .iter()
            .zip(&w)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        w = new_w;
        sol = wls(cols, y, &w)?;
        if change < 1e-6 {
            break;
        }
    }
    Ok(sol)
}

/// Least squares with parameter bounds, as the QP min 1/2 z'Pz + q'z s.t. bounds, with
/// P = X'WX, q = -X'Wy in column-scaled variables z = D beta, solved by clarabel. Standard errors
/// of free parameters come from the fit with the bound parameters held fixed; a parameter held at
/// its bound keeps its unconstrained sigma and is marked `at_bound`.
pub fn constrained(
    cols: &Columns,
    y: &[f64],
    w: &[f64],
    bounds: &[Bound],
) -> Result<Solution, LsError> {
    let unc = wls(cols, y, w)?;
    if bounds.is_empty() {
        return Ok(unc);
    }
    let n = y.len();
    let p = cols.len();
    // P = X'WX and q = -X'Wy; the bounds as lo <= beta <= hi (the tightest of each side).
    let pm = nalgebra::DMatrix::from_fn(p, p, |a, b| {
        (0..n).map(|i| w[i] * cols[a][i] * cols[b][i]).sum::<f64>()
    });
    let q: Vec<f64> = (0..p)
        .map(|a| -(0..n).map(|i| w[i] * cols[a][i] * y[i]).sum::<f64>())
        .collect();
    let (mut lo, mut hi) = (vec![f64::NEG_INFINITY; p], vec![f64::INFINITY; p]);
    for bd in bounds {
        if bd.upper {
            hi[bd.index] = hi[bd.index].min(bd.value);
        } else {
            lo[bd.index] = lo[bd.index].max(bd.value);
        }
    }
    let mut beta = box_qp(&pm, &q, &lo, &hi).map_err(LsError::Qp)?;
    let mut at_bound = vec![false; p];
    for bd in bounds {
        let tol = 1e-7 * (bd.value.abs() + unc.sigma[bd.index]).max(1e-12);
        let violated = if bd.upper {
            unc.beta[bd.index] > bd.value
        } else {
            unc.beta[bd.index] < bd.value
        };
        if violated || (beta[bd.index] - bd.value).abs() < tol {
            at_bound[bd.index] = violated;
            if violated {
                beta[bd.index] = bd.value;
            }
        }
    }
    // Re-fit the free parameters with the bound ones fixed (exact, and gives their sigmas).
    let free: Vec<usize> = (0..p).filter(|j| !at_bound[*j]).collect();
    let mut sigma = unc.sigma.clone();
    if free.len() < p {
        let y_adj: Vec<f64> = (0..n)
            .map(|i| {
                y[i] - (0..p)
                    .filter(|j| at_bound[*j])
                    .map(|j| cols[j][i] * beta[j])
                    .sum::<f64>()
            })
            .collect();
        if !free.is_empty() {
            let sub: Columns = free.iter().map(|j| cols[*j].clone()).collect();
            let s = wls(&sub, &y_adj, w)?;
            for (k, j) in free.iter().enumerate() {
                beta[*j] = s.beta[k];
                sigma[*j] = s.sigma[k];
            }
        }
    }
    let resid: Vec<f64> = (0..n)
        .map(|i| y[i] - (0..p).map(|j| cols[j][i] * beta[j]).sum::<f64>())
        .collect();
    let rss: f64 = resid.iter().zip(w).map(|(r, wi)| wi * r * r).sum();
    Ok(Solution {
        beta,
        sigma,
        resid,
        weights: w.to_vec(),
        rss,
        at_bound,
    })
}

/// min 1/2 t^T P t + q^T t subject to lo <= t <= hi, by clarabel, in column-scaled variables
/// z = d t (d_j = sqrt(P_jj)) so that the solver sees a unit-diagonal P. Infinite bounds are
/// open. Shared by the sweep fits ([`constrained`]) and flight-log identification.
pub fn box_qp(
    pm: &nalgebra::DMatrix<f64>,
    q: &[f64],
    lo: &[f64],
    hi: &[f64],
) -> Result<Vec<f64>, String> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
    };
    let p = q.len();
    let d: Vec<f64> = (0..p)
        .map(|j| {
            let v = pm[(j, j)].sqrt();
            if v > 0.0 && v.is_finite() {
                v
            } else {
                1.0
            }
        })
        .collect();
    // Upper triangle of the scaled P, column by column.
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for b in 0..p {
        for a in 0..=b {
            rowval.push(a);
            nzval.push(pm[(a, b)] / (d[a] * d[b]));
        }
        colptr.push(rowval.len());
    }
    let pcsc = CscMatrix::new(p, p, colptr, rowval, nzval);
    let qs: Vec<f64> = (0..p).map(|j| q[j] / d[j]).collect();
    // A z + s = b, s >= 0: z_j <= d_j hi_j as row +e_j, z_j >= d_j lo_j as row -e_j.
    let mut acols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); p];
    let mut bvec = Vec::new();
    for j in 0..p {
        if hi[j].is_finite() {
            acols[j].push((bvec.len(), 1.0));
            bvec.push(d[j] * hi[j]);
        }
        if lo[j].is_finite() {
            acols[j].push((bvec.len(), -1.0));
            bvec.push(-d[j] * lo[j]);
        }
    }
    let m = bvec.len();
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for c in &acols {
        for &(r, v) in c {
            rowval.push(r);
            nzval.push(v);
        }
        colptr.push(rowval.len());
    }
    let acsc = CscMatrix::new(m, p, colptr, rowval, nzval);
    let settings = DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    };
    let cones = [NonnegativeConeT(m)];
    let mut solver = DefaultSolver::new(&pcsc, &qs, &acsc, &bvec, &cones, settings)
        .map_err(|e| format!("clarabel: {e:?}"))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        s => return Err(format!("clarabel status {s:?}")),
    }
    Ok((0..p).map(|j| solver.solution.x[j] / d[j]).collect())
}

/// 2-norm condition number of the (unweighted, unscaled) design matrix, by faer's SVD.
pub fn condition_number(cols: &Columns) -> f64 {
    let p = cols.len();
    if p == 0 {
        return 1.0;
    }
    let n = cols[0].len();
    let x = Mat::from_fn(n, p, |i, j| cols[j][i]);
    match x.singular_values() {
        Ok(s) => {
            let hi = s.iter().copied().fold(0.0, f64::max);
            let lo = s.iter().copied().fold(f64::INFINITY, f64::min);
            if lo > 0.0 {
                hi / lo
            } else {
                f64::INFINITY
            }
        }
        Err(_) => f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_line_and_sigma() {
        // y = 1 + 2x exactly: beta exact, sigma zero.
        let x: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| 1.0 + 2.0 * v).collect();
        let cols = vec![vec![1.0; 10], x.clone()];
        let s = wls(&cols, &y, &[1.0; 10]).unwrap();
        assert!((s.beta[0] - 1.0).abs() < 1e-12 && (s.beta[1] - 2.0).abs() < 1e-12);
        assert!(s.sigma[1] < 1e-10);
        // Textbook check of the standard error of a slope: residuals +-1 alternating on
        // x = 0..9; sigma_slope = s / sqrt(Sxx), Sxx = 82.5.
        let y2: Vec<f64> = (0..10)
            .map(|i| 1.0 + 2.0 * i as f64 + if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let s2 = wls(&cols, &y2, &[1.0; 10]).unwrap();
        let sxx = 82.5;
        let expect = (s2.rss / 8.0 / sxx).sqrt();
        assert!(
            (s2.sigma[1] - expect).abs() < 1e-12,
            "{} {}",
            s2.sigma[1],
            expect
        );
    }

    #[test]
    fn collinear_columns_are_refused() {
        let x: Vec<f64> = (0..6).map(|i| i as f64).collect();
        let cols = vec![x.clone(), x.iter().map(|v| 2.0 * v).collect()];
        assert!(matches!(
            wls(&cols, &x, &[1.0; 6]),
            Err(LsError::Collinear(2))
        ));
    }

    #[test]
    fn huber_resists_an_outlier() {
        let x: Vec<f64> = (0..20).map(|i| i as f64 / 19.0).collect();
        let mut y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(i, v)| 0.5 + 3.0 * v + 0.01 * ((i * 7 % 5) as f64 - 2.0))
            .collect();
        y[10] += 5.0;
        let cols = vec![vec![1.0; 20], x];
        let ols = wls(&cols, &y, &[1.0; 20]).unwrap();
        let rob = huber(&cols, &y).unwrap();
        assert!((ols.beta[0] - 0.5).abs() > 0.1);
        assert!((rob.beta[0] - 0.5).abs() < 0.02, "{}", rob.beta[0]);
        assert!((rob.beta[1] - 3.0).abs() < 0.04, "{}", rob.beta[1]);
        assert!(rob.weights[10] < 0.05);
    }
}
