//! The result of an identification as a typed summary with stable keys: what `mavid identify
//! --json` prints.

use super::compat::CompatResult;
use super::data::ChannelInfo;
use super::equation_error::{BoundReport, StepRecord};
use super::identify::{IdentifyResult, InputCandidate, Method};
use super::output_error::OeResult;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// One identified term (sigma null when it is not finite).
#[derive(Debug, Clone, Serialize)]
pub struct TermValue {
    pub term: String,
    pub value: f64,
    pub sigma: f64,
}

/// One coefficient: its terms and R^2; the stepwise steps when stepwise selection ran, the
/// bounds when any applied.
#[derive(Debug, Clone, Serialize)]
pub struct CoefSummary<'a> {
    pub terms: Vec<TermValue>,
    pub r2: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stepwise: Option<&'a [StepRecord]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bounds: Option<&'a [BoundReport]>,
}

/// The input reconstruction used and the candidates' moment residuals.
#[derive(Debug, Clone, Serialize)]
pub struct InputSummary<'a> {
    pub between: &'static str,
    pub actuators: bool,
    pub candidates: &'a [InputCandidate],
}

/// Output error: iterations, segments, the cost per iteration, residual RMS per channel, the
/// parameters and their correlation matrix (rows).
#[derive(Debug, Clone, Serialize)]
pub struct OeSummary<'a> {
    pub iterations: usize,
    pub segments: usize,
    pub cost: &'a [f64],
    pub residual_rms: BTreeMap<&'a str, f64>,
    pub parameters: Vec<String>,
    pub correlation: Vec<Vec<f64>>,
}

/// The summary of `mavid identify` (keys as its `--json` documents them).
#[derive(Debug, Clone, Serialize)]
pub struct IdentifySummary<'a> {
    pub aircraft: String,
    pub logs: &'a [String],
    pub method: &'static str,
    pub input: InputSummary<'a>,
    pub smoothing: Option<&'a [ChannelInfo]>,
    pub compatibility: &'a [CompatResult],
    pub coefficients: BTreeMap<String, CoefSummary<'a>>,
    pub output_error: Option<OeSummary<'a>>,
    pub out: Option<String>,
    pub revision: i64,
}

/// What the identification was asked: the aircraft file, the logs' names, the method, whether
/// stepwise selection ran, the data-compatibility results, where the revision was written.
#[derive(Debug, Clone, Copy)]
pub struct Asked<'a> {
    pub aircraft: &'a Path,
    pub logs: &'a [String],
    pub method: Method,
    pub stepwise: bool,
    pub compatibility: &'a [CompatResult],
    pub out: Option<&'a Path>,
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
    }
}

/// The summary of `r`.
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
        method: if asked.method == Method::OutputError {
            "oe"
        } else {
            "ee"
        },
        input: InputSummary {
            between: r.input.between.name(),
            actuators: r.input.actuators,
            candidates: &r.candidates,
        },
        smoothing: r.data.first().map(|d| d.channels.as_slice()),
        compatibility: asked.compatibility,
        coefficients,
        output_error: r.oe.as_ref().map(oe_summary),
        out: asked.out.map(|p| p.display().to_string()),
        revision: r.aircraft.revision,
    }
}
