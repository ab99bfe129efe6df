//! Frequency-domain equation error (Klein & Morelli 7.3, eq. 7.31): the measured coefficient
//! and each term's regressor column transformed at the harmonics k / T of every log within the
//! band ([`crate::freq::transform::dft`]), and the complex regression
//! Y(f) = sum_j theta_j X_j(f) solved as the real least-squares problem of its real and
//! imaginary parts, with the priors as in the time domain. Drift below the band and noise
//! above it are left out of the fit.
//!
//! The regressors are made of measured states, and the noise the band keeps of them biases
//! the fit (errors in variables: on a log with 0.004 rad of vane noise the lateral
//! derivatives come out 2-6% small in magnitude). The fit is bias-compensated least squares
//! (Soderstrom, "Errors-in-variables methods in system identification", Automatica 43, 2007,
//! sec. 5): theta = (X^T X + W - N)^-1 (X^T y + W theta_prior), N the expected noise part of
//! X^T X (`noise_gram`) from each smoothed channel's white-noise level. The measured
//! coefficient's own noise is left out of the correction: it comes from the derivative of a
//! state (whose transform is the state's times j w: no real cross term with the state's) or
//! from channels no regressor uses (the accelerometers).
//!
//! A constant term has no component at the harmonics (the transform of a constant vanishes
//! there), so it is estimated afterwards in the time domain: the mean of the measured
//! coefficient less the other terms, with the variance of that mean (the time-domain residual
//! variance over the samples) plus what the other terms' covariance gives it.

use super::data::Prepared;
use super::equation_error::{coef_fit, measured, priors_of, term_column, CoefFit, TermPrior};
use super::regression::{gram, least_squares, residuals, LsFit, Prior};
use crate::freq::transform::{dft, harmonic_grid};
use crate::model::{Aircraft, Coef, Monomial};
use crate::model::{Geometry, Regressor};
use nalgebra::{DMatrix, DVector};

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
            out.push(fit_coefficient(
                &ac.geometry,
                data,
                c,
                &terms,
                priors,
                band,
            )?);
        }
    }
    Ok(out)
}

/// One coefficient: the non-constant terms in the frequency domain, then the constant.
fn fit_coefficient(
    geometry: &Geometry,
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
    let prior = priors_of(coef, &varying, priors);
    let fit = least_squares(&cols, &y, &prior);
    let fit = match noise_gram(geometry, data, coef, &varying, band) {
        Some(noise) => compensated(fit, &cols, &y, &prior, &noise),
        None => fit,
    };
    let fit = with_constant(fit, terms, &varying, &time_cols, &y_time, &one);
    Ok(coef_fit(coef, terms, fit, None, Vec::new()))
}

/// The smoothed channel whose noise a regressor carries, and the regressor's noise per unit of
/// the channel's at a sample of airspeed `v` (m/s): 1 for the angles, the reference length
/// over 2V for the rates. None for the surfaces (logged without noise).
fn noise_source(geometry: &Geometry, r: Regressor, v: f64) -> Option<(&'static str, f64)> {
    match r {
        Regressor::Alpha => Some(("alpha", 1.0)),
        Regressor::Beta => Some(("beta", 1.0)),
        Regressor::PHat => Some(("p", geometry.b / (2.0 * v))),
        Regressor::QHat => Some(("q", geometry.c / (2.0 * v))),
        Regressor::RHat => Some(("r", geometry.b / (2.0 * v))),
        Regressor::AlphaDotHat => Some(("alpha", geometry.c / (2.0 * v))),
        _ => None,
    }
}

/// d term / d regressor `r` at sample `k` (0 when the term does not contain `r`).
fn term_gradient(d: &Prepared, moment: bool, term: &Monomial, r: Regressor, k: usize) -> f64 {
    let Some(&(_, power)) = term.factors().iter().find(|(x, _)| *x == r) else {
        return 0.0;
    };
    term.factors().iter().fold(power as f64, |g, &(x, q)| {
        let v = d.column(x, moment)[k];
        g * crate::model::term::ipow(v, if x == r { q - 1 } else { q })
    })
}

/// The expected noise part N of the real normal matrix X^T X of the transformed `terms`
/// (their real and imaginary parts stacked over the harmonics in `band`): white noise of
/// variance s^2 contributes dt^2 n s^2 to E|X(f)|^2 at every harmonic, through each term's
/// gradient, counted at the harmonics below the channel's smoothing cutoff (the smoother
/// removes it above); alpha_dot_hat's noise, the derivative of alpha's, has (2 pi f)^2 that
/// weight and no real cross term with alpha's. None when a channel's noise level is unknown
/// (smoothers other than the Fourier one estimate none).
fn noise_gram(
    geometry: &Geometry,
    data: &[Prepared],
    coef: Coef,
    terms: &[Monomial],
    band: (f64, f64),
) -> Option<DMatrix<f64>> {
    let moment = matches!(coef, Coef::Cl | Coef::Cm | Coef::Cn);
    let p = terms.len();
    let mut noise = DMatrix::zeros(p, p);
    for d in data {
        let n = d.t.len();
        for r in Regressor::ALL {
            if !terms
                .iter()
                .any(|t| t.factors().iter().any(|(x, _)| *x == r))
            {
                continue;
            }
            let Some((channel, _)) = noise_source(geometry, r, 1.0) else {
                continue;
            };
            let info = d.channels.iter().find(|c| c.channel == channel)?;
            if !(info.noise_sigma.is_finite() && info.cutoff_hz.is_finite()) {
                return None;
            }
            let top = band.1.min(info.cutoff_hz);
            let freqs = harmonic_grid(n as f64 * d.dt, band.0, top);
            let weight: f64 = match r {
                Regressor::AlphaDotHat => freqs
                    .iter()
                    .map(|f| (std::f64::consts::TAU * f).powi(2))
                    .sum(),
                _ => freqs.len() as f64,
            };
            let w = weight * (d.dt * info.noise_sigma).powi(2);
            let mut g = vec![0.0; p];
            for k in 0..n {
                let scale = noise_source(geometry, r, d.v[k]).map_or(0.0, |(_, s)| s);
                for (gj, t) in g.iter_mut().zip(terms) {
                    *gj = scale * term_gradient(d, moment, t, r, k);
                }
                for a in 0..p {
                    for b in 0..p {
                        noise[(a, b)] += w * g[a] * g[b];
                    }
                }
            }
        }
    }
    Some(noise)
}

/// The least-squares fit `f` of `cols` to `y` with `priors` bias-compensated for the noise
/// part `noise` of X^T X: theta_c = (A - N)^-1 A theta with A = X^T X + W the normal matrix
/// the fit solved (W the priors' weights), its covariance T cov T^T with T = (A - N)^-1 A,
/// the white-residual one s^2 (A - N)^-1 A (A - N)^-1, and the residual statistics at theta_c. `f` unchanged when A - N is not positive definite
/// (a noise level the data contradict).
fn compensated(
    f: LsFit,
    cols: &[Vec<f64>],
    y: &[f64],
    priors: &[Prior],
    noise: &DMatrix<f64>,
) -> LsFit {
    let (mut a, _, yty) = gram(cols, y);
    for pr in priors {
        a[(pr.index, pr.index)] += f.prior_scale / (pr.sigma * pr.sigma);
    }
    let Some(chol) = (&a - noise).cholesky() else {
        return f;
    };
    let t = chol.solve(&a);
    let theta_c = &t * DVector::from_column_slice(&f.theta);
    let theta: Vec<f64> = theta_c.iter().copied().collect();
    let rss = residuals(cols, y, &theta)
        .iter()
        .map(|r| r * r)
        .sum::<f64>();
    let dof = (f.n.saturating_sub(theta.len())).max(1) as f64;
    let tss = if f.r2 < 1.0 {
        f.rss / (1.0 - f.r2)
    } else {
        yty
    };
    let cov = &t * &f.cov * t.transpose();
    // The white-residual covariance s^2 (A - N)^-1 A (A - N)^-1 (T A^-1 = (A - N)^-1).
    let inv = chol.inverse();
    let cov_white = (&inv * &a * &inv) * (rss / dof);
    LsFit {
        sigma: (0..theta.len())
            .map(|j| cov[(j, j)].max(0.0).sqrt())
            .collect(),
        sigma_white: (0..theta.len())
            .map(|j| cov_white[(j, j)].max(0.0).sqrt())
            .collect(),
        theta,
        cov,
        rss,
        s2: rss / dof,
        r2: 1.0 - rss / tss,
        ..f
    }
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
