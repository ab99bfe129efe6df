//! Filter-error identification (Jategaonkar, "Flight Vehicle System Identification", ch. 5;
//! Maine & Iliff, "Application of Parameter Estimation to Aircraft Stability and Control",
//! NASA RP-1168, ch. 7): output error in which a Kalman filter carries process noise, so that
//! gusts the model cannot predict are absorbed by the filter instead of biasing the terms.
//!
//! The plant is mavid's nonlinear one ([`Plant::evaluate`]) flown with the logged surfaces;
//! its filter state is the air-relative body velocity u, v, w, the roll and pitch angles, the
//! body rates p, q, r (heading and position do not act on the dynamics of the air-relative
//! motion; the density follows the logged altitude) and the rotational gusts p_g, q_g, r_g
//! (the aerodynamic rates are the body rates minus these). Process noise drives u, v, w (the
//! translational gusts change the air-relative velocity) and the rotational gusts, each a
//! first-order Gauss-Markov process with the Dryden break frequency of MIL-F-8785C
//! (pi V / 4b for p_g and q_g, pi V / 3b for r_g; the roll gust's is estimated as a multiple
//! of it, [`ROLL_GUST_BREAK`]); the pitch gust is also driven by the
//! vertical gust, as the Dryden model's frozen field makes it the gust's gradient along the
//! fuselage (coupling estimated, see `process_noise`). The body rates have no noise of
//! their own, so the roll, pitch and yaw dynamics stay in the fit. Each sample is predicted by
//! the nonlinear plant from the previous corrected state (RK4 over the substeps) and corrected
//! by a steady-state gain:
//!
//! x-_k = f(x+_{k-1}, u), nu_k = z_k - g(x-_k, u_k), x+_k = x-_k + K nu_k, with
//! K = P C^T S^-1, S = C P C^T + R and P the discrete Riccati solution of the plant linearized
//! about the log's mean flight condition (A and C by central differences of the nonlinear
//! one-sample map and outputs, rebuilt at every parameter value).
//!
//! The measurement-noise covariance R is the white-noise level of each logged channel
//! (second differences, [`white_noise_sigma`]); the process-noise intensities are estimated
//! with the terms (log-parameterized, a weak prior on each logarithm). The cost is the
//! innovations' maximum-likelihood cost with the innovation variances re-estimated every
//! iteration (the same Levenberg-Marquardt search as output error, sensitivities of the whole
//! filter, gain included, by forward differences).

use super::equation_error::TermPrior;
use super::output_error::{
    build, estimates, outputs_of, prior_indices, residual_rms, sandwich, search, start_values,
    with_params, LogData, OeConfig, OeError, OeResult, Outputs, ParamSet, Segment, BLOCK, NOUT,
};
use crate::dynamics::{
    quat_from_euler, rk4_step, Air, InitialCondition, Plant, Sample, State, StateVec, Surfaces,
};
use crate::ingest::FlightLog;
use crate::model::Aircraft;
use crate::numerics::diff::central_difference;
use crate::numerics::noise::white_noise_sigma;
use nalgebra::{SMatrix, SVector, Vector3};

/// Filter states: u, v, w (m/s, air-relative, body), phi, theta (rad), p, q, r (rad/s, body
/// rates), p_g, q_g, r_g (rad/s, rotational gusts).
const NZ: usize = 11;
type Z = SVector<f64, NZ>;
type Gain = SMatrix<f64, NZ, NOUT>;

/// The states process noise drives, as reported.
pub const NOISE_STATES: [&str; 6] = ["u", "v", "w", "p_g", "q_g", "r_g"];

/// Index in the filter state of each of [`NOISE_STATES`].
const NOISE_INDEX: [usize; 6] = [0, 1, 2, 8, 9, 10];

/// Coupling of the pitch gust to the vertical gust (1: the Dryden frozen-field relation;
/// estimated), reported after the intensities.
pub const COUPLINGS: [&str; 1] = ["k_q_g"];

/// Starting value and 1-sigma of the weak prior on the coupling: no coupling, so that the
/// data alone give its sign.
const COUPLING_PRIOR: (f64, f64) = (0.0, 3.0);

/// The roll gust's break frequency is estimated as a multiple of the Dryden one (its natural
/// logarithm, weak prior 0 +- 3), reported under this name after the coupling: on
/// turbulent.csv the roll derivatives are 13-27% low with the Dryden break, 6-14% high with a
/// quarter of it, and 1-11% off with the estimate (0.35).
pub const ROLL_GUST_BREAK: &str = "p_g_break";

/// 1-sigma of the weak prior on the logarithm of the roll gust's break multiple.
const ROLL_GUST_BREAK_PRIOR_SIGMA: f64 = 3.0;

/// Index of the first rotational gust state.
const GUST: usize = 8;

/// Dryden break frequencies of the rotational gusts over V / b (MIL-F-8785C): p_g and q_g
/// pi V / (4 b), r_g pi V / (3 b).
const GUST_BREAK: [f64; 3] = [
    std::f64::consts::PI / 4.0,
    std::f64::consts::PI / 4.0,
    std::f64::consts::PI / 3.0,
];

/// Starting process-noise intensity of every driven state (m/s or rad/s, per sqrt(s)).
const NOISE_START: f64 = 0.1;

/// 1-sigma of the weak prior on each process-noise intensity's natural logarithm, centred on
/// [`NOISE_START`]: it only keeps the intensity of a state with no process noise finite.
const NOISE_PRIOR_SIGMA: f64 = 3.0;

/// Smallest measurement-noise 1-sigma per output ([`super::output_error::OUTPUTS`] order:
/// m/s, rad, rad/s, m/s^2), so that a noise-free channel is not trusted infinitely.
const MEASUREMENT_FLOOR: [f64; NOUT] = [
    0.01, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-3,
];

/// Angle outputs (differenced wrapped by the noise estimate): alpha, beta, phi, theta.
const ANGLE_OUTPUTS: [usize; 4] = [1, 2, 6, 7];

/// Riccati iterations at most, and the relative change that ends them.
const RICCATI_ITERATIONS: usize = 5000;
const RICCATI_TOLERANCE: f64 = 1e-12;

/// Relative step of the central differences that linearize the one-sample map.
const LINEARIZATION_STEP: f64 = 1e-6;

/// The air of filter state `z`: still, with its rotational gusts.
fn air_of(z: &Z) -> Air {
    Air {
        gust_rates: Vector3::new(z[GUST], z[GUST + 1], z[GUST + 2]),
        ..Air::default()
    }
}

/// The plant state of filter state `z` at altitude `alt` (heading 0, over the origin).
fn to_plant(z: &Z, alt: f64) -> StateVec {
    State {
        pos: Vector3::new(0.0, 0.0, -alt),
        vel: Vector3::new(z[0], z[1], z[2]),
        quat: quat_from_euler(z[3], z[4], 0.0),
        omega: Vector3::new(z[5], z[6], z[7]),
    }
    .to_vec()
}

/// The filter state of plant state `x` with rotational gusts `gust`.
fn from_plant(x: &StateVec, gust: [f64; 3]) -> Z {
    let s = State::from_vec(x);
    let [phi, theta, _] = s.euler();
    Z::from([
        s.vel.x, s.vel.y, s.vel.z, phi, theta, s.omega.x, s.omega.y, s.omega.z, gust[0], gust[1],
        gust[2],
    ])
}

/// The filter state of a flight condition (air-relative V, alpha, beta; no gusts).
fn of_condition(c: &InitialCondition) -> Z {
    from_plant(&c.state(Vector3::zeros()).to_vec(), [0.0; 3])
}

/// One sample of the filter's plant: the surfaces of its substeps (each of length `h`), the
/// altitude (density) and the rotational gusts' break frequencies (over V / b).
struct Step<'a> {
    plant: &'a Plant,
    surfaces: &'a [Surfaces],
    h: f64,
    alt: f64,
    breaks: &'a [f64; 3],
}

impl Step<'_> {
    /// One sample ahead from `z`: RK4 over the substeps with the gusts held, then the gusts
    /// decayed over the sample at their break frequencies.
    fn next(&self, z: &Z) -> Z {
        let air = air_of(z);
        let mut x = to_plant(z, self.alt);
        for s in self.surfaces {
            x = rk4_step(self.plant, &x, s, &air, self.h);
        }
        let dt = self.h * self.surfaces.len() as f64;
        let v = x.fixed_rows::<3>(crate::dynamics::ix::U).norm();
        let b = self.plant.geometry.b;
        let decay = self.breaks.map(|k| (-k * v / b * dt).exp());
        from_plant(&x, std::array::from_fn(|i| z[GUST + i] * decay[i]))
    }

    /// The one-sample map and the outputs (with the last substep's surfaces) linearized
    /// about `z` (central differences).
    fn linearize(&self, z: &Z) -> (SMatrix<f64, NZ, NZ>, SMatrix<f64, NOUT, NZ>) {
        let last = self.surfaces[self.surfaces.len() - 1];
        let mut a = SMatrix::<f64, NZ, NZ>::zeros();
        let mut c = SMatrix::<f64, NOUT, NZ>::zeros();
        let output = |z: &Z| SVector::<f64, NOUT>::from(predicted(self.plant, z, &last, self.alt));
        for j in 0..NZ {
            let d = LINEARIZATION_STEP * z[j].abs().max(1.0);
            a.set_column(j, &central_difference(|z: &Z| self.next(z), z, j, d));
            c.set_column(j, &central_difference(output, z, j, d));
        }
        (a, c)
    }
}

/// The outputs the plant predicts at filter state `z` with surfaces `s`.
fn predicted(plant: &Plant, z: &Z, s: &Surfaces, alt: f64) -> Outputs {
    outputs_of(&Sample::of(plant, 0.0, &to_plant(z, alt), s, &air_of(z)))
}

/// The process-noise covariance per sample `dt` of the noise parameters (the intensities'
/// logarithms in [`NOISE_STATES`] order, then the couplings [`COUPLINGS`]) for span `b`.
/// The frozen-field relation of the Dryden model makes the pitch gust the gradient of the
/// vertical gust along the fuselage, q_g = -(dw_g/dt) / V lowpassed at its break frequency
/// pi V / 4b; the filter's w noise is -dw_g/dt, so it also drives q_g, with gain
/// k_q pi / (4b), k_q estimated (1 is the relation; the sign and size of the turbulence
/// frame's axes are the data's to say). On turbulent.csv k_q comes out 0.69 and takes the
/// pitch damping from 25% to 0.2% off. The same coupling of r_g to the lateral gust makes
/// the roll derivatives worse there (Cl_p 25% instead of 13% off, k_r -0.66) and is left
/// out.
fn process_noise(noise: &[f64], b: f64, dt: f64) -> SMatrix<f64, NZ, NZ> {
    let mut q = SMatrix::<f64, NZ, NZ>::zeros();
    let (ln_sigma, k) = noise.split_at(NOISE_STATES.len());
    for (j, (&i, l)) in NOISE_INDEX.iter().zip(ln_sigma).enumerate() {
        let mut g = SVector::<f64, NZ>::zeros();
        g[i] = 1.0;
        if j == 2 {
            g[GUST + 1] = k[0] * GUST_BREAK[1] / b;
        }
        q += g * g.transpose() * (l.exp().powi(2) * dt);
    }
    q
}

/// The steady-state Kalman gain K = P C^T S^-1 of the discrete Riccati equation
/// P = A (P - P C^T S^-1 C P) A^T + Q, S = C P C^T + R, for Q per sample and diagonal R;
/// None when the iteration does not settle to finite values.
fn steady_gain(
    a: &SMatrix<f64, NZ, NZ>,
    c: &SMatrix<f64, NOUT, NZ>,
    qm: SMatrix<f64, NZ, NZ>,
    r: &Outputs,
) -> Option<Gain> {
    let rm = SMatrix::<f64, NOUT, NOUT>::from_diagonal(&SVector::from(*r));
    let mut p = qm;
    for _ in 0..RICCATI_ITERATIONS {
        let s = c * p * c.transpose() + rm;
        let k = p * c.transpose() * s.try_inverse()?;
        let next = a * (p - k * c * p) * a.transpose() + qm;
        let next = 0.5 * (next + next.transpose());
        let change = (next - p).abs().max();
        p = next;
        if !change.is_finite() {
            return None;
        }
        if change <= RICCATI_TOLERANCE * p.abs().max().max(1e-300) {
            break;
        }
    }
    let s = c * p * c.transpose() + rm;
    let k = p * c.transpose() * s.try_inverse()?;
    k.iter().all(|v| v.is_finite()).then_some(k)
}

/// What the filter needs of one log besides [`LogData`]: the measurement-noise variances,
/// the mean flight condition it is linearized about, and its surfaces.
struct FilterLog {
    r: Outputs,
    reference: Z,
    reference_surfaces: Vec<Surfaces>,
    reference_alt: f64,
}

impl FilterLog {
    fn of(d: &LogData, substeps: usize) -> FilterLog {
        let n = d.z.len() as f64;
        let r = std::array::from_fn(|k| {
            let y: Vec<f64> = d.z.iter().map(|z| z[k]).collect();
            let s = white_noise_sigma(&y, ANGLE_OUTPUTS.contains(&k)).unwrap_or(0.0);
            s.max(MEASUREMENT_FLOOR[k]).powi(2)
        });
        let mean = |k: usize| d.z.iter().map(|z| z[k]).sum::<f64>() / n;
        let condition = InitialCondition {
            v: mean(0),
            alpha: mean(1),
            beta: mean(2),
            phi: mean(6),
            theta: mean(7),
            p: 0.0,
            q: 0.0,
            r: 0.0,
            ..d.start
        };
        let m = d.surfaces.len() as f64;
        let sum = d.surfaces.iter().fold([0.0; 4], |acc, s| {
            [
                acc[0] + s.de_l,
                acc[1] + s.de_r,
                acc[2] + s.dr,
                acc[3] + s.thr,
            ]
        });
        let mean_surface = Surfaces {
            de_l: sum[0] / m,
            de_r: sum[1] / m,
            dr: sum[2] / m,
            thr: sum[3] / m,
        };
        FilterLog {
            r,
            reference: of_condition(&condition),
            reference_surfaces: vec![mean_surface; substeps],
            reference_alt: d.alt.iter().sum::<f64>() / d.alt.len() as f64,
        }
    }
}

/// The noise parameters' count: the intensities' logarithms ([`NOISE_STATES`]), the
/// couplings ([`COUPLINGS`]) and the logarithm of the roll gust's break multiple.
const NOISE_PARAMS: usize = NOISE_STATES.len() + COUPLINGS.len() + 1;

/// The filter's process noise: what [`fit`] estimates besides the terms, and what a filter
/// run with a given model needs ([`predictions`], [`fit`] with it held).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessNoise {
    /// [`NOISE_PARAMS`] values in the order of the type's documentation.
    theta: [f64; NOISE_PARAMS],
}

impl Default for ProcessNoise {
    /// Where the estimate starts, which is also the centre of its weak priors.
    fn default() -> ProcessNoise {
        ProcessNoise::start()
    }
}

impl ProcessNoise {
    /// Where the estimate starts, which is also the centre of its weak priors.
    fn start() -> ProcessNoise {
        let mut theta = [NOISE_START.ln(); NOISE_PARAMS];
        let nn = NOISE_STATES.len();
        theta[nn..nn + COUPLINGS.len()].fill(COUPLING_PRIOR.0);
        theta[NOISE_PARAMS - 1] = 0.0;
        ProcessNoise { theta }
    }

    /// The weak priors (index from `offset`, centre, 1-sigma) on the noise parameters.
    fn priors(offset: usize) -> Vec<(usize, f64, f64)> {
        let nn = NOISE_STATES.len();
        let centre = ProcessNoise::start().theta;
        (0..NOISE_PARAMS)
            .map(|j| {
                let sigma = match j {
                    j if j < nn => NOISE_PRIOR_SIGMA,
                    j if j < nn + COUPLINGS.len() => COUPLING_PRIOR.1,
                    _ => ROLL_GUST_BREAK_PRIOR_SIGMA,
                };
                (offset + j, centre[j], sigma)
            })
            .collect()
    }

    /// The noise as reported: each driven state's 1-sigma intensity (its unit per sqrt(s)),
    /// the couplings, and the roll gust's break multiple.
    pub fn named(&self) -> Vec<(String, f64)> {
        let nn = NOISE_STATES.len();
        let th = &self.theta;
        NOISE_STATES
            .iter()
            .zip(&th[..nn])
            .map(|(s, l)| (s.to_string(), l.exp()))
            .chain(
                COUPLINGS
                    .iter()
                    .zip(&th[nn..nn + COUPLINGS.len()])
                    .map(|(s, k)| (s.to_string(), *k)),
            )
            .chain(std::iter::once((
                ROLL_GUST_BREAK.to_string(),
                th[NOISE_PARAMS - 1].exp(),
            )))
            .collect()
    }

    /// The break frequencies over V / b of the rotational gusts.
    fn breaks(&self) -> [f64; 3] {
        let mut breaks = GUST_BREAK;
        breaks[0] *= self.theta[NOISE_PARAMS - 1].exp();
        breaks
    }
}

/// The filter over one log with `plant` and `noise`: the predicted outputs at samples 1..n
/// (the innovations are the measured minus these); the gain is zero where the Riccati
/// equation does not settle (the filter is then output error over the whole log, and its
/// cost shows it).
fn filter_log(
    plant: &Plant,
    d: &LogData,
    f: &FilterLog,
    noise: &ProcessNoise,
    substeps: usize,
) -> Vec<Outputs> {
    let n = d.t.len();
    let dt = (d.t[n - 1] - d.t[0]) / (n - 1) as f64;
    let h = dt / substeps as f64;
    let q = process_noise(&noise.theta, plant.geometry.b, dt);
    let breaks = noise.breaks();
    let (a, c) = Step {
        plant,
        surfaces: &f.reference_surfaces,
        h,
        alt: f.reference_alt,
        breaks: &breaks,
    }
    .linearize(&f.reference);
    let k = steady_gain(&a, &c, q, &f.r).unwrap_or_else(Gain::zeros);
    let mut z = of_condition(&d.start);
    let mut out = Vec::with_capacity(n - 1);
    for i in 1..n {
        let surfaces = &d.surfaces[(i - 1) * substeps..i * substeps];
        let step = Step {
            plant,
            surfaces,
            h,
            alt: d.alt[i - 1],
            breaks: &breaks,
        };
        let prior = step.next(&z);
        let y = predicted(plant, &prior, &surfaces[substeps - 1], d.alt[i]);
        let nu = SVector::<f64, NOUT>::from_fn(|k, _| d.z[i][k] - y[k]);
        z = prior + k * nu;
        if !z.iter().all(|v| v.is_finite()) {
            z = of_condition(&d.start);
        }
        out.push(y);
    }
    out
}

/// The logs as the filter reads them.
struct Filtered {
    data: Vec<LogData>,
    filters: Vec<FilterLog>,
}

impl Filtered {
    fn of(logs: &[FlightLog], start: &Aircraft, cfg: &OeConfig) -> Result<Filtered, OeError> {
        let (data, _) = build(logs, start.actuators, cfg)?;
        let filters = data
            .iter()
            .map(|d| FilterLog::of(d, cfg.substeps))
            .collect();
        Ok(Filtered { data, filters })
    }

    /// The predicted outputs at samples 1..n of every log, one log after another.
    fn run(&self, plant: &Plant, noise: &ProcessNoise, substeps: usize) -> Vec<Outputs> {
        self.data
            .iter()
            .zip(&self.filters)
            .flat_map(|(d, f)| filter_log(plant, d, f, noise, substeps))
            .collect()
    }
}

/// The one-sample-ahead predictions of `ac`'s filter with `noise` along every log: per log,
/// one output vector ([`super::output_error::OUTPUTS`] order, SI) per sample, the first the
/// outputs of the log's smoothed start (what the filter starts from). This is the model's
/// prediction when the gusts it cannot foresee are carried by the filter: where it departs
/// from the log, the model is wrong, not the air.
pub fn predictions(
    ac: &Aircraft,
    logs: &[FlightLog],
    noise: &ProcessNoise,
    cfg: &OeConfig,
) -> Result<Vec<Vec<[f64; NOUT]>>, OeError> {
    let fl = Filtered::of(logs, ac, cfg)?;
    let plant = Plant::new(ac, cfg.atmosphere);
    Ok(fl
        .data
        .iter()
        .zip(&fl.filters)
        .map(|(d, f)| {
            let z0 = of_condition(&d.start);
            let first = predicted(&plant, &z0, &d.surfaces[0], d.alt[0]);
            std::iter::once(first)
                .chain(filter_log(&plant, d, f, noise, cfg.substeps))
                .collect()
        })
        .collect())
}

/// The filter-error estimate of `params` (and of the process noise) from `start`, as
/// [`super::output_error::output_error`] takes them; `priors` enter the cost the same way.
/// The result's `segments` is the number of logs, `process_noise` the estimated intensities.
pub fn filter_error(
    start: &Aircraft,
    logs: &[FlightLog],
    params: &ParamSet,
    priors: &[TermPrior],
    cfg: &OeConfig,
) -> Result<OeResult, OeError> {
    fit(
        start,
        logs,
        params,
        priors,
        cfg,
        Noise::Estimate(ProcessNoise::start()),
    )
    .map(|(r, _)| r)
}

/// The process noise of `ac`'s filter along `logs` (maximum likelihood with the model's terms
/// held, from `from`): what [`predictions`] needs to judge the model in turbulence.
pub fn estimate_noise(
    ac: &Aircraft,
    logs: &[FlightLog],
    cfg: &OeConfig,
    from: &ProcessNoise,
) -> Result<ProcessNoise, OeError> {
    fit(ac, logs, &Vec::new(), &[], cfg, Noise::Estimate(*from)).map(|(_, n)| n)
}

/// How [`fit`] treats the process noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Noise {
    /// Estimated with the terms, starting from this value (the weak priors stay centred on
    /// the default start).
    Estimate(ProcessNoise),
    /// Held at this value: only the terms are estimated.
    Hold(ProcessNoise),
}

/// [`filter_error`] with the process noise as `noise` says; also returns the noise the
/// filter ended with.
pub fn fit(
    start: &Aircraft,
    logs: &[FlightLog],
    params: &ParamSet,
    priors: &[TermPrior],
    cfg: &OeConfig,
    noise: Noise,
) -> Result<(OeResult, ProcessNoise), OeError> {
    let fl = Filtered::of(logs, start, cfg)?;
    let np = params.len();
    let mut prior = prior_indices(params, priors);
    let mut theta = start_values(start, params);
    if let Noise::Estimate(from) = noise {
        prior.extend(ProcessNoise::priors(np));
        theta.extend(from.theta);
    }
    let noise_of = |th: &[f64]| match noise {
        Noise::Hold(n) => n,
        Noise::Estimate(_) => ProcessNoise {
            theta: std::array::from_fn(|j| th[np + j]),
        },
    };
    let run = |th: &[f64]| -> Vec<Outputs> {
        let plant = Plant::new(&with_params(start, params, &th[..np]), cfg.atmosphere);
        fl.run(&plant, &noise_of(th), cfg.substeps)
    };
    let measured: Vec<Outputs> = fl
        .data
        .iter()
        .flat_map(|d| d.z[1..].iter().copied())
        .collect();
    let fitted = search(&run, &measured, &prior, theta, cfg);
    let blocks: Vec<Segment> = fl
        .data
        .iter()
        .enumerate()
        .map(|(log, d)| Segment {
            log,
            i0: 0,
            i1: d.t.len() - 1,
            init: d.start,
        })
        .collect();
    let (sig, correlation) = sandwich(
        &fitted.info,
        &fitted.sens,
        &fitted.r,
        &fitted.w,
        &blocks,
        &prior,
        BLOCK,
    );
    let aero = &fitted.theta[..np];
    let final_noise = noise_of(&fitted.theta);
    let result = OeResult {
        aircraft: with_params(start, params, aero),
        estimates: estimates(params, aero, &sig[..np]),
        correlation: correlation.view((0, 0), (np, np)).into_owned(),
        iterations: fitted.iterations,
        costs: fitted.costs,
        residual_rms: residual_rms(&fitted.w),
        segments: fl.data.len(),
        process_noise: final_noise.named(),
    };
    Ok((result, final_noise))
}
