//! What the aerodynamic importers (Tornado, AVL) produce: derivatives already converted to
//! mavid's terms (body axes x fwd, y right, z down; CL and CD in stability axes; rates
//! non-dimensional; per radian), with the field each came from.

use crate::model::{Coef, Monomial};

/// One imported term.
#[derive(Debug, Clone, PartialEq)]
pub struct Derivative {
    /// The coefficient the term belongs to (CL .. Cn, in mavid's axes and signs).
    pub coef: Coef,
    /// The term's regressors ("1" for a constant, "alpha", "q_hat", "de_sym").
    pub term: Monomial,
    /// The value in mavid's units: per radian for angles and controls, per non-dimensional
    /// rate for p_hat, q_hat, r_hat.
    pub value: f64,
    /// The field it came from, as the tool names it ("Cm_Q", "Clb", "CLd01").
    pub field: String,
}

/// A tool's reference values (lengths in the tool's units, as written).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Reference {
    /// Reference area (Tornado "Reference area", AVL `Sref`), when the file gives it.
    pub s: Option<f64>,
    /// Reference span (Tornado "Reference span", AVL `Bref`).
    pub b: Option<f64>,
    /// Reference chord (Tornado "Mean Aero Chord", AVL `Cref`).
    pub c: Option<f64>,
    /// Moment reference point in the tool's geometry frame (AVL `Xref, Yref, Zref`, x aft,
    /// y right, z up); None when the file does not give it (Tornado's texport).
    pub point: Option<[f64; 3]>,
    /// Angle of attack of the run (rad; 0 when a Tornado file omits it).
    pub alpha: f64,
    /// Sideslip of the run (rad; 0 when a Tornado file omits it).
    pub beta: f64,
    /// Airspeed of the run (Tornado "Airspeed"; AVL's `.st` file has none).
    pub v: Option<f64>,
}

/// A set of derivatives from one file.
#[derive(Debug, Clone, Default)]
pub struct DerivativeSet {
    /// The file the derivatives were read from, as given.
    pub file: String,
    /// The tool's reference geometry and run state.
    pub reference: Reference,
    /// The imported terms, converted to mavid's axes and units.
    pub derivatives: Vec<Derivative>,
    /// Control-derivative columns that no manifest mapping claimed: Tornado's by column
    /// number (`#2`), AVL's by suffix and name (`d02 (aileron)`).
    pub controls: Vec<String>,
    /// Fields the file gives as NaN (not given).
    pub nan_fields: Vec<String>,
    /// Terms a file of its kind gives but this one does not (a field the tool's layout leaves
    /// out, a block the tool writes wrongly, a NaN): reported, never taken as 0.
    pub absent: Vec<Absent>,
    /// What the import did that a reader should know (dropped blocks, unmapped controls,
    /// rotations to body axes, moment transfer to the CG).
    pub notes: Vec<String>,
}

/// A term the file should give and does not.
#[derive(Debug, Clone, PartialEq)]
pub struct Absent {
    /// The coefficient.
    pub coef: Coef,
    /// The term.
    pub term: Monomial,
    /// The tool's name for the missing field ("CDa", "Cm_Q").
    pub field: String,
    /// Why it is not there.
    pub reason: String,
}

impl DerivativeSet {
    /// Records `coef term` (the tool's `field`) as absent from the file, for `reason`.
    pub fn mark_absent(&mut self, coef: Coef, term: Monomial, field: &str, reason: &str) {
        self.absent.push(Absent {
            coef,
            term,
            field: field.to_string(),
            reason: reason.to_string(),
        });
    }

    /// The imported derivative of `coef` with respect to `term`, if the file gave one.
    pub fn get(&self, coef: Coef, term: &Monomial) -> Option<&Derivative> {
        self.derivatives
            .iter()
            .find(|d| d.coef == coef && &d.term == term)
    }
}

/// How a tool's control column maps onto mavid's controls.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlMap {
    /// The tool's name or number for the control ("elevator", "d01", "1").
    pub key: String,
    /// The mavid control the column is a derivative with respect to (de_sym, de_asy or dr).
    pub to: crate::model::Regressor,
    /// Multiplies the derivative (e.g. -1 when the tool's positive deflection is mavid's
    /// negative).
    pub sign: f64,
}

/// Units of derivatives with respect to angles, declared per source, never guessed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AngleUnit {
    /// Per radian (Tornado's own unit).
    PerRad,
    /// Per degree (AVL's control derivatives, per degree of its deflection variable).
    PerDeg,
}

impl AngleUnit {
    /// The unit as a manifest writes it: `per_rad`, `1/rad`, `rad` or `per_deg`, `1/deg`,
    /// `deg`; None for anything else.
    pub fn parse(s: &str) -> Option<AngleUnit> {
        match s {
            "per_rad" | "1/rad" | "rad" => Some(AngleUnit::PerRad),
            "per_deg" | "1/deg" | "deg" => Some(AngleUnit::PerDeg),
            _ => None,
        }
    }
    /// Factor that turns a derivative in this unit into per radian.
    pub fn to_per_rad(self) -> f64 {
        match self {
            AngleUnit::PerRad => 1.0,
            AngleUnit::PerDeg => crate::DEG_PER_RAD,
        }
    }
}

/// Moves moment derivatives from the tool's reference point to the CG (small-angle forms):
/// with d = reference point - CG in body axes,
/// Cm += (d_x CL - d_z CD) / c, Cn += d_x CY / b, Cl -= d_z CY / b, term by term.
pub fn transfer_to_cg(set: &mut DerivativeSet, d: [f64; 3], b: f64, c: f64) {
    if d == [0.0; 3] {
        return;
    }
    let snapshot = set.derivatives.clone();
    let find = |coef: Coef, term: &Monomial| {
        snapshot
            .iter()
            .find(|x| x.coef == coef && &x.term == term)
            .map_or(0.0, |x| x.value)
    };
    let mut added: Vec<Derivative> = Vec::new();
    let mut terms: Vec<Monomial> = snapshot.iter().map(|x| x.term.clone()).collect();
    terms.sort();
    terms.dedup();
    for t in terms {
        let (cl, cd, cy) = (find(Coef::CL, &t), find(Coef::CD, &t), find(Coef::CY, &t));
        for (coef, delta) in [
            (Coef::Cm, (d[0] * cl - d[2] * cd) / c),
            (Coef::Cn, d[0] * cy / b),
            (Coef::Cl, -d[2] * cy / b),
        ] {
            if delta == 0.0 {
                continue;
            }
            match set
                .derivatives
                .iter_mut()
                .find(|x| x.coef == coef && x.term == t)
            {
                Some(x) => x.value += delta,
                None => added.push(Derivative {
                    coef,
                    term: t.clone(),
                    value: delta,
                    field: format!("moment transfer of {t} terms"),
                }),
            }
        }
    }
    set.derivatives.extend(added);
    set.notes.push(format!(
        "moment derivatives moved from the reference point to the CG (d = [{:.4}, {:.4}, {:.4}] in body axes)",
        d[0], d[1], d[2]
    ));
}
