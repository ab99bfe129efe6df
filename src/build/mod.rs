//! `mavid build`: a manifest names the characterization sources (wind-tunnel sweeps or fit
//! results, Tornado and AVL files, CAD mass data, fixed values), the model's term structure, and
//! per term which source wins; the result is one aircraft file whose every term carries value,
//! sigma (where the source gives one) and source.
//!
//! Manifest (TOML, paths relative to the manifest's folder):
//!
//! ```toml
//! format = "mavid-manifest"
//! version = 1
//! name = "AVCAAF"
//! [geometry]                 # S (m^2), b, c (m): numbers, or { value = .., source = ".." }
//! [mass]                     # m: a number/{value, source}, or the name of a mass source;
//! inertia = "cad"            #   inertia: the name of a mass source (converted to body axes)
//! [propulsion]               # T0, T1, T2 ; [actuators] optional, as in the aircraft file
//! [[source]]                 # kinds: sweeps | fits | tornado | avl | components | mass_report | values
//! name = "tunnel"
//! kind = "sweeps"            # files = [...]; optional robust, max_order, level, constrain = [...]
//! [[source]]
//! name = "tornado"
//! kind = "tornado"           # file; control_units = "per_rad" | "per_deg" (REQUIRED: declared,
//! control_units = "per_rad"  #   never guessed); controls = [{ column = "1", to = "de_sym", sign = 1 }]
//!                            #   optional reference_point = [x, y, z], cg = [x, y, z] (the tool's
//!                            #   geometry frame, x aft, y right, z up; moments are moved to the CG)
//! [[source]]                 # avl: as tornado, controls = [{ control = "elevator" | "d01", to, sign }]
//! [[source]]                 # components / mass_report: file, frame = "x=fwd y=left z=up",
//!                            #   products = "integral" | "tensor" (both REQUIRED)
//! [[source]]                 # values: [[source.term]] coef, term, value, optional sigma, note
//! [model]                    # the aircraft's terms per coefficient: CL = ["1", "alpha", ...];
//!                            #   without [model]: every term any aerodynamic source gives
//! [choose]                   # default = [source names in priority order]; "COEF TERM" = "source"
//! ```
//!
//! **Default rule**: a term comes from the first source in `[choose].default` (or, without it,
//! the first aerodynamic source in manifest order) that gives it; a `"COEF TERM" = "name"` entry
//! overrides that for one term; `"none"` leaves the term out. A chosen value of exactly 0 makes
//! no term (said so). Derivative units: sweeps are per radian by the `_deg` column rule, fit
//! files say "per radian", Tornado and AVL angle derivatives are per radian (their own), and
//! their control derivatives are per the manifest's declared `control_units`.

use crate::fit::{self, CoefFit, Constraint, FitOptions};
use crate::ingest::derivs::{self, AngleUnit, ControlMap, DerivativeSet};
use crate::ingest::mass::{self, Frame, MassData, Products};
use crate::ingest::{avl, tornado};
use crate::model::{
    Actuators, AeroTerm, Aircraft, Coef, Geometry, MassProps, Monomial, Propulsion, Regressor,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::{Table, Value};

pub const FORMAT: &str = "mavid-manifest";

/// One source's offer for a term.
#[derive(Debug, Clone, PartialEq)]
pub struct Offer {
    pub value: f64,
    pub sigma: Option<f64>,
    /// Provenance text for the aircraft file.
    pub source: String,
}

/// An aerodynamic source, loaded.
#[derive(Debug, Clone)]
pub struct AeroSource {
    pub name: String,
    pub kind: String,
    pub files: Vec<String>,
    pub terms: BTreeMap<(Coef, Monomial), Offer>,
    pub notes: Vec<String>,
    /// Reference geometry the tool used (S, b, c), if it says.
    pub reference: Option<(Option<f64>, Option<f64>, Option<f64>)>,
    /// Fit anomalies per coefficient (sweeps / fits sources).
    pub anomalies: Vec<String>,
}

/// A loaded manifest with all its sources.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub path: PathBuf,
    pub name: String,
    pub description: Option<String>,
    pub geometry: Geometry,
    pub geometry_sources: Vec<String>,
    pub mass_value: (f64, String),
    pub inertia: (MassData, String),
    pub propulsion: Propulsion,
    pub actuators: Actuators,
    pub aero: Vec<AeroSource>,
    pub model: Option<BTreeMap<Coef, Vec<Monomial>>>,
    pub priority: Vec<String>,
    pub overrides: BTreeMap<(Coef, Monomial), String>,
    pub relative_uncertainty: f64,
    pub inputs: Vec<String>,
    pub notes: Vec<String>,
}

fn err(file: &str, field: &str, why: impl std::fmt::Display) -> String {
    format!("{file}: {field}: {why}")
}

fn num(v: &Value) -> Option<f64> {
    match v {
        Value::Float(x) => Some(*x),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// A number or { value = .., source = ".." }.
fn value_with_source(
    file: &str,
    field: &str,
    v: Option<&Value>,
) -> Result<(f64, Option<String>), String> {
    match v {
        None => Err(err(file, field, "missing")),
        Some(Value::Table(t)) => {
            let x = t
                .get("value")
                .and_then(num)
                .ok_or_else(|| err(file, &format!("{field}.value"), "missing or not a number"))?;
            Ok((
                x,
                t.get("source").and_then(Value::as_str).map(str::to_string),
            ))
        }
        Some(v) => num(v).map(|x| (x, None)).ok_or_else(|| {
            err(
                file,
                field,
                format!(
                    "must be a number or {{ value, source }}, got {}",
                    v.type_str()
                ),
            )
        }),
    }
}

fn parse_term_key(file: &str, field: &str, key: &str) -> Result<(Coef, Monomial), String> {
    let (c, t) = key.split_once(' ').ok_or_else(|| {
        err(
            file,
            field,
            format!("\"{key}\": expected \"COEF TERM\", e.g. \"Cm q_hat\""),
        )
    })?;
    let coef = Coef::parse(c.trim()).ok_or_else(|| {
        err(
            file,
            field,
            format!("\"{c}\" is not CL, CD, CY, Cl, Cm or Cn"),
        )
    })?;
    let term = Monomial::parse(t).map_err(|e| err(file, field, format!("\"{t}\": {e}")))?;
    Ok((coef, term))
}

fn regressor(file: &str, field: &str, s: &str) -> Result<Regressor, String> {
    match s {
        "de_sym" => Ok(Regressor::DeSym),
        "de_asy" => Ok(Regressor::DeAsy),
        "dr" => Ok(Regressor::Dr),
        other => Err(err(
            file,
            field,
            format!("\"{other}\": controls map to de_sym, de_asy or dr"),
        )),
    }
}

fn fit_source(name: &str, files: &[String], fits: &[CoefFit], what: &str) -> AeroSource {
    let mut terms = BTreeMap::new();
    let mut anomalies = Vec::new();
    let mut notes = Vec::new();
    for f in fits {
        for t in &f.terms {
            let Some(m) = &t.term else {
                notes.push(format!(
                    "{} {}: airspeed term, not a model regressor: not offered",
                    f.coef, t.name
                ));
                continue;
            };
            terms.insert(
                (f.coef, m.clone()),
                Offer {
                    value: t.value,
                    sigma: Some(t.sigma),
                    source: format!(
                        "{name}: {what} {} (alpha order {}, R^2 {:.4}, n {}), per rad",
                        files.join(" + "),
                        f.order,
                        f.r2,
                        f.n
                    ),
                },
            );
        }
        for a in &f.anomalies {
            anomalies.push(format!("{}: {a}", f.coef));
        }
    }
    AeroSource {
        name: name.into(),
        kind: "fit".into(),
        files: files.to_vec(),
        terms,
        notes,
        reference: None,
        anomalies,
    }
}

fn deriv_source(
    name: &str,
    kind: &str,
    shown: &str,
    set: DerivativeSet,
    unit_note: &str,
) -> AeroSource {
    let mut terms = BTreeMap::new();
    for d in &set.derivatives {
        terms.insert(
            (d.coef, d.term.clone()),
            Offer {
                value: d.value,
                sigma: None,
                source: format!("{name}: {kind} {shown} field {}, {unit_note}", d.field),
            },
        );
    }
    AeroSource {
        name: name.into(),
        kind: kind.into(),
        files: vec![shown.to_string()],
        terms,
        notes: set.notes.clone(),
        reference: Some((set.reference.s, set.reference.b, set.reference.c)),
        anomalies: Vec::new(),
    }
}

fn vec3(file: &str, field: &str, v: Option<&Value>) -> Result<Option<[f64; 3]>, String> {
    match v {
        None => Ok(None),
        Some(Value::Array(a)) if a.len() == 3 => {
            let mut o = [0.0; 3];
            for (i, x) in a.iter().enumerate() {
                o[i] = num(x).ok_or_else(|| err(file, field, "must be three numbers"))?;
            }
            Ok(Some(o))
        }
        Some(_) => Err(err(file, field, "must be three numbers [x, y, z]")),
    }
}

/// Reads a manifest and loads every source it names.
pub fn load(path: &Path) -> Result<Loaded, String> {
    load_inner(path).map_err(|e| with_line(path, e))
}

/// Adds "line N" to a manifest error "FILE: FIELD: why" by finding FIELD in the file: a section
/// header `[s]` or a source `name = "x"`, then the key inside it.
fn with_line(path: &Path, e: String) -> String {
    let file = path.display().to_string();
    let Some(rest) = e.strip_prefix(&format!("{file}: ")) else {
        return e;
    };
    let Some((field, why)) = rest.split_once(": ") else {
        return e;
    };
    if field.starts_with("line ") {
        return e;
    }
    let Ok(text) = std::fs::read_to_string(path) else {
        return e;
    };
    let lines: Vec<&str> = text.lines().collect();
    let is_header = |l: &str| l.trim_start().starts_with('[');
    // Where the section or source starts, and the key after it.
    let (start, key) = if let Some(q) = field
        .split('"')
        .nth(1)
        .filter(|_| field.starts_with("[[source]]"))
    {
        let needle = format!("name = \"{q}\"");
        let start = lines.iter().position(|l| l.trim() == needle);
        let key = field.rsplit_once("\".").map(|x| x.1.to_string());
        (start, key)
    } else if let Some(sec) = field.strip_prefix('[').and_then(|f| f.split_once(']')) {
        let header = format!("[{}]", sec.0);
        let start = lines.iter().position(|l| l.trim() == header);
        let key = sec
            .1
            .strip_prefix('.')
            .map(|k| k.trim_matches('"').to_string());
        (start, key)
    } else {
        (
            lines.iter().position(|l| {
                l.trim_start().starts_with(&format!("{field} "))
                    || l.trim_start().starts_with(&format!("{field}="))
            }),
            None,
        )
    };
    let Some(start) = start else {
        return e;
    };
    let mut line = start + 1;
    if let Some(k) = key {
        let k = k.split('.').next().unwrap_or("");
        let k = k
            .split(" #")
            .next()
            .unwrap_or("")
            .trim_matches('"')
            .to_string();
        for (i, l) in lines.iter().enumerate().skip(start + 1) {
            if is_header(l) && !l.trim_start().starts_with("[[source.") {
                break;
            }
            let t = l.trim_start().trim_start_matches('"');
            if !k.is_empty()
                && t.starts_with(&k)
                && t[k.len()..]
                    .trim_start()
                    .trim_start_matches('"')
                    .trim_start()
                    .starts_with('=')
            {
                line = i + 1;
                break;
            }
        }
    }
    format!("{file}: line {line}: {field}: {why}")
}

fn load_inner(path: &Path) -> Result<Loaded, String> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{file}: cannot read: {e}"))?;
    let root: Table = text.parse().map_err(|e: toml::de::Error| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
        match line {
            Some(l) => format!("{file}: line {l}: not valid TOML: {}", e.message()),
            None => format!("{file}: not valid TOML: {}", e.message()),
        }
    })?;
    if root.get("format").and_then(Value::as_str) != Some(FORMAT) {
        return Err(err(&file, "format", format!("must be \"{FORMAT}\"")));
    }
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let rel = |s: &str| -> PathBuf { dir.join(s) };
    let name = root
        .get("name")
        .and_then(Value::as_str)
        .ok_or_else(|| err(&file, "name", "missing"))?
        .to_string();
    let section = |k: &str| -> Result<&Table, String> {
        root.get(k)
            .and_then(Value::as_table)
            .ok_or_else(|| err(&file, &format!("[{k}]"), "missing section"))
    };
    let g = section("geometry")?;
    let mut geometry_sources = Vec::new();
    let mut gv = [0.0; 3];
    for (i, k) in ["S", "b", "c"].iter().enumerate() {
        let (v, s) = value_with_source(&file, &format!("[geometry].{k}"), g.get(*k))?;
        if v.is_nan() || v <= 0.0 {
            return Err(err(
                &file,
                &format!("[geometry].{k}"),
                format!("must be positive, got {v}"),
            ));
        }
        gv[i] = v;
        if let Some(s) = s {
            geometry_sources.push(format!("{k}: {s}"));
        }
    }
    let geometry = Geometry {
        s: gv[0],
        b: gv[1],
        c: gv[2],
    };
    let p = section("propulsion")?;
    let mut pv = [0.0; 3];
    for (i, k) in ["T0", "T1", "T2"].iter().enumerate() {
        pv[i] = value_with_source(&file, &format!("[propulsion].{k}"), p.get(*k))?.0;
    }
    let propulsion = Propulsion {
        t0: pv[0],
        t1: pv[1],
        t2: pv[2],
    };
    let actuators = match root.get("actuators").and_then(Value::as_table) {
        None => Actuators::default(),
        Some(a) => {
            let get = |k: &str| -> Result<Option<f64>, String> {
                match a.get(k) {
                    None => Ok(None),
                    Some(v) => num(v)
                        .map(Some)
                        .ok_or_else(|| err(&file, &format!("[actuators].{k}"), "must be a number")),
                }
            };
            Actuators {
                de_limit: get("de_limit")?,
                dr_limit: get("dr_limit")?,
                rate_limit: get("rate_limit")?,
                delay: get("delay")?,
                lag: get("lag")?,
            }
        }
    };
    let mut inputs = vec![file.clone()];
    let mut aero = Vec::new();
    let mut masses: BTreeMap<String, MassData> = BTreeMap::new();
    let sources = root
        .get("source")
        .and_then(Value::as_array)
        .ok_or_else(|| err(&file, "[[source]]", "missing: a manifest names its sources"))?;
    for (i, sv) in sources.iter().enumerate() {
        let at = format!("[[source]] #{}", i + 1);
        let s = sv
            .as_table()
            .ok_or_else(|| err(&file, &at, "must be a table"))?;
        let sname = s
            .get("name")
            .and_then(Value::as_str)
            .ok_or_else(|| err(&file, &format!("{at}.name"), "missing"))?
            .to_string();
        let at = format!("[[source]] \"{sname}\"");
        if sname == "none"
            || aero.iter().any(|a: &AeroSource| a.name == sname)
            || masses.contains_key(&sname)
        {
            return Err(err(&file, &at, "name is \"none\" or used twice"));
        }
        let kind = s
            .get("kind")
            .and_then(Value::as_str)
            .ok_or_else(|| err(&file, &format!("{at}.kind"), "missing"))?;
        let one_file = || -> Result<(PathBuf, String), String> {
            let f = s
                .get("file")
                .and_then(Value::as_str)
                .ok_or_else(|| err(&file, &format!("{at}.file"), "missing"))?;
            Ok((rel(f), f.to_string()))
        };
        let str_field = |k: &str| -> Result<&str, String> {
            s.get(k)
                .and_then(Value::as_str)
                .ok_or_else(|| err(&file, &format!("{at}.{k}"), "missing (it must be declared)"))
        };
        match kind {
            "sweeps" => {
                let files: Vec<String> = s
                    .get("files")
                    .and_then(Value::as_array)
                    .ok_or_else(|| err(&file, &format!("{at}.files"), "missing"))?
                    .iter()
                    .map(|v| {
                        v.as_str()
                            .map(str::to_string)
                            .ok_or_else(|| err(&file, &format!("{at}.files"), "must be strings"))
                    })
                    .collect::<Result<_, _>>()?;
                let mut opt = FitOptions::default();
                if let Some(v) = s.get("robust") {
                    opt.robust = v.as_bool().ok_or_else(|| {
                        err(&file, &format!("{at}.robust"), "must be true or false")
                    })?;
                }
                if let Some(v) = s.get("max_order").and_then(Value::as_integer) {
                    opt.max_order = v.clamp(0, 4) as usize;
                }
                if let Some(v) = s.get("level").and_then(num) {
                    opt.level = v;
                }
                if let Some(a) = s.get("constrain").and_then(Value::as_array) {
                    for c in a {
                        let t = c.as_str().ok_or_else(|| {
                            err(&file, &format!("{at}.constrain"), "must be strings")
                        })?;
                        opt.constraints.push(
                            Constraint::parse(t)
                                .map_err(|e| err(&file, &format!("{at}.constrain"), e))?,
                        );
                    }
                }
                let paths: Vec<PathBuf> = files.iter().map(|f| rel(f)).collect();
                let (_, fits) = fit::fit_files(&paths, &opt).map_err(|e| err(&file, &at, e))?;
                inputs.extend(paths.iter().map(|p| p.display().to_string()));
                aero.push(fit_source(&sname, &files, &fits, "fit of sweeps"));
            }
            "fits" => {
                let (p, f) = one_file()?;
                let fits = fit::fits_file::read(&p).map_err(|e| err(&file, &at, e))?;
                inputs.push(p.display().to_string());
                aero.push(fit_source(&sname, &[f], &fits, "fit results"));
            }
            "tornado" | "avl" => {
                let (p, shown) = one_file()?;
                let unit_s = str_field("control_units")?;
                let unit = AngleUnit::parse(unit_s).ok_or_else(|| {
                    err(
                        &file,
                        &format!("{at}.control_units"),
                        format!("\"{unit_s}\": must be \"per_rad\" or \"per_deg\""),
                    )
                })?;
                let mut maps = Vec::new();
                if let Some(a) = s.get("controls").and_then(Value::as_array) {
                    for (k, c) in a.iter().enumerate() {
                        let cat = format!("{at}.controls #{}", k + 1);
                        let t = c
                            .as_table()
                            .ok_or_else(|| err(&file, &cat, "must be a table"))?;
                        let key_name = if kind == "tornado" {
                            "column"
                        } else {
                            "control"
                        };
                        let key = match t.get(key_name) {
                            Some(Value::String(s)) => s.clone(),
                            Some(Value::Integer(i)) => i.to_string(),
                            _ => return Err(err(&file, &format!("{cat}.{key_name}"), "missing")),
                        };
                        let to = t
                            .get("to")
                            .and_then(Value::as_str)
                            .ok_or_else(|| err(&file, &format!("{cat}.to"), "missing"))?;
                        let sign = t.get("sign").and_then(num).unwrap_or(1.0);
                        maps.push(ControlMap {
                            key,
                            to: regressor(&file, &format!("{cat}.to"), to)?,
                            sign,
                        });
                    }
                }
                let mut set = if kind == "tornado" {
                    tornado::read(&p, &maps, unit).map_err(|e| e.to_string())?
                } else {
                    avl::read(&p, &maps, unit).map_err(|e| e.to_string())?
                };
                let refp = vec3(
                    &file,
                    &format!("{at}.reference_point"),
                    s.get("reference_point"),
                )?
                .or(set.reference.point);
                let cg = vec3(&file, &format!("{at}.cg"), s.get("cg"))?;
                match (refp, cg) {
                    (Some(r), Some(c)) => {
                        // Tool geometry frames are x aft, y right, z up.
                        let d = [-(r[0] - c[0]), r[1] - c[1], -(r[2] - c[2])];
                        let scale = s.get("length_scale").and_then(num).unwrap_or(1.0);
                        derivs::transfer_to_cg(
                            &mut set,
                            d.map(|x| x * scale),
                            geometry.b,
                            geometry.c,
                        );
                    }
                    (Some(_), None) => set.notes.push(
                        "reference point given but no cg: moments taken as about the CG".into(),
                    ),
                    _ => set
                        .notes
                        .push("no reference point declared: moments taken as about the CG".into()),
                }
                inputs.push(p.display().to_string());
                let note = format!(
                    "per rad (control derivatives declared {unit_s}), converted to body axes"
                );
                aero.push(deriv_source(&sname, kind, &shown, set, &note));
            }
            "components" | "mass_report" => {
                let (p, _) = one_file()?;
                let fr = str_field("frame")?;
                let frame = Frame::parse(fr).map_err(|e| err(&file, &format!("{at}.frame"), e))?;
                let pr = str_field("products")?;
                let products = Products::parse(pr).ok_or_else(|| err(&file, &format!("{at}.products"), format!("\"{pr}\": must be \"integral\" (Ixy = +integral x y dm) or \"tensor\" (the tensor's entries, -integral x y dm)")))?;
                let md = if kind == "components" {
                    mass::read_components(&p, frame, products)
                } else {
                    mass::read_report(&p, frame, products)
                }
                .map_err(|e| e.to_string())?;
                inputs.push(p.display().to_string());
                masses.insert(sname, md);
            }
            "values" => {
                let mut terms = BTreeMap::new();
                for (k, tv) in s
                    .get("term")
                    .and_then(Value::as_array)
                    .ok_or_else(|| err(&file, &format!("{at}.term"), "missing [[source.term]]"))?
                    .iter()
                    .enumerate()
                {
                    let tat = format!("{at}.term #{}", k + 1);
                    let t = tv
                        .as_table()
                        .ok_or_else(|| err(&file, &tat, "must be a table"))?;
                    let c = t
                        .get("coef")
                        .and_then(Value::as_str)
                        .ok_or_else(|| err(&file, &format!("{tat}.coef"), "missing"))?;
                    let tm = t
                        .get("term")
                        .and_then(Value::as_str)
                        .ok_or_else(|| err(&file, &format!("{tat}.term"), "missing"))?;
                    let key = parse_term_key(&file, &tat, &format!("{c} {tm}"))?;
                    let value = t.get("value").and_then(num).ok_or_else(|| {
                        err(&file, &format!("{tat}.value"), "missing or not a number")
                    })?;
                    let sigma = t.get("sigma").and_then(num);
                    let note = t.get("note").and_then(Value::as_str).unwrap_or("");
                    terms.insert(
                        key,
                        Offer {
                            value,
                            sigma,
                            source: format!("{sname}: {note}"),
                        },
                    );
                }
                aero.push(AeroSource {
                    name: sname,
                    kind: "values".into(),
                    files: vec![],
                    terms,
                    notes: vec![],
                    reference: None,
                    anomalies: vec![],
                });
            }
            other => {
                return Err(err(&file, &format!("{at}.kind"), format!("\"{other}\": known kinds are sweeps, fits, tornado, avl, components, mass_report, values")));
            }
        }
    }
    let m = section("mass")?;
    let mass_value = match m.get("m") {
        Some(Value::String(src)) => {
            let md = masses
                .get(src)
                .ok_or_else(|| err(&file, "[mass].m", format!("no mass source named \"{src}\"")))?;
            (md.mass, format!("{src}: {}", md.file))
        }
        v => {
            let (x, s) = value_with_source(&file, "[mass].m", v)?;
            (x, s.unwrap_or_else(|| "manifest".into()))
        }
    };
    let inertia_src = m.get("inertia").and_then(Value::as_str).ok_or_else(|| {
        err(
            &file,
            "[mass].inertia",
            "missing: the name of a mass source",
        )
    })?;
    let md = masses
        .get(inertia_src)
        .ok_or_else(|| {
            err(
                &file,
                "[mass].inertia",
                format!("no mass source named \"{inertia_src}\""),
            )
        })?
        .clone();
    if md.tensor.is_none() {
        return Err(err(
            &file,
            "[mass].inertia",
            format!(
                "source \"{inertia_src}\" ({}) has masses only, no inertia",
                md.file
            ),
        ));
    }
    let model = match root.get("model").and_then(Value::as_table) {
        None => None,
        Some(t) => {
            let mut out = BTreeMap::new();
            for (k, v) in t {
                let coef = Coef::parse(k).ok_or_else(|| {
                    err(
                        &file,
                        &format!("[model].{k}"),
                        "not CL, CD, CY, Cl, Cm or Cn",
                    )
                })?;
                let arr = v.as_array().ok_or_else(|| {
                    err(&file, &format!("[model].{k}"), "must be a list of terms")
                })?;
                let mut terms = Vec::new();
                for x in arr {
                    let s = x
                        .as_str()
                        .ok_or_else(|| err(&file, &format!("[model].{k}"), "terms are strings"))?;
                    terms.push(Monomial::parse(s).map_err(|e| {
                        err(&file, &format!("[model].{k}"), format!("\"{s}\": {e}"))
                    })?);
                }
                out.insert(coef, terms);
            }
            Some(out)
        }
    };
    let mut priority: Vec<String> = aero.iter().map(|a| a.name.clone()).collect();
    let mut overrides = BTreeMap::new();
    let mut relative_uncertainty = 0.1;
    if let Some(ch) = root.get("choose").and_then(Value::as_table) {
        for (k, v) in ch {
            if k == "default" {
                let list: Vec<String> = v
                    .as_array()
                    .ok_or_else(|| {
                        err(&file, "[choose].default", "must be a list of source names")
                    })?
                    .iter()
                    .filter_map(|x| x.as_str().map(str::to_string))
                    .collect();
                for n in &list {
                    if !aero.iter().any(|a| &a.name == n) {
                        return Err(err(
                            &file,
                            "[choose].default",
                            format!("no aerodynamic source named \"{n}\""),
                        ));
                    }
                }
                priority = list;
                continue;
            }
            if k == "relative_uncertainty" {
                relative_uncertainty = num(v).ok_or_else(|| {
                    err(&file, "[choose].relative_uncertainty", "must be a number")
                })?;
                continue;
            }
            let key = parse_term_key(&file, &format!("[choose].\"{k}\""), k)?;
            let src = v.as_str().ok_or_else(|| {
                err(
                    &file,
                    &format!("[choose].\"{k}\""),
                    "must be a source name or \"none\"",
                )
            })?;
            if src != "none" && !aero.iter().any(|a| a.name == src) {
                return Err(err(
                    &file,
                    &format!("[choose].\"{k}\""),
                    format!("no aerodynamic source named \"{src}\""),
                ));
            }
            overrides.insert(key, src.to_string());
        }
    }
    Ok(Loaded {
        path: path.to_path_buf(),
        name,
        description: root
            .get("description")
            .and_then(Value::as_str)
            .map(str::to_string),
        geometry,
        geometry_sources,
        mass_value,
        inertia: (md, inertia_src.to_string()),
        propulsion,
        actuators,
        aero,
        model,
        priority,
        overrides,
        relative_uncertainty,
        inputs,
        notes: Vec::new(),
    })
}

/// Where one term of the built model came from.
#[derive(Debug, Clone)]
pub struct Choice {
    pub coef: Coef,
    pub term: Monomial,
    /// None: left out ("none", or a zero value).
    pub source: Option<String>,
    pub offer: Option<Offer>,
    pub why: String,
}

impl Loaded {
    pub fn source(&self, name: &str) -> Option<&AeroSource> {
        self.aero.iter().find(|a| a.name == name)
    }

    /// Every (coef, term) any aerodynamic source gives, in canonical order.
    pub fn all_terms(&self) -> Vec<(Coef, Monomial)> {
        let mut v: Vec<(Coef, Monomial)> = self
            .aero
            .iter()
            .flat_map(|a| a.terms.keys().cloned())
            .collect();
        v.sort();
        v.dedup();
        v
    }

    /// The model's terms: [model] if given, else every term offered.
    pub fn model_terms(&self) -> Vec<(Coef, Monomial)> {
        match &self.model {
            Some(m) => m
                .iter()
                .flat_map(|(c, ts)| ts.iter().map(move |t| (*c, t.clone())))
                .collect(),
            None => self.all_terms(),
        }
    }

    /// Applies the rule to one term.
    pub fn choose(&self, coef: Coef, term: &Monomial) -> Result<Choice, String> {
        let file = self.path.display().to_string();
        let key = (coef, term.clone());
        if let Some(src) = self.overrides.get(&key) {
            if src == "none" {
                return Ok(Choice {
                    coef,
                    term: term.clone(),
                    source: None,
                    offer: None,
                    why: "left out by [choose]".into(),
                });
            }
            let offer = self
                .source(src)
                .and_then(|a| a.terms.get(&key))
                .ok_or_else(|| {
                    err(
                        &file,
                        &format!("[choose].\"{coef} {term}\""),
                        format!("source \"{src}\" gives no {coef} {term}"),
                    )
                })?;
            return Ok(Choice {
                coef,
                term: term.clone(),
                source: Some(src.clone()),
                offer: Some(offer.clone()),
                why: "[choose]".into(),
            });
        }
        for name in &self.priority {
            if let Some(o) = self.source(name).and_then(|a| a.terms.get(&key)) {
                return Ok(Choice {
                    coef,
                    term: term.clone(),
                    source: Some(name.clone()),
                    offer: Some(o.clone()),
                    why: format!("default order ({})", self.priority.join(" > ")),
                });
            }
        }
        Err(err(
            &file,
            "[model]",
            format!("{coef} {term}: no source gives it"),
        ))
    }

    /// Builds the aircraft (revision 1, no parent; the caller makes it a child of an existing
    /// file when replacing one).
    pub fn build(&self) -> Result<(Aircraft, Vec<Choice>, Vec<String>), String> {
        let mut notes = Vec::new();
        let mut aero = Vec::new();
        let mut choices = Vec::new();
        for (coef, term) in self.model_terms() {
            let ch = self.choose(coef, &term)?;
            if let Some(o) = &ch.offer {
                if o.value == 0.0 {
                    notes.push(format!(
                        "{coef} {term}: {} gives exactly 0: no term",
                        ch.source.as_deref().unwrap_or("")
                    ));
                    choices.push(Choice {
                        source: None,
                        why: "value 0".into(),
                        ..ch
                    });
                    continue;
                }
                aero.push(AeroTerm {
                    coef,
                    term: term.clone(),
                    value: o.value,
                    sigma: o.sigma,
                    source: Some(o.source.clone()),
                });
            }
            choices.push(ch);
        }
        for a in &self.aero {
            if let Some((s, b, c)) = a.reference {
                for (k, v, g) in [
                    ("S", s, self.geometry.s),
                    ("b", b, self.geometry.b),
                    ("c", c, self.geometry.c),
                ] {
                    if let Some(v) = v {
                        if (v - g).abs() > 0.01 * g {
                            notes.push(format!("source \"{}\": its reference {k} = {v} differs from [geometry].{k} = {g}: its coefficients use other reference values", a.name));
                        }
                    }
                }
            }
        }
        let b = self.inertia.0.to_body().ok_or("no inertia")?;
        let mass = MassProps {
            m: self.mass_value.0,
            ixx: b.ixx,
            iyy: b.iyy,
            izz: b.izz,
            ixy: b.ixy,
            ixz: b.ixz,
            iyz: b.iyz,
        };
        let mut ac = Aircraft {
            name: self.name.clone(),
            revision: 1,
            parent: String::new(),
            geometry: self.geometry,
            mass,
            propulsion: self.propulsion,
            actuators: self.actuators,
            aero,
            history: Vec::new(),
        };
        ac.canonicalize();
        Ok((ac, choices, notes))
    }
}

/// A row of `mavid sources`: one derivative, every source's value.
#[derive(Debug, Clone)]
pub struct Row {
    pub coef: Coef,
    pub term: Monomial,
    pub offers: Vec<(String, Offer)>,
    pub chosen: Option<String>,
    pub in_model: bool,
    /// Pairs of sources that disagree beyond their uncertainties, with the difference in sigmas.
    pub disagree: Vec<(String, String, f64)>,
}

/// Side-by-side table of all sources. Two values disagree when |a - b| > 2 sqrt(sa^2 + sb^2),
/// where a source without a sigma is given `relative_uncertainty` |value| (default 10%).
pub fn side_by_side(l: &Loaded) -> Vec<Row> {
    let model: Vec<(Coef, Monomial)> = l.model_terms();
    l.all_terms()
        .into_iter()
        .map(|(coef, term)| {
            let key = (coef, term.clone());
            let offers: Vec<(String, Offer)> = l
                .aero
                .iter()
                .filter_map(|a| a.terms.get(&key).map(|o| (a.name.clone(), o.clone())))
                .collect();
            let mut disagree = Vec::new();
            for i in 0..offers.len() {
                for j in i + 1..offers.len() {
                    let (a, b) = (&offers[i].1, &offers[j].1);
                    let sa = a.sigma.unwrap_or(l.relative_uncertainty * a.value.abs());
                    let sb = b.sigma.unwrap_or(l.relative_uncertainty * b.value.abs());
                    let s = (sa * sa + sb * sb).sqrt();
                    let d = (a.value - b.value).abs();
                    if d > 2.0 * s {
                        disagree.push((
                            offers[i].0.clone(),
                            offers[j].0.clone(),
                            if s > 0.0 { d / s } else { f64::INFINITY },
                        ));
                    }
                }
            }
            let in_model = model.contains(&key);
            let chosen = if in_model {
                l.choose(coef, &term).ok().and_then(|c| c.source)
            } else {
                None
            };
            Row {
                coef,
                term,
                offers,
                chosen,
                in_model,
                disagree,
            }
        })
        .collect()
}
