//! Equation-error identification: each measured coefficient regressed on the aircraft file's
//! terms for that coefficient (Klein & Morelli ch. 5), several logs stacked.

use super::data::{Prepared, FIRST_SURFACE};
use super::regression::joint::fit_all;
use super::regression::moments::{Factors, FitSpec};
use super::regression::{bounded_least_squares, Bound, BoundState, LsFit, Prior};
use super::stepwise::{stepwise_with_priors, Candidate, StepwiseOptions};
use crate::model::{Aircraft, Coef, Monomial, Regressor};
use std::borrow::Cow;

/// One identified term.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TermEstimate {
    /// The term as the aircraft file writes it ("alpha", "alpha*de_sym", "1").
    pub term: String,
    /// Estimated value (per unit of the term's regressors: rad, non-dimensional rates).
    pub value: f64,
    /// Standard error corrected for coloured residuals (batch means, K&M eq. 5.87).
    pub sigma: f64,
    /// Standard error if the residuals were white (the textbook formula), for comparison.
    pub sigma_white: f64,
    /// t statistic value / sigma (coloured sigma).
    pub t: f64,
    /// "lower" or "upper" when the term is held on a bound (its sigma is then the
    /// unconstrained fit's: see [`bounded_least_squares`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub at_bound: Option<&'static str>,
    /// The term as a parsed monomial (not serialised).
    #[serde(skip)]
    pub monomial: Monomial,
}

/// One step of stepwise term selection.
#[derive(Debug, Clone, serde::Serialize)]
pub struct StepRecord {
    /// "enter" or "remove".
    pub action: &'static str,
    /// The term that entered or left.
    pub term: String,
    /// Partial F of the term in the fit with it.
    pub f: f64,
    /// R^2 and predicted squared error of the model after the step.
    pub r2: f64,
    /// Predicted squared error of the model after the step (K&M eq. 5.88).
    pub pse: f64,
}

/// A bound on a term and whether the fit holds the term on it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BoundReport {
    /// The bounded term.
    pub term: String,
    /// Lower bound, if any.
    pub lo: Option<f64>,
    /// Upper bound, if any.
    pub hi: Option<f64>,
    /// "lower", "upper", or None (the fit is inside the bounds).
    pub active: Option<&'static str>,
    /// The unconstrained estimate.
    pub unconstrained: f64,
}

/// The fit of one coefficient.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CoefFit {
    /// Coefficient name ("CL", ..., "Cn").
    pub coef: String,
    /// The estimated terms, in the order of the fit's columns.
    pub terms: Vec<TermEstimate>,
    /// R^2 of the fit of the measured coefficient.
    pub r2: f64,
    /// Residual standard deviation sqrt(RSS / (n - p)) (non-dimensional).
    pub rms: f64,
    /// Number of samples fitted (all logs).
    pub n: usize,
    /// Condition number of the regressor matrix with unit-norm columns.
    pub condition: f64,
    /// Stepwise selection steps (empty when the terms were given).
    pub stepwise: Vec<StepRecord>,
    /// Bounds on this coefficient's terms in the fit.
    pub bounds: Vec<BoundReport>,
    /// The least-squares fit itself (covariance, residual statistics; not serialised).
    #[serde(skip)]
    pub fit: LsFit,
}

/// Bounds on a term (either side may be open).
#[derive(Debug, Clone, PartialEq)]
pub struct TermBound {
    /// The coefficient the term belongs to.
    pub coef: Coef,
    /// The bounded term.
    pub term: Monomial,
    /// Lower bound, or open.
    pub lo: Option<f64>,
    /// Upper bound, or open.
    pub hi: Option<f64>,
}

/// Stepwise selection of terms: the options and the candidates beyond the model's own terms.
#[derive(Debug, Clone)]
pub struct StepwiseConfig {
    /// F-to-enter, F-to-remove and the sigma used for the partial F.
    pub options: StepwiseOptions,
    /// Candidate terms beyond the aircraft file's (`--candidate COEF:TERM`).
    pub candidates: Vec<(Coef, Monomial)>,
}

/// Prior knowledge of a term (from a wind tunnel, Tornado, or an earlier model).
#[derive(Debug, Clone, PartialEq)]
pub struct TermPrior {
    /// The coefficient the term belongs to.
    pub coef: Coef,
    /// The term.
    pub term: Monomial,
    /// Prior value of the term.
    pub value: f64,
    /// Its 1-sigma uncertainty; the prior enters as a pseudo-observation of weight s0^2 / sigma^2.
    pub sigma: f64,
}

/// Regressor column of one term of `coef` over all logs, stacked in order: the product of the
/// term's regressor powers (the moment coefficients Cl, Cm, Cn take the surfaces averaged for
/// the moment equations; see [`Prepared::column`]).
pub fn term_column(data: &[Prepared], coef: Coef, term: &Monomial) -> Vec<f64> {
    use rayon::prelude::*;
    let mut out = vec![1.0; data.iter().map(|d| d.t.len()).sum()];
    let moment = matches!(coef, Coef::Cl | Coef::Cm | Coef::Cn);
    let mut start = 0;
    for d in data {
        let n = d.t.len();
        out[start..start + n]
            .par_chunks_mut(1 << 14)
            .enumerate()
            .for_each(|(k, col)| term_block(d, moment, term, k << 14, col));
        start += n;
    }
    out
}

/// Multiplies `out` by the term's regressor powers over the samples `start..start +
/// out.len()` of `d` (`moment`: the surfaces averaged for the moment equations); `out` filled
/// with 1 gives that block of [`term_column`].
pub fn term_block(d: &Prepared, moment: bool, term: &Monomial, start: usize, out: &mut [f64]) {
    for &(r, p) in term.factors() {
        let x = &d.column(r, moment)[start..start + out.len()];
        for (c, v) in out.iter_mut().zip(x) {
            *c *= crate::model::term::ipow(*v, p);
        }
    }
}

/// The measured coefficient over all logs.
pub fn measured(data: &[Prepared], coef: Coef) -> Vec<f64> {
    data.iter()
        .flat_map(|d| d.coefficients[coef.index()].iter().copied())
        .collect()
}

/// [`term_column`] without a copy where the column is a regressor of a single log.
pub fn term_column_ref<'a>(data: &'a [Prepared], coef: Coef, term: &Monomial) -> Cow<'a, [f64]> {
    if let ([d], [(r, 1)]) = (data, term.factors()) {
        let moment = matches!(coef, Coef::Cl | Coef::Cm | Coef::Cn);
        return Cow::Borrowed(d.column(*r, moment));
    }
    Cow::Owned(term_column(data, coef, term))
}

/// [`measured`] without a copy for a single log.
pub fn measured_ref(data: &[Prepared], coef: Coef) -> Cow<'_, [f64]> {
    match data {
        [d] => Cow::Borrowed(&d.coefficients[coef.index()]),
        _ => Cow::Owned(measured(data, coef)),
    }
}

/// Fits `terms` of `coef`.
pub fn fit_terms(
    data: &[Prepared],
    coef: Coef,
    terms: &[Monomial],
    priors: &[TermPrior],
) -> CoefFit {
    fit_jointly(data, &[(coef, terms.to_vec())], priors)
        .pop()
        .expect("one fit")
}

/// Time histories, borrowed from one log or stacked from several.
type Columns<'a> = Vec<Cow<'a, [f64]>>;

/// The base columns of the joint passes over all logs (a single log's own time histories,
/// several logs' stacked): the regressors as the force equations see them
/// ([`Regressor::index`] order), then the moment equations' averaged surfaces; and the six
/// measured coefficients. Only the columns `specs` use are stacked (the rest are empty).
fn stacked<'a>(data: &'a [Prepared], specs: &[FitSpec]) -> (Columns<'a>, Columns<'a>) {
    let stack = |used: bool, get: &dyn Fn(&'a Prepared) -> &'a [f64]| -> Cow<'a, [f64]> {
        match data {
            _ if !used => Cow::Borrowed(&[]),
            [d] => Cow::Borrowed(get(d)),
            _ => Cow::Owned(data.iter().flat_map(|d| get(d).iter().copied()).collect()),
        }
    };
    let base_used = |b: usize| {
        specs
            .iter()
            .any(|s| s.cols.iter().flatten().any(|(i, _)| *i == b))
    };
    let bases = (0..Regressor::COUNT)
        .map(|i| stack(base_used(i), &|d| d.regressor(i)))
        .chain((0..Regressor::COUNT - FIRST_SURFACE).map(|i| {
            stack(base_used(Regressor::COUNT + i), &|d| {
                d.moment_surfaces[i].as_slice()
            })
        }))
        .collect();
    let ys = Coef::ALL
        .iter()
        .map(|c| {
            let used = specs.iter().any(|s| s.y == c.index());
            stack(used, &|d| d.coefficients[c.index()].as_slice())
        })
        .collect();
    (bases, ys)
}

/// The joint-pass column of `term` in the fit of `coef` (see [`stacked`]).
fn factors_of(coef: Coef, term: &Monomial) -> Factors {
    let moment = matches!(coef, Coef::Cl | Coef::Cm | Coef::Cn);
    term.factors()
        .iter()
        .map(|&(r, p)| {
            let i = r.index();
            let base = if moment && i >= FIRST_SURFACE {
                Regressor::COUNT + i - FIRST_SURFACE
            } else {
                i
            };
            (base, p)
        })
        .collect()
}

/// Fits each coefficient's terms with its priors, all in the same two passes over the data
/// ([`super::regression::joint::fit_all`]).
fn fit_jointly(
    data: &[Prepared],
    jobs: &[(Coef, Vec<Monomial>)],
    priors: &[TermPrior],
) -> Vec<CoefFit> {
    let specs: Vec<FitSpec> = jobs
        .iter()
        .map(|(c, terms)| FitSpec {
            y: c.index(),
            cols: terms.iter().map(|t| factors_of(*c, t)).collect(),
            priors: priors_of(*c, terms, priors),
            prior_scale: None,
        })
        .collect();
    let (bases, ys) = stacked(data, &specs);
    let bases: Vec<&[f64]> = bases.iter().map(|c| c.as_ref()).collect();
    let ys: Vec<&[f64]> = ys.iter().map(|c| c.as_ref()).collect();
    fit_all(&bases, &ys, &specs)
        .into_iter()
        .zip(jobs)
        .map(|(fit, (c, terms))| coef_fit(*c, terms, fit, None, Vec::new()))
        .collect()
}

/// The priors of `coef` on `terms`, indexed by position in `terms`.
pub(super) fn priors_of(coef: Coef, terms: &[Monomial], priors: &[TermPrior]) -> Vec<Prior> {
    priors
        .iter()
        .filter(|p| p.coef == coef)
        .filter_map(|p| {
            terms.iter().position(|t| *t == p.term).map(|index| Prior {
                index,
                value: p.value,
                sigma: p.sigma,
            })
        })
        .collect()
}

pub(super) fn coef_fit(
    coef: Coef,
    terms: &[Monomial],
    fit: LsFit,
    bounded: Option<(Vec<BoundReport>, Vec<BoundState>)>,
    stepwise: Vec<StepRecord>,
) -> CoefFit {
    let (bounds, state) = bounded.unwrap_or_default();
    let terms = terms
        .iter()
        .enumerate()
        .map(|(i, m)| TermEstimate {
            term: m.to_string(),
            value: fit.theta[i],
            sigma: fit.sigma[i],
            sigma_white: fit.sigma_white[i],
            t: fit.theta[i] / fit.sigma[i],
            at_bound: state.get(i).and_then(|s| s.name()),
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
        stepwise,
        bounds,
        fit,
    }
}

/// Fits `terms` of `coef` with priors and bounds (bounds on terms not in `terms` are ignored).
pub fn fit_terms_bounded(
    data: &[Prepared],
    coef: Coef,
    terms: &[Monomial],
    priors: &[TermPrior],
    bounds: &[TermBound],
) -> Result<CoefFit, String> {
    let mine: Vec<(usize, &TermBound)> = bounds
        .iter()
        .filter(|b| b.coef == coef)
        .filter_map(|b| terms.iter().position(|t| *t == b.term).map(|i| (i, b)))
        .collect();
    if mine.is_empty() {
        return Ok(fit_terms(data, coef, terms, priors));
    }
    let y = measured_ref(data, coef);
    let cols: Vec<Cow<[f64]>> = terms
        .iter()
        .map(|t| term_column_ref(data, coef, t))
        .collect();
    let qb: Vec<Bound> = mine
        .iter()
        .map(|(i, b)| Bound {
            index: *i,
            lo: b.lo.unwrap_or(f64::NEG_INFINITY),
            hi: b.hi.unwrap_or(f64::INFINITY),
        })
        .collect();
    let r = bounded_least_squares(&cols, &y, &priors_of(coef, terms, priors), &qb)
        .map_err(|e| format!("{coef}: bounded fit: {e}"))?;
    let reports = mine
        .iter()
        .map(|(i, b)| BoundReport {
            term: b.term.to_string(),
            lo: b.lo,
            hi: b.hi,
            active: r.state[*i].name(),
            unconstrained: r.unconstrained.theta[*i],
        })
        .collect();
    Ok(coef_fit(
        coef,
        terms,
        r.fit,
        Some((reports, r.state)),
        Vec::new(),
    ))
}

/// Chooses the terms of `coef` by stepwise regression from `terms` (the model's) and
/// `extra` (candidates), then fits the chosen ones with priors and bounds. The constant term
/// and terms with a prior are always kept (forced); the rest are candidates.
pub fn fit_stepwise(
    data: &[Prepared],
    coef: Coef,
    terms: &[Monomial],
    extra: &[Monomial],
    priors: &[TermPrior],
    bounds: &[TermBound],
    opts: &StepwiseOptions,
) -> Result<CoefFit, String> {
    let y = measured(data, coef);
    let mut all: Vec<Monomial> = terms.to_vec();
    for m in extra {
        if !all.contains(m) {
            all.push(m.clone());
        }
    }
    let has_prior = |m: &Monomial| priors.iter().any(|p| p.coef == coef && p.term == *m);
    let (forced, cands): (Vec<Monomial>, Vec<Monomial>) = all
        .into_iter()
        .partition(|m| m.is_constant() || has_prior(m));
    let forced_cols: Vec<Vec<f64>> = forced.iter().map(|t| term_column(data, coef, t)).collect();
    let candidates: Vec<Candidate> = cands
        .iter()
        .map(|t| Candidate {
            name: t.to_string(),
            column: term_column(data, coef, t),
        })
        .collect();
    let r = stepwise_with_priors(
        &forced_cols,
        &candidates,
        &y,
        &priors_of(coef, &forced, priors),
        opts,
    );
    let mut chosen = forced;
    chosen.extend(r.selected.iter().map(|&j| cands[j].clone()));
    let mut f = fit_terms_bounded(data, coef, &chosen, priors, bounds)?;
    f.stepwise = r
        .steps
        .iter()
        .map(|s| StepRecord {
            action: s.action.name(),
            term: s.name.clone(),
            f: s.f,
            r2: s.r2,
            pse: s.pse,
        })
        .collect();
    Ok(f)
}

/// Equation error for every coefficient that has terms in `ac`, all six fits in the same two
/// passes over the data.
pub fn identify(ac: &Aircraft, data: &[Prepared], priors: &[TermPrior]) -> Vec<CoefFit> {
    let jobs: Vec<(Coef, Vec<Monomial>)> = Coef::ALL
        .iter()
        .map(|&c| {
            (
                c,
                ac.terms_of(c).map(|t| t.term.clone()).collect::<Vec<_>>(),
            )
        })
        .filter(|(_, terms)| !terms.is_empty())
        .collect();
    fit_jointly(data, &jobs, priors)
}

/// Equation error with bounds and, optionally, stepwise selection of each coefficient's terms
/// (from `ac`'s terms and the configured candidates).
pub fn identify_with(
    ac: &Aircraft,
    data: &[Prepared],
    priors: &[TermPrior],
    bounds: &[TermBound],
    stepwise: Option<&StepwiseConfig>,
) -> Result<Vec<CoefFit>, String> {
    // Without stepwise selection, the fits without bounds share the joint passes.
    let bounded = |c: Coef, terms: &[Monomial]| {
        bounds
            .iter()
            .any(|b| b.coef == c && terms.contains(&b.term))
    };
    let mut joint: Vec<CoefFit> = if stepwise.is_none() {
        let jobs: Vec<(Coef, Vec<Monomial>)> = Coef::ALL
            .iter()
            .map(|&c| {
                (
                    c,
                    ac.terms_of(c).map(|t| t.term.clone()).collect::<Vec<_>>(),
                )
            })
            .filter(|(c, terms)| !terms.is_empty() && !bounded(*c, terms))
            .collect();
        fit_jointly(data, &jobs, priors)
    } else {
        Vec::new()
    };
    joint.reverse();
    let mut out = Vec::new();
    for &c in &Coef::ALL {
        let terms: Vec<Monomial> = ac.terms_of(c).map(|t| t.term.clone()).collect();
        match stepwise {
            Some(sw) => {
                let extra: Vec<Monomial> = sw
                    .candidates
                    .iter()
                    .filter(|(k, _)| *k == c)
                    .map(|(_, m)| m.clone())
                    .collect();
                if terms.is_empty() && extra.is_empty() {
                    continue;
                }
                out.push(fit_stepwise(
                    data,
                    c,
                    &terms,
                    &extra,
                    priors,
                    bounds,
                    &sw.options,
                )?);
            }
            None if terms.is_empty() => {}
            None if bounded(c, &terms) => {
                out.push(fit_terms_bounded(data, c, &terms, priors, bounds)?)
            }
            None => out.push(joint.pop().expect("a joint fit per unbounded coefficient")),
        }
    }
    Ok(out)
}
