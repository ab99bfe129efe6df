//! The result of [`super::discover`] as a typed summary with stable keys: what `mavid discover
//! --json` prints and the pipeline stores (`discover.json`).

use super::{DiscoverResult, Effect, GapMeasure, Rejected};
use crate::validate::ValidateReport;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// One coefficient's equation-error residual before and after (and its signal's RMS).
#[derive(Debug, Clone, Serialize)]
pub struct CoefRms {
    /// RMS of the residual with the starting model.
    pub rms_before: f64,
    /// RMS of the residual with the augmented model.
    pub rms_after: f64,
    /// RMS variation of the measured coefficient about its mean, for scale.
    pub signal_rms: f64,
}

/// One channel's validation figures.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelFit {
    /// RMS of model minus log, in the channel's units (as the validation reports them).
    pub rms: f64,
    /// Theil inequality coefficient U against the smoothed log, about its mean (0 = perfect).
    pub theil: f64,
    /// Coefficient of determination R^2 of the model against the log.
    pub r2: f64,
}

/// The input reconstruction the search used.
#[derive(Debug, Clone, Serialize)]
pub struct InputUsed {
    /// Reconstruction between samples: "linear", "hold" or "next".
    pub between: &'static str,
    /// Whether the surfaces went through the model's actuator block.
    pub actuators: bool,
}

/// The summary of a discover run (keys as `mavid discover --json` documents them).
#[derive(Debug, Clone, Serialize)]
pub struct DiscoverSummary<'a> {
    /// The effects found and accepted.
    pub effects: &'a [Effect],
    /// The candidates set aside, with their reasons.
    pub rejected: &'a [Rejected],
    /// Validation gap (overall Theil U) of the starting model.
    pub gap_before: f64,
    /// Validation gap of the augmented model.
    pub gap_after: f64,
    /// What the gaps measure: "simulation", or in turbulence "filter" (the one-sample-ahead
    /// predictions of each model's filter, with its own process noise).
    pub gap_measure: GapMeasure,
    /// Why that measure: the logs' gust level.
    pub gap_reason: &'a str,
    /// True when no new revision was made (nothing found, or only sensor errors).
    pub nothing_missing: bool,
    /// Each coefficient's equation-error residual, by coefficient name.
    pub coefficients: BTreeMap<&'a str, CoefRms>,
    /// Each channel's validation figures with the starting model, by channel name.
    pub channels_before: BTreeMap<&'a str, ChannelFit>,
    /// Each channel's validation figures with the augmented model.
    pub channels_after: BTreeMap<&'a str, ChannelFit>,
    /// The input reconstruction the search used.
    pub input: InputUsed,
    /// Search passes run.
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
        gap_measure: r.gap_measure,
        gap_reason: &r.gap_reason,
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
