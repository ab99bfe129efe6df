//! Several least-squares fits over the same samples in two passes over them (equation error's
//! six coefficients at once; a single fit is the case of one).
//!
//! Each fit's columns are products of powers of shared base columns (the regressors of
//! [`crate::ident::data::Prepared`]), evaluated block by block where they are used instead of stored.
//! The first pass forms every fit's Gram matrix [X y]^T [X y]; the fits are solved from it by
//! the normal equations (Klein & Morelli eq. 5.8) where their column-scaled condition number
//! allows (see `COND_DIRECT` in [`super::solve`]). The second pass rebuilds each fit's
//! residuals a chunk at a time and reduces them on the spot to what the statistics need: the
//! residual sum of squares, X^T r (one step of iterative refinement where the conditioning
//! asks for it), the residual autocorrelation at the lags of the block rule, and the scores
//! X^T r of every unit block of samples, from which the batch-means middle matrix of the
//! coloured-residual covariance (K&M eq. 5.87) follows for any block length. Fits whose
//! conditioning needs more (QR, two refinement steps), or whose residual correlation outlasts
//! the lags of the second pass, are finished on materialized columns by
//! `super::solve::least_squares_materialized`, which applies the same rules.

use super::moments::{columns, eval_col, first_pass, FitSpec, Moments, BUF, SUB};
use super::solve::{least_squares_materialized, residuals, LsFit, COND_DIRECT};
use super::stats::{block_from_near, block_unit, lag_grid, LOOK, SHORT_RECORD};
use crate::numerics::lstsq::{
    add_vec, dot, lag_dots, middle_from_scores, residual_into, scaled_condition, unit_scores, CHUNK,
};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// A fit solved from its normal equations, waiting for its residual statistics.
struct Solved {
    theta: Vec<f64>,
    /// Column norms (the scaling of the normal equations).
    d: Vec<f64>,
    /// Cholesky factor of the scaled, prior-augmented normal matrix.
    chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    /// Prior weights and values per parameter (zero weight: no prior).
    w2: Vec<f64>,
    v: Vec<f64>,
    s2_0: f64,
    condition: f64,
    /// X^T X (unscaled).
    xtx: DMatrix<f64>,
    tss: f64,
}

/// Solves one fit from its moments, or None where the conditioning asks for more than one
/// refinement step, or the factorization fails, or the priors' weighting residual variance
/// cannot be had from the moments without cancellation.
fn solve(spec: &FitSpec, mo: &Moments, n: usize) -> Option<Solved> {
    let p = spec.cols.len();
    let (xtx, xty, yty) = mo.split(p);
    let d: Vec<f64> = (0..p)
        .map(|j| xtx[(j, j)].sqrt().max(f64::MIN_POSITIVE))
        .collect();
    let gs = DMatrix::from_fn(p, p, |a, b| xtx[(a, b)] / (d[a] * d[b]));
    let condition = scaled_condition(&gs);
    // One closed-form refinement step at most (see `finish`); beyond, materialized passes.
    if condition.is_nan() || condition >= 1e5 {
        return None;
    }
    let dof = (n.saturating_sub(p)).max(1) as f64;
    let rhs0 = DVector::from_fn(p, |j, _| xty[j] / d[j]);
    let chol0 = gs.clone().cholesky()?;
    let unscale = |z: &DVector<f64>| (0..p).map(|j| z[j] / d[j]).collect::<Vec<f64>>();
    let s2_0 = match spec.prior_scale {
        Some(s) if !spec.priors.is_empty() => s,
        _ if spec.priors.is_empty() => 0.0,
        _ => {
            // rss = y^T y - 2 theta^T X^T y + theta^T X^T X theta at the fit without priors;
            // trusted only while it keeps eight digits of y^T y.
            let t0 = unscale(&chol0.solve(&rhs0));
            let xt = &xtx * DVector::from_column_slice(&t0);
            let rss0 = yty - 2.0 * (0..p).map(|j| t0[j] * xty[j]).sum::<f64>()
                + (0..p).map(|j| t0[j] * xt[j]).sum::<f64>();
            if rss0.is_nan() || rss0 <= 1e-8 * yty {
                return None;
            }
            rss0 / dof
        }
    };
    let mut a = gs;
    let mut rhs = rhs0;
    let (mut w2, mut v) = (vec![0.0; p], vec![0.0; p]);
    for pr in &spec.priors {
        let wt = s2_0 / (pr.sigma * pr.sigma);
        w2[pr.index] += wt;
        v[pr.index] = pr.value;
        a[(pr.index, pr.index)] += wt / (d[pr.index] * d[pr.index]);
        rhs[pr.index] += wt * pr.value / d[pr.index];
    }
    let chol = if spec.priors.is_empty() {
        chol0
    } else {
        a.cholesky()?
    };
    let theta = unscale(&chol.solve(&rhs));
    if theta.iter().any(|t| !t.is_finite()) {
        return None;
    }
    Some(Solved {
        theta,
        d,
        chol,
        w2,
        v,
        s2_0,
        condition,
        xtx,
        tss: mo.tss(n),
    })
}

/// What the second pass gives one fit: sum r^2, X^T r, and sum_i r_i r_i+k at the lags.
struct ResidualSums {
    rss: f64,
    xtr: Vec<f64>,
    lags: Vec<f64>,
}

/// Second pass: residuals chunk by chunk (and `LOOK` samples beyond, for the lags), reduced to
/// [`ResidualSums`] and to the scores of every unit block, written into `scores` (per fit,
/// unit block after unit block, p values each).
#[allow(clippy::too_many_arguments)]
fn second_pass(
    bases: &[&[f64]],
    ys: &[&[f64]],
    specs: &[&FitSpec],
    solved: &[&Solved],
    lags: &[usize],
    unit: usize,
    n: usize,
    scores: &mut [Vec<f64>],
) -> Vec<ResidualSums> {
    let nc = n.div_ceil(CHUNK);
    // Each chunk's part of every fit's scores.
    let mut groups: Vec<Vec<&mut [f64]>> = (0..nc).map(|_| Vec::new()).collect();
    for (sc, spec) in scores.iter_mut().zip(specs) {
        let per = CHUNK / unit * spec.cols.len();
        for (g, part) in groups.iter_mut().zip(sc.chunks_mut(per.max(1))) {
            g.push(part);
        }
    }
    let per_chunk = |(c, mut parts): (usize, Vec<&mut [f64]>)| -> Vec<Vec<f64>> {
        let (s, e) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
        let e2 = (e + LOOK).min(n);
        let len = e2 - s;
        // Per fit: sum r^2, X^T r, then the lag products.
        let mut acc: Vec<Vec<f64>> = specs
            .iter()
            .map(|sp| vec![0.0; 1 + sp.cols.len() + lags.len()])
            .collect();
        BUF.with(|b| {
            let (buf, res) = &mut *b.borrow_mut();
            let most = specs.iter().map(|sp| sp.cols.len()).max().unwrap_or(0);
            buf.resize(most.max(1) * SUB, 0.0);
            // One residual series per fit, over the chunk and LOOK samples beyond.
            res.resize(len * specs.len(), 0.0);
            let mut a = s;
            while a < e2 {
                let m = SUB.min(e2 - a);
                let inside = m.min(e.saturating_sub(a));
                for (f, (spec, sol)) in specs.iter().zip(solved).enumerate() {
                    let p = spec.cols.len();
                    let cols = columns(spec, bases, a, m, buf);
                    let r = &mut res[f * len + a - s..f * len + a - s + m];
                    residual_into(&ys[spec.y][a..a + m], &cols, &sol.theta, r);
                    // Rows of this chunk: the scores of each unit block, and sum r^2.
                    if inside > 0 {
                        let r = &r[..inside];
                        let acc = &mut acc[f];
                        acc[0] += dot(r, r);
                        let first = (a - s) / unit;
                        let out = &mut parts[f][first * p..(first + inside.div_ceil(unit)) * p];
                        unit_scores(&cols, r, unit, out, &mut acc[1..1 + p]);
                    }
                }
                a += m;
            }
            for (f, spec) in specs.iter().enumerate() {
                let p = spec.cols.len();
                let res = &res[f * len..(f + 1) * len];
                let ms: Vec<usize> = lags
                    .iter()
                    .map(|&k| e.min(n.saturating_sub(k)).saturating_sub(s))
                    .collect();
                lag_dots(res, lags, &ms, &mut acc[f][1 + p..]);
            }
        });
        acc
    };
    let parts: Vec<Vec<Vec<f64>>> = groups.into_par_iter().enumerate().map(per_chunk).collect();
    (0..specs.len())
        .map(|f| {
            let p = specs[f].cols.len();
            let acc = parts
                .iter()
                .map(|c| c[f].clone())
                .fold(vec![0.0; 1 + p + lags.len()], add_vec);
            ResidualSums {
                rss: acc[0],
                xtr: acc[1..1 + p].to_vec(),
                lags: acc[1 + p..].to_vec(),
            }
        })
        .collect()
}

/// The columns of `spec` over all samples (for the materialized finish).
fn materialize(spec: &FitSpec, bases: &[&[f64]], n: usize) -> Vec<Vec<f64>> {
    spec.cols
        .iter()
        .map(|f| {
            let mut c = vec![0.0; n];
            c.par_chunks_mut(CHUNK)
                .enumerate()
                .for_each(|(k, out)| eval_col(f, bases, k * CHUNK, out));
            c
        })
        .collect()
}

/// The fits of `specs` over the samples of `bases` and `ys` (the columns the fits use all of
/// one length; unused ones may be empty).
pub fn fit_all(bases: &[&[f64]], ys: &[&[f64]], specs: &[FitSpec]) -> Vec<LsFit> {
    let n = specs.first().map_or(0, |s| ys[s.y].len());
    assert!(
        specs
            .iter()
            .all(|s| ys[s.y].len() == n
                && s.cols.iter().flatten().all(|(b, _)| bases[*b].len() == n)),
        "the columns the fits use are of one length"
    );
    let finish_materialized = |spec: &FitSpec| {
        let cols = materialize(spec, bases, n);
        least_squares_materialized(&cols, ys[spec.y], &spec.priors, spec.prior_scale)
    };
    let mut out: Vec<Option<LsFit>> = vec![None; specs.len()];
    // Fits without columns, and short records (whose coloured-residual covariance is formed
    // from the whole residual autocorrelation), go the materialized way.
    let joint: Vec<usize> = (0..specs.len())
        .filter(|&f| !specs[f].cols.is_empty() && n >= SHORT_RECORD)
        .collect();
    let js: Vec<&FitSpec> = joint.iter().map(|&f| &specs[f]).collect();
    let moments = first_pass(bases, ys, &js, n);
    let solved: Vec<Option<Solved>> = js
        .iter()
        .zip(&moments)
        .map(|(s, m)| solve(s, m, n))
        .collect();
    let live: Vec<usize> = (0..js.len()).filter(|&i| solved[i].is_some()).collect();
    let unit = block_unit(n);
    let cap = n / 20;
    let lags = lag_grid(cap.min(LOOK));
    let ls: Vec<&FitSpec> = live.iter().map(|&i| js[i]).collect();
    let lsol: Vec<&Solved> = live
        .iter()
        .map(|&i| solved[i].as_ref().expect("live fits are solved"))
        .collect();
    let mut scores: Vec<Vec<f64>> = ls
        .iter()
        .map(|s| vec![0.0; n.div_ceil(unit) * s.cols.len()])
        .collect();
    let sums = second_pass(bases, ys, &ls, &lsol, &lags, unit, n, &mut scores);
    // The fits' statistics are independent (batch means, covariance): in parallel.
    let finished: Vec<LsFit> = (0..live.len())
        .into_par_iter()
        .map(|k| {
            finish(
                ls[k], lsol[k], &sums[k], &scores[k], &lags, unit, bases, ys, n,
            )
        })
        .collect();
    for (&i, fit) in live.iter().zip(finished) {
        out[joint[i]] = Some(fit);
    }
    for (f, o) in out.iter_mut().enumerate() {
        if o.is_none() {
            *o = Some(finish_materialized(&specs[f]));
        }
    }
    out.into_iter()
        .map(|o| o.expect("every fit finished"))
        .collect()
}

/// Statistics of a solved fit from its residual sums and scores.
#[allow(clippy::too_many_arguments)]
fn finish(
    spec: &FitSpec,
    sol: &Solved,
    sums: &ResidualSums,
    scores: &[f64],
    lags: &[usize],
    unit: usize,
    bases: &[&[f64]],
    ys: &[&[f64]],
    n: usize,
) -> LsFit {
    let p = spec.cols.len();
    let d = &sol.d;
    let mut theta = sol.theta.clone();
    let mut rss = sums.rss;
    if sol.condition >= COND_DIRECT {
        // One refinement step from the gradient of the (prior-augmented) objective at theta,
        // X^T r + W (prior - theta); the data part of the objective at the new theta,
        // |r - X delta|^2 = r^T r - 2 delta^T X^T r + delta^T X^T X delta, in closed form.
        // (The scores and lags keep the residuals before the step, which differ by X delta,
        // of relative size cond^2 eps: nothing at the precision of a standard error.)
        let grad = DVector::from_fn(p, |j, _| {
            (sums.xtr[j] + sol.w2[j] * (sol.v[j] - theta[j])) / d[j]
        });
        let z = sol.chol.solve(&grad);
        let delta: Vec<f64> = (0..p).map(|j| z[j] / d[j]).collect();
        let dv = DVector::from_column_slice(&delta);
        let gd = &sol.xtx * &dv;
        rss += -2.0 * (0..p).map(|j| delta[j] * sums.xtr[j]).sum::<f64>() + dv.dot(&gd);
        rss = rss.max(0.0);
        for (t, dl) in theta.iter_mut().zip(&delta) {
            *t += dl;
        }
    }
    // Block of the batch means: from the lags of the pass, or (correlation longer than they
    // reach) the rest of the grid on the materialized residuals.
    let r0 = sums.rss;
    let block = if r0 > 0.0 {
        let rho: Vec<(usize, f64)> = lags
            .iter()
            .zip(&sums.lags)
            .map(|(&k, v)| (k, v / r0))
            .collect();
        block_from_near(n, rho, r0, || {
            residuals(&materialize(spec, bases, n), ys[spec.y], &sol.theta).into()
        })
    } else {
        unit
    };
    let mut m = middle_from_scores(scores, p, block / unit);
    for pr in &spec.priors {
        m[(pr.index, pr.index)] += sol.s2_0 * sol.s2_0 / (pr.sigma * pr.sigma);
    }
    let ai = sol.chol.inverse();
    let dinv = DMatrix::from_fn(p, p, |r, c| ai[(r, c)] / (d[r] * d[c]));
    let dof = (n.saturating_sub(p)).max(1) as f64;
    let s2 = rss / dof;
    let cov = &dinv * m * &dinv;
    LsFit {
        sigma: (0..p).map(|i| cov[(i, i)].max(0.0).sqrt()).collect(),
        sigma_white: (0..p).map(|i| (dinv[(i, i)] * s2).sqrt()).collect(),
        theta,
        cov,
        rss,
        s2,
        r2: if sol.tss > 0.0 {
            1.0 - rss / sol.tss
        } else {
            1.0
        },
        n,
        condition: sol.condition,
        block,
        prior_scale: if spec.priors.is_empty() {
            0.0
        } else {
            sol.s2_0
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ident::regression::moments::Factors;
    use crate::ident::regression::Prior;

    /// AR(1) noise of coefficient phi.
    fn ar1(n: usize, phi: f64, sigma: f64, seed: u64) -> Vec<f64> {
        let e = crate::ident::smooth::tests_noise(n, sigma, seed);
        let mut r = vec![0.0; n];
        for i in 1..n {
            r[i] = phi * r[i - 1] + e[i];
        }
        r
    }

    #[test]
    fn joint_passes_agree_with_the_materialized_fits() {
        // Three fits over shared bases with powers and a constant, in one call: well
        // conditioned (direct), a cubic in a narrow range (one refinement step) and a quintic
        // (materialized); residuals white, correlated, and correlated beyond the lags of the
        // second pass; with and without a prior.
        let n = 120_000;
        let a: Vec<f64> = (0..n)
            .map(|i| 0.15 + 0.05 * (i as f64 * 0.0007).sin())
            .collect();
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.0031).cos()).collect();
        let c: Vec<f64> = (0..n).map(|i| (i as f64 * 0.011).sin()).collect();
        let bases: Vec<&[f64]> = vec![&a, &b, &c];
        let noises = [(0.0, 1), (0.8, 2), (0.9995, 3)];
        let ys: Vec<Vec<f64>> = noises
            .iter()
            .map(|&(phi, seed)| {
                let e = ar1(n, phi, 0.01, seed);
                (0..n)
                    .map(|i| 0.1 - 0.8 * a[i] + 3.0 * a[i] * a[i] + 0.4 * b[i] - c[i] * b[i] + e[i])
                    .collect()
            })
            .collect();
        let yr: Vec<&[f64]> = ys.iter().map(|y| y.as_slice()).collect();
        let designs: Vec<Vec<Factors>> = vec![
            vec![vec![], vec![(0, 1)], vec![(1, 1)], vec![(1, 1), (2, 1)]],
            vec![
                vec![],
                vec![(0, 1)],
                vec![(0, 2)],
                vec![(0, 3)],
                vec![(1, 1)],
                vec![(1, 1), (2, 1)],
            ],
            vec![
                vec![],
                vec![(0, 1)],
                vec![(0, 2)],
                vec![(0, 3)],
                vec![(0, 4)],
                vec![(0, 5)],
                vec![(1, 1)],
                vec![(1, 1), (2, 1)],
            ],
        ];
        let mut specs = Vec::new();
        for cols in &designs {
            for y in 0..3 {
                for priors in [
                    vec![],
                    vec![Prior {
                        index: 1,
                        value: -0.7,
                        sigma: 0.5,
                    }],
                ] {
                    specs.push(FitSpec {
                        y,
                        cols: cols.clone(),
                        priors,
                        prior_scale: None,
                    });
                }
            }
        }
        let fits = fit_all(&bases, &yr, &specs);
        let mut seen = [false; 3];
        for (spec, f) in specs.iter().zip(&fits) {
            let cols = materialize(spec, &bases, n);
            let g = least_squares_materialized(&cols, yr[spec.y], &spec.priors, None);
            let tag = format!(
                "p {} y {} priors {} cond {:.2e}",
                spec.cols.len(),
                spec.y,
                spec.priors.len(),
                f.condition
            );
            seen[(f.condition >= COND_DIRECT) as usize + (f.condition >= 1e5) as usize] = true;
            assert_eq!(f.block, g.block, "{tag}");
            for j in 0..spec.cols.len() {
                assert!(
                    (f.theta[j] - g.theta[j]).abs() < 1e-6 * g.sigma_white[j],
                    "{tag} theta {j}: {} vs {}",
                    f.theta[j],
                    g.theta[j]
                );
                assert!(
                    (f.sigma[j] - g.sigma[j]).abs() < 1e-6 * g.sigma[j],
                    "{tag} sigma {j}"
                );
                assert!((f.sigma_white[j] - g.sigma_white[j]).abs() < 1e-6 * g.sigma_white[j]);
            }
            assert!(
                (f.rss - g.rss).abs() < 1e-9 * g.rss,
                "{tag}: {} vs {}",
                f.rss,
                g.rss
            );
            assert!((f.r2 - g.r2).abs() < 1e-12);
            assert!((f.prior_scale - g.prior_scale).abs() < 1e-9 * g.prior_scale.max(1e-300));
        }
        // Each solver route was taken.
        assert_eq!(seen, [true; 3], "direct, refined, materialized");
        // White, short and long correlation: blocks of one unit, longer, and beyond 4 LOOK.
        let blocks: Vec<usize> = fits[6..12].iter().step_by(2).map(|f| f.block).collect();
        assert_eq!(blocks[0], 16, "{blocks:?}");
        assert!(blocks[1] > 16 && blocks[1] <= 4 * LOOK, "{blocks:?}");
        assert!(blocks[2] > 4 * LOOK, "{blocks:?}");
    }
}
