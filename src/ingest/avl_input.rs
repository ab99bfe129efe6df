//! AVL's input files: the geometry file (`.avl`: title, Mach, symmetry, reference area, chord
//! and span, moment reference point) and the mass file (`.mass`: unit lines, then one line per
//! item with mass, CG position and own inertias, with `*` multiplier and `+` adder lines), as
//! AVL's documentation (avl_doc.txt, "Input Files" and "Mass Input File") describes them.
//!
//! Both use AVL's geometry axes, x aft, y right, z up. Lengths in the geometry file are in the
//! user's unit (the mass file's `Lunit` says how many metres that is); the mass file's values
//! are in `Munit` and `Lunit`, inertias in `Munit Lunit^2`.

use super::avl::AvlError;
use super::mass::{self, combine, tensor_from, Frame, MassData, MassError, Part, Products};
use nalgebra::Vector3;
use std::path::Path;

/// The reference quantities of an AVL geometry file, in its own length unit.
#[derive(Debug, Clone, PartialEq)]
pub struct AvlGeometry {
    /// The configuration name (the file's first line).
    pub title: String,
    /// Default Mach number.
    pub mach: f64,
    /// Reference area `Sref` (length unit squared).
    pub sref: f64,
    /// Reference chord `Cref`.
    pub cref: f64,
    /// Reference span `Bref`.
    pub bref: f64,
    /// Moment reference point `Xref, Yref, Zref` (x aft, y right, z up).
    pub reference_point: [f64; 3],
}

/// The file's lines without comments (`#` or `!` starts one) and blank lines, with their
/// 1-based numbers.
fn data_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines().enumerate().filter_map(|(i, l)| {
        let l = l.split('!').next().unwrap_or("");
        let t = l.trim();
        (!t.is_empty() && !t.starts_with('#')).then_some((i + 1, t))
    })
}

/// The first `n` numbers of a header line (AVL reads them free-format; words after them are
/// labels).
fn numbers(file: &str, line: Option<(usize, &str)>, names: &[&str]) -> Result<Vec<f64>, AvlError> {
    let Some((no, text)) = line else {
        return Err(AvlError::Missing {
            file: file.to_string(),
            field: format!("{} (the geometry file ends before it)", names.join(", ")),
        });
    };
    let toks: Vec<&str> = text.split_whitespace().collect();
    names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let t = toks.get(k).copied().unwrap_or("");
            t.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| AvlError::NotNumber {
                    file: file.to_string(),
                    line: no,
                    field: name.to_string(),
                    text: crate::format::excerpt(t),
                })
        })
        .collect()
}

/// Parses the header of an AVL geometry file: title, Mach, `iYsym iZsym Zsym`,
/// `Sref Cref Bref`, `Xref Yref Zref` (the surfaces and bodies after them are not read).
/// Errors name the line and the field; Sref, Cref and Bref must be positive.
pub fn parse_geometry(text: &str, file: &str) -> Result<AvlGeometry, AvlError> {
    let mut lines = data_lines(text);
    let title = lines
        .next()
        .map(|(_, t)| t.to_string())
        .ok_or_else(|| AvlError::Missing {
            file: file.to_string(),
            field: "the title line (the file is empty)".into(),
        })?;
    let mach = numbers(file, lines.next(), &["Mach"])?[0];
    numbers(file, lines.next(), &["iYsym", "iZsym", "Zsym"])?;
    let refs_line = lines.next();
    let refs = numbers(file, refs_line, &["Sref", "Cref", "Bref"])?;
    if let Some(k) = refs.iter().position(|v| *v <= 0.0) {
        return Err(AvlError::NotNumber {
            file: file.to_string(),
            line: refs_line.map_or(0, |l| l.0),
            field: ["Sref", "Cref", "Bref"][k].into(),
            text: format!("{} (a reference quantity must be positive)", refs[k]),
        });
    }
    let p = numbers(file, lines.next(), &["Xref", "Yref", "Zref"])?;
    Ok(AvlGeometry {
        title,
        mach,
        sref: refs[0],
        cref: refs[1],
        bref: refs[2],
        reference_point: [p[0], p[1], p[2]],
    })
}

/// Reads an AVL geometry file's header; see [`parse_geometry`].
pub fn read_geometry(path: &Path) -> Result<AvlGeometry, AvlError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| AvlError::Io {
        file: file.clone(),
        source: e,
    })?;
    parse_geometry(&text, &file)
}

/// AVL's geometry axes: x aft, y right, z up.
pub fn avl_frame() -> Frame {
    Frame::parse("x=aft y=right z=up").expect("a right-handed frame")
}

/// Values per mass-file data line: mass, x, y, z, Ixx, Iyy, Izz, then optionally Ixy, Ixz,
/// Iyz.
const MASS_COLUMNS: [&str; 10] = [
    "mass", "x", "y", "z", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz",
];

/// A mass file's unit line `Lunit = 0.0254 m`: the magnitude times the named unit, in SI.
fn unit_line(file: &str, no: usize, text: &str) -> Result<(String, f64), MassError> {
    let (key, rest) = text.split_once('=').unwrap_or((text, ""));
    let key = key.trim().to_string();
    let mut toks = rest.split_whitespace();
    let bad = |why: String| MassError::Field {
        file: file.to_string(),
        line: no,
        field: key.clone(),
        why,
    };
    let v: f64 = toks
        .next()
        .and_then(|t| t.parse().ok())
        .filter(|v: &f64| v.is_finite() && *v > 0.0)
        .ok_or_else(|| bad(format!("\"{}\" is not a positive number", rest.trim())))?;
    let unit = toks.next().unwrap_or("");
    let scale = match key.as_str() {
        "Lunit" => mass::length_scale(unit).filter(|_| !unit.is_empty()),
        "Munit" => mass::mass_scale(unit).filter(|_| !unit.is_empty()),
        _ => Some(1.0),
    };
    let scale = scale.ok_or_else(|| {
        bad(format!(
            "unit \"{unit}\" is not one mavid knows (m, cm, mm, in, ft; kg, g, lb)"
        ))
    })?;
    Ok((key, v * scale))
}

/// Reads a mass-file data, `*` or `+` line into numbers.
fn mass_numbers(file: &str, no: usize, text: &str) -> Result<Vec<f64>, MassError> {
    text.split_whitespace()
        .enumerate()
        .map(|(k, t)| {
            t.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| MassError::Field {
                    file: file.to_string(),
                    line: no,
                    field: MASS_COLUMNS.get(k).unwrap_or(&"value").to_string(),
                    why: format!("\"{}\" is not a number", crate::format::excerpt(t)),
                })
        })
        .collect()
}

/// One item line: values times the current multipliers plus the adders, in SI; 7 values (no
/// products) or 10.
fn item(
    file: &str,
    no: usize,
    v: &[f64],
    (mul, add): (&[f64; 10], &[f64; 10]),
    (lu, mu): (f64, f64),
    products: Products,
) -> Result<Part, MassError> {
    if v.len() != 7 && v.len() != 10 {
        return Err(MassError::Field {
            file: file.to_string(),
            line: no,
            field: "mass x y z Ixx Iyy Izz [Ixy Ixz Iyz]".into(),
            why: format!(
                "{} values: an item line holds 7 (no products of inertia) or 10",
                v.len()
            ),
        });
    }
    let x: Vec<f64> = (0..10)
        .map(|k| v.get(k).copied().unwrap_or(0.0) * mul[k] + add[k])
        .collect();
    if x[0] < 0.0 {
        return Err(MassError::Field {
            file: file.to_string(),
            line: no,
            field: "mass".into(),
            why: format!("negative mass {}", x[0]),
        });
    }
    let iu = mu * lu * lu;
    let own = [x[4], x[5], x[6], x[7], x[8], x[9]].map(|i| i * iu);
    Ok((
        x[0] * mu,
        Vector3::new(x[1], x[2], x[3]) * lu,
        tensor_from(own, products),
    ))
}

/// Parses an AVL mass file into the total mass, CG and inertia about the CG (SI, AVL's axes x
/// aft, y right, z up). `Lunit` and `Munit` lines are required (without them the file's
/// numbers have no SI meaning); `g`, `rho` and `Tunit` are read and not used. `products`
/// says what the items' own products of inertia mean (AVL's documentation does not define
/// their sign; most files give none).
pub fn parse_mass(text: &str, file: &str, products: Products) -> Result<MassData, MassError> {
    let (mut lu, mut mu) = (None, None);
    let (mut mul, mut add) = ([1.0; 10], [0.0; 10]);
    let mut parts = Vec::new();
    for (no, t) in data_lines(text) {
        if let Some(rest) = t.strip_prefix('*').or_else(|| t.strip_prefix('+')) {
            let v = mass_numbers(file, no, rest)?;
            let target = if t.starts_with('*') {
                &mut mul
            } else {
                &mut add
            };
            for (k, x) in v.iter().take(10).enumerate() {
                target[k] = *x;
            }
        } else if t.contains('=') {
            let (key, v) = unit_line(file, no, t)?;
            match key.as_str() {
                "Lunit" => lu = Some(v),
                "Munit" => mu = Some(v),
                _ => {}
            }
        } else {
            let (l, m) = lu.zip(mu).ok_or_else(|| MassError::Format {
                file: file.to_string(),
                why: format!("line {no}: an item before the Lunit and Munit lines (\"Lunit = 0.0254 m\", \"Munit = 0.001 kg\"): its numbers have no unit"),
            })?;
            let v = mass_numbers(file, no, t)?;
            parts.push(item(file, no, &v, (&mul, &add), (l, m), products)?);
        }
    }
    let total: f64 = parts.iter().map(|p| p.0).sum();
    if parts.is_empty() || total.is_nan() || total <= 0.0 {
        return Err(MassError::Format {
            file: file.to_string(),
            why: "no item with positive mass".into(),
        });
    }
    let (cg, j) = combine(&parts, total);
    if !total.is_finite() || cg.iter().chain(j.iter()).any(|x| !x.is_finite()) {
        return Err(MassError::Format {
            file: file.to_string(),
            why: "the items' mass, CG or inertia sum overflows: values beyond any aircraft's"
                .into(),
        });
    }
    Ok(MassData {
        file: file.to_string(),
        mass: total,
        cg: Some(cg),
        tensor: Some(j),
        frame: avl_frame(),
        notes: vec![
            format!("{} item(s), total {total:.6} kg", parts.len()),
            "AVL geometry axes x aft, y right, z up; inertia about the combined CG by the parallel-axis theorem".into(),
        ],
    })
}

/// Reads an AVL mass file; see [`parse_mass`].
pub fn read_mass(path: &Path, products: Products) -> Result<MassData, MassError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| MassError::Io {
        file: file.clone(),
        source: e,
    })?;
    parse_mass(&text, &file, products)
}
