//! The aircraft file's data (conventions.md "Aircraft file (TOML), first version"), as typed
//! values, and its canonical TOML writer.

use super::term::{Coef, Monomial};
use nalgebra::Matrix3;
use std::fmt::Write as _;

pub const FORMAT: &str = "mavid-aircraft";
pub const VERSION: i64 = 1;

/// [geometry]: reference area S (m^2), span b (m), mean aerodynamic chord c (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    pub s: f64,
    pub b: f64,
    pub c: f64,
}

/// [mass]: mass (kg) and inertia about the CG in body axes (kg m^2); products are
/// Ixy = integral(x y dm), entering the tensor with a minus sign (thesis eqs. 3.16-3.24).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProps {
    pub m: f64,
    pub ixx: f64,
    pub iyy: f64,
    pub izz: f64,
    pub ixy: f64,
    pub ixz: f64,
    pub iyz: f64,
}

impl MassProps {
    /// The inertia tensor J (thesis eqs. 3.22-3.24: H = J omega).
    pub fn tensor(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.ixx, -self.ixy, -self.ixz, //
            -self.ixy, self.iyy, -self.iyz, //
            -self.ixz, -self.iyz, self.izz,
        )
    }
}

/// [propulsion]: T = thr (T0 + T1 V + T2 V^2), along body x through the CG.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Propulsion {
    pub t0: f64,
    pub t1: f64,
    pub t2: f64,
}

impl Propulsion {
    /// Thrust (N) at throttle `thr` and airspeed `v` (conventions.md).
    #[inline]
    pub fn thrust(&self, thr: f64, v: f64) -> f64 {
        thr * (self.t0 + v * (self.t1 + v * self.t2))
    }
}

/// [actuators]: each limit optional; absent means no limit, no delay, no lag.
///
/// `lag` is mavid's extension of the conventions' [actuators] block (which are silent about
/// it): the first-order time constant (s) with which the surface positions follow the
/// commands. The chain a command goes through is: delay, position limits, lag, rate limit
/// (see [`crate::dynamics::ActuatorModel`]); the lag acts on the surfaces, not on the
/// throttle. Absent or 0 means no lag.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Actuators {
    /// Elevator position limit, each side (rad).
    pub de_limit: Option<f64>,
    /// Rudder position limit (rad).
    pub dr_limit: Option<f64>,
    /// Surface rate limit (rad/s).
    pub rate_limit: Option<f64>,
    /// Pure delay of the surface commands (s).
    pub delay: Option<f64>,
    /// First-order lag time constant of the surface positions (s); mavid's extension.
    pub lag: Option<f64>,
}

/// One [[aero]] entry.
#[derive(Debug, Clone, PartialEq)]
pub struct AeroTerm {
    pub coef: Coef,
    pub term: Monomial,
    pub value: f64,
    pub sigma: Option<f64>,
    pub source: Option<String>,
}

/// One [[history]] record: how a revision was made.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HistoryEntry {
    pub revision: i64,
    pub time: String,
    pub command: String,
    pub inputs: Vec<String>,
    pub changes: Vec<String>,
}

/// A whole aircraft model.
#[derive(Debug, Clone, PartialEq)]
pub struct Aircraft {
    pub name: String,
    pub revision: i64,
    /// sha256 (hex) of the parent's canonical content; "" for a first revision.
    pub parent: String,
    pub geometry: Geometry,
    pub mass: MassProps,
    pub propulsion: Propulsion,
    pub actuators: Actuators,
    pub aero: Vec<AeroTerm>,
    pub history: Vec<HistoryEntry>,
}

impl Aircraft {
    /// Puts the terms in canonical order: by coefficient (CL, CD, CY, Cl, Cm, Cn), then by
    /// degree, then by regressor. Loading does this, so a model's identity does not depend on
    /// the order its file lists terms in.
    pub fn canonicalize(&mut self) {
        self.aero.sort_by(|a, b| {
            (a.coef, a.term.degree(), &a.term).cmp(&(b.coef, b.term.degree(), &b.term))
        });
    }

    /// Terms of one coefficient, in canonical order once loaded.
    pub fn terms_of(&self, coef: Coef) -> impl Iterator<Item = &AeroTerm> {
        self.aero.iter().filter(move |t| t.coef == coef)
    }

    /// The term (coef, term) if present.
    pub fn term(&self, coef: Coef, term: &Monomial) -> Option<&AeroTerm> {
        self.aero.iter().find(|t| t.coef == coef && &t.term == term)
    }

    /// The canonical TOML text: fixed key order, terms in canonical order,
    /// floats in shortest round-trip form. Hashes (`parent`) are taken of this text, so
    /// comments and layout of a hand-written file do not change a model's identity.
    pub fn to_toml(&self) -> String {
        let mut o = String::new();
        let q = |s: &str| toml::Value::String(s.to_string()).to_string();
        let _ = writeln!(o, "format = {}", q(FORMAT));
        let _ = writeln!(o, "version = {VERSION}");
        let _ = writeln!(o, "name = {}", q(&self.name));
        let _ = writeln!(o, "revision = {}", self.revision);
        let _ = writeln!(o, "parent = {}", q(&self.parent));
        let g = &self.geometry;
        let _ = writeln!(
            o,
            "\n[geometry]\nS = {}\nb = {}\nc = {}",
            f(g.s),
            f(g.b),
            f(g.c)
        );
        let m = &self.mass;
        let _ = writeln!(
            o,
            "\n[mass]\nm = {}\nIxx = {}\nIyy = {}\nIzz = {}\nIxy = {}\nIxz = {}\nIyz = {}",
            f(m.m),
            f(m.ixx),
            f(m.iyy),
            f(m.izz),
            f(m.ixy),
            f(m.ixz),
            f(m.iyz)
        );
        let p = &self.propulsion;
        let _ = writeln!(
            o,
            "\n[propulsion]\nT0 = {}\nT1 = {}\nT2 = {}",
            f(p.t0),
            f(p.t1),
            f(p.t2)
        );
        let a = &self.actuators;
        if a != &Actuators::default() {
            o.push_str("\n[actuators]\n");
            for (k, v) in [
                ("de_limit", a.de_limit),
                ("dr_limit", a.dr_limit),
                ("rate_limit", a.rate_limit),
                ("delay", a.delay),
                ("lag", a.lag),
            ] {
                if let Some(v) = v {
                    let _ = writeln!(o, "{k} = {}", f(v));
                }
            }
        }
        let mut sorted = self.clone();
        sorted.canonicalize();
        for coef in Coef::ALL {
            let mut first = true;
            for t in sorted.terms_of(coef) {
                if first {
                    o.push('\n');
                    first = false;
                }
                let _ = writeln!(
                    o,
                    "[[aero]]\ncoef = {}\nterm = {}\nvalue = {}",
                    q(coef.name()),
                    q(&t.term.to_string()),
                    f(t.value)
                );
                if let Some(s) = t.sigma {
                    let _ = writeln!(o, "sigma = {}", f(s));
                }
                if let Some(s) = &t.source {
                    let _ = writeln!(o, "source = {}", q(s));
                }
            }
        }
        for h in &self.history {
            let arr = |v: &[String]| {
                let items: Vec<String> = v.iter().map(|s| q(s)).collect();
                format!("[{}]", items.join(", "))
            };
            let _ = writeln!(
                o,
                "\n[[history]]\nrevision = {}\ntime = {}\ncommand = {}\ninputs = {}\nchanges = {}",
                h.revision,
                q(&h.time),
                q(&h.command),
                arr(&h.inputs),
                arr(&h.changes)
            );
        }
        o
    }
}

/// A float as TOML: shortest text that reads back to the same f64, always with '.' or 'e'.
fn f(v: f64) -> String {
    format!("{v:?}")
}
