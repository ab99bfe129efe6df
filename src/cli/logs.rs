//! The flight-log arguments that identify, validate and discover share (one flattened group).

use clap::Args;
use mavid::airdata::{complete_logs, AirDataSummary, Options};
use mavid::ingest::{load_logs, LoadOptions, LogSpec};
use mavid::ingest::{ColumnsRead, FlightLog};
use mavid::model::Aircraft;
use std::path::PathBuf;

/// Flight logs and the segment of them to use.
#[derive(Debug, Args)]
pub struct LogArgs {
    /// Flight logs: CSV in the conventions layout (plain or .csv.gz), CSV with a column map as
    /// `FILE.csv:MAP.toml`, or PX4 .ulg or ArduPilot DataFlash .bin/.log with a servo map
    /// (`FILE.bin:SERVO.toml`). Several logs pool their data.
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
    /// Reconstruct the air data (alpha, beta, V, wind, IMU biases) of every log, also of logs
    /// that have alpha and beta; logs without them are always reconstructed.
    #[arg(long)]
    pub reconstruct: bool,
}

/// The loaded logs: their names, the logs (reconstructed where they lack alpha and beta) and
/// what each reconstruction found.
pub struct Loaded {
    /// The logs as named.
    pub specs: Vec<LogSpec>,
    /// The logs in the flight-log layout, air data complete.
    pub logs: Vec<FlightLog>,
    /// One summary per reconstructed log, in log order.
    pub air_data: Vec<AirDataSummary>,
    /// The logs with a reconstructed wind moved within its uncertainty
    /// ([`mavid::airdata::CompletedLogs::wind_perturbed`]).
    pub wind_perturbed: Vec<Vec<FlightLog>>,
}

impl LogArgs {
    /// Loads the logs with the shared column map and segment, reconstructs the air data of
    /// those without alpha and beta (with `aircraft`'s side-force model), and prints their
    /// warnings.
    pub fn load(&self, aircraft: &Aircraft) -> Result<Loaded, String> {
        self.load_columns(aircraft, ColumnsRead::All)
    }

    /// [`LogArgs::load`] keeping only the columns `columns` says of CSV logs in the
    /// conventions.md layout.
    pub fn load_columns(
        &self,
        aircraft: &Aircraft,
        columns: ColumnsRead,
    ) -> Result<Loaded, String> {
        let specs: Vec<LogSpec> = self.log.iter().map(|s| LogSpec::parse(s)).collect();
        let opts = LoadOptions {
            map: self.map.clone(),
            from: self.from,
            to: self.to,
            columns,
            ..LoadOptions::default()
        };
        let logs = load_logs(&specs, &opts).map_err(|e| e.to_string())?;
        let vaneless = logs.iter().filter(|l| !l.has_air_angles()).count();
        if vaneless > 0 || self.reconstruct {
            eprintln!(
                "mavid: reconstructing the air data of {} log(s) (extended Kalman filter and smoother) ...",
                if self.reconstruct { logs.len() } else { vaneless }
            );
        }
        let done = complete_logs(logs, Some(aircraft), self.reconstruct, &Options::default())
            .map_err(|e| e.to_string())?;
        let logs = done.logs;
        for l in &logs {
            for w in &l.warnings {
                eprintln!("mavid: warning: {w}");
            }
        }
        Ok(Loaded {
            specs,
            logs,
            air_data: done.summaries,
            wind_perturbed: done.wind_perturbed,
        })
    }
}
