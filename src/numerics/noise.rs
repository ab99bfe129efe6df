//! The white-noise level of a sampled signal, and angle wrapping.

/// An angle difference wrapped to (-pi, pi].
pub fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let w = a - tau * (a / tau).round();
    if w <= -std::f64::consts::PI {
        w + tau
    } else {
        w
    }
}

/// The white-noise standard deviation of a sampled channel from its second differences:
/// 1.4826 MAD(d2 y) / sqrt(6) (for white noise of variance s^2, d2 y has variance 6 s^2; the
/// median absolute deviation ignores manoeuvres and glitches). Angles are differenced
/// wrapped. None with fewer than 3 finite samples.
pub fn white_noise_sigma(y: &[f64], angle: bool) -> Option<f64> {
    let mut d2: Vec<f64> = y
        .windows(3)
        .filter(|w| w.iter().all(|v| v.is_finite()))
        .map(|w| {
            if angle {
                wrap(w[2] - w[1]) - wrap(w[1] - w[0])
            } else {
                w[2] - 2.0 * w[1] + w[0]
            }
        })
        .collect();
    if d2.is_empty() {
        return None;
    }
    let med = median(&mut d2);
    let mut dev: Vec<f64> = d2.iter().map(|d| (d - med).abs()).collect();
    Some(1.4826 * median(&mut dev) / 6f64.sqrt())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
