//! Flight logs in the conventions.md CSV layout, and control-input schedules.

use super::table::{Cursor, Table, TableError};
use crate::controls::Surfaces;
use std::path::Path;

/// Columns every flight log must have (conventions.md "Flight log").
pub const REQUIRED: [&str; 17] = [
    "t", "V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "ax", "ay", "az", "de_l",
    "de_r", "dr", "thr",
];
/// Columns a flight log may have.
pub const OPTIONAL: [&str; 10] = ["u", "v", "w", "n", "e", "d", "h", "rho", "lat", "lon"];

/// A flight log: the table plus what reading it found (NaN rows, time gaps).
#[derive(Debug, Clone)]
pub struct FlightLog {
    pub table: Table,
    pub warnings: Vec<String>,
}

impl FlightLog {
    pub fn read(path: &Path) -> Result<FlightLog, TableError> {
        let table = Table::read_csv(path)?;
        FlightLog::from_table(table)
    }

    pub fn from_table(table: Table) -> Result<FlightLog, TableError> {
        table.require(&REQUIRED)?;
        let t = table.time()?;
        let mut warnings = Vec::new();
        let file = table.path.display().to_string();
        let nan = table.nan_lines(&REQUIRED);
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
            d.sort_by(f64::total_cmp);
            let median = d[d.len() / 2];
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
                    "{file}: {} time gap(s) longer than 5 sample intervals ({median} s): {}",
                    gaps.len(),
                    gaps.iter().take(3).cloned().collect::<Vec<_>>().join("; ")
                ));
            }
        }
        Ok(FlightLog { table, warnings })
    }

    /// A required column (present by construction).
    pub fn col(&self, name: &str) -> &[f64] {
        self.table
            .get(name)
            .unwrap_or_else(|| panic!("required column {name} checked at read"))
    }

    pub fn t(&self) -> &[f64] {
        self.col("t")
    }

    pub fn len(&self) -> usize {
        self.table.len()
    }

    pub fn is_empty(&self) -> bool {
        self.table.is_empty()
    }

    pub fn surfaces(&self, i: usize) -> Surfaces {
        Surfaces {
            de_l: self.col("de_l")[i],
            de_r: self.col("de_r")[i],
            dr: self.col("dr")[i],
            thr: self.col("thr")[i],
        }
    }
}

/// Control time histories (t, de_l, de_r, dr, thr), linearly interpolated. Elevators may be
/// given as de_l/de_r or as de_sym/de_asy.
#[derive(Debug, Clone)]
pub struct ControlSchedule {
    pub t: Vec<f64>,
    pub de_l: Vec<f64>,
    pub de_r: Vec<f64>,
    pub dr: Vec<f64>,
    pub thr: Vec<f64>,
    /// How values between samples are reconstructed.
    pub between: Between,
    cursor: Cursor,
}

/// Reconstruction of a sampled control signal between its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Between {
    /// Linear interpolation between neighbouring samples.
    #[default]
    Linear,
    /// Each sample holds until the next one (a command log: the value sent at t_k acts on
    /// [t_k, t_k+1)).
    Hold,
    /// Each sample is the value over the interval that ends at it ((t_k-1, t_k]): a log that
    /// records a commanded position once the servo has reached it. Through a rate-limited
    /// actuator this is a ramp towards the next sample, then a hold.
    Next,
}

impl Between {
    pub fn name(self) -> &'static str {
        match self {
            Between::Linear => "linear",
            Between::Hold => "hold",
            Between::Next => "next",
        }
    }
}

impl ControlSchedule {
    pub fn read(path: &Path) -> Result<ControlSchedule, TableError> {
        ControlSchedule::from_table(&Table::read_csv(path)?)
    }

    pub fn from_table(tab: &Table) -> Result<ControlSchedule, TableError> {
        let sym = !(tab.has("de_l") || tab.has("de_r")) && (tab.has("de_sym") || tab.has("de_asy"));
        if sym {
            tab.require(&["t", "de_sym", "de_asy", "dr", "thr"])?;
        } else {
            tab.require(&["t", "de_l", "de_r", "dr", "thr"])?;
        }
        let t = tab.time()?.to_vec();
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
        Ok(ControlSchedule {
            t,
            de_l,
            de_r,
            dr: g("dr"),
            thr: g("thr"),
            between: Between::Linear,
            cursor: Cursor::default(),
        })
    }

    /// Time span covered (first, last).
    pub fn span(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }

    /// The controls at time `at` (linear interpolation or hold; held outside the span).
    pub fn at(&mut self, at: f64) -> Surfaces {
        let mut c = self.cursor.clone();
        let mode = self.between;
        let t = &self.t;
        let mut f = |y: &[f64]| match mode {
            Between::Linear => c.interp(t, y, at),
            Between::Hold => c.hold(t, y, at),
            Between::Next => c.next(t, y, at),
        };
        let s = Surfaces {
            de_l: f(&self.de_l),
            de_r: f(&self.de_r),
            dr: f(&self.dr),
            thr: f(&self.thr),
        };
        self.cursor = c;
        s
    }
}
