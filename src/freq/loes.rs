//! Low-order equivalent systems (Klein & Morelli 7.3-7.4; Tischler & Remple ch. 11):
//! H(s) = (b_N s^N + ... + b_0) / (s^D + a_{D-1} s^{D-1} + ... + a_0) e^(-tau s), fitted in
//! the frequency domain over a band.
//!
//! * **Equation error** (K&M eq. 7.47): Y(jw) A(jw) = U(jw) B(jw) e^(-jw tau) is linear in the
//!   coefficients for a given tau; the delay minimises the profile cost (a grid of
//!   [`DELAY_STEP`], then golden section).
//! * **Output error** (K&M eq. 7.50): minimise sum |Y - H(jw) U|^2 over the coefficients and
//!   tau by Levenberg-Marquardt from the equation-error estimate.
//! * **Response fit** (CIFER's cost): minimise sum W_g [(20 log|Hm| - 20 log|H|)^2 + 0.01745
//!   (phase(Hm) - phase(H))^2] (dB, deg) over the measured frequency response with the
//!   coherence weight W_g = (1.58 (1 - exp(-g^2)))^2.
//!
//! Y and U are the finite Fourier transforms of output and input at the record's harmonics
//! k / T within the band (a constant offset of either has no component there). Standard
//! errors: s^2 (J^T J)^-1 with J the Jacobian of the method's residuals at the estimate
//! (coefficients and tau) and s^2 their mean square per degree of freedom.

use super::response::Point;
use super::transform::{dft, harmonic_grid, C64};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// The delay grid's step (s) before the golden-section refinement.
pub const DELAY_STEP: f64 = 0.002;
/// The longest delay searched (s).
pub const MAX_DELAY: f64 = 0.5;
/// Levenberg-Marquardt iterations at most.
const MAX_ITERATIONS: usize = 100;

/// Which cost the fit minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Equation error on the Fourier transforms.
    EquationError,
    /// Output error on the Fourier transforms.
    OutputError,
    /// Coherence-weighted fit to the frequency response (CIFER's cost).
    Response,
}

/// The structure to fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spec {
    /// Numerator order N (N + 1 coefficients).
    pub num: usize,
    /// Denominator order D (monic: D coefficients besides the leading 1).
    pub den: usize,
    /// Whether to fit a pure time delay.
    pub delay: bool,
    /// The cost.
    pub method: Method,
}

/// One mode of the fitted denominator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Mode {
    /// Natural frequency |lambda| (rad/s).
    pub wn: f64,
    /// Damping ratio -Re(lambda) / |lambda| (1 or -1 for a real root).
    pub zeta: f64,
    /// The root's real part (1/s).
    pub re: f64,
    /// The root's imaginary part (rad/s; the positive one of a pair).
    pub im: f64,
}

/// Standard errors of the estimate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sigma {
    /// Of the numerator's coefficients, highest power first.
    pub num: Vec<f64>,
    /// Of the denominator's, highest power first (0 for the leading 1).
    pub den: Vec<f64>,
    /// Of the delay (s; 0 without one).
    pub tau: f64,
}

/// How well the estimate fits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Fit {
    /// The method's cost at the estimate.
    pub cost: f64,
    /// sqrt(sum |Y - H U|^2 / sum |Y|^2) over the band's harmonics, whatever the method.
    pub residual: f64,
    /// Frequencies the fit used.
    pub points: usize,
}

/// A fitted low-order equivalent system.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Loes {
    /// Numerator coefficients, highest power first (N + 1 values).
    pub num: Vec<f64>,
    /// Denominator coefficients, highest power first, the leading 1 included (D + 1 values).
    pub den: Vec<f64>,
    /// The delay (s; 0 without one).
    pub tau: f64,
    /// Standard errors.
    pub sigma: Sigma,
    /// Fit figures.
    pub fit: Fit,
    /// The denominator's modes (pairs once).
    pub modes: Vec<Mode>,
}

/// Why a fit cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoesError {
    /// Too few frequencies in the band for the parameters.
    #[error("{points} frequencies in the band for {params} parameters: widen the band or use a longer record")]
    TooFewPoints {
        /// Frequencies available.
        points: usize,
        /// Parameters to fit.
        params: usize,
    },
    /// The fit did not give finite values.
    #[error("the fit did not converge to finite values")]
    NotFinite,
}

/// The data the costs are evaluated on.
struct Data<'a> {
    w: Vec<f64>,
    u: Vec<C64>,
    y: Vec<C64>,
    response: &'a [Point],
    spec: Spec,
}

/// Polynomial value sum c_i s^i at s, coefficients highest power first.
fn poly(c: &[f64], s: C64) -> C64 {
    c.iter().fold(C64::new(0.0, 0.0), |acc, &v| acc * s + v)
}

impl Data<'_> {
    /// Parameter vector: the N + 1 numerator coefficients, the D denominator ones below the
    /// leading 1, then tau when fitted.
    fn split(&self, th: &[f64]) -> (Vec<f64>, Vec<f64>, f64) {
        let nb = self.spec.num + 1;
        let b = th[..nb].to_vec();
        let mut a = vec![1.0];
        a.extend_from_slice(&th[nb..nb + self.spec.den]);
        let tau = if self.spec.delay {
            th[nb + self.spec.den]
        } else {
            0.0
        };
        (b, a, tau)
    }

    fn h(&self, th: &[f64], w: f64) -> C64 {
        let (b, a, tau) = self.split(th);
        let s = C64::new(0.0, w);
        poly(&b, s) / poly(&a, s) * (-s * tau).exp()
    }

    /// The method's residuals (real and imaginary parts, or dB and weighted phase).
    fn residuals(&self, th: &[f64]) -> Vec<f64> {
        match self.spec.method {
            Method::EquationError => self.ee_residuals(th),
            Method::OutputError => (0..self.w.len())
                .flat_map(|k| {
                    let e = self.y[k] - self.h(th, self.w[k]) * self.u[k];
                    [e.re, e.im]
                })
                .collect(),
            Method::Response => self.response_residuals(th),
        }
    }

    fn ee_residuals(&self, th: &[f64]) -> Vec<f64> {
        let (b, a, tau) = self.split(th);
        (0..self.w.len())
            .flat_map(|k| {
                let s = C64::new(0.0, self.w[k]);
                let e = poly(&a, s) * self.y[k] - poly(&b, s) * self.u[k] * (-s * tau).exp();
                [e.re, e.im]
            })
            .collect()
    }

    fn response_residuals(&self, th: &[f64]) -> Vec<f64> {
        self.response
            .iter()
            .flat_map(|p| {
                let h = self.h(th, std::f64::consts::TAU * p.f_hz);
                let wg = 1.58 * (1.0 - (-p.coherence).exp());
                let dm = p.magnitude_db - 20.0 * h.norm().log10();
                let dp = (p.h / h).arg().to_degrees();
                [wg * dm, wg * 0.01745f64.sqrt() * dp]
            })
            .collect()
    }

    /// Output-error residual share sqrt(sum |Y - H U|^2 / sum |Y|^2).
    fn relative_residual(&self, th: &[f64]) -> f64 {
        let (mut e, mut y) = (0.0, 0.0);
        for k in 0..self.w.len() {
            e += (self.y[k] - self.h(th, self.w[k]) * self.u[k]).norm_sqr();
            y += self.y[k].norm_sqr();
        }
        (e / y).sqrt()
    }
}

/// The equation-error coefficients for delay `tau` (linear least squares) and their cost.
fn ee_at(d: &Data, tau: f64) -> Option<(Vec<f64>, f64)> {
    let (nb, na) = (d.spec.num + 1, d.spec.den);
    let m = 2 * d.w.len();
    let mut x = DMatrix::<f64>::zeros(m, nb + na);
    let mut z = DVector::<f64>::zeros(m);
    for k in 0..d.w.len() {
        let s = C64::new(0.0, d.w[k]);
        let ud = d.u[k] * (-s * tau).exp();
        for i in 0..nb {
            let v = ud * s.powu((nb - 1 - i) as u32);
            (x[(2 * k, i)], x[(2 * k + 1, i)]) = (v.re, v.im);
        }
        for i in 0..na {
            let v = -d.y[k] * s.powu((na - 1 - i) as u32);
            (x[(2 * k, nb + i)], x[(2 * k + 1, nb + i)]) = (v.re, v.im);
        }
        let r = d.y[k] * s.powu(na as u32);
        (z[2 * k], z[2 * k + 1]) = (r.re, r.im);
    }
    let sol = x.clone().svd(true, true).solve(&z, 1e-14).ok()?;
    let cost = (&x * &sol - &z).norm_squared();
    Some((sol.as_slice().to_vec(), cost))
}

/// The equation-error estimate: the coefficients at the delay of least profile cost.
fn equation_error(d: &Data) -> Option<Vec<f64>> {
    if !d.spec.delay {
        return ee_at(d, 0.0).map(|(c, _)| c);
    }
    let cost = |tau: f64| ee_at(d, tau).map_or(f64::INFINITY, |(_, c)| c);
    let n = (MAX_DELAY / DELAY_STEP).round() as usize;
    let best = (0..=n)
        .map(|i| i as f64 * DELAY_STEP)
        .min_by(|a, b| cost(*a).total_cmp(&cost(*b)))?;
    let (mut lo, mut hi) = ((best - DELAY_STEP).max(0.0), best + DELAY_STEP);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..40 {
        let (c1, c2) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if cost(c1) < cost(c2) {
            hi = c2;
        } else {
            lo = c1;
        }
    }
    let tau = 0.5 * (lo + hi);
    let (mut c, _) = ee_at(d, tau)?;
    c.push(tau);
    Some(c)
}

/// Central-difference Jacobian of the residuals at `th`.
fn jacobian(d: &Data, th: &[f64]) -> DMatrix<f64> {
    let r0 = d.residuals(th);
    let mut j = DMatrix::<f64>::zeros(r0.len(), th.len());
    for p in 0..th.len() {
        let h = 1e-6 * (1.0 + th[p].abs());
        let (mut a, mut b) = (th.to_vec(), th.to_vec());
        a[p] += h;
        b[p] -= h;
        let (ra, rb) = (d.residuals(&a), d.residuals(&b));
        for i in 0..r0.len() {
            j[(i, p)] = (ra[i] - rb[i]) / (2.0 * h);
        }
    }
    j
}

fn cost_of(d: &Data, th: &[f64]) -> f64 {
    d.residuals(th).iter().map(|r| r * r).sum()
}

/// Levenberg-Marquardt on the method's residuals from `th`.
fn minimise(d: &Data, mut th: Vec<f64>) -> Vec<f64> {
    let mut cost = cost_of(d, &th);
    let mut lambda = 1e-3;
    for _ in 0..MAX_ITERATIONS {
        let j = jacobian(d, &th);
        let r = DVector::from_vec(d.residuals(&th));
        let jtj = j.transpose() * &j;
        let g = j.transpose() * r;
        let mut improved = false;
        while lambda < 1e12 {
            let mut m = jtj.clone();
            for i in 0..m.nrows() {
                m[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
            }
            let Some(step) = m.cholesky().map(|c| c.solve(&g)) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = th.iter().zip(step.iter()).map(|(a, s)| a - s).collect();
            let c = cost_of(d, &trial);
            if c.is_finite() && c < cost {
                let done = (cost - c) <= 1e-12 * cost;
                (th, cost, lambda, improved) = (trial, c, (lambda / 10.0).max(1e-12), true);
                if done {
                    return th;
                }
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    th
}

/// The roots of the monic polynomial `a` (highest power first) as modes, pairs once.
pub fn modes(a: &[f64]) -> Vec<Mode> {
    let d = a.len() - 1;
    if d == 0 {
        return Vec::new();
    }
    let mut comp = DMatrix::<f64>::zeros(d, d);
    for i in 0..d {
        comp[(0, i)] = -a[i + 1];
        if i + 1 < d {
            comp[(i + 1, i)] = 1.0;
        }
    }
    let mut out: Vec<Mode> = comp
        .complex_eigenvalues()
        .iter()
        .filter(|l| l.im >= 0.0)
        .map(|l| {
            let wn = l.norm();
            let zeta = if l.im == 0.0 {
                -l.re.signum()
            } else {
                -l.re / wn
            };
            Mode {
                wn,
                zeta,
                re: l.re,
                im: l.im,
            }
        })
        .collect();
    out.sort_by(|x, y| x.wn.total_cmp(&y.wn));
    out
}

/// Fits `spec` to input `u` and output `y` (sampled every `dt` s) over the band `band` (Hz).
/// `response` is the measured frequency response over the band, used by the response fit.
pub fn fit(
    u: &[f64],
    y: &[f64],
    dt: f64,
    band: (f64, f64),
    response: &[Point],
    spec: Spec,
) -> Result<Loes, LoesError> {
    let n = u.len().min(y.len());
    let freqs = harmonic_grid(n as f64 * dt, band.0, band.1);
    let d = Data {
        w: freqs.iter().map(|f| std::f64::consts::TAU * f).collect(),
        u: dft(&u[..n], dt, &freqs),
        y: dft(&y[..n], dt, &freqs),
        response,
        spec,
    };
    let params = spec.num + 1 + spec.den + usize::from(spec.delay);
    let points = if spec.method == Method::Response {
        response.len()
    } else {
        freqs.len()
    };
    if 2 * points <= params {
        return Err(LoesError::TooFewPoints { points, params });
    }
    let start = equation_error(&d).ok_or(LoesError::NotFinite)?;
    let th = match spec.method {
        Method::EquationError => start,
        _ => minimise(&d, start),
    };
    finish(&d, th)
}

/// The estimate `th` with its standard errors, fit figures and modes.
fn finish(d: &Data, th: Vec<f64>) -> Result<Loes, LoesError> {
    if th.iter().any(|v| !v.is_finite()) {
        return Err(LoesError::NotFinite);
    }
    let r = d.residuals(&th);
    let cost: f64 = r.iter().map(|v| v * v).sum();
    let dof = (r.len() as f64 - th.len() as f64).max(1.0);
    let j = jacobian(d, &th);
    let cov = (j.transpose() * &j)
        .try_inverse()
        .unwrap_or_else(|| DMatrix::from_element(th.len(), th.len(), f64::NAN))
        * (cost / dof);
    let sig: Vec<f64> = (0..th.len()).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
    let (b, a, tau) = d.split(&th);
    let nb = d.spec.num + 1;
    let mut den_sigma = vec![0.0];
    den_sigma.extend_from_slice(&sig[nb..nb + d.spec.den]);
    let out = Loes {
        modes: modes(&a),
        num: b,
        den: a,
        tau,
        sigma: Sigma {
            num: sig[..nb].to_vec(),
            den: den_sigma,
            tau: if d.spec.delay {
                sig[nb + d.spec.den]
            } else {
                0.0
            },
        },
        fit: Fit {
            cost,
            residual: d.relative_residual(&th),
            points: if d.spec.method == Method::Response {
                d.response.len()
            } else {
                d.w.len()
            },
        },
    };
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modes_of_a_second_order_denominator() {
        // s^2 + 2 zeta wn s + wn^2 with wn 3, zeta 0.4; and a real root at -2.
        let m = modes(&[1.0, 2.4, 9.0]);
        assert_eq!(m.len(), 1);
        assert!((m[0].wn - 3.0).abs() < 1e-12 && (m[0].zeta - 0.4).abs() < 1e-12);
        let m = modes(&[1.0, 2.0]);
        assert!((m[0].wn - 2.0).abs() < 1e-12 && m[0].zeta == 1.0 && m[0].im == 0.0);
    }
}
