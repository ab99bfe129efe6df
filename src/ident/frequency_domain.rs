//! Frequency-domain equation error (Klein & Morelli 7.3, eq. 7.31): the measured coefficient
//! and each term's regressor column transformed at the harmonics k / T of every log within the
//! band ([`crate::freq::transform::dft`]), and the complex regression
//! Y(f) = sum_j theta_j X_j(f) solved as the real least-squares problem of its real and
//! imaginary parts, with the priors as in the time domain. Drift below the band and noise
//! above it are left out of the fit.
//!
//! A constant term has no component at the harmonics (the transform of a constant vanishes
//! there), so it is estimated afterwards in the time domain: the mean of the measured
//! coefficient less the other terms, with the variance of that mean (the time-domain residual
//! variance over the samples) plus what the other terms' covariance gives it.

use super::data::Prepared;
use super::equation_error::{coef_fit, measured, priors_of, term_column, CoefFit, TermPrior};
use super::regression::{least_squares, LsFit};
use crate::freq::transform::{dft, harmonic_grid};
use crate::model::{Aircraft, Coef, Monomial};
use nalgebra::DMatrix;

/// The band (Hz) when none is given: the rigid-body modes of a MAV.
pub const DEFAULT_BAND: (f64, f64) = (0.1, 2.0);

/// The real and imaginary parts of `x`'s transforms (each log's own harmonics in `band`),
/// stacked over the logs.
fn transformed(data: &[Prepared], x: &[f64], band: (f64, f64)) -> Vec<f64> {
    let mut out = Vec::new();
    let mut start = 0;
    for d in data {
        let n = d.t.len();
        let freqs = harmonic_grid(n as f64 * d.dt, band.0, band.1);
        for c in dft(&x[start..start + n], d.dt, &freqs) {
            out.push(c.re);
            out.push(c.im);
        }
        start += n;
    }
    out
}

/// The frequency-domain equation-error fit of every coefficient's terms of `ac` over `band`.
pub fn fit_all(
    ac: &Aircraft,
    data: &[Prepared],
    priors: &[TermPrior],
    band: (f64, f64),
) -> Result<Vec<CoefFit>, String> {
    let mut out = Vec::new();
    for &c in &Coef::ALL {
        let terms: Vec<Monomial> = ac.terms_of(c).map(|t| t.term.clone()).collect();
        if !terms.is_empty() {
            out.push(fit_coefficient(data, c, &terms, priors, band)?);
        }
    }
    Ok(out)
}

/// One coefficient: the non-constant terms in the frequency domain, then the constant.
fn fit_coefficient(
    data: &[Prepared],
    coef: Coef,
    terms: &[Monomial],
    priors: &[TermPrior],
    band: (f64, f64),
) -> Result<CoefFit, String> {
    let one = Monomial::parse("1").expect("the constant term");
    let varying: Vec<Monomial> = terms.iter().filter(|t| **t != one).cloned().collect();
    let time_cols: Vec<Vec<f64>> = varying.iter().map(|t| term_column(data, coef, t)).collect();
    let y_time = measured(data, coef);
    let cols: Vec<Vec<f64>> = time_cols
        .iter()
        .map(|x| transformed(data, x, band))
        .collect();
    let y = transformed(data, &y_time, band);
    if y.len() / 2 <= varying.len() {
        return Err(format!(
            "{coef}: {} harmonics in the band {}-{} Hz for {} terms: widen the band (--band) or use longer logs",
            y.len() / 2,
            band.0,
            band.1,
            varying.len()
        ));
    }
    let fit = least_squares(&cols, &y, &priors_of(coef, &varying, priors));
    let fit = with_constant(fit, terms, &varying, &time_cols, &y_time, &one);
    Ok(coef_fit(coef, terms, fit, None, Vec::new()))
}

/// The frequency-domain fit of the `varying` terms extended to all `terms` (the constant's
/// value and variance from the time domain), in the order of `terms`.
fn with_constant(
    f: LsFit,
    terms: &[Monomial],
    varying: &[Monomial],
    time_cols: &[Vec<f64>],
    y: &[f64],
    one: &Monomial,
) -> LsFit {
    if !terms.contains(one) {
        return f;
    }
    let n = y.len() as f64;
    let means: Vec<f64> = time_cols
        .iter()
        .map(|c| c.iter().sum::<f64>() / n)
        .collect();
    let residual: Vec<f64> = (0..y.len())
        .map(|i| {
            y[i] - (0..varying.len())
                .map(|j| f.theta[j] * time_cols[j][i])
                .sum::<f64>()
        })
        .collect();
    let c = residual.iter().sum::<f64>() / n;
    let var_t = residual.iter().map(|r| (r - c) * (r - c)).sum::<f64>() / (n - 1.0).max(1.0);
    // c = mean(y) - sum_j theta_j mean(x_j): Cov(c, theta) = -Cov m, Var(c) = var/n + m' Cov m.
    let p = varying.len();
    let cm: Vec<f64> = (0..p)
        .map(|a| (0..p).map(|b| f.cov[(a, b)] * means[b]).sum())
        .collect();
    let var_c = var_t / n + (0..p).map(|a| means[a] * cm[a]).sum::<f64>();
    // Index of each of `terms` in the varying fit (None for the constant).
    let at: Vec<Option<usize>> = terms
        .iter()
        .map(|t| varying.iter().position(|v| v == t))
        .collect();
    let cov = DMatrix::from_fn(terms.len(), terms.len(), |a, b| match (at[a], at[b]) {
        (Some(i), Some(j)) => f.cov[(i, j)],
        (None, Some(j)) | (Some(j), None) => -cm[j],
        (None, None) => var_c,
    });
    let pick =
        |v: &[f64], cv: f64| -> Vec<f64> { at.iter().map(|i| i.map_or(cv, |i| v[i])).collect() };
    LsFit {
        theta: pick(&f.theta, c),
        sigma: pick(&f.sigma, var_c.max(0.0).sqrt()),
        sigma_white: pick(&f.sigma_white, var_c.max(0.0).sqrt()),
        cov,
        rss: f.rss,
        s2: f.s2,
        r2: f.r2,
        n: f.n,
        condition: f.condition,
        block: f.block,
        prior_scale: f.prior_scale,
    }
}
