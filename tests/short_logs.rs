//! A short log of measured surface positions (20 s at 50 Hz, as published real-flight data
//! sets are): the input reconstruction between samples is not a hold unless the data clearly
//! say so, and the coloured-residual sigmas agree with Klein & Morelli's
//! residual-autocorrelation form (eq. 5.87; over all lags as SIDPAC's r_colores sums it) and
//! with the scatter of the estimates over noise seeds.

mod common;

use mavid::ident::data::Smoother;
use mavid::ident::data::Wanted;
use mavid::ident::equation_error::{fit_terms, measured, term_column};
use mavid::ident::identify::{choose_input_model, prepare_all, INPUT_SIGNIFICANCE};
use mavid::model::{Aircraft, Coef, Monomial};
use mavid::testflight::{fly_standard, FlightOptions};
use nalgebra::{DMatrix, DVector};

fn truth() -> Aircraft {
    mavid::model::load(&common::flight("avcaaf_truth.toml"))
        .unwrap()
        .0
}

/// 20 s of the standard manoeuvre (the lateral 3-2-1-1s and doublets at 8-20 s), positions
/// logged at 50 Hz with the reference noise.
fn short_log(seed: u64) -> mavid::ingest::FlightLog {
    let opts = FlightOptions {
        duration: 20.0,
        log_rate: 50.0,
        noise_level: 1.0,
        seed,
        ..FlightOptions::default()
    };
    fly_standard(&truth(), &opts).unwrap().flight_log()
}

/// The equation-error data of `log` with the surfaces interpolated linearly.
fn prepared(ac: &Aircraft, log: &mavid::ingest::FlightLog) -> Vec<mavid::ident::data::Prepared> {
    let model = mavid::ident::data::InputModel::asked(mavid::controls::Between::Linear, ac);
    prepare_all(
        ac,
        std::slice::from_ref(log),
        Smoother::Fourier,
        model,
        mavid::environment::Atmosphere::Standard1976,
        Wanted::of(ac),
    )
    .unwrap()
}

#[test]
fn sampled_positions_are_not_held_unless_the_data_clearly_say_so() {
    for seed in [1, 2, 3] {
        let log = short_log(seed);
        let (input, cands, reason) = choose_input_model(
            &truth(),
            std::slice::from_ref(&log),
            Smoother::Fourier,
            mavid::environment::Atmosphere::Standard1976,
        )
        .unwrap();
        eprintln!("seed {seed}: {reason}");
        assert_ne!(input.between.name(), "hold", "{reason}");
        let hold = cands.iter().find(|c| c.between == "hold").unwrap();
        assert!(hold.p >= INPUT_SIGNIFICANCE, "{reason}");
        assert!(cands
            .iter()
            .all(|c| c.effective_samples >= 1.0 && c.effective_samples <= log.len() as f64));
    }
}

/// Klein & Morelli eq. 5.87: (X^T X)^-1 [sum_i sum_j x_i w(i - j) R(i - j) x_j^T] (X^T X)^-1,
/// R(k) = sum_i r_i r_(i+k) / N, over |k| <= `lags` with Bartlett weights
/// w(k) = 1 - |k| / (lags + 1) (`None`: every lag, unweighted, as SIDPAC's r_colores).
fn r_colores(x: &DMatrix<f64>, r: &DVector<f64>, lags: Option<usize>) -> DMatrix<f64> {
    let (n, p) = x.shape();
    let rr: Vec<f64> = (0..n)
        .map(|k| {
            let w = match lags {
                None => 1.0,
                Some(l) if k <= l => 1.0 - k as f64 / (l + 1) as f64,
                Some(_) => 0.0,
            };
            w * (0..n - k).map(|i| r[i] * r[i + k]).sum::<f64>() / n as f64
        })
        .collect();
    let mut mid = DMatrix::<f64>::zeros(p, p);
    for i in 0..n {
        for j in 0..n {
            let w = rr[i.abs_diff(j)];
            for a in 0..p {
                let xa = x[(i, a)] * w;
                for b in 0..p {
                    mid[(a, b)] += xa * x[(j, b)];
                }
            }
        }
    }
    let inv = (x.transpose() * x).try_inverse().unwrap();
    &inv * mid * &inv
}

#[test]
fn coloured_sigmas_agree_with_the_residual_autocorrelation_form_on_a_short_log() {
    let ac = truth();
    let log = short_log(4);
    let data = prepared(&ac, &log);
    for c in [Coef::Cl, Coef::Cm, Coef::Cn] {
        let terms: Vec<Monomial> = ac
            .terms_of(c)
            .filter(|t| !t.term.factors().iter().any(|f| f.1 > 1))
            .map(|t| t.term.clone())
            .collect();
        let fit = fit_terms(&data, c, &terms, &[]);
        let cols: Vec<Vec<f64>> = terms.iter().map(|t| term_column(&data, c, t)).collect();
        let y = measured(&data, c);
        let n = y.len();
        let x = DMatrix::from_fn(n, terms.len(), |i, j| cols[j][i]);
        let theta = DVector::from_vec(fit.fit.theta.clone());
        let r = DVector::from_vec(y) - &x * theta;
        // mavid's window: two batch-means blocks of lags, Bartlett-tapered.
        let windowed = r_colores(&x, &r, Some(2 * fit.fit.block));
        let every_lag = r_colores(&x, &r, None);
        for (j, t) in terms.iter().enumerate() {
            let s = fit.fit.sigma[j];
            // mavid forms it by FFT convolution; here the double sum is written out.
            let exact = s / windowed[(j, j)].sqrt();
            assert!((exact - 1.0).abs() < 1e-6, "{c} {t}: {exact}");
            let ratio = s / every_lag[(j, j)].sqrt();
            eprintln!("{c} {t}: sigma {s:.3e}, against every lag's {ratio:.2}");
            assert!(
                (0.7..1.4).contains(&ratio),
                "{c} {t}: against every lag {ratio}"
            );
        }
    }
}

/// Over 30 noise seeds of the same short flight, the scatter of the equation-error estimates
/// is what the coloured sigmas say it is (the noise is the only thing that changes).
#[test]
fn coloured_sigmas_match_the_scatter_over_noise_seeds() {
    let ac = truth();
    let terms: Vec<Monomial> = ac.terms_of(Coef::Cl).map(|t| t.term.clone()).collect();
    let mut est = Vec::new();
    let mut sig = Vec::new();
    for seed in 10..40 {
        let data = prepared(&ac, &short_log(seed));
        let fit = fit_terms(&data, Coef::Cl, &terms, &[]);
        est.push(fit.fit.theta.clone());
        sig.push(fit.fit.sigma.clone());
    }
    let k = est.len() as f64;
    for (j, t) in terms.iter().enumerate() {
        let m = est.iter().map(|e| e[j]).sum::<f64>() / k;
        let sd = (est.iter().map(|e| (e[j] - m).powi(2)).sum::<f64>() / (k - 1.0)).sqrt();
        let s = (sig.iter().map(|e| e[j] * e[j]).sum::<f64>() / k).sqrt();
        eprintln!(
            "Cl {t}: scatter {sd:.3e}, sigma {s:.3e}, scatter/sigma {:.2}",
            sd / s
        );
        // 30 seeds pin the scatter to about 13% (1 sigma).
        assert!(
            (0.65..1.35).contains(&(sd / s)),
            "Cl {t}: scatter/sigma {}",
            sd / s
        );
    }
}
