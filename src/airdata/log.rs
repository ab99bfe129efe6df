//! Flight logs in and out of the reconstruction: the measurements of a log, and the log with
//! the reconstructed air data in its columns.

use super::{reconstruct, AirDataError, Measurements, Options, Reconstruction, SideForceModel};
use crate::environment::Atmosphere;
use crate::ingest::{FlightLog, Table, INERTIAL_VELOCITY, POSITION};
use crate::model::Aircraft;

impl Measurements {
    /// The measurements of a flight log: IMU, attitude, pitot `V`, the inertial velocity
    /// and position where logged, the density from `rho` or else the standard atmosphere at
    /// the height (`h`, or `-d`; 100 m without either).
    pub fn of_log(log: &FlightLog) -> Measurements {
        let col = |n: &str| log.col(n).to_vec();
        let three = |names: [&str; 3]| -> Option<[Vec<f64>; 3]> {
            names
                .iter()
                .all(|c| log.table.has(c))
                .then(|| names.map(&col))
        };
        let height = log
            .table
            .get("h")
            .map(<[f64]>::to_vec)
            .or_else(|| log.table.get("d").map(|d| d.iter().map(|d| -d).collect()));
        let n = log.len();
        let rho = log
            .table
            .get("rho")
            .map(<[f64]>::to_vec)
            .unwrap_or_else(|| {
                (0..n)
                    .map(|k| {
                        let h = height.as_ref().map_or(DEFAULT_ALTITUDE, |h| h[k]);
                        let h = if h.is_finite() { h } else { DEFAULT_ALTITUDE };
                        Atmosphere::Standard1976.density(h)
                    })
                    .collect()
            });
        let (de_l, de_r) = (log.col("de_l"), log.col("de_r"));
        Measurements {
            t: col("t"),
            gyro: ["p", "q", "r"].map(col),
            accel: ["ax", "ay", "az"].map(col),
            attitude: ["phi", "theta", "psi"].map(col),
            velocity: three(INERTIAL_VELOCITY),
            position: three(POSITION),
            height: log.table.get("h").map(<[f64]>::to_vec),
            airspeed: col("V"),
            rho,
            controls: [
                de_l.iter().zip(de_r).map(|(l, r)| (l + r) / 2.0).collect(),
                de_l.iter().zip(de_r).map(|(l, r)| (l - r) / 2.0).collect(),
                col("dr"),
                col("thr"),
            ],
        }
    }
}

/// Altitude (m) of the density when a log has neither `rho` nor a height.
const DEFAULT_ALTITUDE: f64 = 100.0;

/// A log with its air data reconstructed.
#[derive(Debug, Clone)]
pub struct Completed {
    /// The log: alpha, beta, u, v, w and the true airspeed `V` reconstructed, the pitot's
    /// reading kept as `V_pitot`, the wind as `wind_n, wind_e, wind_d`, the gyro and
    /// accelerometer columns with the estimated biases removed, and the 1-sigma of the
    /// reconstructed channels as `alpha_sigma, beta_sigma, V_sigma`.
    pub log: FlightLog,
    /// The reconstruction itself.
    pub reconstruction: Reconstruction,
    /// The settings it was made with (the wind walk raised in turbulence).
    pub options: Options,
}

/// Columns the completed log replaces or adds, in order.
const ADDED: [&str; 13] = [
    "alpha",
    "beta",
    "u",
    "v",
    "w",
    "V",
    "V_pitot",
    "wind_n",
    "wind_e",
    "wind_d",
    "alpha_sigma",
    "beta_sigma",
    "V_sigma",
];

/// Reconstructs the air data of `log` (with the side-force model of `aircraft` where it has
/// one) and writes it into the log's columns ([`Completed::log`]). Other columns are kept.
/// When the completed log's gust level shows turbulence ([`super::TURBULENT_GUST_RMS`]) and
/// the wind walk is slower than [`super::TURBULENT_WIND_WALK`], the log is reconstructed again
/// with that walk, and a warning says so.
pub fn complete_log(
    log: &FlightLog,
    aircraft: Option<&Aircraft>,
    o: &Options,
) -> Result<Completed, AirDataError> {
    let done = complete_once(log, aircraft, o)?;
    let level = super::gust_level(&done.log).unwrap_or(0.0);
    if level < super::TURBULENT_GUST_RMS || o.wind_walk >= super::TURBULENT_WIND_WALK {
        return Ok(done);
    }
    let faster = Options {
        wind_walk: super::TURBULENT_WIND_WALK,
        ..*o
    };
    let mut again = complete_once(log, aircraft, &faster)?;
    again.log.warnings.push(format!(
        "{}: turbulence (the wind history varies by {level:.2} m/s RMS): the wind \
         reconstructed as a random walk of {} m/s per sqrt(s) instead of {}",
        log.table.path.display(),
        faster.wind_walk,
        o.wind_walk
    ));
    Ok(again)
}

/// [`complete_log`] with the wind walk of `o`, whatever the gusts.
fn complete_once(
    log: &FlightLog,
    aircraft: Option<&Aircraft>,
    o: &Options,
) -> Result<Completed, AirDataError> {
    let file = log.table.path.display().to_string();
    let side = aircraft.and_then(SideForceModel::of);
    let r = reconstruct(&Measurements::of_log(log), side.as_ref(), o, &file)?;
    let debias = |name: &str, bias: &[f64]| -> Vec<f64> {
        log.col(name).iter().zip(bias).map(|(m, b)| m - b).collect()
    };
    let mut names = Vec::new();
    let mut cols = Vec::new();
    for n in log.table.names() {
        if ADDED.contains(&n.as_str()) {
            continue;
        }
        let v = match n.as_str() {
            "p" | "q" | "r" => debias(n, &r.gyro_bias[axis(n)]),
            "ax" | "ay" | "az" => debias(n, &r.accel_bias[axis(n)]),
            _ => log.table.get(n).unwrap_or_default().to_vec(),
        };
        names.push(n.clone());
        cols.push(v);
    }
    let added: [&[f64]; 13] = [
        &r.alpha,
        &r.beta,
        &r.uvw[0],
        &r.uvw[1],
        &r.uvw[2],
        &r.airspeed,
        log.col("V"),
        &r.wind[0],
        &r.wind[1],
        &r.wind[2],
        &r.sigma[1],
        &r.sigma[2],
        &r.sigma[0],
    ];
    for (n, v) in ADDED.iter().zip(added) {
        names.push(n.to_string());
        cols.push(v.to_vec());
    }
    let table = Table::from_columns(&log.table.path, names, cols).map_err(|e| AirDataError {
        file: file.clone(),
        reason: e.to_string(),
    })?;
    let mut out = FlightLog::from_table(table).map_err(|e| AirDataError {
        file: file.clone(),
        reason: e.to_string(),
    })?;
    out.warnings = log.warnings.clone();
    out.warnings.push(format!(
        "{file}: no alpha, beta: air data reconstructed from the IMU, attitude, {} and pitot \
         (mean wind n {:.2}, e {:.2}, d {:.2} m/s; sideslip from {})",
        if log.table.has("vn") {
            "GPS/EKF velocity"
        } else {
            "position"
        },
        r.constants.wind[0],
        r.constants.wind[1],
        r.constants.wind[2],
        match r.sideslip {
            super::Sideslip::SideForce(_) => "the side force",
            super::Sideslip::Prior(_) => "a prior of zero",
        }
    ));
    Ok(Completed {
        log: out,
        reconstruction: r,
        options: *o,
    })
}

/// The body axis (0 x, 1 y, 2 z) of an IMU column name.
fn axis(name: &str) -> usize {
    match name {
        "p" | "ax" => 0,
        "q" | "ay" => 1,
        _ => 2,
    }
}

impl Completed {
    /// The completed log with its air data recomputed for the wind moved along each column
    /// of the Cholesky factor of the wind's covariance (three logs): identifying from each and
    /// comparing carries the wind's uncertainty into the estimates (a consider covariance).
    pub fn wind_perturbed(&self) -> Vec<FlightLog> {
        let c = &self.reconstruction.constants.wind_cov;
        let m = nalgebra::Matrix3::from_fn(|i, j| c[i][j]);
        let l = match m.cholesky() {
            Some(ch) => ch.l(),
            None => nalgebra::Matrix3::from_diagonal(&m.diagonal().map(|v| v.max(0.0).sqrt())),
        };
        (0..3)
            .map(|k| {
                let dw = [l[(0, k)], l[(1, k)], l[(2, k)]];
                let (air, uvw) = self.reconstruction.with_wind_offset(dw);
                let moved: [(&str, &[f64]); 6] = [
                    ("V", &air[0]),
                    ("alpha", &air[1]),
                    ("beta", &air[2]),
                    ("u", &uvw[0]),
                    ("v", &uvw[1]),
                    ("w", &uvw[2]),
                ];
                with_columns(&self.log, &moved)
            })
            .collect()
    }
}

/// `log` with the named columns replaced (each present in it).
fn with_columns(log: &FlightLog, moved: &[(&str, &[f64])]) -> FlightLog {
    let names: Vec<String> = log.table.names().to_vec();
    let cols: Vec<Vec<f64>> = names
        .iter()
        .map(|n| match moved.iter().find(|(m, _)| m == n) {
            Some((_, v)) => v.to_vec(),
            None => log.table.get(n).unwrap_or_default().to_vec(),
        })
        .collect();
    let table = Table::from_columns(&log.table.path, names, cols)
        .expect("the columns of a flight log, renamed nothing");
    let mut out = FlightLog::from_table(table).expect("a flight log with columns replaced");
    out.warnings = log.warnings.clone();
    out
}

/// The logs as identification, validation and discovery use them, and what the
/// reconstructions found.
#[derive(Debug, Clone, Default)]
pub struct CompletedLogs {
    /// The logs in the order given, each without alpha and beta completed.
    pub logs: Vec<FlightLog>,
    /// One summary per reconstructed log, in log order.
    pub summaries: Vec<super::AirDataSummary>,
    /// Sets of logs, each like `logs` but with one reconstructed log's wind moved by one
    /// column of its covariance's Cholesky factor ([`Completed::wind_perturbed`]); empty
    /// when nothing was reconstructed.
    pub wind_perturbed: Vec<Vec<FlightLog>>,
}

/// The logs as the identification, validation and discovery use them: each log without alpha
/// and beta (and every log when `always`) completed by the reconstruction, the others as they
/// are.
pub fn complete_logs(
    logs: Vec<FlightLog>,
    aircraft: Option<&Aircraft>,
    always: bool,
    o: &Options,
) -> Result<CompletedLogs, AirDataError> {
    let mut out = CompletedLogs::default();
    let mut perturbed: Vec<(usize, Vec<FlightLog>)> = Vec::new();
    for log in logs {
        if log.has_air_angles() && !always {
            out.logs.push(log);
            continue;
        }
        let done = complete_log(&log, aircraft, o)?;
        out.summaries.push(super::air_data_summary(
            &log.table.path.display().to_string(),
            &done.reconstruction,
            &done.options,
        ));
        perturbed.push((out.logs.len(), done.wind_perturbed()));
        out.logs.push(done.log);
    }
    for (i, moved) in perturbed {
        for m in moved {
            let mut set = out.logs.clone();
            set[i] = m;
            out.wind_perturbed.push(set);
        }
    }
    Ok(out)
}
