//! The discrepancy workflow behind `mavid discover`: find what a model is missing
//! against flight data, name it, add it, and show the gap shrink.
//!
//! How an effect is found and accepted, in order:
//! 1. **Sensors.** Data compatibility ([`crate::ident::compat`]) estimates gyro/accelerometer
//!    biases and alpha/beta offsets and scale factors. A parameter counts as a sensor error when
//!    it is significant (|value| > 4 sigma) and large enough to matter (the thresholds of
//!    [`SensorThresholds`]); the logs are then corrected before anything else is searched.
//! 2. **Control path.** A pure delay of the surface commands (and, when the model supports it,
//!    a first-order lag) is scanned on a grid of one log sample: for each candidate the moment
//!    equations are re-fitted on the model's terms, and the delay that minimises the residual
//!    is refined by a parabola through its neighbours.
//! 3. **Aerodynamic effects.** The equation-error residual of each coefficient (measured
//!    coefficient minus the model's) is regressed by stepwise regression
//!    ([`crate::ident::stepwise`]: F-to-enter with coloured-residual sigmas, F-to-remove,
//!    predicted squared error) on the candidates: every library effect the model lacks
//!    (`library::EFFECTS`) and a correction of every term it has. The fit uses three of
//!    every four blocks of `block` seconds; a selected effect must also lower the residual of
//!    the held-out blocks, have the sign physics expects, and change its coefficient by at
//!    least `min_effect` of the coefficient's RMS variation in the flight. A candidate that
//!    fails is set aside with the reason and the selection repeated without it.
//! 4. **Values.** The selected effects are fitted jointly on all the data (equation error),
//!    then refined by output error ([`crate::ident::output_error`]) on just those parameters;
//!    the values whose validation gap is smaller are kept.
//! 5. **Confirmation.** Each effect must lower the validation gap (the overall Theil U of
//!    [`crate::validate`]) by at least `min_gap_reduction` (relative) when it is removed from
//!    the augmented model and put back; one that does not is dropped as "does not change the
//!    simulation". Steps 3-5 repeat on the augmented model until nothing new is found: then
//!    the residual is what the candidate library cannot explain, i.e. noise and whatever no
//!    candidate describes. An effect must also still be needed once the pass's other effects
//!    are in (taken out again it must raise the gap as much), and a correction may not
//!    reverse the sign of the model's term.
//!
//! **In turbulence** (the logs' gust level, [`crate::ident::turbulence::choose_method`]) a
//! still-air simulation is the wrong judge: the pilot's answers to gusts the model does not
//! see make a model that ignores the ailerons fly closer to the log. The gap is then the
//! filter's ([`crate::validate::Predictor::Filter`], each model with its own process noise),
//! the equation-error search only proposes (its signs are not checked), each candidate is
//! valued by the filter-error method ([`crate::ident::filter_error::fit`]) and a pass's effects
//! are estimated jointly with the process noise.

pub(crate) mod library;
mod summary;

pub use summary::{summary, DiscoverSummary};

use crate::environment::atmosphere::Atmosphere;
use crate::ident::compat;
use crate::ident::data::{InputModel, Prepared, Smoother, Wanted};
use crate::ident::equation_error::{measured, term_column};
use crate::ident::filter_error::{fit, Noise, ProcessNoise};
use crate::ident::identify::Method;
use crate::ident::identify::{choose_input_model, prepare_all};
use crate::ident::output_error::{output_error, OeConfig};
use crate::ident::regression::least_squares;
use crate::ident::stepwise::{stepwise, Candidate, StepwiseOptions};
use crate::ident::turbulence::choose_method;
use crate::ingest::FlightLog;
use crate::model::revision::child_of;
use crate::model::{AeroTerm, Aircraft, Coef, Monomial};
use crate::numerics::rms;
use crate::validate::Predictor;
use library::{lookup, sign_ok, term_name, EffectSpec};

/// What the search may conclude.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// A term the model lacked.
    Addition,
    /// A new value for a term the model has.
    Correction,
    /// A pure delay of the surface commands (value in seconds).
    Delay,
    /// A first-order lag of the surfaces (value: time constant in seconds).
    Lag,
    /// A sensor bias or scale factor (value in the sensor's units).
    SensorBias,
}

/// Smallest sensor errors that count (besides being significant).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorThresholds {
    /// Gyro bias, rad/s.
    pub gyro: f64,
    /// Accelerometer bias, m/s^2.
    pub accel: f64,
    /// alpha/beta offset, rad.
    pub angle: f64,
    /// alpha/beta scale-factor error (fraction).
    pub scale: f64,
}

impl Default for SensorThresholds {
    fn default() -> Self {
        // 0.2 deg/s, 0.05 m/s^2, 0.2 deg, 2 %: below these a small-UAV sensor is as good
        // as its calibration gets.
        SensorThresholds {
            gyro: 0.2f64.to_radians(),
            accel: 0.05,
            angle: 0.2f64.to_radians(),
            scale: 0.02,
        }
    }
}

/// Settings of the search; the defaults are what `mavid discover` uses.
#[derive(Debug, Clone)]
pub struct DiscoverOptions {
    /// How the measured states are differentiated and smoothed for equation error.
    pub smoother: Smoother,
    /// Atmosphere for the air density where the log has no `rho`.
    pub atmosphere: Atmosphere,
    /// How logged surfaces become positions; None: chosen by the data, as identify does.
    pub input: Option<InputModel>,
    /// F-to-enter of the stepwise selection (with coloured-residual sigmas).
    pub f_enter: f64,
    /// Length (s) of the blocks one in four of which is held out of the fit.
    pub block: f64,
    /// One block in this many is held out of the fit (4: three fitted, one held out).
    pub holdout_every: usize,
    /// Smallest change of its coefficient an effect must make, as a fraction of the
    /// coefficient's RMS variation in the flight.
    pub min_effect: f64,
    /// Smallest relative reduction of the validation gap an effect must give.
    pub min_gap_reduction: f64,
    /// The reduction must also be significant: paired t over the re-initialised segments
    /// at most -gap_t.
    pub gap_t: f64,
    /// Search the control path (delay) and the sensors.
    pub control_path: bool,
    /// Search the sensors (data compatibility) and correct the logs for the errors found.
    pub sensors: bool,
    /// Smallest sensor errors that count.
    pub sensor_thresholds: SensorThresholds,
    /// Longest delay scanned (s).
    pub max_delay: f64,
    /// Refine the values by output error.
    pub refine: bool,
    /// Output-error settings of that refinement.
    pub oe: OeConfig,
    /// Most passes of steps 3-5 (search, values, confirmation) on the augmented model.
    pub max_passes: usize,
    /// Settings of the validations that measure the gap (re-initialisation, channels).
    pub validate: crate::validate::ValidateOptions,
    /// In turbulence (the rule of [`crate::ident::turbulence::choose_method`]), measure the
    /// gap with the filter's predictions and fix the values by the filter-error method.
    pub filter_in_turbulence: bool,
}

impl Default for DiscoverOptions {
    fn default() -> Self {
        DiscoverOptions {
            smoother: Smoother::Fourier,
            atmosphere: Atmosphere::Standard1976,
            input: None,
            f_enter: 20.0,
            block: 2.0,
            holdout_every: 4,
            min_effect: 0.02,
            min_gap_reduction: 0.02,
            gap_t: 3.0,
            control_path: true,
            sensors: true,
            sensor_thresholds: SensorThresholds::default(),
            max_delay: 0.25,
            refine: true,
            oe: OeConfig::default(),
            max_passes: 3,
            validate: crate::validate::ValidateOptions::default(),
            filter_in_turbulence: true,
        }
    }
}

/// A time window where an effect acts most.
#[derive(Debug, Clone, serde::Serialize)]
pub struct WindowShare {
    /// Start of the window (s, log time).
    pub start: f64,
    /// End of the window (s).
    pub end: f64,
    /// Fraction of the effect's contribution (squared) inside the window.
    pub share: f64,
}

/// Why an effect was accepted.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Evidence {
    /// Fraction of its coefficient's equation-error residual variance the effect explains.
    pub residual_reduction: f64,
    /// The same on the held-out blocks.
    pub holdout_reduction: f64,
    /// Correlation of the effect's regressor with the residual.
    pub correlation: f64,
    /// Partial F when it entered (coloured-residual sigma).
    pub f: f64,
    /// Paired t statistic of the per-segment validation error with the effect against
    /// without it (negative: it helps).
    pub gap_t: f64,
    /// Relative reduction of the validation gap it gives in the final model.
    pub gap_reduction: f64,
    /// RMS of the effect's contribution relative to the coefficient's RMS variation.
    pub size: f64,
    /// The three blocks of `block` seconds where the effect's contribution is largest.
    pub windows: Vec<WindowShare>,
    /// How the value was fixed: "equation error", "output error", "delay scan", ...
    pub method: String,
}

/// An effect the workflow found and accepted.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Effect {
    /// Physical name ("pitch damping", "control delay", "q sensor bias", ...).
    pub name: String,
    /// Coefficient and term ("" for a delay, a lag or a sensor error).
    pub coef: String,
    /// The term as the aircraft file writes it ("" for a delay, a lag or a sensor error).
    pub term: String,
    /// What kind of finding it is.
    pub kind: Kind,
    /// Its value: the term's value, the delay or lag (s), or the sensor error (its units).
    pub value: f64,
    /// 1-sigma uncertainty of the value.
    pub sigma: f64,
    /// For a correction: the model's value before (for a delay or lag, the model's own when
    /// not 0).
    pub previous: Option<f64>,
    /// Why it was accepted: residual and held-out reductions, F, validation gap, windows.
    pub evidence: Evidence,
}

/// A candidate that was considered and set aside, with the reason.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Rejected {
    /// The candidate's name (library effect, correction, or sensor error).
    pub name: String,
    /// Its coefficient ("" for a sensor error).
    pub coef: String,
    /// Its term ("" for a sensor error).
    pub term: String,
    /// Why it was set aside (sign, held-out blocks, size, validation gap, ...).
    pub reason: String,
}

/// Equation-error residual of one coefficient before and after.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CoefGap {
    /// Coefficient name ("CL".."Cn").
    pub coef: String,
    /// RMS of the residual with the starting model.
    pub rms_before: f64,
    /// RMS of the residual with the augmented model.
    pub rms_after: f64,
    /// RMS variation of the measured coefficient (about its mean), for scale.
    pub signal_rms: f64,
}

/// What [`discover`] concluded.
#[derive(Debug, Clone)]
pub struct DiscoverResult {
    /// The effects found and accepted, in the order found (sensors, control path, then each
    /// pass's aerodynamic effects).
    pub effects: Vec<Effect>,
    /// The candidates set aside, each with its reason.
    pub rejected: Vec<Rejected>,
    /// Validation gap (overall Theil U) of the starting model on the logs as given.
    pub gap_before: f64,
    /// Validation gap of the augmented model (on the corrected logs when sensor errors were
    /// found); `gap_before` when nothing was found.
    pub gap_after: f64,
    /// Validation of the starting model.
    pub before: crate::validate::ValidateReport,
    /// Validation of the augmented model.
    pub after: crate::validate::ValidateReport,
    /// The augmented model (a new revision), or None when nothing was found.
    pub aircraft: Option<Aircraft>,
    /// Equation-error residual of each coefficient before and after.
    pub coefficients: Vec<CoefGap>,
    /// The input reconstruction used: through the actuator model once a delay or lag was
    /// accepted.
    pub input: InputModel,
    /// Search passes run.
    pub passes: usize,
    /// What the gaps measure: the simulation, or in turbulence the filter's predictions.
    pub gap_measure: GapMeasure,
    /// Why: the logs' gust level, as identification's choice of method gives it.
    pub gap_reason: String,
}

/// What the validation gap of a discover run measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GapMeasure {
    /// The model flown along the logs (re-initialised every few seconds).
    Simulation,
    /// The one-sample-ahead predictions of the model's filter, each model with its own
    /// process noise (turbulence).
    Filter,
}

/// Why [`discover`] could not run.
#[derive(Debug, thiserror::Error)]
pub enum DiscoverError {
    /// No log, or the logs could not be prepared for equation error.
    #[error("{0}")]
    Data(String),
    /// A validation run (flying a model along the logs) failed.
    #[error("validation: {0}")]
    Validate(String),
}

type Result<T> = std::result::Result<T, DiscoverError>;

/// Which rows are held out: one block of `block` seconds in every `every`.
fn holdout_mask(data: &[Prepared], block: f64, every: usize) -> Vec<bool> {
    let mut out = Vec::new();
    for d in data {
        let t0 = d.t.first().copied().unwrap_or(0.0);
        out.extend(d.t.iter().map(|&t| {
            let b = ((t - t0) / block).floor() as usize;
            every > 1 && b % every == every - 1
        }));
    }
    out
}

fn rms_about_mean(x: &[f64]) -> f64 {
    let m = x.iter().sum::<f64>() / x.len().max(1) as f64;
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

fn pick(x: &[f64], mask: &[bool], want: bool) -> Vec<f64> {
    x.iter()
        .zip(mask)
        .filter(|(_, &m)| m == want)
        .map(|(v, _)| *v)
        .collect()
}

/// The model's prediction of `coef` on the data.
fn predicted(ac: &Aircraft, data: &[Prepared], coef: Coef) -> Vec<f64> {
    let n: usize = data.iter().map(|d| d.t.len()).sum();
    let mut out = vec![0.0; n];
    for t in ac.terms_of(coef) {
        let col = term_column(data, coef, &t.term);
        for (o, x) in out.iter_mut().zip(&col) {
            *o += t.value * x;
        }
    }
    out
}

/// Equation-error residual (measured minus model) of `coef`.
fn residual(ac: &Aircraft, data: &[Prepared], coef: Coef) -> Vec<f64> {
    let y = measured(data, coef);
    let p = predicted(ac, data, coef);
    y.iter().zip(&p).map(|(a, b)| a - b).collect()
}

/// A candidate in the aerodynamic search.
#[derive(Debug, Clone)]
struct AeroCandidate {
    coef: Coef,
    term: Monomial,
    spec: Option<&'static EffectSpec>,
    kind: Kind,
    /// The model's value (corrections).
    base: f64,
    name: String,
}

fn candidates(ac: &Aircraft, coef: Coef, excluded: &[(Coef, Monomial)]) -> Vec<AeroCandidate> {
    let mut out = Vec::new();
    for t in ac.terms_of(coef) {
        out.push(AeroCandidate {
            coef,
            term: t.term.clone(),
            spec: lookup(coef, &t.term),
            kind: Kind::Correction,
            base: t.value,
            name: format!("{} (correction)", term_name(coef, &t.term)),
        });
    }
    for e in library::EFFECTS.iter().filter(|e| e.coef == coef) {
        let m = e.monomial();
        if ac.term(coef, &m).is_none() {
            out.push(AeroCandidate {
                coef,
                term: m,
                spec: Some(e),
                kind: Kind::Addition,
                base: 0.0,
                name: e.name.to_string(),
            });
        }
    }
    out.retain(|c| !excluded.iter().any(|(k, m)| *k == c.coef && *m == c.term));
    out
}

/// Why a correction to `value` is refused when it reverses the sign of the model's term: a
/// derivative of the opposite sign is not a missing effect but a sign error (or, in
/// turbulence, the pilot's answers to the gusts: on a light-turbulence flight equation error
/// turns Cl de_asy from -0.0675 to +0.029), for identification to settle.
fn reverses(c: &AeroCandidate, value: f64) -> Option<String> {
    (c.kind == Kind::Correction && c.base * value < 0.0).then(|| {
        format!(
            "value {value:.4} reverses the sign of the model's {:.4}: a reversed derivative is a sign error for identification to settle, not a missing effect",
            c.base
        )
    })
}

/// One aerodynamic effect selected for one coefficient, with its equation-error value.
#[derive(Debug, Clone)]
struct Selected {
    cand: AeroCandidate,
    delta: f64,
    sigma: f64,
    evidence: Evidence,
}

/// One coefficient's equation-error residual, split into training and held-out blocks.
struct Split<'a> {
    y: Vec<f64>,
    train: Vec<f64>,
    hold: Vec<f64>,
    mask: &'a [bool],
    /// RMS variation of the measured coefficient: what an effect's size is relative to.
    signal: f64,
}

/// The selected terms' columns on all the data and on the held-out blocks.
struct SelectedColumns {
    all: Vec<Vec<f64>>,
    hold: Vec<Vec<f64>>,
}

impl SelectedColumns {
    /// Held-out residual sum of squares of the terms `which` with values `theta`.
    fn ss_hold(&self, split: &Split, theta: &[f64], which: &[usize]) -> f64 {
        let mut s = 0.0;
        for (k, yk) in split.hold.iter().enumerate() {
            let p: f64 = which
                .iter()
                .zip(theta)
                .map(|(&j, th)| th * self.hold[j][k])
                .sum();
            s += (yk - p).powi(2);
        }
        s
    }
}

/// The first selected term, in the order the terms entered, that fails the physics (sign),
/// size or hold-out check, with the reason.
fn first_failure(
    ac: &Aircraft,
    coef: Coef,
    pool: &[AeroCandidate],
    sel: &crate::ident::stepwise::StepwiseResult,
    cols: &SelectedColumns,
    split: &Split,
    opts: &DiscoverOptions,
) -> Option<(usize, String)> {
    let model_value = |t: &str| {
        Monomial::parse(t)
            .ok()
            .and_then(|m| ac.term(coef, &m).map(|x| x.value))
    };
    let all: Vec<usize> = (0..cols.all.len()).collect();
    let full = &sel.fit.theta[..];
    let ss_full = cols.ss_hold(split, full, &all);
    for (j, &ci) in sel.selected.iter().enumerate() {
        let c = &pool[ci];
        let delta = full[j];
        // In turbulence the equation-error value's sign is the gusts' as much as the
        // aircraft's (a missing pitch damping comes out +0.37 instead of -6.0): the
        // filter-error value is checked instead (`filter_value`).
        if filter_noise(opts).is_none() {
            if let Err(why) = sign_ok(c.spec, c.base + delta, model_value) {
                return Some((ci, why));
            }
            if let Some(why) = reverses(c, c.base + delta) {
                return Some((ci, why));
            }
        }
        let size = rms(&cols.all[j]) * delta.abs() / split.signal;
        if size < opts.min_effect {
            return Some((
                ci,
                format!(
                    "too small to matter: changes {coef} by {:.2} % of its RMS variation (needs {:.1} %)",
                    100.0 * size,
                    100.0 * opts.min_effect
                ),
            ));
        }
        // Hold-out: the model without this term, re-fitted on the training blocks.
        let others: Vec<usize> = all.iter().copied().filter(|&k| k != j).collect();
        let oc: Vec<Vec<f64>> = others
            .iter()
            .map(|&k| pick(&cols.all[k], split.mask, false))
            .collect();
        let th_o = least_squares(&oc, &split.train, &[]).theta;
        let ss_without = cols.ss_hold(split, &th_o, &others);
        if !split.hold.is_empty() && ss_full >= ss_without {
            return Some((
                ci,
                "does not improve the held-out part of the log (fits the training blocks only)"
                    .to_string(),
            ));
        }
    }
    None
}

/// The accepted terms: a joint fit on all the data for the values, and per term the evidence
/// (its marginal residual and hold-out reductions, correlation, F, size, where it acts).
fn accepted(
    data: &[Prepared],
    pool: &[AeroCandidate],
    sel: &crate::ident::stepwise::StepwiseResult,
    cols: &SelectedColumns,
    split: &Split,
    opts: &DiscoverOptions,
) -> Vec<Selected> {
    let y = &split.y;
    let fit = least_squares(&cols.all, y, &[]);
    let ss0: f64 = y.iter().map(|v| v * v).sum();
    let hold0: f64 = split.hold.iter().map(|v| v * v).sum();
    let mut out = Vec::new();
    for (j, &ci) in sel.selected.iter().enumerate() {
        let c = pool[ci].clone();
        let col = &cols.all[j];
        let contrib: Vec<f64> = col.iter().map(|x| fit.theta[j] * x).collect();
        let corr = {
            let (cx, cy) = (rms(col), rms(y));
            let s: f64 = col.iter().zip(y).map(|(a, b)| a * b).sum::<f64>() / y.len() as f64;
            s / (cx * cy).max(f64::MIN_POSITIVE)
        };
        // Marginal reductions: this term alone against the residual.
        let alone = least_squares(std::slice::from_ref(col), y, &[]);
        let ss1 = alone.rss;
        let th_tr = least_squares(&[pick(col, split.mask, false)], &split.train, &[]).theta;
        let hold1: f64 = split
            .hold
            .iter()
            .zip(&cols.hold[j])
            .map(|(a, x)| (a - th_tr[0] * x).powi(2))
            .sum();
        let f = sel
            .steps
            .iter()
            .find(|s| s.name == c.name)
            .map_or(f64::NAN, |s| s.f);
        out.push(Selected {
            delta: fit.theta[j],
            sigma: fit.sigma[j],
            evidence: Evidence {
                residual_reduction: 1.0 - ss1 / ss0.max(f64::MIN_POSITIVE),
                holdout_reduction: if hold0 > 0.0 {
                    1.0 - hold1 / hold0
                } else {
                    0.0
                },
                correlation: corr,
                f,
                gap_reduction: 0.0,
                gap_t: f64::NAN,
                size: rms(&contrib) / split.signal,
                windows: windows_of(data, &contrib, opts.block),
                method: "equation error".into(),
            },
            cand: c,
        });
    }
    out
}

/// Stepwise selection on one coefficient's residual, with the hold-out, physics and size
/// checks; returns the accepted effects (equation-error deltas on all data) and the rejected.
/// A candidate that fails a check is set aside and the selection repeated without it.
fn select_coefficient(
    ac: &Aircraft,
    data: &[Prepared],
    coef: Coef,
    mask: &[bool],
    opts: &DiscoverOptions,
    excluded: &[(Coef, Monomial)],
    rejected: &mut Vec<Rejected>,
) -> Vec<Selected> {
    let y = residual(ac, data, coef);
    let split = Split {
        train: pick(&y, mask, false),
        hold: pick(&y, mask, true),
        y,
        mask,
        signal: rms_about_mean(&measured(data, coef)).max(f64::MIN_POSITIVE),
    };
    let mut pool = candidates(ac, coef, excluded);
    let sw = StepwiseOptions {
        f_enter: opts.f_enter,
        f_remove: opts.f_enter * 0.975,
        ..StepwiseOptions::default()
    };
    loop {
        if pool.is_empty() {
            return Vec::new();
        }
        let pool_cols: Vec<Vec<f64>> = pool
            .iter()
            .map(|c| term_column(data, coef, &c.term))
            .collect();
        let train: Vec<Candidate> = pool
            .iter()
            .zip(&pool_cols)
            .map(|(c, col)| Candidate {
                name: c.name.clone(),
                column: pick(col, mask, false),
            })
            .collect();
        let sel = stepwise(&[], &train, &split.train, &sw);
        if sel.selected.is_empty() {
            return Vec::new();
        }
        let all: Vec<Vec<f64>> = sel.selected.iter().map(|&i| pool_cols[i].clone()).collect();
        let hold = all.iter().map(|c| pick(c, mask, true)).collect();
        let cols = SelectedColumns { all, hold };
        let Some((ci, reason)) = first_failure(ac, coef, &pool, &sel, &cols, &split, opts) else {
            return accepted(data, &pool, &sel, &cols, &split, opts);
        };
        let c = pool.remove(ci);
        rejected.push(Rejected {
            name: c.name.clone(),
            coef: coef.to_string(),
            term: c.term.to_string(),
            reason,
        });
    }
}

/// The three blocks where a contribution is largest.
fn windows_of(data: &[Prepared], contrib: &[f64], block: f64) -> Vec<WindowShare> {
    let mut blocks: Vec<(f64, f64, f64)> = Vec::new();
    let mut k = 0;
    let total: f64 = contrib
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .max(f64::MIN_POSITIVE);
    for d in data {
        let t0 = d.t.first().copied().unwrap_or(0.0);
        let mut cur: Option<(usize, f64)> = None;
        for &t in d.t.iter() {
            let b = ((t - t0) / block).floor() as usize;
            let e = contrib[k] * contrib[k];
            k += 1;
            match &mut cur {
                Some((bb, s)) if *bb == b => *s += e,
                _ => {
                    if let Some((bb, s)) = cur.take() {
                        let st = t0 + bb as f64 * block;
                        blocks.push((st, st + block, s / total));
                    }
                    cur = Some((b, e));
                }
            }
        }
        if let Some((bb, s)) = cur {
            let st = t0 + bb as f64 * block;
            blocks.push((st, st + block, s / total));
        }
    }
    blocks.sort_by(|a, b| b.2.total_cmp(&a.2));
    blocks
        .into_iter()
        .take(3)
        .map(|(start, end, share)| WindowShare { start, end, share })
        .collect()
}

/// Sum over the moment coefficients of (1 - R^2) of the model's terms re-fitted: how well
/// an input reconstruction explains the moments.
fn moment_misfit(ac: &Aircraft, data: &[Prepared]) -> f64 {
    let mut total = 0.0;
    for c in [Coef::Cl, Coef::Cm, Coef::Cn] {
        let y = measured(data, c);
        let cols: Vec<Vec<f64>> = ac
            .terms_of(c)
            .map(|t| term_column(data, c, &t.term))
            .collect();
        if cols.is_empty() {
            continue;
        }
        total += 1.0 - least_squares(&cols, &y, &[]).r2;
    }
    total
}

/// Scans a pure delay of the surface commands; returns (delay, misfit at 0, misfit at delay).
/// The two control-path dynamics searched: a pure delay and a first-order lag.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PathKind {
    Delay,
    Lag,
}

impl PathKind {
    fn get(self, a: &crate::model::Actuators) -> f64 {
        match self {
            PathKind::Delay => a.delay,
            PathKind::Lag => a.lag,
        }
        .unwrap_or(0.0)
    }
    fn set(self, a: &mut crate::model::Actuators, v: f64) {
        let v = Some(v).filter(|x| *x > 0.0);
        match self {
            PathKind::Delay => a.delay = v,
            PathKind::Lag => a.lag = v,
        }
    }
    fn name(self) -> &'static str {
        match self {
            PathKind::Delay => "control delay (surface commands)",
            PathKind::Lag => "control lag (first-order, surface commands)",
        }
    }
    fn kind(self) -> Kind {
        match self {
            PathKind::Delay => Kind::Delay,
            PathKind::Lag => Kind::Lag,
        }
    }
}

/// Scans added delay or lag `tau` in 0..max_delay; returns (tau, misfit at 0, misfit at tau).
fn scan_delay(
    ac: &Aircraft,
    logs: &[FlightLog],
    input: InputModel,
    opts: &DiscoverOptions,
    which: PathKind,
) -> Result<(f64, f64, f64)> {
    let dt = logs
        .first()
        .map(|l| {
            let t = l.t();
            (t[t.len() - 1] - t[0]) / (t.len() - 1).max(1) as f64
        })
        .ok_or_else(|| DiscoverError::Data("no log".into()))?;
    let base = which.get(&ac.actuators);
    let inp = InputModel {
        actuators: true,
        ..input
    };
    let misfit_at = |tau: f64| -> Result<f64> {
        let mut a = ac.clone();
        which.set(&mut a.actuators, base + tau);
        let data = prepare_all(
            &a,
            logs,
            opts.smoother,
            inp,
            opts.atmosphere,
            Wanted::of(&a),
        )
        .map_err(DiscoverError::Data)?;
        Ok(moment_misfit(&a, &data))
    };
    // Coarse grid (every 20 ms, or every sample if slower), then the neighbours of the best
    // at one sample, then a parabola through the best and its two neighbours.
    let coarse = (0.02 / dt).round().max(1.0) as usize;
    let steps = (opts.max_delay / dt).round() as usize;
    let mut scores: std::collections::BTreeMap<usize, f64> = Default::default();
    for k in (0..=steps).step_by(coarse) {
        scores.insert(k, misfit_at(k as f64 * dt)?);
    }
    let best = |s: &std::collections::BTreeMap<usize, f64>| {
        s.iter()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|(k, v)| (*k, *v))
            .expect("at least one delay")
    };
    let (kc, _) = best(&scores);
    for k in kc.saturating_sub(coarse - 1)..=(kc + coarse - 1).min(steps) {
        if let std::collections::btree_map::Entry::Vacant(e) = scores.entry(k) {
            e.insert(misfit_at(k as f64 * dt)?);
        }
    }
    let (kbest, sbest) = best(&scores);
    let s0 = scores[&0];
    let mut tau = kbest as f64 * dt;
    if kbest > 0 {
        if let (Some(&a), Some(&c)) = (scores.get(&(kbest - 1)), scores.get(&(kbest + 1))) {
            let den = a - 2.0 * sbest + c;
            if den > 0.0 {
                tau += (0.5 * (a - c) / den).clamp(-0.5, 0.5) * dt;
            }
        }
    }
    let s_tau = if tau > 0.0 { misfit_at(tau)? } else { s0 };
    Ok((tau, s0, s_tau.min(sbest)))
}

/// Per re-initialised segment, the mean over channels of the squared error normalised by the
/// channel's variance in the log (of its logarithm, with the filter's predictions): the unit
/// in which two models are compared segment by segment.
fn segment_errors(r: &crate::validate::ValidateReport) -> Vec<f64> {
    let n = r.t.len();
    let nch = r.measured.len();
    if n == 0 || nch == 0 {
        return Vec::new();
    }
    let var: Vec<f64> = r
        .measured
        .iter()
        .map(|y| rms_about_mean(y).powi(2).max(f64::MIN_POSITIVE))
        .collect();
    // Segment boundaries: the re-initialisation times (a new log restarts time too).
    let mut starts: Vec<usize> = vec![0];
    let mut ri = r.reinit_times.iter().peekable();
    for i in 1..n {
        let restart = r.t[i] < r.t[i - 1];
        let mut hit = false;
        while let Some(&&tr) = ri.peek() {
            if tr <= r.t[i] + 1e-9 && tr > r.t[i - 1] + 1e-9 {
                hit = true;
                ri.next();
            } else if tr <= r.t[i - 1] + 1e-9 {
                ri.next();
            } else {
                break;
            }
        }
        if restart || hit {
            starts.push(i);
        }
    }
    starts.push(n);
    starts
        .windows(2)
        .filter(|w| w[1] > w[0])
        .map(|w| {
            let per_channel =
                r.measured
                    .iter()
                    .zip(&r.simulated)
                    .zip(&var)
                    .map(|((ym, ys), vk)| {
                        let s: f64 = (w[0]..w[1]).map(|i| (ym[i] - ys[i]).powi(2)).sum();
                        s / ((w[1] - w[0]) as f64 * vk)
                    });
            if r.filtered {
                // As the filter's gap: each channel's relative error alike.
                per_channel
                    .map(|e| e.max(f64::MIN_POSITIVE).ln())
                    .sum::<f64>()
                    / nch as f64
            } else {
                per_channel.sum::<f64>() / nch as f64
            }
        })
        .collect()
}

/// Paired t statistic of `b`'s per-segment errors against `a`'s (negative: b is better).
fn paired_t(a: &crate::validate::ValidateReport, b: &crate::validate::ValidateReport) -> f64 {
    let (ea, eb) = (segment_errors(a), segment_errors(b));
    let n = ea.len().min(eb.len());
    if n < 3 {
        return f64::NAN;
    }
    let d: Vec<f64> = (0..n).map(|i| eb[i] - ea[i]).collect();
    let m = d.iter().sum::<f64>() / n as f64;
    let sd = (d.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    if sd == 0.0 {
        return if m < 0.0 { f64::NEG_INFINITY } else { 0.0 };
    }
    m / (sd / (n as f64).sqrt())
}

fn validate(
    ac: &Aircraft,
    logs: &[FlightLog],
    opts: &DiscoverOptions,
) -> Result<crate::validate::ValidateReport> {
    let mut v = opts.validate;
    if v.input.is_none() {
        v.input = opts.input;
    }
    crate::validate::validate(ac, logs, &v).map_err(|e| DiscoverError::Validate(e.to_string()))
}

/// Applies aerodynamic effects (deltas on the model's values, or new terms).
fn apply(ac: &Aircraft, effects: &[(Coef, Monomial, f64, f64)], source: &str) -> Aircraft {
    let mut a = ac.clone();
    for (coef, term, value, sigma) in effects {
        match a
            .aero
            .iter_mut()
            .find(|t| t.coef == *coef && &t.term == term)
        {
            Some(t) => {
                t.value = *value;
                t.sigma = Some(*sigma);
                t.source = Some(source.to_string());
            }
            None => a.aero.push(AeroTerm {
                coef: *coef,
                term: term.clone(),
                value: *value,
                sigma: Some(*sigma),
                source: Some(source.to_string()),
            }),
        }
    }
    a.canonicalize();
    a
}

/// What the workflow has found, set aside and changed so far.
#[derive(Default)]
struct Findings {
    effects: Vec<Effect>,
    rejected: Vec<Rejected>,
    /// The history lines of the revision.
    changes: Vec<String>,
    /// Terms kept or set aside: not offered again in later passes.
    excluded: Vec<(Coef, Monomial)>,
}

/// The name a log goes by in the messages.
fn log_name(sources: &[String], li: usize) -> &str {
    sources.get(li).map_or("the log", |s| s.as_str())
}

/// Step 1's candidates of one log: the data-compatibility parameters that are significant and
/// large enough to matter; the others are zeroed in `c` (so a correction applies only these).
fn sensor_candidates(
    c: &mut compat::CompatResult,
    th: SensorThresholds,
    name: &str,
) -> Vec<Effect> {
    let mut found = Vec::new();
    for p in c.params.iter_mut() {
        let (limit, unit, what_s) = match p.0.as_str() {
            "b_p" | "b_q" | "b_r" => (th.gyro, "rad/s", "gyro bias"),
            "b_ax" | "b_ay" | "b_az" => (th.accel, "m/s^2", "accelerometer bias"),
            "b_alpha" | "b_beta" => (th.angle, "rad", "offset"),
            _ => (th.scale, "", "scale-factor error"),
        };
        let significant = p.1.abs() > 4.0 * p.2 && p.1.abs() > limit;
        if !significant {
            p.1 = 0.0;
            continue;
        }
        let channel = p.0.split('_').nth(1).unwrap_or("").to_string();
        found.push(Effect {
            name: format!("{channel} sensor {what_s}"),
            coef: String::new(),
            term: String::new(),
            kind: Kind::SensorBias,
            value: p.1,
            sigma: p.2,
            previous: None,
            evidence: Evidence {
                method: format!("data compatibility of {name} ({unit})"),
                ..Evidence::default()
            },
        });
    }
    found
}

/// Step 1, sensors: each log's significant sensor errors, kept (and the log corrected) when the
/// corrected log validates the model significantly better. Returns whether any log changed.
fn sensor_step(
    base: &Aircraft,
    logs: &mut [FlightLog],
    sources: &[String],
    input: InputModel,
    opts: &DiscoverOptions,
    f: &mut Findings,
) -> Result<bool> {
    let mut changed = false;
    for (li, log) in logs.iter_mut().enumerate() {
        let name = log_name(sources, li);
        let mut c = compat::estimate(log);
        if !c.fits_still_air {
            f.rejected.push(Rejected {
                name: "sensor biases (data compatibility)".into(),
                coef: String::new(),
                term: String::new(),
                reason: format!(
                    "the still-air flight-path reconstruction of {name} does not fit ({}): wind or turbulence, so sensor errors cannot be told apart",
                    c.still_air_figures()
                ),
            });
            continue;
        }
        let found_here = sensor_candidates(&mut c, opts.sensor_thresholds, name);
        if found_here.is_empty() {
            continue;
        }
        // Confirmation: the corrected log must validate the model better.
        let corrected = compat::correct(log, &c);
        let vin = DiscoverOptions {
            input: Some(input),
            ..opts.clone()
        };
        let r_raw = validate(base, std::slice::from_ref(log), &vin)?;
        let r_cor = validate(base, std::slice::from_ref(&corrected), &vin)?;
        let red = (r_raw.overall_theil - r_cor.overall_theil)
            / r_raw.overall_theil.max(f64::MIN_POSITIVE);
        let t = paired_t(&r_raw, &r_cor);
        if red >= opts.min_gap_reduction && t <= -opts.gap_t {
            for mut e in found_here {
                e.evidence.gap_reduction = red;
                e.evidence.gap_t = t;
                f.effects.push(e);
            }
            *log = corrected;
            changed = true;
        } else {
            for e in found_here {
                f.rejected.push(Rejected {
                    name: e.name,
                    coef: String::new(),
                    term: String::new(),
                    reason: format!(
                        "{:.5} +- {:.1e} from data compatibility, but correcting the log changes the validation gap by {:+.1} % (paired t {t:.1})",
                        e.value,
                        e.sigma,
                        -100.0 * red
                    ),
                });
            }
        }
    }
    Ok(changed)
}

/// "delay" or "lag".
fn path_word(which: PathKind) -> &'static str {
    if which == PathKind::Delay {
        "delay"
    } else {
        "lag"
    }
}

/// Step 2's refinement by validation: the gap at the scanned value and one and two samples
/// either side, a parabola through the best three. Returns the refined value and, against
/// none, the relative gap reduction and the paired t.
fn refine_path(
    model: &Aircraft,
    logs: &[FlightLog],
    which: PathKind,
    tau: f64,
    dt: f64,
    vd: &DiscoverOptions,
) -> Result<(f64, f64, f64)> {
    let base_delay = which.get(&model.actuators);
    let at = |d: f64| -> Result<crate::validate::ValidateReport> {
        let mut a = model.clone();
        which.set(&mut a.actuators, base_delay + d);
        validate(&a, logs, vd)
    };
    let r0 = at(0.0)?;
    let grid: Vec<f64> = (-2..=2)
        .map(|k| tau + k as f64 * dt)
        .filter(|d| *d > 0.0)
        .collect();
    let mut gaps = Vec::new();
    for &d in &grid {
        gaps.push(at(d)?.overall_theil);
    }
    let kb = (0..gaps.len())
        .min_by(|a, b| gaps[*a].total_cmp(&gaps[*b]))
        .expect("a delay grid");
    let mut tau = grid[kb];
    if kb > 0 && kb + 1 < gaps.len() {
        let den = gaps[kb - 1] - 2.0 * gaps[kb] + gaps[kb + 1];
        if den > 0.0 {
            tau += (0.5 * (gaps[kb - 1] - gaps[kb + 1]) / den).clamp(-0.5, 0.5) * dt;
        }
    }
    let r1 = at(tau)?;
    let red = (r0.overall_theil - r1.overall_theil) / r0.overall_theil.max(f64::MIN_POSITIVE);
    Ok((tau, red, paired_t(&r0, &r1)))
}

/// Step 2, control path: a command delay or first-order lag scanned on the moment equations,
/// refined and confirmed by validation. Returns the input model the later steps use (through
/// the actuators once a delay or lag is added to `model`).
fn control_path_step(
    model: &mut Aircraft,
    logs: &[FlightLog],
    input: InputModel,
    opts: &DiscoverOptions,
    progress: &mut dyn FnMut(&str),
    f: &mut Findings,
) -> Result<InputModel> {
    progress("control path: scanning a command delay and a first-order lag");
    let (td, s0d, s1d) = scan_delay(model, logs, input, opts, PathKind::Delay)?;
    let (tl, s0l, s1l) = scan_delay(model, logs, input, opts, PathKind::Lag)?;
    let (which, tau, s0, s1) = if s1l < s1d {
        (PathKind::Lag, tl, s0l, s1l)
    } else {
        (PathKind::Delay, td, s0d, s1d)
    };
    let dt = logs[0].t()[1] - logs[0].t()[0];
    let rel = (s0 - s1) / s0.max(f64::MIN_POSITIVE);
    let through_actuators = InputModel {
        actuators: true,
        ..input
    };
    let vd = DiscoverOptions {
        input: Some(through_actuators),
        ..opts.clone()
    };
    let base_delay = which.get(&model.actuators);
    let mut tau = tau;
    let mut confirm = None;
    if tau >= 0.5 * dt && rel > 0.05 {
        progress(&format!(
            "control path: refining the {} by validation",
            path_word(which)
        ));
        let (refined, red, t) = refine_path(model, logs, which, tau, dt, &vd)?;
        tau = refined;
        confirm = Some((red, t));
    }
    let confirmed = confirm.filter(|&(red, t)| red >= opts.min_gap_reduction && t <= -opts.gap_t);
    let Some((red, t)) = confirmed else {
        f.rejected.push(Rejected {
            name: which.name().into(),
            coef: String::new(),
            term: String::new(),
            reason: match confirm {
                None => format!(
                    "best {} {:.0} ms lowers the moment misfit by {:.1} % only",
                    path_word(which),
                    tau * 1e3,
                    100.0 * rel
                ),
                Some((red, t)) => format!(
                    "a {} of {:.0} ms lowers the moment misfit by {:.1} % but changes the validation gap by {:+.1} % (paired t {t:.1})",
                    path_word(which),
                    tau * 1e3,
                    100.0 * rel,
                    -100.0 * red
                ),
            },
        });
        return Ok(input);
    };
    f.effects.push(Effect {
        name: which.name().into(),
        coef: String::new(),
        term: String::new(),
        kind: which.kind(),
        value: tau,
        sigma: 0.25 * dt,
        previous: Some(base_delay).filter(|d| *d > 0.0),
        evidence: Evidence {
            residual_reduction: rel,
            gap_reduction: red,
            gap_t: t,
            method: format!(
                "scan of the moment equations (misfit {s0:.4} at 0 s, {s1:.4} at the best; the other of delay/lag {:.4}), refined by validation",
                if which == PathKind::Delay { s1l } else { s1d }
            ),
            ..Evidence::default()
        },
    });
    f.changes.push(format!(
        "actuators {}: {} -> {:.4} s (discovered: {})",
        path_word(which),
        base_delay,
        base_delay + tau,
        which.name()
    ));
    which.set(&mut model.actuators, base_delay + tau);
    Ok(through_actuators)
}

/// The model and its validation that a pass of steps 3-5 starts from and improves.
struct Current<'a> {
    model: Aircraft,
    report: crate::validate::ValidateReport,
    logs: &'a [FlightLog],
    vopts: DiscoverOptions,
    /// In turbulence: the gap's process noise was estimated for `model`.
    noise_fresh: bool,
}

impl Current<'_> {
    fn gap(&self) -> f64 {
        self.report.overall_theil
    }
}

/// A selected effect's equation-error value: (coefficient, term, value, sigma).
type Valued = (Coef, Monomial, f64, f64);

/// The process noise the gap is measured with, when it is the filter's (turbulence).
fn filter_noise(vopts: &DiscoverOptions) -> Option<ProcessNoise> {
    match vopts.validate.predictor {
        Predictor::Filter(n) => Some(n),
        Predictor::Simulation => None,
    }
}

/// The output-error settings of the search's current input model.
fn oe_config(vopts: &DiscoverOptions) -> OeConfig {
    OeConfig {
        input: vopts.input.expect("the input model is chosen"),
        atmosphere: vopts.atmosphere,
        ..vopts.oe
    }
}

/// The filter-error settings: those the gap's filter runs with, so that a value fitted with
/// the gap's noise is judged by the same filter.
fn filter_config(vopts: &DiscoverOptions) -> OeConfig {
    let input = vopts.input.expect("the input model is chosen");
    crate::validate::filter_config(&vopts.validate, input)
}

/// In turbulence, the gap's process noise re-estimated for `model` (the noise of a wrong
/// model carries its errors: it is each model's own that makes gaps comparable).
fn renoise(model: &Aircraft, logs: &[FlightLog], vopts: &mut DiscoverOptions) -> Result<()> {
    if let Some(from) = filter_noise(vopts) {
        let mut v = vopts.validate;
        v.input = v.input.or(vopts.input);
        vopts.validate.predictor = crate::validate::own_filter(model, logs, &v, &from)
            .map_err(|e| DiscoverError::Validate(e.to_string()))?;
    }
    Ok(())
}

/// In turbulence, the filter-error value of one selected effect from its equation-error
/// value `ee` (equation error sees the body rates, not the aerodynamic ones, and the pilot's
/// answers to the gusts correlate with its errors), the current model's other terms held:
/// first with the gap's process noise held; when that value has the wrong sign, again with the
/// noise estimated too (the noise of a model that lacks an effect carries it: without pitch
/// damping the held noise leaves Cm q_hat at +0.37, estimated with it it comes out
/// negative). Err carries why the value is refused (sign). Also returns the noise that goes
/// with the value.
fn filter_value(
    cur: &Current,
    s: &Selected,
    ee: &Valued,
    noise: &ProcessNoise,
) -> std::result::Result<(Valued, ProcessNoise), String> {
    let start = apply(&cur.model, std::slice::from_ref(ee), "");
    let params = vec![(ee.0, ee.1.clone())];
    let value_with = |noise: Noise| -> std::result::Result<(Valued, ProcessNoise), String> {
        let (r, n) = fit(
            &start,
            cur.logs,
            &params,
            &[],
            &filter_config(&cur.vopts),
            noise,
        )
        .map_err(|e| format!("the filter-error method cannot value it: {e}"))?;
        let e = &r.estimates[0];
        if !e.value.is_finite() {
            return Err("the filter-error method gives no finite value".into());
        }
        sign_ok(s.cand.spec, e.value, |t| {
            Monomial::parse(t)
                .ok()
                .and_then(|m| cur.model.term(s.cand.coef, &m).map(|x| x.value))
        })?;
        if let Some(why) = reverses(&s.cand, e.value) {
            return Err(why);
        }
        Ok(((ee.0, ee.1.clone(), e.value, e.sigma), n))
    };
    value_with(Noise::Hold(*noise)).or_else(|_| value_with(Noise::Estimate(*noise)))
}

/// Step 5 for each selected effect alone: kept (index, gap reduction, paired t) when adding it
/// to the current model lowers the gap significantly; set aside and excluded otherwise. In
/// turbulence each value is first replaced by its filter-error one ([`filter_value`]).
fn confirm_alone(
    cur: &Current,
    found: &[Selected],
    values: &mut [Valued],
    opts: &DiscoverOptions,
    f: &mut Findings,
) -> Result<Vec<(usize, f64, f64)>> {
    let mut keep = Vec::new();
    let task = crate::progress::Task::new("discover: candidates", Some(found.len() as u64));
    for (k, s) in found.iter().enumerate() {
        task.set(k as u64, &s.cand.name);
        let reject = |f: &mut Findings, reason: String| {
            f.rejected.push(Rejected {
                name: s.cand.name.clone(),
                coef: s.cand.coef.to_string(),
                term: s.cand.term.to_string(),
                reason,
            });
            f.excluded.push((s.cand.coef, s.cand.term.clone()));
        };
        let mut vopts = cur.vopts.clone();
        if let Some(noise) = filter_noise(&cur.vopts) {
            match filter_value(cur, s, &values[k], &noise) {
                Ok((v, n)) => {
                    values[k] = v;
                    vopts.validate.predictor = Predictor::Filter(n);
                }
                Err(why) => {
                    reject(f, why);
                    continue;
                }
            }
        }
        let m_alone = apply(&cur.model, std::slice::from_ref(&values[k]), "");
        let r_alone = validate(&m_alone, cur.logs, &vopts)?;
        let red = (cur.gap() - r_alone.overall_theil) / cur.gap().max(f64::MIN_POSITIVE);
        let t = paired_t(&cur.report, &r_alone);
        if red >= opts.min_gap_reduction && t <= -opts.gap_t {
            keep.push((k, red, t));
            continue;
        }
        reject(
            f,
            format!(
                "does not improve the {}: alone it changes the validation gap by {:+.1} % (paired t over the segments {t:.1}; needs -{:.1} % and t <= -{:.0})",
                gap_word(&cur.vopts),
                -100.0 * red,
                100.0 * opts.min_gap_reduction,
                opts.gap_t
            ),
        );
    }
    Ok(keep)
}

/// What the gap measures, in words.
fn gap_word(vopts: &DiscoverOptions) -> &'static str {
    match vopts.validate.predictor {
        Predictor::Simulation => "simulation",
        Predictor::Filter(_) => "filter's predictions",
    }
}

/// Whether every value of a pass's kept effects is finite, has the sign physics expects and
/// keeps the sign of the model's term.
fn physical(
    cur: &Current,
    keep: &[(usize, f64, f64)],
    found: &[Selected],
    vals: &[Valued],
) -> bool {
    keep.iter().zip(vals).all(|(&(k, _, _), v)| {
        let s = &found[k];
        v.2.is_finite()
            && sign_ok(s.cand.spec, v.2, |t| {
                Monomial::parse(t)
                    .ok()
                    .and_then(|m| cur.model.term(s.cand.coef, &m).map(|x| x.value))
            })
            .is_ok()
            && reverses(&s.cand, v.2).is_none()
    })
}

/// Step 4's output-error refinement (still or steady air) of the kept effects' values, from
/// the equation-error model `next`: the refined model and its validation when every sign is
/// still physical and it validates better, else `None`.
fn refine_by_output_error(
    cur: &Current,
    next: &Aircraft,
    r_next: &crate::validate::ValidateReport,
    together: &[Valued],
    keep: &[(usize, f64, f64)],
    found: &[Selected],
    what: &str,
) -> Result<Option<(Vec<Valued>, Aircraft, crate::validate::ValidateReport)>> {
    let params: Vec<(Coef, Monomial)> = together
        .iter()
        .map(|(c, m, _, _)| (*c, m.clone()))
        .collect();
    let Ok(r) = output_error(next, cur.logs, &params, &[], &oe_config(&cur.vopts)) else {
        return Ok(None);
    };
    let oe_vals: Vec<Valued> = params
        .iter()
        .zip(&r.estimates)
        .map(|((c, m), e)| (*c, m.clone(), e.value, e.sigma))
        .collect();
    if !physical(cur, keep, found, &oe_vals) {
        return Ok(None);
    }
    let m_oe = apply(
        &cur.model,
        &oe_vals,
        &format!("discover: flight {what}, output error"),
    );
    let r_oe = validate(&m_oe, cur.logs, &cur.vopts)?;
    Ok((r_oe.overall_theil < r_next.overall_theil).then_some((oe_vals, m_oe, r_oe)))
}

/// Records the kept effects of a pass (history lines, effects with their evidence) and
/// excludes their terms from later passes.
fn record_pass(
    model: &Aircraft,
    found: &[Selected],
    keep: &[(usize, f64, f64)],
    chosen: &[Valued],
    method: &str,
    f: &mut Findings,
) {
    for (j, &(k, red, t)) in keep.iter().enumerate() {
        let s = &found[k];
        let (coef, term, value, sigma) = &chosen[j];
        let prev = model.term(*coef, term).map(|t| t.value);
        f.changes.push(match prev {
            Some(p) => format!(
                "{coef} {term}: {p} -> {value:.6} +- {sigma:.2e} (discovered: {}, {method})",
                s.cand.name
            ),
            None => format!(
                "{coef} {term}: added {value:.6} +- {sigma:.2e} (discovered: {}, {method})",
                s.cand.name
            ),
        });
        let mut ev = s.evidence.clone();
        ev.gap_reduction = red;
        ev.gap_t = t;
        ev.method = method.to_string();
        f.effects.push(Effect {
            name: s.cand.name.clone(),
            coef: coef.to_string(),
            term: term.to_string(),
            kind: s.cand.kind,
            value: *value,
            sigma: *sigma,
            previous: prev,
            evidence: ev,
        });
        f.excluded.push((*coef, term.clone()));
    }
}

/// `next` with one effect taken out again: its term back to `model`'s value, or removed.
fn without(next: &Aircraft, model: &Aircraft, effect: &Valued) -> Aircraft {
    let (coef, term) = (effect.0, &effect.1);
    let mut a = next.clone();
    match model.term(coef, term) {
        Some(t) => {
            if let Some(x) = a
                .aero
                .iter_mut()
                .find(|x| x.coef == coef && &x.term == term)
            {
                *x = t.clone();
            }
        }
        None => a.aero.retain(|x| !(x.coef == coef && &x.term == term)),
    }
    a
}

/// A pass's kept effects (indices into `found`, gap reduction and t), their values, the model
/// with them and its validation.
type PassModel = (
    Vec<(usize, f64, f64)>,
    Vec<Valued>,
    Aircraft,
    crate::validate::ValidateReport,
);

/// Step 5 with the others in place: each of a pass's effects, taken out of the pass's model
/// again, must raise the gap by `min_gap_reduction` (an effect that only made up for another
/// one's error, as a dihedral correction does for a halved roll damping, does not); the
/// weakest that fails is set aside and the rest checked again.
fn needed_together(
    cur: &Current,
    found: &[Selected],
    pass: PassModel,
    vopts: &DiscoverOptions,
    opts: &DiscoverOptions,
    f: &mut Findings,
) -> Result<PassModel> {
    let (mut keep, mut chosen, mut next, mut r_next) = pass;
    while keep.len() > 1 {
        let mut weakest: Option<(usize, f64, Aircraft, crate::validate::ValidateReport)> = None;
        for (j, effect) in chosen.iter().enumerate() {
            let m = without(&next, &cur.model, effect);
            let r = validate(&m, cur.logs, vopts)?;
            let red =
                (r.overall_theil - r_next.overall_theil) / r.overall_theil.max(f64::MIN_POSITIVE);
            if red < opts.min_gap_reduction && weakest.as_ref().is_none_or(|w| red < w.1) {
                weakest = Some((j, red, m, r));
            }
        }
        let Some((j, red, m, r)) = weakest else {
            break;
        };
        let s = &found[keep[j].0];
        f.rejected.push(Rejected {
            name: s.cand.name.clone(),
            coef: s.cand.coef.to_string(),
            term: s.cand.term.to_string(),
            reason: format!(
                "not needed with the pass's other effects in place: it lowers the validation gap by {:+.1} % there (needs {:.1} %)",
                100.0 * red,
                100.0 * opts.min_gap_reduction
            ),
        });
        f.excluded.push((s.cand.coef, s.cand.term.clone()));
        keep.remove(j);
        chosen.remove(j);
        (next, r_next) = (m, r);
    }
    Ok((keep, chosen, next, r_next))
}

/// One pass of steps 3-5 on the current model: stepwise selection per coefficient,
/// confirmation alone and together by validation, output-error refinement. Returns `None`
/// when the selection finds nothing (the passes end), else whether the model changed.
fn aero_pass(
    cur: &mut Current,
    data: &[Prepared],
    pass: usize,
    opts: &DiscoverOptions,
    what: &str,
    progress: &mut dyn FnMut(&str),
    f: &mut Findings,
) -> Result<Option<bool>> {
    let mask = holdout_mask(data, opts.block, opts.holdout_every);
    let mut found: Vec<Selected> = Vec::new();
    for &c in &Coef::ALL {
        found.extend(select_coefficient(
            &cur.model,
            data,
            c,
            &mask,
            opts,
            &f.excluded,
            &mut f.rejected,
        ));
    }
    if found.is_empty() {
        return Ok(None);
    }
    // Equation-error values, confirmed one by one by validation: each effect added alone to
    // this pass's model must lower the gap significantly (paired over the re-initialised
    // segments), and so must the kept ones together.
    let mut values: Vec<Valued> = found
        .iter()
        .map(|s| {
            (
                s.cand.coef,
                s.cand.term.clone(),
                s.cand.base + s.delta,
                s.sigma,
            )
        })
        .collect();
    progress(&format!(
        "pass {pass}: confirming {} candidate(s) by validation",
        found.len()
    ));
    let keep = confirm_alone(cur, &found, &mut values, opts, f)?;
    if keep.is_empty() {
        return Ok(Some(false));
    }
    let together: Vec<Valued> = keep.iter().map(|&(k, _, _)| values[k].clone()).collect();
    let joint = match filter_noise(&cur.vopts) {
        Some(noise) => {
            progress(&format!(
                "pass {pass}: filter-error estimate of {} effect(s) with the process noise",
                keep.len()
            ));
            filter_together(cur, &together, &keep, &found, noise, what)?
        }
        None => simulation_together(cur, together, &keep, &found, opts, pass, what, progress)?,
    };
    let red_together = (cur.gap() - joint.report.overall_theil) / cur.gap().max(f64::MIN_POSITIVE);
    if red_together < opts.min_gap_reduction {
        for &(k, _, _) in &keep {
            let s = &found[k];
            f.rejected.push(Rejected {
                name: s.cand.name.clone(),
                coef: s.cand.coef.to_string(),
                term: s.cand.term.to_string(),
                reason: format!(
                    "the effects of pass {pass} together change the validation gap by {:+.1} % only",
                    -100.0 * red_together
                ),
            });
            f.excluded.push((s.cand.coef, s.cand.term.clone()));
        }
        return Ok(Some(false));
    }
    let Joint {
        values,
        method,
        model,
        report,
        vopts,
    } = joint;
    let (keep, chosen, next, r_next) =
        needed_together(cur, &found, (keep, values, model, report), &vopts, opts, f)?;
    record_pass(&cur.model, &found, &keep, &chosen, method, f);
    cur.model = next;
    cur.report = r_next;
    cur.vopts = vopts;
    cur.noise_fresh = true;
    Ok(Some(true))
}

/// A pass's kept effects together: their values, how they were fixed, the model with them,
/// its validation and the settings (the process noise, in turbulence) that validation used.
struct Joint {
    values: Vec<Valued>,
    method: &'static str,
    model: Aircraft,
    report: crate::validate::ValidateReport,
    vopts: DiscoverOptions,
}

/// Step 4 in still or steady air: the equation-error values together, then (with `refine`)
/// refined by output error when that validates better.
#[allow(clippy::too_many_arguments)]
fn simulation_together(
    cur: &Current,
    together: Vec<Valued>,
    keep: &[(usize, f64, f64)],
    found: &[Selected],
    opts: &DiscoverOptions,
    pass: usize,
    what: &str,
    progress: &mut dyn FnMut(&str),
) -> Result<Joint> {
    let m_ee = apply(
        &cur.model,
        &together,
        &format!("discover: flight {what}, equation error"),
    );
    let r_ee = validate(&m_ee, cur.logs, &cur.vopts)?;
    let mut joint = Joint {
        values: together,
        method: "equation error",
        model: m_ee,
        report: r_ee,
        vopts: cur.vopts.clone(),
    };
    let red = (cur.gap() - joint.report.overall_theil) / cur.gap().max(f64::MIN_POSITIVE);
    if opts.refine && red >= opts.min_gap_reduction {
        progress(&format!(
            "pass {pass}: output-error refinement of {} effect(s)",
            keep.len()
        ));
        let refined = refine_by_output_error(
            cur,
            &joint.model,
            &joint.report,
            &joint.values,
            keep,
            found,
            what,
        )?;
        if let Some((vals, m, r)) = refined {
            (joint.values, joint.method, joint.model, joint.report) = (vals, "output error", m, r);
        }
    }
    Ok(joint)
}

/// Step 4 in turbulence: the kept effects' values estimated jointly with the process noise by
/// the filter-error method (from their one-at-a-time values and the current noise); when a
/// joint value leaves the physical sign, the one-at-a-time values with the noise estimated for
/// them.
fn filter_together(
    cur: &Current,
    together: &[Valued],
    keep: &[(usize, f64, f64)],
    found: &[Selected],
    noise: ProcessNoise,
    what: &str,
) -> Result<Joint> {
    let one_at_a_time = "filter error, one effect at a time";
    let m_alone = apply(
        &cur.model,
        together,
        &format!("discover: flight {what}, {one_at_a_time}"),
    );
    let params: Vec<(Coef, Monomial)> = together
        .iter()
        .map(|(c, m, _, _)| (*c, m.clone()))
        .collect();
    let cfg = filter_config(&cur.vopts);
    let joint = fit(
        &m_alone,
        cur.logs,
        &params,
        &[],
        &cfg,
        Noise::Estimate(noise),
    )
    .ok()
    .map(|(r, n)| {
        let vals: Vec<Valued> = params
            .iter()
            .zip(&r.estimates)
            .map(|((c, m), e)| (*c, m.clone(), e.value, e.sigma))
            .collect();
        (vals, n)
    })
    .filter(|(vals, _)| physical(cur, keep, found, vals));
    let mut vopts = cur.vopts.clone();
    let (values, method, model) = match joint {
        Some((vals, n)) => {
            let m = apply(
                &cur.model,
                &vals,
                &format!("discover: flight {what}, filter error"),
            );
            vopts.validate.predictor = Predictor::Filter(n);
            (vals, "filter error", m)
        }
        None => {
            renoise(&m_alone, cur.logs, &mut vopts)?;
            (together.to_vec(), one_at_a_time, m_alone)
        }
    };
    let report = validate(&model, cur.logs, &vopts)?;
    Ok(Joint {
        values,
        method,
        model,
        report,
        vopts,
    })
}

/// The options the search runs with: the input model chosen from the logs unless given, and
/// in turbulence (when `filter_in_turbulence` and the logs' residuals show it) the filter
/// predictor with its process noise estimated on `base`. Also returns that input model,
/// whether the logs are turbulent and the method choice's reason.
fn starting_options(
    base: &Aircraft,
    logs: &[FlightLog],
    opts: &DiscoverOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<(DiscoverOptions, InputModel, bool, String)> {
    let input = match opts.input {
        Some(i) => i,
        None => {
            choose_input_model(base, logs, opts.smoother, opts.atmosphere)
                .map_err(DiscoverError::Data)?
                .0
        }
    };
    let (method, reason) = choose_method(logs);
    let mut opts = DiscoverOptions {
        input: Some(input),
        ..opts.clone()
    };
    let turbulent = opts.filter_in_turbulence && method == Method::FilterError;
    if turbulent {
        progress("turbulence: estimating the filter's process noise");
        opts.validate.predictor = Predictor::Filter(ProcessNoise::default());
        renoise(base, logs, &mut opts)?;
    }
    Ok((opts, input, turbulent, reason))
}

/// Runs the workflow (see the module documentation) on `base` against `logs`; `sources` name
/// the logs, `command` goes into the new revision's history, `progress` hears each stage.
pub fn discover(
    base: &Aircraft,
    logs: &[FlightLog],
    sources: &[String],
    opts: &DiscoverOptions,
    command: &str,
    progress: &mut dyn FnMut(&str),
) -> Result<DiscoverResult> {
    if logs.is_empty() {
        return Err(DiscoverError::Data("no flight log given".into()));
    }
    let what = sources.join(" + ");
    let (opts, input, turbulent, reason) = starting_options(base, logs, opts, progress)?;
    let opts = &opts;
    progress("validating the starting model");
    let before = validate(base, logs, opts)?;
    let mut f = Findings::default();
    let mut model = base.clone();
    let mut logs: Vec<FlightLog> = logs.to_vec();
    let mut logs_changed = false;
    if opts.sensors {
        progress("data compatibility: sensor biases");
        logs_changed = sensor_step(base, &mut logs, sources, input, opts, &mut f)?;
    }
    let input_used = if opts.control_path {
        control_path_step(&mut model, &logs, input, opts, progress, &mut f)?
    } else {
        input
    };
    let mut vopts = opts.clone();
    vopts.input = Some(input_used);
    let report = if model == *base && !logs_changed {
        before.clone()
    } else {
        validate(&model, &logs, &vopts)?
    };
    // Every regressor: the library's candidates use any of them.
    let prepare_for = |m: &Aircraft| {
        prepare_all(
            m,
            &logs,
            opts.smoother,
            input_used,
            opts.atmosphere,
            Wanted::ALL,
        )
        .map_err(DiscoverError::Data)
    };
    let coef_rms_before: Vec<(Coef, f64, f64)> = {
        let data = prepare_for(&model)?;
        Coef::ALL
            .iter()
            .map(|&c| {
                (
                    c,
                    rms(&residual(base, &data, c)),
                    rms_about_mean(&measured(&data, c)),
                )
            })
            .collect()
    };
    let noise_fresh = model == *base;
    let mut cur = Current {
        model,
        report,
        logs: &logs,
        vopts: vopts.clone(),
        noise_fresh,
    };
    let mut passes = 0;
    for pass in 0..opts.max_passes {
        passes = pass + 1;
        progress(&format!(
            "pass {passes}: stepwise search of the candidate effects"
        ));
        if turbulent && !cur.noise_fresh {
            progress(&format!(
                "pass {passes}: re-estimating the filter's process noise"
            ));
            renoise(&cur.model, &logs, &mut cur.vopts)?;
            cur.report = validate(&cur.model, &logs, &cur.vopts)?;
            cur.noise_fresh = true;
        }
        let data = prepare_for(&cur.model)?;
        let step = aero_pass(&mut cur, &data, passes, opts, &what, progress, &mut f)?;
        if step.is_none() {
            break;
        }
    }
    let model = cur.model;
    let mut vopts = cur.vopts;
    let found_any = f.effects.iter().any(|e| e.kind != Kind::SensorBias) || !f.changes.is_empty();
    progress("validating the augmented model");
    let after = if found_any {
        if !cur.noise_fresh {
            renoise(&model, &logs, &mut vopts)?;
        }
        validate(&model, &logs, &vopts)?
    } else {
        before.clone()
    };
    let data = prepare_for(&model)?;
    let coefficients = coef_rms_before
        .iter()
        .map(|&(c, b, s)| CoefGap {
            coef: c.to_string(),
            rms_before: b,
            rms_after: rms(&residual(&model, &data, c)),
            signal_rms: s,
        })
        .collect();
    let aircraft = found_any.then(|| {
        let mut out = child_of(base, command, sources, f.changes);
        out.aero = model.aero.clone();
        out.actuators = model.actuators;
        out
    });
    Ok(DiscoverResult {
        effects: f.effects,
        rejected: f.rejected,
        gap_before: before.overall_theil,
        gap_after: after.overall_theil,
        before,
        after,
        aircraft,
        coefficients,
        input: input_used,
        passes,
        gap_measure: if turbulent {
            GapMeasure::Filter
        } else {
            GapMeasure::Simulation
        },
        gap_reason: reason,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holdout_takes_one_block_in_four() {
        let d = Prepared {
            source: String::new(),
            t: std::sync::Arc::new((0..800).map(|i| i as f64 * 0.01).collect()),
            dt: 0.01,
            regressors: vec![],
            moment_surfaces: vec![],
            coefficients: vec![],
            v: vec![],
            channels: vec![],
        };
        let m = holdout_mask(&[d], 2.0, 4);
        assert_eq!(m.iter().filter(|x| **x).count(), 200);
        assert!(!m[599] && m[600] && m[799]);
    }
}
