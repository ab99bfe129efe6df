//! What `mavid build --json` and `mavid sources --json` print, as typed summaries with stable
//! keys. Values are per radian, mavid body axes; masses SI.

use super::{Characterization, Choice, Row};
use crate::model::summary::MassSummary;
use crate::model::{Aircraft, Coef, Regressor};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The built model's mass properties and where they came from.
#[derive(Debug, Clone, Serialize)]
pub struct BuildMass {
    /// Mass (kg) and inertia tensor (kg m^2).
    #[serde(flatten)]
    pub mass: MassSummary,
    /// Where the mass came from.
    pub m_source: String,
    /// Where the inertia tensor came from ("KIND: FILE").
    pub inertia_source: String,
}

/// One term of the model and the source that won it.
#[derive(Debug, Clone, Serialize)]
pub struct BuildTerm<'a> {
    /// Coefficient ("CL", "Cm", ...).
    pub coef: String,
    /// Regressor product.
    pub term: String,
    /// The chosen value, null when left out.
    pub value: Option<f64>,
    /// The chosen value's sigma, when known.
    pub sigma: Option<f64>,
    /// The manifest source chosen, null when left out.
    pub from: &'a Option<String>,
    /// Why it was chosen (or left out).
    pub why: &'a str,
    /// The file the value came from.
    pub source: Option<&'a str>,
}

/// What `mavid build --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct BuildSummary<'a> {
    /// The manifest built.
    pub manifest: String,
    /// The aircraft file written.
    pub out: String,
    /// Its revision number.
    pub revision: i64,
    /// sha256 of its canonical content.
    pub hash: String,
    /// Mass properties and their sources.
    pub mass: BuildMass,
    /// "KEY: text" for each `[geometry]` value (S, b, c) that says its source.
    pub geometry_sources: &'a [String],
    /// "KEY: text" for each `[propulsion]` value (T0, T1, ...) that says its source.
    pub propulsion_sources: &'a [String],
    /// Every term of the model and the choice made for it.
    pub terms: Vec<BuildTerm<'a>>,
    /// Notes from the build.
    pub notes: &'a [String],
    /// Plausibility warnings on the built model.
    pub warnings: &'a [String],
}

/// What a build made, for its summary: the characterization, the model written and where,
/// the choices, notes and the written model's warnings.
#[derive(Debug, Clone, Copy)]
pub struct Built<'a> {
    /// The manifest file.
    pub manifest: &'a Path,
    /// The characterization read from it.
    pub loaded: &'a Characterization,
    /// The aircraft written.
    pub aircraft: &'a Aircraft,
    /// Where it was written.
    pub out: &'a Path,
    /// Per term, the source chosen.
    pub choices: &'a [Choice],
    /// Notes from the build.
    pub notes: &'a [String],
    /// Plausibility warnings on the written model.
    pub warnings: &'a [String],
}

/// The summary of a build.
pub fn build_summary(b: Built<'_>) -> BuildSummary<'_> {
    let l = b.loaded;
    BuildSummary {
        manifest: b.manifest.display().to_string(),
        out: b.out.display().to_string(),
        revision: b.aircraft.revision,
        hash: crate::model::revision::content_hash(b.aircraft),
        mass: BuildMass {
            mass: b.aircraft.mass.into(),
            m_source: l.mass_value.1.clone(),
            inertia_source: format!("{}: {}", l.inertia.1, l.inertia.0.file),
        },
        geometry_sources: &l.manifest.geometry_sources,
        propulsion_sources: &l.manifest.propulsion_sources,
        terms: b
            .choices
            .iter()
            .map(|c| BuildTerm {
                coef: c.coef.to_string(),
                term: c.term.to_string(),
                value: c.offer.as_ref().map(|o| o.value),
                sigma: c.offer.as_ref().and_then(|o| o.sigma),
                from: &c.source,
                why: &c.why,
                source: c.offer.as_ref().map(|o| o.source.as_str()),
            })
            .collect(),
        notes: b.notes,
        warnings: b.warnings,
    }
}

/// A source's value of a derivative.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SourceValue {
    /// Per radian.
    pub value: f64,
    /// Its sigma, when the source gives one.
    pub sigma: Option<f64>,
}

/// Two sources that disagree beyond their uncertainties.
#[derive(Debug, Clone, Serialize)]
pub struct Disagreement<'a> {
    /// One source.
    pub a: &'a str,
    /// The other.
    pub b: &'a str,
    /// Their difference in combined sigmas.
    pub sigmas: f64,
}

/// One derivative and every source's value of it.
#[derive(Debug, Clone, Serialize)]
pub struct DerivativeSources<'a> {
    /// Coefficient.
    pub coef: String,
    /// Regressor product.
    pub term: String,
    /// Each source's value, by source name.
    pub values: BTreeMap<&'a str, SourceValue>,
    /// The source `mavid build` takes.
    pub chosen: &'a Option<String>,
    /// Whether the model has the term.
    pub in_model: bool,
    /// Any disagreement.
    pub disagree: bool,
    /// The pairs that disagree.
    pub disagreements: Vec<Disagreement<'a>>,
    /// Sources whose file should give the term and does not, with the reason, by source name.
    pub absent: BTreeMap<&'a str, &'a str>,
}

/// A source's local slope dC/dalpha of one coefficient.
#[derive(Debug, Clone, Serialize)]
pub struct LocalSlope {
    /// "dCL/dalpha", ...
    pub derivative: String,
    /// The source's name.
    pub source: String,
    /// The slope (per radian).
    pub value: f64,
}

/// The local slopes at one angle of attack.
#[derive(Debug, Clone, Serialize)]
pub struct LocalSlopes {
    /// The angle of attack (rad).
    pub alpha: f64,
    /// Per coefficient and source.
    pub slopes: Vec<LocalSlope>,
}

/// What `mavid sources --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct SourcesSummary<'a> {
    /// The manifest.
    pub manifest: String,
    /// The aerodynamic sources' names, in manifest order.
    pub sources: Vec<&'a str>,
    /// Relative uncertainty assumed for a value without a sigma.
    pub relative_uncertainty: f64,
    /// Every derivative side by side.
    pub derivatives: Vec<DerivativeSources<'a>>,
    /// The local slopes, when an angle of attack was asked.
    pub local_slopes: Option<LocalSlopes>,
    /// Anomalies of the sources ("SOURCE: text").
    pub anomalies: Vec<String>,
    /// Notes of the sources ("SOURCE: text").
    pub notes: Vec<String>,
}

/// dC/dalpha at `a0` (rad) from each source's alpha-power terms (other conditions at zero), in
/// coefficient order, then source order.
pub fn local_slopes(l: &Characterization, a0: f64) -> Vec<LocalSlope> {
    let mut out = Vec::new();
    for c in Coef::ALL {
        for s in &l.aero {
            let mut slope = None;
            for ((coef, term), o) in &s.terms {
                let k = term.power_of(Regressor::Alpha);
                if *coef != c || k == 0 || term.degree() != k {
                    continue;
                }
                *slope.get_or_insert(0.0) += o.value * k as f64 * a0.powi(k as i32 - 1);
            }
            if let Some(v) = slope {
                out.push(LocalSlope {
                    derivative: format!("d{c}/dalpha"),
                    source: s.name.clone(),
                    value: v,
                });
            }
        }
    }
    out
}

fn derivative_sources(r: &Row) -> DerivativeSources<'_> {
    DerivativeSources {
        coef: r.coef.to_string(),
        term: r.term.to_string(),
        values: r
            .offers
            .iter()
            .map(|(n, o)| {
                let v = SourceValue {
                    value: o.value,
                    sigma: o.sigma,
                };
                (n.as_str(), v)
            })
            .collect(),
        chosen: &r.chosen,
        in_model: r.in_model,
        disagree: !r.disagree.is_empty(),
        disagreements: r
            .disagree
            .iter()
            .map(|(a, b, k)| Disagreement { a, b, sigmas: *k })
            .collect(),
        absent: r
            .absent
            .iter()
            .map(|(n, why)| (n.as_str(), why.as_str()))
            .collect(),
    }
}

/// The summary of a manifest's sources: `rows` from [`super::side_by_side`], the local slopes
/// at `alpha` (rad) when given.
pub fn sources_summary<'a>(
    manifest: &Path,
    l: &'a Characterization,
    rows: &'a [Row],
    alpha: Option<f64>,
) -> SourcesSummary<'a> {
    let tagged = |f: fn(&super::AeroSource) -> &Vec<String>| -> Vec<String> {
        l.aero
            .iter()
            .flat_map(|s| f(s).iter().map(move |x| format!("{}: {x}", s.name)))
            .collect()
    };
    SourcesSummary {
        manifest: manifest.display().to_string(),
        sources: l.aero.iter().map(|s| s.name.as_str()).collect(),
        relative_uncertainty: l.manifest.relative_uncertainty,
        derivatives: rows.iter().map(derivative_sources).collect(),
        local_slopes: alpha.map(|a0| LocalSlopes {
            alpha: a0,
            slopes: local_slopes(l, a0),
        }),
        anomalies: tagged(|s| &s.anomalies),
        notes: tagged(|s| &s.notes),
    }
}
