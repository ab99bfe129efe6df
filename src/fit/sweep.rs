//! Fitting wind-tunnel sweeps: per coefficient, a polynomial in alpha whose order the data
//! selects, linear terms in every other condition that varies, alpha products where they are
//! significant; standard errors, fit statistics and anomaly flags in words.

use super::ls::{self, Bound, Columns, LsError, Solution};
use super::stats;
use crate::ingest::Table;
use crate::model::{Coef, Monomial, Regressor};
use std::path::PathBuf;

/// Sweep conditions (CSV columns; `NAME_deg` for degrees). V (m/s) is reported when it varies
/// but is not a regressor of the aircraft model.
pub const CONDITIONS: [&str; 6] = ["alpha", "beta", "de_sym", "de_asy", "dr", "V"];
const ALPHA: usize = 0;
const V: usize = 5;

fn regressor_of(cond: usize) -> Option<Regressor> {
    match cond {
        0 => Some(Regressor::Alpha),
        1 => Some(Regressor::Beta),
        2 => Some(Regressor::DeSym),
        3 => Some(Regressor::DeAsy),
        4 => Some(Regressor::Dr),
        _ => None,
    }
}

/// One measured point.
#[derive(Debug, Clone)]
pub struct Point {
    /// The conditions in [`CONDITIONS`] order: alpha, beta, de_sym, de_asy, dr (rad; 0 where
    /// the file lacks the column) and V (m/s; NaN where the file lacks it).
    pub cond: [f64; 6],
    /// Coefficients indexed by [`Coef::index`]; NaN where the file has none.
    pub coef: [f64; 6],
    /// Index of the point's file in [`SweepData::files`].
    pub file: usize,
    /// 1-based line of the point in its file (the header is line 1).
    pub line: usize,
}

/// All points of one or more sweep files.
#[derive(Debug, Clone)]
pub struct SweepData {
    /// The sweep files, in the order given.
    pub files: Vec<PathBuf>,
    /// Every data row of every file, in file order.
    pub points: Vec<Point>,
    /// What was assumed while reading (absent columns taken as zero, ...).
    pub notes: Vec<String>,
}

/// Why sweeps cannot be read or fitted.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// A sweep CSV is unreadable, has a field that is not a number, or both `NAME` and
    /// `NAME_deg`.
    #[error(transparent)]
    Table(#[from] crate::ingest::TableError),
    /// A sweep file without any coefficient column.
    #[error("{file}: no coefficient column (expected any of CL, CD, CY, Cl, Cm, Cn); the file has: {present}")]
    NoCoefficient {
        /// The file as given.
        file: String,
        /// Its columns, comma-separated.
        present: String,
    },
    /// A condition value that is empty or not finite.
    #[error("{file}: line {line}, column \"{column}\": empty or not finite")]
    BadCondition {
        /// The file as given.
        file: String,
        /// 1-based file line.
        line: usize,
        /// The column as the header writes it (`alpha_deg`, or `de_l/de_r` for a derived
        /// de_sym, de_asy).
        column: String,
    },
    /// A sweep file with a header and no rows.
    #[error("{file}: no data rows")]
    Empty {
        /// The file as given.
        file: String,
    },
    /// The least-squares fit of one coefficient failed (too few points, collinear terms, the
    /// constrained QP).
    #[error("{coef}: {source}")]
    Ls {
        /// The coefficient being fitted.
        coef: Coef,
        /// The solver's error.
        #[source]
        source: LsError,
    },
    /// A `--constrain` text that does not parse.
    #[error("constraint \"{text}\": {why}")]
    Constraint {
        /// The constraint as given.
        text: String,
        /// What is wrong with it.
        why: String,
    },
}

impl SweepData {
    /// Reads sweep CSVs. A condition column a file lacks is taken as 0 throughout that file
    /// (and said so in `notes`); `de_l`/`de_r` columns are turned into de_sym/de_asy.
    pub fn read(paths: &[PathBuf]) -> Result<SweepData, FitError> {
        let mut points = Vec::new();
        let mut notes = Vec::new();
        for (fi, path) in paths.iter().enumerate() {
            let t = Table::read_csv(path)?;
            let file = path.display().to_string();
            if t.is_empty() {
                return Err(FitError::Empty { file });
            }
            if !Coef::ALL.iter().any(|c| t.has(c.name())) {
                return Err(FitError::NoCoefficient {
                    file,
                    present: t.names().join(", "),
                });
            }
            let derived = |name: &str| -> Option<Vec<f64>> {
                let (l, r) = (t.get("de_l")?, t.get("de_r")?);
                let s = if name == "de_sym" { 1.0 } else { -1.0 };
                Some(l.iter().zip(r).map(|(a, b)| 0.5 * (a + s * b)).collect())
            };
            let mut cols: Vec<Vec<f64>> = Vec::new();
            let mut missing = Vec::new();
            for (k, name) in CONDITIONS.iter().enumerate() {
                let c = match t.get(name) {
                    Some(c) => c.to_vec(),
                    None => match (k == 2 || k == 3).then(|| derived(name)).flatten() {
                        Some(c) => c,
                        None => {
                            if k != V {
                                missing.push(*name);
                            }
                            vec![if k == V { f64::NAN } else { 0.0 }; t.len()]
                        }
                    },
                };
                if k != V || t.has("V") {
                    if let Some(i) = c.iter().position(|v| !v.is_finite()) {
                        let header = crate::ingest::table::read_text(path)
                            .ok()
                            .and_then(|s| s.lines().next().map(str::to_string))
                            .unwrap_or_default();
                        let deg = format!("{name}_deg");
                        let column = if header.split(',').any(|h| h.trim() == deg) {
                            deg
                        } else if t.has(name) {
                            name.to_string()
                        } else {
                            "de_l/de_r".to_string()
                        };
                        return Err(FitError::BadCondition {
                            file,
                            line: i + 2,
                            column,
                        });
                    }
                }
                cols.push(c);
            }
            if !missing.is_empty() {
                notes.push(format!(
                    "{file}: no {} column: taken as 0 in all {} rows",
                    missing.join(", "),
                    t.len()
                ));
            }
            for c in Coef::ALL {
                if let Some(v) = t.get(c.name()) {
                    let gaps: Vec<String> = v
                        .iter()
                        .enumerate()
                        .filter(|(_, x)| !x.is_finite())
                        .map(|(i, _)| (i + 2).to_string())
                        .collect();
                    if !gaps.is_empty() {
                        notes.push(format!(
                            "{file}: {c} missing in {} row(s) (lines {}{}): those rows are left out of the {c} fit",
                            gaps.len(),
                            gaps.iter().take(5).cloned().collect::<Vec<_>>().join(", "),
                            if gaps.len() > 5 { ", ..." } else { "" }
                        ));
                    }
                }
            }
            for i in 0..t.len() {
                let mut cond = [0.0; 6];
                for k in 0..6 {
                    cond[k] = cols[k][i];
                }
                let mut coef = [f64::NAN; 6];
                for c in Coef::ALL {
                    if let Some(v) = t.get(c.name()) {
                        coef[c.index()] = v[i];
                    }
                }
                points.push(Point {
                    cond,
                    coef,
                    file: fi,
                    line: i + 2,
                });
            }
        }
        Ok(SweepData {
            files: paths.to_vec(),
            points,
            notes,
        })
    }

    /// Coefficients present in at least one point.
    pub fn coefficients(&self) -> Vec<Coef> {
        Coef::ALL
            .into_iter()
            .filter(|c| self.points.iter().any(|p| p.coef[c.index()].is_finite()))
            .collect()
    }
}

/// A sign or bound constraint on one term of one coefficient: "Cm:alpha<=0".
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    /// The coefficient whose fit is constrained.
    pub coef: Coef,
    /// The term whose value is bounded.
    pub term: Monomial,
    /// True for `<=` (an upper bound), false for `>=`.
    pub upper: bool,
    /// The bound (per radian, as the fitted values).
    pub value: f64,
    /// The constraint as written, for messages.
    pub text: String,
}

impl Constraint {
    /// Parses `COEF:TERM<=VALUE` or `COEF:TERM>=VALUE` (`Cm:alpha<=0`); errors naming the
    /// text on an unknown coefficient, a malformed term, no `<=`/`>=`, or a bound that is not
    /// a finite number.
    pub fn parse(s: &str) -> Result<Constraint, FitError> {
        let bad = |why: &str| FitError::Constraint {
            text: s.to_string(),
            why: why.to_string(),
        };
        let (c, rest) = s.split_once(':').ok_or_else(|| {
            bad("expected COEF:TERM<=VALUE or COEF:TERM>=VALUE, e.g. Cm:alpha<=0")
        })?;
        let coef = Coef::parse(c.trim())
            .ok_or_else(|| bad("unknown coefficient (known: CL, CD, CY, Cl, Cm, Cn)"))?;
        let (term, value, upper) = if let Some((t, v)) = rest.split_once("<=") {
            (t, v, true)
        } else if let Some((t, v)) = rest.split_once(">=") {
            (t, v, false)
        } else {
            return Err(bad("no <= or >= in it"));
        };
        let term = Monomial::parse(term).map_err(|e| bad(&e.to_string()))?;
        let value: f64 = value
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| bad("the bound is not a number"))?;
        Ok(Constraint {
            coef,
            term,
            upper,
            value,
            text: s.to_string(),
        })
    }
}

/// Fit options.
#[derive(Debug, Clone)]
pub struct FitOptions {
    /// Highest alpha order tried (at most 4).
    pub max_order: usize,
    /// Significance level of the F-tests (order selection and alpha products).
    pub level: f64,
    /// Huber IRLS instead of plain least squares.
    pub robust: bool,
    /// Bounds on terms (`--constrain`), applied to the final fit by a QP.
    pub constraints: Vec<Constraint>,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            max_order: 4,
            level: 0.01,
            robust: false,
            constraints: Vec::new(),
        }
    }
}

/// One fitted term (per radian; V terms per m/s).
#[derive(Debug, Clone, PartialEq)]
pub struct FitTerm {
    /// conventions.md term name ("1", "alpha^2", "alpha*de_sym"); "V" for an airspeed term.
    pub name: String,
    /// The model term; None for "V" (not a regressor of the aircraft model).
    pub term: Option<Monomial>,
    /// Fitted value (per radian of each angle factor; per m/s for "V").
    pub value: f64,
    /// 1-sigma standard error (from s^2 (X'WX)^-1; the unconstrained one for a term held at a
    /// bound).
    pub sigma: f64,
    /// t statistic value / sigma (infinite when sigma is 0).
    pub t: f64,
    /// The term is held at a `--constrain` bound.
    pub at_bound: bool,
}

/// The fit of one coefficient.
#[derive(Debug, Clone)]
pub struct CoefFit {
    /// The coefficient fitted.
    pub coef: Coef,
    /// The polynomial order in alpha the F-tests chose (0 to 4).
    pub order: usize,
    /// Why that order, in words: the F-tests of the dropped and kept powers, and whether PSE
    /// agrees.
    pub order_reason: String,
    /// (order, PSE) for every order tried.
    pub pse: Vec<(usize, f64)>,
    /// The terms of the final fit: constant, alpha powers, linear terms in the other
    /// conditions that vary, significant alpha products.
    pub terms: Vec<FitTerm>,
    /// Coefficient of determination 1 - RSS / TSS of the final fit (NaN when the data do not
    /// vary).
    pub r2: f64,
    /// Root mean square residual (unweighted), in the coefficient's units.
    pub rms: f64,
    /// 2-norm condition number of the unscaled design matrix.
    pub cond: f64,
    /// Number of points with this coefficient.
    pub n: usize,
    /// Fitted by Huber IRLS ([`FitOptions::robust`]).
    pub robust: bool,
    /// What the data show that the fit cannot fix, in words: a lateral coefficient away from
    /// zero at the symmetric points (beta = de_asy = dr = 0), structured residuals (runs
    /// test), terms resting on fewer than three settings.
    pub anomalies: Vec<String>,
    /// What the fit did: alpha products kept or refused, bounds applied, a varying V.
    pub notes: Vec<String>,
}

#[derive(Clone)]
enum Col {
    One,
    AlphaPow(u32),
    Lin(usize),
    AlphaTimes(usize),
}

impl Col {
    fn name(&self) -> String {
        self.term()
            .map(|m| m.to_string())
            .unwrap_or_else(|| "V".into())
    }
    fn term(&self) -> Option<Monomial> {
        match self {
            Col::One => Some(Monomial::constant()),
            Col::AlphaPow(k) => Some(Monomial::of(&[(Regressor::Alpha, *k)])),
            Col::Lin(c) => regressor_of(*c).map(|r| Monomial::of(&[(r, 1)])),
            Col::AlphaTimes(c) => {
                regressor_of(*c).map(|r| Monomial::of(&[(Regressor::Alpha, 1), (r, 1)]))
            }
        }
    }
    fn eval(&self, p: &Point) -> f64 {
        match self {
            Col::One => 1.0,
            Col::AlphaPow(k) => p.cond[ALPHA].powi(*k as i32),
            Col::Lin(c) => p.cond[*c],
            Col::AlphaTimes(c) => p.cond[ALPHA] * p.cond[*c],
        }
    }
}

fn distinct(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut d: Vec<f64> = v.collect();
    d.sort_by(f64::total_cmp);
    d.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * (1.0 + b.abs()));
    d
}

fn fmt_p(p: f64) -> String {
    if p < 1e-12 {
        "p < 1e-12".into()
    } else if p < 1e-3 {
        format!("p = {p:.1e}")
    } else {
        format!("p = {p:.3}")
    }
}

fn cond_value_text(c: usize, v: f64) -> String {
    if c == V {
        format!("{v:.4} m/s")
    } else {
        let d = v.to_degrees();
        format!("{} deg", (d * 1e4).round() / 1e4)
    }
}

struct Model<'a> {
    pts: &'a [&'a Point],
    y: Vec<f64>,
    robust: bool,
}

impl Model<'_> {
    fn columns(&self, cols: &[Col]) -> Columns {
        cols.iter()
            .map(|c| self.pts.iter().map(|p| c.eval(p)).collect())
            .collect()
    }
    fn solve(&self, cols: &[Col]) -> Result<Solution, LsError> {
        let x = self.columns(cols);
        if self.robust {
            ls::huber(&x, &self.y)
        } else {
            ls::wls(&x, &self.y, &vec![1.0; self.y.len()])
        }
    }
}

/// Partial F-test of the bigger model (`big`, `pb` terms) against the smaller (`small`).
fn f_test(small: &Solution, big: &Solution, extra: usize, n: usize, pb: usize) -> (f64, f64) {
    let dof = (n - pb) as f64;
    let f = ((small.rss - big.rss).max(0.0) / extra as f64) / (big.rss / dof);
    let f = if f.is_finite() { f } else { f64::INFINITY };
    (f, stats::f_sf(f, extra as f64, dof))
}

/// The columns of a fit: the constant, alpha^1..alpha^k, a linear term in every varying
/// condition, and the extra (alpha-product) columns.
struct Design {
    lin: Vec<Col>,
}

impl Design {
    fn build(&self, k: u32, extra: &[Col]) -> Vec<Col> {
        let mut v = vec![Col::One];
        v.extend((1..=k).map(Col::AlphaPow));
        v.extend(self.lin.iter().cloned());
        v.extend(extra.iter().cloned());
        v
    }
}

/// Why the order is what it is: the backward F-tests, the orders not tried, and whether PSE
/// agrees.
#[allow(clippy::too_many_arguments)]
fn order_reason(
    order: u32,
    kmax: u32,
    alpha_values: &[f64],
    n: usize,
    dropped: &[String],
    kept: &str,
    pse: &[(usize, f64)],
    pse_best: usize,
    opt: &FitOptions,
) -> String {
    if alpha_values.len() < 2 {
        return format!(
            "order 0: alpha takes one value ({}) in the {n} points, so no alpha terms",
            cond_value_text(ALPHA, alpha_values.first().copied().unwrap_or(0.0))
        );
    }
    let mut r = format!("order {order} by backward F-tests at level {}: ", opt.level);
    if !dropped.is_empty() {
        r.push_str(&format!("dropped {}", dropped.join(", ")));
        if !kept.is_empty() {
            r.push_str("; ");
        }
    }
    if !kept.is_empty() {
        r.push_str(kept);
    } else if order == 0 {
        r.push_str("; no alpha term is significant");
    }
    if kmax < opt.max_order.min(4) as u32 {
        r.push_str(&format!(
            "; orders above {kmax} not tried ({} distinct alpha values, {n} points)",
            alpha_values.len()
        ));
    }
    if pse_best as u32 == order {
        r.push_str(&format!("; PSE agrees (smallest at order {pse_best})"));
    } else {
        r.push_str(&format!(
            "; PSE would choose order {pse_best} (PSE {:.4e} vs {:.4e})",
            pse[pse_best].1, pse[order as usize].1
        ));
    }
    r
}

/// The polynomial order in alpha: every order up to `kmax` fitted, the top power dropped while
/// its partial F-test is not significant. Returns (order, the reason, PSE per order).
fn choose_order(
    sols: &[Solution],
    design: &Design,
    kmax: u32,
    alpha_values: &[f64],
    n: usize,
    opt: &FitOptions,
) -> (u32, String, Vec<(usize, f64)>) {
    // PSE (Klein & Morelli, eq. 5.92): mean square fit error + sigma_max^2 p / n. For
    // sigma_max^2 they suggest the data variance about the mean; with several conditions in one
    // sweep that swamps the alpha terms, so mavid uses the residual variance of the largest
    // model (which makes PSE a scaled Mallows Cp). The F-tests decide; PSE is shown alongside.
    let top = &sols[kmax as usize];
    let s2max = top.rss / (n - design.build(kmax, &[]).len()) as f64;
    let pse: Vec<(usize, f64)> = (0..=kmax)
        .map(|k| {
            let p = design.build(k, &[]).len() as f64;
            (
                k as usize,
                sols[k as usize].rss / n as f64 + s2max * p / n as f64,
            )
        })
        .collect();
    let pse_best = pse
        .iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0, |x| x.0);
    let mut order = kmax;
    let mut dropped = Vec::new();
    let mut kept = String::new();
    while order > 0 {
        let pb = design.build(order, &[]).len();
        let (f, p) = f_test(&sols[order as usize - 1], &sols[order as usize], 1, n, pb);
        if p < opt.level {
            kept = format!("alpha^{order} is significant (F = {f:.4}, {})", fmt_p(p));
            break;
        }
        dropped.push(format!("alpha^{order} (F = {f:.3}, {})", fmt_p(p)));
        order -= 1;
    }
    let reason = order_reason(
        order,
        kmax,
        alpha_values,
        n,
        &dropped,
        &kept,
        &pse,
        pse_best,
        opt,
    );
    (order, reason, pse)
}

/// Alpha products with the other varying conditions, each kept where its partial F-test is
/// significant. Returns the kept product columns and the fit with them.
#[allow(clippy::too_many_arguments)]
fn alpha_products(
    model: &Model,
    design: &Design,
    order: u32,
    varying: &[usize],
    mut current: Solution,
    n: usize,
    opt: &FitOptions,
    notes: &mut Vec<String>,
) -> (Vec<Col>, Solution) {
    let mut products: Vec<Col> = Vec::new();
    if order == 0 {
        return (products, current);
    }
    for &c in varying.iter().filter(|&&c| c != V) {
        let mut trial = products.clone();
        trial.push(Col::AlphaTimes(c));
        let cols = design.build(order, &trial);
        if n < cols.len() + 2 {
            continue;
        }
        let name = Col::AlphaTimes(c).name();
        match model.solve(&cols) {
            Ok(s) => {
                let (f, p) = f_test(&current, &s, 1, n, cols.len());
                if p < opt.level {
                    notes.push(format!("{name} kept (F = {f:.3}, {})", fmt_p(p)));
                    products = trial;
                    current = s;
                } else {
                    notes.push(format!(
                        "{name} tried, not significant (F = {f:.3}, {})",
                        fmt_p(p)
                    ));
                }
            }
            Err(_) => notes.push(format!(
                "{name} cannot be separated from the other terms in this data"
            )),
        }
    }
    (products, current)
}

/// The `--constrain` bounds that apply to this coefficient's columns (the others said so).
fn bounds_of(coef: Coef, cols: &[Col], opt: &FitOptions, notes: &mut Vec<String>) -> Vec<Bound> {
    let mut bounds = Vec::new();
    for c in opt.constraints.iter().filter(|c| c.coef == coef) {
        match cols
            .iter()
            .position(|col| col.term().as_ref() == Some(&c.term))
        {
            Some(index) => bounds.push(Bound {
                index,
                upper: c.upper,
                value: c.value,
            }),
            None => notes.push(format!(
                "constraint {} not applied: the fit has no {} term",
                c.text, c.term
            )),
        }
    }
    bounds
}

/// Lateral coefficients in the symmetric points (beta = de_asy = dr = 0) should be near zero:
/// their mean square tested against the fit's residual variance `s2` (`dof` degrees).
fn symmetry_anomaly(coef: Coef, pts: &[&Point], y: &[f64], s2: f64, dof: f64) -> Option<String> {
    if !matches!(coef, Coef::CY | Coef::Cl | Coef::Cn) {
        return None;
    }
    let n = pts.len();
    let sym: Vec<f64> = pts
        .iter()
        .zip(y)
        .filter(|(p, _)| p.cond[1] == 0.0 && p.cond[3] == 0.0 && p.cond[4] == 0.0)
        .map(|(_, y)| *y)
        .collect();
    let ns = sym.len();
    if ns < 3 || s2 <= 0.0 {
        return None;
    }
    let sum_sq: f64 = sym.iter().map(|v| v * v).sum();
    let f = (sum_sq / ns as f64) / s2;
    let pval = stats::f_sf(f, ns as f64, dof);
    if pval >= 1e-3 {
        return None;
    }
    let lo = sym.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = sym.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let rms_y = (sum_sq / ns as f64).sqrt();
    Some(format!(
        "{coef} should be near zero where the sweep is symmetric (beta = de_asy = dr = 0, {ns} of the {n} points) but is not: it runs from {lo:.4} to {hi:.4} there (RMS {rms_y:.4}, {:.1} times the residual scatter {:.2e}; F = {f:.1}, {}). Suspect model asymmetry, tunnel alignment or balance calibration (the thesis' Figure 5-10 side force).",
        rms_y / s2.sqrt(),
        s2.sqrt(),
        fmt_p(pval)
    ))
}

/// Conditions whose terms rest on fewer than three distinct values.
fn sparse_conditions(cols: &[Col], pts: &[&Point]) -> Vec<String> {
    let mut used: Vec<usize> = Vec::new();
    for c in cols {
        match c {
            Col::AlphaPow(_) => used.push(ALPHA),
            Col::Lin(k) => used.push(*k),
            Col::AlphaTimes(k) => {
                used.push(ALPHA);
                used.push(*k)
            }
            Col::One => {}
        }
    }
    used.sort();
    used.dedup();
    let mut out = Vec::new();
    for c in used {
        let d = distinct(pts.iter().map(|p| p.cond[c]));
        if d.len() < 3 {
            let vals: Vec<String> = d.iter().map(|v| cond_value_text(c, *v)).collect();
            out.push(format!(
                "the {} terms rest on {} distinct values of {} only ({}): a straight line through two settings cannot show curvature or a bad point (the thesis' beta derivatives came from 0 and 5 deg)",
                CONDITIONS[c],
                d.len(),
                CONDITIONS[c],
                vals.join(", ")
            ));
        }
    }
    out
}

/// Fits one coefficient: the order in alpha by backward F-tests (PSE alongside), significant
/// alpha products, the `--constrain` bounds, the fit statistics and the anomalies the data
/// show.
pub fn fit_coef(data: &SweepData, coef: Coef, opt: &FitOptions) -> Result<CoefFit, FitError> {
    let lserr = |source| FitError::Ls { coef, source };
    let pts: Vec<&Point> = data
        .points
        .iter()
        .filter(|p| p.coef[coef.index()].is_finite())
        .collect();
    let n = pts.len();
    let model = Model {
        y: pts.iter().map(|p| p.coef[coef.index()]).collect(),
        pts: &pts,
        robust: opt.robust,
    };
    let mut notes = Vec::new();
    let distinct_of = |c: usize| distinct(pts.iter().map(|p| p.cond[c]));
    // Conditions that vary (V only where every point has it).
    let mut varying = Vec::new();
    for c in 1..6 {
        if c == V && pts.iter().any(|p| !p.cond[V].is_finite()) {
            continue;
        }
        if distinct_of(c).len() >= 2 {
            varying.push(c);
        }
    }
    let alpha_values = distinct_of(ALPHA);
    let design = Design {
        lin: varying.iter().map(|c| Col::Lin(*c)).collect(),
    };
    // Highest order the data can carry: distinct alpha values - 1, and two residual dof.
    let mut kmax = opt
        .max_order
        .min(4)
        .min(alpha_values.len().saturating_sub(1)) as u32;
    while kmax > 0 && n < design.build(kmax, &[]).len() + 2 {
        kmax -= 1;
    }
    if n < design.build(0, &[]).len() + 1 {
        return Err(lserr(LsError::TooFewPoints {
            n,
            p: design.build(0, &[]).len(),
        }));
    }
    let mut sols = Vec::new();
    for k in 0..=kmax {
        sols.push(model.solve(&design.build(k, &[])).map_err(lserr)?);
    }
    let (order, order_reason, pse) = choose_order(&sols, &design, kmax, &alpha_values, n, opt);
    let current = sols[order as usize].clone();
    let (products, current) = alpha_products(
        &model, &design, order, &varying, current, n, opt, &mut notes,
    );
    let cols = design.build(order, &products);
    let x = model.columns(&cols);
    let bounds = bounds_of(coef, &cols, opt, &mut notes);
    let sol = if bounds.is_empty() {
        current
    } else {
        ls::constrained(&x, &model.y, &current.weights, &bounds).map_err(lserr)?
    };
    let terms: Vec<FitTerm> = cols
        .iter()
        .enumerate()
        .map(|(j, c)| FitTerm {
            name: c.name(),
            term: c.term(),
            value: sol.beta[j],
            sigma: sol.sigma[j],
            t: if sol.sigma[j] > 0.0 {
                sol.beta[j] / sol.sigma[j]
            } else {
                f64::INFINITY
            },
            at_bound: sol.at_bound[j],
        })
        .collect();
    let mean = model.y.iter().sum::<f64>() / n as f64;
    let tss: f64 = model.y.iter().map(|v| (v - mean).powi(2)).sum();
    let ress: f64 = sol.resid.iter().map(|r| r * r).sum();
    let r2 = if tss > 0.0 {
        1.0 - ress / tss
    } else {
        f64::NAN
    };
    let rms = (ress / n as f64).sqrt();
    let cond = ls::condition_number(&x);
    let mut anomalies = Vec::new();
    let dof = (n - cols.len()) as f64;
    anomalies.extend(symmetry_anomaly(coef, &pts, &model.y, ress / dof, dof));
    if let Some((runs, expected, z)) = stats::runs_test(&sol.resid) {
        let p = stats::normal_two_sided(z);
        if p < 0.01 {
            anomalies.push(format!(
                "residuals have structure: {runs} runs of one sign where {expected:.1} are expected for random scatter (runs test z = {z:.2}, {}), in file order; the model misses a shape (a higher order, an interaction) or the data drift",
                fmt_p(p)
            ));
        }
    }
    anomalies.extend(sparse_conditions(&cols, &pts));
    if varying.contains(&V) {
        notes.push(
            "V varies: its term (per m/s) is reported but is not a regressor of the aircraft model (conventions.md)".into(),
        );
    }
    Ok(CoefFit {
        coef,
        order: order as usize,
        order_reason,
        pse,
        terms,
        r2,
        rms,
        cond,
        n,
        robust: opt.robust,
        anomalies,
        notes,
    })
}

/// Fits every coefficient present in the sweeps.
pub fn fit_all(data: &SweepData, opt: &FitOptions) -> Result<Vec<CoefFit>, FitError> {
    data.coefficients()
        .into_iter()
        .map(|c| fit_coef(data, c, opt))
        .collect()
}

/// Convenience: read and fit.
pub fn fit_files(
    paths: &[PathBuf],
    opt: &FitOptions,
) -> Result<(SweepData, Vec<CoefFit>), FitError> {
    let data = SweepData::read(paths)?;
    let fits = fit_all(&data, opt)?;
    Ok((data, fits))
}
