//! Open-loop simulation: control time histories in, flight-log samples out.

use super::actuators::ActuatorModel;
use super::eom::{Air, Plant, Surfaces};
use super::integrator::rk4_step;
use super::state::{State, StateVec};
use crate::environment::atmosphere::Atmosphere;
use crate::ingest::{ControlSchedule, FlightLog};
use crate::model::Aircraft;
use nalgebra::Vector3;

/// Initial flight condition (air-relative velocity; angles in rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialCondition {
    pub v: f64,
    pub alpha: f64,
    pub beta: f64,
    pub phi: f64,
    pub theta: f64,
    pub psi: f64,
    pub p: f64,
    pub q: f64,
    pub r: f64,
    pub north: f64,
    pub east: f64,
    pub altitude: f64,
}

impl Default for InitialCondition {
    fn default() -> Self {
        InitialCondition {
            v: 13.0,
            alpha: 0.0,
            beta: 0.0,
            phi: 0.0,
            theta: 0.0,
            psi: 0.0,
            p: 0.0,
            q: 0.0,
            r: 0.0,
            north: 0.0,
            east: 0.0,
            altitude: 100.0,
        }
    }
}

impl InitialCondition {
    /// The flight condition of row `i` of a log. Position from n, e, d (or h) where present,
    /// otherwise north = east = 0 and `default_altitude`.
    pub fn from_log(log: &FlightLog, i: usize, default_altitude: f64) -> InitialCondition {
        let c = |n: &str| log.col(n)[i];
        let opt = |n: &str| log.table.get(n).map(|v| v[i]).filter(|v| v.is_finite());
        let altitude = opt("d")
            .map(|d| -d)
            .or_else(|| opt("h"))
            .unwrap_or(default_altitude);
        InitialCondition {
            v: c("V"),
            alpha: c("alpha"),
            beta: c("beta"),
            phi: c("phi"),
            theta: c("theta"),
            psi: c("psi"),
            p: c("p"),
            q: c("q"),
            r: c("r"),
            north: opt("n").unwrap_or(0.0),
            east: opt("e").unwrap_or(0.0),
            altitude,
        }
    }

    pub fn state(&self, wind_ned: Vector3<f64>) -> State {
        State::from_flight(
            self.v,
            self.alpha,
            self.beta,
            [self.phi, self.theta, self.psi],
            Vector3::new(self.p, self.q, self.r),
            Vector3::new(self.north, self.east, -self.altitude),
            wind_ned,
        )
    }
}

/// Simulation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Integration step (s).
    pub dt: f64,
    /// Output sample rate (Hz).
    pub rate: f64,
    /// Length of the run (s) from the first input time.
    pub duration: f64,
    pub atmosphere: Atmosphere,
    /// Constant wind (NED, m/s).
    pub wind_ned: Vector3<f64>,
    /// Treat the inputs as surface positions (skip the [actuators] model).
    pub bypass_actuators: bool,
}

/// One output sample: every flight-log column of conventions.md.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    pub t: f64,
    pub v: f64,
    pub alpha: f64,
    pub beta: f64,
    pub p: f64,
    pub q: f64,
    pub r: f64,
    pub phi: f64,
    pub theta: f64,
    pub psi: f64,
    pub ax: f64,
    pub ay: f64,
    pub az: f64,
    pub surfaces: Surfaces,
    /// Air-relative body velocity.
    pub u: f64,
    pub vv: f64,
    pub w: f64,
    pub n: f64,
    pub e: f64,
    pub d: f64,
    pub rho: f64,
}

/// Column names in the order [`Sample::values`] gives them.
pub const COLUMNS: [&str; 25] = [
    "t", "V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "ax", "ay", "az", "de_l",
    "de_r", "dr", "thr", "u", "v", "w", "n", "e", "d", "h", "rho",
];

impl Sample {
    /// The sample of state `x` seen with surfaces `s`.
    pub fn of(plant: &Plant, t: f64, x: &StateVec, s: &Surfaces, air: &Air) -> Sample {
        let e = plant.evaluate(x, s, air);
        let st = State::from_vec(x);
        let [phi, theta, psi] = st.euler();
        Sample {
            t,
            v: e.airspeed,
            alpha: e.alpha,
            beta: e.beta,
            p: st.omega.x,
            q: st.omega.y,
            r: st.omega.z,
            phi,
            theta,
            psi,
            ax: e.specific_force.x,
            ay: e.specific_force.y,
            az: e.specific_force.z,
            surfaces: *s,
            u: e.v_air.x,
            vv: e.v_air.y,
            w: e.v_air.z,
            n: st.pos.x,
            e: st.pos.y,
            d: st.pos.z,
            rho: e.rho,
        }
    }

    pub fn values(&self) -> [f64; 25] {
        let s = self.surfaces;
        [
            self.t, self.v, self.alpha, self.beta, self.p, self.q, self.r, self.phi, self.theta,
            self.psi, self.ax, self.ay, self.az, s.de_l, s.de_r, s.dr, s.thr, self.u, self.vv,
            self.w, self.n, self.e, self.d, -self.d, self.rho,
        ]
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("bad settings: {0}")]
    Config(String),
    #[error("at t = {t:.3} s: {source}")]
    Atmosphere {
        t: f64,
        source: crate::environment::atmosphere::OutOfRange,
    },
    #[error("the simulation diverged at t = {t:.3} s (the state is no longer finite; last airspeed {v:.4e} m/s)")]
    Diverged { t: f64, v: f64 },
}

/// Result of a run.
#[derive(Debug, Clone)]
pub struct SimResult {
    pub samples: Vec<Sample>,
    pub steps: usize,
    pub duration: f64,
    pub final_state: StateVec,
}

/// Flies `inputs` from `init` for `cfg.duration` at step `cfg.dt`, sampling at `cfg.rate`.
/// Surfaces are held over each step at their value at mid-step (after the actuators).
pub fn simulate(
    aircraft: &Aircraft,
    init: &InitialCondition,
    inputs: &mut ControlSchedule,
    cfg: &SimConfig,
) -> Result<SimResult, SimError> {
    if !(cfg.dt > 0.0 && cfg.dt.is_finite()) {
        return Err(SimError::Config(format!(
            "--dt must be positive, got {}",
            cfg.dt
        )));
    }
    if !(cfg.rate > 0.0 && cfg.rate.is_finite()) {
        return Err(SimError::Config(format!(
            "--rate must be positive, got {}",
            cfg.rate
        )));
    }
    if !(cfg.duration >= 0.0 && cfg.duration.is_finite()) {
        return Err(SimError::Config(format!(
            "--duration must be zero or positive, got {}",
            cfg.duration
        )));
    }
    let per_sample = 1.0 / (cfg.rate * cfg.dt);
    let every = per_sample.round().max(1.0) as usize;
    if (per_sample - every as f64).abs() > 1e-6 * per_sample {
        return Err(SimError::Config(format!(
            "the output interval 1/rate = {} s is not a whole number of steps of {} s",
            1.0 / cfg.rate,
            cfg.dt
        )));
    }
    let plant = Plant::new(aircraft, cfg.atmosphere);
    let air = Air {
        wind_ned: cfg.wind_ned,
        ..Air::default()
    };
    let t0 = inputs.span().0;
    let steps = (cfg.duration / cfg.dt).round() as usize;
    let mut x = init.state(cfg.wind_ned).to_vec();
    let mut act = ActuatorModel::new(aircraft.actuators, t0, inputs.at(t0));
    let mut samples = Vec::with_capacity(steps / every + 1);
    let mut surf = act.position();
    for k in 0..=steps {
        let t = t0 + k as f64 * cfg.dt;
        let mid = t + 0.5 * cfg.dt;
        let cmd = inputs.at(mid);
        if k < steps {
            surf = if cfg.bypass_actuators {
                cmd
            } else {
                act.step(mid, cmd, cfg.dt)
            };
        }
        let h = -x[2];
        if let Err(source) = cfg.atmosphere.density_checked(h) {
            return Err(SimError::Atmosphere { t, source });
        }
        if k % every == 0 {
            samples.push(Sample::of(&plant, t, &x, &surf, &air));
        }
        if k == steps {
            break;
        }
        x = rk4_step(&plant, &x, &surf, &air, cfg.dt);
        if !x.iter().all(|v| v.is_finite()) {
            let v = samples.last().map_or(f64::NAN, |s| s.v);
            return Err(SimError::Diverged { t: t + cfg.dt, v });
        }
    }
    Ok(SimResult {
        samples,
        steps,
        duration: steps as f64 * cfg.dt,
        final_state: x,
    })
}

/// Writes samples as a flight-log CSV (conventions.md columns, SI, full precision).
pub fn write_csv(samples: &[Sample], out: &mut impl std::io::Write) -> std::io::Result<()> {
    writeln!(out, "{}", COLUMNS.join(","))?;
    let mut line = String::with_capacity(512);
    for s in samples {
        line.clear();
        for (i, v) in s.values().iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            push_num(&mut line, *v);
        }
        line.push('\n');
        out.write_all(line.as_bytes())?;
    }
    Ok(())
}

/// Appends a number in the shortest text that reads back to the same f64, switching to
/// exponent form for very small or large magnitudes ("2.7892e-12" rather than 0.0000...).
pub fn push_num(line: &mut String, v: f64) {
    use std::fmt::Write as _;
    let a = v.abs();
    let _ = if v == 0.0 || (1e-4..1e15).contains(&a) || !v.is_finite() {
        write!(line, "{v}")
    } else {
        write!(line, "{v:e}")
    };
}
