//! A small MATLAB level-5 MAT writer for the tests (the reader's own tests include it too):
//! doubles, int32, logical, char arrays (UTF-16 as MATLAB writes them, or UTF-8), structs,
//! struct arrays and cell arrays, little- or big-endian, each variable optionally in a
//! zlib-compressed element. Names and data of 4 bytes or less use the small-data-element tag,
//! as MATLAB writes them.
#![allow(dead_code)]

use flate2::{write::ZlibEncoder, Compression};
use std::io::Write;

/// A value to write.
#[derive(Debug, Clone)]
pub enum W {
    /// A double array: dimensions and column-major values.
    Num(Vec<usize>, Vec<f64>),
    /// An int32 array.
    Int(Vec<usize>, Vec<i32>),
    /// A logical array.
    Bool(Vec<usize>, Vec<bool>),
    /// A 1 x n char row stored as UTF-16 units (`miUINT16`).
    Str(String),
    /// A 1 x n char row stored as `miUTF8`.
    Utf8(String),
    /// An n x k char matrix (rows padded with blanks), stored as UTF-16 units.
    Rows(Vec<String>),
    /// A 1x1 struct.
    Struct(Vec<(String, W)>),
    /// A 1 x n struct array: field names, then per element the values in field order.
    StructArray(Vec<String>, Vec<Vec<W>>),
    /// A cell array: dimensions and column-major cells.
    Cell(Vec<usize>, Vec<W>),
    /// A complex double scalar (kept aside by the reader).
    Complex(f64, f64),
}

/// A double scalar.
pub fn num(x: f64) -> W {
    W::Num(vec![1, 1], vec![x])
}

/// A double column vector.
pub fn col(v: &[f64]) -> W {
    W::Num(vec![v.len(), 1], v.to_vec())
}

/// How a file is written.
#[derive(Debug, Clone, Copy)]
pub struct Opts {
    /// Each variable in an miCOMPRESSED element.
    pub compress: bool,
    /// 'MI' byte order.
    pub big_endian: bool,
}

/// Little-endian, uncompressed.
pub const PLAIN: Opts = Opts {
    compress: false,
    big_endian: false,
};
/// Little-endian, compressed (what MATLAB's default `save` writes).
pub const COMPRESSED: Opts = Opts {
    compress: true,
    big_endian: false,
};

struct Out {
    be: bool,
    b: Vec<u8>,
}

impl Out {
    fn u32(&mut self, x: u32) {
        let w = if self.be {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        };
        self.b.extend_from_slice(&w);
    }
    fn pad(&mut self) {
        while !self.b.len().is_multiple_of(8) {
            self.b.push(0);
        }
    }
    /// One element: small format for 1..4 bytes, else an 8-byte tag and padded data.
    fn element(&mut self, ty: u32, data: &[u8]) {
        if !data.is_empty() && data.len() <= 4 {
            if self.be {
                self.b.extend_from_slice(&(data.len() as u16).to_be_bytes());
                self.b.extend_from_slice(&(ty as u16).to_be_bytes());
            } else {
                self.b.extend_from_slice(&(ty as u16).to_le_bytes());
                self.b.extend_from_slice(&(data.len() as u16).to_le_bytes());
            }
            self.b.extend_from_slice(data);
            self.pad();
            return;
        }
        self.u32(ty);
        self.u32(data.len() as u32);
        self.b.extend_from_slice(data);
        self.pad();
    }
    fn words<T: Copy>(&self, v: &[T], f: impl Fn(T) -> ([u8; 8], usize)) -> Vec<u8> {
        let mut d = Vec::new();
        for &x in v {
            let (w, n) = f(x);
            let mut w = w[..n].to_vec();
            if self.be {
                w.reverse();
            }
            d.extend_from_slice(&w);
        }
        d
    }
}

fn le8<const N: usize>(b: [u8; N]) -> ([u8; 8], usize) {
    let mut w = [0u8; 8];
    w[..N].copy_from_slice(&b);
    (w, N)
}

/// The miMATRIX body of `v` named `name`.
fn matrix(o: &mut Out, name: &str, v: &W) {
    let mut m = Out {
        be: o.be,
        b: Vec::new(),
    };
    let (class, flags, dims): (u32, u32, Vec<usize>) = match v {
        W::Num(d, _) => (6, 0, d.clone()),
        W::Complex(..) => (6, 0x0800, vec![1, 1]),
        W::Int(d, _) => (12, 0, d.clone()),
        W::Bool(d, _) => (9, 0x0200, d.clone()),
        W::Str(s) | W::Utf8(s) => (4, 0, vec![1, s.chars().count()]),
        W::Rows(r) => {
            let k = r.iter().map(|s| s.chars().count()).max().unwrap_or(0);
            (4, 0, vec![r.len(), k])
        }
        W::Struct(_) => (2, 0, vec![1, 1]),
        W::StructArray(_, e) => (2, 0, vec![1, e.len()]),
        W::Cell(d, _) => (1, 0, d.clone()),
    };
    let fw = m.words(&[class | flags, 0], |x: u32| le8(x.to_le_bytes()));
    m.element(6, &fw);
    let dw = m.words(&dims.iter().map(|&d| d as i32).collect::<Vec<_>>(), |x| {
        le8(x.to_le_bytes())
    });
    m.element(5, &dw);
    m.element(1, name.as_bytes());
    contents(&mut m, v);
    o.u32(14);
    o.u32(m.b.len() as u32);
    o.b.extend_from_slice(&m.b);
}

fn utf16(o: &Out, chars: &[char]) -> Vec<u8> {
    let units: Vec<u16> = chars.iter().map(|&c| c as u32 as u16).collect();
    o.words(&units, |x| le8(x.to_le_bytes()))
}

fn contents(m: &mut Out, v: &W) {
    match v {
        W::Num(_, x) => {
            let d = m.words(x, |x| le8(x.to_le_bytes()));
            m.element(9, &d);
        }
        W::Complex(re, im) => {
            for x in [re, im] {
                let d = m.words(&[*x], |x| le8(x.to_le_bytes()));
                m.element(9, &d);
            }
        }
        W::Int(_, x) => {
            let d = m.words(x, |x| le8(x.to_le_bytes()));
            m.element(5, &d);
        }
        W::Bool(_, x) => {
            let d: Vec<u8> = x.iter().map(|&b| b as u8).collect();
            m.element(2, &d);
        }
        W::Str(s) => {
            let d = utf16(m, &s.chars().collect::<Vec<_>>());
            m.element(4, &d);
        }
        W::Utf8(s) => m.element(16, s.as_bytes()),
        W::Rows(r) => {
            let k = r.iter().map(|s| s.chars().count()).max().unwrap_or(0);
            let rows: Vec<Vec<char>> = r
                .iter()
                .map(|s| format!("{s:<k$}").chars().collect())
                .collect();
            let mut cm = Vec::new();
            for j in 0..k {
                for row in &rows {
                    cm.push(row[j]);
                }
            }
            let d = utf16(m, &cm);
            m.element(4, &d);
        }
        W::Struct(f) => {
            let names: Vec<String> = f.iter().map(|x| x.0.clone()).collect();
            let vals: Vec<W> = f.iter().map(|x| x.1.clone()).collect();
            struct_body(m, &names, &[vals]);
        }
        W::StructArray(names, elems) => struct_body(m, names, elems),
        W::Cell(_, cells) => {
            for c in cells {
                matrix(m, "", c);
            }
        }
    }
}

fn struct_body(m: &mut Out, names: &[String], elems: &[Vec<W>]) {
    let len = names.iter().map(|n| n.len() + 1).max().unwrap_or(1).max(8);
    let lw = m.words(&[len as i32], |x| le8(x.to_le_bytes()));
    m.element(5, &lw);
    let mut nb = Vec::new();
    for n in names {
        let mut b = n.as_bytes().to_vec();
        b.resize(len, 0);
        nb.extend_from_slice(&b);
    }
    m.element(1, &nb);
    for e in elems {
        for v in e {
            matrix(m, "", v);
        }
    }
}

/// The bytes of a MAT file holding `vars`.
pub fn mat_file(vars: &[(&str, W)], o: Opts) -> Vec<u8> {
    let mut out = Out {
        be: o.big_endian,
        b: Vec::new(),
    };
    let mut text = b"MATLAB 5.0 MAT-file, written by the mavid tests".to_vec();
    text.resize(116, b' ');
    out.b.extend_from_slice(&text);
    out.b.extend_from_slice(&[0u8; 8]);
    if o.big_endian {
        out.b.extend_from_slice(&[0x01, 0x00]);
        out.b.extend_from_slice(b"MI");
    } else {
        out.b.extend_from_slice(&[0x00, 0x01]);
        out.b.extend_from_slice(b"IM");
    }
    for (name, v) in vars {
        let mut el = Out {
            be: o.big_endian,
            b: Vec::new(),
        };
        matrix(&mut el, name, v);
        if o.compress {
            let mut z = ZlibEncoder::new(Vec::new(), Compression::default());
            z.write_all(&el.b).unwrap();
            let c = z.finish().unwrap();
            out.u32(15);
            out.u32(c.len() as u32);
            out.b.extend_from_slice(&c);
        } else {
            out.b.extend_from_slice(&el.b);
        }
    }
    out.b
}
