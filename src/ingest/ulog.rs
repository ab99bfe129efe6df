//! A reader for PX4 ULog (.ulg) files, written from the published file-format description
//! (docs.px4.io, "ULog File Format"): a 16-byte header (magic, version, start time in µs),
//! then a stream of messages `uint16 size, uint8 type, payload`, little-endian:
//! definitions ('B' flag bits, 'F' formats, 'I'/'M' info, 'P' parameters, 'Q' defaults) and,
//! from the first 'A' (add logged message) on, data ('D' data, 'L'/'C' log text, 'O'
//! dropout, 'S' sync, 'R' remove, and further 'I'/'M'/'P').
//!
//! Every logged topic instance becomes a [`Topic`]: its `timestamp` field (µs) and one f64
//! column per numeric leaf field, arrays and nested formats flattened as `q[0]`,
//! `esc[1].rpm`. `_padding` fields are skipped; a trailing padding field may be missing
//! from a data message (the logger drops it). `char` fields are not kept as columns.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The first bytes of every ULog file ("ULog", then the version byte and magic).
pub const MAGIC: [u8; 7] = [0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35];
const SYNC: [u8; 8] = [0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12];
/// Longest message body (its size is a uint16): no format or array can be longer, so a
/// definition claiming more is refused before anything is allocated for it.
const MAX_MESSAGE: usize = u16::MAX as usize;

/// Why a ULog file cannot be read; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum UlogError {
    /// The file cannot be read.
    #[error("{file}: cannot read: {reason}")]
    Read {
        /// The file as given.
        file: String,
        /// The I/O error.
        reason: String,
    },
    /// The file is shorter than the 16-byte header or does not start with [`MAGIC`].
    #[error("{file}: not a ULog file ({reason})")]
    NotUlog {
        /// The file as given.
        file: String,
        /// What is wrong with the header.
        reason: String,
    },
    /// A malformed message: too short, an undecodable format, a subscription to an unknown
    /// format or one without a timestamp, unknown incompatible flag bits.
    #[error("{file}: byte {offset}: {reason}")]
    Bad {
        /// The file as given.
        file: String,
        /// Byte offset of the message's header in the file.
        offset: usize,
        /// What is wrong.
        reason: String,
    },
}

/// The base types of ULog fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaseType {
    /// `int8_t`.
    I8,
    /// `uint8_t`.
    U8,
    /// `int16_t`.
    I16,
    /// `uint16_t`.
    U16,
    /// `int32_t`.
    I32,
    /// `uint32_t`.
    U32,
    /// `int64_t`.
    I64,
    /// `uint64_t`.
    U64,
    /// `float` (IEEE 754 single).
    F32,
    /// `double`.
    F64,
    /// `bool` (one byte, non-zero is true).
    Bool,
    /// `char` (one byte; arrays of it are strings).
    Char,
}

impl BaseType {
    fn parse(s: &str) -> Option<BaseType> {
        Some(match s {
            "int8_t" => BaseType::I8,
            "uint8_t" => BaseType::U8,
            "int16_t" => BaseType::I16,
            "uint16_t" => BaseType::U16,
            "int32_t" => BaseType::I32,
            "uint32_t" => BaseType::U32,
            "int64_t" => BaseType::I64,
            "uint64_t" => BaseType::U64,
            "float" => BaseType::F32,
            "double" => BaseType::F64,
            "bool" => BaseType::Bool,
            "char" => BaseType::Char,
            _ => return None,
        })
    }

    /// Size of one value in bytes.
    pub fn size(self) -> usize {
        match self {
            BaseType::I8 | BaseType::U8 | BaseType::Bool | BaseType::Char => 1,
            BaseType::I16 | BaseType::U16 => 2,
            BaseType::I32 | BaseType::U32 | BaseType::F32 => 4,
            BaseType::I64 | BaseType::U64 | BaseType::F64 => 8,
        }
    }

    /// The value at the start of `b` (which holds at least `size()` bytes).
    fn read(self, b: &[u8]) -> f64 {
        match self {
            BaseType::I8 => b[0] as i8 as f64,
            BaseType::U8 | BaseType::Char => b[0] as f64,
            BaseType::Bool => (b[0] != 0) as u8 as f64,
            BaseType::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            BaseType::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            BaseType::I32 => i32::from_le_bytes(b[..4].try_into().unwrap_or_default()) as f64,
            BaseType::U32 => u32::from_le_bytes(b[..4].try_into().unwrap_or_default()) as f64,
            BaseType::F32 => f32::from_le_bytes(b[..4].try_into().unwrap_or_default()) as f64,
            BaseType::I64 => i64::from_le_bytes(b[..8].try_into().unwrap_or_default()) as f64,
            BaseType::U64 => u64::from_le_bytes(b[..8].try_into().unwrap_or_default()) as f64,
            BaseType::F64 => f64::from_le_bytes(b[..8].try_into().unwrap_or_default()),
        }
    }
}

/// A field type: a base type or a nested format, optionally an array.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FieldType {
    /// One of the base types.
    Base(BaseType),
    /// Another format, by name, whose fields are flattened in place (`esc[1].rpm`).
    Nested(String),
}

/// One field of a format definition, `type[n] name`.
#[derive(Debug, Clone)]
pub struct Field {
    /// Its type.
    pub ty: FieldType,
    /// Array length `n`, None for a single value.
    pub array: Option<usize>,
    /// The field name (`timestamp`, `q`, `_padding0`).
    pub name: String,
}

/// A format ('F' message): name and fields in order.
#[derive(Debug, Clone)]
pub struct Format {
    /// The message name (`vehicle_attitude`).
    pub name: String,
    /// Its fields in file order (which is their byte order in a data message).
    pub fields: Vec<Field>,
}

/// A value of an info or parameter message.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// An integer type (a `uint64_t` above i64::MAX wraps).
    Int(i64),
    /// `float` or `double`.
    Float(f64),
    /// `bool`.
    Bool(bool),
    /// A `char` array, as text (invalid UTF-8 replaced).
    Str(String),
    /// Arrays of numbers and other types.
    Numbers(Vec<f64>),
}

impl Value {
    /// The value as a number (a bool as 0 or 1); None for text and arrays.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Int(i) => Some(*i as f64),
            Value::Float(f) => Some(*f),
            Value::Bool(b) => Some(*b as u8 as f64),
            _ => None,
        }
    }

    /// The text of a `char` array value; None for the others.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Str(s) => Some(s),
            _ => None,
        }
    }
}

/// One logged topic instance (message name and multi_id) with its samples.
#[derive(Debug, Clone)]
pub struct Topic {
    /// The message (format) name.
    pub name: String,
    /// The instance, for topics logged several times (0 for the first).
    pub multi_id: u8,
    /// `timestamp` field of every message (µs).
    pub timestamp: Vec<u64>,
    /// Leaf field names (flattened) and their values, one per message.
    pub fields: Vec<(String, Vec<f64>)>,
}

impl Topic {
    /// Number of messages (samples).
    pub fn len(&self) -> usize {
        self.timestamp.len()
    }

    /// True when the topic was subscribed but never logged.
    pub fn is_empty(&self) -> bool {
        self.timestamp.is_empty()
    }

    /// A field's column by flattened name (`"q[0]"`, `"true_airspeed_m_s"`).
    pub fn field(&self, name: &str) -> Option<&[f64]> {
        self.fields
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }

    /// Timestamps in seconds.
    pub fn t(&self) -> Vec<f64> {
        self.timestamp.iter().map(|&u| u as f64 * 1e-6).collect()
    }
}

/// A text message ('L' or 'C').
#[derive(Debug, Clone)]
pub struct LogText {
    /// Log level as the byte PX4 writes (ASCII '0' emergency .. '7' debug).
    pub level: u8,
    /// The tag of a tagged ('C') message; None for 'L'.
    pub tag: Option<u16>,
    /// Time of the message (µs since boot).
    pub timestamp: u64,
    /// The message text (invalid UTF-8 replaced).
    pub text: String,
}

/// A parsed ULog file.
#[derive(Debug, Clone, Default)]
pub struct ULog {
    /// The file it was read from (named in errors and warnings).
    pub path: PathBuf,
    /// File-format version, the header byte after the magic.
    pub version: u8,
    /// Start of logging (µs), from the header.
    pub start_us: u64,
    /// Compatible flag bits of the 'B' message (all zero without one).
    pub compat_flags: [u8; 8],
    /// Incompatible flag bits of the 'B' message; only bit 0 of byte 0 (appended data) is
    /// known, any other refuses the file.
    pub incompat_flags: [u8; 8],
    /// The format definitions ('F') by message name.
    pub formats: BTreeMap<String, Format>,
    /// 'I' messages (key without the type).
    pub info: BTreeMap<String, Value>,
    /// 'M' messages: each key's list of values, continued parts joined.
    pub info_multiple: BTreeMap<String, Vec<Vec<Value>>>,
    /// Parameters as in the definitions section.
    pub params: BTreeMap<String, Value>,
    /// Parameter changes in the data section: (timestamp of the data message read before
    /// it, µs; name; value).
    pub param_changes: Vec<(u64, String, Value)>,
    /// 'Q' default-parameter messages seen (not interpreted further).
    pub default_params: usize,
    /// Topic instances in order of subscription.
    pub topics: Vec<Topic>,
    /// Logged text messages ('L', 'C') in file order.
    pub log_text: Vec<LogText>,
    /// Dropouts: (timestamp of the data message read before it, µs; duration, ms).
    pub dropouts: Vec<(u64, u16)>,
    /// Number of sync ('S') messages (a wrong sync magic is a warning).
    pub syncs: usize,
    /// Things skipped or repaired while reading (unknown message types, truncated tail...).
    pub warnings: Vec<String>,
}

/// One decoded leaf of a format: flattened name, byte offset, type.
#[derive(Debug, Clone)]
struct Leaf {
    name: String,
    offset: usize,
    ty: BaseType,
}

/// A subscription's decoder.
#[derive(Debug, Clone)]
struct Sub {
    topic: usize,
    leaves: Vec<Leaf>,
    ts_offset: usize,
    /// Bytes needed by the last non-padding field.
    needed: usize,
}

struct Reader {
    file: String,
}

impl Reader {
    fn bad(&self, offset: usize, reason: impl Into<String>) -> UlogError {
        UlogError::Bad {
            file: self.file.clone(),
            offset,
            reason: reason.into(),
        }
    }
}

/// The state of reading one ULog, message by message.
struct Parser {
    u: ULog,
    r: Reader,
    subs: BTreeMap<u16, Sub>,
    topic_index: BTreeMap<(String, u8), usize>,
    /// Byte offsets of appended data (from the flag bits), in order.
    appended: Vec<usize>,
    /// A subscription has been seen: parameters are changes from now on.
    in_data: bool,
    /// Timestamp of the last data message (µs).
    last_ts: u64,
    unknown_types: BTreeMap<u8, usize>,
    unknown_ids: usize,
}

impl Parser {
    /// One message of type `ty` with body `m`, at byte `pos`.
    fn message(&mut self, ty: u8, pos: usize, m: &[u8], first: bool) -> Result<(), UlogError> {
        match ty {
            b'B' => self.flag_bits(pos, m, first)?,
            b'F' => {
                let text = std::str::from_utf8(m)
                    .map_err(|_| self.r.bad(pos, "format definition is not UTF-8"))?;
                let f = parse_format(text).map_err(|e| self.r.bad(pos, e))?;
                self.u.formats.insert(f.name.clone(), f);
            }
            b'I' | b'P' => {
                let (key, value) = parse_kv(m).map_err(|e| self.r.bad(pos, e))?;
                if ty == b'I' {
                    self.u.info.insert(key, value);
                } else if self.in_data {
                    self.u.param_changes.push((self.last_ts, key, value));
                } else {
                    self.u.params.insert(key, value);
                }
            }
            b'M' => self.info_multiple(pos, m)?,
            b'Q' => {
                if m.is_empty() {
                    return Err(self.r.bad(pos, "empty default-parameter message"));
                }
                parse_kv(&m[1..]).map_err(|e| self.r.bad(pos, e))?;
                self.u.default_params += 1;
            }
            b'A' => self.subscribe(pos, m)?,
            b'R' => {
                if m.len() >= 2 {
                    self.subs.remove(&u16::from_le_bytes([m[0], m[1]]));
                }
            }
            b'D' => self.data(pos, m)?,
            b'L' | b'C' => self.log_text(ty, pos, m)?,
            b'S' => {
                if m.len() < 8 || m[..8] != SYNC {
                    self.u
                        .warnings
                        .push(format!("sync message at byte {pos} has a wrong magic"));
                }
                self.u.syncs += 1;
            }
            b'O' => {
                if m.len() < 2 {
                    return Err(self.r.bad(pos, "dropout message shorter than 2 bytes"));
                }
                self.u
                    .dropouts
                    .push((self.last_ts, u16::from_le_bytes([m[0], m[1]])));
            }
            other => *self.unknown_types.entry(other).or_default() += 1,
        }
        Ok(())
    }

    /// 'B': the compatibility and incompatibility flags, and the appended-data offsets.
    fn flag_bits(&mut self, pos: usize, m: &[u8], first: bool) -> Result<(), UlogError> {
        let u = &mut self.u;
        if !first {
            u.warnings.push(format!(
                "flag-bits message at byte {pos} is not the first message"
            ));
        }
        if m.len() < 40 {
            return Err(self.r.bad(pos, "flag-bits message shorter than 40 bytes"));
        }
        u.compat_flags.copy_from_slice(&m[..8]);
        u.incompat_flags.copy_from_slice(&m[8..16]);
        let unknown =
            (u.incompat_flags[0] & !1) != 0 || u.incompat_flags[1..].iter().any(|&f| f != 0);
        if unknown {
            return Err(self.r.bad(
                pos,
                format!(
                    "unknown incompatible flag bits {:?}: this ULog version cannot be read safely",
                    u.incompat_flags
                ),
            ));
        }
        if u.incompat_flags[0] & 1 != 0 {
            for k in 0..3 {
                let o = 16 + 8 * k;
                let off = u64::from_le_bytes(m[o..o + 8].try_into().unwrap_or_default()) as usize;
                if off > 0 {
                    self.appended.push(off);
                }
            }
            self.appended.sort_unstable();
        }
        Ok(())
    }

    /// 'M': an info-multiple value, continued parts joined.
    fn info_multiple(&mut self, pos: usize, m: &[u8]) -> Result<(), UlogError> {
        if m.is_empty() {
            return Err(self.r.bad(pos, "empty info-multiple message"));
        }
        let continued = m[0] != 0;
        let (key, value) = parse_kv(&m[1..]).map_err(|e| self.r.bad(pos, e))?;
        let list = self.u.info_multiple.entry(key).or_default();
        match (continued, list.last_mut()) {
            (true, Some(last)) => last.push(value),
            _ => list.push(vec![value]),
        }
        Ok(())
    }

    /// 'A': a subscription, with the decoder of its format; a topic instance seen again keeps
    /// its columns.
    fn subscribe(&mut self, pos: usize, m: &[u8]) -> Result<(), UlogError> {
        self.in_data = true;
        if m.len() < 3 {
            return Err(self.r.bad(pos, "add-logged message shorter than 3 bytes"));
        }
        let multi_id = m[0];
        let msg_id = u16::from_le_bytes([m[1], m[2]]);
        let name = String::from_utf8_lossy(&m[3..]).to_string();
        let (leaves, _size, ts, needed) = layout(&self.u.formats, &name)
            .map_err(|e| self.r.bad(pos, format!("subscription to \"{name}\": {e}")))?;
        let ts_offset = ts.ok_or_else(|| {
            self.r.bad(
                pos,
                format!("format \"{name}\" has no uint64_t timestamp field"),
            )
        })?;
        let key = (name.clone(), multi_id);
        let topic = match self.topic_index.get(&key) {
            Some(&i) => i,
            None => {
                self.u.topics.push(Topic {
                    name: name.clone(),
                    multi_id,
                    timestamp: Vec::new(),
                    fields: leaves
                        .iter()
                        .map(|l| (l.name.clone(), Vec::new()))
                        .collect(),
                });
                self.topic_index.insert(key, self.u.topics.len() - 1);
                self.u.topics.len() - 1
            }
        };
        self.subs.insert(
            msg_id,
            Sub {
                topic,
                leaves,
                ts_offset,
                needed,
            },
        );
        Ok(())
    }

    /// 'D': one sample of a subscribed topic.
    fn data(&mut self, pos: usize, m: &[u8]) -> Result<(), UlogError> {
        if m.len() < 2 {
            return Err(self.r.bad(pos, "data message shorter than 2 bytes"));
        }
        let msg_id = u16::from_le_bytes([m[0], m[1]]);
        let d = &m[2..];
        let Some(s) = self.subs.get(&msg_id) else {
            self.unknown_ids += 1;
            return Ok(());
        };
        if d.len() < s.needed {
            return Err(self.r.bad(
                pos,
                format!(
                    "data of \"{}\" has {} bytes, its format needs {}",
                    self.u.topics[s.topic].name,
                    d.len(),
                    s.needed
                ),
            ));
        }
        let t = &mut self.u.topics[s.topic];
        let ts = u64::from_le_bytes(
            d[s.ts_offset..s.ts_offset + 8]
                .try_into()
                .unwrap_or_default(),
        );
        t.timestamp.push(ts);
        self.last_ts = ts;
        for (leaf, (_, col)) in s.leaves.iter().zip(t.fields.iter_mut()) {
            col.push(leaf.ty.read(&d[leaf.offset..]));
        }
        Ok(())
    }

    /// 'L' or 'C' (tagged): a logged text message.
    fn log_text(&mut self, ty: u8, pos: usize, m: &[u8]) -> Result<(), UlogError> {
        let tagged = ty == b'C';
        let head = if tagged { 11 } else { 9 };
        if m.len() < head {
            return Err(self.r.bad(pos, "logging message too short"));
        }
        let level = m[0];
        let (tag, o) = if tagged {
            (Some(u16::from_le_bytes([m[1], m[2]])), 3)
        } else {
            (None, 1)
        };
        let timestamp = u64::from_le_bytes(m[o..o + 8].try_into().unwrap_or_default());
        self.u.log_text.push(LogText {
            level,
            tag,
            timestamp,
            text: String::from_utf8_lossy(&m[head..]).to_string(),
        });
        Ok(())
    }

    /// The parsed log, with warnings for what was skipped.
    fn finish(mut self) -> ULog {
        for (t, n) in std::mem::take(&mut self.unknown_types) {
            self.u
                .warnings
                .push(format!("{n} message(s) of unknown type 0x{t:02x} skipped"));
        }
        if self.unknown_ids > 0 {
            self.u.warnings.push(format!(
                "{} data message(s) with an unsubscribed msg_id skipped",
                self.unknown_ids
            ));
        }
        self.u
    }
}

impl ULog {
    /// Reads and parses a `.ulg` file; see [`ULog::parse`] for what is an error and what a
    /// warning.
    pub fn read(path: &Path) -> Result<ULog, UlogError> {
        let _task = crate::progress::reading(path);
        let bytes = std::fs::read(path).map_err(|e| UlogError::Read {
            file: path.display().to_string(),
            reason: e.to_string(),
        })?;
        ULog::parse(&bytes, path)
    }

    /// Parses the bytes of a ULog file (`path` names it in errors). Errors on a bad header or
    /// a malformed message; a log cut off inside a message, trailing bytes, unknown message
    /// types and data for unsubscribed ids are warnings.
    pub fn parse(bytes: &[u8], path: &Path) -> Result<ULog, UlogError> {
        let r = Reader {
            file: path.display().to_string(),
        };
        if bytes.len() < 16 || bytes[..7] != MAGIC {
            return Err(UlogError::NotUlog {
                file: r.file.clone(),
                reason: "the first 7 bytes are not the ULog magic 55 4c 6f 67 01 12 35".into(),
            });
        }
        let mut p = Parser {
            u: ULog {
                path: path.to_path_buf(),
                version: bytes[7],
                start_us: u64::from_le_bytes(bytes[8..16].try_into().unwrap_or_default()),
                ..ULog::default()
            },
            r,
            subs: BTreeMap::new(),
            topic_index: BTreeMap::new(),
            appended: Vec::new(),
            in_data: false,
            last_ts: 0,
            unknown_types: BTreeMap::new(),
            unknown_ids: 0,
        };
        let mut pos = 16usize;
        let mut first = true;
        while pos + 3 <= bytes.len() {
            let size = u16::from_le_bytes([bytes[pos], bytes[pos + 1]]) as usize;
            let ty = bytes[pos + 2];
            let start = pos + 3;
            let end = start + size;
            // Appended data: a message that would run over the next appended offset is cut
            // off by the append; reading continues at the offset.
            if let Some(&off) = p.appended.first() {
                if end > off && pos < off {
                    p.u.warnings.push(format!(
                        "message at byte {pos} cut by appended data at byte {off}; skipped"
                    ));
                    pos = off;
                    p.appended.remove(0);
                    continue;
                }
                if pos >= off {
                    p.appended.remove(0);
                }
            }
            if end > bytes.len() {
                p.u.warnings.push(format!(
                    "file ends inside a '{}' message at byte {pos} (log cut off); {} byte(s) ignored",
                    ty as char,
                    bytes.len() - pos
                ));
                break;
            }
            p.message(ty, pos, &bytes[start..end], first)?;
            first = false;
            pos = end;
        }
        if pos < bytes.len() && pos + 3 > bytes.len() {
            p.u.warnings.push(format!(
                "{} trailing byte(s) after the last message ignored",
                bytes.len() - pos
            ));
        }
        Ok(p.finish())
    }

    /// A topic instance by name and multi_id.
    pub fn topic(&self, name: &str, multi_id: u8) -> Option<&Topic> {
        self.topics
            .iter()
            .find(|t| t.name == name && t.multi_id == multi_id)
    }

    /// A parameter's numeric value (as in the definitions section).
    pub fn param(&self, name: &str) -> Option<f64> {
        self.params.get(name).and_then(Value::as_f64)
    }

    /// Topic names (each once) in subscription order.
    pub fn topic_names(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for t in &self.topics {
            if !out.contains(&t.name.as_str()) {
                out.push(&t.name);
            }
        }
        out
    }
}

/// Parses "name:type field;type[n] field;...".
fn parse_format(text: &str) -> Result<Format, String> {
    let (name, rest) = text
        .split_once(':')
        .ok_or_else(|| format!("format \"{text}\" has no ':'"))?;
    let mut fields = Vec::new();
    for f in rest.split(';').map(str::trim).filter(|f| !f.is_empty()) {
        let (ty, fname) = f
            .split_once(' ')
            .ok_or_else(|| format!("format \"{name}\": field \"{f}\" is not \"type name\""))?;
        let (base, array) = match ty.split_once('[') {
            Some((b, n)) => {
                let n: usize = n
                    .strip_suffix(']')
                    .and_then(|n| n.parse().ok())
                    .ok_or_else(|| format!("format \"{name}\": bad array type \"{ty}\""))?;
                if n > MAX_MESSAGE {
                    return Err(format!(
                        "format \"{name}\": array type \"{ty}\" is longer than a ULog message ({MAX_MESSAGE} bytes) can hold"
                    ));
                }
                (b, Some(n))
            }
            None => (ty, None),
        };
        let ty = match BaseType::parse(base) {
            Some(b) => FieldType::Base(b),
            None => FieldType::Nested(base.to_string()),
        };
        fields.push(Field {
            ty,
            array,
            name: fname.trim().to_string(),
        });
    }
    Ok(Format {
        name: name.to_string(),
        fields,
    })
}

/// Parses the key/value of an 'I', 'P' (or 'M'/'Q' after their first byte): uint8 key_len,
/// key "type name", value.
fn parse_kv(m: &[u8]) -> Result<(String, Value), String> {
    let kl = *m.first().ok_or("empty key/value message")? as usize;
    if m.len() < 1 + kl {
        return Err("key longer than the message".into());
    }
    let key = std::str::from_utf8(&m[1..1 + kl]).map_err(|_| "key is not UTF-8")?;
    let (ty, name) = key
        .split_once(' ')
        .ok_or_else(|| format!("key \"{key}\" is not \"type name\""))?;
    let v = &m[1 + kl..];
    let (base, array) = match ty.split_once('[') {
        Some((b, n)) => (b, n.strip_suffix(']').and_then(|n| n.parse::<usize>().ok())),
        None => (ty, None),
    };
    let value = match (BaseType::parse(base), array) {
        (Some(BaseType::Char), _) => Value::Str(String::from_utf8_lossy(v).to_string()),
        (Some(b), None) => {
            if v.len() < b.size() {
                return Err(format!("value of \"{name}\" shorter than its type {ty}"));
            }
            match b {
                BaseType::F32 | BaseType::F64 => Value::Float(b.read(v)),
                BaseType::Bool => Value::Bool(v[0] != 0),
                BaseType::U64 => {
                    Value::Int(u64::from_le_bytes(v[..8].try_into().unwrap_or_default()) as i64)
                }
                BaseType::I64 => {
                    Value::Int(i64::from_le_bytes(v[..8].try_into().unwrap_or_default()))
                }
                _ => Value::Int(b.read(v) as i64),
            }
        }
        (Some(b), Some(n)) => {
            if n.checked_mul(b.size()).is_none_or(|need| v.len() < need) {
                return Err(format!("value of \"{name}\" shorter than its type {ty}"));
            }
            Value::Numbers((0..n).map(|i| b.read(&v[i * b.size()..])).collect())
        }
        (None, _) => Value::Numbers(Vec::new()),
    };
    Ok((name.to_string(), value))
}

/// The leaves of a format (flattened, padding and char skipped), its size, the offset of
/// its top-level `timestamp`, and the bytes needed up to the last non-padding field.
fn layout(
    formats: &BTreeMap<String, Format>,
    name: &str,
) -> Result<(Vec<Leaf>, usize, Option<usize>, usize), String> {
    let total = format_size(formats, name, 0)?;
    if total > MAX_MESSAGE {
        return Err(format!(
            "format \"{name}\" is {total} bytes, more than a ULog message ({MAX_MESSAGE} bytes) can hold"
        ));
    }
    let mut leaves = Vec::new();
    let size = flatten(formats, name, "", 0, &mut leaves, 0)?;
    let f = &formats[name];
    let mut off = 0;
    let mut ts = None;
    let mut needed = 0;
    for fld in &f.fields {
        let n = field_size(formats, fld, 0)?;
        if fld.name == "timestamp"
            && fld.ty == FieldType::Base(BaseType::U64)
            && fld.array.is_none()
        {
            ts = Some(off);
        }
        off += n;
        if !fld.name.starts_with("_padding") {
            needed = off;
        }
    }
    Ok((leaves, size, ts, needed))
}

fn field_size(
    formats: &BTreeMap<String, Format>,
    f: &Field,
    depth: usize,
) -> Result<usize, String> {
    let one = match &f.ty {
        FieldType::Base(b) => b.size(),
        FieldType::Nested(n) => match format_size(formats, n, depth + 1)? {
            0 => {
                return Err(format!(
                    "format \"{n}\" of field \"{}\" has no fields",
                    f.name
                ))
            }
            size => size,
        },
    };
    one.checked_mul(f.array.unwrap_or(1))
        .ok_or_else(|| format!("field \"{}\": size overflows", f.name))
}

fn format_size(
    formats: &BTreeMap<String, Format>,
    name: &str,
    depth: usize,
) -> Result<usize, String> {
    if depth > 16 {
        return Err(format!("formats nested too deep at \"{name}\" (a cycle?)"));
    }
    let f = formats
        .get(name)
        .ok_or_else(|| format!("no format definition for \"{name}\""))?;
    let mut s = 0usize;
    for fld in &f.fields {
        s = s
            .checked_add(field_size(formats, fld, depth)?)
            .ok_or_else(|| format!("format \"{name}\": size overflows"))?;
    }
    Ok(s)
}

/// Appends the leaves of format `name` at `base` with `prefix`; returns its size.
fn flatten(
    formats: &BTreeMap<String, Format>,
    name: &str,
    prefix: &str,
    base: usize,
    out: &mut Vec<Leaf>,
    depth: usize,
) -> Result<usize, String> {
    if depth > 16 {
        return Err(format!("formats nested too deep at \"{name}\" (a cycle?)"));
    }
    let f = formats
        .get(name)
        .ok_or_else(|| format!("no format definition for \"{name}\""))?;
    let mut off = base;
    for fld in &f.fields {
        let n = fld.array.unwrap_or(1);
        let skip = fld.name.starts_with("_padding");
        for i in 0..n {
            let label = match fld.array {
                Some(_) => format!("{prefix}{}[{i}]", fld.name),
                None => format!("{prefix}{}", fld.name),
            };
            match &fld.ty {
                FieldType::Base(b) => {
                    if !skip && *b != BaseType::Char {
                        out.push(Leaf {
                            name: label,
                            offset: off,
                            ty: *b,
                        });
                    }
                    off += b.size();
                }
                FieldType::Nested(inner) => {
                    if skip {
                        off += format_size(formats, inner, depth + 1)?;
                    } else {
                        off += flatten(formats, inner, &format!("{label}."), off, out, depth + 1)?;
                    }
                }
            }
        }
    }
    Ok(off - base)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(ty: u8, payload: &[u8]) -> Vec<u8> {
        let mut v = (payload.len() as u16).to_le_bytes().to_vec();
        v.push(ty);
        v.extend_from_slice(payload);
        v
    }

    fn kv(key: &str, value: &[u8]) -> Vec<u8> {
        let mut v = vec![key.len() as u8];
        v.extend_from_slice(key.as_bytes());
        v.extend_from_slice(value);
        v
    }

    /// A hand-built file: nested format, array, trailing padding dropped from the data,
    /// info, parameter, multi-info, logging, dropout, sync, and a cut-off last message.
    fn sample() -> Vec<u8> {
        let mut f = MAGIC.to_vec();
        f.push(1);
        f.extend_from_slice(&123u64.to_le_bytes());
        let mut b = vec![0u8; 40];
        b[8] = 0;
        f.extend(msg(b'B', &b));
        f.extend(msg(b'F', b"vec3:float x;float y;float z;"));
        f.extend(msg(
            b'F',
            b"test_topic:uint64_t timestamp;vec3[2] v;int16_t k;uint8_t[3] _padding0;float[2] w;uint8_t[4] _padding1;",
        ));
        f.extend(msg(b'I', &kv("char[3] sys_name", b"PX4")));
        f.extend(msg(b'P', &kv("int32_t MAV_TYPE", &1i32.to_le_bytes())));
        f.extend(msg(
            b'P',
            &kv("float FW_AIRSPD_TRIM", &15.5f32.to_le_bytes()),
        ));
        let mut mm = vec![0u8];
        mm.extend(kv("char[2] perf", b"ab"));
        f.extend(msg(b'M', &mm));
        let mut mm = vec![1u8];
        mm.extend(kv("char[2] perf", b"cd"));
        f.extend(msg(b'M', &mm));
        let mut a = vec![1u8];
        a.extend_from_slice(&7u16.to_le_bytes());
        a.extend_from_slice(b"test_topic");
        f.extend(msg(b'A', &a));
        for k in 0..3u64 {
            let mut d = 7u16.to_le_bytes().to_vec();
            d.extend_from_slice(&(1_000_000 + k * 10_000).to_le_bytes());
            for j in 0..6 {
                d.extend_from_slice(&((k * 10 + j) as f32).to_le_bytes());
            }
            d.extend_from_slice(&(-5i16 + k as i16).to_le_bytes());
            d.extend_from_slice(&[9, 9, 9]);
            d.extend_from_slice(&0.25f32.to_le_bytes());
            d.extend_from_slice(&(-0.5f32).to_le_bytes());
            // trailing _padding1 left out, as the logger does
            f.extend(msg(b'D', &d));
        }
        f.extend(msg(b'P', &kv("int32_t MAV_TYPE", &2i32.to_le_bytes())));
        let mut l = vec![6u8];
        l.extend_from_slice(&1_005_000u64.to_le_bytes());
        l.extend_from_slice(b"hello");
        f.extend(msg(b'L', &l));
        f.extend(msg(b'O', &250u16.to_le_bytes()));
        f.extend(msg(b'S', &SYNC));
        // A message cut off by the end of the file.
        let cut = msg(b'D', &[7, 0, 1, 2, 3, 4, 5, 6, 7, 8]);
        f.extend_from_slice(&cut[..6]);
        f
    }

    #[test]
    fn hand_built_file_decodes_field_by_field() {
        let u = ULog::parse(&sample(), Path::new("x.ulg")).unwrap();
        assert_eq!(u.version, 1);
        assert_eq!(u.start_us, 123);
        assert_eq!(u.info["sys_name"], Value::Str("PX4".into()));
        assert_eq!(u.param("MAV_TYPE"), Some(1.0));
        assert_eq!(u.param("FW_AIRSPD_TRIM"), Some(15.5));
        assert_eq!(u.param_changes.len(), 1);
        assert_eq!(u.param_changes[0].0, 1_020_000);
        assert_eq!(
            u.info_multiple["perf"],
            vec![vec![Value::Str("ab".into()), Value::Str("cd".into())]]
        );
        let t = u.topic("test_topic", 1).unwrap();
        assert_eq!(t.timestamp, vec![1_000_000, 1_010_000, 1_020_000]);
        let names: Vec<&str> = t.fields.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "timestamp",
                "v[0].x",
                "v[0].y",
                "v[0].z",
                "v[1].x",
                "v[1].y",
                "v[1].z",
                "k",
                "w[0]",
                "w[1]"
            ]
        );
        assert_eq!(t.field("v[1].y").unwrap(), &[4.0, 14.0, 24.0]);
        assert_eq!(t.field("k").unwrap(), &[-5.0, -4.0, -3.0]);
        assert_eq!(t.field("w[1]").unwrap(), &[-0.5; 3]);
        assert_eq!(u.log_text[0].text, "hello");
        assert_eq!(u.dropouts, vec![(1_020_000, 250)]);
        assert_eq!(u.syncs, 1);
        assert!(
            u.warnings.iter().any(|w| w.contains("file ends inside")),
            "{:?}",
            u.warnings
        );
    }

    #[test]
    fn appended_data_and_resubscription() {
        let mut f = MAGIC.to_vec();
        f.push(1);
        f.extend_from_slice(&0u64.to_le_bytes());
        let b_at = f.len();
        let mut b = vec![0u8; 40];
        b[8] = 1; // incompat bit 0: data appended
        f.extend(msg(b'B', &b));
        f.extend(msg(b'F', b"t:uint64_t timestamp;float x;"));
        let add = |id: u16| {
            let mut a = vec![0u8];
            a.extend_from_slice(&id.to_le_bytes());
            a.extend_from_slice(b"t");
            msg(b'A', &a)
        };
        let data = |id: u16, ts: u64, x: f32| {
            let mut d = id.to_le_bytes().to_vec();
            d.extend_from_slice(&ts.to_le_bytes());
            d.extend_from_slice(&x.to_le_bytes());
            msg(b'D', &d)
        };
        f.extend(add(3));
        f.extend(data(3, 100, 1.0));
        // Unsubscribe, then subscribe again under another id: same topic instance.
        f.extend(msg(b'R', &3u16.to_le_bytes()));
        f.extend(add(4));
        f.extend(data(4, 200, 2.0));
        // A message cut off where the appended data starts.
        f.extend_from_slice(&data(4, 300, 3.0)[..7]);
        let off = f.len() as u64;
        f[b_at + 3 + 16..b_at + 3 + 24].copy_from_slice(&off.to_le_bytes());
        f.extend(data(4, 400, 4.0));
        let u = ULog::parse(&f, Path::new("a.ulg")).unwrap();
        let t = u.topic("t", 0).unwrap();
        assert_eq!(u.topics.len(), 1);
        assert_eq!(t.timestamp, vec![100, 200, 400]);
        assert_eq!(t.field("x").unwrap(), &[1.0, 2.0, 4.0]);
        assert!(
            u.warnings
                .iter()
                .any(|w| w.contains("cut by appended data")),
            "{:?}",
            u.warnings
        );
    }

    #[test]
    fn bad_files_are_refused_with_the_byte_and_reason() {
        let e = ULog::parse(b"not a ulog file at all", Path::new("x.ulg")).unwrap_err();
        assert!(e.to_string().contains("x.ulg") && e.to_string().contains("magic"));
        // Unknown incompatible flag.
        let mut f = sample();
        f[16 + 3 + 8] = 0b10;
        let e = ULog::parse(&f, Path::new("x.ulg")).unwrap_err().to_string();
        assert!(e.contains("byte 16") && e.contains("incompatible"), "{e}");
        // Subscription to an undefined format.
        let mut f = MAGIC.to_vec();
        f.push(1);
        f.extend_from_slice(&0u64.to_le_bytes());
        let mut a = vec![0u8, 1, 0];
        a.extend_from_slice(b"nothing");
        f.extend(msg(b'A', &a));
        let e = ULog::parse(&f, Path::new("y.ulg")).unwrap_err().to_string();
        assert!(e.contains("y.ulg") && e.contains("\"nothing\""), "{e}");
    }

    /// A header, format definitions, and a subscription to `name`.
    fn subscribed(formats: &[&[u8]], name: &[u8]) -> Vec<u8> {
        let mut f = MAGIC.to_vec();
        f.push(1);
        f.extend_from_slice(&0u64.to_le_bytes());
        for fmt in formats {
            f.extend(msg(b'F', fmt));
        }
        let mut a = vec![0u8, 1, 0];
        a.extend_from_slice(name);
        f.extend(msg(b'A', &a));
        f
    }

    fn refused(f: &[u8]) -> String {
        ULog::parse(f, Path::new("big.ulg"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn formats_longer_than_a_message_are_refused_before_decoding() {
        // From fuzzing the sample log: an array length of i64::MAX made the decoder loop for
        // ever (and a product overflow in the size).
        let huge: &[u8] = b"t:uint64_t timestamp;float[9223372036854775807] q;";
        let e = refused(&subscribed(&[huge], b"t"));
        assert!(
            e.contains("big.ulg") && e.contains("float[9223372036854775807]"),
            "{e}"
        );
        // Nested arrays, each short, multiplying past a message.
        let nested: [&[u8]; 2] = [b"v:float[1000] x;", b"t:uint64_t timestamp;v[1000] w;"];
        let e = refused(&subscribed(&nested, b"t"));
        assert!(e.contains("4000008 bytes") && e.contains("65535"), "{e}");
        // Arrays of an empty format: zero bytes, so the size bound alone would not bound the
        // number of elements decoded.
        let empty: [&[u8]; 2] = [b"e:", b"t:uint64_t timestamp;e[60000] w;"];
        let e = refused(&subscribed(&empty, b"t"));
        assert!(e.contains("\"e\" of field \"w\" has no fields"), "{e}");
    }

    #[test]
    fn an_info_array_length_overflowing_the_size_is_refused() {
        let mut f = MAGIC.to_vec();
        f.push(1);
        f.extend_from_slice(&0u64.to_le_bytes());
        f.extend(msg(b'I', &kv("float[4611686018427387904] x", &[0; 8])));
        assert!(refused(&f).contains("shorter than its type"));
    }
}
