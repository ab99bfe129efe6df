//! The identification job behind `mavid identify`: choose how the logged surfaces are rebuilt
//! (by the data), run equation error, optionally refine by output error, and write the result
//! into a new revision of the model.

use super::data::{
    prepare_smoothed, prepare_with, smooth_log, InputModel, Prepared, Smoother, Wanted,
};
use super::equation_error::{
    fit_terms, identify_with, CoefFit, StepwiseConfig, TermBound, TermPrior,
};
use super::filter_error::filter_error;
use super::identifiability::{correct_for_held, unidentifiable, without_held, Unidentifiable};
use super::output_error::{output_error, OeConfig, OeResult};
use crate::controls::Between;
use crate::environment::atmosphere::Atmosphere;
use crate::ingest::FlightLog;
use crate::model::{revision::child_of, Aircraft, Coef, Monomial};

/// Which identification method `mavid identify` runs (`--method auto|ee|oe|fem`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Equation error only.
    EquationError,
    /// Equation error, then output error from its values.
    OutputError,
    /// Equation error, then the filter-error method from its values
    /// ([`super::filter_error`]).
    FilterError,
    /// Equation error, then output error, or the filter-error method when the logs show
    /// turbulence ([`super::turbulence::choose_method`]).
    Auto,
    /// Frequency-domain equation error over a band ([`super::frequency_domain`]), alone.
    FrequencyEquationError,
    /// Frequency-domain equation error, then frequency-domain output error on the linear
    /// model at each log's mean flight condition over the same band
    /// ([`super::frequency_output_error`]).
    FrequencyOutputError,
}

impl Method {
    /// The name `--method` and the JSON use: "ee", "oe", "fem", "auto", "fdee" or "fdoe".
    pub fn name(self) -> &'static str {
        match self {
            Method::EquationError => "ee",
            Method::OutputError => "oe",
            Method::FilterError => "fem",
            Method::Auto => "auto",
            Method::FrequencyEquationError => "fdee",
            Method::FrequencyOutputError => "fdoe",
        }
    }

    /// Whether equation error is followed by output error or the filter-error method.
    pub fn refines(self) -> bool {
        !matches!(self, Method::EquationError | Method::FrequencyEquationError)
    }
}

/// How `mavid identify` identifies: method, smoothing, input reconstruction, priors, bounds,
/// stepwise selection and the output-error settings.
#[derive(Debug, Clone)]
pub struct IdentifyConfig {
    /// Equation error alone, or followed by output error or the filter-error method.
    pub method: Method,
    /// How the logged states are smoothed and differentiated for equation error.
    pub smoother: Smoother,
    /// None: chosen by the data (see [`choose_input_model`]).
    pub input: Option<InputModel>,
    /// Prior values and sigmas of terms (`--prior`), weighted pseudo-observations in the fits.
    pub priors: Vec<TermPrior>,
    /// Bounds on terms of the equation-error fits (a term the equation error holds on a
    /// bound is held there by output error too).
    pub bounds: Vec<TermBound>,
    /// Choose each coefficient's terms by stepwise regression (None: the model's terms).
    pub stepwise: Option<StepwiseConfig>,
    /// Output-error settings (segment length, substeps, iterations, tolerance), used with
    /// [`Method::OutputError`]; its input model and atmosphere are replaced by the ones above.
    pub oe: OeConfig,
    /// Atmosphere that gives the density where the log has no `rho` column.
    pub atmosphere: Atmosphere,
    /// Band (Hz) of [`Method::FrequencyEquationError`] and [`Method::FrequencyOutputError`]; None:
    /// [`super::frequency_domain::DEFAULT_BAND`].
    pub band: Option<(f64, f64)>,
}

/// One coefficient of the identified model: (term, value, sigma) and R^2.
#[derive(Debug, Clone)]
pub struct FinalFit {
    /// The coefficient.
    pub coef: Coef,
    /// Its terms with the final value and 1-sigma standard error.
    pub terms: Vec<(Monomial, f64, f64)>,
    /// R^2 of the final values on the equation-error data.
    pub r2: f64,
}

/// How each candidate input reconstruction fitted the moment equations.
#[derive(Debug, Clone, serde::Serialize)]
pub struct InputCandidate {
    /// Reconstruction between samples: "linear", "hold" or "next".
    pub between: String,
    /// Whether the reconstruction went through the model's actuators.
    pub actuators: bool,
    /// Sum over Cl, Cm, Cn of the equation-error residual variance relative to the signal's.
    pub residual: f64,
    /// Effective number of independent samples of its residuals: n times the smallest, over
    /// the three fits, of the median (white sigma / coloured sigma)^2.
    pub effective_samples: f64,
    /// The reference's residual over this one's (1 for the reference itself: the better of
    /// linear interpolation and "each sample ends its interval"; 1 when either residual is
    /// not finite).
    pub f: f64,
    /// P(F > f) with (its, the reference's) effective samples as degrees of freedom: the
    /// chance that noise alone makes it fit this much better (1 for the reference).
    pub p: f64,
}

/// Significance hold needs to be chosen over the reconstructions without a timing shift: a
/// smaller residual alone is not evidence (noise, and few effective samples in a short log).
pub const INPUT_SIGNIFICANCE: f64 = 0.01;

/// What an identification produced: the new revision, the input model, both methods' fits and
/// the data they were made on.
#[derive(Debug, Clone)]
pub struct IdentifyResult {
    /// The method that ran (never [`Method::Auto`]).
    pub method: Method,
    /// Why it is the one that ran ("given" when it was asked for).
    pub method_reason: String,
    /// The identified model: a child revision of the input with the identified values, sigmas and
    /// sources (and, with stepwise selection, the selected terms).
    pub aircraft: Aircraft,
    /// The input reconstruction used (given, or chosen by the data).
    pub input: InputModel,
    /// The candidates tried when the data chose (empty when it was given).
    pub candidates: Vec<InputCandidate>,
    /// Why the input reconstruction is the one used.
    pub input_reason: String,
    /// The equation-error fits, one per coefficient with terms.
    pub ee: Vec<CoefFit>,
    /// The output-error result, with [`Method::OutputError`] (or the filter-error method's,
    /// with [`Method::FilterError`]).
    pub oe: Option<OeResult>,
    /// Per coefficient of the final model: its terms and R^2 on the equation-error data.
    pub final_fits: Vec<FinalFit>,
    /// The equation-error data of every log, in the order given.
    pub data: Vec<Prepared>,
    /// The part of each term's sigma that quantities estimated before the identification
    /// bring (the reconstructed wind; [`super::consider`]); empty when none were considered.
    pub consider: super::consider::ConsiderSigmas,
    /// Terms the data cannot determine ([`super::identifiability`]): left out of every fit,
    /// they keep the input model's values.
    pub unidentifiable: Vec<Unidentifiable>,
}

/// Tries linear interpolation, hold, and each-sample-ends-its-interval (through the model's
/// actuators when it has a rate limit) and lets the data say how the surfaces moved between
/// samples: the better fit of the moment equations of linear interpolation and
/// each-sample-ends-its-interval, unless hold (a half-sample shift of every surface against
/// them, what held commands are) fits significantly better by an F test on the residuals'
/// effective samples ([`INPUT_SIGNIFICANCE`]). Returns the choice, every candidate's score
/// and the reason; errors when a log cannot be prepared.
pub fn choose_input_model(
    ac: &Aircraft,
    logs: &[FlightLog],
    smoother: Smoother,
    atm: Atmosphere,
) -> Result<(InputModel, Vec<InputCandidate>, String), String> {
    choose_input_keeping_data(ac, logs, smoother, atm).map(|c| (c.input, c.candidates, c.reason))
}

/// What [`choose_input_keeping_data`] found: the choice, every candidate's score, the reason,
/// and the chosen reconstruction's prepared data (the aircraft's own terms' regressors).
struct InputChoice {
    input: InputModel,
    candidates: Vec<InputCandidate>,
    reason: String,
    data: Vec<Prepared>,
}

/// Logs longer than this in all (samples) choose their input reconstruction on blocks of each
/// log spread over its length, at most [`CHOICE_BLOCKS`] per log and [`CHOICE_SAMPLES`] in all
/// (each log's first, middle and last block first, all of them only when those leave the
/// choice open): how the logger held its surfaces between samples does not change along a
/// log, and a third of a million samples decide it with effective samples to spare, at a
/// fraction of the cost of preparing every candidate on every sample.
pub const CHOICE_SAMPLES: usize = 300_000;

/// Blocks per log that a long log's input choice is made on ([`CHOICE_SAMPLES`]).
pub const CHOICE_BLOCKS: usize = 10;

/// Shortest block of a long log's input choice (samples): long against the smoother's edges.
const MIN_CHOICE_BLOCK: usize = 2_000;

/// The blocks of each log a long log set's choice is first made on (of [`CHOICE_BLOCKS`]):
/// its first, middle and last. When they decide it ([`decisive`]) the other blocks are not
/// prepared.
const FIRST_CHOICE_BLOCKS: [usize; 3] = [0, CHOICE_BLOCKS / 2, CHOICE_BLOCKS - 1];

/// [`choose_input_model`], keeping the chosen candidate's data so that it is not prepared
/// again; logs longer than [`CHOICE_SAMPLES`] in all choose on blocks of themselves
/// ([`choice_blocks`]), first on [`FIRST_CHOICE_BLOCKS`] of each and, unless those decide it,
/// on all [`CHOICE_BLOCKS`]; the chosen reconstruction is then prepared on every sample.
fn choose_input_keeping_data(
    ac: &Aircraft,
    logs: &[FlightLog],
    smoother: Smoother,
    atm: Atmosphere,
) -> Result<InputChoice, String> {
    let Some(first) = choice_blocks(logs, &FIRST_CHOICE_BLOCKS)? else {
        return choose_on(ac, logs, smoother, atm);
    };
    let mut c = choose_on(ac, &first, smoother, atm)?;
    let mut on = first.len();
    drop(first);
    if !decisive(&c.candidates) {
        drop(c);
        let all: Vec<usize> = (0..CHOICE_BLOCKS).collect();
        let blocks = choice_blocks(logs, &all)?.expect("a long log set has blocks");
        on = blocks.len();
        c = choose_on(ac, &blocks, smoother, atm)?;
    }
    drop(std::mem::take(&mut c.data));
    c.data = prepare_all(ac, logs, smoother, c.input, atm, Wanted::of(ac))?;
    c.reason = format!(
        "{} (chosen on {on} blocks of {} samples spread over the logs)",
        c.reason,
        block_len(logs)
    );
    Ok(c)
}

/// Whether a choice's candidates decide it beyond what more samples could change: the
/// reference (the smaller residual without a timing shift) fits significantly better than
/// every other candidate without one, and hold is significantly better than the reference
/// or significantly worse (each by the F test on the effective samples, at
/// [`INPUT_SIGNIFICANCE`]).
fn decisive(candidates: &[InputCandidate]) -> bool {
    let hold = Between::Hold.name();
    let Some(reference) = candidates
        .iter()
        .filter(|c| c.between != hold)
        .min_by(|a, b| a.residual.total_cmp(&b.residual))
    else {
        return false;
    };
    let worse = |c: &InputCandidate| {
        let f = c.residual / reference.residual;
        f.is_finite()
            && f > 1.0
            && crate::fit::stats::f_sf(f, c.effective_samples, reference.effective_samples)
                < INPUT_SIGNIFICANCE
    };
    candidates.iter().all(|c| {
        std::ptr::eq(c, reference) || worse(c) || (c.between == hold && c.p < INPUT_SIGNIFICANCE)
    })
}

/// Samples per block of a long log's input choice.
fn block_len(logs: &[FlightLog]) -> usize {
    (CHOICE_SAMPLES / (CHOICE_BLOCKS * logs.len().max(1))).max(MIN_CHOICE_BLOCK)
}

/// The blocks a long log set's input choice is made on: of [`CHOICE_BLOCKS`] per log, evenly
/// spread from its start to its end, those numbered `which` (increasing), log after log
/// (the whole log when it is shorter than the blocks); None when the logs hold at most
/// [`CHOICE_SAMPLES`] samples in all.
fn choice_blocks(logs: &[FlightLog], which: &[usize]) -> Result<Option<Vec<FlightLog>>, String> {
    let total: usize = logs.iter().map(FlightLog::len).sum();
    if total <= CHOICE_SAMPLES {
        return Ok(None);
    }
    let len = block_len(logs);
    let mut blocks = Vec::new();
    for log in logs {
        let n = log.len();
        if n <= len * CHOICE_BLOCKS {
            blocks.push(log.clone());
            continue;
        }
        let t = log.t();
        for &k in which {
            let start = k * (n - len) / (CHOICE_BLOCKS - 1);
            let seg = log
                .segment(t[start], t[start + len - 1])
                .map_err(|e| e.to_string())?;
            blocks.push(seg);
        }
    }
    Ok(Some(blocks))
}

/// The input reconstructions a choice tries: linear interpolation, and hold and
/// each-sample-ends-its-interval (through the actuators when the model has a rate limit).
fn input_candidates(ac: &Aircraft) -> Vec<InputModel> {
    let with_act = ac.actuators.rate_limit.is_some();
    let mut candidates = vec![
        InputModel {
            between: Between::Linear,
            actuators: false,
        },
        InputModel {
            between: Between::Hold,
            actuators: with_act,
        },
        InputModel {
            between: Between::Next,
            actuators: with_act,
        },
    ];
    candidates.dedup();
    candidates
}

/// The choice of [`choose_input_keeping_data`] on `logs` themselves: every candidate scored
/// ([`score_candidates`]), then hold taken only when significantly better than the
/// reference ([`choice_of`]).
fn choose_on(
    ac: &Aircraft,
    logs: &[FlightLog],
    smoother: Smoother,
    atm: Atmosphere,
) -> Result<InputChoice, String> {
    let scores = score_candidates(ac, logs, smoother, atm)?;
    let (reference, r0, n0) = scores
        .scored
        .iter()
        .copied()
        .filter(|s| s.0.between != Between::Hold)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or(scores.scored[0]);
    let report = candidate_report(&scores.scored, reference, r0, n0);
    let (input, reason) = choice_of(&report, &scores.scored, reference, n0);
    let data = match (scores.hold_data, scores.best_plain) {
        (Some((h, d)), _) if h == input => d,
        (_, Some((_, d))) => d,
        _ => unreachable!("linear interpolation is always a candidate"),
    };
    Ok(InputChoice {
        input,
        candidates: report,
        reason,
        data,
    })
}

/// What [`score_candidates`] found: each candidate with its moment residual and effective
/// samples, in the candidates' order, and the data of the better candidate without a timing
/// shift and of hold.
struct Scores {
    scored: Vec<(InputModel, f64, f64)>,
    best_plain: Option<(InputModel, Vec<Prepared>)>,
    hold_data: Option<(InputModel, Vec<Prepared>)>,
}

/// Prepares `logs` with each of [`input_candidates`] and scores it by [`moment_residual`].
/// The candidates differ in the surfaces alone: the channels are smoothed once. The
/// candidates without a timing shift are prepared first and only the better one's data kept,
/// then hold's: at most two candidates' data are held at once.
fn score_candidates(
    ac: &Aircraft,
    logs: &[FlightLog],
    smoother: Smoother,
    atm: Atmosphere,
) -> Result<Scores, String> {
    let candidates = input_candidates(ac);
    let is_hold = |m: &InputModel| m.between == Between::Hold;
    let order = (0..candidates.len())
        .filter(|&i| !is_hold(&candidates[i]))
        .chain((0..candidates.len()).filter(|&i| is_hold(&candidates[i])));
    let mut slots = vec![None; candidates.len()];
    let mut best_plain: Option<(f64, InputModel, Vec<Prepared>)> = None;
    let mut hold_data = None;
    let wanted = Wanted::of(ac);
    // The logs (a long log's blocks) are prepared in parallel: rebuilding the surfaces
    // through the actuators is a sequential pass over each.
    use rayon::prelude::*;
    let smoothed = logs
        .iter()
        .map(|l| smooth_log(l, smoother, wanted))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())?;
    for i in order {
        let input = candidates[i];
        let data = logs
            .par_iter()
            .zip(&smoothed)
            .map(|(l, sm)| prepare_smoothed(ac, l, sm, input, atm, wanted))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| e.to_string())?;
        let (total, eff) = moment_residual(ac, &data);
        slots[i] = Some((input, total, eff));
        if is_hold(&input) {
            hold_data = Some((input, data));
        } else if best_plain
            .as_ref()
            .is_none_or(|b| total.total_cmp(&b.0).is_lt())
        {
            best_plain = Some((total, input, data));
        }
    }
    Ok(Scores {
        scored: slots.into_iter().flatten().collect(),
        best_plain: best_plain.map(|(_, i, d)| (i, d)),
        hold_data,
    })
}

/// Each scored candidate against the reference (the better of the reconstructions without a
/// timing shift, residual `r0` on `n0` effective samples): F and its p value.
fn candidate_report(
    scored: &[(InputModel, f64, f64)],
    reference: InputModel,
    r0: f64,
    n0: f64,
) -> Vec<InputCandidate> {
    scored
        .iter()
        .map(|&(i, r, n)| {
            // A residual that is not finite (a fit without excitation) proves nothing: F 1.
            let comparable = r.is_finite() && r0.is_finite() && r > 0.0;
            let f = if comparable { r0 / r } else { 1.0 };
            let own = i == reference || !comparable;
            InputCandidate {
                between: i.between.name().into(),
                actuators: i.actuators,
                residual: r,
                effective_samples: n,
                f: if own { 1.0 } else { f },
                p: if own {
                    1.0
                } else {
                    crate::fit::stats::f_sf(f, n, n0)
                },
            }
        })
        .collect()
}

/// The chosen reconstruction and the reason: hold (a half-sample shift of every surface
/// against the reference) when it fits significantly better ([`INPUT_SIGNIFICANCE`]), the
/// reference otherwise.
fn choice_of(
    report: &[InputCandidate],
    scored: &[(InputModel, f64, f64)],
    reference: InputModel,
    n0: f64,
) -> (InputModel, String) {
    let name = |m: InputModel| {
        format!(
            "{}{}",
            m.between.name(),
            if m.actuators {
                " through the actuators"
            } else {
                ""
            }
        )
    };
    let hold = report
        .iter()
        .zip(scored)
        .find(|(_, s)| s.0.between == Between::Hold && s.0 != reference);
    match hold {
        Some((c, s)) if c.p < INPUT_SIGNIFICANCE => (
            s.0,
            format!(
                "{}: its moment residual is {:.3} of {}'s (F = {:.3} on {:.0} and {:.0} effective samples, p = {:.1e} < {INPUT_SIGNIFICANCE})",
                name(s.0),
                1.0 / c.f,
                name(reference),
                c.f,
                c.effective_samples,
                n0,
                c.p
            ),
        ),
        Some((c, _)) => (
            reference,
            format!(
                "{}: the smallest moment residual without a timing shift; hold is not significantly better (F = {:.3}, p = {:.2})",
                name(reference),
                c.f,
                c.p
            ),
        ),
        None => (
            reference,
            format!("{}: the smallest moment residual", name(reference)),
        ),
    }
}

/// The moment equations' relative residual summed over Cl, Cm, Cn, and the effective number
/// of independent samples of their residuals (n (sigma_white / sigma)^2, median over a fit's
/// terms, the smallest over the fits).
fn moment_residual(ac: &Aircraft, data: &[Prepared]) -> (f64, f64) {
    let mut total = 0.0;
    let mut eff = f64::INFINITY;
    for c in [Coef::Cl, Coef::Cm, Coef::Cn] {
        let terms: Vec<Monomial> = ac.terms_of(c).map(|t| t.term.clone()).collect();
        if terms.is_empty() {
            continue;
        }
        let f = fit_terms(data, c, &terms, &[]);
        total += 1.0 - f.r2;
        let mut ratio: Vec<f64> = f
            .fit
            .sigma
            .iter()
            .zip(&f.fit.sigma_white)
            .filter(|(s, w)| s.is_finite() && w.is_finite() && **s > 0.0)
            .map(|(s, w)| (w / s).powi(2).min(1.0))
            .collect();
        ratio.sort_by(f64::total_cmp);
        if let Some(m) = ratio.get(ratio.len() / 2) {
            eff = eff.min(f.fit.n as f64 * m);
        }
    }
    (total, if eff.is_finite() { eff.max(1.0) } else { 1.0 })
}

/// [`prepare_with`] every log, in order; the error names the log.
pub fn prepare_all(
    ac: &Aircraft,
    logs: &[FlightLog],
    smoother: Smoother,
    input: InputModel,
    atm: Atmosphere,
    wanted: Wanted,
) -> Result<Vec<Prepared>, String> {
    logs.iter()
        .map(|l| prepare_with(ac, l, smoother, input, atm, wanted).map_err(|e| e.to_string()))
        .collect()
}

/// Rows per block of [`final_fit`]'s pass over the samples.
const FINAL_FIT_ROWS: usize = 1 << 14;

/// The terms of `c` in `model` and the R^2 they give on `data`: the prediction made block by
/// block of [`FINAL_FIT_ROWS`] samples (no full-length column is made), the sums taken in
/// sample order.
fn final_fit(model: &Aircraft, data: &[Prepared], c: Coef) -> FinalFit {
    let moment = matches!(c, Coef::Cl | Coef::Cm | Coef::Cn);
    let model_terms: Vec<&crate::model::AeroTerm> = model.terms_of(c).collect();
    let y_all = || data.iter().flat_map(|d| d.coefficients[c.index()].iter());
    let n: usize = data.iter().map(|d| d.coefficients[c.index()].len()).sum();
    let mean = y_all().sum::<f64>() / n as f64;
    let ss_tot: f64 = y_all().map(|a| (a - mean).powi(2)).sum();
    let mut ss_res = 0.0;
    let (mut pred, mut col) = (vec![0.0; FINAL_FIT_ROWS], vec![0.0; FINAL_FIT_ROWS]);
    for d in data {
        let y = &d.coefficients[c.index()];
        for start in (0..y.len()).step_by(FINAL_FIT_ROWS) {
            let rows = start..(start + FINAL_FIT_ROWS).min(y.len());
            let p = &mut pred[..rows.len()];
            p.fill(0.0);
            for t in &model_terms {
                let x = &mut col[..rows.len()];
                x.fill(1.0);
                super::equation_error::term_block(d, moment, &t.term, start, x);
                for (pi, xi) in p.iter_mut().zip(x.iter()) {
                    *pi += t.value * xi;
                }
            }
            for (a, b) in y[rows].iter().zip(p.iter()) {
                ss_res += (a - b).powi(2);
            }
        }
    }
    let r2 = if ss_tot > 0.0 {
        1.0 - ss_res / ss_tot
    } else {
        1.0
    };
    let terms = model_terms
        .iter()
        .map(|t| (t.term.clone(), t.value, t.sigma.unwrap_or(f64::NAN)))
        .collect();
    FinalFit { coef: c, terms, r2 }
}

/// The refinement `method` runs from `model` on `params` (output error, the filter-error
/// method or the frequency-domain output error) and the name the sources give it.
fn refine(
    method: Method,
    model: &Aircraft,
    logs: &[FlightLog],
    data: &[Prepared],
    params: &super::output_error::ParamSet,
    cfg: &IdentifyConfig,
    input: InputModel,
) -> Result<(OeResult, &'static str), String> {
    let oe_cfg = OeConfig {
        input,
        atmosphere: cfg.atmosphere,
        ..cfg.oe
    };
    match method {
        Method::FilterError => filter_error(model, logs, params, &cfg.priors, &oe_cfg)
            .map(|r| (r, "filter error"))
            .map_err(|e| e.to_string()),
        Method::FrequencyOutputError => super::frequency_output_error::fdoe(
            model,
            logs,
            data,
            params,
            &cfg.priors,
            &super::frequency_output_error::FdoeSettings {
                band: cfg.band.unwrap_or(super::frequency_domain::DEFAULT_BAND),
                between: input.between,
                atmosphere: cfg.atmosphere,
            },
        )
        .map(|r| (r, "frequency-domain output error")),
        _ => output_error(model, logs, params, &cfg.priors, &oe_cfg)
            .map(|r| (r, "output error"))
            .map_err(|e| e.to_string()),
    }
}

/// Runs the identification of `ac` on `logs` as `cfg` says and makes the child revision;
/// `sources` names the logs for provenance and `command` is recorded in its history. Errors
/// (a sentence) when a log cannot be prepared or a fit or output error fails.
pub fn run(
    ac: &Aircraft,
    logs: &[FlightLog],
    sources: &[String],
    cfg: &IdentifyConfig,
    command: &str,
) -> Result<IdentifyResult, String> {
    let (choice, data) = input_and_data(ac, logs, cfg)?;
    let held = unidentifiable(ac, &data, &cfg.priors);
    if held.len() == ac.aero.len() {
        return Err(format!(
            "no term of the model can be identified from this data: {}",
            held_list(&held)
        ));
    }
    let (ee, ee_name) = equation_error_fits(ac, &data, cfg, &held)?;
    let mut changes = Vec::new();
    // Stepwise: the model's term list becomes the selected terms (new ones start at zero).
    let base = if cfg.stepwise.is_some() {
        let (b, ch) = with_terms_of(ac, &ee, &held);
        changes = ch;
        b
    } else {
        ac.clone()
    };
    let mut model = base.clone();
    let what = sources.join(" + ");
    for f in &ee {
        let coef = Coef::parse(&f.coef).expect("fits are named by Coef");
        for t in &f.terms {
            let value = Estimate {
                value: t.value,
                sigma: t.sigma,
                method: ee_name,
            };
            set_term(&mut changes, &mut model, coef, &t.monomial, value, &what);
        }
    }
    for h in &held {
        changes.push(format!(
            "{} {}: kept at {} ({})",
            h.coef, h.term, h.value, h.reason
        ));
    }
    let (method, method_reason) = match cfg.method {
        Method::Auto => super::turbulence::choose_method(logs),
        m => (m, "given".to_string()),
    };
    let mut oe = None;
    if method.refines() {
        let params = refined_params(&base, &ee, &held);
        let (r, how) = refine(method, &model, logs, &data, &params, cfg, choice.input)?;
        changes.retain(|c| c.contains("(stepwise)") || c.contains(": kept at "));
        // Held terms keep their equation-error values.
        for e in &r.estimates {
            let coef = Coef::parse(&e.coef).expect("estimates are named by Coef");
            let term = Monomial::parse(&e.term).expect("estimates carry canonical terms");
            let value = Estimate {
                value: e.value,
                sigma: e.sigma,
                method: how,
            };
            set_term(&mut changes, &mut model, coef, &term, value, &what);
        }
        oe = Some(r);
    }
    // R^2 of each coefficient under the final model, on the equation-error data (the
    // coefficients in parallel).
    use rayon::prelude::*;
    let final_fits = Coef::ALL
        .par_iter()
        .filter(|c| model.terms_of(**c).next().is_some())
        .map(|&c| final_fit(&model, &data, c))
        .collect();
    // The new revision is a child of the model we started from, with the identified terms.
    let mut out = child_of(ac, command, sources, changes);
    out.aero = model.aero;
    Ok(IdentifyResult {
        method,
        method_reason,
        aircraft: out,
        input: choice.input,
        candidates: choice.candidates,
        input_reason: choice.reason,
        ee,
        oe,
        final_fits,
        data,
        consider: Vec::new(),
        unidentifiable: held,
    })
}

/// The input reconstruction (`cfg`'s, or chosen from the data) and the logs prepared with
/// it: the regressors of the model's terms and of the stepwise candidates (the choice's data
/// serve when they are the same). The returned choice's `data` is empty.
fn input_and_data(
    ac: &Aircraft,
    logs: &[FlightLog],
    cfg: &IdentifyConfig,
) -> Result<(InputChoice, Vec<Prepared>), String> {
    let mut choice = match cfg.input {
        Some(input) => InputChoice {
            input,
            candidates: Vec::new(),
            reason: "given".to_string(),
            data: Vec::new(),
        },
        None => choose_input_keeping_data(ac, logs, cfg.smoother, cfg.atmosphere)?,
    };
    let wanted = Wanted::of(ac).or(Wanted::of_terms(
        cfg.stepwise
            .iter()
            .flat_map(|s| s.candidates.iter().map(|(_, m)| m)),
    ));
    // A given input has no choice's data; data of other regressors are dropped before the
    // logs are prepared again.
    let chosen = std::mem::take(&mut choice.data);
    let data = if cfg.input.is_none() && wanted == Wanted::of(ac) {
        chosen
    } else {
        drop(chosen);
        prepare_all(ac, logs, cfg.smoother, choice.input, cfg.atmosphere, wanted)?
    };
    Ok((choice, data))
}

/// The equation-error fits of the terms of `ac` not `held` (time or frequency domain, as
/// `cfg.method` says), each corrected for the held terms' contribution, and the method's name.
fn equation_error_fits(
    ac: &Aircraft,
    data: &[Prepared],
    cfg: &IdentifyConfig,
    held: &[Unidentifiable],
) -> Result<(Vec<CoefFit>, &'static str), String> {
    let fitted = without_held(ac, held);
    let frequency = matches!(
        cfg.method,
        Method::FrequencyEquationError | Method::FrequencyOutputError
    );
    let (mut ee, name) = if frequency {
        if !cfg.bounds.is_empty() || cfg.stepwise.is_some() {
            return Err(
                "the frequency-domain equation error takes neither bounds nor stepwise selection"
                    .into(),
            );
        }
        let band = cfg.band.unwrap_or(super::frequency_domain::DEFAULT_BAND);
        (
            super::frequency_domain::fit_all(&fitted, data, &cfg.priors, band)?,
            "frequency-domain equation error",
        )
    } else {
        (
            identify_with(
                &fitted,
                data,
                &cfg.priors,
                &cfg.bounds,
                cfg.stepwise.as_ref(),
            )?,
            "equation error",
        )
    };
    for f in &mut ee {
        let coef = Coef::parse(&f.coef).expect("fits are named by Coef");
        for (k, t) in f.terms.iter_mut().enumerate() {
            let d = correct_for_held(held, coef, &t.monomial);
            t.value -= d;
            f.fit.theta[k] -= d;
        }
    }
    Ok((ee, name))
}

/// The terms of `base` output error (or its relatives) refines: all but those the equation
/// error holds on a bound (they stay there) and the held ones.
fn refined_params(
    base: &Aircraft,
    ee: &[CoefFit],
    held: &[Unidentifiable],
) -> Vec<(Coef, Monomial)> {
    let on_bound = |c: Coef, m: &Monomial| {
        ee.iter().any(|f| {
            f.coef == c.name()
                && f.terms
                    .iter()
                    .any(|t| t.monomial == *m && t.at_bound.is_some())
        })
    };
    base.aero
        .iter()
        .filter(|t| !on_bound(t.coef, &t.term))
        .filter(|t| {
            !held
                .iter()
                .any(|h| h.coef == t.coef.name() && h.monomial == t.term)
        })
        .map(|t| (t.coef, t.term.clone()))
        .collect()
}

/// A term's new value, its sigma and the method that gave them.
#[derive(Clone, Copy)]
struct Estimate<'a> {
    value: f64,
    sigma: f64,
    method: &'a str,
}

/// Sets the term `coef` `term` of `model` (when it has it) to `e`, its source the flights
/// `what`, and describes the change in `changes`. An unknown sigma is left out of the file,
/// never written as NaN.
fn set_term(
    changes: &mut Vec<String>,
    model: &mut Aircraft,
    coef: Coef,
    term: &Monomial,
    e: Estimate,
    what: &str,
) {
    let Some(t) = model
        .aero
        .iter_mut()
        .find(|t| t.coef == coef && &t.term == term)
    else {
        return;
    };
    let spread = if e.sigma.is_finite() {
        format!("{:.2e}", e.sigma)
    } else {
        "unknown (singular information)".to_string()
    };
    changes.push(format!(
        "{coef} {term}: {} -> {:.6} +- {spread} ({})",
        t.value, e.value, e.method
    ));
    t.value = e.value;
    t.sigma = e.sigma.is_finite().then_some(e.sigma);
    t.source = Some(format!("flight: {what}, {}", e.method));
}

/// "CY dr (its regressor is zero throughout the data); ..." for an error message.
fn held_list(held: &[Unidentifiable]) -> String {
    held.iter()
        .map(|h| format!("{} {} ({})", h.coef, h.term, h.reason))
        .collect::<Vec<_>>()
        .join("; ")
}

/// `ac` with each fitted coefficient's terms replaced by those of its fit: unselected terms
/// dropped, newly selected ones added (value 0 until identified), and the changes described.
fn with_terms_of(
    ac: &Aircraft,
    ee: &[CoefFit],
    held: &[Unidentifiable],
) -> (Aircraft, Vec<String>) {
    let mut out = ac.clone();
    let mut changes = Vec::new();
    for f in ee {
        let coef = Coef::parse(&f.coef).expect("fits are named by Coef");
        let keep = |m: &Monomial| {
            f.terms.iter().any(|t| t.monomial == *m)
                || held.iter().any(|h| h.coef == f.coef && h.monomial == *m)
        };
        for t in ac.terms_of(coef).filter(|t| !keep(&t.term)) {
            changes.push(format!(
                "{coef} {}: not selected, dropped (stepwise)",
                t.term
            ));
        }
        out.aero.retain(|t| t.coef != coef || keep(&t.term));
        for t in &f.terms {
            if out.term(coef, &t.monomial).is_none() {
                changes.push(format!("{coef} {}: selected, added (stepwise)", t.monomial));
                let at = out
                    .aero
                    .iter()
                    .rposition(|a| a.coef == coef)
                    .map_or(out.aero.len(), |i| i + 1);
                out.aero.insert(
                    at,
                    crate::model::AeroTerm {
                        coef,
                        term: t.monomial.clone(),
                        value: 0.0,
                        sigma: None,
                        source: None,
                    },
                );
            }
        }
    }
    (out, changes)
}

/// Local slope of a coefficient's alpha polynomial at `alpha` (other regressors zero), with
/// its standard deviation from the covariance of the polynomial's terms: what a short alpha
/// range determines even when the polynomial's terms are not separately identifiable.
pub fn alpha_slope(
    terms: &[(Monomial, f64)],
    cov: Option<&nalgebra::DMatrix<f64>>,
    alpha: f64,
) -> (f64, f64) {
    use crate::model::Regressor;
    let grad: Vec<f64> = terms
        .iter()
        .map(|(m, _)| {
            let k = m.power_of(Regressor::Alpha);
            if k == 0 || m.factors().len() != 1 {
                0.0
            } else {
                k as f64 * alpha.powi(k as i32 - 1)
            }
        })
        .collect();
    let slope = terms.iter().zip(&grad).map(|((_, v), g)| v * g).sum();
    let var = cov.map_or(f64::NAN, |c| {
        let mut s = 0.0;
        for a in 0..grad.len() {
            for b in 0..grad.len() {
                s += grad[a] * c[(a, b)] * grad[b];
            }
        }
        s
    });
    (slope, var.max(0.0).sqrt())
}

/// A term of an alpha polynomial's shape: alpha^k alone, k >= 2.
pub fn is_shape_term(m: &Monomial) -> bool {
    m.factors().len() == 1 && m.power_of(crate::model::Regressor::Alpha) >= 2
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::{Table, AIR_ANGLES, REQUIRED_COLUMNS};

    /// A log of `n` samples at 100 Hz, every channel but t zero (the block layout needs no
    /// flight).
    fn log_of(n: usize) -> FlightLog {
        let names: Vec<String> = REQUIRED_COLUMNS
            .iter()
            .chain(AIR_ANGLES.iter())
            .map(|c| c.to_string())
            .collect();
        let cols = names
            .iter()
            .map(|c| match c.as_str() {
                "t" => (0..n).map(|i| i as f64 * 0.01).collect(),
                "V" => vec![13.0; n],
                _ => vec![0.0; n],
            })
            .collect();
        let table = Table::from_columns(std::path::Path::new("long.csv"), names, cols).unwrap();
        FlightLog::from_table(table).unwrap()
    }

    fn candidate(between: Between, residual: f64, effective_samples: f64) -> InputCandidate {
        InputCandidate {
            between: between.name().into(),
            actuators: false,
            residual,
            effective_samples,
            f: 1.0,
            p: 1.0,
        }
    }

    #[test]
    fn a_choice_is_decisive_only_when_every_comparison_is_significant() {
        let with_hold = |r_hold: f64, p_hold: f64| {
            let mut hold = candidate(Between::Hold, r_hold, 20_000.0);
            hold.p = p_hold;
            [
                candidate(Between::Linear, 0.0028, 800.0),
                hold,
                candidate(Between::Next, 0.00058, 20_000.0),
            ]
        };
        // The tiled clean flight's figures: next 5 times better than linear, hold 90 times worse.
        assert!(decisive(&with_hold(0.053, 1.0)));
        // Hold significantly better: decided too.
        assert!(decisive(&with_hold(0.0004, 1e-9)));
        // Hold neither significantly better nor worse: the other blocks decide.
        assert!(!decisive(&with_hold(0.00059, 0.3)));
        // Linear and next within noise of each other on few effective samples.
        let close = [
            candidate(Between::Linear, 0.00060, 300.0),
            candidate(Between::Next, 0.00058, 300.0),
        ];
        assert!(!decisive(&close));
        // A residual that is not finite decides nothing.
        let unfit = [
            candidate(Between::Linear, f64::NAN, 300.0),
            candidate(Between::Next, 0.00058, 300.0),
        ];
        assert!(!decisive(&unfit));
    }

    #[test]
    fn a_long_log_chooses_on_ten_blocks_from_its_start_to_its_end_and_a_short_one_on_itself() {
        let all: Vec<usize> = (0..CHOICE_BLOCKS).collect();
        assert!(choice_blocks(&[log_of(CHOICE_SAMPLES)], &all)
            .unwrap()
            .is_none());
        let n = 400_000;
        let blocks = choice_blocks(&[log_of(n)], &all).unwrap().expect("blocks");
        assert_eq!(blocks.len(), CHOICE_BLOCKS);
        let len = CHOICE_SAMPLES / CHOICE_BLOCKS;
        assert!(blocks.iter().all(|b| b.len() == len));
        assert_eq!(blocks[0].t()[0], 0.0);
        let last = blocks[CHOICE_BLOCKS - 1].t();
        assert_eq!(last[last.len() - 1], (n - 1) as f64 * 0.01);
        // Blocks do not overlap: each starts after the previous one ends.
        for w in blocks.windows(2) {
            assert!(w[1].t()[0] > w[0].t()[w[0].len() - 1]);
        }
    }
}
