//! CAD mass properties: a component table (name, mass, CG position, optional own inertia)
//! combined by the parallel-axis theorem, and a Creo / Pro/ENGINEER-style mass-properties
//! report. Each declares the frame its numbers are in and the meaning of its products of
//! inertia; [`MassData::to_body`] converts to mavid's body axes (x fwd, y right, z down) and to
//! mavid's products Ixy = integral(x y dm) (conventions.md).
//!
//! Frame transformation: with C the matrix whose rows give each body axis in source axes
//! (body = C source), the tensor transforms as J_body = C J_src C^T. For the axis flips CAD
//! frames use (C diagonal with entries +-1) this means: a product changes sign when exactly one
//! of its two axes is flipped. E.g. the thesis frame read as x fwd, y left, z up:
//! Ixy (y flipped) and Ixz (z flipped) change sign, Iyz (both flipped) keeps it.

use nalgebra::{Matrix3, Vector3};
use std::path::Path;

/// A right-handed frame given by where its axes point relative to the aircraft.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// body = c * source.
    pub c: Matrix3<f64>,
}

impl Frame {
    /// mavid's body axes.
    pub fn body() -> Frame {
        Frame {
            c: Matrix3::identity(),
        }
    }

    /// Parses "x=fwd y=left z=up" (also "x fwd, y left, z up"; words fwd/forward, aft,
    /// right, left, up, down).
    pub fn parse(s: &str) -> Result<Frame, String> {
        let norm = s.replace(['=', ',', '_'], " ");
        let toks: Vec<&str> = norm.split_whitespace().collect();
        let mut c: Matrix3<f64> = Matrix3::zeros();
        let mut seen = [false; 3];
        if toks.len() != 6 {
            return Err(format!(
                "frame \"{s}\": expected three axes, e.g. \"x=aft y=right z=up\""
            ));
        }
        for pair in toks.chunks(2) {
            let i = match pair[0] {
                "x" => 0,
                "y" => 1,
                "z" => 2,
                other => return Err(format!("frame \"{s}\": \"{other}\" is not x, y or z")),
            };
            let (k, sign) = match pair[1] {
                "fwd" | "forward" => (0, 1.0),
                "aft" | "back" => (0, -1.0),
                "right" | "starboard" => (1, 1.0),
                "left" | "port" => (1, -1.0),
                "down" => (2, 1.0),
                "up" => (2, -1.0),
                other => {
                    return Err(format!(
                        "frame \"{s}\": \"{other}\" is not fwd, aft, right, left, up or down"
                    ))
                }
            };
            if seen[i] || c.row(k).iter().any(|v| *v != 0.0) {
                return Err(format!("frame \"{s}\": an axis is given twice"));
            }
            seen[i] = true;
            c[(k, i)] = sign;
        }
        if (c.determinant() - 1.0).abs() > 1e-12 {
            return Err(format!(
                "frame \"{s}\" is left-handed: no CAD tool uses that; check the axes"
            ));
        }
        Ok(Frame { c })
    }
}

/// What the off-diagonal numbers of a source mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Products {
    /// Ixy = +integral(x y dm) (mavid's and the thesis' Table 5-2 reading).
    Integral,
    /// The entries of the inertia tensor, i.e. -integral(x y dm).
    Tensor,
}

impl Products {
    /// The convention as a manifest writes it: `integral` or `tensor`; None otherwise.
    pub fn parse(s: &str) -> Option<Products> {
        match s {
            "integral" => Some(Products::Integral),
            "tensor" => Some(Products::Tensor),
            _ => None,
        }
    }
}

/// Mass, CG and inertia tensor about the CG (tensor form, off-diagonals -integral), in a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MassData {
    /// The file the data were read from, as given.
    pub file: String,
    /// Total mass (kg).
    pub mass: f64,
    /// CG position (m) in the source frame and origin; None when the source gives masses
    /// only.
    pub cg: Option<Vector3<f64>>,
    /// Inertia tensor about the CG, SI; None when the source has masses only.
    pub tensor: Option<Matrix3<f64>>,
    /// The frame the source's numbers are in, as the manifest declares it.
    pub frame: Frame,
    /// What the reader did (component count and total, parallel-axis transfers).
    pub notes: Vec<String>,
}

/// Body-axis mass properties in mavid's convention.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyInertia {
    /// Mass (kg).
    pub m: f64,
    /// Moment of inertia about body x (kg m^2).
    pub ixx: f64,
    /// Moment of inertia about body y (kg m^2).
    pub iyy: f64,
    /// Moment of inertia about body z (kg m^2).
    pub izz: f64,
    /// Product of inertia integral(x y dm) (kg m^2; enters the tensor with a minus sign).
    pub ixy: f64,
    /// Product of inertia integral(x z dm) (kg m^2; enters the tensor with a minus sign).
    pub ixz: f64,
    /// Product of inertia integral(y z dm) (kg m^2; enters the tensor with a minus sign).
    pub iyz: f64,
}

/// Tensor from moments and products in the given convention.
pub fn tensor_from(m: [f64; 6], products: Products) -> Matrix3<f64> {
    let [ixx, iyy, izz, ixy, ixz, iyz] = m;
    let s = match products {
        Products::Integral => -1.0,
        Products::Tensor => 1.0,
    };
    Matrix3::new(
        ixx,
        s * ixy,
        s * ixz,
        s * ixy,
        iyy,
        s * iyz,
        s * ixz,
        s * iyz,
        izz,
    )
}

impl MassData {
    /// Converts to body axes: J_body = C J C^T; Ixy = -`J_body[0][1]` etc.
    pub fn to_body(&self) -> Option<BodyInertia> {
        let j = self.tensor?;
        let c = self.frame.c;
        let b = c * j * c.transpose();
        Some(BodyInertia {
            m: self.mass,
            ixx: b[(0, 0)],
            iyy: b[(1, 1)],
            izz: b[(2, 2)],
            ixy: -b[(0, 1)],
            ixz: -b[(0, 2)],
            iyz: -b[(1, 2)],
        })
    }

    /// CG in body-axis directions (same origin as the source's coordinates).
    pub fn cg_body(&self) -> Option<Vector3<f64>> {
        self.cg.map(|g| self.frame.c * g)
    }
}

/// Why a mass-properties source cannot be read; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum MassError {
    /// The file cannot be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file as given.
        file: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A bad value in a component-table row (not a number, a negative mass).
    #[error("{file}: line {line}, field \"{field}\": {why}")]
    Field {
        /// The file as given.
        file: String,
        /// 1-based file line.
        line: usize,
        /// The column header of the value.
        field: String,
        /// What is wrong with it.
        why: String,
    },
    /// The file's layout is wrong: an empty table, no mass column, incomplete position
    /// columns, a report without `MASS` or inertia.
    #[error("{file}: {why}")]
    Format {
        /// The file as given.
        file: String,
        /// What is wrong.
        why: String,
    },
}

pub(crate) fn length_scale(unit: &str) -> Option<f64> {
    Some(match unit {
        "" | "m" => 1.0,
        "mm" => 1e-3,
        "cm" => 1e-2,
        "in" => 0.0254,
        "ft" => 0.3048,
        _ => return None,
    })
}

pub(crate) fn mass_scale(unit: &str) -> Option<f64> {
    Some(match unit {
        "" | "kg" | "kilogram" => 1.0,
        "g" | "gram" => 1e-3,
        "lb" | "pound" | "lbm" => 0.453_592_37,
        _ => return None,
    })
}

/// One item of a mass breakdown: mass (kg), position of its own CG (m) and its inertia tensor
/// about that CG (kg m^2, tensor form), all in the source frame.
pub(crate) type Part = (f64, Vector3<f64>, Matrix3<f64>);

/// The combined CG and the inertia tensor about it of `parts` whose masses sum to `total`:
/// J = sum(J_own + m (|d|^2 I - d d^T)), d the item's offset from the combined CG
/// (parallel-axis theorem).
pub(crate) fn combine(parts: &[Part], total: f64) -> (Vector3<f64>, Matrix3<f64>) {
    let cg = parts
        .iter()
        .fold(Vector3::zeros(), |acc, (m, r, _)| acc + *m * r)
        / total;
    let mut j = Matrix3::zeros();
    for (m, r, own) in parts {
        let d = r - cg;
        j += own + *m * (Matrix3::identity() * d.dot(&d) - d * d.transpose());
    }
    (cg, j)
}

/// Reads a component table (CSV with a header). Columns: `name`; `mass` (kg) or `mass_g`,
/// `mass_lb`; `x`, `y`, `z` (m) or with `_mm`, `_cm`, `_in`; optional own inertias about the
/// component's CG `Ixx Iyy Izz Ixy Ixz Iyz` in kg m^2 or with `_g_mm2`, `_kg_mm2`, `_g_cm2`,
/// `_lb_in2`. Lines starting with '#' are comments. Without position columns only the total
/// mass is known. `products` says what the own-inertia products mean.
pub fn read_components(
    path: &Path,
    frame: Frame,
    products: Products,
) -> Result<MassData, MassError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| MassError::Io {
        file: file.clone(),
        source: e,
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((_, header)) = lines.next() else {
        return Err(MassError::Format {
            file,
            why: "empty component table".into(),
        });
    };
    let cols: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
    let find = |stem: &str, scale: &dyn Fn(&str) -> Option<f64>| -> Option<(usize, f64)> {
        cols.iter().enumerate().find_map(|(i, c)| {
            if c == stem {
                return Some((i, scale("")?));
            }
            let unit = c.strip_prefix(stem)?.strip_prefix('_')?;
            Some((i, scale(unit)?))
        })
    };
    let inertia_scale = |u: &str| -> Option<f64> {
        Some(match u {
            "" | "kg_m2" => 1.0,
            "g_mm2" => 1e-9,
            "kg_mm2" => 1e-6,
            "g_cm2" => 1e-7,
            "lb_in2" => 0.453_592_37 * 0.0254 * 0.0254,
            _ => return None,
        })
    };
    let name_col = cols.iter().position(|c| c == "name");
    let mass_col = find("mass", &mass_scale).ok_or_else(|| MassError::Format {
        file: file.clone(),
        why: format!(
            "no mass column (mass, mass_g, mass_lb); the header has: {}",
            cols.join(", ")
        ),
    })?;
    let pos: Vec<Option<(usize, f64)>> = ["x", "y", "z"]
        .iter()
        .map(|s| find(s, &length_scale))
        .collect();
    let has_pos = pos.iter().all(Option::is_some);
    if !has_pos && pos.iter().any(Option::is_some) {
        return Err(MassError::Format {
            file,
            why: "give all three of x, y, z (or none, for a mass-only table)".into(),
        });
    }
    let own: Vec<Option<(usize, f64)>> = ["Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"]
        .iter()
        .map(|s| find(s, &inertia_scale))
        .collect();
    let mut total = 0.0;
    let mut parts: Vec<Part> = Vec::new();
    for (ln, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let lineno = ln + 1;
        let num =
            |(i, scale): (usize, f64), field: &str, required: bool| -> Result<f64, MassError> {
                let t = cells.get(i).copied().unwrap_or("");
                if t.is_empty() && !required {
                    return Ok(0.0);
                }
                t.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .map(|v| v * scale)
                    .ok_or_else(|| MassError::Field {
                        file: file.clone(),
                        line: lineno,
                        field: field.to_string(),
                        why: format!("\"{t}\" is not a number"),
                    })
            };
        let m = num(mass_col, &cols[mass_col.0], true)?;
        if m < 0.0 {
            return Err(MassError::Field {
                file: file.clone(),
                line: lineno,
                field: cols[mass_col.0].clone(),
                why: format!("negative mass {m}"),
            });
        }
        let _ = name_col;
        total += m;
        if has_pos {
            let mut r = Vector3::zeros();
            for k in 0..3 {
                let p = pos[k].unwrap_or((0, 1.0));
                r[k] = num(p, &cols[p.0], true)?;
            }
            let mut vals = [0.0; 6];
            for k in 0..6 {
                if let Some(p) = own[k] {
                    vals[k] = num(p, &cols[p.0], false)?;
                }
            }
            parts.push((m, r, tensor_from(vals, products)));
        }
    }
    if total.is_nan() || total <= 0.0 {
        return Err(MassError::Format {
            file,
            why: "no component with positive mass".into(),
        });
    }
    let mut notes = vec![format!(
        "{} component(s), total {:.6} kg",
        parts.len().max(1),
        total
    )];
    let (cg, tensor) = if has_pos {
        let (cg, j) = combine(&parts, total);
        notes.push("inertia about the combined CG by the parallel-axis theorem".into());
        (Some(cg), Some(j))
    } else {
        notes.push("no x, y, z columns: total mass only, no inertia".into());
        (None, None)
    };
    Ok(MassData {
        file,
        mass: total,
        cg,
        tensor,
        frame,
        notes,
    })
}

/// Parses a unit like "KILOGRAM * MM^2" into (mass scale, length scale).
fn inertia_units(s: &str) -> Option<f64> {
    let u = s.to_lowercase().replace(' ', "");
    let (m, l) = u.split_once('*')?;
    let l = l.strip_suffix("^2")?;
    Some(mass_scale(m)? * length_scale(l)?.powi(2))
}

/// The Creo report's lines, with the file name for errors.
struct Report<'a> {
    file: &'a str,
    lines: Vec<&'a str>,
}

impl Report<'_> {
    fn err(&self, line: usize, field: &str, why: String) -> MassError {
        MassError::Field {
            file: self.file.to_string(),
            line,
            field: field.to_string(),
            why,
        }
    }

    /// "MASS = v unit" at line index `i` (kg).
    fn mass(&self, i: usize) -> Result<f64, MassError> {
        let l = self.lines[i].trim();
        let rest = l.split_once('=').map(|x| x.1).unwrap_or("").trim();
        let toks: Vec<&str> = rest.split_whitespace().collect();
        let v: f64 = toks
            .first()
            .and_then(|t| t.parse().ok())
            .ok_or_else(|| self.err(i + 1, "MASS", format!("\"{rest}\" is not a number")))?;
        let unit = toks.get(1).map(|s| s.to_lowercase()).unwrap_or_default();
        let sc = mass_scale(&unit)
            .ok_or_else(|| self.err(i + 1, "MASS", format!("unknown mass unit \"{unit}\"")))?;
        Ok(v * sc)
    }

    /// The line after "CENTER OF GRAVITY" at index `i`: "X Y Z  x y z  UNIT" (m), if it has
    /// that form.
    fn cg(&self, i: usize) -> Result<Option<Vector3<f64>>, MassError> {
        let Some(n) = self.lines.get(i + 1) else {
            return Ok(None);
        };
        let toks: Vec<&str> = n.split_whitespace().collect();
        if toks.len() < 6 || toks[0] != "X" {
            return Ok(None);
        }
        let unit = toks.get(6).map(|s| s.to_lowercase()).unwrap_or_default();
        let sc = length_scale(&unit).ok_or_else(|| {
            self.err(
                i + 2,
                "CENTER OF GRAVITY",
                format!("unknown length unit \"{unit}\""),
            )
        })?;
        let mut v = Vector3::zeros();
        for k in 0..3 {
            v[k] = toks[3 + k].parse::<f64>().map_err(|_| {
                self.err(
                    i + 2,
                    "CENTER OF GRAVITY",
                    format!("\"{}\" is not a number", toks[3 + k]),
                )
            })? * sc;
        }
        Ok(Some(v))
    }

    /// The inertia block whose heading is at index `i`: the tensor (kg m^2, tensor form from
    /// the report's off-diagonals as `products` declares them) and the index of its last row.
    fn inertia(&self, i: usize, products: Products) -> Result<(Matrix3<f64>, usize), MassError> {
        let l = self.lines[i].trim();
        let unit = l
            .split_once('(')
            .and_then(|x| x.1.split_once(')'))
            .map(|x| x.0.to_string())
            .unwrap_or_default();
        let sc = inertia_units(&unit).ok_or_else(|| {
            self.err(
                i + 1,
                "INERTIA",
                format!("unknown inertia unit \"({unit})\""),
            )
        })?;
        // Find "INERTIA TENSOR:" then three rows.
        let mut j = i + 1;
        while j < self.lines.len() && !self.lines[j].to_uppercase().contains("INERTIA TENSOR") {
            j += 1;
        }
        let mut t = Matrix3::zeros();
        for r in 0..3 {
            let ln = j + 1 + r;
            let row = self
                .lines
                .get(ln)
                .ok_or_else(|| self.err(ln + 1, "INERTIA TENSOR", "missing row".into()))?;
            let toks: Vec<&str> = row.split_whitespace().collect();
            if toks.len() < 6 {
                return Err(self.err(
                    ln + 1,
                    "INERTIA TENSOR",
                    format!("expected 3 labels and 3 numbers, got \"{}\"", row.trim()),
                ));
            }
            for k in 0..3 {
                t[(r, k)] = toks[3 + k].parse::<f64>().map_err(|_| {
                    self.err(
                        ln + 1,
                        toks[k],
                        format!("\"{}\" is not a number", toks[3 + k]),
                    )
                })? * sc;
            }
        }
        let asym = (t[(0, 1)] - t[(1, 0)]).abs()
            + (t[(0, 2)] - t[(2, 0)]).abs()
            + (t[(1, 2)] - t[(2, 1)]).abs();
        if asym > 1e-9 * t.abs().max() {
            return Err(self.err(
                j + 2,
                "INERTIA TENSOR",
                "the tensor is not symmetric".into(),
            ));
        }
        let vals = [
            t[(0, 0)],
            t[(1, 1)],
            t[(2, 2)],
            t[(0, 1)],
            t[(0, 2)],
            t[(1, 2)],
        ];
        Ok((tensor_from(vals, products), j + 3))
    }
}

/// Reads a Creo / Pro/ENGINEER mass-properties report (`.m_p` text): `MASS = v UNIT`,
/// `CENTER OF GRAVITY ...` followed by `X Y Z  x y z  UNIT`, and `INERTIA at CENTER OF GRAVITY
/// ... (MASSUNIT * LENGTHUNIT^2)` followed by `INERTIA TENSOR:` and the rows
/// `Ixx Ixy Ixz  a b c`, `Iyx Iyy Iyz ...`, `Izx Izy Izz ...`. If only the inertia about the
/// coordinate-frame origin is given, it is moved to the CG (parallel-axis theorem). The frame
/// and the meaning of the off-diagonal numbers are declared by the caller.
pub fn read_report(path: &Path, frame: Frame, products: Products) -> Result<MassData, MassError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| MassError::Io {
        file: file.clone(),
        source: e,
    })?;
    let report = Report {
        file: &file,
        lines: text.lines().collect(),
    };
    let mut mass = None;
    let mut cg = None;
    let mut at_cg: Option<Matrix3<f64>> = None;
    let mut at_origin: Option<Matrix3<f64>> = None;
    let mut i = 0;
    while i < report.lines.len() {
        let up = report.lines[i].trim().to_uppercase();
        if up.starts_with("MASS =") || up.starts_with("MASS=") {
            mass = Some(report.mass(i)?);
        } else if up.starts_with("CENTER OF GRAVITY") {
            if let Some(v) = report.cg(i)? {
                cg = Some(v);
                i += 1;
            }
        } else if up.starts_with("INERTIA") && up.contains("COORDINATE FRAME") {
            let (tensor, last) = report.inertia(i, products)?;
            if up.contains("CENTER OF GRAVITY") {
                at_cg = Some(tensor);
            } else {
                at_origin = Some(tensor);
            }
            i = last;
        }
        i += 1;
    }
    let mass = mass.ok_or_else(|| MassError::Format {
        file: file.clone(),
        why: "no \"MASS = ...\" line".into(),
    })?;
    let mut notes = Vec::new();
    let tensor = match (at_cg, at_origin, cg) {
        (Some(t), _, _) => Some(t),
        (None, Some(t), Some(g)) => {
            notes.push("inertia moved from the frame origin to the CG (parallel-axis theorem)".into());
            Some(t - mass * (Matrix3::identity() * g.dot(&g) - g * g.transpose()))
        }
        _ => {
            return Err(MassError::Format {
                file,
                why: "no \"INERTIA at CENTER OF GRAVITY\" block (nor an origin block with a CENTER OF GRAVITY)".into(),
            })
        }
    };
    Ok(MassData {
        file,
        mass,
        cg,
        tensor,
        frame,
        notes,
    })
}
