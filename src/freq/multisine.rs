//! Orthogonal multisine inputs of low peak factor (Morelli, "Multiple Input Design for
//! Real-Time Parameter Estimation in the Frequency Domain", 13th IFAC SYSID, 2003; K&M 9.4):
//! each channel gets its own harmonics k / T of the band, interleaved between the channels, so
//! that over the period T the inputs are mutually orthogonal and excite the aircraft at once
//! without correlation. Phases start from Schroeder's, then iterative clipping lowers the
//! relative peak factor RPF = (max - min) / (2 sqrt(2) rms), 1 for a sine.

use super::transform::harmonic_grid;
use std::f64::consts::{PI, TAU};

/// Clipping iterations.
const ITERATIONS: usize = 200;
/// Each iteration clips the signal at this share of its largest magnitude.
const CLIP: f64 = 0.85;

/// One channel of a design.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// The channel's harmonics, k of k / T.
    pub harmonics: Vec<usize>,
    /// Their phases (rad), after the peak-factor iterations and the time shift.
    pub phases: Vec<f64>,
    /// Peak amplitude of the signal (the channel's units).
    pub amplitude: f64,
    /// Relative peak factor of the designed signal.
    pub rpf: f64,
    /// Relative peak factor with Schroeder's phases alone.
    pub rpf_schroeder: f64,
    /// The signal, one value per sample.
    pub signal: Vec<f64>,
}

/// A multisine design.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// Period and length T (s).
    pub duration: f64,
    /// Sample interval (s).
    pub dt: f64,
    /// The channels, in the order asked.
    pub channels: Vec<Channel>,
}

/// Why a design cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// The band holds fewer harmonics of 1/T than channels.
    #[error("the band {lo}-{hi} Hz holds {n} harmonics of 1/{t} s for {c} channels: widen the band or lengthen the input")]
    TooFewHarmonics {
        /// Band edges (Hz).
        lo: f64,
        /// Upper edge (Hz).
        hi: f64,
        /// Harmonics in the band.
        n: usize,
        /// Duration (s).
        t: f64,
        /// Channels asked.
        c: usize,
    },
}

/// Relative peak factor (max - min) / (2 sqrt(2) rms).
pub fn relative_peak_factor(x: &[f64]) -> f64 {
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
    (hi - lo) / (2.0 * 2f64.sqrt() * rms)
}

/// sum_k cos(2 pi k t / T + phi_k) at the n samples, equal amplitudes.
fn synthesize(harmonics: &[usize], phases: &[f64], t: f64, dt: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let ti = i as f64 * dt;
            harmonics
                .iter()
                .zip(phases)
                .map(|(&k, &p)| (TAU * k as f64 * ti / t + p).cos())
                .sum()
        })
        .collect()
}

/// The phases of the harmonics `ks` in `x` (a period of T, n samples).
fn phases_of(x: &[f64], ks: &[usize], t: f64, dt: f64) -> Vec<f64> {
    ks.iter()
        .map(|&k| {
            let w = TAU * k as f64 / t;
            let (mut re, mut im) = (0.0, 0.0);
            for (i, &v) in x.iter().enumerate() {
                let a = w * i as f64 * dt;
                re += v * a.cos();
                im -= v * a.sin();
            }
            im.atan2(re)
        })
        .collect()
}

/// Schroeder's phases for m equal harmonics: phi_k = -pi k^2 / m (k = 1..m).
fn schroeder(m: usize) -> Vec<f64> {
    (1..=m).map(|k| -PI * (k * k) as f64 / m as f64).collect()
}

/// Peak-factor iterations from Schroeder's phases: clip, take the clipped signal's phases at
/// the channel's harmonics, keep the best.
fn optimise(ks: &[usize], t: f64, dt: f64, n: usize) -> (Vec<f64>, f64, f64) {
    let mut ph = schroeder(ks.len());
    let start = relative_peak_factor(&synthesize(ks, &ph, t, dt, n));
    let (mut best, mut best_rpf) = (ph.clone(), start);
    for _ in 0..ITERATIONS {
        let x = synthesize(ks, &ph, t, dt, n);
        let peak = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let clipped: Vec<f64> = x
            .iter()
            .map(|v| v.clamp(-CLIP * peak, CLIP * peak))
            .collect();
        ph = phases_of(&clipped, ks, t, dt);
        let rpf = relative_peak_factor(&synthesize(ks, &ph, t, dt, n));
        if rpf < best_rpf {
            (best, best_rpf) = (ph.clone(), rpf);
        }
    }
    (best, best_rpf, start)
}

/// Shifts the signal in time so that it starts at a zero crossing (a smooth start from trim):
/// phi_k += 2 pi k t0 / T for the first upward crossing t0, found between samples and refined
/// by bisection.
fn start_at_zero(ks: &[usize], ph: &[f64], t: f64) -> Vec<f64> {
    let at = |tt: f64| -> f64 {
        ks.iter()
            .zip(ph)
            .map(|(&k, &p)| (TAU * k as f64 * tt / t + p).cos())
            .sum()
    };
    let steps = 20 * ks.iter().max().copied().unwrap_or(1);
    let h = t / steps as f64;
    let Some(i) = (0..steps).find(|&i| at(i as f64 * h) <= 0.0 && at((i + 1) as f64 * h) > 0.0)
    else {
        return ph.to_vec();
    };
    let (mut lo, mut hi) = (i as f64 * h, (i + 1) as f64 * h);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if at(mid) <= 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let t0 = 0.5 * (lo + hi);
    ks.iter()
        .zip(ph)
        .map(|(&k, &p)| p + TAU * k as f64 * t0 / t)
        .collect()
}

/// Designs orthogonal multisines for `amplitudes.len()` channels over the band (Hz) with
/// period `duration` (s), sampled every `dt` s: harmonic k of the band goes to channel
/// (k - k_first) mod channels; each channel's signal is scaled to its peak amplitude.
pub fn design(
    band: (f64, f64),
    duration: f64,
    dt: f64,
    amplitudes: &[f64],
) -> Result<Design, DesignError> {
    let c = amplitudes.len();
    let ks: Vec<usize> = harmonic_grid(duration, band.0, band.1)
        .iter()
        .map(|f| (f * duration).round() as usize)
        .collect();
    if ks.len() < c {
        return Err(DesignError::TooFewHarmonics {
            lo: band.0,
            hi: band.1,
            n: ks.len(),
            t: duration,
            c,
        });
    }
    let n = (duration / dt).round() as usize;
    let channels = (0..c)
        .map(|j| {
            let mine: Vec<usize> = ks.iter().skip(j).step_by(c).copied().collect();
            let (ph, rpf, rpf_schroeder) = optimise(&mine, duration, dt, n);
            let ph = start_at_zero(&mine, &ph, duration);
            let raw = synthesize(&mine, &ph, duration, dt, n);
            let peak = raw.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let signal = raw.iter().map(|v| v * amplitudes[j] / peak).collect();
            Channel {
                harmonics: mine,
                phases: ph,
                amplitude: amplitudes[j],
                rpf,
                rpf_schroeder,
                signal,
            }
        })
        .collect();
    Ok(Design {
        duration,
        dt,
        channels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_channels_are_orthogonal_and_beat_schroeder() {
        let d = design((0.2, 2.0), 20.0, 0.01, &[0.03, 0.04, 0.06]).unwrap();
        for (i, a) in d.channels.iter().enumerate() {
            println!(
                "{i}: {} harmonics, RPF {:.3} (Schroeder {:.3})",
                a.harmonics.len(),
                a.rpf,
                a.rpf_schroeder
            );
            assert!(a.rpf < a.rpf_schroeder, "{i}");
            let peak = a.signal.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!((peak - a.amplitude).abs() < 1e-12);
            assert!(
                a.signal[0].abs() < 0.05 * a.amplitude,
                "start {}",
                a.signal[0]
            );
            for b in &d.channels[i + 1..] {
                let dot: f64 = a.signal.iter().zip(&b.signal).map(|(x, y)| x * y).sum();
                let norm = (a.signal.iter().map(|x| x * x).sum::<f64>()
                    * b.signal.iter().map(|x| x * x).sum::<f64>())
                .sqrt();
                assert!(dot.abs() < 1e-9 * norm, "correlation {}", dot / norm);
            }
        }
    }
}
