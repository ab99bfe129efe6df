//! `mavid trim AIRCRAFT --speed V [--altitude h] [--gamma deg] [--bank deg | --turn-rate r]`

use super::args::{load_aircraft, ConditionArgs};
use super::{g6, print_json, table, unusable, Status};
use clap::Args;
use mavid::linear::trim::{self, Condition, Trim, TrimError};
use mavid::linear::{TrimFailure, TrimSummary};
use std::path::PathBuf;

/// Find the steady flight condition (straight, climbing or turning) on the nonlinear plant.
///
/// Exit status 0 trimmed, 1 no trim (the reasons and the closest point are printed), 2 unusable
/// input.
#[derive(Debug, Args)]
pub struct TrimArgs {
    /// Aircraft file (mavid-aircraft TOML).
    pub aircraft: PathBuf,
    #[command(flatten)]
    pub condition: ConditionArgs,
    /// Print JSON (keys alpha, theta, de_sym, thr, beta, phi, residual, ...) instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The trim as a table; values below 1e-12 (solver round-off of quantities that are zero by
/// symmetry) are shown as 0, the JSON keeps them.
pub fn trim_table(t: &Trim) -> String {
    let w = t.rates().map(clean);
    let g6 = |v: f64| g6(clean(v));
    let deg = |v: f64| format!("{} deg", g6(v.to_degrees()));
    let rows: Vec<Vec<String>> = [
        ("speed", g6(t.condition.speed), "m/s".to_string()),
        ("altitude", g6(t.condition.altitude), "m".into()),
        ("gamma", g6(t.condition.gamma), deg(t.condition.gamma)),
        ("alpha", g6(t.alpha), deg(t.alpha)),
        ("theta", g6(t.theta), deg(t.theta)),
        ("beta", g6(t.beta), deg(t.beta)),
        ("phi", g6(t.phi), deg(t.phi)),
        ("turn_rate", g6(t.turn_rate), "rad/s".into()),
        (
            "p, q, r",
            format!("{}, {}, {}", g6(w.x), g6(w.y), g6(w.z)),
            "rad/s".into(),
        ),
        ("de_sym", g6(t.de_sym), deg(t.de_sym)),
        ("de_asy", g6(t.de_asy), deg(t.de_asy)),
        ("dr", g6(t.dr), deg(t.dr)),
        ("thr", g6(t.thr), String::new()),
        (
            "residual",
            format!("{:.3e}", t.residual),
            "max |equation|, SI".into(),
        ),
    ]
    .into_iter()
    .map(|(a, b, c)| vec![a.to_string(), b, c])
    .collect();
    table(&["trim", "value (SI)", ""], &rows)
}

fn clean(v: f64) -> f64 {
    if v.abs() < 1e-12 {
        0.0
    } else {
        v
    }
}

/// Reports a trim failure (stderr, or JSON) and returns the status.
pub fn report_failure(e: &TrimError, json: bool) -> Status {
    match e {
        TrimError::BadCondition(m) => unusable(m),
        TrimError::Failed { reasons, closest } => {
            if json {
                print_json(&TrimFailure::new(reasons, closest));
            } else {
                eprintln!("mavid: no trim:");
                for r in reasons {
                    eprintln!("  - {r}");
                }
                println!("closest point found:");
                print!("{}", trim_table(closest));
            }
            Status::Failed
        }
    }
}

pub fn run(a: &TrimArgs) -> Status {
    let aircraft = match load_aircraft(&a.aircraft) {
        Ok(x) => x,
        Err(s) => return s,
    };
    let cond = a.condition.condition(Condition::level(13.0, 100.0));
    let plant = mavid::dynamics::Plant::new(&aircraft, a.condition.atmosphere.into());
    match trim::trim(&aircraft, &plant, &cond) {
        Ok(t) => {
            if a.json {
                print_json(&TrimSummary::from(&t));
            } else {
                println!(
                    "{}: trimmed in {} iterations",
                    a.aircraft.display(),
                    t.iterations
                );
                print!("{}", trim_table(&t));
            }
            Status::Success
        }
        Err(e) => report_failure(&e, a.json),
    }
}
