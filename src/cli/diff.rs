//! `mavid diff A B`: terms added, removed, changed; geometry and mass changes.

use super::{g6, print_json, table, unusable, Status};
use clap::Args;
use mavid::model::diff;
use mavid::model::DiffSummary;
use std::path::PathBuf;

/// Compare two aircraft files. Exit status 0 when they are the same model, 1 when they differ.
#[derive(Debug, Args)]
pub struct DiffArgs {
    pub a: PathBuf,
    pub b: PathBuf,
    #[arg(long)]
    pub json: bool,
}

/// "old -> new" where they differ, the value alone where they agree.
fn pair(old: String, new: String) -> String {
    if old == new {
        old
    } else {
        format!("{old} -> {new}")
    }
}

pub fn run(args: &DiffArgs) -> Status {
    let load = |p: &PathBuf| mavid::model::load(p).map(|x| x.0);
    let (a, b) = match (load(&args.a), load(&args.b)) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => return unusable(e),
    };
    let d = diff(&a, &b);
    if args.json {
        print_json(&DiffSummary {
            a: args.a.display().to_string(),
            b: args.b.display().to_string(),
            identical: d.is_empty(),
            diff: &d,
        });
    } else if d.is_empty() {
        println!(
            "{} and {} are the same model",
            args.a.display(),
            args.b.display()
        );
    } else {
        let o = |v: Option<f64>| v.map_or("-".to_string(), g6);
        let mut rows = Vec::new();
        for (kind, list) in [
            ("added", &d.added),
            ("removed", &d.removed),
            ("changed", &d.changed),
        ] {
            for t in list.iter() {
                rows.push(vec![
                    kind.to_string(),
                    format!("{} {}", t.coef, t.term),
                    pair(o(t.old_value), o(t.new_value)),
                    pair(o(t.old_sigma), o(t.new_sigma)),
                    pair(
                        t.old_source.clone().unwrap_or("-".into()),
                        t.new_source.clone().unwrap_or("-".into()),
                    ),
                ]);
            }
        }
        for f in &d.fields {
            rows.push(vec![
                "changed".into(),
                f.field.clone(),
                format!("{} -> {}", f.old, f.new),
                String::new(),
                String::new(),
            ]);
        }
        print!(
            "{}",
            table(&["", "what", "value", "sigma", "source"], &rows)
        );
    }
    if d.is_empty() {
        Status::Success
    } else {
        Status::Failed
    }
}
