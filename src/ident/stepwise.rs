//! Stepwise regression (Klein & Morelli, "Aircraft System Identification", ch. 5.4): choosing a
//! model's terms from a candidate set.
//!
//! Starting from the forced columns, each step
//! 1. **enters** the candidate with the largest partial F, F = (theta_j / sigma_j)^2 in the fit
//!    with that candidate added, if F >= F-to-enter and the entry lowers the predicted squared
//!    error;
//! 2. then **removes**, one at a time, the selected term with the smallest partial F in the current
//!    fit while that F is below F-to-remove (a term made redundant by later entries).
//!
//! It stops when no candidate passes both entry tests. The predicted squared error is
//! PSE = (1/N) sum(residual^2) + sigma2_max p / N, with sigma2_max the variance of y about its
//! mean (K&M eq. 5.88's conservative bound: no model explains less than the mean does) and p the
//! number of terms in the model (forced ones included). Its minimum balances fit against model
//! size: an entry lowers it only if it removes more than sigma2_max from the residual sum of
//! squares, which for a good model is a much stiffer test than F-to-enter.
//!
//! With `coloured` (the default) sigma_j is the batch-means standard error of
//! [`least_squares`], so a coloured residual (the rule in flight data) does not inflate F.

use super::regression::{least_squares, LsFit, Prior};

/// A candidate regressor column.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// The candidate term's name, as its step records it ("alpha^2", "q_hat").
    pub name: String,
    /// The regressor column, one value per sample.
    pub column: Vec<f64>,
}

/// F-to-enter, F-to-remove and the sigma used in the partial F of [`stepwise`] (K&M 5.4).
#[derive(Debug, Clone, Copy)]
pub struct StepwiseOptions {
    /// Partial F a candidate needs to enter (default 4.0).
    pub f_enter: f64,
    /// Partial F below which a selected term is removed (default 3.9; below `f_enter`, so an
    /// entry is never undone at once).
    pub f_remove: f64,
    /// Most candidate terms selected (forced columns not counted); default no limit.
    pub max_terms: usize,
    /// Use the coloured-residual (batch-means) sigmas of LsFit for the partial F = (theta/sigma)^2
    /// instead of the white-noise ones. Default true: logs have coloured residuals.
    pub coloured: bool,
}

impl Default for StepwiseOptions {
    fn default() -> Self {
        StepwiseOptions {
            f_enter: 4.0,
            f_remove: 3.9,
            max_terms: usize::MAX,
            coloured: true,
        }
    }
}

/// What a step did to the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// A candidate entered the model.
    Enter,
    /// A selected term left the model.
    Remove,
}

impl Action {
    /// "enter" or "remove", as the table and the JSON print it.
    pub fn name(self) -> &'static str {
        match self {
            Action::Enter => "enter",
            Action::Remove => "remove",
        }
    }
}

/// One step: the term that entered or left, its partial F (in the fit with it), and R^2 and PSE
/// of the model after the step.
#[derive(Debug, Clone)]
pub struct Step {
    /// Whether the term entered or left.
    pub action: Action,
    /// The candidate's name.
    pub name: String,
    /// Partial F = (theta/sigma)^2 of the term in the fit that contains it.
    pub f: f64,
    /// R^2 of the model after the step.
    pub r2: f64,
    /// Predicted squared error of the model after the step (K&M eq. 5.88).
    pub pse: f64,
}

/// The terms stepwise regression selected, the final fit and the steps taken.
#[derive(Debug, Clone)]
pub struct StepwiseResult {
    /// Indices into `candidates` of the selected terms, in the column order of `fit` after the forced ones.
    pub selected: Vec<usize>,
    /// The final fit on forced columns (first, in their order) then the selected candidates.
    pub fit: LsFit,
    /// Every entry and removal, in order.
    pub steps: Vec<Step>,
    /// Predicted squared error of the final model.
    pub pse: f64,
    /// R^2 of the final model.
    pub r2: f64,
}

/// Stepwise regression of `y` on `candidates` (module docs, K&M 5.4). `forced`: columns always
/// in the model (e.g. the constant term, or existing model terms); may be empty.
pub fn stepwise(
    forced: &[Vec<f64>],
    candidates: &[Candidate],
    y: &[f64],
    opts: &StepwiseOptions,
) -> StepwiseResult {
    stepwise_with_priors(forced, candidates, y, &[], opts)
}

/// Predicted squared error of a fit with `p` terms (K&M eq. 5.88).
pub fn pse(fit: &LsFit, sigma2_max: f64, p: usize) -> f64 {
    let n = fit.n.max(1) as f64;
    fit.rss / n + sigma2_max * p as f64 / n
}

/// Variance of `y` about its mean, 1/N normalised: sigma2_max of the PSE.
pub fn sigma2_max(y: &[f64]) -> f64 {
    let n = y.len().max(1) as f64;
    let mean = y.iter().sum::<f64>() / n;
    y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n
}

/// [`stepwise`] with priors on the forced columns (`Prior::index` counts among `forced`): the
/// priors enter every fit, as in [`least_squares`].
pub fn stepwise_with_priors(
    forced: &[Vec<f64>],
    candidates: &[Candidate],
    y: &[f64],
    priors: &[Prior],
    opts: &StepwiseOptions,
) -> StepwiseResult {
    let nf = forced.len();
    let s2max = sigma2_max(y);
    let fit_of = |sel: &[usize]| -> LsFit {
        let cols: Vec<Vec<f64>> = forced
            .iter()
            .cloned()
            .chain(sel.iter().map(|&j| candidates[j].column.clone()))
            .collect();
        least_squares(&cols, y, priors)
    };
    // Partial F of column k of a fit; a non-finite one (a column the data cannot separate from
    // the others) counts as zero.
    let partial_f = |fit: &LsFit, k: usize| -> f64 {
        let s = if opts.coloured {
            fit.sigma[k]
        } else {
            fit.sigma_white[k]
        };
        let f = (fit.theta[k] / s).powi(2);
        if f.is_finite() {
            f
        } else if fit.theta[k].is_finite() && fit.theta[k] != 0.0 && s == 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    };
    let mut selected: Vec<usize> = Vec::new();
    let mut fit = fit_of(&selected);
    let mut current_pse = pse(&fit, s2max, nf);
    let mut steps = Vec::new();
    // Each entry lowers the PSE and each removal follows an entry; the cap only guards against
    // a cycle of entries and removals that coloured sigmas could in principle produce.
    let max_steps = 4 * candidates.len() + 4;
    while steps.len() < max_steps && selected.len() < opts.max_terms {
        // Entry: the candidate with the largest partial F in the fit with it added.
        let mut best: Option<(usize, f64, LsFit)> = None;
        for j in (0..candidates.len()).filter(|j| !selected.contains(j)) {
            let mut sel = selected.clone();
            sel.push(j);
            let f_try = fit_of(&sel);
            let f = partial_f(&f_try, nf + sel.len() - 1);
            if best.as_ref().is_none_or(|b| f > b.1) {
                best = Some((j, f, f_try));
            }
        }
        let Some((j, f, new_fit)) = best else { break };
        let new_pse = pse(&new_fit, s2max, nf + selected.len() + 1);
        if f < opts.f_enter || new_pse >= current_pse {
            break;
        }
        selected.push(j);
        fit = new_fit;
        current_pse = new_pse;
        steps.push(Step {
            action: Action::Enter,
            name: candidates[j].name.clone(),
            f,
            r2: fit.r2,
            pse: current_pse,
        });
        // Removal: while the weakest selected term is below F-to-remove.
        loop {
            let weakest = (0..selected.len())
                .map(|k| (k, partial_f(&fit, nf + k)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match weakest {
                Some((k, f)) if f < opts.f_remove => {
                    let j = selected.remove(k);
                    fit = fit_of(&selected);
                    current_pse = pse(&fit, s2max, nf + selected.len());
                    steps.push(Step {
                        action: Action::Remove,
                        name: candidates[j].name.clone(),
                        f,
                        r2: fit.r2,
                        pse: current_pse,
                    });
                }
                _ => break,
            }
        }
    }
    StepwiseResult {
        selected,
        r2: fit.r2,
        pse: current_pse,
        fit,
        steps,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ident::smooth::tests_noise;

    fn cand(name: &str, column: Vec<f64>) -> Candidate {
        Candidate {
            name: name.into(),
            column,
        }
    }

    /// Six candidates: x1, x2 = 0.8 x1 + 0.6 z (correlated with x1), x3, x4 = 0.7 x3 + 0.7 w,
    /// x5, x6; y = 0.3 + 2 x1 - 0.5 x3 + noise.
    fn known_structure(n: usize, noise: f64) -> (Vec<Candidate>, Vec<f64>) {
        let g = |seed| tests_noise(n, 1.0, seed);
        let x1 = g(11);
        let z = g(12);
        let x3 = g(13);
        let w = g(14);
        let x5 = g(15);
        let x6: Vec<f64> = (0..n).map(|i| (i as f64 * 0.013).sin()).collect();
        let x2: Vec<f64> = x1.iter().zip(&z).map(|(a, b)| 0.8 * a + 0.6 * b).collect();
        let x4: Vec<f64> = x3.iter().zip(&w).map(|(a, b)| 0.7 * a + 0.7 * b).collect();
        let e = tests_noise(n, noise, 16);
        let y = (0..n)
            .map(|i| 0.3 + 2.0 * x1[i] - 0.5 * x3[i] + e[i])
            .collect();
        let c = vec![
            cand("x1", x1),
            cand("x2", x2),
            cand("x3", x3),
            cand("x4", x4),
            cand("x5", x5),
            cand("x6", x6),
        ];
        (c, y)
    }

    #[test]
    fn selects_exactly_the_true_terms_with_their_values() {
        let n = 2000;
        let (c, y) = known_structure(n, 0.1);
        let ones = vec![1.0; n];
        let r = stepwise(&[ones], &c, &y, &StepwiseOptions::default());
        for s in &r.steps {
            println!(
                "{:?} {} F {:.1} R2 {:.5} PSE {:.5}",
                s.action, s.name, s.f, s.r2, s.pse
            );
        }
        let mut sel = r.selected.clone();
        sel.sort();
        assert_eq!(sel, vec![0, 2], "{:?}", r.steps);
        // The stronger term enters first.
        assert_eq!(r.selected, vec![0, 2]);
        for (k, truth) in [(0, 0.3), (1, 2.0), (2, -0.5)] {
            let (v, s) = (r.fit.theta[k], r.fit.sigma[k]);
            assert!((v - truth).abs() < 3.0 * s, "{k}: {v} +- {s} vs {truth}");
            assert!(s < 0.005, "{k}: sigma {s}");
        }
        assert_eq!(r.fit.theta.len(), 3);
        assert_eq!(r.steps.len(), 2);
        assert!(r.steps.iter().all(|s| s.action == Action::Enter));
        assert!(r.steps[1].pse < r.steps[0].pse);
        assert!((r.pse - r.steps[1].pse).abs() < 1e-15);
    }

    #[test]
    fn pse_is_smallest_at_the_chosen_model_over_all_subsets() {
        let n = 2000;
        let (c, y) = known_structure(n, 0.1);
        let ones = vec![1.0; n];
        let r = stepwise(
            std::slice::from_ref(&ones),
            &c,
            &y,
            &StepwiseOptions::default(),
        );
        let s2max = sigma2_max(&y);
        let mut best = (f64::INFINITY, 0usize);
        for mask in 0usize..64 {
            let mut cols = vec![ones.clone()];
            cols.extend(
                (0..6)
                    .filter(|j| mask >> j & 1 == 1)
                    .map(|j| c[j].column.clone()),
            );
            let p = cols.len();
            let f = least_squares(&cols, &y, &[]);
            let v = pse(&f, s2max, p);
            if v < best.0 {
                best = (v, mask);
            }
        }
        let chosen: usize = r.selected.iter().map(|j| 1 << j).sum();
        assert_eq!(best.1, chosen, "PSE minimum at subset {:06b}", best.1);
        assert!((best.0 - r.pse).abs() <= 1e-12 * best.0);
    }

    #[test]
    fn pure_noise_selects_nothing() {
        // For y pure noise each candidate's partial F is chi-square(1): it passes F-to-enter 4
        // with probability 0.0455, so one of six enters with probability at most 6 * 0.0455 =
        // 0.273 (the PSE adds nothing here: sigma2_max is the noise variance itself). At
        // F-to-enter 20 that is 6 * 7.7e-6: over 200 noise records, none may select anything
        // (a 1% chance of a false alarm).
        let n = 400;
        let (c, _) = known_structure(n, 0.1);
        let ones = vec![1.0; n];
        let strict = StepwiseOptions {
            f_enter: 20.0,
            f_remove: 19.9,
            ..StepwiseOptions::default()
        };
        let (mut any_default, mut any_strict) = (0, 0);
        let records = 200;
        for seed in 0..records {
            let y = tests_noise(n, 0.2, 1000 + seed);
            let r = stepwise(
                std::slice::from_ref(&ones),
                &c,
                &y,
                &StepwiseOptions::default(),
            );
            any_default += usize::from(!r.selected.is_empty());
            let r = stepwise(std::slice::from_ref(&ones), &c, &y, &strict);
            any_strict += usize::from(!r.selected.is_empty());
            if seed == 0 {
                assert_eq!(r.fit.theta.len(), 1);
                // The model is the mean: its mean squared residual is sigma2_max, plus one
                // term's penalty.
                let s2 = sigma2_max(&y);
                let expect = s2 * (1.0 + 1.0 / n as f64);
                assert!((r.pse - expect).abs() < 1e-12 * s2, "{} vs {expect}", r.pse);
            }
        }
        let rate = any_default as f64 / records as f64;
        println!("pure noise: F-to-enter 4 selected something in {rate:.3} of records, F 20 in {any_strict}");
        // 0.273 + 3 binomial standard deviations.
        assert!(rate < 0.273 + 3.0 * (0.273f64 * 0.727 / records as f64).sqrt());
        assert_eq!(any_strict, 0);
    }

    #[test]
    fn f_to_remove_drops_a_term_made_redundant_by_later_entries() {
        // c = a + b + 0.3 e is the best single predictor of y = a + b, so it enters first;
        // once a and b are both in, c explains nothing more and leaves.
        let n = 4000;
        let a = tests_noise(n, 1.0, 21);
        let b = tests_noise(n, 1.0, 22);
        let e = tests_noise(n, 1.0, 23);
        let c: Vec<f64> = (0..n).map(|i| a[i] + b[i] + 0.3 * e[i]).collect();
        let noise = tests_noise(n, 0.01, 24);
        let y: Vec<f64> = (0..n).map(|i| a[i] + b[i] + noise[i]).collect();
        let cands = vec![cand("a", a), cand("b", b), cand("c", c)];
        let r = stepwise(&[], &cands, &y, &StepwiseOptions::default());
        for s in &r.steps {
            println!(
                "{:?} {} F {:.3} R2 {:.6} PSE {:.3e}",
                s.action, s.name, s.f, s.r2, s.pse
            );
        }
        assert_eq!(r.steps[0].action, Action::Enter);
        assert_eq!(r.steps[0].name, "c");
        let removed: Vec<&Step> = r
            .steps
            .iter()
            .filter(|s| s.action == Action::Remove)
            .collect();
        assert_eq!(removed.len(), 1);
        assert_eq!(removed[0].name, "c");
        assert!(removed[0].f < 3.9);
        let mut sel = r.selected.clone();
        sel.sort();
        assert_eq!(sel, vec![0, 1]);
        for k in 0..2 {
            assert!((r.fit.theta[k] - 1.0).abs() < 3.0 * r.fit.sigma[k]);
        }
        // Every step lowered the PSE.
        for w in r.steps.windows(2) {
            assert!(w[1].pse < w[0].pse);
        }
    }

    #[test]
    fn max_terms_and_white_sigmas() {
        let n = 2000;
        let (c, y) = known_structure(n, 0.1);
        let ones = vec![1.0; n];
        let opts = StepwiseOptions {
            max_terms: 1,
            coloured: false,
            ..StepwiseOptions::default()
        };
        let r = stepwise(&[ones], &c, &y, &opts);
        assert_eq!(r.selected, vec![0]);
        // The white partial F of the entered term is (theta/sigma_white)^2 of the final fit.
        let f = (r.fit.theta[1] / r.fit.sigma_white[1]).powi(2);
        assert!((r.steps[0].f - f).abs() < 1e-9 * f);
    }
}
