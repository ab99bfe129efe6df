//! Uncertainty the data bring with them: quantities estimated before the identification (the
//! wind of an air-data reconstruction) whose errors are common to every sample, so that no
//! residual shows them. Their effect on the estimates is added as a consider covariance
//! (Bierman 1977, ch. VI): the identification is repeated by equation error on the data moved
//! along each column of the Cholesky factor of their covariance, and the outer products of
//! the changes are summed. Equation error stands in for output error here: both estimate the
//! same model from the same data, so they move the same way with it.

use super::identify::{run, IdentifyConfig, IdentifyResult, Method};
use crate::ingest::FlightLog;
use crate::model::{Aircraft, Coef, Monomial};
use nalgebra::DMatrix;

/// The part of each term's sigma that the considered quantities bring: (coef, term, sigma).
pub type ConsiderSigmas = Vec<(Coef, Monomial, f64)>;

/// The final values of every term of `ac` identified by equation error from `logs`.
fn values(
    ac: &Aircraft,
    logs: &[FlightLog],
    cfg: &IdentifyConfig,
) -> Result<Vec<(Coef, Monomial, f64)>, String> {
    let r = run(ac, logs, &[], cfg, "consider")?;
    Ok(r.final_fits
        .iter()
        .flat_map(|f| f.terms.iter().map(|(m, v, _)| (f.coef, m.clone(), *v)))
        .collect())
}

/// Adds to `r`'s sigmas (final fits, equation-error fits, output-error estimates and
/// correlation, the identified aircraft) the consider covariance of `perturbed`: sets of logs
/// like `logs`, each moved by one column of the considered quantities' Cholesky factor.
/// Returns the part of each term's sigma that comes from them (also kept as `r.consider`);
/// nothing when `perturbed` is empty.
pub fn add_consider_covariance(
    r: &mut IdentifyResult,
    logs: &[FlightLog],
    perturbed: &[Vec<FlightLog>],
    cfg: &IdentifyConfig,
) -> Result<ConsiderSigmas, String> {
    if perturbed.is_empty() {
        return Ok(Vec::new());
    }
    let ee = IdentifyConfig {
        method: Method::EquationError,
        input: Some(r.input),
        stepwise: None,
        ..cfg.clone()
    };
    let ac = r.aircraft.clone();
    let base = values(&ac, logs, &ee)?;
    let moved: Vec<Vec<(Coef, Monomial, f64)>> = perturbed
        .iter()
        .map(|set| values(&ac, set, &ee))
        .collect::<Result<_, _>>()?;
    let n = base.len();
    let mut d = DMatrix::<f64>::zeros(n, n);
    for m in &moved {
        let delta: Vec<f64> = base.iter().zip(m).map(|(b, x)| x.2 - b.2).collect();
        for i in 0..n {
            for j in 0..n {
                d[(i, j)] += delta[i] * delta[j];
            }
        }
    }
    let index = |c: Coef, t: &Monomial| base.iter().position(|b| b.0 == c && &b.1 == t);
    apply(r, &d, &index);
    r.consider = base
        .iter()
        .enumerate()
        .map(|(i, b)| (b.0, b.1.clone(), d[(i, i)].sqrt()))
        .collect();
    Ok(r.consider.clone())
}

/// sqrt(sigma^2 + extra), extra >= 0.
fn grown(sigma: f64, extra: f64) -> f64 {
    (sigma * sigma + extra.max(0.0)).sqrt()
}

/// Adds the consider covariance `d` (indexed by `index`) to every covariance `r` holds.
fn apply(
    r: &mut IdentifyResult,
    d: &DMatrix<f64>,
    index: &dyn Fn(Coef, &Monomial) -> Option<usize>,
) {
    for f in &mut r.final_fits {
        for (m, _, s) in &mut f.terms {
            if let Some(i) = index(f.coef, m) {
                *s = grown(*s, d[(i, i)]);
            }
        }
    }
    for t in &mut r.aircraft.aero {
        if let (Some(i), Some(s)) = (index(t.coef, &t.term), t.sigma) {
            t.sigma = Some(grown(s, d[(i, i)]));
        }
    }
    for f in &mut r.ee {
        let Some(coef) = Coef::parse(&f.coef) else {
            continue;
        };
        let at: Vec<Option<usize>> = f.terms.iter().map(|t| index(coef, &t.monomial)).collect();
        for (a, ia) in at.iter().enumerate() {
            for (b, ib) in at.iter().enumerate() {
                if let (Some(i), Some(j), true) = (ia, ib, a < f.fit.cov.nrows()) {
                    f.fit.cov[(a, b)] += d[(*i, *j)];
                }
            }
            if let Some(i) = ia {
                f.terms[a].sigma = grown(f.terms[a].sigma, d[(*i, *i)]);
                if a < f.fit.sigma.len() {
                    f.fit.sigma[a] = f.terms[a].sigma;
                }
            }
        }
    }
    if let Some(oe) = &mut r.oe {
        let at: Vec<Option<usize>> = oe
            .estimates
            .iter()
            .map(|e| {
                let c = Coef::parse(&e.coef)?;
                index(c, &Monomial::parse(&e.term).ok()?)
            })
            .collect();
        let k = oe.estimates.len();
        let sig: Vec<f64> = oe.estimates.iter().map(|e| e.sigma).collect();
        let mut cov = DMatrix::from_fn(k, k, |a, b| oe.correlation[(a, b)] * sig[a] * sig[b]);
        for a in 0..k {
            for b in 0..k {
                if let (Some(i), Some(j)) = (at[a], at[b]) {
                    cov[(a, b)] += d[(i, j)];
                }
            }
        }
        for a in 0..k {
            oe.estimates[a].sigma = cov[(a, a)].max(0.0).sqrt();
        }
        oe.correlation = DMatrix::from_fn(k, k, |a, b| {
            let s = oe.estimates[a].sigma * oe.estimates[b].sigma;
            if s > 0.0 {
                cov[(a, b)] / s
            } else if a == b {
                1.0
            } else {
                0.0
            }
        });
    }
}
