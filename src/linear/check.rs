//! Mode bands for CI: a spec file (TOML) read and compared with a [`Report`].
//!
//! ```toml
//! [condition]            # optional; command-line options override it
//! speed = 13.0           # m/s
//! altitude = 100.0       # m
//! gamma_deg = 0.0        # or gamma (rad); likewise bank / bank_deg, turn_rate (rad/s)
//!
//! [trim]                 # optional bounds [lo, hi] on alpha, theta, beta, phi, de_sym,
//! alpha_deg = [8.0, 10.5]  # de_asy, dr (rad, or NAME_deg in degrees) and thr
//! thr = [0.2, 0.4]
//!
//! [[mode]]
//! name = "short period"  # as mavid names modes (lower case)
//! model = "full"         # optional: "full" (default, 12 states), "longitudinal", "lateral"
//! wn = [6.0, 9.0]        # rad/s, optional
//! zeta = [0.5, 0.9]      # optional; at least one of wn, zeta
//! ```

use super::trim::{Condition, Turn};
use super::Report;
use serde::Serialize;
use std::path::Path;
use toml::{Table, Value};

/// Which linear model a band refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Which {
    /// The full 12-state model (`model = "full"`, the default).
    Full,
    /// The decoupled longitudinal model (u, w, q, theta).
    Longitudinal,
    /// The decoupled lateral-directional model (beta, p, r, phi, psi).
    Lateral,
}

impl Which {
    /// The spec's and the table's name of the model: "full", "longitudinal" or "lateral".
    pub fn name(self) -> &'static str {
        match self {
            Which::Full => "full",
            Which::Longitudinal => "longitudinal",
            Which::Lateral => "lateral",
        }
    }
}

/// A `[[mode]]` band: the named mode of one model must have its natural frequency and/or damping
/// ratio inside the given closed ranges.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// The mode's name as [`crate::linear::modes`] names modes ("short period", "dutch roll", ...).
    pub name: String,
    /// The linear model whose modes are searched.
    pub model: Which,
    /// Natural-frequency range [lo, hi] (rad/s), if bounded.
    pub wn: Option<[f64; 2]>,
    /// Damping-ratio range [lo, hi], if bounded.
    pub zeta: Option<[f64; 2]>,
}

/// Flight condition fields of a spec (each optional).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpecCondition {
    /// True airspeed (m/s).
    pub speed: Option<f64>,
    /// Altitude (m).
    pub altitude: Option<f64>,
    /// Flight-path angle (rad), climb positive (`gamma_deg` in the file: degrees).
    pub gamma: Option<f64>,
    /// Bank angle of a coordinated turn (rad); exclusive with `turn_rate`.
    pub bank: Option<f64>,
    /// Turn rate psi_dot of a coordinated turn (rad/s); exclusive with `bank`.
    pub turn_rate: Option<f64>,
}

/// A mode-band spec file: the flight condition, trim bounds and mode bands (module docs).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Spec {
    /// The `[condition]` table (each field optional).
    pub condition: SpecCondition,
    /// The `[trim]` bounds: (quantity of [`TRIM_KEYS`], lo, hi), SI (`NAME_deg` converted to rad).
    pub trim: Vec<(String, f64, f64)>,
    /// The `[[mode]]` bands, in file order.
    pub modes: Vec<Band>,
}

/// Trim quantities a spec may bound (the [`crate::linear::trim::Trim`] fields of those names).
pub const TRIM_KEYS: [&str; 8] = [
    "alpha", "theta", "beta", "phi", "de_sym", "de_asy", "dr", "thr",
];

fn num(v: &Value) -> Option<f64> {
    match v {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn range(v: &Value, at: &str) -> Result<[f64; 2], String> {
    let arr = v
        .as_array()
        .ok_or_else(|| format!("{at}: expected [lo, hi], got {v}"))?;
    if arr.len() != 2 {
        return Err(format!(
            "{at}: expected two numbers [lo, hi], got {}",
            arr.len()
        ));
    }
    let lo = num(&arr[0]).ok_or_else(|| format!("{at}: {} is not a number", arr[0]))?;
    let hi = num(&arr[1]).ok_or_else(|| format!("{at}: {} is not a number", arr[1]))?;
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return Err(format!("{at}: [{lo}, {hi}] is not a range lo <= hi"));
    }
    Ok([lo, hi])
}

/// Reads a spec; errors name the file, the field and the reason.
pub fn read_spec(path: &Path) -> Result<Spec, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    parse_spec(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Parses spec text: errors on invalid TOML, unknown keys, a range that is not two finite
/// numbers lo <= hi, a mode without name or without both of wn and zeta, both bank and
/// turn_rate, or a spec with nothing to check. Angles given as `NAME_deg` are converted to rad.
pub fn parse_spec(text: &str) -> Result<Spec, String> {
    let t: Table = text
        .parse()
        .map_err(|e: toml::de::Error| format!("not valid TOML: {}", e.message()))?;
    let mut spec = Spec::default();
    for k in t.keys() {
        if !["condition", "trim", "mode"].contains(&k.as_str()) {
            return Err(format!(
                "unknown key \"{k}\" (expected [condition], [trim], [[mode]])"
            ));
        }
    }
    if let Some(c) = t.get("condition") {
        let c = c.as_table().ok_or("[condition] must be a table")?;
        for (k, v) in c {
            let (base, deg) = match k.strip_suffix("_deg") {
                Some(b) => (b, true),
                None => (k.as_str(), false),
            };
            let x = num(v).ok_or_else(|| format!("condition.{k}: {v} is not a number"))?;
            if !x.is_finite() {
                return Err(format!("condition.{k}: not finite"));
            }
            let x = if deg { x.to_radians() } else { x };
            let slot = match (base, deg) {
                ("speed", false) => &mut spec.condition.speed,
                ("altitude", false) => &mut spec.condition.altitude,
                ("gamma", _) => &mut spec.condition.gamma,
                ("bank", _) => &mut spec.condition.bank,
                ("turn_rate", _) => &mut spec.condition.turn_rate,
                _ => {
                    return Err(format!(
                        "condition.{k}: unknown (expected speed, altitude, gamma[_deg], bank[_deg], turn_rate[_deg])"
                    ))
                }
            };
            *slot = Some(x);
        }
        if spec.condition.bank.is_some() && spec.condition.turn_rate.is_some() {
            return Err("condition: give bank or turn_rate, not both".into());
        }
    }
    if let Some(tr) = t.get("trim") {
        let tr = tr.as_table().ok_or("[trim] must be a table")?;
        for (k, v) in tr {
            let (base, deg) = match k.strip_suffix("_deg") {
                Some(b) => (b, true),
                None => (k.as_str(), false),
            };
            if !TRIM_KEYS.contains(&base) || (deg && base == "thr") {
                return Err(format!(
                    "trim.{k}: unknown (expected {} or NAME_deg for the angles)",
                    TRIM_KEYS.join(", ")
                ));
            }
            let [lo, hi] = range(v, &format!("trim.{k}"))?;
            let f = if deg { 1f64.to_radians() } else { 1.0 };
            spec.trim.push((base.to_string(), lo * f, hi * f));
        }
    }
    match t.get("mode") {
        None => {}
        Some(Value::Array(list)) => {
            for (i, m) in list.iter().enumerate() {
                let at = format!("mode[{i}]");
                let m = m
                    .as_table()
                    .ok_or_else(|| format!("{at}: must be a [[mode]] table"))?;
                for k in m.keys() {
                    if !["name", "model", "wn", "zeta"].contains(&k.as_str()) {
                        return Err(format!(
                            "{at}.{k}: unknown (expected name, model, wn, zeta)"
                        ));
                    }
                }
                let name = m
                    .get("name")
                    .and_then(Value::as_str)
                    .ok_or_else(|| {
                        format!("{at}.name: missing (a mode name such as \"dutch roll\")")
                    })?
                    .to_string();
                let model = match m.get("model").map(|v| v.as_str()) {
                    None => Which::Full,
                    Some(Some("full")) => Which::Full,
                    Some(Some("longitudinal")) => Which::Longitudinal,
                    Some(Some("lateral")) => Which::Lateral,
                    Some(_) => {
                        return Err(format!(
                            "{at}.model: expected \"full\", \"longitudinal\" or \"lateral\""
                        ))
                    }
                };
                let wn = m
                    .get("wn")
                    .map(|v| range(v, &format!("{at}.wn")))
                    .transpose()?;
                let zeta = m
                    .get("zeta")
                    .map(|v| range(v, &format!("{at}.zeta")))
                    .transpose()?;
                if wn.is_none() && zeta.is_none() {
                    return Err(format!(
                        "{at} (\"{name}\"): give wn = [lo, hi], zeta = [lo, hi] or both"
                    ));
                }
                spec.modes.push(Band {
                    name,
                    model,
                    wn,
                    zeta,
                });
            }
        }
        Some(_) => return Err("mode: must be an array of [[mode]] tables".into()),
    }
    if spec.modes.is_empty() && spec.trim.is_empty() {
        return Err("nothing to check: no [[mode]] bands and no [trim] bounds".into());
    }
    Ok(spec)
}

impl SpecCondition {
    /// The condition, with defaults (13 m/s, 100 m, level, straight) for what is missing.
    pub fn condition(&self) -> Condition {
        let turn = match (self.bank, self.turn_rate) {
            (Some(b), _) => Turn::Bank(b),
            (None, Some(r)) => Turn::Rate(r),
            _ => Turn::Straight,
        };
        Condition {
            speed: self.speed.unwrap_or(13.0),
            altitude: self.altitude.unwrap_or(100.0),
            gamma: self.gamma.unwrap_or(0.0),
            turn,
            psi: 0.0,
        }
    }
}

/// One line of the pass/fail table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// "trim", or the model ("full", "longitudinal", "lateral").
    pub model: String,
    /// Mode name or trim quantity.
    pub item: String,
    /// "wn", "zeta" or the trim quantity.
    pub quantity: String,
    /// None when the mode was not found.
    pub value: Option<f64>,
    /// Lower bound (SI: rad/s for wn, rad for angles).
    pub lo: f64,
    /// Upper bound (SI).
    pub hi: f64,
    /// Whether the value lies in [lo, hi] (false when the mode was not found).
    pub pass: bool,
}

/// Compares a report with a spec: one [`Row`] per trim bound, then one per mode band quantity
/// (wn, zeta), in spec order.
pub fn evaluate(spec: &Spec, r: &Report) -> Vec<Row> {
    let mut rows = Vec::new();
    let t = &r.trim;
    for (k, lo, hi) in &spec.trim {
        let v = match k.as_str() {
            "alpha" => t.alpha,
            "theta" => t.theta,
            "beta" => t.beta,
            "phi" => t.phi,
            "de_sym" => t.de_sym,
            "de_asy" => t.de_asy,
            "dr" => t.dr,
            "thr" => t.thr,
            _ => f64::NAN,
        };
        rows.push(Row {
            model: "trim".into(),
            item: k.clone(),
            quantity: k.clone(),
            value: Some(v),
            lo: *lo,
            hi: *hi,
            pass: v >= *lo && v <= *hi,
        });
    }
    for b in &spec.modes {
        let an = match b.model {
            Which::Full => &r.full,
            Which::Longitudinal => &r.lon_modes,
            Which::Lateral => &r.lat_modes,
        };
        let m = an.mode(&b.name);
        for (q, band) in [("wn", b.wn), ("zeta", b.zeta)] {
            let Some([lo, hi]) = band else { continue };
            let v = m.map(|m| if q == "wn" { m.wn } else { m.zeta });
            rows.push(Row {
                model: b.model.name().into(),
                item: b.name.clone(),
                quantity: q.into(),
                value: v,
                lo,
                hi,
                pass: v.is_some_and(|v| v >= lo && v <= hi),
            });
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_errors_name_the_field() {
        let e = parse_spec("[[mode]]\nname = \"roll\"\nwn = [3, 1]\n").unwrap_err();
        assert!(e.contains("mode[0].wn"), "{e}");
        let e = parse_spec("[[mode]]\nname = \"roll\"\n").unwrap_err();
        assert!(e.contains("give wn"), "{e}");
        let e = parse_spec("[condition]\nspeed = \"fast\"\n[[mode]]\nname=\"roll\"\nwn=[1,2]")
            .unwrap_err();
        assert!(e.contains("condition.speed"), "{e}");
        let e = parse_spec("[trim]\nthr_deg = [0, 1]\n").unwrap_err();
        assert!(e.contains("trim.thr_deg"), "{e}");
        let s = parse_spec(
            "[condition]\ngamma_deg = 2\n[trim]\nalpha_deg = [8, 10]\n[[mode]]\nname = \"roll\"\nmodel = \"lateral\"\nzeta = [0.9, 1.1]\n",
        )
        .unwrap();
        assert!((s.condition.gamma.unwrap() - 2f64.to_radians()).abs() < 1e-15);
        assert!((s.trim[0].1 - 8f64.to_radians()).abs() < 1e-15);
        assert_eq!(s.modes[0].model, Which::Lateral);
    }
}
