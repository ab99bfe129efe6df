//! A validation as typed summaries with stable keys: what `mavid validate --json` prints and,
//! per model, what the pipeline writes to `validate.json`. Channel figures in the channel's
//! units (SI, rad); times in s.

use super::{ChannelStats, ValidateReport};
use serde::{Serialize, Serializer};
use std::collections::BTreeMap;
use std::path::Path;

/// The input reconstruction the simulation used.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct InputUsed {
    /// How surfaces were rebuilt between samples ("linear", "hold", "next").
    pub between: &'static str,
    /// Through the model's actuators.
    pub actuators: bool,
}

/// The overall agreement.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Overall {
    /// Mean channel Theil U.
    pub theil: f64,
    /// Mean channel noise-floor U.
    pub noise_floor: f64,
    /// The simulation diverged at least once.
    pub diverged: bool,
    /// Samples compared.
    pub samples: usize,
    /// Simulation starts.
    pub restarts: usize,
}

/// One channel's agreement.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelSummary {
    /// The channel's units.
    pub units: &'static str,
    /// RMS error (channel units).
    pub rms: f64,
    /// Theil U (smoothed log, about its mean).
    pub theil: f64,
    /// R^2.
    pub r2: f64,
    /// Fit % = 100 (1 - ||e|| / ||y - mean y||).
    pub fit_percent: f64,
    /// Textbook Theil U on the raw signals.
    pub theil_raw: f64,
    /// Estimated measurement noise sigma (channel units).
    pub noise: f64,
    /// The channel's noise-floor U.
    pub theil_noise: f64,
}

impl From<&ChannelStats> for ChannelSummary {
    fn from(c: &ChannelStats) -> ChannelSummary {
        ChannelSummary {
            units: c.units,
            rms: c.rms,
            theil: c.theil,
            r2: c.r2,
            fit_percent: c.fit_percent,
            theil_raw: c.theil_raw,
            noise: c.noise,
            theil_noise: c.theil_noise,
        }
    }
}

/// One coefficient's equation-error residual.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct CoefSummary {
    /// RMS of measured minus model coefficient.
    pub rms: f64,
    /// R^2 of the model coefficient against the measured one.
    pub r2: f64,
    /// RMS of the measured coefficient about its mean.
    pub spread: f64,
}

/// One log's wind estimate.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct WindUsed {
    /// RMS of the estimated wind's fluctuation (m/s).
    pub fluctuation_rms: f64,
    /// Whether the model flew through it.
    pub used: bool,
}

/// What `mavid validate --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct ValidateSummary<'a> {
    /// The aircraft file.
    pub aircraft: String,
    /// The logs' files.
    pub logs: &'a [String],
    /// Re-initialisation interval (s), null for one open-loop run.
    pub reinit: Option<f64>,
    /// What the model's outputs are: "simulation", or "filter" (its filter's one-sample-ahead
    /// predictions; the overall U is then the channels' geometric mean).
    pub predictor: &'static str,
    /// The input reconstruction.
    pub input: InputUsed,
    /// The overall agreement.
    pub overall: Overall,
    /// Per channel, in channel order (a map by name in JSON).
    #[serde(serialize_with = "by_channel")]
    pub channels: Vec<(&'a str, ChannelSummary)>,
    /// Per coefficient.
    pub coefficients: BTreeMap<&'a str, CoefSummary>,
    /// Worst windows first.
    pub windows: &'a [super::Window],
    /// Largest error ratio first.
    pub conditions: &'a [super::ConditionFinding],
    /// Per log.
    pub wind: Vec<WindUsed>,
    /// The time histories' CSV, if written.
    pub out: Option<String>,
}

fn by_channel<S: Serializer, T: Serialize>(v: &[(&str, T)], s: S) -> Result<S::Ok, S::Error> {
    s.collect_map(v.iter().map(|(k, x)| (k, x)))
}

/// What validation was asked: the aircraft file, the logs' names, the re-initialisation
/// interval (s), where the time histories were written.
#[derive(Debug, Clone, Copy)]
pub struct Asked<'a> {
    /// The aircraft file.
    pub aircraft: &'a Path,
    /// The logs' names.
    pub logs: &'a [String],
    /// Re-initialisation interval (s), None for one open-loop run.
    pub reinit: Option<f64>,
    /// The time histories' CSV, if written.
    pub out: Option<&'a Path>,
}

/// The summary of `r`.
pub fn summary<'a>(r: &'a ValidateReport, asked: Asked<'a>) -> ValidateSummary<'a> {
    ValidateSummary {
        aircraft: asked.aircraft.display().to_string(),
        logs: asked.logs,
        reinit: asked.reinit,
        predictor: if r.filtered { "filter" } else { "simulation" },
        input: InputUsed {
            between: r.input.between.name(),
            actuators: r.input.actuators,
        },
        overall: Overall {
            theil: r.overall_theil,
            noise_floor: r.overall_noise_floor,
            diverged: r.diverged,
            samples: r.t.len(),
            restarts: r.reinit_times.len(),
        },
        channels: r
            .channels
            .iter()
            .map(|c| (c.name.as_str(), c.into()))
            .collect(),
        coefficients: r
            .coefficients
            .iter()
            .map(|c| {
                let s = CoefSummary {
                    rms: c.rms,
                    r2: c.r2,
                    spread: c.spread,
                };
                (c.coef.as_str(), s)
            })
            .collect(),
        windows: &r.windows,
        conditions: &r.conditions,
        wind: r
            .wind
            .iter()
            .map(|&(fluctuation_rms, used)| WindUsed {
                fluctuation_rms,
                used,
            })
            .collect(),
        out: asked.out.map(|p| p.display().to_string()),
    }
}

/// One channel's agreement in `validate.json`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ChannelBrief {
    /// RMS error (channel units).
    pub rms: f64,
    /// Theil U.
    pub theil: f64,
    /// R^2.
    pub r2: f64,
    /// Fit %.
    pub fit_percent: f64,
}

/// The overall agreement in `validate.json`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct OverallBrief {
    /// Mean channel Theil U.
    pub theil: f64,
    /// Mean channel noise-floor U.
    pub noise_floor: f64,
}

/// One model's entry in the pipeline's `validate.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ValidateBrief<'a> {
    /// The overall agreement.
    pub overall: OverallBrief,
    /// Per channel (a map by name in JSON).
    #[serde(serialize_with = "by_channel")]
    pub channels: Vec<(&'a str, ChannelBrief)>,
    /// Where the error concentrates, in words.
    pub conditions: Vec<&'a str>,
}

/// The brief of `r`.
pub fn brief(r: &ValidateReport) -> ValidateBrief<'_> {
    ValidateBrief {
        overall: OverallBrief {
            theil: r.overall_theil,
            noise_floor: r.overall_noise_floor,
        },
        channels: r
            .channels
            .iter()
            .map(|c| {
                let b = ChannelBrief {
                    rms: c.rms,
                    theil: c.theil,
                    r2: c.r2,
                    fit_percent: c.fit_percent,
                };
                (c.name.as_str(), b)
            })
            .collect(),
        conditions: r.conditions.iter().map(|c| c.text.as_str()).collect(),
    }
}
