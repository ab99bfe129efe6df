//! Equation-error identification: each measured coefficient regressed on the aircraft file's
//! terms for that coefficient (Klein & Morelli ch. 5), several logs stacked.

use super::data::Prepared;
use super::regression::{least_squares, LsFit, Prior};
use crate::model::{Aircraft, Coef, Monomial};

/// One identified term.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TermEstimate {
    pub term: String,
    pub value: f64,
    pub sigma: f64,
    /// Standard error if the residuals were white (the textbook formula), for comparison.
    pub sigma_white: f64,
    pub t: f64,
    #[serde(skip)]
    pub monomial: Monomial,
}

/// The fit of one coefficient.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CoefFit {
    pub coef: String,
    pub terms: Vec<TermEstimate>,
    pub r2: f64,
    pub rms: f64,
    pub n: usize,
    pub condition: f64,
    #[serde(skip)]
    pub fit: LsFit,
}

/// Prior knowledge of a term (from a wind tunnel, Tornado, or an earlier model).
#[derive(Debug, Clone, PartialEq)]
pub struct TermPrior {
    pub coef: Coef,
    pub term: Monomial,
    pub value: f64,
    pub sigma: f64,
}

/// Regressor column of one term of `coef` over all logs.
pub fn term_column(data: &[Prepared], coef: Coef, term: &Monomial) -> Vec<f64> {
    let mut out = Vec::with_capacity(data.iter().map(|d| d.t.len()).sum());
    let moment = matches!(coef, Coef::Cl | Coef::Cm | Coef::Cn);
    for d in data {
        let n = d.t.len();
        let mut col = vec![1.0; n];
        let regs = if moment {
            &d.moment_regressors
        } else {
            &d.regressors
        };
        for &(r, p) in term.factors() {
            let x = &regs[r.index()];
            for (c, v) in col.iter_mut().zip(x) {
                *c *= crate::model::term::ipow(*v, p);
            }
        }
        out.extend(col);
    }
    out
}

/// The measured coefficient over all logs.
pub fn measured(data: &[Prepared], coef: Coef) -> Vec<f64> {
    data.iter()
        .flat_map(|d| d.coefficients[coef.index()].iter().copied())
        .collect()
}

/// Fits `terms` of `coef`.
pub fn fit_terms(
    data: &[Prepared],
    coef: Coef,
    terms: &[Monomial],
    priors: &[TermPrior],
) -> CoefFit {
    let y = measured(data, coef);
    let cols: Vec<Vec<f64>> = terms.iter().map(|t| term_column(data, coef, t)).collect();
    let pr: Vec<Prior> = priors
        .iter()
        .filter(|p| p.coef == coef)
        .filter_map(|p| {
            terms.iter().position(|t| *t == p.term).map(|index| Prior {
                index,
                value: p.value,
                sigma: p.sigma,
            })
        })
        .collect();
    let fit = least_squares(&cols, &y, &pr);
    let terms = terms
        .iter()
        .enumerate()
        .map(|(i, m)| TermEstimate {
            term: m.to_string(),
            value: fit.theta[i],
            sigma: fit.sigma[i],
            sigma_white: fit.sigma_white[i],
            t: fit.theta[i] / fit.sigma[i],
            monomial: m.clone(),
        })
        .collect();
    CoefFit {
        coef: coef.to_string(),
        terms,
        r2: fit.r2,
        rms: fit.s2.sqrt(),
        n: fit.n,
        condition: fit.condition,
        fit,
    }
}

/// Equation error for every coefficient that has terms in `ac`.
pub fn identify(ac: &Aircraft, data: &[Prepared], priors: &[TermPrior]) -> Vec<CoefFit> {
    Coef::ALL
        .iter()
        .filter_map(|&c| {
            let terms: Vec<Monomial> = ac.terms_of(c).map(|t| t.term.clone()).collect();
            (!terms.is_empty()).then(|| fit_terms(data, c, &terms, priors))
        })
        .collect()
}
