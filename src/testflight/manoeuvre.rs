//! The standard identification manoeuvre of flight_logs/avcaaf/README.md ("Manoeuvre"):
//! 3-2-1-1s and doublets on each axis, throttle steps, elevator steps with rudder doublets, a
//! 30 s Schroeder multisine on all three surfaces at once, a bank-to-bank through the pilot and
//! a last doublet.
//!
//! | t (s) | input |
//! | --- | --- |
//! | 0 - 2 | trim, no input |
//! | 2.0 | de_sym 3-2-1-1, unit 0.15 s, +-0.03 rad |
//! | 5.0 | de_sym doublet, 0.25 s halves, +-0.04 rad |
//! | 8.0 | de_asy 3-2-1-1, unit 0.15 s, +-0.04 rad |
//! | 11.0 | de_asy doublet, 0.2 s, +-0.05 rad |
//! | 14.0 | dr 3-2-1-1, unit 0.15 s, +-0.06 rad |
//! | 17.0 | dr doublet, 0.2 s, +-0.08 rad |
//! | 20 - 30 | thr = 0.8; doublets de_sym at 23 (0.25 s, +-0.035), dr at 25.5 (0.2 s, +-0.07), de_asy at 27.5 (0.2 s, +-0.04) |
//! | 30 - 40 | thr = 0.15; the same three doublets at 33, 35.5, 37.5 |
//! | 40 - 45 | thr back to trim; de_sym -0.025 rad 41-43 and +0.025 rad 43-45, dr doublets (0.2 s, +-0.07) at 41.8 and 43.8 |
//! | 45 - 75 | multisine on de_sym / de_asy / dr (peaks 0.035 / 0.035 / 0.06 rad), thr = thr_trim + 0.13 sin(2 pi (t - 45) / 15) |
//! | 76 - 82 | bank-to-bank through the pilot: phi_ref = +15 deg (76-79), -15 deg (79-82) |
//! | 86.0 | de_sym doublet, 0.25 s, +-0.03 rad |
//!
//! Shapes: a 3-2-1-1 of unit u and amplitude A is +A for 3u, -A for 2u, +A for u, -A for u; a
//! doublet of half h is +A for h, then -A for h (positive half first, as in the reference
//! files; the 41-45 s elevator steps are a doublet of half 2 s and amplitude -0.025). Every
//! segment is half-open, [start, end).
//!
//! Where the README is not specific, mavid takes the standard choice, and the choice matches
//! what the reference files hold (recovered from clean.csv to its `%.6g` precision):
//!
//! * **Multisine** (Schroeder 1970; Klein & Morelli 2006, ch. 9): over the period T = 30 s,
//!   harmonics f_k = k / T with k = 6, 9, ..., 90, dealt out in turn to de_sym (k = 6, 15, ...,
//!   87), de_asy (9, 18, ..., 90) and dr (12, 21, ..., 84), so that the three inputs are
//!   orthogonal over the period. Each input is u(tau) = A sum_{j=1..M} sin(2 pi f_j tau -
//!   pi j^2 / M), tau = t - 45, j numbering that input's M harmonics from the lowest (the
//!   Schroeder phases phi_j = phi_1 - pi j^2 / M of a flat spectrum, phi_1 = 0). All
//!   harmonics of one input share one amplitude A, chosen so that the peak of |u| over the
//!   period (the continuous signal, before the taper) is the stated peak.
//! * **Tapers**: the multisine is multiplied by 0.5 (1 - cos(pi tau / 1 s)) over its first
//!   second and by the mirror image over its last; the throttle sine is not tapered.
//! * **Sampling**: the inputs are evaluated at the pilot's frames (100 Hz) and held between
//!   them, like the pilot's own command.
//!
//! **Edge timing.** [`EdgeTiming::Exact`] (the default) puts every edge where the table says.
//! The reference generator computed a segment index as floor((t - t0) / unit) with
//! t = k * 0.01 s in floating point, which rounds 6 of the 45 pulse edges (8.45, 17.2, 25.7,
//! 27.7, 35.9, 37.9 s) one 10 ms frame late; [`EdgeTiming::Reference`] reproduces that
//! arithmetic, for comparisons with those files only.

use std::f64::consts::PI;

/// Which input a pulse goes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// Symmetric elevator de_sym, added to the pilot's command.
    DeSym,
    /// Anti-symmetric elevator de_asy, added to the pilot's command.
    DeAsy,
    /// Rudder dr (no yaw loop: the pulse is the rudder input).
    Dr,
}

/// A pulse shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// +3, -2, +1, -1 units.
    ThreeTwoOneOne,
    /// +1, -1 units.
    Doublet,
}

impl Shape {
    /// Sign of each unit-long segment.
    fn signs(self) -> &'static [f64] {
        match self {
            Shape::ThreeTwoOneOne => &[1.0, 1.0, 1.0, -1.0, -1.0, 1.0, -1.0],
            Shape::Doublet => &[1.0, -1.0],
        }
    }
}

/// One pulse input: `shape` starting at `start` (s), segments of `unit` (s), +-`amplitude` (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pulse {
    /// The input the pulse goes to.
    pub channel: Channel,
    /// 3-2-1-1 or doublet.
    pub shape: Shape,
    /// Time of the first edge (s).
    pub start: f64,
    /// Length of one unit segment (s): the 3-2-1-1 unit, the doublet half.
    pub unit: f64,
    /// Deflection of the positive segments (rad); negative segments are -amplitude.
    pub amplitude: f64,
}

/// Throttle over an interval [start, end).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ThrottleSetting {
    /// An absolute setting.
    Fixed(f64),
    /// thr_trim + amplitude sin(2 pi (t - start) / period).
    Sine {
        /// Throttle amplitude about the trim (0..1 units).
        amplitude: f64,
        /// Period of the sine (s).
        period: f64,
    },
}

/// The three-input multisine.
#[derive(Debug, Clone, PartialEq)]
pub struct Multisine {
    /// Time the multisine starts, tau = 0 (s).
    pub start: f64,
    /// Period T (s): the harmonics are k / T.
    pub period: f64,
    /// Length of each cosine taper (s).
    pub taper: f64,
    /// Harmonic numbers k of de_sym, de_asy, dr.
    pub harmonics: [Vec<u32>; 3],
    /// Peak |u| (rad) of de_sym, de_asy, dr.
    pub peaks: [f64; 3],
    /// Amplitude of every harmonic of each input (rad), from the peaks.
    pub amplitudes: [f64; 3],
}

impl Multisine {
    /// Harmonics `first..=last` step `step`, dealt out in turn to the three inputs; amplitudes
    /// scaled to `peaks`.
    pub fn interleaved(
        start: f64,
        period: f64,
        taper: f64,
        (first, last, step): (u32, u32, u32),
        peaks: [f64; 3],
    ) -> Multisine {
        let mut harmonics: [Vec<u32>; 3] = Default::default();
        for (i, k) in (first..=last).step_by(step as usize).enumerate() {
            harmonics[i % 3].push(k);
        }
        let mut m = Multisine {
            start,
            period,
            taper,
            harmonics,
            peaks,
            amplitudes: [1.0; 3],
        };
        m.amplitudes = [0, 1, 2].map(|i| peaks[i] / m.unit_peak(i));
        m
    }

    /// Sum of unit sines of input `i` and its first two derivatives at tau.
    fn unit(&self, i: usize, tau: f64) -> [f64; 3] {
        let ks = &self.harmonics[i];
        let m = ks.len() as f64;
        let mut s = [0.0; 3];
        for (j, &k) in ks.iter().enumerate() {
            let j = (j + 1) as f64;
            let w = 2.0 * PI * k as f64 / self.period;
            let (sn, cs) = (w * tau - PI * j * j / m).sin_cos();
            s[0] += sn;
            s[1] += w * cs;
            s[2] -= w * w * sn;
        }
        s
    }

    /// Peak of |sum of unit sines| of input `i` over one period: a 1 ms grid, then Newton on
    /// the derivative from the best grid points (exact to rounding).
    fn unit_peak(&self, i: usize) -> f64 {
        if self.harmonics[i].is_empty() {
            return 1.0;
        }
        let n = (self.period / 1e-3).round() as usize;
        let h = self.period / n as f64;
        let vals: Vec<f64> = (0..n)
            .map(|k| self.unit(i, k as f64 * h)[0].abs())
            .collect();
        let mut idx: Vec<usize> = (0..n).collect();
        idx.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]));
        let mut best: f64 = vals[idx[0]];
        for &k in idx.iter().take(8) {
            let mut tau = k as f64 * h;
            for _ in 0..20 {
                let [_, d1, d2] = self.unit(i, tau);
                if d2 == 0.0 {
                    break;
                }
                let step = (d1 / d2).clamp(-h, h);
                tau -= step;
                if step.abs() < 1e-14 {
                    break;
                }
            }
            best = best.max(self.unit(i, tau)[0].abs());
        }
        best
    }

    /// The three inputs (de_sym, de_asy, dr) at time t, tapers included; zero outside the period.
    pub fn at(&self, t: f64) -> [f64; 3] {
        let tau = t - self.start;
        if !(0.0..self.period).contains(&tau) {
            return [0.0; 3];
        }
        let w = if tau < self.taper {
            0.5 * (1.0 - (PI * tau / self.taper).cos())
        } else if tau > self.period - self.taper {
            0.5 * (1.0 - (PI * (self.period - tau) / self.taper).cos())
        } else {
            1.0
        };
        let mut out = [0.0; 3];
        for (i, o) in out.iter_mut().enumerate() {
            *o = w * self.amplitudes[i] * self.unit(i, tau)[0];
        }
        out
    }

    /// The untapered input i at time t (for checks: its peak is `peaks[i]`).
    pub fn untapered(&self, i: usize, t: f64) -> f64 {
        self.amplitudes[i] * self.unit(i, t - self.start)[0]
    }
}

/// Where the pulse edges fall; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EdgeTiming {
    /// Exactly at the table's times (robust to rounding of t).
    #[default]
    Exact,
    /// floor((t - t0) / unit) in floating point, as the reference generator did.
    Reference,
}

/// What the manoeuvre asks for at one instant, on top of the pilot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ManoeuvreInput {
    /// Added to the pilot's de_sym (rad).
    pub de_sym: f64,
    /// Added to the pilot's de_asy (rad).
    pub de_asy: f64,
    /// Rudder (rad); there is no yaw loop.
    pub dr: f64,
    /// Throttle (absolute, 0..1).
    pub thr: f64,
    /// Bank angle the pilot holds (rad).
    pub phi_ref: f64,
}

/// The standard manoeuvre (the table in the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct StandardManoeuvre {
    /// The 3-2-1-1s and doublets, in time order.
    pub pulses: Vec<Pulse>,
    /// Throttle settings over [start, end); trim elsewhere.
    pub throttle: Vec<(f64, f64, ThrottleSetting)>,
    /// The three-input multisine (45-75 s).
    pub multisine: Multisine,
    /// Bank references over [start, end) (rad); wings level elsewhere.
    pub bank: Vec<(f64, f64, f64)>,
    /// Where the pulse edges fall: exactly, or as the reference generator rounded them.
    pub timing: EdgeTiming,
    /// Length of the manoeuvre (s).
    pub duration: f64,
}

impl Default for StandardManoeuvre {
    fn default() -> Self {
        StandardManoeuvre::new()
    }
}

/// Slack for the exact edges: t = k dt computed in floating point may land a few ulps short.
const EDGE_EPS: f64 = 1e-9;

impl StandardManoeuvre {
    /// The README's manoeuvre.
    pub fn new() -> StandardManoeuvre {
        use Channel::*;
        use Shape::*;
        let p = |channel, shape, start, unit, amplitude| Pulse {
            channel,
            shape,
            start,
            unit,
            amplitude,
        };
        let mut pulses = vec![
            p(DeSym, ThreeTwoOneOne, 2.0, 0.15, 0.03),
            p(DeSym, Doublet, 5.0, 0.25, 0.04),
            p(DeAsy, ThreeTwoOneOne, 8.0, 0.15, 0.04),
            p(DeAsy, Doublet, 11.0, 0.2, 0.05),
            p(Dr, ThreeTwoOneOne, 14.0, 0.15, 0.06),
            p(Dr, Doublet, 17.0, 0.2, 0.08),
        ];
        for t0 in [20.0, 30.0] {
            pulses.push(p(DeSym, Doublet, t0 + 3.0, 0.25, 0.035));
            pulses.push(p(Dr, Doublet, t0 + 5.5, 0.2, 0.07));
            pulses.push(p(DeAsy, Doublet, t0 + 7.5, 0.2, 0.04));
        }
        // -0.025 rad (nose up) 41-43, +0.025 rad 43-45: a doublet of half 2 s, negative first.
        pulses.push(p(DeSym, Doublet, 41.0, 2.0, -0.025));
        pulses.push(p(Dr, Doublet, 41.8, 0.2, 0.07));
        pulses.push(p(Dr, Doublet, 43.8, 0.2, 0.07));
        pulses.push(p(DeSym, Doublet, 86.0, 0.25, 0.03));
        StandardManoeuvre {
            pulses,
            throttle: vec![
                (20.0, 30.0, ThrottleSetting::Fixed(0.8)),
                (30.0, 40.0, ThrottleSetting::Fixed(0.15)),
                (
                    45.0,
                    75.0,
                    ThrottleSetting::Sine {
                        amplitude: 0.13,
                        period: 15.0,
                    },
                ),
            ],
            multisine: Multisine::interleaved(45.0, 30.0, 1.0, (6, 90, 3), [0.035, 0.035, 0.06]),
            bank: vec![
                (76.0, 79.0, 15f64.to_radians()),
                (79.0, 82.0, -15f64.to_radians()),
            ],
            timing: EdgeTiming::Exact,
            duration: 90.0,
        }
    }

    /// The same manoeuvre with the reference generator's edge rounding.
    pub fn with_timing(mut self, timing: EdgeTiming) -> StandardManoeuvre {
        self.timing = timing;
        self
    }

    /// Index of the unit-long segment t falls in (negative before the start).
    fn segment(&self, t: f64, start: f64, unit: f64) -> i64 {
        match self.timing {
            EdgeTiming::Exact => ((t - start + EDGE_EPS) / unit).floor() as i64,
            EdgeTiming::Reference => ((t - start) / unit).floor() as i64,
        }
    }

    /// Whether t is in [a, b).
    fn within(t: f64, a: f64, b: f64) -> bool {
        t + EDGE_EPS >= a && t + EDGE_EPS < b
    }

    /// The pulse inputs (de_sym, de_asy, dr) at t.
    pub fn pulses_at(&self, t: f64) -> [f64; 3] {
        let mut out = [0.0; 3];
        for p in &self.pulses {
            let k = self.segment(t, p.start, p.unit);
            let signs = p.shape.signs();
            if k >= 0 && (k as usize) < signs.len() {
                let i = match p.channel {
                    Channel::DeSym => 0,
                    Channel::DeAsy => 1,
                    Channel::Dr => 2,
                };
                out[i] += signs[k as usize] * p.amplitude;
            }
        }
        out
    }

    /// Everything the manoeuvre asks for at t, with trim throttle `thr_trim`.
    pub fn at(&self, t: f64, thr_trim: f64) -> ManoeuvreInput {
        let [a, b, c] = self.pulses_at(t);
        let [ma, mb, mc] = self.multisine.at(t);
        let mut thr = thr_trim;
        for &(t0, t1, s) in &self.throttle {
            if Self::within(t, t0, t1) {
                thr = match s {
                    ThrottleSetting::Fixed(v) => v,
                    ThrottleSetting::Sine { amplitude, period } => {
                        thr_trim + amplitude * (2.0 * PI * (t - t0) / period).sin()
                    }
                };
            }
        }
        let phi_ref = self
            .bank
            .iter()
            .filter(|&&(t0, t1, _)| Self::within(t, t0, t1))
            .map(|b| b.2)
            .sum();
        ManoeuvreInput {
            de_sym: a + ma,
            de_asy: b + mb,
            dr: c + mc,
            thr,
            phi_ref,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_and_edges() {
        let m = StandardManoeuvre::new();
        let at = |t: f64| m.at(t, 0.3);
        assert_eq!(at(1.99).de_sym, 0.0);
        assert_eq!(at(2.0).de_sym, 0.03);
        assert_eq!(at(2.44).de_sym, 0.03);
        assert_eq!(at(245.0 * 0.01).de_sym, -0.03);
        assert_eq!(at(2.75).de_sym, 0.03);
        assert_eq!(at(2.9).de_sym, -0.03);
        assert_eq!(at(3.05).de_sym, 0.0);
        // 17.2 s: exact edge; the reference rounding puts it one frame late.
        assert_eq!(at(1720.0 * 0.01).dr, -0.08);
        let r = m.clone().with_timing(EdgeTiming::Reference);
        assert_eq!(r.at(1720.0 * 0.01, 0.3).dr, 0.08);
        assert_eq!(r.at(1721.0 * 0.01, 0.3).dr, -0.08);
        assert_eq!(at(41.0).de_sym, -0.025);
        assert_eq!(at(43.0).de_sym, 0.025);
        assert_eq!(at(45.0).de_sym, 0.0);
        assert_eq!(at(25.0).thr, 0.8);
        assert_eq!(at(35.0).thr, 0.15);
        assert_eq!(at(40.0).thr, 0.3);
        assert!((at(48.75).thr - 0.43).abs() < 1e-12);
        assert_eq!(at(77.0).phi_ref, 15f64.to_radians());
        assert_eq!(at(80.0).phi_ref, -15f64.to_radians());
        assert_eq!(at(82.0).phi_ref, 0.0);
        assert_eq!(at(86.1).de_sym, 0.03);
    }

    #[test]
    fn multisine_harmonics_phases_and_peaks() {
        let m = StandardManoeuvre::new().multisine;
        assert_eq!(m.harmonics[0], (6..=87).step_by(9).collect::<Vec<_>>());
        assert_eq!(m.harmonics[1], (9..=90).step_by(9).collect::<Vec<_>>());
        assert_eq!(m.harmonics[2], (12..=84).step_by(9).collect::<Vec<_>>());
        // Amplitudes recovered from the reference clean.csv by least squares.
        for (a, r) in m
            .amplitudes
            .iter()
            .zip([0.008142184, 0.008292023, 0.014309203])
        {
            assert!((a - r).abs() < 5e-8, "{a} vs {r}");
        }
        for i in 0..3 {
            let peak = (0..300_000)
                .map(|k| m.untapered(i, 45.0 + k as f64 * 1e-4).abs())
                .fold(0.0, f64::max);
            assert!(peak <= m.peaks[i] * (1.0 + 1e-12) && peak > m.peaks[i] * (1.0 - 1e-5));
        }
        assert_eq!(m.at(45.0), [0.0; 3]);
        assert_eq!(m.at(75.0), [0.0; 3]);
        // Inputs orthogonal over the period.
        let n = 30_000;
        let dot: f64 = (0..n)
            .map(|k| {
                let t = 45.0 + k as f64 * 1e-3;
                m.untapered(0, t) * m.untapered(2, t)
            })
            .sum::<f64>()
            / n as f64;
        assert!(dot.abs() < 1e-12, "{dot}");
    }
}
