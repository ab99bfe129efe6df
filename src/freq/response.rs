//! Frequency responses from flight data (Klein & Morelli 7.4; Tischler & Remple, CIFER):
//! averaged auto- and cross-spectra over overlapping windows, for several window lengths, and
//! at each frequency the window whose estimate has the lowest random error (a composite of
//! the windows, as CIFER combines them).
//!
//! Per window length L: segments of L samples overlapping by half, each detrended and
//! Hann-windowed, transformed at every frequency ([`super::transform::dft`]); Gxx, Gyy,
//! Gxy their averages over the n_d segments; H = Gxy / Gxx, coherence g^2 = |Gxy|^2 / (Gxx
//! Gyy), the normalized random error of |H| (Bendat & Piersol, eq. 9.90): sqrt(1 - g^2) /
//! (|g| sqrt(2 n_d)). A window is used at a frequency only when it holds at least
//! [`MIN_PERIODS`] periods and [`MIN_SEGMENTS`] segments.

use super::transform::{detrended, dft, hann, C64};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// A window must hold at least this many periods of a frequency to estimate it.
pub const MIN_PERIODS: f64 = 2.0;
/// A window length is used only when the record holds this many of its (half-overlapping)
/// segments: one segment has a coherence of 1 whatever the data.
pub const MIN_SEGMENTS: usize = 3;
/// Window lengths in the default composite, as fractions of the record: 1/2, 1/4, ...
pub const DEFAULT_WINDOWS: usize = 5;

/// One point of a frequency response.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Point {
    /// Frequency (Hz).
    pub f_hz: f64,
    /// 20 log10 |H| (dB).
    pub magnitude_db: f64,
    /// Phase of H (deg), unwrapped along the frequencies.
    pub phase_deg: f64,
    /// Coherence g^2 (0..1).
    pub coherence: f64,
    /// Normalized random error of |H| (Bendat & Piersol).
    pub random_error: f64,
    /// Length of the window the estimate came from (s).
    pub window_s: f64,
    /// The complex response (output units per input unit).
    #[serde(skip)]
    pub h: C64,
}

impl Point {
    /// The point of the response `h` at `f_hz` with coherence `coh` from `averages` averages
    /// (segments, or periods) of `window_s`: its random error sqrt(1 - g^2) / (|g| sqrt(2
    /// n_d)) (Bendat & Piersol eq. 9.90).
    pub(super) fn of(f_hz: f64, window_s: f64, h: C64, coh: f64, averages: usize) -> Point {
        let err = (1.0 - coh).sqrt() / (coh.sqrt() * (2.0 * averages as f64).sqrt());
        Point {
            f_hz,
            magnitude_db: 20.0 * h.norm().log10(),
            phase_deg: h.arg().to_degrees(),
            coherence: coh,
            random_error: err,
            window_s,
            h,
        }
    }
}

/// What a frequency response is computed with.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The frequencies (Hz).
    pub freqs: Vec<f64>,
    /// Window lengths (s); empty: [`default_windows`] of the record.
    pub windows: Vec<f64>,
}

/// The default composite: [`DEFAULT_WINDOWS`] window lengths, half the record, a quarter, ...,
/// none shorter than 2 periods of the highest frequency.
pub fn default_windows(record_s: f64, f_hi: f64) -> Vec<f64> {
    let shortest = MIN_PERIODS / f_hi;
    (1..=DEFAULT_WINDOWS)
        .map(|k| record_s / 2f64.powi(k as i32))
        .filter(|&w| w >= shortest)
        .collect()
}

/// Averaged spectra of one window length at one frequency: inputs' G_ij = sum X_i* X_j (the
/// primary input first), G_iy = sum X_i* Y, G_yy.
#[derive(Debug, Clone)]
struct Spectra {
    guu: DMatrix<C64>,
    guy: DVector<C64>,
    gyy: f64,
    segments: usize,
}

impl Spectra {
    /// The primary input's response and (partial) coherence, conditioned on the other inputs
    /// (Bendat & Piersol ch. 7: G_ij.r = G_ij - G_ir G_rr^-1 G_rj): with them the response is
    /// the first of the multi-input solution G_uu^-1 G_uy.
    fn point(&self, f_hz: f64, window_s: f64) -> Point {
        let m = self.guu.nrows();
        let (g00, g0y, gyy) = if m == 1 {
            (self.guu[(0, 0)], self.guy[0], C64::new(self.gyy, 0.0))
        } else {
            let grr = self.guu.view((1, 1), (m - 1, m - 1)).into_owned();
            let g0r = self.guu.view((0, 1), (1, m - 1)).into_owned();
            let gr0 = self.guu.view((1, 0), (m - 1, 1)).into_owned();
            let gry = DMatrix::from_iterator(m - 1, 1, self.guy.iter().skip(1).cloned());
            let nan = || DMatrix::from_element(m - 1, 1, C64::new(f64::NAN, 0.0));
            let lu = grr.lu();
            let a = lu.solve(&gr0).unwrap_or_else(nan);
            let b = lu.solve(&gry).unwrap_or_else(nan);
            let yr = gry.adjoint() * &b;
            (
                self.guu[(0, 0)] - (&g0r * &a)[(0, 0)],
                self.guy[0] - (&g0r * &b)[(0, 0)],
                C64::new(self.gyy, 0.0) - yr[(0, 0)],
            )
        };
        let coh = (g0y.norm_sqr() / (g00.re * gyy.re)).clamp(0.0, 1.0);
        Point::of(f_hz, window_s, g0y / g00, coh, self.segments)
    }
}

/// The segments' start indices for windows of `len` samples over `n` samples, half overlapping.
fn segment_starts(n: usize, len: usize) -> Vec<usize> {
    let hop = (len / 2).max(1);
    (0..)
        .map(|k| k * hop)
        .take_while(|&s| s + len <= n)
        .collect()
}

/// The spectra of windows of `len` samples at each of `freqs`, inputs `u` (primary first).
fn spectra(u: &[&[f64]], y: &[f64], dt: f64, len: usize, freqs: &[f64]) -> Vec<Spectra> {
    let w = hann(len);
    let m = u.len();
    let starts = segment_starts(y.len(), len);
    let zero = C64::new(0.0, 0.0);
    let mut out = vec![
        Spectra {
            guu: DMatrix::from_element(m, m, zero),
            guy: DVector::from_element(m, zero),
            gyy: 0.0,
            segments: starts.len(),
        };
        freqs.len()
    ];
    for &s in &starts {
        let win = |v: &[f64]| -> Vec<f64> {
            detrended(&v[s..s + len])
                .iter()
                .zip(&w)
                .map(|(a, b)| a * b)
                .collect()
        };
        let us: Vec<Vec<C64>> = u.iter().map(|c| dft(&win(c), dt, freqs)).collect();
        let ys = dft(&win(y), dt, freqs);
        for (k, o) in out.iter_mut().enumerate() {
            let xf: Vec<C64> = us.iter().map(|c| c[k]).collect();
            let yf = ys[k];
            for i in 0..m {
                for j in 0..m {
                    o.guu[(i, j)] += xf[i].conj() * xf[j];
                }
                o.guy[i] += xf[i].conj() * yf;
            }
            o.gyy += yf.norm_sqr();
        }
    }
    out
}

/// The frequency response of output `y` to input `x` (both sampled every `dt` s) at
/// `opts.freqs`: per frequency the estimate of the window with the lowest random error among
/// those that hold [`MIN_PERIODS`] periods; frequencies no window resolves are left out.
/// Phases are unwrapped along the frequencies.
pub fn frequency_response(x: &[f64], y: &[f64], dt: f64, opts: &Options) -> Vec<Point> {
    multi_input_response(&[x], y, dt, opts)
}

/// [`frequency_response`] of `y` to the first of `inputs`, conditioned on the others (the
/// response and partial coherence of a multi-input estimate, as CIFER's MISO option): what
/// the other inputs, correlated with the first or not, do to `y` is taken out.
pub fn multi_input_response(inputs: &[&[f64]], y: &[f64], dt: f64, opts: &Options) -> Vec<Point> {
    let n = inputs.iter().map(|c| c.len()).fold(y.len(), usize::min);
    let u: Vec<&[f64]> = inputs.iter().map(|c| &c[..n]).collect();
    let record = n as f64 * dt;
    let f_hi = opts.freqs.iter().cloned().fold(0.0, f64::max);
    let windows = if opts.windows.is_empty() {
        default_windows(record, f_hi.max(f64::MIN_POSITIVE))
    } else {
        opts.windows.clone()
    };
    let mut best: Vec<Option<Point>> = vec![None; opts.freqs.len()];
    for &w_s in &windows {
        let len = (w_s / dt).round() as usize;
        // A multi-input estimate needs more segments than inputs for a regular G_uu.
        let need = MIN_SEGMENTS.max(2 * u.len());
        if len < 4 || segment_starts(n, len).len() < need {
            continue;
        }
        // Only the frequencies this window resolves.
        let idx: Vec<usize> = (0..opts.freqs.len())
            .filter(|&i| opts.freqs[i] * len as f64 * dt >= MIN_PERIODS)
            .collect();
        let fs: Vec<f64> = idx.iter().map(|&i| opts.freqs[i]).collect();
        let sp = spectra(&u, &y[..n], dt, len, &fs);
        for (&i, s) in idx.iter().zip(&sp) {
            let p = s.point(opts.freqs[i], len as f64 * dt);
            if !p.random_error.is_finite() && best[i].is_some() {
                continue;
            }
            if best[i].is_none_or(|b| p.random_error < b.random_error) {
                best[i] = Some(p);
            }
        }
    }
    let mut points: Vec<Point> = best
        .into_iter()
        .flatten()
        .filter(|p| p.magnitude_db.is_finite() && p.phase_deg.is_finite())
        .collect();
    unwrap_phase(&mut points);
    points
}

/// The response of `aircraft`'s 12-state linear model at the trim of `cond` (`mavid
/// linearize`'s) from input `input` ([`crate::linear::jacobian::INPUTS`] index) to state
/// `output` ([`crate::linear::jacobian::STATES`] index), at each frequency of `f_hz`.
pub fn model_response(
    aircraft: &crate::model::Aircraft,
    cond: &crate::linear::trim::Condition,
    (output, input): (usize, usize),
    f_hz: &[f64],
) -> Result<Vec<C64>, crate::linear::trim::TrimError> {
    use crate::linear::jacobian::{NU, NY};
    let plant = crate::dynamics::Plant::new(aircraft, crate::environment::Atmosphere::Standard1976);
    let t = crate::linear::trim::trim(aircraft, &plant, cond)?;
    let lin = crate::linear::jacobian::linearize(&plant, &t);
    let a = DMatrix::from_iterator(NY, NY, lin.a.iter().cloned());
    let b = DMatrix::from_iterator(NY, NU, lin.b.iter().cloned());
    let c = DMatrix::<f64>::identity(NY, NY);
    Ok(super::transform::linear_response(
        &a,
        &b,
        &c,
        (output, input),
        f_hz,
    ))
}

/// Removes the 360 deg jumps between successive points.
pub(super) fn unwrap_phase(points: &mut [Point]) {
    let mut offset = 0.0;
    for i in 1..points.len() {
        let d = points[i].phase_deg + offset - points[i - 1].phase_deg;
        offset -= 360.0 * (d / 360.0).round();
        points[i].phase_deg += offset;
    }
}

/// Bandwidth and phase delay of an attitude response (ADS-33E-PRF 3.3.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bandwidth {
    /// Frequency where the phase is -180 deg (rad/s).
    pub w180: f64,
    /// Frequency where the gain is 6 dB above its value at w180 (rad/s); None when the gain
    /// stays below that within the points.
    pub gain_bandwidth: Option<f64>,
    /// Frequency where the phase is -135 deg (rad/s).
    pub phase_bandwidth: Option<f64>,
    /// The bandwidth: the lower of the two (rad/s).
    pub bandwidth: f64,
    /// Phase delay -(phase(2 w180) + 180 deg) / (2 w180) (s); None when 2 w180 is beyond the
    /// points.
    pub phase_delay: Option<f64>,
}

/// Where the piecewise-linear curve (x_i, y_i) first crosses `level` (x interpolated), if it does.
fn crossing(xs: &[f64], ys: &[f64], level: f64) -> Option<f64> {
    (1..xs.len()).find_map(|i| {
        let (a, b) = (ys[i - 1] - level, ys[i] - level);
        (a == 0.0 || a.signum() != b.signum()).then(|| {
            let t = if a == b { 0.0 } else { a / (a - b) };
            xs[i - 1] + t * (xs[i] - xs[i - 1])
        })
    })
}

/// Linear interpolation of (x_i, y_i) at `x`, None outside.
fn at(xs: &[f64], ys: &[f64], x: f64) -> Option<f64> {
    (1..xs.len()).find_map(|i| {
        (xs[i - 1] <= x && x <= xs[i]).then(|| {
            let t = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
            ys[i - 1] + t * (ys[i] - ys[i - 1])
        })
    })
}

/// The ADS-33 bandwidth and phase delay of an attitude response, None when its phase does not
/// reach -180 deg within the points.
pub fn bandwidth(points: &[Point]) -> Option<Bandwidth> {
    let w: Vec<f64> = points
        .iter()
        .map(|p| std::f64::consts::TAU * p.f_hz)
        .collect();
    let ph: Vec<f64> = points.iter().map(|p| p.phase_deg).collect();
    let mag: Vec<f64> = points.iter().map(|p| p.magnitude_db).collect();
    let w180 = crossing(&w, &ph, -180.0)?;
    let g180 = at(&w, &mag, w180)?;
    let gain_bandwidth = crossing(&w, &mag, g180 + 6.0).filter(|&x| x < w180);
    let phase_bandwidth = crossing(&w, &ph, -135.0);
    let bw = [gain_bandwidth, phase_bandwidth]
        .into_iter()
        .flatten()
        .fold(f64::INFINITY, f64::min);
    let phase_delay = at(&w, &ph, 2.0 * w180).map(|p2| -(p2 + 180.0).to_radians() / (2.0 * w180));
    Some(Bandwidth {
        w180,
        gain_bandwidth,
        phase_bandwidth,
        bandwidth: if bw.is_finite() { bw } else { w180 },
        phase_delay,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::freq::transform::log_grid;

    /// y = the first-order lag 1 / (tau s + 1) of a random-phase multisine x, simulated
    /// exactly for a held input.
    fn first_order(tau: f64, dt: f64, n: usize) -> (Vec<f64>, Vec<f64>) {
        let mut rng = crate::numerics::rng::Rng::new(3);
        let comps: Vec<(f64, f64)> = (1..120)
            .map(|k| (k as f64 * 0.05, std::f64::consts::TAU * rng.uniform()))
            .collect();
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 * dt;
                comps
                    .iter()
                    .map(|(f, ph)| (std::f64::consts::TAU * f * t + ph).cos())
                    .sum::<f64>()
            })
            .collect();
        let a = (-dt / tau).exp();
        let mut y = vec![0.0; n];
        for i in 1..n {
            y[i] = a * y[i - 1] + (1.0 - a) * x[i - 1];
        }
        (x, y)
    }

    #[test]
    fn a_first_order_lag_is_recovered_where_the_data_is_coherent() {
        let (dt, tau) = (0.01, 0.2);
        let (x, y) = first_order(tau, dt, 12_000);
        let opts = Options {
            freqs: log_grid(0.2, 4.0, 40),
            windows: Vec::new(),
        };
        let pts = frequency_response(&x, &y, dt, &opts);
        assert!(pts.len() >= 35, "{}", pts.len());
        for p in &pts {
            // The held-input discretisation adds a half-sample delay: exp(-j w dt / 2).
            let w = std::f64::consts::TAU * p.f_hz;
            let s = C64::new(0.0, w);
            let truth = C64::new(1.0, 0.0) / (s * tau + 1.0) * (-s * dt / 2.0).exp();
            let mag = 20.0 * truth.norm().log10();
            assert!(p.coherence > 0.99, "{p:?}");
            assert!((p.magnitude_db - mag).abs() < 0.2, "{p:?} vs {mag}");
            assert!(
                (p.phase_deg - truth.arg().to_degrees()).abs() < 1.5,
                "{p:?}"
            );
        }
    }

    #[test]
    fn bandwidth_of_a_delayed_integrator() {
        // K e^(-tau s) / s: phase -90 - w tau deg -> -180 at w = pi / (2 tau); -135 at half.
        let (k, tau) = (2.0, 0.1);
        let pts: Vec<Point> = log_grid(0.1, 20.0, 400)
            .into_iter()
            .map(|f| {
                let w = std::f64::consts::TAU * f;
                Point {
                    f_hz: f,
                    magnitude_db: 20.0 * (k / w).log10(),
                    phase_deg: -90.0 - (w * tau).to_degrees(),
                    coherence: 1.0,
                    random_error: 0.0,
                    window_s: 1.0,
                    h: C64::new(0.0, 0.0),
                }
            })
            .collect();
        let b = bandwidth(&pts).unwrap();
        let w180 = std::f64::consts::PI / (2.0 * tau);
        assert!((b.w180 - w180).abs() < 1e-3 * w180, "{b:?}");
        assert!((b.phase_bandwidth.unwrap() - w180 / 2.0).abs() < 1e-3 * w180);
        // At 2 w180 the phase is -90 - 180 deg: the phase delay is 90 deg / (2 w180) = tau / 2;
        // the gain is 6 dB above its w180 value at w180 / 10^(6/20) (K / w), the phase -135 deg
        // at w180 / 2.
        assert!((b.phase_delay.unwrap() - tau / 2.0).abs() < 1e-4, "{b:?}");
        let gain_bw = w180 / 10f64.powf(6.0 / 20.0);
        assert!((b.gain_bandwidth.unwrap() - gain_bw).abs() < 1e-3 * w180);
        assert!((b.bandwidth - w180 / 2.0).abs() < 1e-3 * w180);
    }
}
