//! Fitting: a noisy known polynomial comes back within 3 sigma with the right order; bounds are
//! honoured; the repo's reconstructed AVCAAF sweeps give eqs. 5.1-5.3 back; anomalies flagged.

mod common;

use mavid::fit::synth::{self, published};
use mavid::fit::{fit_all, fit_coef, Constraint, FitOptions, SweepData};
use mavid::model::Coef;
use mavid::numerics::rng::Rng;
use std::path::{Path, PathBuf};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn term(f: &mavid::fit::CoefFit, name: &str) -> (f64, f64) {
    let t = f
        .terms
        .iter()
        .find(|t| t.name == name)
        .unwrap_or_else(|| panic!("{} has no {name} term: {:?}", f.coef, f.terms));
    (t.value, t.sigma)
}

#[test]
fn committed_sweeps_are_the_generator_output() {
    let (lon, lat) = synth::avcaaf_sweeps();
    let lon_p = repo("wind_tunnel/avcaaf_alpha_sweeps.csv");
    let lat_p = repo("wind_tunnel/avcaaf_lateral_sweeps.csv");
    if std::env::var_os("MAVID_WRITE_SWEEPS").is_some() {
        std::fs::write(&lon_p, &lon).unwrap();
        std::fs::write(&lat_p, &lat).unwrap();
    }
    assert_eq!(std::fs::read_to_string(&lon_p).unwrap(), lon);
    assert_eq!(std::fs::read_to_string(&lat_p).unwrap(), lat);
}

#[test]
fn noisy_cubic_is_recovered_with_its_order() {
    // y = 0.1 - 0.8 a + 10 a^2 - 50 a^3 + 0.5 de, noise 0.003, a in -4..12 deg, de in {0, 5, 10} deg.
    let truth = [0.1, -0.8, 10.0, -50.0];
    let mut rng = Rng::from_state(7);
    let mut csv = String::from("alpha_deg,de_sym_deg,Cm\n");
    for de in [0.0f64, 5.0, 10.0] {
        for i in 0..33 {
            let ad = -4.0 + 0.5 * i as f64;
            let a = ad.to_radians();
            let y = truth[0]
                + truth[1] * a
                + truth[2] * a * a
                + truth[3] * a * a * a
                + 0.5 * de.to_radians()
                + 0.003 * rng.normal_cosine();
            csv.push_str(&format!("{ad},{de},{y:.8}\n"));
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "cubic.csv", &csv);
    let data = SweepData::read(&[p]).unwrap();
    let f = fit_coef(&data, Coef::Cm, &FitOptions::default()).unwrap();
    println!("{}", f.order_reason);
    assert_eq!(f.order, 3, "{}", f.order_reason);
    for (name, want) in [
        ("1", truth[0]),
        ("alpha", truth[1]),
        ("alpha^2", truth[2]),
        ("alpha^3", truth[3]),
        ("de_sym", 0.5),
    ] {
        let (v, s) = term(&f, name);
        println!("{name:8} {v:10.5} +- {s:.5} (truth {want})");
        assert!((v - want).abs() < 3.0 * s, "{name}: {v} +- {s} vs {want}");
        assert!(
            s > 0.0 && s < 0.2 * want.abs().max(0.05),
            "{name}: sigma {s}"
        );
    }
    assert!(f.r2 > 0.99);
    assert!((f.rms - 0.003).abs() < 0.001, "rms {}", f.rms);
    assert!(f.anomalies.is_empty(), "{:?}", f.anomalies);
    assert!(!f.terms.iter().any(|t| t.name == "alpha*de_sym"));
}

#[test]
fn a_quadratic_is_not_overfitted_and_a_line_stays_a_line() {
    let mut rng = Rng::from_state(11);
    let mut csv = String::from("alpha,CL,CD\n");
    for i in 0..40 {
        let a = -0.07 + 0.007 * i as f64;
        let cl = 0.2 + 4.8 * a + 0.01 * rng.normal_cosine();
        let cd = 0.03 + 0.0 * a + 1.2 * a * a + 0.001 * rng.normal_cosine();
        csv.push_str(&format!("{a},{cl},{cd}\n"));
    }
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "s.csv", &csv);
    let data = SweepData::read(&[p]).unwrap();
    let fits = fit_all(&data, &FitOptions::default()).unwrap();
    let cl = fits.iter().find(|f| f.coef == Coef::CL).unwrap();
    let cd = fits.iter().find(|f| f.coef == Coef::CD).unwrap();
    assert_eq!(cl.order, 1, "{}", cl.order_reason);
    assert_eq!(cd.order, 2, "{}", cd.order_reason);
    let (v, s) = term(cl, "alpha");
    assert!((v - 4.8).abs() < 3.0 * s);
}

#[test]
fn a_bound_is_honoured() {
    // Data whose slope is +0.3: with Cm:alpha<=0 the fit must stop at 0 and say so.
    let mut rng = Rng::from_state(3);
    let mut csv = String::from("alpha_deg,Cm\n");
    for i in -4..=12 {
        let a = (i as f64).to_radians();
        csv.push_str(&format!(
            "{i},{}\n",
            0.01 + 0.3 * a + 0.002 * rng.normal_cosine()
        ));
    }
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "m.csv", &csv);
    let data = SweepData::read(&[p]).unwrap();
    let free = fit_coef(&data, Coef::Cm, &FitOptions::default()).unwrap();
    assert!(term(&free, "alpha").0 > 0.25);
    let opt = FitOptions {
        max_order: 1,
        constraints: vec![Constraint::parse("Cm:alpha<=0").unwrap()],
        ..FitOptions::default()
    };
    let f = fit_coef(&data, Coef::Cm, &opt).unwrap();
    let t = f.terms.iter().find(|t| t.name == "alpha").unwrap();
    println!(
        "constrained alpha term {} (at bound: {})",
        t.value, t.at_bound
    );
    assert!(t.value <= 1e-9, "{}", t.value);
    assert!(t.at_bound);
    // With the slope held at 0 the constant is the mean of the data.
    let mean: f64 = data
        .points
        .iter()
        .map(|p| p.coef[Coef::Cm.index()])
        .sum::<f64>()
        / data.points.len() as f64;
    assert!((term(&f, "1").0 - mean).abs() < 1e-9);
    // A bound that is not active changes nothing.
    let opt2 = FitOptions {
        max_order: 1,
        constraints: vec![Constraint::parse("Cm:alpha>=0").unwrap()],
        ..FitOptions::default()
    };
    let g = fit_coef(&data, Coef::Cm, &opt2).unwrap();
    let free1 = fit_coef(
        &data,
        Coef::Cm,
        &FitOptions {
            max_order: 1,
            ..FitOptions::default()
        },
    )
    .unwrap();
    assert!((term(&g, "alpha").0 - term(&free1, "alpha").0).abs() < 1e-6);
}

#[test]
fn reconstructed_avcaaf_sweeps_give_back_eqs_5_1_to_5_3() {
    let data = SweepData::read(&[
        repo("wind_tunnel/avcaaf_alpha_sweeps.csv"),
        repo("wind_tunnel/avcaaf_lateral_sweeps.csv"),
    ])
    .unwrap();
    let fits = fit_all(&data, &FitOptions::default()).unwrap();
    let get = |c: Coef| fits.iter().find(|f| f.coef == c).unwrap();
    let checks: Vec<(Coef, &str, f64)> = vec![
        (Coef::CL, "1", published::CL[0]),
        (Coef::CL, "alpha", published::CL[1]),
        (Coef::CL, "alpha^2", published::CL[2]),
        (Coef::CL, "de_sym", published::CL_DE),
        (Coef::CD, "1", published::CD[0]),
        (Coef::CD, "alpha", published::CD[1]),
        (Coef::CD, "alpha^2", published::CD[2]),
        (Coef::CD, "de_sym", published::CD_DE),
        (Coef::Cm, "1", published::CM[0]),
        (Coef::Cm, "alpha", published::CM[1]),
        (Coef::Cm, "alpha^2", published::CM[2]),
        (Coef::Cm, "alpha^3", published::CM[3]),
        (Coef::Cm, "de_sym", published::CM_DE),
        (Coef::CY, "beta", published::BETA[0]),
        (Coef::CY, "dr", published::DR[0]),
        (Coef::CY, "de_asy", published::DE_ASY[0]),
        (Coef::Cl, "beta", published::BETA[1]),
        (Coef::Cl, "dr", published::DR[1]),
        (Coef::Cl, "de_asy", published::DE_ASY[1]),
        (Coef::Cn, "beta", published::BETA[2]),
        (Coef::Cn, "dr", published::DR[2]),
        (Coef::Cn, "de_asy", published::DE_ASY[2]),
    ];
    println!("coef term       fitted      sigma   published  (fit-pub)/sigma");
    for (c, name, want) in checks {
        let (v, s) = term(get(c), name);
        println!(
            "{c:4} {name:8} {v:10.4} {s:10.4} {want:10.4} {:8.2}",
            (v - want) / s
        );
        assert!(
            (v - want).abs() < 3.0 * s,
            "{c} {name}: {v} +- {s} vs {want}"
        );
    }
    assert_eq!(get(Coef::CL).order, 2, "{}", get(Coef::CL).order_reason);
    assert_eq!(get(Coef::CD).order, 2, "{}", get(Coef::CD).order_reason);
    assert_eq!(get(Coef::Cm).order, 3, "{}", get(Coef::Cm).order_reason);
    // No alpha*de_sym: the reconstruction has none.
    for c in [Coef::CL, Coef::CD, Coef::Cm] {
        assert!(
            !get(c).terms.iter().any(|t| t.name == "alpha*de_sym"),
            "{c}"
        );
    }
    // Anomalies: the side force in the symmetric (alpha-sweep) points, and beta from 2 values.
    let cy = get(Coef::CY);
    for a in &cy.anomalies {
        println!("CY anomaly: {a}");
    }
    assert!(cy
        .anomalies
        .iter()
        .any(|a| a.contains("should be near zero")));
    for c in [Coef::CY, Coef::Cl, Coef::Cn] {
        assert!(
            get(c)
                .anomalies
                .iter()
                .any(|a| a.contains("2 distinct values of beta")),
            "{c}: {:?}",
            get(c).anomalies
        );
    }
    // CL, CD, Cm carry no anomaly.
    for c in [Coef::CL, Coef::Cm] {
        assert!(get(c).anomalies.is_empty(), "{c}: {:?}", get(c).anomalies);
    }
}

#[test]
fn a_missing_shape_shows_in_the_runs_test() {
    // A cubic fitted with max order 1 leaves long same-sign runs.
    let mut csv = String::from("alpha_deg,Cm\n");
    let mut rng = Rng::from_state(5);
    for i in 0..60 {
        let ad = -4.0 + 16.0 * i as f64 / 59.0;
        let a = f64::to_radians(ad);
        csv.push_str(&format!(
            "{ad},{}\n",
            -50.0 * a * a * a + 10.0 * a * a + 0.001 * rng.normal_cosine()
        ));
    }
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "m.csv", &csv);
    let data = SweepData::read(&[p]).unwrap();
    let f = fit_coef(
        &data,
        Coef::Cm,
        &FitOptions {
            max_order: 1,
            ..FitOptions::default()
        },
    )
    .unwrap();
    assert!(
        f.anomalies.iter().any(|a| a.contains("runs test")),
        "{:?}",
        f.anomalies
    );
}

#[test]
fn bad_sweep_input_names_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "bad.csv", "alpha_deg,CL\n1,0.1\n2,abc\n");
    let e = SweepData::read(&[p]).unwrap_err().to_string();
    assert!(
        e.contains("bad.csv") && e.contains("line 3") && e.contains("CL"),
        "{e}"
    );
    let p = write(dir.path(), "gap.csv", "alpha_deg,CL\n1,0.1\n,0.2\n");
    let e = SweepData::read(&[p]).unwrap_err().to_string();
    assert!(
        e.contains("gap.csv") && e.contains("line 3") && e.contains("alpha_deg"),
        "{e}"
    );
    let p = write(dir.path(), "none.csv", "alpha_deg,X\n1,0.1\n");
    let e = SweepData::read(&[p]).unwrap_err().to_string();
    assert!(e.contains("no coefficient column"), "{e}");
    assert!(Constraint::parse("Cm alpha<0").is_err());
    assert!(Constraint::parse("Cx:alpha<=0").is_err());
}

#[test]
fn robust_fit_shrugs_off_a_bad_point() {
    // CL = 0.1 + 5 a with scatter 0.005 and one reading off by +0.3 (a balance glitch).
    let mut rng = Rng::from_state(17);
    let mut csv = String::from("alpha_deg,CL\n");
    for i in -4..=12 {
        let a = (i as f64).to_radians();
        let glitch = if i == 6 { 0.3 } else { 0.0 };
        csv.push_str(&format!(
            "{i},{}\n",
            0.1 + 5.0 * a + 0.005 * rng.normal_cosine() + glitch
        ));
    }
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "g.csv", &csv);
    let data = SweepData::read(&[p]).unwrap();
    let opt = FitOptions {
        max_order: 1,
        ..FitOptions::default()
    };
    let ols = fit_coef(&data, Coef::CL, &opt).unwrap();
    let rob = fit_coef(
        &data,
        Coef::CL,
        &FitOptions {
            robust: true,
            ..opt
        },
    )
    .unwrap();
    let (v0, _) = term(&ols, "1");
    let (v1, s1) = term(&rob, "1");
    let (a1, sa) = term(&rob, "alpha");
    println!("constant: OLS {v0:.4}, Huber {v1:.4} +- {s1:.4}; slope Huber {a1:.3} +- {sa:.3}");
    assert!(
        (v0 - 0.1).abs() > 0.012,
        "OLS should be pulled by the glitch: {v0}"
    );
    assert!((v1 - 0.1).abs() < 3.0 * s1 && (a1 - 5.0).abs() < 3.0 * sa);
    assert!(rob.robust);
}

#[test]
fn fits_file_round_trip() {
    let data = SweepData::read(&[repo("wind_tunnel/avcaaf_alpha_sweeps.csv")]).unwrap();
    let fits = fit_all(&data, &FitOptions::default()).unwrap();
    let text = mavid::fit::fits_file::to_toml(&["a.csv".into()], &fits).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "fits.toml", &text);
    let back = mavid::fit::fits_file::read(&p).unwrap();
    assert_eq!(back.len(), fits.len());
    for (a, b) in fits.iter().zip(&back) {
        assert_eq!(a.coef, b.coef);
        assert_eq!(a.order, b.order);
        assert_eq!(a.anomalies, b.anomalies);
        for (x, y) in a.terms.iter().zip(&b.terms) {
            assert_eq!(
                (x.name.as_str(), x.value, x.sigma),
                (y.name.as_str(), y.value, y.sigma)
            );
        }
    }
}

/// `path` gzip-compressed into `dir` under `name`.
fn gzip(path: &Path, dir: &Path, name: &str) -> PathBuf {
    let out = dir.join(name);
    std::fs::write(&out, common::gzip_bytes(&std::fs::read(path).unwrap())).unwrap();
    out
}

#[test]
fn gzip_sweeps_fit_as_the_plain_files_with_the_same_errors() {
    let dir = tempfile::tempdir().unwrap();
    let plain = [
        repo("wind_tunnel/avcaaf_alpha_sweeps.csv"),
        repo("wind_tunnel/avcaaf_lateral_sweeps.csv"),
    ];
    let packed = [
        gzip(&plain[0], dir.path(), "alpha.csv.gz"),
        gzip(&plain[1], dir.path(), "lateral.csv.gz"),
    ];
    let opt = FitOptions::default();
    let a = fit_all(&SweepData::read(&plain).unwrap(), &opt).unwrap();
    let b = fit_all(&SweepData::read(&packed).unwrap(), &opt).unwrap();
    assert_eq!(a.len(), b.len());
    for (fa, fb) in a.iter().zip(&b) {
        assert_eq!(fa.coef, fb.coef);
        assert_eq!(fa.n, fb.n);
        let values = |f: &mavid::fit::CoefFit| {
            f.terms
                .iter()
                .map(|t| (t.name.clone(), t.value.to_bits(), t.sigma.to_bits()))
                .collect::<Vec<_>>()
        };
        assert_eq!(values(fa), values(fb), "{}", fa.coef);
    }
    // The bad-cell and empty-cell errors name the compressed file, its line and its column.
    let bad = write(dir.path(), "bad.csv", "alpha_deg,CL\n1,0.1\n2,abc\n");
    let e = SweepData::read(&[gzip(&bad, dir.path(), "bad.csv.gz")])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.csv.gz") && e.contains("line 3") && e.contains("CL"),
        "{e}"
    );
    let gap = write(dir.path(), "gap.csv", "alpha_deg,CL\n1,0.1\n,0.2\n");
    let e = SweepData::read(&[gzip(&gap, dir.path(), "gap.csv.gz")])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("gap.csv.gz") && e.contains("line 3") && e.contains("alpha_deg"),
        "{e}"
    );
}
