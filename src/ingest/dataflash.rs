//! ArduPilot DataFlash logs: binary `.bin` and text `.log`.
//!
//! A binary log is a sequence of records, each `0xA3 0x95 id` followed by the fields of the
//! format `id` (little-endian, packed). Formats are defined in the log by FMT records (id
//! 128: type u8, length u8 (bytes, header included), name `char[4]`, format `char[16]`,
//! labels `char[64]`); FMTU records give each field's unit and multiplier ids, UNIT and MULT
//! records what the ids mean. A text log has one record per line, comma-separated: `FMT, type,
//! length, name, format, label1, label2, ...` and `NAME, value1, value2, ...`.
//!
//! Values are f64 in the log's units after ArduPilot's scalings: format characters `c C e E`
//! are stored ×100 and `L` in degrees ×1e7 (binary; a text log writes the scaled value); a
//! FMTU multiplier is applied to fields of the other numeric characters (`b B h H i I q Q f
//! d`), for `c C e E L` it repeats the character's own scaling and is not applied again.
//! Times: `TimeUS` (µs) or `TimeMS` (ms; old logs), for old GPS records the `T` field (ms since
//! boot, `TimeMS` being the GPS time of week). Every message of one name and instance (the
//! `I` field, or `C` for the EKF's XKF/NKF cores) becomes a [`Topic`] with microsecond
//! timestamps, as a ULog topic.
//!
//! Bounds: the file is read whole and refused above [`MAX_FILE`]; a record's length comes
//! from its FMT, which is checked against the sizes of its format characters before any
//! record of it is decoded; a record cut off at the end of the file is a warning. Bytes that
//! do not start a record of a known format are skipped up to the next `0xA3 0x95` and counted
//! as a warning.

use super::ulog::Topic;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The two bytes every binary record starts with.
pub const HEAD: [u8; 2] = [0xA3, 0x95];
/// The id of the FMT record, which defines the others.
pub const FMT_ID: u8 = 128;
/// The length of an FMT record (bytes, header included).
const FMT_LENGTH: usize = 89;
/// The header of a record: HEAD and the id (bytes).
const HEADER: usize = 3;
/// Largest log read (bytes, 4 GiB): a larger file is refused before it is read.
pub const MAX_FILE: u64 = 1 << 32;
/// Most warnings of one kind listed one by one.
const SHOWN: usize = 5;

/// Why a DataFlash log cannot be read; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum DataflashError {
    /// The file cannot be read, or is larger than [`MAX_FILE`].
    #[error("{file}: cannot read: {reason}")]
    Read {
        /// The file as given.
        file: String,
        /// The I/O error or the size.
        reason: String,
    },
    /// The file holds no DataFlash record.
    #[error("{file}: not an ArduPilot DataFlash log ({reason})")]
    NotDataflash {
        /// The file as given.
        file: String,
        /// What was looked for.
        reason: String,
    },
    /// A malformed text record (binary corruption is skipped and warned about).
    #[error("{file}: line {line}: {reason}")]
    Bad {
        /// The file as given.
        file: String,
        /// 1-based line of the record.
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

/// One field of a message format.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DfField {
    /// The label (`TimeUS`, `GyrX`).
    pub name: String,
    /// The format character (`Q`, `f`, `c`).
    pub format: char,
    /// The unit FMTU and UNIT give (`rad/s`, `m`), if any.
    pub unit: Option<String>,
    /// The multiplier FMTU and MULT give, if any (applied as the module doc says).
    pub multiplier: Option<f64>,
}

/// A message format from an FMT record.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DfFormat {
    /// The message id (0..255).
    pub id: u8,
    /// The message name (`IMU`, `ATT`).
    pub name: String,
    /// The record length in bytes, header included.
    pub length: usize,
    /// The fields, in record order.
    pub fields: Vec<DfField>,
}

/// A parsed DataFlash log.
#[derive(Debug, Clone, Default)]
pub struct DataFlash {
    /// The file it was read from.
    pub path: PathBuf,
    /// True for a text `.log`, false for a binary `.bin`.
    pub text: bool,
    /// The formats by message name.
    pub formats: BTreeMap<String, DfFormat>,
    /// The timed messages, one topic per name and instance, timestamps in µs.
    pub topics: Vec<Topic>,
    /// Records of messages without a time field, counted by name (PARM, MSG, MODE in old logs).
    pub untimed: BTreeMap<String, usize>,
    /// Parameters (PARM Name, Value), the last value of each.
    pub params: BTreeMap<String, f64>,
    /// Text messages (MSG).
    pub messages: Vec<String>,
    /// Bytes skipped to resynchronise on a corrupt record.
    pub skipped_bytes: usize,
    /// What was odd but not fatal (skipped bytes, a cut-off last record, bad FMT records).
    pub warnings: Vec<String>,
}

/// Size in bytes of a binary field of format character `c`; None for an unknown character.
pub fn field_size(c: char) -> Option<usize> {
    Some(match c {
        'b' | 'B' | 'M' => 1,
        'h' | 'H' | 'c' | 'C' => 2,
        'i' | 'I' | 'f' | 'n' | 'e' | 'E' | 'L' => 4,
        'd' | 'q' | 'Q' => 8,
        'N' => 16,
        'Z' | 'a' => 64,
        _ => return None,
    })
}

/// The scaling a format character itself carries (binary value × this = logged unit).
fn char_scale(c: char) -> f64 {
    match c {
        'c' | 'C' | 'e' | 'E' => 0.01,
        'L' => 1e-7,
        _ => 1.0,
    }
}

/// True for the characters of string and array fields, which become no numeric column.
fn is_text(c: char) -> bool {
    matches!(c, 'n' | 'N' | 'Z' | 'a')
}

/// A numeric field of a binary record (little-endian), before scaling.
fn decode(c: char, b: &[u8]) -> f64 {
    let a = |n: usize| -> [u8; 8] {
        let mut x = [0u8; 8];
        x[..n].copy_from_slice(&b[..n]);
        x
    };
    match c {
        'b' => b[0] as i8 as f64,
        'B' | 'M' => b[0] as f64,
        'h' | 'c' => i16::from_le_bytes([b[0], b[1]]) as f64,
        'H' | 'C' => u16::from_le_bytes([b[0], b[1]]) as f64,
        'i' | 'e' | 'L' => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        'I' | 'E' => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        'f' => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        'd' => f64::from_le_bytes(a(8)),
        'q' => i64::from_le_bytes(a(8)) as f64,
        'Q' => u64::from_le_bytes(a(8)) as f64,
        _ => f64::NAN,
    }
}

/// A NUL-padded string field.
fn cstr(b: &[u8]) -> String {
    let end = b.iter().position(|&x| x == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).trim().to_string()
}

/// Checks a format definition: known characters, one label per character, and (binary) the
/// sizes adding up to the length. Returns the format or why not.
fn make_format(
    id: u8,
    name: &str,
    length: usize,
    chars: &str,
    labels: &str,
    binary: bool,
) -> Result<DfFormat, String> {
    let labels: Vec<&str> = labels
        .split(',')
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let chars: Vec<char> = chars.trim().chars().collect();
    if labels.len() != chars.len() {
        return Err(format!(
            "FMT of {name}: {} format characters but {} labels",
            chars.len(),
            labels.len()
        ));
    }
    let mut size = HEADER;
    for &c in &chars {
        size += field_size(c)
            .ok_or_else(|| format!("FMT of {name}: unknown format character '{c}'"))?;
    }
    if binary && size != length {
        return Err(format!(
            "FMT of {name}: length {length} but its fields take {size} bytes"
        ));
    }
    if name.is_empty() {
        return Err(format!("FMT of id {id}: empty name"));
    }
    Ok(DfFormat {
        id,
        name: name.to_string(),
        length,
        fields: chars
            .iter()
            .zip(&labels)
            .map(|(&c, l)| DfField {
                name: l.to_string(),
                format: c,
                unit: None,
                multiplier: None,
            })
            .collect(),
    })
}

/// The FMT record's own format (it is not defined in the log before it is used).
fn fmt_format() -> DfFormat {
    make_format(
        FMT_ID,
        "FMT",
        FMT_LENGTH,
        "BBnNZ",
        "Type,Length,Name,Format,Columns",
        true,
    )
    .expect("the FMT format is valid")
}

/// The time of a record in µs from its values, if the format has a time field.
fn time_us(f: &DfFormat, vals: &[f64]) -> Option<f64> {
    let idx = |n: &str| f.fields.iter().position(|x| x.name == n);
    if f.name == "GPS" || f.name == "GPS2" {
        if let (Some(i), Some(_)) = (idx("T"), idx("TimeMS")) {
            return Some(vals[i] * 1e3);
        }
    }
    if let Some(i) = idx("TimeUS") {
        return Some(vals[i]);
    }
    idx("TimeMS").map(|i| vals[i] * 1e3)
}

/// The instance of a record: its `I` field, or `C` (EKF core) for XKF/NKF messages.
fn instance(f: &DfFormat, vals: &[f64]) -> u8 {
    let core = f.name.starts_with("XK") || f.name.starts_with("NK");
    let i = f
        .fields
        .iter()
        .position(|x| x.name == "I" || (core && x.name == "C"));
    match i.map(|i| vals[i]) {
        Some(v) if (0.0..=255.0).contains(&v) => v as u8,
        _ => 0,
    }
}

/// Gathers records into topics while the log is read.
#[derive(Default)]
struct Builder {
    df: DataFlash,
    /// name → instance → index into `df.topics`.
    index: BTreeMap<String, BTreeMap<u8, usize>>,
    /// FMTU rows (type id, unit ids, multiplier ids), applied at the end.
    fmtu: Vec<(u8, String, String)>,
    units: BTreeMap<u8, String>,
    mults: BTreeMap<u8, f64>,
    bad_time: usize,
    redefined: usize,
    /// FMT records seen, valid or not.
    fmt_seen: usize,
    bad_fmt: Vec<String>,
}

impl Builder {
    /// One record of format `f`: `vals` per field (NaN for text fields), `strs` the text
    /// fields by label.
    fn record(&mut self, f: &DfFormat, vals: &[f64], strs: &[(usize, String)]) {
        if self.metadata(f, vals, strs) {
            return;
        }
        let Some(t) = time_us(f, vals) else {
            *self.df.untimed.entry(f.name.clone()).or_default() += 1;
            return;
        };
        if !(t.is_finite() && t >= 0.0 && t < u64::MAX as f64) {
            self.bad_time += 1;
            return;
        }
        self.push(f, vals, t as u64);
    }

    /// FMTU, UNIT and MULT records (consumed: true), PARM and MSG (kept as records too).
    fn metadata(&mut self, f: &DfFormat, vals: &[f64], strs: &[(usize, String)]) -> bool {
        let s = |label: &str| {
            let i = f.fields.iter().position(|x| x.name == label)?;
            strs.iter().find(|(k, _)| *k == i).map(|(_, v)| v.clone())
        };
        let v = |label: &str| {
            f.fields
                .iter()
                .position(|x| x.name == label)
                .map(|i| vals[i])
        };
        match f.name.as_str() {
            "FMTU" => {
                if let (Some(t), Some(u), Some(m)) = (v("FmtType"), s("UnitIds"), s("MultIds")) {
                    self.fmtu.push((t as u8, u, m));
                }
                return true;
            }
            "UNIT" => {
                if let (Some(id), Some(l)) = (v("Id"), s("Label")) {
                    self.units.insert(id as u8, l);
                }
                return true;
            }
            "MULT" => {
                if let (Some(id), Some(m)) = (v("Id"), v("Mult")) {
                    self.mults.insert(id as u8, m);
                }
                return true;
            }
            "PARM" => {
                if let (Some(n), Some(x)) = (s("Name"), v("Value")) {
                    self.df.params.insert(n, x);
                }
            }
            "MSG" => {
                if let Some(m) = s("Message") {
                    self.df.messages.push(m);
                }
            }
            _ => {}
        }
        false
    }

    /// A timed record (time `t` µs) onto the topic of its message and instance.
    fn push(&mut self, f: &DfFormat, vals: &[f64], t: u64) {
        let inst = instance(f, vals);
        let numeric: Vec<f64> = f
            .fields
            .iter()
            .zip(vals)
            .filter(|(x, _)| !is_text(x.format))
            .map(|(_, &x)| if x.is_finite() { x } else { f64::NAN })
            .collect();
        let k = match self.index.get(f.name.as_str()).and_then(|m| m.get(&inst)) {
            Some(&k) => k,
            None => {
                self.df.topics.push(Topic {
                    name: f.name.clone(),
                    multi_id: inst,
                    timestamp: Vec::new(),
                    fields: f
                        .fields
                        .iter()
                        .filter(|x| !is_text(x.format))
                        .map(|x| (x.name.clone(), Vec::new()))
                        .collect(),
                });
                let k = self.df.topics.len() - 1;
                self.index
                    .entry(f.name.clone())
                    .or_default()
                    .insert(inst, k);
                k
            }
        };
        let topic = &mut self.df.topics[k];
        if topic.fields.len() != numeric.len() {
            // A message redefined by a later FMT with other fields: its records are skipped.
            self.redefined += 1;
            return;
        }
        topic.timestamp.push(t);
        for ((_, col), x) in topic.fields.iter_mut().zip(numeric) {
            col.push(x);
        }
    }

    /// Units and multipliers onto the formats, the multipliers onto the values, warnings.
    fn finish(mut self) -> DataFlash {
        for (id, u, m) in std::mem::take(&mut self.fmtu) {
            let Some(f) = self.df.formats.values_mut().find(|f| f.id == id) else {
                continue;
            };
            for (k, fl) in f.fields.iter_mut().enumerate() {
                if let Some(uid) = u.as_bytes().get(k) {
                    fl.unit = self.units.get(uid).cloned().filter(|s| !s.is_empty());
                }
                if let Some(mid) = m.as_bytes().get(k) {
                    fl.multiplier = self.mults.get(mid).copied().filter(|x| x.is_finite());
                }
            }
        }
        for t in &mut self.df.topics {
            let Some(f) = self.df.formats.get(&t.name) else {
                continue;
            };
            for (name, col) in &mut t.fields {
                let fl = f.fields.iter().find(|x| &x.name == name);
                let m = fl
                    .filter(|x| char_scale(x.format) == 1.0 && !x.name.starts_with("Time"))
                    .and_then(|x| x.multiplier)
                    .filter(|&m| m != 0.0 && m != 1.0);
                if let Some(m) = m {
                    col.iter_mut().for_each(|x| *x *= m);
                }
            }
        }
        let file = self.df.path.display().to_string();
        if self.bad_time > 0 {
            self.df.warnings.push(format!(
                "{file}: {} record(s) with a negative or non-finite time left out",
                self.bad_time
            ));
        }
        if self.redefined > 0 {
            self.df.warnings.push(format!(
                "{file}: {} record(s) of messages redefined with other fields skipped",
                self.redefined
            ));
        }
        if !self.bad_fmt.is_empty() {
            let n = self.bad_fmt.len();
            self.bad_fmt.truncate(SHOWN);
            self.df.warnings.push(format!(
                "{file}: {n} FMT record(s) refused, their messages skipped ({}{})",
                self.bad_fmt.join("; "),
                if n > SHOWN { "; ..." } else { "" }
            ));
        }
        self.df
    }
}

impl DataFlash {
    /// Reads a DataFlash log, binary or text by its content (a binary log starts with
    /// [`HEAD`]); see [`DataFlash::parse`].
    pub fn read(path: &Path) -> Result<DataFlash, DataflashError> {
        let _task = crate::progress::reading(path);
        let file = path.display().to_string();
        let err = |reason: String| DataflashError::Read {
            file: file.clone(),
            reason,
        };
        let size = std::fs::metadata(path)
            .map_err(|e| err(e.to_string()))?
            .len();
        if size > MAX_FILE {
            return Err(err(format!(
                "{size} bytes, more than the {MAX_FILE} a DataFlash log is read up to"
            )));
        }
        let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
        DataFlash::parse(&bytes, path)
    }

    /// Parses the bytes of a log (`path` names it in errors): binary when they start with
    /// [`HEAD`], text otherwise. Errors when no record is found, or on a malformed text line;
    /// binary corruption is skipped and warned about.
    pub fn parse(bytes: &[u8], path: &Path) -> Result<DataFlash, DataflashError> {
        let mut b = Builder::default();
        b.df.path = path.to_path_buf();
        if bytes.starts_with(&HEAD) {
            parse_binary(bytes, &mut b);
        } else {
            b.df.text = true;
            parse_text(bytes, &mut b)?;
        }
        if b.fmt_seen == 0 {
            return Err(DataflashError::NotDataflash {
                file: path.display().to_string(),
                reason: "no FMT record found".into(),
            });
        }
        Ok(b.finish())
    }

    /// The topic of message `name`, instance `instance`.
    pub fn topic(&self, name: &str, instance: u8) -> Option<&Topic> {
        self.topics
            .iter()
            .find(|t| t.name == name && t.multi_id == instance)
    }
}

/// Is this file a DataFlash log: a binary one by [`HEAD`] followed by the FMT id, a text one
/// by a first record line starting `FMT,`.
pub fn is_dataflash(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 512];
    let Ok(n) = std::fs::File::open(path).and_then(|mut f| f.read(&mut head)) else {
        return false;
    };
    let head = &head[..n];
    if head.len() >= HEADER && head[..2] == HEAD && head[2] == FMT_ID {
        return true;
    }
    let text = String::from_utf8_lossy(head);
    text.trim_start_matches('\u{feff}')
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .take(3)
        .any(|l| l.starts_with("FMT,"))
}

/// The offset of the next [`HEAD`] at or after `from` (or the end).
fn next_head(bytes: &[u8], from: usize) -> usize {
    bytes[from.min(bytes.len())..]
        .windows(2)
        .position(|w| w == HEAD)
        .map_or(bytes.len(), |p| from + p)
}

/// Records of a binary log into `b`.
fn parse_binary(bytes: &[u8], b: &mut Builder) {
    let file = b.df.path.display().to_string();
    let mut by_id: BTreeMap<u8, DfFormat> = BTreeMap::new();
    by_id.insert(FMT_ID, fmt_format());
    let mut pos = 0usize;
    let mut skips: Vec<(usize, usize)> = Vec::new();
    while pos + HEADER <= bytes.len() {
        let known = bytes[pos..pos + 2] == HEAD && by_id.contains_key(&bytes[pos + 2]);
        if !known {
            let next = next_head(bytes, pos + 1);
            skips.push((pos, next - pos));
            pos = next;
            continue;
        }
        let f = &by_id[&bytes[pos + 2]];
        let length = f.length;
        if pos + length > bytes.len() {
            b.df.warnings.push(format!(
                "{file}: byte {pos}: the last record ({}) is cut off ({} of {length} bytes)",
                f.name,
                bytes.len() - pos,
            ));
            break;
        }
        let (vals, strs) = decode_record(f, &bytes[pos + HEADER..pos + length]);
        if f.id == FMT_ID {
            binary_fmt(&vals, &strs, pos, b, &mut by_id);
        } else {
            b.record(f, &vals, &strs);
        }
        pos += length;
    }
    if !skips.is_empty() {
        let total: usize = skips.iter().map(|s| s.1).sum();
        b.df.skipped_bytes = total;
        let shown: Vec<String> = skips
            .iter()
            .take(SHOWN)
            .map(|(o, n)| format!("{n} at byte {o}"))
            .collect();
        b.df.warnings.push(format!(
            "{file}: {total} byte(s) not starting a record of a known format skipped to the next 0xA3 0x95 ({}{})",
            shown.join(", "),
            if skips.len() > SHOWN { ", ..." } else { "" }
        ));
    }
}

/// The values (scaled by the format characters) and text fields of a binary record body.
fn decode_record(f: &DfFormat, body: &[u8]) -> (Vec<f64>, Vec<(usize, String)>) {
    let mut vals = Vec::with_capacity(f.fields.len());
    let mut strs = Vec::new();
    let mut o = 0usize;
    for (k, fl) in f.fields.iter().enumerate() {
        let n = field_size(fl.format).expect("checked when the format was read");
        let b = &body[o..o + n];
        if is_text(fl.format) {
            vals.push(f64::NAN);
            if fl.format != 'a' {
                strs.push((k, cstr(b)));
            }
        } else {
            vals.push(decode(fl.format, b) * char_scale(fl.format));
        }
        o += n;
    }
    (vals, strs)
}

/// A binary FMT record: the format it defines, checked, into `by_id` and the log's formats.
fn binary_fmt(
    vals: &[f64],
    strs: &[(usize, String)],
    pos: usize,
    b: &mut Builder,
    by_id: &mut BTreeMap<u8, DfFormat>,
) {
    let s = |k: usize| {
        strs.iter()
            .find(|(i, _)| *i == k)
            .map_or(String::new(), |(_, v)| v.clone())
    };
    b.fmt_seen += 1;
    let (id, length) = (vals[0] as u8, vals[1] as usize);
    let name = s(2);
    if id == FMT_ID || name == "FMT" {
        // The FMT of FMT: its own layout is known (old logs give it four labels).
        return;
    }
    match make_format(id, &name, length, &s(3), &s(4), true) {
        Ok(f) => {
            b.df.formats.insert(f.name.clone(), f.clone());
            by_id.insert(id, f);
        }
        Err(e) => b.bad_fmt.push(format!("byte {pos}: {e}")),
    }
}

/// Records of a text log into `b`.
fn parse_text(bytes: &[u8], b: &mut Builder) -> Result<(), DataflashError> {
    let file = b.df.path.display().to_string();
    let text = String::from_utf8_lossy(bytes);
    let text = text.trim_start_matches('\u{feff}');
    let mut unparsed = (0usize, None::<(usize, String)>);
    for (k, line) in text.lines().enumerate() {
        let lineno = k + 1;
        let parts: Vec<&str> = line.split(',').map(str::trim).collect();
        if parts.len() < 2 || parts[0].is_empty() {
            continue;
        }
        if parts[0] == "FMT" {
            text_fmt(&parts, lineno, b, &file)?;
            continue;
        }
        let Some(f) = b.df.formats.get(parts[0]).cloned() else {
            continue;
        };
        text_record(&f, &parts[1..], lineno, b, &mut unparsed);
    }
    if let (n, Some((line, what))) = unparsed {
        b.df.warnings.push(format!(
            "{file}: {n} value(s) that are not numbers read as NaN (first at line {line}: {what})"
        ));
    }
    Ok(())
}

/// A text FMT line: `FMT, type, length, name, format, labels...`.
fn text_fmt(
    parts: &[&str],
    line: usize,
    b: &mut Builder,
    file: &str,
) -> Result<(), DataflashError> {
    let bad = |reason: String| DataflashError::Bad {
        file: file.to_string(),
        line,
        reason,
    };
    if parts.len() < 5 {
        return Err(bad(
            "FMT line needs type, length, name and format fields".into()
        ));
    }
    let id: u8 = parts[1]
        .parse()
        .map_err(|_| bad(format!("FMT type \"{}\" is not 0..255", parts[1])))?;
    let length: usize = parts[2]
        .parse()
        .map_err(|_| bad(format!("FMT length \"{}\" is not a number", parts[2])))?;
    b.fmt_seen += 1;
    if parts[3] == "FMT" {
        // The FMT of FMT: its own layout is known (old logs give it four labels).
        return Ok(());
    }
    match make_format(id, parts[3], length, parts[4], &parts[5..].join(","), false) {
        Ok(f) => {
            b.df.formats.insert(f.name.clone(), f);
        }
        Err(e) => b.bad_fmt.push(format!("line {line}: {e}")),
    }
    Ok(())
}

/// A text data line of format `f` (`vals` after the name). A last string field takes the
/// rest of the line (a message may hold commas); a line with too few values is skipped and
/// counted with the unparsed values.
fn text_record(
    f: &DfFormat,
    vals: &[&str],
    line: usize,
    b: &mut Builder,
    unparsed: &mut (usize, Option<(usize, String)>),
) {
    let n = f.fields.len();
    if vals.len() < n {
        unparsed.0 += 1;
        unparsed.1.get_or_insert((
            line,
            format!("{} has {} values, its FMT {n}", f.name, vals.len()),
        ));
        return;
    }
    let mut nums = Vec::with_capacity(n);
    let mut strs = Vec::new();
    for (k, fl) in f.fields.iter().enumerate() {
        let s = if k + 1 == n && is_text(fl.format) {
            vals[k..].join(",")
        } else {
            vals[k].to_string()
        };
        if is_text(fl.format) {
            nums.push(f64::NAN);
            strs.push((k, s));
        } else {
            let id_char = matches!(f.name.as_str(), "UNIT" | "MULT") && fl.name == "Id";
            match s.parse::<f64>() {
                // UNIT and MULT ids are characters (`s`, `-`, `0`), written as such.
                _ if id_char && s.chars().count() == 1 => nums.push(s.as_bytes()[0] as f64),
                Ok(x) => nums.push(x),
                Err(_) => {
                    nums.push(f64::NAN);
                    unparsed.0 += 1;
                    unparsed
                        .1
                        .get_or_insert((line, format!("{}.{} = \"{s}\"", f.name, fl.name)));
                }
            }
        }
    }
    b.record(f, &nums, &strs);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fmt_record(id: u8, name: &str, chars: &str, labels: &str) -> Vec<u8> {
        let len: usize = HEADER + chars.chars().map(|c| field_size(c).unwrap()).sum::<usize>();
        let mut r = vec![0xA3, 0x95, FMT_ID, id, len as u8];
        let pad = |s: &str, n: usize| {
            let mut v = s.as_bytes().to_vec();
            v.resize(n, 0);
            v
        };
        r.extend(pad(name, 4));
        r.extend(pad(chars, 16));
        r.extend(pad(labels, 64));
        r
    }

    #[test]
    fn binary_records_decode_with_scalings_and_resync() {
        let mut b = fmt_record(200, "ATT", "QcL", "TimeUS,Roll,Lat");
        for (k, garbage) in [(0u64, false), (1, true), (2, false)] {
            if garbage {
                b.extend([1, 2, 3, 0xA3]);
            }
            b.extend([0xA3, 0x95, 200]);
            b.extend((1_000_000 + k * 10_000).to_le_bytes());
            b.extend((-1234i16 + k as i16).to_le_bytes());
            b.extend(473_977_000i32.to_le_bytes());
        }
        b.extend([0xA3, 0x95, 200, 1]);
        let df = DataFlash::parse(&b, Path::new("t.bin")).unwrap();
        let t = df.topic("ATT", 0).unwrap();
        assert_eq!(t.timestamp, vec![1_000_000, 1_010_000, 1_020_000]);
        assert_eq!(t.field("Roll").unwrap(), &[-12.34, -12.33, -12.32]);
        assert!((t.field("Lat").unwrap()[0] - 47.3977).abs() < 1e-12);
        assert_eq!(df.skipped_bytes, 4);
        assert!(
            df.warnings.iter().any(|w| w.contains("cut off")),
            "{:?}",
            df.warnings
        );
        assert!(
            df.warnings.iter().any(|w| w.contains("4 at byte")),
            "{:?}",
            df.warnings
        );
    }

    #[test]
    fn a_format_whose_length_disagrees_is_refused_and_its_records_skipped() {
        let mut b = fmt_record(201, "BAD", "Qf", "TimeUS,X");
        b[4] = 40;
        b.extend([0xA3, 0x95, 201, 0, 0]);
        let df = DataFlash::parse(&b, Path::new("t.bin")).unwrap();
        assert!(df.topic("BAD", 0).is_none());
        assert!(df
            .warnings
            .iter()
            .any(|w| w.contains("length 40 but its fields take 15")));
        assert_eq!(df.skipped_bytes, 5);
    }

    #[test]
    fn text_logs_read_old_time_fields_and_refuse_bad_fmt_lines() {
        let text = "FMT, 1, 19, ATT, IccccCC, TimeMS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw\n\
                    FMT, 130, 45, GPS, BIHBcLLeeEefI, Status,TimeMS,Week,NSats,HDop,Lat,Lng,RelAlt,Alt,Spd,GCrs,VZ,T\n\
                    ATT, 95891, 0.00, -0.25, 0.00, 0.26, 189.54, 189.54\n\
                    GPS, 3, 56674000, 1777, 12, 1.32, 14.1105766, 100.6191906, -0.06, -2.50, 2.48, 287.33, -1.2, 95901\n";
        let df = DataFlash::parse(text.as_bytes(), Path::new("t.log")).unwrap();
        assert!(df.text);
        let a = df.topic("ATT", 0).unwrap();
        assert_eq!(a.timestamp, vec![95_891_000]);
        assert_eq!(a.field("Roll").unwrap(), &[-0.25]);
        assert_eq!(df.topic("GPS", 0).unwrap().timestamp, vec![95_901_000]);
        // A byte-order mark and CRLF line ends are no part of the records.
        let crlf = format!("\u{feff}{}", text.replace('\n', "\r\n"));
        let df2 = DataFlash::parse(crlf.as_bytes(), Path::new("t.log")).unwrap();
        assert_eq!(
            df2.topic("ATT", 0).unwrap().field("Yaw").unwrap(),
            &[189.54]
        );
        let e = DataFlash::parse(b"FMT, x, 3, A, B, C\n", Path::new("t.log"))
            .unwrap_err()
            .to_string();
        assert_eq!(e, "t.log: line 1: FMT type \"x\" is not 0..255");
        let e = DataFlash::parse(b"hello\n", Path::new("t.log"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("not an ArduPilot DataFlash log"), "{e}");
    }
}
