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
    /// [`Smoother::apply`], asking for the derivative only when `derivative` is set (the
    /// Fourier smoother then saves a transform and leaves `Smoothed::derivative` empty).
    pub fn apply_with(&self, x: &[f64], dt: f64, derivative: bool) -> Smoothed {
        match *self {
            Smoother::Fourier => super::smooth::fourier_with(x, dt, derivative),
            _ => self.apply(x, dt),
        }
    }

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

/// The surface regressors de_sym, de_asy, dr and thr (conventions.md: de_sym = (de_l + de_r)/2,
/// de_asy = (de_l - de_r)/2) as the equation-error regressors see them: the rebuilt
/// continuous signal at each sample instant (the force equations'), and its mean over one
/// sample interval centred on each sample (the moment equations': the window a smoothed
/// derivative of the states looks through). Returns (at the samples, averaged).
pub fn surface_regressors(
    ac: &Aircraft,
    log: &FlightLog,
    input: InputModel,
) -> ([Vec<f64>; 4], [Vec<f64>; 4]) {
    if !input.actuators {
        return surface_regressors_direct(log, input.between);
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
    // Fine grid from t0 - dt/2 to t_end + dt/2, midpoints of substeps; per sample the sum over
    // its interval's substeps, and the position at the sample instant exactly: the actuator
    // state at the end of the substep that ends at t_k.
    let start = t[0] - 0.5 * dt;
    let mut act = ActuatorModel::new(ac.actuators, start, sched.at(start));
    let mut at_sample = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let mut mean = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    for k in 0..n {
        let mut sum = [0.0; 4];
        for jj in 0..SUBSTEPS {
            let tm = start + ((k * SUBSTEPS + jj) as f64 + 0.5) * h;
            let s = act.step(tm, sched.at(tm), h);
            let v = [
                0.5 * (s.de_l + s.de_r),
                0.5 * (s.de_l - s.de_r),
                s.dr,
                s.thr,
            ];
            for (a, b) in sum.iter_mut().zip(v) {
                *a += b;
            }
            if jj == SUBSTEPS / 2 - 1 {
                for (c, b) in at_sample.iter_mut().zip(v) {
                    c[k] = b;
                }
            }
        }
        for (c, a) in mean.iter_mut().zip(sum) {
            c[k] = a / SUBSTEPS as f64;
        }
    }
    (at_sample, mean)
}

/// The same without an actuator model, in closed form: the mean over [t_k - dt/2, t_k + dt/2]
/// of the rebuilt signal is (s_k-1 + 6 s_k + s_k+1) / 8 for linear interpolation,
/// (s_k-1 + s_k) / 2 for hold and (s_k + s_k+1) / 2 for each-sample-ends-its-interval
/// (evenly spaced samples; the ends use the nearest values). The four columns in parallel.
fn surface_regressors_direct(log: &FlightLog, between: Between) -> ([Vec<f64>; 4], [Vec<f64>; 4]) {
    use rayon::prelude::*;
    let (l, r) = (log.col("de_l"), log.col("de_r"));
    let column = |c: usize| -> (Vec<f64>, Vec<f64>) {
        let s: Vec<f64> = match c {
            0 => l.iter().zip(r).map(|(a, b)| 0.5 * (a + b)).collect(),
            1 => l.iter().zip(r).map(|(a, b)| 0.5 * (a - b)).collect(),
            2 => log.col("dr").to_vec(),
            _ => log.col("thr").to_vec(),
        };
        let m = interval_means(&s, between);
        (s, m)
    };
    let cols: Vec<(Vec<f64>, Vec<f64>)> = (0..4).into_par_iter().map(column).collect();
    let mut at = cols.into_iter();
    let mut next = || at.next().expect("four columns");
    let [a, b, c, d] = [next(), next(), next(), next()];
    ([a.0, b.0, c.0, d.0], [a.1, b.1, c.1, d.1])
}

/// Means of the rebuilt signal `s` over one sample interval centred on each sample (see
/// [`surface_regressors_direct`]).
fn interval_means(s: &[f64], between: Between) -> Vec<f64> {
    let n = s.len();
    let mean = |a: f64, x: f64, b: f64| match between {
        Between::Linear => (a + 6.0 * x + b) / 8.0,
        Between::Hold => 0.5 * (a + x),
        Between::Next => 0.5 * (x + b),
    };
    if n < 2 {
        return s.to_vec();
    }
    // Interior by windows (the compiler vectorizes the match-free loop), the ends apart.
    let mut out = Vec::with_capacity(n);
    out.push(mean(s[0], s[0], s[1]));
    match between {
        Between::Linear => out.extend(s.windows(3).map(|w| (w[0] + 6.0 * w[1] + w[2]) / 8.0)),
        Between::Hold => out.extend(s.windows(2).take(n - 2).map(|w| 0.5 * (w[0] + w[1]))),
        Between::Next => out.extend(s[1..].windows(2).take(n - 2).map(|w| 0.5 * (w[0] + w[1]))),
    }
    out.push(mean(s[n - 2], s[n - 1], s[n - 1]));
    out
}

/// No NaN or infinity in `v` (x * 0 is 0 for finite x, NaN otherwise).
fn all_finite(v: &[f64]) -> bool {
    let mut acc = [0.0f64; 4];
    let four = v.chunks_exact(4);
    let tail = four.remainder().iter().fold(0.0, |a, x| a + x * 0.0);
    for c in four {
        for k in 0..4 {
            acc[k] += c[k] * 0.0;
        }
    }
    (acc[0] + acc[1] + acc[2] + acc[3] + tail) == 0.0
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
    /// The surface regressors (de_sym, de_asy, dr, thr) of the moment coefficients (Cl, Cm,
    /// Cn): surfaces averaged over one sample interval, the window through which the smoothed
    /// angular acceleration sees them. Their other regressors are those of the forces.
    pub moment_surfaces: Vec<Vec<f64>>,
    /// Measured CL, CD, CY, Cl, Cm, Cn.
    pub coefficients: Vec<Vec<f64>>,
    /// Smoothed airspeed (m/s).
    pub v: Vec<f64>,
    pub channels: Vec<ChannelInfo>,
}

impl Prepared {
    /// Time history of regressor `r` as the fits of a force (`moment` false) or moment
    /// coefficient see it.
    pub fn column(&self, r: Regressor, moment: bool) -> &[f64] {
        let i = r.index();
        if moment && i >= FIRST_SURFACE {
            &self.moment_surfaces[i - FIRST_SURFACE]
        } else {
            &self.regressors[i]
        }
    }
}

/// Index of the first surface regressor (de_sym, de_asy, dr, thr follow in that order).
pub const FIRST_SURFACE: usize = 6;

#[derive(Debug, thiserror::Error)]
pub enum PrepareError {
    #[error("{file}: {reason}")]
    Log { file: String, reason: String },
}

/// Channels that are smoothed (their noise would bias the fits as errors in the regressors),
/// and whether the regressors need their derivative (the angular accelerations, alpha_dot).
/// The accelerometers are the dependent variables of the force equations and are used as
/// measured: noise in the dependent variable costs variance, not bias, and the
/// coloured-residual sigmas account for it.
/// The order balances the parallel halves (the three-transform channels first; the surfaces
/// are rebuilt beside the second half).
const SMOOTHED: [(&str, bool); 6] = [
    ("p", true),
    ("q", true),
    ("r", true),
    ("alpha", true),
    ("V", false),
    ("beta", false),
];

/// Channels used as logged.
const AS_LOGGED: [&str; 7] = ["ax", "ay", "az", "de_l", "de_r", "dr", "thr"];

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
    use rayon::prelude::*;
    if let Some(i) = (1..n)
        .into_par_iter()
        .find_first(|&i| ((t[i] - t[i - 1]) - dt).abs() > 0.01 * dt)
    {
        return Err(err(format!(
            "samples are not evenly spaced (line {}: step {} s against a mean of {dt} s); resample the log first",
            i + 2,
            t[i] - t[i - 1]
        )));
    }
    let used: Vec<&str> = SMOOTHED.iter().map(|(c, _)| *c).chain(AS_LOGGED).collect();
    let nan_error = || {
        let nan = log.table.nan_lines(&used);
        err(match nan.first() {
            Some(first) => format!(
                "{} rows have missing or NaN values (first at line {first}); choose a segment without them (--from/--to)",
                nan.len()
            ),
            None => "the log's values give NaN regressors (infinite entries?)".into(),
        })
    };
    // The channels are independent: smooth them in parallel (and the surfaces meanwhile),
    // after building the transform tables of this length once.
    if smoother == Smoother::Fourier {
        super::smooth::prepare_length(n);
    }
    let (smoothed, ((surf, msurf), t_copy)) = rayon::join(
        || {
            SMOOTHED
                .par_iter()
                .map(|(name, d)| smoother.apply_with(log.col(name), dt, *d))
                .collect::<Vec<Smoothed>>()
        },
        || rayon::join(|| surface_regressors(ac, log, input), || t.to_vec()),
    );
    let channels: Vec<ChannelInfo> = SMOOTHED
        .iter()
        .zip(&smoothed)
        .map(|((name, _), s)| ChannelInfo {
            channel: name.to_string(),
            cutoff_hz: s.cutoff_hz,
            noise_sigma: s.noise_sigma,
        })
        .collect();
    let [p, q, r, alpha, v, beta]: [Smoothed; 6] = smoothed
        .try_into()
        .unwrap_or_else(|_| unreachable!("one result per smoothed channel"));

    let rho: std::borrow::Cow<[f64]> = match log.table.get("rho") {
        Some(rho) if rho.par_iter().all(|x| x.is_finite() && *x > 0.0) => rho.into(),
        _ => {
            let h: Vec<f64> = match (log.table.get("h"), log.table.get("d")) {
                (Some(h), _) if h.iter().all(|x| x.is_finite()) => h.to_vec(),
                (_, Some(d)) if d.iter().all(|x| x.is_finite()) => d.iter().map(|d| -d).collect(),
                _ => return Err(err("needs air density: a rho column, or altitude (h or d) for the standard atmosphere".into())),
            };
            h.par_iter()
                .map(|&h| atmosphere.density(h))
                .collect::<Vec<f64>>()
                .into()
        }
    };

    let g = ac.geometry;
    let m = ac.mass.m;
    let j = ac.mass.tensor();
    let vv = v.value;
    // The outputs are written over the smoothed signals they are made from (each sample's
    // outputs come from that sample's inputs alone): no new time histories but CL, CD, CY.
    let (mut alpha_v, mut alpha_d) = (alpha.value, alpha.derivative);
    let beta_v = beta.value;
    let (mut p_v, mut p_d) = (p.value, p.derivative);
    let (mut q_v, mut q_d) = (q.value, q.derivative);
    let (mut r_v, mut r_d) = (r.value, r.derivative);
    let (ax, ay, az) = (log.col("ax"), log.col("ay"), log.col("az"));
    // The averaged surfaces are means of these: finite where they are.
    let surfaces_finite = surf.iter().all(|c| all_finite(c));
    let [de_sym, de_asy, dr, thr] = surf;
    let [mde_sym, mde_asy, mdr, mthr] = msurf;
    let (mut cl, mut cd, mut cy) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    const CH: usize = 1 << 14;
    let any_nan = {
        // Per chunk: alpha, p, q, r (becoming p_hat, q_hat, r_hat), alpha_dot (becoming
        // alpha_dot_hat), p_dot, q_dot, r_dot (becoming Cl, Cm, Cn), CL, CD, CY.
        let mut groups: Vec<Vec<&mut [f64]>> = (0..n.div_ceil(CH)).map(|_| Vec::new()).collect();
        let outs = [
            &mut alpha_v,
            &mut p_v,
            &mut q_v,
            &mut r_v,
            &mut alpha_d,
            &mut p_d,
            &mut q_d,
            &mut r_d,
            &mut cl,
            &mut cd,
            &mut cy,
        ];
        for o in outs {
            for (g, c) in groups.iter_mut().zip(o.chunks_mut(CH)) {
                g.push(c);
            }
        }
        let (vv, rho, thr, beta_v) = (&vv, &rho, &thr, &beta_v);
        let (inv_b, inv_c) = (1.0 / g.b, 1.0 / g.c);
        groups
            .into_par_iter()
            .enumerate()
            .map(|(ci, mut o)| {
                let start = ci * CH;
                let [a_o, p_o, q_o, r_o, ad_o, pd_o, qd_o, rd_o, cl_o, cd_o, cy_o] = &mut o[..]
                else {
                    unreachable!("11 outputs per chunk")
                };
                // Every input reaches an output, so a NaN anywhere shows in them (the surfaces
                // are checked where they are built).
                let mut nan = false;
                for li in 0..a_o.len() {
                    let i = start + li;
                    let vi = vv[i].max(0.1);
                    let a = a_o[li];
                    let qb = 0.5 * rho[i] * vi * vi;
                    // Two divisions per sample: 1/(2V) and 1/(qbar S).
                    let half_inv_v = 0.5 / vi;
                    let (kb, kc) = (g.b * half_inv_v, g.c * half_inv_v);
                    let qs = qb * g.s;
                    let inv_qs = 1.0 / qs;
                    let thrust = ac.propulsion.thrust(thr[i], vi);
                    let fx = (m * ax[i] - thrust) * inv_qs;
                    let fz = m * az[i] * inv_qs;
                    let (sa, ca) = a.sin_cos();
                    let w = Vector3::new(p_o[li], q_o[li], r_o[li]);
                    let wdot = Vector3::new(pd_o[li], qd_o[li], rd_o[li]);
                    let mom = j * wdot + w.cross(&(j * w));
                    // Regressors (alpha, beta, dr and thr are their own).
                    p_o[li] = w.x * kb;
                    q_o[li] = w.y * kc;
                    r_o[li] = w.z * kb;
                    ad_o[li] *= kc;
                    // Coefficients.
                    cl_o[li] = fx * sa - fz * ca;
                    cd_o[li] = -fx * ca - fz * sa;
                    cy_o[li] = m * ay[i] * inv_qs;
                    pd_o[li] = mom.x * inv_qs * inv_b;
                    qd_o[li] = mom.y * inv_qs * inv_c;
                    rd_o[li] = mom.z * inv_qs * inv_b;
                    nan |= (cl_o[li] + cd_o[li] + cy_o[li] + pd_o[li] + qd_o[li] + rd_o[li])
                        .is_nan()
                        || (a + beta_v[i] + ad_o[li]).is_nan();
                }
                nan
            })
            .reduce(|| false, |a, b| a || b)
    };
    if any_nan || !surfaces_finite {
        return Err(nan_error());
    }
    Ok(Prepared {
        source: file,
        t: t_copy,
        dt,
        regressors: vec![
            alpha_v, beta_v, p_v, q_v, r_v, alpha_d, de_sym, de_asy, dr, thr,
        ],
        moment_surfaces: vec![mde_sym, mde_asy, mdr, mthr],
        coefficients: vec![cl, cd, cy, p_d, q_d, r_d],
        v: vv,
        channels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::Table;

    #[test]
    fn nan_rows_are_named_after_the_fast_path_finds_them() {
        let shared = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared");
        let (ac, _) = crate::model::load(&shared.join("flight_tests/avcaaf_truth.toml")).unwrap();
        let log = FlightLog::read(&shared.join("flight_tests/clean.csv")).unwrap();
        let names = log.table.names().to_vec();
        let mut cols: Vec<Vec<f64>> = names
            .iter()
            .map(|c| log.table.get(c).unwrap()[..300].to_vec())
            .collect();
        let at = |c: &str| names.iter().position(|n| n == c).unwrap();
        let clean = FlightLog {
            table: Table::from_columns(
                std::path::Path::new("cut.csv"),
                names.clone(),
                cols.clone(),
            )
            .unwrap(),
            warnings: Vec::new(),
        };
        let run = |log: &FlightLog| {
            prepare(
                &ac,
                log,
                Smoother::Fourier,
                InputModel::default(),
                Atmosphere::Standard1976,
            )
        };
        let ok = run(&clean).unwrap();
        assert!(ok.coefficients.iter().flatten().all(|x| x.is_finite()));
        // A smoothed channel (q, row 50 = line 52) and one used as logged (ax, row 120).
        cols[at("q")][50] = f64::NAN;
        cols[at("ax")][120] = f64::NAN;
        let bad = FlightLog {
            table: Table::from_columns(std::path::Path::new("cut.csv"), names, cols).unwrap(),
            warnings: Vec::new(),
        };
        let e = run(&bad).unwrap_err().to_string();
        assert!(
            e.contains("cut.csv")
                && e.contains("2 rows have missing or NaN values (first at line 52)"),
            "{e}"
        );
    }

    #[test]
    fn interval_means_of_the_rebuilt_surfaces() {
        // Means over [t_k - dt/2, t_k + dt/2] of the rebuilt signal, sample by sample.
        let s = [0.0, 1.0, 3.0, -2.0, 0.5];
        let n = s.len();
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.1).collect();
        let names = ["t", "de_l", "de_r", "dr", "thr"]
            .map(String::from)
            .to_vec();
        let cols = vec![t, s.to_vec(), s.to_vec(), s.to_vec(), s.to_vec()];
        let table = Table::from_columns(std::path::Path::new("s.csv"), names, cols).unwrap();
        let log = FlightLog {
            table,
            warnings: Vec::new(),
        };
        for between in [Between::Linear, Between::Hold, Between::Next] {
            let (at, mean) = surface_regressors_direct(&log, between);
            for k in 0..n {
                let (p, q) = (s[k.saturating_sub(1)], s[(k + 1).min(n - 1)]);
                let want = match between {
                    Between::Linear => (p + 6.0 * s[k] + q) / 8.0,
                    Between::Hold => 0.5 * (p + s[k]),
                    Between::Next => 0.5 * (s[k] + q),
                };
                // de_sym = de_l = de_r here, de_asy = 0; dr and thr the signal itself.
                for c in [0, 2, 3] {
                    assert!((mean[c][k] - want).abs() < 1e-15, "{between:?} {c} {k}");
                }
                assert_eq!(mean[1][k], 0.0);
            }
            assert_eq!(at[0], s);
            assert_eq!(at[2], s);
            assert!(at[1].iter().all(|v| *v == 0.0));
        }
    }
}
