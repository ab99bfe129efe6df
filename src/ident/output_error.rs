//! Output-error identification (Klein & Morelli ch. 6): the nonlinear plant is flown with the
//! logged surfaces and throttle, and the term values are adjusted by Levenberg-Marquardt until
//! the simulated outputs match the measured ones, weighted by the inverse residual variances
//! (re-estimated every iteration, the maximum-likelihood weighting). Sensitivities by forward
//! finite differences, one simulation per parameter, in parallel.
//!
//! The AVCAAF spiral mode is unstable (time to double about 1 s), so a whole 90 s log cannot
//! be flown open loop: the log is cut into segments (default 2.5 s), each started from the
//! smoothed measured state at its first sample. Segment starts carry the measurement's noise
//! after smoothing; short segments keep its effect small.

use super::data::InputModel;
use super::smooth::fourier_with;
use crate::controls::ControlSchedule;
use crate::dynamics::{rk4_step, ActuatorModel, Air, InitialCondition, Plant, Sample};
use crate::environment::atmosphere::Atmosphere;
use crate::ingest::FlightLog;
use crate::model::{Aircraft, Coef, Monomial};
use crate::numerics::diff::forward_sensitivities;
use crate::numerics::lm::{
    levenberg_marquardt, weighted_normal_equations, Damping, Factorization, LmOptions, LmProblem,
};
use nalgebra::{DMatrix, DVector, Vector3};

/// Number of outputs output error fits.
pub const NOUT: usize = 11;

/// Output channels compared, in this order.
pub const OUTPUTS: [&str; NOUT] = [
    "V", "alpha", "beta", "p", "q", "r", "phi", "theta", "ax", "ay", "az",
];

/// Settings of output error: segmentation, integration, iteration limits, input reconstruction
/// and atmosphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OeConfig {
    /// Segment length (s).
    pub segment: f64,
    /// Integration substeps per log sample.
    pub substeps: usize,
    /// Most Levenberg-Marquardt iterations (default 15).
    pub max_iterations: usize,
    /// Stop when the relative cost decrease is below this.
    pub tolerance: f64,
    /// How the logged surfaces are rebuilt between samples (and whether through the actuators).
    pub input: InputModel,
    /// Atmosphere the plant flies in.
    pub atmosphere: Atmosphere,
}

impl Default for OeConfig {
    fn default() -> Self {
        OeConfig {
            segment: 2.5,
            substeps: 5,
            max_iterations: 15,
            tolerance: 1e-5,
            input: InputModel::default(),
            atmosphere: Atmosphere::Standard1976,
        }
    }
}

/// One segment of one log: samples i0..=i1, its initial condition.
#[derive(Debug, Clone)]
pub(super) struct Segment {
    pub(super) log: usize,
    pub(super) i0: usize,
    pub(super) i1: usize,
    pub(super) init: InitialCondition,
}

/// The data of one log as output error needs it.
#[derive(Debug, Clone)]
pub(super) struct LogData {
    pub(super) t: Vec<f64>,
    /// Surfaces held over each integration substep (substeps per sample, the whole log): the
    /// mean over the substep of the rebuilt surface motion (through the actuators if asked).
    pub(super) surfaces: Vec<crate::dynamics::Surfaces>,
    /// Measured outputs, OUTPUTS order, per sample.
    pub(super) z: Vec<[f64; NOUT]>,
    /// Altitude per sample (m): the log's h, or -d, or 100 m.
    pub(super) alt: Vec<f64>,
    /// The smoothed measured state at the first sample.
    pub(super) start: InitialCondition,
}

/// One parameter estimated by output error.
#[derive(Debug, Clone, serde::Serialize)]
pub struct OeEstimate {
    /// Coefficient name ("CL", ..., "Cn").
    pub coef: String,
    /// The term as the aircraft file writes it.
    pub term: String,
    /// Estimated value.
    pub value: f64,
    /// Standard error: the larger of the batch-means sandwich and the Cramer-Rao bound.
    pub sigma: f64,
}

/// What output error produced: the model with the estimated values, their sigmas and
/// correlation, and the fit's progress.
#[derive(Debug, Clone)]
pub struct OeResult {
    /// `start` with the estimated values (terms added where missing).
    pub aircraft: Aircraft,
    /// The estimates, in the order of the parameter set.
    pub estimates: Vec<OeEstimate>,
    /// Correlation matrix of the estimates (the sandwich covariance over the reported sigmas).
    pub correlation: DMatrix<f64>,
    /// Levenberg-Marquardt iterations taken.
    pub iterations: usize,
    /// Maximum-likelihood cost N/2 sum_k ln(residual variance_k) per iteration.
    pub costs: Vec<f64>,
    /// RMS output residual (measured minus simulated, SI) per channel of [`OUTPUTS`] at the end.
    pub residual_rms: Vec<(String, f64)>,
    /// Number of segments flown (all logs; one per log for the filter-error method).
    pub segments: usize,
    /// Filter-error method only: the estimated process-noise intensity per state it drives
    /// (state name, 1-sigma intensity in the state's unit per sqrt(s)), then the pitch gust's
    /// coupling to the vertical gust (`k_q_g`) and the roll gust's break frequency over the
    /// Dryden one (`p_g_break`); empty for output error.
    pub process_noise: Vec<(String, f64)>,
}

/// Why output error could not run.
#[derive(Debug, thiserror::Error)]
pub enum OeError {
    /// A log too short or without usable controls, or no segment long enough to fly.
    #[error("{0}")]
    Data(String),
}

/// The parameters: which (coef, term) values are estimated.
pub type ParamSet = Vec<(Coef, Monomial)>;

/// One sample of the outputs, in [`OUTPUTS`] order.
pub(super) type Outputs = [f64; NOUT];

/// Per-output mean squares of the residuals (floored at 1e-12): the maximum-likelihood
/// weights.
fn variances(r: &[Outputs]) -> Outputs {
    std::array::from_fn(|k| {
        (r.iter().map(|v| v[k] * v[k]).sum::<f64>() / r.len() as f64).max(1e-12)
    })
}

/// 1/2 sum of the residuals squared over their weights.
fn weighted_cost(r: &[Outputs], w: &Outputs) -> f64 {
    0.5 * r
        .iter()
        .map(|v| (0..NOUT).map(|k| v[k] * v[k] / w[k]).sum::<f64>())
        .sum::<f64>()
}

/// The maximum-likelihood cost N/2 sum(ln w_k) of `n` samples.
fn ml_cost(w: &Outputs, n: usize) -> f64 {
    0.5 * n as f64 * w.iter().map(|v| v.ln()).sum::<f64>()
}

/// Relative step of the output sensitivities (forward differences):
/// h_j = SENSITIVITY_STEP max(|theta_j|, SENSITIVITY_FLOOR).
const SENSITIVITY_STEP: f64 = 1e-3;

/// Smallest |theta_j| the sensitivity step is relative to.
const SENSITIVITY_FLOOR: f64 = 0.01;

/// Output sensitivities dy/dtheta by forward differences (step 1e-3 |theta_j|, at least
/// 1e-5), one parameter per task in parallel.
fn sensitivities(
    theta: &[f64],
    y: &[Outputs],
    run: &(dyn Fn(&[f64]) -> Vec<Outputs> + Sync),
) -> Vec<Vec<Outputs>> {
    let step = |_, v: f64| SENSITIVITY_STEP * v.abs().max(SENSITIVITY_FLOOR);
    forward_sensitivities(theta, y, step, run)
}

/// The information matrix and the gradient of the weighted cost (priors added), from the
/// sensitivities and the residuals.
fn normal_equations(
    sens: &[Vec<Outputs>],
    r: &[Outputs],
    w: &Outputs,
    prior: &[(usize, f64, f64)],
    theta: &[f64],
) -> (DMatrix<f64>, DVector<f64>) {
    let (mut m, mut g) = weighted_normal_equations(sens, r, w);
    for &(i, v, sg) in prior {
        m[(i, i)] += 1.0 / (sg * sg);
        g[i] += (v - theta[i]) / (sg * sg);
    }
    (m, g)
}

/// Parameter sigmas and correlation. The Cramer-Rao form M^-1 assumes white residuals; here
/// they are coloured (model error, segment starts), so the sandwich M^-1 (sum_b g_b g_b^T)
/// M^-1 is used, with g_b the score of block b of `block` consecutive samples (batch means):
/// it holds for any residual correlation shorter than a block. The larger of the two is
/// reported.
pub(super) fn sandwich(
    info: &DMatrix<f64>,
    sens: &[Vec<Outputs>],
    r: &[Outputs],
    w: &Outputs,
    segments: &[Segment],
    prior: &[(usize, f64, f64)],
    block: usize,
) -> (Vec<f64>, DMatrix<f64>) {
    let np = info.nrows();
    let minv = info
        .clone()
        .try_inverse()
        .unwrap_or_else(|| DMatrix::from_element(np, np, f64::NAN));
    let mut meat = DMatrix::<f64>::zeros(np, np);
    let mut base = 0;
    for sgm in segments {
        let len = sgm.i1 - sgm.i0;
        let mut start = 0;
        while start < len {
            let end = (start + block).min(len);
            let mut g = DVector::<f64>::zeros(np);
            for ii in base + start..base + end {
                for a in 0..np {
                    g[a] += (0..NOUT)
                        .map(|k| sens[a][ii][k] * r[ii][k] / w[k])
                        .sum::<f64>();
                }
            }
            meat += &g * g.transpose();
            start = end;
        }
        base += len;
    }
    for &(i, _, sg) in prior {
        meat[(i, i)] += 1.0 / (sg * sg);
    }
    let cov = if sens.is_empty() {
        minv.clone()
    } else {
        &minv * meat * &minv
    };
    // A singular information matrix leaves a sigma unknown (NaN), never zero.
    let sig: Vec<f64> = (0..np)
        .map(|i| {
            let (c, m) = (cov[(i, i)], minv[(i, i)]);
            if c.is_finite() && m.is_finite() {
                c.max(m).max(0.0).sqrt()
            } else {
                f64::NAN
            }
        })
        .collect();
    let correlation = DMatrix::from_fn(np, np, |a, b| cov[(a, b)] / (sig[a] * sig[b]));
    (sig, correlation)
}

/// 1/2 sum of ((theta_i - value) / sigma)^2 over the priors (index, value, sigma).
fn prior_cost(prior: &[(usize, f64, f64)], th: &[f64]) -> f64 {
    prior
        .iter()
        .map(|&(i, v, s)| 0.5 * ((th[i] - v) / s).powi(2))
        .sum()
}

/// The output-error search: damping M_kk (1 + lambda) from 1e-3, at most 8 steps tried per
/// iteration, Cholesky; the iterations and the relative cost decrease that stops it are the
/// configuration's.
const SOLVER: LmOptions = LmOptions {
    max_iterations: 0,
    initial_damping: 1e-3,
    min_damping: 1e-9,
    max_damping: f64::INFINITY,
    max_tries: 8,
    damping: Damping::Multiplicative,
    factorization: Factorization::Cholesky,
    step_limit: None,
    min_step: None,
    min_relative_decrease: None,
};

/// Simulated outputs at a parameter vector and their residuals (measured - simulated).
struct OePoint {
    y: Vec<Outputs>,
    r: Vec<Outputs>,
}

impl OePoint {
    fn of(y: Vec<Outputs>, measured: &[Outputs]) -> OePoint {
        let r = y
            .iter()
            .zip(measured)
            .map(|(a, b)| std::array::from_fn(|k| b[k] - a[k]))
            .collect();
        OePoint { y, r }
    }
}

/// Output error as a least-squares problem: cost 1/2 sum r^T W^-1 r plus the priors' cost,
/// weights W the residual variances, re-estimated at the end of every iteration (after which
/// the weighted cost is always N * NOUT / 2: progress is judged before re-weighting, and the
/// maximum-likelihood cost N/2 sum(ln w_k) is what is recorded).
struct OeLm<'a> {
    run: &'a (dyn Fn(&[f64]) -> Vec<Outputs> + Sync),
    measured: &'a [Outputs],
    prior: &'a [(usize, f64, f64)],
    nobs: usize,
    w: Outputs,
    costs: Vec<f64>,
    /// The information matrix and sensitivities of the last iteration.
    info: DMatrix<f64>,
    last_sens: Vec<Vec<Outputs>>,
    /// Where the iterations are reported ([`crate::progress`]).
    task: Option<&'a crate::progress::Task>,
}

impl LmProblem for OeLm<'_> {
    type Point = OePoint;

    fn evaluate(&self, th: &[f64]) -> OePoint {
        OePoint::of((self.run)(th), self.measured)
    }

    fn cost(&self, th: &[f64], at: &OePoint) -> f64 {
        weighted_cost(&at.r, &self.w) + prior_cost(self.prior, th)
    }

    fn normal_equations(&mut self, th: &[f64], at: &OePoint) -> (DMatrix<f64>, DVector<f64>) {
        let cols = sensitivities(th, &at.y, self.run);
        let (m, g) = normal_equations(&cols, &at.r, &self.w, self.prior, th);
        self.info = m.clone();
        self.last_sens = cols;
        (m, g)
    }

    fn iteration_done(&mut self, _th: &[f64], at: &OePoint, _accepted: bool) {
        self.w = variances(&at.r);
        let cost = ml_cost(&self.w, self.nobs);
        self.costs.push(cost);
        if let Some(t) = self.task {
            t.set(self.costs.len() as u64 - 1, &format!("cost {cost:.6e}"));
        }
    }
}

/// `priors` (wind tunnel, Tornado, an earlier model) enter the cost as 1/2 ((theta - theta0) /
/// sigma)^2 per parameter: a maximum a-posteriori estimate, which is how the shape of a
/// polynomial that the flight's alpha range cannot resolve stays the tunnel's.
pub fn output_error(
    start: &Aircraft,
    logs: &[FlightLog],
    params: &ParamSet,
    priors: &[super::equation_error::TermPrior],
    cfg: &OeConfig,
) -> Result<OeResult, OeError> {
    let (data, segments) = build(logs, start.actuators, cfg)?;
    let prior = prior_indices(params, priors);
    if segments.is_empty() {
        return Err(OeError::Data(
            "no segment long enough to fly (logs shorter than one segment?)".into(),
        ));
    }
    let theta = start_values(start, params);
    let run = |th: &[f64]| -> Vec<Outputs> {
        let ac = with_params(start, params, th);
        simulate_all(&ac, &data, &segments, cfg)
    };
    let measured: Vec<Outputs> = segments
        .iter()
        .flat_map(|s| (s.i0 + 1..=s.i1).map(move |i| (s.log, i)))
        .map(|(l, i)| data[l].z[i])
        .collect();
    let fitted = search(&run, &measured, &prior, theta, cfg);
    let (sig, correlation) = sandwich(
        &fitted.info,
        &fitted.sens,
        &fitted.r,
        &fitted.w,
        &segments,
        &prior,
        BLOCK,
    );
    Ok(OeResult {
        aircraft: with_params(start, params, &fitted.theta),
        estimates: estimates(params, &fitted.theta, &sig),
        correlation,
        iterations: fitted.iterations,
        costs: fitted.costs,
        residual_rms: residual_rms(&fitted.w),
        segments: segments.len(),
        process_noise: Vec::new(),
    })
}

/// Where the output-error search ended: the parameters, residuals and their variances, the
/// information matrix and sensitivities of the last iteration, the cost per iteration.
pub(super) struct Fitted {
    pub(super) theta: Vec<f64>,
    pub(super) r: Vec<Outputs>,
    pub(super) w: Outputs,
    pub(super) info: DMatrix<f64>,
    pub(super) sens: Vec<Vec<Outputs>>,
    pub(super) costs: Vec<f64>,
    pub(super) iterations: usize,
}

/// Levenberg-Marquardt on the outputs `run` predicts against `measured`, from `theta`, with
/// the priors (index, value, sigma) and the residual variances re-estimated every iteration.
pub(super) fn search(
    run: &(dyn Fn(&[f64]) -> Vec<Outputs> + Sync),
    measured: &[Outputs],
    prior: &[(usize, f64, f64)],
    theta: Vec<f64>,
    cfg: &OeConfig,
) -> Fitted {
    let np = theta.len();
    let nobs = measured.len();
    let at0 = OePoint::of(run(&theta), measured);
    let w = variances(&at0.r);
    let task =
        crate::progress::Task::new("output-error iterations", Some(cfg.max_iterations as u64));
    let mut problem = OeLm {
        run,
        measured,
        prior,
        nobs,
        costs: vec![ml_cost(&w, nobs)],
        w,
        info: DMatrix::<f64>::identity(np, np),
        last_sens: Vec::new(),
        task: Some(&task),
    };
    let solver = LmOptions {
        max_iterations: cfg.max_iterations,
        min_relative_decrease: Some(cfg.tolerance),
        ..SOLVER
    };
    let out = levenberg_marquardt(&mut problem, theta, at0, &solver);
    Fitted {
        theta: out.x,
        r: out.at.r,
        w: problem.w,
        info: problem.info,
        sens: problem.last_sens,
        costs: problem.costs,
        iterations: out.iterations,
    }
}

/// The estimates of `params` at `theta` with sigmas `sig`.
pub(super) fn estimates(params: &ParamSet, theta: &[f64], sig: &[f64]) -> Vec<OeEstimate> {
    params
        .iter()
        .zip(theta.iter().zip(sig))
        .map(|((c, m), (v, s))| OeEstimate {
            coef: c.to_string(),
            term: m.to_string(),
            value: *v,
            sigma: *s,
        })
        .collect()
}

/// RMS residual per output channel from the residual variances.
pub(super) fn residual_rms(w: &Outputs) -> Vec<(String, f64)> {
    OUTPUTS
        .iter()
        .enumerate()
        .map(|(k, n)| (n.to_string(), w[k].sqrt()))
        .collect()
}

/// The priors on `params` as (parameter index, value, sigma); priors on other terms are
/// left out.
pub(super) fn prior_indices(
    params: &ParamSet,
    priors: &[super::equation_error::TermPrior],
) -> Vec<(usize, f64, f64)> {
    priors
        .iter()
        .filter_map(|p| {
            params
                .iter()
                .position(|(c, m)| *c == p.coef && *m == p.term)
                .map(|i| (i, p.value, p.sigma))
        })
        .collect()
}

/// The starting value of each parameter: the term's value in `ac`, 0 where it has none.
pub(super) fn start_values(ac: &Aircraft, params: &ParamSet) -> Vec<f64> {
    params
        .iter()
        .map(|(c, m)| ac.term(*c, m).map(|t| t.value).unwrap_or(0.0))
        .collect()
}

/// A copy of `ac` with the parameter values set (terms added where missing).
pub fn with_params(ac: &Aircraft, params: &ParamSet, theta: &[f64]) -> Aircraft {
    let mut a = ac.clone();
    for ((c, m), v) in params.iter().zip(theta) {
        match a.aero.iter_mut().find(|t| t.coef == *c && t.term == *m) {
            Some(t) => t.value = *v,
            None => a.aero.push(crate::model::AeroTerm {
                coef: *c,
                term: m.clone(),
                value: *v,
                sigma: None,
                source: None,
            }),
        }
    }
    a
}

/// Samples per block of the batch-means covariance (0.5 s at 100 Hz).
pub(super) const BLOCK: usize = 50;

/// Micro-steps per substep for averaging the surface motion.
const MICRO: usize = 8;

pub(crate) fn substep_surfaces(
    actuators: crate::model::Actuators,
    schedule: &mut ControlSchedule,
    t0: f64,
    dt: f64,
    n: usize,
    cfg: &OeConfig,
) -> Vec<crate::dynamics::Surfaces> {
    let h = dt / cfg.substeps as f64;
    let u = h / MICRO as f64;
    let mut act = ActuatorModel::new(actuators, t0, schedule.at(t0));
    let total = (n - 1) * cfg.substeps;
    let mut out = Vec::with_capacity(total);
    for j in 0..total {
        let mut acc = [0.0; 4];
        for m in 0..MICRO {
            let tm = t0 + j as f64 * h + (m as f64 + 0.5) * u;
            let cmd = schedule.at(tm);
            let s = if cfg.input.actuators {
                act.step(tm, cmd, u)
            } else {
                cmd
            };
            for (a, v) in acc.iter_mut().zip([s.de_l, s.de_r, s.dr, s.thr]) {
                *a += v / MICRO as f64;
            }
        }
        out.push(crate::dynamics::Surfaces {
            de_l: acc[0],
            de_r: acc[1],
            dr: acc[2],
            thr: acc[3],
        });
    }
    out
}

pub(super) fn build(
    logs: &[FlightLog],
    actuators: crate::model::Actuators,
    cfg: &OeConfig,
) -> Result<(Vec<LogData>, Vec<Segment>), OeError> {
    let mut data = Vec::new();
    let mut segments = Vec::new();
    for (li, log) in logs.iter().enumerate() {
        let t = log.t().to_vec();
        let n = t.len();
        if n < 10 {
            return Err(OeError::Data(format!(
                "{}: too few samples",
                log.table.path.display()
            )));
        }
        let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
        let mut schedule =
            ControlSchedule::from_table(&log.table).map_err(|e| OeError::Data(e.to_string()))?;
        schedule.between = cfg.input.between;
        let surfaces = substep_surfaces(actuators, &mut schedule, t[0], dt, n, cfg);
        let z: Vec<[f64; NOUT]> = (0..n)
            .map(|i| std::array::from_fn(|k| log.col(OUTPUTS[k])[i]))
            .collect();
        // Smoothed states for the segment starts.
        let sm = |c: &str| fourier_with(log.col(c), dt, false).value;
        let (v, a, b, p, q, r, phi, th, psi) = (
            sm("V"),
            sm("alpha"),
            sm("beta"),
            sm("p"),
            sm("q"),
            sm("r"),
            sm("phi"),
            sm("theta"),
            sm("psi"),
        );
        let alt: Vec<f64> = match (log.table.get("h"), log.table.get("d")) {
            (Some(h), _) => h.to_vec(),
            (_, Some(d)) => d.iter().map(|d| -d).collect(),
            _ => vec![100.0; n],
        };
        let init_at = |i: usize| InitialCondition {
            v: v[i],
            alpha: a[i],
            beta: b[i],
            phi: phi[i],
            theta: th[i],
            psi: psi[i],
            p: p[i],
            q: q[i],
            r: r[i],
            north: 0.0,
            east: 0.0,
            altitude: alt[i],
        };
        let per = ((cfg.segment / dt).round() as usize).max(2);
        let mut i0 = 0;
        while i0 + per < n {
            segments.push(Segment {
                log: li,
                i0,
                i1: i0 + per,
                init: init_at(i0),
            });
            i0 += per;
        }
        let start = init_at(0);
        data.push(LogData {
            t,
            surfaces,
            z,
            alt,
            start,
        });
    }
    Ok((data, segments))
}

/// Simulated outputs at samples i0+1..=i1 of every segment, concatenated.
fn simulate_all(
    ac: &Aircraft,
    data: &[LogData],
    segments: &[Segment],
    cfg: &OeConfig,
) -> Vec<[f64; NOUT]> {
    let plant = Plant::new(ac, cfg.atmosphere);
    let air = Air::default();
    let mut out = Vec::with_capacity(segments.iter().map(|s| s.i1 - s.i0).sum());
    for s in segments {
        let d = &data[s.log];
        let t0 = d.t[s.i0];
        let dt = (d.t[s.i1] - t0) / (s.i1 - s.i0) as f64;
        let h = dt / cfg.substeps as f64;
        let mut x = s.init.state(Vector3::zeros()).to_vec();
        let mut surf = d.surfaces[s.i0 * cfg.substeps];
        for k in 1..=(s.i1 - s.i0) {
            for j in 0..cfg.substeps {
                surf = d.surfaces[(s.i0 + k - 1) * cfg.substeps + j];
                x = rk4_step(&plant, &x, &surf, &air, h);
            }
            let smp = Sample::of(&plant, t0 + k as f64 * dt, &x, &surf, &air);
            out.push(outputs_of(&smp));
        }
    }
    out
}

/// The compared outputs of a simulated sample, in [`OUTPUTS`] order; a diverged simulation
/// gives large, finite values (1e3) rather than NaN.
pub(super) fn outputs_of(smp: &Sample) -> Outputs {
    let o = [
        smp.v, smp.alpha, smp.beta, smp.p, smp.q, smp.r, smp.phi, smp.theta, smp.ax, smp.ay, smp.az,
    ];
    o.map(|v| if v.is_finite() { v } else { 1e3 })
}
