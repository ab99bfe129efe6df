//! Flying the model along a log: the log's surfaces and throttle (rebuilt by the chosen input
//! model, averaged over each integration substep as output error does), restarted from the
//! smoothed logged state at every re-initialisation boundary.

use super::{ValidateError, ValidateOptions, NCH};
use crate::controls::ControlSchedule;
use crate::dynamics::state::ix;
use crate::dynamics::{rk4_step, Air, InitialCondition, Plant, Sample};
use crate::ident::data::InputModel;
use crate::ident::output_error::{substep_surfaces, OeConfig, OUTPUTS};
use crate::ident::smooth::fourier_with;
use crate::ingest::FlightLog;
use crate::model::Aircraft;
use nalgebra::Vector3;

/// Signals that define the flight conditions (see [`super::locate`]).
#[derive(Debug, Clone, Default)]
pub(super) struct CondSignals {
    pub thr: Vec<f64>,
    pub alpha: Vec<f64>,
    pub beta: Vec<f64>,
    pub p: Vec<f64>,
    pub de_sym: Vec<f64>,
    pub de_asy: Vec<f64>,
    pub dr: Vec<f64>,
}

/// One log flown by the model.
#[derive(Debug, Clone)]
pub(super) struct Flight {
    pub t: Vec<f64>,
    pub dt: f64,
    /// Measured and simulated outputs, [`OUTPUTS`] order, per channel.
    pub measured: Vec<Vec<f64>>,
    pub simulated: Vec<Vec<f64>>,
    /// The reference the Theil U compares with: the measured outputs after Fourier smoothing,
    /// except where the measurement departs from the smoothed signal by more than 4 noise
    /// sigmas: that is signal the smoother cut (a step in ax at a throttle step, where its
    /// series rings), not noise, and the measurement is kept.
    pub reference: Vec<Vec<f64>>,
    /// White-noise standard deviation of each measured channel (Fourier smoothing's estimate).
    pub noise: [f64; NCH],
    /// The part of that noise the smoother lets through (below its cutoff): what is left in
    /// `smoothed`, sigma sqrt(2 f_cutoff dt) for white noise.
    pub noise_inband: [f64; NCH],
    pub reinit_times: Vec<f64>,
    pub diverged: bool,
    pub cond: CondSignals,
    /// Fluctuation RMS of the log's wind estimate (m/s) and whether the model flew through it.
    pub wind_rms: f64,
    pub wind_used: bool,
}

/// Columns the simulation reads.
const USED: [&str; 17] = [
    "t", "V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "ax", "ay", "az", "de_l",
    "de_r", "dr", "thr",
];

/// The log's time step, after checking it has enough evenly spaced rows and no NaN in the
/// columns the simulation reads.
fn check_log(log: &FlightLog) -> Result<f64, String> {
    let t = log.t();
    let n = t.len();
    if n < 20 {
        return Err(format!("{n} samples are too few to validate against"));
    }
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    if !(dt > 0.0 && dt.is_finite()) {
        return Err("time does not increase".into());
    }
    if let Some(i) = crate::ident::data::first_uneven_step(t, dt) {
        return Err(format!(
            "samples are not evenly spaced (line {}: step {} s against a mean of {dt} s); resample the log first",
            i + 2,
            t[i] - t[i - 1]
        ));
    }
    let nan = log.table.nan_lines(&USED);
    if let Some(first) = nan.first() {
        return Err(format!(
            "{} rows have missing or NaN values (first at line {first}); choose a segment without them (--from/--to)",
            nan.len()
        ));
    }
    Ok(dt)
}

/// The outputs and psi smoothed for the starts, with the smoother's noise estimates.
struct Smooth {
    /// [`OUTPUTS`] order.
    outputs: Vec<Vec<f64>>,
    psi: Vec<f64>,
    noise: [f64; NCH],
    noise_inband: [f64; NCH],
}

/// Smoothed states for the starts; the smoother's noise estimate for the noise floor. The
/// Fourier smoother keeps the end points as measured (noise included): there the start is a
/// straight line fitted over the first (last) 0.2 s instead.
fn smoothed(log: &FlightLog, dt: f64) -> Smooth {
    let n = log.len();
    let edge = ((0.2 / dt).round() as usize).clamp(3, n);
    let mut noise = [0.0; NCH];
    let mut noise_inband = [0.0; NCH];
    let mut outputs: Vec<Vec<f64>> = Vec::with_capacity(NCH);
    for (k, c) in OUTPUTS.iter().enumerate() {
        let s = fourier_with(log.col(c), dt, false);
        noise[k] = if s.noise_sigma.is_finite() {
            s.noise_sigma
        } else {
            0.0
        };
        let pass = if s.cutoff_hz.is_finite() {
            (2.0 * s.cutoff_hz * dt).clamp(0.0, 1.0)
        } else {
            1.0
        };
        noise_inband[k] = noise[k] * pass.sqrt();
        let mut v = s.value;
        ends_by_line(log.col(c), &mut v, edge);
        outputs.push(v);
    }
    let mut psi = fourier_with(log.col("psi"), dt, false).value;
    ends_by_line(log.col("psi"), &mut psi, edge);
    Smooth {
        outputs,
        psi,
        noise,
        noise_inband,
    }
}

/// The log's wind history (and its rate), used when it fluctuates more than the estimate's own
/// noise: a steady wind changes nothing the comparison sees, and in still air the estimate is
/// only noise. Returns it (or `None`) and the fluctuation RMS.
fn wind_of(
    log: &FlightLog,
    dt: f64,
    opts: &ValidateOptions,
) -> (Option<super::wind::WindHistory>, f64) {
    let estimate = if opts.wind_from_log {
        super::wind::from_log(log, dt)
    } else {
        None
    };
    let wind_rms = estimate
        .as_ref()
        .map_or(0.0, |(w, _)| super::wind::fluctuation_rms(w));
    (estimate.filter(|_| wind_rms > opts.wind_min_rms), wind_rms)
}

/// What flying the model along the log gave: the simulated outputs, the restart times, and
/// whether a segment diverged.
struct Flown {
    simulated: Vec<Vec<f64>>,
    reinit_times: Vec<f64>,
    diverged: bool,
}

/// Flies the plant through the rebuilt surfaces, restarting from `start(i)` every `per`
/// samples. After a divergence the last finite output is held until the next start: large,
/// finite errors rather than NaN.
#[allow(clippy::too_many_arguments)]
fn integrate(
    plant: &Plant,
    t: &[f64],
    surfaces: &[crate::dynamics::Surfaces],
    substeps: usize,
    per: usize,
    start: &dyn Fn(usize) -> crate::dynamics::state::StateVec,
    air_at: &dyn Fn(usize) -> Air,
    smooth: &[Vec<f64>],
) -> Flown {
    let n = t.len();
    let h = (t[n - 1] - t[0]) / (n - 1) as f64 / substeps as f64;
    let atmosphere = &plant.atmosphere;
    let mut simulated = vec![vec![0.0; n]; NCH];
    let mut reinit_times = Vec::new();
    let mut diverged = false;
    let mut dead = false;
    let mut x = start(0);
    let mut last = [0.0; NCH];
    for i in 0..n {
        if i % per == 0 {
            x = start(i);
            dead = false;
            reinit_times.push(t[i]);
        } else if !dead {
            let (a0, a1) = (air_at(i - 1), air_at(i));
            for j in 0..substeps {
                // The wind varies linearly over the sample interval.
                let f = (j as f64 + 0.5) / substeps as f64;
                let air = Air {
                    wind_ned: a0.wind_ned + (a1.wind_ned - a0.wind_ned) * f,
                    wind_ned_dot: a0.wind_ned_dot + (a1.wind_ned_dot - a0.wind_ned_dot) * f,
                    gust_rates: Vector3::zeros(),
                };
                x = rk4_step(plant, &x, &surfaces[(i - 1) * substeps + j], &air, h);
            }
        }
        if !dead {
            // The sample sees the surfaces of the substep that ends at it.
            let surf = surfaces[(i.max(1) - 1) * substeps + if i == 0 { 0 } else { substeps - 1 }];
            let ok_state = x.iter().all(|v| v.is_finite())
                && atmosphere.density_checked(-x[ix::N + 2]).is_ok();
            if ok_state {
                let s = Sample::of(plant, t[i], &x, &surf, &air_at(i));
                let o = [
                    s.v, s.alpha, s.beta, s.p, s.q, s.r, s.phi, s.theta, s.ax, s.ay, s.az,
                ];
                if o.iter().all(|v| v.is_finite()) {
                    last = o;
                } else {
                    dead = true;
                }
            } else {
                dead = true;
            }
            if dead {
                diverged = true;
                if i % per == 0 {
                    // Even the start is unusable: compare against the start values.
                    last = std::array::from_fn(|k| smooth[k][i]);
                }
            }
        }
        for k in 0..NCH {
            simulated[k][i] = last[k];
        }
    }
    Flown {
        simulated,
        reinit_times,
        diverged,
    }
}

/// The flight-condition signals the disagreement is located by.
fn cond_signals(log: &FlightLog, smooth: &[Vec<f64>]) -> CondSignals {
    let (de_l, de_r) = (log.col("de_l"), log.col("de_r"));
    CondSignals {
        thr: log.col("thr").to_vec(),
        alpha: smooth[1].to_vec(),
        beta: smooth[2].to_vec(),
        p: smooth[3].to_vec(),
        de_sym: de_l.iter().zip(de_r).map(|(l, r)| 0.5 * (l + r)).collect(),
        de_asy: de_l.iter().zip(de_r).map(|(l, r)| 0.5 * (l - r)).collect(),
        dr: log.col("dr").to_vec(),
    }
}

/// Flies `ac` along `log` (see the module documentation).
pub(super) fn fly(
    ac: &Aircraft,
    log: &FlightLog,
    input: InputModel,
    opts: &ValidateOptions,
) -> Result<Flight, ValidateError> {
    let file = log.table.path.display().to_string();
    let err = |reason: String| ValidateError::Data(format!("{file}: {reason}"));
    let dt = check_log(log).map_err(err)?;
    let t = log.t();
    let n = t.len();
    let mut schedule = ControlSchedule::from_table(&log.table).map_err(|e| err(e.to_string()))?;
    schedule.between = input.between;
    let substeps = opts.substeps.max(1);
    let cfg = OeConfig {
        substeps,
        input,
        atmosphere: opts.atmosphere,
        ..OeConfig::default()
    };
    let surfaces = substep_surfaces(ac.actuators, &mut schedule, t[0], dt, n, &cfg);
    let measured: Vec<Vec<f64>> = OUTPUTS.iter().map(|c| log.col(c).to_vec()).collect();
    let sm = smoothed(log, dt);
    let smooth = &sm.outputs;
    let alt: Vec<f64> = match (log.table.get("h"), log.table.get("d")) {
        (Some(h), _) if h.iter().all(|x| x.is_finite()) => h.to_vec(),
        (_, Some(d)) if d.iter().all(|x| x.is_finite()) => d.iter().map(|d| -d).collect(),
        _ => vec![100.0; n],
    };
    let (wind, wind_rms) = wind_of(log, dt, opts);
    let wind_used = wind.is_some();
    let air_at = |i: usize| match &wind {
        Some((w, r)) => Air {
            wind_ned: w[i],
            wind_ned_dot: r[i],
            gust_rates: Vector3::zeros(),
        },
        None => Air::default(),
    };
    let start = |i: usize| {
        InitialCondition {
            v: smooth[0][i],
            alpha: smooth[1][i],
            beta: smooth[2][i],
            p: smooth[3][i],
            q: smooth[4][i],
            r: smooth[5][i],
            phi: smooth[6][i],
            theta: smooth[7][i],
            psi: sm.psi[i],
            north: 0.0,
            east: 0.0,
            altitude: alt[i],
        }
        .state(air_at(i).wind_ned)
        .to_vec()
    };
    let per = opts
        .reinit
        .map(|r| ((r / dt).round() as usize).max(1))
        .unwrap_or(usize::MAX);
    let plant = Plant::new(ac, opts.atmosphere);
    let flown = integrate(&plant, t, &surfaces, substeps, per, &start, &air_at, smooth);
    let reference: Vec<Vec<f64>> = (0..NCH)
        .map(|k| {
            let lim = 4.0 * sm.noise[k];
            measured[k]
                .iter()
                .zip(&smooth[k])
                .map(|(m, s)| if (m - s).abs() > lim { *m } else { *s })
                .collect()
        })
        .collect();
    Ok(Flight {
        t: t.to_vec(),
        dt,
        measured,
        simulated: flown.simulated,
        reference,
        noise: sm.noise,
        noise_inband: sm.noise_inband,
        reinit_times: flown.reinit_times,
        diverged: flown.diverged,
        cond: cond_signals(log, smooth),
        wind_rms,
        wind_used,
    })
}

/// Replaces the first and last values of `smooth` by a least-squares line through the first
/// (last) `m` raw samples, evaluated at the end sample.
fn ends_by_line(raw: &[f64], smooth: &mut [f64], m: usize) {
    let n = raw.len();
    if n < m || m < 2 {
        return;
    }
    // Line through (j, y_j), j = 0..m, evaluated at j = 0.
    let at_start = |y: &mut dyn Iterator<Item = f64>| {
        let (mut sj, mut sy, mut sjj, mut sjy) = (0.0, 0.0, 0.0, 0.0);
        for (j, v) in y.enumerate() {
            let j = j as f64;
            sj += j;
            sy += v;
            sjj += j * j;
            sjy += j * v;
        }
        let mf = m as f64;
        let slope = (mf * sjy - sj * sy) / (mf * sjj - sj * sj);
        (sy - slope * sj) / mf
    };
    smooth[0] = at_start(&mut raw[..m].iter().copied());
    smooth[n - 1] = at_start(&mut raw[n - m..].iter().rev().copied());
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_end_line_recovers_a_ramp_end() {
        let raw: Vec<f64> = (0..50).map(|i| 1.0 + 0.1 * i as f64).collect();
        let mut s = vec![0.0; 50];
        super::ends_by_line(&raw, &mut s, 10);
        assert!((s[0] - 1.0).abs() < 1e-12);
        assert!((s[49] - 5.9).abs() < 1e-12);
    }
}
