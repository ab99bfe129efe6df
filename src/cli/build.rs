//! `mavid build MANIFEST.toml -o aircraft.toml [--force]`: one versioned aircraft file from
//! the characterization sources a manifest names (rules in [`mavid::build`]).

use super::{g6, print_json, table, unusable, Status};
use clap::Args;
use mavid::build::{build_summary, Built};
use mavid::model;
use std::path::PathBuf;

/// Build an aircraft file from a manifest: sources (wind-tunnel sweeps or fits, Tornado, AVL,
/// CAD mass data, fixed values), the model's terms, and per term the source that wins.
///
/// Exit status 0 when written, 1 when the built model fails validation (nothing written),
/// 2 for unusable input or an existing output without --force.
#[derive(Debug, Args)]
pub struct BuildArgs {
    pub manifest: PathBuf,
    /// The aircraft file to write (over an existing one, with --force: its child revision).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
    /// Print JSON: out, revision, hash, mass, terms[] {coef, term, value, sigma, from, source}.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &BuildArgs) -> Status {
    if let Err(s) = super::check_outputs(&[Some(&a.out)], a.force) {
        return s;
    }
    let loaded = match mavid::build::Characterization::read(&a.manifest) {
        Ok(l) => l,
        Err(e) => return unusable(e),
    };
    let (built, choices, mut notes) = match loaded.build() {
        Ok(x) => x,
        Err(e) => return unusable(e),
    };
    let command = format!(
        "mavid build {} -o {}{}",
        a.manifest.display(),
        a.out.display(),
        if a.force { " --force" } else { "" }
    );
    let previous = match (a.out.exists(), model::load(&a.out)) {
        (true, Ok((parent, _))) => Some(parent),
        (exists, _) => {
            if exists {
                notes.push(format!(
                    "{} was not a valid aircraft file: replaced as revision 1",
                    a.out.display()
                ));
            }
            None
        }
    };
    let ac = model::rebuilt(
        &built,
        previous.as_ref(),
        &command,
        &loaded.inputs,
        &a.manifest,
    );
    let mut report = model::check_str(&ac.to_toml(), &a.out);
    if !report.errors.is_empty() {
        for e in &report.errors {
            eprintln!("mavid: built model is invalid: {e}");
        }
        return Status::Failed;
    }
    let mut warnings = loaded.absent_warnings(&choices);
    warnings.append(&mut report.warnings);
    report.warnings = warnings;
    if let Err(e) = model::save(&ac, &a.out, a.force) {
        return unusable(e);
    }
    let m = ac.mass;
    if a.json {
        print_json(&build_summary(Built {
            manifest: &a.manifest,
            loaded: &loaded,
            aircraft: &ac,
            out: &a.out,
            choices: &choices,
            notes: &notes,
            warnings: &report.warnings,
        }));
    } else {
        println!(
            "{}: {} revision {} from {}",
            a.out.display(),
            ac.name,
            ac.revision,
            a.manifest.display()
        );
        println!(
            "mass m = {} kg ({}); inertia from {} ({}), body axes: Ixx {} Iyy {} Izz {} Ixy {} Ixz {} Iyz {} kg m^2",
            g6(m.m), loaded.mass_value.1, loaded.inertia.1, loaded.inertia.0.file,
            g6(m.ixx), g6(m.iyy), g6(m.izz), g6(m.ixy), g6(m.ixz), g6(m.iyz)
        );
        for (what, list) in [
            ("geometry", &loaded.manifest.geometry_sources),
            ("propulsion", &loaded.manifest.propulsion_sources),
        ] {
            if !list.is_empty() {
                println!("{what} from: {}", list.join("; "));
            }
        }
        let rows: Vec<Vec<String>> = choices
            .iter()
            .map(|c| {
                vec![
                    c.coef.to_string(),
                    c.term.to_string(),
                    c.offer.as_ref().map_or("-".into(), |o| g6(o.value)),
                    c.offer
                        .as_ref()
                        .and_then(|o| o.sigma)
                        .map_or("-".into(), g6),
                    c.source.clone().unwrap_or_else(|| "(left out)".into()),
                    c.why.clone(),
                ]
            })
            .collect();
        print!(
            "{}",
            table(&["coef", "term", "value", "sigma", "from", "why"], &rows)
        );
        for n in &notes {
            println!("note: {n}");
        }
        for w in &report.warnings {
            println!("warning: {w}");
        }
    }
    Status::Success
}
