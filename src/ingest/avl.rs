//! AVL stability output: the `.st` file of AVL's ST command, both the human-readable layout of
//! AVL 3.3x/3.40 (`NAME = value` pairs; control derivatives `CLd1` or `CLd01`, names in the
//! `slat d1 flap d2 ...` header) and the machine-readable `DERMATS` layout of AVL 3.52 (values
//! followed by `| label : names`, control derivatives as `CLd*` rows).
//!
//! AVL prints these derivatives in its stability axes, "Standard axis orientation, X fwd,
//! Z down": CL, CD, CY, Cm are what mavid uses; Cl' and Cn' are about the stability x and z
//! axes, and p', r' are stability-axis rates. mavid's Cl, Cn and p_hat, r_hat are body-axis, so
//! they are rotated by the run's alpha: [Cl; Cn] = R [Cl'; Cn'], d/d[p, r] = d/d[p', r'] R^T,
//! R = [[cos a, -sin a], [sin a, cos a]]. Alpha and beta in the file are in degrees; alpha/beta
//! and rate derivatives are per radian and per non-dimensional rate (AVL's own); control
//! derivatives are per unit of AVL's deflection variable, which is degrees in AVL: the manifest
//! declares the unit. Xref, Yref, Zref are in AVL's geometry frame (x aft, y right, z up).
//! The human-readable layout prints its control Cl, Cn derivatives in body axes under the
//! stability-axis labels (AVL 3.3x's DERMATS writes the body-axis values): those are taken
//! as they are.
//!
//! Constant terms are the totals at the run state minus every other term there: the alpha and
//! beta terms, the rate terms, and the mapped controls at their run deflections (the `CONTROL`
//! values, or the `name = value` lines after the totals).

use super::derivs::{AngleUnit, ControlMap, Derivative, DerivativeSet, Reference};
use crate::model::{Coef, Monomial, Regressor};
use std::collections::HashMap;
use std::path::Path;

/// Why an AVL stability file cannot be imported; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum AvlError {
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
        /// The AVL name the value belongs to (`CLa`, `Cnb`, ...).
        field: String,
        /// The value as written.
        text: String,
    },
    /// A control number or count above [`MAX_CONTROLS`]: a corrupt file, not a run.
    #[error("{file}: line {line}: {what} {value}: an AVL run has at most {MAX_CONTROLS} controls")]
    TooManyControls {
        /// The file as given.
        file: String,
        /// 1-based line of the number.
        line: usize,
        /// What the number is (`control count`, `control d123`).
        what: String,
        /// The number as written.
        value: String,
    },
    /// A field the import needs (`Alpha`, `Beta`, `CLa`, ...) is absent.
    #[error(
        "{file}: field \"{field}\" missing: not an AVL stability (.st) file, or one cut short?"
    )]
    Missing {
        /// The file as given.
        file: String,
        /// The AVL name of the missing field.
        field: String,
    },
    /// A body-axis (`.sb`) file where a stability (`.st`) file is read.
    #[error("{file}: AVL body-axis derivatives (.sb, CXu .. Cnr): an avl source reads the stability file (.st) of the run; give the .sb as its body_axes cross-check")]
    BodyAxes {
        /// The file as given.
        file: String,
    },
    /// A control the manifest maps is not among the file's.
    #[error("{file}: the manifest maps control \"{key}\", which the file does not have (its controls: {known})")]
    UnknownControl {
        /// The file as given.
        file: String,
        /// The manifest's control key.
        key: String,
        /// The file's controls, "d1 (elevator), d2 (aileron)".
        known: String,
    },
}

/// Raw name -> value pairs of an AVL output file, in file order (first occurrence wins), plus
/// the control names by number.
#[derive(Debug, Clone, Default)]
pub struct AvlRaw {
    /// Every value by AVL's name (`Alpha`, `CLtot`, `Cma`, `CLd01`), as printed (degrees for
    /// Alpha and Beta, AVL's stability axes).
    pub values: HashMap<String, f64>,
    /// The names in the order they first appear in the file.
    pub order: Vec<String>,
    /// Control names, index 0 = d1 / d01.
    pub controls: Vec<String>,
    /// The machine-readable `DERMATS`/`DERMATB` layout of AVL 3.52 (false: the human-readable
    /// layout of AVL 3.3x/3.40).
    pub machine_readable: bool,
}

/// Most controls a file may name: AVL's control derivatives are printed with two-digit
/// numbers (`CLd01` .. `CLd99`). A larger number or count is refused before anything is
/// allocated for it.
pub const MAX_CONTROLS: usize = 99;

fn is_dnum(t: &str) -> bool {
    t.len() > 1 && t.starts_with('d') && t[1..].bytes().all(|b| b.is_ascii_digit())
}

impl AvlRaw {
    fn put(&mut self, k: &str, v: f64) {
        if !self.values.contains_key(k) {
            self.values.insert(k.to_string(), v);
            self.order.push(k.to_string());
        }
    }
    /// The value AVL prints under the name `k`, if the file has it.
    pub fn get(&self, k: &str) -> Option<f64> {
        self.values.get(k).copied()
    }
}

/// The `CONTROL` or `DESIGN` block of the machine-readable layout at line index `at`: a count,
/// then one `value name` line per variable (the run's deflection, in AVL's unit), stored under
/// the name as the human-readable layout's `name = value` lines are. Returns the index of the
/// line after the block.
fn run_values_block(
    lines: &[&str],
    at: usize,
    raw: &mut AvlRaw,
    file: &str,
) -> Result<usize, AvlError> {
    let count = lines.get(at + 1).map_or("", |l| l.trim());
    let n: usize = count.parse().map_err(|_| AvlError::NotNumber {
        file: file.to_string(),
        line: at + 2,
        field: format!("{} count", lines[at].trim()),
        text: crate::format::excerpt(count),
    })?;
    if n > MAX_CONTROLS {
        return Err(AvlError::TooManyControls {
            file: file.to_string(),
            line: at + 2,
            what: format!("{} count", lines[at].trim()),
            value: count.to_string(),
        });
    }
    for k in 0..n {
        let Some(line) = lines.get(at + 2 + k) else {
            break;
        };
        let mut toks = line.split_whitespace();
        if let (Some(v), Some(name)) = (toks.next(), toks.next()) {
            let v: f64 = v.parse().map_err(|_| AvlError::NotNumber {
                file: file.to_string(),
                line: at + 3 + k,
                field: name.to_string(),
                text: crate::format::excerpt(v),
            })?;
            raw.put(name, v);
        }
    }
    Ok(at + 2 + n)
}

/// Parses either layout (AVL 3.3x/3.40 `NAME = value`, or AVL 3.52 `DERMATS`) into raw
/// name/value pairs, no unit or axis conversion. `file` names the file in errors; errors when a
/// value is not a number.
pub fn parse_raw(text: &str, file: &str) -> Result<AvlRaw, AvlError> {
    let mut raw = AvlRaw::default();
    let bad = |line: usize, field: &str, tok: &str| AvlError::NotNumber {
        file: file.to_string(),
        line,
        field: field.to_string(),
        text: crate::format::excerpt(tok),
    };
    let too_many = |line: usize, what: &str, value: &str| AvlError::TooManyControls {
        file: file.to_string(),
        line,
        what: what.to_string(),
        value: value.to_string(),
    };
    if text.trim_start().starts_with("DERMAT") {
        raw.machine_readable = true;
        let lines: Vec<&str> = text.lines().collect();
        let mut i = 0;
        while i < lines.len() {
            let l = lines[i];
            if matches!(l.trim(), "CONTROL" | "DESIGN") {
                i = run_values_block(&lines, i, &mut raw, file)?;
                continue;
            }
            if let Some((vals, label)) = l.split_once('|') {
                let label = label.trim();
                if label.starts_with("# control vars") {
                    let n: usize = vals.trim().parse().unwrap_or(0);
                    if n > MAX_CONTROLS {
                        return Err(too_many(i + 1, "control count", vals.trim()));
                    }
                    for k in 0..n {
                        if let Some(name) = lines.get(i + 1 + k) {
                            raw.controls.push(name.trim().to_string());
                        }
                    }
                    i += 1 + n;
                    continue;
                }
                let names_part = label.rsplit_once(':').map_or(label, |x| x.1);
                let names: Vec<&str> = names_part.split(',').map(str::trim).collect();
                let nums: Vec<&str> = vals.split_whitespace().collect();
                if names.len() == 1 && names[0].ends_with('*') {
                    let stem = names[0].trim_end_matches('*');
                    for (k, t) in nums.iter().enumerate() {
                        let key = format!("{stem}{:02}", k + 1);
                        let v: f64 = t.parse().map_err(|_| bad(i + 1, &key, t))?;
                        raw.put(&key, v);
                    }
                } else if names.len() == nums.len() {
                    for (n, t) in names.iter().zip(&nums) {
                        let v: f64 = t.parse().map_err(|_| bad(i + 1, n, t))?;
                        raw.put(n, v);
                    }
                }
            }
            i += 1;
        }
        return Ok(raw);
    }
    for (i, line) in text.lines().enumerate() {
        let toks: Vec<&str> = line.split_whitespace().collect();
        // Control header "slat d1 flap d2 ...".
        if toks.len() >= 2
            && toks.len().is_multiple_of(2)
            && toks.iter().skip(1).step_by(2).all(|t| is_dnum(t))
        {
            for pair in toks.chunks(2) {
                let k: usize = pair[1][1..].parse().unwrap_or(usize::MAX);
                if k > MAX_CONTROLS {
                    return Err(too_many(i + 1, "control", pair[1]));
                }
                if k >= 1 {
                    if raw.controls.len() < k {
                        raw.controls.resize(k, String::new());
                    }
                    raw.controls[k - 1] = pair[0].to_string();
                }
            }
            continue;
        }
        let mut j = 0;
        while j < toks.len() {
            let t = toks[j];
            let (name, val) = if t == "=" && j >= 1 && j + 1 < toks.len() {
                (toks[j - 1], toks[j + 1])
            } else if let Some(v) = t.strip_prefix('=').filter(|v| !v.is_empty()) {
                if j == 0 {
                    j += 1;
                    continue;
                }
                (toks[j - 1], v)
            } else {
                j += 1;
                continue;
            };
            // Multi-word labels such as "Clb Cnr / Clr Cnb =" are not derivatives.
            let multi = j >= 2 && toks[j - 2] == "/";
            if !multi && !name.starts_with('|') {
                let v: f64 = val.parse().map_err(|_| bad(i + 1, name, val))?;
                raw.put(name, v);
            }
            j += 2;
        }
    }
    Ok(raw)
}

/// Reads an AVL `.st` file into mavid terms. `controls` maps AVL controls (by name, "d1" or
/// "d01") to mavid controls; `control_unit` is the unit of AVL's deflection variable (degrees
/// unless the user's AVL setup says otherwise).
pub fn read(
    path: &Path,
    controls: &[ControlMap],
    control_unit: AngleUnit,
) -> Result<DerivativeSet, AvlError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| AvlError::Io {
        file: file.clone(),
        source: e,
    })?;
    let raw = parse_raw(&text, &file)?;
    convert(&raw, &file, controls, control_unit)
}

/// Adds one derivative to `set`.
fn push(set: &mut DerivativeSet, coef: Coef, term: Monomial, value: f64, field: String) {
    set.derivatives.push(Derivative {
        coef,
        term,
        value,
        field,
    });
}

/// A first-degree term of one regressor.
fn single(r: Regressor) -> Monomial {
    Monomial::of(&[(r, 1)])
}

/// The angle and rate derivatives every AVL stability file holds (both layouts).
const COMPLETE: [&str; 25] = [
    "CLa", "CLb", "CYa", "CYb", "Cla", "Clb", "Cma", "Cmb", "Cna", "Cnb", "CLp", "CLq", "CLr",
    "CYp", "CYq", "CYr", "Clp", "Clq", "Clr", "Cmp", "Cmq", "Cmr", "Cnp", "Cnq", "Cnr",
];

/// Errors when a control the manifest maps is not in the file, or the file lacks one of its
/// derivatives (a file cut short).
fn check_controls(
    raw: &AvlRaw,
    file: &str,
    controls: &[ControlMap],
    vars: &[Variable],
) -> Result<(), AvlError> {
    let names: Vec<String> = (1..=raw.controls.len().max(vars.len().saturating_sub(2)))
        .map(|k| {
            let n = raw.controls.get(k - 1).cloned().unwrap_or_default();
            format!("d{k} ({n})")
        })
        .collect();
    for c in controls {
        let found = raw.controls.contains(&c.key)
            || (1..=names.len()).any(|k| c.key == format!("d{k}") || c.key == format!("d{k:02}"));
        if !found {
            return Err(AvlError::UnknownControl {
                file: file.to_string(),
                key: c.key.clone(),
                known: if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                },
            });
        }
    }
    for v in vars.iter().skip(2) {
        let suf = &v.suffix;
        for nm in ["CL", "CY", "Cl", "Cm", "Cn"] {
            if raw.get(&format!("{nm}{suf}")).is_none() {
                return Err(AvlError::Missing {
                    file: file.to_string(),
                    field: format!("{nm}{suf}"),
                });
            }
        }
    }
    Ok(())
}

/// Stability-axis name of each mavid coefficient that AVL gives directly.
const STABILITY: [(Coef, &str); 4] = [
    (Coef::CL, "CL"),
    (Coef::CD, "CD"),
    (Coef::CY, "CY"),
    (Coef::Cm, "Cm"),
];

/// A derivative variable of the file: alpha, beta or a control the manifest maps.
struct Variable {
    /// AVL's suffix of its derivatives (`a`, `b`, `d4`, `d03`).
    suffix: String,
    /// The mavid term the derivatives are with respect to.
    term: Monomial,
    /// Scale to per radian of the mavid regressor (control sign and unit).
    scale: f64,
    /// AVL's name of the control (the name its run deflection is printed under); None for
    /// alpha and beta.
    control: Option<String>,
}

/// The derivative variables: alpha and beta, then every control the manifest maps; and the
/// controls no map names.
fn variables(
    raw: &AvlRaw,
    controls: &[ControlMap],
    control_unit: AngleUnit,
) -> (Vec<Variable>, Vec<String>) {
    let angle = |suffix: &str, r: Regressor| Variable {
        suffix: suffix.into(),
        term: single(r),
        scale: 1.0,
        control: None,
    };
    let mut vars = vec![angle("a", Regressor::Alpha), angle("b", Regressor::Beta)];
    let mut unmapped = Vec::new();
    let ncontrols = raw
        .order
        .iter()
        .filter_map(|k| k.strip_prefix("CLd"))
        .filter(|s| s.bytes().all(|b| b.is_ascii_digit()))
        .count()
        .max(raw.controls.len());
    for k in 1..=ncontrols {
        let name = raw.controls.get(k - 1).cloned().unwrap_or_default();
        let map = controls
            .iter()
            .find(|c| c.key == name || c.key == format!("d{k}") || c.key == format!("d{k:02}"));
        let suffix = if raw.get(&format!("CLd{k:02}")).is_some() {
            format!("d{k:02}")
        } else {
            format!("d{k}")
        };
        match map {
            Some(c) => vars.push(Variable {
                suffix,
                term: single(c.to),
                scale: c.sign * control_unit.to_per_rad(),
                control: Some(name),
            }),
            None => unmapped.push(format!("{suffix} ({name})")),
        }
    }
    (vars, unmapped)
}

/// Why a derivative the classic layout does not print is absent.
const NOT_PRINTED: &str = "not in the file (this AVL layout prints no such derivative)";

/// Angle and control derivatives; Cl', Cn' rotated from stability to body axes (angles and
/// controls rotate nothing else).
fn variable_derivatives(
    raw: &AvlRaw,
    vars: &[Variable],
    (ca, sa): (f64, f64),
    set: &mut DerivativeSet,
) {
    for Variable {
        suffix: suf,
        term,
        scale,
        ..
    } in vars
    {
        for (coef, nm) in STABILITY {
            let field = format!("{nm}{suf}");
            match raw.get(&field) {
                Some(v) if coef == Coef::CY && suf == "b" => {
                    // mavid's side force is along body y with no sideslip rotation of the drag
                    // (conventions.md): the profile drag's side component -CDvis beta belongs
                    // to CY_beta, as AVL's own body-axis CYv = CYb - CDvis shows.
                    let cdv = raw.get("CDvis").unwrap_or(0.0);
                    push(
                        set,
                        coef,
                        term.clone(),
                        (v - cdv) * scale,
                        format!("{field} - CDvis"),
                    );
                }
                Some(v) => push(set, coef, term.clone(), v * scale, field),
                None => set.mark_absent(coef, term.clone(), &field, NOT_PRINTED),
            }
        }
        if let (Some(l), Some(n)) = (raw.get(&format!("Cl{suf}")), raw.get(&format!("Cn{suf}"))) {
            let body = control_moments_in_body_axes(raw, suf);
            let (ca, sa) = if body { (1.0, 0.0) } else { (ca, sa) };
            let field = if body {
                format!("Cl{suf}, Cn{suf} (body axes, as this layout prints them)")
            } else {
                format!("Cl'{suf}, Cn'{suf} rotated to body axes")
            };
            let (bl, bn) = to_body((ca, sa), l, n);
            push(set, Coef::Cl, term.clone(), scale * bl, field.clone());
            push(set, Coef::Cn, term.clone(), scale * bn, field);
        }
    }
}

/// Whether the file's roll and yaw moment derivatives with respect to variable `suffix` are
/// already in body axes: the control derivatives of the human-readable layout are. AVL 3.3x
/// computes their stability-axis values and prints the body-axis ones (`DIR*CRTOT_D`,
/// `DIR*CNTOT_D` in DERMATS, under the `Cl'`, `Cn'` labels): the B737 `.st` and `.sb` of one run
/// print the same Cld, Cnd where a rotation by its 1.9 deg would change Cnd3 by half. AVL 3.52's
/// machine-readable layout prints them in stability axes, as its `.sb` confirms.
fn control_moments_in_body_axes(raw: &AvlRaw, suffix: &str) -> bool {
    !raw.machine_readable && suffix.starts_with('d')
}

/// A stability-axis (x', z') pair, a roll and a yaw quantity, in body axes:
/// [x; z] = R [x'; z'], R = [[cos a, -sin a], [sin a, cos a]].
fn to_body((ca, sa): (f64, f64), l: f64, n: f64) -> (f64, f64) {
    (ca * l - sa * n, sa * l + ca * n)
}

/// The roll/yaw rate-derivative matrix M = [[Clp, Clr], [Cnp, Cnr]] in body axes,
/// D_body = R M R^T (moments and rates both rotate).
fn rates_to_body(rot: (f64, f64), m: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let (lp, np) = to_body(rot, m[0][0], m[1][0]);
    let (lr, nr) = to_body(rot, m[0][1], m[1][1]);
    let (dlp, dlr) = to_body(rot, lp, lr);
    let (dnp, dnr) = to_body(rot, np, nr);
    [[dlp, dlr], [dnp, dnr]]
}

/// Rate derivatives: q' = q; p' and r' rotate, and Clp..Cnr as D_body = R M R^T.
fn rate_derivatives(raw: &AvlRaw, (ca, sa): (f64, f64), set: &mut DerivativeSet) {
    for (coef, nm) in STABILITY {
        let field = format!("{nm}q");
        match raw.get(&field) {
            Some(v) => push(set, coef, single(Regressor::QHat), v, field),
            None => set.mark_absent(coef, single(Regressor::QHat), &field, NOT_PRINTED),
        }
    }
    if let (Some(lq), Some(nq)) = (raw.get("Clq"), raw.get("Cnq")) {
        let f = "Clq, Cnq rotated".to_string();
        let (l, n) = to_body((ca, sa), lq, nq);
        push(set, Coef::Cl, single(Regressor::QHat), l, f.clone());
        push(set, Coef::Cn, single(Regressor::QHat), n, f);
    }
    for (coef, nm) in STABILITY {
        if raw.get(&format!("{nm}p")).is_none() || raw.get(&format!("{nm}r")).is_none() {
            for r in [Regressor::PHat, Regressor::RHat] {
                set.mark_absent(coef, single(r), &format!("{nm}p, {nm}r"), NOT_PRINTED);
            }
        }
        if let (Some(p), Some(r)) = (raw.get(&format!("{nm}p")), raw.get(&format!("{nm}r"))) {
            let f = format!("{nm}p, {nm}r rotated");
            let (bp, br) = to_body((ca, sa), p, r);
            push(set, coef, single(Regressor::PHat), bp, f.clone());
            push(set, coef, single(Regressor::RHat), br, f);
        }
    }
    if let (Some(lp), Some(lr), Some(np), Some(nr)) = (
        raw.get("Clp"),
        raw.get("Clr"),
        raw.get("Cnp"),
        raw.get("Cnr"),
    ) {
        let d = rates_to_body((ca, sa), [[lp, lr], [np, nr]]);
        let f = "Clp, Clr, Cnp, Cnr rotated to body axes".to_string();
        push(set, Coef::Cl, single(Regressor::PHat), d[0][0], f.clone());
        push(set, Coef::Cl, single(Regressor::RHat), d[0][1], f.clone());
        push(set, Coef::Cn, single(Regressor::PHat), d[1][0], f.clone());
        push(set, Coef::Cn, single(Regressor::RHat), d[1][1], f);
    }
}

/// The coefficient totals at the run state in mavid's axes: CL, CD, CY, Cm as printed, Cl'tot
/// and Cn'tot rotated to body axes (a file with only Cltot, Cntot gives those as they are).
fn body_totals(raw: &AvlRaw, (ca, sa): (f64, f64)) -> Vec<(Coef, f64)> {
    let tot = |k: &str| raw.get(k);
    let lt = tot("Cl'tot").or(tot("Cltot"));
    let nt = tot("Cn'tot").or(tot("Cntot"));
    let mut totals: Vec<(Coef, f64)> = [
        (Coef::CL, "CLtot"),
        (Coef::CD, "CDtot"),
        (Coef::CY, "CYtot"),
        (Coef::Cm, "Cmtot"),
    ]
    .into_iter()
    .filter_map(|(c, k)| tot(k).map(|v| (c, v)))
    .collect();
    match (lt, nt, tot("Cl'tot")) {
        (Some(l), Some(n), Some(_)) => {
            let (l, n) = to_body((ca, sa), l, n);
            totals.push((Coef::Cl, l));
            totals.push((Coef::Cn, n));
        }
        (Some(l), Some(n), None) => {
            totals.push((Coef::Cl, l));
            totals.push((Coef::Cn, n));
        }
        _ => {}
    }
    totals
}

/// The mapped controls' share of each coefficient at the run deflections, sum of C_d * d in
/// AVL's own unit (Cl, Cn in body axes: see [`control_moments_in_body_axes`]), by coefficient in
/// [`Coef::ALL`] order; a control whose run deflection the file does not print counts 0 and is
/// noted.
fn control_shares(
    raw: &AvlRaw,
    vars: &[Variable],
    (ca, sa): (f64, f64),
    set: &mut DerivativeSet,
) -> [f64; 6] {
    let mut stab = [0.0; 6];
    for v in vars {
        let Some(name) = &v.control else { continue };
        let Some(d) = raw.get(name) else {
            set.notes.push(format!(
                "the run deflection of control {} ({name}) is not in the file: its terms taken as 0 in the constant terms",
                v.suffix
            ));
            continue;
        };
        for (i, c) in Coef::ALL.iter().enumerate() {
            let field = format!("{}{}", c.name(), v.suffix);
            stab[i] += raw.get(&field).unwrap_or(0.0) * d;
        }
    }
    let idx = |c: Coef| Coef::ALL.iter().position(|x| *x == c).unwrap_or(0);
    let (ca, sa) = if raw.machine_readable {
        (ca, sa)
    } else {
        (1.0, 0.0)
    };
    let (l, n) = (stab[idx(Coef::Cl)], stab[idx(Coef::Cn)]);
    (stab[idx(Coef::Cl)], stab[idx(Coef::Cn)]) = to_body((ca, sa), l, n);
    stab
}

/// Totals at the run state turned into constant terms: C0 = Ctot minus every term of the
/// expansion at the run state, i.e. the alpha and beta terms, the body-rate terms at pb/2V,
/// qc/2V, rb/2V, and the mapped controls at their run deflections (AVL trims with its controls:
/// C0 is the coefficient with mavid's controls at zero). A control no map names keeps its run
/// deflection inside C0 (the model holds it there).
fn constant_terms(
    raw: &AvlRaw,
    vars: &[Variable],
    (alpha, beta): (f64, f64),
    set: &mut DerivativeSet,
) {
    let rot = (alpha.cos(), alpha.sin());
    let state = [
        (Regressor::Alpha, alpha),
        (Regressor::Beta, beta),
        (Regressor::PHat, raw.get("pb/2V").unwrap_or(0.0)),
        (Regressor::QHat, raw.get("qc/2V").unwrap_or(0.0)),
        (Regressor::RHat, raw.get("rb/2V").unwrap_or(0.0)),
    ];
    let shares = control_shares(raw, vars, rot, set);
    for (coef, v) in body_totals(raw, rot) {
        let terms: f64 = state
            .iter()
            .map(|&(r, x)| set.get(coef, &single(r)).map_or(0.0, |d| d.value) * x)
            .sum();
        let i = Coef::ALL.iter().position(|x| *x == coef).unwrap_or(0);
        push(
            set,
            coef,
            Monomial::constant(),
            v - terms - shares[i],
            format!(
                "{coef}tot at the run state minus its alpha, beta, rate and mapped-control terms"
            ),
        );
    }
}

/// The derivatives of a parsed AVL output in mavid's terms: stability-axis values rotated to
/// body axes at the run alpha, controls mapped by the manifest and scaled to per radian,
/// constant terms from the totals.
pub fn convert(
    raw: &AvlRaw,
    file: &str,
    controls: &[ControlMap],
    control_unit: AngleUnit,
) -> Result<DerivativeSet, AvlError> {
    let need = |k: &str| {
        raw.get(k).ok_or_else(|| AvlError::Missing {
            file: file.to_string(),
            field: k.to_string(),
        })
    };
    if raw.get("CLa").is_none() && raw.get("Clv").is_some() {
        return Err(AvlError::BodyAxes {
            file: file.to_string(),
        });
    }
    let alpha = need("Alpha")?.to_radians();
    let beta = need("Beta")?.to_radians();
    // A file cut short (or edited) loses its last derivatives: every one of them is needed,
    // or the build would fill the gap from other sources without a word.
    for k in COMPLETE {
        need(k)?;
    }
    // Both layouts end with the neutral point: without it the file was cut.
    if !raw.values.keys().any(|k| k.ends_with("Xnp")) {
        return Err(AvlError::Missing {
            file: file.to_string(),
            field: "Xnp (the neutral point, the file's last block)".into(),
        });
    }
    let rot = (alpha.cos(), alpha.sin());
    let mut set = DerivativeSet {
        file: file.to_string(),
        reference: Reference {
            s: raw.get("Sref"),
            b: raw.get("Bref"),
            c: raw.get("Cref"),
            point: match (raw.get("Xref"), raw.get("Yref"), raw.get("Zref")) {
                (Some(x), Some(y), Some(z)) => Some([x, y, z]),
                _ => None,
            },
            alpha,
            beta,
            v: None,
        },
        ..Default::default()
    };
    let (vars, unmapped) = variables(raw, controls, control_unit);
    check_controls(raw, file, controls, &vars)?;
    variable_derivatives(raw, &vars, rot, &mut set);
    rate_derivatives(raw, rot, &mut set);
    constant_terms(raw, &vars, (alpha, beta), &mut set);
    if !unmapped.is_empty() {
        set.notes.push(format!(
            "AVL control(s) {} not mapped to de_sym/de_asy/dr by the manifest: ignored (their run deflections stay in the constant terms)",
            unmapped.join(", ")
        ));
    }
    set.controls = unmapped;
    set.notes.push(format!(
        "stability-axis Cl', Cn', p', r' rotated to body axes at the run alpha {:.4} deg; control derivatives x {} (declared {:?})",
        alpha.to_degrees(),
        control_unit.to_per_rad(),
        control_unit
    ));
    Ok(set)
}

/// How closely a `.sb` value must match the `.st` value rotated to body axes: absolute (the
/// classic layout prints 6 decimals, and a rotation of printed values differs by a few units of
/// the last one) plus relative.
const BODY_AXIS_ABS: f64 = 1e-5;
/// The relative part of the `.sb` check's tolerance.
const BODY_AXIS_REL: f64 = 2e-3;

/// The `.st` (stability-axis) derivatives of a run rotated to AVL's body axes, by the `.sb`
/// file's names: CYv (CYb - CDvis), Clv, Cnv (per v/V, i.e. per beta), Cmw (Cma cos alpha), the rate
/// derivatives CYp, CYr, Clp, Clr, Cnp, Cnr, Cmq, and each control's CY, Cl, Cm, Cn (rotated
/// only where the layout prints them in stability axes).
fn st_in_body_axes(st: &AvlRaw) -> Vec<(String, f64)> {
    let a = st.get("Alpha").unwrap_or(0.0).to_radians();
    let (ca, sa) = (a.cos(), a.sin());
    let g = |k: &str| st.get(k);
    let mut out = Vec::new();
    let mut put = |name: String, v: Option<f64>| {
        if let Some(v) = v {
            out.push((name, v));
        }
    };
    // The body-axis side force per v/V also carries the profile drag's side component, which
    // the stability-axis CYb leaves out: CYv = CYb - CDvis.
    put(
        "CYv".into(),
        g("CYb").map(|y| y - g("CDvis").unwrap_or(0.0)),
    );
    put("Cmw".into(), g("Cma").map(|m| m * ca));
    put("Cmq".into(), g("Cmq"));
    let rot = |l: Option<f64>, n: Option<f64>| l.zip(n).map(|(l, n)| to_body((ca, sa), l, n));
    if let Some((l, n)) = rot(g("Clb"), g("Cnb")) {
        put("Clv".into(), Some(l));
        put("Cnv".into(), Some(n));
    }
    if let Some((p, r)) = rot(g("CYp"), g("CYr")) {
        put("CYp".into(), Some(p));
        put("CYr".into(), Some(r));
    }
    if let (Some(lp), Some(lr), Some(np), Some(nr)) = (g("Clp"), g("Clr"), g("Cnp"), g("Cnr")) {
        let d = rates_to_body((ca, sa), [[lp, lr], [np, nr]]);
        put("Clp".into(), Some(d[0][0]));
        put("Clr".into(), Some(d[0][1]));
        put("Cnp".into(), Some(d[1][0]));
        put("Cnr".into(), Some(d[1][1]));
    }
    for k in 1..=st.controls.len().max(1) {
        for suf in [format!("d{k}"), format!("d{k:02}")] {
            put(format!("CY{suf}"), g(&format!("CY{suf}")));
            put(format!("Cm{suf}"), g(&format!("Cm{suf}")));
            let (l, n) = (g(&format!("Cl{suf}")), g(&format!("Cn{suf}")));
            let body = if st.machine_readable {
                rot(l, n)
            } else {
                l.zip(n)
            };
            if let Some((l, n)) = body {
                put(format!("Cl{suf}"), Some(l));
                put(format!("Cn{suf}"), Some(n));
            }
        }
    }
    out
}

/// Cross-checks a run's `.st` against the same run's `.sb` (AVL's body-axis derivatives):
/// every derivative both give, the `.st` one rotated by the run alpha. Returns how many were
/// compared and one line per disagreement beyond the printed precision
/// (|st - sb| > 1e-5 + 2e-3 |sb|).
pub fn body_axis_check(st: &AvlRaw, sb: &AvlRaw) -> (usize, Vec<String>) {
    let mut compared = 0;
    let mut bad = Vec::new();
    for (name, ours) in st_in_body_axes(st) {
        let Some(theirs) = sb.get(&name) else {
            continue;
        };
        compared += 1;
        if (ours - theirs).abs() > BODY_AXIS_ABS + BODY_AXIS_REL * theirs.abs() {
            bad.push(format!(
                "{name}: the .st gives {ours:.6} in body axes, the .sb {theirs:.6}"
            ));
        }
    }
    let (a_st, a_sb) = (st.get("Alpha"), sb.get("Alpha"));
    if let (Some(x), Some(y)) = (a_st, a_sb) {
        if (x - y).abs() > BODY_AXIS_ABS {
            bad.push(format!(
                "Alpha: the .st's run is at {x} deg, the .sb's at {y} deg (not the same run)"
            ));
        }
    }
    (compared, bad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_numbers_beyond_an_avl_run_are_refused_before_allocating() {
        // Found by fuzzing the AVL samples: a huge number in the control header made the
        // reader allocate a name for every number up to it (capacity overflow or abort).
        let classic = "  slat d1  flap d4000000000000\n Alpha = 1.0\n";
        let e = parse_raw(classic, "b737.st").unwrap_err().to_string();
        assert!(
            e.contains("b737.st: line 1") && e.contains("d4000000000000") && e.contains("99"),
            "{e}"
        );
        // The machine-readable layout's control count: a loop over every number up to it.
        let dermat = "DERMATS\n 18446744073709551615 | # control vars\nflap\n";
        let e = parse_raw(dermat, "supra.st").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("control count"), "{e}");
        // Within the limit both still read.
        let raw = parse_raw("  slat d1  flap d99\n", "x.st").unwrap();
        assert_eq!(
            (raw.controls.len(), raw.controls[98].as_str()),
            (99, "flap")
        );
    }
}
