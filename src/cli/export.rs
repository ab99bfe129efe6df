//! `mavid export jsbsim AIRCRAFT --out DIR [--altitude M] [--dt S] [--force] [--json]`

use super::args::load_aircraft;
use super::{print_json, table, unusable, Status};
use clap::{Args, Subcommand};
use mavid::export::{jsbsim, JsbsimExport, JsbsimOptions, COMMANDS, POSITIONS};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Write the aircraft model in another simulator's format.
#[derive(Debug, Args)]
pub struct ExportArgs {
    #[command(subcommand)]
    pub format: ExportFormat,
}

/// The formats `mavid export` writes.
#[derive(Debug, Subcommand)]
pub enum ExportFormat {
    Jsbsim(JsbsimArgs),
}

/// Write a JSBSim 1.3 aircraft, DIR/<model>/<model>.xml.
///
/// DIR is JSBSim's aircraft path; <model> the aircraft name in lower case (docs/export.md).
/// Commands go to fcs/de_l-cmd-rad, fcs/de_r-cmd-rad, fcs/dr-cmd-rad (rad) and
/// fcs/thr-cmd-norm (0..1); the surface positions are fcs/*-pos-rad, fcs/thr-pos-norm.
#[derive(Debug, Args)]
pub struct JsbsimArgs {
    /// Aircraft file (mavid-aircraft TOML).
    pub aircraft: PathBuf,
    /// Aircraft folder (JSBSim's aircraft_path); the model goes to DIR/<model>/<model>.xml.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Altitude (m) at which the exported planet's gravity is exactly 9.80665 m/s^2.
    #[arg(long, default_value_t = mavid::export::DEFAULT_REFERENCE_ALTITUDE, allow_hyphen_values = true)]
    pub altitude: f64,
    /// JSBSim time step (s) the model is meant for: the command delay is written in frames.
    #[arg(long, default_value_t = mavid::export::DEFAULT_DT)]
    pub dt: f64,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
    /// Print a JSON summary (keys aircraft, model, aircraft_path, files, commands, positions,
    /// ...) instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The `--json` summary.
#[derive(serde::Serialize)]
struct Summary {
    aircraft: String,
    model: String,
    aircraft_path: String,
    files: Vec<String>,
    commands: BTreeMap<&'static str, &'static str>,
    positions: BTreeMap<&'static str, &'static str>,
    sha256: String,
    terms: usize,
    reference_altitude_m: f64,
    gm_m3_s2: f64,
    rho_reference_kg_m3: f64,
    dt_s: f64,
    delay_frames: u32,
}

pub fn run(a: &ExportArgs) -> Status {
    match &a.format {
        ExportFormat::Jsbsim(j) => run_jsbsim(j),
    }
}

/// The preflight of the model's folder and file: an existing folder may hold the file only
/// with --force; an absent one must be creatable.
fn check(folder: &Path, file: &Path, force: bool) -> Result<(), Status> {
    if folder.is_dir() {
        super::check_outputs(&[Some(file)], force)
    } else {
        super::check_output_folder(folder, false)
    }
}

fn run_jsbsim(a: &JsbsimArgs) -> Status {
    let aircraft = match load_aircraft(&a.aircraft) {
        Ok(x) => x,
        Err(s) => return s,
    };
    let opts = JsbsimOptions {
        reference_altitude: a.altitude,
        dt: a.dt,
    };
    let ex = match jsbsim(&aircraft, &opts) {
        Ok(x) => x,
        Err(e) => return unusable(e),
    };
    let folder = a.out.join(&ex.model);
    let file = folder.join(format!("{}.xml", ex.model));
    if let Err(s) = check(&folder, &file, a.force) {
        return s;
    }
    if let Err(e) = mavid::io::create_folder(&folder)
        .and_then(|()| mavid::io::write_output(&file, ex.xml.as_bytes(), a.force))
    {
        return unusable(e);
    }
    let sum = summary(a, &ex, &file);
    if a.json {
        print_json(&sum);
    } else {
        print_human(&sum);
    }
    Status::Success
}

fn summary(a: &JsbsimArgs, ex: &JsbsimExport, file: &Path) -> Summary {
    Summary {
        aircraft: a.aircraft.display().to_string(),
        model: ex.model.clone(),
        aircraft_path: a.out.display().to_string(),
        files: vec![file.display().to_string()],
        commands: COMMANDS.into_iter().collect(),
        positions: POSITIONS.into_iter().collect(),
        sha256: ex.sha256.clone(),
        terms: ex.terms,
        reference_altitude_m: a.altitude,
        gm_m3_s2: ex.gm,
        rho_reference_kg_m3: ex.rho_reference,
        dt_s: a.dt,
        delay_frames: ex.delay_frames,
    }
}

fn print_human(s: &Summary) {
    println!(
        "wrote {} (JSBSim model \"{}\", {} aero terms; aircraft_path {})",
        s.files[0], s.model, s.terms, s.aircraft_path
    );
    let rows: Vec<Vec<String>> = COMMANDS
        .iter()
        .zip(POSITIONS.iter())
        .map(|((c, cmd), (_, pos))| vec![c.to_string(), cmd.to_string(), pos.to_string()])
        .collect();
    print!("{}", table(&["control", "command", "position"], &rows));
    println!(
        "world: non-rotating sphere, g = 9.80665 m/s^2 at {} m (rho {:.6} kg/m^3); dt {} s",
        s.reference_altitude_m, s.rho_reference_kg_m3, s.dt_s
    );
}
