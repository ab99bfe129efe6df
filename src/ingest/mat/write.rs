//! Writing level-5 MAT files (little-endian, uncompressed), the reader's own format: real
//! double arrays, char arrays (UTF-16 code units), structs and cell arrays, every element
//! padded to 8 bytes as the format requires. What mavid writes (`linearize --export mat`)
//! is read back by [`super::MatFile`] in the tests.

use super::{MatValue, MatVar, HEADER_LEN, MI_DOUBLE, MI_INT32, MI_INT8, MI_MATRIX, MI_UINT16};
use super::{MI_UINT32, VERSION_5};

/// MATLAB array classes as the array-flags element writes them.
const MX_CELL: u32 = 1;
/// Struct class.
const MX_STRUCT: u32 = 2;
/// Char class.
const MX_CHAR: u32 = 4;
/// Double class.
const MX_DOUBLE: u32 = 6;
/// Longest struct field name the file states (with its NUL): MATLAB's own 32 (names of up
/// to 31 characters).
const FIELD_NAME_LEN: usize = 32;

/// A data element: its type, byte count, the bytes, zero padding to 8.
fn element(out: &mut Vec<u8>, ty: u32, bytes: &[u8]) {
    out.extend_from_slice(&ty.to_le_bytes());
    out.extend_from_slice(&(bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(bytes);
    out.resize(out.len() + (8 - bytes.len() % 8) % 8, 0);
}

/// The array-flags, dimensions and name elements every array starts with.
fn array_head(out: &mut Vec<u8>, class: u32, dims: &[usize], name: &str) {
    let mut flags = class.to_le_bytes().to_vec();
    flags.extend_from_slice(&[0; 4]);
    element(out, MI_UINT32, &flags);
    let d: Vec<u8> = dims
        .iter()
        .flat_map(|&n| (n as i32).to_le_bytes())
        .collect();
    element(out, MI_INT32, &d);
    element(out, MI_INT8, name.as_bytes());
}

/// One array (a variable, a struct field or a cell) as a complete miMATRIX element.
fn matrix(v: &MatValue, name: &str) -> Result<Vec<u8>, String> {
    let mut body = Vec::new();
    match v {
        MatValue::Numeric { dims, data, .. } => {
            array_head(&mut body, MX_DOUBLE, dims, name);
            let b: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
            element(&mut body, MI_DOUBLE, &b);
        }
        MatValue::Char { dims, chars } => {
            array_head(&mut body, MX_CHAR, dims, name);
            let mut units = Vec::new();
            for c in chars {
                let mut buf = [0u16; 2];
                for u in c.encode_utf16(&mut buf) {
                    units.extend_from_slice(&u.to_le_bytes());
                }
            }
            element(&mut body, MI_UINT16, &units);
        }
        MatValue::Struct {
            dims,
            fields,
            elems,
        } => {
            array_head(&mut body, MX_STRUCT, dims, name);
            element(&mut body, MI_INT32, &(FIELD_NAME_LEN as i32).to_le_bytes());
            let mut names = Vec::new();
            for f in fields {
                if f.len() >= FIELD_NAME_LEN || !f.is_ascii() {
                    return Err(format!(
                        "struct field \"{f}\": a MAT field name has at most {} ASCII characters",
                        FIELD_NAME_LEN - 1
                    ));
                }
                let mut n = f.as_bytes().to_vec();
                n.resize(FIELD_NAME_LEN, 0);
                names.extend(n);
            }
            element(&mut body, MI_INT8, &names);
            for e in elems {
                for x in e {
                    body.extend(matrix(x, "")?);
                }
            }
        }
        MatValue::Cell { dims, elems } => {
            array_head(&mut body, MX_CELL, dims, name);
            for x in elems {
                body.extend(matrix(x, "")?);
            }
        }
        MatValue::Unsupported { what, .. } => {
            return Err(format!("\"{name}\": a {what} array is not written"))
        }
    }
    let mut out = Vec::with_capacity(body.len() + 8);
    element(&mut out, MI_MATRIX, &body);
    Ok(out)
}

/// The bytes of a MAT file holding `vars` (header text `description`, cut to 116 bytes).
/// Errors on a value it does not write (an array kept aside by the reader, a struct field name
/// MATLAB would refuse).
pub fn to_bytes(vars: &[MatVar], description: &str) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    let text: String = format!("MATLAB 5.0 MAT-file, {description}")
        .chars()
        .filter(char::is_ascii)
        .take(116)
        .collect();
    out.extend_from_slice(text.as_bytes());
    out.resize(116, b' ');
    out.resize(124, 0);
    out.extend_from_slice(&VERSION_5.to_le_bytes());
    out.extend_from_slice(b"IM");
    debug_assert_eq!(out.len(), HEADER_LEN);
    for v in vars {
        out.extend(matrix(&v.value, &v.name)?);
    }
    Ok(out)
}

/// A real double matrix of `rows` x `cols` from row-major values.
pub fn matrix_value(rows: usize, cols: usize, row_major: &[f64]) -> MatValue {
    let data = (0..cols)
        .flat_map(|j| (0..rows).map(move |i| row_major[i * cols + j]))
        .collect();
    MatValue::Numeric {
        class: super::NumClass::Double,
        dims: vec![rows, cols],
        data,
    }
}

/// A 1 x n char row.
pub fn text_value(s: &str) -> MatValue {
    let chars: Vec<char> = s.chars().collect();
    MatValue::Char {
        dims: vec![1, chars.len()],
        chars,
    }
}

/// A 1 x n cell array of char rows (a list of names, as MATLAB's `{'u', 'w'}`).
pub fn names_value(names: &[String]) -> MatValue {
    MatValue::Cell {
        dims: vec![1, names.len()],
        elems: names.iter().map(|n| text_value(n)).collect(),
    }
}

/// A 1x1 struct of named fields.
pub fn struct_value(fields: Vec<(String, MatValue)>) -> MatValue {
    let (names, values): (Vec<String>, Vec<MatValue>) = fields.into_iter().unzip();
    MatValue::Struct {
        dims: vec![1, 1],
        fields: names,
        elems: vec![values],
    }
}
