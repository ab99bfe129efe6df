//! Looking at a log before it is mapped: the topics (ULog) or messages (DataFlash) it holds,
//! their fields, rates and spans, read without a servo map. A kind of log that lists joins
//! [`list_log`] with a branch of its own and the same [`LogListing`].

use super::dataflash::{is_dataflash, DataFlash};
use super::load::{is_ulog, LoadError, LogKind};
use super::px4::Px4Error;
use super::ulog::{Topic, ULog};
use std::path::Path;

/// One field of a listed topic.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ListedField {
    /// The field name (`q[0]`, `GyrX`).
    pub name: String,
    /// Its unit as the log states it (DataFlash FMTU/UNIT), null when it states none.
    pub unit: Option<String>,
}

/// One topic instance (ULog) or message instance (DataFlash) of a log.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ListedTopic {
    /// The topic or message name.
    pub name: String,
    /// Its instance (ULog multi_id; DataFlash `I` field, or `C` for EKF cores).
    pub instance: u8,
    /// Number of messages (records).
    pub messages: usize,
    /// Mean rate over its span (Hz); null with fewer than two timed messages.
    pub rate_hz: Option<f64>,
    /// First and last message time (s, log time); null for messages without a time field.
    pub t_start: Option<f64>,
    /// See `t_start`.
    pub t_end: Option<f64>,
    /// Its fields, in log order (DataFlash: numeric fields for timed messages, all for others).
    pub fields: Vec<ListedField>,
}

/// What a log holds, read without a map.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LogListing {
    /// The file as given.
    pub file: String,
    /// What kind of file it is (`ulog`, `dataflash`), as `format` in the summary of a mapped
    /// log.
    pub format: LogKind,
    /// Every topic or message, in the order the log defines them.
    pub topics: Vec<ListedTopic>,
    /// Number of parameters the log records.
    pub params: usize,
    /// What the reader found odd (skipped bytes, a cut-off record).
    pub warnings: Vec<String>,
}

/// A timed topic listed, with the units `unit` gives its fields.
fn listed(t: &Topic, unit: impl Fn(&str) -> Option<String>) -> ListedTopic {
    let s = t.t();
    let (a, b) = (s.first().copied(), s.last().copied());
    let rate = match (a, b) {
        (Some(a), Some(b)) if s.len() > 1 && b > a => Some((s.len() - 1) as f64 / (b - a)),
        _ => None,
    };
    ListedTopic {
        name: t.name.clone(),
        instance: t.multi_id,
        messages: t.len(),
        rate_hz: rate,
        t_start: a,
        t_end: b,
        fields: t
            .fields
            .iter()
            .map(|(n, _)| ListedField {
                name: n.clone(),
                unit: unit(n),
            })
            .collect(),
    }
}

/// The listing of a DataFlash log: timed messages, then those without a time field.
fn dataflash_listing(df: &DataFlash) -> Vec<ListedTopic> {
    let mut out: Vec<ListedTopic> = df
        .topics
        .iter()
        .map(|t| {
            let f = df.formats.get(&t.name);
            listed(t, |n| {
                f.and_then(|f| f.fields.iter().find(|x| x.name == n))
                    .and_then(|x| x.unit.clone())
            })
        })
        .collect();
    for (name, n) in &df.untimed {
        let fields = df.formats.get(name).map_or(Vec::new(), |f| {
            f.fields
                .iter()
                .map(|x| ListedField {
                    name: x.name.clone(),
                    unit: x.unit.clone(),
                })
                .collect()
        });
        out.push(ListedTopic {
            name: name.clone(),
            instance: 0,
            messages: *n,
            rate_hz: None,
            t_start: None,
            t_end: None,
            fields,
        });
    }
    out
}

/// Lists a ULog or DataFlash log without a map; None for a kind of file that does not list
/// (a CSV, which is read as a flight log directly). Errors when the file is of a listing kind
/// but cannot be read.
pub fn list_log(path: &Path) -> Result<Option<LogListing>, LoadError> {
    let file = path.display().to_string();
    if is_ulog(path) {
        let u = ULog::read(path).map_err(Px4Error::from)?;
        return Ok(Some(LogListing {
            file,
            format: LogKind::Ulog,
            topics: u.topics.iter().map(|t| listed(t, |_| None)).collect(),
            params: u.params.len(),
            warnings: u.warnings.clone(),
        }));
    }
    if is_dataflash(path) {
        let df = DataFlash::read(path).map_err(Px4Error::from)?;
        return Ok(Some(LogListing {
            file,
            format: LogKind::Dataflash,
            topics: dataflash_listing(&df),
            params: df.params.len(),
            warnings: df.warnings.clone(),
        }));
    }
    Ok(None)
}
