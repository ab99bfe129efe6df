//! Mutation fuzzing of every file reader mavid has. Each reader's real sample files (the
//! repository's examples, flight logs, tunnel sweeps, importer samples) are mutated by a
//! seeded deterministic generator (bit flips, deleted, inserted and duplicated byte spans,
//! truncation, numbers replaced by NaN/inf/huge/empty strings, swapped and junk lines, ULog
//! messages edited in place) and read again. Every case must end in a value or an error:
//! a panic or a case running longer than `CASE_TIME_LIMIT` fails the test, naming the case
//! and saving its input for reproduction.
//!
//! `MAVID_FUZZ_CASES=N` sets the cases per reader (default `CASES_PER_READER`).

mod common;

use common::dataflash::{self, SERVO_MAP as DF_SERVO_MAP};
use common::SAMPLE_SERVO_MAP;
use flate2::{read::GzDecoder, write::GzEncoder, Compression};
use mavid::closed_loop::{Gains, Mission};
use mavid::controls::ControlSchedule;
use mavid::fit::{fit_files, fits_file, FitOptions};
use mavid::ingest::mass::{self, Frame, Products};
use mavid::ingest::ulog::ULog;
use mavid::ingest::{
    avl, avl_input, dataflash_flight_log, load_log_detailed, read_mapped_csv, tornado,
    ulog_flight_log, AngleUnit, ColumnMap, ControlMap, DataFlash, LoadOptions, LogSpec, ServoMap,
    UlogOptions,
};
use mavid::linear::check::read_spec;
use mavid::linear::modes::{analyze, parse_matrix_csv, Scales};
use mavid::model::Regressor;
use mavid::pipeline::Project;
use std::io::{Read, Write};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

/// Cases per reader in a plain `cargo test` (`MAVID_FUZZ_CASES` overrides it).
const CASES_PER_READER: usize = 300;
/// A case running longer than this counts as a hang.
const CASE_TIME_LIMIT: Duration = Duration::from_secs(20);
/// Each case stacks 1..=MAX_STACK mutations.
const MAX_STACK: usize = 3;
/// Rows kept of a sample flight log (header included), so that a case stays fast.
const CSV_ROWS: usize = 250;

fn cases_per_reader() -> usize {
    std::env::var("MAVID_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(CASES_PER_READER)
}

// ------------------------------------------------------------------ random numbers

/// splitmix64: small, fast, and the same sequence on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in 0..n (0 when n is 0).
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }

    /// A span `start..end` of at most `max` bytes inside `0..len`.
    fn span(&mut self, len: usize, max: usize) -> (usize, usize) {
        let start = self.below(len);
        let n = 1 + self.below(max.min(len - start).max(1));
        (start, (start + n).min(len))
    }

    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// The seed of case `index` of reader `name`: a case is rebuilt from these two alone.
fn case_seed(name: &str, index: usize) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in name.bytes() {
        h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
    }
    h ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

// ------------------------------------------------------------------ mutations

/// Strings a number in a file is replaced by.
const NUMBER_SUBSTITUTES: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "Infinity",
    "1e308",
    "-1e308",
    "1e309",
    "-0",
    "0",
    "-1",
    "1e-320",
    "4294967296",
    "65536",
    "18446744073709551616",
    "9223372036854775807",
    "0x10",
    "1_000",
    "1e",
    "--1",
    ".",
    "",
];

/// Lines inserted as junk.
const JUNK_LINES: &[&str] = &[
    "",
    ",,,,,,,,",
    "\"unterminated",
    "[[[",
    "[a.b.c]",
    "=",
    "a = b = c",
    "# comment",
    "\u{feff}x",
    "\t \t",
    "1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20,21,22,23,24,25,26,27,28,29,30,31,32,33,34,35",
    "% Alpha derivatives:",
    "NaN NaN NaN NaN",
    "CLa = 1e999",
    "\u{0}\u{1}\u{2}",
    "x = [1, 2, [3, [4]]]",
];

/// What a mutation may do; a reader lists the kinds that suit its files.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    BitFlip,
    DeleteSpan,
    InsertBytes,
    DuplicateSpan,
    Truncate,
    ReplaceNumber,
    SwapLines,
    JunkLine,
    DuplicateLine,
    UlogMessageBody,
    UlogMessageSize,
    DataflashRecord,
}

const BYTES: &[Kind] = &[
    Kind::BitFlip,
    Kind::DeleteSpan,
    Kind::InsertBytes,
    Kind::DuplicateSpan,
    Kind::Truncate,
];

const TEXT: &[Kind] = &[
    Kind::BitFlip,
    Kind::DeleteSpan,
    Kind::InsertBytes,
    Kind::DuplicateSpan,
    Kind::Truncate,
    Kind::ReplaceNumber,
    Kind::ReplaceNumber,
    Kind::ReplaceNumber,
    Kind::SwapLines,
    Kind::JunkLine,
    Kind::DuplicateLine,
];

const ULOG: &[Kind] = &[
    Kind::BitFlip,
    Kind::DeleteSpan,
    Kind::InsertBytes,
    Kind::DuplicateSpan,
    Kind::Truncate,
    Kind::UlogMessageBody,
    Kind::UlogMessageBody,
    Kind::UlogMessageBody,
    Kind::UlogMessageSize,
];

/// DataFlash binary logs: byte mutations and records edited in place (ids, FMT lengths and
/// format characters), since those drive the decoder's sizes.
const DATAFLASH: &[Kind] = &[
    Kind::BitFlip,
    Kind::DeleteSpan,
    Kind::InsertBytes,
    Kind::DuplicateSpan,
    Kind::Truncate,
    Kind::DataflashRecord,
    Kind::DataflashRecord,
    Kind::DataflashRecord,
];

/// Mutations of one ULog message body: numbers (array lengths in a format, key lengths)
/// weighted up, since they drive the decoder's sizes.
const ULOG_BODY: &[Kind] = &[
    Kind::BitFlip,
    Kind::DeleteSpan,
    Kind::InsertBytes,
    Kind::DuplicateSpan,
    Kind::Truncate,
    Kind::ReplaceNumber,
    Kind::ReplaceNumber,
    Kind::ReplaceNumber,
    Kind::ReplaceNumber,
    Kind::ReplaceNumber,
];

/// Applies one mutation of `kind`; returns what it did (for the failure report).
fn mutate(rng: &mut Rng, data: &mut Vec<u8>, kind: Kind) -> String {
    if data.is_empty() {
        let b = rng.next() as u8;
        data.push(b);
        return format!("empty input: inserted byte {b:#04x}");
    }
    match kind {
        Kind::BitFlip => bit_flip(rng, data),
        Kind::DeleteSpan => {
            let (s, e) = rng.span(data.len(), 64);
            data.drain(s..e);
            format!("deleted bytes {s}..{e}")
        }
        Kind::InsertBytes => {
            let at = rng.below(data.len() + 1);
            let bytes: Vec<u8> = (0..1 + rng.below(16)).map(|_| rng.next() as u8).collect();
            let d = format!("inserted {bytes:02x?} at byte {at}");
            data.splice(at..at, bytes);
            d
        }
        Kind::DuplicateSpan => {
            let (s, e) = rng.span(data.len(), 256);
            let at = rng.below(data.len() + 1);
            let copy = data[s..e].to_vec();
            data.splice(at..at, copy);
            format!("bytes {s}..{e} copied to byte {at}")
        }
        Kind::Truncate => {
            let at = rng.below(data.len());
            data.truncate(at);
            format!("truncated at byte {at}")
        }
        Kind::ReplaceNumber => replace_number(rng, data),
        Kind::SwapLines | Kind::JunkLine | Kind::DuplicateLine => line_mutation(rng, data, kind),
        Kind::UlogMessageBody | Kind::UlogMessageSize => ulog_mutation(rng, data, kind),
        Kind::DataflashRecord => dataflash_mutation(rng, data),
    }
}

/// Edits one DataFlash record in place: its id byte, or for an FMT record (id 128) its
/// type, length or a format character.
fn dataflash_mutation(rng: &mut Rng, data: &mut [u8]) -> String {
    let heads: Vec<usize> = data
        .windows(3)
        .enumerate()
        .filter(|(_, w)| w[0] == 0xA3 && w[1] == 0x95)
        .map(|(i, _)| i)
        .collect();
    if heads.is_empty() {
        return bit_flip(rng, data);
    }
    let at = *rng.pick(&heads);
    let b = rng.next() as u8;
    let fmt = data[at + 2] == 128 && at + 8 + 16 <= data.len();
    let (what, off) = match (fmt, rng.below(3)) {
        (true, 0) => ("FMT type", at + 3),
        (true, 1) => ("FMT length", at + 4),
        (true, _) => ("FMT format character", at + 9 + rng.below(16)),
        (false, _) => ("record id", at + 2),
    };
    data[off] = b;
    format!("{what} of the record at byte {at} set to {b:#04x}")
}

fn bit_flip(rng: &mut Rng, data: &mut [u8]) -> String {
    let at = rng.below(data.len());
    let bit = rng.below(8);
    data[at] ^= 1 << bit;
    format!("flipped bit {bit} of byte {at}")
}

/// Byte spans of the numbers in `data` (a digit run with its sign, point and exponent).
fn number_spans(data: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < data.len() {
        if !data[i].is_ascii_digit() {
            i += 1;
            continue;
        }
        let mut s = i;
        while s > 0 && matches!(data[s - 1], b'-' | b'+' | b'.') {
            s -= 1;
        }
        let mut e = i;
        while e < data.len() && (data[e].is_ascii_digit() || matches!(data[e], b'.' | b'e' | b'E'))
        {
            e += 1;
            if e < data.len()
                && matches!(data[e - 1], b'e' | b'E')
                && matches!(data[e], b'-' | b'+')
            {
                e += 1;
            }
        }
        out.push((s, e));
        i = e;
    }
    out
}

fn replace_number(rng: &mut Rng, data: &mut Vec<u8>) -> String {
    let spans = number_spans(data);
    if spans.is_empty() {
        return bit_flip(rng, data);
    }
    let (s, e) = *rng.pick(&spans);
    let by = if rng.below(8) == 0 {
        "9".repeat(400)
    } else {
        rng.pick(NUMBER_SUBSTITUTES).to_string()
    };
    let old = short(&String::from_utf8_lossy(&data[s..e]));
    data.splice(s..e, by.bytes());
    format!(
        "number \"{old}\" at byte {s} replaced by \"{}\"",
        short(&by)
    )
}

/// `s`, or its start and length when it is long (a 400-digit number).
fn short(s: &str) -> String {
    match s.char_indices().nth(24) {
        Some((i, _)) => format!("{}... ({} bytes)", &s[..i], s.len()),
        None => s.to_string(),
    }
}

/// Line start offsets, with the end of the data last.
fn line_starts(data: &[u8]) -> Vec<usize> {
    let mut v = vec![0];
    v.extend(
        data.iter()
            .enumerate()
            .filter(|(_, &b)| b == b'\n')
            .map(|(i, _)| i + 1),
    );
    if *v.last().unwrap_or(&0) != data.len() {
        v.push(data.len());
    }
    v
}

fn line_mutation(rng: &mut Rng, data: &mut Vec<u8>, kind: Kind) -> String {
    let starts = line_starts(data);
    let n = starts.len() - 1;
    if n == 0 {
        return bit_flip(rng, data);
    }
    let line = |i: usize| starts[i]..starts[i + 1];
    let a = rng.below(n);
    match kind {
        Kind::SwapLines => {
            let b = rng.below(n);
            let (a, b) = (a.min(b), a.max(b));
            if a == b {
                return format!("line {} swapped with itself", a + 1);
            }
            let mut out = data[..starts[a]].to_vec();
            out.extend_from_slice(&data[line(b)]);
            out.extend_from_slice(&data[starts[a + 1]..starts[b]]);
            out.extend_from_slice(&data[line(a)]);
            out.extend_from_slice(&data[starts[b + 1]..]);
            *data = out;
            format!("lines {} and {} swapped", a + 1, b + 1)
        }
        Kind::DuplicateLine => {
            let copy = data[line(a)].to_vec();
            let at = starts[rng.below(n + 1)];
            data.splice(at..at, copy);
            format!("line {} copied to byte {at}", a + 1)
        }
        _ => {
            let junk = rng.pick(JUNK_LINES);
            let at = starts[a];
            data.splice(at..at, format!("{junk}\n").into_bytes());
            format!("junk line {junk:?} inserted before line {}", a + 1)
        }
    }
}

/// (offset, body length, type) of the ULog messages after the 16-byte header, as far as
/// they are well formed.
fn ulog_messages(data: &[u8]) -> Vec<(usize, usize, u8)> {
    let mut out = Vec::new();
    let mut pos = 16;
    while pos + 3 <= data.len() {
        let size = u16::from_le_bytes([data[pos], data[pos + 1]]) as usize;
        if pos + 3 + size > data.len() {
            break;
        }
        out.push((pos, size, data[pos + 2]));
        pos += 3 + size;
    }
    out
}

/// Edits one ULog message in place: its body by a text or byte mutation with the size field
/// kept consistent, or its size field set to a random value. The message type is chosen
/// first (each type present equally likely), so that the few definition messages are hit
/// as often as the many data messages.
fn ulog_mutation(rng: &mut Rng, data: &mut Vec<u8>, kind: Kind) -> String {
    let msgs = ulog_messages(data);
    let mut types: Vec<u8> = msgs.iter().map(|m| m.2).collect();
    types.sort_unstable();
    types.dedup();
    if types.is_empty() {
        return bit_flip(rng, data);
    }
    let ty = *rng.pick(&types);
    let from: Vec<_> = msgs.into_iter().filter(|m| m.2 == ty).collect();
    let (pos, size, ty) = *rng.pick(&from);
    if kind == Kind::UlogMessageSize {
        let new = rng.next() as u16;
        data[pos..pos + 2].copy_from_slice(&new.to_le_bytes());
        return format!(
            "size of the '{}' message at byte {pos} set to {new}",
            ty as char
        );
    }
    let mut body = data[pos + 3..pos + 3 + size].to_vec();
    let inner = *rng.pick(ULOG_BODY);
    let what = mutate(rng, &mut body, inner);
    body.truncate(u16::MAX as usize);
    let mut msg = (body.len() as u16).to_le_bytes().to_vec();
    msg.push(ty);
    msg.extend_from_slice(&body);
    data.splice(pos..pos + 3 + size, msg);
    format!("'{}' message at byte {pos}: {what}", ty as char)
}

// ------------------------------------------------------------------ the harness

/// A reader under test: its seeds and how one input is read. `read` gets the input and a
/// scratch folder of its own (for readers that take a path); an `Err` is a valid outcome.
struct Reader {
    name: &'static str,
    seeds: Vec<(String, Vec<u8>)>,
    kinds: &'static [Kind],
    read: Arc<ReadFn>,
}

type ReadFn = dyn Fn(&[u8], &Path) -> Result<(), String> + Send + Sync;

/// One generated case: the seed it mutates, the mutated bytes, and what was done.
struct Case {
    seed: String,
    bytes: Vec<u8>,
    steps: Vec<String>,
}

fn make_case(r: &Reader, index: usize) -> Case {
    let mut rng = Rng(case_seed(r.name, index));
    let (seed, base) = &r.seeds[index % r.seeds.len()];
    let mut bytes = base.clone();
    let steps = (0..1 + rng.below(MAX_STACK))
        .map(|_| {
            let k = *rng.pick(r.kinds);
            mutate(&mut rng, &mut bytes, k)
        })
        .collect();
    Case {
        seed: seed.clone(),
        bytes,
        steps,
    }
}

enum Outcome {
    Value,
    Error,
    Panic(String),
}

/// Worker threads are named with this prefix; their panics are reported by the harness, so
/// the panic hook stays quiet for them (and prints as usual for every other thread).
const WORKER: &str = "fuzz-worker-";

thread_local! {
    /// Where the last panic of this worker thread happened (`file:line`).
    static PANIC_AT: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
}

fn quiet_panic_hook_for_workers() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let name = std::thread::current().name().unwrap_or("").to_string();
            if name.starts_with(WORKER) {
                let at = info
                    .location()
                    .map(|l| format!("{}:{}", l.file(), l.line()));
                PANIC_AT.with(|p| *p.borrow_mut() = at.unwrap_or_default());
            } else {
                default(info);
            }
        }));
    });
}

fn run_one(read: &ReadFn, bytes: &[u8], dir: &Path) -> Outcome {
    match catch_unwind(AssertUnwindSafe(|| read(bytes, dir))) {
        Ok(Ok(())) => Outcome::Value,
        Ok(Err(_)) => Outcome::Error,
        Err(p) => {
            let m = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "non-string panic payload".into());
            Outcome::Panic(format!("\"{m}\" at {}", PANIC_AT.with(|p| p.take())))
        }
    }
}

/// Saves a failing input where a developer can feed it to the reader again.
fn save_input(r: &Reader, index: usize, bytes: &[u8]) -> PathBuf {
    let p = std::env::temp_dir().join(format!("mavid-fuzz-{}-case{index}.bin", r.name));
    let _ = std::fs::write(&p, bytes);
    p
}

fn describe(r: &Reader, index: usize, what: &str) -> String {
    let c = make_case(r, index);
    format!(
        "{}: case {index} (seed file {}, mutations: {}) {what}; input saved to {}",
        r.name,
        c.seed,
        c.steps.join("; "),
        save_input(r, index, &c.bytes).display()
    )
}

fn fuzz(r: Reader) {
    fuzz_cases(r, cases_per_reader(), CASE_TIME_LIMIT);
}

/// Runs `n` cases of `r` on a worker thread, watching each for `limit`; panics with every
/// failing case when any panicked or one hung.
fn fuzz_cases(r: Reader, n: usize, limit: Duration) {
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in &r.seeds {
        if let Err(e) = (r.read)(bytes, dir.path()) {
            panic!("{}: the unmutated seed {name} does not read: {e}", r.name);
        }
    }
    quiet_panic_hook_for_workers();
    let r = Arc::new(r);
    let (tx, rx) = mpsc::channel();
    let worker = spawn_worker(Arc::clone(&r), n, dir.path().to_path_buf(), tx);
    let started = Instant::now();
    let t = watch(&r, &rx, limit);
    if !t.hung {
        worker.join().unwrap();
    }
    eprintln!(
        "{}: {n} cases in {:.1} s: {} read, {} refused, {} failed",
        r.name,
        started.elapsed().as_secs_f64(),
        t.values,
        t.errors,
        t.failures.len()
    );
    assert!(
        t.failures.is_empty(),
        "{} failing case(s):\n{}",
        t.failures.len(),
        t.failures.join("\n")
    );
}

/// What the worker says: case `i` starts (None) or ended with an outcome.
type Event = (usize, Option<Outcome>);

fn spawn_worker(
    r: Arc<Reader>,
    n: usize,
    dir: PathBuf,
    tx: mpsc::Sender<Event>,
) -> std::thread::JoinHandle<()> {
    let thread = std::thread::Builder::new().name(format!("{WORKER}{}", r.name));
    thread
        .spawn(move || {
            for i in 0..n {
                let c = make_case(&r, i);
                let _ = tx.send((i, None));
                let _ = tx.send((i, Some(run_one(&*r.read, &c.bytes, &dir))));
            }
        })
        .unwrap()
}

/// The outcomes of a run.
#[derive(Default)]
struct Tally {
    values: usize,
    errors: usize,
    failures: Vec<String>,
    hung: bool,
}

/// Collects the worker's outcomes until it ends, or until one case runs past `limit`.
fn watch(r: &Reader, rx: &mpsc::Receiver<Event>, limit: Duration) -> Tally {
    let mut t = Tally::default();
    let mut current = 0;
    loop {
        match rx.recv_timeout(limit) {
            Ok((i, None)) => current = i,
            Ok((_, Some(Outcome::Value))) => t.values += 1,
            Ok((_, Some(Outcome::Error))) => t.errors += 1,
            Ok((i, Some(Outcome::Panic(m)))) => {
                t.failures.push(describe(r, i, &format!("panicked: {m}")))
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => return t,
            Err(mpsc::RecvTimeoutError::Timeout) => {
                let what = format!("ran longer than {limit:?} (a hang)");
                t.failures.push(describe(r, current, &what));
                t.hung = true;
                return t;
            }
        }
    }
}

// ------------------------------------------------------------------ seeds and helpers

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn seed(p: &str) -> (String, Vec<u8>) {
    let bytes = std::fs::read(repo(p)).unwrap_or_else(|e| panic!("{p}: {e}"));
    (p.to_string(), bytes)
}

fn gunzip(bytes: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    GzDecoder::new(bytes).read_to_end(&mut out).unwrap();
    out
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut e = GzEncoder::new(Vec::new(), Compression::fast());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

/// The first `CSV_ROWS` lines of a gzip-compressed sample log.
fn csv_head(p: &str) -> (String, Vec<u8>) {
    let text = gunzip(&seed(p).1);
    let end = line_starts(&text)
        .get(CSV_ROWS)
        .copied()
        .unwrap_or(text.len());
    (
        format!("{p} (first {CSV_ROWS} lines)"),
        text[..end].to_vec(),
    )
}

/// Writes `bytes` as `dir/name` and returns the path.
fn put(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn text(bytes: &[u8]) -> Result<&str, String> {
    std::str::from_utf8(bytes).map_err(|e| e.to_string())
}

fn reader(
    name: &'static str,
    seeds: Vec<(String, Vec<u8>)>,
    kinds: &'static [Kind],
    read: impl Fn(&[u8], &Path) -> Result<(), String> + Send + Sync + 'static,
) -> Reader {
    Reader {
        name,
        seeds,
        kinds,
        read: Arc::new(read),
    }
}

fn ok<T, E: ToString>(r: Result<T, E>) -> Result<T, String> {
    r.map_err(|e| e.to_string())
}

// ------------------------------------------------------------------ one test per reader

#[test]
fn aircraft_file() {
    let seeds = [
        "examples/avcaaf/aircraft.toml",
        "examples/avcaaf/thesis_no_rate_terms.toml",
        "models/avcaaf.toml",
        "flight_logs/avcaaf/avcaaf_truth.toml",
        "flight_logs/avcaaf/real/truth.toml",
        "flight_logs/avcaaf/no_pitch_damping/base.toml",
    ];
    fuzz(reader(
        "aircraft_file",
        seeds.iter().map(|p| seed(p)).collect(),
        TEXT,
        |b, dir| ok(mavid::model::load(&put(dir, "aircraft.toml", b))).map(drop),
    ));
}

/// The manifest is read and its sources imported and combined, from a copy of the files it
/// names.
#[test]
fn build_manifest() {
    let dir = tempfile::tempdir().unwrap();
    for f in [
        "wind_tunnel/avcaaf_alpha_sweeps.csv",
        "wind_tunnel/avcaaf_lateral_sweeps.csv",
        "tornado/avcaaf_texport.txt",
        "mass/avcaaf.m_p",
        "mass/avcaaf_components.csv",
    ] {
        let to = dir.path().join(f);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(repo(f), to).unwrap();
    }
    let root = dir.path().to_path_buf();
    fuzz(reader(
        "build_manifest",
        vec![seed("avcaaf.toml")],
        TEXT,
        move |b, _| {
            let m = mavid::build::load(&put(&root, "manifest.toml", b))?;
            let c = mavid::build::Characterization::gather(m)?;
            c.build().map(drop)
        },
    ));
}

#[test]
fn project_file() {
    let root = repo("");
    fuzz(reader(
        "project_file",
        vec![seed("mavid.toml")],
        TEXT,
        move |b, _| Project::parse(&root, text(b)?).map(drop),
    ));
}

#[test]
fn mission_file() {
    fuzz(reader(
        "mission_file",
        vec![seed("missions/avcaaf_triangle.toml")],
        TEXT,
        |b, _| {
            Mission::parse(text(b)?).map(|m| {
                let _ = m.length();
            })
        },
    ));
}

#[test]
fn gains_file() {
    fuzz(reader(
        "gains_file",
        vec![seed("gains/avcaaf.toml")],
        TEXT,
        |b, _| Gains::from_toml(text(b)?).map(drop),
    ));
}

#[test]
fn check_spec_file() {
    fuzz(reader(
        "check_spec_file",
        vec![seed("specs/avcaaf_modes.toml")],
        TEXT,
        |b, dir| read_spec(&put(dir, "spec.toml", b)).map(drop),
    ));
}

/// The column map is read and applied to the sample CSV it was written for.
#[test]
fn column_map_file() {
    let dir = tempfile::tempdir().unwrap();
    let (_, csv) = csv_head("tests/data/flight_csv/ethz_ddd_fixedwing_model.csv.gz");
    let csv = put(dir.path(), "ethz.csv", &csv);
    fuzz(reader(
        "column_map_file",
        vec![seed("flight_logs/maps/ethz_ddd_fixedwing_model.toml")],
        TEXT,
        move |b, dir| {
            let map = put(dir, "map.toml", b);
            ColumnMap::read(&map).map_err(|e| e.to_string())?;
            ok(read_mapped_csv(&csv, &map)).map(drop)
        },
    ));
}

/// A CSV in another layout, read through its (unmutated) column map.
#[test]
fn mapped_csv_log() {
    let map = repo("flight_logs/maps/ethz_ddd_fixedwing_model.toml");
    fuzz(reader(
        "mapped_csv_log",
        vec![csv_head(
            "tests/data/flight_csv/ethz_ddd_fixedwing_model.csv.gz",
        )],
        TEXT,
        move |b, dir| ok(read_mapped_csv(&put(dir, "log.csv", b), &map)).map(drop),
    ));
}

fn csv_log_seeds() -> Vec<(String, Vec<u8>)> {
    [
        "flight_logs/avcaaf/noisy.csv.gz",
        "flight_logs/avcaaf/real/wind.csv.gz",
        "flight_logs/avcaaf/turbulent.csv.gz",
    ]
    .iter()
    .map(|p| csv_head(p))
    .collect()
}

fn read_log(path: PathBuf) -> Result<(), String> {
    let spec = LogSpec { path, map: None };
    ok(load_log_detailed(&spec, &LoadOptions::default())).map(drop)
}

#[test]
fn csv_log() {
    fuzz(reader("csv_log", csv_log_seeds(), TEXT, |b, dir| {
        read_log(put(dir, "log.csv", b))
    }));
}

/// The text of a log mutated, then compressed.
#[test]
fn csv_gz_log_text() {
    fuzz(reader(
        "csv_gz_log_text",
        csv_log_seeds(),
        TEXT,
        |b, dir| read_log(put(dir, "log.csv.gz", &gzip(b))),
    ));
}

/// The compressed bytes of a log mutated (a corrupt or cut gzip stream).
#[test]
fn csv_gz_log_bytes() {
    let seeds = csv_log_seeds()
        .into_iter()
        .map(|(n, t)| (format!("{n}, gzip-compressed"), gzip(&t)))
        .collect();
    fuzz(reader("csv_gz_log_bytes", seeds, BYTES, |b, dir| {
        read_log(put(dir, "log.csv.gz", b))
    }));
}

#[test]
fn control_schedule_csv() {
    fuzz(reader(
        "control_schedule_csv",
        vec![seed("examples/avcaaf/maneuver.csv")],
        TEXT,
        |b, dir| ok(ControlSchedule::read(&put(dir, "inputs.csv", b))).map(drop),
    ));
}

const ULOG_SAMPLE: &str = "tests/data/ulog/pyulog_sample_log_small.ulg";

/// The sample ULog cut after the first message ending past `bytes` (definitions and the
/// first data): mutations land in the structure more often than in the full file.
fn ulog_head(bytes: usize) -> (String, Vec<u8>) {
    let (_, full) = seed(ULOG_SAMPLE);
    let end = ulog_messages(&full)
        .into_iter()
        .map(|(pos, size, _)| pos + 3 + size)
        .find(|&e| e >= bytes)
        .unwrap_or(full.len());
    (
        format!("{ULOG_SAMPLE} (first {end} bytes)"),
        full[..end].to_vec(),
    )
}

/// The ULog parsed and converted to a flight log through the servo map.
#[test]
fn ulog_file() {
    let servo = ServoMap::from_str(SAMPLE_SERVO_MAP, Path::new("servo.toml")).unwrap();
    fuzz(reader(
        "ulog_file",
        vec![seed(ULOG_SAMPLE), ulog_head(200_000)],
        ULOG,
        move |b, _| {
            let u = ok(ULog::parse(b, Path::new("case.ulg")))?;
            ok(ulog_flight_log(&u, Some(&servo), &UlogOptions::default())).map(drop)
        },
    ));
}

/// The DataFlash binary log the tests write, parsed and converted through its servo map.
#[test]
fn dataflash_binary_file() {
    let servo = ServoMap::from_str(DF_SERVO_MAP, Path::new("servo.toml")).unwrap();
    fuzz(reader(
        "dataflash_binary_file",
        vec![(
            "tests/common/dataflash.rs binary".into(),
            dataflash::binary(),
        )],
        DATAFLASH,
        move |b, _| {
            let df = ok(DataFlash::parse(b, Path::new("case.bin")))?;
            ok(dataflash_flight_log(
                &df,
                Some(&servo),
                &UlogOptions::default(),
            ))
            .map(drop)
        },
    ));
}

/// The DataFlash text log the tests write, parsed and converted through its servo map.
#[test]
fn dataflash_text_file() {
    let servo = ServoMap::from_str(DF_SERVO_MAP, Path::new("servo.toml")).unwrap();
    fuzz(reader(
        "dataflash_text_file",
        vec![(
            "tests/common/dataflash.rs text".into(),
            dataflash::text().into_bytes(),
        )],
        TEXT,
        move |b, _| {
            let df = ok(DataFlash::parse(b, Path::new("case.log")))?;
            ok(dataflash_flight_log(
                &df,
                Some(&servo),
                &UlogOptions::default(),
            ))
            .map(drop)
        },
    ));
}

/// The real ArduCopter text excerpt (old format), parsed (a copter log converts to nothing).
#[test]
fn dataflash_old_text_file() {
    fuzz(reader(
        "dataflash_old_text_file",
        vec![seed(
            "tests/data/dataflash/ardupilot_LogAnalyzer_nan_log_excerpt.log",
        )],
        TEXT,
        |b, _| ok(DataFlash::parse(b, Path::new("case.log"))).map(drop),
    ));
}

/// The servo map read and applied to the sample ULog.
#[test]
fn servo_map_file() {
    let u = ULog::read(&repo(ULOG_SAMPLE)).unwrap();
    fuzz(reader(
        "servo_map_file",
        vec![(
            "tests/ingest.rs servo map".into(),
            SAMPLE_SERVO_MAP.as_bytes().to_vec(),
        )],
        TEXT,
        move |b, dir| {
            let m = ok(ServoMap::read(&put(dir, "servo.toml", b)))?;
            ok(ulog_flight_log(&u, Some(&m), &UlogOptions::default())).map(drop)
        },
    ));
}

fn ctl(key: &str, to: Regressor) -> ControlMap {
    ControlMap {
        key: key.into(),
        to,
        sign: 1.0,
    }
}

#[test]
fn tornado_export() {
    let controls = vec![
        ctl("1", Regressor::DeSym),
        ctl("2", Regressor::DeAsy),
        ctl("3", Regressor::Dr),
    ];
    fuzz(reader(
        "tornado_export",
        vec![
            seed("tornado/avcaaf_texport.txt"),
            seed("tests/data/tornado/c182_q1_texport.txt"),
        ],
        TEXT,
        move |b, dir| {
            let p = put(dir, "texport.txt", b);
            ok(tornado::read(&p, &controls, AngleUnit::PerRad)).map(drop)
        },
    ));
}

#[test]
fn avl_stability_file() {
    fuzz(reader(
        "avl_stability_file",
        vec![
            seed("tests/data/avl/AVLWrapper_b737.st"),
            seed("tests/data/avl/AVLWrapper_avl352_supra.st"),
        ],
        TEXT,
        |b, dir| ok(avl::read(&put(dir, "run.st", b), &[], AngleUnit::PerDeg)).map(drop),
    ));
}

/// AVL's body-axis output goes through the same raw parser (and is refused by the import).
#[test]
fn avl_raw_output() {
    fuzz(reader(
        "avl_raw_output",
        vec![
            seed("tests/data/avl/AVLWrapper_b737.sb"),
            seed("tests/data/avl/AVLWrapper_aircraft-1.sb"),
            seed("tests/data/avl/AVLWrapper_avl352_supra.sb"),
        ],
        TEXT,
        |b, _| ok(avl::parse_raw(text(b)?, "run.sb")).map(drop),
    ));
}

#[test]
fn avl_geometry_file() {
    fuzz(reader(
        "avl_geometry_file",
        vec![
            seed("tests/data/avl/AVLWrapper_supra.avl"),
            seed("tests/data/avl/allegro.avl"),
        ],
        TEXT,
        |b, _| ok(avl_input::parse_geometry(text(b)?, "run.avl")).map(drop),
    ));
}

/// Whatever the mass file holds, what is read is finite.
#[test]
fn avl_mass_file() {
    fuzz(reader(
        "avl_mass_file",
        vec![seed("tests/data/avl/allegro.mass")],
        TEXT,
        |b, _| {
            let d = ok(avl_input::parse_mass(
                text(b)?,
                "run.mass",
                Products::Integral,
            ))?;
            let j = d.tensor.expect("a mass file gives an inertia");
            let cg = d.cg.expect("a mass file gives a CG");
            assert!(
                d.mass.is_finite() && j.iter().chain(cg.iter()).all(|x| x.is_finite()),
                "non-finite mass data read: {} kg, CG {cg}, {j}",
                d.mass
            );
            Ok(())
        },
    ));
}

fn cad_frame() -> Frame {
    Frame::parse("x=fwd y=left z=up").unwrap()
}

#[test]
fn mass_report() {
    fuzz(reader(
        "mass_report",
        vec![seed("mass/avcaaf.m_p")],
        TEXT,
        |b, dir| {
            let d = ok(mass::read_report(
                &put(dir, "cad.m_p", b),
                cad_frame(),
                Products::Integral,
            ))?;
            let _ = (d.to_body(), d.cg_body());
            Ok(())
        },
    ));
}

#[test]
fn mass_components() {
    fuzz(reader(
        "mass_components",
        vec![seed("mass/avcaaf_components.csv")],
        TEXT,
        |b, dir| {
            let d = ok(mass::read_components(
                &put(dir, "parts.csv", b),
                cad_frame(),
                Products::Integral,
            ))?;
            let _ = (d.to_body(), d.cg_body());
            Ok(())
        },
    ));
}

/// Sweep files read and fitted, as `mavid fit` does.
#[test]
fn tunnel_sweeps() {
    fuzz(reader(
        "tunnel_sweeps",
        vec![
            seed("wind_tunnel/avcaaf_alpha_sweeps.csv"),
            seed("wind_tunnel/avcaaf_lateral_sweeps.csv"),
        ],
        TEXT,
        |b, dir| {
            let p = put(dir, "sweeps.csv", b);
            ok(fit_files(&[p], &FitOptions::default())).map(drop)
        },
    ));
}

/// A fits file as `mavid fit` writes it for the sample sweeps.
#[test]
fn fits_file() {
    let inputs = [
        "wind_tunnel/avcaaf_alpha_sweeps.csv",
        "wind_tunnel/avcaaf_lateral_sweeps.csv",
    ];
    let paths: Vec<PathBuf> = inputs.iter().map(|p| repo(p)).collect();
    let (_, fits) = fit_files(&paths, &FitOptions::default()).unwrap();
    let names: Vec<String> = inputs.iter().map(|s| s.to_string()).collect();
    let text = fits_file::to_toml(&names, &fits).unwrap();
    fuzz(reader(
        "fits_file",
        vec![("fits of the sample sweeps".into(), text.into_bytes())],
        TEXT,
        |b, dir| fits_file::read(&put(dir, "fits.toml", b)).map(drop),
    ));
}

/// The longitudinal matrix of thesis Table 5-6, as tests/linear_cli.rs writes it.
const MODES_MATRIX: &str = "# A (u, w, q, theta)\n-0.1799,0.4617,0,-9.81\n-1.1198,-9.4678,13,0\n\n0.0942,-1.8271,-3.2945,0\n0,0,1,0\n";

/// The matrix read and analysed, as `mavid modes --states u,w,q,theta --speed 13` does.
#[test]
fn modes_matrix() {
    let states: Vec<String> = ["u", "w", "q", "theta"].map(String::from).to_vec();
    let scales = Scales {
        v0: Some(13.0),
        b: Some(0.6096),
        c: Some(0.093),
    };
    fuzz(reader(
        "modes_matrix",
        vec![("thesis Table 5-6".into(), MODES_MATRIX.as_bytes().to_vec())],
        TEXT,
        move |b, _| {
            let m = parse_matrix_csv(text(b)?)?;
            ok(analyze(&m, &states, &scales)).map(drop)
        },
    ));
}

/// The identification results `mavid report --ident` reads (JSON), seeded with a table of
/// two terms.
#[test]
fn ident_results_json() {
    use mavid::report::{IdentResults, IdentRow};
    let row = |coef: &str, term: &str, value: f64, sigma: Option<f64>| IdentRow {
        coef: coef.into(),
        term: term.into(),
        value,
        sigma,
        prior: Some(value * 0.9),
        source: Some("identified".into()),
    };
    let results = IdentResults {
        method: "output error".into(),
        data: "flight_logs/avcaaf/noisy.csv.gz".into(),
        rows: vec![
            row("Cm", "alpha", -1.0613, Some(0.012)),
            row("Cm", "q_hat", -14.556, None),
        ],
        notes: vec!["inputs held between samples".into()],
        held: Vec::new(),
    };
    let json = serde_json::to_string_pretty(&results).unwrap();
    fuzz(reader(
        "ident_results_json",
        vec![("two identified terms".into(), json.into_bytes())],
        TEXT,
        |b, _| ok(serde_json::from_str::<IdentResults>(text(b)?)).map(drop),
    ));
}

// ------------------------------------------------------------------ the harness itself

/// The mutator changes its input, and a case is the same every time it is made.
#[test]
fn mutations_change_the_input_and_repeat() {
    let r = reader(
        "probe",
        vec![("t".into(), b"a = 1.5\nb = [2, 3]\n".to_vec())],
        TEXT,
        |_, _| Ok(()),
    );
    let changed = (0..200)
        .filter(|&i| make_case(&r, i).bytes != r.seeds[0].1)
        .count();
    assert!(
        changed > 180,
        "only {changed} of 200 cases differ from the seed"
    );
    let (a, b) = (make_case(&r, 7), make_case(&r, 7));
    assert_eq!((a.bytes, a.steps), (b.bytes, b.steps));
}

/// A reader that panics on some input is caught and reported with the case.
#[test]
fn a_panicking_reader_is_reported() {
    let r = reader(
        "panics_on_nan",
        vec![("t".into(), b"x = 1\n".to_vec())],
        &[Kind::ReplaceNumber],
        |b, _| {
            assert!(!b.starts_with(b"x = N"), "NaN seen");
            Ok(())
        },
    );
    let e = catch_unwind(AssertUnwindSafe(|| fuzz(r))).unwrap_err();
    let m = e.downcast_ref::<String>().unwrap();
    assert!(
        m.contains("panics_on_nan: case") && m.contains("NaN seen"),
        "{m}"
    );
}

/// A reader that does not return within the limit is reported as a hang.
#[test]
fn a_hanging_reader_is_reported() {
    let r = reader(
        "hangs_on_inf",
        vec![("t".into(), b"x = 1\n".to_vec())],
        &[Kind::ReplaceNumber],
        |b, _| {
            if b.starts_with(b"x = inf") {
                std::thread::sleep(Duration::from_secs(3));
            }
            Ok(())
        },
    );
    let limit = Duration::from_millis(300);
    let e = catch_unwind(AssertUnwindSafe(|| fuzz_cases(r, 100, limit))).unwrap_err();
    let m = e.downcast_ref::<String>().unwrap();
    assert!(
        m.contains("hangs_on_inf: case") && m.contains("(a hang)"),
        "{m}"
    );
}

/// MAT seeds: the Tornado results (compressed, as MATLAB writes them) and files of every
/// class the writer has, uncompressed (so that mutations reach the element tags, sizes and
/// data) and big-endian.
fn mat_seeds() -> Vec<(String, Vec<u8>)> {
    use common::matw::{col, mat_file, num, Opts, PLAIN, W};
    let vars = vec![
        (
            "fdata",
            W::Num(vec![3, 2], vec![0., 0.1, 0.2, 15., 15.5, 16.]),
        ),
        ("varlab", W::Rows(vec!["time".into(), "ias".into()])),
        ("k", W::Int(vec![1, 2], vec![-1, 7])),
        ("ok", W::Bool(vec![1, 1], vec![true])),
        (
            "results",
            W::Struct(vec![
                ("CL_a".into(), num(5.2)),
                ("Cm_Q".into(), num(-14.5)),
                ("CL_d".into(), W::Num(vec![1, 2], vec![0.8, 0.1])),
            ]),
        ),
        (
            "c",
            W::Cell(vec![1, 2], vec![W::Utf8("alpha".into()), col(&[1., 2.])]),
        ),
        (
            "arr",
            W::StructArray(vec!["a".into()], vec![vec![num(1.)], vec![num(2.)]]),
        ),
    ];
    let be = Opts {
        compress: false,
        big_endian: true,
    };
    vec![
        seed("tests/data/tornado/iff-gsc_q1-Cx.mat"),
        ("written.mat".into(), mat_file(&vars, PLAIN)),
        ("written-be.mat".into(), mat_file(&vars, be)),
    ]
}

/// The MAT reader and what reads its values: the log layouts and the Tornado results.
#[test]
fn mat_file() {
    fuzz(reader("mat_file", mat_seeds(), BYTES, |b, _| {
        let m = ok(mavid::ingest::MatFile::parse(b, "fuzz.mat"))?;
        let _ = m.log_columns();
        let _ = tornado::from_mat(&m, &[ctl("1", Regressor::DeSym)], AngleUnit::PerRad);
        Ok(())
    }));
}

/// Parameter maps (text mutations) over a written parameter set.
#[test]
fn parameter_map() {
    use common::matw::{mat_file, num, PLAIN};
    let dir = tempfile::tempdir().unwrap();
    // Every variable the X8 map names, with made-up values (the real file is not shipped).
    let map = std::fs::read_to_string(repo("examples/parameter_maps/skywalker_x8.toml")).unwrap();
    let mut names: Vec<String> = Vec::new();
    for line in map.lines() {
        let Some((key, v)) = line.split_once(" = \"") else {
            continue;
        };
        let key = key.trim();
        if ["format", "description", "rates", "coef", "term", "unit"].contains(&key) {
            continue;
        }
        names.push(v.trim_end_matches('"').to_string());
    }
    let vars: Vec<(&str, common::matw::W)> = names
        .iter()
        .enumerate()
        .map(|(k, n)| (n.as_str(), num(0.1 * (k + 1) as f64)))
        .collect();
    let mat = put(dir.path(), "set.mat", &mat_file(&vars, PLAIN));
    fuzz(reader(
        "parameter_map",
        vec![seed("examples/parameter_maps/skywalker_x8.toml")],
        TEXT,
        move |b, d| {
            let p = put(d, "map.toml", b);
            ok(mavid::ingest::params::read_parameters(&mat, &p)).map(drop)
        },
    ));
}
