//! `mavid log-info LOG [--map M] [--rate HZ] [--gap S] [--from T] [--to T] [--json]`: read a
//! flight log (CSV, CSV through a column map, PX4 ULog through a servo map) and say what is
//! in it: channels, span, rate, NaN rows, gaps, per-channel range.

use super::{g6, print_json, table, Status};
use clap::Args;
use mavid::ingest::load::{load_log_detailed, LoadOptions, LogSpec};
use mavid::ingest::log::REQUIRED;
use mavid::ingest::px4::UlogOptions;
use serde_json::json;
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

fn min_max(v: &[f64]) -> (f64, f64, usize) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut nan = 0;
    for &x in v {
        if x.is_nan() {
            nan += 1;
        } else {
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    (lo, hi, nan)
}

pub fn run(a: &LogInfoArgs) -> Status {
    let opts = LoadOptions {
        map: a.map.clone(),
        ulog: UlogOptions {
            rate: a.rate,
            gap: a.gap,
        },
        from: a.from,
        to: a.to,
    };
    let loaded = match load_log_detailed(&a.log, &opts) {
        Ok(l) => l,
        Err(e) => return super::unusable(e),
    };
    let log = &loaded.log;
    let t = log.t();
    let n = t.len();
    if n == 0 {
        return super::unusable(format!("{}: the log has no rows", log.table.path.display()));
    }
    let (t0, t1) = (t[0], t[n - 1]);
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_by(f64::total_cmp);
    let median = d.get(d.len() / 2).copied().unwrap_or(f64::NAN);
    let gaps: Vec<(f64, f64)> = t
        .windows(2)
        .filter(|w| w[1] - w[0] > 5.0 * median)
        .map(|w| (w[0], w[1] - w[0]))
        .collect();
    let nan_rows = log.table.nan_lines(&REQUIRED).len();
    let file = log.table.path.display().to_string();
    let chans: Vec<(String, (f64, f64, usize))> = log
        .table
        .names()
        .iter()
        .filter(|c| c.as_str() != "t")
        .map(|c| (c.clone(), min_max(log.table.get(c).unwrap_or_default())))
        .collect();
    if a.json {
        let mut channels = serde_json::Map::new();
        for (c, (lo, hi, nan)) in &chans {
            let f = |x: f64| if x.is_finite() { json!(x) } else { json!(null) };
            channels.insert(c.clone(), json!({"min": f(*lo), "max": f(*hi), "nan": nan}));
        }
        print_json(&json!({
            "file": file,
            "format": loaded.kind,
            "map": loaded.map.as_ref().map(|m| m.display().to_string()),
            "rows": n,
            "t_start": t0,
            "t_end": t1,
            "duration": t1 - t0,
            "rate_hz": 1.0 / median,
            "nan_rows": nan_rows,
            "gaps": gaps.iter().map(|(t, l)| json!({"t": t, "length": l})).collect::<Vec<_>>(),
            "channels": channels,
            "topics": loaded.topics,
            "warnings": log.warnings,
        }));
    } else {
        println!(
            "{file}: {} rows, t = {} .. {} s ({} s), {} Hz",
            n,
            g6(t0),
            g6(t1),
            g6(t1 - t0),
            g6(1.0 / median)
        );
        if let Some(m) = &loaded.map {
            println!("map {}", m.display());
        }
        println!(
            "{nan_rows} row(s) with NaN in required channels; {} time gap(s) longer than 5 sample intervals",
            gaps.len()
        );
        let rows: Vec<Vec<String>> = chans
            .iter()
            .map(|(c, (lo, hi, nan))| vec![c.clone(), g6(*lo), g6(*hi), nan.to_string()])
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
        for w in &log.warnings {
            println!("warning: {w}");
        }
    }
    Status::Success
}
