//! The parser of plain numeric CSV: a header of unquoted, distinct names, then rows of
//! numbers (empty fields are missing values), what every flight log, sweep and schedule is.
//! The body is cut at line ends into chunks parsed on all cores, each field by
//! `fast_float2` (the float parser polars uses) straight into its column; no row is
//! allocated. Files with quotes, or a header that is not plain names, are left to polars'
//! general reader ([`super::table`]).

use rayon::prelude::*;

/// Chunks per thread: enough that an uneven chunk does not leave a core idle.
const CHUNKS_PER_THREAD: usize = 4;

/// Smallest chunk (bytes): below it, splitting costs more than it saves.
const MIN_CHUNK: usize = 1 << 20;

/// The header names and the f64 columns of a table, in file order.
pub(crate) type Columns = (Vec<String>, Vec<Vec<f64>>);

/// Why a row of a plain numeric CSV cannot be used: the 1-based file line (the header is
/// line 1) and what is wrong there.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum RowError {
    /// A field that is not a number: its column's header name and its text (trimmed).
    NotNumber {
        line: usize,
        column: String,
        text: String,
    },
    /// A row with another number of fields than the header has names.
    Fields {
        line: usize,
        found: usize,
        expected: usize,
    },
}

/// The header names and f64 columns of `bytes`, or None when the file is not plain numeric
/// CSV as the module describes it (then the caller reads it another way). Blank lines are
/// skipped; a `\r\n` line end is accepted.
#[cfg(test)]
pub(crate) fn parse(bytes: &[u8]) -> Option<Result<Columns, RowError>> {
    parse_keeping(bytes, &|_, _| true)
}

/// [`parse`] returning only the columns `keep` accepts (given a name and every header name),
/// in file order. Every field of every column is still parsed, so a row's errors are the same
/// whichever columns are kept; a column not kept is parsed and never stored.
pub(crate) fn parse_keeping(
    bytes: &[u8],
    keep: &dyn Fn(&str, &[String]) -> bool,
) -> Option<Result<Columns, RowError>> {
    let header_end = memchr::memchr(b'\n', bytes).unwrap_or(bytes.len());
    let names = plain_header(&bytes[..header_end])?;
    let body = bytes.get(header_end + 1..).unwrap_or_default();
    if memchr::memchr(b'"', body).is_some() {
        return None;
    }
    let kept = keep_mask(&names, keep);
    let chunks = split_at_lines(body);
    // Every chunk parses straight into its own rows of the final columns: a line holds at
    // most one row, so each chunk's region is its line count; blank lines leave gaps that
    // are closed afterwards. A column not kept has no storage (an empty column).
    let lines: Vec<usize> = chunks.par_iter().map(|c| line_count(c)).collect();
    let total: usize = lines.iter().sum();
    let mut cols: Vec<Vec<f64>> = kept
        .iter()
        .map(|&k| if k { vec![0.0; total] } else { Vec::new() })
        .collect();
    let regions = chunk_regions(&mut cols, &lines);
    let rows: Vec<Result<usize, RowError>> = chunks
        .par_iter()
        .zip(regions)
        .map(|(c, mut region)| parse_chunk(c, &names, &mut region))
        .collect();
    let mut filled = Vec::with_capacity(rows.len());
    for (i, r) in rows.into_iter().enumerate() {
        match r {
            Ok(n) => filled.push(n),
            Err(e) => return Some(Err(at_file_line(e, bytes, header_end, &chunks, i))),
        }
    }
    close_gaps(&mut cols, &lines, &filled);
    Some(Ok(only_kept(names, cols, &kept)))
}

/// Whether `keep` accepts each of `names` (given a name and every name).
pub(crate) fn keep_mask(names: &[String], keep: &dyn Fn(&str, &[String]) -> bool) -> Vec<bool> {
    names.iter().map(|n| keep(n, names)).collect()
}

/// The names and columns whose `kept` entry is true, in order; the others are freed.
pub(crate) fn only_kept(names: Vec<String>, cols: Vec<Vec<f64>>, kept: &[bool]) -> Columns {
    names
        .into_iter()
        .zip(cols)
        .zip(kept)
        .filter_map(|(c, &k)| k.then_some(c))
        .unzip()
}

/// Lines in a chunk (the last one counted without its line end).
fn line_count(chunk: &[u8]) -> usize {
    let ends = memchr::memchr_iter(b'\n', chunk).count();
    ends + usize::from(chunk.last().is_some_and(|&b| b != b'\n'))
}

/// Each chunk's rows of every column: the columns cut at the chunks' line counts.
fn chunk_regions<'a>(cols: &'a mut [Vec<f64>], lines: &[usize]) -> Vec<Vec<&'a mut [f64]>> {
    let mut regions: Vec<Vec<&mut [f64]>> = lines.iter().map(|_| Vec::new()).collect();
    for col in cols.iter_mut() {
        let mut rest = col.as_mut_slice();
        for (region, &n) in regions.iter_mut().zip(lines) {
            // A column not kept (empty) gives every chunk an empty slice.
            let here = n.min(rest.len());
            let (mine, after) = std::mem::take(&mut rest).split_at_mut(here);
            region.push(mine);
            rest = after;
        }
    }
    regions
}

/// Moves each chunk's `filled` rows up against the previous chunk's (regions of `lines`
/// rows) and cuts the columns to the rows there are; nothing moves without blank lines.
fn close_gaps(cols: &mut [Vec<f64>], lines: &[usize], filled: &[usize]) {
    let rows: usize = filled.iter().sum();
    if rows == lines.iter().sum::<usize>() {
        return;
    }
    for col in cols.iter_mut().filter(|c| !c.is_empty()) {
        let (mut from, mut to) = (0, 0);
        for (&n, &f) in lines.iter().zip(filled) {
            col.copy_within(from..from + f, to);
            from += n;
            to += f;
        }
        col.truncate(rows);
    }
}

/// The names of a plain header line: comma-separated, trimmed, none empty or quoted, no two
/// alike (a UTF-8 byte-order mark before the first is dropped).
fn plain_header(line: &[u8]) -> Option<Vec<String>> {
    let line = line.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(line);
    let text = std::str::from_utf8(line).ok()?.trim_end_matches('\r');
    let names: Vec<String> = text.split(',').map(|n| n.trim().to_string()).collect();
    let plain = names.iter().all(|n| !n.is_empty() && !n.contains('"'));
    let distinct = names.iter().collect::<std::collections::HashSet<_>>().len() == names.len();
    (plain && distinct).then_some(names)
}

/// `body` cut into about [`CHUNKS_PER_THREAD`] chunks per thread, each ending just after a
/// line end (the last at the end of the body).
fn split_at_lines(body: &[u8]) -> Vec<&[u8]> {
    let wanted = rayon::current_num_threads() * CHUNKS_PER_THREAD;
    let size = (body.len() / wanted.max(1)).max(MIN_CHUNK);
    let mut chunks = Vec::new();
    let mut start = 0;
    while start < body.len() {
        let nominal = (start + size).min(body.len());
        let end = match memchr::memchr(b'\n', &body[nominal..]) {
            Some(k) if nominal < body.len() => nominal + k + 1,
            _ => body.len(),
        };
        chunks.push(&body[start..end]);
        start = end;
    }
    chunks
}

/// The rows of one chunk of whole lines written into `cols` (one slice per column, at least
/// as many rows as the chunk has lines, or empty for a column not kept), in one pass over its
/// bytes; the number of rows.
/// Errors carry the line's index within the chunk (0-based, blank lines counted).
fn parse_chunk(chunk: &[u8], names: &[String], cols: &mut [&mut [f64]]) -> Result<usize, RowError> {
    let ncols = names.len();
    let mut row = 0;
    let mut cur = Cursor { bytes: chunk, i: 0 };
    let mut line = 0;
    while cur.i < chunk.len() {
        cur.skip_blanks();
        if cur.at_line_end() {
            cur.end_line();
            line += 1;
            continue;
        }
        for (k, col) in cols.iter_mut().enumerate() {
            let value = cur.field().ok_or_else(|| RowError::NotNumber {
                line,
                column: names[k].clone(),
                text: cur.field_text(),
            })?;
            if let Some(x) = col.get_mut(row) {
                *x = value;
            }
            let last = k + 1 == ncols;
            match (cur.peek(), last) {
                (Some(b','), false) => cur.i += 1,
                (Some(b','), true) => {
                    return Err(RowError::Fields {
                        line,
                        found: ncols + cur.commas_left(),
                        expected: ncols,
                    })
                }
                _ if cur.at_line_end() && !last => {
                    return Err(RowError::Fields {
                        line,
                        found: k + 1,
                        expected: ncols,
                    })
                }
                _ if cur.at_line_end() => {}
                _ => {
                    return Err(RowError::NotNumber {
                        line,
                        column: names[k].clone(),
                        text: cur.field_text(),
                    })
                }
            }
        }
        cur.end_line();
        line += 1;
        row += 1;
    }
    Ok(row)
}

/// A position in a chunk's bytes.
struct Cursor<'a> {
    bytes: &'a [u8],
    i: usize,
}

impl Cursor<'_> {
    #[inline]
    fn peek(&self) -> Option<u8> {
        self.bytes.get(self.i).copied()
    }

    /// Past spaces and tabs.
    #[inline]
    fn skip_blanks(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t')) {
            self.i += 1;
        }
    }

    /// At `\n`, `\r\n` or the end of the chunk.
    #[inline]
    fn at_line_end(&self) -> bool {
        match self.peek() {
            None | Some(b'\n') => true,
            Some(b'\r') => matches!(self.bytes.get(self.i + 1), None | Some(b'\n')),
            _ => false,
        }
    }

    /// Past the line end it is at.
    #[inline]
    fn end_line(&mut self) {
        if self.peek() == Some(b'\r') {
            self.i += 1;
        }
        if self.peek() == Some(b'\n') {
            self.i += 1;
        }
    }

    /// The value of the field starting here, the cursor left after it and its trailing
    /// blanks: NaN when empty, else the number it writes (Rust's f64 parser reads what the
    /// fast parser declines); None, the cursor within the field, when it is not one.
    #[inline]
    fn field(&mut self) -> Option<f64> {
        self.skip_blanks();
        if self.peek() == Some(b',') || self.at_line_end() {
            return Some(f64::NAN);
        }
        let start = self.i;
        let parsed = short_decimal(&self.bytes[start..])
            .map(Ok)
            .unwrap_or_else(|| fast_float2::parse_partial::<f64, _>(&self.bytes[start..]));
        let value = match parsed {
            Ok((v, used)) => {
                self.i += used;
                v
            }
            Err(_) => {
                let end = self.field_end();
                let v = std::str::from_utf8(&self.bytes[start..end])
                    .ok()?
                    .trim()
                    .parse()
                    .ok()?;
                self.i = end;
                v
            }
        };
        self.skip_blanks();
        Some(value)
    }

    /// Where the field the cursor is in ends (at `,`, `\r` or `\n`).
    fn field_end(&self) -> usize {
        let rest = &self.bytes[self.i..];
        self.i + memchr::memchr3(b',', b'\r', b'\n', rest).unwrap_or(rest.len())
    }

    /// The text of the field the cursor is in, from its start (back to the last comma or
    /// line start) to its end, trimmed.
    fn field_text(&self) -> String {
        let before = &self.bytes[..self.i];
        let start = memchr::memrchr2(b',', b'\n', before).map_or(0, |k| k + 1);
        let end = self.field_end();
        String::from_utf8_lossy(self.bytes[start..end].trim_ascii()).into_owned()
    }

    /// The commas left on the current line.
    fn commas_left(&self) -> usize {
        let rest = &self.bytes[self.i..];
        let end = memchr::memchr(b'\n', rest).unwrap_or(rest.len());
        memchr::memchr_iter(b',', &rest[..end]).count()
    }
}

/// Powers of ten exact in f64 (10^0 ..= 10^22).
const EXACT_POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Largest integer below which every integer is exact in f64 (2^53).
const EXACT_INTEGERS: u64 = 1 << 53;

/// The number at the start of `b` and the bytes it takes, when it is a plain decimal
/// (optional sign, digits, optional point and digits, no exponent) whose digits form an
/// integer m below 2^53 with at most 22 after the point: then m / 10^k is the correctly
/// rounded value, both operands being exact (Clinger's fast path, the one fast_float takes
/// first for such numbers, so the value is the same bit for bit). None for anything else,
/// which the general parser reads.
#[inline]
fn short_decimal(b: &[u8]) -> Option<(f64, usize)> {
    let negative = b.first() == Some(&b'-');
    let mut i = usize::from(matches!(b.first(), Some(b'-' | b'+')));
    let (mut m, mut digits, mut after_point) = (0u64, 0usize, None);
    while let Some(&c) = b.get(i) {
        match c {
            b'0'..=b'9' => {
                m = m.wrapping_mul(10).wrapping_add(u64::from(c - b'0'));
                digits += 1;
                after_point = after_point.map(|k: usize| k + 1);
            }
            b'.' if after_point.is_none() => after_point = Some(0),
            _ => break,
        }
        i += 1;
    }
    let k = after_point.unwrap_or(0);
    let exponent = matches!(b.get(i), Some(b'e' | b'E'));
    if digits == 0 || digits > 19 || m >= EXACT_INTEGERS || k > 22 || exponent {
        return None;
    }
    let v = m as f64 / EXACT_POWERS_OF_TEN[k];
    Some((if negative { -v } else { v }, i))
}

/// `e` (a line index within chunk `i`) with its 1-based file line: the header is line 1,
/// the body starts at line 2.
fn at_file_line(
    e: RowError,
    bytes: &[u8],
    header_end: usize,
    chunks: &[&[u8]],
    i: usize,
) -> RowError {
    let before: usize = chunks[..i].iter().map(|c| c.len()).sum();
    let start = (header_end + 1 + before).min(bytes.len());
    let first = 2 + memchr::memchr_iter(b'\n', &bytes[header_end + 1..start]).count();
    match e {
        RowError::NotNumber { line, column, text } => RowError::NotNumber {
            line: first + line,
            column,
            text,
        },
        RowError::Fields {
            line,
            found,
            expected,
        } => RowError::Fields {
            line: first + line,
            found,
            expected,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain-decimal fast path gives Rust's own correctly rounded value, bit for bit, on
    /// decimals of every length and scale (pseudo-random digits), and leaves exponents,
    /// long mantissas and non-numbers to the general parser.
    #[test]
    fn short_decimals_are_read_exactly() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut taken = 0;
        for _ in 0..200_000 {
            let r = next();
            let int_digits = (r % 8) as usize;
            let frac_digits = ((r >> 8) % 18) as usize;
            let digit = |x: u64| char::from(b'0' + (x % 10) as u8);
            let mut text = String::new();
            if (r >> 16) % 3 == 0 {
                text.push('-');
            }
            (0..int_digits).for_each(|_| text.push(digit(next())));
            if frac_digits > 0 || int_digits == 0 {
                text.push('.');
            }
            (0..frac_digits.max(usize::from(int_digits == 0)))
                .for_each(|_| text.push(digit(next())));
            let want: f64 = text.parse().unwrap();
            if let Some((v, used)) = short_decimal(text.as_bytes()) {
                assert_eq!(v.to_bits(), want.to_bits(), "{text}");
                assert_eq!(used, text.len(), "{text}");
                taken += 1;
            }
        }
        assert!(taken > 100_000, "{taken} of 200000 taken by the fast path");
        for other in [
            "1e5",
            "2.5E-3",
            "12345678901234567890",
            "inf",
            "nan",
            ".",
            "-",
            "",
        ] {
            assert_eq!(short_decimal(other.as_bytes()), None, "{other}");
        }
        assert_eq!(short_decimal(b"-0"), Some((-0.0, 2)));
        assert_eq!(short_decimal(b"1.5,2"), Some((1.5, 3)));
    }

    fn ok(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
        parse(text.as_bytes()).expect("plain").expect("parses")
    }

    #[test]
    fn columns_missing_values_and_line_ends() {
        let (names, cols) = ok("t, a,b\r\n0,1.5,\n\n0.01,-2e-3, 7 \r\n");
        assert_eq!(names, ["t", "a", "b"]);
        assert_eq!(cols[0], [0.0, 0.01]);
        assert_eq!(cols[1], [1.5, -2e-3]);
        assert!(cols[2][0].is_nan());
        assert_eq!(cols[2][1], 7.0);
        // Forms only Rust's parser takes are still numbers.
        let (_, cols) = ok("x\n+1.5\ninf\n");
        assert_eq!(cols[0], [1.5, f64::INFINITY]);
    }

    #[test]
    fn errors_name_the_file_line_across_chunks() {
        // Enough rows for several chunks; the bad field far down the file.
        let mut text = String::from("t,x\n");
        for i in 0..400_000 {
            text.push_str(&format!("{i},{}\n", i % 7));
        }
        text.push_str("400000,abc\n");
        let e = parse(text.as_bytes()).unwrap().unwrap_err();
        assert_eq!(
            e,
            RowError::NotNumber {
                line: 400_002,
                column: "x".into(),
                text: "abc".into()
            }
        );
        let (_, cols) = ok(&text.replace("abc", "1"));
        assert_eq!(cols[0].len(), 400_001);
        assert_eq!(cols[0][399_999], 399_999.0);
        let e = parse(b"t,x\n0,1\n1,2,3\n").unwrap().unwrap_err();
        assert_eq!(
            e,
            RowError::Fields {
                line: 3,
                found: 3,
                expected: 2
            }
        );
    }

    #[test]
    fn a_column_not_kept_is_parsed_and_not_returned() {
        let keep = |n: &str, _: &[String]| n != "u";
        // Blank lines inside several chunks: the kept columns' gaps are closed.
        let mut text = String::from("t,u,x\n");
        for i in 0..300_000 {
            text.push_str(&format!("{i},{},{}\n", i % 3, i % 7));
            if i % 100_000 == 0 {
                text.push('\n');
            }
        }
        let (names, cols) = parse_keeping(text.as_bytes(), &keep).unwrap().unwrap();
        assert_eq!(names, ["t", "x"]);
        assert_eq!(cols[0].len(), 300_000);
        assert_eq!(cols[0][299_999], 299_999.0);
        assert_eq!(cols[1][299_999], (299_999 % 7) as f64);
        // A field of the dropped column that is not a number is the same error as when the
        // column is kept.
        let bad = text.replace("\n5,2,5\n", "\n5,two,5\n");
        let dropped = parse_keeping(bad.as_bytes(), &keep).unwrap().unwrap_err();
        assert_eq!(dropped, parse(bad.as_bytes()).unwrap().unwrap_err());
        assert_eq!(
            dropped,
            RowError::NotNumber {
                line: 8,
                column: "u".into(),
                text: "two".into()
            }
        );
    }

    #[test]
    fn a_byte_order_mark_is_not_part_of_the_first_name() {
        let (names, cols) = ok("\u{feff}t,x\n0,1\n");
        assert_eq!(names, ["t", "x"]);
        assert_eq!(cols[1], [1.0]);
    }

    #[test]
    fn quoted_or_irregular_headers_are_left_to_the_general_reader() {
        assert!(parse(b"\"t\",x\n0,1\n").is_none());
        assert!(parse(b"t,x\n0,\"1\"\n").is_none());
        assert!(parse(b"t,t\n0,1\n").is_none());
        assert!(parse(b"t,,x\n0,1,2\n").is_none());
    }
}
