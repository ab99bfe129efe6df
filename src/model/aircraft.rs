//! The aircraft file's data (conventions.md "Aircraft file (TOML), first version"), as typed
//! values, and its canonical TOML writer.

use super::term::{Coef, Monomial};
use nalgebra::Matrix3;
use std::fmt::Write as _;

/// The `format` key every aircraft file carries.
pub const FORMAT: &str = "mavid-aircraft";
/// The file-format `version` mavid reads and writes (conventions.md: the first version).
pub const VERSION: i64 = 1;

/// `[geometry]`: reference area S (m^2), span b (m), mean aerodynamic chord c (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    /// Reference (wing) area S (m^2).
    pub s: f64,
    /// Wing span b (m), the reference length of Cl, Cn, p_hat and r_hat.
    pub b: f64,
    /// Mean aerodynamic chord c (m), the reference length of Cm, q_hat and alpha_dot_hat.
    pub c: f64,
}

/// `[mass]`: mass (kg) and inertia about the CG in body axes (kg m^2); products are
/// Ixy = integral(x y dm), entering the tensor with a minus sign (thesis eqs. 3.16-3.24).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProps {
    /// Mass (kg).
    pub m: f64,
    /// Roll moment of inertia Ixx = integral((y^2 + z^2) dm) (kg m^2).
    pub ixx: f64,
    /// Pitch moment of inertia Iyy (kg m^2).
    pub iyy: f64,
    /// Yaw moment of inertia Izz (kg m^2).
    pub izz: f64,
    /// Product of inertia Ixy = integral(x y dm) (kg m^2); -Ixy in the tensor.
    pub ixy: f64,
    /// Product of inertia Ixz = integral(x z dm) (kg m^2); -Ixz in the tensor.
    pub ixz: f64,
    /// Product of inertia Iyz = integral(y z dm) (kg m^2); -Iyz in the tensor.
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

/// `[propulsion]`: the thrust T = thr (T0 + T1 V + T2 V^2) (conventions.md) and, in mavid's
/// optional keys (absent = 0, which is the conventions' thrust along body x through the CG
/// with no moment), where it acts and what moments the propeller adds:
///
/// - the thrust line passes through (`thrust_x`, `thrust_y`, `thrust_z`) (m, body axes, from
///   the CG; a line 4.6 cm below the CG has `thrust_z = 0.046`) with the direction
///   d = (cos e cos y, cos e sin y, -sin e), e = `thrust_angle` (rad, nose up positive) and
///   y = `thrust_yaw` (rad, towards the right wing positive);
/// - the motor's reaction torque on the airframe, Q = `torque_per_thrust` T +
///   thr (Q0 + Q1 V + Q2 V^2) (N m), acts about d, signed about d: a propeller turning
///   right-handed about d (clockwise seen from behind) rolls a tractor airframe left, Q < 0;
/// - the rotor's angular momentum h = `rotor_inertia` Omega d (kg m^2/s) with the rotor
///   speed Omega = thr `rotor_speed` (rad/s at full throttle, signed about d) gives the
///   gyroscopic moment -omega x h.
///
/// [`crate::dynamics::Thruster`] turns this into the force and moment on the airframe.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Propulsion {
    /// Static thrust at full throttle T0 (N).
    pub t0: f64,
    /// Linear airspeed coefficient T1 (N s/m).
    pub t1: f64,
    /// Quadratic airspeed coefficient T2 (N s^2/m^2).
    pub t2: f64,
    /// A point of the thrust line from the CG, body axes (m): `thrust_x, thrust_y, thrust_z`.
    pub offset: [f64; 3],
    /// Thrust-line elevation above body x (rad, nose up positive): `thrust_angle`.
    pub angle: f64,
    /// Thrust-line azimuth from body x towards body y (rad): `thrust_yaw`.
    pub yaw: f64,
    /// Reaction torque per newton of thrust (m), about d: `torque_per_thrust`.
    pub torque_per_thrust: f64,
    /// Reaction torque polynomial thr (Q0 + Q1 V + Q2 V^2) (N m, N s, N s^2/m), about d.
    pub torque: [f64; 3],
    /// Polar moment of inertia of the rotor (propeller and motor rotor) about d (kg m^2).
    pub rotor_inertia: f64,
    /// Rotor speed at full throttle, signed about d (rad/s); Omega = thr rotor_speed.
    pub rotor_speed: f64,
}

/// The optional `[propulsion]` keys, in the canonical file's order.
pub const PROPULSION_OPTIONAL: [&str; 11] = [
    "thrust_x",
    "thrust_y",
    "thrust_z",
    "thrust_angle",
    "thrust_yaw",
    "torque_per_thrust",
    "Q0",
    "Q1",
    "Q2",
    "rotor_inertia",
    "rotor_speed",
];

impl Propulsion {
    /// The conventions' thrust polynomial alone: along body x through the CG, no moment.
    pub fn polynomial(t0: f64, t1: f64, t2: f64) -> Propulsion {
        Propulsion {
            t0,
            t1,
            t2,
            ..Propulsion::default()
        }
    }

    /// Thrust (N) at throttle `thr` and airspeed `v` (conventions.md).
    #[inline]
    pub fn thrust(&self, thr: f64, v: f64) -> f64 {
        thr * (self.t0 + v * (self.t1 + v * self.t2))
    }

    /// The optional keys' values, in [`PROPULSION_OPTIONAL`]'s order.
    pub fn optional(&self) -> [f64; 11] {
        let [x, y, z] = self.offset;
        let [q0, q1, q2] = self.torque;
        [
            x,
            y,
            z,
            self.angle,
            self.yaw,
            self.torque_per_thrust,
            q0,
            q1,
            q2,
            self.rotor_inertia,
            self.rotor_speed,
        ]
    }

    /// Sets the optional key `PROPULSION_OPTIONAL[k]` to `v`.
    pub fn set_optional(&mut self, k: usize, v: f64) {
        match k {
            0..=2 => self.offset[k] = v,
            3 => self.angle = v,
            4 => self.yaw = v,
            5 => self.torque_per_thrust = v,
            6..=8 => self.torque[k - 6] = v,
            9 => self.rotor_inertia = v,
            10 => self.rotor_speed = v,
            _ => panic!("no optional [propulsion] key {k}"),
        }
    }

    /// What makes the optional keys unusable, as (key, reason): a thrust line tilted 90 deg or
    /// more, a negative rotor inertia, a rotor inertia without a speed or the reverse.
    pub fn problems(&self) -> Vec<(&'static str, String)> {
        let mut out = Vec::new();
        for (key, v) in [("thrust_angle", self.angle), ("thrust_yaw", self.yaw)] {
            if v.abs() >= std::f64::consts::FRAC_PI_2 {
                out.push((
                    key,
                    format!("{v} rad is not between -pi/2 and pi/2 (the thrust line's tilt from body x, in radians)"),
                ));
            }
        }
        if self.rotor_inertia < 0.0 {
            let why = format!("must be zero or positive, got {}", self.rotor_inertia);
            out.push(("rotor_inertia", why));
        }
        if (self.rotor_inertia == 0.0) != (self.rotor_speed == 0.0) {
            let (set, missing) = if self.rotor_inertia != 0.0 {
                ("rotor_inertia", "rotor_speed")
            } else {
                ("rotor_speed", "rotor_inertia")
            };
            let why = format!("given without {missing}: the gyroscopic moment needs both");
            out.push((set, why));
        }
        out
    }

    /// Whether any optional key is set: the thrust then acts off the CG, tilted, or with
    /// moments.
    pub fn has_geometry(&self) -> bool {
        self.optional().iter().any(|&v| v != 0.0)
    }
}

/// `[actuators]`: each limit optional; absent means no limit, no delay, no lag.
///
/// `lag` is mavid's extension of the conventions. `[actuators]` block (which are silent about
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

/// One `[[aero]]` entry.
#[derive(Debug, Clone, PartialEq)]
pub struct AeroTerm {
    /// The coefficient the term adds to (CL, CD, CY, Cl, Cm, Cn).
    pub coef: Coef,
    /// The product of regressors the value multiplies ("1" for the constant term).
    pub term: Monomial,
    /// The derivative's value (per rad for angles and deflections; non-dimensional rates and
    /// thr are themselves dimensionless).
    pub value: f64,
    /// 1-sigma uncertainty of `value`, when the source gives one.
    pub sigma: Option<f64>,
    /// Provenance text: where the value came from (fit, Tornado, AVL, identification, ...).
    pub source: Option<String>,
}

/// One `[[history]]` record: how a revision was made.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HistoryEntry {
    /// The revision this record made.
    pub revision: i64,
    /// When, as ISO 8601 UTC ("2026-12-13T09:30:00Z").
    pub time: String,
    /// The mavid command that made it (build, identify, discover, ...).
    pub command: String,
    /// The files it read (manifest, flight logs, parent model).
    pub inputs: Vec<String>,
    /// What changed, one line each (terms added, removed, changed; other fields).
    pub changes: Vec<String>,
}

/// A whole aircraft model.
#[derive(Debug, Clone, PartialEq)]
pub struct Aircraft {
    /// The vehicle's name.
    pub name: String,
    /// Revision number: 1 for a first model, +1 for every model written from a parent.
    pub revision: i64,
    /// sha256 (hex) of the parent's canonical content; "" for a first revision.
    pub parent: String,
    /// `[geometry]`: reference area, span, chord.
    pub geometry: Geometry,
    /// `[mass]`: mass and inertias about the CG.
    pub mass: MassProps,
    /// `[propulsion]`: the thrust polynomial.
    pub propulsion: Propulsion,
    /// `[actuators]`: limits, rate limit, delay and lag; all absent when the file has none.
    pub actuators: Actuators,
    /// `[[aero]]`: the terms of the six coefficients, in canonical order once loaded.
    pub aero: Vec<AeroTerm>,
    /// `[[history]]`: how each revision was made, oldest first.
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
        // Optional keys only when set, so a model without them keeps its text and its hash.
        for (k, v) in PROPULSION_OPTIONAL.iter().zip(p.optional()) {
            if v != 0.0 {
                let _ = writeln!(o, "{k} = {}", f(v));
            }
        }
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
