//! The channels a frequency-domain command reads: any log mavid reads in the flight-log layout
//! (plus the derived de_sym and de_asy), or any CSV with a `t` column whose other columns are
//! channels named by their header and used as they are (no unit rules, no required columns).

use crate::ingest::{
    is_dataflash, is_mat, load_log, FlightLog, LoadOptions, LogSpec, Table, REQUIRED_COLUMNS,
};
use std::path::Path;

/// Samples may deviate from the median interval by this share and still count as uniform.
const UNIFORM_TOLERANCE: f64 = 0.01;

/// A uniformly sampled record of named channels.
#[derive(Debug, Clone)]
pub struct Record {
    /// The file, as given (named in errors).
    pub file: String,
    /// Sample interval (s).
    pub dt: f64,
    /// Start time of the record (s).
    pub t0: f64,
    table: Table,
    rows: std::ops::Range<usize>,
}

impl Record {
    /// Reads `spec` and keeps the samples with `from <= t <= to` (s). A CSV given without a
    /// map that lacks the flight-log columns is read as plain channels.
    pub fn read(spec: &LogSpec, from: Option<f64>, to: Option<f64>) -> Result<Record, String> {
        let file = spec.path.display().to_string();
        let table = read_table(spec).map_err(|e| format!("{file}: {e}"))?;
        Record::from_table(file, table, from, to)
    }

    /// A record of `table` (read from `file`, named in errors), its samples with
    /// `from <= t <= to` (s).
    pub fn from_table(
        file: String,
        table: Table,
        from: Option<f64>,
        to: Option<f64>,
    ) -> Result<Record, String> {
        let t = table
            .get("t")
            .ok_or_else(|| format!("{file}: no `t` column (time, s)"))?;
        let (lo, hi) = (
            from.unwrap_or(f64::NEG_INFINITY),
            to.unwrap_or(f64::INFINITY),
        );
        let first = t.iter().position(|&x| x >= lo).unwrap_or(t.len());
        let last = t.iter().rposition(|&x| x <= hi).map_or(0, |i| i + 1);
        if last < first + 16 {
            return Err(format!(
                "{file}: fewer than 16 samples between {lo} s and {hi} s"
            ));
        }
        let dt = uniform_interval(&t[first..last]).map_err(|e| format!("{file}: {e}"))?;
        Ok(Record {
            file,
            dt,
            t0: t[first],
            table,
            rows: first..last,
        })
    }

    /// The samples of channel `name` (de_sym, de_asy derived from de_l, de_r when absent).
    pub fn channel(&self, name: &str) -> Result<Vec<f64>, String> {
        let r = self.rows.clone();
        if let Some(c) = self.table.get(name) {
            return finite(&c[r], name, &self.file);
        }
        let pair = |sign: f64| -> Option<Vec<f64>> {
            let (l, rr) = (self.table.get("de_l")?, self.table.get("de_r")?);
            Some((r.clone()).map(|i| 0.5 * (l[i] + sign * rr[i])).collect())
        };
        let derived = match name {
            "de_sym" => pair(1.0),
            "de_asy" => pair(-1.0),
            _ => None,
        };
        match derived {
            Some(v) => finite(&v, name, &self.file),
            None => Err(format!(
                "{}: no channel {name:?} (channels: {})",
                self.file,
                self.table.names().join(", ")
            )),
        }
    }

    /// Length of the record (s).
    pub fn duration(&self) -> f64 {
        self.rows.len() as f64 * self.dt
    }

    /// `band` (Hz), or the default: [`DEFAULT_BAND_LO`] to a quarter of the sample rate, at
    /// most [`DEFAULT_BAND_HI`]; errors when the upper edge is not below the Nyquist frequency.
    pub fn band(&self, band: Option<(f64, f64)>) -> Result<(f64, f64), String> {
        let nyquist = 0.5 / self.dt;
        let band = band.unwrap_or((DEFAULT_BAND_LO, (nyquist / 2.0).min(DEFAULT_BAND_HI)));
        if band.1 >= nyquist {
            return Err(format!(
                "band {}-{} Hz: the upper edge must be below the Nyquist frequency {nyquist} Hz",
                band.0, band.1
            ));
        }
        Ok(band)
    }
}

/// Lower edge (Hz) of the default band.
pub const DEFAULT_BAND_LO: f64 = 0.1;
/// Upper edge (Hz) of the default band at most (a quarter of the sample rate below).
pub const DEFAULT_BAND_HI: f64 = 10.0;

fn finite(v: &[f64], name: &str, file: &str) -> Result<Vec<f64>, String> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(format!(
            "{file}: channel {name} has a missing or non-finite value (sample {i} of the record)"
        )),
        None => Ok(v.to_vec()),
    }
}

/// The table of `spec`: a flight log (any format mavid reads) or a plain channel CSV.
fn read_table(spec: &LogSpec) -> Result<Table, String> {
    let p: &Path = &spec.path;
    let is_log =
        spec.map.is_some() || crate::ingest::load::is_ulog(p) || is_dataflash(p) || is_mat(p);
    if is_log {
        let opts = LoadOptions {
            implausible_as_warnings: true,
            ..LoadOptions::default()
        };
        return load_log(spec, &opts)
            .map(|l| l.table)
            .map_err(|e| e.to_string());
    }
    let raw = Table::read_csv_raw(p).map_err(|e| e.to_string())?;
    if REQUIRED_COLUMNS
        .iter()
        .all(|c| raw.has(c) || raw.has(&format!("{c}_deg")))
    {
        return FlightLog::read(p)
            .map(|l| l.table)
            .map_err(|e| e.to_string());
    }
    Ok(raw)
}

/// The median sample interval of `t`, when every interval is within [`UNIFORM_TOLERANCE`] of it.
fn uniform_interval(t: &[f64]) -> Result<f64, String> {
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_by(f64::total_cmp);
    let med = d[d.len() / 2];
    if med.is_nan() || med <= 0.0 {
        return Err("`t` does not increase".into());
    }
    let (lo, hi) = (d[0], d[d.len() - 1]);
    if (hi - med) > UNIFORM_TOLERANCE * med || (med - lo) > UNIFORM_TOLERANCE * med {
        return Err(format!(
            "`t` is not uniformly sampled (intervals {lo} to {hi} s, median {med} s): resample it first"
        ));
    }
    Ok(med)
}
