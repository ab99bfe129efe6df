//! Frequency responses from a periodic input (a multisine flown for whole periods) at the
//! input's own harmonics (Pintelon & Schoukens, System Identification: A Frequency Domain
//! Approach, ch. 2 and 7).
//!
//! The record after the first `transient_periods` periods is cut into whole periods of
//! `period` s; each period's transform (rectangular window, no detrending) holds a periodic
//! signal's harmonics k / period exactly, without leakage, so the estimate has no resolution
//! bias where the phase turns fast (a lightly damped mode), which overlapping Hann windows
//! short enough to average several segments have. The primary input's own harmonics are those
//! where its amplitude is at least [`OWN_SHARE`] of its largest in the band and larger than
//! every other input's. At each of them, what the other inputs (orthogonal multisines carry
//! little of each other's harmonics, a pilot's feedback some) do to the output is taken out
//! with their windowed multi-input responses ([`super::response::multi_input_response`] over
//! the whole record) where those are coherent (at least [`CORRECTION_COHERENCE`]):
//! Y'_p = Y_p - sum_j H_j U_jp. Then H = sum_p U_p* Y'_p / sum_p |U_p|^2 over the periods p,
//! the coherence g^2 = |sum U* Y'|^2 / (sum |U|^2 sum |Y'|^2) (1 for an output exactly
//! periodic and linear in the input; turbulence, noise, drift and what the flight's changing
//! trim does lower it) and the random error sqrt(1 - g^2) / (|g| sqrt(2 n_p)) (Bendat &
//! Piersol eq. 9.90 with the periods as the averages).

use super::response::{multi_input_response, unwrap_phase, Options, Point};
use super::transform::{dft, harmonic_grid, C64};

/// Periods left out at the start by default: the aircraft's response to the input's start is
/// not yet periodic there.
pub const TRANSIENT_PERIODS: usize = 1;
/// Periods at least averaged after the transient ones (one period has a coherence of 1
/// whatever the data).
pub const MIN_PERIODS_AVERAGED: usize = 2;
/// A harmonic is the input's own where its amplitude is at least this share of its largest in
/// the band (and larger than every other input's).
pub const OWN_SHARE: f64 = 0.2;
/// Another input's contribution is taken out at a harmonic where its windowed (partial)
/// coherence with the output is at least this: below, its response there is not known.
pub const CORRECTION_COHERENCE: f64 = 0.5;
/// How close period / dt must be to a whole number of samples (relative).
const WHOLE_SAMPLES_TOLERANCE: f64 = 1e-6;

/// What a periodic response is computed with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Periodic {
    /// The input's period (s), a whole number of samples.
    pub period: f64,
    /// Periods left out at the start.
    pub transient_periods: usize,
    /// The band (Hz).
    pub band: (f64, f64),
}

/// Why a periodic response cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PeriodicError {
    /// The period is not a whole number of samples.
    #[error("the period {period} s is not a whole number of samples of {dt} s")]
    NotWholeSamples {
        /// The period asked for (s).
        period: f64,
        /// The sample interval (s).
        dt: f64,
    },
    /// The record holds too few periods.
    #[error("the record holds {periods} whole periods of {period} s; {transient} transient and at least {MIN_PERIODS_AVERAGED} to average are needed")]
    TooFewPeriods {
        /// Whole periods in the record.
        periods: usize,
        /// The period (s).
        period: f64,
        /// Periods left out at the start.
        transient: usize,
    },
    /// No harmonic of the band is the input's own.
    #[error("no harmonic of 1/{period} Hz in the band carries the input (at least {OWN_SHARE} of its largest and more than every other input)")]
    NoOwnHarmonic {
        /// The period (s).
        period: f64,
    },
}

/// A periodic response: its points (at the input's own harmonics, `window_s` the period) and
/// the periods averaged.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicResponse {
    /// The points, phases unwrapped along the frequencies.
    pub points: Vec<Point>,
    /// Whole periods averaged (after the transient ones).
    pub periods_averaged: usize,
}

/// The response of `y` to the first of `inputs` (all sampled every `dt` s) at the first
/// input's own harmonics of 1 / `spec.period` in `spec.band`, the other inputs' contributions
/// taken out (module doc).
pub fn periodic_response(
    inputs: &[&[f64]],
    y: &[f64],
    dt: f64,
    spec: &Periodic,
) -> Result<PeriodicResponse, PeriodicError> {
    let n = inputs.iter().map(|c| c.len()).fold(y.len(), usize::min);
    let per = period_samples(spec.period, dt)?;
    let periods = n / per;
    if periods < spec.transient_periods + MIN_PERIODS_AVERAGED {
        return Err(PeriodicError::TooFewPeriods {
            periods,
            period: spec.period,
            transient: spec.transient_periods,
        });
    }
    let harmonics = harmonic_grid(spec.period, spec.band.0, spec.band.1);
    let starts: Vec<usize> = (spec.transient_periods..periods).map(|p| p * per).collect();
    // Per input, per period, the transform at every harmonic.
    let transform = |c: &[f64]| -> Vec<Vec<C64>> {
        starts
            .iter()
            .map(|&s| dft(&c[s..s + per], dt, &harmonics))
            .collect()
    };
    let u: Vec<Vec<Vec<C64>>> = inputs.iter().map(|c| transform(c)).collect();
    let yp = transform(y);
    let own = own_harmonics(&u);
    if own.is_empty() {
        return Err(PeriodicError::NoOwnHarmonic {
            period: spec.period,
        });
    }
    let f_own: Vec<f64> = own.iter().map(|&k| harmonics[k]).collect();
    let others = other_responses(inputs, y, dt, n, &f_own);
    let mut points: Vec<Point> = own
        .iter()
        .enumerate()
        .map(|(i, &k)| {
            let corrected: Vec<C64> = (0..starts.len())
                .map(|p| {
                    let taken: C64 = (1..inputs.len())
                        .filter_map(|j| others[j - 1][i].map(|h| h * u[j][p][k]))
                        .sum();
                    yp[p][k] - taken
                })
                .collect();
            let x: Vec<C64> = (0..starts.len()).map(|p| u[0][p][k]).collect();
            point(harmonics[k], spec.period, &x, &corrected)
        })
        .filter(|p| p.magnitude_db.is_finite() && p.phase_deg.is_finite())
        .collect();
    unwrap_phase(&mut points);
    Ok(PeriodicResponse {
        points,
        periods_averaged: starts.len(),
    })
}

/// Samples per period, refused when the period is not a whole number of samples.
fn period_samples(period: f64, dt: f64) -> Result<usize, PeriodicError> {
    let ratio = period / dt;
    let whole = ratio.round();
    if !(whole >= 1.0 && (ratio - whole).abs() <= WHOLE_SAMPLES_TOLERANCE * ratio) {
        return Err(PeriodicError::NotWholeSamples { period, dt });
    }
    Ok(whole as usize)
}

/// The indices of the harmonics that are the first input's own: its mean amplitude over the
/// periods at least [`OWN_SHARE`] of its largest and above every other input's.
fn own_harmonics(u: &[Vec<Vec<C64>>]) -> Vec<usize> {
    let amplitude = |c: &Vec<Vec<C64>>, k: usize| -> f64 {
        let s: C64 = c.iter().map(|p| p[k]).sum();
        s.norm() / c.len() as f64
    };
    let nk = u[0].first().map_or(0, Vec::len);
    let primary: Vec<f64> = (0..nk).map(|k| amplitude(&u[0], k)).collect();
    let largest = primary.iter().cloned().fold(0.0, f64::max);
    (0..nk)
        .filter(|&k| {
            primary[k] >= OWN_SHARE * largest
                && primary[k] > 0.0
                && u[1..].iter().all(|c| amplitude(c, k) < primary[k])
        })
        .collect()
}

/// For each other input (inputs 1..), its windowed multi-input response over the first `n`
/// samples at each of `f_hz`, None where it is not resolved or less coherent than
/// [`CORRECTION_COHERENCE`].
fn other_responses(
    inputs: &[&[f64]],
    y: &[f64],
    dt: f64,
    n: usize,
    f_hz: &[f64],
) -> Vec<Vec<Option<C64>>> {
    let opts = Options {
        freqs: f_hz.to_vec(),
        windows: Vec::new(),
    };
    (1..inputs.len())
        .map(|j| {
            let order: Vec<&[f64]> = std::iter::once(&inputs[j][..n])
                .chain(
                    (0..inputs.len())
                        .filter(|&i| i != j)
                        .map(|i| &inputs[i][..n]),
                )
                .collect();
            let pts = multi_input_response(&order, &y[..n], dt, &opts);
            f_hz.iter()
                .map(|&f| {
                    pts.iter()
                        .find(|p| p.f_hz == f && p.coherence >= CORRECTION_COHERENCE)
                        .map(|p| p.h)
                })
                .collect()
        })
        .collect()
}

/// The point at `f_hz` from the input's and the (corrected) output's transforms over the
/// periods.
fn point(f_hz: f64, period: f64, x: &[C64], y: &[C64]) -> Point {
    let gxy: C64 = x.iter().zip(y).map(|(a, b)| a.conj() * b).sum();
    let gxx: f64 = x.iter().map(|a| a.norm_sqr()).sum();
    let gyy: f64 = y.iter().map(|b| b.norm_sqr()).sum();
    let coh = (gxy.norm_sqr() / (gxx * gyy)).clamp(0.0, 1.0);
    Point::of(f_hz, period, gxy / gxx, coh, x.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    /// Two orthogonal multisines of period `period` (harmonics 3m+1 and 3m+2 of 1/period),
    /// through y = G1 x1 + G2 x2 with G1 = 1 / (0.2 s + 1) and G2 = 2 / (0.5 s + 1), evaluated
    /// exactly in the frequency domain from the start (so the record is periodic throughout).
    fn two_inputs(period: f64, dt: f64, periods: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = (period / dt).round() as usize * periods;
        let g1 = |w: f64| C64::new(1.0, 0.0) / C64::new(1.0, 0.2 * w);
        let g2 = |w: f64| C64::new(2.0, 0.0) / C64::new(1.0, 0.5 * w);
        let (mut x1, mut x2, mut y) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for k in 1..60 {
            let w = TAU * k as f64 / period;
            let ph = 0.7 * (k * k) as f64;
            let (x, g) = match k % 3 {
                1 => (&mut x1, g1(w)),
                2 => (&mut x2, g2(w)),
                _ => continue,
            };
            for i in 0..n {
                let t = i as f64 * dt;
                x[i] += (w * t + ph).cos();
                y[i] += g.norm() * (w * t + ph + g.arg()).cos();
            }
        }
        (x1, x2, y)
    }

    #[test]
    fn own_harmonics_of_two_orthogonal_inputs_are_exact() {
        let (period, dt) = (10.0, 0.01);
        let (x1, x2, y) = two_inputs(period, dt, 4);
        let spec = Periodic {
            period,
            transient_periods: 1,
            band: (0.1, 5.0),
        };
        let r = periodic_response(&[&x1, &x2], &y, dt, &spec).unwrap();
        assert_eq!(r.periods_averaged, 3);
        // Harmonics 1, 4, ..., 49 of 0.1 Hz: 17 of them.
        assert_eq!(r.points.len(), 17, "{:?}", r.points);
        for p in &r.points {
            let k = (p.f_hz * period).round() as usize;
            assert_eq!(k % 3, 1, "{p:?}");
            let truth = C64::new(1.0, 0.0) / C64::new(1.0, 0.2 * TAU * p.f_hz);
            assert!(
                (p.h - truth).norm() < 1e-9 * truth.norm(),
                "{p:?} vs {truth}"
            );
            assert!(p.coherence > 1.0 - 1e-12, "{p:?}");
        }
    }

    #[test]
    fn a_period_of_a_fraction_of_a_sample_or_too_few_periods_is_refused() {
        let (x1, x2, y) = two_inputs(10.0, 0.01, 2);
        let mut spec = Periodic {
            period: 10.005,
            transient_periods: 1,
            band: (0.1, 5.0),
        };
        let e = periodic_response(&[&x1, &x2], &y, 0.01, &spec).unwrap_err();
        assert!(matches!(e, PeriodicError::NotWholeSamples { .. }), "{e}");
        spec.period = 10.0;
        let e = periodic_response(&[&x1, &x2], &y, 0.01, &spec).unwrap_err();
        assert_eq!(
            e.to_string(),
            "the record holds 2 whole periods of 10 s; 1 transient and at least 2 to average are needed"
        );
    }
}
