//! Linear least squares for equation-error identification (Klein & Morelli ch. 5): QR solution
//! (faer), standard errors from the residual variance, corrected for coloured residuals,
//! and prior information as weighted pseudo-observations.
//!
//! [`least_squares`] runs the two passes of [`joint`] (several fits over the same samples at
//! once; a single fit is the case of one); [`moments`] is their first pass, [`solve`] the
//! solution on stored columns that finishes what the passes cannot, [`stats`] the
//! coloured-residual statistics, [`bounded`] the fits with bounds. The kernels are
//! [`crate::numerics::lstsq`].

pub mod bounded;
pub mod joint;
pub mod moments;
pub mod solve;
pub mod stats;

pub use bounded::{bounded_least_squares, Bound, BoundState, BoundedFit};
pub use solve::{residuals, LsFit, Prior};

use nalgebra::DMatrix;

/// Solves min |X theta - y|^2 (X given column-wise), with optional priors, and the statistics.
pub fn least_squares<C: AsRef<[f64]> + Sync>(cols: &[C], y: &[f64], priors: &[Prior]) -> LsFit {
    least_squares_scaled(cols, y, priors, None)
}

/// [`least_squares`] with the priors' weighting residual variance given (`prior_scale`)
/// instead of taken from the fit without priors. Two passes over the samples
/// ([`joint::fit_all`]) where the conditioning allows, else the materialized passes of
/// `solve::least_squares_materialized`.
pub fn least_squares_scaled<C: AsRef<[f64]> + Sync>(
    cols: &[C],
    y: &[f64],
    priors: &[Prior],
    prior_scale: Option<f64>,
) -> LsFit {
    let bases: Vec<&[f64]> = cols.iter().map(|c| c.as_ref()).collect();
    let spec = moments::FitSpec {
        y: 0,
        cols: (0..bases.len()).map(|j| vec![(j, 1)]).collect(),
        priors: priors.to_vec(),
        prior_scale,
    };
    joint::fit_all(&bases, &[y], std::slice::from_ref(&spec))
        .pop()
        .expect("one fit")
}

/// Gram matrix [X y]^T [X y] in one pass over the samples (the first joint pass,
/// `moments::gram_of`): X^T X (p x p), X^T y and y^T y.
pub fn gram<C: AsRef<[f64]> + Sync>(cols: &[C], y: &[f64]) -> (DMatrix<f64>, Vec<f64>, f64) {
    let cols: Vec<&[f64]> = cols.iter().map(|c| c.as_ref()).collect();
    let (xtx, xty, yty, _) = moments::gram_of(&cols, y);
    (xtx, xty, yty)
}

#[cfg(test)]
mod tests {
    use super::solve::solve;
    use super::*;

    #[test]
    fn recovers_a_linear_model_with_honest_sigmas() {
        let n = 2000;
        let x1: Vec<f64> = (0..n).map(|i| (i as f64 * 0.01).sin()).collect();
        let x2: Vec<f64> = (0..n).map(|i| (i as f64 * 0.037).cos()).collect();
        let ones = vec![1.0; n];
        let e = crate::ident::smooth::tests_noise(n, 0.05, 3);
        let y: Vec<f64> = (0..n)
            .map(|i| 0.5 + 2.0 * x1[i] - 1.0 * x2[i] + e[i])
            .collect();
        let f = least_squares(&[ones, x1, x2], &y, &[]);
        for (k, truth) in [0.5, 2.0, -1.0].iter().enumerate() {
            assert!(
                (f.theta[k] - truth).abs() < 3.0 * f.sigma[k],
                "{k}: {} +- {}",
                f.theta[k],
                f.sigma[k]
            );
            assert!(f.sigma[k] < 0.01);
        }
        assert!((f.s2.sqrt() - 0.05).abs() < 0.005);
    }

    #[test]
    fn a_prior_pulls_an_unidentifiable_parameter() {
        // x2 = x1 exactly: the data cannot separate them; a prior on the second fixes it.
        let n = 500;
        let x1: Vec<f64> = (0..n).map(|i| i as f64 / n as f64).collect();
        let y: Vec<f64> = x1
            .iter()
            .map(|x| 3.0 * x + 1e-3 * (x * 97.0).sin())
            .collect();
        let f = least_squares(
            &[x1.clone(), x1.iter().map(|v| v * 1.0000001).collect()],
            &y,
            &[Prior {
                index: 1,
                value: 1.0,
                sigma: 0.01,
            }],
        );
        assert!((f.theta[1] - 1.0).abs() < 0.03, "{:?}", f.theta);
        assert!(
            (f.theta[0] + f.theta[1] - 3.0).abs() < 1e-3,
            "{:?}",
            f.theta
        );
    }
    #[test]
    fn a_bound_holds_a_violating_parameter_and_refits_the_rest() {
        // y = 0.2 + 1.5 x1 + 0.4 x2 + noise, x2 correlated with x1; bound theta_2 <= 0.
        let n = 3000;
        let e = crate::ident::smooth::tests_noise(n, 0.05, 5);
        let z = crate::ident::smooth::tests_noise(n, 1.0, 6);
        let x1: Vec<f64> = (0..n).map(|i| (i as f64 * 0.011).sin()).collect();
        let x2: Vec<f64> = (0..n).map(|i| 0.6 * x1[i] + 0.8 * z[i]).collect();
        let x3: Vec<f64> = (0..n).map(|i| (i as f64 * 0.023).cos()).collect();
        let ones = vec![1.0; n];
        let y: Vec<f64> = (0..n)
            .map(|i| 0.2 + 1.5 * x1[i] + 0.4 * x2[i] - 0.7 * x3[i] + e[i])
            .collect();
        let cols = vec![ones.clone(), x1.clone(), x2.clone(), x3.clone()];
        let bounds = [
            Bound {
                index: 2,
                lo: f64::NEG_INFINITY,
                hi: 0.0,
            },
            // Inactive: x3's coefficient stays free.
            Bound {
                index: 3,
                lo: -5.0,
                hi: 5.0,
            },
        ];
        let b = bounded_least_squares(&cols, &y, &[], &bounds).unwrap();
        assert!(
            b.unconstrained.theta[2] > 0.3,
            "{:?}",
            b.unconstrained.theta
        );
        assert_eq!(
            b.state,
            vec![
                BoundState::Free,
                BoundState::Free,
                BoundState::Upper,
                BoundState::Free
            ]
        );
        assert_eq!(b.fit.theta[2], 0.0);
        // Analytic: theta_2 fixed at 0, the rest by least squares on the remaining columns.
        let exact = least_squares(&[ones.clone(), x1.clone(), x3.clone()], &y, &[]);
        for (k, j) in [0, 1, 3].iter().enumerate() {
            let (a, b_) = (b.fit.theta[*j], exact.theta[k]);
            assert!(
                (a - b_).abs() < 1e-10 * (1.0 + b_.abs()),
                "{j}: {a} vs {b_}"
            );
            assert!((b.fit.sigma[*j] - exact.sigma[k]).abs() < 1e-9 * exact.sigma[k]);
        }
        // x1 absorbs what x2 was not allowed to carry: 1.5 + 0.4 * 0.6.
        assert!((b.fit.theta[1] - 1.74).abs() < 0.05, "{}", b.fit.theta[1]);
        // The held parameter reports its unconstrained sigma and no covariance.
        assert_eq!(b.fit.sigma[2], b.unconstrained.sigma[2]);
        assert_eq!(b.fit.cov[(1, 2)], 0.0);
        assert!((b.fit.r2 - exact.r2).abs() < 1e-12);
        // A bound at the unconstrained side changes nothing.
        let loose = bounded_least_squares(
            &cols,
            &y,
            &[],
            &[Bound {
                index: 2,
                lo: 0.0,
                hi: f64::INFINITY,
            }],
        )
        .unwrap();
        assert_eq!(loose.state, vec![BoundState::Free; 4]);
        assert_eq!(loose.fit.theta, loose.unconstrained.theta);
    }

    #[test]
    fn bounds_with_priors_match_the_fixed_parameter_solution() {
        // Two bounds active at once, and a prior on a free parameter: the bounded solution is
        // the prior-weighted least squares of the free parameters with the held ones fixed.
        let n = 2000;
        let e = crate::ident::smooth::tests_noise(n, 0.02, 8);
        let x1: Vec<f64> = (0..n).map(|i| (i as f64 * 0.007).sin()).collect();
        let x2: Vec<f64> = (0..n).map(|i| (i as f64 * 0.019).cos()).collect();
        let x3: Vec<f64> = (0..n).map(|i| x1[i] * x2[i]).collect();
        let y: Vec<f64> = (0..n)
            .map(|i| 1.0 * x1[i] - 2.0 * x2[i] + 0.5 * x3[i] + e[i])
            .collect();
        let cols = vec![x1.clone(), x2.clone(), x3.clone()];
        let priors = [Prior {
            index: 2,
            value: 0.45,
            sigma: 0.01,
        }];
        let bounds = [
            Bound {
                index: 0,
                lo: f64::NEG_INFINITY,
                hi: 0.8,
            },
            Bound {
                index: 1,
                lo: -1.5,
                hi: f64::INFINITY,
            },
        ];
        let b = bounded_least_squares(&cols, &y, &priors, &bounds).unwrap();
        assert_eq!(
            b.state,
            vec![BoundState::Upper, BoundState::Lower, BoundState::Free]
        );
        assert_eq!((b.fit.theta[0], b.fit.theta[1]), (0.8, -1.5));
        let y_adj: Vec<f64> = (0..n).map(|i| y[i] - 0.8 * x1[i] + 1.5 * x2[i]).collect();
        // The prior's weight is set by the residual variance of the full unconstrained fit.
        let w2 = b.unconstrained.prior_scale / (0.01 * 0.01);
        let sxx: f64 = x3.iter().map(|v| v * v).sum();
        let sxy: f64 = x3.iter().zip(&y_adj).map(|(a, b)| a * b).sum();
        let expect = (sxy + w2 * 0.45) / (sxx + w2);
        assert!(
            (b.fit.theta[2] - expect).abs() < 1e-10,
            "{} vs {expect}",
            b.fit.theta[2]
        );
    }
    #[test]
    fn normal_equations_agree_with_qr() {
        // Well conditioned (direct Cholesky), and a cubic in a narrow alpha range (refined):
        // theta, sigmas and residuals as the QR solution gives them.
        let n = 50_000;
        let e = crate::ident::smooth::tests_noise(n, 0.01, 77);
        let a: Vec<f64> = (0..n)
            .map(|i| 0.15 + 0.05 * (i as f64 * 0.0007).sin())
            .collect();
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.0031).cos()).collect();
        let ones = vec![1.0; n];
        let a2: Vec<f64> = a.iter().map(|x| x * x).collect();
        let a3: Vec<f64> = a.iter().map(|x| x * x * x).collect();
        for cols in [
            vec![ones.clone(), a.clone(), b.clone()],
            vec![ones.clone(), a.clone(), a2.clone(), a3.clone(), b.clone()],
            vec![
                ones.clone(),
                a.clone(),
                a2.clone(),
                a3.clone(),
                a.iter().map(|x| x.powi(4)).collect(),
                b.clone(),
            ],
        ] {
            let y: Vec<f64> = (0..n)
                .map(|i| 0.1 - 0.8 * a[i] + 3.0 * a2[i] - 20.0 * a3[i] + 0.4 * b[i] + e[i])
                .collect();
            let priors = [Prior {
                index: 1,
                value: -0.7,
                sigma: 0.5,
            }];
            for pr in [&[][..], &priors[..]] {
                let f = least_squares(&cols, &y, pr);
                let refs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
                let (t0, _) = solve(&refs, &y, &[], 0.0);
                let res0 = residuals(&cols, &y, &t0);
                let s0 = res0.iter().map(|v| v * v).sum::<f64>() / (n - cols.len()) as f64;
                let (tq, rq) = if pr.is_empty() {
                    (t0, solve(&refs, &y, &[], 0.0).1)
                } else {
                    solve(&refs, &y, pr, s0.sqrt())
                };
                let rinv = rq.try_inverse().unwrap();
                let dq = &rinv * rinv.transpose();
                println!("condition {:.3e}", f.condition);
                for j in 0..cols.len() {
                    let scale = dq[(j, j)].sqrt() * 1e-6;
                    assert!(
                        (f.theta[j] - tq[j]).abs() < scale.max(1e-12),
                        "cond {:.1e}, theta {j}: {} vs {}",
                        f.condition,
                        f.theta[j],
                        tq[j]
                    );
                    let white = (dq[(j, j)] * f.s2).sqrt();
                    assert!((f.sigma_white[j] - white).abs() < 1e-7 * white);
                }
            }
        }
    }
}
