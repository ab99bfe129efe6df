//! `mavid diff A B`: what changed between two models.

use super::aircraft::Aircraft;
use super::term::Coef;
use serde::Serialize;

/// One `[[aero]]` term added, removed or changed between two models; the `old_*` fields are
/// None for an added term, the `new_*` ones for a removed term.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TermChange {
    /// Coefficient name ("CL".."Cn").
    pub coef: String,
    /// The term as the file writes it ("alpha*de_sym").
    pub term: String,
    /// Value in the first model.
    pub old_value: Option<f64>,
    /// Value in the second model.
    pub new_value: Option<f64>,
    /// 1-sigma uncertainty in the first model.
    pub old_sigma: Option<f64>,
    /// 1-sigma uncertainty in the second model.
    pub new_sigma: Option<f64>,
    /// Provenance text in the first model.
    pub old_source: Option<String>,
    /// Provenance text in the second model.
    pub new_source: Option<String>,
}

/// One scalar field that differs, both values as text ("none" for an absent actuator key).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FieldChange {
    /// Dotted name as in the file: "name", "revision", "geometry.S", "mass.Ixz", "actuators.lag".
    pub field: String,
    /// Value in the first model.
    pub old: String,
    /// Value in the second model.
    pub new: String,
}

/// Everything that differs from a first model to a second (`mavid diff A B`); parent hash
/// and history are not compared.
#[derive(Debug, Clone, Serialize, Default)]
pub struct Diff {
    /// Terms only the second model has.
    pub added: Vec<TermChange>,
    /// Terms only the first model has.
    pub removed: Vec<TermChange>,
    /// Terms both have with a different value, sigma or source.
    pub changed: Vec<TermChange>,
    /// Header, geometry, mass, propulsion and actuator fields that differ.
    pub fields: Vec<FieldChange>,
}

impl Diff {
    /// Whether the two models have the same terms and fields.
    pub fn is_empty(&self) -> bool {
        self.added.is_empty()
            && self.removed.is_empty()
            && self.changed.is_empty()
            && self.fields.is_empty()
    }
}

/// What changed from `a` to `b`: terms by coefficient in canonical order, then fields. An
/// absent actuator delay or lag equals 0.
pub fn diff(a: &Aircraft, b: &Aircraft) -> Diff {
    let mut d = Diff::default();
    let mut field = |name: &str, x: String, y: String| {
        if x != y {
            d.fields.push(FieldChange {
                field: name.into(),
                old: x,
                new: y,
            });
        }
    };
    let o = |v: Option<f64>| v.map_or("none".to_string(), |x| x.to_string());
    field("name", a.name.clone(), b.name.clone());
    field("revision", a.revision.to_string(), b.revision.to_string());
    for (k, x, y) in [
        ("geometry.S", a.geometry.s, b.geometry.s),
        ("geometry.b", a.geometry.b, b.geometry.b),
        ("geometry.c", a.geometry.c, b.geometry.c),
        ("mass.m", a.mass.m, b.mass.m),
        ("mass.Ixx", a.mass.ixx, b.mass.ixx),
        ("mass.Iyy", a.mass.iyy, b.mass.iyy),
        ("mass.Izz", a.mass.izz, b.mass.izz),
        ("mass.Ixy", a.mass.ixy, b.mass.ixy),
        ("mass.Ixz", a.mass.ixz, b.mass.ixz),
        ("mass.Iyz", a.mass.iyz, b.mass.iyz),
        ("propulsion.T0", a.propulsion.t0, b.propulsion.t0),
        ("propulsion.T1", a.propulsion.t1, b.propulsion.t1),
        ("propulsion.T2", a.propulsion.t2, b.propulsion.t2),
    ] {
        field(k, x.to_string(), y.to_string());
    }
    let (pa, pb) = (a.propulsion.optional(), b.propulsion.optional());
    for (k, key) in super::aircraft::PROPULSION_OPTIONAL.iter().enumerate() {
        field(
            &format!("propulsion.{key}"),
            pa[k].to_string(),
            pb[k].to_string(),
        );
    }
    let (aa, ba) = (a.actuators, b.actuators);
    for (k, x, y) in [
        ("actuators.de_limit", aa.de_limit, ba.de_limit),
        ("actuators.dr_limit", aa.dr_limit, ba.dr_limit),
        ("actuators.rate_limit", aa.rate_limit, ba.rate_limit),
        // An absent delay is no delay.
        (
            "actuators.delay",
            aa.delay.or(Some(0.0)),
            ba.delay.or(Some(0.0)),
        ),
        // Nor is an absent lag.
        ("actuators.lag", aa.lag.or(Some(0.0)), ba.lag.or(Some(0.0))),
    ] {
        field(k, o(x), o(y));
    }
    for coef in Coef::ALL {
        for t in a.terms_of(coef) {
            let change = |n: Option<&super::aircraft::AeroTerm>| TermChange {
                coef: coef.to_string(),
                term: t.term.to_string(),
                old_value: Some(t.value),
                new_value: n.map(|n| n.value),
                old_sigma: t.sigma,
                new_sigma: n.and_then(|n| n.sigma),
                old_source: t.source.clone(),
                new_source: n.and_then(|n| n.source.clone()),
            };
            match b.term(coef, &t.term) {
                None => d.removed.push(change(None)),
                Some(n) if n.value != t.value || n.sigma != t.sigma || n.source != t.source => {
                    d.changed.push(change(Some(n)))
                }
                Some(_) => {}
            }
        }
        for n in b.terms_of(coef) {
            if a.term(coef, &n.term).is_none() {
                d.added.push(TermChange {
                    coef: coef.to_string(),
                    term: n.term.to_string(),
                    old_value: None,
                    new_value: Some(n.value),
                    old_sigma: None,
                    new_sigma: n.sigma,
                    old_source: None,
                    new_source: n.source.clone(),
                });
            }
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Actuators, Geometry, MassProps, Propulsion};

    fn plain() -> Aircraft {
        Aircraft {
            name: "x".into(),
            revision: 1,
            parent: String::new(),
            geometry: Geometry {
                s: 1.0,
                b: 1.0,
                c: 1.0,
            },
            mass: MassProps {
                m: 1.0,
                ixx: 1.0,
                iyy: 1.0,
                izz: 1.0,
                ixy: 0.0,
                ixz: 0.0,
                iyz: 0.0,
            },
            propulsion: Propulsion::default(),
            actuators: Actuators::default(),
            aero: Vec::new(),
            history: Vec::new(),
        }
    }

    #[test]
    fn a_lag_is_a_change_and_an_absent_lag_is_none() {
        let a = plain();
        let mut b = plain();
        b.actuators.lag = Some(0.0);
        assert!(diff(&a, &b).is_empty(), "absent and 0 are the same lag");
        b.actuators.lag = Some(0.05);
        let d = diff(&a, &b);
        assert!(!d.is_empty());
        assert!(format!("{d:?}").contains("actuators.lag"));
    }
}
