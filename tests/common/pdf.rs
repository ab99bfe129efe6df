//! The text of a PDF without external tools, for the report and pipeline tests.

use std::io::Read;

/// Drops all whitespace: extracted text breaks lines and joins separate text elements in
/// its own way (krilla writes one string per glyph), so texts are compared without it.
pub fn squash(s: &str) -> String {
    s.chars().filter(|c| !c.is_whitespace()).collect()
}

fn find(hay: &[u8], needle: &[u8], from: usize) -> Option<usize> {
    hay.get(from..)?
        .windows(needle.len())
        .position(|w| w == needle)
        .map(|i| i + from)
}

/// Every stream of the PDF, inflated where it is FlateDecode.
fn streams(pdf: &[u8]) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut pos = 0;
    while let Some(s) = find(pdf, b"stream\n", pos) {
        if s >= 3 && &pdf[s - 3..s] == b"end" {
            pos = s + 7;
            continue;
        }
        let dict_start = pdf[..s].windows(3).rposition(|w| w == b"obj").unwrap_or(0);
        let dict = String::from_utf8_lossy(&pdf[dict_start..s]).to_string();
        let len: usize = dict
            .split("/Length ")
            .nth(1)
            .and_then(|r| r.split(|c: char| !c.is_ascii_digit()).next())
            .and_then(|n| n.parse().ok())
            .expect("stream length");
        let raw = &pdf[s + 7..s + 7 + len];
        if dict.contains("/FlateDecode") {
            let mut d = Vec::new();
            flate2::read::ZlibDecoder::new(raw)
                .read_to_end(&mut d)
                .expect("inflate");
            out.push(d);
        } else {
            out.push(raw.to_vec());
        }
        pos = s + 7 + len;
    }
    out
}

fn hex(s: &str) -> u32 {
    u32::from_str_radix(s, 16).unwrap()
}

/// The text of a PDF without external tools: glyph codes of every `(...) Tj` / `<...> Tj`
/// string in page order (2-byte CIDs, Identity-H), mapped through the ToUnicode CMaps.
pub fn pdf_text(pdf: &[u8]) -> String {
    let all = streams(pdf);
    let mut map = std::collections::HashMap::new();
    for s in &all {
        let t = String::from_utf8_lossy(s);
        if !t.contains("begincmap") {
            continue;
        }
        for block in t.split("beginbfchar").skip(1) {
            let body = block.split("endbfchar").next().unwrap();
            let codes: Vec<&str> = body
                .split(['<', '>'])
                .map(str::trim)
                .filter(|x| !x.is_empty())
                .collect();
            for pair in codes.chunks(2) {
                let dst: String = pair[1]
                    .as_bytes()
                    .chunks(4)
                    .filter_map(|c| char::from_u32(hex(std::str::from_utf8(c).unwrap())))
                    .collect();
                map.insert(hex(pair[0]), dst);
            }
        }
    }
    assert!(!map.is_empty(), "the PDF has no ToUnicode map");
    let mut text = String::new();
    for s in all.iter().filter(|s| find(s, b"Tj", 0).is_some()) {
        let mut i = 0;
        while i < s.len() {
            let mut bytes = Vec::new();
            if s[i] == b'(' {
                i += 1;
                while s[i] != b')' {
                    if s[i] == b'\\' {
                        i += 1;
                        let mut v = 0u32;
                        let mut k = 0;
                        while k < 3 && s[i].is_ascii_digit() {
                            v = v * 8 + (s[i] - b'0') as u32;
                            i += 1;
                            k += 1;
                        }
                        if k == 0 {
                            bytes.push(match s[i] {
                                b'n' => b'\n',
                                b'r' => b'\r',
                                b't' => b'\t',
                                b'b' => 8,
                                b'f' => 12,
                                c => c,
                            });
                            i += 1;
                        } else {
                            bytes.push(v as u8);
                        }
                    } else {
                        bytes.push(s[i]);
                        i += 1;
                    }
                }
            } else if s[i] == b'<' && s.get(i + 1) != Some(&b'<') {
                let end = find(s, b">", i).unwrap();
                let h = std::str::from_utf8(&s[i + 1..end]).unwrap();
                bytes = (0..h.len() / 2)
                    .map(|k| hex(&h[2 * k..2 * k + 2]) as u8)
                    .collect();
                i = end;
            } else {
                i += 1;
                continue;
            }
            for c in bytes.chunks(2) {
                if c.len() == 2 {
                    if let Some(u) = map.get(&((c[0] as u32) << 8 | c[1] as u32)) {
                        text.push_str(u);
                    }
                }
            }
            i += 1;
        }
    }
    text
}

pub fn page_count(pdf: &[u8]) -> usize {
    let t = String::from_utf8_lossy(pdf);
    let c = t.split("/Type/Pages/Count ").nth(1).expect("a page tree");
    c.split(|ch: char| !ch.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap()
}
