//! Finite Fourier transforms at chosen frequencies (Klein & Morelli 7.2): X(f) = dt sum_n
//! x_n exp(-j 2 pi f t_n), t_n = n dt, evaluated per frequency by the Goertzel recurrence
//! (one multiply and two adds per sample), so any grid (log-spaced for frequency responses,
//! uniform for fits) costs samples x frequencies and no zero padding.

use nalgebra::Complex;

use crate::controls::Between;

/// A complex number in mavid's frequency-domain code.
pub type C64 = Complex<f64>;

/// The transform of `x` (sampled every `dt` s, the first sample at t = 0) at `f_hz`:
/// dt sum_n x_n exp(-j 2 pi f n dt).
pub fn dft_at(x: &[f64], dt: f64, f_hz: f64) -> C64 {
    let w = std::f64::consts::TAU * f_hz * dt;
    let coeff = 2.0 * w.cos();
    let (mut s1, mut s2) = (0.0, 0.0);
    for &v in x {
        let s0 = v + coeff * s1 - s2;
        s2 = s1;
        s1 = s0;
    }
    goertzel_result(s1, s2, w, x.len(), dt)
}

/// Frequencies per pass of [`dft`]: independent recurrences side by side, which the
/// processor overlaps (and the compiler vectorizes) where one recurrence waits on itself.
const LANES: usize = 8;

/// The transforms of `x` at every frequency of `f_hz` ([`dft_at`]'s, eight frequencies per
/// pass over the samples).
pub fn dft(x: &[f64], dt: f64, f_hz: &[f64]) -> Vec<C64> {
    let mut out = Vec::with_capacity(f_hz.len());
    for chunk in f_hz.chunks(LANES) {
        let mut coeff = [0.0; LANES];
        let mut w = [0.0; LANES];
        for (k, &f) in chunk.iter().enumerate() {
            w[k] = std::f64::consts::TAU * f * dt;
            coeff[k] = 2.0 * w[k].cos();
        }
        let (mut s1, mut s2) = ([0.0; LANES], [0.0; LANES]);
        for &v in x {
            for k in 0..LANES {
                let s0 = v + coeff[k] * s1[k] - s2[k];
                s2[k] = s1[k];
                s1[k] = s0;
            }
        }
        for k in 0..chunk.len() {
            out.push(goertzel_result(s1[k], s2[k], w[k], x.len(), dt));
        }
    }
    out
}

/// The transform from the Goertzel recurrence's last two values over `n` samples at the
/// normalized frequency `w` (rad per sample): sum_n x_n z^-n with z = exp(jw) is
/// y_{N-1} = s1 - z^-1 s2 at the last sample, times z^-(N-1) to refer it to n = 0, times dt.
fn goertzel_result(s1: f64, s2: f64, w: f64, n: usize, dt: f64) -> C64 {
    if n == 0 {
        return C64::new(0.0, 0.0);
    }
    let (sw, cw) = w.sin_cos();
    let last = C64::new(s1 - cw * s2, sw * s2);
    let phase = -w * (n - 1) as f64;
    last * C64::from_polar(1.0, phase) * dt
}

/// The transform of the continuous surface motion over that of its samples at f (Hz), for
/// samples dt apart reconstructed as `between` says: each sample held over the interval
/// that starts at it (Hold: sinc(pi f dt) e^(-j pi f dt)) or ends at it (Next: sinc(pi f dt)
/// e^(+j pi f dt)), or linear interpolation (sinc^2(pi f dt)). A hold shifts the surface by
/// half a sample against its samples: 5.4 deg at 3 Hz at 100 Hz.
pub fn reconstruction_factor(between: Between, f: f64, dt: f64) -> C64 {
    let x = std::f64::consts::PI * f * dt;
    let sinc = if x == 0.0 { 1.0 } else { x.sin() / x };
    match between {
        Between::Linear => C64::new(sinc * sinc, 0.0),
        Between::Hold => C64::from_polar(sinc, -x),
        Between::Next => C64::from_polar(sinc, x),
    }
}

/// `x` less its mean and its least-squares line over the samples (a segment's trend, which
/// would leak into every frequency).
pub fn detrended(x: &[f64]) -> Vec<f64> {
    let n = x.len() as f64;
    if x.len() < 2 {
        return vec![0.0; x.len()];
    }
    let mid = (n - 1.0) / 2.0;
    let mean = x.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, &v) in x.iter().enumerate() {
        let d = i as f64 - mid;
        sxy += d * (v - mean);
        sxx += d * d;
    }
    let slope = sxy / sxx;
    x.iter()
        .enumerate()
        .map(|(i, &v)| v - mean - slope * (i as f64 - mid))
        .collect()
}

/// The Hann window of `n` samples, w_i = sin^2(pi i / (n - 1)).
pub fn hann(n: usize) -> Vec<f64> {
    if n < 2 {
        return vec![1.0; n];
    }
    (0..n)
        .map(|i| {
            (std::f64::consts::PI * i as f64 / (n - 1) as f64)
                .sin()
                .powi(2)
        })
        .collect()
}

/// `n` frequencies spaced evenly in log from `lo` to `hi` (Hz), both included.
pub fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if n < 2 {
        return vec![lo];
    }
    let (a, b) = (lo.ln(), hi.ln());
    (0..n)
        .map(|i| (a + (b - a) * i as f64 / (n - 1) as f64).exp())
        .collect()
}

/// How far (in harmonics) a band edge may miss a harmonic by rounding and still include it:
/// 0.14 Hz x 50 s is 7.000000000000001 in floating point.
const HARMONIC_EDGE_TOLERANCE: f64 = 1e-9;

/// The harmonics k / T (Hz) of a record of length `t_s` within [lo, hi], k >= 1, an edge that
/// is a harmonic included despite rounding.
pub fn harmonic_grid(t_s: f64, lo: f64, hi: f64) -> Vec<f64> {
    let k0 = (lo * t_s - HARMONIC_EDGE_TOLERANCE).ceil().max(1.0) as usize;
    let k1 = (hi * t_s + HARMONIC_EDGE_TOLERANCE).floor() as usize;
    (k0..=k1).map(|k| k as f64 / t_s).collect()
}

/// The response C (jw I - A)^-1 B of the linear system (A, B, C) from input column `input` to
/// output row `output`, at each frequency of `f_hz` (no D term: the plant's outputs are states).
pub fn linear_response(
    a: &nalgebra::DMatrix<f64>,
    b: &nalgebra::DMatrix<f64>,
    c: &nalgebra::DMatrix<f64>,
    (output, input): (usize, usize),
    f_hz: &[f64],
) -> Vec<C64> {
    let n = a.nrows();
    let ac = a.map(|v| C64::new(-v, 0.0));
    let bc = b.column(input).map(|v| C64::new(v, 0.0));
    f_hz.iter()
        .map(|&f| {
            let mut m = ac.clone();
            for i in 0..n {
                m[(i, i)] += C64::new(0.0, std::f64::consts::TAU * f);
            }
            let x = m
                .lu()
                .solve(&bc)
                .unwrap_or_else(|| bc.map(|_| C64::new(f64::NAN, 0.0)));
            (0..n).map(|k| x[k] * c[(output, k)]).sum()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The transform of a signal held at each sample over the interval that starts (hold) or
    /// ends (next) at it, integrated exactly, equals the samples' transform times the
    /// reconstruction factor.
    #[test]
    fn a_held_signal_is_its_samples_times_the_hold_factor() {
        let dt = 0.01;
        let x: Vec<f64> = (0..500)
            .map(|i| (0.9 * i as f64 * dt).sin() + 0.3 * (7.0 * i as f64 * dt).cos())
            .collect();
        for (between, shift) in [(Between::Hold, 0.0), (Between::Next, -dt)] {
            let f = 3.0;
            let w = std::f64::consts::TAU * f;
            // Sample n holds over [n dt + shift, n dt + shift + dt).
            let exact: C64 = x
                .iter()
                .enumerate()
                .map(|(n, &v)| {
                    let a = n as f64 * dt + shift;
                    let e = |t: f64| C64::from_polar(1.0, -w * t);
                    (e(a) - e(a + dt)) / C64::new(0.0, w) * v
                })
                .sum();
            let factored = dft(&x, dt, &[f])[0] * reconstruction_factor(between, f, dt);
            assert!(
                (exact - factored).norm() < 1e-9 * exact.norm(),
                "{between:?}: {exact} vs {factored}"
            );
        }
    }

    #[test]
    fn goertzel_matches_the_direct_sum() {
        let dt = 0.01;
        let x: Vec<f64> = (0..1234)
            .map(|i| (0.37 * i as f64).sin() + 0.2 * (i as f64 * 0.011).cos() + 0.1)
            .collect();
        for f in [0.0, 0.13, 1.7, 12.5, 49.0] {
            let direct: C64 = x
                .iter()
                .enumerate()
                .map(|(n, &v)| {
                    let a = -std::f64::consts::TAU * f * n as f64 * dt;
                    C64::new(a.cos(), a.sin()) * v
                })
                .sum::<C64>()
                * dt;
            let g = dft_at(&x, dt, f);
            assert!(
                (g - direct).norm() < 1e-9 * (1.0 + direct.norm()),
                "{f}: {g} vs {direct}"
            );
        }
    }

    /// The batched transform equals the single-frequency one, also for a partial batch.
    #[test]
    fn batched_transforms_equal_single_ones() {
        let dt = 0.01;
        let x: Vec<f64> = (0..2345).map(|i| (0.21 * i as f64).sin() + 0.3).collect();
        let freqs: Vec<f64> = (0..11).map(|k| 0.1 + 0.37 * k as f64).collect();
        let many = dft(&x, dt, &freqs);
        assert_eq!(many.len(), freqs.len());
        for (m, &f) in many.iter().zip(&freqs) {
            assert_eq!(*m, dft_at(&x, dt, f), "{f}");
        }
    }

    #[test]
    fn a_cosine_over_whole_periods_has_its_amplitude_at_its_frequency() {
        // A cos(2 pi f t) over T = 10 s: X(f) = A T / 2.
        let (dt, f, a) = (0.01, 0.7, 3.0);
        let x: Vec<f64> = (0..1000)
            .map(|i| a * (std::f64::consts::TAU * f * i as f64 * dt).cos())
            .collect();
        let xf = dft_at(&x, dt, f);
        assert!(
            (xf.re - a * 10.0 / 2.0).abs() < 1e-9 && xf.im.abs() < 1e-9,
            "{xf}"
        );
        assert!(dft_at(&x, dt, 0.8).norm() < 1e-9);
        assert_eq!(
            harmonic_grid(10.0, 0.25, 0.7),
            vec![0.3, 0.4, 0.5, 0.6, 0.7]
        );
        // Band edges on harmonics are kept though 0.14 x 50 rounds to 7.000000000000001.
        let lo: f64 = "0.14".parse().unwrap();
        assert!(lo * 50.0 > 7.0);
        assert_eq!(harmonic_grid(50.0, lo, 0.18), vec![0.14, 0.16, 0.18]);
    }
}
