//! Which of a model's terms the data can determine, decided before any fit: a term whose
//! regressor is zero throughout the data (a control that never moves from zero), or is a
//! linear combination of the coefficient's earlier terms (a throttle held constant beside the
//! constant term), has no equation-error estimate at all, and a solve that tried would write
//! NaN or infinity. Such terms keep the value they had and are left out of every fit.

use super::data::Prepared;
use super::equation_error::{measured_ref, term_column_ref, TermPrior};
use super::regression::gram;
use crate::model::{Aircraft, Coef, Monomial};
use nalgebra::{DMatrix, DVector};

/// A regressor column whose mean square is below this is zero throughout the data (regressors
/// are angles in rad, non-dimensional rates and throttle: 1e-24 is far below any sensor's
/// resolution).
const ZERO_MEAN_SQUARE: f64 = 1e-24;

/// A column whose part outside the span of the earlier columns has a squared norm below this
/// fraction of its own is a combination of them (its correlation with them differs from 1 by
/// less than 1e-12): only exact dependencies, not the poor conditioning that honest (large)
/// sigmas describe.
const DEPENDENT_FRACTION: f64 = 1e-12;

/// A term of the model the data cannot determine.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Unidentifiable {
    /// The coefficient the term belongs to ("CL", ..., "Cn").
    pub coef: String,
    /// The term as the aircraft file writes it.
    pub term: String,
    /// Why: "its regressor is zero throughout the data" or "its regressor is a combination of
    /// TERMS".
    pub reason: String,
    /// The value the term keeps (the input model's).
    pub value: f64,
    /// The kept terms' coefficients of the column's combination (term, factor): a fit without
    /// the term gives each kept term `value * factor` too much (corrected by
    /// [`correct_for_held`]). Empty for a zero column.
    #[serde(skip)]
    pub combination: Vec<(Monomial, f64)>,
    /// The term as a parsed monomial.
    #[serde(skip)]
    pub monomial: Monomial,
}

/// The terms of `ac` that `data` cannot determine, in the file's order, each coefficient's
/// terms taken in order (so of two identical columns the later one is named). Terms with a
/// prior are determined by it and never listed.
pub fn unidentifiable(
    ac: &Aircraft,
    data: &[Prepared],
    priors: &[TermPrior],
) -> Vec<Unidentifiable> {
    use rayon::prelude::*;
    // The coefficients in parallel, their findings in coefficient order.
    let found: Vec<Vec<Unidentifiable>> = Coef::ALL
        .par_iter()
        .map(|&c| of_coef(ac, data, priors, c))
        .collect();
    found.concat()
}

/// [`unidentifiable`] for one coefficient.
fn of_coef(
    ac: &Aircraft,
    data: &[Prepared],
    priors: &[TermPrior],
    coef: Coef,
) -> Vec<Unidentifiable> {
    let terms: Vec<_> = ac.terms_of(coef).collect();
    if terms.is_empty() || data.is_empty() {
        return Vec::new();
    }
    let cols: Vec<_> = terms
        .iter()
        .map(|t| term_column_ref(data, coef, &t.term))
        .collect();
    let (g, _, _) = gram(&cols, &measured_ref(data, coef));
    let n = cols[0].len().max(1) as f64;
    let has_prior = |m: &Monomial| priors.iter().any(|p| p.coef == coef && p.term == *m);
    let mut kept: Vec<usize> = Vec::new();
    let mut out = Vec::new();
    for (j, t) in terms.iter().enumerate() {
        let reason = if !g[(j, j)].is_finite() {
            Some((
                "its regressor is not finite in the data".to_string(),
                Vec::new(),
            ))
        } else if g[(j, j)] / n < ZERO_MEAN_SQUARE {
            Some((
                "its regressor is zero throughout the data".to_string(),
                Vec::new(),
            ))
        } else {
            dependence(&g, &kept, j).map(|a| {
                let names: Vec<String> = kept.iter().map(|&k| terms[k].term.to_string()).collect();
                let comb = kept.iter().map(|&k| terms[k].term.clone()).zip(a).collect();
                (
                    format!("its regressor is a combination of {}", names.join(", ")),
                    comb,
                )
            })
        };
        match reason {
            Some((reason, combination)) if !has_prior(&t.term) => out.push(Unidentifiable {
                coef: coef.to_string(),
                term: t.term.to_string(),
                reason,
                value: t.value,
                combination,
                monomial: t.term.clone(),
            }),
            _ => kept.push(j),
        }
    }
    out
}

/// When column `j` lies in the span of the `kept` columns (Gram matrix `g`), the coefficients
/// of that combination; None when it does not, or there are no kept columns.
fn dependence(g: &DMatrix<f64>, kept: &[usize], j: usize) -> Option<Vec<f64>> {
    if kept.is_empty() {
        return None;
    }
    let gkk = DMatrix::from_fn(kept.len(), kept.len(), |a, b| g[(kept[a], kept[b])]);
    let gkj = DVector::from_fn(kept.len(), |a, _| g[(kept[a], j)]);
    let a = gkk.lu().solve(&gkj)?;
    // |x_j - X_k a|^2 = g_jj - g_kj . a (a the projection's coefficients).
    let outside = g[(j, j)] - gkj.dot(&a);
    (outside.is_finite() && outside < DEPENDENT_FRACTION * g[(j, j)])
        .then(|| a.iter().copied().collect())
}

/// `ac` without the `held` terms: what the fits see.
pub fn without_held(ac: &Aircraft, held: &[Unidentifiable]) -> Aircraft {
    let mut out = ac.clone();
    out.aero.retain(|t| {
        !held
            .iter()
            .any(|h| h.coef == t.coef.name() && h.monomial == t.term)
    });
    out
}

/// The value a kept term of `coef` must give up for the held terms: a fit without a held term
/// whose column is `sum factor_k x_k` puts `value * factor_k` of it into each kept term k.
pub fn correct_for_held(held: &[Unidentifiable], coef: Coef, term: &Monomial) -> f64 {
    held.iter()
        .filter(|h| h.coef == coef.name())
        .flat_map(|h| {
            h.combination
                .iter()
                .filter(|(m, _)| m == term)
                .map(move |(_, f)| h.value * f)
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gram_of(cols: &[Vec<f64>]) -> DMatrix<f64> {
        DMatrix::from_fn(cols.len(), cols.len(), |a, b| {
            cols[a].iter().zip(&cols[b]).map(|(x, y)| x * y).sum()
        })
    }

    #[test]
    fn a_constant_column_beside_the_constant_term_is_that_term_times_its_level() {
        let n = 500;
        let ones = vec![1.0; n];
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.05).sin()).collect();
        let thr = vec![0.283; n];
        let g = gram_of(&[ones, x, thr]);
        assert!(dependence(&g, &[0], 1).is_none());
        let a = dependence(&g, &[0, 1], 2).expect("dependent");
        assert!((a[0] - 0.283).abs() < 1e-12 && a[1].abs() < 1e-12, "{a:?}");
    }

    #[test]
    fn a_poorly_conditioned_but_independent_column_is_kept() {
        // alpha^2 over a narrow alpha range is nearly, not exactly, 1 and alpha combined.
        let n = 1000;
        let alpha: Vec<f64> = (0..n)
            .map(|i| 0.16 + 0.005 * (i as f64 * 0.01).sin())
            .collect();
        let a2: Vec<f64> = alpha.iter().map(|a| a * a).collect();
        let g = gram_of(&[vec![1.0; n], alpha, a2]);
        assert!(dependence(&g, &[0, 1], 2).is_none());
    }
}
