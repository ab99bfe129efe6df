//! Parameter sets stored as MAT variables (one real scalar per parameter, as the Skywalker X8
//! set of Gryte et al. 2018 is), read through a parameter map: a TOML file that names, per MAT
//! variable, the mavid coefficient and term it is, its unit, and optionally the reference
//! geometry and the mass and inertia variables.
//!
//! ```toml
//! format = "mavid-parameter-map"
//! description = "Skywalker X8, Gryte et al. 2018"     # optional
//! rates = "2V"                 # rate normalisation of the set: "2V" (p b / 2V, q c / 2V, r b / 2V,
//!                              #   mavid's) or "V" (p b / V ...); required when a term has a rate
//! [reference]                  # optional: MAT variables of S (m^2), b, c (m)
//! S = "S_wing"
//! b = "b"
//! c = "c"
//! [mass]                       # optional: m (kg), Ixx, Iyy, Izz, Ixz (kg m^2, body axes, Ixz =
//! m = "mass"                   #   integral(x z dm)); Ixz optional (0)
//! Ixx = "Jx"
//! [[term]]
//! variable = "C_L_alpha"
//! coef = "CL"
//! term = "alpha"
//! unit = "per_rad"             # per_rad | per_deg: required when the term has an angle or a
//!                              #   surface (alpha, beta, de_sym, de_asy, dr), per power
//! sign = 1                     # optional, multiplies the value (a surface of the other sign)
//! ```
//!
//! A variable's value in mavid's units is `sign * value * unit^k * rate^j`, with k the term's
//! total power of angles and surfaces (per degree: 180/pi per power) and j its total power of
//! rates (2 per power for a set normalised by V).

use super::derivs::{AngleUnit, Derivative, DerivativeSet, Reference};
use super::mat::{MatError, MatFile};
use crate::model::{Coef, Monomial, Regressor};
use serde::Deserialize;
use std::path::Path;

/// The `format` a parameter map carries.
pub const FORMAT: &str = "mavid-parameter-map";

/// Why a parameter set cannot be read; every variant names the file at fault.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    /// The map file cannot be read, is not valid TOML, or has unknown or mistyped keys.
    #[error("{map}: {reason}")]
    Map {
        /// The map file as given.
        map: String,
        /// What is wrong.
        reason: String,
    },
    /// A `[[term]]` (by its variable) or section entry of the map is invalid.
    #[error("{map}: {entry}: {reason}")]
    Entry {
        /// The map file as given.
        map: String,
        /// `term "C_L_alpha"`, `[mass].m`.
        entry: String,
        /// What is wrong.
        reason: String,
    },
    /// The MAT file, or a variable the map names in it.
    #[error(transparent)]
    Mat(#[from] MatError),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMap {
    format: String,
    #[allow(dead_code)]
    description: Option<String>,
    rates: Option<String>,
    reference: Option<RawReference>,
    mass: Option<RawMass>,
    #[serde(default)]
    term: Vec<RawTerm>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawReference {
    #[serde(rename = "S")]
    s: Option<String>,
    b: Option<String>,
    c: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMass {
    m: String,
    #[serde(rename = "Ixx")]
    ixx: String,
    #[serde(rename = "Iyy")]
    iyy: String,
    #[serde(rename = "Izz")]
    izz: String,
    #[serde(rename = "Ixz")]
    ixz: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTerm {
    variable: String,
    coef: String,
    term: String,
    unit: Option<String>,
    sign: Option<f64>,
}

/// Mass and inertia of a parameter set (kg, kg m^2, body axes; Ixz = integral(x z dm)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetMass {
    /// Mass (kg).
    pub m: f64,
    /// Ixx, Iyy, Izz, Ixz (kg m^2).
    pub inertia: [f64; 4],
}

/// A parameter set, read: its terms in mavid's units and, when the map names them, its mass
/// and inertia.
#[derive(Debug, Clone)]
pub struct ParameterSet {
    /// The terms (each `field` is its MAT variable), the reference geometry, the notes.
    pub derivatives: DerivativeSet,
    /// Mass and inertia, when the map has `[mass]`.
    pub mass: Option<SetMass>,
}

/// Is the regressor an angle or a surface deflection (its derivative has a per-angle unit)?
fn is_angle(r: Regressor) -> bool {
    matches!(
        r,
        Regressor::Alpha | Regressor::Beta | Regressor::DeSym | Regressor::DeAsy | Regressor::Dr
    )
}

/// Is the regressor a non-dimensional rate?
fn is_rate(r: Regressor) -> bool {
    matches!(
        r,
        Regressor::PHat | Regressor::QHat | Regressor::RHat | Regressor::AlphaDotHat
    )
}

/// Factor from the set's rate normalisation to mavid's (p b / 2V): 1 for "2V", 2 for "V".
fn rate_factor(rates: Option<&str>) -> Result<Option<f64>, String> {
    match rates {
        None => Ok(None),
        Some("2V") | Some("b/2V") => Ok(Some(1.0)),
        Some("V") | Some("b/V") => Ok(Some(2.0)),
        Some(r) => Err(format!("rates = \"{r}\": expected \"2V\" or \"V\"")),
    }
}

/// The MAT variable `name` as a finite real scalar.
fn finite(m: &MatFile, name: &str) -> Result<f64, ParamError> {
    let v = m.scalar(name)?;
    if !v.is_finite() {
        let found = m.lookup(name)?;
        return Err(m.wrong(name, "a finite real scalar", found).into());
    }
    Ok(v)
}

/// One `[[term]]`: its coefficient, term and the factor into mavid's units.
fn term_of(
    t: &RawTerm,
    rates: Option<f64>,
    map: &str,
) -> Result<(Coef, Monomial, f64), ParamError> {
    let entry = format!("term \"{}\"", t.variable);
    let bad = |reason: String| ParamError::Entry {
        map: map.to_string(),
        entry: entry.clone(),
        reason,
    };
    let coef = Coef::parse(&t.coef).ok_or_else(|| {
        bad(format!(
            "coef \"{}\": expected CL, CD, CY, Cl, Cm or Cn",
            t.coef
        ))
    })?;
    let term = Monomial::parse(&t.term).map_err(|e| bad(format!("term \"{}\": {e}", t.term)))?;
    let (mut angles, mut rate_power) = (0i32, 0i32);
    for (r, p) in term.factors() {
        if is_angle(*r) {
            angles += *p as i32;
        } else if is_rate(*r) {
            rate_power += *p as i32;
        }
    }
    let unit = match (&t.unit, angles) {
        (None, 0) => 1.0,
        (None, _) => {
            return Err(bad(
                "unit missing: per_rad or per_deg (it must be declared)".into(),
            ))
        }
        (Some(u), _) => AngleUnit::parse(u)
            .ok_or_else(|| bad(format!("unit \"{u}\": expected per_rad or per_deg")))?
            .to_per_rad(),
    };
    let rate = match (rates, rate_power) {
        (_, 0) => 1.0,
        (Some(f), _) => f,
        (None, _) => {
            return Err(bad(
                "a rate term needs the map's rates = \"2V\" or \"V\" (it must be declared)".into(),
            ))
        }
    };
    let sign = t.sign.unwrap_or(1.0);
    if sign != 1.0 && sign != -1.0 {
        return Err(bad(format!("sign {sign}: must be 1 or -1")));
    }
    Ok((coef, term, sign * unit.powi(angles) * rate.powi(rate_power)))
}

fn read_map(map: &Path) -> Result<RawMap, ParamError> {
    let name = map.display().to_string();
    let err = |reason: String| ParamError::Map {
        map: name.clone(),
        reason,
    };
    let text = std::fs::read_to_string(map).map_err(|e| err(format!("cannot read: {e}")))?;
    let raw: RawMap = toml::from_str(&text).map_err(|e| err(e.to_string()))?;
    if raw.format != FORMAT {
        return Err(err(format!(
            "format = \"{}\": expected \"{FORMAT}\"",
            raw.format
        )));
    }
    Ok(raw)
}

/// Reads the parameter set `mat` through the parameter map `map`.
pub fn read_parameters(mat: &Path, map: &Path) -> Result<ParameterSet, ParamError> {
    let raw = read_map(map)?;
    let map_name = map.display().to_string();
    let m = MatFile::read(mat)?;
    let rates = rate_factor(raw.rates.as_deref()).map_err(|reason| ParamError::Entry {
        map: map_name.clone(),
        entry: "rates".into(),
        reason,
    })?;
    let mut set = DerivativeSet {
        file: m.file.clone(),
        ..Default::default()
    };
    for t in &raw.term {
        let (coef, term, factor) = term_of(t, rates, &map_name)?;
        let value = finite(&m, &t.variable)? * factor;
        if set.get(coef, &term).is_some() {
            return Err(ParamError::Entry {
                map: map_name.clone(),
                entry: format!("term \"{}\"", t.variable),
                reason: format!("{coef} {term} is given twice"),
            });
        }
        set.derivatives.push(Derivative {
            coef,
            term,
            value,
            field: t.variable.clone(),
        });
    }
    if let Some(r) = &raw.reference {
        let get = |v: &Option<String>| v.as_deref().map(|n| finite(&m, n)).transpose();
        set.reference = Reference {
            s: get(&r.s)?,
            b: get(&r.b)?,
            c: get(&r.c)?,
            ..Default::default()
        };
    }
    let mass = match &raw.mass {
        None => None,
        Some(ms) => Some(SetMass {
            m: finite(&m, &ms.m)?,
            inertia: [
                finite(&m, &ms.ixx)?,
                finite(&m, &ms.iyy)?,
                finite(&m, &ms.izz)?,
                ms.ixz
                    .as_deref()
                    .map(|n| finite(&m, n))
                    .transpose()?
                    .unwrap_or(0.0),
            ],
        }),
    };
    set.notes.extend(m.warnings.iter().cloned());
    set.notes.push(format!(
        "{} term(s) from {} through the parameter map {map_name}",
        set.derivatives.len(),
        m.file
    ));
    Ok(ParameterSet {
        derivatives: set,
        mass,
    })
}
