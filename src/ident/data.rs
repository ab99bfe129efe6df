//! From a flight log to what equation-error regression needs: smoothed states, their time
//! derivatives, the regressors of conventions.md and the measured non-dimensional
//! coefficients (all six).
//!
//! Forces: the aerodynamic force is the measured specific force times the mass, minus the
//! model's propulsion force (thrust along its thrust line, [`crate::dynamics::Thruster`]); CL
//! and CD come from the body-axis force by the stability-axis rotation of conventions.md (CL =
//! X sin(alpha) - Z cos(alpha), CD = -X cos(alpha) - Z sin(alpha), with X, Z the body forces
//! over qbar S). Moments: J omega_dot + omega x J omega (thesis eqs. 3.25-3.30), with
//! omega_dot from the smoothed differentiation of p, q, r, minus the propulsion's moment
//! (thrust-line offset, motor torque, rotor gyroscopics).

use super::smooth::{fourier, savitzky_golay, Smoothed};
use crate::controls::{Between, ControlSchedule, Surfaces};
use crate::dynamics::{ActuatorModel, Thruster};
use crate::environment::atmosphere::Atmosphere;
use crate::ingest::FlightLog;
use crate::model::{Aircraft, Monomial, Regressor};
use std::sync::Arc;

/// How measured signals are smoothed and differentiated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Smoother {
    /// Global Fourier smoothing with a data-chosen cutoff (see [`super::smooth`]).
    Fourier,
    /// Savitzky-Golay: polynomial order and half-width in samples.
    SavitzkyGolay {
        /// Polynomial order (2 or more).
        order: usize,
        /// Half-width h of the window of 2h + 1 samples.
        half: usize,
    },
    /// No smoothing; derivatives by central differences.
    Raw,
}

impl Smoother {
    /// [`Smoother::apply`], asking for the derivative only when `derivative` is set (the
    /// Fourier smoother then saves a transform and leaves `Smoothed::derivative` empty).
    pub fn apply_with(&self, x: &[f64], dt: f64, derivative: bool) -> Smoothed {
        match *self {
            Smoother::Fourier => super::smooth::fourier_with(x, dt, derivative),
            _ => self.apply(x, dt),
        }
    }

    /// Smooths the evenly sampled signal `x` (sample interval `dt`, s) and differentiates it (units
    /// of x per second); Raw keeps the samples and takes central differences (one-sided at the ends).
    pub fn apply(&self, x: &[f64], dt: f64) -> Smoothed {
        match *self {
            Smoother::Fourier => fourier(x, dt),
            Smoother::SavitzkyGolay { order, half } => savitzky_golay(x, dt, order, half),
            Smoother::Raw => {
                let n = x.len();
                let d: Vec<f64> = (0..n)
                    .map(|i| {
                        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
                        if b > a {
                            (x[b] - x[a]) / ((b - a) as f64 * dt)
                        } else {
                            0.0
                        }
                    })
                    .collect();
                Smoothed {
                    value: x.to_vec(),
                    derivative: d,
                    cutoff_hz: f64::NAN,
                    noise_sigma: f64::NAN,
                }
            }
        }
    }
}

/// How the logged surfaces are turned into the positions the aerodynamics saw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputModel {
    /// Reconstruction between samples (see [`Between`]).
    pub between: Between,
    /// Pass the reconstruction through the model's `[actuators]` (delay, limits, lag, rate
    /// limit): the logged surfaces are commands, not positions.
    pub actuators: bool,
}

impl Default for InputModel {
    fn default() -> Self {
        InputModel {
            between: Between::Linear,
            actuators: false,
        }
    }
}

impl InputModel {
    /// The input model for a reconstruction asked for by name: linear interpolation is taken
    /// as the surface positions themselves; hold and "each sample ends its interval" go through
    /// the model's actuators when it has a rate limit (what turns held commands into motion).
    pub fn asked(between: Between, aircraft: &Aircraft) -> InputModel {
        let actuators = between != Between::Linear && aircraft.actuators.rate_limit.is_some();
        InputModel { between, actuators }
    }
}

/// Substeps per sample for rebuilding the surface motion.
const SUBSTEPS: usize = 20;

/// The surface regressors de_sym, de_asy, dr and thr (conventions.md: de_sym = (de_l + de_r)/2,
/// de_asy = (de_l - de_r)/2) as the equation-error regressors see them: the rebuilt
/// continuous signal at each sample instant (the force equations'), and its mean over one
/// sample interval centred on each sample (the moment equations': the window a smoothed
/// derivative of the states looks through). Returns (at the samples, averaged).
pub fn surface_regressors(
    ac: &Aircraft,
    log: &FlightLog,
    input: InputModel,
) -> ([Column; 4], [Vec<f64>; 4]) {
    if !input.actuators {
        return surface_regressors_direct(log, input.between);
    }
    let t = log.t();
    let n = t.len();
    // The log's own columns: its time was checked at reading, and missing surface values
    // come out as NaN regressors, which preparing refuses naming their lines.
    let col = |c: &str| match log.table.shared(c) {
        Some(s) => s,
        None => unreachable!("flight logs carry the time and control columns"),
    };
    let mut sched = ControlSchedule::new(col("t"), col("de_l"), col("de_r"), col("dr"), col("thr"));
    sched.between = input.between;
    let dt = (t[n - 1] - t[0]) / (n - 1).max(1) as f64;
    let h = dt / SUBSTEPS as f64;
    // Fine grid from t0 - dt/2 to t_end + dt/2, midpoints of substeps; per sample the sum over
    // its interval's substeps, and the position at the sample instant exactly: the actuator
    // state at the end of the substep that ends at t_k.
    let start = t[0] - 0.5 * dt;
    let mut act = HeldActuator::new(ActuatorModel::new(ac.actuators, start, sched.at(start)));
    let mut at_sample = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let mut mean = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    for k in 0..n {
        let tm = |j: usize| start + ((k * SUBSTEPS + j) as f64 + 0.5) * h;
        let mut sum = [0.0; 4];
        let mut jj = 0;
        while jj < SUBSTEPS {
            let v = act.step(&mut sched, tm(jj), h);
            // The substeps a settled actuator spends on this command add its positions once
            // each: counted, not stepped.
            let end = act.settled_until(jj, tm);
            for (a, b) in sum.iter_mut().zip(v) {
                *a += (end - jj) as f64 * b;
            }
            if (jj..end).contains(&(SUBSTEPS / 2 - 1)) {
                for (c, b) in at_sample.iter_mut().zip(v) {
                    c[k] = b;
                }
            }
            jj = end;
        }
        for (c, a) in mean.iter_mut().zip(sum) {
            c[k] = a / SUBSTEPS as f64;
        }
    }
    (at_sample.map(Arc::new), mean)
}

/// The actuators driven by a schedule substep after substep, as the surface regressors see
/// them (de_sym, de_asy, dr, thr). A held command (hold or next) is looked up only when it
/// switches, and a settled actuator on an unchanged command is not stepped: it stays where it
/// is (most substeps of a held command), so its substeps until the next switch are counted
/// rather than stepped, the same positions as stepping every substep (the interval means
/// differ from a substep-by-substep sum by rounding alone).
struct HeldActuator {
    act: ActuatorModel,
    /// The command in force and the time it holds until (−inf: look it up every substep).
    cmd: Surfaces,
    until: f64,
    /// The actuator stands still on `cmd`.
    settled: bool,
    /// The regressors of the current positions.
    v: [f64; 4],
}

impl HeldActuator {
    fn new(act: ActuatorModel) -> HeldActuator {
        let v = Self::split(act.position());
        HeldActuator {
            act,
            cmd: Surfaces::default(),
            until: f64::NEG_INFINITY,
            settled: false,
            v,
        }
    }

    fn split(s: Surfaces) -> [f64; 4] {
        [s.de_sym(), s.de_asy(), s.dr, s.thr]
    }

    /// Advances over the substep of length `h` whose midpoint is `tm` (increasing).
    fn step(&mut self, sched: &mut ControlSchedule, tm: f64, h: f64) -> [f64; 4] {
        if self.until.is_nan() || tm >= self.until {
            (self.cmd, self.until) = match sched.held(tm) {
                Some(held) => held,
                None => (sched.at(tm), f64::NEG_INFINITY),
            };
            self.settled = false;
        }
        if !self.settled {
            self.settled = self.act.settled_on(self.cmd);
            if !self.settled {
                self.v = Self::split(self.act.step(tm, self.cmd, h));
            }
        }
        self.v
    }

    /// After [`HeldActuator::step`] at substep `j` of a sample's interval (substep midpoints
    /// `tm`), the substep before which the state stays as it is: past `j` only when the
    /// actuator is settled, up to the first substep at or after the command's switch (at most
    /// [`SUBSTEPS`]).
    fn settled_until(&self, j: usize, tm: impl Fn(usize) -> f64) -> usize {
        let first = j + 1;
        if !self.settled || self.until.is_nan() || self.until <= tm(j) {
            return first;
        }
        let after = |i: usize| tm(i) >= self.until;
        // The estimate from the substep length, then corrected by the same comparison the
        // step makes.
        let h = tm(first) - tm(j);
        let guess = ((self.until - tm(j)) / h).ceil();
        let mut end = if guess.is_finite() {
            (j as f64 + guess).clamp(first as f64, SUBSTEPS as f64) as usize
        } else {
            SUBSTEPS
        };
        while end > first && after(end - 1) {
            end -= 1;
        }
        while end < SUBSTEPS && !after(end) {
            end += 1;
        }
        end
    }
}

/// The same without an actuator model, in closed form: the mean over [t_k - dt/2, t_k + dt/2]
/// of the rebuilt signal is (s_k-1 + 6 s_k + s_k+1) / 8 for linear interpolation,
/// (s_k-1 + s_k) / 2 for hold and (s_k + s_k+1) / 2 for each-sample-ends-its-interval
/// (evenly spaced samples; the ends use the nearest values). The four columns in parallel;
/// dr and thr at the samples are the log's own columns, shared.
fn surface_regressors_direct(log: &FlightLog, between: Between) -> ([Column; 4], [Vec<f64>; 4]) {
    use rayon::prelude::*;
    let (l, r) = (log.col("de_l"), log.col("de_r"));
    let logged = |c: &str| match log.table.shared(c) {
        Some(s) => s,
        None => unreachable!("flight logs carry the control columns"),
    };
    let column = |c: usize| -> (Column, Vec<f64>) {
        let s: Column = match c {
            0 => Arc::new(l.iter().zip(r).map(|(a, b)| 0.5 * (a + b)).collect()),
            1 => Arc::new(l.iter().zip(r).map(|(a, b)| 0.5 * (a - b)).collect()),
            2 => logged("dr"),
            _ => logged("thr"),
        };
        let m = interval_means(&s, between);
        (s, m)
    };
    let cols: Vec<(Column, Vec<f64>)> = (0..4).into_par_iter().map(column).collect();
    let mut at = cols.into_iter();
    let mut next = || at.next().expect("four columns");
    let [a, b, c, d] = [next(), next(), next(), next()];
    ([a.0, b.0, c.0, d.0], [a.1, b.1, c.1, d.1])
}

/// Means of the rebuilt signal `s` over one sample interval centred on each sample (see
/// [`surface_regressors_direct`]).
fn interval_means(s: &[f64], between: Between) -> Vec<f64> {
    let n = s.len();
    let mean = |a: f64, x: f64, b: f64| match between {
        Between::Linear => (a + 6.0 * x + b) / 8.0,
        Between::Hold => 0.5 * (a + x),
        Between::Next => 0.5 * (x + b),
    };
    if n < 2 {
        return s.to_vec();
    }
    // Interior by windows (the compiler vectorizes the match-free loop), the ends apart.
    let mut out = Vec::with_capacity(n);
    out.push(mean(s[0], s[0], s[1]));
    match between {
        Between::Linear => out.extend(s.windows(3).map(|w| (w[0] + 6.0 * w[1] + w[2]) / 8.0)),
        Between::Hold => out.extend(s.windows(2).take(n - 2).map(|w| 0.5 * (w[0] + w[1]))),
        Between::Next => out.extend(s[1..].windows(2).take(n - 2).map(|w| 0.5 * (w[0] + w[1]))),
    }
    out.push(mean(s[n - 2], s[n - 1], s[n - 1]));
    out
}

/// Rows per chunk of the parallel checks over the samples.
const CHECK_CHUNK: usize = 1 << 14;

/// The first i (1 <= i < t.len()) where the step t[i] - t[i-1] is more than 1% off `dt`.
/// Chunks in parallel, each tested by one pass without early exit (no per-sample bookkeeping
/// of a parallel search, which cost more than the test) and searched only if it fails.
pub(crate) fn first_uneven_step(t: &[f64], dt: f64) -> Option<usize> {
    use rayon::prelude::*;
    let off = |a: f64, b: f64| ((b - a) - dt).abs() > 0.01 * dt;
    (0..t.len().div_ceil(CHECK_CHUNK))
        .into_par_iter()
        .find_map_first(|c| {
            let (s, e) = (
                (c * CHECK_CHUNK).max(1),
                ((c + 1) * CHECK_CHUNK).min(t.len()),
            );
            let steps = t.get(s - 1..e)?.windows(2);
            if steps.clone().fold(false, |a, w| a | off(w[0], w[1])) {
                steps.clone().position(|w| off(w[0], w[1])).map(|k| s + k)
            } else {
                None
            }
        })
}

/// Whether `test` holds for every value of `v` (chunks in parallel, each without early exit).
fn all_chunks(v: &[f64], test: impl Fn(f64) -> bool + Sync) -> bool {
    use rayon::prelude::*;
    v.par_chunks(CHECK_CHUNK)
        .all(|c| c.iter().fold(true, |a, &x| a & test(x)))
}

/// No NaN or infinity in `v` (x * 0 is 0 for finite x, NaN otherwise).
fn all_finite(v: &[f64]) -> bool {
    let mut acc = [0.0f64; 4];
    let four = v.chunks_exact(4);
    let tail = four.remainder().iter().fold(0.0, |a, x| a + x * 0.0);
    for c in four {
        for k in 0..4 {
            acc[k] += c[k] * 0.0;
        }
    }
    (acc[0] + acc[1] + acc[2] + acc[3] + tail) == 0.0
}

/// What smoothing found for one channel.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ChannelInfo {
    /// Channel name ("p", "q", "r", "alpha", "V", "beta").
    pub channel: String,
    /// Cutoff frequency (Hz) the data chose; NaN for the smoothers other than Fourier.
    pub cutoff_hz: f64,
    /// Estimated white-noise standard deviation of the logged channel (its units); NaN for the
    /// smoothers other than Fourier.
    pub noise_sigma: f64,
}

/// The optional regressors [`prepare_with`] makes. alpha_dot_hat costs alpha's derivative (a
/// third transform and two passes over the samples, ~10 ms of CPU per million samples), so it
/// is made only where a term or candidate uses it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wanted {
    /// Make alpha_dot_hat = alpha_dot c / (2V) (alpha differentiated by the smoother).
    pub alpha_dot: bool,
}

impl Wanted {
    /// Every regressor (for term searches over a candidate library).
    pub const ALL: Wanted = Wanted { alpha_dot: true };

    /// What `terms` use.
    pub fn of_terms<'a>(terms: impl IntoIterator<Item = &'a Monomial>) -> Wanted {
        Wanted {
            alpha_dot: terms.into_iter().any(|m| {
                m.factors()
                    .iter()
                    .any(|(r, _)| *r == Regressor::AlphaDotHat)
            }),
        }
    }

    /// What the aircraft's terms use.
    pub fn of(ac: &Aircraft) -> Wanted {
        Wanted::of_terms(ac.aero.iter().map(|t| &t.term))
    }

    /// Both sets.
    pub fn or(self, other: Wanted) -> Wanted {
        Wanted {
            alpha_dot: self.alpha_dot || other.alpha_dot,
        }
    }
}

/// A time history shared between the log it comes from and what is made of it (a column
/// used as logged is not copied).
pub type Column = Arc<Vec<f64>>;

/// Equation-error data of one log.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// Path of the log the data comes from (for error messages).
    pub source: String,
    /// Sample times (s), the log's own column.
    pub t: Column,
    /// Mean sample interval (s); the samples are evenly spaced.
    pub dt: f64,
    /// Regressor time histories for the force coefficients (CL, CD, CY), indexed by
    /// `Regressor::index`: surfaces at the sample instants, as the measured specific forces are.
    /// alpha_dot_hat is empty unless it was [`Wanted`] (read through [`Prepared::regressor`]).
    pub regressors: Vec<Column>,
    /// The surface regressors (de_sym, de_asy, dr, thr) of the moment coefficients (Cl, Cm,
    /// Cn): surfaces averaged over one sample interval, the window through which the smoothed
    /// angular acceleration sees them. Their other regressors are those of the forces.
    pub moment_surfaces: Vec<Vec<f64>>,
    /// Measured CL, CD, CY, Cl, Cm, Cn.
    pub coefficients: Vec<Vec<f64>>,
    /// Smoothed airspeed (m/s).
    pub v: Vec<f64>,
    /// What the smoother found for each smoothed channel (p, q, r, alpha, V, beta).
    pub channels: Vec<ChannelInfo>,
}

impl Prepared {
    /// Time history of regressor `r` as the fits of a force (`moment` false) or moment
    /// coefficient see it.
    pub fn column(&self, r: Regressor, moment: bool) -> &[f64] {
        let i = r.index();
        if moment && i >= FIRST_SURFACE {
            &self.moment_surfaces[i - FIRST_SURFACE]
        } else {
            self.regressor(i)
        }
    }

    /// The force equations' regressor of index `i` ([`Regressor::index`]). Panics if it was
    /// not made (alpha_dot_hat without [`Wanted::alpha_dot`]): a caller bug, not bad data.
    pub fn regressor(&self, i: usize) -> &[f64] {
        let c = self.regressors[i].as_slice();
        assert!(
            c.len() == self.t.len(),
            "{}: regressor {} was not prepared (ask prepare_with for it: Wanted)",
            self.source,
            Regressor::ALL[i].name()
        );
        c
    }
}

/// Index of the first surface regressor (de_sym, de_asy, dr, thr follow in that order).
pub const FIRST_SURFACE: usize = 6;

/// Why a log cannot be turned into equation-error data.
#[derive(Debug, thiserror::Error)]
pub enum PrepareError {
    /// The log `file` cannot be used: fewer than 20 samples, uneven spacing, missing or NaN values
    /// (first line named), or an air density it does not give and the atmosphere cannot.
    #[error("{file}: {reason}")]
    Log {
        /// Path of the log.
        file: String,
        /// What is wrong with it, in a sentence.
        reason: String,
    },
}

/// Channels that are smoothed (their noise would bias the fits as errors in the regressors),
/// and whether the regressors need their derivative (the angular accelerations; alpha_dot
/// when it is [`Wanted`]).
/// The accelerometers are the dependent variables of the force equations and are used as
/// measured: noise in the dependent variable costs variance, not bias, and the
/// coloured-residual sigmas account for it.
/// In report order; they are smoothed in the order of [`SCHEDULE`].
const SMOOTHED: [(&str, bool); 6] = [
    ("p", true),
    ("q", true),
    ("r", true),
    ("alpha", true),
    ("V", false),
    ("beta", false),
];

/// The order the channels are handed to the two threads (indices into [`SMOOTHED`]). The
/// parallel iterator gives each thread one half; the surfaces go to the thread that takes
/// the second half. p, q, r take three transforms (~32 ms per million samples here), alpha,
/// V and beta two (~22 ms, alpha three when alpha_dot is wanted), the surfaces ~17 ms: p, q,
/// alpha against r, V, beta and the surfaces is 87 against 94 ms, where p, q, r against
/// alpha, V, beta and the surfaces was 97 against 84.
const SCHEDULE: [usize; 6] = [0, 1, 3, 2, 4, 5];

/// Channels used as logged.
const AS_LOGGED: [&str; 7] = ["ax", "ay", "az", "de_l", "de_r", "dr", "thr"];

/// [`prepare_with`] the regressors the aircraft's own terms use.
pub fn prepare(
    ac: &Aircraft,
    log: &FlightLog,
    smoother: Smoother,
    input: InputModel,
    atmosphere: Atmosphere,
) -> Result<Prepared, PrepareError> {
    prepare_with(ac, log, smoother, input, atmosphere, Wanted::of(ac))
}

/// The smoothed channels ([`SMOOTHED`] order), smoothed in parallel (the channels are
/// independent; the surfaces are rebuilt meanwhile) after the transform tables of this length
/// are built once; and the surface regressors at the samples and over their intervals.
#[allow(clippy::type_complexity)]
fn smooth_channels(
    ac: &Aircraft,
    log: &FlightLog,
    smoother: Smoother,
    input: InputModel,
    dt: f64,
    wanted: Wanted,
) -> ([Smoothed; 6], ([Column; 4], [Vec<f64>; 4])) {
    rayon::join(
        || smooth_all(log, smoother, dt, wanted),
        || surface_regressors(ac, log, input),
    )
}

/// The [`SMOOTHED`] channels of `log` (sample step `dt`), in parallel in [`SCHEDULE`] order,
/// returned in [`SMOOTHED`] order.
fn smooth_all(log: &FlightLog, smoother: Smoother, dt: f64, wanted: Wanted) -> [Smoothed; 6] {
    use rayon::prelude::*;
    if smoother == Smoother::Fourier {
        super::smooth::prepare_length(log.len());
    }
    let smoothed: Vec<Smoothed> = SCHEDULE
        .par_iter()
        .map(|&i| {
            let (name, d) = SMOOTHED[i];
            let d = d && (name != "alpha" || wanted.alpha_dot);
            smoother.apply_with(log.col(name), dt, d)
        })
        .collect();
    // Back to report order.
    let mut slots: [Option<Smoothed>; 6] = Default::default();
    for (&i, sm) in SCHEDULE.iter().zip(smoothed) {
        slots[i] = Some(sm);
    }
    slots.map(|s| s.unwrap_or_else(|| unreachable!("SCHEDULE covers SMOOTHED")))
}

/// Air density at each sample (kg/m^3): the log's rho where it is finite and positive, else
/// the atmosphere's at the altitude (h, or -d).
fn air_density(
    log: &FlightLog,
    atmosphere: Atmosphere,
) -> Result<std::borrow::Cow<'_, [f64]>, String> {
    use rayon::prelude::*;
    if let Some(rho) = log.table.get("rho") {
        if all_chunks(rho, |x| x.is_finite() & (x > 0.0)) {
            return Ok(rho.into());
        }
    }
    let h: Vec<f64> = match (log.table.get("h"), log.table.get("d")) {
        (Some(h), _) if h.iter().all(|x| x.is_finite()) => h.to_vec(),
        (_, Some(d)) if d.iter().all(|x| x.is_finite()) => d.iter().map(|d| -d).collect(),
        _ => return Err(match log.table.get("rho") {
            Some(rho) => {
                let bad = rho
                    .iter()
                    .position(|x| !(x.is_finite() && *x > 0.0))
                    .unwrap_or(0);
                format!(
                        "needs air density: rho is missing or not positive at line {} (and h or d, which would give it by the standard atmosphere, is not complete either)",
                        bad + 2
                    )
            }
            None => {
                "needs air density: a rho column, or altitude (h or d) for the standard atmosphere"
                    .into()
            }
        }),
    };
    Ok(h.par_iter()
        .map(|&h| atmosphere.density(h))
        .collect::<Vec<f64>>()
        .into())
}

/// The equation-error data of one log: smoothed states and derivatives, regressors (the
/// optional ones as `wanted`) and the six measured coefficients.
pub fn prepare_with(
    ac: &Aircraft,
    log: &FlightLog,
    smoother: Smoother,
    input: InputModel,
    atmosphere: Atmosphere,
    wanted: Wanted,
) -> Result<Prepared, PrepareError> {
    let dt = checked_step(log)?;
    let (smoothed, surfaces) = smooth_channels(ac, log, smoother, input, dt, wanted);
    prepare_from(ac, log, dt, smoothed, surfaces, atmosphere, wanted)
}

/// A log's channels smoothed as [`prepare_with`] smooths them ([`smooth_log`]), with the
/// checked sample step.
pub struct SmoothedLog {
    /// Sample step (s).
    dt: f64,
    /// The [`SMOOTHED`] channels, in that order.
    channels: [Smoothed; 6],
}

/// The channels of `log` smoothed as [`prepare_with`] smooths them, for several
/// [`prepare_smoothed`] calls (the candidates of an input choice) to share.
pub fn smooth_log(
    log: &FlightLog,
    smoother: Smoother,
    wanted: Wanted,
) -> Result<SmoothedLog, PrepareError> {
    let dt = checked_step(log)?;
    Ok(SmoothedLog {
        dt,
        channels: smooth_all(log, smoother, dt, wanted),
    })
}

/// [`prepare_with`] on the channels [`smooth_log`] smoothed (of this log, with the same
/// wanted regressors): the surfaces rebuilt as `input` says, the smoothing not repeated.
pub fn prepare_smoothed(
    ac: &Aircraft,
    log: &FlightLog,
    smoothed: &SmoothedLog,
    input: InputModel,
    atmosphere: Atmosphere,
    wanted: Wanted,
) -> Result<Prepared, PrepareError> {
    let surfaces = surface_regressors(ac, log, input);
    let channels = smoothed.channels.clone();
    prepare_from(ac, log, smoothed.dt, channels, surfaces, atmosphere, wanted)
}

/// The sample step of a log that can be prepared: at least 20 samples, evenly spaced.
fn checked_step(log: &FlightLog) -> Result<f64, PrepareError> {
    let err = |reason: String| PrepareError::Log {
        file: log.table.path.display().to_string(),
        reason,
    };
    let t = log.t();
    let n = t.len();
    if n < 20 {
        return Err(err(format!("{n} samples are too few to identify anything")));
    }
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    if let Some(i) = first_uneven_step(t, dt) {
        return Err(err(format!(
            "samples are not evenly spaced (line {}: step {} s against a mean of {dt} s); resample the log first",
            i + 2,
            t[i] - t[i - 1]
        )));
    }
    Ok(dt)
}

/// The rest of [`prepare_with`] once the channels are smoothed and the surfaces rebuilt: the
/// regressors and the measured coefficients in one parallel pass over the samples.
#[allow(clippy::type_complexity)]
fn prepare_from(
    ac: &Aircraft,
    log: &FlightLog,
    dt: f64,
    smoothed: [Smoothed; 6],
    (surf, msurf): ([Column; 4], [Vec<f64>; 4]),
    atmosphere: Atmosphere,
    wanted: Wanted,
) -> Result<Prepared, PrepareError> {
    let file = log.table.path.display().to_string();
    let err = |reason: String| PrepareError::Log {
        file: file.clone(),
        reason,
    };
    let n = log.len();
    use rayon::prelude::*;
    let used: Vec<&str> = SMOOTHED.iter().map(|(c, _)| *c).chain(AS_LOGGED).collect();
    let nan_error = || {
        let nan = log.table.nan_lines(&used);
        err(match nan.first() {
            Some(first) => format!(
                "{} rows have missing or NaN values (first at line {first}); choose a segment without them (--from/--to)",
                nan.len()
            ),
            None => "the log's values give NaN regressors (infinite entries?)".into(),
        })
    };
    let channels: Vec<ChannelInfo> = SMOOTHED
        .iter()
        .zip(&smoothed)
        .map(|((name, _), s)| ChannelInfo {
            channel: name.to_string(),
            cutoff_hz: s.cutoff_hz,
            noise_sigma: s.noise_sigma,
        })
        .collect();
    let [p, q, r, alpha, v, beta] = smoothed;
    let rho = air_density(log, atmosphere).map_err(err)?;

    let vv = v.value;
    // The outputs are written over the smoothed signals they are made from (each sample's
    // outputs come from that sample's inputs alone): no new time histories but CL, CD, CY.
    // (The smoothers other than Fourier differentiate anyway: a derivative not wanted is
    // dropped, so that alpha_dot_hat is either made or absent, never left unscaled.)
    let alpha_d = if wanted.alpha_dot {
        alpha.derivative
    } else {
        Vec::new()
    };
    let (alpha_v, mut alpha_d) = (alpha.value, alpha_d);
    let beta_v = beta.value;
    let (mut p_v, mut p_d) = (p.value, p.derivative);
    let (mut q_v, mut q_d) = (q.value, q.derivative);
    let (mut r_v, mut r_d) = (r.value, r.derivative);
    let (ax, ay, az) = (log.col("ax"), log.col("ay"), log.col("az"));
    // The averaged surfaces are means of these: finite where they are.
    let surfaces_finite = surf.par_iter().all(|c| all_finite(c));
    let [de_sym, de_asy, dr, thr] = surf;
    let [mde_sym, mde_asy, mdr, mthr] = msurf;
    let (mut cl, mut cd, mut cy) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    const CH: usize = 1 << 14;
    let any_nan = {
        // Per chunk: p, q, r (becoming p_hat, q_hat, r_hat), alpha_dot (becoming
        // alpha_dot_hat), p_dot, q_dot, r_dot (becoming Cl, Cm, Cn), CL, CD, CY.
        let mut groups: Vec<Vec<&mut [f64]>> = (0..n.div_ceil(CH)).map(|_| Vec::new()).collect();
        let outs = [
            &mut p_v,
            &mut q_v,
            &mut r_v,
            &mut alpha_d,
            &mut p_d,
            &mut q_d,
            &mut r_d,
            &mut cl,
            &mut cd,
            &mut cy,
        ];
        for o in outs {
            if o.is_empty() {
                // alpha_dot, not wanted: an empty output in every chunk.
                groups.iter_mut().for_each(|g| g.push(&mut []));
            }
            for (g, c) in groups.iter_mut().zip(o.chunks_mut(CH)) {
                g.push(c);
            }
        }
        let k = CoefConstants::of(ac);
        let (vv, rho, thr, alpha_v, beta_v) = (&vv, &rho, &thr, &alpha_v, &beta_v);
        groups
            .into_par_iter()
            .enumerate()
            .map(|(ci, mut o)| {
                let r = ci * CH..(ci * CH + CH).min(n);
                let inputs = [
                    &vv[r.clone()],
                    &rho[r.clone()],
                    &thr[r.clone()],
                    &ax[r.clone()],
                    &ay[r.clone()],
                    &az[r.clone()],
                    &alpha_v[r.clone()],
                    &beta_v[r],
                ];
                let outs: &mut [&mut [f64]; 10] = (&mut o[..])
                    .try_into()
                    .unwrap_or_else(|_| unreachable!("10 outputs per chunk"));
                if wanted.alpha_dot {
                    coefficient_chunk::<true>(&k, inputs, outs)
                } else {
                    coefficient_chunk::<false>(&k, inputs, outs)
                }
            })
            .reduce(|| false, |a, b| a || b)
    };
    if any_nan || !surfaces_finite {
        return Err(nan_error());
    }
    Ok(Prepared {
        source: file,
        t: match log.table.shared("t") {
            Some(t) => t,
            None => unreachable!("flight logs carry t"),
        },
        dt,
        regressors: [alpha_v, beta_v, p_v, q_v, r_v, alpha_d]
            .map(Arc::new)
            .into_iter()
            .chain([de_sym, de_asy, dr, thr])
            .collect(),
        moment_surfaces: vec![mde_sym, mde_asy, mdr, mthr],
        coefficients: vec![cl, cd, cy, p_d, q_d, r_d],
        v: vv,
        channels,
    })
}

/// What the per-sample coefficient pass needs of the aircraft.
struct CoefConstants {
    m: f64,
    /// Inertia tensor J, row major.
    j: [f64; 9],
    b: f64,
    c: f64,
    s: f64,
    prop: Thruster,
}

impl CoefConstants {
    fn of(ac: &Aircraft) -> Self {
        let j = ac.mass.tensor();
        CoefConstants {
            m: ac.mass.m,
            j: std::array::from_fn(|k| j[(k / 3, k % 3)]),
            b: ac.geometry.b,
            c: ac.geometry.c,
            s: ac.geometry.s,
            prop: Thruster::new(&ac.propulsion),
        }
    }

    /// The body force coefficients X, Y, Z (specific force times mass minus the propulsion
    /// force, over qbar S), 1 / (qbar S) and the propulsion moment (N m), at airspeed `v`
    /// (already bounded below) and body rates `w` (rad/s).
    #[inline(always)]
    fn forces(&self, v: f64, rho: f64, thr: f64, a: [f64; 3], w: [f64; 3]) -> ([f64; 4], [f64; 3]) {
        let qs = 0.5 * rho * v * v * self.s;
        let inv_qs = 1.0 / qs;
        let prop = self.prop.load(thr, v, &nalgebra::Vector3::from(w));
        let f = prop.force;
        (
            [
                (self.m * a[0] - f.x) * inv_qs,
                (self.m * a[1] - f.y) * inv_qs,
                (self.m * a[2] - f.z) * inv_qs,
                inv_qs,
            ],
            prop.moment.into(),
        )
    }
}

/// sin and cos of |x| <= pi/4 by the minimax polynomials of FreeBSD's msun (k_sin.c,
/// k_cos.c, as in musl's __sin/__cos with no tail): under one ulp, and branch-free, so a loop
/// of them can vectorize where a libm call cannot.
// The coefficients as printed in k_sin.c / k_cos.c (more digits than f64 holds; they round to
// the same values).
#[allow(clippy::excessive_precision)]
#[inline(always)]
fn sin_cos_quarter(x: f64) -> (f64, f64) {
    const S1: f64 = -1.666_666_666_666_663_243_48e-1;
    const S2: f64 = 8.333_333_333_322_489_461_24e-3;
    const S3: f64 = -1.984_126_982_985_794_931_34e-4;
    const S4: f64 = 2.755_731_370_707_006_767_89e-6;
    const S5: f64 = -2.505_076_025_340_686_341_95e-8;
    const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    const C1: f64 = 4.166_666_666_666_660_190_37e-2;
    const C2: f64 = -1.388_888_888_887_410_957_49e-3;
    const C3: f64 = 2.480_158_728_947_672_941_78e-5;
    const C4: f64 = -2.755_731_435_139_066_330_35e-7;
    const C5: f64 = 2.087_572_321_298_174_827_90e-9;
    const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    let z = x * x;
    let w = z * z;
    let rs = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let sin = x + z * x * (S1 + z * rs);
    let rc = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_minus = 1.0 - hz;
    let cos = one_minus + (((1.0 - one_minus) - hz) + z * rc);
    (sin, cos)
}

/// The per-sample pass of [`prepare`] over one chunk: inputs V, rho, thr, ax, ay, az, alpha,
/// beta; in place p, q, r -> p_hat, q_hat, r_hat; alpha_dot -> alpha_dot_hat; p_dot, q_dot,
/// r_dot -> Cl, Cm, Cn (moments J omega_dot + omega x J omega, thesis eqs. 3.25-3.30); CL, CD,
/// CY written (stability-axis rotation of conventions.md). Returns whether any output is NaN.
/// Without `AD` (alpha_dot not wanted) the alpha_dot output is empty and left alone.
/// Straight-line arithmetic on equal-length slices with no libm call in the loop (measured:
/// ~19.5 -> ~15.5 ms for 1M samples against the nalgebra loop with libm's sin_cos); samples
/// with |alpha| > pi/4 (beyond the polynomial sin/cos) get CL and CD again from libm's.
fn coefficient_chunk<const AD: bool>(
    k: &CoefConstants,
    i: [&[f64]; 8],
    o: &mut [&mut [f64]; 10],
) -> bool {
    let len = i[0].len();
    let [vv, rho, thr, ax, ay, az, alpha, beta] = i.map(|c| &c[..len]);
    let [p, q, r, ad, pd, qd, rd, cl, cd, cy] = o;
    let (p, q, r) = (&mut p[..len], &mut q[..len], &mut r[..len]);
    let ad = &mut ad[..if AD { len } else { 0 }];
    let (pd, qd, rd) = (&mut pd[..len], &mut qd[..len], &mut rd[..len]);
    let (cl, cd, cy) = (&mut cl[..len], &mut cd[..len], &mut cy[..len]);
    let (inv_b, inv_c) = (1.0 / k.b, 1.0 / k.c);
    let j = &k.j;
    let (mut nan, mut wide) = (false, false);
    for s in 0..len {
        let vi = vv[s].max(0.1);
        let a = alpha[s];
        // Two divisions per sample: 1/(2V) and 1/(qbar S).
        let half_inv_v = 0.5 / vi;
        let (kb, kc) = (k.b * half_inv_v, k.c * half_inv_v);
        let (wx, wy, wz) = (p[s], q[s], r[s]);
        let acc = [ax[s], ay[s], az[s]];
        let ([fx, fy, fz, inv_qs], mp) = k.forces(vi, rho[s], thr[s], acc, [wx, wy, wz]);
        let (sa, ca) = sin_cos_quarter(a);
        let (dx, dy, dz) = (pd[s], qd[s], rd[s]);
        // J omega and J omega_dot.
        let hx = j[0] * wx + j[1] * wy + j[2] * wz;
        let hy = j[3] * wx + j[4] * wy + j[5] * wz;
        let hz = j[6] * wx + j[7] * wy + j[8] * wz;
        let ex = j[0] * dx + j[1] * dy + j[2] * dz;
        let ey = j[3] * dx + j[4] * dy + j[5] * dz;
        let ez = j[6] * dx + j[7] * dy + j[8] * dz;
        // J omega_dot + omega x J omega, less the propulsion's moment.
        let mx = ex + (wy * hz - wz * hy) - mp[0];
        let my = ey + (wz * hx - wx * hz) - mp[1];
        let mz = ez + (wx * hy - wy * hx) - mp[2];
        // Regressors (alpha, beta, dr and thr are their own).
        p[s] = wx * kb;
        q[s] = wy * kc;
        r[s] = wz * kb;
        if AD {
            ad[s] *= kc;
        }
        // Coefficients.
        cl[s] = fx * sa - fz * ca;
        cd[s] = -fx * ca - fz * sa;
        cy[s] = fy;
        pd[s] = mx * inv_qs * inv_b;
        qd[s] = my * inv_qs * inv_c;
        rd[s] = mz * inv_qs * inv_b;
        // Every input reaches an output, so a NaN anywhere shows in them (the surfaces are
        // checked where they are built).
        nan |= (cl[s] + cd[s] + cy[s] + pd[s] + qd[s] + rd[s]).is_nan()
            || (a + beta[s] + if AD { ad[s] } else { 0.0 }).is_nan();
        wide |= a.abs() > std::f64::consts::FRAC_PI_4;
    }
    if wide {
        for s in 0..len {
            let a = alpha[s];
            if a.abs() > std::f64::consts::FRAC_PI_4 {
                let vi = vv[s].max(0.1);
                // The forces do not depend on the rates (p, q, r hold the hats by now).
                let acc = [ax[s], ay[s], az[s]];
                let ([fx, _, fz, _], _) = k.forces(vi, rho[s], thr[s], acc, [0.0; 3]);
                let (sa, ca) = a.sin_cos();
                cl[s] = fx * sa - fz * ca;
                cd[s] = -fx * ca - fz * sa;
            }
        }
    }
    nan
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::Table;

    #[test]
    fn nan_rows_are_named_after_the_fast_path_finds_them() {
        let flights = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("flight_logs/avcaaf");
        let (ac, _) = crate::model::load(&flights.join("avcaaf_truth.toml")).unwrap();
        let log = FlightLog::read(&flights.join("clean.csv.gz")).unwrap();
        let names = log.table.names().to_vec();
        let mut cols: Vec<Vec<f64>> = names
            .iter()
            .map(|c| log.table.get(c).unwrap()[..300].to_vec())
            .collect();
        let at = |c: &str| names.iter().position(|n| n == c).unwrap();
        let clean = FlightLog {
            table: Table::from_columns(
                std::path::Path::new("cut.csv"),
                names.clone(),
                cols.clone(),
            )
            .unwrap(),
            warnings: Vec::new(),
        };
        let run = |log: &FlightLog| {
            prepare(
                &ac,
                log,
                Smoother::Fourier,
                InputModel::default(),
                Atmosphere::Standard1976,
            )
        };
        let ok = run(&clean).unwrap();
        assert!(ok.coefficients.iter().flatten().all(|x| x.is_finite()));
        // A smoothed channel (q, row 50 = line 52) and one used as logged (ax, row 120).
        cols[at("q")][50] = f64::NAN;
        cols[at("ax")][120] = f64::NAN;
        let bad = FlightLog {
            table: Table::from_columns(std::path::Path::new("cut.csv"), names, cols).unwrap(),
            warnings: Vec::new(),
        };
        let e = run(&bad).unwrap_err().to_string();
        assert!(
            e.contains("cut.csv")
                && e.contains("2 rows have missing or NaN values (first at line 52)"),
            "{e}"
        );
    }

    #[test]
    fn alpha_dot_is_made_only_when_wanted_and_changes_nothing_else() {
        let flights = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("flight_logs/avcaaf");
        let (ac, _) = crate::model::load(&flights.join("avcaaf_truth.toml")).unwrap();
        let log = FlightLog::read(&flights.join("noisy.csv.gz")).unwrap();
        // The truth model has no alpha_dot_hat term.
        assert_eq!(Wanted::of(&ac), Wanted { alpha_dot: false });
        let ad = Monomial::parse("alpha_dot_hat").unwrap();
        assert_eq!(Wanted::of_terms([&ad]), Wanted::ALL);
        // Fourier skips the derivative; Savitzky-Golay makes it anyway and it is dropped.
        let sg = Smoother::SavitzkyGolay { order: 2, half: 10 };
        for smoother in [Smoother::Fourier, sg] {
            let run = |w| {
                let (i, a) = (InputModel::default(), Atmosphere::Standard1976);
                prepare_with(&ac, &log, smoother, i, a, w).unwrap()
            };
            let (all, lean) = (run(Wanted::ALL), run(Wanted::of(&ac)));
            for i in 0..Regressor::COUNT {
                if i == Regressor::AlphaDotHat.index() {
                    assert_eq!(all.regressor(i).len(), log.len());
                    assert!(lean.regressors[i].is_empty());
                } else {
                    assert_eq!(all.regressor(i), lean.regressor(i), "regressor {i}");
                }
            }
            assert_eq!(all.moment_surfaces, lean.moment_surfaces);
            assert_eq!(all.coefficients, lean.coefficients);
            // Asking for what was not made is a clear panic, not a short column.
            let e = std::panic::catch_unwind(|| lean.column(Regressor::AlphaDotHat, false).len())
                .unwrap_err();
            let msg = e.downcast_ref::<String>().unwrap();
            assert!(msg.contains("alpha_dot_hat was not prepared"), "{msg}");
        }
    }

    #[test]
    fn uneven_steps_are_found_first_across_chunks() {
        let n = 3 * CHECK_CHUNK + 17;
        let dt = 0.01;
        let even: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        assert_eq!(first_uneven_step(&even, dt), None);
        // A step 2% long at a chunk's first sample, its last, and inside: the earliest wins,
        // as a plain scan finds it.
        for at in [CHECK_CHUNK, CHECK_CHUNK - 1, 2 * CHECK_CHUNK + 5, 1, n - 1] {
            let mut t = even.clone();
            for x in &mut t[at..] {
                *x += 0.02 * dt;
            }
            // A second, larger jump after the first one (in a later chunk where there is one).
            let mut later = t.clone();
            for x in &mut later[(at + 3).min(n - 1)..] {
                *x += 0.5 * dt;
            }
            let plain = (1..n).find(|&i| ((t[i] - t[i - 1]) - dt).abs() > 0.01 * dt);
            assert_eq!(plain, Some(at));
            assert_eq!(first_uneven_step(&t, dt), Some(at), "{at}");
            assert_eq!(first_uneven_step(&later, dt), Some(at), "{at}");
        }
        assert!(all_chunks(&even[1..], |x| x > 0.0));
        let mut bad = even.clone();
        bad[2 * CHECK_CHUNK + 3] = f64::NAN;
        assert!(!all_chunks(&bad[1..], |x| x.is_finite() & (x > 0.0)));
    }

    #[test]
    fn quarter_sin_cos_is_within_an_ulp_of_libm() {
        // The whole range the polynomials serve, densely, and the points where cos nears 1.
        let ulp = |x: f64| f64::from_bits(x.abs().to_bits() + 1) - x.abs();
        let mut worst: f64 = 0.0;
        for i in -200_000..=200_000 {
            let x = std::f64::consts::FRAC_PI_4 * i as f64 / 200_000.0;
            let (s, c) = sin_cos_quarter(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs() / ulp(s0).max(f64::MIN_POSITIVE));
            worst = worst.max((c - c0).abs() / ulp(c0));
        }
        for x in [0.0, 1e-300, 1e-8, -1e-9] {
            let (s, c) = sin_cos_quarter(x);
            assert_eq!((s, c), (x, 1.0), "{x}");
        }
        println!("sin/cos worst difference from libm: {worst} ulp");
        assert!(worst <= 1.0, "{worst} ulp");
    }

    #[test]
    fn coefficient_pass_matches_the_equations_sample_by_sample() {
        // Random states, with some |alpha| beyond pi/4 (the libm fix-up), against the
        // equations written out with nalgebra: CL/CD by the stability-axis rotation, moments
        // J omega_dot + omega x J omega, regressors scaled by b/2V and c/2V.
        let flights = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("flight_logs/avcaaf");
        let (ac, _) = crate::model::load(&flights.join("avcaaf_truth.toml")).unwrap();
        let n = 103;
        let mut seed = 7u64;
        let mut u = |lo: f64, hi: f64| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
        };
        let mut col = |lo: f64, hi: f64| (0..n).map(|_| u(lo, hi)).collect::<Vec<f64>>();
        let (v, rho, thr) = (col(8.0, 20.0), col(1.0, 1.25), col(0.0, 1.0));
        let (ax, ay, az) = (col(-3.0, 3.0), col(-2.0, 2.0), col(-15.0, -5.0));
        let (alpha, beta) = (col(-1.2, 1.2), col(-0.3, 0.3));
        let (p, q, r, ad) = (
            col(-2.0, 2.0),
            col(-2.0, 2.0),
            col(-2.0, 2.0),
            col(-1.0, 1.0),
        );
        let (pd, qd, rd) = (col(-5.0, 5.0), col(-5.0, 5.0), col(-5.0, 5.0));
        assert!(
            alpha
                .iter()
                .filter(|a| a.abs() > std::f64::consts::FRAC_PI_4)
                .count()
                > 10
        );
        let fresh = |ad: Vec<f64>| {
            [
                p.clone(),
                q.clone(),
                r.clone(),
                ad,
                pd.clone(),
                qd.clone(),
                rd.clone(),
                vec![0.0; n],
                vec![0.0; n],
                vec![0.0; n],
            ]
        };
        let (mut outs, mut without) = (fresh(ad.clone()), fresh(Vec::new()));
        let k = CoefConstants::of(&ac);
        let inputs = [&v[..], &rho, &thr, &ax, &ay, &az, &alpha, &beta];
        let mut views: Vec<&mut [f64]> = outs.iter_mut().map(|o| &mut o[..]).collect();
        let views: &mut [&mut [f64]; 10] = (&mut views[..]).try_into().unwrap();
        assert!(!coefficient_chunk::<true>(&k, inputs, views));
        // Without alpha_dot: the other nine outputs the same, bit for bit.
        let mut views: Vec<&mut [f64]> = without.iter_mut().map(|o| &mut o[..]).collect();
        let views: &mut [&mut [f64]; 10] = (&mut views[..]).try_into().unwrap();
        assert!(!coefficient_chunk::<false>(&k, inputs, views));
        for (o, (a, b)) in outs.iter().zip(&without).enumerate() {
            if o != 3 {
                assert_eq!(a, b, "output {o}");
            }
        }
        assert!(without[3].is_empty());
        let (g, m, j) = (ac.geometry, ac.mass.m, ac.mass.tensor());
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
        for s in 0..n {
            let qs = 0.5 * rho[s] * v[s] * v[s] * g.s;
            let fx = (m * ax[s] - ac.propulsion.thrust(thr[s], v[s])) / qs;
            let fz = m * az[s] / qs;
            let (sa, ca) = alpha[s].sin_cos();
            let w = nalgebra::Vector3::new(p[s], q[s], r[s]);
            let wd = nalgebra::Vector3::new(pd[s], qd[s], rd[s]);
            let mom = j * wd + w.cross(&(j * w));
            let want = [
                p[s] * g.b / (2.0 * v[s]),
                q[s] * g.c / (2.0 * v[s]),
                r[s] * g.b / (2.0 * v[s]),
                ad[s] * g.c / (2.0 * v[s]),
                mom.x / (qs * g.b),
                mom.y / (qs * g.c),
                mom.z / (qs * g.b),
                fx * sa - fz * ca,
                -fx * ca - fz * sa,
                m * ay[s] / qs,
            ];
            for (o, (got, w)) in outs.iter().map(|o| o[s]).zip(want).enumerate() {
                assert!(close(got, w), "sample {s} output {o}: {got} vs {w}");
            }
        }
    }

    #[test]
    fn interval_means_of_the_rebuilt_surfaces() {
        // Means over [t_k - dt/2, t_k + dt/2] of the rebuilt signal, sample by sample.
        let s = [0.0, 1.0, 3.0, -2.0, 0.5];
        let n = s.len();
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.1).collect();
        let names = ["t", "de_l", "de_r", "dr", "thr"]
            .map(String::from)
            .to_vec();
        let cols = vec![t, s.to_vec(), s.to_vec(), s.to_vec(), s.to_vec()];
        let table = Table::from_columns(std::path::Path::new("s.csv"), names, cols).unwrap();
        let log = FlightLog {
            table,
            warnings: Vec::new(),
        };
        for between in [Between::Linear, Between::Hold, Between::Next] {
            let (at, mean) = surface_regressors_direct(&log, between);
            for k in 0..n {
                let (p, q) = (s[k.saturating_sub(1)], s[(k + 1).min(n - 1)]);
                let want = match between {
                    Between::Linear => (p + 6.0 * s[k] + q) / 8.0,
                    Between::Hold => 0.5 * (p + s[k]),
                    Between::Next => 0.5 * (s[k] + q),
                };
                // de_sym = de_l = de_r here, de_asy = 0; dr and thr the signal itself.
                for c in [0, 2, 3] {
                    assert!((mean[c][k] - want).abs() < 1e-15, "{between:?} {c} {k}");
                }
                assert_eq!(mean[1][k], 0.0);
            }
            assert_eq!(at[0][..], s);
            assert_eq!(at[2][..], s);
            assert!(at[1].iter().all(|v| *v == 0.0));
        }
    }

    /// The surfaces through a rate-limited actuator, rebuilt with the settled substeps
    /// counted, against every substep stepped: the same positions at the samples, the same
    /// interval means to rounding, for hold and next, with and without a lag, on a log with a
    /// jittered clock (switches off the substep grid's regular places).
    #[test]
    fn counted_settled_substeps_match_stepping_every_substep() {
        let flights = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("flight_logs/avcaaf");
        let (mut ac, _) = crate::model::load(&flights.join("avcaaf_truth.toml")).unwrap();
        let n = 3000;
        let dt = 0.01;
        let t: Vec<f64> = (0..n)
            .map(|i| i as f64 * dt + 2e-5 * ((i * 7919) % 11) as f64)
            .collect();
        let wave = |a: f64, w: f64| -> Vec<f64> {
            (0..n).map(|i| a * (w * i as f64 * dt).sin()).collect()
        };
        let names = ["t", "de_l", "de_r", "dr", "thr"]
            .map(String::from)
            .to_vec();
        let cols = vec![
            t.clone(),
            wave(0.1, 3.0),
            wave(0.05, 11.0),
            wave(0.2, 0.7),
            wave(0.8, 2.0),
        ];
        let log = FlightLog {
            table: Table::from_columns(std::path::Path::new("s.csv"), names, cols).unwrap(),
            warnings: Vec::new(),
        };
        for lag in [None, Some(0.02)] {
            ac.actuators.lag = lag;
            for between in [Between::Hold, Between::Next] {
                let input = InputModel {
                    between,
                    actuators: true,
                };
                let (at, mean) = surface_regressors(&ac, &log, input);
                // The reference: every substep stepped, as the actuator model defines it.
                let mut sched = ControlSchedule::from_table(&log.table).unwrap();
                sched.between = between;
                let h = (t[n - 1] - t[0]) / (n - 1) as f64 / SUBSTEPS as f64;
                let start = t[0] - 0.5 * h * SUBSTEPS as f64;
                let mut act = ActuatorModel::new(ac.actuators, start, sched.at(start));
                for k in 0..n {
                    let mut sum = [0.0; 4];
                    for jj in 0..SUBSTEPS {
                        let tm = start + ((k * SUBSTEPS + jj) as f64 + 0.5) * h;
                        let p = act.step(tm, sched.at(tm), h);
                        let v = [p.de_sym(), p.de_asy(), p.dr, p.thr];
                        for c in 0..4 {
                            sum[c] += v[c];
                            if jj == SUBSTEPS / 2 - 1 {
                                assert_eq!(at[c][k], v[c], "{between:?} {lag:?} {c} {k}");
                            }
                        }
                    }
                    for c in 0..4 {
                        let want = sum[c] / SUBSTEPS as f64;
                        assert!(
                            (mean[c][k] - want).abs() <= 1e-15,
                            "{between:?} {lag:?} {c} {k}"
                        );
                    }
                }
            }
        }
    }
}
