//! A tiny deterministic generator (SplitMix64; Steele, Lea & Flood 2014) with normal deviates
//! (Box-Muller): reproducible runs from a seed without a dependency.

/// The SplitMix64 increment (2^64 / golden ratio), also the seed scrambler of [`Rng::new`].
const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// Uniforms per unit interval: 2^53, the doubles' mantissa resolution.
const UNIT_STEPS: f64 = (1u64 << 53) as f64;

/// A SplitMix64 generator with uniform and standard normal deviates.
#[derive(Debug, Clone)]
pub struct Rng {
    state: u64,
    spare: Option<f64>,
}

impl Rng {
    /// A generator seeded with `seed` (scrambled, so that nearby seeds give unrelated streams).
    pub fn new(seed: u64) -> Rng {
        Rng::from_state(seed ^ GOLDEN_GAMMA)
    }

    /// A generator whose SplitMix64 state starts at `state` itself (no scrambling).
    pub fn from_state(state: u64) -> Rng {
        Rng { state, spare: None }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform deviate in [0, 1), from the top 53 bits of [`Rng::next_u64`].
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / UNIT_STEPS
    }

    /// Uniform in (0, 1): the midpoints of the 2^53 cells of [`Rng::uniform`].
    pub fn uniform_open(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / UNIT_STEPS
    }

    /// Standard normal, the cosine deviate of a Box-Muller pair of [`Rng::uniform_open`]
    /// draws (the sine deviate is not used: two uniforms per deviate). The stream the
    /// committed wind-tunnel sweeps were drawn with.
    pub fn normal_cosine(&mut self) -> f64 {
        let (u1, u2) = (self.uniform_open(), self.uniform_open());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    /// Standard normal (Box-Muller, both deviates of a pair used in turn).
    pub fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_deviates_have_unit_variance_and_repeat() {
        let mut r = Rng::new(7);
        let n = 200_000;
        let (mut m, mut v) = (0.0, 0.0);
        for _ in 0..n {
            let x = r.normal();
            m += x;
            v += x * x;
        }
        m /= n as f64;
        v = v / n as f64 - m * m;
        // Standard errors: 1/sqrt(n) = 0.0022 for the mean, sqrt(2/n) = 0.0032 for the variance.
        assert!(m.abs() < 0.01 && (v - 1.0).abs() < 0.015, "{m} {v}");
        assert_eq!(Rng::new(3).next_u64(), Rng::new(3).next_u64());
        assert_ne!(Rng::new(3).next_u64(), Rng::new(4).next_u64());
    }
}
