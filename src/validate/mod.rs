//! Validation of a model against flight logs (`mavid validate`): fly the model
//! with the log's surfaces and throttle, compare with what the aircraft did, and say where the
//! two disagree.
//!
//! **Simulation.** The model is started from the log's (Fourier-smoothed) state and driven by
//! the logged surfaces and throttle, rebuilt between samples by the input model (chosen from
//! the data as `mavid identify` does unless given: for the JSBSim reference logs each sample
//! ends its interval, through the model's actuators) and averaged over each integration
//! substep, exactly as output-error identification flies a log. With `reinit = Some(T)` the
//! simulation restarts from the smoothed logged state every T seconds. This is what makes an
//! unstable model comparable at all (the AVCAAF spiral mode doubles in about 1.1 s, so a 90 s
//! open-loop run measures only how the divergence went), and it fixes what the error means:
//! **how well the model predicts the flight over T seconds from a known state**. A longer T
//! weighs the slow modes more; `None` is one open-loop run from the first sample.
//!
//! **Channel statistics** (V, alpha, beta, p, q, r, phi, theta, ax, ay, az), with e = y - yhat
//! (measured minus simulated) over every sample of every log:
//! * RMS error sqrt(mean e^2), R^2 = 1 - sum e^2 / sum (y - mean y)^2 and fit % =
//!   100 (1 - ||e|| / ||y - mean y||), all against the logged signal as it is;
//! * Theil's inequality coefficient U = sqrt(mean e^2) / (sqrt(mean y^2) + sqrt(mean yhat^2))
//!   with y the **Fourier-smoothed** logged signal (the smoother of [`crate::ident::smooth`],
//!   cutoff from the data; where the log departs from it by more than 4 noise sigmas, e.g. the
//!   step in ax at a throttle step where the series rings, the log itself) and both y and
//!   yhat **taken about the log's measured mean**. About
//!   the mean, so that V = 13 m/s or theta = 0.16 rad of trim do not shrink U towards 0;
//!   smoothed, so that U measures the model rather than the sensor: on the raw signal a
//!   noise-dominated channel (V, alpha in the reference flights) scores the same U for any
//!   model and dilutes the rest. 0 is a perfect match, 1 no agreement. `theil_unsmoothed`
//!   (about the mean, raw signal) and `theil_raw` (the textbook U on the raw signals) are
//!   given too.
//!
//! **Overall Theil U** is the mean of the eleven channel U's: each channel weighs the same
//! whatever its units. **Noise floor**: the smoother estimates each channel's white-noise
//! sigma from the spectrum; the part of it below the cutoff, sigma sqrt(2 f_cutoff dt), stays
//! in the smoothed signal, and sigma sqrt(2 f_cutoff dt) / (rms(y - mean) + rms(yhat - mean))
//! is the U that noise alone gives (`theil_noise`; their mean is `overall_noise_floor`). The
//! true model scores somewhat above it (about 1.5x on the reference noisy flight) because the
//! restarts carry the same noise and the simulation propagates it. (The Fourier smoother keeps
//! a signal's end points as measured; the starts at a log's ends come from a straight line
//! fitted over its first or last 0.2 s instead.)
//!
//! Measured on the reference flights (2 s restarts): the truth model against clean.csv
//! U = 0.0012 (floor 0.0013), against noisy.csv 0.0191 (floor 0.0129); on
//! no_pitch_damping/flight.csv the truth scores 0.0197 and the base model without Cm q_hat
//! 0.0620 (3.1x), its U 9.4x larger in q, 6.9x in az, 4.2x in theta, 2.7x in alpha and within
//! 1.1x in beta, phi, ay.
//!
//! **Filter prediction** ([`Predictor::Filter`]): in turbulence the simulation's error is
//! mostly the gusts', and the pilot's answers to them make a model that ignores the ailerons
//! look better than the true one (on a light-turbulence flight of the AVCAAF truth, halving
//! and then reversing Cl de_asy lowers the simulation's U from 0.165 to 0.151). With the
//! filter-error method's filter ([`crate::ident::filter_error::predictions`]) the model's side
//! is its one-sample-ahead prediction, each sample predicted from the previous one corrected
//! by the measurements with the gusts carried by the filter: the statistics then measure what
//! the model gets wrong over one sample, with the same formulas, except that the overall U is
//! the channels' geometric mean: the filter's innovations are mostly sensor noise in some
//! channels (alpha, az) and small in others (q, p), and the filter's likelihood, N/2 sum_k
//! ln(innovation variance_k), weighs each channel's relative change alike (a missing
//! propwash term that doubles the q channel's U moves the arithmetic mean by 1 %).
//!
//! **Coefficient residuals**: the equation-error view (the data of [`crate::ident::data`]):
//! each of the six measured non-dimensional coefficients minus the model's prediction from the
//! measured regressors, its RMS and R^2. It needs no simulation and names the coefficient
//! directly; a missing term shows up in its coefficient's residual.
//!
//! **Where**: see `locate`: windows of `window` seconds ranked by their share of the total
//! normalised squared error, and flight conditions (high/low throttle, high/low alpha, large
//! |beta|, high |p|, elevator/aileron/rudder inputs) with the ratio of the mean normalised
//! squared error inside the condition to outside it.

pub(crate) mod locate;
mod sim;
pub(crate) mod stats;
pub(crate) mod summary;
pub(crate) mod wind;

pub use summary::{brief, summary, Asked, ValidateBrief, ValidateSummary};

use crate::environment::atmosphere::Atmosphere;
use crate::ident::data::{InputModel, Smoother, Wanted};
use crate::ident::equation_error::{measured, term_column};
use crate::ident::filter_error::{estimate_noise, predictions, ProcessNoise};
use crate::ident::identify::{choose_input_model, prepare_all};
use crate::ident::output_error::{OeConfig, OUTPUTS};
use crate::ingest::FlightLog;
use crate::model::{Aircraft, Coef};

pub use stats::{fit_percent, r_squared, rms_error, theil_u};

/// Number of compared channels (the output-error outputs).
pub const NCH: usize = 11;
/// The compared channels, in report order.
pub const CHANNELS: [&str; NCH] = OUTPUTS;
/// Their units (SI, conventions.md).
pub const UNITS: [&str; NCH] = [
    "m/s", "rad", "rad", "rad/s", "rad/s", "rad/s", "rad", "rad", "m/s^2", "m/s^2", "m/s^2",
];

/// How the model is flown and the disagreement located.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidateOptions {
    /// Re-initialise the simulation from the log's smoothed state every `reinit` seconds;
    /// None = one open-loop run from the first sample.
    pub reinit: Option<f64>,
    /// How logged surfaces are rebuilt; None = chosen from the data as `identify` does.
    pub input: Option<InputModel>,
    /// Atmosphere model the plant flies in (density from the altitude).
    pub atmosphere: Atmosphere,
    /// Plant integration steps per log sample.
    pub substeps: usize,
    /// Length (s) of the windows used to locate the disagreement.
    pub window: f64,
    /// Fly the model through the wind the log shows (see `wind`): position derivative
    /// minus air-relative velocity, when the log has n, e, d. Turbulence then stops counting
    /// as model error (its translational part).
    pub wind_from_log: bool,
    /// With `wind_from_log`, the log's wind is used only when its estimate fluctuates by more
    /// than this RMS (m/s); below it the log is taken as still air (the estimate's noise would
    /// only add error).
    pub wind_min_rms: f64,
    /// What the model's outputs are: its simulation (the default), or, in turbulence, the
    /// one-sample-ahead predictions of its filter (see the module documentation).
    pub predictor: Predictor,
}

/// How the model's side of the comparison is made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Predictor {
    /// The model flown with the log's surfaces, re-initialised as `reinit` says.
    Simulation,
    /// The filter-error method's filter with this process noise: each sample predicted from
    /// the previous one corrected by the measurements, the gusts carried by the filter.
    Filter(ProcessNoise),
}

impl Default for ValidateOptions {
    fn default() -> Self {
        ValidateOptions {
            reinit: Some(2.0),
            input: None,
            atmosphere: Atmosphere::Standard1976,
            substeps: 5,
            window: 2.0,
            wind_from_log: true,
            wind_min_rms: 0.3,
            predictor: Predictor::Simulation,
        }
    }
}

/// Agreement of one channel.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChannelStats {
    /// Channel name, one of [`CHANNELS`].
    pub name: String,
    /// RMS of measured minus simulated, on the logged signal (channel units, SI).
    pub rms: f64,
    /// Theil U against the smoothed logged signal, both about the log's measured mean (see
    /// the module doc).
    pub theil: f64,
    /// Coefficient of determination R^2 against the logged signal ([`r_squared`]).
    pub r2: f64,
    /// Fit percentage against the logged signal ([`fit_percent`]).
    pub fit_percent: f64,
    /// The channel's SI unit ([`UNITS`]).
    pub units: &'static str,
    /// Textbook Theil U on the logged signals themselves (not smoothed, not about the mean).
    pub theil_raw: f64,
    /// Theil U on the logged signal about its mean, without smoothing (measurement noise
    /// included in the error).
    pub theil_unsmoothed: f64,
    /// Estimated white-noise standard deviation of the measurement (channel units).
    pub noise: f64,
    /// The U that the noise left in the smoothed measurement alone would give (the channel's
    /// noise floor).
    pub theil_noise: f64,
}

/// Equation-error residual of one coefficient: measured coefficient minus the model's.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CoefResidual {
    /// Coefficient name ("CL", "CD", "CY", "Cl", "Cm", "Cn").
    pub coef: String,
    /// RMS of the residual (non-dimensional).
    pub rms: f64,
    /// R^2 of the model's prediction of the measured coefficient.
    pub r2: f64,
    /// RMS of the measured coefficient about its mean (what the residual compares with).
    pub spread: f64,
}

/// One time window of one log.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Window {
    /// Index of the log (order given).
    pub log: usize,
    /// Start time of the window (s, the log's own time).
    pub start: f64,
    /// End time of the window (s).
    pub end: f64,
    /// Mean channel Theil U (about the log mean) within the window.
    pub theil: f64,
    /// Share of the total normalised squared error that falls in the window (sums to 1).
    pub share: f64,
    /// Channels carrying most of the window's error, largest first.
    pub channels: Vec<String>,
    /// Flight conditions holding for at least a quarter of the window.
    pub conditions: Vec<String>,
}

/// A flight condition and how the error inside it compares with outside.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ConditionFinding {
    /// "high throttle", "low alpha", "rudder inputs", ...
    pub condition: String,
    /// Mean normalised squared error inside over outside.
    pub ratio: f64,
    /// The finding in words: "error 4.1x larger at high throttle (thr > 0.54; ...)".
    pub text: String,
    /// The threshold the data gave ("thr > 0.54").
    pub definition: String,
    /// Time inside the condition (s).
    pub seconds: f64,
    /// Channels carrying most of the error inside.
    pub channels: Vec<String>,
}

/// Everything `mavid validate` reports: channel statistics, coefficient residuals, where the
/// disagreement concentrates, and the time histories behind them.
#[derive(Debug, Clone)]
pub struct ValidateReport {
    /// V, alpha, beta, p, q, r, phi, theta, ax, ay, az in this order.
    pub channels: Vec<ChannelStats>,
    /// Mean of the channel Theil U's (smoothed log, about its mean); with the filter's
    /// predictions their geometric mean (see the module documentation).
    pub overall_theil: f64,
    /// Mean of the channel noise-floor U's: what a perfect model would score (geometric, as
    /// `overall_theil`, with the filter's predictions).
    pub overall_noise_floor: f64,
    /// Equation-error residuals of the six coefficients, in the order CL, CD, CY, Cl, Cm, Cn.
    pub coefficients: Vec<CoefResidual>,
    /// Worst windows first.
    pub windows: Vec<Window>,
    /// Largest error ratio first.
    pub conditions: Vec<ConditionFinding>,
    /// Time of every sample, all logs one after another (see `log_starts`).
    pub t: Vec<f64>,
    /// `measured[c][i]`, `simulated[c][i]`: channel c ([`CHANNELS`] order) at sample i, the
    /// logged value as it is (SI).
    pub measured: Vec<Vec<f64>>,
    /// The model's simulated channels, indexed as `measured`.
    pub simulated: Vec<Vec<f64>>,
    /// Index into `t` where each log begins.
    pub log_starts: Vec<usize>,
    /// Times at which the simulation was restarted from the log (every log's start included).
    pub reinit_times: Vec<f64>,
    /// A run left the finite state or the atmosphere's range; its last output was held until
    /// the next restart.
    pub diverged: bool,
    /// The model's outputs are its filter's predictions ([`Predictor::Filter`]), not its
    /// simulation.
    pub filtered: bool,
    /// The input model used.
    pub input: InputModel,
    /// Per log: fluctuation RMS of the wind estimate (m/s) and whether the model flew
    /// through it.
    pub wind: Vec<(f64, bool)>,
}

/// Why a model could not be validated against the logs.
#[derive(Debug, thiserror::Error)]
pub enum ValidateError {
    /// Invalid options: no log, a re-initialisation interval or window length that is not positive
    /// and finite, zero substeps.
    #[error("{0}")]
    Options(String),
    /// A log the simulation or the equation-error data cannot use (the text names the log and the
    /// problem), or no input model could be chosen from it.
    #[error("{0}")]
    Data(String),
}

/// Flies `ac` along every log and compares (see the module documentation). Errors with
/// [`ValidateError::Options`] for invalid options and [`ValidateError::Data`] for a log that
/// cannot be flown or turned into equation-error data.
pub fn validate(
    ac: &Aircraft,
    logs: &[FlightLog],
    opts: &ValidateOptions,
) -> Result<ValidateReport, ValidateError> {
    check_options(logs, opts)?;
    let input = match opts.input {
        Some(i) => i,
        None => {
            choose_input_model(ac, logs, Smoother::Fourier, opts.atmosphere)
                .map_err(ValidateError::Data)?
                .0
        }
    };
    let mut flights = logs
        .iter()
        .map(|l| sim::fly(ac, l, input, opts))
        .collect::<Result<Vec<_>, _>>()?;
    if let Predictor::Filter(noise) = &opts.predictor {
        filter_outputs(ac, logs, input, opts, noise, &mut flights)?;
    }

    let Pooled {
        t,
        mut bounds,
        dts,
        meas,
        simu,
        ym,
        yf,
        ys,
        noise2,
        inband2,
        cond,
        reinit_times,
        diverged,
    } = pool(&flights);
    let ntot = t.len() as f64;
    let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt();
    let channels: Vec<ChannelStats> = (0..NCH)
        .map(|k| {
            let noise = (noise2[k] / ntot).sqrt();
            let inband = (inband2[k] / ntot).sqrt();
            let den = rms(&yf[k]) + rms(&ys[k]);
            ChannelStats {
                name: CHANNELS[k].to_string(),
                rms: rms_error(&meas[k], &simu[k]),
                theil: theil_u(&yf[k], &ys[k]),
                r2: r_squared(&meas[k], &simu[k]),
                fit_percent: fit_percent(&meas[k], &simu[k]),
                units: UNITS[k],
                theil_raw: theil_u(&meas[k], &simu[k]),
                theil_unsmoothed: theil_u(&ym[k], &ys[k]),
                noise,
                theil_noise: if den > 0.0 { inband / den } else { 0.0 },
            }
        })
        .collect();
    let filtered = matches!(opts.predictor, Predictor::Filter(_));
    let overall_theil = if filtered {
        geometric_mean(channels.iter().map(|c| c.theil))
    } else {
        channels.iter().map(|c| c.theil).sum::<f64>() / NCH as f64
    };
    let overall_noise_floor = if filtered {
        geometric_mean(channels.iter().map(|c| c.theil_noise))
    } else {
        channels.iter().map(|c| c.theil_noise).sum::<f64>() / NCH as f64
    };

    // Normalised squared errors for locating: against the smoothed measurement, each channel
    // scaled by its spread about the mean.
    let en: Vec<Vec<f64>> = (0..NCH)
        .map(|k| {
            let s = rms(&yf[k]).max(1e-12);
            yf[k]
                .iter()
                .zip(&ys[k])
                .map(|(a, b)| ((a - b) / s).powi(2))
                .collect()
        })
        .collect();
    let errors = locate::Errors {
        bounds: &bounds,
        t: &t,
        dt: &dts,
        ym: &yf,
        ys: &ys,
        en: &en,
        cond: &cond,
    };
    let conds = locate::conditions(errors.cond, &bounds, &dts);
    let windows = locate::windows(&errors, &conds, opts.window);
    let conditions = locate::findings(&errors, &conds);

    let coefficients = coefficient_residuals(ac, logs, input, opts.atmosphere)?;
    bounds.pop();
    Ok(ValidateReport {
        channels,
        overall_theil,
        overall_noise_floor,
        coefficients,
        windows,
        conditions,
        t,
        measured: meas,
        simulated: simu,
        log_starts: bounds,
        reinit_times,
        diverged,
        filtered,
        input,
        wind: flights.iter().map(|f| (f.wind_rms, f.wind_used)).collect(),
    })
}

/// Errors with [`ValidateError::Options`] for no log, a re-initialisation interval or window
/// length that is not positive and finite, or zero substeps.
fn check_options(logs: &[FlightLog], opts: &ValidateOptions) -> Result<(), ValidateError> {
    if logs.is_empty() {
        return Err(ValidateError::Options("no flight log given".into()));
    }
    if let Some(r) = opts.reinit {
        if !(r > 0.0 && r.is_finite()) {
            return Err(ValidateError::Options(format!(
                "re-initialisation interval must be positive (got {r}); use None for one open-loop run"
            )));
        }
    }
    if !(opts.window > 0.0 && opts.window.is_finite()) {
        return Err(ValidateError::Options(format!(
            "window length must be positive (got {})",
            opts.window
        )));
    }
    if opts.substeps == 0 {
        return Err(ValidateError::Options("substeps must be at least 1".into()));
    }
    Ok(())
}

/// Every flight's samples end to end: measured and simulated as they are and (ym, yf, ys:
/// measured, smoothed measured, simulated) about each log's measured mean; noise levels as
/// sums of squares weighted by sample counts.
struct Pooled {
    t: Vec<f64>,
    /// Start index of each log, then the total length.
    bounds: Vec<usize>,
    dts: Vec<f64>,
    meas: Vec<Vec<f64>>,
    simu: Vec<Vec<f64>>,
    ym: Vec<Vec<f64>>,
    yf: Vec<Vec<f64>>,
    ys: Vec<Vec<f64>>,
    noise2: [f64; NCH],
    inband2: [f64; NCH],
    cond: sim::CondSignals,
    reinit_times: Vec<f64>,
    diverged: bool,
}

/// The flights concatenated ([`Pooled`]).
fn pool(flights: &[sim::Flight]) -> Pooled {
    let mut p = Pooled {
        t: Vec::new(),
        bounds: vec![0],
        dts: Vec::new(),
        meas: vec![Vec::new(); NCH],
        simu: vec![Vec::new(); NCH],
        ym: vec![Vec::new(); NCH],
        yf: vec![Vec::new(); NCH],
        ys: vec![Vec::new(); NCH],
        noise2: [0.0; NCH],
        inband2: [0.0; NCH],
        cond: sim::CondSignals::default(),
        reinit_times: Vec::new(),
        diverged: false,
    };
    for f in flights {
        let n = f.t.len();
        p.t.extend_from_slice(&f.t);
        p.bounds.push(p.bounds.last().copied().unwrap_or(0) + n);
        p.dts.push(f.dt);
        for k in 0..NCH {
            let mean = f.measured[k].iter().sum::<f64>() / n as f64;
            p.meas[k].extend_from_slice(&f.measured[k]);
            p.simu[k].extend_from_slice(&f.simulated[k]);
            p.ym[k].extend(f.measured[k].iter().map(|v| v - mean));
            p.yf[k].extend(f.reference[k].iter().map(|v| v - mean));
            p.ys[k].extend(f.simulated[k].iter().map(|v| v - mean));
            p.noise2[k] += f.noise[k] * f.noise[k] * n as f64;
            p.inband2[k] += f.noise_inband[k] * f.noise_inband[k] * n as f64;
        }
        let c = &mut p.cond;
        c.thr.extend_from_slice(&f.cond.thr);
        c.alpha.extend_from_slice(&f.cond.alpha);
        c.beta.extend_from_slice(&f.cond.beta);
        c.p.extend_from_slice(&f.cond.p);
        c.de_sym.extend_from_slice(&f.cond.de_sym);
        c.de_asy.extend_from_slice(&f.cond.de_asy);
        c.dr.extend_from_slice(&f.cond.dr);
        p.reinit_times.extend_from_slice(&f.reinit_times);
        p.diverged |= f.diverged;
    }
    p
}

/// exp(mean ln x) of non-negative values: 0 when one is 0, NaN when one is NaN or negative
/// (a channel that cannot be scored never makes the whole look perfect).
fn geometric_mean(x: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = x.fold((0.0, 0usize), |(s, n), v| {
        let l = if v >= 0.0 { v.ln() } else { f64::NAN };
        (s + l, n + 1)
    });
    (sum / n.max(1) as f64).exp()
}

/// The settings the filter runs with: the validation's input model, atmosphere and substeps
/// (for the predictions, the noise estimate and the filter-error fits that go with them).
pub(crate) fn filter_config(opts: &ValidateOptions, input: InputModel) -> OeConfig {
    OeConfig {
        substeps: opts.substeps.max(1),
        input,
        atmosphere: opts.atmosphere,
        ..OeConfig::default()
    }
}

/// The filter predictor of `ac` on `logs` with the model's own process noise (maximum
/// likelihood with its terms held, the search started at `from`): what judges a model in
/// turbulence, where the noise of a wrong model absorbs its error.
pub fn own_filter(
    ac: &Aircraft,
    logs: &[FlightLog],
    opts: &ValidateOptions,
    from: &ProcessNoise,
) -> Result<Predictor, ValidateError> {
    let input = match opts.input {
        Some(i) => i,
        None => {
            choose_input_model(ac, logs, Smoother::Fourier, opts.atmosphere)
                .map_err(ValidateError::Data)?
                .0
        }
    };
    estimate_noise(ac, logs, &filter_config(opts, input), from)
        .map(Predictor::Filter)
        .map_err(|e| ValidateError::Data(format!("filter-error method: {e}")))
}

/// Replaces each flight's simulated outputs by the filter's one-sample-ahead predictions.
fn filter_outputs(
    ac: &Aircraft,
    logs: &[FlightLog],
    input: InputModel,
    opts: &ValidateOptions,
    noise: &ProcessNoise,
    flights: &mut [sim::Flight],
) -> Result<(), ValidateError> {
    let cfg = filter_config(opts, input);
    let preds =
        predictions(ac, logs, noise, &cfg).map_err(|e| ValidateError::Data(e.to_string()))?;
    for (f, p) in flights.iter_mut().zip(preds) {
        for (k, sim) in f.simulated.iter_mut().enumerate() {
            *sim = p.iter().map(|y| y[k]).collect();
        }
        f.diverged = false;
    }
    Ok(())
}

/// Equation-error residual of each of the six coefficients over all logs: the measured
/// coefficient (ident's `prepare`, Fourier smoothing) minus the model's terms evaluated on the
/// measured regressors. Errors with [`ValidateError::Data`] when a log cannot be prepared.
pub fn coefficient_residuals(
    ac: &Aircraft,
    logs: &[FlightLog],
    input: InputModel,
    atmosphere: Atmosphere,
) -> Result<Vec<CoefResidual>, ValidateError> {
    let data = prepare_all(
        ac,
        logs,
        Smoother::Fourier,
        input,
        atmosphere,
        Wanted::of(ac),
    )
    .map_err(ValidateError::Data)?;
    Ok(Coef::ALL
        .iter()
        .map(|&c| {
            let y = measured(&data, c);
            let mut pred = vec![0.0; y.len()];
            for term in ac.terms_of(c) {
                let col = term_column(&data, c, &term.term);
                for (p, x) in pred.iter_mut().zip(&col) {
                    *p += term.value * x;
                }
            }
            let n = y.len().max(1) as f64;
            let mean = y.iter().sum::<f64>() / n;
            CoefResidual {
                coef: c.to_string(),
                rms: rms_error(&y, &pred),
                r2: r_squared(&y, &pred),
                spread: (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt(),
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::geometric_mean;

    #[test]
    fn geometric_mean_never_hides_a_channel() {
        assert!((geometric_mean([1.0, 4.0].into_iter()) - 2.0).abs() < 1e-12);
        assert_eq!(geometric_mean([0.0, 4.0].into_iter()), 0.0);
        assert!(geometric_mean([f64::NAN, 4.0].into_iter()).is_nan());
        assert!(geometric_mean([-1.0, 4.0].into_iter()).is_nan());
        assert_eq!(
            geometric_mean([f64::INFINITY, 4.0].into_iter()),
            f64::INFINITY
        );
    }
}
