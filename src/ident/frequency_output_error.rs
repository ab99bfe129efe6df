//! Frequency-domain output error (Klein & Morelli 7.4; SIDPAC `fdoe`): the aircraft file's
//! terms fitted to the Fourier transforms of the measured outputs, predicted by the linear
//! model of the current values at the log's mean flight condition.
//!
//! **Model.** For every log the nonlinear plant is trimmed in straight flight at the log's
//! mean airspeed and altitude and its mean flight-path angle, and linearized there
//! ([`crate::linear`]); of its 12 states the 8 that feed back into the dynamics, x = (u, v, w,
//! p, q, r, phi, theta), are kept (psi and the position do not enter the others' derivatives;
//! the altitude does only through the density, which is left out). The finite Fourier
//! transform of x_dot = A x + B u + n over a record of length T at a harmonic w_k = 2 pi k / T
//! is jw X = A X + B U + N - (x(T) - x(0)) (K&M eq. 7.40), so the predicted outputs are
//! Y(w) = (jw I - A)^-1 (B U(w) + N(w) + d), d = x(0) - x(T) one real 8-vector per log, n the
//! plant's nonlinear remainder at the measured states (`nonlinear_remainder`). The
//! constant trim offsets of states and surfaces have no component at the harmonics; d, the
//! drift of the states over the record, is estimated at every evaluation by weighted least
//! squares (the fit's nuisance parameters, projected out of the cost as in variable
//! projection), so no windowing or detrending of the transforms is needed.
//!
//! **Data.** Inputs are the surfaces as equation error rebuilt them (de_sym, de_asy, dr, thr at
//! the sample instants, [`Prepared`]), their transforms times that of the reconstruction
//! between samples (`reconstruction_factor`); outputs are the log's p, q, r, phi, theta and the body
//! velocity u = V cos alpha cos beta, v = V sin beta, w = V sin alpha cos beta, all transformed
//! at the log's harmonics within the band ([`crate::freq::transform::dft`]).
//!
//! **Cost.** J = sum_k v_k^H S^-1 v_k + 1/2 sum_i ((theta_i - prior_i) / sigma_i)^2 with the
//! residuals v_k = Z(w_k) - Y(w_k) and S = 1/M sum_k v_k v_k^H their spectral covariance
//! (K&M eq. 7.64), re-estimated after each Levenberg-Marquardt pass. The sensitivities are
//! central differences of the whole chain (trim, linearization, remainder, d) in each term's
//! value. The
//! constant terms set the trim only and have no component at the harmonics: they keep the
//! start values (the frequency-domain equation error's time-domain means).
//!
//! **Standard errors.** The Cramer-Rao bound with the estimated noise spectrum (K&M eq. 7.69):
//! the inverse of 2 Re sum_k J_k^H S^-1 J_k plus the priors' information.

use super::data::{Prepared, FIRST_SURFACE};
use super::equation_error::TermPrior;
use super::output_error::{estimates, prior_indices, start_values, with_params, OeResult};
use crate::controls::Between;
use crate::dynamics::Plant;
use crate::environment::atmosphere::Atmosphere;
use crate::freq::transform::{dft, harmonic_grid, reconstruction_factor, C64};
use crate::ingest::FlightLog;
use crate::linear::jacobian::{derivative, iy, linearize, Ctl};
use crate::linear::trim::{trim, Condition};
use crate::model::{Aircraft, Coef, Monomial};
use nalgebra::{DMatrix, DVector};

/// Number of states of the model compared with the outputs.
pub const NX: usize = 8;

/// The outputs compared (the linear model's states of the same names), in this order.
pub const OUTPUTS: [&str; NX] = ["u", "v", "w", "p", "q", "r", "phi", "theta"];

/// Indices of [`OUTPUTS`] in the 12-state linear model.
const STATE_INDEX: [usize; NX] = [iy::U, iy::V, iy::W, iy::P, iy::Q, iy::R, iy::PHI, iy::THETA];

/// Number of inputs: de_sym, de_asy, dr (rad), thr.
const NU: usize = 4;

/// Levenberg-Marquardt passes, each with the spectral covariance of the residuals at its
/// start.
const PASSES: usize = 4;

/// Most Levenberg-Marquardt iterations per pass.
const MAX_ITERATIONS: usize = 12;

/// A pass stops when the cost decreases by less than this fraction.
const TOLERANCE: f64 = 1e-7;

/// Relative central-difference step of a term's value; the step is this times the larger of
/// |value| and [`STEP_FLOOR`].
const STEP: f64 = 1e-4;

/// Smallest scale of a term's value for its difference step (dimensionless coefficient).
const STEP_FLOOR: f64 = 0.05;

/// Transforms of a vector signal, one vector per harmonic.
type Spectrum = Vec<DVector<C64>>;

/// The model of one log at a parameter vector: the 8-state (A, B) and the transforms of the
/// nonlinear remainder.
struct LinearModel {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    n: Spectrum,
}

/// How [`fdoe`] fits: the band (Hz), the surfaces' reconstruction between samples and the
/// atmosphere of the plant.
#[derive(Debug, Clone, Copy)]
pub struct FdoeSettings {
    /// Band (Hz) of the harmonics fitted.
    pub band: (f64, f64),
    /// How the logged surfaces are reconstructed between samples (as equation error did).
    pub between: Between,
    /// Atmosphere of the plant that is trimmed and linearized.
    pub atmosphere: Atmosphere,
}

/// One log in the frequency domain: its harmonics, the transforms of its inputs and outputs,
/// the flight condition its model is trimmed at and its length.
#[derive(Debug, Clone)]
struct Spectra {
    /// Harmonics k / T within the band (Hz).
    freqs: Vec<f64>,
    /// Input transforms per harmonic (de_sym, de_asy, dr, thr).
    u: Spectrum,
    /// Output transforms per harmonic, [`OUTPUTS`] order.
    z: Spectrum,
    /// The measured states ([`OUTPUTS`]) and surfaces (de_sym, de_asy, dr, thr) per sample.
    states: Vec<Vec<f64>>,
    inputs: Vec<Vec<f64>>,
    /// Sample interval (s).
    dt: f64,
    /// The mean flight condition (straight flight).
    cond: Condition,
    /// Record length T = N dt (s).
    duration: f64,
}

/// The log's mean flight condition: mean airspeed and altitude, the flight-path angle of the
/// altitude's least-squares slope, straight flight.
fn mean_condition(log: &FlightLog) -> Condition {
    let t = log.t();
    let v = log.col("V");
    let alt: Vec<f64> = match (log.table.get("h"), log.table.get("d")) {
        (Some(h), _) => h.to_vec(),
        (_, Some(d)) => d.iter().map(|d| -d).collect(),
        _ => vec![100.0; t.len()],
    };
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let (tm, hm, vm) = (mean(t), mean(&alt), mean(v));
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (ti, hi) in t.iter().zip(&alt) {
        sxy += (ti - tm) * (hi - hm);
        sxx += (ti - tm) * (ti - tm);
    }
    let climb = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    Condition {
        gamma: (climb / vm).clamp(-1.0, 1.0).asin(),
        ..Condition::level(vm, hm)
    }
}

/// The measured outputs of `log` as time histories, [`OUTPUTS`] order; alpha and beta from
/// the log, or as the data preparation reconstructed them.
fn output_histories(log: &FlightLog, data: &Prepared) -> Vec<Vec<f64>> {
    let v = log.col("V");
    let alpha = log.table.get("alpha").unwrap_or_else(|| data.regressor(0));
    let beta = log.table.get("beta").unwrap_or_else(|| data.regressor(1));
    let body = |f: &dyn Fn(f64, f64, f64) -> f64| -> Vec<f64> {
        (0..v.len()).map(|i| f(v[i], alpha[i], beta[i])).collect()
    };
    let mut out = vec![
        body(&|v, a, b| v * a.cos() * b.cos()),
        body(&|v, _, b| v * b.sin()),
        body(&|v, a, b| v * a.sin() * b.cos()),
    ];
    for c in ["p", "q", "r", "phi", "theta"] {
        out.push(log.col(c).to_vec());
    }
    out
}

/// The transforms at each harmonic of `band` of every channel of `x`, one vector per harmonic.
fn per_harmonic(x: &[Vec<f64>], dt: f64, freqs: &[f64]) -> Spectrum {
    let tr: Vec<Vec<C64>> = x.iter().map(|c| dft(c, dt, freqs)).collect();
    (0..freqs.len())
        .map(|k| DVector::from_iterator(x.len(), tr.iter().map(|c| c[k])))
        .collect()
}

/// What the linear model leaves out of the plant's state derivatives at the measured states
/// and surfaces of each sample: n(t) = f(x, u) - f(x0, u0) - A (x - x0) - B (u - u0), the
/// plant `plant` linearized as `lin` about (x0, u0), [`OUTPUTS`] rows. It carries the
/// curvature of the aerodynamic polynomials (Cm(alpha) of the AVCAAF changes its slope by
/// -26 per rad at trim, so a 2 deg excursion moves the local slope by 0.9), the inertial
/// coupling (p r in the pitch equation, p q and q r in roll and yaw) and the Euler kinematics
/// at large bank; it enters the model as a forcing known from the measurements.
fn nonlinear_remainder(
    plant: &Plant,
    lin: &crate::linear::jacobian::Linear,
    states: &[Vec<f64>],
    inputs: &[Vec<f64>],
) -> Vec<Vec<f64>> {
    let f0 = derivative(plant, &lin.y0, &lin.u0);
    let mut out: Vec<Vec<f64>> = (0..NX)
        .map(|_| Vec::with_capacity(states[0].len()))
        .collect();
    for i in 0..states[0].len() {
        let mut y = lin.y0;
        for (k, &s) in STATE_INDEX.iter().enumerate() {
            y[s] = states[k][i];
        }
        let u = Ctl::from_fn(|j, _| inputs[j][i]);
        let n = derivative(plant, &y, &u) - f0 - lin.a * (y - lin.y0) - lin.b * (u - lin.u0);
        for (k, &s) in STATE_INDEX.iter().enumerate() {
            out[k].push(n[s]);
        }
    }
    out
}

/// One log's spectra over `band` (Hz), the surfaces reconstructed between samples as
/// `between` says; errors when the log and its prepared data differ in length or the band
/// holds too few harmonics.
fn spectra(
    log: &FlightLog,
    data: &Prepared,
    band: (f64, f64),
    between: Between,
) -> Result<Spectra, String> {
    let n = data.t.len();
    if log.t().len() != n {
        return Err(format!(
            "{}: {} samples in the log, {} prepared",
            data.source,
            log.t().len(),
            n
        ));
    }
    let duration = n as f64 * data.dt;
    let freqs = harmonic_grid(duration, band.0, band.1);
    if freqs.len() < 2 * NX {
        return Err(format!(
            "{}: {} harmonics in the band {}-{} Hz, at least {} needed: widen the band (--band) or use a longer log",
            data.source,
            freqs.len(),
            band.0,
            band.1,
            2 * NX
        ));
    }
    let inputs: Vec<Vec<f64>> = (0..NU)
        .map(|i| data.regressor(FIRST_SURFACE + i).to_vec())
        .collect();
    let u = per_harmonic(&inputs, data.dt, &freqs)
        .into_iter()
        .zip(&freqs)
        .map(|(u, &f)| u * reconstruction_factor(between, f, data.dt))
        .collect();
    let states = output_histories(log, data);
    Ok(Spectra {
        u,
        z: per_harmonic(&states, data.dt, &freqs),
        states,
        inputs,
        dt: data.dt,
        freqs,
        cond: mean_condition(log),
        duration,
    })
}

/// The 8-state model (A, B) of `ac` trimmed and linearized at the log's condition, and the
/// transforms of its nonlinear remainder over the log ([`nonlinear_remainder`]).
fn linear_model(ac: &Aircraft, atm: Atmosphere, s: &Spectra) -> Result<LinearModel, String> {
    let plant = Plant::new(ac, atm);
    let t = trim(ac, &plant, &s.cond).map_err(|e| {
        format!(
            "frequency-domain output error: trim at {:.2} m/s, {:.0} m: {e}",
            s.cond.speed, s.cond.altitude
        )
    })?;
    let lin = linearize(&plant, &t);
    let a = DMatrix::from_fn(NX, NX, |i, j| lin.a[(STATE_INDEX[i], STATE_INDEX[j])]);
    let b = DMatrix::from_fn(NX, NU, |i, j| lin.b[(STATE_INDEX[i], j)]);
    let n = nonlinear_remainder(&plant, &lin, &s.states, &s.inputs);
    Ok(LinearModel {
        a,
        b,
        n: per_harmonic(&n, s.dt, &s.freqs),
    })
}

/// Residuals of one log, whitened W v_k and raw v_k = Z_k - M_k^-1 (B U_k + N_k + d) with
/// M_k = jw_k I - A and d the weighted least-squares drift.
fn log_residuals(
    model: &LinearModel,
    s: &Spectra,
    w: &DMatrix<C64>,
) -> Result<(Spectrum, Spectrum), String> {
    let (a, n) = (&model.a, &model.n);
    let bc = model.b.map(|v| C64::new(v, 0.0));
    let mut fixed = Vec::with_capacity(s.freqs.len());
    let mut inverses = Vec::with_capacity(s.freqs.len());
    for (k, &f) in s.freqs.iter().enumerate() {
        let mut m = a.map(|v| C64::new(-v, 0.0));
        for i in 0..NX {
            m[(i, i)] += C64::new(0.0, std::f64::consts::TAU * f);
        }
        let inv = m
            .try_inverse()
            .ok_or("frequency-domain output error: jw I - A is singular at a harmonic")?;
        fixed.push(&s.z[k] - &inv * (&bc * &s.u[k] + &n[k]));
        inverses.push(inv);
    }
    let d = drift_estimate(w, &fixed, &inverses).map(|v| C64::new(v, 0.0));
    let raw: Spectrum = fixed
        .iter()
        .zip(&inverses)
        .map(|(r, inv)| r - inv * &d)
        .collect();
    let white = raw.iter().map(|r| w * r).collect();
    Ok((white, raw))
}

/// The real drift d minimising sum_k |W (r_k - M_k^-1 d)|^2: least squares on the real and
/// imaginary parts.
fn drift_estimate(
    w: &DMatrix<C64>,
    fixed: &[DVector<C64>],
    inverses: &[DMatrix<C64>],
) -> DVector<f64> {
    let rows = 2 * NX * fixed.len();
    let mut h = DMatrix::<f64>::zeros(rows, NX);
    let mut y = DVector::<f64>::zeros(rows);
    for (k, (r, inv)) in fixed.iter().zip(inverses).enumerate() {
        let (wr, wm) = (w * r, w * inv);
        for i in 0..NX {
            let (re, im) = (2 * (k * NX + i), 2 * (k * NX + i) + 1);
            y[re] = wr[i].re;
            y[im] = wr[i].im;
            for j in 0..NX {
                h[(re, j)] = wm[(i, j)].re;
                h[(im, j)] = wm[(i, j)].im;
            }
        }
    }
    let ht = h.transpose();
    (&ht * &h)
        .svd(true, true)
        .solve(&(&ht * &y), 1e-12)
        .unwrap_or_else(|_| DVector::zeros(NX))
}

/// Everything fixed during the search: the logs' spectra, the terms estimated, the start
/// model, the priors and the atmosphere.
struct Problem<'a> {
    start: &'a Aircraft,
    params: Vec<(Coef, Monomial)>,
    prior: Vec<(usize, f64, f64)>,
    spectra: Vec<Spectra>,
    atmosphere: Atmosphere,
}

/// One evaluation: the real residual vector of the cost (sqrt 2 times the real and imaginary
/// parts of the whitened residuals, then the priors' rows) and the raw complex residuals.
struct Point {
    r: DVector<f64>,
    raw: Vec<Spectrum>,
}

impl Problem<'_> {
    /// The residuals at `theta` with the whitening `w` (lower triangular, W S W^H = I).
    fn evaluate(&self, theta: &[f64], w: &DMatrix<C64>) -> Result<Point, String> {
        let ac = with_params(self.start, &self.params, theta);
        let mut r = Vec::new();
        let mut raw = Vec::new();
        for s in &self.spectra {
            let model = linear_model(&ac, self.atmosphere, s)?;
            let (white, unw) = log_residuals(&model, s, w)?;
            for v in &white {
                for c in v.iter() {
                    r.push(std::f64::consts::SQRT_2 * c.re);
                    r.push(std::f64::consts::SQRT_2 * c.im);
                }
            }
            raw.push(unw);
        }
        for &(i, value, sigma) in &self.prior {
            r.push((theta[i] - value) / sigma);
        }
        Ok(Point {
            r: DVector::from_vec(r),
            raw,
        })
    }

    /// The Jacobian of the residuals in the parameters by central differences.
    fn jacobian(
        &self,
        theta: &[f64],
        w: &DMatrix<C64>,
        rows: usize,
    ) -> Result<DMatrix<f64>, String> {
        let mut j = DMatrix::<f64>::zeros(rows, theta.len());
        for p in 0..theta.len() {
            let h = STEP * theta[p].abs().max(STEP_FLOOR);
            let mut up = theta.to_vec();
            let mut down = theta.to_vec();
            up[p] += h;
            down[p] -= h;
            let d = (self.evaluate(&up, w)?.r - self.evaluate(&down, w)?.r) / (2.0 * h);
            j.set_column(p, &d);
        }
        Ok(j)
    }
}

/// The whitening W = L^-1 of the residuals' spectral covariance S = L L^H = 1/M sum v v^H
/// over every log's harmonics (a tiny floor on the diagonal keeps it regular).
fn whitening(raw: &[Spectrum]) -> Result<DMatrix<C64>, String> {
    let mut s = DMatrix::<C64>::zeros(NX, NX);
    let mut m = 0.0;
    for v in raw.iter().flatten() {
        s += v * v.adjoint();
        m += 1.0;
    }
    s /= C64::new(m, 0.0);
    let floor = 1e-12 * (0..NX).map(|i| s[(i, i)].re).fold(0.0, f64::max);
    for i in 0..NX {
        s[(i, i)] += C64::new(floor.max(1e-300), 0.0);
    }
    let l = s
        .cholesky()
        .ok_or("frequency-domain output error: the residual spectral covariance is not positive definite")?
        .l();
    l.solve_lower_triangular(&DMatrix::identity(NX, NX))
        .ok_or_else(|| "frequency-domain output error: singular residual covariance".into())
}

/// In-band RMS of each output's residual (SI) by Parseval: mean square sum_l 2 / T_l sum_k
/// |v_k|^2 over sum_l T_l.
fn residual_rms(raw: &[Spectrum], spectra: &[Spectra]) -> Vec<(String, f64)> {
    let total: f64 = spectra.iter().map(|s| s.duration).sum();
    OUTPUTS
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let ms: f64 = raw
                .iter()
                .zip(spectra)
                .map(|(r, s)| 2.0 / s.duration * r.iter().map(|v| v[i].norm_sqr()).sum::<f64>())
                .sum::<f64>()
                / total;
            (name.to_string(), ms.sqrt())
        })
        .collect()
}

/// Where the search ended.
struct Search {
    theta: Vec<f64>,
    w: DMatrix<C64>,
    at: Point,
    costs: Vec<f64>,
    iterations: usize,
}

/// Half the sum of squares of the residual vector: the cost J.
fn cost(p: &Point) -> f64 {
    0.5 * p.r.norm_squared()
}

/// One Levenberg-Marquardt pass with the whitening `w` fixed: damping lambda diag(J^T J),
/// from 1e-3, divided by 10 on success and multiplied by 10 on failure (at most 8 tries).
fn lm_pass(
    pb: &Problem,
    theta: Vec<f64>,
    w: &DMatrix<C64>,
    costs: &mut Vec<f64>,
) -> Result<(Vec<f64>, Point, usize), String> {
    let mut theta = theta;
    let mut at = pb.evaluate(&theta, w)?;
    let mut lambda = 1e-3;
    let mut iterations = 0;
    for _ in 0..MAX_ITERATIONS {
        let j = pb.jacobian(&theta, w, at.r.len())?;
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &at.r;
        iterations += 1;
        let mut improved = false;
        for _ in 0..8 {
            let mut m = jtj.clone();
            for i in 0..m.nrows() {
                m[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
            }
            let Some(step) = m.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = theta.iter().zip(step.iter()).map(|(t, d)| t + d).collect();
            match pb.evaluate(&trial, w) {
                Ok(p) if cost(&p) < cost(&at) => {
                    let decrease = (cost(&at) - cost(&p)) / cost(&at);
                    theta = trial;
                    at = p;
                    lambda = (lambda / 10.0).max(1e-9);
                    improved = decrease > TOLERANCE;
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        costs.push(cost(&at));
        if !improved {
            break;
        }
    }
    Ok((theta, at, iterations))
}

/// The passes: the whitening from the residuals at the start of each.
fn search(pb: &Problem, theta: Vec<f64>) -> Result<Search, String> {
    let identity = DMatrix::<C64>::identity(NX, NX);
    let mut w = whitening(&pb.evaluate(&theta, &identity)?.raw)?;
    let mut theta = theta;
    let mut costs = Vec::new();
    let mut iterations = 0;
    for pass in 0..PASSES {
        let (th, at, it) = lm_pass(pb, theta, &w, &mut costs)?;
        theta = th;
        iterations += it;
        let next = whitening(&at.raw)?;
        if pass + 1 == PASSES {
            let at = pb.evaluate(&theta, &next)?;
            return Ok(Search {
                theta,
                w: next,
                at,
                costs,
                iterations,
            });
        }
        w = next;
    }
    unreachable!("PASSES is at least 1")
}

/// The Cramer-Rao bound at the end of the search: sigmas and correlation of the inverse of
/// J^T J of the whitened residuals (NaN where the information is singular).
fn cramer_rao(pb: &Problem, s: &Search) -> Result<(Vec<f64>, DMatrix<f64>), String> {
    let j = pb.jacobian(&s.theta, &s.w, s.at.r.len())?;
    let info = j.transpose() * &j;
    let np = info.nrows();
    let cov = info
        .clone()
        .cholesky()
        .map(|c| c.inverse())
        .unwrap_or_else(|| DMatrix::from_element(np, np, f64::NAN));
    let sig: Vec<f64> = (0..np).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
    let corr = DMatrix::from_fn(np, np, |a, b| cov[(a, b)] / (sig[a] * sig[b]));
    Ok((sig, corr))
}

/// Frequency-domain output error of `params` (the constant terms among them are left at
/// their start values) from `start` on `logs` and their prepared data, as `settings` say.
/// Errors when a log is too short for the band, a trim fails or the fit is singular.
pub fn fdoe(
    start: &Aircraft,
    logs: &[FlightLog],
    data: &[Prepared],
    params: &[(Coef, Monomial)],
    priors: &[TermPrior],
    settings: &FdoeSettings,
) -> Result<OeResult, String> {
    let FdoeSettings {
        band,
        between,
        atmosphere,
    } = *settings;
    let one = Monomial::parse("1").expect("the constant term");
    let params: Vec<(Coef, Monomial)> = params.iter().filter(|p| p.1 != one).cloned().collect();
    if params.is_empty() {
        return Err("frequency-domain output error: no term to estimate".into());
    }
    let spectra = logs
        .iter()
        .zip(data)
        .map(|(l, d)| spectra(l, d, band, between))
        .collect::<Result<Vec<_>, _>>()?;
    let pb = Problem {
        start,
        params: params.clone(),
        prior: prior_indices(&params, priors),
        spectra,
        atmosphere,
    };
    let theta = start_values(start, &params);
    let task = crate::progress::Task::new("frequency-domain output error", None);
    let s = search(&pb, theta)?;
    drop(task);
    let (sig, correlation) = cramer_rao(&pb, &s)?;
    Ok(OeResult {
        aircraft: with_params(start, &params, &s.theta),
        estimates: estimates(&params, &s.theta, &sig),
        correlation,
        iterations: s.iterations,
        costs: s.costs,
        residual_rms: residual_rms(&s.at.raw, &pb.spectra),
        segments: logs.len(),
        process_noise: Vec::new(),
    })
}
