//! Data compatibility (flight-path reconstruction; Klein & Morelli ch. 10): the measured body
//! rates and specific forces are integrated through the rigid-body kinematics to reconstruct
//! V, alpha, beta and the Euler angles; the sensor biases and the air-data scale factors that
//! make the reconstruction match the measured air data and attitude are estimated by
//! Gauss-Newton output error. Still air is assumed (air-relative = inertial velocity), so
//! wind or turbulence shows up as a misfit, not as a bias.
//!
//! Model: p_c = p - b_p (and q, r), a_c = a - b_a (x, y, z);
//!   u_dot = r v - q w - g sin(theta) + ax_c, v_dot = p w - r u + g cos(theta) sin(phi) + ay_c,
//!   w_dot = q u - p v + g cos(theta) cos(phi) + az_c, and the 3-2-1 Euler kinematics.
//! Outputs: V; alpha_m = (1 + k_alpha) alpha + b_alpha; beta_m = (1 + k_beta) beta + b_beta;
//! phi, theta, psi.
//!
//! Sigmas: the largest of the Cramer-Rao bound, the sensor noise (estimated from the log)
//! carried through the reconstruction, and a batch-means sandwich on the residuals (see
//! `covariance`).

use crate::ingest::{FlightLog, Table};
use crate::numerics::diff::forward_sensitivities;
use crate::numerics::lm::{
    levenberg_marquardt, weighted_normal_equations, Damping, Factorization, LmOptions, LmProblem,
};
use crate::G0;
use nalgebra::{DMatrix, DVector};

/// Names of the estimated sensor parameters, in order.
pub const PARAMS: [&str; 10] = [
    "b_p", "b_q", "b_r", "b_ax", "b_ay", "b_az", "b_alpha", "b_beta", "k_alpha", "k_beta",
];
const OUT: [&str; 6] = ["V", "alpha", "beta", "phi", "theta", "psi"];

/// What a still-air reconstruction must reach for its sensor estimates to mean anything:
/// residual rms of V (m/s), of alpha and beta (rad), and the largest air-data scale factor.
const STILL_AIR_V_RMS: f64 = 0.3;
const STILL_AIR_ANGLE_RMS: f64 = 0.01;
const STILL_AIR_SCALE: f64 = 0.25;

/// The sensor errors data compatibility estimated on one log, with their sigmas and how well the
/// still-air reconstruction fits.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CompatResult {
    /// (name, value, sigma) for each sensor parameter.
    pub params: Vec<(String, f64, f64)>,
    /// RMS of the output residuals (V in m/s; alpha, beta, phi, theta, psi in rad), by name.
    pub residual_rms: Vec<(String, f64)>,
    /// Gauss-Newton/Levenberg-Marquardt iterations of the last window (the whole log).
    pub iterations: usize,
    /// Whether the still-air reconstruction fits the log closely enough for its sensor
    /// estimates to mean anything (residual rms of V under 0.3 m/s, of alpha and beta under
    /// 0.01 rad, scale factors under 25%): wind and turbulence break it.
    pub fits_still_air: bool,
}

impl CompatResult {
    /// RMS residual of output `name` (V, alpha, beta, phi, theta, psi); infinite if absent.
    pub fn residual(&self, name: &str) -> f64 {
        self.residual_rms
            .iter()
            .find(|x| x.0 == name)
            .map_or(f64::INFINITY, |x| x.1)
    }

    /// Estimated value of sensor parameter `name` ([`PARAMS`]).
    pub fn value(&self, name: &str) -> Option<f64> {
        self.params.iter().find(|p| p.0 == name).map(|p| p.1)
    }

    /// [`CompatResult::fits_still_air`] (on turbulent.csv k_alpha comes out at -0.95: the
    /// misfit, not the vane).
    fn still_air_fits(&self) -> bool {
        self.residual("V") < STILL_AIR_V_RMS
            && self.residual("alpha") < STILL_AIR_ANGLE_RMS
            && self.residual("beta") < STILL_AIR_ANGLE_RMS
            && self
                .params
                .iter()
                .filter(|p| p.0.starts_with("k_"))
                .all(|p| p.1.abs() < STILL_AIR_SCALE)
    }

    /// The figures [`CompatResult::fits_still_air`] judges, against what it asks for (for
    /// messages).
    pub fn still_air_figures(&self) -> String {
        let k = |n: &str| self.value(n).unwrap_or(f64::NAN);
        format!(
            "residual rms V {:.3} m/s, alpha {:.2} deg, beta {:.2} deg, k_alpha {:.3}, k_beta {:.3}; a fit needs V < {STILL_AIR_V_RMS} m/s, alpha and beta < {:.2} deg, |k| < {STILL_AIR_SCALE}",
            self.residual("V"),
            self.residual("alpha").to_degrees(),
            self.residual("beta").to_degrees(),
            k("k_alpha"),
            k("k_beta"),
            STILL_AIR_ANGLE_RMS.to_degrees()
        )
    }
}

struct Signals {
    t: Vec<f64>,
    inp: Vec<[f64; 6]>,
    z: Vec<[f64; 6]>,
}

fn signals(log: &FlightLog) -> Signals {
    let n = log.len();
    let c = |k: &str| log.col(k);
    let inp = (0..n)
        .map(|i| {
            [
                c("p")[i],
                c("q")[i],
                c("r")[i],
                c("ax")[i],
                c("ay")[i],
                c("az")[i],
            ]
        })
        .collect();
    let z = (0..n)
        .map(|i| {
            [
                c("V")[i],
                c("alpha")[i],
                c("beta")[i],
                c("phi")[i],
                c("theta")[i],
                c("psi")[i],
            ]
        })
        .collect();
    Signals {
        t: log.t().to_vec(),
        inp,
        z,
    }
}

fn deriv(x: &[f64; 6], u: &[f64; 6], th: &[f64]) -> [f64; 6] {
    let (p, q, r) = (u[0] - th[0], u[1] - th[1], u[2] - th[2]);
    let (ax, ay, az) = (u[3] - th[3], u[4] - th[4], u[5] - th[5]);
    let [uu, vv, ww, phi, theta, _] = *x;
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    [
        r * vv - q * ww - G0 * st + ax,
        p * ww - r * uu + G0 * ct * sf + ay,
        q * uu - p * vv + G0 * ct * cf + az,
        p + st / ct * (q * sf + r * cf),
        q * cf - r * sf,
        (q * sf + r * cf) / ct,
    ]
}

/// Reconstructed outputs for parameters `th` (10 sensor parameters, then 6 initial states).
fn reconstruct(s: &Signals, th: &[f64]) -> Vec<[f64; 6]> {
    let n = s.t.len();
    let mut x = [th[10], th[11], th[12], th[13], th[14], th[15]];
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let v = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt().max(1e-6);
        let a = x[2].atan2(x[0]);
        let b = (x[1] / v).clamp(-1.0, 1.0).asin();
        out.push([
            v,
            (1.0 + th[8]) * a + th[6],
            (1.0 + th[9]) * b + th[7],
            x[3],
            x[4],
            x[5],
        ]);
        if i + 1 == n {
            break;
        }
        let h = s.t[i + 1] - s.t[i];
        let (u0, u1) = (s.inp[i], s.inp[i + 1]);
        let um: [f64; 6] = std::array::from_fn(|k| 0.5 * (u0[k] + u1[k]));
        let k1 = deriv(&x, &u0, th);
        let k2 = deriv(&std::array::from_fn(|k| x[k] + 0.5 * h * k1[k]), &um, th);
        let k3 = deriv(&std::array::from_fn(|k| x[k] + 0.5 * h * k2[k]), &um, th);
        let k4 = deriv(&std::array::from_fn(|k| x[k] + h * k3[k]), &u1, th);
        x = std::array::from_fn(|k| x[k] + h / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]));
    }
    out
}

/// Estimates the sensor biases and scale factors of one log. A bias integrates into a drift
/// that grows with the record (0.1 m/s^2 is 9 m/s after 90 s), so the estimate is continued
/// over windows of growing length (5, 10, 20, 40 s, then the whole log), each starting from
/// the previous one's values, to stay in the region where Gauss-Newton converges.
///
/// The sigmas are those of `covariance`: the sensor noise, estimated from the log itself,
/// carried through the reconstruction, and the residuals' own correlation.
pub fn estimate(log: &FlightLog) -> CompatResult {
    let full = signals(log);
    let t0 = full.t[0];
    let mut th: Option<Vec<f64>> = None;
    let mut result = None;
    for span in [5.0, 10.0, 20.0, 40.0, f64::INFINITY] {
        let n = full
            .t
            .iter()
            .take_while(|&&t| t - t0 <= span)
            .count()
            .max(2);
        let s = Signals {
            t: full.t[..n].to_vec(),
            inp: full.inp[..n].to_vec(),
            z: full.z[..n].to_vec(),
        };
        let fit = estimate_on(&s, th.take());
        th = Some(fit.th.clone());
        let last = n == full.t.len();
        result = Some(fit);
        if last {
            break;
        }
    }
    let fit = result.expect("at least one window");
    let sigma = covariance(&full, &fit, &NoiseLevels::of(log));
    let mut c = CompatResult {
        params: PARAMS
            .iter()
            .enumerate()
            .map(|(i, nm)| (nm.to_string(), fit.th[i], sigma[i]))
            .collect(),
        residual_rms: OUT
            .iter()
            .enumerate()
            .map(|(k, nm)| (nm.to_string(), fit.w[k].sqrt()))
            .collect(),
        iterations: fit.iterations,
        fits_still_air: false,
    };
    c.fits_still_air = c.still_air_fits();
    c
}

/// A converged reconstruction: parameters (10 sensor parameters, 6 initial states), outputs,
/// residuals, output weights (residual variances) and Gauss-Newton iterations.
struct Fit {
    th: Vec<f64>,
    y: Vec<[f64; 6]>,
    r: Vec<[f64; 6]>,
    w: [f64; 6],
    iterations: usize,
}

/// White-noise standard deviations of the reconstruction's inputs (p, q, r, ax, ay, az) and
/// outputs (V, alpha, beta, phi, theta, psi), from the noise floor of each signal's Fourier
/// spectrum ([`super::smooth::fourier_with`]).
struct NoiseLevels {
    inputs: [f64; 6],
    outputs: [f64; 6],
}

impl NoiseLevels {
    fn of(log: &FlightLog) -> NoiseLevels {
        let t = log.t();
        let n = t.len();
        let dt = (t[n - 1] - t[0]) / (n - 1).max(1) as f64;
        let sigma = |c: &str| super::smooth::fourier_with(log.col(c), dt, false).noise_sigma;
        NoiseLevels {
            inputs: ["p", "q", "r", "ax", "ay", "az"].map(sigma),
            outputs: OUT.map(sigma),
        }
    }
}

/// Step of the sensitivities to the sensor parameters (rad/s, m/s^2, rad, or a scale factor).
const SENSOR_STEP: f64 = 1e-6;

/// Relative step of the sensitivities to the initial states, relative to max(|x_0|, 1).
const STATE_STEP: f64 = 1e-4;

/// Forward-difference sensitivities of the reconstructed outputs `y` (at `th`) to each
/// parameter: sens[j][i][k] = d y_i,k / d th_j.
fn sensitivities(s: &Signals, th: &[f64], y: &[[f64; 6]]) -> Vec<Vec<[f64; 6]>> {
    let step = |j: usize, v: f64| {
        if j >= PARAMS.len() {
            STATE_STEP * v.abs().max(1.0)
        } else {
            SENSOR_STEP
        }
    };
    forward_sensitivities(th, y, step, &|t: &[f64]| reconstruct(s, t))
}

/// Output weights (variances) the search starts from: the measurement noise scale of V
/// ((m/s)^2) and of the angles (rad^2), not the first (drifting) fit.
const START_WEIGHTS: [f64; 6] = [1e-2, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5];

/// The reconstruction search: damping M_kk (1 + lambda) from 1e-3, at most 10 steps tried per
/// iteration, Cholesky, at most 30 iterations, stop at a relative cost decrease below 1e-7.
const SOLVER: LmOptions = LmOptions {
    max_iterations: 30,
    initial_damping: 1e-3,
    min_damping: 1e-10,
    max_damping: f64::INFINITY,
    max_tries: 10,
    damping: Damping::Multiplicative,
    factorization: Factorization::Cholesky,
    step_limit: None,
    min_step: None,
    min_relative_decrease: Some(1e-7),
};

/// Reconstructed outputs at a parameter vector and their residuals (measured - reconstructed).
struct CompatPoint {
    y: Vec<[f64; 6]>,
    r: Vec<[f64; 6]>,
}

/// The reconstruction as a least-squares problem: cost sum r^T W^-1 r, the weights W the
/// residual variances after every accepted step.
struct CompatLm<'a> {
    s: &'a Signals,
    w: [f64; 6],
}

impl CompatLm<'_> {
    /// Residual variances (floored at 1e-14).
    fn variances(&self, r: &[[f64; 6]]) -> [f64; 6] {
        let n = self.s.t.len();
        std::array::from_fn(|k| (r.iter().map(|v| v[k] * v[k]).sum::<f64>() / n as f64).max(1e-14))
    }
}

impl LmProblem for CompatLm<'_> {
    type Point = CompatPoint;

    fn evaluate(&self, th: &[f64]) -> CompatPoint {
        let y = reconstruct(self.s, th);
        let r = y
            .iter()
            .zip(&self.s.z)
            .map(|(a, b)| std::array::from_fn(|k| b[k] - a[k]))
            .collect();
        CompatPoint { y, r }
    }

    fn cost(&self, _th: &[f64], at: &CompatPoint) -> f64 {
        at.r.iter()
            .map(|v| (0..6).map(|k| v[k] * v[k] / self.w[k]).sum::<f64>())
            .sum()
    }

    fn normal_equations(&mut self, th: &[f64], at: &CompatPoint) -> (DMatrix<f64>, DVector<f64>) {
        let sens = sensitivities(self.s, th, &at.y);
        weighted_normal_equations(&sens, &at.r, &self.w)
    }

    fn iteration_done(&mut self, _th: &[f64], at: &CompatPoint, accepted: bool) {
        if accepted {
            self.w = self.variances(&at.r);
        }
    }
}

fn estimate_on(s: &Signals, start: Option<Vec<f64>>) -> Fit {
    let z0 = s.z[0];
    let (v0, a0, b0) = (z0[0], z0[1], z0[2]);
    let th = start.unwrap_or_else(|| {
        let mut th = vec![0.0; 16];
        th[10] = v0 * a0.cos() * b0.cos();
        th[11] = v0 * b0.sin();
        th[12] = v0 * a0.sin() * b0.cos();
        th[13] = z0[3];
        th[14] = z0[4];
        th[15] = z0[5];
        th
    });
    let mut problem = CompatLm {
        s,
        w: START_WEIGHTS,
    };
    let at0 = problem.evaluate(&th);
    let out = levenberg_marquardt(&mut problem, th, at0, &SOLVER);
    Fit {
        th: out.x,
        y: out.at.y,
        r: out.at.r,
        w: problem.w,
        iterations: out.iterations,
    }
}

/// Realizations of the input noise carried through the reconstruction by [`covariance`].
const NOISE_REALIZATIONS: usize = 100;

/// Parameter sigmas of a converged reconstruction `fit` of the signals `s`.
///
/// The Cramer-Rao bound M^-1, M = sum_i S_i^T W^-1 S_i (S the output sensitivities, W the
/// residual variances), holds for white output residuals. A reconstruction's are not: the
/// noise of the integrated inputs (gyros, accelerometers) becomes a random walk in the
/// reconstructed states, and the estimate's error is mostly that (Klein & Morelli ch. 10:
/// output error treats the inputs as exact). So three bounds are formed and the largest
/// reported per parameter:
/// * M^-1;
/// * the noise carried through: to first order the estimate moves by
///   M^-1 sum_i S_i^T W^-1 e_i for output errors e. Output noise (white, sigma_z) gives
///   M^-1 (sum_i S_i^T W^-1 diag(sigma_z^2) W^-1 S_i) M^-1; input noise (white, sigma_u) gives
///   e = the change of the reconstruction when noise is added to its inputs, whose
///   covariance is taken over [`NOISE_REALIZATIONS`] fixed-seed realizations (a linearized
///   Monte Carlo: reconstructions only, no re-estimation). The noise levels come from the
///   log ([`NoiseLevels`]);
/// * the batch-means sandwich M^-1 (sum_b g_b g_b^T) M^-1, g_b = sum over block b of
///   S_i^T W^-1 r_i, with the block length the residuals' own correlation asks for (the block
///   rule of the equation-error fits, the longest over the six outputs), which covers what
///   the noise model does not (turbulence, model error) as far as it is shorter than a block.
fn covariance(s: &Signals, fit: &Fit, noise: &NoiseLevels) -> Vec<f64> {
    use super::regression::stats::{block_rule, lag_grid};
    use crate::numerics::lstsq::lag_products;
    use rayon::prelude::*;
    let (th, y, r, w) = (&fit.th, &fit.y, &fit.r, &fit.w);
    let (n, np) = (s.t.len(), th.len());
    let sens = sensitivities(s, th, y);
    // sum over samples `rows` of S_i^T W^-1 e_i.
    let score = |rows: std::ops::Range<usize>, e: &[[f64; 6]]| -> DVector<f64> {
        DVector::from_fn(np, |a, _| {
            e[rows.clone()]
                .iter()
                .zip(&sens[a][rows.clone()])
                .map(|(ei, si)| (0..6).map(|k| si[k] * ei[k] / w[k]).sum::<f64>())
                .sum::<f64>()
        })
    };
    let mut m = DMatrix::<f64>::zeros(np, np);
    let mut meat_out = DMatrix::<f64>::zeros(np, np);
    let s2z = noise.outputs.map(|x| x * x);
    for a in 0..np {
        for b in a..np {
            let (mut mm, mut mo) = (0.0, 0.0);
            for (sa, sb) in sens[a].iter().zip(&sens[b]) {
                for k in 0..6 {
                    let p = sa[k] * sb[k] / w[k];
                    mm += p;
                    mo += p * s2z[k] / w[k];
                }
            }
            m[(a, b)] = mm;
            meat_out[(a, b)] = mo;
        }
    }
    for a in 0..np {
        for b in 0..a {
            m[(a, b)] = m[(b, a)];
            meat_out[(a, b)] = meat_out[(b, a)];
        }
    }
    let Some(minv) = m.try_inverse() else {
        return vec![f64::NAN; np];
    };
    // Input noise through the reconstruction (realizations in parallel, summed in order: the
    // same result whatever the number of threads).
    let outer: Vec<DMatrix<f64>> = (0..NOISE_REALIZATIONS)
        .into_par_iter()
        .map(|k| {
            let mut rng = crate::numerics::rng::Rng::new(0x636F_6D70_6174 + k as u64);
            let noisy = Signals {
                t: s.t.clone(),
                inp: s
                    .inp
                    .iter()
                    .map(|u| std::array::from_fn(|c| u[c] + noise.inputs[c] * rng.normal()))
                    .collect(),
                z: Vec::new(),
            };
            let e: Vec<[f64; 6]> = reconstruct(&noisy, th)
                .iter()
                .zip(y)
                .map(|(a, b)| std::array::from_fn(|c| a[c] - b[c]))
                .collect();
            let g = score(0..n, &e);
            &g * g.transpose()
        })
        .collect();
    let meat_in =
        outer.into_iter().fold(DMatrix::zeros(np, np), |a, b| a + b) / NOISE_REALIZATIONS as f64;
    let carried = &minv * (meat_out + meat_in) * &minv;
    // Block length: the residual correlation of each output (lags of the block rule up to
    // n / 20), the longest.
    let lags = lag_grid(n / 20);
    let block = (0..6)
        .map(|k| {
            let rk: Vec<f64> = r.iter().map(|v| v[k]).collect();
            let r0: f64 = rk.iter().map(|x| x * x).sum();
            if r0 == 0.0 || lags.is_empty() {
                return 1;
            }
            let rho: Vec<(usize, f64)> = lags
                .iter()
                .zip(lag_products(&rk, &lags))
                .map(|(&l, v)| (l, v / r0))
                .collect();
            block_rule(n, &rho, true).unwrap_or(1)
        })
        .max()
        .unwrap_or(1)
        .clamp(1, n);
    let mut meat = DMatrix::<f64>::zeros(np, np);
    for start in (0..n).step_by(block) {
        let g = score(start..(start + block).min(n), r);
        meat += &g * g.transpose();
    }
    let sandwich = &minv * meat * &minv;
    (0..np)
        .map(|a| {
            minv[(a, a)]
                .max(carried[(a, a)])
                .max(sandwich[(a, a)])
                .max(0.0)
                .sqrt()
        })
        .collect()
}

/// The log with the estimated biases and scale factors removed from its measurements.
pub fn correct(log: &FlightLog, c: &CompatResult) -> FlightLog {
    let get = |nm: &str| c.value(nm).unwrap_or(0.0);
    let names: Vec<String> = log.table.names().to_vec();
    let cols: Vec<Vec<f64>> = names
        .iter()
        .map(|nm| {
            let v = log.table.get(nm).unwrap_or_default();
            match nm.as_str() {
                "p" | "q" | "r" | "ax" | "ay" | "az" => {
                    let b = get(&format!("b_{nm}"));
                    v.iter().map(|x| x - b).collect()
                }
                "alpha" | "beta" => {
                    let (b, k) = (get(&format!("b_{nm}")), get(&format!("k_{nm}")));
                    v.iter().map(|x| (x - b) / (1.0 + k)).collect()
                }
                _ => v.to_vec(),
            }
        })
        .collect();
    let table = Table::from_columns(&log.table.path, names, cols).expect("same columns as the log");
    let mut out = FlightLog::from_table(table).expect("the corrected log keeps every column");
    out.warnings = log.warnings.clone();
    out
}
