//! The library of physically named candidate effects that `mavid discover` searches:
//! rate damping and cross-coupling, unsteady downwash, propulsion, nonlinear and coupled
//! terms, asymmetry biases. Control-path dynamics (delay, lag) and sensor biases are searched
//! separately (they are not aerodynamic terms); a wrong value of a term the model already has
//! is searched as a correction of that term.

use crate::model::{Coef, Monomial};

/// The sign physics expects for a term's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sign {
    /// No sign fixed by textbook physics.
    Any,
    /// The value must be negative (damping derivatives, Cm_alpha_dot).
    Negative,
    /// The value must be positive (Cl_r, CY_r, CL_q, CL_alpha_dot).
    Positive,
    /// The same sign as the model's value of another term of the same coefficient (propwash
    /// strengthens a control surface, it does not reverse it). No constraint if the model
    /// lacks that term.
    SameAs(&'static str),
}

/// One candidate effect: a term added to one coefficient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectSpec {
    /// Physical name ("pitch damping", "yawing-moment bias (asymmetry)", ...).
    pub name: &'static str,
    /// The coefficient the term is added to.
    pub coef: Coef,
    /// The term, as the aircraft file writes it.
    pub term: &'static str,
    /// The sign physics expects for its value.
    pub sign: Sign,
    /// Why the sign is what it is (shown when a candidate is rejected on physics).
    pub why: &'static str,
}

const fn e(
    name: &'static str,
    coef: Coef,
    term: &'static str,
    sign: Sign,
    why: &'static str,
) -> EffectSpec {
    EffectSpec {
        name,
        coef,
        term,
        sign,
        why,
    }
}

use Coef::*;
use Sign::*;

/// The candidate effects. Signs: Etkin & Reid, "Dynamics of Flight" ch. 5 (damping derivatives
/// negative; Cl_r positive, from the lift of the advancing wing; CY_r positive for a fin
/// behind the CG; CL_q and CL_alpha_dot positive and Cm_alpha_dot negative for a tail behind
/// the CG).
pub const EFFECTS: &[EffectSpec] = &[
    e(
        "pitch damping",
        Cm,
        "q_hat",
        Negative,
        "a tail behind the CG opposes pitch rate",
    ),
    e(
        "roll damping",
        Cl,
        "p_hat",
        Negative,
        "the down-going wing sees more incidence",
    ),
    e(
        "yaw damping",
        Cn,
        "r_hat",
        Negative,
        "the fin opposes yaw rate",
    ),
    e(
        "roll due to yaw rate",
        Cl,
        "r_hat",
        Positive,
        "the advancing wing lifts more",
    ),
    e(
        "yaw due to roll rate",
        Cn,
        "p_hat",
        Any,
        "sign depends on lift and fin",
    ),
    e(
        "side force due to roll rate",
        CY,
        "p_hat",
        Any,
        "sign depends on fin height",
    ),
    e(
        "side force due to yaw rate",
        CY,
        "r_hat",
        Positive,
        "a fin behind the CG",
    ),
    e(
        "lift due to pitch rate",
        CL,
        "q_hat",
        Positive,
        "a tail behind the CG",
    ),
    e(
        "unsteady downwash (pitch)",
        Cm,
        "alpha_dot_hat",
        Negative,
        "downwash lag at the tail",
    ),
    e(
        "unsteady downwash (lift)",
        CL,
        "alpha_dot_hat",
        Positive,
        "downwash lag at the tail",
    ),
    e(
        "propwash on the elevator",
        Cm,
        "de_sym*thr",
        SameAs("de_sym"),
        "propwash strengthens the elevator",
    ),
    e(
        "propwash on the rudder",
        Cn,
        "dr*thr",
        SameAs("dr"),
        "propwash strengthens the rudder",
    ),
    e(
        "propwash on the elevons (roll)",
        Cl,
        "de_asy*thr",
        SameAs("de_asy"),
        "propwash strengthens the elevons",
    ),
    e(
        "thrust-line pitching moment",
        Cm,
        "thr",
        Any,
        "depends on the thrust line",
    ),
    e(
        "lift due to thrust (propwash on the wing)",
        CL,
        "thr",
        Any,
        "depends on the layout",
    ),
    e("cubic lift curve", CL, "alpha^3", Any, "stall shape"),
    e("cubic pitching moment", Cm, "alpha^3", Any, "stall shape"),
    e(
        "dihedral effect varying with alpha",
        Cl,
        "alpha*beta",
        Any,
        "depends on the layout",
    ),
    e(
        "weathercock stability varying with alpha",
        Cn,
        "alpha*beta",
        Any,
        "depends on the layout",
    ),
    e(
        "side-force bias (asymmetry)",
        CY,
        "1",
        Any,
        "an asymmetry has no fixed sign",
    ),
    e(
        "rolling-moment bias (asymmetry)",
        Cl,
        "1",
        Any,
        "an asymmetry has no fixed sign",
    ),
    e(
        "yawing-moment bias (asymmetry)",
        Cn,
        "1",
        Any,
        "an asymmetry has no fixed sign",
    ),
];

impl EffectSpec {
    /// The term as a [`Monomial`] (the library's terms are valid, so this does not fail).
    pub fn monomial(&self) -> Monomial {
        Monomial::parse(self.term).expect("library terms are valid")
    }
}

/// The library entry of (coef, term), if it has one.
pub fn lookup(coef: Coef, term: &Monomial) -> Option<&'static EffectSpec> {
    EFFECTS
        .iter()
        .find(|e| e.coef == coef && &e.monomial() == term)
}

/// Classical names of the main stability and control derivatives, for corrections of terms
/// the model already has.
pub fn term_name(coef: Coef, term: &Monomial) -> String {
    if let Some(e) = lookup(coef, term) {
        return e.name.to_string();
    }
    let t = term.to_string();
    let known = match (coef, t.as_str()) {
        (CL, "alpha") => Some("lift-curve slope"),
        (CL, "1") => Some("zero-alpha lift"),
        (CD, "1") => Some("zero-lift drag"),
        (Cm, "alpha") => Some("pitch stiffness"),
        (Cm, "1") => Some("zero-alpha pitching moment"),
        (Cm, "de_sym") => Some("elevator effectiveness"),
        (CL, "de_sym") => Some("lift due to elevator"),
        (CY, "beta") => Some("side force due to sideslip"),
        (Cl, "beta") => Some("dihedral effect"),
        (Cn, "beta") => Some("weathercock stability"),
        (Cl, "de_asy") => Some("roll control effectiveness"),
        (Cn, "de_asy") => Some("adverse yaw of the elevons"),
        (Cn, "dr") => Some("rudder effectiveness"),
        (Cl, "dr") => Some("roll due to rudder"),
        (CY, "dr") => Some("side force due to rudder"),
        _ => None,
    };
    match known {
        Some(k) => k.to_string(),
        None => format!("{coef} {t} term"),
    }
}

/// Whether `value` has the sign physics expects for (coef, term) in `model_value_of` context;
/// Err carries the reason.
pub fn sign_ok(
    spec: Option<&EffectSpec>,
    value: f64,
    other: impl Fn(&str) -> Option<f64>,
) -> Result<(), String> {
    let Some(s) = spec else { return Ok(()) };
    let bad = match s.sign {
        Any => false,
        Negative => value > 0.0,
        Positive => value < 0.0,
        SameAs(t) => other(t).is_some_and(|o| o * value < 0.0),
    };
    if bad {
        let expected = match s.sign {
            Negative => "negative".to_string(),
            Positive => "positive".to_string(),
            SameAs(t) => format!("the sign of {} {t}", s.coef),
            Any => unreachable!(),
        };
        Err(format!(
            "value {value:.4} has the wrong sign: physics expects {expected} ({})",
            s.why
        ))
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_library_term_parses_and_is_unique() {
        for (i, a) in EFFECTS.iter().enumerate() {
            let m = a.monomial();
            for b in &EFFECTS[i + 1..] {
                assert!(
                    !(a.coef == b.coef && m == b.monomial()),
                    "{} and {} are the same term",
                    a.name,
                    b.name
                );
            }
        }
        assert!(EFFECTS.len() >= 22);
    }

    #[test]
    fn damping_must_be_negative_and_propwash_follows_the_surface() {
        let pd = lookup(Cm, &Monomial::parse("q_hat").unwrap());
        assert!(sign_ok(pd, -5.0, |_| None).is_ok());
        assert!(sign_ok(pd, 1.0, |_| None).is_err());
        let pw = lookup(Cm, &Monomial::parse("thr*de_sym").unwrap()).unwrap();
        assert_eq!(pw.name, "propwash on the elevator");
        assert!(sign_ok(Some(pw), -0.3, |t| (t == "de_sym").then_some(-0.6)).is_ok());
        assert!(sign_ok(Some(pw), 0.3, |t| (t == "de_sym").then_some(-0.6)).is_err());
        assert!(sign_ok(Some(pw), 0.3, |_| None).is_ok());
        assert_eq!(
            term_name(Cm, &Monomial::parse("de_sym").unwrap()),
            "elevator effectiveness"
        );
    }
}
