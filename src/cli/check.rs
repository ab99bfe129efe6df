//! `mavid check AIRCRAFT --spec modes.toml [--speed V --altitude h ...] [--json]`

use super::args::{load_aircraft, AxesArg, ConditionArgs};
use super::trim::report_failure;
use super::{g6, print_json, table, unusable, Status};
use clap::Args;
use mavid::linear::check::{evaluate, read_spec};
use mavid::linear::{analyze, AnalyzeError};
use mavid::linear::{CheckResult, CheckSummary};
use std::path::PathBuf;

/// Check the modes (and optionally the trim) of an aircraft against a spec of bands, for CI.
///
/// Exit status 0 when every band holds, 1 when one does not (or the aircraft no longer trims
/// at the spec's condition), 2 for unusable input. The condition comes from the spec's
/// [condition] table; options given here override it.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Aircraft file (mavid-aircraft TOML).
    pub aircraft: PathBuf,
    /// Spec of bands (TOML: [condition], [trim], [[mode]] with name, wn, zeta, model).
    #[arg(long)]
    pub spec: PathBuf,
    #[command(flatten)]
    pub condition: ConditionArgs,
    /// Axes of the decoupled models (bands with model = "longitudinal" / "lateral").
    #[arg(long, value_enum, default_value = "stability")]
    pub axes: AxesArg,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &CheckArgs) -> Status {
    let spec = match read_spec(&a.spec) {
        Ok(s) => s,
        Err(e) => return unusable(e),
    };
    let aircraft = match load_aircraft(&a.aircraft) {
        Ok(x) => x,
        Err(s) => return s,
    };
    let cond = a.condition.condition(spec.condition.condition());
    let r = match analyze(
        &aircraft,
        a.condition.atmosphere.into(),
        &cond,
        a.axes.into(),
    ) {
        Ok(r) => r,
        Err(AnalyzeError::Trim(e)) => return report_failure(&e, a.json),
        Err(e) => return unusable(e),
    };
    let rows = evaluate(&spec, &r);
    let pass = rows.iter().all(|r| r.pass);
    if a.json {
        print_json(&CheckSummary {
            aircraft: a.aircraft.display().to_string(),
            spec: a.spec.display().to_string(),
            condition: (&cond).into(),
            result: CheckResult::new(&rows),
        });
    } else {
        let body: Vec<Vec<String>> = rows
            .iter()
            .map(|r| {
                vec![
                    r.model.clone(),
                    r.item.clone(),
                    r.quantity.clone(),
                    r.value.map_or("not found".into(), g6),
                    format!("[{}, {}]", g6(r.lo), g6(r.hi)),
                    if r.pass { "pass" } else { "FAIL" }.into(),
                ]
            })
            .collect();
        println!(
            "{} against {} at {} m/s, {} m",
            a.aircraft.display(),
            a.spec.display(),
            g6(cond.speed),
            g6(cond.altitude)
        );
        print!(
            "{}",
            table(
                &[
                    "model",
                    "mode / trim",
                    "quantity",
                    "value",
                    "band",
                    "result"
                ],
                &body
            )
        );
        let failed = rows.iter().filter(|r| !r.pass).count();
        if failed == 0 {
            println!("all {} checks pass", rows.len());
        } else {
            println!("{failed} of {} checks FAIL", rows.len());
        }
    }
    if pass {
        Status::Success
    } else {
        Status::Failed
    }
}
