//! The result of [`super::discover`] as a typed summary with stable keys: what `mavid discover
//! --json` prints and the pipeline stores (`discover.json`).

use super::{DiscoverResult, Effect, Rejected};
use crate::validate::ValidateReport;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// One coefficient's equation-error residual before and after (and its signal's RMS).
#[derive(Debug, Clone, Serialize)]
pub struct CoefRms {
    pub rms_before: f64,
    pub rms_after: f64,
    pub signal_rms: f64,
}

/// One channel's validation figures.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelFit {
    pub rms: f64,
    pub theil: f64,
    pub r2: f64,
}

/// The input reconstruction the search used.
#[derive(Debug, Clone, Serialize)]
pub struct InputUsed {
    pub between: &'static str,
    pub actuators: bool,
}

/// The summary of a discover run (keys as `mavid discover --json` documents them).
#[derive(Debug, Clone, Serialize)]
pub struct DiscoverSummary<'a> {
    pub effects: &'a [Effect],
    pub rejected: &'a [Rejected],
    pub gap_before: f64,
    pub gap_after: f64,
    pub nothing_missing: bool,
    pub coefficients: BTreeMap<&'a str, CoefRms>,
    pub channels_before: BTreeMap<&'a str, ChannelFit>,
    pub channels_after: BTreeMap<&'a str, ChannelFit>,
    pub input: InputUsed,
    pub passes: usize,
    /// The new revision's number, when something was found.
    pub revision: Option<i64>,
    /// Where the new revision was written, when something was found and `out` was given.
    pub out: Option<String>,
}

fn channels(rep: &ValidateReport) -> BTreeMap<&str, ChannelFit> {
    rep.channels
        .iter()
        .map(|c| {
            (
                c.name.as_str(),
                ChannelFit {
                    rms: c.rms,
                    theil: c.theil,
                    r2: c.r2,
                },
            )
        })
        .collect()
}

/// The summary of `r`; `out` is where its revision was written.
pub fn summary<'a>(r: &'a DiscoverResult, out: Option<&Path>) -> DiscoverSummary<'a> {
    DiscoverSummary {
        effects: &r.effects,
        rejected: &r.rejected,
        gap_before: r.gap_before,
        gap_after: r.gap_after,
        nothing_missing: r.aircraft.is_none(),
        coefficients: r
            .coefficients
            .iter()
            .map(|c| {
                (
                    c.coef.as_str(),
                    CoefRms {
                        rms_before: c.rms_before,
                        rms_after: c.rms_after,
                        signal_rms: c.signal_rms,
                    },
                )
            })
            .collect(),
        channels_before: channels(&r.before),
        channels_after: channels(&r.after),
        input: InputUsed {
            between: r.input.between.name(),
            actuators: r.input.actuators,
        },
        passes: r.passes,
        revision: r.aircraft.as_ref().map(|a| a.revision),
        out: r
            .aircraft
            .as_ref()
            .and(out)
            .map(|p| p.display().to_string()),
    }
}

/// The summary as a JSON value (for callers that store it).
pub fn summary_json(r: &DiscoverResult, out: Option<&Path>) -> serde_json::Value {
    serde_json::to_value(summary(r, out)).unwrap_or(serde_json::Value::Null)
}
