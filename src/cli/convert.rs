//! `mavid convert LOG[:MAP] --out LOG.csv [--map M] [--rate HZ] [--gap S] [--force]`: a flight
//! log of any kind written as the conventions.md CSV, exactly as mapped (no air data
//! reconstructed: that is `mavid reconstruct`).

use super::{unusable, Status};
use clap::Args;
use mavid::ingest::{load_log_detailed, LogSpec};
use std::path::PathBuf;

/// Write a log (CSV through a column map, PX4 .ulg or ArduPilot DataFlash .bin/.log through a
/// servo map) as a CSV in the conventions.md layout.
///
/// The channels are written as the reader maps them, resampled onto one time base for ULog
/// and DataFlash logs, gaps as empty (NaN) fields; a log without vanes keeps vn, ve, vd and no
/// alpha, beta (`mavid reconstruct` adds them). Exit status 0 when written, 2 when the log
/// cannot be read or the output is refused.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    pub log: LogSpec,
    #[command(flatten)]
    pub read: super::args::LogReadArgs,
    /// The CSV to write.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
}

pub fn run(a: &ConvertArgs) -> Status {
    if let Err(s) = super::check_outputs(&[Some(&a.out)], a.force) {
        return s;
    }
    let loaded = match load_log_detailed(&a.log, &a.read.options()) {
        Ok(l) => l,
        Err(e) => return unusable(e),
    };
    if let Err(e) = mavid::io::write_output(&a.out, &loaded.log.table.csv_bytes(), a.force) {
        return unusable(e);
    }
    for w in &loaded.log.warnings {
        eprintln!("mavid: warning: {w}");
    }
    println!(
        "wrote {} ({} rows, {})",
        a.out.display(),
        loaded.log.len(),
        loaded.log.table.names().join(", ")
    );
    Status::Success
}
