//! Flight logs in the conventions.md CSV layout, and control-input schedules read from a table.

use super::table::{Table, TableError};
use crate::controls::{ControlSchedule, Surfaces};
use crate::dynamics::InitialCondition;
use std::path::Path;

/// Columns every flight log must have (conventions.md "Flight log"), besides the air-flow
/// angles [`AIR_ANGLES`].
pub const REQUIRED: [&str; 15] = [
    "t", "V", "p", "q", "r", "phi", "theta", "psi", "ax", "ay", "az", "de_l", "de_r", "dr", "thr",
];
/// The air-flow angles alpha, beta (rad): required unless the log has the inertial velocity
/// (vn, ve, vd) or the position (n, e, d) to reconstruct them from (conventions.md).
pub const AIR_ANGLES: [&str; 2] = ["alpha", "beta"];
/// The inertial velocity vn, ve, vd (m/s, NED: GPS/EKF).
pub const INERTIAL_VELOCITY: [&str; 3] = ["vn", "ve", "vd"];
/// The NED position n, e, d (m).
pub const POSITION: [&str; 3] = ["n", "e", "d"];
/// Optional columns a flight log keeps (conventions.md "Flight log"): air-relative u, v, w
/// (m/s), NED position n, e, d (m), altitude h (m), density rho (kg/m^3), lat, lon (deg),
/// inertial velocity vn, ve, vd (m/s).
pub const OPTIONAL: [&str; 13] = [
    "u", "v", "w", "n", "e", "d", "h", "rho", "lat", "lon", "vn", "ve", "vd",
];

/// Every column of the flight-log layout, in order: [`REQUIRED`], [`AIR_ANGLES`],
/// [`OPTIONAL`] (what readers of other layouts produce and keep).
pub fn layout_columns() -> impl Iterator<Item = &'static str> {
    REQUIRED
        .iter()
        .chain(AIR_ANGLES.iter())
        .chain(OPTIONAL.iter())
        .copied()
}

/// Which columns of a CSV log in the conventions.md layout are kept.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ColumnsRead {
    /// Every column.
    #[default]
    All,
    /// The columns equation-error identification uses: all but the air-relative velocity
    /// u, v, w, lat and lon, and — when the log has alpha and beta, so that nothing is
    /// reconstructed from them — the position n, e and the inertial velocity vn, ve, vd.
    /// The altitude h, d and the density rho are kept (the air density comes from them).
    EquationError,
}

/// Columns equation-error identification never uses ([`ColumnsRead::EquationError`]).
const UNUSED_BY_EQUATION_ERROR: [&str; 5] = ["u", "v", "w", "lat", "lon"];

/// Columns equation-error identification uses only to reconstruct alpha and beta.
const RECONSTRUCTION_ONLY: [&str; 5] = ["n", "e", "vn", "ve", "vd"];

impl ColumnsRead {
    /// Whether the column `name` of a header with `names` is kept (a `NAME_deg` column as
    /// NAME).
    pub fn keeps(self, name: &str, names: &[String]) -> bool {
        if self == ColumnsRead::All {
            return true;
        }
        let base = |n: &str| n.strip_suffix("_deg").unwrap_or(n).to_string();
        let quantity = base(name);
        if UNUSED_BY_EQUATION_ERROR.contains(&quantity.as_str()) {
            return false;
        }
        let has = |c: &str| names.iter().any(|n| base(n) == c);
        let angles = AIR_ANGLES.iter().all(|c| has(c));
        !(angles && RECONSTRUCTION_ONLY.contains(&quantity.as_str()))
    }
}

/// A flight log: the table plus what reading it found (NaN rows, time gaps).
#[derive(Debug, Clone)]
pub struct FlightLog {
    /// The columns, SI (angles in rad, `_deg` columns converted), every [`REQUIRED`] one
    /// present, and the [`AIR_ANGLES`] or what reconstructs them.
    pub table: Table,
    /// What reading found, each message naming the file it concerns: rows with NaN in a
    /// required column, time gaps longer than 5 median sample intervals, and what a column
    /// map, ULog conversion or segment cut assumed or derived.
    pub warnings: Vec<String>,
}

impl FlightLog {
    /// Reads a flight log in the conventions.md CSV layout (plain or gzip-compressed). Errors
    /// when the file cannot be read, a field is not a number, a [`REQUIRED`] column is missing
    /// or `t` does not strictly increase.
    pub fn read(path: &Path) -> Result<FlightLog, TableError> {
        FlightLog::read_columns(path, ColumnsRead::All)
    }

    /// [`FlightLog::read`] keeping the columns `columns` says: every field is parsed and
    /// checked as a number, the other columns are dropped before the table's checks (units,
    /// infinite values) and the plausibility checks of [`super::load_log`].
    pub fn read_columns(path: &Path, columns: ColumnsRead) -> Result<FlightLog, TableError> {
        let _task = crate::progress::reading(path);
        let table = Table::read_csv_keeping(path, &|n, all| columns.keeps(n, all))?;
        FlightLog::from_table(table)
    }

    /// Checks a table as a flight log: every [`REQUIRED`] column present, alpha and beta
    /// present or the inertial velocity or position to reconstruct them from, and `t` finite
    /// and strictly increasing (errors otherwise); NaN rows and time gaps longer than 5
    /// median sample intervals become warnings, not errors.
    pub fn from_table(table: Table) -> Result<FlightLog, TableError> {
        table.require(&REQUIRED)?;
        let has = |cols: &[&str]| cols.iter().all(|c| table.has(c));
        if !has(&AIR_ANGLES) && !has(&INERTIAL_VELOCITY) && !has(&POSITION) {
            table.require(&AIR_ANGLES)?;
        }
        let t = table.time()?;
        let mut warnings = Vec::new();
        let file = table.path.display().to_string();
        let nan = checked_nan_lines(&table);
        if !nan.is_empty() {
            let shown: Vec<String> = nan.iter().take(5).map(usize::to_string).collect();
            warnings.push(format!(
                "{file}: {} row(s) with missing or NaN values in required columns (lines {}{})",
                nan.len(),
                shown.join(", "),
                if nan.len() > 5 { ", ..." } else { "" }
            ));
        }
        if t.len() >= 3 {
            let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
            let mid = d.len() / 2;
            let median = *d.select_nth_unstable_by(mid, f64::total_cmp).1;
            let gaps: Vec<String> = t
                .windows(2)
                .enumerate()
                .filter(|(_, w)| w[1] - w[0] > 5.0 * median)
                .map(|(i, w)| {
                    format!(
                        "{:.3} s gap after t = {} (line {})",
                        w[1] - w[0],
                        w[0],
                        i + 2
                    )
                })
                .collect();
            if !gaps.is_empty() {
                warnings.push(format!(
                    "{file}: {} time gap(s) longer than 5 sample intervals ({} s): {}",
                    gaps.len(),
                    crate::format::g6(median),
                    gaps.iter().take(3).cloned().collect::<Vec<_>>().join("; ")
                ));
            }
        }
        Ok(FlightLog { table, warnings })
    }

    /// Rows (1-based file lines) with NaN in a required column (alpha and beta included
    /// where present).
    pub fn nan_lines(&self) -> Vec<usize> {
        checked_nan_lines(&self.table)
    }

    /// True when the log has the air-flow angles alpha and beta (vanes, or reconstructed);
    /// otherwise `col("alpha")` and `col("beta")` panic.
    pub fn has_air_angles(&self) -> bool {
        AIR_ANGLES.iter().all(|c| self.table.has(c))
    }

    /// A required column (present by construction; alpha and beta only when
    /// [`FlightLog::has_air_angles`]).
    pub fn col(&self, name: &str) -> &[f64] {
        self.table
            .get(name)
            .unwrap_or_else(|| panic!("required column {name} checked at read"))
    }

    /// Sample times (s), strictly increasing.
    pub fn t(&self) -> &[f64] {
        self.col("t")
    }

    /// Number of samples (rows).
    pub fn len(&self) -> usize {
        self.table.len()
    }

    /// True when the log has no samples.
    pub fn is_empty(&self) -> bool {
        self.table.is_empty()
    }

    /// The logged controls of row `i`: de_l, de_r, dr (rad) and thr (0..1), as the log holds
    /// them (measured positions or commands, conventions.md). Panics when `i` is out of range.
    pub fn surfaces(&self, i: usize) -> Surfaces {
        Surfaces {
            de_l: self.col("de_l")[i],
            de_r: self.col("de_r")[i],
            dr: self.col("dr")[i],
            thr: self.col("thr")[i],
        }
    }
}

/// Rows (1-based file lines) with NaN in a required column or in alpha, beta where present.
fn checked_nan_lines(table: &Table) -> Vec<usize> {
    let checked: Vec<&str> = REQUIRED
        .iter()
        .chain(AIR_ANGLES.iter().filter(|c| table.has(c)))
        .copied()
        .collect();
    table.nan_lines(&checked)
}

impl ControlSchedule {
    /// Reads a control-input CSV (`mavid simulate --inputs`, plain or gzip-compressed); see
    /// [`ControlSchedule::from_table`] for the columns and errors.
    pub fn read(path: &Path) -> Result<ControlSchedule, TableError> {
        ControlSchedule::from_table(&Table::read_csv(path)?)
    }

    /// The schedule of a table with `t, de_l, de_r, dr, thr`, or `t, de_sym, de_asy, dr, thr`
    /// when neither de_l nor de_r is present (then de_l = de_sym + de_asy, de_r = de_sym -
    /// de_asy, conventions.md). Errors when a column is missing, `t` does not strictly
    /// increase, or any control value is missing or NaN.
    pub fn from_table(tab: &Table) -> Result<ControlSchedule, TableError> {
        let sym = !(tab.has("de_l") || tab.has("de_r")) && (tab.has("de_sym") || tab.has("de_asy"));
        if sym {
            tab.require(&["t", "de_sym", "de_asy", "dr", "thr"])?;
        } else {
            tab.require(&["t", "de_l", "de_r", "dr", "thr"])?;
        }
        let t = tab.time()?.to_vec();
        if t.is_empty() {
            return Err(TableError::Read {
                file: tab.path.display().to_string(),
                reason: "the inputs have a header but no rows; a schedule needs at least one"
                    .into(),
            });
        }
        let chans: &[&str] = if sym {
            &["de_sym", "de_asy", "dr", "thr"]
        } else {
            &["de_l", "de_r", "dr", "thr"]
        };
        let nan = tab.nan_lines(chans);
        if let Some(line) = nan.first() {
            return Err(TableError::Read {
                file: tab.path.display().to_string(),
                reason: format!("line {line}: a control value is missing or NaN ({} such rows); controls must be complete", nan.len()),
            });
        }
        let g = |c: &str| tab.get(c).unwrap_or_default().to_vec();
        let (de_l, de_r) = if sym {
            let (s, a) = (g("de_sym"), g("de_asy"));
            (
                s.iter().zip(&a).map(|(s, a)| s + a).collect(),
                s.iter().zip(&a).map(|(s, a)| s - a).collect(),
            )
        } else {
            (g("de_l"), g("de_r"))
        };
        Ok(ControlSchedule::new(t, de_l, de_r, g("dr"), g("thr")))
    }
}

impl InitialCondition {
    /// The flight condition of row `i` of a log. Position from n, e, d (or h) where present,
    /// otherwise north = east = 0 and `default_altitude`.
    pub fn from_log(log: &FlightLog, i: usize, default_altitude: f64) -> InitialCondition {
        let c = |n: &str| log.col(n)[i];
        let opt = |n: &str| log.table.get(n).map(|v| v[i]).filter(|v| v.is_finite());
        let altitude = opt("d")
            .map(|d| -d)
            .or_else(|| opt("h"))
            .unwrap_or(default_altitude);
        InitialCondition {
            v: c("V"),
            alpha: c("alpha"),
            beta: c("beta"),
            phi: c("phi"),
            theta: c("theta"),
            psi: c("psi"),
            p: c("p"),
            q: c("q"),
            r: c("r"),
            north: opt("n").unwrap_or(0.0),
            east: opt("e").unwrap_or(0.0),
            altitude,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn equation_error_keeps_what_reconstruction_needs_when_the_angles_are_missing() {
        let vanes = names(&[
            "t",
            "alpha_deg",
            "beta",
            "u",
            "n",
            "d",
            "vn",
            "lat_deg",
            "rho",
        ]);
        let keeps = |all: &[String], n: &str| ColumnsRead::EquationError.keeps(n, all);
        for n in ["t", "alpha_deg", "beta", "d", "rho"] {
            assert!(keeps(&vanes, n), "{n}");
        }
        for n in ["u", "n", "vn", "lat_deg"] {
            assert!(!keeps(&vanes, n), "{n}");
        }
        let vaneless = names(&["t", "u", "n", "e", "d", "vn", "ve", "vd"]);
        for n in ["n", "e", "d", "vn", "ve", "vd"] {
            assert!(keeps(&vaneless, n), "{n}");
        }
        assert!(!keeps(&vaneless, "u"));
        assert!(vanes.iter().all(|n| ColumnsRead::All.keeps(n, &vanes)));
    }
}
