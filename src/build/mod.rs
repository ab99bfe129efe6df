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
//! [propulsion]               # T0, T1, T2 and the optional thrust-line keys; [actuators]
//!                            #   optional; both as in the aircraft file
//! [[source]]                 # kinds: sweeps | fits | tornado | avl | components | mass_report |
//!                            #   avl_mass | values | parameters
//! name = "tunnel"
//! kind = "sweeps"            # files = [...]; optional robust, max_order, level, constrain = [...]
//! [[source]]
//! name = "tornado"
//! kind = "tornado"           # file; control_units = "per_rad" | "per_deg" (REQUIRED: declared,
//! control_units = "per_rad"  #   never guessed); controls = [{ column = "1", to = "de_sym", sign = 1 }]
//!                            #   optional reference_point = [x, y, z], cg = [x, y, z] (the tool's
//!                            #   geometry frame, x aft, y right, z up; moments are moved to the CG),
//!                            #   length_scale (metres per tool length unit: multiplies
//!                            #   reference_point - cg, and Bref, Cref, Sref before the
//!                            #   [geometry] check; default 1)
//! [[source]]                 # avl: as tornado, controls = [{ control = "elevator" | "d01", to, sign }];
//!                            #   optional geometry = "run.avl", body_axes = "run.sb" (cross-checks)
//! [[source]]                 # avl_mass: file (AVL .mass), products = "integral" | "tensor" (REQUIRED)
//! [[source]]                 # components / mass_report: file, frame = "x=fwd y=left z=up",
//!                            #   products = "integral" | "tensor" (both REQUIRED)
//! [[source]]                 # values: [[source.term]] coef, term, value, optional sigma, note
//! [[source]]                 # parameters: file (a MAT parameter set), map (its parameter map,
//!                            #   src/ingest/params.rs); may also be [mass].m / [mass].inertia
//! [model]                    # the aircraft's terms per coefficient: CL = ["1", "alpha", ...];
//!                            #   without [model]: every term any aerodynamic source gives
//! [choose]                   # default = [source names in priority order]; "COEF TERM" = "source";
//!                            #   relative_uncertainty (default 0.1, for `mavid sources`)
//! ```
//!
//! **Reading**: [`load`] ([`Manifest::load`]) reads the file once and deserializes it with serde
//! into typed values (`manifest`): unknown keys are errors everywhere, and so is a key a
//! source's kind does not take; numbers may be written as integers or floats; frames, product
//! conventions, units, terms and constraints are parsed on the way in. Every error says
//! `FILE: line N: FIELD: why` (`[[source]] "tunnel".level`, `[choose]."Cl beta"`). Nothing is
//! fitted or imported by loading: [`Characterization::gather`] then fits each sweeps source with
//! its options (keeping the data and the fits, which the report and the pipeline's fit step
//! use), imports the Tornado, AVL and fit files and reads the mass data; [`Characterization::build`]
//! makes the aircraft.
//!
//! **Default rule**: a term comes from the first source in `[choose].default` (or, without it,
//! the first aerodynamic source in manifest order) that gives it; a `"COEF TERM" = "name"` entry
//! overrides that for one term; `"none"` leaves the term out. A chosen value of exactly 0 makes
//! no term (said so). Derivative units: sweeps are per radian by the `_deg` column rule, fit
//! files say "per radian", Tornado and AVL angle derivatives are per radian (their own), and
//! their control derivatives are per the manifest's declared `control_units`.

mod de;
pub(crate) mod manifest;
pub(crate) mod summary;

pub use summary::{
    build_summary, local_slopes, sources_summary, BuildSummary, Built, LocalSlopes, SourcesSummary,
};

pub use de::Quantity;
pub use manifest::{
    Kind, Manifest, MassFile, MassSpec, Pick, Source, SourceSpec, ToolSource, ValueTerm, FORMAT,
};

use crate::fit::{self, CoefFit, SweepData};
use crate::ingest::derivs::{self, DerivativeSet};
use crate::ingest::mass::{self, MassData};
use crate::ingest::{avl, avl_input, params, tornado};
use crate::model::{AeroTerm, Aircraft, Coef, MassProps, Monomial};
use std::collections::BTreeMap;

/// Relative tolerance on a tool's reference S, b, c against `[geometry]` before a note says
/// they differ.
const REFERENCE_TOLERANCE: f64 = 0.01;

/// One source's offer for a term.
#[derive(Debug, Clone, PartialEq)]
pub struct Offer {
    /// The term's value in mavid's units (per radian, per non-dimensional rate).
    pub value: f64,
    /// Its 1-sigma uncertainty: the fit's standard error, a values source's `sigma`; None
    /// from Tornado and AVL.
    pub sigma: Option<f64>,
    /// Provenance text for the aircraft file.
    pub source: String,
}

/// A sweeps source's data and the fits made of it (with the source's options).
#[derive(Debug, Clone)]
pub struct Fitted {
    /// The sweep points as read.
    pub data: SweepData,
    /// One fit per coefficient the sweeps hold.
    pub fits: Vec<CoefFit>,
}

/// An aerodynamic source, read (fitted or imported).
#[derive(Debug, Clone)]
pub struct AeroSource {
    /// The source's `name` in the manifest.
    pub name: String,
    /// "fit" (sweeps and fits sources), "tornado", "avl", "values" or "parameters".
    pub kind: String,
    /// Its files as the manifest writes them (relative to the manifest's folder; none for a
    /// values source).
    pub files: Vec<String>,
    /// Every term it gives, by coefficient and term.
    pub terms: BTreeMap<(Coef, Monomial), Offer>,
    /// Terms a file of its kind gives but this one does not, with the reason (the importer's
    /// [`crate::ingest::Absent`] list): shown as absent, never taken as 0.
    pub absent: BTreeMap<(Coef, Monomial), String>,
    /// What reading it did (the importer's notes, airspeed terms not offered, the moment
    /// reference).
    pub notes: Vec<String>,
    /// Reference geometry the tool used (S, b, c), if it says.
    pub reference: Option<(Option<f64>, Option<f64>, Option<f64>)>,
    /// Fit anomalies, each prefixed by its coefficient (sweeps / fits sources).
    pub anomalies: Vec<String>,
    /// A sweeps source's points and fits.
    pub fitted: Option<Fitted>,
}

/// A manifest with every source read: the aerodynamic offers, the mass data, the aircraft's
/// mass and inertia, and the files read.
#[derive(Debug, Clone)]
pub struct Characterization {
    /// The manifest it was read from.
    pub manifest: Manifest,
    /// The aerodynamic sources, read, in manifest order.
    pub aero: Vec<AeroSource>,
    /// The aircraft's mass (kg) and its provenance text.
    pub mass_value: (f64, String),
    /// The inertia's mass data and the name of its source.
    pub inertia: (MassData, String),
    /// Every file read: the manifest first, then each source's files.
    pub inputs: Vec<String>,
}

/// Reads and checks a manifest ([`Manifest::load`]); nothing is fitted or imported.
pub fn load(path: &std::path::Path) -> Result<Manifest, String> {
    Manifest::load(path)
}

fn err(file: &str, field: &str, why: impl std::fmt::Display) -> String {
    format!("{file}: {field}: {why}")
}

/// `FILE: line N: [[source]] "NAME": why`.
fn source_err(m: &Manifest, s: &Source, why: impl std::fmt::Display) -> String {
    format!(
        "{}: line {}: [[source]] \"{}\": {why}",
        m.file(),
        s.line,
        s.name
    )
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
        absent: BTreeMap::new(),
        notes,
        reference: None,
        anomalies,
        fitted: None,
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
    let absent = set
        .absent
        .iter()
        .filter(|a| !terms.contains_key(&(a.coef, a.term.clone())))
        .map(|a| {
            (
                (a.coef, a.term.clone()),
                format!("{}: {}", a.field, a.reason),
            )
        })
        .collect();
    AeroSource {
        name: name.into(),
        kind: kind.into(),
        files: vec![shown.to_string()],
        terms,
        absent,
        notes: set.notes.clone(),
        reference: Some((set.reference.s, set.reference.b, set.reference.c)),
        anomalies: Vec::new(),
        fitted: None,
    }
}

fn values_source(name: &str, values: &[ValueTerm]) -> AeroSource {
    let terms = values
        .iter()
        .map(|v| {
            let offer = Offer {
                value: v.value,
                sigma: v.sigma,
                source: format!("{name}: {}", v.note),
            };
            ((v.coef, v.term.clone()), offer)
        })
        .collect();
    AeroSource {
        name: name.into(),
        kind: "values".into(),
        files: vec![],
        terms,
        absent: BTreeMap::new(),
        notes: vec![],
        reference: None,
        anomalies: vec![],
        fitted: None,
    }
}

/// What reading one source gives.
enum Read {
    Aero(AeroSource),
    Mass(MassData),
    /// A parameter set: terms, and mass data when its map names them.
    Both(AeroSource, Option<Box<MassData>>),
}

/// A MAT parameter set through its parameter map: its terms, and its mass and inertia (body
/// axes) as mass data when the map has `[mass]`.
fn read_parameters(m: &Manifest, s: &Source, file: &str, map: &str) -> Result<Read, String> {
    let (p, mp) = (m.resolve(file), m.resolve(map));
    let set = params::read_parameters(&p, &mp).map_err(|e| e.to_string())?;
    let shown = format!("{file} (map {map})");
    let note = "per rad and per non-dimensional rate after the map's units";
    let aero = deriv_source(&s.name, s.kind.name(), &shown, set.derivatives, note);
    let md = set.mass.map(|sm| {
        let [ixx, iyy, izz, ixz] = sm.inertia;
        MassData {
            file: p.display().to_string(),
            mass: sm.m,
            cg: None,
            tensor: Some(nalgebra::Matrix3::new(
                ixx, 0.0, -ixz, 0.0, iyy, 0.0, -ixz, 0.0, izz,
            )),
            frame: mass::Frame::body(),
            notes: vec![format!(
                "mass and inertia from {file} through {map} (body axes)"
            )],
        }
    });
    Ok(Read::Both(aero, md.map(Box::new)))
}

/// Reads a Tornado or AVL file, maps its controls and moves its moments to the CG.
fn read_tool(m: &Manifest, s: &Source, t: &ToolSource) -> Result<AeroSource, String> {
    let p = m.resolve(&t.file);
    // An AVL file is parsed once: the import and the cross-checks read the same values.
    let st = if s.kind == Kind::Avl {
        let text = std::fs::read_to_string(&p)
            .map_err(|e| format!("{}: cannot read: {e}", p.display()))?;
        Some(avl::parse_raw(&text, &p.display().to_string()).map_err(|e| e.to_string())?)
    } else {
        None
    };
    let mut set = match &st {
        None => tornado::read(&p, &t.controls, t.control_units).map_err(|e| e.to_string())?,
        Some(raw) => avl::convert(raw, &p.display().to_string(), &t.controls, t.control_units)
            .map_err(|e| e.to_string())?,
    };
    match (t.reference_point.or(set.reference.point), t.cg) {
        (Some(r), Some(c)) => {
            // Tool geometry frames are x aft, y right, z up.
            let d = [-(r[0] - c[0]), r[1] - c[1], -(r[2] - c[2])];
            let (b, c) = (m.geometry.b, m.geometry.c);
            derivs::transfer_to_cg(&mut set, d.map(|x| x * t.length_scale), b, c);
        }
        (Some(_), None) => set
            .notes
            .push("reference point given but no cg: moments taken as about the CG".into()),
        _ => set
            .notes
            .push("no reference point declared: moments taken as about the CG".into()),
    }
    let ls = t.length_scale;
    let r = &mut set.reference;
    (r.s, r.b, r.c) = (
        r.s.map(|v| v * ls * ls),
        r.b.map(|v| v * ls),
        r.c.map(|v| v * ls),
    );
    let note = format!(
        "per rad (control derivatives declared {}), converted to body axes",
        t.control_units_text
    );
    let mut a = deriv_source(&s.name, s.kind.name(), &t.file, set, &note);
    if let Some(raw) = &st {
        avl_checks(m, t, raw, &mut a)?;
    }
    Ok(a)
}

/// Relative difference at which an AVL geometry file's reference quantity no longer matches
/// the stability file's (both print them to 5 significant digits or more).
const GEOMETRY_TOLERANCE: f64 = 1e-3;

/// An AVL source's optional cross-checks: the geometry file's reference quantities against the
/// stability file's, and the body-axis file's derivatives against the stability file's
/// rotated to body axes. A disagreement is an anomaly of the source; agreement a note.
fn avl_checks(
    m: &Manifest,
    t: &ToolSource,
    st: &avl::AvlRaw,
    a: &mut AeroSource,
) -> Result<(), String> {
    if let Some(g) = &t.geometry {
        let geo = avl_input::read_geometry(&m.resolve(g)).map_err(|e| e.to_string())?;
        let [x, y, z] = geo.reference_point;
        let pairs = [
            ("Sref", geo.sref),
            ("Cref", geo.cref),
            ("Bref", geo.bref),
            ("Xref", x),
            ("Yref", y),
            ("Zref", z),
        ];
        let scale = [geo.sref, geo.cref, geo.bref, geo.cref, geo.bref, geo.cref];
        let mut differ = Vec::new();
        for ((k, v), size) in pairs.iter().zip(scale) {
            if let Some(run) = st.get(k) {
                if (run - v).abs() > GEOMETRY_TOLERANCE * size {
                    differ.push(format!("{k} {run} in {}, {v} in {g}", t.file));
                }
            }
        }
        if differ.is_empty() {
            a.notes.push(format!(
                "reference quantities agree with the geometry file {g}"
            ));
        } else {
            a.anomalies.push(format!(
                "the run's reference quantities differ from the geometry file's (was the run made with another geometry?): {}",
                differ.join("; ")
            ));
        }
    }
    if let Some(b) = &t.body_axes {
        let p = m.resolve(b);
        let text = std::fs::read_to_string(&p)
            .map_err(|e| format!("{}: cannot read: {e}", p.display()))?;
        let sb = avl::parse_raw(&text, &p.display().to_string()).map_err(|e| e.to_string())?;
        let (n, bad) = avl::body_axis_check(st, &sb);
        if n == 0 {
            return Err(format!("{}: no body-axis derivative (CYv, Clv, Clp, ...) to check {} against: not an AVL .sb file?", p.display(), t.file));
        }
        if bad.is_empty() {
            a.notes
                .push(format!("{n} body-axis derivatives agree with {b}"));
        } else {
            a.anomalies.push(format!(
                "{} of {n} body-axis derivatives disagree with {b}: {}",
                bad.len(),
                bad.join("; ")
            ));
        }
    }
    Ok(())
}

/// Fits, imports or reads one source; pushes the files it read onto `inputs`.
fn read_source(m: &Manifest, s: &Source, inputs: &mut Vec<String>) -> Result<Read, String> {
    let shown = |p: &std::path::Path| p.display().to_string();
    match &s.spec {
        SourceSpec::Sweeps { files, options } => {
            let paths: Vec<_> = files.iter().map(|f| m.resolve(f)).collect();
            let (data, fits) = fit::fit_files(&paths, options).map_err(|e| source_err(m, s, e))?;
            inputs.extend(paths.iter().map(|p| shown(p)));
            let mut a = fit_source(&s.name, files, &fits, "fit of sweeps");
            a.fitted = Some(Fitted { data, fits });
            Ok(Read::Aero(a))
        }
        SourceSpec::Fits { file } => {
            let p = m.resolve(file);
            let fits = fit::fits_file::read(&p).map_err(|e| source_err(m, s, e))?;
            inputs.push(shown(&p));
            let files = std::slice::from_ref(file);
            Ok(Read::Aero(fit_source(&s.name, files, &fits, "fit results")))
        }
        SourceSpec::Tornado(t) | SourceSpec::Avl(t) => {
            let a = read_tool(m, s, t)?;
            inputs.push(shown(&m.resolve(&t.file)));
            for f in t.geometry.iter().chain(&t.body_axes) {
                inputs.push(shown(&m.resolve(f)));
            }
            Ok(Read::Aero(a))
        }
        SourceSpec::Components(f) | SourceSpec::MassReport(f) | SourceSpec::AvlMass(f) => {
            let p = m.resolve(&f.file);
            let md = match s.kind {
                Kind::Components => mass::read_components(&p, f.frame, f.products),
                Kind::MassReport => mass::read_report(&p, f.frame, f.products),
                _ => avl_input::read_mass(&p, f.products),
            }
            .map_err(|e| e.to_string())?;
            inputs.push(shown(&p));
            Ok(Read::Mass(md))
        }
        SourceSpec::Values(v) => Ok(Read::Aero(values_source(&s.name, v))),
        SourceSpec::Parameters { file, map } => {
            let r = read_parameters(m, s, file, map)?;
            inputs.push(shown(&m.resolve(file)));
            inputs.push(shown(&m.resolve(map)));
            Ok(r)
        }
    }
}

/// The mass data of source `n`, or an error when it gives none (a parameter map without
/// `[mass]`).
fn mass_of<'a>(
    m: &Manifest,
    masses: &'a BTreeMap<String, MassData>,
    n: &str,
    key: &str,
) -> Result<&'a MassData, String> {
    masses.get(n).ok_or_else(|| {
        format!(
            "{}: [mass].{key}: source \"{n}\" gives no mass data (its parameter map has no [mass])",
            m.file()
        )
    })
}

impl Characterization {
    /// The build step's reading: fits every sweeps source with its options, imports the
    /// Tornado, AVL and fit files, reads the mass data, and takes the aircraft's mass and
    /// inertia from them.
    pub fn gather(manifest: Manifest) -> Result<Characterization, String> {
        let mut inputs = vec![manifest.file()];
        let mut aero = Vec::new();
        let mut masses: BTreeMap<String, MassData> = BTreeMap::new();
        for s in &manifest.sources {
            match read_source(&manifest, s, &mut inputs)? {
                Read::Aero(a) => aero.push(a),
                Read::Mass(md) => {
                    masses.insert(s.name.clone(), md);
                }
                Read::Both(a, md) => {
                    aero.push(a);
                    if let Some(md) = md {
                        masses.insert(s.name.clone(), *md);
                    }
                }
            }
        }
        let mass_value = match &manifest.mass {
            MassSpec::Given(v, text) => (*v, text.clone()),
            MassSpec::Source(n) => {
                let md = mass_of(&manifest, &masses, n, "m")?;
                (md.mass, format!("{n}: {}", md.file))
            }
        };
        let md = mass_of(&manifest, &masses, &manifest.inertia, "inertia")?.clone();
        if md.tensor.is_none() {
            return Err(format!(
                "{}: line {}: [mass].inertia: source \"{}\" ({}) has masses only, no inertia",
                manifest.file(),
                manifest.inertia_line,
                manifest.inertia,
                md.file
            ));
        }
        let inertia = (md, manifest.inertia.clone());
        Ok(Characterization {
            manifest,
            aero,
            mass_value,
            inertia,
            inputs,
        })
    }

    /// [`load`] then [`Characterization::gather`].
    pub fn read(path: &std::path::Path) -> Result<Characterization, String> {
        Characterization::gather(load(path)?)
    }

    /// The sweeps sources' data and fits, in manifest order.
    pub fn tunnel_fits(&self) -> Vec<(&str, &Fitted)> {
        self.aero
            .iter()
            .filter_map(|a| a.fitted.as_ref().map(|f| (a.name.as_str(), f)))
            .collect()
    }
}

/// Where one term of the built model came from.
#[derive(Debug, Clone)]
pub struct Choice {
    /// The coefficient.
    pub coef: Coef,
    /// The term.
    pub term: Monomial,
    /// None: left out ("none", or a zero value).
    pub source: Option<String>,
    /// The chosen source's offer; None when `[choose]` leaves the term out (a zero-valued
    /// term keeps its offer).
    pub offer: Option<Offer>,
    /// Why, in words: "default order (a > b)", "\[choose\]", "left out by \[choose\]",
    /// "value 0".
    pub why: String,
}

impl Characterization {
    /// The aerodynamic source named `name`, if there is one.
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

    /// The model's terms: `[model]` if given, else every term offered.
    pub fn model_terms(&self) -> Vec<(Coef, Monomial)> {
        match &self.manifest.model {
            Some(m) => m
                .iter()
                .flat_map(|(c, ts)| ts.iter().map(move |t| (*c, t.clone())))
                .collect(),
            None => self.all_terms(),
        }
    }

    /// Applies the rule to one term: the `[choose]` entry for it, else the first source in
    /// priority order that gives it. Errors when the chosen source does not give the term, or
    /// no source does.
    pub fn choose(&self, coef: Coef, term: &Monomial) -> Result<Choice, String> {
        let key = (coef, term.clone());
        match self.manifest.overrides.get(&key) {
            Some(Pick::LeftOut) => Ok(Choice {
                coef,
                term: term.clone(),
                source: None,
                offer: None,
                why: "left out by [choose]".into(),
            }),
            Some(Pick::Source(src)) => {
                let offer = self
                    .source(src)
                    .and_then(|a| a.terms.get(&key))
                    .ok_or_else(|| {
                        err(
                            &self.manifest.file(),
                            &format!("[choose].\"{coef} {term}\""),
                            format!("source \"{src}\" gives no {coef} {term}"),
                        )
                    })?;
                Ok(Choice {
                    coef,
                    term: term.clone(),
                    source: Some(src.clone()),
                    offer: Some(offer.clone()),
                    why: "[choose]".into(),
                })
            }
            None => self.by_priority(coef, term),
        }
    }

    /// The default rule: the first source in priority order that gives the term.
    fn by_priority(&self, coef: Coef, term: &Monomial) -> Result<Choice, String> {
        let key = (coef, term.clone());
        for name in &self.manifest.priority {
            if let Some(o) = self.source(name).and_then(|a| a.terms.get(&key)) {
                return Ok(Choice {
                    coef,
                    term: term.clone(),
                    source: Some(name.clone()),
                    offer: Some(o.clone()),
                    why: format!("default order ({})", self.manifest.priority.join(" > ")),
                });
            }
        }
        let why: Vec<String> = self
            .aero
            .iter()
            .filter_map(|a| {
                a.absent
                    .get(&key)
                    .map(|r| format!("absent from \"{}\": {r}", a.name))
            })
            .collect();
        let why = if why.is_empty() {
            String::new()
        } else {
            format!(" ({})", why.join("; "))
        };
        Err(err(
            &self.manifest.file(),
            "[model]",
            format!("{coef} {term}: no source gives it{why}"),
        ))
    }

    /// What the build does about each term a source should give and does not: taken from
    /// another source, or (when no `[model]` names the terms and no other source gives it) left
    /// out of the model. One warning per absent term and source, in source order.
    pub fn absent_warnings(&self, choices: &[Choice]) -> Vec<String> {
        let mut out = Vec::new();
        for a in &self.aero {
            for ((coef, term), reason) in &a.absent {
                let chosen = choices
                    .iter()
                    .find(|c| c.coef == *coef && &c.term == term)
                    .and_then(|c| c.source.as_deref());
                let head = format!(
                    "{coef} {term}: absent from source \"{}\" ({reason})",
                    a.name
                );
                let key = (*coef, term.clone());
                let offered = self.aero.iter().find(|o| o.terms.contains_key(&key));
                match (chosen, offered) {
                    (Some(other), _) => out.push(format!("{head}; taken from \"{other}\"")),
                    (None, Some(o)) => out.push(format!("{head}; \"{}\" gives it", o.name)),
                    (None, None) if self.manifest.model.is_none() => out.push(format!(
                        "{head}, and no other source gives it: the model has no such term"
                    )),
                    (None, None) => {}
                }
            }
        }
        out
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
                    ("S", s, self.manifest.geometry.s),
                    ("b", b, self.manifest.geometry.b),
                    ("c", c, self.manifest.geometry.c),
                ] {
                    if let Some(v) = v {
                        if (v - g).abs() > REFERENCE_TOLERANCE * g {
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
            name: self.manifest.name.clone(),
            revision: 1,
            parent: String::new(),
            geometry: self.manifest.geometry,
            mass,
            propulsion: self.manifest.propulsion,
            actuators: self.manifest.actuators,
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
    /// The coefficient.
    pub coef: Coef,
    /// The term.
    pub term: Monomial,
    /// Every source's value for it: (source name, offer), in manifest order.
    pub offers: Vec<(String, Offer)>,
    /// The source the default rule chooses; None when the term is not in the model, is left
    /// out, or the rule fails for it.
    pub chosen: Option<String>,
    /// The term is in the model (`[model]`, or every term without it).
    pub in_model: bool,
    /// Pairs of sources that disagree beyond their uncertainties, with the difference in sigmas.
    pub disagree: Vec<(String, String, f64)>,
    /// Sources whose file should give the term and does not: (source name, reason).
    pub absent: Vec<(String, String)>,
}

/// Side-by-side table of all sources. Two values disagree when |a - b| > 2 sqrt(sa^2 + sb^2),
/// where a source without a sigma is given `relative_uncertainty` |value| (default 10%).
pub fn side_by_side(l: &Characterization) -> Vec<Row> {
    let model: Vec<(Coef, Monomial)> = l.model_terms();
    let mut keys = l.all_terms();
    keys.extend(l.aero.iter().flat_map(|a| a.absent.keys().cloned()));
    keys.sort();
    keys.dedup();
    keys.into_iter()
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
                    let sa = a
                        .sigma
                        .unwrap_or(l.manifest.relative_uncertainty * a.value.abs());
                    let sb = b
                        .sigma
                        .unwrap_or(l.manifest.relative_uncertainty * b.value.abs());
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
            let absent = l
                .aero
                .iter()
                .filter_map(|a| a.absent.get(&key).map(|r| (a.name.clone(), r.clone())))
                .collect();
            Row {
                coef,
                term,
                offers,
                chosen,
                in_model,
                disagree,
                absent,
            }
        })
        .collect()
}
