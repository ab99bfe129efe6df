//! Test flights made by mavid's own simulator from a truth model: the standard manoeuvre of
//! flight_logs/avcaaf/README.md flown under the README's pilot, with its noise and
//! turbulence, logged in the conventions.md columns so that the rest of mavid loads the result
//! like the reference JSBSim logs.
//!
//! Set-up (README "Simulation set-up"):
//! * start: straight level trim ([`crate::linear::trim`]) at 13 m/s, 100 m, heading north,
//!   wings level, at NED (0, 0, -100); US-1976 atmosphere; flat earth, g = 9.80665 m/s^2;
//! * plant: RK4 at `plant_rate` (1 kHz) with the truth's `[actuators]` (delay, position
//!   limits, lag, rate limit) stepped at the same rate; each step holds the actuator position
//!   reached in that step;
//! * pilot ([`Pilot`]) at 100 Hz on the true states,
//!   de_sym = de_sym_trim + 0.12 (theta - theta_trim) + 0.01 q,
//!   de_asy = 0.12 (phi - phi_ref) + 0.01 p, no yaw loop, rudder and throttle from the
//!   manoeuvre; the manoeuvre's inputs are added on top and the sum is held between frames
//!   (plus the trim's de_asy and dr, zero for a symmetric truth, for truths with a bias);
//! * log at `log_rate` (100 Hz): row t holds the state at t and, for
//!   [`LoggedSurfaces::Positions`], the surface positions at t (after the actuator model, what
//!   the aerodynamics saw: as the JSBSim logs do), for [`LoggedSurfaces::Commands`], the
//!   command sent to the servos at t and held until the next row (what a small-UAV autopilot
//!   logs; the conventions' reading of surface columns without position sensors);
//! * noise ([`NOISE_SIGMAS`], scaled by `noise_level`): white Gaussian on V, alpha, beta, p, q,
//!   r, phi, theta, psi, ax, ay, az; u, v, w recomputed from the noisy V, alpha, beta;
//!   surfaces, thr, n, e, d, h, rho noise-free; psi unwrapped (continuous), as in the README;
//! * turbulence ([`crate::environment::turbulence::Gusts`]): Dryden linear gusts on the air-relative velocity and
//!   rotational gusts on the aerodynamic rates (p, q, r used by the aerodynamics are the body
//!   rates minus the gust rates); logged p, q, r are the body rates (gyros), V, alpha, beta,
//!   u, v, w air-relative.

pub(crate) mod manoeuvre;
pub(crate) mod summary;

pub use summary::{testflight_summary, TestflightSummary};

use crate::environment::turbulence::Gusts;
use crate::environment::turbulence::Turbulence;
pub use manoeuvre::{EdgeTiming, ManoeuvreInput, StandardManoeuvre};

use crate::dynamics::simulate::{write_csv, COLUMNS};
use crate::dynamics::state::{dcm_body_from_ned, ix, State, StateVec};
use crate::dynamics::{rk4_step, ActuatorModel, Air, Plant, Sample, Surfaces};
use crate::environment::atmosphere::Atmosphere;
use crate::ingest::{FlightLog, Table};
use crate::linear::trim::{trim, Condition, Trim, TrimError};
use crate::model::Aircraft;
use crate::numerics::rng::Rng;
use std::f64::consts::TAU;
use std::path::Path;

/// Which surface values the log records.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LoggedSurfaces {
    /// Positions after the actuator model (what the aerodynamics saw; the JSBSim logs).
    #[default]
    Positions,
    /// Commands sent to the servos, held until the next row (needed when the truth has a
    /// control delay or lag that the log must not hide).
    Commands,
}

/// What the log records besides the surfaces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sensors {
    /// A research log: air-flow vanes (alpha, beta), still-air noise ([`NOISE_SIGMAS`]), the
    /// conventions.md columns of [`COLUMNS`].
    #[default]
    Research,
    /// What a small UAV logs (the README's `real/` files): no vanes; IMU with biases,
    /// attitude, pitot, GPS/EKF velocity and position, barometric height
    /// ([`SMALL_UAV_SENSORS`]); columns [`SMALL_UAV_COLUMNS`].
    SmallUav,
}

/// The columns of a [`Sensors::SmallUav`] log (flight_logs/avcaaf/README.md, `real/`).
pub const SMALL_UAV_COLUMNS: [&str; 23] = [
    "t", "V", "p", "q", "r", "phi", "theta", "psi", "ax", "ay", "az", "de_l", "de_r", "dr", "thr",
    "vn", "ve", "vd", "n", "e", "d", "h", "rho",
];

/// Small-UAV sensor errors at noise level 1 (README `real/` table): (column, 1-sigma white
/// noise, constant bias). Columns not listed are logged without error.
pub const SMALL_UAV_SENSORS: [(&str, f64, f64); 16] = [
    ("p", 0.005, 0.004),
    ("q", 0.005, -0.003),
    ("r", 0.005, 0.005),
    ("ax", 0.05, 0.06),
    ("ay", 0.05, -0.04),
    ("az", 0.05, 0.08),
    ("phi", 0.005, 0.0),
    ("theta", 0.005, 0.0),
    ("psi", 0.005, 0.0),
    ("V", 0.3, 0.0),
    ("vn", 0.1, 0.0),
    ("ve", 0.1, 0.0),
    ("vd", 0.1, 0.0),
    ("n", 0.5, 0.0),
    ("e", 0.5, 0.0),
    ("d", 0.5, 0.0),
];

/// Barometric height noise at level 1 (m, 1-sigma).
const SMALL_UAV_HEIGHT_SIGMA: f64 = 0.3;

/// The README's attitude-hold pilot:
/// de_sym = de_sym_trim + k_theta (theta - theta_trim) + k_q q,
/// de_asy = de_asy_trim + k_phi (phi - phi_ref) + k_p p, dr = dr_trim, no yaw loop, and the
/// manoeuvre's inputs on top. The trim's de_asy and dr are zero for a symmetric truth (the
/// README's formula); they keep a truth with an asymmetry (a side-force or yaw bias) trimmed
/// at the start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pilot {
    /// Update rate (Hz).
    pub rate: f64,
    /// de_sym per rad of theta - theta_trim.
    pub k_theta: f64,
    /// de_sym per rad/s of q.
    pub k_q: f64,
    /// de_asy per rad of phi - phi_ref.
    pub k_phi: f64,
    /// de_asy per rad/s of p.
    pub k_p: f64,
}

impl Default for Pilot {
    fn default() -> Self {
        Pilot {
            rate: 100.0,
            k_theta: 0.12,
            k_q: 0.01,
            k_phi: 0.12,
            k_p: 0.01,
        }
    }
}

impl Pilot {
    /// The servo command at true state `x` with the manoeuvre's input `m` added.
    pub fn command(&self, x: &StateVec, tr: &Trim, m: &ManoeuvreInput) -> Surfaces {
        let s = State::from_vec(x);
        let [phi, theta, _] = s.euler();
        let de_sym =
            tr.de_sym + self.k_theta * (theta - tr.theta) + self.k_q * s.omega.y + m.de_sym;
        let de_asy = tr.de_asy + self.k_phi * (phi - m.phi_ref) + self.k_p * s.omega.x + m.de_asy;
        Surfaces::from_sym(de_sym, de_asy, tr.dr + m.dr, m.thr)
    }
}

/// Noise level 1 (README "Noise"): 1-sigma per column.
pub const NOISE_SIGMAS: [(&str, f64); 12] = [
    ("V", 0.1),
    ("alpha", 0.004),
    ("beta", 0.004),
    ("p", 0.003),
    ("q", 0.003),
    ("r", 0.003),
    ("phi", 0.003),
    ("theta", 0.003),
    ("psi", 0.003),
    ("ax", 0.03),
    ("ay", 0.03),
    ("az", 0.03),
];

/// How to fly and log a test flight.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightOptions {
    /// Length (s).
    pub duration: f64,
    /// Log rate (Hz).
    pub log_rate: f64,
    /// Plant (and actuator) rate (Hz).
    pub plant_rate: f64,
    /// 0 = clean, 1 = [`NOISE_SIGMAS`]; the sigmas scale linearly.
    pub noise_level: f64,
    /// Seed of the noise and of the turbulence.
    pub seed: u64,
    /// Dryden turbulence level (linear and rotational gusts); none by default.
    pub turbulence: Turbulence,
    /// Whether the surface columns hold positions or commands.
    pub surfaces: LoggedSurfaces,
    /// The attitude-hold pilot's rate and gains.
    pub pilot: Pilot,
    /// Trim airspeed (m/s) and altitude (m) of the start.
    pub speed: f64,
    /// Trim altitude of the start (m), also the altitude of the turbulence scales.
    pub altitude: f64,
    /// Steady wind n, e, d (m/s, NED: the air's velocity over the ground); the start is in
    /// trim relative to the air.
    pub wind: [f64; 3],
    /// What the log records.
    pub sensors: Sensors,
}

impl Default for FlightOptions {
    fn default() -> Self {
        FlightOptions {
            duration: 90.0,
            log_rate: 100.0,
            plant_rate: 1000.0,
            noise_level: 0.0,
            seed: 1,
            turbulence: Turbulence::None,
            surfaces: LoggedSurfaces::Positions,
            pilot: Pilot::default(),
            speed: 13.0,
            altitude: 100.0,
            wind: [0.0; 3],
            sensors: Sensors::Research,
        }
    }
}

/// Why a test flight could not be flown.
#[derive(Debug, thiserror::Error)]
pub enum TestFlightError {
    /// Rates, speed, duration or noise level not usable: not positive (or negative) and
    /// finite, or the plant rate not a whole multiple of the pilot or log rate.
    #[error("bad flight options: {0}")]
    Options(String),
    /// The truth model has no straight level trim at the start speed and altitude.
    #[error("cannot trim the truth model at the start: {0}")]
    Trim(#[from] TrimError),
    /// The aircraft left the altitude range of the standard atmosphere.
    #[error("the test flight left the atmosphere model's range at t = {t:.3} s ({source})")]
    Atmosphere {
        /// Time of the step (s).
        t: f64,
        /// The altitude and the range it left.
        source: crate::environment::atmosphere::OutOfRange,
    },
    /// The state stopped being finite.
    #[error("the test flight diverged at t = {t:.3} s (the state is no longer finite)")]
    Diverged {
        /// End time of the step that diverged (s).
        t: f64,
    },
}

/// A test flight: the log as recorded and the noise-free truth behind it.
#[derive(Debug, Clone)]
pub struct TestFlight {
    /// The log (noise applied), rows at `log_rate`, conventions.md columns.
    pub samples: Vec<Sample>,
    /// The same rows without noise (states, surfaces as logged).
    pub truth: Vec<Sample>,
    /// The inertial velocity vn, ve, vd (m/s, NED) of each truth row.
    pub velocity: Vec<[f64; 3]>,
    /// The trim the flight started from.
    pub trim: Trim,
    /// The options the flight was flown with.
    pub options: FlightOptions,
}

impl TestFlight {
    /// The log as [`crate::ingest`] reads it: the conventions.md columns ([`COLUMNS`]) of
    /// a research log, or [`SMALL_UAV_COLUMNS`].
    pub fn flight_log(&self) -> FlightLog {
        match self.options.sensors {
            Sensors::Research => samples_to_log(&self.samples),
            Sensors::SmallUav => FlightLog::from_table(self.small_uav_table())
                .expect("the small-UAV columns make a flight log"),
        }
    }

    /// The CSV text of the log (SI, full precision).
    pub fn csv_bytes(&self) -> Vec<u8> {
        match self.options.sensors {
            Sensors::Research => {
                let mut buf = Vec::with_capacity(self.samples.len() * 400);
                write_csv(&self.samples, &mut buf).expect("writing to a Vec cannot fail");
                buf
            }
            Sensors::SmallUav => self.small_uav_table().csv_bytes(),
        }
    }

    /// The small-UAV log: the truth rows with [`SMALL_UAV_SENSORS`] x noise level (white
    /// noise drawn row by row in the table's order, then the height's, from a generator
    /// seeded with the seed; biases x noise level).
    fn small_uav_table(&self) -> Table {
        let level = self.options.noise_level;
        let mut rng = Rng::new(self.options.seed);
        let mut cols: Vec<Vec<f64>> = (0..SMALL_UAV_COLUMNS.len())
            .map(|_| Vec::with_capacity(self.truth.len()))
            .collect();
        for (s, v) in self.truth.iter().zip(&self.velocity) {
            let mut row = [
                s.t,
                s.v,
                s.p,
                s.q,
                s.r,
                s.phi,
                s.theta,
                s.psi,
                s.ax,
                s.ay,
                s.az,
                s.surfaces.de_l,
                s.surfaces.de_r,
                s.surfaces.dr,
                s.surfaces.thr,
                v[0],
                v[1],
                v[2],
                s.n,
                s.e,
                s.d,
                -s.d,
                s.rho,
            ];
            for (name, sigma, bias) in SMALL_UAV_SENSORS {
                let k = SMALL_UAV_COLUMNS
                    .iter()
                    .position(|c| *c == name)
                    .unwrap_or(0);
                row[k] += level * (bias + sigma * rng.normal());
            }
            row[21] += level * SMALL_UAV_HEIGHT_SIGMA * rng.normal();
            for (c, x) in cols.iter_mut().zip(row) {
                c.push(x);
            }
        }
        let names = SMALL_UAV_COLUMNS.iter().map(|s| s.to_string()).collect();
        Table::from_columns(Path::new("testflight"), names, cols)
            .expect("the small-UAV columns have no _deg duplicates")
    }

    /// Writes the CSV ([`TestFlight::csv_bytes`]) to `path` through
    /// [`crate::io::write_output`]: atomic, an existing file replaced only with `force`.
    pub fn write_csv_file(&self, path: &Path, force: bool) -> Result<(), crate::io::OutputError> {
        crate::io::write_output(path, &self.csv_bytes(), force)
    }
}

/// Samples as a [`FlightLog`] with the conventions.md columns.
pub fn samples_to_log(samples: &[Sample]) -> FlightLog {
    let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(samples.len()); COLUMNS.len()];
    for s in samples {
        for (c, v) in cols.iter_mut().zip(s.values()) {
            c.push(v);
        }
    }
    let names = COLUMNS.iter().map(|s| s.to_string()).collect();
    let table = Table::from_columns(Path::new("testflight"), names, cols)
        .expect("the conventions columns have no _deg duplicates");
    FlightLog::from_table(table).expect("every required column is present")
}

/// Flies the standard manoeuvre ([`StandardManoeuvre::new`]) with `truth`.
pub fn fly_standard(truth: &Aircraft, opts: &FlightOptions) -> Result<TestFlight, TestFlightError> {
    fly(truth, &StandardManoeuvre::new(), opts)
}

fn whole_ratio(a: f64, b: f64, what: &str) -> Result<usize, TestFlightError> {
    let r = a / b;
    let n = r.round();
    if !(r.is_finite() && n >= 1.0 && (r - n).abs() < 1e-9 * r) {
        return Err(TestFlightError::Options(format!(
            "{what}: {a} Hz is not a whole multiple of {b} Hz"
        )));
    }
    Ok(n as usize)
}

/// Flies `manoeuvre` with `truth` under the options' pilot; see the module docs.
pub fn fly(
    truth: &Aircraft,
    manoeuvre: &StandardManoeuvre,
    opts: &FlightOptions,
) -> Result<TestFlight, TestFlightError> {
    let positive = |v: f64, what: &str| {
        if v > 0.0 && v.is_finite() {
            Ok(())
        } else {
            Err(TestFlightError::Options(format!(
                "{what} must be positive, got {v}"
            )))
        }
    };
    positive(opts.plant_rate, "the plant rate")?;
    positive(opts.log_rate, "the log rate")?;
    positive(opts.pilot.rate, "the pilot rate")?;
    positive(opts.speed, "the speed")?;
    if !(opts.duration >= 0.0 && opts.duration.is_finite()) {
        return Err(TestFlightError::Options(format!(
            "the duration must be zero or positive, got {}",
            opts.duration
        )));
    }
    if !(opts.noise_level >= 0.0 && opts.noise_level.is_finite()) {
        return Err(TestFlightError::Options(format!(
            "the noise level must be zero or positive, got {}",
            opts.noise_level
        )));
    }
    crate::limits::check_run(
        "the test flight",
        opts.duration,
        opts.log_rate,
        1.0 / opts.plant_rate,
    )
    .map_err(TestFlightError::Options)?;
    let per_pilot = whole_ratio(opts.plant_rate, opts.pilot.rate, "the plant rate")?;
    let per_log = whole_ratio(opts.plant_rate, opts.log_rate, "the plant rate")?;
    let dt = 1.0 / opts.plant_rate;
    let steps = (opts.duration * opts.plant_rate).round() as usize;

    let atmosphere = Atmosphere::Standard1976;
    let plant = Plant::new(truth, atmosphere);
    let tr = trim(truth, &plant, &Condition::level(opts.speed, opts.altitude))?;
    let wind = nalgebra::Vector3::from(opts.wind);
    let mut x = tr.state();
    {
        // In trim relative to the air: the inertial velocity is the air's plus the wind.
        let st = State::from_vec(&x);
        let w_b = dcm_body_from_ned(&st.quat) * wind;
        for (i, w) in w_b.iter().enumerate() {
            x[ix::U + i] += w;
        }
    }
    let mut act = ActuatorModel::new(truth.actuators, 0.0, tr.surfaces());
    let mut gusts = Gusts::new(opts.turbulence, opts.altitude, truth.geometry.b, opts.seed);
    let mut air = Air {
        wind_ned: wind,
        ..Air::default()
    };
    let mut velocity = Vec::with_capacity(steps / per_log + 1);
    let mut cmd = tr.surfaces();
    let mut pos = act.position();
    let mut truth_rows = Vec::with_capacity(steps / per_log + 1);
    let mut psi_prev: Option<f64> = None;
    for j in 0..=steps {
        let t = j as f64 * dt;
        if j % per_pilot == 0 {
            cmd = opts.pilot.command(&x, &tr, &manoeuvre.at(t, tr.thr));
        }
        if j % per_log == 0 {
            let mut s = Sample::of(&plant, t, &x, &pos, &air);
            // Unwrapped: continuous from a first value in (-pi, pi].
            let prev = psi_prev.unwrap_or(0.0);
            s.psi += TAU * ((prev - s.psi) / TAU).round();
            psi_prev = Some(s.psi);
            if opts.surfaces == LoggedSurfaces::Commands {
                s.surfaces = cmd;
            }
            truth_rows.push(s);
            let st = State::from_vec(&x);
            let v = dcm_body_from_ned(&st.quat).transpose() * st.vel;
            velocity.push([v.x, v.y, v.z]);
        }
        if j == steps {
            break;
        }
        if let Some(g) = gusts.as_mut() {
            let st = State::from_vec(&x);
            let v_air = st.vel - dcm_body_from_ned(&st.quat) * air.wind_ned;
            air = g.step(dt, v_air.norm(), st.euler()[2]);
            air.wind_ned += wind;
        }
        pos = act.step(t, cmd, dt);
        x = rk4_step(&plant, &x, &pos, &air, dt);
        if !x.iter().all(|v| v.is_finite()) {
            return Err(TestFlightError::Diverged { t: t + dt });
        }
        if let Err(source) = atmosphere.density_checked(-x[ix::N + 2]) {
            return Err(TestFlightError::Atmosphere { t: t + dt, source });
        }
    }
    let samples = add_noise(&truth_rows, opts.noise_level, opts.seed);
    Ok(TestFlight {
        samples,
        truth: truth_rows,
        velocity,
        trim: tr,
        options: opts.clone(),
    })
}

/// The README's measurement noise at `level` (0: a copy): white Gaussian with
/// [`NOISE_SIGMAS`] x level, drawn row by row in the order of that table from a generator
/// seeded with `seed`; u, v, w recomputed from the noisy V, alpha, beta. The generator is
/// mavid's ([`crate::numerics::rng::Rng`], SplitMix64 and Box-Muller), not numpy's: the
/// statistics are the README's, the draws are not those of its files.
pub fn add_noise(samples: &[Sample], level: f64, seed: u64) -> Vec<Sample> {
    if level == 0.0 {
        return samples.to_vec();
    }
    let mut rng = Rng::new(seed);
    let sig: Vec<f64> = NOISE_SIGMAS.iter().map(|(_, s)| s * level).collect();
    samples
        .iter()
        .map(|s| {
            let mut n = *s;
            let mut e = || rng.normal();
            n.v += sig[0] * e();
            n.alpha += sig[1] * e();
            n.beta += sig[2] * e();
            n.p += sig[3] * e();
            n.q += sig[4] * e();
            n.r += sig[5] * e();
            n.phi += sig[6] * e();
            n.theta += sig[7] * e();
            n.psi += sig[8] * e();
            n.ax += sig[9] * e();
            n.ay += sig[10] * e();
            n.az += sig[11] * e();
            let (sa, ca) = n.alpha.sin_cos();
            let (sb, cb) = n.beta.sin_cos();
            n.u = n.v * ca * cb;
            n.vv = n.v * sb;
            n.w = n.v * sa * cb;
            n
        })
        .collect()
}

/// Ranges (min, max) of a channel over the log.
pub fn range(samples: &[Sample], f: impl Fn(&Sample) -> f64) -> (f64, f64) {
    samples
        .iter()
        .map(f)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        })
}
