//! `mavid log-info LOG [--map M] [--rate HZ] [--gap S] [--from T] [--to T] [--json]`: read a
//! flight log (CSV, CSV or MAT through a column map, PX4 ULog or ArduPilot DataFlash through a
//! servo map) and say what is in it: channels, span, rate, NaN rows, gaps, per-channel range. A
//! ULog or DataFlash log given without a map is listed instead: its topics or messages,
//! fields, rates and spans ([`mavid::ingest::list_log`]); a MAT file without a map: its
//! variables.

use super::{g6, print_json, table, Status};
use clap::Args;
use mavid::ingest::log_summary;
use mavid::ingest::{list_log, load_log_detailed, LoadOptions, LogListing, LogSpec};

/// Read a flight log and summarise it (channels, duration, rate, NaN rows, gaps, ranges).
///
/// LOG is a CSV in the conventions.md layout, LOG.csv:MAP.toml (column map), a PX4 .ulg or an
/// ArduPilot DataFlash .bin/.log (with a servo map: LOG.ulg:SERVO.toml or --map). A .ulg or
/// DataFlash log without a map is listed: its topics or messages with their fields, message
/// counts, rates and time spans. Exit status 0 when read, 2 when not.
#[derive(Debug, Args)]
pub struct LogInfoArgs {
    pub log: LogSpec,
    #[command(flatten)]
    pub read: super::args::LogReadArgs,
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
    if a.read.map.is_none() && a.log.map.is_none() && mavid::ingest::is_mat(&a.log.path) {
        return mat_variables(a);
    }
    if a.log.map.is_none() && a.read.map.is_none() {
        match list_log(&a.log.path) {
            Ok(Some(l)) => return print_listing(&l, a.json),
            Ok(None) => {}
            Err(e) => return super::unusable(e),
        }
    }
    let opts = LoadOptions {
        from: a.from,
        to: a.to,
        implausible_as_warnings: true,
        ..a.read.options()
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

/// Prints a log read without a map: one row per topic or message, then each one's fields
/// (a closed pipe ends the printing, it is no error).
fn print_listing(l: &LogListing, json: bool) -> Status {
    use std::io::Write;
    if json {
        print_json(l);
        return Status::Success;
    }
    let kind = serde_json::to_value(l.format)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default();
    let mut text = format!(
        "{}: {kind} log, {} topic(s) or message(s), {} parameter(s); no map given, listed (a servo map reads it as a flight log)\n",
        l.file,
        l.topics.len(),
        l.params
    );
    let opt = |x: Option<f64>| x.map_or("-".to_string(), g6);
    let rows: Vec<Vec<String>> = l
        .topics
        .iter()
        .map(|t| {
            vec![
                format!("{} {}", t.name, t.instance),
                t.messages.to_string(),
                t.rate_hz.map_or("-".into(), |r| format!("{r:.2}")),
                opt(t.t_start),
                opt(t.t_end),
                t.fields.len().to_string(),
            ]
        })
        .collect();
    text.push_str(&table(
        &["topic", "messages", "Hz", "t start", "t end", "fields"],
        &rows,
    ));
    for t in &l.topics {
        let fields: Vec<String> = t
            .fields
            .iter()
            .map(|f| match &f.unit {
                Some(u) => format!("{} [{u}]", f.name),
                None => f.name.clone(),
            })
            .collect();
        text.push_str(&format!(
            "{} {}: {}\n",
            t.name,
            t.instance,
            fields.join(", ")
        ));
    }
    for w in &l.warnings {
        text.push_str(&format!("warning: {w}\n"));
    }
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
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
