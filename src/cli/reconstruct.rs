//! `mavid reconstruct LOG[:MAP] [--aircraft A] --out LOG.csv [--force] [--json]`: the air data a
//! log without vanes lacks (alpha, beta, u, v, w, V, the wind), reconstructed and written into
//! the log so it can be looked at.

use super::{g6, print_json, table, unusable, Status};
use clap::Args;
use mavid::airdata::{air_data_summary, complete_log, AirDataSummary, Options};
use mavid::ingest::{load_log, LoadOptions, LogSpec};
use std::path::PathBuf;

/// Reconstruct a log's air data (flight-path reconstruction with wind estimation) and write
/// the log with it.
///
/// Reads LOG (CSV in the conventions layout, LOG.csv:MAP.toml, or a PX4 .ulg or ArduPilot
/// DataFlash log with its servo map) and runs an extended Kalman filter and smoother over its
/// IMU, attitude, GPS/EKF velocity or position and pitot (docs/identification.md). Writes the log with alpha, beta,
/// u, v, w, the true airspeed V (the pitot's reading kept as V_pitot), the wind wind_n,
/// wind_e, wind_d, the de-biased IMU and the 1-sigma of alpha, beta and V. Exit status 0 when
/// written, 2 when the log cannot be used.
#[derive(Debug, Args)]
pub struct ReconstructArgs {
    pub log: LogSpec,
    /// Aircraft file whose side-force model (CY) makes the sideslip observable; without it,
    /// or when its CY has no beta term, a prior beta = 0 is used.
    #[arg(long)]
    pub aircraft: Option<PathBuf>,
    /// The CSV to write.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &ReconstructArgs) -> Status {
    if let Err(s) = super::check_outputs(&[Some(&a.out)], a.force) {
        return s;
    }
    let ac = match &a.aircraft {
        Some(p) => match super::args::load_aircraft(p) {
            Ok(x) => Some(x),
            Err(s) => return s,
        },
        None => None,
    };
    let log = match load_log(&a.log, &LoadOptions::default()) {
        Ok(l) => l,
        Err(e) => return unusable(e),
    };
    let opts = Options::default();
    let done = match complete_log(&log, ac.as_ref(), &opts) {
        Ok(d) => d,
        Err(e) => return unusable(e),
    };
    if let Err(e) = mavid::io::write_output(&a.out, &done.log.table.csv_bytes(), a.force) {
        return unusable(e);
    }
    let name = a.log.path.display().to_string();
    let s = air_data_summary(&name, &done.reconstruction, &done.options);
    if a.json {
        print_json(&s);
    } else {
        print_human(&s, &a.out);
    }
    Status::Success
}

fn print_human(s: &AirDataSummary, out: &std::path::Path) {
    let v3 = |v: [f64; 3]| v.map(g6).join(", ");
    let rows = vec![
        vec!["wind n, e, d (m/s)".into(), v3(s.wind), v3(s.wind_sigma)],
        vec![
            "gyro bias (rad/s)".into(),
            v3(s.biases.gyro),
            v3(s.biases_sigma.gyro),
        ],
        vec![
            "accel bias (m/s^2)".into(),
            v3(s.biases.accel),
            v3(s.biases_sigma.accel),
        ],
        vec![
            "pitot scale".into(),
            g6(s.biases.pitot_scale),
            g6(s.biases_sigma.pitot_scale),
        ],
        vec![
            "alpha, beta 1-sigma (deg, RMS)".into(),
            format!(
                "{}, {}",
                g6(s.alpha_sigma_rms.to_degrees()),
                g6(s.beta_sigma_rms.to_degrees())
            ),
            String::new(),
        ],
    ];
    print!("{}", table(&["estimate", "value", "sigma"], &rows));
    let sideslip = if s.sideslip == "side force" {
        format!("the side force (CY_beta = {})", g6(s.sideslip_value))
    } else {
        format!("a prior beta = 0 +- {} rad", g6(s.sideslip_value))
    };
    println!(
        "sideslip from {sideslip}; vertical wind {}",
        s.vertical_wind
    );
    let rms: Vec<String> = s
        .rms
        .iter()
        .map(|(k, v)| format!("{k} {}", g6(*v)))
        .collect();
    println!("innovation RMS: {}", rms.join(", "));
    println!("wrote {}", out.display());
}
