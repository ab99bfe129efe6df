//! The linear models about a trim as state-space systems x_dot = A x + B u, y = C x + D u for
//! control-design tools: the full 12-state body-axis model with the air data as extra
//! outputs, and the decoupled longitudinal and lateral-directional models; written as JSON
//! (one object per model) or as a long CSV (`model,matrix,row,column,value`, which pandas
//! pivots and MATLAB's `readtable` reads) or a MAT file ([`to_mat`], through the MAT reader's own
//! format code in [`crate::ingest::mat::write`]).
//!
//! States, inputs and outputs are deviations from the trim, SI (m/s, rad/s, rad, m; inputs
//! rad, throttle 0..1). The full model's outputs are its 12 states and the airspeed V, angle of
//! attack alpha and sideslip beta, linearized about the trim in still air:
//! dV = (u du + v dv + w dw) / V, dalpha = (u dw - w du) / (u^2 + w^2),
//! dbeta = (dv - v dV / V) / (V cos beta).

use super::decoupled::Model;
use super::jacobian::{iy, Linear, INPUTS, NU, NY, STATES};
use nalgebra::DMatrix;
use serde::Serialize;

/// One linear system with the names of its states, inputs and outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// `full`, `longitudinal` or `lateral`.
    pub name: String,
    /// State names (rows and columns of A, columns of C).
    pub states: Vec<String>,
    /// Input names (columns of B and D).
    pub inputs: Vec<String>,
    /// Output names (rows of C and D).
    pub outputs: Vec<String>,
    /// State matrix.
    pub a: DMatrix<f64>,
    /// Input matrix.
    pub b: DMatrix<f64>,
    /// Output matrix.
    pub c: DMatrix<f64>,
    /// Feedthrough matrix.
    pub d: DMatrix<f64>,
}

/// Names of the air-data outputs the full model adds to its states.
pub const AIR_DATA_OUTPUTS: [&str; 3] = ["V", "alpha", "beta"];

/// The full 12-state model, outputs the states and V, alpha, beta (module docs).
pub fn full(lin: &Linear) -> StateSpace {
    let (u, v, w) = (lin.y0[iy::U], lin.y0[iy::V], lin.y0[iy::W]);
    let speed = (u * u + v * v + w * w).sqrt();
    let mut c = DMatrix::zeros(NY + 3, NY);
    for i in 0..NY {
        c[(i, i)] = 1.0;
    }
    let dv = [u / speed, v / speed, w / speed];
    for (k, x) in dv.iter().enumerate() {
        c[(NY, iy::U + k)] = *x;
    }
    let uw = u * u + w * w;
    c[(NY + 1, iy::U)] = -w / uw;
    c[(NY + 1, iy::W)] = u / uw;
    let cos_beta = (uw.sqrt() / speed).max(f64::MIN_POSITIVE);
    for (k, x) in dv.iter().enumerate() {
        c[(NY + 2, iy::U + k)] = -(v / speed) * x / (speed * cos_beta);
    }
    c[(NY + 2, iy::V)] += 1.0 / (speed * cos_beta);
    let mut outputs: Vec<String> = STATES.iter().map(|s| s.to_string()).collect();
    outputs.extend(AIR_DATA_OUTPUTS.iter().map(|s| s.to_string()));
    StateSpace {
        name: "full".into(),
        states: STATES.iter().map(|s| s.to_string()).collect(),
        inputs: INPUTS.iter().map(|s| s.to_string()).collect(),
        outputs,
        a: lin.a_dyn(),
        b: DMatrix::from_fn(NY, NU, |i, j| lin.b[(i, j)]),
        c,
        d: DMatrix::zeros(NY + 3, NU),
    }
}

/// A decoupled model with its states as outputs (C = I, D = 0).
pub fn decoupled(name: &str, m: &Model) -> StateSpace {
    let (n, k) = (m.states.len(), m.inputs.len());
    StateSpace {
        name: name.into(),
        states: m.states.clone(),
        inputs: m.inputs.clone(),
        outputs: m.states.clone(),
        a: m.a.clone(),
        b: m.b.clone(),
        c: DMatrix::identity(n, n),
        d: DMatrix::zeros(n, k),
    }
}

/// A system in JSON: names and the four matrices as arrays of rows.
#[derive(Debug, Clone, Serialize)]
pub struct StateSpaceJson {
    /// `full`, `longitudinal`, `lateral`.
    pub name: String,
    /// State names.
    pub states: Vec<String>,
    /// Input names.
    pub inputs: Vec<String>,
    /// Output names.
    pub outputs: Vec<String>,
    /// A, rows.
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    /// B, rows.
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    /// C, rows.
    #[serde(rename = "C")]
    pub c: Vec<Vec<f64>>,
    /// D, rows.
    #[serde(rename = "D")]
    pub d: Vec<Vec<f64>>,
}

/// A matrix of a system: its letter, entries, row names and column names.
pub type NamedMatrix<'a> = (&'static str, &'a DMatrix<f64>, &'a [String], &'a [String]);

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

impl StateSpace {
    /// The JSON form.
    pub fn to_json(&self) -> StateSpaceJson {
        StateSpaceJson {
            name: self.name.clone(),
            states: self.states.clone(),
            inputs: self.inputs.clone(),
            outputs: self.outputs.clone(),
            a: rows(&self.a),
            b: rows(&self.b),
            c: rows(&self.c),
            d: rows(&self.d),
        }
    }

    /// The four matrices with their row and column names, in the order A, B, C, D.
    pub fn matrices(&self) -> [NamedMatrix<'_>; 4] {
        [
            ("A", &self.a, &self.states, &self.states),
            ("B", &self.b, &self.states, &self.inputs),
            ("C", &self.c, &self.outputs, &self.states),
            ("D", &self.d, &self.outputs, &self.inputs),
        ]
    }

    /// Whether every entry is finite (an export never writes a non-finite number).
    pub fn is_finite(&self) -> bool {
        self.matrices()
            .iter()
            .all(|(_, m, _, _)| m.iter().all(|x| x.is_finite()))
    }
}

/// The systems as one long CSV: a header `model,matrix,row,column,value`, then one line per
/// entry (row and column by name), shortest round-trip numbers.
pub fn to_csv(systems: &[StateSpace]) -> String {
    let mut out = String::from("model,matrix,row,column,value\n");
    for s in systems {
        for (m, mat, rn, cn) in s.matrices() {
            for (i, r) in rn.iter().enumerate() {
                for (j, c) in cn.iter().enumerate() {
                    out.push_str(&format!("{},{m},{r},{c},{}\n", s.name, mat[(i, j)]));
                }
            }
        }
    }
    out
}

/// The systems as a MAT file (level 5, what MATLAB's `load` reads): one struct per system,
/// named after it (`full`, `longitudinal`, `lateral`), with fields `A`, `B`, `C`, `D` and the
/// cell arrays `states`, `inputs`, `outputs`; and a struct `trim` of the trim's scalars. In
/// MATLAB: `load lin.mat; sys = ss(full.A, full.B, full.C, full.D)`.
pub fn to_mat(
    systems: &[StateSpace],
    trim: &[(String, f64)],
    description: &str,
) -> Result<Vec<u8>, String> {
    use crate::ingest::mat::write::{matrix_value, names_value, struct_value};
    use crate::ingest::{MatValue, MatVar};
    let dense = |m: &DMatrix<f64>| {
        let rows: Vec<f64> = (0..m.nrows())
            .flat_map(|i| m.row(i).iter().copied().collect::<Vec<_>>())
            .collect();
        matrix_value(m.nrows(), m.ncols(), &rows)
    };
    let mut vars: Vec<MatVar> = systems
        .iter()
        .map(|s| {
            let mut fields: Vec<(String, MatValue)> = s
                .matrices()
                .iter()
                .map(|(k, m, _, _)| (k.to_string(), dense(m)))
                .collect();
            fields.push(("states".into(), names_value(&s.states)));
            fields.push(("inputs".into(), names_value(&s.inputs)));
            fields.push(("outputs".into(), names_value(&s.outputs)));
            MatVar {
                name: s.name.clone(),
                value: struct_value(fields),
            }
        })
        .collect();
    let scalars = trim
        .iter()
        .map(|(k, v)| (k.clone(), matrix_value(1, 1, &[*v])))
        .collect();
    vars.push(MatVar {
        name: "trim".into(),
        value: struct_value(scalars),
    });
    crate::ingest::mat::write::to_bytes(&vars, description)
}
