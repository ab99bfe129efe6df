//! Statistics of least-squares residuals: the block length of the batch-means covariance from
//! the residual autocorrelation (the block rule on a lag grid), and the batch-means middle
//! matrix (Klein & Morelli eq. 5.87).

use crate::numerics::lstsq::{lag_products, middle_from_scores, unit_scores, CHUNK};
use nalgebra::DMatrix;

/// Lags the joint passes test in their second pass (see [`block_rule`]); longer correlation
/// is tested on materialized residuals.
pub(crate) const LOOK: usize = 64;

/// Records shorter than this many samples are short: too few batches for batch means to
/// estimate the coloured-residual covariance well, so it is formed from the residual
/// autocorrelation over every lag ([`crate::numerics::lstsq::autocorrelation_middle`]).
pub(crate) const SHORT_RECORD: usize = 6400;

/// Batch-means blocks are a whole number of units of this many samples (16 for records of
/// [`SHORT_RECORD`] samples or more, else 1): the joint passes keep the scores X^T r of every
/// unit block and add them up for the block length the residuals ask for.
pub(crate) fn block_unit(n: usize) -> usize {
    if n >= SHORT_RECORD {
        16
    } else {
        1
    }
}

/// The lags at which [`block_rule`] tests the residual autocorrelation, ascending, up to
/// `max`: every lag to 8, then four evenly spaced per octave (2^m + j 2^(m-2), j = 1..4: the
/// powers of two among them).
pub(crate) fn lag_grid(max: usize) -> Vec<usize> {
    let mut v: Vec<usize> = (1..=8.min(max)).collect();
    'octaves: for m in 3..usize::BITS - 2 {
        for j in 1..=4 {
            let k = (1usize << m) + j * (1usize << (m - 2));
            if k > max {
                break 'octaves;
            }
            v.push(k);
        }
    }
    v
}

/// Block length for the batch-means covariance from the residual autocorrelation rho at the
/// lags of [`lag_grid`] (ascending, from the first). The first power of two where rho falls
/// into its white-noise band 2/sqrt(n) brackets the decorrelation lag with the power below;
/// the lag is the first grid lag of that octave in the band (the power itself if none is).
/// The block is four times the lag (one sample if rho(1) is already in the band), rounded up
/// to the [`block_unit`], at most n/20 (rounded down to the unit). None when no power of two
/// given is in the band and `complete` is false (the rest of the grid is still to be tested).
pub(crate) fn block_rule(n: usize, rho: &[(usize, f64)], complete: bool) -> Option<usize> {
    if n < 40 {
        return Some(1);
    }
    let unit = block_unit(n);
    let band = 2.0 / (n as f64).sqrt();
    let top = (n / 20 / unit * unit).max(unit);
    let round = |b: usize| (b.div_ceil(unit) * unit).clamp(unit, top);
    let hi = rho
        .iter()
        .find(|(k, r)| k.is_power_of_two() && *r < band)
        .map(|(k, _)| *k);
    match hi {
        None => complete.then_some(top),
        Some(1) => Some(round(1)),
        Some(hi) => {
            let lag = rho
                .iter()
                .find(|(k, r)| *k > hi / 2 && *k < hi && *r < band)
                .map_or(hi, |(k, _)| *k);
            Some(round(4 * lag))
        }
    }
}

/// [`block_rule`] on stored residuals (`r0` their sum of squares): the lags to `LOOK` in one
/// pass, the rest of the grid in another only if those do not decide.
pub(crate) fn correlation_block(res: &[f64], r0: f64) -> usize {
    let n = res.len();
    if n < 40 || r0 == 0.0 {
        return block_unit(n);
    }
    let near = lag_grid((n / 20).min(LOOK));
    let rho: Vec<(usize, f64)> = near
        .iter()
        .zip(lag_products(res, &near))
        .map(|(&k, v)| (k, v / r0))
        .collect();
    block_from_near(n, rho, r0, || res.into())
}

/// [`block_rule`] from the autocorrelation at the grid lags to `LOOK` (`rho`), and if those do
/// not decide, the rest of the grid on the residuals `res` gives (computed only then; `r0`
/// their sum of squares).
pub(crate) fn block_from_near<'r>(
    n: usize,
    mut rho: Vec<(usize, f64)>,
    r0: f64,
    res: impl FnOnce() -> std::borrow::Cow<'r, [f64]>,
) -> usize {
    let far: Vec<usize> = lag_grid(n / 20).into_iter().filter(|&k| k > LOOK).collect();
    if let Some(b) = block_rule(n, &rho, far.is_empty()) {
        return b;
    }
    let res = res();
    rho.extend(
        far.iter()
            .zip(lag_products(&res, &far))
            .map(|(&k, v)| (k, v / r0)),
    );
    block_rule(n, &rho, true).expect("the whole grid decides")
}

/// Batch-means middle matrix sum_b g_b g_b^T, g_b = sum_{i in block b} x_i v_i: the scores of
/// every unit block (chunks in parallel), then their sums per block, as the joint passes do.
pub(super) fn batch_means(cols: &[&[f64]], res: &[f64], block: usize) -> DMatrix<f64> {
    use rayon::prelude::*;
    let p = cols.len();
    let n = res.len();
    let unit = match block_unit(n) {
        u if block.is_multiple_of(u) => u,
        _ => 1,
    };
    let mut scores = vec![0.0; n.div_ceil(unit) * p];
    scores
        .par_chunks_mut((CHUNK / unit * p).max(1))
        .enumerate()
        .for_each(|(c, out)| {
            let (s, e) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
            let part: Vec<&[f64]> = cols.iter().map(|x| &x[s..e]).collect();
            unit_scores(&part, &res[s..e], unit, out, &mut vec![0.0; p]);
        });
    middle_from_scores(&scores, p, block / unit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::lstsq::dot;

    /// The search of the first version: one sequential pass per lag.
    /// The block rule evaluated the plain way: doubling, then every lag of the octave found.
    fn correlation_block_reference(res: &[f64]) -> usize {
        let n = res.len();
        let r0: f64 = res.iter().map(|v| v * v).sum();
        let unit = if n >= 6400 { 16 } else { 1 };
        let band = 2.0 / (n as f64).sqrt();
        let cap = n / 20;
        let top = (cap / unit * unit).max(unit);
        let rho = |k: usize| {
            res[..n - k]
                .iter()
                .zip(&res[k..])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / r0
        };
        let round = |b: usize| (b.div_ceil(unit) * unit).clamp(unit, top);
        let mut hi = 1;
        while hi <= cap && rho(hi) >= band {
            hi *= 2;
        }
        if hi > cap {
            return top;
        }
        if hi == 1 {
            return round(1);
        }
        let grid = lag_grid(cap);
        let lag = grid
            .into_iter()
            .find(|&k| k > hi / 2 && k < hi && rho(k) < band)
            .unwrap_or(hi);
        round(4 * lag)
    }

    #[test]
    fn lag_grid_is_the_documented_one() {
        let g = lag_grid(100_000);
        let start: Vec<usize> = (1..=8)
            .chain([10, 12, 14, 16, 20, 24, 28, 32, 40])
            .collect();
        assert_eq!(&g[..start.len()], &start[..]);
        assert!(g.windows(2).all(|w| w[0] < w[1]));
        // Four per octave above 8, the powers of two among them.
        for m in 4..16 {
            let octave: Vec<usize> = g
                .iter()
                .copied()
                .filter(|&k| k > 1 << (m - 1) && k <= 1 << m)
                .collect();
            assert_eq!(octave.len(), 4, "{octave:?}");
            assert_eq!(*octave.last().unwrap(), 1 << m);
        }
        assert_eq!(lag_grid(13), vec![1, 2, 3, 4, 5, 6, 7, 8, 10, 12]);
        assert_eq!(lag_grid(5), vec![1, 2, 3, 4, 5]);
    }

    #[test]
    fn staged_lag_search_finds_the_same_block() {
        // AR(1) residuals of correlation lengths from none to thousands of samples: the
        // two-stage evaluation (lags to LOOK, then the rest) gives the plain rule's block.
        for (k, &phi) in [0.0, 0.5, 0.9, 0.99, 0.999, 0.9999].iter().enumerate() {
            let n = 200_000;
            let e = crate::ident::smooth::tests_noise(n, 1.0, 40 + k as u64);
            let mut r = vec![0.0; n];
            for i in 1..n {
                r[i] = phi * r[i - 1] + e[i];
            }
            let a = correlation_block(&r, dot(&r, &r));
            let b = correlation_block_reference(&r);
            assert_eq!(a, b, "phi {phi}");
            assert_eq!(a % 16, 0);
            // White residuals: one unit; correlation of ~1/(1 - phi) samples: blocks beyond it
            // (up to the cap n/20).
            if phi == 0.0 {
                assert_eq!(a, 16);
            } else {
                let want = (1.0 / (1.0 - phi)).min((n / 20) as f64) * 0.999;
                assert!(a as f64 >= want, "phi {phi}: block {a}");
            }
        }
    }
}
