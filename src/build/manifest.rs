//! The manifest as typed values: [`Manifest::load`] reads the file once, deserializes it
//! (serde, unknown keys refused everywhere) and checks it (source names unique, each source's
//! keys the ones its kind takes, every name `[mass]` and `[choose]` use defined). Nothing is
//! fitted or imported here: that is [`super::Characterization::gather`].

use super::de::{ControlInput, FromText, MassValue, Parsed, Quantity, TermKey, ToolKey};
use crate::fit::{Constraint, FitOptions};
use crate::ingest::derivs::{AngleUnit, ControlMap};
use crate::ingest::mass::{Frame, Products};
use crate::model::{Actuators, Coef, Geometry, Monomial, Propulsion};
use crate::toml_file::Doc;
use serde::de::{Deserializer, MapAccess, Visitor};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// The `format` key every manifest must carry.
pub const FORMAT: &str = "mavid-manifest";

/// Highest alpha order a sweeps source's `max_order` may ask for.
pub const MAX_FIT_ORDER: i64 = 4;

/// Disagreement scale of a value without sigma, as a fraction of |value|, without
/// `[choose].relative_uncertainty`.
pub const DEFAULT_RELATIVE_UNCERTAINTY: f64 = 0.1;

// ------------------------------------------------------------------ the file as written

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawManifest {
    format: Option<Spanned<String>>,
    version: Option<i64>,
    name: Option<String>,
    description: Option<String>,
    geometry: Option<RawGeometry>,
    mass: Option<RawMass>,
    propulsion: Option<RawPropulsion>,
    actuators: Option<RawActuators>,
    #[serde(default)]
    source: Vec<RawSource>,
    model: Option<BTreeMap<Parsed<Coef>, Vec<Parsed<Monomial>>>>,
    choose: Option<RawChoose>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGeometry {
    #[serde(rename = "S")]
    s: Spanned<Quantity>,
    b: Spanned<Quantity>,
    c: Spanned<Quantity>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMass {
    m: Spanned<MassValue>,
    inertia: Option<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPropulsion {
    #[serde(rename = "T0")]
    t0: Quantity,
    #[serde(rename = "T1")]
    t1: Quantity,
    #[serde(rename = "T2")]
    t2: Quantity,
    thrust_x: Option<Quantity>,
    thrust_y: Option<Quantity>,
    thrust_z: Option<Quantity>,
    thrust_angle: Option<Quantity>,
    thrust_yaw: Option<Quantity>,
    torque_per_thrust: Option<Quantity>,
    #[serde(rename = "Q0")]
    q0: Option<Quantity>,
    #[serde(rename = "Q1")]
    q1: Option<Quantity>,
    #[serde(rename = "Q2")]
    q2: Option<Quantity>,
    rotor_inertia: Option<Quantity>,
    rotor_speed: Option<Quantity>,
}

impl RawPropulsion {
    /// The propulsion: T0, T1, T2 and the optional keys (absent: 0), checked as the aircraft
    /// file's loader checks them, with "KEY: text" for each value that says its source.
    fn propulsion(self, d: &Doc) -> Result<(Propulsion, Vec<String>), String> {
        let mut p = Propulsion::polynomial(self.t0.value, self.t1.value, self.t2.value);
        let mut sources = Vec::new();
        let mut note = |key: &str, q: &Quantity| {
            if let Some(s) = &q.source {
                sources.push(format!("{key}: {s}"));
            }
        };
        for (key, q) in [("T0", &self.t0), ("T1", &self.t1), ("T2", &self.t2)] {
            note(key, q);
        }
        let optional = [
            ("thrust_x", self.thrust_x),
            ("thrust_y", self.thrust_y),
            ("thrust_z", self.thrust_z),
            ("thrust_angle", self.thrust_angle),
            ("thrust_yaw", self.thrust_yaw),
            ("torque_per_thrust", self.torque_per_thrust),
            ("Q0", self.q0),
            ("Q1", self.q1),
            ("Q2", self.q2),
            ("rotor_inertia", self.rotor_inertia),
            ("rotor_speed", self.rotor_speed),
        ];
        for (k, (key, q)) in optional.into_iter().enumerate() {
            if let Some(q) = q {
                note(key, &q);
                p.set_optional(k, q.value);
            }
        }
        match p.problems().into_iter().next() {
            Some((key, why)) => Err(d.err(&format!("[propulsion].{key}"), why)),
            None => Ok((p, sources)),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawActuators {
    de_limit: Option<f64>,
    dr_limit: Option<f64>,
    rate_limit: Option<f64>,
    delay: Option<f64>,
    lag: Option<f64>,
}

/// What a source is, `kind = ".."`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// Wind-tunnel sweep CSVs, fitted at build time (`files`, fit options).
    Sweeps,
    /// A `mavid fit --out` results file (`file`).
    Fits,
    /// A Tornado texport file (`file`, `control_units`, `controls`, moment reference).
    Tornado,
    /// An AVL stability (`.st`) file (as tornado).
    Avl,
    /// A CAD component mass table (`file`, `frame`, `products`).
    Components,
    /// A Creo / Pro/ENGINEER mass-properties report (as components).
    MassReport,
    /// An AVL mass file (`file`, `products`; AVL's axes x aft, y right, z up).
    AvlMass,
    /// Fixed term values written in the manifest (`[[source.term]]`).
    Values,
    /// A MAT parameter set read through a parameter map (`file`, `map`); gives terms and,
    /// when the map names them, mass and inertia.
    Parameters,
}

impl Kind {
    /// The kind as the manifest writes it (`"sweeps"`, `"mass_report"`).
    pub fn name(self) -> &'static str {
        match self {
            Kind::Sweeps => "sweeps",
            Kind::Fits => "fits",
            Kind::Tornado => "tornado",
            Kind::Avl => "avl",
            Kind::Components => "components",
            Kind::MassReport => "mass_report",
            Kind::AvlMass => "avl_mass",
            Kind::Values => "values",
            Kind::Parameters => "parameters",
        }
    }

    /// Gives aerodynamic terms (components and mass reports give mass data only).
    pub fn is_aero(self) -> bool {
        !matches!(self, Kind::Components | Kind::MassReport | Kind::AvlMass)
    }

    /// May give mass data (`[mass].m` and `[mass].inertia` may name it).
    pub fn gives_mass(self) -> bool {
        matches!(
            self,
            Kind::Components | Kind::MassReport | Kind::AvlMass | Kind::Parameters
        )
    }

    /// The keys a source of this kind takes besides `name` and `kind`.
    fn keys(self) -> &'static [&'static str] {
        match self {
            Kind::Sweeps => &["files", "robust", "max_order", "level", "constrain"],
            Kind::Fits => &["file"],
            Kind::Tornado => &[
                "file",
                "control_units",
                "controls",
                "reference_point",
                "cg",
                "length_scale",
            ],
            Kind::Avl => &[
                "file",
                "control_units",
                "controls",
                "reference_point",
                "cg",
                "length_scale",
                "geometry",
                "body_axes",
            ],
            Kind::Components | Kind::MassReport => &["file", "frame", "products"],
            Kind::AvlMass => &["file", "products"],
            Kind::Values => &["term"],
            Kind::Parameters => &["file", "map"],
        }
    }
}

/// One `[[source]]` as written: every key any kind takes (checked against the kind after).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSource {
    name: Spanned<String>,
    kind: Option<Kind>,
    file: Option<String>,
    map: Option<String>,
    files: Option<Vec<String>>,
    robust: Option<bool>,
    max_order: Option<i64>,
    level: Option<f64>,
    constrain: Option<Vec<Parsed<Constraint>>>,
    control_units: Option<Spanned<String>>,
    controls: Option<Vec<Spanned<RawControl>>>,
    reference_point: Option<[f64; 3]>,
    cg: Option<[f64; 3]>,
    length_scale: Option<f64>,
    geometry: Option<String>,
    body_axes: Option<String>,
    frame: Option<Parsed<Frame>>,
    products: Option<Parsed<Products>>,
    term: Option<Vec<RawValueTerm>>,
}

impl RawSource {
    /// The keys given, by name, for the check against the kind.
    fn given(&self) -> Vec<&'static str> {
        let present = [
            ("file", self.file.is_some()),
            ("map", self.map.is_some()),
            ("files", self.files.is_some()),
            ("robust", self.robust.is_some()),
            ("max_order", self.max_order.is_some()),
            ("level", self.level.is_some()),
            ("constrain", self.constrain.is_some()),
            ("control_units", self.control_units.is_some()),
            ("controls", self.controls.is_some()),
            ("reference_point", self.reference_point.is_some()),
            ("cg", self.cg.is_some()),
            ("length_scale", self.length_scale.is_some()),
            ("geometry", self.geometry.is_some()),
            ("body_axes", self.body_axes.is_some()),
            ("frame", self.frame.is_some()),
            ("products", self.products.is_some()),
            ("term", self.term.is_some()),
        ];
        present.iter().filter(|p| p.1).map(|p| p.0).collect()
    }
}

/// `controls = [{ column = "1", to = "de_sym", sign = 1 }]` (Tornado) or `{ control = .. }`
/// (AVL).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawControl {
    column: Option<ToolKey>,
    control: Option<ToolKey>,
    to: Parsed<ControlInput>,
    sign: Option<f64>,
}

/// `[[source.term]]` of a values source.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawValueTerm {
    coef: Parsed<Coef>,
    term: Parsed<Monomial>,
    value: f64,
    sigma: Option<f64>,
    note: Option<String>,
}

/// `[choose]`: `default`, `relative_uncertainty`, and `"COEF TERM" = "source"` entries.
#[derive(Debug, Default)]
struct RawChoose {
    default: Option<Vec<Spanned<String>>>,
    relative_uncertainty: Option<f64>,
    picks: Vec<(TermKey, Spanned<String>)>,
}

/// A `[choose]` key.
enum ChooseKey {
    Default,
    RelativeUncertainty,
    Term(TermKey),
}

impl FromText for ChooseKey {
    fn from_text(s: &str) -> Result<Self, String> {
        match s {
            "default" => Ok(ChooseKey::Default),
            "relative_uncertainty" => Ok(ChooseKey::RelativeUncertainty),
            term => TermKey::from_text(term).map(ChooseKey::Term),
        }
    }
}

struct ChooseVisitor;

impl<'de> Visitor<'de> for ChooseVisitor {
    type Value = RawChoose;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a table of default, relative_uncertainty and \"COEF TERM\" = \"source\"")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<RawChoose, A::Error> {
        let mut out = RawChoose::default();
        while let Some(Parsed(k)) = map.next_key::<Parsed<ChooseKey>>()? {
            match k {
                ChooseKey::Default => out.default = Some(map.next_value()?),
                ChooseKey::RelativeUncertainty => {
                    out.relative_uncertainty = Some(map.next_value()?)
                }
                ChooseKey::Term(t) => out.picks.push((t, map.next_value()?)),
            }
        }
        Ok(out)
    }
}

impl<'de> Deserialize<'de> for RawChoose {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_map(ChooseVisitor)
    }
}

// ------------------------------------------------------------------ the typed manifest

/// What a `[choose]` entry picks for one term.
#[derive(Debug, Clone, PartialEq)]
pub enum Pick {
    /// The named aerodynamic source.
    Source(String),
    /// `"none"`: the term is left out.
    LeftOut,
}

/// The aircraft's mass `m` (kg): given in the manifest, or a mass source's total.
#[derive(Debug, Clone, PartialEq)]
pub enum MassSpec {
    /// The value (kg) and its provenance text ("manifest" when none is given).
    Given(f64, String),
    /// The name of a mass source.
    Source(String),
}

/// A Tornado or AVL source: derivative file, declared control units, control mapping and the
/// moment reference.
#[derive(Debug, Clone)]
pub struct ToolSource {
    /// As written in the manifest (relative to its folder).
    pub file: String,
    /// Declared unit of the control derivatives (`control_units`, required).
    pub control_units: AngleUnit,
    /// The unit as written, for the provenance text.
    pub control_units_text: String,
    /// How the tool's control columns (Tornado) or controls (AVL) map onto de_sym, de_asy,
    /// dr, with a sign.
    pub controls: Vec<ControlMap>,
    /// Moment reference point in the tool's geometry frame (x aft, y right, z up), if declared.
    pub reference_point: Option<[f64; 3]>,
    /// The CG in the same frame.
    pub cg: Option<[f64; 3]>,
    /// Metres per length unit of the tool's file (1 when it is in metres): multiplies
    /// reference_point - cg, and the file's reference span and chord (its area by the square)
    /// before they are compared with `[geometry]`.
    pub length_scale: f64,
    /// AVL: the run's geometry file (`.avl`), whose reference quantities are checked against
    /// the stability file's, as written in the manifest.
    pub geometry: Option<String>,
    /// AVL: the same run's body-axis derivatives (`.sb`), checked against the stability file's
    /// rotated to body axes, as written in the manifest.
    pub body_axes: Option<String>,
}

/// A CAD mass source (components table or mass report): file, frame, product convention.
#[derive(Debug, Clone)]
pub struct MassFile {
    /// As written in the manifest (relative to its folder).
    pub file: String,
    /// The frame the file's numbers are in (`frame = "x=fwd y=left z=up"`, required).
    pub frame: Frame,
    /// What its off-diagonal inertia numbers mean (`products`, required).
    pub products: Products,
}

/// One fixed term of a values source.
#[derive(Debug, Clone, PartialEq)]
pub struct ValueTerm {
    /// The coefficient.
    pub coef: Coef,
    /// The term.
    pub term: Monomial,
    /// Its value, in mavid's units (per radian, per non-dimensional rate).
    pub value: f64,
    /// Its 1-sigma uncertainty, if given.
    pub sigma: Option<f64>,
    /// Provenance text (empty when not given); the term's source reads "NAME: note".
    pub note: String,
}

/// What a source reads, per kind.
#[derive(Debug, Clone)]
pub enum SourceSpec {
    /// Wind-tunnel sweep files, fitted with these options.
    Sweeps {
        /// The sweep CSVs as written (relative to the manifest's folder).
        files: Vec<String>,
        /// `robust`, `max_order` (clamped to 0..=4), `level`, `constrain`; defaults otherwise.
        options: FitOptions,
    },
    /// A `mavid fit` results file.
    Fits {
        /// As written (relative to the manifest's folder).
        file: String,
    },
    /// A Tornado texport file.
    Tornado(ToolSource),
    /// An AVL stability file.
    Avl(ToolSource),
    /// A CAD component mass table.
    Components(MassFile),
    /// A CAD mass-properties report.
    MassReport(MassFile),
    /// An AVL mass file (its frame is AVL's geometry axes).
    AvlMass(MassFile),
    /// Fixed term values.
    Values(Vec<ValueTerm>),
    /// A MAT parameter set and its parameter map.
    Parameters {
        /// The MAT file as written (relative to the manifest's folder).
        file: String,
        /// The parameter map as written (relative to the manifest's folder).
        map: String,
    },
}

/// A `[[source]]`, checked.
#[derive(Debug, Clone)]
pub struct Source {
    /// Its `name`, unique in the manifest and never `"none"`.
    pub name: String,
    /// Line of its `name` in the manifest (for messages about it).
    pub line: usize,
    /// Its `kind`.
    pub kind: Kind,
    /// What it reads, with the keys its kind takes.
    pub spec: SourceSpec,
}

/// A manifest, read and checked: every value typed, every name it uses defined.
#[derive(Debug, Clone)]
pub struct Manifest {
    /// The file read.
    pub path: PathBuf,
    /// The format version the file declares (1), if it does.
    pub version: Option<i64>,
    /// The aircraft's name, written into the aircraft file.
    pub name: String,
    /// Free text about the manifest, if given.
    pub description: Option<String>,
    /// Reference area S (m^2), span b and chord c (m).
    pub geometry: Geometry,
    /// "S: text" for each geometry value that says its source.
    pub geometry_sources: Vec<String>,
    /// Where the mass `m` comes from (`[mass].m`).
    pub mass: MassSpec,
    /// The mass source the inertia comes from.
    pub inertia: String,
    /// Line of `[mass].inertia` (for messages about it).
    pub inertia_line: usize,
    /// Thrust polynomial T0 (N), T1 (N s/m), T2 (N s^2/m^2).
    pub propulsion: Propulsion,
    /// "T0: text" for each `[propulsion]` value that says its source.
    pub propulsion_sources: Vec<String>,
    /// `[actuators]` as in the aircraft file (limits rad, rate limit rad/s, delay and lag s);
    /// every value absent without the section.
    pub actuators: Actuators,
    /// The `[[source]]` entries in manifest order.
    pub sources: Vec<Source>,
    /// `[model]`: the terms per coefficient; None: every term any source gives.
    pub model: Option<BTreeMap<Coef, Vec<Monomial>>>,
    /// Aerodynamic source names in priority order (`[choose].default`, else manifest order).
    pub priority: Vec<String>,
    /// `[choose]` `"COEF TERM" = "source"` (or `"none"`) entries, which beat the priority.
    pub overrides: BTreeMap<(Coef, Monomial), Pick>,
    /// Uncertainty of a value without sigma, as a fraction of |value|, when `mavid sources`
    /// compares sources (`[choose].relative_uncertainty`, default
    /// `DEFAULT_RELATIVE_UNCERTAINTY`).
    pub relative_uncertainty: f64,
}

impl Manifest {
    /// Reads and checks a manifest. Errors say `FILE: line N: FIELD: why`.
    pub fn load(path: &Path) -> Result<Manifest, String> {
        let doc = Doc::read(path)?;
        let raw: RawManifest = doc.parse()?;
        Checker { doc: &doc }.manifest(path, raw)
    }

    /// The folder relative paths are taken from.
    pub fn dir(&self) -> PathBuf {
        self.path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default()
    }

    /// A path the manifest gives, resolved against its folder.
    pub fn resolve(&self, file: &str) -> PathBuf {
        self.dir().join(file)
    }

    /// The file as shown in messages.
    pub fn file(&self) -> String {
        self.path.display().to_string()
    }

    /// The source named `name`, if there is one.
    pub fn source(&self, name: &str) -> Option<&Source> {
        self.sources.iter().find(|s| s.name == name)
    }
}

/// `[choose]`, checked against the sources.
struct Choice {
    priority: Vec<String>,
    overrides: BTreeMap<(Coef, Monomial), Pick>,
    relative_uncertainty: f64,
}

/// Turns the raw file into a [`Manifest`], each error placed by the document.
struct Checker<'a> {
    doc: &'a Doc,
}

impl Checker<'_> {
    fn manifest(&self, path: &Path, raw: RawManifest) -> Result<Manifest, String> {
        let d = self.doc;
        match &raw.format {
            Some(f) if f.get_ref() == FORMAT => {}
            Some(f) => return Err(d.at(f.span(), "format", format!("must be \"{FORMAT}\""))),
            None => return Err(d.err("format", format!("must be \"{FORMAT}\""))),
        }
        let name = raw.name.ok_or_else(|| d.err("name", "missing"))?;
        let section = |k: &str| d.err(&format!("[{k}]"), "missing section");
        let (geometry, geometry_sources) =
            self.geometry(raw.geometry.ok_or_else(|| section("geometry"))?)?;
        let (propulsion, propulsion_sources) = raw
            .propulsion
            .ok_or_else(|| section("propulsion"))?
            .propulsion(d)?;
        let mass = raw.mass.ok_or_else(|| section("mass"))?;
        if raw.source.is_empty() {
            return Err(d.err("[[source]]", "missing: a manifest names its sources"));
        }
        let sources = self.sources(raw.source)?;
        let (mass_spec, inertia, inertia_line) = self.mass(mass, &sources)?;
        let choice = self.choose(raw.choose.unwrap_or_default(), &sources)?;
        Ok(Manifest {
            path: path.to_path_buf(),
            version: raw.version,
            name,
            description: raw.description,
            geometry,
            geometry_sources,
            mass: mass_spec,
            inertia,
            inertia_line,
            propulsion,
            propulsion_sources,
            actuators: raw.actuators.map(actuators).unwrap_or_default(),
            sources,
            model: raw.model.map(|m| {
                m.into_iter()
                    .map(|(c, ts)| (c.0, ts.into_iter().map(|t| t.0).collect()))
                    .collect()
            }),
            priority: choice.priority,
            overrides: choice.overrides,
            relative_uncertainty: choice.relative_uncertainty,
        })
    }

    fn geometry(&self, g: RawGeometry) -> Result<(Geometry, Vec<String>), String> {
        let mut sources = Vec::new();
        let mut v = [0.0; 3];
        for (i, (k, q)) in [("S", g.s), ("b", g.b), ("c", g.c)].into_iter().enumerate() {
            let x = q.get_ref().value;
            if x.is_nan() || x <= 0.0 {
                let field = format!("[geometry].{k}");
                return Err(self
                    .doc
                    .at(q.span(), &field, format!("must be positive, got {x}")));
            }
            v[i] = x;
            if let Some(s) = &q.get_ref().source {
                sources.push(format!("{k}: {s}"));
            }
        }
        let geometry = Geometry {
            s: v[0],
            b: v[1],
            c: v[2],
        };
        Ok((geometry, sources))
    }

    fn mass(&self, m: RawMass, sources: &[Source]) -> Result<(MassSpec, String, usize), String> {
        let d = self.doc;
        let is_mass = |n: &str| sources.iter().any(|s| s.name == n && s.kind.gives_mass());
        let spec = match m.m.get_ref() {
            MassValue::Source(n) if !is_mass(n) => {
                let why = format!("no mass source named \"{n}\"");
                return Err(d.at(m.m.span(), "[mass].m", why));
            }
            MassValue::Source(n) => MassSpec::Source(n.clone()),
            MassValue::Given(q) => MassSpec::Given(
                q.value,
                q.source.clone().unwrap_or_else(|| "manifest".into()),
            ),
        };
        let inertia = m
            .inertia
            .ok_or_else(|| d.err("[mass].inertia", "missing: the name of a mass source"))?;
        if !is_mass(inertia.get_ref()) {
            let why = format!("no mass source named \"{}\"", inertia.get_ref());
            return Err(d.at(inertia.span(), "[mass].inertia", why));
        }
        let line = d.line(inertia.span().start);
        Ok((spec, inertia.into_inner(), line))
    }

    fn sources(&self, raw: Vec<RawSource>) -> Result<Vec<Source>, String> {
        let mut out: Vec<Source> = Vec::new();
        for s in raw {
            let name = s.name.get_ref().clone();
            let at = format!("[[source]] \"{name}\"");
            if name == "none" || out.iter().any(|o| o.name == name) {
                return Err(self
                    .doc
                    .at(s.name.span(), &at, "name is \"none\" or used twice"));
            }
            out.push(self.source(s, &at)?);
        }
        Ok(out)
    }

    fn source(&self, s: RawSource, at: &str) -> Result<Source, String> {
        let span = s.name.span();
        let name = s.name.get_ref().clone();
        let d = self.doc;
        let kind = s
            .kind
            .ok_or_else(|| d.at(span.clone(), &format!("{at}.kind"), "missing"))?;
        if let Some(k) = s.given().into_iter().find(|k| !kind.keys().contains(k)) {
            let why = format!(
                "not a key of a {} source (it takes {})",
                kind.name(),
                kind.keys().join(", ")
            );
            return Err(d.at(span, &format!("{at}.{k}"), why));
        }
        let missing = |k: &str, why: &str| d.at(span.clone(), &format!("{at}.{k}"), why);
        let file = |f: Option<String>| f.ok_or_else(|| missing("file", "missing"));
        let declared = "missing (it must be declared)";
        let spec = match kind {
            Kind::Sweeps => {
                if let Some(k) = s.max_order.filter(|k| !(0..=MAX_FIT_ORDER).contains(k)) {
                    let why = format!("{k}: the fit order is 0 ..= {MAX_FIT_ORDER}");
                    return Err(missing("max_order", &why));
                }
                if let Some(x) = s.level.filter(|x| !(*x > 0.0 && *x <= 1.0)) {
                    let why = format!("{x}: a significance level is above 0 and at most 1");
                    return Err(missing("level", &why));
                }
                SourceSpec::Sweeps {
                    files: s.files.clone().ok_or_else(|| missing("files", "missing"))?,
                    options: fit_options(&s),
                }
            }
            Kind::Fits => SourceSpec::Fits {
                file: file(s.file)?,
            },
            Kind::Tornado | Kind::Avl => {
                let t = self.tool(s, kind, at)?;
                if kind == Kind::Tornado {
                    SourceSpec::Tornado(t)
                } else {
                    SourceSpec::Avl(t)
                }
            }
            Kind::Components | Kind::MassReport => {
                let m = MassFile {
                    file: file(s.file)?,
                    frame: s.frame.ok_or_else(|| missing("frame", declared))?.0,
                    products: s.products.ok_or_else(|| missing("products", declared))?.0,
                };
                if kind == Kind::Components {
                    SourceSpec::Components(m)
                } else {
                    SourceSpec::MassReport(m)
                }
            }
            Kind::AvlMass => SourceSpec::AvlMass(MassFile {
                file: file(s.file)?,
                frame: crate::ingest::avl_input::avl_frame(),
                products: s.products.ok_or_else(|| missing("products", declared))?.0,
            }),
            Kind::Parameters => SourceSpec::Parameters {
                file: file(s.file)?,
                map: s.map.ok_or_else(|| missing("map", "missing"))?,
            },
            Kind::Values => SourceSpec::Values(
                s.term
                    .ok_or_else(|| missing("term", "missing [[source.term]]"))?
                    .into_iter()
                    .map(value_term)
                    .collect(),
            ),
        };
        Ok(Source {
            name,
            line: d.line(span.start),
            kind,
            spec,
        })
    }

    fn tool(&self, s: RawSource, kind: Kind, at: &str) -> Result<ToolSource, String> {
        let d = self.doc;
        let span = s.name.span();
        let missing = |k: &str, why: &str| d.at(span.clone(), &format!("{at}.{k}"), why);
        let file = s.file.ok_or_else(|| missing("file", "missing"))?;
        let text = s
            .control_units
            .ok_or_else(|| missing("control_units", "missing (it must be declared)"))?;
        let unit = AngleUnit::from_text(text.get_ref())
            .map_err(|e| d.at(text.span(), &format!("{at}.control_units"), e))?;
        let mut controls = Vec::new();
        for (k, c) in s.controls.unwrap_or_default().into_iter().enumerate() {
            controls.push(self.control(c, kind, &format!("{at}.controls #{}", k + 1))?);
        }
        Ok(ToolSource {
            file,
            control_units: unit,
            control_units_text: text.into_inner(),
            controls,
            reference_point: s.reference_point,
            cg: s.cg,
            length_scale: s.length_scale.unwrap_or(1.0),
            geometry: s.geometry,
            body_axes: s.body_axes,
        })
    }

    /// A control mapping: Tornado names its column, AVL its control.
    fn control(&self, c: Spanned<RawControl>, kind: Kind, at: &str) -> Result<ControlMap, String> {
        let (own, other) = if kind == Kind::Tornado {
            ("column", "control")
        } else {
            ("control", "column")
        };
        let span = c.span();
        let c = c.into_inner();
        let (key, wrong) = if kind == Kind::Tornado {
            (c.column, c.control.is_some())
        } else {
            (c.control, c.column.is_some())
        };
        if wrong {
            let why = format!("a {} source names its controls by {own}", kind.name());
            return Err(self.doc.at(span, &format!("{at}.{other}"), why));
        }
        let key = key.ok_or_else(|| self.doc.at(span, &format!("{at}.{own}"), "missing"))?;
        Ok(ControlMap {
            key: key.0,
            to: c.to.0 .0,
            sign: c.sign.unwrap_or(1.0),
        })
    }

    /// `[choose]`: the priority list, the overrides, the relative uncertainty.
    fn choose(&self, ch: RawChoose, sources: &[Source]) -> Result<Choice, String> {
        let d = self.doc;
        let aero = |n: &str| sources.iter().any(|s| s.name == n && s.kind.is_aero());
        let mut priority: Vec<String> = sources
            .iter()
            .filter(|s| s.kind.is_aero())
            .map(|s| s.name.clone())
            .collect();
        if let Some(list) = ch.default {
            if let Some(n) = list.iter().find(|n| !aero(n.get_ref())) {
                let why = format!("no aerodynamic source named \"{}\"", n.get_ref());
                return Err(d.at(n.span(), "[choose].default", why));
            }
            priority = list.into_iter().map(Spanned::into_inner).collect();
        }
        let mut overrides = BTreeMap::new();
        for (TermKey(coef, term), src) in ch.picks {
            let field = format!("[choose].\"{coef} {term}\"");
            let pick = match src.get_ref().as_str() {
                "none" => Pick::LeftOut,
                n if aero(n) => Pick::Source(n.to_string()),
                n => {
                    let why = format!("no aerodynamic source named \"{n}\"");
                    return Err(d.at(src.span(), &field, why));
                }
            };
            overrides.insert((coef, term), pick);
        }
        Ok(Choice {
            priority,
            overrides,
            relative_uncertainty: ch
                .relative_uncertainty
                .unwrap_or(DEFAULT_RELATIVE_UNCERTAINTY),
        })
    }
}

fn fit_options(s: &RawSource) -> FitOptions {
    let mut opt = FitOptions::default();
    if let Some(r) = s.robust {
        opt.robust = r;
    }
    if let Some(k) = s.max_order {
        opt.max_order = k as usize;
    }
    if let Some(x) = s.level {
        opt.level = x;
    }
    if let Some(c) = &s.constrain {
        opt.constraints = c.iter().map(|c| c.0.clone()).collect();
    }
    opt
}

fn value_term(t: RawValueTerm) -> ValueTerm {
    ValueTerm {
        coef: t.coef.0,
        term: t.term.0,
        value: t.value,
        sigma: t.sigma,
        note: t.note.unwrap_or_default(),
    }
}

fn actuators(a: RawActuators) -> Actuators {
    Actuators {
        de_limit: a.de_limit,
        dr_limit: a.dr_limit,
        rate_limit: a.rate_limit,
        delay: a.delay,
        lag: a.lag,
    }
}
