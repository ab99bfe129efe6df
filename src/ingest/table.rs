//! Numeric CSV tables read with polars. Column names follow conventions.md: `NAME_deg` holds
//! NAME in degrees and is converted to radians under the name NAME; every other column is SI.

use polars::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Why a CSV table (or a flight log or control schedule made from one) cannot be used; every
/// variant names the file, and where it can the 1-based file line (the header is line 1).
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The file cannot be read or parsed as CSV, or what it holds is unusable (a control value
    /// missing, a segment outside the log).
    #[error("{file}: {reason}")]
    Read {
        /// The file as given.
        file: String,
        /// What went wrong.
        reason: String,
    },
    /// A field that does not parse as a number.
    #[error("{file}: line {line}, column \"{column}\": \"{text}\" is not a number")]
    NotNumber {
        /// The file as given.
        file: String,
        /// 1-based file line of the field.
        line: usize,
        /// Header name of the field's column.
        column: String,
        /// The field as written (trimmed).
        text: String,
    },
    /// Required columns absent (after the `_deg` rule: `alpha_deg` counts as `alpha`).
    #[error("{file}: missing column(s) {}; the file has: {}", missing.join(", "), present.join(", "))]
    Missing {
        /// The file as given.
        file: String,
        /// Every required column the file lacks.
        missing: Vec<String>,
        /// The columns the file has.
        present: Vec<String>,
    },
    /// Both `NAME` and `NAME_deg` are present, so the unit of NAME is ambiguous.
    #[error("{file}: both \"{name}\" and \"{name}_deg\" are present; keep one")]
    BothUnits {
        /// The file as given.
        file: String,
        /// The quantity given twice, without the `_deg` suffix.
        name: String,
    },
    /// The time column `t` is not finite and strictly increasing.
    #[error("{file}: column \"t\": time must increase, but line {line} has t = {t} after {prev}")]
    TimeNotIncreasing {
        /// The file as given.
        file: String,
        /// 1-based file line of the offending sample.
        line: usize,
        /// Its time (s).
        t: f64,
        /// The time of the line before (s); NaN for the first data line.
        prev: f64,
    },
}

/// The two bytes every gzip member starts with (RFC 1952, section 2.3.1).
const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// True when `path` is gzip-compressed: a `.gz` name, or the gzip magic bytes at its start
/// (a compressed log renamed `.csv` is read too).
pub fn is_gzip(path: &Path) -> bool {
    crate::io::is_kind(path, "gz", &GZIP_MAGIC)
}

/// The decompressed bytes of a gzip file (every member, as `gunzip` does), in memory: no
/// temporary file. The error is the reason, for the caller to name the file.
fn read_gzip(path: &Path) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let f = std::fs::File::open(path).map_err(|e| format!("cannot read: {e}"))?;
    let mut text = Vec::new();
    flate2::read::MultiGzDecoder::new(std::io::BufReader::new(f))
        .read_to_end(&mut text)
        .map_err(|e| format!("not a readable gzip file: {e}"))?;
    Ok(text)
}

/// Plain files from this size (bytes) are mapped into memory instead of read: no copy of a
/// long log into a buffer of its own.
const MAP_FROM: u64 = 16 << 20;

/// A file's bytes: mapped (a large plain file) or held in memory (read, or decompressed).
enum FileBytes {
    Mapped(memmap2::Mmap),
    Held(Vec<u8>),
}

impl std::ops::Deref for FileBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            FileBytes::Mapped(m) => m,
            FileBytes::Held(v) => v,
        }
    }
}

/// The bytes of a file that may be gzip-compressed ([`is_gzip`]), decompressed in memory;
/// a plain file of at least [`MAP_FROM`] bytes mapped. The error is the reason, for the
/// caller to name the file.
fn file_bytes(path: &Path) -> Result<FileBytes, String> {
    if is_gzip(path) {
        return read_gzip(path).map(FileBytes::Held);
    }
    let cannot = |e: std::io::Error| format!("cannot read: {e}");
    let f = std::fs::File::open(path).map_err(cannot)?;
    if f.metadata().map_err(cannot)?.len() >= MAP_FROM {
        // SAFETY: the map is read-only and lives only while the table is parsed. Its one
        // hazard, as for every reader that maps files (ripgrep's among them), is another
        // process truncating or rewriting the file during the parse; a log being read is not
        // being written. Where mapping fails the file is read instead.
        if let Ok(m) = unsafe { memmap2::MmapOptions::new().populate().map(&f) } {
            return Ok(FileBytes::Mapped(m));
        }
    }
    read_bytes(path)
        .map(FileBytes::Held)
        .map_err(|e| e.to_string())
}

/// The bytes of a file that may be gzip-compressed ([`is_gzip`]), decompressed in memory.
/// The error is the reason, for the caller to name the file.
fn read_bytes(path: &Path) -> Result<Vec<u8>, String> {
    if is_gzip(path) {
        read_gzip(path)
    } else {
        std::fs::read(path).map_err(|e| format!("cannot read: {e}"))
    }
}

/// The text of a file that may be gzip-compressed ([`is_gzip`]), for readers that parse text
/// themselves. The error is the reason, for the caller to name the file.
pub fn read_text(path: &Path) -> Result<String, String> {
    let text = String::from_utf8(read_bytes(path)?).map_err(|e| format!("not UTF-8 text: {e}"))?;
    // A UTF-8 byte-order mark (spreadsheet exports) is not part of the text.
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}

/// A row error of the numeric parser as the table error naming `file`, the line and the
/// column.
fn row_error(e: super::numeric_csv::RowError, file: &str) -> TableError {
    use super::numeric_csv::RowError;
    match e {
        RowError::NotNumber { line, column, text } => TableError::NotNumber {
            file: file.to_string(),
            line,
            column,
            text: crate::format::excerpt(&text),
        },
        RowError::Fields {
            line,
            found,
            expected,
        } => TableError::Read {
            file: file.to_string(),
            reason: format!("line {line} has {found} field(s); the header names {expected}"),
        },
    }
}

/// Errors when a column name appears twice (after the `_deg` rule): which of the two a
/// reader would take is a guess.
fn refuse_duplicates(path: &Path, names: &[String]) -> Result<(), TableError> {
    for (j, n) in names.iter().enumerate() {
        if let Some(k) = names[..j].iter().position(|m| m == n) {
            return Err(TableError::Read {
                file: path.display().to_string(),
                reason: format!(
                    "column \"{n}\" appears twice (fields {} and {}); each channel must be logged once",
                    k + 1,
                    j + 1
                ),
            });
        }
    }
    Ok(())
}

/// Errors at the first infinite value (row-major order of the file), naming its line and column
/// and how many there are: infinity is never a measurement (a missing value is an empty
/// field or NaN).
fn refuse_infinite(path: &Path, names: &[String], cols: &[Vec<f64>]) -> Result<(), TableError> {
    use rayon::prelude::*;
    let firsts: Vec<Option<(usize, usize)>> = cols
        .par_iter()
        .map(|c| {
            let count = c.iter().filter(|x| x.is_infinite()).count();
            c.iter().position(|x| x.is_infinite()).map(|i| (i, count))
        })
        .collect();
    let total: usize = firsts.iter().flatten().map(|(_, n)| n).sum();
    let first = firsts
        .iter()
        .enumerate()
        .filter_map(|(j, f)| f.map(|(i, _)| (i, j)))
        .min();
    match first {
        None => Ok(()),
        Some((i, j)) => Err(TableError::Read {
            file: path.display().to_string(),
            reason: format!(
                "line {}, column \"{}\": {} is not a measurement ({total} infinite value(s) in the file); leave a missing value empty or write NaN",
                i + 2,
                names[j],
                cols[j][i]
            ),
        }),
    }
}

/// Rows per block of the parallel scan for missing values ([`Table::nan_lines`]).
const NAN_SCAN_ROWS: usize = 1 << 16;

/// The columns of `names` that `keep` accepts (given a name and every name), in order; the
/// others are freed.
fn kept_columns(
    names: Vec<String>,
    cols: Vec<Vec<f64>>,
    keep: &dyn Fn(&str, &[String]) -> bool,
) -> (Vec<String>, Vec<Vec<f64>>) {
    let kept = super::numeric_csv::keep_mask(&names, keep);
    super::numeric_csv::only_kept(names, cols, &kept)
}

/// Why a column's values cannot be had.
enum ColumnError {
    Polars(PolarsError),
    Table(TableError),
}

/// The f64 values of column `s` (named `name`, of `file`), read as text: each field parsed
/// (trimmed; empty ones NaN), the first that is not a number an error naming its line and
/// column.
fn column_values(s: &Series, name: &str, file: &str) -> Result<Vec<f64>, ColumnError> {
    let text = s.cast(&DataType::String).map_err(ColumnError::Polars)?;
    let ca = text.str().map_err(ColumnError::Polars)?;
    let mut v = Vec::with_capacity(ca.len());
    for (i, x) in ca.iter().enumerate() {
        match x.map(str::trim) {
            None | Some("") => v.push(f64::NAN),
            Some(t) => match t.parse::<f64>() {
                Ok(f) => v.push(f),
                Err(_) => {
                    return Err(ColumnError::Table(TableError::NotNumber {
                        file: file.to_string(),
                        line: i + 2,
                        column: name.to_string(),
                        text: crate::format::excerpt(t),
                    }))
                }
            },
        }
    }
    Ok(v)
}

/// A table of f64 columns (empty fields are NaN). Angles from `_deg` columns are in radians.
/// The columns are shared, not copied, by what is made from them ([`Table::shared`]).
#[derive(Debug, Clone)]
pub struct Table {
    /// The file the table was read from (named in errors and warnings).
    pub path: PathBuf,
    names: Vec<String>,
    cols: Vec<Arc<Vec<f64>>>,
}

impl Table {
    /// Reads a CSV with a header row, plain or gzip-compressed ([`is_gzip`]).
    pub fn read_csv(path: &Path) -> Result<Table, TableError> {
        Table::read_csv_keeping(path, &|_, _| true)
    }

    /// [`Table::read_csv`] keeping the columns `keep` accepts (given a header name and every
    /// name of the header): every field is still parsed and checked, the other columns are
    /// freed at once and go through none of the table's checks.
    pub fn read_csv_keeping(
        path: &Path,
        keep: &dyn Fn(&str, &[String]) -> bool,
    ) -> Result<Table, TableError> {
        let (names, cols) = Table::read_columns(path, keep)?;
        Table::from_columns(path, names, cols)
    }

    /// Reads a CSV with a header row as it is: names untouched, no `_deg` conversion (for
    /// logs in another layout, translated through a column map).
    pub fn read_csv_raw(path: &Path) -> Result<Table, TableError> {
        let (names, cols) = Table::read_columns(path, &|_, _| true)?;
        Ok(Table {
            path: path.to_path_buf(),
            names,
            cols: cols.into_iter().map(Arc::new).collect(),
        })
    }

    /// Columns as they are (names untouched, no `_deg` rule; infinite values refused), for
    /// logs in another layout read from other files (MAT), translated through a column map.
    pub fn from_raw_columns(
        path: &Path,
        names: Vec<String>,
        cols: Vec<Vec<f64>>,
    ) -> Result<Table, TableError> {
        refuse_infinite(path, &names, &cols)?;
        Ok(Table {
            path: path.to_path_buf(),
            names,
            cols: cols.into_iter().map(Arc::new).collect(),
        })
    }

    /// The header names and f64 columns of a CSV (no unit rule applied): plain numeric CSV
    /// by the parallel parser of [`super::numeric_csv`], anything else (quoted fields, an
    /// irregular header) by polars' general reader as text, each field then parsed; the
    /// columns `keep` accepts.
    fn read_columns(
        path: &Path,
        keep: &dyn Fn(&str, &[String]) -> bool,
    ) -> Result<(Vec<String>, Vec<Vec<f64>>), TableError> {
        let file = path.display().to_string();
        let rerr = |e: PolarsError| TableError::Read {
            file: file.clone(),
            reason: e.to_string(),
        };
        if !path.is_file() {
            return Err(TableError::Read {
                file: file.clone(),
                reason: "no such file".into(),
            });
        }
        let bytes = file_bytes(path).map_err(|reason| TableError::Read {
            file: file.clone(),
            reason,
        })?;
        let pp = super::numeric_csv::parse_keeping(&bytes, keep);
        match pp {
            Some(Ok(columns)) => return Ok(columns),
            Some(Err(e)) => return Err(row_error(e, &file)),
            None => {}
        }
        // polars renames a repeated name ("V_duplicated_0"): refuse it first.
        let header = bytes.split(|&b| b == b'\n').next().unwrap_or_default();
        let header_names: Vec<String> = String::from_utf8_lossy(header)
            .split(',')
            .map(|n| n.trim().trim_matches('"').trim().to_string())
            .collect();
        refuse_duplicates(path, &header_names)?;
        let df = CsvReadOptions::default()
            .with_has_header(true)
            .with_infer_schema_length(Some(0))
            .into_reader_with_file_handle(std::io::Cursor::new(&bytes[..]))
            .finish()
            .map_err(rerr)?;
        let mut names = Vec::new();
        let mut cols = Vec::new();
        for c in df.columns() {
            let name = c.name().trim().to_string();
            let values =
                column_values(c.as_materialized_series(), &name, &file).map_err(|e| match e {
                    ColumnError::Polars(e) => rerr(e),
                    ColumnError::Table(e) => e,
                })?;
            names.push(name);
            cols.push(values);
        }
        Ok(kept_columns(names, cols, keep))
    }

    /// Builds a table, applying the `_deg` rule.
    pub fn from_columns(
        path: &Path,
        names: Vec<String>,
        mut cols: Vec<Vec<f64>>,
    ) -> Result<Table, TableError> {
        let mut out_names = names.clone();
        for (i, n) in names.iter().enumerate() {
            if let Some(base) = n.strip_suffix("_deg") {
                if names.iter().any(|m| m == base) {
                    return Err(TableError::BothUnits {
                        file: path.display().to_string(),
                        name: base.to_string(),
                    });
                }
                for v in cols[i].iter_mut() {
                    *v = v.to_radians();
                }
                out_names[i] = base.to_string();
            }
        }
        refuse_duplicates(path, &out_names)?;
        refuse_infinite(path, &out_names, &cols)?;
        Ok(Table {
            path: path.to_path_buf(),
            names: out_names,
            cols: cols.into_iter().map(Arc::new).collect(),
        })
    }

    /// Number of data rows (the length of the first column; 0 without columns).
    pub fn len(&self) -> usize {
        self.cols.first().map_or(0, |c| c.len())
    }

    /// True when the table has no data rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Column names in file order, `_deg` suffixes removed (unless read with
    /// [`Table::read_csv_raw`]).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The column `name` (in radians when it was read from a `_deg` column), or None when
    /// absent.
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.cols[i].as_slice())
    }

    /// The column at 0-based position `i`, if there is one.
    pub fn get_at(&self, i: usize) -> Option<&[f64]> {
        self.cols.get(i).map(|c| c.as_slice())
    }

    /// The column `name` itself, shared (no copy).
    pub fn shared(&self, name: &str) -> Option<Arc<Vec<f64>>> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.cols[i].clone())
    }

    /// True when the table has a column `name`.
    pub fn has(&self, name: &str) -> bool {
        self.get(name).is_some()
    }

    /// Errors naming every column of `required` that is absent.
    pub fn require(&self, required: &[&str]) -> Result<(), TableError> {
        let missing: Vec<String> = required
            .iter()
            .filter(|c| !self.has(c))
            .map(|c| c.to_string())
            .collect();
        if missing.is_empty() {
            Ok(())
        } else {
            Err(TableError::Missing {
                file: self.path.display().to_string(),
                missing,
                present: self.names.clone(),
            })
        }
    }

    /// The time column, checked to be present, finite and strictly increasing.
    pub fn time(&self) -> Result<&[f64], TableError> {
        self.require(&["t"])?;
        let t = self.get("t").unwrap_or_default();
        for i in 0..t.len() {
            let bad_prev =
                i > 0 && t[i].partial_cmp(&t[i - 1]) != Some(std::cmp::Ordering::Greater);
            if !t[i].is_finite() || bad_prev {
                return Err(TableError::TimeNotIncreasing {
                    file: self.path.display().to_string(),
                    line: i + 2,
                    t: t[i],
                    prev: if i > 0 { t[i - 1] } else { f64::NAN },
                });
            }
        }
        Ok(t)
    }

    /// The table as CSV text: a header of the column names, then one line per row, each value
    /// in the shortest form that reads back to the same f64 ([`crate::format::push_num`]);
    /// a NaN or infinite value is written as an empty field (read back as missing).
    pub fn csv_bytes(&self) -> Vec<u8> {
        let mut out = String::with_capacity(self.len() * self.cols.len() * 12 + 64);
        out.push_str(&self.names.join(","));
        out.push('\n');
        for i in 0..self.len() {
            for (j, c) in self.cols.iter().enumerate() {
                if j > 0 {
                    out.push(',');
                }
                if c[i].is_finite() {
                    crate::format::push_num(&mut out, c[i]);
                }
            }
            out.push('\n');
        }
        out.into_bytes()
    }

    /// Rows (1-based file lines) where any of `cols` is NaN.
    pub fn nan_lines(&self, cols: &[&str]) -> Vec<usize> {
        use rayon::prelude::*;
        // Columns looked up once; blocks of rows in parallel, each scanned column by column.
        let cols: Vec<&[f64]> = cols.iter().filter_map(|c| self.get(c)).collect();
        let blocks = self.len().div_ceil(NAN_SCAN_ROWS);
        let lines: Vec<Vec<usize>> = (0..blocks)
            .into_par_iter()
            .map(|k| {
                let rows = k * NAN_SCAN_ROWS..((k + 1) * NAN_SCAN_ROWS).min(self.len());
                let mut bad = vec![false; rows.len()];
                for v in &cols {
                    for (b, x) in bad.iter_mut().zip(&v[rows.clone()]) {
                        *b |= x.is_nan();
                    }
                }
                bad.iter()
                    .enumerate()
                    .filter(|(_, b)| **b)
                    .map(|(i, _)| rows.start + i + 2)
                    .collect()
            })
            .collect();
        lines.concat()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(name: &str, text: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        (dir, path)
    }

    #[test]
    fn missing_values_are_found_on_every_block_of_rows() {
        let n = 3 * NAN_SCAN_ROWS + 5;
        let mut x = vec![0.0; n];
        let mut y = vec![1.0; n];
        for &i in &[0, NAN_SCAN_ROWS - 1, NAN_SCAN_ROWS, 2 * NAN_SCAN_ROWS + 7] {
            x[i] = f64::NAN;
        }
        y[NAN_SCAN_ROWS] = f64::NAN;
        y[n - 1] = f64::NAN;
        let t: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let names = vec!["t".to_string(), "x".to_string(), "y".to_string()];
        let tab = Table::from_columns(Path::new("m.csv"), names, vec![t, x, y]).unwrap();
        let want = vec![
            2,
            NAN_SCAN_ROWS + 1,
            NAN_SCAN_ROWS + 2,
            2 * NAN_SCAN_ROWS + 9,
            n + 1,
        ];
        assert_eq!(tab.nan_lines(&["x", "y", "absent"]), want);
    }

    #[test]
    fn columns_not_kept_are_left_out_in_file_order() {
        let (_d, path) = table("k.csv", "t,u,alpha_deg,v\n0,1,10,2\n0.01,1,20,2\n");
        let t = Table::read_csv_keeping(&path, &|n, all| n != "u" && n != "v" && all.len() == 4)
            .unwrap();
        assert_eq!(t.names(), ["t", "alpha"]);
        assert_eq!(t.get("alpha").unwrap()[1], 20f64.to_radians());
    }

    #[test]
    fn plain_and_quoted_files_read_alike_and_errors_name_line_and_column() {
        let (_d, plain) = table("plain.csv", "t,alpha_deg\n0,10\n0.01,\n");
        let (_e, quoted) = table("quoted.csv", "\"t\",\"alpha_deg\"\n0,\"10\"\n0.01,\n");
        for path in [&plain, &quoted] {
            let t = Table::read_csv(path).unwrap();
            assert_eq!(t.names(), ["t", "alpha"]);
            assert_eq!(t.get("alpha").unwrap()[0], 10f64.to_radians());
            assert!(t.get("alpha").unwrap()[1].is_nan());
        }
        for text in ["t,x\n0,1\n0.01,1.5e\n", "\"t\",x\n0,1\n0.01,1.5e\n"] {
            let (_f, bad) = table("bad.csv", text);
            match Table::read_csv(&bad) {
                Err(TableError::NotNumber {
                    line, column, text, ..
                }) => assert_eq!((line, column.as_str(), text.as_str()), (3, "x", "1.5e")),
                other => panic!("{text}: {other:?}"),
            }
        }
        let (_g, ragged) = table("ragged.csv", "t,x\n0,1\n0.01,1,2\n");
        let e = Table::read_csv(&ragged).unwrap_err().to_string();
        assert!(
            e.contains("line 3 has 3 field(s); the header names 2"),
            "{e}"
        );
    }
}
