//! Loading flight logs as the command line names them, and cutting segments out of them.
//!
//! A log is `LOG.csv` (conventions.md layout), `LOG.csv:MAP.toml` (another layout through a
//! column map), `LOG.mat:MAP.toml` (a MATLAB MAT file through a column map: the SIDPAC
//! `fdata`/`varlab` matrix or one vector per channel, [`super::mat::MatFile::log_columns`]),
//! `LOG.ulg` or `LOG.ulg:SERVO.toml` (PX4 ULog with a servo map), `LOG.bin` or `LOG.log` with
//! `:SERVO.toml` (ArduPilot DataFlash, binary or text, with a servo map naming RCOU fields).
//! ULog, DataFlash and MAT files are told by their content, whatever their names. A map given
//! with the log wins over one given for all logs (`--map`).

use super::ardupilot::dataflash_flight_log;
use super::colmap::{ColumnMap, MapError};
use super::dataflash::{is_dataflash, DataFlash};
use super::log::FlightLog;
use super::mat::{is_mat, MatError, MatFile};
use super::px4::{ulog_flight_log, Px4Error, ServoMap, TopicReport, UlogOptions};
use super::table::{Table, TableError};
use super::ulog::ULog;
use std::path::{Path, PathBuf};

/// Why a log cannot be loaded: the error of the reader its kind goes through.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// A conventions.md CSV log: unreadable, a bad field, missing columns, time not increasing,
    /// or a segment that cuts nothing.
    #[error(transparent)]
    Table(#[from] TableError),
    /// A CSV log in another layout: the column map or its application to the CSV.
    #[error(transparent)]
    Map(#[from] MapError),
    /// A PX4 ULog: the file, its servo map, or its conversion to a flight log.
    #[error(transparent)]
    Px4(#[from] Px4Error),
    /// A MAT log: the file, or its layout.
    #[error(transparent)]
    Mat(#[from] MatError),
    /// A MAT log given without a column map.
    #[error("{file}: a MAT log is read through a column map (LOG.mat:MAP.toml or --map); the file has: {vars}")]
    MatNeedsMap {
        /// The file as given.
        file: String,
        /// Its variables with class and dimensions.
        vars: String,
    },
    /// Values no MAV log holds in the conventions.md units ([`super::plausibility`]), one
    /// finding per line.
    #[error("{}", .0.join("\n"))]
    Implausible(Vec<String>),
}

/// A log as named on the command line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogSpec {
    /// The log file (CSV, gzip-compressed CSV, PX4 `.ulg`, ArduPilot DataFlash `.bin`/`.log`).
    pub path: PathBuf,
    /// The column map (CSV) or servo map (ULog, DataFlash) given with it after a colon, if any.
    pub map: Option<PathBuf>,
}

impl LogSpec {
    /// "log.csv", "log.csv:map.toml", "f.ulg:servo.toml" (the map part must end in .toml,
    /// so other colons in a path are left alone).
    pub fn parse(s: &str) -> LogSpec {
        if let Some((p, m)) = s.rsplit_once(':') {
            if m.ends_with(".toml") && !p.is_empty() {
                return LogSpec {
                    path: PathBuf::from(p),
                    map: Some(PathBuf::from(m)),
                };
            }
        }
        LogSpec {
            path: PathBuf::from(s),
            map: None,
        }
    }
}

impl std::str::FromStr for LogSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<LogSpec, String> {
        if s.is_empty() {
            return Err("empty log name".into());
        }
        Ok(LogSpec::parse(s))
    }
}

/// How logs are loaded.
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// Map for logs given without their own.
    pub map: Option<PathBuf>,
    /// ULog and DataFlash resampling options.
    pub ulog: UlogOptions,
    /// Start of the segment to keep (s, log time); None = from the start.
    pub from: Option<f64>,
    /// End of the segment to keep (s, log time, inclusive); None = to the end.
    pub to: Option<f64>,
    /// Report implausible values ([`super::plausibility`]) as warnings of the log instead of
    /// refusing it (for looking at a log, not for using it).
    pub implausible_as_warnings: bool,
    /// The columns kept of a CSV log in the conventions.md layout (other logs are kept
    /// whole).
    pub columns: super::log::ColumnsRead,
}

/// What kind of file a log was read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LogKind {
    /// A CSV in the conventions.md layout (`csv` in JSON).
    Csv,
    /// A CSV in another layout, read through a column map (`mapped-csv`).
    MappedCsv,
    /// A PX4 ULog, converted through a servo map (`ulog`).
    Ulog,
    /// An ArduPilot DataFlash log (binary `.bin` or text `.log`), converted through a servo
    /// map (`dataflash`).
    Dataflash,
    /// A MATLAB MAT file, read through a column map (`mat`).
    Mat,
}

/// A loaded log with what the reader found on the way.
#[derive(Debug, Clone)]
pub struct LoadedLog {
    /// The log in the conventions.md layout (cut to the segment when one was asked for).
    pub log: FlightLog,
    /// What kind of file it was read from.
    pub kind: LogKind,
    /// The map it was read through (its own, or the one for all logs); None when none was.
    pub map: Option<PathBuf>,
    /// ULog and DataFlash: per-topic (message) rates and gaps.
    pub topics: Vec<TopicReport>,
}

/// Is this file a PX4 ULog (by its extension or its magic bytes)?
pub fn is_ulog(path: &Path) -> bool {
    crate::io::is_kind(path, "ulg", &super::ulog::MAGIC)
}

/// Loads one log (and cuts the segment of `opts`, if any).
pub fn load_log_detailed(spec: &LogSpec, opts: &LoadOptions) -> Result<LoadedLog, LoadError> {
    let map = spec.map.clone().or(opts.map.clone());
    let mut loaded = if is_ulog(&spec.path) {
        let u = ULog::read(&spec.path).map_err(Px4Error::from)?;
        let m = map.as_deref().map(ServoMap::read).transpose()?;
        let r = ulog_flight_log(&u, m.as_ref(), &opts.ulog)?;
        LoadedLog {
            log: r.log,
            kind: LogKind::Ulog,
            map,
            topics: r.topics,
        }
    } else if is_dataflash(&spec.path) {
        let df = DataFlash::read(&spec.path).map_err(Px4Error::from)?;
        let m = map.as_deref().map(ServoMap::read).transpose()?;
        let r = dataflash_flight_log(&df, m.as_ref(), &opts.ulog)?;
        LoadedLog {
            log: r.log,
            kind: LogKind::Dataflash,
            map,
            topics: r.topics,
        }
    } else if is_mat(&spec.path) {
        LoadedLog {
            log: mat_log(&spec.path, map.as_deref())?,
            kind: LogKind::Mat,
            map,
            topics: Vec::new(),
        }
    } else if let Some(m) = &map {
        let cm = ColumnMap::read(m)?;
        let raw = Table::read_csv_raw(&spec.path)?;
        LoadedLog {
            log: cm.apply(&raw)?,
            kind: LogKind::MappedCsv,
            map,
            topics: Vec::new(),
        }
    } else {
        LoadedLog {
            log: FlightLog::read_columns(&spec.path, opts.columns)?,
            kind: LogKind::Csv,
            map: None,
            topics: Vec::new(),
        }
    };
    if opts.from.is_some() || opts.to.is_some() {
        loaded.log = loaded.log.segment(
            opts.from.unwrap_or(f64::NEG_INFINITY),
            opts.to.unwrap_or(f64::INFINITY),
        )?;
    }
    let findings = super::plausibility::check(&loaded.log);
    if !findings.errors.is_empty() && !opts.implausible_as_warnings {
        return Err(LoadError::Implausible(findings.errors));
    }
    loaded.log.warnings.extend(findings.errors);
    loaded.log.warnings.extend(findings.warnings);
    Ok(loaded)
}

/// A MAT log through its column map (the columns as [`MatFile::log_columns`] finds them).
fn mat_log(path: &Path, map: Option<&Path>) -> Result<FlightLog, LoadError> {
    let m = MatFile::read(path)?;
    let Some(map) = map else {
        return Err(LoadError::MatNeedsMap {
            file: m.file.clone(),
            vars: m.listing_text(),
        });
    };
    let cm = ColumnMap::read(map)?;
    let c = m.log_columns()?;
    let raw = Table::from_raw_columns(path, c.names, c.cols)?;
    let mut log = cm.apply(&raw)?;
    if !c.left_out.is_empty() {
        log.warnings.push(format!(
            "{}: columns from {}; left out (not vectors of that length): {}",
            m.file,
            c.layout,
            c.left_out.join(", ")
        ));
    }
    log.warnings.extend(m.warnings);
    Ok(log)
}

/// Loads one log.
pub fn load_log(spec: &LogSpec, opts: &LoadOptions) -> Result<FlightLog, LoadError> {
    Ok(load_log_detailed(spec, opts)?.log)
}

/// Loads several logs (each its own file; the segment applies to each).
pub fn load_logs(specs: &[LogSpec], opts: &LoadOptions) -> Result<Vec<FlightLog>, LoadError> {
    specs.iter().map(|s| load_log(s, opts)).collect()
}

/// Is this one of the warnings `FlightLog::from_table` writes (recomputed for a segment)?
fn from_table_warning(w: &str) -> bool {
    w.contains("row(s) with missing or NaN values in required columns")
        || w.contains("time gap(s) longer than")
}

impl FlightLog {
    /// The rows with `from <= t <= to` (s) as a log of their own; NaN rows and gaps are
    /// reported afresh for the segment, other warnings (derivations, assumptions) kept.
    /// Errors when the window is reversed, outside the log, or holds no sample.
    pub fn segment(&self, from: f64, to: f64) -> Result<FlightLog, TableError> {
        let file = self.table.path.display().to_string();
        let err = |reason: String| TableError::Read {
            file: file.clone(),
            reason,
        };
        if from.is_nan() || to.is_nan() || from > to {
            return Err(err(format!(
                "segment --from {from} --to {to}: from must be <= to"
            )));
        }
        let t = self.t();
        if t.is_empty() {
            return Err(err("the log has no rows to cut a segment from".into()));
        }
        let (t0, t1) = (t[0], t[t.len() - 1]);
        if to < t0 || from > t1 {
            return Err(err(format!(
                "segment t = {from} .. {to} s is outside the log, which spans t = {t0} .. {t1} s"
            )));
        }
        let i0 = t.partition_point(|&x| x < from);
        let i1 = t.partition_point(|&x| x <= to);
        if i1 <= i0 {
            return Err(err(format!(
                "segment t = {from} .. {to} s holds no sample (the log spans t = {t0} .. {t1} s)"
            )));
        }
        let names: Vec<String> = self.table.names().to_vec();
        let cols: Vec<Vec<f64>> = names
            .iter()
            .map(|n| self.table.get(n).unwrap_or_default()[i0..i1].to_vec())
            .collect();
        let table = Table::from_columns(&self.table.path, names, cols)?;
        let mut seg = FlightLog::from_table(table)?;
        let mut warnings: Vec<String> = self
            .warnings
            .iter()
            .filter(|w| !from_table_warning(w))
            .cloned()
            .collect();
        warnings.push(format!(
            "{file}: segment t = {} .. {} s ({} of {} rows; line numbers in the warnings below count the segment's first row as line 2)",
            t[i0],
            t[i1 - 1],
            i1 - i0,
            t.len()
        ));
        warnings.append(&mut seg.warnings);
        seg.warnings = warnings;
        Ok(seg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_specs_split_at_a_toml_map() {
        assert_eq!(
            LogSpec::parse("a/b.csv:maps/m.toml"),
            LogSpec {
                path: "a/b.csv".into(),
                map: Some("maps/m.toml".into())
            }
        );
        assert_eq!(LogSpec::parse("C:/x.csv").map, None);
        assert_eq!(LogSpec::parse("f.ulg").path, PathBuf::from("f.ulg"));
    }
}
