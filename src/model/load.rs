//! Reading and validating an aircraft file. Every finding names the field and the reason;
//! `Report` carries all of them, so `mavid inspect` can list every problem at once.

use super::aircraft::*;
use super::term::{Coef, Monomial};
use nalgebra::SymmetricEigen;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use toml::{Table, Value};

/// What validation found: the model (if it could be read at all), errors and warnings.
#[derive(Debug, Clone)]
pub struct Report {
    /// The file checked (as given; used in messages).
    pub file: PathBuf,
    /// The model, canonicalized; None when there is any error.
    pub aircraft: Option<Aircraft>,
    /// Findings that make the model unusable, each naming the field and the reason.
    pub errors: Vec<String>,
    /// Findings that leave the model usable but suspect.
    pub warnings: Vec<String>,
}

/// An aircraft file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// Path of the aircraft file, as given.
        file: String,
        /// What the operating system reported.
        source: std::io::Error,
    },
    /// The file was not written: it exists (without force), is of a kind mavid never
    /// replaces, or the write failed ([`crate::io::OutputError`]).
    #[error(transparent)]
    Output(#[from] crate::io::OutputError),
    /// The file was read but validation found errors.
    #[error("{file}: {} error(s):\n  {}", errors.len(), errors.join("\n  "))]
    Invalid {
        /// Path of the aircraft file, as given.
        file: String,
        /// Every error, each naming the field and the reason.
        errors: Vec<String>,
    },
    /// The model would not load again (a non-finite value, a term the reader refuses): it
    /// is not written.
    #[error("{file}: not written: the model would not load again:\n  {}", errors.join("\n  "))]
    Unloadable {
        /// Path the model was to be written to.
        file: String,
        /// What the reader would refuse, each naming the field.
        errors: Vec<String>,
    },
}

/// Reads and validates; errors make the model unusable, warnings are returned with it.
pub fn load(path: &Path) -> Result<(Aircraft, Vec<String>), ModelError> {
    let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
        file: path.display().to_string(),
        source: e,
    })?;
    let r = check_str(&text, path);
    match r.aircraft {
        Some(a) if r.errors.is_empty() => Ok((a, r.warnings)),
        _ => Err(ModelError::Invalid {
            file: path.display().to_string(),
            errors: r.errors,
        }),
    }
}

/// Validates the text of an aircraft file (`path` is only used in messages).
pub fn check_str(text: &str, path: &Path) -> Report {
    let mut cx = Cx::default();
    let aircraft = match text.parse::<Table>() {
        Ok(table) => read(&table, &mut cx),
        Err(e) => {
            cx.err(
                String::new(),
                format!("not valid TOML: {}", e.message()),
                line_of(text, e.span()),
            );
            None
        }
    };
    if let Some(a) = &aircraft {
        if cx.errors.is_empty() {
            plausibility(a, &mut cx);
        }
    }
    Report {
        file: path.to_path_buf(),
        aircraft: if cx.errors.is_empty() { aircraft } else { None },
        errors: cx.errors,
        warnings: cx.warnings,
    }
}

fn line_of(text: &str, span: Option<std::ops::Range<usize>>) -> Option<usize> {
    span.map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
}

#[derive(Default)]
struct Cx {
    errors: Vec<String>,
    warnings: Vec<String>,
}

impl Cx {
    fn err(&mut self, field: String, why: String, line: Option<usize>) {
        let at = match (field.is_empty(), line) {
            (true, Some(l)) => format!("line {l}: "),
            (true, None) => String::new(),
            (false, Some(l)) => format!("line {l}: {field}: "),
            (false, None) => format!("{field}: "),
        };
        self.errors.push(format!("{at}{why}"));
    }
    fn e(&mut self, field: &str, why: impl Into<String>) {
        self.err(field.to_string(), why.into(), None);
    }
    fn w(&mut self, field: &str, why: impl Into<String>) {
        self.warnings.push(format!("{field}: {}", why.into()));
    }

    /// A required number (TOML float or integer) that must be finite.
    fn num(&mut self, t: &Table, section: &str, key: &str) -> Option<f64> {
        let field = field_name(section, key);
        match t.get(key) {
            None => {
                self.e(&field, "missing");
                None
            }
            Some(v) => self.as_num(v, &field),
        }
    }

    fn opt_num(&mut self, t: &Table, section: &str, key: &str) -> Option<f64> {
        t.get(key)
            .and_then(|v| self.as_num(v, &field_name(section, key)))
    }

    fn as_num(&mut self, v: &Value, field: &str) -> Option<f64> {
        let x = match v {
            Value::Float(x) => *x,
            Value::Integer(i) => *i as f64,
            other => {
                self.e(field, format!("must be a number, got {}", other.type_str()));
                return None;
            }
        };
        if !x.is_finite() {
            self.e(field, format!("must be finite, got {x}"));
            return None;
        }
        Some(x)
    }

    fn positive(&mut self, t: &Table, section: &str, key: &str) -> Option<f64> {
        let x = self.num(t, section, key)?;
        if x <= 0.0 {
            self.e(
                &field_name(section, key),
                format!("must be positive, got {x}"),
            );
            return None;
        }
        Some(x)
    }

    fn string(&mut self, t: &Table, section: &str, key: &str, required: bool) -> Option<String> {
        match t.get(key) {
            Some(Value::String(s)) => Some(s.clone()),
            Some(other) => {
                self.e(
                    &field_name(section, key),
                    format!("must be a string, got {}", other.type_str()),
                );
                None
            }
            None => {
                if required {
                    self.e(&field_name(section, key), "missing");
                }
                None
            }
        }
    }

    fn unknown_keys(&mut self, t: &Table, section: &str, known: &[&str]) {
        for k in t.keys() {
            if !known.contains(&k.as_str()) {
                self.w(
                    &field_name(section, k),
                    format!("unknown key, ignored (known: {})", known.join(", ")),
                );
            }
        }
    }
}

fn field_name(section: &str, key: &str) -> String {
    if section.is_empty() {
        key.to_string()
    } else {
        format!("{section}.{key}")
    }
}

fn section<'a>(cx: &mut Cx, root: &'a Table, name: &str, required: bool) -> Option<&'a Table> {
    match root.get(name) {
        Some(Value::Table(t)) => Some(t),
        Some(other) => {
            cx.e(
                &format!("[{name}]"),
                format!("must be a table, got {}", other.type_str()),
            );
            None
        }
        None => {
            if required {
                cx.e(&format!("[{name}]"), "missing section");
            }
            None
        }
    }
}

fn read(root: &Table, cx: &mut Cx) -> Option<Aircraft> {
    match cx.string(root, "", "format", true).as_deref() {
        Some(FORMAT) | None => {}
        Some(other) => cx.e("format", format!("must be \"{FORMAT}\", got \"{other}\"")),
    }
    match root.get("version") {
        Some(Value::Integer(VERSION)) => {}
        Some(other) => cx.e("version", format!("must be {VERSION}, got {other}")),
        None => cx.e("version", "missing"),
    }
    let name = cx.string(root, "", "name", true).unwrap_or_default();
    let revision = match root.get("revision") {
        Some(Value::Integer(r)) if *r >= 1 => *r,
        Some(other) => {
            cx.e("revision", format!("must be an integer >= 1, got {other}"));
            1
        }
        None => {
            cx.e("revision", "missing");
            1
        }
    };
    let parent = cx.string(root, "", "parent", true).unwrap_or_default();
    let is_hash = parent.len() == 64 && parent.bytes().all(|b| b.is_ascii_hexdigit());
    if !parent.is_empty() && !is_hash {
        cx.e(
            "parent",
            format!("must be \"\" or a sha256 in hex (64 digits), got \"{parent}\""),
        );
    }
    cx.unknown_keys(
        root,
        "",
        &[
            "format",
            "version",
            "name",
            "revision",
            "parent",
            "description",
            "geometry",
            "mass",
            "propulsion",
            "actuators",
            "aero",
            "history",
        ],
    );

    let geometry = section(cx, root, "geometry", true).and_then(|g| {
        cx.unknown_keys(g, "[geometry]", &["S", "b", "c"]);
        let s = cx.positive(g, "[geometry]", "S");
        let b = cx.positive(g, "[geometry]", "b");
        let c = cx.positive(g, "[geometry]", "c");
        Some(Geometry {
            s: s?,
            b: b?,
            c: c?,
        })
    });
    let mass = section(cx, root, "mass", true).and_then(|t| read_mass(t, cx));
    let propulsion = section(cx, root, "propulsion", true).and_then(|t| read_propulsion(t, cx));
    let actuators = section(cx, root, "actuators", false)
        .map(|t| read_actuators(t, cx))
        .unwrap_or_default();
    let aero = read_aero(root, cx);
    let history = read_history(root, cx);
    let mut a = Aircraft {
        name,
        revision,
        parent,
        geometry: geometry?,
        mass: mass?,
        propulsion: propulsion?,
        actuators,
        aero,
        history,
    };
    a.canonicalize();
    Some(a)
}

fn read_mass(t: &Table, cx: &mut Cx) -> Option<MassProps> {
    const S: &str = "[mass]";
    cx.unknown_keys(t, S, &["m", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"]);
    let m = cx.positive(t, S, "m");
    let ixx = cx.positive(t, S, "Ixx");
    let iyy = cx.positive(t, S, "Iyy");
    let izz = cx.positive(t, S, "Izz");
    let ixy = cx.num(t, S, "Ixy");
    let ixz = cx.num(t, S, "Ixz");
    let iyz = cx.num(t, S, "Iyz");
    let mp = MassProps {
        m: m?,
        ixx: ixx?,
        iyy: iyy?,
        izz: izz?,
        ixy: ixy?,
        ixz: ixz?,
        iyz: iyz?,
    };
    let eig = SymmetricEigen::new(mp.tensor()).eigenvalues;
    if eig.min() <= 0.0 {
        cx.e(
            S,
            format!("inertia tensor is not positive definite (principal moments {:.4e}, {:.4e}, {:.4e}); check the products of inertia and their sign", eig[0], eig[1], eig[2]),
        );
        return None;
    }
    let mut p: Vec<f64> = eig.iter().copied().collect();
    p.sort_by(f64::total_cmp);
    let mut ok = true;
    for (a, b, c, what) in [
        (mp.ixx, mp.iyy, mp.izz, "Ixx + Iyy < Izz"),
        (mp.iyy, mp.izz, mp.ixx, "Iyy + Izz < Ixx"),
        (mp.izz, mp.ixx, mp.iyy, "Izz + Ixx < Iyy"),
        (
            p[0],
            p[1],
            p[2],
            "the two smaller principal moments < the largest",
        ),
    ] {
        ok &= triangle(cx, (a, b, c), what, p[2]);
    }
    ok.then_some(mp)
}

/// How far a measured inertia may break the triangle inequality (a + b >= c, which every real
/// body's moments obey) and still load, as a fraction of the largest principal moment:
/// published measurements (the UltraStick 25e's, the Skywalker X8's) miss it by a fraction of
/// a percent.
pub const TRIANGLE_TOLERANCE: f64 = 0.02;

/// Checks a + b >= c for one set of moments (kg m^2): a shortfall within
/// [`TRIANGLE_TOLERANCE`] of `largest` is a warning (measurement error), beyond it an error.
/// Returns false on the error.
fn triangle(cx: &mut Cx, (a, b, c): (f64, f64, f64), what: &str, largest: f64) -> bool {
    const S: &str = "[mass]";
    let short = c - (a + b);
    if short <= 1e-12 * c {
        return true;
    }
    let share = short / largest;
    let text = format!(
        "inertia breaks the triangle inequality: {what} by {short:.4e} kg m^2 ({:.2}% of the largest principal moment {largest:.4e})",
        100.0 * share
    );
    if share <= TRIANGLE_TOLERANCE {
        cx.w(S, format!("{text}: within the {:.0}% a measured inertia may miss by, loaded (the equations of motion need only a positive-definite tensor)", 100.0 * TRIANGLE_TOLERANCE));
        true
    } else {
        cx.e(
            S,
            format!(
                "{text}: more than the {:.0}% a measurement can miss by; no real body has this",
                100.0 * TRIANGLE_TOLERANCE
            ),
        );
        false
    }
}

/// `[propulsion]`: T0, T1, T2 required, the optional keys of [`PROPULSION_OPTIONAL`] finite
/// where given (absent: 0); the rotor's inertia and speed only together.
fn read_propulsion(t: &Table, cx: &mut Cx) -> Option<Propulsion> {
    const S: &str = "[propulsion]";
    let known: Vec<&str> = ["T0", "T1", "T2"]
        .into_iter()
        .chain(PROPULSION_OPTIONAL)
        .collect();
    cx.unknown_keys(t, S, &known);
    let t0 = cx.num(t, S, "T0");
    let t1 = cx.num(t, S, "T1");
    let t2 = cx.num(t, S, "T2");
    let mut p = Propulsion::polynomial(t0?, t1?, t2?);
    for (k, key) in PROPULSION_OPTIONAL.iter().enumerate() {
        if let Some(v) = cx.opt_num(t, S, key) {
            p.set_optional(k, v);
        }
    }
    let problems = p.problems();
    for (key, why) in &problems {
        cx.e(&field_name(S, key), why.clone());
    }
    problems.is_empty().then_some(p)
}

fn read_actuators(t: &Table, cx: &mut Cx) -> Actuators {
    const S: &str = "[actuators]";
    cx.unknown_keys(
        t,
        S,
        &["de_limit", "dr_limit", "rate_limit", "delay", "lag"],
    );
    let mut get = |k: &str, allow_zero: bool| {
        let v = cx.opt_num(t, S, k)?;
        if v < 0.0 || (!allow_zero && v == 0.0) {
            cx.e(
                &field_name(S, k),
                format!(
                    "must be {}, got {v}",
                    if allow_zero {
                        "zero or positive"
                    } else {
                        "positive"
                    }
                ),
            );
            return None;
        }
        Some(v)
    };
    Actuators {
        de_limit: get("de_limit", false),
        dr_limit: get("dr_limit", false),
        rate_limit: get("rate_limit", false),
        delay: get("delay", true),
        lag: get("lag", true),
    }
}

fn read_aero(root: &Table, cx: &mut Cx) -> Vec<AeroTerm> {
    let mut out = Vec::new();
    let arr = match root.get("aero") {
        None => {
            cx.w(
                "[[aero]]",
                "no aerodynamic terms: the model has no aerodynamic forces",
            );
            return out;
        }
        Some(Value::Array(a)) => a,
        Some(other) => {
            cx.e(
                "[[aero]]",
                format!("must be an array of tables, got {}", other.type_str()),
            );
            return out;
        }
    };
    let mut seen: HashMap<(Coef, Monomial), usize> = HashMap::new();
    for (i, v) in arr.iter().enumerate() {
        let n = i + 1;
        let Value::Table(t) = v else {
            cx.e(&format!("[[aero]] #{n}"), "must be a table");
            continue;
        };
        let sec = format!("[[aero]] #{n}");
        cx.unknown_keys(t, &sec, &["coef", "term", "value", "sigma", "source"]);
        let coef_s = cx.string(t, &sec, "coef", true);
        let term_s = cx.string(t, &sec, "term", true);
        let label = format!(
            "[[aero]] #{n} ({} {})",
            coef_s.as_deref().unwrap_or("?"),
            term_s.as_deref().unwrap_or("?")
        );
        let coef = coef_s.as_deref().and_then(|s| {
            let c = Coef::parse(s);
            if c.is_none() {
                cx.e(
                    &format!("{label}.coef"),
                    format!("unknown coefficient \"{s}\" (known: CL, CD, CY, Cl, Cm, Cn)"),
                );
            }
            c
        });
        let term = term_s.as_deref().and_then(|s| match Monomial::parse(s) {
            Ok(m) => Some(m),
            Err(e) => {
                cx.e(
                    &format!("{label}.term"),
                    format!("malformed term \"{s}\": {e}"),
                );
                None
            }
        });
        let value = cx.num(t, &label, "value");
        let sigma = cx.opt_num(t, &label, "sigma");
        if let Some(s) = sigma {
            if s < 0.0 {
                cx.e(
                    &format!("{label}.sigma"),
                    format!("must be zero or positive, got {s}"),
                );
            }
        }
        let source = cx.string(t, &label, "source", false);
        if let (Some(coef), Some(term), Some(value)) = (coef, term, value) {
            if let Some(prev) = seen.insert((coef, term.clone()), n) {
                cx.e(
                    &label,
                    format!("duplicate term: {coef} {term} is already [[aero]] #{prev}"),
                );
                continue;
            }
            out.push(AeroTerm {
                coef,
                term,
                value,
                sigma,
                source,
            });
        }
    }
    out
}

fn read_history(root: &Table, cx: &mut Cx) -> Vec<HistoryEntry> {
    let Some(Value::Array(arr)) = root.get("history") else {
        if root.contains_key("history") {
            cx.e("[[history]]", "must be an array of tables");
        }
        return Vec::new();
    };
    let strs = |v: Option<&Value>| -> Vec<String> {
        match v {
            Some(Value::Array(a)) => a
                .iter()
                .filter_map(|x| x.as_str().map(str::to_string))
                .collect(),
            Some(Value::String(s)) => vec![s.clone()],
            _ => Vec::new(),
        }
    };
    arr.iter()
        .filter_map(|v| v.as_table())
        .map(|t| HistoryEntry {
            revision: t.get("revision").and_then(Value::as_integer).unwrap_or(0),
            time: t
                .get("time")
                .and_then(Value::as_str)
                .unwrap_or("")
                .to_string(),
            command: t
                .get("command")
                .and_then(Value::as_str)
                .unwrap_or("")
                .to_string(),
            inputs: strs(t.get("inputs")),
            changes: strs(t.get("changes")),
        })
        .collect()
}

/// Order-of-magnitude checks for a fixed-wing MAV (15-60 cm, grams to a few kg). Each catches
/// a known kind of slip: cm^2 for m^2 (thesis Table 1-1's 5.67 cm^2 wing area for a 61 cm x
/// 9.3 cm wing), per-degree for per-radian, grams for kilograms.
fn plausibility(a: &Aircraft, cx: &mut Cx) {
    plausible_geometry(a, cx);
    plausible_mass(a, cx);
    plausible_propulsion_and_actuators(a, cx);
    plausible_aero(a, cx);
}

/// Wing area against span times chord, aspect ratio, chord against span, span.
fn plausible_geometry(a: &Aircraft, cx: &mut Cx) {
    let g = a.geometry;
    let bc = g.b * g.c;
    let ratio = g.s / bc;
    if !(0.3..=3.0).contains(&ratio) {
        cx.w(
            "[geometry].S",
            format!(
                "S = {} m^2 but b*c = {:.4} m^2 ({} x {}): S/(b c) = {:.4}, expected about 0.5 to 1.5; a unit slip (cm^2 vs m^2 is a factor of 1e4, a misplaced decimal 10 or 100)?",
                g.s, bc, g.b, g.c, ratio
            ),
        );
    }
    let ar = g.b * g.b / g.s;
    if ratio.is_finite() && (0.3..=3.0).contains(&ratio) && !(1.0..=30.0).contains(&ar) {
        cx.w(
            "[geometry]",
            format!("aspect ratio b^2/S = {ar:.2} is outside 1..30"),
        );
    }
    if g.c > g.b {
        cx.w(
            "[geometry].c",
            format!("chord {} m is longer than the span {} m", g.c, g.b),
        );
    }
    if !(0.02..=10.0).contains(&g.b) {
        cx.w(
            "[geometry].b",
            format!(
                "span {} m is far outside the MAV/small-UAV range (0.02..10 m): mm or cm for m?",
                g.b
            ),
        );
    }
}

/// Mass, radii of gyration against the span, products of inertia.
fn plausible_mass(a: &Aircraft, cx: &mut Cx) {
    let g = a.geometry;
    let m = a.mass;
    if !(0.002..=50.0).contains(&m.m) {
        cx.w("[mass].m", format!("mass {} kg is far outside the MAV/small-UAV range (0.002..50 kg): grams for kilograms?", m.m));
    }
    // Radius of gyration against the span: a body's k is a fraction of its size.
    for (k, v) in [("Ixx", m.ixx), ("Iyy", m.iyy), ("Izz", m.izz)] {
        let kr = (v / m.m).sqrt();
        if kr > g.b || kr < g.b / 200.0 {
            cx.w(
                &format!("[mass].{k}"),
                format!("radius of gyration sqrt({k}/m) = {kr:.4} m against a span of {} m: expected 0.5% to 100% of the span (g cm^2 or kg mm^2 for kg m^2?)", g.b),
            );
        }
    }
    for (k, v) in [("Ixy", m.ixy), ("Ixz", m.ixz), ("Iyz", m.iyz)] {
        if v.abs() > m.ixx.max(m.iyy).max(m.izz) {
            cx.w(
                &format!("[mass].{k}"),
                format!("product of inertia {v} is larger than every moment of inertia"),
            );
        }
    }
}

/// Static thrust against the weight, the thrust line's offset, surface limits, servo delay
/// and lag.
fn plausible_propulsion_and_actuators(a: &Aircraft, cx: &mut Cx) {
    let weight = a.mass.m * crate::G0;
    let p = a.propulsion;
    if p.t0 > 20.0 * weight {
        cx.w(
            "[propulsion].T0",
            format!(
                "static thrust {} N is more than 20 times the weight ({weight:.3} N)",
                p.t0
            ),
        );
    }
    let span = a.geometry.b.max(a.geometry.c);
    if p.offset.iter().map(|x| x * x).sum::<f64>().sqrt() > span {
        cx.w(
            "[propulsion].thrust_x",
            format!(
                "thrust line {:?} m from the CG, farther than the span: millimetres given where metres are expected?",
                p.offset
            ),
        );
    }
    if p.t0 < 0.0 {
        cx.w(
            "[propulsion].T0",
            format!("static thrust {} N is negative", p.t0),
        );
    }
    let act = a.actuators;
    for (k, v) in [("de_limit", act.de_limit), ("dr_limit", act.dr_limit)] {
        if let Some(v) = v {
            if v > std::f64::consts::FRAC_PI_2 {
                cx.w(
                    &format!("[actuators].{k}"),
                    format!(
                        "{v} rad is more than 90 deg: degrees given where radians are expected?"
                    ),
                );
            }
        }
    }
    if let Some(d) = act.delay {
        if d > 1.0 {
            cx.w(
                "[actuators].delay",
                format!("{d} s is a long delay: milliseconds given where seconds are expected?"),
            );
        }
    }
    if let Some(l) = act.lag {
        if l > 1.0 {
            cx.w(
                "[actuators].lag",
                format!("{l} s is a slow servo: milliseconds given where seconds are expected?"),
            );
        }
    }
}

/// Lift-curve slope, the sign of Cm alpha, the size of first-order derivatives.
fn plausible_aero(a: &Aircraft, cx: &mut Cx) {
    let slope = |coef: Coef| {
        a.term(coef, &Monomial::of(&[(super::term::Regressor::Alpha, 1)]))
            .map(|t| t.value)
    };
    if let Some(cla) = slope(Coef::CL) {
        if !(0.5..=15.0).contains(&cla) {
            cx.w(
                "[[aero]] CL alpha",
                format!("lift-curve slope {cla} per rad is outside 0.5..15 (2 pi for a thin airfoil; about 0.08 would be per degree)"),
            );
        }
    }
    if let Some(cma) = slope(Coef::Cm) {
        if cma > 0.0 {
            cx.w(
                "[[aero]] Cm alpha",
                format!("Cm alpha = {cma} > 0: statically unstable in pitch (sign or CG?)"),
            );
        }
    }
    for t in &a.aero {
        if t.term.is_constant() || t.term.degree() > 1 {
            continue;
        }
        if t.value.abs() > 100.0 {
            cx.w(
                &format!("[[aero]] {} {}", t.coef, t.term),
                format!(
                    "{} is implausibly large for a first-order derivative (per rad)",
                    t.value
                ),
            );
        }
    }
}
