//! `mavid testflight TRUTH.toml --out flight.csv`: fly the standard identification manoeuvre
//! of flight_logs/avcaaf/README.md with a truth model and log it (see [`mavid::testflight`]).

use super::args::load_aircraft;
use super::{g6, print_json, table, unusable, Status};
use clap::{Args, ValueEnum};
use mavid::environment::Turbulence;
use mavid::testflight::testflight_summary;
use mavid::testflight::{fly_standard, FlightOptions, LoggedSurfaces, Sensors};
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum TurbulenceArg {
    /// Still air.
    None,
    /// Dryden, MIL-F-8785C light (15 kt at 20 ft).
    Light,
    /// Dryden, MIL-F-8785C moderate (30 kt at 20 ft).
    Moderate,
}

impl From<TurbulenceArg> for Turbulence {
    fn from(t: TurbulenceArg) -> Turbulence {
        match t {
            TurbulenceArg::None => Turbulence::None,
            TurbulenceArg::Light => Turbulence::Light,
            TurbulenceArg::Moderate => Turbulence::Moderate,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum SurfacesArg {
    /// Surface positions after the actuator model (what the aerodynamics saw).
    Positions,
    /// The commands sent to the servos, held until the next row.
    Commands,
}

impl From<SurfacesArg> for LoggedSurfaces {
    fn from(s: SurfacesArg) -> LoggedSurfaces {
        match s {
            SurfacesArg::Positions => LoggedSurfaces::Positions,
            SurfacesArg::Commands => LoggedSurfaces::Commands,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum SensorsArg {
    /// Air-flow vanes and the conventions columns.
    Research,
    /// What a small UAV logs: no vanes, IMU biases, GPS/EKF velocity and position.
    SmallUav,
}

/// Fly the standard identification manoeuvre with a truth model and write the flight log.
///
/// Trimmed start at 13 m/s, 100 m, heading north; 3-2-1-1s, doublets, throttle steps, a
/// Schroeder multisine and a bank-to-bank under a weak 100 Hz attitude-hold pilot; RK4 at 1 kHz
/// through the model's [actuators]; logged at 100 Hz in the conventions.md columns.
#[derive(Debug, Args)]
pub struct TestflightArgs {
    /// The truth model (mavid-aircraft TOML).
    pub truth: PathBuf,
    /// Output flight log (CSV, conventions.md columns).
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
    /// Measurement noise: 0 clean, 1 the reference sigmas (V 0.1 m/s, alpha/beta 0.004 rad,
    /// p/q/r 0.003 rad/s, phi/theta/psi 0.003 rad, ax/ay/az 0.03 m/s^2), scaled linearly.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub noise: f64,
    /// Seed of the noise and the turbulence.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Dryden turbulence.
    #[arg(long, value_enum, default_value = "none")]
    pub turbulence: TurbulenceArg,
    /// What the surface columns hold.
    #[arg(long, value_enum, default_value = "positions")]
    pub surfaces: SurfacesArg,
    /// Steady wind N,E,D (m/s, NED: the air's velocity over the ground); the start is in
    /// trim relative to the air.
    #[arg(long, value_parser = super::parse_vec3, allow_hyphen_values = true, default_value = "0,0,0")]
    pub wind: [f64; 3],
    /// What the log records: research (vanes, the conventions columns) or small-uav (no
    /// vanes; IMU biases, pitot, GPS/EKF velocity and position: flight_logs/avcaaf/README.md,
    /// real/; the noise level scales its errors).
    #[arg(long, value_enum, default_value = "research")]
    pub sensors: SensorsArg,
    /// Length of the flight (s); the manoeuvre's inputs end at 86.5 s.
    #[arg(long, default_value_t = 90.0)]
    pub duration: f64,
    /// Print a JSON summary instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &TestflightArgs) -> Status {
    if let Err(s) = super::check_outputs(&[Some(&a.out)], a.force) {
        return s;
    }
    let truth = match load_aircraft(&a.truth) {
        Ok(x) => x,
        Err(s) => return s,
    };
    let opts = FlightOptions {
        duration: a.duration,
        noise_level: a.noise,
        seed: a.seed,
        turbulence: a.turbulence.into(),
        surfaces: a.surfaces.into(),
        wind: a.wind,
        sensors: match a.sensors {
            SensorsArg::Research => Sensors::Research,
            SensorsArg::SmallUav => Sensors::SmallUav,
        },
        ..FlightOptions::default()
    };
    let flight = match fly_standard(&truth, &opts) {
        Ok(f) => f,
        Err(e) => return unusable(e),
    };
    if let Err(e) = flight.write_csv_file(&a.out, a.force) {
        return unusable(e);
    }
    let sum = testflight_summary(&a.truth, &a.out, &flight);
    let tr = &flight.trim;
    if a.json {
        print_json(&sum);
    } else {
        println!(
            "flew the standard manoeuvre for {} s: {} rows at {} Hz written to {}",
            opts.duration,
            flight.samples.len(),
            opts.log_rate,
            a.out.display()
        );
        println!(
            "trim at {} m/s, {} m: alpha = theta = {:.4} deg, de_sym = {:.6} rad, thr = {:.5}",
            g6(tr.condition.speed),
            g6(tr.condition.altitude),
            tr.alpha.to_degrees(),
            tr.de_sym,
            tr.thr
        );
        println!(
            "noise level {}, seed {}, turbulence {:?}, surfaces logged as {:?}\n",
            opts.noise_level, opts.seed, opts.turbulence, opts.surfaces
        );
        let rows: Vec<Vec<String>> = sum
            .ranges
            .named()
            .iter()
            .map(|(n, rg)| {
                let (lo, hi, deg) = (rg.min, rg.max, rg.angle);
                let k = if deg { mavid::DEG_PER_RAD } else { 1.0 };
                let unit = match (deg, *n) {
                    (true, _) => "deg",
                    (_, "V") => "m/s",
                    (_, "h") => "m",
                    _ => "",
                };
                vec![n.to_string(), g6(lo * k), g6(hi * k), unit.to_string()]
            })
            .collect();
        print!(
            "{}",
            table(&["range (noise-free)", "min", "max", "unit"], &rows)
        );
    }
    Status::Success
}
