//! Least squares with bounds on the parameters: a box-constrained QP on the normal equations,
//! its active set polished by exact re-fits.

use super::solve::{LsFit, Prior};
use super::{gram, least_squares, least_squares_scaled};
use nalgebra::DMatrix;

/// Bounds on one parameter; an open side is infinite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// Index of the parameter (column).
    pub index: usize,
    /// Lower bound (-inf: none).
    pub lo: f64,
    /// Upper bound (inf: none).
    pub hi: f64,
}

/// Where a parameter of a bounded fit ended up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoundState {
    /// Estimated by the data, inside its bounds.
    Free,
    /// Held on its lower bound.
    Lower,
    /// Held on its upper bound.
    Upper,
}

impl BoundState {
    /// "lower" or "upper" for a held parameter, None for a free one.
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
    /// Where each parameter ended up.
    pub state: Vec<BoundState>,
    /// The fit without bounds.
    pub unconstrained: LsFit,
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
