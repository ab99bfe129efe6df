//! `mavid pipeline`: the whole characterization job on a project folder described by a
//! `mavid.toml` (format in docs/pipeline.md): fit, build, trim/linearize, check, identify,
//! validate, discover, fly, report.
//!
//! The job is a list of [`Step`]s, each one function over a typed [`Context`]: a step reads
//! what earlier steps left in the context, writes its products into the output folder (each
//! file through [`crate::io::write_output`]: atomic, never replaced without `force`) and
//! returns an [`Outcome`] with its key figure. A step whose inputs an earlier step
//! failed to make, or whose section `mavid.toml` lacks, is skipped.

use crate::build::Characterization;
use crate::closed_loop::FlightResult;
use crate::environment::atmosphere::Atmosphere;
use crate::ident::data::{InputModel, Smoother};
use crate::ident::identify::{IdentifyConfig, Method};
use crate::ident::output_error::OeConfig;
use crate::ingest::load::{load_logs, LoadOptions, LogSpec};
use crate::ingest::FlightLog;
use crate::linear::check::{evaluate, read_spec, Row as CheckRow, Spec};
use crate::linear::decoupled::Axes;
use crate::linear::trim::Condition;
use crate::model::{revision, Aircraft};
use crate::report::sections::{Discrepancy, FlightTrack, HeldTerm, IdentResults, IdentRow};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

mod project;
pub(crate) mod summary;

pub use summary::{FlyProduct, PipelineSummary};

pub use project::{
    BetweenSamples, BuildSection, CheckSection, FlyModel, FlySection, IdentifyMethod,
    IdentifySection, LogEntry, Project, ProjectFile, ReportSection, FORMAT,
};

/// How a step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StepStatus {
    /// Ran, and its result is a success.
    Ok,
    /// Ran, and its result is a failure (a check out of band, a crash, an error).
    Failed,
    /// Not run: an earlier step did not make its inputs, or the project has no section for it.
    Skipped,
}

impl StepStatus {
    /// The status as the summary and `--json` write it: "ok", "failed", "skipped".
    pub fn name(self) -> &'static str {
        match self {
            StepStatus::Ok => "ok",
            StepStatus::Failed => "failed",
            StepStatus::Skipped => "skipped",
        }
    }
}

/// What a step returns.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// How the step ended.
    pub status: StepStatus,
    /// The key figure, or why it was skipped / failed.
    pub figure: String,
    /// Files written.
    pub products: Vec<PathBuf>,
}

impl Outcome {
    fn ok(figure: impl Into<String>, products: Vec<PathBuf>) -> Outcome {
        Outcome {
            status: StepStatus::Ok,
            figure: figure.into(),
            products,
        }
    }
    fn with(status: StepStatus, figure: impl Into<String>) -> Outcome {
        Outcome {
            status,
            figure: figure.into(),
            products: Vec::new(),
        }
    }
}

/// A step's record in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct StepRecord {
    /// The step's name ([`Step::name`]).
    pub step: &'static str,
    /// How it ended.
    pub status: StepStatus,
    /// Its key figure, or why it was skipped or failed.
    pub figure: String,
    /// Wall-clock time the step took (s).
    pub seconds: f64,
    /// Paths of the files it wrote.
    pub products: Vec<String>,
}

/// Everything the steps share: the project, the options, and each step's results.
pub struct Context {
    /// The project read from `mavid.toml`.
    pub project: Project,
    /// Output folder (the project's `out`, or `--out`).
    pub out: PathBuf,
    /// Aircraft files already in the output folder may be replaced, each by a new revision.
    pub force: bool,
    /// Send the step status lines to the progress reporter ([`crate::progress`]).
    pub progress: bool,
    /// Identify with equation error whatever mavid.toml says (quick runs, tests).
    pub quick: bool,
    /// The manifest with its sources read (the sweeps fitted): the fit step's, used by build
    /// and report.
    pub loaded: Option<Characterization>,
    /// The built aircraft and where it was written.
    pub built: Option<(Aircraft, PathBuf)>,
    /// The `[check]` mode bands, read by the trim step.
    pub spec: Option<Spec>,
    /// The trim condition: the spec's, or level flight at 13 m/s and 100 m without one.
    pub condition: Condition,
    /// Trim, linearization and modes of the built aircraft at `condition` (trim step).
    pub analysis: Option<crate::linear::Report>,
    /// Each band with its value and pass/fail (check step).
    pub checks: Option<Vec<CheckRow>>,
    /// The flight logs the identify step loaded, in the conventions layout.
    pub logs: Vec<FlightLog>,
    /// The paths of those logs, in the same order.
    pub log_paths: Vec<PathBuf>,
    /// The identified revision and where it was written (identify step).
    pub identified: Option<(Aircraft, PathBuf)>,
    /// The identification table the report shows (identify step).
    pub ident: Option<IdentResults>,
    /// The input reconstruction between samples the identify step used.
    pub input_between: Option<crate::controls::Between>,
    /// The frequency responses against the model (frequency step), for the report.
    pub frequency: Vec<crate::freq::Comparison>,
    /// The discrepancy workflow's results for the report (validation before/after and
    /// discover's effects): filled by [`step_discover`].
    pub discrepancy: Option<Discrepancy>,
    /// Each mission's track for the report and its flight result (fly step).
    pub flights: Vec<(FlightTrack, FlightResult)>,
    /// The files the report step wrote.
    pub report: Option<crate::report::Written>,
}

/// One step: a name and a function over the context.
pub struct Step {
    /// Name in the status lines and the summary ("fit", "build", ...).
    pub name: &'static str,
    /// The step's function.
    pub run: fn(&mut Context) -> Outcome,
}

/// The job, in order.
pub const STEPS: [Step; 10] = [
    Step {
        name: "fit",
        run: step_fit,
    },
    Step {
        name: "build",
        run: step_build,
    },
    Step {
        name: "trim",
        run: step_trim,
    },
    Step {
        name: "check",
        run: step_check,
    },
    Step {
        name: "identify",
        run: step_identify,
    },
    Step {
        name: "validate",
        run: step_validate,
    },
    Step {
        name: "frequency",
        run: step_frequency,
    },
    Step {
        name: "discover",
        run: step_discover,
    },
    Step {
        name: "fly",
        run: step_fly,
    },
    Step {
        name: "report",
        run: step_report,
    },
];

/// Name of the identified aircraft in the output folder.
pub const IDENTIFIED: &str = "aircraft_identified.toml";

impl Context {
    /// A context before any step: progress lines on, `quick` off, no results, the trim
    /// condition level flight at 13 m/s and 100 m.
    pub fn new(project: Project, out: PathBuf, force: bool) -> Context {
        Context {
            project,
            out,
            force,
            progress: true,
            quick: false,
            loaded: None,
            built: None,
            spec: None,
            condition: Condition::level(13.0, 100.0),
            analysis: None,
            checks: None,
            logs: Vec::new(),
            log_paths: Vec::new(),
            identified: None,
            ident: None,
            input_between: None,
            frequency: Vec::new(),
            discrepancy: None,
            flights: Vec::new(),
            report: None,
        }
    }

    fn say(&self, s: &str) {
        if self.progress {
            crate::progress::note(s);
        }
    }

    /// Writes a product into the output folder ([`crate::io::write_output`]: atomic, an
    /// existing file replaced only with `force`).
    fn put(&self, name: &str, bytes: &[u8]) -> Result<PathBuf, String> {
        let p = self.out.join(name);
        crate::io::write_output(&p, bytes, self.force).map_err(|e| e.to_string())?;
        Ok(p)
    }

    fn put_json(&self, name: &str, v: &impl Serialize) -> Result<PathBuf, String> {
        let s = serde_json::to_string_pretty(v).map_err(|e| e.to_string())?;
        self.put(name, format!("{s}\n").as_bytes())
    }
}

/// Runs every step in order and returns their records. The output folder is checked
/// ([`crate::io::check_folder`]: one with files in it, such as an earlier run's, makes the
/// run refuse before any step unless `ctx.force`, naming what is there) and created first.
pub fn run(ctx: &mut Context) -> Result<Vec<StepRecord>, String> {
    crate::io::check_folder(&ctx.out, ctx.force).map_err(|e| e.to_string())?;
    crate::io::create_folder(&ctx.out).map_err(|e| e.to_string())?;
    let mut records = Vec::new();
    let n = STEPS.len();
    // The steps' status lines are the pipeline's progress (crate::progress::note: above the
    // bars of a step's own long work on a terminal, plain lines in a log).
    for (i, step) in STEPS.iter().enumerate() {
        ctx.say(&format!("[{}/{n}] {} ...", i + 1, step.name));
        let t0 = Instant::now();
        let o = (step.run)(ctx);
        let secs = t0.elapsed().as_secs_f64();
        ctx.say(&format!(
            "[{}/{n}] {}: {} — {} ({secs:.1} s)",
            i + 1,
            step.name,
            o.status.name(),
            o.figure
        ));
        records.push(StepRecord {
            step: step.name,
            status: o.status,
            figure: o.figure,
            seconds: secs,
            products: o.products.iter().map(|p| p.display().to_string()).collect(),
        });
    }
    Ok(records)
}

macro_rules! need {
    ($e:expr, $why:expr) => {
        match $e {
            Some(x) => x,
            None => return Outcome::with(StepStatus::Skipped, $why),
        }
    };
}

macro_rules! try_step {
    ($e:expr) => {
        match $e {
            Ok(x) => x,
            Err(e) => return Outcome::with(StepStatus::Failed, e.to_string()),
        }
    };
}

/// fit: the manifest's wind-tunnel sweeps, fitted as `mavid build` fits them; one
/// `fits_<source>.toml` (`mavid fit`'s format) per sweeps source.
pub fn step_fit(ctx: &mut Context) -> Outcome {
    let manifest = ctx.project.path(&ctx.project.file.build.manifest);
    let l = try_step!(Characterization::read(&manifest));
    let fits = l.tunnel_fits();
    let mut products = Vec::new();
    let mut n = 0;
    let mut worst: Option<(f64, String)> = None;
    for (src, fitted) in &fits {
        let data = &fitted.data;
        let inputs: Vec<String> = data.files.iter().map(|p| p.display().to_string()).collect();
        let text = try_step!(crate::fit::fits_file::to_toml(&inputs, &fitted.fits));
        products.push(try_step!(
            ctx.put(&format!("fits_{src}.toml"), text.as_bytes())
        ));
        for c in &fitted.fits {
            n += 1;
            if worst.as_ref().is_none_or(|w| c.r2 < w.0) {
                worst = Some((c.r2, format!("{} ({src})", c.coef)));
            }
        }
    }
    let figure = match &worst {
        Some((r2, which)) => format!(
            "{n} coefficients from {} sweeps source(s); lowest R² {r2:.4}, {which}",
            fits.len()
        ),
        None => "no sweeps sources in the manifest".into(),
    };
    ctx.loaded = Some(l);
    Outcome::ok(figure, products)
}

/// build: the aircraft file from the manifest (a new revision of the one in the output folder
/// with --force).
pub fn step_build(ctx: &mut Context) -> Outcome {
    let l = need!(ctx.loaded.as_ref(), "needs the manifest (fit step)");
    let (built, choices, _notes) = try_step!(l.build());
    let path = ctx.out.join(&ctx.project.file.build.aircraft);
    let command = format!(
        "mavid pipeline {}{}",
        ctx.project.dir.display(),
        if ctx.force { " --force" } else { "" }
    );
    let previous = match crate::model::load(&path) {
        Ok((parent, _)) if ctx.force => Some(parent),
        _ => None,
    };
    let ac = revision::rebuilt(
        &built,
        previous.as_ref(),
        &command,
        &l.inputs,
        &ctx.project.file.build.manifest,
    );
    let report = crate::model::check_str(&ac.to_toml(), &path);
    if let Some(e) = report.errors.first() {
        return Outcome::with(StepStatus::Failed, format!("built model is invalid: {e}"));
    }
    try_step!(revision::save(&ac, &path, ctx.force));
    let chosen = choices.iter().filter(|c| c.source.is_some()).count();
    let figure = format!(
        "{} revision {}: {} terms, m = {:.3} kg",
        ac.name, ac.revision, chosen, ac.mass.m
    );
    ctx.built = Some((ac, path.clone()));
    Outcome::ok(figure, vec![path])
}

/// trim: trim, linearize and the modes at the check spec's condition (13 m/s, 100 m without
/// a spec); `trim.json`.
pub fn step_trim(ctx: &mut Context) -> Outcome {
    if let Some(c) = &ctx.project.file.check {
        let spec = try_step!(read_spec(&ctx.project.path(&c.spec)));
        ctx.condition = spec.condition.condition();
        ctx.spec = Some(spec);
    }
    let (ac, _) = need!(ctx.built.as_ref(), "needs the built aircraft");
    let r = try_step!(crate::linear::analyze(
        ac,
        Atmosphere::Standard1976,
        &ctx.condition,
        Axes::Stability
    ));
    let t = &r.trim;
    let v = crate::linear::summary::analysis_summary(&r);
    let p = try_step!(ctx.put_json("trim.json", &v));
    let unstable: Vec<&str> = r
        .full
        .modes
        .iter()
        .filter(|m| m.eigenvalue[0] > 0.0)
        .map(|m| m.name.as_str())
        .collect();
    let figure = format!(
        "α = {:.2} deg, δe = {:.2} deg, thr = {:.3}; {} modes{}",
        t.alpha.to_degrees(),
        t.de_sym.to_degrees(),
        t.thr,
        r.full.modes.len(),
        if unstable.is_empty() {
            String::new()
        } else {
            format!(", unstable: {}", unstable.join(", "))
        }
    );
    ctx.analysis = Some(r);
    Outcome::ok(figure, vec![p])
}

/// check: the modes and trim against the spec's bands; `check.json`. Out of band = failed.
pub fn step_check(ctx: &mut Context) -> Outcome {
    let spec = need!(ctx.spec.as_ref(), "no [check] spec in mavid.toml");
    let r = need!(ctx.analysis.as_ref(), "needs the trim step");
    let rows = evaluate(spec, r);
    let pass = rows.iter().filter(|r| r.pass).count();
    let p = try_step!(ctx.put_json(
        "check.json",
        &crate::linear::summary::CheckResult::new(&rows)
    ));
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| !r.pass)
        .map(|r| format!("{} {}", r.item, r.quantity))
        .collect();
    let status = if failed.is_empty() {
        StepStatus::Ok
    } else {
        StepStatus::Failed
    };
    let figure = if failed.is_empty() {
        format!("{pass}/{} checks pass", rows.len())
    } else {
        format!(
            "{pass}/{} checks pass; out of band: {}",
            rows.len(),
            failed.join(", ")
        )
    };
    ctx.checks = Some(rows);
    Outcome {
        status,
        figure,
        products: vec![p],
    }
}

/// The identification table's rows: each identified term with its sigma, the built model's
/// value (the prior) and the source the new revision records.
fn ident_rows(
    built: &crate::model::Aircraft,
    r: &crate::ident::identify::IdentifyResult,
) -> Vec<IdentRow> {
    let mut rows = Vec::new();
    for f in &r.final_fits {
        for (m, v, s) in &f.terms {
            let prior = built.aero.iter().find(|t| t.coef == f.coef && t.term == *m);
            let now = r
                .aircraft
                .aero
                .iter()
                .find(|t| t.coef == f.coef && t.term == *m);
            rows.push(IdentRow {
                coef: f.coef.to_string(),
                term: m.to_string(),
                value: *v,
                sigma: s.is_finite().then_some(*s),
                prior: prior.map(|t| t.value),
                source: now.and_then(|t| t.source.clone()),
            });
        }
    }
    rows
}

/// The median relative sigma of the rows with a sigma and a non-zero value.
fn median_relative_sigma(rows: &[IdentRow]) -> f64 {
    let mut rel: Vec<f64> = rows
        .iter()
        .filter_map(|x| {
            x.sigma
                .filter(|_| x.value != 0.0)
                .map(|s| s / x.value.abs())
        })
        .collect();
    rel.sort_by(f64::total_cmp);
    rel.get(rel.len() / 2).copied().unwrap_or(f64::NAN)
}

/// identify: the built aircraft's terms from the flight logs; the new revision
/// `aircraft_identified.toml` and `identify.json` (the report's identification table).
pub fn step_identify(ctx: &mut Context) -> Outcome {
    let sec = need!(
        ctx.project.file.identify.clone(),
        "no [identify] in mavid.toml"
    );
    if sec.logs.is_empty() {
        return Outcome::with(StepStatus::Skipped, "no [[identify.log]] in mavid.toml");
    }
    let (ac, _) = need!(ctx.built.clone(), "needs the built aircraft");
    let specs: Vec<LogSpec> = sec
        .logs
        .iter()
        .map(|l| LogSpec {
            path: ctx.project.path(&l.path),
            map: l.map.as_ref().map(|m| ctx.project.path(m)),
        })
        .collect();
    let mut logs = Vec::new();
    for (s, l) in specs.iter().zip(&sec.logs) {
        let opts = LoadOptions {
            from: l.from,
            to: l.to,
            ..LoadOptions::default()
        };
        logs.extend(try_step!(load_logs(std::slice::from_ref(s), &opts)));
    }
    let vaneless = logs.iter().filter(|l| !l.has_air_angles()).count();
    if vaneless > 0 {
        ctx.say(&format!(
            "      reconstructing the air data of {vaneless} log(s) without alpha, beta"
        ));
    }
    let completed = try_step!(crate::airdata::complete_logs(
        logs,
        Some(&ac),
        false,
        &crate::airdata::Options::default()
    ));
    let logs = completed.logs;
    let cfg = identify_config(&sec, &ac, ctx.quick);
    let method = cfg.method;
    let rows: usize = logs.iter().map(|l| l.len()).sum();
    let method_name = if method == Method::OutputError {
        "output error"
    } else {
        "equation error"
    };
    ctx.say(&format!(
        "      {method_name} on {} log(s), {rows} rows, {} terms{}",
        logs.len(),
        ac.aero.len(),
        if method == Method::OutputError {
            " (output error flies every segment: minutes in a debug build)"
        } else {
            ""
        }
    ));
    let sources: Vec<String> = specs.iter().map(|s| s.path.display().to_string()).collect();
    let command = format!(
        "mavid pipeline (identify, {})",
        if method == Method::OutputError {
            "oe"
        } else {
            "ee"
        }
    );
    let mut r = try_step!(crate::ident::identify::run(
        &ac, &logs, &sources, &cfg, &command
    ));
    try_step!(crate::ident::consider::add_consider_covariance(
        &mut r,
        &logs,
        &completed.wind_perturbed,
        &cfg
    ));
    let path = ctx.out.join(IDENTIFIED);
    try_step!(revision::save(&r.aircraft, &path, ctx.force));
    let results = ident_results(&sec, &ac, &r, method_name, &completed.summaries);
    let jp = try_step!(ctx.put_json("identify.json", &results));
    let median = median_relative_sigma(&results.rows);
    let figure = format!(
        "{method_name}: {} terms, revision {}, median σ/|value| {:.1} %",
        results.rows.len(),
        r.aircraft.revision,
        100.0 * median
    );
    ctx.logs = logs;
    ctx.log_paths = specs.iter().map(|s| s.path.clone()).collect();
    ctx.identified = Some((r.aircraft, path.clone()));
    ctx.ident = Some(results);
    ctx.input_between = Some(r.input.between);
    Outcome::ok(figure, vec![path, jp])
}

/// The identification the `[identify]` section asks for: output error unless it asks for
/// equation error or the run is `--quick`.
fn identify_config(sec: &IdentifySection, ac: &Aircraft, quick: bool) -> IdentifyConfig {
    let method = if quick || sec.method == IdentifyMethod::Ee {
        Method::EquationError
    } else {
        Method::OutputError
    };
    IdentifyConfig {
        method,
        smoother: Smoother::Fourier,
        input: sec
            .between_samples
            .asked()
            .map(|b| InputModel::asked(b, ac)),
        priors: Vec::new(),
        oe: OeConfig {
            segment: sec.segment,
            substeps: sec.substeps,
            ..OeConfig::default()
        },
        atmosphere: Atmosphere::Standard1976,
        bounds: Vec::new(),
        stepwise: None,
        band: None,
    }
}

/// identify.json of the identification `r` of `ac`: the rows, the log names, the notes
/// (input reconstruction, output-error iterations, reconstructed air data) and the terms
/// held at the built value.
fn ident_results(
    sec: &IdentifySection,
    ac: &Aircraft,
    r: &crate::ident::identify::IdentifyResult,
    method_name: &str,
    airdata: &[crate::airdata::AirDataSummary],
) -> IdentResults {
    let data = sec
        .logs
        .iter()
        .map(|l| {
            l.path
                .file_name()
                .map_or(l.path.display().to_string(), |f| {
                    f.to_string_lossy().to_string()
                })
        })
        .collect::<Vec<_>>()
        .join(", ");
    let mut notes = vec![format!(
        "Input reconstruction: {}{}.",
        r.input.between.name(),
        if r.input.actuators {
            " through the actuator model"
        } else {
            ""
        }
    )];
    if let Some(o) = &r.oe {
        notes.push(format!(
            "Output error: {} iterations over {} segments of {} s.",
            o.iterations, o.segments, sec.segment
        ));
    }
    for a in airdata {
        notes.push(format!(
            "Air data of {} reconstructed (no vanes): mean wind n {:.2}, e {:.2}, d {:.2} m/s; sigmas include the wind's uncertainty.",
            a.log, a.wind[0], a.wind[1], a.wind[2]
        ));
    }
    let held = r
        .unidentifiable
        .iter()
        .map(|h| HeldTerm {
            coef: h.coef.clone(),
            term: h.term.clone(),
            value: h.value,
            reason: h.reason.clone(),
        })
        .collect();
    IdentResults {
        method: method_name.into(),
        data,
        rows: ident_rows(ac, r),
        notes,
        held,
    }
}

/// validate: the built and the identified models flown along the logs (`mavid validate`'s
/// statistics, re-initialised every 2 s); `validate.json`. Key figure: the overall Theil U of
/// each and the noise floor.
pub fn step_validate(ctx: &mut Context) -> Outcome {
    use crate::validate::{validate, ValidateOptions};
    if ctx.logs.is_empty() {
        return Outcome::with(StepStatus::Skipped, "no flight logs (identify made none)");
    }
    let models: Vec<(&str, Aircraft)> = [("built", &ctx.built), ("identified", &ctx.identified)]
        .into_iter()
        .filter_map(|(n, m)| m.as_ref().map(|(a, _)| (n, a.clone())))
        .collect();
    if models.is_empty() {
        return Outcome::with(StepStatus::Skipped, "no model to validate");
    }
    let mut reports = Vec::new();
    let mut figure = Vec::new();
    let mut floor = f64::NAN;
    for (name, ac) in &models {
        ctx.say(&format!("validate: flying the {name} model along the logs"));
        let r = match validate(ac, &ctx.logs, &ValidateOptions::default()) {
            Ok(r) => r,
            Err(e) => return Outcome::with(StepStatus::Failed, e.to_string()),
        };
        floor = r.overall_noise_floor;
        figure.push(format!("{name} U {:.3}", r.overall_theil));
        reports.push((*name, r));
    }
    let out: summary::ValidateProduct = reports
        .iter()
        .map(|(name, r)| (*name, crate::validate::summary::brief(r)))
        .collect();
    let p = match ctx.put_json("validate.json", &out) {
        Ok(p) => p,
        Err(e) => return Outcome::with(StepStatus::Failed, e),
    };
    Outcome::ok(
        format!("{} (noise floor {floor:.3})", figure.join(", ")),
        vec![p],
    )
}

/// frequency: each `[frequency]` response of the first log the identify step loaded (its
/// columns as identification saw them, not read again), conditioned on the other surface
/// inputs, beside the identified model's linear response at the record's mean airspeed and
/// altitude; `frequency.json` and the report's Bode pages.
pub fn step_frequency(ctx: &mut Context) -> Outcome {
    use crate::freq::{compare, Record};
    let sec = need!(ctx.project.file.frequency.clone(), "no [frequency] section");
    let log = need!(ctx.logs.first(), "no flight log (identify made none)");
    let (ac, _) = need!(ctx.identified.as_ref(), "no identified model");
    let ac = ac.clone();
    let model_name = "identified";
    let name = ctx
        .log_paths
        .first()
        .map_or_else(|| "log".to_string(), |p| p.display().to_string());
    let rec = try_step!(Record::from_table(
        name,
        log.table.clone(),
        sec.from,
        sec.to
    ));
    let band = try_step!(rec.band(sec.band.map(|b| (b[0], b[1]))));
    let between = sec
        .between_samples
        .asked()
        .or(ctx.input_between)
        .unwrap_or(crate::controls::Between::Linear);
    let mut out = Vec::new();
    let mut figure = Vec::new();
    for r in &sec.responses {
        let pair = try_step!(
            crate::freq::response_pair(r).map_err(|e| format!("[frequency].responses: {e}"))
        );
        ctx.say(&format!("      {r}: the {model_name} model beside the log"));
        let c = try_step!(compare(&rec, &ac, pair, band, sec.points, between));
        figure.push(format!(
            "{r} {:.2} dB {:.1} deg",
            c.agreement.worst_magnitude_db, c.agreement.worst_phase_deg
        ));
        out.push(c);
    }
    let p = try_step!(ctx.put_json(
        "frequency.json",
        &summary::FrequencyProduct {
            log: &rec.file,
            model: model_name,
            responses: &out,
        }
    ));
    ctx.frequency = out;
    Outcome::ok(
        format!(
            "{model_name} model, worst where coherent: {}",
            figure.join(", ")
        ),
        vec![p],
    )
}

/// Aircraft file of the discover step in the output folder.
pub const DISCOVERED: &str = "aircraft_discovered.toml";

/// discover: what the built model (the ground-test characterization) is missing against the
/// logs: `mavid discover` on it; `discover.json`, the augmented model as a new revision when
/// something was found, and the discrepancy section of the report.
pub fn step_discover(ctx: &mut Context) -> Outcome {
    use crate::discover::{discover, DiscoverOptions};
    if ctx.logs.is_empty() {
        return Outcome::with(StepStatus::Skipped, "no flight logs (identify made none)");
    }
    let Some((base, _)) = ctx.built.clone() else {
        return Outcome::with(StepStatus::Skipped, "no built model");
    };
    let sources: Vec<String> = ctx
        .log_paths
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let opts = DiscoverOptions {
        refine: !ctx.quick,
        ..DiscoverOptions::default()
    };
    let progress = ctx.progress;
    let mut say = |s: &str| {
        if progress {
            crate::progress::note(&format!("discover: {s}"));
        }
    };
    let r = match discover(
        &base,
        &ctx.logs,
        &sources,
        &opts,
        "mavid pipeline (discover)",
        &mut say,
    ) {
        Ok(r) => r,
        Err(e) => return Outcome::with(StepStatus::Failed, e.to_string()),
    };
    let mut products = Vec::new();
    let model_path = ctx.out.join(DISCOVERED);
    if let Some(m) = &r.aircraft {
        if let Err(e) = revision::save(m, &model_path, ctx.force) {
            return Outcome::with(StepStatus::Failed, e.to_string());
        }
        products.push(model_path.clone());
    }
    let json = crate::discover::summary(&r, r.aircraft.as_ref().map(|_| model_path.as_path()));
    match ctx.put_json("discover.json", &json) {
        Ok(p) => products.push(p),
        Err(e) => return Outcome::with(StepStatus::Failed, e),
    }
    // The report's discrepancy section: the channels the effects show most in.
    let pick = ["q", "theta", "alpha", "p", "r", "beta"];
    let n = r.before.t.len().min(r.after.t.len()).min(1500);
    let channels = pick
        .iter()
        .filter_map(|name| {
            let k = r.before.channels.iter().position(|c| c.name == *name)?;
            let deg = crate::DEG_PER_RAD;
            let unit = if matches!(*name, "p" | "q" | "r") {
                "deg/s"
            } else {
                "deg"
            };
            Some(crate::report::sections::ChannelHistory {
                y_desc: format!("{name} ({unit})"),
                t: r.before.t[..n].to_vec(),
                measured: r.before.measured[k][..n].iter().map(|v| v * deg).collect(),
                before: r.before.simulated[k][..n].iter().map(|v| v * deg).collect(),
                after: r.after.simulated[k][..n].iter().map(|v| v * deg).collect(),
            })
        })
        .collect();
    let effects = r
        .effects
        .iter()
        .map(|e| crate::report::sections::EffectRow {
            effect: e.name.clone(),
            coef: e.coef.clone(),
            term: e.term.clone(),
            value: e.value,
            sigma: Some(e.sigma),
            gap_before: r.gap_before,
            gap_after: r.gap_after,
        })
        .collect();
    ctx.discrepancy = Some(crate::report::sections::Discrepancy {
        log: sources.join(", "),
        theil_before: r.gap_before,
        theil_after: r.gap_after,
        channels,
        effects,
    });
    let names: Vec<&str> = r.effects.iter().map(|e| e.name.as_str()).collect();
    Outcome::ok(
        if names.is_empty() {
            format!("nothing missing (gap {:.3})", r.gap_before)
        } else {
            format!(
                "{}; gap {:.3} -> {:.3}",
                names.join(", "),
                r.gap_before,
                r.gap_after
            )
        },
        products,
    )
}

/// fly: each mission closed-loop with the identified (or built) aircraft; `fly.json` and one
/// `track_<mission>.csv` per mission. A crash or an unfinished lap = failed.
pub fn step_fly(ctx: &mut Context) -> Outcome {
    let sec = need!(ctx.project.file.fly.clone(), "no [fly] in mavid.toml");
    if sec.missions.is_empty() {
        return Outcome::with(StepStatus::Skipped, "no missions in [fly]");
    }
    let (ac, _) = match (sec.model, &ctx.identified, &ctx.built) {
        (FlyModel::Identified, Some(i), _) => i.clone(),
        (_, _, Some(b)) => b.clone(),
        _ => return Outcome::with(StepStatus::Skipped, "needs the built aircraft"),
    };
    let missions: Vec<PathBuf> = sec.missions.iter().map(|m| ctx.project.path(m)).collect();
    let gains = sec.gains.as_ref().map(|g| ctx.project.path(g));
    let flights = try_step!(crate::report::fly_missions(
        &ac,
        &missions,
        gains.as_deref()
    ));
    let mut products = Vec::new();
    let mut results = Vec::new();
    let mut ok = true;
    for (mp, (track, r)) in missions.iter().zip(&flights) {
        let stem = mp
            .file_stem()
            .map_or("mission".into(), |s| s.to_string_lossy().to_string());
        let csv = ctx.out.join(format!("track_{stem}.csv"));
        try_step!(crate::closed_loop::campaign::write_track(
            &csv, r, ctx.force
        ));
        products.push(csv);
        results.push(crate::closed_loop::campaign::MissionFlight {
            figures: crate::closed_loop::campaign::flight_figures(r),
            mission: mp.display().to_string(),
            aircraft: track.aircraft.clone(),
        });
        ok &= r.success;
    }
    products.push(try_step!(
        ctx.put_json("fly.json", &summary::FlyProduct { flights: results })
    ));
    let (t0, r0) = &flights[0];
    let figure = if flights.len() == 1 {
        t0.summary.clone()
    } else {
        format!(
            "{} missions, {} flown to the end; first: {}",
            flights.len(),
            flights.iter().filter(|f| f.1.success).count(),
            t0.summary
        )
    };
    let _ = r0;
    ctx.flights = flights;
    Outcome {
        status: if ok {
            StepStatus::Ok
        } else {
            StepStatus::Failed
        },
        figure,
        products,
    }
}

/// report: the SVG figures and `report/report.pdf` from every result in the context.
pub fn step_report(ctx: &mut Context) -> Outcome {
    let (_, aircraft) = need!(ctx.built.as_ref(), "needs the built aircraft");
    let loaded = need!(ctx.loaded.as_ref(), "needs the manifest (fit step)");
    let inputs = crate::report::Inputs {
        aircraft: Some(aircraft.clone()),
        log: ctx.log_paths.first().cloned(),
        duration: Some(ctx.project.file.report.replay_seconds),
        condition: ctx.condition,
        ident: ctx.ident.clone(),
        identified: ctx.identified.as_ref().map(|x| x.1.clone()),
        flights: ctx.flights.iter().map(|f| f.0.clone()).collect(),
        discrepancy: ctx.discrepancy.clone(),
        frequency: ctx.frequency.clone(),
    };
    let rep = try_step!(crate::report::assemble(loaded, &inputs));
    let w = try_step!(crate::report::write(
        &ctx.out.join("report"),
        &rep,
        ctx.force
    ));
    let figure = format!("{} pages, {}", w.pages, w.pdf.display());
    let products = vec![w.pdf.clone()];
    ctx.report = Some(w);
    Outcome::ok(figure, products)
}
