//! `mavid sources MANIFEST.toml`: every source's value of every derivative side by side (the
//! form of thesis Table 5-4), the one the build would take, and disagreements flagged.

use super::{g6, print_json, table, unusable, Status};
use clap::Args;
use mavid::build::{local_slopes, sources_summary};
use std::path::PathBuf;

/// Print all sources of a manifest side by side for every derivative, mark the chosen one
/// (`*`), and flag values that disagree beyond their uncertainties (2 combined sigmas; a source
/// without a sigma counts as +-10% unless [choose].relative_uncertainty says otherwise).
///
/// Exit status 0 (disagreements are reported, not failures), 2 for unusable input.
#[derive(Debug, Args)]
pub struct SourcesArgs {
    pub manifest: PathBuf,
    /// Also print each source's local slope dC/dalpha at this angle of attack (radians, or
    /// degrees with a deg suffix: 5deg), the form of Table 5-4's alpha rows.
    #[arg(long, value_parser = super::parse_angle)]
    pub alpha: Option<f64>,
    /// Print JSON: derivatives[] {coef, term, values.<source> {value, sigma}, chosen, disagree,
    /// absent.<source> (why the source's file lacks the term)}.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &SourcesArgs) -> Status {
    let l = match mavid::build::Characterization::read(&a.manifest) {
        Ok(l) => l,
        Err(e) => return unusable(e),
    };
    let rows = mavid::build::side_by_side(&l);
    let names: Vec<String> = l.aero.iter().map(|s| s.name.clone()).collect();
    if a.json {
        print_json(&sources_summary(&a.manifest, &l, &rows, a.alpha));
        return Status::Success;
    }
    let slopes = a.alpha.map(|a0| local_slopes(&l, a0)).unwrap_or_default();
    let mut header: Vec<String> = vec!["derivative".into()];
    header.extend(names.iter().cloned());
    header.push("flag".into());
    let rows_txt: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let mut v = vec![format!("{} {}", r.coef, r.term)];
            for n in &names {
                let cell = match r.offers.iter().find(|(m, _)| m == n) {
                    None if r.absent.iter().any(|(m, _)| m == n) => "absent".to_string(),
                    None => "-".to_string(),
                    Some((_, o)) => {
                        let mut s = g6(o.value);
                        if let Some(sg) = o.sigma {
                            s.push_str(&format!(" +- {}", g6(sg)));
                        }
                        if r.chosen.as_deref() == Some(n.as_str()) {
                            s.push_str(" *");
                        }
                        s
                    }
                };
                v.push(cell);
            }
            let mut flag = String::new();
            if !r.disagree.is_empty() {
                flag = r
                    .disagree
                    .iter()
                    .map(|(x, y, k)| format!("{x}/{y} differ {k:.1} sigma"))
                    .collect::<Vec<_>>()
                    .join("; ");
            }
            if !r.in_model {
                flag = if flag.is_empty() {
                    "not in model".into()
                } else {
                    format!("{flag}; not in model")
                };
            }
            v.push(flag);
            v
        })
        .collect();
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    println!(
        "{}: per radian, mavid body axes; * = used by `mavid build`",
        a.manifest.display()
    );
    print!("{}", table(&h, &rows_txt));
    if let Some(a0) = a.alpha {
        println!("\nlocal slopes at alpha = {:.4} deg (polynomials differentiated; a VLM slope is its own, at its run state):", a0.to_degrees());
        let mut derivs: Vec<String> = slopes.iter().map(|x| x.derivative.clone()).collect();
        derivs.dedup();
        let rows2: Vec<Vec<String>> = derivs
            .iter()
            .map(|d| {
                let mut v = vec![d.clone()];
                for n in &names {
                    v.push(
                        slopes
                            .iter()
                            .find(|x| &x.derivative == d && &x.source == n)
                            .map_or("-".into(), |x| g6(x.value)),
                    );
                }
                v
            })
            .collect();
        let mut h2: Vec<&str> = vec!["derivative"];
        h2.extend(names.iter().map(String::as_str));
        print!("{}", table(&h2, &rows2));
    }
    let n_dis = rows.iter().filter(|r| !r.disagree.is_empty()).count();
    println!(
        "{n_dis} of {} derivatives have sources that disagree beyond their uncertainties",
        rows.len()
    );
    for s in &l.aero {
        for an in &s.anomalies {
            println!("anomaly ({}): {an}", s.name);
        }
        for n in &s.notes {
            println!("note ({}): {n}", s.name);
        }
        for ((coef, term), why) in &s.absent {
            println!("absent ({}): {coef} {term}: {why}", s.name);
        }
    }
    Status::Success
}
