//! MAT files as mavid's inputs: Tornado's MAT results (the shipped C182 case against its text
//! export), parameter sets through a parameter map, and flight logs (SIDPAC matrix with
//! labels, one array per channel) through column maps against the same log as CSV. Every
//! MAT file but the Tornado sample is written by the tests (tests/common/matw.rs).

mod common;

use common::matw::{col, mat_file, num, COMPRESSED, PLAIN, W};
use mavid::ingest::{tornado, AngleUnit, ControlMap, DerivativeSet};
use mavid::model::{Coef, Monomial, Regressor};
use std::path::{Path, PathBuf};

fn sample(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(p)
}

fn val(s: &DerivativeSet, c: Coef, t: &str) -> f64 {
    s.get(c, &Monomial::parse(t).unwrap())
        .unwrap_or_else(|| panic!("{}: no {c} {t}", s.file))
        .value
}

fn controls() -> Vec<ControlMap> {
    vec![ControlMap {
        key: "1".into(),
        to: Regressor::DeSym,
        sign: 1.0,
    }]
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn tornado_mat_gives_the_pitch_rate_block_the_text_export_loses() {
    let m = tornado::read(
        &sample("tornado/iff-gsc_q1-Cx.mat"),
        &controls(),
        AngleUnit::PerRad,
    )
    .unwrap();
    // results.Cm_Q = -14.556101588509238 and CL_Q = 9.469488867902270, per q c / 2V as
    // mavid's q_hat; pitch rate and Cm keep their signs in mavid's axes.
    assert_eq!(val(&m, Coef::Cm, "q_hat"), -14.556101588509238);
    assert_eq!(val(&m, Coef::CL, "q_hat"), 9.46948886790227);
    assert!(m.notes.iter().any(|n| n.contains("*_Q included")));
    assert_eq!(m.reference.s, Some(16.5282299));
    assert_eq!(m.reference.v, Some(54.54));
    assert_eq!(
        m.reference.point,
        Some([0.5371525112042791, 0.0, 0.05965372104928463])
    );
}

#[test]
fn tornado_mat_and_text_export_agree_on_every_common_derivative() {
    let m = tornado::read(
        &sample("tornado/iff-gsc_q1-Cx.mat"),
        &controls(),
        AngleUnit::PerRad,
    )
    .unwrap();
    let t = tornado::read(
        &sample("tornado/c182_q1_texport.txt"),
        &controls(),
        AngleUnit::PerRad,
    )
    .unwrap();
    // The text holds the MAT's values printed with %f (6 decimals): within 5e-7, and in the
    // same units and signs. Constant terms are C - C_a alpha with alpha printed to 6
    // decimals: within 5e-7 * (1 + |C_a|).
    let mut common = 0;
    for d in &t.derivatives {
        let mv = m
            .get(d.coef, &d.term)
            .unwrap_or_else(|| panic!("MAT lacks {} {}", d.coef, d.term));
        let tol = if d.term == Monomial::constant() {
            5e-7 * (1.0 + val(&t, d.coef, "alpha").abs()) + 5e-7
        } else {
            5e-7
        };
        assert!(
            (mv.value - d.value).abs() <= tol,
            "{} {}: MAT {} text {}",
            d.coef,
            d.term,
            mv.value,
            d.value
        );
        common += 1;
    }
    // 6 coefficients x (alpha, beta, p_hat, r_hat, 1, de_sym).
    assert_eq!(common, 36);
    assert_eq!(m.derivatives.len(), t.derivatives.len() + 6); // + six q_hat terms
    assert_eq!(val(&t, Coef::CL, "alpha"), 5.242109);
    assert_eq!(val(&m, Coef::CL, "alpha"), 5.24210927952351);
    assert_eq!(val(&m, Coef::Cn, "beta"), 0.11490128347567773); // Tornado's -0.1149 flipped
}

#[test]
fn tornado_mat_is_told_by_content_and_errors_name_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(sample("tornado/iff-gsc_q1-Cx.mat")).unwrap();
    let p = write(dir.path(), "results.txt", &bytes);
    let s = tornado::read(&p, &controls(), AngleUnit::PerRad).unwrap();
    assert_eq!(val(&s, Coef::Cm, "q_hat"), -14.556101588509238);
    // A results field that is not a scalar.
    let bad = mat_file(
        &[(
            "results",
            W::Struct(vec![
                ("CL_a".into(), num(5.0)),
                ("Cm_Q".into(), col(&[1.0, 2.0])),
            ]),
        )],
        COMPRESSED,
    );
    let p = write(dir.path(), "bad-Cx.mat", &bad);
    let e = tornado::read(&p, &[], AngleUnit::PerRad)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad-Cx.mat") && e.contains("results.Cm_Q") && e.contains("double 2x1"),
        "{e}"
    );
    let none = mat_file(&[("x", num(1.0))], PLAIN);
    let p = write(dir.path(), "none.mat", &none);
    let e = tornado::read(&p, &[], AngleUnit::PerRad)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no variable \"results\"") && e.contains("x"),
        "{e}"
    );
}
