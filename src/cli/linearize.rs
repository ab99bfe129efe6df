//! `mavid linearize AIRCRAFT --speed V ... [--axes stability|body] [--json]`

use super::args::{load_aircraft, AxesArg, ConditionArgs};
use super::modes::{matrix_table, modes_table};
use super::trim::{report_failure, trim_table};
use super::{g6, print_json, table, Status};
use clap::Args;
use mavid::dynamics::Plant;
use mavid::linear::decoupled::{self, Axes};
use mavid::linear::export;
use mavid::linear::jacobian::{INPUTS, STATES};
use mavid::linear::linearize_summary;
use mavid::linear::trim::Condition;
use mavid::linear::{analyze, AnalyzeError};
use nalgebra::DMatrix;
use std::path::PathBuf;

/// Linearize the nonlinear plant at trim: the full 12-state A and B, the thesis' decoupled
/// longitudinal and lateral-directional models, the dimensional derivatives (Jacobian and
/// textbook side by side) and the modes.
///
/// Full model: states u, v, w (body, m/s), p, q, r (rad/s), phi, theta, psi (rad), n, e, h (m);
/// inputs de_sym, de_asy, dr (rad), thr.
#[derive(Debug, Args)]
pub struct LinearizeArgs {
    /// Aircraft file (mavid-aircraft TOML).
    pub aircraft: PathBuf,
    #[command(flatten)]
    pub condition: ConditionArgs,
    /// Axes of the decoupled models.
    #[arg(long, value_enum, default_value = "stability")]
    pub axes: AxesArg,
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Write the full and the decoupled models as state-space systems (A, B, C, D with state,
    /// input and output names) to --out, in this format.
    #[arg(long, value_enum, requires = "out")]
    pub export: Option<ExportFormat>,
    /// The export's file.
    #[arg(long, requires = "export")]
    pub out: Option<PathBuf>,
    /// Replace an existing --out file.
    #[arg(long)]
    pub force: bool,
}

/// Formats of `--export`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    /// One JSON object: aircraft, trim, axes, models[] {name, states, inputs, outputs, A, B,
    /// C, D (rows)}.
    Json,
    /// Long CSV: model,matrix,row,column,value.
    Csv,
    /// MATLAB MAT file (level 5): structs full, longitudinal, lateral {A, B, C, D, states,
    /// inputs, outputs} and trim.
    Mat,
}

/// The export file's JSON.
#[derive(serde::Serialize)]
struct Export {
    aircraft: String,
    trim: mavid::linear::TrimValues,
    axes: &'static str,
    models: Vec<export::StateSpaceJson>,
}

/// Writes the models of `r` to `out` in `format` (the project's output rule).
fn write_export(
    a: &LinearizeArgs,
    r: &mavid::linear::Report,
    format: ExportFormat,
    out: &std::path::Path,
) -> Result<(), Status> {
    let systems = [
        export::full(&r.linear),
        export::decoupled("longitudinal", &r.lon),
        export::decoupled("lateral", &r.lat),
    ];
    if let Some(s) = systems.iter().find(|s| !s.is_finite()) {
        eprintln!(
            "mavid: the {} model has a non-finite entry: nothing written to {}",
            s.name,
            out.display()
        );
        return Err(Status::Failed);
    }
    let trim: mavid::linear::TrimValues = (&r.trim).into();
    let bytes = match format {
        ExportFormat::Csv => export::to_csv(&systems).into_bytes(),
        ExportFormat::Mat => {
            let scalars: Vec<(String, f64)> = match serde_json::to_value(trim) {
                Ok(serde_json::Value::Object(m)) => m
                    .into_iter()
                    .filter_map(|(k, v)| v.as_f64().map(|x| (k, x)))
                    .collect(),
                _ => Vec::new(),
            };
            let what = format!("mavid linearize {}", a.aircraft.display());
            export::to_mat(&systems, &scalars, &what).map_err(|e| {
                eprintln!("mavid: cannot write {}: {e}", out.display());
                Status::Unusable
            })?
        }
        ExportFormat::Json => {
            let e = Export {
                aircraft: a.aircraft.display().to_string(),
                trim,
                axes: r.axes.name(),
                models: systems.iter().map(|s| s.to_json()).collect(),
            };
            let mut text = serde_json::to_string_pretty(&e).map_err(super::unusable)?;
            text.push('\n');
            text.into_bytes()
        }
    };
    mavid::io::write_output(out, &bytes, a.force).map_err(super::unusable)
}

pub fn run(a: &LinearizeArgs) -> Status {
    if let Err(s) = super::check_outputs(&[a.out.as_deref()], a.force) {
        return s;
    }
    let aircraft = match load_aircraft(&a.aircraft) {
        Ok(x) => x,
        Err(s) => return s,
    };
    let cond = a.condition.condition(Condition::level(13.0, 100.0));
    let atm = a.condition.atmosphere.into();
    let axes: Axes = a.axes.into();
    let r = match analyze(&aircraft, atm, &cond, axes) {
        Ok(r) => r,
        Err(AnalyzeError::Trim(e)) => return report_failure(&e, a.json),
        Err(e) => return super::unusable(e),
    };
    if let (Some(f), Some(out)) = (a.export, &a.out) {
        if let Err(s) = write_export(a, &r, f, out) {
            return s;
        }
    }
    let plant = Plant::new(&aircraft, atm);
    let derivs = decoupled::derivatives(&plant, &r.linear);
    let tb = decoupled::textbook(&plant, &r.linear);
    let names = |s: &[&str]| s.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let full_a = r.linear.a_dyn();
    let full_b = DMatrix::from_fn(12, 4, |i, j| r.linear.b[(i, j)]);
    if a.json {
        print_json(&linearize_summary(&a.aircraft, &r, &derivs, &tb));
        return Status::Success;
    }
    println!("{}: linearized at trim", a.aircraft.display());
    print!("{}", trim_table(&r.trim));
    println!(
        "\nfull model (body axes), Jacobian by central differences, Richardson check {:.1e} (relative)",
        r.linear.check
    );
    print!(
        "{}",
        matrix_table("A", &names(&STATES), &names(&STATES), &full_a)
    );
    println!();
    print!(
        "{}",
        matrix_table("B", &names(&STATES), &names(&INPUTS), &full_b)
    );
    for (title, m, t) in [
        ("longitudinal", &r.lon, &tb.lon),
        ("lateral-directional", &r.lat, &tb.lat),
    ] {
        println!("\n{title} model ({} axes), from the Jacobian", axes.name());
        print!("{}", matrix_table("A", &m.states, &m.states, &m.a));
        print!("{}", matrix_table("B", &m.states, &m.inputs, &m.b));
        println!("{title} model from the textbook derivatives (stability axes)");
        print!("{}", matrix_table("A", &t.states, &t.states, &t.a));
        print!("{}", matrix_table("B", &t.states, &t.inputs, &t.b));
    }
    println!("\ndimensional derivatives (stability axes)");
    let rows: Vec<Vec<String>> = derivs
        .iter()
        .map(|d| {
            let diff = if d.textbook != 0.0 {
                format!(
                    "{:+.1}%",
                    100.0 * (d.jacobian - d.textbook) / d.textbook.abs()
                )
            } else {
                "-".into()
            };
            vec![d.name.to_string(), g6(d.jacobian), g6(d.textbook), diff]
        })
        .collect();
    print!(
        "{}",
        table(&["derivative", "Jacobian", "textbook", "difference"], &rows)
    );
    for (title, an) in [
        ("full model", &r.full),
        ("longitudinal model", &r.lon_modes),
        ("lateral-directional model", &r.lat_modes),
    ] {
        println!("\nmodes of the {title}");
        print!("{}", modes_table(an));
    }
    Status::Success
}
