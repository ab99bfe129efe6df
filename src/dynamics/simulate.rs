//! Open-loop simulation: control time histories in, flight-log samples out.

use super::actuators::ActuatorModel;
use super::eom::{Air, Plant, Surfaces};
use super::integrator::rk4_step;
use super::state::{State, StateVec};
use crate::controls::ControlSchedule;
use crate::environment::atmosphere::Atmosphere;
use crate::format::push_num;
use crate::model::Aircraft;
use nalgebra::Vector3;

/// Initial flight condition (air-relative velocity; angles in rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialCondition {
    /// True airspeed (m/s).
    pub v: f64,
    /// Angle of attack of the air-relative velocity (rad).
    pub alpha: f64,
    /// Sideslip of the air-relative velocity (rad).
    pub beta: f64,
    /// Roll angle (rad), 3-2-1 Euler angles.
    pub phi: f64,
    /// Pitch angle (rad).
    pub theta: f64,
    /// Heading (rad, from north, positive toward east).
    pub psi: f64,
    /// Body roll rate (rad/s).
    pub p: f64,
    /// Body pitch rate (rad/s).
    pub q: f64,
    /// Body yaw rate (rad/s).
    pub r: f64,
    /// North position (m).
    pub north: f64,
    /// East position (m).
    pub east: f64,
    /// Altitude above the reference, -d (m).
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
    /// The plant state of this condition in the constant wind `wind_ned` (NED, m/s): the
    /// inertial velocity is the air-relative one plus the wind.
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
    /// Atmosphere that gives the density along the flight.
    pub atmosphere: Atmosphere,
    /// Constant wind (NED, m/s).
    pub wind_ned: Vector3<f64>,
    /// Treat the inputs as surface positions (skip the `[actuators]` model).
    pub bypass_actuators: bool,
}

/// One output sample: every flight-log column of conventions.md.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// True airspeed (m/s).
    pub v: f64,
    /// Angle of attack (rad).
    pub alpha: f64,
    /// Sideslip (rad).
    pub beta: f64,
    /// Body roll rate (rad/s).
    pub p: f64,
    /// Body pitch rate (rad/s).
    pub q: f64,
    /// Body yaw rate (rad/s).
    pub r: f64,
    /// Roll angle (rad).
    pub phi: f64,
    /// Pitch angle (rad).
    pub theta: f64,
    /// Heading (rad), wrapped to [0, 2 pi).
    pub psi: f64,
    /// Specific force along body x at the CG (m/s^2), what an accelerometer reads.
    pub ax: f64,
    /// Specific force along body y (m/s^2).
    pub ay: f64,
    /// Specific force along body z (m/s^2); about -9.8 in level flight.
    pub az: f64,
    /// Surface positions and throttle the plant saw (after the actuators).
    pub surfaces: Surfaces,
    /// Air-relative body velocity along x (m/s).
    pub u: f64,
    /// Air-relative body velocity along y (m/s), the log's column `v`.
    pub vv: f64,
    /// Air-relative body velocity along z (m/s).
    pub w: f64,
    /// North position (m).
    pub n: f64,
    /// East position (m).
    pub e: f64,
    /// Down position (m); the log's `h` is -d.
    pub d: f64,
    /// Air density (kg/m^3).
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

    /// The sample's values in the [`COLUMNS`] order (SI, h = -d).
    pub fn values(&self) -> [f64; 25] {
        let s = self.surfaces;
        [
            self.t, self.v, self.alpha, self.beta, self.p, self.q, self.r, self.phi, self.theta,
            self.psi, self.ax, self.ay, self.az, s.de_l, s.de_r, s.dr, s.thr, self.u, self.vv,
            self.w, self.n, self.e, self.d, -self.d, self.rho,
        ]
    }
}

/// Why [`simulate`] stopped.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The settings are unusable: step, rate or duration not positive and finite, or the
    /// output interval not a whole number of steps.
    #[error("bad settings: {0}")]
    Config(String),
    /// The aircraft left the altitude range of the atmosphere model.
    #[error("at t = {t:.3} s: {source}")]
    Atmosphere {
        /// Time of the step (s).
        t: f64,
        /// The altitude and the range it left.
        source: crate::environment::atmosphere::OutOfRange,
    },
    /// The state stopped being finite.
    #[error("the simulation diverged at t = {t:.3} s (the state is no longer finite; last airspeed {v:.4e} m/s)")]
    Diverged {
        /// End time of the step that diverged (s).
        t: f64,
        /// Airspeed of the last sample taken (m/s), NaN when there was none.
        v: f64,
    },
}

/// Result of a run.
#[derive(Debug, Clone)]
pub struct SimResult {
    /// Output samples at the configured rate, the first at the first input time.
    pub samples: Vec<Sample>,
    /// Integration steps taken.
    pub steps: usize,
    /// Simulated time (s): steps times dt.
    pub duration: f64,
    /// Plant state after the last step.
    pub final_state: StateVec,
}

/// Flies `inputs` from `init` for `cfg.duration` at step `cfg.dt`, sampling at `cfg.rate`.
/// Surfaces are held over each step at their value at mid-step (after the actuators, unless
/// `cfg.bypass_actuators`). Errors with [`SimError`] on bad settings, on leaving the
/// atmosphere's altitude range, or when the state diverges.
pub fn simulate(
    aircraft: &Aircraft,
    init: &InitialCondition,
    inputs: &mut ControlSchedule,
    cfg: &SimConfig,
) -> Result<SimResult, SimError> {
    if !(cfg.dt > 0.0 && cfg.dt.is_finite()) {
        return Err(SimError::Config(format!(
            "the integration step dt must be positive (s), got {}",
            cfg.dt
        )));
    }
    if !(cfg.rate > 0.0 && cfg.rate.is_finite()) {
        return Err(SimError::Config(format!(
            "the output rate must be positive (Hz), got {}",
            cfg.rate
        )));
    }
    if !(cfg.duration >= 0.0 && cfg.duration.is_finite()) {
        return Err(SimError::Config(format!(
            "the duration must be zero or positive (s), got {}",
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
    crate::limits::check_run("the simulation", cfg.duration, cfg.rate, cfg.dt)
        .map_err(SimError::Config)?;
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
