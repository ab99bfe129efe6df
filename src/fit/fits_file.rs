//! The fit-results file `mavid fit --out fits.toml` writes and `mavid build` reads
//! (format = "mavid-fits", version = 1): per coefficient the chosen alpha order, its reason,
//! R^2, RMS, condition number, n, anomalies and the terms (value, sigma, t), all per radian.

use super::sweep::{CoefFit, FitTerm};
use crate::model::{Coef, Monomial};
use std::path::Path;
use toml::{Table, Value};

/// The `format` key of a fits file; [`read`] refuses any other.
pub const FORMAT: &str = "mavid-fits";

/// The figures of `f` that must be finite to be written, as (key, value).
fn required_figures(f: &CoefFit) -> Vec<(String, f64)> {
    let mut v = vec![("rms".to_string(), f.rms), ("cond".to_string(), f.cond)];
    for t in &f.terms {
        v.push((format!("{} value", t.name), t.value));
        v.push((format!("{} sigma", t.name), t.sigma));
    }
    v
}

/// The TOML text of a set of fits; `t` (value over sigma) and R^2 are left out where they are
/// not finite (an exact fit, a constant coefficient). Errors, naming the coefficient and the
/// figure, when a value, sigma, RMS or condition number is not finite: never written.
pub fn to_toml(inputs: &[String], fits: &[CoefFit]) -> Result<String, String> {
    for f in fits {
        if let Some((k, v)) = required_figures(f)
            .into_iter()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(format!("{} {k} is {v}: the fit is not written", f.coef));
        }
    }
    let mut root = Table::new();
    root.insert("format".into(), Value::String(FORMAT.into()));
    root.insert("version".into(), Value::Integer(1));
    root.insert(
        "units".into(),
        Value::String("per radian (angles in rad); a V term is per m/s".into()),
    );
    root.insert(
        "inputs".into(),
        Value::Array(inputs.iter().map(|s| Value::String(s.clone())).collect()),
    );
    let mut arr = Vec::new();
    for f in fits {
        let mut t = Table::new();
        t.insert("coef".into(), Value::String(f.coef.to_string()));
        t.insert("order".into(), Value::Integer(f.order as i64));
        t.insert("order_reason".into(), Value::String(f.order_reason.clone()));
        if f.r2.is_finite() {
            t.insert("r2".into(), Value::Float(f.r2));
        }
        t.insert("rms".into(), Value::Float(f.rms));
        t.insert("cond".into(), Value::Float(f.cond));
        t.insert("n".into(), Value::Integer(f.n as i64));
        t.insert("robust".into(), Value::Boolean(f.robust));
        t.insert(
            "anomalies".into(),
            Value::Array(
                f.anomalies
                    .iter()
                    .map(|s| Value::String(s.clone()))
                    .collect(),
            ),
        );
        let terms: Vec<Value> = f
            .terms
            .iter()
            .map(|term| {
                let mut x = Table::new();
                x.insert("term".into(), Value::String(term.name.clone()));
                x.insert("value".into(), Value::Float(term.value));
                x.insert("sigma".into(), Value::Float(term.sigma));
                if term.t.is_finite() {
                    x.insert("t".into(), Value::Float(term.t));
                }
                if term.at_bound {
                    x.insert("at_bound".into(), Value::Boolean(true));
                }
                Value::Table(x)
            })
            .collect();
        t.insert("terms".into(), Value::Array(terms));
        arr.push(Value::Table(t));
    }
    root.insert("fit".into(), Value::Array(arr));
    Ok(toml::to_string(&root).unwrap_or_default())
}

/// Reads a fits file back (only what `build` needs: coef, order, terms, r2, anomalies).
pub fn read(path: &Path) -> Result<Vec<CoefFit>, String> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{file}: cannot read: {e}"))?;
    let root: Table = text
        .parse()
        .map_err(|e: toml::de::Error| format!("{file}: not valid TOML: {}", e.message()))?;
    if root.get("format").and_then(Value::as_str) != Some(FORMAT) {
        return Err(format!("{file}: format: must be \"{FORMAT}\""));
    }
    let arr = root
        .get("fit")
        .and_then(Value::as_array)
        .ok_or_else(|| format!("{file}: [[fit]]: missing"))?;
    let mut out = Vec::new();
    for (i, v) in arr.iter().enumerate() {
        let at = format!("{file}: [[fit]] #{}", i + 1);
        let t = v
            .as_table()
            .ok_or_else(|| format!("{at}: must be a table"))?;
        let num = |k: &str| -> Result<f64, String> {
            match t.get(k) {
                Some(Value::Float(x)) => Ok(*x),
                Some(Value::Integer(x)) => Ok(*x as f64),
                _ => Err(format!("{at}.{k}: missing or not a number")),
            }
        };
        let coef = t
            .get("coef")
            .and_then(Value::as_str)
            .and_then(Coef::parse)
            .ok_or_else(|| format!("{at}.coef: missing or not one of CL, CD, CY, Cl, Cm, Cn"))?;
        let mut terms = Vec::new();
        for (j, tv) in t
            .get("terms")
            .and_then(Value::as_array)
            .ok_or_else(|| format!("{at}.terms: missing"))?
            .iter()
            .enumerate()
        {
            let tat = format!("{at}.terms #{}", j + 1);
            let tt = tv
                .as_table()
                .ok_or_else(|| format!("{tat}: must be a table"))?;
            let name = tt
                .get("term")
                .and_then(Value::as_str)
                .ok_or_else(|| format!("{tat}.term: missing"))?
                .to_string();
            let get = |k: &str| -> Result<f64, String> {
                match tt.get(k) {
                    Some(Value::Float(x)) => Ok(*x),
                    Some(Value::Integer(x)) => Ok(*x as f64),
                    _ => Err(format!("{tat}.{k}: missing or not a number")),
                }
            };
            let term = if name == "V" {
                None
            } else {
                Some(Monomial::parse(&name).map_err(|e| format!("{tat}.term: {e}"))?)
            };
            let value = get("value")?;
            let sigma = get("sigma")?;
            terms.push(FitTerm {
                name,
                term,
                value,
                sigma,
                t: value / sigma,
                at_bound: tt.get("at_bound").and_then(Value::as_bool).unwrap_or(false),
            });
        }
        out.push(CoefFit {
            coef,
            order: num("order")? as usize,
            order_reason: t
                .get("order_reason")
                .and_then(Value::as_str)
                .unwrap_or("")
                .to_string(),
            pse: Vec::new(),
            terms,
            // R^2 is absent where it is not defined (a constant coefficient).
            r2: if t.contains_key("r2") {
                num("r2")?
            } else {
                f64::NAN
            },
            rms: num("rms")?,
            cond: num("cond")?,
            n: num("n")? as usize,
            robust: t.get("robust").and_then(Value::as_bool).unwrap_or(false),
            anomalies: t
                .get("anomalies")
                .and_then(Value::as_array)
                .map(|a| {
                    a.iter()
                        .filter_map(|x| x.as_str().map(str::to_string))
                        .collect()
                })
                .unwrap_or_default(),
            notes: Vec::new(),
        });
    }
    Ok(out)
}
