//! Wind-tunnel fits as typed summaries with stable keys: what `mavid fit --json` prints.
//! Term values per radian.

use super::{CoefFit, SweepData};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// One fitted term.
#[derive(Debug, Clone, Serialize)]
pub struct FitTermSummary<'a> {
    /// Regressor product ("1", "alpha^2", "de_sym").
    pub term: &'a str,
    /// Value (per radian).
    pub value: f64,
    /// Standard deviation.
    pub sigma: f64,
    /// t statistic value / sigma.
    pub t: f64,
    /// Held at a constraint's bound.
    pub at_bound: bool,
}

/// The predicted squared error of one alpha order.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PseEntry {
    /// Alpha order.
    pub order: usize,
    /// Predicted squared error.
    pub pse: f64,
}

/// One coefficient's fit.
#[derive(Debug, Clone, Serialize)]
pub struct CoefFitSummary<'a> {
    /// Alpha order chosen.
    pub order: usize,
    /// Why that order, in words.
    pub order_reason: &'a str,
    /// The terms.
    pub terms: Vec<FitTermSummary<'a>>,
    /// Coefficient of determination.
    pub r2: f64,
    /// RMS residual.
    pub rms: f64,
    /// Condition number of the regression matrix.
    pub cond: f64,
    /// Points fitted.
    pub n: usize,
    /// Fitted by Huber IRLS.
    pub robust: bool,
    /// The predicted squared error of each order tried.
    pub pse: Vec<PseEntry>,
    /// Anomalies flagged.
    pub anomalies: &'a [String],
    /// Notes.
    pub notes: &'a [String],
}

/// What `mavid fit --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct FitSummary<'a> {
    /// The sweep files.
    pub inputs: &'a [String],
    /// Points read.
    pub points: usize,
    /// Units of the terms: "per radian".
    pub units: &'static str,
    /// Notes from reading the sweeps.
    pub notes: &'a [String],
    /// Where the fits were written, if they were.
    pub out: Option<String>,
    /// The fits by coefficient.
    pub fits: BTreeMap<String, CoefFitSummary<'a>>,
}

/// The summary of one fit.
pub fn coef_fit_summary(f: &CoefFit) -> CoefFitSummary<'_> {
    CoefFitSummary {
        order: f.order,
        order_reason: &f.order_reason,
        terms: f
            .terms
            .iter()
            .map(|t| FitTermSummary {
                term: &t.name,
                value: t.value,
                sigma: t.sigma,
                t: t.t,
                at_bound: t.at_bound,
            })
            .collect(),
        r2: f.r2,
        rms: f.rms,
        cond: f.cond,
        n: f.n,
        robust: f.robust,
        pse: f
            .pse
            .iter()
            .map(|&(order, pse)| PseEntry { order, pse })
            .collect(),
        anomalies: &f.anomalies,
        notes: &f.notes,
    }
}

/// The summary of fitting `data` (read from `inputs`) into `fits`, written to `out` if given.
pub fn fit_summary<'a>(
    inputs: &'a [String],
    data: &'a SweepData,
    fits: &'a [CoefFit],
    out: Option<&Path>,
) -> FitSummary<'a> {
    FitSummary {
        inputs,
        points: data.points.len(),
        units: "per radian",
        notes: &data.notes,
        out: out.map(|p| p.display().to_string()),
        fits: fits
            .iter()
            .map(|f| (f.coef.to_string(), coef_fit_summary(f)))
            .collect(),
    }
}
