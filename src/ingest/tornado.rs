//! Tornado VLM results as written by its `texport.m` ("Export simple state results to
//! textfile"): `%`-comment section headers, one value per line followed by TAB and `% name`,
//! control derivatives as TAB-separated rows (one column per control surface).
//!
//! Tornado's frame is its geometry frame, x aft, y right (starboard), z up: its Cl and Cn are
//! about x aft and z up, and its roll and yaw rates P, R likewise. mavid's body axes are x fwd,
//! y right, z down, so Cl and Cn change sign, and so does every derivative with respect to P or
//! R (Cl_P, Cl_R, Cn_P, Cn_R change twice and keep theirs). CL, CD (wind axes), CY (along y) and
//! Cm (about y) keep their signs, as do alpha, beta and Q. (Check on the shipped C182 case:
//! Tornado's Cn_b = -0.115, Cl_b = +0.022 become the stable +0.115, -0.022.) Rate derivatives
//! are per non-dimensional rate (p b / 2V, q c / 2V, r b / 2V). Known Tornado bug: the "Pitch
//! rate derivatives" block repeats the roll-rate values and `_P` labels; when it does, mavid
//! drops that block and says so.
//!
//! Tornado's MAT results file (`JID-Cx.mat`, saved by its solver) holds the same values
//! without that bug: the struct `results` (CL .. Cn, CL_a .. Cn_a, *_b, *_P, *_Q, *_R, and the
//! control rows *_d), `state` (AS, alpha, betha), `ref` (S_ref, b_ref, C_mac) and `geo`
//! (ref_point). [`read`] tells the two apart by content (the MAT header), and both go through
//! the same conversion: the MAT fields become the rows the text export would hold, labelled
//! and sectioned alike.

use super::derivs::{AngleUnit, ControlMap, Derivative, DerivativeSet, Reference};
use super::mat::{MatError, MatFile, MatValue};
use crate::model::{Coef, Monomial, Regressor};
use std::path::Path;

/// Why a Tornado texport file cannot be imported; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum TornadoError {
    /// The file cannot be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file as given.
        file: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A value that does not parse as a number.
    #[error("{file}: line {line}, field \"{field}\": \"{text}\" is not a number")]
    NotNumber {
        /// The file as given.
        file: String,
        /// 1-based line of the value.
        line: usize,
        /// The label after `%` on that line (`CL_a`, `Cm_Q`).
        field: String,
        /// The value as written.
        text: String,
    },
    /// Neither the texport header nor a `% CL_a` line: some other file.
    #[error("{file}: not a Tornado texport file (no \"%Tornado exported result data\" header and no \"% CL_a\" line)")]
    NotTornado {
        /// The file as given.
        file: String,
    },
    /// A field the import needs is absent from its section.
    #[error("{file}: section \"{section}\" field \"{field}\" missing")]
    Missing {
        /// The file as given.
        file: String,
        /// The `%`-comment section header it belongs under.
        section: String,
        /// The label of the missing field.
        field: String,
    },
    /// A Tornado MAT results file that cannot be read, or a `results` field of the wrong
    /// class or shape.
    #[error(transparent)]
    Mat(#[from] MatError),
    /// A control column the manifest maps is beyond the file's columns.
    #[error("{file}: the manifest maps control column \"{key}\", but the file's control derivatives have {columns} column(s) (keys 1 to {columns})")]
    UnknownControl {
        /// The file as given.
        file: String,
        /// The manifest's column key.
        key: String,
        /// Number of control columns in the file.
        columns: usize,
    },
}

/// A raw line of values with its label and section.
#[derive(Debug, Clone)]
struct Entry {
    section: String,
    label: String,
    values: Vec<f64>,
}

fn parse_entries(text: &str, file: &str) -> Result<Vec<Entry>, TornadoError> {
    let mut section = String::new();
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim_end();
        let t = line.trim_start();
        if t.is_empty() || t.starts_with("%--") {
            continue;
        }
        if let Some(h) = t.strip_prefix('%') {
            let h = h.trim();
            if h.ends_with(':') {
                section = h.trim_end_matches(':').trim().to_string();
            }
            continue;
        }
        let Some((vals, label)) = line.split_once('%') else {
            continue; // "End of file"
        };
        let label = label.trim().to_string();
        let mut values = Vec::new();
        for tok in vals.split_whitespace() {
            match tok.parse::<f64>() {
                Ok(v) => values.push(v),
                Err(_) => {
                    return Err(TornadoError::NotNumber {
                        file: file.to_string(),
                        line: i + 1,
                        field: label,
                        text: crate::format::excerpt(tok),
                    })
                }
            }
        }
        out.push(Entry {
            section: section.clone(),
            label,
            values,
        });
    }
    Ok(out)
}

fn coef_of(name: &str) -> Option<Coef> {
    Coef::parse(name)
}

/// Sign of a Tornado coefficient in mavid's body axes.
fn coef_sign(c: Coef) -> f64 {
    match c {
        Coef::Cl | Coef::Cn => -1.0,
        _ => 1.0,
    }
}

/// Reads a Tornado texport file or MAT results file (told apart by content). `controls` maps control-surface columns ("1", "2", ...) to
/// mavid controls; `control_unit` declares the control derivatives' unit (Tornado's own are per
/// radian); alpha/beta derivatives are per radian in Tornado and read as such.
pub fn read(
    path: &Path,
    controls: &[ControlMap],
    control_unit: AngleUnit,
) -> Result<DerivativeSet, TornadoError> {
    let file = path.display().to_string();
    if super::mat::is_mat(path) {
        let m = MatFile::read(path)?;
        return from_mat(&m, controls, control_unit);
    }
    let text = std::fs::read_to_string(path).map_err(|e| TornadoError::Io {
        file: file.clone(),
        source: e,
    })?;
    parse(&text, &file, controls, control_unit)
}

/// Adds one derivative to `set`; a NaN field (not given) makes no term and is listed.
fn push(set: &mut DerivativeSet, coef: Coef, term: Monomial, v: f64, field: &str) {
    if v.is_nan() {
        set.nan_fields.push(field.to_string());
        set.mark_absent(coef, term, field, "NaN in the file (not given)");
        return;
    }
    set.derivatives.push(Derivative {
        coef,
        term,
        value: v,
        field: field.to_string(),
    });
}

/// (label, first value) of every row of `section`.
fn labelled(entries: &[Entry], section: &str) -> Vec<(String, f64)> {
    entries
        .iter()
        .filter(|e| e.section == section)
        .map(|e| {
            (
                e.label.clone(),
                e.values.first().copied().unwrap_or(f64::NAN),
            )
        })
        .collect()
}

/// Derivative blocks: (section, label suffix, regressor, sign of the variable in mavid's
/// axes).
const BLOCKS: [(&str, &str, Regressor, f64); 5] = [
    ("Alpha derivatives", "_a", Regressor::Alpha, 1.0),
    ("Beta derivatives", "_b", Regressor::Beta, 1.0),
    ("Roll rate derivatives", "_P", Regressor::PHat, -1.0),
    ("Pitch rate derivatives", "_Q", Regressor::QHat, 1.0),
    ("Yaw rate derivatives", "_R", Regressor::RHat, -1.0),
];

/// The angle and rate derivatives, converted from Tornado's x aft / z up frame. A pitch-rate
/// block that repeats the roll-rate block (Tornado's texport bug) gives nothing, and says so.
fn block_derivatives(entries: &[Entry], set: &mut DerivativeSet) {
    let roll = labelled(entries, "Roll rate derivatives");
    for (section, suffix, reg, vsign) in BLOCKS {
        let mut rows: Vec<&Entry> = entries.iter().filter(|e| e.section == section).collect();
        if section == "Pitch rate derivatives" && rows.iter().any(|e| e.label.ends_with("_P")) {
            if labelled(entries, section) == roll {
                set.notes.push("\"Pitch rate derivatives\" repeats the roll-rate block (Tornado texport bug): no q_hat derivatives from this file".into());
                mark_pitch_rates_absent(&roll, set);
                continue;
            }
            set.notes.push("\"Pitch rate derivatives\" block is labelled *_P but differs from the roll-rate block: read as q derivatives".into());
        }
        rows.retain(|e| !e.values.is_empty());
        for e in rows {
            let name = e.label.split_whitespace().next().unwrap_or("");
            let base = name
                .strip_suffix(suffix)
                .or_else(|| name.strip_suffix(&suffix.to_lowercase()))
                .or_else(|| name.strip_suffix("_P"));
            let Some(coef) = base.and_then(coef_of) else {
                continue;
            };
            push(
                set,
                coef,
                Monomial::of(&[(reg, 1)]),
                e.values[0] * coef_sign(coef) * vsign,
                name,
            );
        }
    }
}

/// The q_hat derivatives of a file whose pitch-rate block repeats the roll-rate block: absent,
/// one per coefficient of the roll-rate block (the `*-Cx.mat` result holds them).
fn mark_pitch_rates_absent(roll: &[(String, f64)], set: &mut DerivativeSet) {
    for (label, _) in roll {
        let name = label.split_whitespace().next().unwrap_or("");
        let Some(coef) = name.strip_suffix("_P").and_then(coef_of) else {
            continue;
        };
        set.mark_absent(
            coef,
            Monomial::of(&[(Regressor::QHat, 1)]),
            &format!("{}_Q", coef.name()),
            "the texport's \"Pitch rate derivatives\" block repeats the roll-rate block (a Tornado export bug); the *-Cx.mat result holds the values",
        );
    }
}

/// Coefficients at the run state turned into constant terms: C0 = C - C_a alpha - C_b beta.
fn constant_terms(entries: &[Entry], alpha: f64, beta: f64, set: &mut DerivativeSet) {
    let coef_rows: Vec<&Entry> = entries
        .iter()
        .filter(|e| e.section == "Coefficients")
        .collect();
    for c in Coef::ALL {
        let Some(e) = coef_rows.iter().find(|e| e.label == c.name()) else {
            continue;
        };
        let v = e.values.first().copied().unwrap_or(f64::NAN) * coef_sign(c);
        let slope = |r: Regressor| {
            set.get(c, &Monomial::of(&[(r, 1)]))
                .map_or(0.0, |d| d.value)
        };
        let mut c0 = v;
        if alpha != 0.0 {
            c0 -= slope(Regressor::Alpha) * alpha;
        }
        if beta != 0.0 {
            c0 -= slope(Regressor::Beta) * beta;
        }
        let field = if alpha != 0.0 || beta != 0.0 {
            format!("{} - {}_a alpha - {}_b beta", c.name(), c.name(), c.name())
        } else {
            c.name().to_string()
        };
        push(set, c, Monomial::constant(), c0, &field);
    }
}

/// Control derivatives: rows "CL_d" ... with one column per surface, each column mapped by the
/// manifest (unmapped columns listed in `set.controls`).
fn control_derivatives(
    entries: &[Entry],
    file: &str,
    controls: &[ControlMap],
    control_unit: AngleUnit,
    set: &mut DerivativeSet,
) -> Result<(), TornadoError> {
    let ctrl_rows: Vec<&Entry> = entries
        .iter()
        .filter(|e| {
            e.section
                .starts_with("Control surface deflection derivatives")
        })
        .collect();
    let ncols = ctrl_rows.iter().map(|e| e.values.len()).max().unwrap_or(0);
    if let Some(m) = controls
        .iter()
        .find(|m| !(1..=ncols).any(|k| m.key == k.to_string()))
    {
        return Err(TornadoError::UnknownControl {
            file: file.to_string(),
            key: m.key.clone(),
            columns: ncols,
        });
    }
    for k in 0..ncols {
        let key = (k + 1).to_string();
        let Some(map) = controls.iter().find(|m| m.key == key) else {
            set.controls.push(format!("#{key}"));
            continue;
        };
        for e in &ctrl_rows {
            let name = e.label.split_whitespace().next().unwrap_or("");
            let Some(coef) = name.strip_suffix("_d").and_then(coef_of) else {
                continue;
            };
            if let Some(v) = e.values.get(k) {
                push(
                    set,
                    coef,
                    Monomial::of(&[(map.to, 1)]),
                    v * coef_sign(coef) * map.sign * control_unit.to_per_rad(),
                    &format!("{name} #{key}"),
                );
            }
        }
    }
    Ok(())
}

/// The derivatives of a Tornado text export in mavid's terms: angle, rate and control
/// derivatives converted from Tornado's frame, constant terms from the run-state coefficients,
/// controls mapped by the manifest and scaled to per radian.
pub fn parse(
    text: &str,
    file: &str,
    controls: &[ControlMap],
    control_unit: AngleUnit,
) -> Result<DerivativeSet, TornadoError> {
    let entries = parse_entries(text, file)?;
    if !text.contains("Tornado exported result data") && !entries.iter().any(|e| e.label == "CL_a")
    {
        return Err(TornadoError::NotTornado {
            file: file.to_string(),
        });
    }
    let find = |section: &str, prefix: &str| {
        entries
            .iter()
            .find(|e| e.section == section && e.label.starts_with(prefix))
            .and_then(|e| e.values.first().copied())
    };
    let reference = Reference {
        s: find("Reference units", "Reference area"),
        b: find("Reference units", "Reference span"),
        c: find("Reference units", "Mean Aero Chord"),
        point: None,
        alpha: find("State", "Angle of attack").unwrap_or(0.0),
        beta: find("State", "Angle of sideslip").unwrap_or(0.0),
        v: find("State", "Airspeed"),
    };
    convert(&entries, file, reference, controls, control_unit)
}

/// The rows of a text export or a MAT file turned into mavid's terms (the one conversion
/// both go through).
fn convert(
    entries: &[Entry],
    file: &str,
    reference: Reference,
    controls: &[ControlMap],
    control_unit: AngleUnit,
) -> Result<DerivativeSet, TornadoError> {
    let (alpha, beta) = (reference.alpha, reference.beta);
    let mut set = DerivativeSet {
        file: file.to_string(),
        reference,
        ..Default::default()
    };
    block_derivatives(entries, &mut set);
    constant_terms(entries, alpha, beta, &mut set);
    control_derivatives(entries, file, controls, control_unit, &mut set)?;
    if !set.nan_fields.is_empty() {
        set.notes.push(format!(
            "{} field(s) are NaN in the file (not given) and make no term: {}",
            set.nan_fields.len(),
            set.nan_fields.join(", ")
        ));
    }
    if !set.controls.is_empty() {
        set.notes.push(format!(
            "control surface column(s) {} not mapped to de_sym/de_asy/dr by the manifest: ignored",
            set.controls.join(", ")
        ));
    }
    if set.derivatives.is_empty() {
        return Err(TornadoError::Missing {
            file: file.to_string(),
            section: "Alpha derivatives".into(),
            field: "CL_a".into(),
        });
    }
    Ok(set)
}

/// Section of the coefficients at the run state.
const COEFFICIENTS: &str = "Coefficients";
/// Section of the control derivatives.
const CONTROLS: &str = "Control surface deflection derivatives";

/// The real scalar `path` of a MAT file, None when absent; an error when present but not a
/// real scalar.
fn mat_scalar(m: &MatFile, path: &str) -> Result<Option<f64>, TornadoError> {
    match m.lookup(path) {
        Err(MatError::Missing { .. }) => Ok(None),
        Err(e) => Err(e.into()),
        Ok(v) => match v.scalar() {
            Some(x) if !x.is_infinite() => Ok(Some(x)),
            _ => Err(m
                .wrong(path, "a real scalar, finite or NaN (not given)", v)
                .into()),
        },
    }
}

/// The rows a text export would hold, from the MAT file's `results` struct: the run-state
/// coefficients, the five derivative blocks (the pitch-rate block with its own *_Q values),
/// the control rows.
fn mat_entries(m: &MatFile) -> Result<Vec<Entry>, TornadoError> {
    let mut out = Vec::new();
    let mut row = |section: &str, label: String, values: Vec<f64>| {
        out.push(Entry {
            section: section.to_string(),
            label,
            values,
        })
    };
    for c in Coef::ALL {
        if let Some(v) = mat_scalar(m, &format!("results.{}", c.name()))? {
            row(COEFFICIENTS, c.name().to_string(), vec![v]);
        }
    }
    for (section, suffix, _, _) in BLOCKS {
        for c in Coef::ALL {
            let label = format!("{}{suffix}", c.name());
            if let Some(v) = mat_scalar(m, &format!("results.{label}"))? {
                row(section, label, vec![v]);
            }
        }
    }
    for c in Coef::ALL {
        let path = format!("results.{}_d", c.name());
        match m.lookup(&path) {
            Err(MatError::Missing { .. }) => {}
            Err(e) => return Err(e.into()),
            Ok(MatValue::Numeric { data, .. }) => {
                row(CONTROLS, format!("{}_d", c.name()), data.clone())
            }
            Ok(v) => return Err(m.wrong(&path, "a real numeric row", v).into()),
        }
    }
    Ok(out)
}

/// The derivatives of a Tornado MAT results file (struct `results`, with `state`, `ref`
/// and `geo` where present), converted as the text export is.
pub fn from_mat(
    m: &MatFile,
    controls: &[ControlMap],
    control_unit: AngleUnit,
) -> Result<DerivativeSet, TornadoError> {
    m.lookup("results")?;
    if mat_scalar(m, "results.CL_a")?.is_none() {
        return Err(TornadoError::Missing {
            file: m.file.clone(),
            section: "results".into(),
            field: "CL_a".into(),
        });
    }
    let entries = mat_entries(m)?;
    let point = match m.lookup("geo.ref_point") {
        Ok(MatValue::Numeric { data, .. }) if data.len() == 3 => Some([data[0], data[1], data[2]]),
        _ => None,
    };
    let reference = Reference {
        s: mat_scalar(m, "ref.S_ref")?,
        b: mat_scalar(m, "ref.b_ref")?,
        c: mat_scalar(m, "ref.C_mac")?,
        point,
        alpha: mat_scalar(m, "state.alpha")?.unwrap_or(0.0),
        beta: mat_scalar(m, "state.betha")?.unwrap_or(0.0),
        v: mat_scalar(m, "state.AS")?,
    };
    let mut set = convert(&entries, &m.file, reference, controls, control_unit)?;
    set.notes.push(format!(
        "read from the MAT results (struct results{}): pitch-rate derivatives *_Q included",
        if point.is_some() {
            ", moment reference geo.ref_point"
        } else {
            ""
        }
    ));
    Ok(set)
}
