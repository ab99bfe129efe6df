//! An aircraft file's validation report and contents as a typed summary with stable keys:
//! what `mavid inspect --json` prints. SI throughout (m, m^2, kg, kg m^2, N, rad, s).

use super::aircraft::{Aircraft, HistoryEntry, MassProps};
use super::load::Report;
use super::revision::content_hash;
use super::term::Coef;
use serde::Serialize;
use std::collections::BTreeMap;

/// Wing geometry.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct GeometrySummary {
    /// Wing area (m^2).
    #[serde(rename = "S")]
    pub s: f64,
    /// Span (m).
    pub b: f64,
    /// Mean aerodynamic chord (m).
    pub c: f64,
    /// b^2 / S.
    pub aspect_ratio: f64,
}

/// Mass (kg) and the inertia tensor's components (kg m^2, body axes).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MassSummary {
    /// Mass (kg).
    pub m: f64,
    /// Moment of inertia about body x (kg m^2).
    #[serde(rename = "Ixx")]
    pub ixx: f64,
    /// Moment of inertia about body y (kg m^2).
    #[serde(rename = "Iyy")]
    pub iyy: f64,
    /// Moment of inertia about body z (kg m^2).
    #[serde(rename = "Izz")]
    pub izz: f64,
    /// Product of inertia xy (kg m^2).
    #[serde(rename = "Ixy")]
    pub ixy: f64,
    /// Product of inertia xz (kg m^2).
    #[serde(rename = "Ixz")]
    pub ixz: f64,
    /// Product of inertia yz (kg m^2).
    #[serde(rename = "Iyz")]
    pub iyz: f64,
}

impl From<MassProps> for MassSummary {
    fn from(m: MassProps) -> MassSummary {
        MassSummary {
            m: m.m,
            ixx: m.ixx,
            iyy: m.iyy,
            izz: m.izz,
            ixy: m.ixy,
            ixz: m.ixz,
            iyz: m.iyz,
        }
    }
}

/// Thrust polynomial T = thr (T0 + T1 V + T2 V^2).
#[derive(Debug, Clone, Serialize)]
pub struct PropulsionSummary {
    /// Static thrust at full throttle (N).
    #[serde(rename = "T0")]
    pub t0: f64,
    /// Linear speed coefficient (N s/m).
    #[serde(rename = "T1")]
    pub t1: f64,
    /// Quadratic speed coefficient (N s^2/m^2).
    #[serde(rename = "T2")]
    pub t2: f64,
    /// The optional keys (thrust line, motor torque, rotor), each present, 0 where the file
    /// has none: `thrust_x` ... `rotor_speed` as [`crate::model::PROPULSION_OPTIONAL`] names them.
    #[serde(flatten)]
    pub optional: std::collections::BTreeMap<&'static str, f64>,
}

/// The `[actuators]` table (null where absent).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ActuatorsSummary {
    /// Elevon deflection limit (rad).
    pub de_limit: Option<f64>,
    /// Rudder deflection limit (rad).
    pub dr_limit: Option<f64>,
    /// Surface rate limit (rad/s).
    pub rate_limit: Option<f64>,
    /// Command delay (s).
    pub delay: Option<f64>,
    /// First-order lag time constant (s).
    pub lag: Option<f64>,
}

/// One aerodynamic term.
#[derive(Debug, Clone, Serialize)]
pub struct TermSummary<'a> {
    /// The regressor product ("alpha", "alpha*de_sym", "1").
    pub term: String,
    /// Its value (per radian).
    pub value: f64,
    /// Its standard deviation, when known.
    pub sigma: Option<f64>,
    /// Where it came from, when recorded.
    pub source: &'a Option<String>,
}

/// One `[[history]]` record.
#[derive(Debug, Clone, Serialize)]
pub struct HistorySummary<'a> {
    /// The revision the record made.
    pub revision: i64,
    /// When (UTC, RFC 3339).
    pub time: &'a str,
    /// The command that made it.
    pub command: &'a str,
    /// Its input files.
    pub inputs: &'a [String],
    /// What changed, in words.
    pub changes: &'a [String],
}

impl<'a> From<&'a HistoryEntry> for HistorySummary<'a> {
    fn from(h: &'a HistoryEntry) -> HistorySummary<'a> {
        HistorySummary {
            revision: h.revision,
            time: &h.time,
            command: &h.command,
            inputs: &h.inputs,
            changes: &h.changes,
        }
    }
}

/// A valid aircraft's contents.
#[derive(Debug, Clone, Serialize)]
pub struct AircraftSummary<'a> {
    /// The model's name.
    pub name: &'a str,
    /// Its revision number.
    pub revision: i64,
    /// sha256 of the parent's canonical content (empty for a first revision).
    pub parent: &'a str,
    /// sha256 of this model's canonical content.
    pub hash: String,
    /// Wing geometry.
    pub geometry: GeometrySummary,
    /// Mass properties.
    pub mass: MassSummary,
    /// Thrust polynomial.
    pub propulsion: PropulsionSummary,
    /// Actuator model.
    pub actuators: ActuatorsSummary,
    /// Aerodynamic terms by coefficient (every coefficient, empty lists included).
    pub terms: BTreeMap<String, Vec<TermSummary<'a>>>,
    /// The `[[history]]` records, oldest first.
    pub history: Vec<HistorySummary<'a>>,
}

/// What `mavid inspect --json` prints: the validation result, and the contents when the file
/// is a usable aircraft.
#[derive(Debug, Clone, Serialize)]
pub struct InspectSummary<'a> {
    /// The file inspected.
    pub file: String,
    /// No errors.
    pub valid: bool,
    /// Validation errors.
    pub errors: &'a [String],
    /// Plausibility warnings.
    pub warnings: &'a [String],
    /// The contents, when the file parsed into an aircraft.
    #[serde(flatten)]
    pub aircraft: Option<AircraftSummary<'a>>,
}

/// The contents of `ac`.
pub fn aircraft_summary(ac: &Aircraft) -> AircraftSummary<'_> {
    let g = ac.geometry;
    let p = ac.propulsion;
    let act = ac.actuators;
    let terms = Coef::ALL
        .iter()
        .map(|&c| {
            let list = ac
                .terms_of(c)
                .map(|t| TermSummary {
                    term: t.term.to_string(),
                    value: t.value,
                    sigma: t.sigma,
                    source: &t.source,
                })
                .collect();
            (c.to_string(), list)
        })
        .collect();
    AircraftSummary {
        name: &ac.name,
        revision: ac.revision,
        parent: &ac.parent,
        hash: content_hash(ac),
        geometry: GeometrySummary {
            s: g.s,
            b: g.b,
            c: g.c,
            aspect_ratio: g.b * g.b / g.s,
        },
        mass: ac.mass.into(),
        propulsion: PropulsionSummary {
            t0: p.t0,
            t1: p.t1,
            t2: p.t2,
            optional: super::aircraft::PROPULSION_OPTIONAL
                .into_iter()
                .zip(p.optional())
                .collect(),
        },
        actuators: ActuatorsSummary {
            de_limit: act.de_limit,
            dr_limit: act.dr_limit,
            rate_limit: act.rate_limit,
            delay: act.delay,
            lag: act.lag,
        },
        terms,
        history: ac.history.iter().map(HistorySummary::from).collect(),
    }
}

/// The summary of a validation report.
pub fn inspect_summary(r: &Report) -> InspectSummary<'_> {
    InspectSummary {
        file: r.file.display().to_string(),
        valid: r.errors.is_empty(),
        errors: &r.errors,
        warnings: &r.warnings,
        aircraft: r.aircraft.as_ref().map(aircraft_summary),
    }
}

/// What `mavid diff --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct DiffSummary<'a> {
    /// The first model's file.
    pub a: String,
    /// The second model's file.
    pub b: String,
    /// Nothing differs.
    pub identical: bool,
    /// Terms added, removed, changed, and the other fields that differ.
    #[serde(flatten)]
    pub diff: &'a super::diff::Diff,
}
