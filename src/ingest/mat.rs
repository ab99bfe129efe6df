//! MATLAB level-5 MAT files (the format of `save -v6` and `save -v7`), read from the published
//! "MAT-File Format" layout: a 128-byte header (116 bytes of text, the subsystem offset, the
//! version 0x0100 and the endian indicator `IM` for little-endian, `MI` for big-endian), then
//! data elements, each an 8-byte tag (data type, byte count) or the 4-byte small-data-element
//! tag, padded to 8 bytes. Top-level elements are `miMATRIX` or `miCOMPRESSED` (a zlib stream
//! holding one `miMATRIX`).
//!
//! Read: numeric arrays of every class (double, single, int8 .. uint64, logical; values held
//! as f64, so 64-bit integers above 2^53 are rounded), char arrays (UTF-16 code units stored
//! as `miUINT16`/`miUTF16`, `miUTF8`, `miUINT8`, `miUTF32`), structs and struct arrays, cell
//! arrays. Sparse and complex arrays, objects, function handles and opaque classes are kept
//! as [`MatValue::Unsupported`] with a warning in [`MatFile::warnings`], so the rest of the
//! file stays usable; using one gives [`MatError::Unsupported`] naming the variable. A v7.3
//! file (HDF5) is refused with a message saying to save it with `-v7`.
//!
//! Bounds (hostile input gives an error, never a panic or a huge allocation): a dimension
//! product that overflows or needs more bytes than the element holds, nesting deeper than
//! [`MAX_DEPTH`], a decompressed element larger than [`MAX_DECOMPRESSED`] bytes, or more than
//! [`MAX_DECOMPRESSED`] decompressed bytes in one file.

use std::io::Read;
use std::path::Path;

pub mod write;

/// Length of the header (descriptive text, subsystem offset, version, endian indicator).
pub const HEADER_LEN: usize = 128;
/// Largest decompressed `miCOMPRESSED` element, and largest total per file (bytes, 1 GiB).
pub const MAX_DECOMPRESSED: u64 = 1 << 30;
/// Deepest nesting of structs and cells inside a variable.
pub const MAX_DEPTH: usize = 32;
/// How a MAT file's header text begins.
pub const MAGIC: &[u8] = b"MATLAB";
/// Header text of a v7.3 (HDF5) file.
const V73_TEXT: &[u8] = b"MATLAB 7.3 MAT-file";
/// The version field of a level-5 file.
const VERSION_5: u16 = 0x0100;

/// Data types of the element tags.
const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT16: u32 = 3;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_SINGLE: u32 = 7;
const MI_DOUBLE: u32 = 9;
const MI_INT64: u32 = 12;
const MI_UINT64: u32 = 13;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const MI_UTF8: u32 = 16;
const MI_UTF16: u32 = 17;
const MI_UTF32: u32 = 18;

/// Array flag bits (first word of the array-flags sub-element).
const FLAG_COMPLEX: u32 = 0x0800;
const FLAG_LOGICAL: u32 = 0x0200;

/// Why a MAT file cannot be read or used; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum MatError {
    /// The file cannot be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file as given.
        file: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// No level-5 MAT header (shorter than 128 bytes, no "MATLAB" text, bad version or
    /// endian indicator).
    #[error("{file}: not a MATLAB level-5 MAT file ({reason})")]
    NotMat {
        /// The file as given.
        file: String,
        /// What the header lacks.
        reason: String,
    },
    /// A v7.3 MAT file (HDF5), which this reader does not read.
    #[error("{file}: MATLAB 7.3 MAT-file (HDF5): not read; save it in MATLAB with save(FILE, ..., '-v7') (or '-v6')")]
    V73 {
        /// The file as given.
        file: String,
    },
    /// A malformed element: truncated, a size beyond the bytes present, an unknown data type,
    /// a nesting or decompression bound crossed.
    #[error("{file}: variable \"{var}\": {reason}")]
    Format {
        /// The file as given.
        file: String,
        /// The variable path (`results.CL_a`, `c{2}`, `s(3).x`; `#N` before its name is read).
        var: String,
        /// What is wrong.
        reason: String,
    },
    /// A variable of a kind this reader keeps aside (sparse, complex, object, function
    /// handle), asked for.
    #[error("{file}: variable \"{var}\": {what} arrays are not read")]
    Unsupported {
        /// The file as given.
        file: String,
        /// The variable path.
        var: String,
        /// The kind ("sparse", "complex double", "object", "function handle").
        what: String,
    },
    /// A variable or field asked for is not in the file.
    #[error("{file}: no variable \"{var}\" (the file has: {})", present.join(", "))]
    Missing {
        /// The file as given.
        file: String,
        /// The variable path asked for.
        var: String,
        /// The names at that level.
        present: Vec<String>,
    },
    /// A variable of another class or shape than the use needs.
    #[error("{file}: variable \"{var}\": expected {expected}, found {found}")]
    WrongType {
        /// The file as given.
        file: String,
        /// The variable path.
        var: String,
        /// What the use needs ("a real scalar", "a char array").
        expected: String,
        /// What the file holds ("struct 1x2").
        found: String,
    },
}

/// The numeric classes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NumClass {
    /// double
    Double,
    /// single
    Single,
    /// int8
    Int8,
    /// uint8
    Uint8,
    /// int16
    Int16,
    /// uint16
    Uint16,
    /// int32
    Int32,
    /// uint32
    Uint32,
    /// int64
    Int64,
    /// uint64
    Uint64,
    /// logical (stored as uint8 with the logical flag)
    Logical,
}

impl NumClass {
    fn from_code(code: u8) -> Option<NumClass> {
        Some(match code {
            6 => NumClass::Double,
            7 => NumClass::Single,
            8 => NumClass::Int8,
            9 => NumClass::Uint8,
            10 => NumClass::Int16,
            11 => NumClass::Uint16,
            12 => NumClass::Int32,
            13 => NumClass::Uint32,
            14 => NumClass::Int64,
            15 => NumClass::Uint64,
            _ => return None,
        })
    }

    /// MATLAB's name of the class.
    pub fn name(self) -> &'static str {
        match self {
            NumClass::Double => "double",
            NumClass::Single => "single",
            NumClass::Int8 => "int8",
            NumClass::Uint8 => "uint8",
            NumClass::Int16 => "int16",
            NumClass::Uint16 => "uint16",
            NumClass::Int32 => "int32",
            NumClass::Uint32 => "uint32",
            NumClass::Int64 => "int64",
            NumClass::Uint64 => "uint64",
            NumClass::Logical => "logical",
        }
    }
}

/// One MATLAB array; every array is column-major with its dimensions (at least 2).
#[derive(Debug, Clone, PartialEq)]
pub enum MatValue {
    /// A real numeric or logical array, values as f64.
    Numeric {
        /// The MATLAB class.
        class: NumClass,
        /// Dimensions.
        dims: Vec<usize>,
        /// The values, column-major.
        data: Vec<f64>,
    },
    /// A char array, one UTF-16 code unit (or decoded character) per element.
    Char {
        /// Dimensions.
        dims: Vec<usize>,
        /// The characters, column-major.
        chars: Vec<char>,
    },
    /// A struct or struct array.
    Struct {
        /// Dimensions.
        dims: Vec<usize>,
        /// Field names in file order.
        fields: Vec<String>,
        /// Per element (column-major), the values of each field in `fields` order.
        elems: Vec<Vec<MatValue>>,
    },
    /// A cell array.
    Cell {
        /// Dimensions.
        dims: Vec<usize>,
        /// The cells, column-major.
        elems: Vec<MatValue>,
    },
    /// An array this reader keeps aside.
    Unsupported {
        /// Dimensions.
        dims: Vec<usize>,
        /// Its kind ("sparse", "complex double", "object", "function handle", "opaque").
        what: String,
    },
}

/// One top-level variable.
#[derive(Debug, Clone, PartialEq)]
pub struct MatVar {
    /// The variable's name.
    pub name: String,
    /// Its value.
    pub value: MatValue,
}

/// A MAT file, read.
#[derive(Debug, Clone)]
pub struct MatFile {
    /// The file as given.
    pub file: String,
    /// The header's descriptive text (trailing blanks and NULs removed).
    pub header: String,
    /// True when the file is big-endian (`MI`).
    pub big_endian: bool,
    /// The variables in file order.
    pub vars: Vec<MatVar>,
    /// Variables or parts kept aside (sparse, complex, objects, function handles).
    pub warnings: Vec<String>,
}

/// Does the file start like a MAT file (its header text begins with "MATLAB")?
pub fn is_mat(path: &Path) -> bool {
    let mut head = [0u8; 6];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok()
        && head == MAGIC
}

impl MatValue {
    /// Dimensions of the array.
    pub fn dims(&self) -> &[usize] {
        match self {
            MatValue::Numeric { dims, .. }
            | MatValue::Char { dims, .. }
            | MatValue::Struct { dims, .. }
            | MatValue::Cell { dims, .. }
            | MatValue::Unsupported { dims, .. } => dims,
        }
    }

    /// MATLAB's class name ("double", "char", "struct", "cell", or the kind kept aside).
    pub fn class_name(&self) -> &str {
        match self {
            MatValue::Numeric { class, .. } => class.name(),
            MatValue::Char { .. } => "char",
            MatValue::Struct { .. } => "struct",
            MatValue::Cell { .. } => "cell",
            MatValue::Unsupported { what, .. } => what,
        }
    }

    /// "double 3x4", "struct 1x1".
    pub fn describe(&self) -> String {
        format!("{} {}", self.class_name(), dims_text(self.dims()))
    }

    /// The values of a numeric array.
    pub fn numbers(&self) -> Option<&[f64]> {
        match self {
            MatValue::Numeric { data, .. } => Some(data),
            _ => None,
        }
    }

    /// The value of a 1x1 numeric array.
    pub fn scalar(&self) -> Option<f64> {
        match self.numbers() {
            Some([x]) => Some(*x),
            _ => None,
        }
    }

    /// Field `name` of a 1x1 struct.
    pub fn field(&self, name: &str) -> Option<&MatValue> {
        match self {
            MatValue::Struct { fields, elems, .. } if elems.len() == 1 => {
                fields.iter().position(|f| f == name).map(|k| &elems[0][k])
            }
            _ => None,
        }
    }

    /// The rows of a char array as strings (trailing blanks removed): a row vector is one
    /// string, an n x k char matrix n strings.
    pub fn char_rows(&self) -> Option<Vec<String>> {
        let MatValue::Char { dims, chars } = self else {
            return None;
        };
        let rows = dims.first().copied().unwrap_or(0);
        if rows == 0 || chars.is_empty() {
            return Some(Vec::new());
        }
        let cols = chars.len() / rows;
        Some(
            (0..rows)
                .map(|i| {
                    let s: String = (0..cols).map(|j| chars[i + j * rows]).collect();
                    s.trim_end_matches([' ', '\0']).to_string()
                })
                .collect(),
        )
    }
}

/// "3x4", "1x1x2".
pub fn dims_text(dims: &[usize]) -> String {
    dims.iter()
        .map(usize::to_string)
        .collect::<Vec<_>>()
        .join("x")
}

impl MatFile {
    /// Reads a MAT file.
    pub fn read(path: &Path) -> Result<MatFile, MatError> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| MatError::Io {
            file: file.clone(),
            source: e,
        })?;
        MatFile::parse(&bytes, &file)
    }

    /// Parses the bytes of a MAT file (`file` names it in errors).
    pub fn parse(bytes: &[u8], file: &str) -> Result<MatFile, MatError> {
        MatFile::parse_limited(bytes, file, MAX_DECOMPRESSED)
    }

    /// As [`MatFile::parse`] with `limit` decompressed bytes per file.
    fn parse_limited(bytes: &[u8], file: &str, limit: u64) -> Result<MatFile, MatError> {
        let big_endian = header(bytes, file)?;
        let text = &bytes[..116];
        let header = String::from_utf8_lossy(text)
            .trim_end_matches([' ', '\0'])
            .to_string();
        let mut p = Parser {
            file,
            be: big_endian,
            inflated: 0,
            limit,
            warnings: Vec::new(),
        };
        let mut vars = Vec::new();
        let mut pos = HEADER_LEN;
        while bytes.len().saturating_sub(pos) >= 8 {
            let at = format!("#{}", vars.len() + 1);
            let (ty, n, data_at) = p.tag(bytes, pos, &at)?;
            let body = p.slice(bytes, data_at, n, &at)?;
            let var = match ty {
                MI_COMPRESSED => {
                    pos = data_at + n;
                    let inner = p.inflate(body, &at)?;
                    p.top_matrix(&inner, &at)?
                }
                MI_MATRIX => {
                    pos = padded(data_at + n);
                    Some(p.matrix(body, &at, 0, true)?)
                }
                0 if n == 0 => {
                    pos = data_at;
                    None
                }
                _ => {
                    pos = padded(data_at + n);
                    p.warnings.push(format!(
                        "{file}: element {at}: data type {ty} at the top level skipped"
                    ));
                    None
                }
            };
            if let Some(v) = var {
                vars.push(v);
            }
        }
        Ok(MatFile {
            file: file.to_string(),
            header,
            big_endian,
            vars,
            warnings: p.warnings,
        })
    }

    /// The variable named `name`, if the file has it.
    pub fn get(&self, name: &str) -> Option<&MatValue> {
        self.vars.iter().find(|v| v.name == name).map(|v| &v.value)
    }

    /// The variable or struct field at `path` (`results`, `results.CL_a`; fields of 1x1
    /// structs), or an error naming the path and what the level holds; a value kept aside
    /// gives [`MatError::Unsupported`].
    pub fn lookup(&self, path: &str) -> Result<&MatValue, MatError> {
        let mut parts = path.split('.');
        let first = parts.next().unwrap_or("");
        let mut v = self.get(first).ok_or_else(|| MatError::Missing {
            file: self.file.clone(),
            var: path.to_string(),
            present: self.vars.iter().map(|v| v.name.clone()).collect(),
        })?;
        for f in parts {
            v = match v {
                MatValue::Struct { fields, .. } => v.field(f).ok_or_else(|| MatError::Missing {
                    file: self.file.clone(),
                    var: path.to_string(),
                    present: fields.clone(),
                })?,
                other => return Err(self.wrong(path, "a 1x1 struct", other)),
            };
        }
        if let MatValue::Unsupported { what, .. } = v {
            return Err(MatError::Unsupported {
                file: self.file.clone(),
                var: path.to_string(),
                what: what.clone(),
            });
        }
        Ok(v)
    }

    /// The real scalar at `path`.
    pub fn scalar(&self, path: &str) -> Result<f64, MatError> {
        let v = self.lookup(path)?;
        v.scalar()
            .ok_or_else(|| self.wrong(path, "a real numeric scalar", v))
    }

    /// A [`MatError::WrongType`] for `path`.
    pub fn wrong(&self, path: &str, expected: &str, found: &MatValue) -> MatError {
        MatError::WrongType {
            file: self.file.clone(),
            var: path.to_string(),
            expected: expected.to_string(),
            found: found.describe(),
        }
    }

    /// (name, class, dimensions) of every variable, for a listing.
    pub fn listing(&self) -> Vec<(String, String, String)> {
        self.vars
            .iter()
            .map(|v| {
                (
                    v.name.clone(),
                    v.value.class_name().to_string(),
                    dims_text(v.value.dims()),
                )
            })
            .collect()
    }
}

/// The SIDPAC names of a log matrix and its labels.
pub const SIDPAC_DATA: &str = "fdata";
/// See [`SIDPAC_DATA`].
pub const SIDPAC_LABELS: &str = "varlab";

/// The columns of a log held in a MAT file, ready for a column map.
#[derive(Debug, Clone, PartialEq)]
pub struct MatColumns {
    /// Which layout was found ("fdata 500x4 with labels varlab", "3 vectors of 500").
    pub layout: String,
    /// Variables the per-channel layout leaves out (not numeric vectors of the log's length).
    pub left_out: Vec<String>,
    /// Column names: the labels, or the variable names (a column without a label is named
    /// by its position, `#3`).
    pub names: Vec<String>,
    /// The columns, each of the same length.
    pub cols: Vec<Vec<f64>>,
}

impl MatFile {
    /// The log columns of the file: the SIDPAC layout (`fdata`, an n x m numeric matrix, one
    /// column per channel, with `varlab`, an m-row char matrix or m-cell array of labels,
    /// when present), else every numeric vector of the most common length above 1, in file
    /// order (other variables are left out and listed in `left_out`).
    pub fn log_columns(&self) -> Result<MatColumns, MatError> {
        if let Some(v) = self.get(SIDPAC_DATA) {
            return self.sidpac(v);
        }
        let len = |v: &MatValue| match v {
            MatValue::Numeric { dims, data, .. } if dims.len() == 2 && dims.contains(&1) => {
                Some(data.len())
            }
            _ => None,
        };
        let mut counts: Vec<(usize, usize)> = Vec::new();
        for n in self.vars.iter().filter_map(|v| len(&v.value)) {
            match counts.iter_mut().find(|c| c.0 == n) {
                Some(c) => c.1 += 1,
                None => counts.push((n, 1)),
            }
        }
        let best = counts
            .iter()
            .filter(|c| c.0 > 1)
            .max_by_key(|c| (c.1, c.0))
            .map(|c| c.0)
            .ok_or_else(|| MatError::WrongType {
                file: self.file.clone(),
                var: "(file)".into(),
                expected: "a log: fdata (with varlab), or numeric vectors of one length".into(),
                found: self.listing_text(),
            })?;
        let (mut names, mut cols, mut left) = (Vec::new(), Vec::new(), Vec::new());
        for v in &self.vars {
            match (len(&v.value), v.value.numbers()) {
                (Some(n), Some(d)) if n == best => {
                    names.push(v.name.clone());
                    cols.push(d.to_vec());
                }
                _ => left.push(v.name.clone()),
            }
        }
        Ok(MatColumns {
            layout: format!("{} vectors of {best}", names.len()),
            left_out: left,
            names,
            cols,
        })
    }

    fn sidpac(&self, v: &MatValue) -> Result<MatColumns, MatError> {
        let (dims, data) = match v {
            MatValue::Numeric { dims, data, .. } if dims.len() == 2 => (dims, data),
            other => return Err(self.wrong(SIDPAC_DATA, "a numeric n x m matrix", other)),
        };
        let (n, m) = (dims[0], dims[1]);
        let cols: Vec<Vec<f64>> = (0..m).map(|j| data[j * n..(j + 1) * n].to_vec()).collect();
        let mut names: Vec<String> = (1..=m).map(|k| format!("#{k}")).collect();
        let mut layout = format!("{SIDPAC_DATA} {n}x{m}");
        if let Some(l) = self.get(SIDPAC_LABELS) {
            let labels = self.labels(l)?;
            if labels.len() != m {
                return Err(self.wrong(
                    SIDPAC_LABELS,
                    &format!("{m} labels (one per column of {SIDPAC_DATA})"),
                    l,
                ));
            }
            for (k, lab) in labels.into_iter().enumerate() {
                if !lab.is_empty() {
                    names[k] = lab;
                }
            }
            layout += &format!(" with labels {SIDPAC_LABELS}");
        }
        Ok(MatColumns {
            layout,
            left_out: Vec::new(),
            names,
            cols,
        })
    }

    /// Labels, trimmed, from a char matrix (one per row) or a cell array of char rows.
    fn labels(&self, v: &MatValue) -> Result<Vec<String>, MatError> {
        let trimmed = |s: &str| s.trim().to_string();
        match v {
            MatValue::Char { .. } => Ok(v
                .char_rows()
                .unwrap_or_default()
                .iter()
                .map(|s| trimmed(s))
                .collect()),
            MatValue::Cell { elems, .. } => elems
                .iter()
                .map(|e| match e.char_rows().as_deref() {
                    Some([s]) => Ok(trimmed(s)),
                    Some([]) => Ok(String::new()),
                    _ => Err(self.wrong(SIDPAC_LABELS, "a cell array of char rows", v)),
                })
                .collect(),
            other => Err(self.wrong(
                SIDPAC_LABELS,
                "a char matrix or cell array of labels",
                other,
            )),
        }
    }

    /// "x (double 1x1), fdata (double 500x4)": the variables, for messages.
    pub fn listing_text(&self) -> String {
        if self.vars.is_empty() {
            return "no variables".into();
        }
        self.vars
            .iter()
            .map(|v| format!("{} ({})", v.name, v.value.describe()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Checks the header; true for a big-endian file.
fn header(bytes: &[u8], file: &str) -> Result<bool, MatError> {
    let not = |reason: &str| MatError::NotMat {
        file: file.to_string(),
        reason: reason.to_string(),
    };
    if bytes.starts_with(V73_TEXT) {
        return Err(MatError::V73 {
            file: file.to_string(),
        });
    }
    if bytes.len() < HEADER_LEN {
        return Err(not("shorter than the 128-byte header"));
    }
    if !bytes.starts_with(MAGIC) {
        return Err(not("the header text does not begin with \"MATLAB\""));
    }
    let be = match &bytes[126..128] {
        b"IM" => false,
        b"MI" => true,
        _ => return Err(not("endian indicator is neither \"IM\" nor \"MI\"")),
    };
    let v = [bytes[124], bytes[125]];
    let version = if be {
        u16::from_be_bytes(v)
    } else {
        u16::from_le_bytes(v)
    };
    if version != VERSION_5 {
        if version == 0x0200 {
            return Err(MatError::V73 {
                file: file.to_string(),
            });
        }
        return Err(not(&format!("version 0x{version:04x}, expected 0x0100")));
    }
    Ok(be)
}

/// `n` rounded up to a multiple of 8.
fn padded(n: usize) -> usize {
    n.saturating_add(7) & !7
}

/// Bytes per element of a numeric data type.
fn type_size(ty: u32) -> Option<usize> {
    Some(match ty {
        MI_INT8 | MI_UINT8 | MI_UTF8 => 1,
        MI_INT16 | MI_UINT16 | MI_UTF16 => 2,
        MI_INT32 | MI_UINT32 | MI_SINGLE | MI_UTF32 => 4,
        MI_DOUBLE | MI_INT64 | MI_UINT64 => 8,
        _ => return None,
    })
}

/// The reading state: endianness, decompressed bytes so far, warnings.
struct Parser<'f> {
    file: &'f str,
    be: bool,
    inflated: u64,
    limit: u64,
    warnings: Vec<String>,
}

/// One sub-element of a matrix: data type and bytes.
type Element<'a> = (u32, &'a [u8]);

impl Parser<'_> {
    fn err(&self, var: &str, reason: impl Into<String>) -> MatError {
        MatError::Format {
            file: self.file.to_string(),
            var: var.to_string(),
            reason: reason.into(),
        }
    }

    fn u32_at(&self, b: &[u8], at: usize) -> u32 {
        let w = [b[at], b[at + 1], b[at + 2], b[at + 3]];
        if self.be {
            u32::from_be_bytes(w)
        } else {
            u32::from_le_bytes(w)
        }
    }

    /// The tag at `pos`: (data type, byte count, offset of the data). A small data element
    /// (upper 16 bits of the first word non-zero) holds its 1..4 bytes in the tag.
    fn tag(&self, b: &[u8], pos: usize, var: &str) -> Result<(u32, usize, usize), MatError> {
        if b.len().saturating_sub(pos) < 8 {
            return Err(self.err(var, "truncated: an element tag needs 8 bytes"));
        }
        let w = self.u32_at(b, pos);
        if w >> 16 != 0 {
            let n = (w >> 16) as usize;
            if n > 4 {
                return Err(self.err(var, format!("small data element of {n} bytes (at most 4)")));
            }
            return Ok((w & 0xffff, n, pos + 4));
        }
        Ok((w, self.u32_at(b, pos + 4) as usize, pos + 8))
    }

    fn slice<'a>(&self, b: &'a [u8], at: usize, n: usize, var: &str) -> Result<&'a [u8], MatError> {
        at.checked_add(n)
            .and_then(|end| b.get(at..end))
            .ok_or_else(|| {
                self.err(
                    var,
                    format!(
                        "truncated: an element of {n} bytes, {} present",
                        b.len().saturating_sub(at)
                    ),
                )
            })
    }

    /// The sub-elements of a matrix body, in order.
    fn elements<'a>(&self, b: &'a [u8], var: &str) -> Result<Vec<Element<'a>>, MatError> {
        let mut out = Vec::new();
        let mut pos = 0;
        while pos < b.len() {
            let (ty, n, at) = self.tag(b, pos, var)?;
            out.push((ty, self.slice(b, at, n, var)?));
            pos = if at == pos + 4 {
                pos + 8
            } else {
                padded(at + n)
            };
        }
        Ok(out)
    }

    /// Inflates a zlib stream, within the per-element and per-file bounds.
    fn inflate(&mut self, data: &[u8], var: &str) -> Result<Vec<u8>, MatError> {
        let left = self.limit.saturating_sub(self.inflated);
        let mut out = Vec::new();
        let mut z = flate2::read::ZlibDecoder::new(data).take(left + 1);
        if let Err(e) = z.read_to_end(&mut out) {
            if out.len() < 8 {
                return Err(self.err(var, format!("compressed element: {e}")));
            }
            self.warnings.push(format!(
                "{}: variable {var}: compressed element ends early ({e}); its complete part is read",
                self.file
            ));
        }
        if out.len() as u64 > left {
            return Err(self.err(
                var,
                format!(
                    "decompresses to more than {} bytes (the file's limit)",
                    self.limit
                ),
            ));
        }
        self.inflated += out.len() as u64;
        Ok(out)
    }

    /// The one miMATRIX of a decompressed element.
    fn top_matrix(&mut self, inner: &[u8], var: &str) -> Result<Option<MatVar>, MatError> {
        let (ty, n, at) = self.tag(inner, 0, var)?;
        let body = self.slice(inner, at, n, var)?;
        if ty != MI_MATRIX {
            self.warnings.push(format!(
                "{}: element {var}: compressed data type {ty} (not a matrix) skipped",
                self.file
            ));
            return Ok(None);
        }
        self.matrix(body, var, 0, true).map(Some)
    }

    /// A miMATRIX body: flags, dimensions, name, then the class's data.
    fn matrix(&mut self, b: &[u8], var: &str, depth: usize, top: bool) -> Result<MatVar, MatError> {
        if depth > MAX_DEPTH {
            return Err(self.err(var, format!("nested deeper than {MAX_DEPTH} levels")));
        }
        if b.is_empty() {
            let value = MatValue::Numeric {
                class: NumClass::Double,
                dims: vec![0, 0],
                data: vec![],
            };
            return Ok(MatVar {
                name: String::new(),
                value,
            });
        }
        let els = self.elements(b, var)?;
        if els.len() < 3 {
            return Err(self.err(var, "array without flags, dimensions and name"));
        }
        let name = String::from_utf8_lossy(els[2].1).into_owned();
        let var = if top { name.clone() } else { var.to_string() };
        let (flags, _) = self.flags(els[0], &var)?;
        let dims = self.dims(els[1], &var)?;
        let value = self.value(flags, dims, &els[3..], &var, depth)?;
        Ok(MatVar { name, value })
    }

    fn flags(&self, (ty, d): Element, var: &str) -> Result<(u32, u32), MatError> {
        if ty != MI_UINT32 || d.len() < 8 {
            return Err(self.err(var, "array flags are not two uint32 values"));
        }
        Ok((self.u32_at(d, 0), self.u32_at(d, 4)))
    }

    fn dims(&self, (ty, d): Element, var: &str) -> Result<Vec<usize>, MatError> {
        if ty != MI_INT32 || d.len() < 8 || d.len() % 4 != 0 {
            return Err(self.err(var, "dimensions are not two or more int32 values"));
        }
        let dims: Vec<i32> = (0..d.len() / 4)
            .map(|k| self.u32_at(d, 4 * k) as i32)
            .collect();
        if let Some(x) = dims.iter().find(|&&x| x < 0) {
            return Err(self.err(var, format!("negative dimension {x}")));
        }
        let dims: Vec<usize> = dims.iter().map(|&x| x as usize).collect();
        count(&dims).ok_or_else(|| self.err(var, "the dimensions' product overflows"))?;
        Ok(dims)
    }

    /// The array's contents by class.
    fn value(
        &mut self,
        flags: u32,
        dims: Vec<usize>,
        rest: &[Element],
        var: &str,
        depth: usize,
    ) -> Result<MatValue, MatError> {
        let code = (flags & 0xff) as u8;
        let class = NumClass::from_code(code);
        let aside = match (code, class) {
            (3, _) => Some("object".to_string()),
            (5, _) => Some("sparse".to_string()),
            (16, _) => Some("function handle".to_string()),
            (17, _) => Some("opaque".to_string()),
            (_, Some(c)) if flags & FLAG_COMPLEX != 0 => Some(format!("complex {}", c.name())),
            _ => None,
        };
        if let Some(what) = aside {
            self.warnings.push(format!(
                "{}: variable \"{var}\": {what} array kept aside (not read)",
                self.file
            ));
            return Ok(MatValue::Unsupported { dims, what });
        }
        match (code, class) {
            (1, _) => self.cell(dims, rest, var, depth),
            (2, _) => self.structure(dims, rest, var, depth),
            (4, _) => self.chars(dims, rest, var),
            (_, Some(c)) => {
                let class = if flags & FLAG_LOGICAL != 0 {
                    NumClass::Logical
                } else {
                    c
                };
                self.numeric(class, dims, rest, var)
            }
            _ => Err(self.err(var, format!("unknown array class {code}"))),
        }
    }

    fn numeric(
        &self,
        class: NumClass,
        dims: Vec<usize>,
        rest: &[Element],
        var: &str,
    ) -> Result<MatValue, MatError> {
        let n = count(&dims).unwrap_or(usize::MAX);
        let data = match rest.first() {
            None if n == 0 => Vec::new(),
            None => return Err(self.err(var, "numeric array without its real part")),
            Some(&(ty, d)) => self.decode(ty, d, n, var)?,
        };
        Ok(MatValue::Numeric { class, dims, data })
    }

    /// `n` values of data type `ty` from `d`, as f64.
    fn decode(&self, ty: u32, d: &[u8], n: usize, var: &str) -> Result<Vec<f64>, MatError> {
        let size = type_size(ty)
            .filter(|_| !matches!(ty, MI_UTF8 | MI_UTF16 | MI_UTF32))
            .ok_or_else(|| self.err(var, format!("data type {ty} is not numeric")))?;
        if d.len() / size != n {
            return Err(self.err(
                var,
                format!(
                    "dimensions give {n} element(s), the data holds {}",
                    d.len() / size
                ),
            ));
        }
        let be = self.be;
        let out = d
            .chunks_exact(size)
            .map(|c| {
                let mut w = [0u8; 8];
                w[..size].copy_from_slice(c);
                if be {
                    w[..size].reverse();
                }
                match ty {
                    MI_INT8 => w[0] as i8 as f64,
                    MI_UINT8 => w[0] as f64,
                    MI_INT16 => i16::from_le_bytes([w[0], w[1]]) as f64,
                    MI_UINT16 => u16::from_le_bytes([w[0], w[1]]) as f64,
                    MI_INT32 => i32::from_le_bytes([w[0], w[1], w[2], w[3]]) as f64,
                    MI_UINT32 => u32::from_le_bytes([w[0], w[1], w[2], w[3]]) as f64,
                    MI_SINGLE => f32::from_le_bytes([w[0], w[1], w[2], w[3]]) as f64,
                    MI_INT64 => i64::from_le_bytes(w) as f64,
                    MI_UINT64 => u64::from_le_bytes(w) as f64,
                    _ => f64::from_le_bytes(w),
                }
            })
            .collect();
        Ok(out)
    }

    fn chars(&self, dims: Vec<usize>, rest: &[Element], var: &str) -> Result<MatValue, MatError> {
        let n = count(&dims).unwrap_or(usize::MAX);
        let chars: Vec<char> = match rest.first() {
            None if n == 0 => Vec::new(),
            None => return Err(self.err(var, "char array without its data")),
            Some(&(MI_UTF8, d)) => String::from_utf8_lossy(d).chars().collect(),
            Some(&(ty, d)) => {
                let units = self.decode(
                    match ty {
                        MI_UTF16 => MI_UINT16,
                        MI_UTF32 => MI_UINT32,
                        t => t,
                    },
                    d,
                    n,
                    var,
                )?;
                units
                    .iter()
                    .map(|&u| char::from_u32(u as u32).unwrap_or(char::REPLACEMENT_CHARACTER))
                    .collect()
            }
        };
        if chars.len() != n {
            return Err(self.err(
                var,
                format!(
                    "char dimensions give {n} character(s), the data holds {}",
                    chars.len()
                ),
            ));
        }
        Ok(MatValue::Char { dims, chars })
    }

    fn cell(
        &mut self,
        dims: Vec<usize>,
        rest: &[Element],
        var: &str,
        depth: usize,
    ) -> Result<MatValue, MatError> {
        let n = count(&dims).unwrap_or(usize::MAX);
        if rest.len() != n {
            return Err(self.err(
                var,
                format!(
                    "cell dimensions give {n} cell(s), the data holds {}",
                    rest.len()
                ),
            ));
        }
        let mut elems = Vec::with_capacity(n);
        for (k, &(ty, d)) in rest.iter().enumerate() {
            let at = format!("{var}{{{}}}", k + 1);
            if ty != MI_MATRIX {
                return Err(self.err(&at, format!("cell of data type {ty}, not a matrix")));
            }
            elems.push(self.matrix(d, &at, depth + 1, false)?.value);
        }
        Ok(MatValue::Cell { dims, elems })
    }

    fn structure(
        &mut self,
        dims: Vec<usize>,
        rest: &[Element],
        var: &str,
        depth: usize,
    ) -> Result<MatValue, MatError> {
        let fields = self.field_names(rest, var)?;
        let n = count(&dims).unwrap_or(usize::MAX);
        let values = &rest[2..];
        let want = n.checked_mul(fields.len());
        if want != Some(values.len()) {
            return Err(self.err(
                var,
                format!(
                    "struct of {n} element(s) x {} field(s), the data holds {} value(s)",
                    fields.len(),
                    values.len()
                ),
            ));
        }
        let mut elems = Vec::with_capacity(n);
        for e in 0..n {
            let mut row = Vec::with_capacity(fields.len());
            for (f, name) in fields.iter().enumerate() {
                let at = if n == 1 {
                    format!("{var}.{name}")
                } else {
                    format!("{var}({}).{name}", e + 1)
                };
                let (ty, d) = values[e * fields.len() + f];
                if ty != MI_MATRIX {
                    return Err(self.err(&at, format!("field of data type {ty}, not a matrix")));
                }
                row.push(self.matrix(d, &at, depth + 1, false)?.value);
            }
            elems.push(row);
        }
        Ok(MatValue::Struct {
            dims,
            fields,
            elems,
        })
    }

    /// The field-name length and the field names of a struct.
    fn field_names(&self, rest: &[Element], var: &str) -> Result<Vec<String>, MatError> {
        let bad = || self.err(var, "struct without its field-name length and names");
        let (&(ty, d), &(_, names)) = rest.first().zip(rest.get(1)).ok_or_else(bad)?;
        if ty != MI_INT32 || d.len() != 4 {
            return Err(bad());
        }
        let len = self.u32_at(d, 0) as usize;
        if len == 0 && names.is_empty() {
            return Ok(Vec::new());
        }
        if len == 0 || names.len() % len != 0 {
            return Err(self.err(
                var,
                format!(
                    "field names of {} bytes are not a multiple of the length {len}",
                    names.len()
                ),
            ));
        }
        Ok(names
            .chunks_exact(len)
            .map(|c| {
                let end = c.iter().position(|&x| x == 0).unwrap_or(c.len());
                String::from_utf8_lossy(&c[..end]).into_owned()
            })
            .collect())
    }
}

/// The number of elements of `dims`, None on overflow.
fn count(dims: &[usize]) -> Option<usize> {
    dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d))
}

#[cfg(test)]
#[path = "../../tests/common/matw.rs"]
mod matw;

#[cfg(test)]
mod tests {
    use super::matw::{col, mat_file, num, Opts, COMPRESSED, PLAIN, W};
    use super::*;

    fn sample() -> Vec<(&'static str, W)> {
        vec![
            ("x", num(2.5)),
            ("M", W::Num(vec![2, 3], vec![1., 2., 3., 4., 5., 6.])),
            ("k", W::Int(vec![1, 3], vec![-7, 0, 2_000_000_000])),
            ("ok", W::Bool(vec![1, 2], vec![true, false])),
            ("title", W::Str("Cm_q α".into())),
            ("u8", W::Utf8("köln".into())),
            (
                "labs",
                W::Rows(vec!["t".into(), "alpha".into(), "q".into()]),
            ),
            (
                "results",
                W::Struct(vec![
                    ("CL_a".into(), num(5.25)),
                    ("sub".into(), W::Struct(vec![("v".into(), col(&[1., 2.]))])),
                ]),
            ),
            (
                "arr",
                W::StructArray(vec!["a".into()], vec![vec![num(1.)], vec![num(2.)]]),
            ),
            (
                "c",
                W::Cell(
                    vec![1, 3],
                    vec![W::Str("p".into()), num(3.), W::Cell(vec![0, 0], vec![])],
                ),
            ),
        ]
    }

    fn check_sample(m: &MatFile) {
        assert_eq!(m.scalar("x").unwrap(), 2.5);
        assert_eq!(m.get("M").unwrap().dims(), &[2, 3]);
        assert_eq!(m.get("M").unwrap().numbers().unwrap()[4], 5.0);
        assert_eq!(m.get("k").unwrap().numbers().unwrap(), &[-7.0, 0.0, 2e9]);
        assert_eq!(m.get("k").unwrap().class_name(), "int32");
        assert_eq!(m.get("ok").unwrap().describe(), "logical 1x2");
        assert_eq!(m.get("title").unwrap().char_rows().unwrap(), vec!["Cm_q α"]);
        assert_eq!(m.get("u8").unwrap().char_rows().unwrap(), vec!["köln"]);
        assert_eq!(
            m.get("labs").unwrap().char_rows().unwrap(),
            vec!["t", "alpha", "q"]
        );
        assert_eq!(m.scalar("results.CL_a").unwrap(), 5.25);
        assert_eq!(
            m.lookup("results.sub.v").unwrap().numbers().unwrap(),
            &[1.0, 2.0]
        );
        let MatValue::Struct { elems, .. } = m.get("arr").unwrap() else {
            panic!("arr is a struct array")
        };
        assert_eq!(elems[1][0].scalar(), Some(2.0));
        let MatValue::Cell { elems, .. } = m.get("c").unwrap() else {
            panic!("c is a cell")
        };
        assert_eq!(elems[0].char_rows().unwrap(), vec!["p"]);
        assert_eq!(elems[1].scalar(), Some(3.0));
        assert_eq!(elems[2].describe(), "cell 0x0");
        assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    }

    #[test]
    fn every_layout_reads_the_same_values() {
        for compress in [false, true] {
            for big_endian in [false, true] {
                let o = Opts {
                    compress,
                    big_endian,
                };
                let m = MatFile::parse(&mat_file(&sample(), o), "t.mat").unwrap();
                assert_eq!(m.big_endian, big_endian);
                check_sample(&m);
            }
        }
    }

    #[test]
    fn small_data_elements_hold_short_names_and_values() {
        // "x" (1 byte name) and an int32 scalar (4 bytes) use the 4-byte tag.
        let b = mat_file(&[("x", W::Int(vec![1, 1], vec![-3]))], PLAIN);
        // Tag of the name: type 1 (miINT8) in the low half, 1 byte in the high half.
        let name_tag = &b[128 + 8 + 16 + 16..128 + 8 + 16 + 16 + 4];
        assert_eq!(name_tag, &[1, 0, 1, 0]);
        assert_eq!(
            MatFile::parse(&b, "s.mat").unwrap().scalar("x").unwrap(),
            -3.0
        );
    }

    #[test]
    fn errors_name_the_variable_path_and_the_reason() {
        let m = MatFile::parse(&mat_file(&sample(), COMPRESSED), "t.mat").unwrap();
        let e = m.lookup("results.CL_q").unwrap_err().to_string();
        assert!(
            e.contains("t.mat") && e.contains("results.CL_q") && e.contains("CL_a"),
            "{e}"
        );
        let e = m.scalar("M").unwrap_err().to_string();
        assert!(e.contains("\"M\"") && e.contains("double 2x3"), "{e}");
    }

    #[test]
    fn complex_values_are_kept_aside_with_a_warning() {
        let b = mat_file(&[("z", W::Complex(1.0, 2.0)), ("x", num(1.0))], PLAIN);
        let m = MatFile::parse(&b, "z.mat").unwrap();
        assert_eq!(m.scalar("x").unwrap(), 1.0);
        assert!(
            m.warnings[0].contains("\"z\": complex double"),
            "{:?}",
            m.warnings
        );
        let e = m.lookup("z").unwrap_err().to_string();
        assert!(e.contains("complex double arrays are not read"), "{e}");
    }

    #[test]
    fn v73_and_other_files_are_refused_by_name() {
        let mut h = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, HDF5 schema 1.00 .".to_vec();
        h.resize(512, b' ');
        let e = MatFile::parse(&h, "big.mat").unwrap_err().to_string();
        assert!(e.contains("big.mat") && e.contains("'-v7'"), "{e}");
        let e = MatFile::parse(b"t,V\n0,1\n", "x.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a MATLAB level-5 MAT file"), "{e}");
        let mut b = mat_file(&sample(), PLAIN);
        b[126..128].copy_from_slice(b"XX");
        assert!(MatFile::parse(&b, "e.mat").is_err());
    }

    #[test]
    fn truncated_files_give_errors_at_every_length() {
        for o in [PLAIN, COMPRESSED] {
            let b = mat_file(&sample(), o);
            for n in 0..b.len() {
                let _ = MatFile::parse(&b[..n], "cut.mat");
            }
            let e = MatFile::parse(&b[..b.len() - 3], "cut.mat").unwrap_err();
            assert!(e.to_string().contains("cut.mat"), "{e}");
        }
    }

    #[test]
    fn hostile_sizes_are_refused_without_allocating() {
        // Dimensions 65536 x 65536 x 65536 x 65536 overflow; 100000 x 100000 needs 80 GB.
        for dims in [vec![65536, 65536, 65536, 65536], vec![100_000, 100_000]] {
            let b = mat_file(&[("h", W::Num(dims, vec![1.0]))], PLAIN);
            let e = MatFile::parse(&b, "h.mat").unwrap_err().to_string();
            assert!(e.contains("\"h\""), "{e}");
        }
        // A cell claiming a billion cells with a few bytes of data.
        let b = mat_file(
            &[("c", W::Cell(vec![1_000_000_000, 1], vec![num(1.0)]))],
            PLAIN,
        );
        let e = MatFile::parse(&b, "c.mat").unwrap_err().to_string();
        assert!(e.contains("1000000000 cell(s)"), "{e}");
    }

    #[test]
    fn nesting_deeper_than_the_limit_is_refused() {
        let mut v = num(1.0);
        for _ in 0..MAX_DEPTH + 2 {
            v = W::Cell(vec![1, 1], vec![v]);
        }
        let e = MatFile::parse(&mat_file(&[("deep", v)], PLAIN), "d.mat")
            .unwrap_err()
            .to_string();
        assert!(e.contains("nested deeper than 32"), "{e}");
    }

    #[test]
    fn a_decompression_bomb_stops_at_the_limit() {
        use flate2::{write::ZlibEncoder, Compression};
        use std::io::Write;
        let mut z = ZlibEncoder::new(Vec::new(), Compression::best());
        // The bound is the same code path at any size: 64 MiB of zeros against 16 MiB.
        let limit = 16 << 20;
        let zeros = vec![0u8; 1 << 20];
        for _ in 0..64 {
            z.write_all(&zeros).unwrap();
        }
        let c = z.finish().unwrap();
        let mut b = mat_file(&[], PLAIN);
        b.extend_from_slice(&15u32.to_le_bytes());
        b.extend_from_slice(&(c.len() as u32).to_le_bytes());
        b.extend_from_slice(&c);
        let e = MatFile::parse_limited(&b, "bomb.mat", limit)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("decompresses to more than 16777216 bytes"),
            "{e}"
        );
    }
}
