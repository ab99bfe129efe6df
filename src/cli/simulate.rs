//! `mavid simulate AIRCRAFT --inputs controls.csv --out sim.csv`

use super::args::{load_aircraft, AtmosphereArg};
use super::{g6, parse_angle, parse_vec3, print_json, table, unusable, Status};
use clap::{Args, ValueEnum};
use mavid::controls::{Between, ControlSchedule};
use mavid::dynamics::simulate_summary;
use mavid::dynamics::{simulate, write_csv, InitialCondition, SimConfig};
use mavid::ingest::FlightLog;
use mavid::io::write_output_with;
use nalgebra::Vector3;
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum BetweenArg {
    /// Linear interpolation between samples.
    Linear,
    /// Each sample held until the next (a log of commands sent at each sample).
    Hold,
    /// Each sample is the value over the interval ending at it (positions logged on arrival;
    /// through a rate-limited actuator: a ramp to the next sample, then a hold).
    Next,
}

impl From<BetweenArg> for Between {
    fn from(b: BetweenArg) -> Between {
        match b {
            BetweenArg::Linear => Between::Linear,
            BetweenArg::Hold => Between::Hold,
            BetweenArg::Next => Between::Next,
        }
    }
}

/// Fly control time histories through the nonlinear 6-DOF plant.
///
/// Angles are radians, or degrees with a "deg" suffix (--alpha 9.24deg).
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Aircraft file (mavid-aircraft TOML).
    pub aircraft: PathBuf,
    /// Control time histories: CSV with t, de_l, de_r, dr, thr (or de_sym, de_asy instead of
    /// de_l, de_r); linear interpolation between rows. A flight log works as it is.
    #[arg(long)]
    pub inputs: PathBuf,
    /// Output CSV with every flight-log column of conventions.md.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
    /// Take the initial state from the first row of this flight log (V, alpha, beta, p, q, r,
    /// phi, theta, psi, and n, e, d or h). Options given as well override single values.
    #[arg(long, value_name = "LOG.csv")]
    pub initial_from: Option<PathBuf>,
    /// Initial true airspeed (m/s) [default: 13].
    #[arg(long)]
    pub speed: Option<f64>,
    /// Initial angle of attack [default: 0].
    #[arg(long, value_parser = parse_angle, allow_hyphen_values = true)]
    pub alpha: Option<f64>,
    /// Initial sideslip [default: 0].
    #[arg(long, value_parser = parse_angle, allow_hyphen_values = true)]
    pub beta: Option<f64>,
    /// Initial pitch angle [default: alpha, i.e. level flight in still air].
    #[arg(long, value_parser = parse_angle, allow_hyphen_values = true)]
    pub theta: Option<f64>,
    /// Initial roll angle [default: 0].
    #[arg(long, value_parser = parse_angle, allow_hyphen_values = true)]
    pub phi: Option<f64>,
    /// Initial heading [default: 0, north].
    #[arg(long, value_parser = parse_angle, allow_hyphen_values = true)]
    pub psi: Option<f64>,
    /// Initial body rates p, q, r (rad/s) as "p,q,r" [default: 0,0,0].
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub rates: Option<[f64; 3]>,
    /// Initial altitude (m) [default: 100].
    #[arg(long, allow_hyphen_values = true)]
    pub altitude: Option<f64>,
    /// Length of the run (s) [default: the span of the inputs].
    #[arg(long)]
    pub duration: Option<f64>,
    /// Output sample rate (Hz).
    #[arg(long, default_value_t = 100.0)]
    pub rate: f64,
    /// Integration step (s), fixed-step RK4.
    #[arg(long, default_value_t = 0.001)]
    pub dt: f64,
    /// Density model.
    #[arg(long, value_enum, default_value = "standard")]
    pub atmosphere: AtmosphereArg,
    /// Constant wind "N,E,D" (m/s, the velocity of the air in NED).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub wind: Option<[f64; 3]>,
    /// How input values between samples are reconstructed.
    #[arg(long, value_enum, default_value = "linear")]
    pub between_samples: BetweenArg,
    /// The inputs are measured surface positions: skip the [actuators] model.
    #[arg(long)]
    pub bypass_actuators: bool,
    /// Print a JSON summary instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &SimulateArgs) -> Status {
    if let Err(s) = super::check_outputs(&[a.out.as_deref()], a.force) {
        return s;
    }
    let aircraft = match load_aircraft(&a.aircraft) {
        Ok(x) => x,
        Err(s) => return s,
    };
    let mut inputs = match ControlSchedule::read(&a.inputs) {
        Ok(s) => s,
        Err(e) => return unusable(e),
    };
    inputs.between = a.between_samples.into();
    let mut init = InitialCondition::default();
    if let Some(path) = &a.initial_from {
        match FlightLog::read(path) {
            Ok(log) if !log.is_empty() => init = InitialCondition::from_log(&log, 0, init.altitude),
            Ok(_) => return unusable(format!("{}: the log has no rows", path.display())),
            Err(e) => return unusable(e),
        }
    }
    let set = |dst: &mut f64, v: Option<f64>| {
        if let Some(v) = v {
            *dst = v;
        }
    };
    set(&mut init.v, a.speed);
    set(&mut init.alpha, a.alpha);
    set(&mut init.beta, a.beta);
    set(&mut init.phi, a.phi);
    set(&mut init.psi, a.psi);
    set(&mut init.altitude, a.altitude);
    init.theta = a.theta.unwrap_or(if a.initial_from.is_some() {
        init.theta
    } else {
        init.alpha
    });
    if let Some([p, q, r]) = a.rates {
        (init.p, init.q, init.r) = (p, q, r);
    }
    if !(init.v > 0.0 && init.v.is_finite()) {
        return unusable(format!("--speed must be positive, got {}", init.v));
    }
    let (t0, t1) = inputs.span();
    let cfg = SimConfig {
        dt: a.dt,
        rate: a.rate,
        duration: a.duration.unwrap_or(t1 - t0),
        atmosphere: a.atmosphere.into(),
        wind_ned: a.wind.map_or(Vector3::zeros(), Vector3::from),
        bypass_actuators: a.bypass_actuators,
    };
    let res = match simulate(&aircraft, &init, &mut inputs, &cfg) {
        Ok(r) => r,
        Err(e) => return unusable(e),
    };
    if let Some(out) = &a.out {
        if let Err(e) = write_output_with(out, a.force, |mut w| write_csv(&res.samples, &mut w)) {
            return unusable(e);
        }
    }
    let sum = simulate_summary(&a.aircraft, a.out.as_deref(), &res, cfg.dt);
    if a.json {
        print_json(&sum);
    } else {
        let last = &sum.final_state;
        println!(
            "simulated {} s in {} steps of {} s; {} samples{}",
            res.duration,
            res.steps,
            cfg.dt,
            res.samples.len(),
            a.out
                .as_ref()
                .map_or(String::new(), |p| format!(" written to {}", p.display()))
        );
        println!(
            "alpha range {:.3} .. {:.3} deg\n",
            sum.alpha_min.to_degrees(),
            sum.alpha_max.to_degrees()
        );
        let rows: Vec<Vec<String>> = [
            ("V", last.v, "m/s"),
            ("alpha", last.alpha.to_degrees(), "deg"),
            ("beta", last.beta.to_degrees(), "deg"),
            ("p", last.p, "rad/s"),
            ("q", last.q, "rad/s"),
            ("r", last.r, "rad/s"),
            ("phi", last.phi.to_degrees(), "deg"),
            ("theta", last.theta.to_degrees(), "deg"),
            ("psi", last.psi.to_degrees(), "deg"),
            ("north", last.n, "m"),
            ("east", last.e, "m"),
            ("altitude", last.h, "m"),
        ]
        .iter()
        .map(|(n, v, u)| vec![n.to_string(), g6(*v), u.to_string()])
        .collect();
        print!(
            "{}",
            table(
                &[
                    &format!("final state (t = {} s)", g6(sum.final_state.t)),
                    "value",
                    "unit"
                ],
                &rows
            )
        );
    }
    Status::Success
}
