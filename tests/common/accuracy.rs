//! The primary derivatives the accuracy tests check, and how they are identified and shown.
//!
//! The flights span alpha 5.4 to 11.9 deg: over so short a range the cubic in alpha of Cm
//! (and the quadratic of CL) is not identifiable term by term, so what is checked is the local
//! slope dC/dalpha at the trim alpha, and the shape terms (alpha^2, alpha^3) carry the wind
//! tunnel's fit (the repo's models/avcaaf.toml, built from wind_tunnel/) as a prior.

use super::repo;
use mavid::ident::data::Smoother;
use mavid::ident::equation_error::TermPrior;
use mavid::ident::identify::{
    alpha_slope, is_shape_term, run, IdentifyConfig, IdentifyResult, Method,
};
use mavid::ident::output_error::OeConfig;
use mavid::ingest::FlightLog;
use mavid::model::{Aircraft, Coef, Monomial};

/// Trim alpha of avcaaf_truth at 13 m/s, 100 m (mavid trim).
pub const ALPHA_TRIM: f64 = 0.161_289_13;

pub fn shape_priors() -> Vec<TermPrior> {
    let (tunnel, _) = mavid::model::load(&repo("models/avcaaf.toml")).unwrap();
    tunnel
        .aero
        .iter()
        .filter(|t| is_shape_term(&t.term))
        .filter_map(|t| {
            t.sigma.map(|sigma| TermPrior {
                coef: t.coef,
                term: t.term.clone(),
                value: t.value,
                sigma,
            })
        })
        .collect()
}

/// The truth's term list with every value zero ([actuators] and the rest kept).
pub fn zeroed(truth: &Aircraft) -> Aircraft {
    let mut start = truth.clone();
    for t in &mut start.aero {
        t.value = 0.0;
    }
    start
}

/// The configuration the accuracy tests identify with: the Fourier smoother, the input
/// reconstruction chosen by the data, the wind tunnel's shape terms as priors.
pub fn config(method: Method) -> IdentifyConfig {
    IdentifyConfig {
        method,
        smoother: Smoother::Fourier,
        input: None,
        priors: shape_priors(),
        bounds: Vec::new(),
        stepwise: None,
        oe: OeConfig::default(),
        atmosphere: mavid::environment::Atmosphere::Standard1976,
        band: None,
    }
}

/// Identifies `logs` (named `names`) from the zeroed truth.
pub fn identify_logs(
    truth: &Aircraft,
    logs: &[FlightLog],
    names: &[String],
    method: Method,
) -> IdentifyResult {
    run(&zeroed(truth), logs, names, &config(method), "test").unwrap()
}

/// One primary derivative: identified value, reported sigma, truth.
#[derive(Clone)]
pub struct Row {
    pub name: String,
    pub value: f64,
    pub sigma: f64,
    pub truth: f64,
}

pub const PRIMARY_TERMS: [(Coef, &str); 8] = [
    (Coef::Cm, "q_hat"),
    (Coef::Cm, "de_sym"),
    (Coef::Cl, "beta"),
    (Coef::Cl, "p_hat"),
    (Coef::Cl, "de_asy"),
    (Coef::Cn, "beta"),
    (Coef::Cn, "r_hat"),
    (Coef::Cn, "dr"),
];

pub fn alpha_only(m: &Monomial) -> bool {
    m.factors()
        .iter()
        .all(|f| f.0 == mavid::model::Regressor::Alpha)
}

/// The primary derivatives (value, sigma, truth) from a list of estimates
/// (coef, term, value, sigma) and their covariance `cov(i, j)`.
pub fn rows_from(
    t: &Aircraft,
    est: &[(Coef, Monomial, f64, f64)],
    cov: impl Fn(usize, usize) -> f64,
) -> Vec<Row> {
    let mut rows = Vec::new();
    for c in [Coef::CL, Coef::Cm] {
        // Local slope at the trim alpha from the alpha-polynomial terms and their covariance.
        let poly: Vec<usize> = (0..est.len())
            .filter(|&i| est[i].0 == c && alpha_only(&est[i].1))
            .collect();
        let terms: Vec<(Monomial, f64)> =
            poly.iter().map(|&i| (est[i].1.clone(), est[i].2)).collect();
        let m = nalgebra::DMatrix::from_fn(poly.len(), poly.len(), |a, b| cov(poly[a], poly[b]));
        let (slope, sigma) = alpha_slope(&terms, Some(&m), ALPHA_TRIM);
        let true_terms: Vec<(Monomial, f64)> = t
            .terms_of(c)
            .filter(|x| alpha_only(&x.term))
            .map(|x| (x.term.clone(), x.value))
            .collect();
        let truth = alpha_slope(&true_terms, None, ALPHA_TRIM).0;
        rows.push(Row {
            name: format!("d{c}/dalpha at trim"),
            value: slope,
            sigma,
            truth,
        });
    }
    for (c, m) in PRIMARY_TERMS {
        let term = Monomial::parse(m).unwrap();
        let e = est.iter().find(|e| e.0 == c && e.1 == term).unwrap();
        let truth = t.term(c, &term).unwrap().value;
        rows.push(Row {
            name: format!("{c} {m}"),
            value: e.2,
            sigma: e.3,
            truth,
        });
    }
    rows
}

/// The primary derivatives of the output-error result.
pub fn primaries(truth: &Aircraft, r: &IdentifyResult) -> Vec<Row> {
    let oe = r.oe.as_ref().unwrap();
    let est: Vec<(Coef, Monomial, f64, f64)> = oe
        .estimates
        .iter()
        .map(|e| {
            (
                Coef::parse(&e.coef).unwrap(),
                Monomial::parse(&e.term).unwrap(),
                e.value,
                e.sigma,
            )
        })
        .collect();
    rows_from(truth, &est, |i, j| {
        oe.correlation[(i, j)] * est[i].3 * est[j].3
    })
}

/// The primary derivatives of the equation-error result (fits of different coefficients are
/// independent).
pub fn ee_primaries(truth: &Aircraft, r: &IdentifyResult) -> Vec<Row> {
    let mut est = Vec::new();
    let mut at = Vec::new(); // (fit, index within the fit) of each estimate
    for (k, f) in r.ee.iter().enumerate() {
        for (i, e) in f.terms.iter().enumerate() {
            est.push((
                Coef::parse(&f.coef).unwrap(),
                e.monomial.clone(),
                e.value,
                e.sigma,
            ));
            at.push((k, i));
        }
    }
    rows_from(truth, &est, |i, j| {
        let ((fi, a), (fj, b)) = (at[i], at[j]);
        if fi == fj {
            r.ee[fi].fit.cov[(a, b)]
        } else {
            0.0
        }
    })
}

pub fn print_table(title: &str, r: &IdentifyResult, rows: &[Row]) {
    println!(
        "\n{title}: input rebuilt as '{}'{}",
        r.input.between.name(),
        if r.input.actuators {
            " through the actuators"
        } else {
            ""
        }
    );
    println!(
        "{:<22} {:>11} {:>11} {:>9} {:>8} {:>8}",
        "derivative", "identified", "truth", "sigma", "error", "err/sig"
    );
    for x in rows {
        println!(
            "{:<22} {:>11.5} {:>11.5} {:>9.5} {:>7.2}% {:>8.2}",
            x.name,
            x.value,
            x.truth,
            x.sigma,
            100.0 * (x.value - x.truth) / x.truth.abs(),
            (x.value - x.truth) / x.sigma
        );
    }
    if let Some(oe) = &r.oe {
        let rms: Vec<String> = oe
            .residual_rms
            .iter()
            .map(|(n, v)| format!("{n} {v:.2e}"))
            .collect();
        println!("output-error residual rms: {}", rms.join(", "));
    }
}

/// Asserts every primary within `rel` of its truth and, when `sigmas` is finite, within that
/// many reported sigmas; names every miss.
pub fn assert_within(rows: &[Row], rel: f64, sigmas: f64) {
    let mut misses = Vec::new();
    for x in rows {
        let err = (x.value - x.truth).abs() / x.truth.abs();
        if err >= rel {
            misses.push(format!(
                "{}: {} vs truth {} ({:.2}%)",
                x.name,
                x.value,
                x.truth,
                100.0 * err
            ));
        }
        if (x.value - x.truth).abs() >= sigmas * x.sigma {
            misses.push(format!(
                "{}: {:.1} sigma",
                x.name,
                (x.value - x.truth) / x.sigma
            ));
        }
    }
    assert!(misses.is_empty(), "{misses:?}");
}
