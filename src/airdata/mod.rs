//! Flight-path reconstruction with wind estimation: the air data a log without air-flow vanes
//! does not measure (alpha, beta, the true airspeed) from the IMU, the attitude, the GPS/EKF
//! velocity and position and the pitot, with the wind, the IMU biases and the pitot scale
//! factor estimated alongside (Klein & Morelli 2006, ch. 10; Jategaonkar 2015, ch. 10).
//!
//! An extended Kalman filter runs over the strapdown kinematics (IMU as inputs, 19 states:
//! attitude, velocity, position, wind, gyro and accelerometer biases, pitot scale) and a
//! Rauch-Tung-Striebel smoother runs back over it. Kinematics alone make the wind observable
//! only as the heading changes; sideslip is made observable by the side force (the measured ay
//! against the aircraft file's CY model) when the file has a usable CY_beta, else by a prior
//! beta = 0 (said in the result). The vertical wind is a constant with a prior of zero: a
//! pitot cannot tell it from angle of attack.

mod filter;
mod gusts;
mod log;
mod measure;
mod state;
mod summary;

pub use gusts::{gust_level, gust_rms, NOISE_WINDOW, TREND_WINDOW, TURBULENT_GUST_RMS};
pub use log::{complete_log, complete_logs, Completed, CompletedLogs};
pub use measure::SideForceModel;
pub use summary::{air_data_summary, AirDataSummary, Biases};

use filter::{ProcessNoise, Sample, Setup};
use measure::{white_noise_sigma, Channel, Context};
use nalgebra::Vector3;
use state::{Imu, ACCEL, ATT, GYRO, N, P, PITOT, POS, VEL, WIND, X};

/// What the reconstruction reads, per sample (SI; NaN where a sample lacks a value).
#[derive(Debug, Clone, Default)]
pub struct Measurements {
    /// Sample times (s), strictly increasing.
    pub t: Vec<f64>,
    /// Gyro p, q, r (rad/s, body axes).
    pub gyro: [Vec<f64>; 3],
    /// Accelerometer ax, ay, az (m/s^2, body-axis specific force).
    pub accel: [Vec<f64>; 3],
    /// Euler angles phi, theta, psi (rad, 3-2-1).
    pub attitude: [Vec<f64>; 3],
    /// Inertial velocity vn, ve, vd (m/s), when logged.
    pub velocity: Option<[Vec<f64>; 3]>,
    /// Position n, e, d (m, NED), when logged.
    pub position: Option<[Vec<f64>; 3]>,
    /// Barometric height h (m), when logged (used without a `d`).
    pub height: Option<Vec<f64>>,
    /// Pitot true airspeed (m/s).
    pub airspeed: Vec<f64>,
    /// Air density (kg/m^3), per sample.
    pub rho: Vec<f64>,
    /// de_sym, de_asy, dr (rad) and thr (0..1), for the side-force model.
    pub controls: [Vec<f64>; 4],
}

/// Settings of the reconstruction; [`Options::default`] gives the documented values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Horizontal wind random walk (m/s per sqrt(s)): how fast the wind may drift. A log
    /// whose reconstruction shows turbulence ([`TURBULENT_GUST_RMS`]) is reconstructed again
    /// with at least [`TURBULENT_WIND_WALK`].
    pub wind_walk: f64,
    /// Prior 1-sigma of the vertical wind (m/s), a constant of prior value zero.
    pub vertical_wind_sigma: f64,
    /// Prior 1-sigma of the sideslip (rad) when the side force cannot be used.
    pub sideslip_sigma: f64,
    /// Use the aircraft's side-force model where it has one.
    pub side_force: bool,
    /// Gyro bias random walk (rad/s per sqrt(s)).
    pub gyro_bias_walk: f64,
    /// Accelerometer bias random walk (m/s^2 per sqrt(s)).
    pub accel_bias_walk: f64,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            wind_walk: 0.02,
            vertical_wind_sigma: 0.1,
            sideslip_sigma: 0.2,
            side_force: true,
            gyro_bias_walk: 1e-5,
            accel_bias_walk: 1e-4,
        }
    }
}

/// Horizontal wind random walk (m/s per sqrt(s)) of a log in turbulence: fast enough for
/// the wind to follow the slow part of the gusts (on real/turbulent.csv the mean wind comes
/// out 0.14 m/s off instead of 0.52 m/s with the still-air walk).
pub const TURBULENT_WIND_WALK: f64 = 0.3;

/// How the sideslip was made observable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sideslip {
    /// The side force: measured ay against the aircraft's CY, whose CY_beta (1/rad) is held.
    SideForce(f64),
    /// A prior beta = 0 with this 1-sigma (rad).
    Prior(f64),
}

/// The reconstructed air data, per sample, and the constants estimated with it.
#[derive(Debug, Clone)]
pub struct Reconstruction {
    /// Sample times (s).
    pub t: Vec<f64>,
    /// True airspeed (m/s), angle of attack and sideslip (rad).
    pub airspeed: Vec<f64>,
    /// Angle of attack atan2(w, u) (rad).
    pub alpha: Vec<f64>,
    /// Sideslip asin(v / V) (rad).
    pub beta: Vec<f64>,
    /// Air-relative body velocity u, v, w (m/s).
    pub uvw: [Vec<f64>; 3],
    /// 1-sigma of airspeed, alpha, beta per sample.
    pub sigma: [Vec<f64>; 3],
    /// Wind wn, we, wd (m/s, NED) per sample.
    pub wind: [Vec<f64>; 3],
    /// Gyro biases p, q, r (rad/s) per sample (measured = true + bias).
    pub gyro_bias: [Vec<f64>; 3],
    /// Accelerometer biases x, y, z (m/s^2) per sample.
    pub accel_bias: [Vec<f64>; 3],
    /// The constants over the log: mean and 1-sigma.
    pub constants: Constants,
    /// Innovation RMS per measured channel, in the channel's unit (rad, m/s, m, m/s^2).
    pub rms: Vec<(&'static str, f64)>,
    /// The white-noise level assumed per channel (from the log's second differences).
    pub noise: Vec<(&'static str, f64)>,
    /// How the sideslip was made observable.
    pub sideslip: Sideslip,
    /// The smoothed attitude, velocity and wind of each sample (the states the air data are
    /// made of), for [`Reconstruction::with_wind_offset`].
    navigation: Vec<[f64; 9]>,
}

impl Reconstruction {
    /// The air data as they would be with the wind moved by `dw` (m/s, NED) at every sample:
    /// [airspeed, alpha, beta] and [u, v, w]. Used to carry the wind's uncertainty into what
    /// is estimated from the air data.
    pub fn with_wind_offset(&self, dw: [f64; 3]) -> ([Vec<f64>; 3], [Vec<f64>; 3]) {
        let n = self.navigation.len();
        let mut air: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::with_capacity(n));
        let mut uvw: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::with_capacity(n));
        for s in &self.navigation {
            let mut x = X::zeros();
            for i in 0..3 {
                x[ATT + i] = s[i];
                x[VEL + i] = s[3 + i];
                x[WIND + i] = s[6 + i] + dw[i];
            }
            let f = state::air_data(&x);
            let va = state::air_velocity(&x);
            for i in 0..3 {
                air[i].push(f[i]);
                uvw[i].push(va[i]);
            }
        }
        (air, uvw)
    }
}

/// The constants of a reconstruction: means over the log and their 1-sigma (the biases and
/// the pitot scale: root-mean smoothed variance; the wind: the mean's own covariance).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constants {
    /// Mean wind n, e, d (m/s).
    pub wind: [f64; 3],
    /// 1-sigma of the mean wind (m/s), from the smoothed covariances of every pair of
    /// samples.
    pub wind_sigma: [f64; 3],
    /// Gyro biases (rad/s).
    pub gyro: [f64; 3],
    /// Their 1-sigma.
    pub gyro_sigma: [f64; 3],
    /// Accelerometer biases (m/s^2).
    pub accel: [f64; 3],
    /// Their 1-sigma.
    pub accel_sigma: [f64; 3],
    /// Pitot scale factor (measured / true).
    pub pitot_scale: f64,
    /// Its 1-sigma.
    pub pitot_scale_sigma: f64,
    /// Covariance of the mean wind n, e, d ((m/s)^2): the error common to every sample.
    pub wind_cov: [[f64; 3]; 3],
}

/// Why a reconstruction cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: cannot reconstruct the air data: {reason}")]
pub struct AirDataError {
    /// The log.
    pub file: String,
    /// Why.
    pub reason: String,
}

/// Floors of the white-noise levels (per sample): a log without noise (a simulation) must
/// not make the filter trust a channel infinitely. Gyro rad/s, accelerometer m/s^2,
/// attitude rad, velocity m/s, position m, airspeed m/s.
const NOISE_FLOOR: [f64; 6] = [1e-4, 1e-3, 2e-4, 5e-3, 2e-2, 1e-2];

/// Samples needed at least (about one second at 50 Hz).
const MIN_SAMPLES: usize = 50;

/// Airspeed below which a pitot sample is not used (m/s): the aircraft is not flying.
const MIN_AIRSPEED: f64 = 3.0;

fn noise_of(y: &[f64], angle: bool, floor: f64) -> f64 {
    white_noise_sigma(y, angle).unwrap_or(floor).max(floor)
}

/// The first finite value of a channel.
fn first_finite(y: &[f64]) -> Option<f64> {
    y.iter().copied().find(|v| v.is_finite())
}

/// Ground velocity per sample: the logged vn, ve, vd, or centred differences of the position
/// over about one second.
fn ground_velocity(m: &Measurements) -> Option<[Vec<f64>; 3]> {
    if let Some(v) = &m.velocity {
        return Some(v.clone());
    }
    let pos = m.position.as_ref()?;
    let n = m.t.len();
    let dt = (m.t[n - 1] - m.t[0]) / (n - 1) as f64;
    let half = ((0.5 / dt).round() as usize).clamp(1, n / 2);
    Some(std::array::from_fn(|i| {
        (0..n)
            .map(|k| {
                let (a, b) = (k.saturating_sub(half), (k + half).min(n - 1));
                (pos[i][b] - pos[i][a]) / (m.t[b] - m.t[a])
            })
            .collect()
    }))
}

/// A first guess of the steady horizontal wind and the pitot scale: least squares of
/// k |v_g - w| = V_pitot over the log (Gauss-Newton from still air and k = 1).
fn initial_wind(vg: &[Vec<f64>; 3], vm: &[f64]) -> ([f64; 2], f64) {
    let mut p = nalgebra::Vector3::new(0.0, 0.0, 1.0);
    for _ in 0..20 {
        let mut a = nalgebra::Matrix3::zeros();
        let mut g = nalgebra::Vector3::zeros();
        for k in 0..vm.len() {
            let rel = [vg[0][k] - p[0], vg[1][k] - p[1], vg[2][k]];
            let v = (rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2]).sqrt();
            if !(v.is_finite() && vm[k].is_finite() && vm[k] > MIN_AIRSPEED) {
                continue;
            }
            let e = vm[k] - p[2] * v;
            let j = nalgebra::Vector3::new(-p[2] * rel[0] / v, -p[2] * rel[1] / v, v);
            a += j * j.transpose();
            g += j * e;
        }
        match a.lu().solve(&g) {
            Some(d) if d.iter().all(|v| v.is_finite()) => {
                p += d;
                if d.norm() < 1e-9 {
                    break;
                }
            }
            _ => return ([0.0, 0.0], 1.0),
        }
    }
    if p[2] > 0.5 && p[2] < 2.0 {
        ([p[0], p[1]], p[2])
    } else {
        ([0.0, 0.0], 1.0)
    }
}

/// The per-channel noise levels of the log.
struct NoiseLevels {
    gyro: [f64; 3],
    accel: [f64; 3],
    attitude: [f64; 3],
    velocity: [f64; 3],
    position: [f64; 3],
    height: f64,
    airspeed: f64,
}

impl NoiseLevels {
    fn of(m: &Measurements) -> NoiseLevels {
        let three = |c: &[Vec<f64>; 3], angle: bool, floor: f64| {
            std::array::from_fn(|i| noise_of(&c[i], angle, floor))
        };
        let f = NOISE_FLOOR;
        NoiseLevels {
            gyro: three(&m.gyro, false, f[0]),
            accel: three(&m.accel, false, f[1]),
            attitude: three(&m.attitude, true, f[2]),
            velocity: m
                .velocity
                .as_ref()
                .map_or([f[3]; 3], |v| three(v, false, f[3])),
            position: m
                .position
                .as_ref()
                .map_or([f[4]; 3], |p| three(p, false, f[4])),
            height: m.height.as_ref().map_or(f[4], |h| noise_of(h, false, f[4])),
            airspeed: noise_of(&m.airspeed, false, f[5]),
        }
    }

    fn sigma(&self, ch: Channel, sideslip: f64) -> f64 {
        match ch {
            Channel::Attitude(i) => self.attitude[i],
            Channel::Velocity(i) => self.velocity[i],
            Channel::Position(i) => self.position[i],
            Channel::Height => self.height,
            Channel::Airspeed => self.airspeed,
            Channel::SideForce => self.accel[1],
            Channel::SideslipPrior => sideslip,
        }
    }

    fn listed(&self, m: &Measurements) -> Vec<(&'static str, f64)> {
        let mut out = Vec::new();
        for (names, v) in [
            (["p", "q", "r"], self.gyro),
            (["ax", "ay", "az"], self.accel),
            (["phi", "theta", "psi"], self.attitude),
        ] {
            out.extend(names.into_iter().zip(v));
        }
        if m.velocity.is_some() {
            out.extend(["vn", "ve", "vd"].into_iter().zip(self.velocity));
        }
        if m.position.is_some() {
            out.extend(["n", "e", "d"].into_iter().zip(self.position));
        } else if m.height.is_some() {
            out.push(("h", self.height));
        }
        out.push(("V", self.airspeed));
        out
    }
}

fn check(m: &Measurements, file: &str) -> Result<(), AirDataError> {
    let err = |reason: String| AirDataError {
        file: file.to_string(),
        reason,
    };
    let n = m.t.len();
    if n < MIN_SAMPLES {
        return Err(err(format!(
            "{n} samples; the reconstruction needs at least {MIN_SAMPLES}"
        )));
    }
    if m.velocity.is_none() && m.position.is_none() {
        return Err(err(
            "neither vn, ve, vd nor n, e, d: without the inertial velocity or position nothing \
             ties the air data to the ground"
                .into(),
        ));
    }
    let named = [
        ("p", &m.gyro[0]),
        ("q", &m.gyro[1]),
        ("r", &m.gyro[2]),
        ("ax", &m.accel[0]),
        ("ay", &m.accel[1]),
        ("az", &m.accel[2]),
        ("phi", &m.attitude[0]),
        ("theta", &m.attitude[1]),
        ("psi", &m.attitude[2]),
        ("V", &m.airspeed),
    ];
    for (name, y) in named {
        if first_finite(y).is_none() {
            return Err(err(format!("column {name} has no finite value")));
        }
    }
    Ok(())
}

/// The samples the filter runs over: the IMU (a missing value holds the previous one), the
/// context of the side force, and the finite measurements.
fn samples(m: &Measurements, use_side: bool) -> Vec<Sample> {
    let n = m.t.len();
    let mut last = [0.0; 6];
    for (i, c) in m.gyro.iter().chain(m.accel.iter()).enumerate() {
        last[i] = first_finite(c).unwrap_or(0.0);
    }
    (0..n)
        .map(|k| {
            for (i, c) in m.gyro.iter().chain(m.accel.iter()).enumerate() {
                if c[k].is_finite() {
                    last[i] = c[k];
                }
            }
            let mut measured = Vec::with_capacity(12);
            let mut push = |ch: Channel, y: f64| {
                if y.is_finite() {
                    measured.push((ch, y));
                }
            };
            for i in 0..3 {
                push(Channel::Attitude(i), m.attitude[i][k]);
            }
            if let Some(v) = &m.velocity {
                (0..3).for_each(|i| push(Channel::Velocity(i), v[i][k]));
            }
            if let Some(p) = &m.position {
                (0..3).for_each(|i| push(Channel::Position(i), p[i][k]));
            } else if let Some(h) = &m.height {
                push(Channel::Height, h[k]);
            }
            if m.airspeed[k] > MIN_AIRSPEED {
                push(Channel::Airspeed, m.airspeed[k]);
                if use_side {
                    push(Channel::SideForce, m.accel[1][k]);
                } else {
                    push(Channel::SideslipPrior, 0.0);
                }
            }
            let controls = std::array::from_fn(|i| {
                let c = m.controls[i][k];
                if c.is_finite() {
                    c
                } else {
                    0.0
                }
            });
            Sample {
                t: m.t[k],
                imu: Imu {
                    gyro: Vector3::new(last[0], last[1], last[2]),
                    accel: Vector3::new(last[3], last[4], last[5]),
                },
                ctx: Context {
                    gyro: Vector3::new(last[0], last[1], last[2]),
                    controls,
                    rho: m.rho[k],
                    airspeed: m.airspeed[k],
                },
                measured,
            }
        })
        .collect()
}

/// Initial gyro and accelerometer bias 1-sigma (rad/s, m/s^2), pitot scale 1-sigma, and the
/// 1-sigma of the first guess of the horizontal wind (m/s).
const PRIOR_SIGMA: [f64; 4] = [0.02, 0.3, 0.05, 1.0];

/// The initial state and covariance.
fn initial(m: &Measurements, noise: &NoiseLevels, o: &Options) -> (X, P) {
    let mut x = X::zeros();
    let mut p = P::zeros();
    let vg = ground_velocity(m).expect("checked: velocity or position");
    let (wind, k) = initial_wind(&vg, &m.airspeed);
    for i in 0..3 {
        x[ATT + i] = first_finite(&m.attitude[i]).unwrap_or(0.0);
        p[(ATT + i, ATT + i)] = noise.attitude[i].powi(2);
        x[VEL + i] = first_finite(&vg[i]).unwrap_or(0.0);
        p[(VEL + i, VEL + i)] = if m.velocity.is_some() {
            noise.velocity[i].powi(2)
        } else {
            1.0
        };
        x[POS + i] = match (&m.position, i) {
            (Some(pos), _) => first_finite(&pos[i]).unwrap_or(0.0),
            (None, 2) => m
                .height
                .as_ref()
                .and_then(|h| first_finite(h))
                .map_or(0.0, |h| -h),
            _ => 0.0,
        };
        p[(POS + i, POS + i)] = noise.position[i].powi(2).max(1.0);
        p[(GYRO + i, GYRO + i)] = PRIOR_SIGMA[0].powi(2);
        p[(ACCEL + i, ACCEL + i)] = PRIOR_SIGMA[1].powi(2);
    }
    x[WIND] = wind[0];
    x[WIND + 1] = wind[1];
    p[(WIND, WIND)] = PRIOR_SIGMA[3].powi(2);
    p[(WIND + 1, WIND + 1)] = PRIOR_SIGMA[3].powi(2);
    p[(WIND + 2, WIND + 2)] = o.vertical_wind_sigma.powi(2);
    x[PITOT] = k;
    p[(PITOT, PITOT)] = PRIOR_SIGMA[2].powi(2);
    (x, p)
}

/// Pitot scale random walk (per sqrt(s)): a constant in practice.
const PITOT_WALK: f64 = 1e-5;

/// Reconstructs the air data of `m` (`file` names the log in errors). `side` is the
/// aircraft's side-force model, used for the sideslip when given and `o.side_force` is set.
pub fn reconstruct(
    m: &Measurements,
    side: Option<&SideForceModel>,
    o: &Options,
    file: &str,
) -> Result<Reconstruction, AirDataError> {
    check(m, file)?;
    let side = side.filter(|_| o.side_force);
    let noise = NoiseLevels::of(m);
    let samples = samples(m, side.is_some());
    let variance = |ch: Channel| noise.sigma(ch, o.sideslip_sigma).powi(2);
    let setup = Setup {
        samples: &samples,
        noise: ProcessNoise {
            gyro: noise.gyro,
            accel: noise.accel,
            wind: o.wind_walk,
            vertical_wind: 0.0,
            gyro_bias: o.gyro_bias_walk,
            accel_bias: o.accel_bias_walk,
            pitot: PITOT_WALK,
        },
        variance: &variance,
        side,
    };
    let (x0, p0) = initial(m, &noise, o);
    let out = filter::run(&setup, x0, p0);
    let sideslip = match side {
        Some(s) => Sideslip::SideForce(s.cy_beta),
        None => Sideslip::Prior(o.sideslip_sigma),
    };
    Ok(assemble(m, &out, &noise, sideslip))
}

/// The air data of each smoothed state with its 1-sigma (the Jacobian of V, alpha, beta
/// carried through the state covariance).
fn air_data_with_sigma(x: &X, p: &P) -> ([f64; 3], [f64; 3]) {
    let f = state::air_data(x);
    let mut jac = nalgebra::SMatrix::<f64, 3, N>::zeros();
    for j in ATT..WIND + 3 {
        let h = 1e-6 * x[j].abs().max(1.0);
        let (mut a, mut b) = (*x, *x);
        a[j] += h;
        b[j] -= h;
        let (fa, fb) = (state::air_data(&a), state::air_data(&b));
        for i in 0..3 {
            jac[(i, j)] = (fa[i] - fb[i]) / (2.0 * h);
        }
    }
    let cov = jac * p * jac.transpose();
    (f, std::array::from_fn(|i| cov[(i, i)].max(0.0).sqrt()))
}

fn mean_and_sigma(x: &[X], p: &[P], k: usize) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().map(|x| x[k]).sum::<f64>() / n;
    let var = p.iter().map(|p| p[(k, k)]).sum::<f64>() / n;
    (mean, var.max(0.0).sqrt())
}

fn assemble(
    m: &Measurements,
    out: &filter::Smoothed,
    noise: &NoiseLevels,
    sideslip: Sideslip,
) -> Reconstruction {
    let n = out.x.len();
    let mut air: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::with_capacity(n));
    let mut sigma: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::with_capacity(n));
    let mut uvw: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::with_capacity(n));
    for (x, p) in out.x.iter().zip(&out.p) {
        let (f, s) = air_data_with_sigma(x, p);
        let va = state::air_velocity(x);
        for i in 0..3 {
            air[i].push(f[i]);
            sigma[i].push(s[i]);
            uvw[i].push(va[i]);
        }
    }
    let series = |k: usize| -> Vec<f64> { out.x.iter().map(|x| x[k]).collect() };
    let ms = |k: usize| mean_and_sigma(&out.x, &out.p, k);
    let three = |k: usize| -> ([f64; 3], [f64; 3]) {
        let v: [(f64, f64); 3] = std::array::from_fn(|i| ms(k + i));
        (v.map(|a| a.0), v.map(|a| a.1))
    };
    let (wind, _) = three(WIND);
    let wind_sigma = std::array::from_fn(|i| out.wind_mean_cov[(i, i)].max(0.0).sqrt());
    let (gyro, gyro_sigma) = three(GYRO);
    let (accel, accel_sigma) = three(ACCEL);
    let (pitot_scale, pitot_scale_sigma) = ms(PITOT);
    let wind_cov = std::array::from_fn(|i| std::array::from_fn(|j| out.wind_mean_cov[(i, j)]));
    let [airspeed, alpha, beta] = air;
    Reconstruction {
        t: m.t.clone(),
        airspeed,
        alpha,
        beta,
        uvw,
        sigma,
        wind: std::array::from_fn(|i| series(WIND + i)),
        gyro_bias: std::array::from_fn(|i| series(GYRO + i)),
        accel_bias: std::array::from_fn(|i| series(ACCEL + i)),
        constants: Constants {
            wind,
            wind_sigma,
            gyro,
            gyro_sigma,
            accel,
            accel_sigma,
            pitot_scale,
            pitot_scale_sigma,
            wind_cov,
        },
        rms: out
            .innovations
            .iter()
            .map(|(c, s, k)| (c.name(), (s / *k as f64).sqrt()))
            .collect(),
        noise: noise.listed(m),
        sideslip,
        navigation: out
            .x
            .iter()
            .map(|x| std::array::from_fn(|i| x[[ATT, VEL, WIND][i / 3] + i % 3]))
            .collect(),
    }
}
