//! What each `mavid` subcommand does: argument parsing (clap), printing (tables and `--json`)
//! and exit status, over the library, which never sees the command line. Each subcommand takes
//! its parsed arguments and returns the exit status: 0 success, 1 a check or comparison
//! failed, 2 unusable input or a refused output (error on stderr). Outputs follow one rule
//! ([`mavid::io`]): every command checks its outputs before its work starts
//! ([`check_outputs`], [`check_output_folder`]) and writes them through the library.

pub mod args;
pub mod build;
pub mod check;
pub mod convert;
pub mod design_input;
pub mod diff;
pub mod discover;
pub mod export;
pub mod fit;
pub mod fly;
pub mod freqresp;
pub mod identify;
pub mod inspect;
pub mod linearize;
pub mod loes;
pub mod log_info;
pub mod logs;
pub mod merge;
pub mod modes;
pub mod pipeline;
pub mod progress;
pub mod reconstruct;
pub mod report;
pub mod simulate;
pub mod sources;
pub mod testflight;
pub mod trim;
pub mod validate;

pub use mavid::format::g6;
use std::fmt::Display;
use std::path::Path;

/// Exit status across mavid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Success = 0,
    Failed = 1,
    Unusable = 2,
}

impl Status {
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// Prints an error for unusable input and returns [`Status::Unusable`].
pub fn unusable(e: impl Display) -> Status {
    eprintln!("mavid: error: {e}");
    Status::Unusable
}

/// The preflight of a command's output files, before its work starts
/// ([`mavid::io::check_writable`]): the first one that cannot be written is printed and the
/// command ends with [`Status::Unusable`].
pub fn check_outputs(files: &[Option<&Path>], force: bool) -> Result<(), Status> {
    for p in files.iter().flatten() {
        mavid::io::check_writable(p, force).map_err(unusable)?;
    }
    Ok(())
}

/// The preflight of a command's output folder ([`mavid::io::check_folder`]).
pub fn check_output_folder(dir: &Path, force: bool) -> Result<(), Status> {
    mavid::io::check_folder(dir, force).map_err(unusable)
}

/// Prints a value as pretty JSON on stdout.
pub fn print_json(v: &impl serde::Serialize) {
    use std::io::Write;
    match serde_json::to_string_pretty(v) {
        // A closed pipe (`| head`) is not an error worth a panic.
        Ok(s) => {
            let _ = writeln!(std::io::stdout().lock(), "{s}");
        }
        Err(e) => eprintln!("mavid: error: cannot write JSON: {e}"),
    }
}

/// Parses an angle: a plain number is radians, a number followed by "deg" is degrees
/// ("0.16", "9.24deg").
pub fn parse_angle(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let (num, deg) = match t.strip_suffix("deg") {
        Some(n) => (n.trim(), true),
        None => (t, false),
    };
    let v: f64 = num.parse().map_err(|_| {
        format!("\"{s}\" is not an angle (radians, or degrees with a deg suffix: 5deg)")
    })?;
    if !v.is_finite() {
        return Err(format!("\"{s}\" is not finite"));
    }
    Ok(if deg { v.to_radians() } else { v })
}

/// Parses "N,E,D" (three numbers).
pub fn parse_vec3(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("\"{s}\": expected three numbers N,E,D"));
    }
    let mut v = [0.0_f64; 3];
    for (i, p) in parts.iter().enumerate() {
        v[i] = p
            .parse()
            .map_err(|_| format!("\"{p}\" in \"{s}\" is not a number"))?;
        if !v[i].is_finite() {
            return Err(format!("\"{p}\" in \"{s}\" is not finite"));
        }
    }
    Ok(v)
}

/// A simple fixed-width text table.
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut w: Vec<usize> = header.iter().map(|h| h.len()).collect();
    for r in rows {
        for (i, c) in r.iter().enumerate() {
            if i < w.len() {
                w[i] = w[i].max(c.chars().count());
            }
        }
    }
    let line = |cells: Vec<String>| {
        cells
            .iter()
            .enumerate()
            .map(|(i, c)| {
                if i == 0 {
                    format!("{c:<w$}", w = w[i])
                } else {
                    format!("{c:>w$}", w = w[i])
                }
            })
            .collect::<Vec<_>>()
            .join("  ")
            .trim_end()
            .to_string()
    };
    let mut out = line(header.iter().map(|s| s.to_string()).collect());
    out.push('\n');
    out.push_str(
        &w.iter()
            .map(|&n| "-".repeat(n))
            .collect::<Vec<_>>()
            .join("  "),
    );
    out.push('\n');
    for r in rows {
        out.push_str(&line(r.clone()));
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_parse_in_both_units() {
        assert_eq!(parse_angle("0.5").unwrap(), 0.5);
        assert!((parse_angle("90deg").unwrap() - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!(parse_angle("abc").is_err());
        assert_eq!(parse_vec3("1, 2,-3").unwrap(), [1.0, 2.0, -3.0]);
        assert!(parse_vec3("1,2").is_err());
    }
}
