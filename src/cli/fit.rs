//! `mavid fit SWEEP.csv... [--out fits.toml] [--json]`: least-squares fits of wind-tunnel
//! sweeps, one per coefficient present, with the alpha order chosen by the data.

use super::{g6, print_json, table, unusable, Status};
use clap::Args;
use mavid::fit::fit_summary;
use mavid::fit::{fit_files, fits_file, Constraint, FitOptions};
use std::path::PathBuf;

/// Fit wind-tunnel sweeps: per coefficient (CL, CD, CY, Cl, Cm, Cn) a polynomial in alpha of the
/// order the data supports (backward F-tests, up to 4; PSE shown), linear terms in every other
/// condition that varies (beta, de_sym, de_asy, dr, V), alpha products where significant.
/// Terms are per radian whatever units the sweep used (`NAME_deg` columns are degrees).
///
/// Exit status 0 when fitted (anomalies are reported, not failures), 2 for unusable input.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// Sweep CSV files (condition columns alpha, beta, de_sym, de_asy, dr, V; coefficient
    /// columns). A condition column a file lacks is taken as 0 in that file.
    #[arg(required = true)]
    pub sweeps: Vec<PathBuf>,
    /// Write the fits to this file (format "mavid-fits"), usable as a `mavid build` source.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
    /// Print JSON: fits.<coef>.order, .terms[] {term, value, sigma, t}, .r2, .rms, .cond, .n.
    #[arg(long)]
    pub json: bool,
    /// Huber M-estimation by iteratively reweighted least squares (resists outliers).
    #[arg(long)]
    pub robust: bool,
    /// A sign or bound constraint, solved as a QP: COEF:TERM<=VALUE or COEF:TERM>=VALUE
    /// (e.g. "Cm:alpha<=0"). Repeatable.
    #[arg(long = "constrain", value_name = "COEF:TERM<=V")]
    pub constrain: Vec<String>,
    /// Highest alpha order tried (0..4).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u8).range(0..=4))]
    pub max_order: u8,
    /// Significance level of the F-tests that choose the order and the alpha products.
    #[arg(long, default_value_t = 0.01)]
    pub level: f64,
}

pub fn run(a: &FitArgs) -> Status {
    if let Err(s) = super::check_outputs(&[a.out.as_deref()], a.force) {
        return s;
    }
    if !(a.level > 0.0 && a.level <= 1.0) {
        return unusable(format!(
            "--level {}: a significance level is above 0 and at most 1",
            a.level
        ));
    }
    let mut constraints = Vec::new();
    for c in &a.constrain {
        match Constraint::parse(c) {
            Ok(c) => constraints.push(c),
            Err(e) => return unusable(e),
        }
    }
    let opt = FitOptions {
        max_order: a.max_order as usize,
        level: a.level,
        robust: a.robust,
        constraints,
    };
    let (data, fits) = match fit_files(&a.sweeps, &opt) {
        Ok(x) => x,
        Err(e) => return unusable(e),
    };
    let inputs: Vec<String> = a.sweeps.iter().map(|p| p.display().to_string()).collect();
    if let Some(out) = &a.out {
        let text = match fits_file::to_toml(&inputs, &fits) {
            Ok(t) => t,
            Err(e) => return unusable(format!("{}: {e}", out.display())),
        };
        if let Err(e) = mavid::io::write_output(out, text.as_bytes(), a.force) {
            return unusable(e);
        }
    }
    if a.json {
        print_json(&fit_summary(&inputs, &data, &fits, a.out.as_deref()));
    } else {
        println!(
            "{} point(s) from {}; terms per radian{}",
            data.points.len(),
            inputs.join(", "),
            if a.robust {
                "; robust (Huber IRLS)"
            } else {
                ""
            }
        );
        for n in &data.notes {
            println!("note: {n}");
        }
        for f in &fits {
            println!(
                "\n{}: n = {}, R^2 = {:.5}, RMS = {}, condition number = {}",
                f.coef,
                f.n,
                f.r2,
                g6(f.rms),
                g6(f.cond)
            );
            println!("  {}", f.order_reason);
            let rows: Vec<Vec<String>> = f
                .terms
                .iter()
                .map(|t| {
                    vec![
                        format!("  {}", t.name),
                        g6(t.value),
                        g6(t.sigma),
                        format!("{:.2}", t.t),
                        if t.at_bound {
                            "at bound".into()
                        } else {
                            String::new()
                        },
                    ]
                })
                .collect();
            print!("{}", table(&["  term", "value", "sigma", "t", ""], &rows));
            for an in &f.anomalies {
                println!("  ANOMALY: {an}");
            }
            for n in &f.notes {
                println!("  note: {n}");
            }
        }
        if let Some(out) = &a.out {
            println!("\nwrote {}", out.display());
        }
    }
    Status::Success
}
