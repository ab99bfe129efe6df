//! Deserializers for the manifest's value forms: a number or `{ value, source }`, a mass that
//! is a number or a source's name, a control's tool key (text or integer), and the values
//! written as text and parsed on the way in (frames, product conventions, angle units, terms,
//! coefficients, constraints, control regressors). Errors raised here carry the value's place,
//! so the message names its line and field.

use crate::fit::Constraint;
use crate::ingest::derivs::AngleUnit;
use crate::ingest::mass::{Frame, Products};
use crate::model::{Coef, Monomial, Regressor};
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::Deserialize;
use std::fmt;

/// A number, with the text saying where it comes from when the manifest gives one.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    /// The number, in the unit its key documents (S in m^2, b and c in m, m in kg, T0 in N).
    pub value: f64,
    /// The `source` text of the `{ value, source }` form; None for a bare number.
    pub source: Option<String>,
}

const QUANTITY_KEYS: &[&str] = &["value", "source"];

/// Reads `{ value = .., source = ".." }` from a table.
fn quantity_from_map<'de, A: MapAccess<'de>>(mut map: A) -> Result<Quantity, A::Error> {
    let (mut value, mut source) = (None, None);
    while let Some(k) = map.next_key::<String>()? {
        match k.as_str() {
            "value" => value = Some(map.next_value::<f64>()?),
            "source" => source = Some(map.next_value::<String>()?),
            other => return Err(de::Error::unknown_field(other, QUANTITY_KEYS)),
        }
    }
    let value = value.ok_or_else(|| de::Error::missing_field("value"))?;
    Ok(Quantity { value, source })
}

struct QuantityVisitor;

impl<'de> Visitor<'de> for QuantityVisitor {
    type Value = Quantity;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number or { value, source }")
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Quantity, E> {
        Ok(Quantity {
            value: v,
            source: None,
        })
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Quantity, E> {
        self.visit_f64(v as f64)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Quantity, E> {
        self.visit_f64(v as f64)
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Quantity, A::Error> {
        quantity_from_map(map)
    }
}

impl<'de> Deserialize<'de> for Quantity {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(QuantityVisitor)
    }
}

/// `[mass].m`: a number / `{ value, source }`, or the name of a mass source.
#[derive(Debug, Clone, PartialEq)]
pub enum MassValue {
    Given(Quantity),
    Source(String),
}

struct MassVisitor;

impl<'de> Visitor<'de> for MassVisitor {
    type Value = MassValue;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number, { value, source } or the name of a mass source")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<MassValue, E> {
        Ok(MassValue::Source(v.to_string()))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<MassValue, E> {
        QuantityVisitor.visit_f64(v).map(MassValue::Given)
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<MassValue, E> {
        self.visit_f64(v as f64)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<MassValue, E> {
        self.visit_f64(v as f64)
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<MassValue, A::Error> {
        quantity_from_map(map).map(MassValue::Given)
    }
}

impl<'de> Deserialize<'de> for MassValue {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(MassVisitor)
    }
}

/// A control's name or number in the tool's output (`"1"`, `1`, `"elevator"`, `"d01"`).
#[derive(Debug, Clone, PartialEq)]
pub struct ToolKey(pub String);

struct ToolKeyVisitor;

impl<'de> Visitor<'de> for ToolKeyVisitor {
    type Value = ToolKey;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("the control's name or number in the tool's output")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<ToolKey, E> {
        Ok(ToolKey(v.to_string()))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<ToolKey, E> {
        Ok(ToolKey(v.to_string()))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<ToolKey, E> {
        Ok(ToolKey(v.to_string()))
    }
}

impl<'de> Deserialize<'de> for ToolKey {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ToolKeyVisitor)
    }
}

/// A value written as text in the manifest.
pub trait FromText: Sized {
    /// Parses the text; the error says why it is not a value of this kind.
    fn from_text(s: &str) -> Result<Self, String>;
}

/// A [`FromText`] value, parsed while deserializing (so its errors have a line and a field).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Parsed<T>(pub T);

impl<'de, T: FromText> Deserialize<'de> for Parsed<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        T::from_text(&s).map(Parsed).map_err(de::Error::custom)
    }
}

impl FromText for Frame {
    fn from_text(s: &str) -> Result<Self, String> {
        Frame::parse(s)
    }
}

impl FromText for Products {
    fn from_text(s: &str) -> Result<Self, String> {
        Products::parse(s).ok_or_else(|| {
            format!(
                "\"{s}\": must be \"integral\" (Ixy = +integral x y dm) or \"tensor\" (the \
                 tensor's entries, -integral x y dm)"
            )
        })
    }
}

impl FromText for AngleUnit {
    fn from_text(s: &str) -> Result<Self, String> {
        AngleUnit::parse(s).ok_or_else(|| format!("\"{s}\": must be \"per_rad\" or \"per_deg\""))
    }
}

impl FromText for Monomial {
    fn from_text(s: &str) -> Result<Self, String> {
        Monomial::parse(s).map_err(|e| format!("\"{s}\": {e}"))
    }
}

impl FromText for Coef {
    fn from_text(s: &str) -> Result<Self, String> {
        Coef::parse(s).ok_or_else(|| format!("\"{s}\" is not CL, CD, CY, Cl, Cm or Cn"))
    }
}

impl FromText for Constraint {
    fn from_text(s: &str) -> Result<Self, String> {
        Constraint::parse(s).map_err(|e| e.to_string())
    }
}

/// The model input a tool's control column maps to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlInput(pub Regressor);

impl FromText for ControlInput {
    fn from_text(s: &str) -> Result<Self, String> {
        match s {
            "de_sym" => Ok(ControlInput(Regressor::DeSym)),
            "de_asy" => Ok(ControlInput(Regressor::DeAsy)),
            "dr" => Ok(ControlInput(Regressor::Dr)),
            other => Err(format!("\"{other}\": controls map to de_sym, de_asy or dr")),
        }
    }
}

/// A `[choose]` override key, `"COEF TERM"` (e.g. `"Cm q_hat"`).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct TermKey(pub Coef, pub Monomial);

impl FromText for TermKey {
    fn from_text(key: &str) -> Result<Self, String> {
        let (c, t) = key
            .split_once(' ')
            .ok_or_else(|| format!("\"{key}\": expected \"COEF TERM\", e.g. \"Cm q_hat\""))?;
        Ok(TermKey(Coef::from_text(c.trim())?, Monomial::from_text(t)?))
    }
}
