//! Trim, linearization, modal analysis and mode checks as typed summaries with stable keys:
//! what `mavid trim`, `linearize`, `modes` and `check` print with `--json` and what the
//! pipeline writes to `trim.json` and `check.json`. SI, angles in radians, rates in rad/s.

use super::check::Row as CheckRow;
use super::decoupled::{Derivative, Model, Textbook};
use super::jacobian::{INPUTS, STATES};
use super::modes::{Analysis, Mode};
use super::trim::{Condition, Trim};
use super::Report;
use nalgebra::DMatrix;
use serde::Serialize;
use std::path::Path;

/// A matrix as rows.
pub fn matrix_rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// A trimmed (or closest) point: attitude, surfaces, throttle, rates and the condition.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TrimValues {
    /// Angle of attack (rad).
    pub alpha: f64,
    /// Pitch angle (rad).
    pub theta: f64,
    /// Symmetric elevon (rad).
    pub de_sym: f64,
    /// Throttle (0..1).
    pub thr: f64,
    /// Sideslip (rad).
    pub beta: f64,
    /// Bank angle (rad).
    pub phi: f64,
    /// Heading (rad).
    pub psi: f64,
    /// Asymmetric elevon (rad).
    pub de_asy: f64,
    /// Rudder (rad).
    pub dr: f64,
    /// Turn rate (rad/s).
    pub turn_rate: f64,
    /// Body roll rate (rad/s).
    pub p: f64,
    /// Body pitch rate (rad/s).
    pub q: f64,
    /// Body yaw rate (rad/s).
    pub r: f64,
    /// Airspeed (m/s).
    pub speed: f64,
    /// Altitude (m).
    pub altitude: f64,
    /// Flight-path angle (rad).
    pub gamma: f64,
    /// Largest equation residual (SI).
    pub residual: f64,
    /// Solver iterations.
    pub iterations: usize,
}

impl From<&Trim> for TrimValues {
    fn from(t: &Trim) -> TrimValues {
        let w = t.rates();
        TrimValues {
            alpha: t.alpha,
            theta: t.theta,
            de_sym: t.de_sym,
            thr: t.thr,
            beta: t.beta,
            phi: t.phi,
            psi: t.psi,
            de_asy: t.de_asy,
            dr: t.dr,
            turn_rate: t.turn_rate,
            p: w.x,
            q: w.y,
            r: w.z,
            speed: t.condition.speed,
            altitude: t.condition.altitude,
            gamma: t.condition.gamma,
            residual: t.residual,
            iterations: t.iterations,
        }
    }
}

/// What `mavid trim --json` prints when it trims.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TrimSummary {
    /// The trim.
    #[serde(flatten)]
    pub trim: TrimValues,
    /// Always true.
    pub converged: bool,
}

impl From<&Trim> for TrimSummary {
    fn from(t: &Trim) -> TrimSummary {
        TrimSummary {
            trim: t.into(),
            converged: true,
        }
    }
}

/// What `mavid trim --json` (and linearize, check) print when there is no trim.
#[derive(Debug, Clone, Serialize)]
pub struct TrimFailure<'a> {
    /// Always false.
    pub converged: bool,
    /// Why there is no trim.
    pub reasons: &'a [String],
    /// The closest point found.
    pub closest: TrimValues,
}

impl<'a> TrimFailure<'a> {
    /// The failure with these reasons and closest point.
    pub fn new(reasons: &'a [String], closest: &Trim) -> TrimFailure<'a> {
        TrimFailure {
            converged: false,
            reasons,
            closest: closest.into(),
        }
    }
}

/// The flight condition: speed (m/s), altitude (m), flight-path angle (rad).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ConditionSummary {
    /// Airspeed (m/s).
    pub speed: f64,
    /// Altitude (m).
    pub altitude: f64,
    /// Flight-path angle (rad).
    pub gamma: f64,
}

impl From<&Condition> for ConditionSummary {
    fn from(c: &Condition) -> ConditionSummary {
        ConditionSummary {
            speed: c.speed,
            altitude: c.altitude,
            gamma: c.gamma,
        }
    }
}

/// A decoupled model's textbook matrices.
#[derive(Debug, Clone, Serialize)]
pub struct TextbookMatrices {
    /// State matrix (rows).
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    /// Input matrix (rows).
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
}

/// A decoupled model: from the Jacobian, from the textbook derivatives, and its modes.
#[derive(Debug, Clone, Serialize)]
pub struct DecoupledSummary<'a> {
    /// State names.
    pub states: &'a [String],
    /// Input names.
    pub inputs: &'a [String],
    /// State matrix from the Jacobian (rows).
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    /// Input matrix from the Jacobian (rows).
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    /// The textbook model's matrices.
    pub textbook: TextbookMatrices,
    /// Its modes.
    pub modes: &'a [Mode],
}

fn decoupled<'a>(m: &'a Model, tb: &Model, modes: &'a Analysis) -> DecoupledSummary<'a> {
    DecoupledSummary {
        states: &m.states,
        inputs: &m.inputs,
        a: matrix_rows(&m.a),
        b: matrix_rows(&m.b),
        textbook: TextbookMatrices {
            a: matrix_rows(&tb.a),
            b: matrix_rows(&tb.b),
        },
        modes: &modes.modes,
    }
}

/// What `mavid linearize --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct LinearizeSummary<'a> {
    /// The aircraft file.
    pub aircraft: String,
    /// The trim linearized about.
    pub trim: TrimValues,
    /// The 12 states (u, v, w, p, q, r, phi, theta, psi, n, e, h).
    pub states: [&'static str; 12],
    /// The 4 inputs (de_sym, de_asy, dr, thr).
    pub inputs: [&'static str; 4],
    /// 12 x 12 state matrix (rows).
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    /// 12 x 4 input matrix (rows).
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    /// Richardson check of the Jacobian (relative).
    pub jacobian_check: f64,
    /// Difference steps per state and input.
    pub steps: Vec<f64>,
    /// Modes of the full model.
    pub modes: &'a [Mode],
    /// Axes of the decoupled models.
    pub axes: &'static str,
    /// Longitudinal model.
    pub longitudinal: DecoupledSummary<'a>,
    /// Lateral-directional model.
    pub lateral: DecoupledSummary<'a>,
    /// Dimensional derivatives, Jacobian and textbook.
    pub derivatives: &'a [Derivative],
}

/// The summary of a linearization `r` of the aircraft in `aircraft`, with its dimensional
/// derivatives and textbook models.
pub fn linearize_summary<'a>(
    aircraft: &Path,
    r: &'a Report,
    derivatives: &'a [Derivative],
    tb: &Textbook,
) -> LinearizeSummary<'a> {
    let full_b = DMatrix::from_fn(12, 4, |i, j| r.linear.b[(i, j)]);
    LinearizeSummary {
        aircraft: aircraft.display().to_string(),
        trim: (&r.trim).into(),
        states: STATES,
        inputs: INPUTS,
        a: matrix_rows(&r.linear.a_dyn()),
        b: matrix_rows(&full_b),
        jacobian_check: r.linear.check,
        steps: r.linear.steps.to_vec(),
        modes: &r.full.modes,
        axes: r.axes.name(),
        longitudinal: decoupled(&r.lon, &tb.lon, &r.lon_modes),
        lateral: decoupled(&r.lat, &tb.lat, &r.lat_modes),
        derivatives,
    }
}

/// What `mavid modes --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct ModesSummary<'a> {
    /// The matrix file.
    pub matrix: String,
    /// State names.
    pub states: &'a [String],
    /// The state matrix (rows).
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    /// Reference speed used for non-dimensional eigenvectors (m/s).
    pub v0: Option<f64>,
    /// The modes.
    pub modes: &'a [Mode],
}

/// The summary of the modal analysis `an` of `a` read from `matrix`.
pub fn modes_summary<'a>(matrix: &Path, a: &DMatrix<f64>, an: &'a Analysis) -> ModesSummary<'a> {
    ModesSummary {
        matrix: matrix.display().to_string(),
        states: &an.states,
        a: matrix_rows(a),
        v0: an.v0,
        modes: &an.modes,
    }
}

/// The result of checking against a spec: what the pipeline writes to `check.json`.
#[derive(Debug, Clone, Serialize)]
pub struct CheckResult<'a> {
    /// Every band holds.
    pub pass: bool,
    /// Each check.
    pub checks: &'a [CheckRow],
}

impl<'a> CheckResult<'a> {
    /// The result of these checks.
    pub fn new(checks: &'a [CheckRow]) -> CheckResult<'a> {
        CheckResult {
            pass: checks.iter().all(|r| r.pass),
            checks,
        }
    }
}

/// What `mavid check --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct CheckSummary<'a> {
    /// The aircraft file.
    pub aircraft: String,
    /// The spec file.
    pub spec: String,
    /// The condition checked at.
    pub condition: ConditionSummary,
    /// Pass and the checks.
    #[serde(flatten)]
    pub result: CheckResult<'a>,
}

/// The trim's figures in `trim.json`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TrimBrief {
    /// Angle of attack (rad).
    pub alpha: f64,
    /// Pitch angle (rad).
    pub theta: f64,
    /// Sideslip (rad).
    pub beta: f64,
    /// Bank angle (rad).
    pub phi: f64,
    /// Symmetric elevon (rad).
    pub de_sym: f64,
    /// Asymmetric elevon (rad).
    pub de_asy: f64,
    /// Rudder (rad).
    pub dr: f64,
    /// Throttle (0..1).
    pub thr: f64,
    /// Largest equation residual (SI).
    pub residual: f64,
}

impl From<&Trim> for TrimBrief {
    fn from(t: &Trim) -> TrimBrief {
        TrimBrief {
            alpha: t.alpha,
            theta: t.theta,
            beta: t.beta,
            phi: t.phi,
            de_sym: t.de_sym,
            de_asy: t.de_asy,
            dr: t.dr,
            thr: t.thr,
            residual: t.residual,
        }
    }
}

/// The pipeline's `trim.json`: the condition, the trim and the modes of the full and decoupled
/// models.
#[derive(Debug, Clone, Serialize)]
pub struct AnalysisSummary<'a> {
    /// The condition trimmed at.
    pub condition: ConditionSummary,
    /// The trim.
    pub trim: TrimBrief,
    /// Modes of the full model.
    pub modes: &'a [Mode],
    /// Modes of the longitudinal model.
    pub longitudinal: &'a [Mode],
    /// Modes of the lateral-directional model.
    pub lateral: &'a [Mode],
}

/// The summary of an analysis for `trim.json`.
pub fn analysis_summary(r: &Report) -> AnalysisSummary<'_> {
    let t = &r.trim;
    AnalysisSummary {
        condition: (&t.condition).into(),
        trim: TrimBrief::from(t),
        modes: &r.full.modes,
        longitudinal: &r.lon_modes.modes,
        lateral: &r.lat_modes.modes,
    }
}
