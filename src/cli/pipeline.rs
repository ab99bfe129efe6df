//! `mavid pipeline [PROJECT_DIR] [--out DIR] [--force] [--quick] [--json]`

use super::{print_json, table, unusable, Status};
use clap::Args;
use mavid::pipeline::PipelineSummary;
use mavid::pipeline::{self, Context, Project, StepStatus};
use std::path::PathBuf;
use std::time::Instant;

/// Run the whole job on a project folder described by its `mavid.toml`: fit, build,
/// trim/linearize, check, identify, validate, discover, fly, report (docs/pipeline.md).
/// Progress on stderr, then a summary (step, status, key figure, time) and the report's path.
///
/// Exit status 0 when every step that ran succeeded, 1 when one failed (a mode out of band, a
/// crashed mission, an error), 2 for an unusable project or an output folder that is not
/// empty without --force.
#[derive(Debug, Args)]
pub struct PipelineArgs {
    /// Project folder with a mavid.toml [default: the repository's AVCAAF example].
    #[arg(default_value = ".")]
    pub project: PathBuf,
    /// Output folder [default: mavid.toml's `out`, relative to the project]; one that is not
    /// empty is refused without --force, and with it the aircraft files there become new
    /// revisions.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
    /// Identify by equation error only, whatever mavid.toml says (seconds instead of
    /// minutes; for trial runs and tests).
    #[arg(long)]
    pub quick: bool,
    /// Print the summary as JSON: project, out, report, pages, seconds, steps[] {step,
    /// status, figure, seconds, products[]}.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &PipelineArgs) -> Status {
    let project = match Project::load(&a.project) {
        Ok(p) => p,
        Err(e) => return unusable(e),
    };
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| project.path(&project.file.out));
    let name = project.file.name.clone();
    let mut ctx = Context::new(project, out.clone(), a.force);
    ctx.quick = a.quick;
    let t0 = Instant::now();
    let records = match pipeline::run(&mut ctx) {
        Ok(r) => r,
        Err(e) => return unusable(e),
    };
    let secs = t0.elapsed().as_secs_f64();
    let pdf = ctx.report.as_ref().map(|w| w.pdf.display().to_string());
    let pages = ctx.report.as_ref().map(|w| w.pages);
    let failed = records.iter().any(|r| r.status == StepStatus::Failed);
    if a.json {
        print_json(&PipelineSummary {
            project: &name,
            out: out.display().to_string(),
            report: pdf.clone(),
            pages,
            seconds: secs,
            success: !failed,
            steps: &records,
        });
    } else {
        let rows: Vec<Vec<String>> = records
            .iter()
            .map(|r| {
                vec![
                    r.step.to_string(),
                    r.status.name().to_string(),
                    r.figure.clone(),
                    format!("{:.1} s", r.seconds),
                ]
            })
            .collect();
        println!("{name}: mavid pipeline into {}", out.display());
        print!(
            "{}",
            table(&["step", "status", "key figure", "time"], &rows)
        );
        println!("total {secs:.1} s");
        match &pdf {
            Some(p) => println!("report: {p}"),
            None => println!("no report written"),
        }
    }
    if failed {
        Status::Failed
    } else {
        Status::Success
    }
}
