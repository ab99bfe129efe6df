//! What is in a flight log, as a typed summary with stable keys: what `mavid log-info --json`
//! prints. Times in s, rates in Hz, channel ranges in the channel's SI units.

use super::load::{LoadedLog, LogKind};
use super::px4::TopicReport;
use serde::{Serialize, Serializer};

/// A time gap longer than 5 median sample intervals.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Gap {
    /// Time of the sample before the gap (s).
    pub t: f64,
    /// Length of the gap (s).
    pub length: f64,
}

/// Range of one channel over the log (NaN samples left out; null when every sample is NaN).
#[derive(Debug, Clone, Serialize)]
pub struct ChannelRange {
    /// Column name (the key of the channel map).
    #[serde(skip)]
    pub name: String,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Number of NaN samples.
    pub nan: usize,
}

/// What `mavid log-info --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct LogSummary<'a> {
    /// The log file.
    pub file: String,
    /// How it was read.
    pub format: LogKind,
    /// The column or servo map used, if any.
    pub map: Option<String>,
    /// Number of rows.
    pub rows: usize,
    /// First time (s).
    pub t_start: f64,
    /// Last time (s).
    pub t_end: f64,
    /// t_end - t_start (s).
    pub duration: f64,
    /// 1 / median sample interval (Hz).
    pub rate_hz: f64,
    /// Rows with NaN in a required channel.
    pub nan_rows: usize,
    /// Gaps longer than 5 median sample intervals.
    pub gaps: Vec<Gap>,
    /// Every channel but t, in column order (a map by name in JSON).
    #[serde(serialize_with = "channel_map")]
    pub channels: Vec<ChannelRange>,
    /// ULog: what each topic held.
    pub topics: &'a [TopicReport],
    /// Warnings from reading the log.
    pub warnings: &'a [String],
}

fn channel_map<S: Serializer>(v: &[ChannelRange], s: S) -> Result<S::Ok, S::Error> {
    s.collect_map(v.iter().map(|c| (&c.name, c)))
}

fn channel_range(name: &str, v: &[f64]) -> ChannelRange {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut nan = 0;
    for &x in v {
        if x.is_nan() {
            nan += 1;
        } else {
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    ChannelRange {
        name: name.to_string(),
        min: lo,
        max: hi,
        nan,
    }
}

/// The summary of a loaded log; an error when it has no rows.
pub fn log_summary(loaded: &LoadedLog) -> Result<LogSummary<'_>, String> {
    let log = &loaded.log;
    let t = log.t();
    let n = t.len();
    if n == 0 {
        return Err(format!("{}: the log has no rows", log.table.path.display()));
    }
    let (t0, t1) = (t[0], t[n - 1]);
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_by(f64::total_cmp);
    let median = d.get(d.len() / 2).copied().unwrap_or(f64::NAN);
    let gaps = t
        .windows(2)
        .filter(|w| w[1] - w[0] > 5.0 * median)
        .map(|w| Gap {
            t: w[0],
            length: w[1] - w[0],
        })
        .collect();
    let channels = log
        .table
        .names()
        .iter()
        .filter(|c| c.as_str() != "t")
        .map(|c| channel_range(c, log.table.get(c).unwrap_or_default()))
        .collect();
    Ok(LogSummary {
        file: log.table.path.display().to_string(),
        format: loaded.kind,
        map: loaded.map.as_ref().map(|m| m.display().to_string()),
        rows: n,
        t_start: t0,
        t_end: t1,
        duration: t1 - t0,
        rate_hz: 1.0 / median,
        nan_rows: log.nan_lines().len(),
        gaps,
        channels,
        topics: &loaded.topics,
        warnings: &log.warnings,
    })
}
