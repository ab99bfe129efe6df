//! The result of an identification as a typed summary with stable keys: what `mavid identify
//! --json` prints.

use super::compat::CompatResult;
use super::data::ChannelInfo;
use super::equation_error::{BoundReport, StepRecord};
use super::identify::{IdentifyResult, InputCandidate};
use super::output_error::OeResult;
use crate::airdata::AirDataSummary;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// One identified term (sigma null when it is not finite).
#[derive(Debug, Clone, Serialize)]
pub struct TermValue {
    /// The term as the aircraft file writes it ("1", "alpha", "alpha*de_sym", "q_hat").
    pub term: String,
    /// Identified value (non-dimensional coefficient per unit of the term's regressors, rad-based).
    pub value: f64,
    /// Its standard error (1 sigma): coloured-residual sigma of the final method, with the
    /// air-data reconstruction's share added where logs were reconstructed.
    pub sigma: f64,
    /// The share of `sigma` the reconstructed wind's uncertainty brings (1 sigma; the total
    /// is the root sum of squares); absent when no log was reconstructed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_air_data: Option<f64>,
}

/// One coefficient: its terms and R^2; the stepwise steps when stepwise selection ran, the
/// bounds when any applied.
#[derive(Debug, Clone, Serialize)]
pub struct CoefSummary<'a> {
    /// The coefficient's identified terms, in the final fit's order.
    pub terms: Vec<TermValue>,
    /// R^2 of the final fit of the coefficient.
    pub r2: f64,
    /// Stepwise selection's steps (enter or remove, term, F, PSE, R^2), when `--stepwise` ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stepwise: Option<&'a [StepRecord]>,
    /// The coefficient's bounded terms and whether each is held on a bound, when any applied.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bounds: Option<&'a [BoundReport]>,
}

/// The input reconstruction used and the candidates' moment residuals.
#[derive(Debug, Clone, Serialize)]
pub struct InputSummary<'a> {
    /// How surfaces are rebuilt between samples ("linear", "hold" or "next").
    pub between: &'static str,
    /// Whether the logged surfaces went through the model's actuators (commands, not positions).
    pub actuators: bool,
    /// Every input reconstruction tried, with its moment-equation residual and its test
    /// against linear interpolation.
    pub candidates: &'a [InputCandidate],
    /// Why this reconstruction is used.
    pub reason: &'a str,
}

/// Output error: iterations, segments, the cost per iteration, residual RMS per channel, the
/// parameters and their correlation matrix (rows).
#[derive(Debug, Clone, Serialize)]
pub struct OeSummary<'a> {
    /// Levenberg-Marquardt iterations of output error.
    pub iterations: usize,
    /// Number of segments the logs were flown in.
    pub segments: usize,
    /// The maximum-likelihood cost after each iteration, that of the starting values first.
    pub cost: &'a [f64],
    /// RMS of each output's residual (measured minus simulated, SI), by channel name.
    pub residual_rms: BTreeMap<&'a str, f64>,
    /// The estimated parameters as "COEF TERM", in the order of the correlation matrix.
    pub parameters: Vec<String>,
    /// Correlation matrix of the estimates, row by row.
    pub correlation: Vec<Vec<f64>>,
    /// The filter-error method's process-noise intensity per state it drives (u, v, w in
    /// m/s, p_g, q_g, r_g in rad/s, per sqrt(s)), the pitch gust's coupling to the vertical
    /// gust `k_q_g` and the roll gust's break frequency over the Dryden one `p_g_break`;
    /// absent for output error.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub process_noise: BTreeMap<&'a str, f64>,
}

/// The summary of `mavid identify` (keys as its `--json` documents them).
#[derive(Debug, Clone, Serialize)]
pub struct IdentifySummary<'a> {
    /// Path of the aircraft file identified.
    pub aircraft: String,
    /// Names of the flight logs used.
    pub logs: &'a [String],
    /// The method that ran: "ee" (equation error), "oe" (output error), "fem" (filter
    /// error), "fdee" or "fdoe" (frequency-domain equation or output error).
    pub method: &'static str,
    /// Why that method ran: "given" when `--method` named it, else what the logs showed.
    pub method_reason: &'a str,
    /// The input reconstruction used and the candidates tried.
    pub input: InputSummary<'a>,
    /// The smoother's cutoff and noise estimate per channel, of the first log.
    pub smoothing: Option<&'a [ChannelInfo]>,
    /// Data-compatibility results per log (empty without `--correct`).
    pub compatibility: &'a [CompatResult],
    /// Each identified coefficient by name ("CL", ..., "Cn").
    pub coefficients: BTreeMap<String, CoefSummary<'a>>,
    /// Terms the data cannot determine, with the reason: left out of every fit, they keep the
    /// input model's values.
    pub unidentifiable: &'a [crate::ident::identifiability::Unidentifiable],
    /// Output error's figures, when it ran.
    pub output_error: Option<OeSummary<'a>>,
    /// Path the new revision was written to, if any.
    pub out: Option<String>,
    /// Revision number of the identified aircraft.
    pub revision: i64,
    /// What the air-data reconstruction found, for the first log reconstructed (a log
    /// without alpha and beta, or any with `--reconstruct`); absent when none was.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub air_data: Option<&'a AirDataSummary>,
    /// The same for the other reconstructed logs.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    pub air_data_other_logs: &'a [AirDataSummary],
}

/// What the identification was asked: the aircraft file, the logs' names, the method, whether
/// stepwise selection ran, the data-compatibility results, where the revision was written.
#[derive(Debug, Clone, Copy)]
pub struct Asked<'a> {
    /// Path of the aircraft file identified.
    pub aircraft: &'a Path,
    /// Names of the flight logs used.
    pub logs: &'a [String],
    /// Whether stepwise selection ran (its steps are reported only then).
    pub stepwise: bool,
    /// Data-compatibility results per log, when `--correct` ran.
    pub compatibility: &'a [CompatResult],
    /// Where the identified revision was written, if anywhere.
    pub out: Option<&'a Path>,
    /// The air-data reconstructions run, one per reconstructed log.
    pub air_data: &'a [AirDataSummary],
}

fn oe_summary(o: &OeResult) -> OeSummary<'_> {
    OeSummary {
        iterations: o.iterations,
        segments: o.segments,
        cost: &o.costs,
        residual_rms: o
            .residual_rms
            .iter()
            .map(|(n, v)| (n.as_str(), *v))
            .collect(),
        parameters: o
            .estimates
            .iter()
            .map(|e| format!("{} {}", e.coef, e.term))
            .collect(),
        correlation: (0..o.correlation.nrows())
            .map(|i| {
                (0..o.correlation.ncols())
                    .map(|j| o.correlation[(i, j)])
                    .collect()
            })
            .collect(),
        process_noise: o
            .process_noise
            .iter()
            .map(|(n, v)| (n.as_str(), *v))
            .collect(),
    }
}

/// The summary of the identification `r` with what was asked, keyed as `--json` documents it.
pub fn summary<'a>(r: &'a IdentifyResult, asked: Asked<'a>) -> IdentifySummary<'a> {
    let coefficients = r
        .final_fits
        .iter()
        .map(|f| {
            let ee = r.ee.iter().find(|e| e.coef == f.coef.name());
            let entry = CoefSummary {
                terms: f
                    .terms
                    .iter()
                    .map(|(m, v, s)| TermValue {
                        term: m.to_string(),
                        value: *v,
                        sigma: *s,
                        sigma_air_data: r
                            .consider
                            .iter()
                            .find(|c| c.0 == f.coef && &c.1 == m)
                            .map(|c| c.2),
                    })
                    .collect(),
                r2: f.r2,
                stepwise: ee.filter(|_| asked.stepwise).map(|e| e.stepwise.as_slice()),
                bounds: ee
                    .filter(|e| !e.bounds.is_empty())
                    .map(|e| e.bounds.as_slice()),
            };
            (f.coef.to_string(), entry)
        })
        .collect();
    IdentifySummary {
        aircraft: asked.aircraft.display().to_string(),
        logs: asked.logs,
        method: r.method.name(),
        method_reason: &r.method_reason,
        input: InputSummary {
            between: r.input.between.name(),
            actuators: r.input.actuators,
            candidates: &r.candidates,
            reason: &r.input_reason,
        },
        smoothing: r.data.first().map(|d| d.channels.as_slice()),
        compatibility: asked.compatibility,
        coefficients,
        unidentifiable: &r.unidentifiable,
        output_error: r.oe.as_ref().map(oe_summary),
        out: asked.out.map(|p| p.display().to_string()),
        revision: r.aircraft.revision,
        air_data: asked.air_data.first(),
        air_data_other_logs: asked.air_data.get(1..).unwrap_or_default(),
    }
}
