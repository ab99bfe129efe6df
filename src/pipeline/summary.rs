//! The pipeline's summary and the shapes of its own JSON products (`validate.json`,
//! `frequency.json`, `fly.json`); the other products are the library's summaries as the commands print them.

use super::StepRecord;
use crate::closed_loop::campaign::MissionFlight;
use crate::validate::summary::ValidateBrief;
use serde::Serialize;
use std::collections::BTreeMap;

/// What `mavid pipeline --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct PipelineSummary<'a> {
    /// The project's name.
    pub project: &'a str,
    /// The output folder.
    pub out: String,
    /// The report's PDF, when written.
    pub report: Option<String>,
    /// Its page count.
    pub pages: Option<usize>,
    /// Wall time of the whole run (s).
    pub seconds: f64,
    /// No step failed.
    pub success: bool,
    /// Each step's record.
    pub steps: &'a [StepRecord],
}

/// `validate.json`: each model validated ("built", "identified") and its agreement.
pub type ValidateProduct<'a> = BTreeMap<&'a str, ValidateBrief<'a>>;

/// `frequency.json`: the log, the model compared ("identified" or "built") and each response.
#[derive(Debug, Clone, Serialize)]
pub struct FrequencyProduct<'a> {
    /// The log the responses were measured from.
    pub log: &'a str,
    /// The model beside them.
    pub model: &'a str,
    /// Each response with the model's and their agreement.
    pub responses: &'a [crate::freq::Comparison],
}

/// `fly.json`: one entry per mission.
#[derive(Debug, Clone, Serialize)]
pub struct FlyProduct {
    /// The missions flown, in the project's order.
    pub flights: Vec<MissionFlight>,
}
