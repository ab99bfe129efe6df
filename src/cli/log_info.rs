//! `mavid log-info LOG [--map M] [--rate HZ] [--gap S] [--from T] [--to T] [--json]`: read a
//! flight log (CSV, CSV or MAT through a column map, PX4 ULog through a servo map) and say what
//! is in it: channels, span, rate, NaN rows, gaps, per-channel range; a MAT file without a map:
//! its variables.

use super::{g6, print_json, table, Status};
use clap::Args;
use mavid::ingest::log_summary;
use mavid::ingest::UlogOptions;
use mavid::ingest::{load_log_detailed, LoadOptions, LogSpec};
use std::path::PathBuf;

/// Read a flight log and summarise it (channels, duration, rate, NaN rows, gaps, ranges).
///
/// LOG is a CSV in the conventions.md layout, LOG.csv:MAP.toml (column map), or a PX4 .ulg
/// (with a servo map: LOG.ulg:SERVO.toml or --map). Exit status 0 when read, 2 when not.
#[derive(Debug, Args)]
pub struct LogInfoArgs {
    pub log: LogSpec,
    /// Column map (CSV) or servo map (ULog) for a log given without one.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// ULog: resampling rate (Hz; default the map's, else 100).
    #[arg(long)]
    pub rate: Option<f64>,
    /// ULog: gap threshold (s; default 5 median sample intervals of each topic).
    #[arg(long)]
    pub gap: Option<f64>,
    /// Keep only t >= FROM (s).
    #[arg(long)]
    pub from: Option<f64>,
    /// Keep only t <= TO (s).
    #[arg(long)]
    pub to: Option<f64>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &LogInfoArgs) -> Status {
    if a.map.is_none() && a.log.map.is_none() && mavid::ingest::is_mat(&a.log.path) {
        return mat_variables(a);
    }
    let opts = LoadOptions {
        map: a.map.clone(),
        ulog: UlogOptions {
            rate: a.rate,
            gap: a.gap,
        },
        from: a.from,
        to: a.to,
        implausible_as_warnings: true,
    };
    let loaded = match load_log_detailed(&a.log, &opts) {
        Ok(l) => l,
        Err(e) => return super::unusable(e),
    };
    let sum = match log_summary(&loaded) {
        Ok(s) => s,
        Err(e) => return super::unusable(e),
    };
    if a.json {
        print_json(&sum);
    } else {
        println!(
            "{}: {} rows, t = {} .. {} s ({} s), {} Hz",
            sum.file,
            sum.rows,
            g6(sum.t_start),
            g6(sum.t_end),
            g6(sum.duration),
            g6(sum.rate_hz)
        );
        if let Some(m) = &loaded.map {
            println!("map {}", m.display());
        }
        println!(
            "{} row(s) with NaN in required channels; {} time gap(s) longer than 5 sample intervals",
            sum.nan_rows,
            sum.gaps.len()
        );
        let rows: Vec<Vec<String>> = sum
            .channels
            .iter()
            .map(|c| vec![c.name.clone(), g6(c.min), g6(c.max), c.nan.to_string()])
            .collect();
        print!("{}", table(&["channel", "min", "max", "NaN"], &rows));
        if !loaded.topics.is_empty() {
            let rows: Vec<Vec<String>> = loaded
                .topics
                .iter()
                .map(|r| {
                    vec![
                        format!("{} {}", r.topic, r.instance),
                        r.messages.to_string(),
                        format!("{:.2}", r.rate_hz),
                        r.gaps.len().to_string(),
                        r.channels.join(" "),
                    ]
                })
                .collect();
            print!(
                "{}",
                table(&["topic", "messages", "Hz", "gaps", "channels"], &rows)
            );
        }
        for w in sum.warnings {
            println!("warning: {w}");
        }
    }
    Status::Success
}

/// A MAT file without a column map: its variables (name, class, dimensions), so that a map
/// can be written for it.
fn mat_variables(a: &LogInfoArgs) -> Status {
    let m = match mavid::ingest::MatFile::read(&a.log.path) {
        Ok(m) => m,
        Err(e) => return super::unusable(e),
    };
    let rows: Vec<Vec<String>> = m
        .listing()
        .into_iter()
        .map(|(n, c, d)| vec![n, c, d])
        .collect();
    if a.json {
        let vars: Vec<serde_json::Value> = rows
            .iter()
            .map(|r| serde_json::json!({"name": r[0], "class": r[1], "dims": r[2]}))
            .collect();
        print_json(&serde_json::json!({"file": m.file, "variables": vars, "warnings": m.warnings}));
        return Status::Success;
    }
    println!(
        "{}: MAT file, {} variable(s); read it as a log through a column map (LOG.mat:MAP.toml)",
        m.file,
        rows.len()
    );
    print!("{}", table(&["variable", "class", "dims"], &rows));
    for w in &m.warnings {
        println!("warning: {w}");
    }
    Status::Success
}
