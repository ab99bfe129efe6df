//! `mavid identify AIRCRAFT --log LOG... [--method auto|ee|oe|fem|fdee|fdoe [--band LO,HI]] [--out new.toml] [--json]`

use super::args::{load_aircraft, InputArg, SmootherArg};
use super::{g6, print_json, table, unusable, Status};
use clap::{Args, ValueEnum};
use mavid::environment::Atmosphere;
use mavid::ident::compat::CompatResult;
use mavid::ident::consider::add_consider_covariance;
use mavid::ident::equation_error::{StepwiseConfig, TermBound, TermPrior};
use mavid::ident::identify::{run as identify, IdentifyConfig, IdentifyResult, Method};
use mavid::ident::output_error::OeConfig;
use mavid::ident::stepwise::StepwiseOptions;
use mavid::ident::{summary, Asked};
use mavid::ingest::ColumnsRead;
use mavid::model::{Aircraft, Coef, Monomial};
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum MethodArg {
    /// Equation error, then output error, or the filter-error method when the logs' wind
    /// history shows turbulence.
    Auto,
    /// Equation error (least squares on measured coefficients).
    Ee,
    /// Equation error, then output error (Levenberg-Marquardt on simulated outputs).
    Oe,
    /// Equation error, then the filter-error method (output error through a Kalman filter
    /// with process noise on the velocity and the rates: for turbulent air).
    Fem,
    /// Frequency-domain equation error over --band (the Fourier transforms of the measured
    /// coefficients and the regressors at each log's harmonics in the band).
    Fdee,
    /// Frequency-domain equation error, then frequency-domain output error over --band (the
    /// measured outputs' transforms against the linear model's at each log's mean flight
    /// condition).
    Fdoe,
}

/// Identify the aircraft's aerodynamic terms from flight logs.
///
/// Starts from the aircraft file's term list (its values are only a starting point) and writes
/// a new revision whose terms carry value, sigma and source.
impl MethodArg {
    /// The library's method.
    pub fn method(self) -> Method {
        match self {
            MethodArg::Auto => Method::Auto,
            MethodArg::Ee => Method::EquationError,
            MethodArg::Oe => Method::OutputError,
            MethodArg::Fem => Method::FilterError,
            MethodArg::Fdee => Method::FrequencyEquationError,
            MethodArg::Fdoe => Method::FrequencyOutputError,
        }
    }
}

#[derive(Debug, Args)]
pub struct IdentifyArgs {
    pub aircraft: PathBuf,
    #[command(flatten)]
    pub logs: super::logs::LogArgs,
    #[arg(long, value_enum, default_value = "auto")]
    pub method: MethodArg,
    /// Band LO,HI (Hz) of --method fdee and fdoe (default 0.1,2).
    #[arg(long, value_name = "LO,HI")]
    pub band: Option<String>,
    #[arg(long, value_enum, default_value = "fourier")]
    pub smoother: SmootherArg,
    /// How logged surfaces are rebuilt between samples.
    #[arg(long, value_enum, default_value = "auto")]
    pub between_samples: InputArg,
    /// Prior knowledge: an aircraft file whose terms with a sigma are combined with the flight
    /// data (weighted least squares in the equation-error step).
    #[arg(long)]
    pub prior: Option<PathBuf>,
    /// Take from --prior only the shape of the alpha polynomials (terms in alpha^2 and
    /// higher): what a flight's few degrees of alpha cannot resolve.
    #[arg(long, requires = "prior")]
    pub prior_shape_only: bool,
    /// Choose each coefficient's terms by stepwise regression (F-to-enter, F-to-remove,
    /// predicted squared error) from the aircraft file's terms and --candidate terms; the
    /// constant and terms with a --prior are always kept. Unselected terms are dropped from
    /// the written revision.
    #[arg(long)]
    pub stepwise: bool,
    /// An extra stepwise candidate, COEF:TERM (repeatable), e.g. Cm:alpha_dot_hat.
    #[arg(long, value_name = "COEF:TERM", requires = "stepwise")]
    pub candidate: Vec<String>,
    /// Partial F a candidate needs to enter (stepwise).
    #[arg(long, default_value_t = 4.0, requires = "stepwise")]
    pub f_enter: f64,
    /// Partial F below which a selected term leaves (stepwise).
    #[arg(long, default_value_t = 3.9, requires = "stepwise")]
    pub f_remove: f64,
    /// Bounds on a term in the equation-error fit, COEF:TERM:LO:HI (repeatable); either
    /// side may be empty, e.g. Cm:q_hat::0 keeps pitch damping non-positive. Solved as a QP
    /// (clarabel). A term held on its bound reports its unconstrained sigma, and output error
    /// keeps it there.
    #[arg(long, value_name = "COEF:TERM:LO:HI")]
    pub bound: Vec<String>,
    /// Output-error segment length (s): each segment is flown from the measured state.
    #[arg(long, default_value_t = 2.5)]
    pub segment: f64,
    /// Output-error integration steps per log sample.
    #[arg(long, default_value_t = 5)]
    pub substeps: usize,
    /// Estimate sensor biases and air-data scale factors (data compatibility, flight-path
    /// reconstruction) and remove them from the logs before identifying. A log whose still-air
    /// reconstruction does not fit (wind, turbulence) is left as it is, with a warning.
    #[arg(long)]
    pub correct: bool,
    /// Write the identified model here (a new revision).
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
    #[arg(long)]
    pub json: bool,
}

/// `COEF:TERM` of --candidate and --bound.
fn coef_term(flag: &str, arg: &str, coef: &str, term: &str) -> Result<(Coef, Monomial), String> {
    let c = Coef::parse(coef.trim()).ok_or_else(|| {
        format!("{flag} {arg}: unknown coefficient '{coef}' (one of CL, CD, CY, Cl, Cm, Cn)")
    })?;
    let m =
        Monomial::parse(term.trim()).map_err(|e| format!("{flag} {arg}: term '{term}': {e}"))?;
    Ok((c, m))
}

/// --candidate COEF:TERM values.
pub fn parse_candidates(args: &[String]) -> Result<Vec<(Coef, Monomial)>, String> {
    let mut out: Vec<(Coef, Monomial)> = Vec::new();
    for a in args {
        let Some((c, t)) = a.split_once(':') else {
            return Err(format!(
                "--candidate {a}: expected COEF:TERM, e.g. Cm:alpha_dot_hat"
            ));
        };
        let ct = coef_term("--candidate", a, c, t)?;
        if !out.contains(&ct) {
            out.push(ct);
        }
    }
    Ok(out)
}

/// --bound COEF:TERM:LO:HI values; the term must be one the fit has (the model's, or a
/// candidate's with --stepwise).
pub fn parse_bounds(
    args: &[String],
    ac: &Aircraft,
    candidates: &[(Coef, Monomial)],
) -> Result<Vec<TermBound>, String> {
    let mut out = Vec::new();
    for a in args {
        let parts: Vec<&str> = a.split(':').collect();
        if parts.len() != 4 {
            return Err(format!(
                "--bound {a}: expected COEF:TERM:LO:HI with LO or HI possibly empty, e.g. Cm:q_hat::0"
            ));
        }
        let (coef, term) = coef_term("--bound", a, parts[0], parts[1])?;
        let side = |s: &str, name: &str| -> Result<Option<f64>, String> {
            let s = s.trim();
            if s.is_empty() {
                return Ok(None);
            }
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Some(v)),
                _ => Err(format!("--bound {a}: {name} '{s}' is not a finite number")),
            }
        };
        let lo = side(parts[2], "LO")?;
        let hi = side(parts[3], "HI")?;
        match (lo, hi) {
            (None, None) => {
                return Err(format!("--bound {a}: give LO, HI or both"));
            }
            (Some(l), Some(h)) if l > h => {
                return Err(format!("--bound {a}: LO {l} is above HI {h}"));
            }
            _ => {}
        }
        if ac.term(coef, &term).is_none() && !candidates.contains(&(coef, term.clone())) {
            return Err(format!(
                "--bound {a}: {coef} has no term {term} in {} (nor as a --candidate)",
                ac.name
            ));
        }
        out.push(TermBound { coef, term, lo, hi });
    }
    Ok(out)
}

/// With `--correct`: each log's data compatibility, printed, and applied where the still-air
/// reconstruction fits.
fn correct_logs(a: &IdentifyArgs, logs: &mut [mavid::ingest::FlightLog]) -> Vec<CompatResult> {
    let mut compat = Vec::new();
    if !a.correct {
        return compat;
    }
    for l in logs.iter_mut() {
        let c = mavid::ident::compat::estimate(l);
        if !a.json {
            println!("data compatibility of {}:", l.table.path.display());
            for (n, v, s) in &c.params {
                println!("  {n:<8} {} +- {}", g6(*v), g6(*s));
            }
        }
        if c.fits_still_air {
            *l = mavid::ident::compat::correct(l, &c);
        } else {
            eprintln!(
                    "mavid: warning: {}: not corrected: the still-air flight-path reconstruction does not fit ({}): wind or turbulence, so its sensor estimates are misfits, not sensor errors",
                    l.table.path.display(),
                    c.still_air_figures()
                );
        }
        compat.push(c);
    }
    compat
}

/// The `--prior` file's terms that carry a sigma, as priors.
fn load_priors(prior: Option<&PathBuf>) -> Result<Vec<TermPrior>, String> {
    let Some(p) = prior else {
        return Ok(Vec::new());
    };
    let (pa, _) = mavid::model::load(p).map_err(|e| e.to_string())?;
    Ok(pa
        .aero
        .iter()
        .filter_map(|t| {
            t.sigma.filter(|s| *s > 0.0).map(|sigma| TermPrior {
                coef: t.coef,
                term: t.term.clone(),
                value: t.value,
                sigma,
            })
        })
        .collect())
}

/// The identification configuration the arguments ask for.
fn config(a: &IdentifyArgs, ac: &Aircraft) -> Result<IdentifyConfig, String> {
    let priors = load_priors(a.prior.as_ref())?;
    let candidates = parse_candidates(&a.candidate).map_err(|e| e.to_string())?;
    let bounds = parse_bounds(&a.bound, ac, &candidates).map_err(|e| e.to_string())?;
    if a.stepwise && !(a.f_enter > 0.0 && a.f_remove >= 0.0 && a.f_remove < a.f_enter) {
        return Err(format!(
            "--f-enter {} / --f-remove {}: need F-to-enter > F-to-remove >= 0 (else a term could enter and leave forever)",
            a.f_enter, a.f_remove
        ));
    }
    let stepwise = a.stepwise.then(|| StepwiseConfig {
        options: StepwiseOptions {
            f_enter: a.f_enter,
            f_remove: a.f_remove,
            ..StepwiseOptions::default()
        },
        candidates,
    });
    if !(a.segment.is_finite() && a.segment > 0.0) {
        return Err(format!(
            "--segment must be a positive number of seconds, got {}",
            a.segment
        ));
    }
    if a.substeps == 0 {
        return Err("--substeps must be at least 1".into());
    }
    let input = a.between_samples.model(ac);
    let band = a
        .band
        .as_deref()
        .map(super::freqresp::parse_band)
        .transpose()?;
    if band.is_some() && !matches!(a.method, MethodArg::Fdee | MethodArg::Fdoe) {
        return Err("--band is the band of --method fdee and fdoe".into());
    }
    Ok(IdentifyConfig {
        method: a.method.method(),
        smoother: a.smoother.smoother(),
        input,
        priors,
        bounds,
        stepwise,
        oe: OeConfig {
            segment: a.segment,
            substeps: a.substeps,
            ..OeConfig::default()
        },
        atmosphere: Atmosphere::Standard1976,
        band,
    })
}

/// The human summary: the input reconstruction, the table of terms, stepwise and bounds.
fn print_human(a: &IdentifyArgs, ac: &Aircraft, r: &IdentifyResult) {
    println!(
        "input reconstruction: {}{}",
        r.input.between.name(),
        if r.input.actuators {
            " through the actuator model"
        } else {
            ""
        }
    );
    for c in &r.candidates {
        println!(
            "  candidate {:<6} actuators {:<5}  moment residual {:.4e}",
            c.between, c.actuators, c.residual
        );
    }
    println!("method: {} ({})", r.method.name(), r.method_reason);
    for h in &r.unidentifiable {
        println!(
            "not identifiable: {} {} kept at {} ({})",
            h.coef,
            h.term,
            g6(h.value),
            h.reason
        );
    }
    if let Some(o) = &r.oe {
        if r.method == Method::FilterError {
            let noise: Vec<String> = o
                .process_noise
                .iter()
                .map(|(n, v)| format!("{n} {}", g6(*v)))
                .collect();
            println!(
                "filter error: {} iterations over {} logs; process noise {}",
                o.iterations,
                o.segments,
                noise.join(", ")
            );
        } else if r.method == Method::FrequencyOutputError {
            println!(
                "frequency-domain output error: {} iterations over {} logs",
                o.iterations, o.segments
            );
        } else {
            println!(
                "output error: {} iterations over {} segments",
                o.iterations, o.segments
            );
        }
    }
    let mut rows = Vec::new();
    for f in &r.final_fits {
        let (c, terms, r2) = (&f.coef, &f.terms, &f.r2);
        for (i, (m, v, s)) in terms.iter().enumerate() {
            rows.push(vec![
                if i == 0 { c.to_string() } else { String::new() },
                m.to_string(),
                g6(*v),
                g6(*s),
                if i == 0 {
                    format!("{r2:.4}")
                } else {
                    String::new()
                },
            ]);
        }
    }
    print!(
        "{}",
        table(&["coef", "term", "value", "sigma", "R^2"], &rows)
    );
    for ee in &r.ee {
        if a.stepwise {
            let steps: Vec<String> = ee
                .stepwise
                .iter()
                .map(|s| {
                    format!(
                        "{}{} (F {}, PSE {})",
                        if s.action == "enter" { "+" } else { "-" },
                        s.term,
                        g6(s.f),
                        g6(s.pse)
                    )
                })
                .collect();
            let dropped: Vec<String> = ac
                .terms_of(Coef::parse(&ee.coef).expect("fits are named by Coef"))
                .filter(|t| !ee.terms.iter().any(|e| e.monomial == t.term))
                .map(|t| t.term.to_string())
                .collect();
            println!(
                "stepwise {}: {}{}",
                ee.coef,
                if steps.is_empty() {
                    "no term entered".to_string()
                } else {
                    steps.join(", ")
                },
                if dropped.is_empty() {
                    String::new()
                } else {
                    format!("; dropped: {}", dropped.join(", "))
                }
            );
        }
        for b in &ee.bounds {
            let range = match (b.lo, b.hi) {
                (Some(l), Some(h)) => format!("{} <= {} <= {}", g6(l), b.term, g6(h)),
                (Some(l), None) => format!("{} >= {}", b.term, g6(l)),
                (None, Some(h)) => format!("{} <= {}", b.term, g6(h)),
                (None, None) => b.term.clone(),
            };
            println!(
                "bound {} {range}: {}",
                ee.coef,
                match b.active {
                    Some(side) => format!(
                        "active ({side}; unconstrained {}; the sigma shown is the unconstrained one)",
                        g6(b.unconstrained)
                    ),
                    None => "inactive".to_string(),
                }
            );
        }
    }
    if let Some(out) = &a.out {
        println!("wrote {} (revision {})", out.display(), r.aircraft.revision);
    }
}

/// The log columns the run keeps: equation error alone (no data compatibility, no air-data
/// reconstruction asked for) keeps only its own ([`ColumnsRead::EquationError`]).
fn columns_read(a: &IdentifyArgs) -> ColumnsRead {
    if a.method == MethodArg::Ee && !a.correct && !a.logs.reconstruct {
        ColumnsRead::EquationError
    } else {
        ColumnsRead::All
    }
}

/// `mavid identify`: loads, identifies, writes the revision and prints the results.
pub fn run(a: &IdentifyArgs) -> Status {
    if let Err(s) = super::check_outputs(&[a.out.as_deref()], a.force) {
        return s;
    }
    let ac = match load_aircraft(&a.aircraft) {
        Ok(x) => x,
        Err(s) => return s,
    };
    let cfg = match config(a, &ac) {
        Ok(c) => c,
        Err(e) => return unusable(e),
    };
    let super::logs::Loaded {
        specs,
        mut logs,
        air_data,
        wind_perturbed,
    } = match a.logs.load_columns(&ac, columns_read(a)) {
        Ok(x) => x,
        Err(e) => return unusable(e),
    };
    let compat = correct_logs(a, &mut logs);
    if !a.json && cfg.method.refines() {
        eprintln!(
            "mavid: identifying {} terms from {} log(s): equation error, then {} ...",
            ac.aero.len(),
            logs.len(),
            match cfg.method {
                Method::FilterError => "the filter-error method",
                Method::Auto => "output error or the filter-error method",
                Method::FrequencyOutputError =>
                    "frequency-domain output error (after frequency-domain equation error)",
                _ => "output error",
            }
        );
    }
    let sources: Vec<String> = specs.iter().map(|s| s.path.display().to_string()).collect();
    let command = format!("mavid identify --method {}", cfg.method.name());
    let mut r = match identify(&ac, &logs, &sources, &cfg, &command) {
        Ok(r) => r,
        Err(e) => return unusable(e),
    };
    if let Err(e) = add_consider_covariance(&mut r, &logs, &wind_perturbed, &cfg) {
        return unusable(e);
    }
    if let Some(out) = &a.out {
        if let Err(e) = mavid::model::save(&r.aircraft, out, a.force) {
            return unusable(e);
        }
    }
    if a.json {
        let asked = Asked {
            aircraft: &a.aircraft,
            logs: &sources,
            stepwise: a.stepwise,
            compatibility: &compat,
            out: a.out.as_deref(),
            air_data: &air_data,
        };
        print_json(&summary(&r, asked));
    } else {
        print_human(a, &ac, &r);
    }
    Status::Success
}
