//! From a flight log to what equation-error regression needs: smoothed states, their time
//! derivatives, the regressors of conventions.md and the measured non-dimensional
//! coefficients (all six).
//!
//! Forces: the aerodynamic force is the measured specific force times the mass, minus the
//! model's thrust along body x; CL and CD come from the body-axis force by the stability-axis
//! rotation of conventions.md (CL = X sin(alpha) - Z cos(alpha), CD = -X cos(alpha) -
//! Z sin(alpha), with X, Z the body forces over qbar S). Moments: J omega_dot + omega x J omega
//! (thesis eqs. 3.25-3.30), with omega_dot from the smoothed differentiation of p, q, r.

use super::smooth::{fourier, savitzky_golay, Smoothed};
use crate::atmosphere::Atmosphere;
use crate::dynamics::ActuatorModel;
use crate::ingest::{Between, ControlSchedule, FlightLog};
use crate::model::{Aircraft, Regressor};
use nalgebra::Vector3;

/// How measured signals are smoothed and differentiated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Smoother {
    /// Global Fourier smoothing with a data-chosen cutoff (see [`super::smooth`]).
    Fourier,
    /// Savitzky-Golay: polynomial order and half-width in samples.
    SavitzkyGolay { order: usize, half: usize },
    /// No smoothing; derivatives by central differences.
    Raw,
}

impl Smoother {
    pub fn apply(&self, x: &[f64], dt: f64) -> Smoothed {
        match *self {
            Smoother::Fourier => fourier(x, dt),
            Smoother::SavitzkyGolay { order, half } => savitzky_golay(x, dt, order, half),
            Smoother::Raw => {
                let n = x.len();
                let d: Vec<f64> = (0..n)
                    .map(|i| {
                        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
                        if b > a {
                            (x[b] - x[a]) / ((b - a) as f64 * dt)
                        } else {
                            0.0
                        }
                    })
                    .collect();
                Smoothed {
                    value: x.to_vec(),
                    derivative: d,
                    cutoff_hz: f64::NAN,
                    noise_sigma: f64::NAN,
                }
            }
        }
    }
}

/// How the logged surfaces are turned into the positions the aerodynamics saw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputModel {
    /// Reconstruction between samples (see [`Between`]).
    pub between: Between,
    /// Pass the reconstruction through the model's [actuators] (limits, rate limit, delay).
    pub actuators: bool,
}

impl Default for InputModel {
    fn default() -> Self {
        InputModel {
            between: Between::Linear,
            actuators: false,
        }
    }
}

/// Substeps per sample for rebuilding the surface motion.
const SUBSTEPS: usize = 20;

/// Surface positions and throttle as the equation-error regressors see them: the rebuilt
/// continuous signal at each sample instant, or (`averaged`) its mean over one sample interval
/// centred on each sample, the window a smoothed derivative of the states looks through.
pub fn surface_regressors(
    ac: &Aircraft,
    log: &FlightLog,
    input: InputModel,
    averaged: bool,
) -> [Vec<f64>; 4] {
    if !input.actuators {
        return surface_regressors_direct(log, input.between, averaged);
    }
    let t = log.t();
    let n = t.len();
    let mut sched = match ControlSchedule::from_table(&log.table) {
        Ok(s) => s,
        Err(_) => unreachable!("flight logs carry the control columns"),
    };
    sched.between = input.between;
    let dt = (t[n - 1] - t[0]) / (n - 1).max(1) as f64;
    let h = dt / SUBSTEPS as f64;
    // Fine grid from t0 - dt/2 to t_end + dt/2, midpoints of substeps.
    let start = t[0] - 0.5 * dt;
    let m = n * SUBSTEPS;
    let mut act = ActuatorModel::new(ac.actuators, start, sched.at(start));
    let mut fine = [vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]];
    // Position at each sample instant exactly: the actuator state at the end of the substep
    // that ends at t_k, or the reconstruction evaluated at t_k.
    let mut at_sample = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    #[allow(clippy::needless_range_loop)]
    for j in 0..m {
        let tm = start + (j as f64 + 0.5) * h;
        let cmd = sched.at(tm);
        let s = if input.actuators {
            act.step(tm, cmd, h)
        } else {
            cmd
        };
        fine[0][j] = s.de_l;
        fine[1][j] = s.de_r;
        fine[2][j] = s.dr;
        fine[3][j] = s.thr;
        if j % SUBSTEPS == SUBSTEPS / 2 - 1 {
            let k = j / SUBSTEPS;
            let s = if input.actuators { s } else { sched.at(t[k]) };
            for (c, v) in at_sample.iter_mut().zip([s.de_l, s.de_r, s.dr, s.thr]) {
                c[k] = v;
            }
        }
    }
    if !averaged {
        return at_sample;
    }
    let mut out = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    for (o, f) in out.iter_mut().zip(&fine) {
        for (k, ok) in o.iter_mut().enumerate() {
            *ok = f[k * SUBSTEPS..(k + 1) * SUBSTEPS].iter().sum::<f64>() / SUBSTEPS as f64;
        }
    }
    out
}

/// The same without an actuator model, in closed form: the mean over [t_k - dt/2, t_k + dt/2]
/// of the rebuilt signal is (s_k-1 + 6 s_k + s_k+1) / 8 for linear interpolation,
/// (s_k-1 + s_k) / 2 for hold and (s_k + s_k+1) / 2 for each-sample-ends-its-interval
/// (evenly spaced samples; the ends use the nearest values).
fn surface_regressors_direct(log: &FlightLog, between: Between, averaged: bool) -> [Vec<f64>; 4] {
    let f = |name: &str| -> Vec<f64> {
        let s = log.col(name);
        let n = s.len();
        if !averaged {
            return s.to_vec();
        }
        (0..n)
            .map(|k| {
                let (a, b) = (s[k.saturating_sub(1)], s[(k + 1).min(n - 1)]);
                match between {
                    Between::Linear => (a + 6.0 * s[k] + b) / 8.0,
                    Between::Hold => 0.5 * (a + s[k]),
                    Between::Next => 0.5 * (s[k] + b),
                }
            })
            .collect()
    };
    [f("de_l"), f("de_r"), f("dr"), f("thr")]
}

/// What smoothing found for one channel.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ChannelInfo {
    pub channel: String,
    pub cutoff_hz: f64,
    pub noise_sigma: f64,
}

/// Equation-error data of one log.
#[derive(Debug, Clone)]
pub struct Prepared {
    pub source: String,
    pub t: Vec<f64>,
    pub dt: f64,
    /// Regressor time histories for the force coefficients (CL, CD, CY), indexed by
    /// `Regressor::index`: surfaces at the sample instants, as the measured specific forces are.
    pub regressors: Vec<Vec<f64>>,
    /// The same for the moment coefficients (Cl, Cm, Cn): surfaces averaged over one sample
    /// interval, the window through which the smoothed angular acceleration sees them.
    pub moment_regressors: Vec<Vec<f64>>,
    /// Measured CL, CD, CY, Cl, Cm, Cn.
    pub coefficients: Vec<Vec<f64>>,
    /// Smoothed airspeed (m/s) and dynamic pressure (Pa).
    pub v: Vec<f64>,
    pub qbar: Vec<f64>,
    pub channels: Vec<ChannelInfo>,
}

#[derive(Debug, thiserror::Error)]
pub enum PrepareError {
    #[error("{file}: {reason}")]
    Log { file: String, reason: String },
}

/// Channels whose noise matters and that are smoothed.
const SMOOTHED: [&str; 9] = ["V", "alpha", "beta", "p", "q", "r", "ax", "ay", "az"];

pub fn prepare(
    ac: &Aircraft,
    log: &FlightLog,
    smoother: Smoother,
    input: InputModel,
    atmosphere: Atmosphere,
) -> Result<Prepared, PrepareError> {
    let file = log.table.path.display().to_string();
    let err = |reason: String| PrepareError::Log {
        file: file.clone(),
        reason,
    };
    let t = log.t();
    let n = t.len();
    if n < 20 {
        return Err(err(format!("{n} samples are too few to identify anything")));
    }
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    if let Some(i) = (1..n).find(|&i| ((t[i] - t[i - 1]) - dt).abs() > 0.01 * dt) {
        return Err(err(format!(
            "samples are not evenly spaced (line {}: step {} s against a mean of {dt} s); resample the log first",
            i + 2,
            t[i] - t[i - 1]
        )));
    }
    let used: Vec<&str> = SMOOTHED
        .iter()
        .copied()
        .chain(["de_l", "de_r", "dr", "thr"])
        .collect();
    let nan = log.table.nan_lines(&used);
    if let Some(first) = nan.first() {
        return Err(err(format!(
            "{} rows have missing or NaN values (first at line {first}); choose a segment without them (--from/--to)",
            nan.len()
        )));
    }
    // The channels are independent: smooth them in parallel (and the surfaces meanwhile).
    use rayon::prelude::*;
    let (smoothed, (surf, msurf)) = rayon::join(
        || {
            SMOOTHED
                .par_iter()
                .map(|name| smoother.apply(log.col(name), dt))
                .collect::<Vec<Smoothed>>()
        },
        || {
            rayon::join(
                || surface_regressors(ac, log, input, false),
                || surface_regressors(ac, log, input, true),
            )
        },
    );
    let channels: Vec<ChannelInfo> = SMOOTHED
        .iter()
        .zip(&smoothed)
        .map(|(name, s)| ChannelInfo {
            channel: name.to_string(),
            cutoff_hz: s.cutoff_hz,
            noise_sigma: s.noise_sigma,
        })
        .collect();
    let [v, alpha, beta, p, q, r, ax, ay, az]: [Smoothed; 9] = smoothed
        .try_into()
        .unwrap_or_else(|_| unreachable!("one result per smoothed channel"));

    let rho: Vec<f64> = match log.table.get("rho") {
        Some(rho) if rho.iter().all(|x| x.is_finite() && *x > 0.0) => rho.to_vec(),
        _ => {
            let h: Vec<f64> = match (log.table.get("h"), log.table.get("d")) {
                (Some(h), _) if h.iter().all(|x| x.is_finite()) => h.to_vec(),
                (_, Some(d)) if d.iter().all(|x| x.is_finite()) => d.iter().map(|d| -d).collect(),
                _ => return Err(err("needs air density: a rho column, or altitude (h or d) for the standard atmosphere".into())),
            };
            h.iter().map(|&h| atmosphere.density(h)).collect()
        }
    };

    let g = ac.geometry;
    let m = ac.mass.m;
    let j = ac.mass.tensor();
    let zeros = |k: usize| (0..k).map(|_| vec![0.0; n]).collect::<Vec<Vec<f64>>>();
    let mut regressors = zeros(Regressor::COUNT);
    let mut moment_regressors = zeros(Regressor::COUNT);
    let mut coefficients = zeros(6);
    let mut qbar = vec![0.0; n];
    let [de_l, de_r, dr, thr] = surf;
    let [mde_l, mde_r, mdr, mthr] = msurf;
    // One pass over the samples in parallel chunks: every output of sample i is written from
    // the smoothed states of sample i. Outputs, per chunk: the 10 regressors, the moment
    // regressors, the 6 coefficients, qbar.
    const CH: usize = 1 << 14;
    {
        use rayon::prelude::*;
        let mut groups: Vec<Vec<&mut [f64]>> = (0..n.div_ceil(CH)).map(|_| Vec::new()).collect();
        let outs = regressors
            .iter_mut()
            .chain(moment_regressors.iter_mut())
            .chain(coefficients.iter_mut())
            .map(|v| v.as_mut_slice())
            .chain([qbar.as_mut_slice()]);
        for o in outs {
            for (g, c) in groups.iter_mut().zip(o.chunks_mut(CH)) {
                g.push(c);
            }
        }
        const NR: usize = Regressor::COUNT;
        groups.into_par_iter().enumerate().for_each(|(ci, mut o)| {
            let start = ci * CH;
            for li in 0..o[0].len() {
                let i = start + li;
                let vv = v.value[i].max(0.1);
                let a = alpha.value[i];
                let qb = 0.5 * rho[i] * vv * vv;
                let kb = g.b / (2.0 * vv);
                let kc = g.c / (2.0 * vv);
                let x = [
                    a,
                    beta.value[i],
                    p.value[i] * kb,
                    q.value[i] * kc,
                    r.value[i] * kb,
                    alpha.derivative[i] * kc,
                    0.5 * (de_l[i] + de_r[i]),
                    0.5 * (de_l[i] - de_r[i]),
                    dr[i],
                    thr[i],
                ];
                // The moment equations see the surfaces averaged over the sample interval.
                let xm = [
                    0.5 * (mde_l[i] + mde_r[i]),
                    0.5 * (mde_l[i] - mde_r[i]),
                    mdr[i],
                    mthr[i],
                ];
                let qs = qb * g.s;
                let thrust = ac.propulsion.thrust(thr[i], vv);
                let fx = (m * ax.value[i] - thrust) / qs;
                let fz = m * az.value[i] / qs;
                let (sa, ca) = a.sin_cos();
                let w = Vector3::new(p.value[i], q.value[i], r.value[i]);
                let wdot = Vector3::new(p.derivative[i], q.derivative[i], r.derivative[i]);
                let mom = j * wdot + w.cross(&(j * w));
                let c = [
                    fx * sa - fz * ca,
                    -fx * ca - fz * sa,
                    m * ay.value[i] / qs,
                    mom.x / (qs * g.b),
                    mom.y / (qs * g.c),
                    mom.z / (qs * g.b),
                ];
                for k in 0..NR {
                    o[k][li] = x[k];
                    o[NR + k][li] = if k >= 6 { xm[k - 6] } else { x[k] };
                }
                for k in 0..6 {
                    o[2 * NR + k][li] = c[k];
                }
                o[2 * NR + 6][li] = qb;
            }
        });
    }
    Ok(Prepared {
        source: file,
        t: t.to_vec(),
        dt,
        regressors,
        moment_regressors,
        coefficients,
        v: v.value,
        qbar,
        channels,
    })
}
