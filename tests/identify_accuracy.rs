//! Identification accuracy on the JSBSim flights of the AVCAAF truth model
//! (flight_logs/avcaaf): starting from the truth's term list with every value set to zero,
//! equation error then output error must recover the primary derivatives.
//!
//! The flights span alpha 5.4 to 11.9 deg: over so short a range the cubic in alpha of Cm
//! (and the quadratic of CL) is not identifiable term by term, so what is checked is the local
//! slope dC/dalpha at the trim alpha, and the shape terms (alpha^2, alpha^3) carry the wind
//! tunnel's fit (the repo's models/avcaaf.toml, built from wind_tunnel/) as a prior.

mod common;

use common::{flight, repo};
use mavid::ident::data::Smoother;
use mavid::ident::equation_error::TermPrior;
use mavid::ident::identify::{
    alpha_slope, is_shape_term, run, IdentifyConfig, IdentifyResult, Method,
};
use mavid::ident::output_error::OeConfig;
use mavid::ingest::FlightLog;
use mavid::model::{Aircraft, Coef, Monomial};

/// Trim alpha of avcaaf_truth at 13 m/s, 100 m (mavid trim).
const ALPHA_TRIM: f64 = 0.161_289_13;

fn truth() -> Aircraft {
    mavid::model::load(&flight("avcaaf_truth.toml")).unwrap().0
}

fn shape_priors() -> Vec<TermPrior> {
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

fn identify(file: &str) -> IdentifyResult {
    identify_with(file, Method::OutputError)
}

fn identify_with(file: &str, method: Method) -> IdentifyResult {
    let mut start = truth();
    for t in &mut start.aero {
        t.value = 0.0;
    }
    let log = FlightLog::read(&flight(file)).unwrap();
    let cfg = IdentifyConfig {
        method,
        smoother: Smoother::Fourier,
        input: None,
        priors: shape_priors(),
        bounds: Vec::new(),
        stepwise: None,
        oe: OeConfig::default(),
        atmosphere: mavid::environment::Atmosphere::Standard1976,
    };
    run(&start, &[log], &[file.to_string()], &cfg, "test").unwrap()
}

struct Row {
    name: String,
    value: f64,
    sigma: f64,
    truth: f64,
}

const PRIMARY_TERMS: [(Coef, &str); 8] = [
    (Coef::Cm, "q_hat"),
    (Coef::Cm, "de_sym"),
    (Coef::Cl, "beta"),
    (Coef::Cl, "p_hat"),
    (Coef::Cl, "de_asy"),
    (Coef::Cn, "beta"),
    (Coef::Cn, "r_hat"),
    (Coef::Cn, "dr"),
];

fn alpha_only(m: &Monomial) -> bool {
    m.factors()
        .iter()
        .all(|f| f.0 == mavid::model::Regressor::Alpha)
}

/// The primary derivatives (value, sigma, truth) from a list of estimates
/// (coef, term, value, sigma) and their covariance `cov(i, j)`.
fn rows_from(est: &[(Coef, Monomial, f64, f64)], cov: impl Fn(usize, usize) -> f64) -> Vec<Row> {
    let t = truth();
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
fn primaries(r: &IdentifyResult) -> Vec<Row> {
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
    rows_from(&est, |i, j| oe.correlation[(i, j)] * est[i].3 * est[j].3)
}

/// The primary derivatives of the equation-error result (fits of different coefficients are
/// independent).
fn ee_primaries(r: &IdentifyResult) -> Vec<Row> {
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
    rows_from(&est, |i, j| {
        let ((fi, a), (fj, b)) = (at[i], at[j]);
        if fi == fj {
            r.ee[fi].fit.cov[(a, b)]
        } else {
            0.0
        }
    })
}

fn print_table(title: &str, r: &IdentifyResult, rows: &[Row]) {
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

#[test]
fn clean_log_gives_the_truth_within_2_percent() {
    let r = identify("clean.csv.gz");
    let rows = primaries(&r);
    print_table("clean.csv", &r, &rows);
    for x in &rows {
        let rel = (x.value - x.truth).abs() / x.truth.abs();
        assert!(
            rel < 0.02,
            "{}: {} vs truth {} ({:.2}%)",
            x.name,
            x.value,
            x.truth,
            100.0 * rel
        );
    }
}

#[test]
fn noisy_log_within_10_percent_and_3_sigma_and_what_turbulence_costs() {
    let noisy = identify("noisy.csv.gz");
    let rows = primaries(&noisy);
    print_table("noisy.csv", &noisy, &rows);
    for x in &rows {
        let rel = (x.value - x.truth).abs() / x.truth.abs();
        assert!(
            rel < 0.10,
            "{}: {} vs truth {} ({:.2}%)",
            x.name,
            x.value,
            x.truth,
            100.0 * rel
        );
        assert!(
            (x.value - x.truth).abs() < 3.0 * x.sigma,
            "{}: {} vs truth {}: {:.2} sigma",
            x.name,
            x.value,
            x.truth,
            (x.value - x.truth) / x.sigma
        );
    }
    // Light Dryden turbulence moves the air the aircraft flies through: process noise. Output
    // error flies the model open loop between segment starts and cannot explain it; its
    // lateral estimates run away (measured once: Cl p_hat -16.9 against -0.386). Equation
    // error uses the measured states, but the aerodynamics saw body rates minus gust rates,
    // which no log has: its damping derivatives are biased too (measured: Cl p_hat -0.081).
    // What turbulence costs, reported: the table below, and moment-equation residuals well
    // above the noisy flight's with the same sensor noise (Cl 8.7x, Cm 1.5x, Cn 2.4x).
    let ee_noisy = identify_with("noisy.csv.gz", Method::EquationError);
    let ee_turb = identify_with("turbulent.csv.gz", Method::EquationError);
    print_table(
        "noisy.csv, equation error only",
        &ee_noisy,
        &ee_primaries(&ee_noisy),
    );
    print_table(
        "turbulent.csv, equation error only (reported, not asserted)",
        &ee_turb,
        &ee_primaries(&ee_turb),
    );
    for c in ["Cl", "Cm", "Cn"] {
        let rms = |r: &IdentifyResult| r.ee.iter().find(|f| f.coef == c).unwrap().rms;
        println!(
            "{c}: equation-error residual rms noisy {:.3e}, turbulent {:.3e}",
            rms(&ee_noisy),
            rms(&ee_turb)
        );
        assert!(
            rms(&ee_turb) > 1.2 * rms(&ee_noisy),
            "{c}: turbulence should show in the residuals"
        );
    }
}
