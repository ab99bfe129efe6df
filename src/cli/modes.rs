//! `mavid modes MATRIX.csv --states u,w,q,theta [--speed V --span b --chord c] [--json]`

use super::{g6, print_json, table, unusable, Status};
use clap::Args;
use mavid::linear::modes::{analyze, parse_matrix_csv, Analysis, Scales};
use mavid::linear::modes_summary;
use nalgebra::DMatrix;
use std::path::PathBuf;

/// Modal analysis of a state matrix given by the user (from AVL, JSBSim, a paper).
///
/// The CSV holds the rows of A, comma-separated, no header ('#' lines are skipped). Modes are
/// named from their eigenvectors; with --speed, --span and --chord the eigenvectors are shown
/// in the thesis' non-dimensional states (u/V, p b/2V, q c/2V, ...).
#[derive(Debug, Args)]
pub struct ModesArgs {
    /// State matrix, CSV.
    pub matrix: PathBuf,
    /// State names in row order, comma-separated. Known: u, v, w, V, alpha, beta, p, q, r, phi,
    /// theta, psi, n, e, h, d.
    #[arg(long, value_delimiter = ',', required = true)]
    pub states: Vec<String>,
    /// Reference (trim) speed V0 (m/s) [default: read from the matrix when it can be].
    #[arg(long)]
    pub speed: Option<f64>,
    /// Span b (m), for non-dimensional p and r.
    #[arg(long)]
    pub span: Option<f64>,
    /// Mean chord c (m), for non-dimensional q.
    #[arg(long)]
    pub chord: Option<f64>,
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
}

/// A matrix as a text table with row and column names.
pub fn matrix_table(title: &str, rows: &[String], cols: &[String], m: &DMatrix<f64>) -> String {
    let mut header: Vec<&str> = vec![title];
    header.extend(cols.iter().map(String::as_str));
    let body: Vec<Vec<String>> = (0..m.nrows())
        .map(|i| {
            let mut r = vec![rows[i].clone()];
            r.extend((0..m.ncols()).map(|j| g6(m[(i, j)])));
            r
        })
        .collect();
    table(&header, &body)
}

/// Modal table: name, eigenvalue, wn, zeta, period, time to half / double.
pub fn modes_table(an: &Analysis) -> String {
    let opt = |v: Option<f64>| v.map_or("-".to_string(), g6);
    let rows: Vec<Vec<String>> = an
        .modes
        .iter()
        .map(|m| {
            let ev = if m.eigenvalue[1] != 0.0 {
                format!("{} +- {}i", g6(m.eigenvalue[0]), g6(m.eigenvalue[1]))
            } else {
                g6(m.eigenvalue[0])
            };
            vec![
                m.name.clone(),
                ev,
                g6(m.wn),
                g6(m.zeta),
                opt(m.period),
                opt(m.time_to_half),
                opt(m.time_to_double),
            ]
        })
        .collect();
    table(
        &[
            "mode",
            "eigenvalue (1/s)",
            "wn (rad/s)",
            "zeta",
            "period (s)",
            "t_half (s)",
            "t_double (s)",
        ],
        &rows,
    )
}

/// Eigenvectors in polar form, one column pair per mode.
pub fn vectors_table(an: &Analysis) -> String {
    let mut header = vec!["state".to_string()];
    for m in &an.modes {
        header.push(format!("{} |.|", m.name));
        header.push("phase (deg)".into());
    }
    let rows: Vec<Vec<String>> = an
        .states
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut r = vec![s.clone()];
            for m in &an.modes {
                let c = &m.eigenvector[i];
                r.push(format!("{:.4}", c.magnitude));
                r.push(format!("{:.2}", c.phase_deg));
            }
            r
        })
        .collect();
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    table(&h, &rows)
}

pub fn run(a: &ModesArgs) -> Status {
    let text = match mavid::ingest::read_text(&a.matrix) {
        Ok(t) => t,
        Err(e) => return unusable(format!("{}: {e}", a.matrix.display())),
    };
    let m = match parse_matrix_csv(&text) {
        Ok(m) => m,
        Err(e) => return unusable(format!("{}: {e}", a.matrix.display())),
    };
    for (flag, v) in [
        ("--speed", a.speed),
        ("--span", a.span),
        ("--chord", a.chord),
    ] {
        if let Some(v) = v {
            if !(v > 0.0 && v.is_finite()) {
                return unusable(format!("{flag} must be positive, got {v}"));
            }
        }
    }
    let scales = Scales {
        v0: a.speed,
        b: a.span,
        c: a.chord,
    };
    let an = match analyze(&m, &a.states, &scales) {
        Ok(an) => an,
        Err(e) => {
            return unusable(format!(
                "{}: {e}{}",
                a.matrix.display(),
                if matches!(e, mavid::linear::modes::ModesError::UnknownState(_)) {
                    String::new()
                } else {
                    format!(" (states: {})", a.states.join(","))
                }
            ))
        }
    };
    if a.json {
        print_json(&modes_summary(&a.matrix, &m, &an));
        return Status::Success;
    }
    print!("{}", matrix_table("A", &an.states, &an.states, &m));
    println!();
    print!("{}", modes_table(&an));
    let nd = an.modes.iter().all(|m| m.nondimensional);
    println!(
        "\neigenvectors ({}), each scaled to its reference state = 1 at 0 deg",
        if nd {
            "non-dimensional: u/V0, q c/2V0, p b/2V0, ..."
        } else {
            "SI units"
        }
    );
    print!("{}", vectors_table(&an));
    Status::Success
}
