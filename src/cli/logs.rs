//! The flight-log arguments that identify, validate and discover share (one flattened group).

use clap::Args;
use mavid::ingest::FlightLog;
use mavid::ingest::{load_logs, LoadError, LoadOptions, LogSpec};
use std::path::PathBuf;

/// Flight logs and the segment of them to use.
#[derive(Debug, Args)]
pub struct LogArgs {
    /// Flight logs: CSV in the conventions layout (plain or .csv.gz), CSV with a column map as
    /// `FILE.csv:MAP.toml`, or PX4 .ulg. Several logs pool their data.
    #[arg(long, required = true, num_args = 1..)]
    pub log: Vec<String>,
    /// Column map applied to every CSV log without its own.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Use only t >= FROM (s).
    #[arg(long)]
    pub from: Option<f64>,
    /// Use only t <= TO (s).
    #[arg(long)]
    pub to: Option<f64>,
}

impl LogArgs {
    /// Loads the logs with the shared column map and segment, and prints their warnings.
    pub fn load(&self) -> Result<(Vec<LogSpec>, Vec<FlightLog>), LoadError> {
        let specs: Vec<LogSpec> = self.log.iter().map(|s| LogSpec::parse(s)).collect();
        let opts = LoadOptions {
            map: self.map.clone(),
            from: self.from,
            to: self.to,
            ..LoadOptions::default()
        };
        let logs = load_logs(&specs, &opts)?;
        for l in &logs {
            for w in &l.warnings {
                eprintln!("mavid: warning: {w}");
            }
        }
        Ok((specs, logs))
    }
}
