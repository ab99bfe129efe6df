//! MAT files as mavid's inputs: Tornado's MAT results (the shipped C182 case against its text
//! export), parameter sets through a parameter map, and flight logs (SIDPAC matrix with
//! labels, one array per channel) through column maps against the same log as CSV. Every
//! MAT file but the Tornado sample is written by the tests (tests/common/matw.rs).

mod common;

use common::matw::{col, mat_file, num, Opts, COMPRESSED, PLAIN, W};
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

// ------------------------------------------------------------------ logs

/// Source channels of the test log: (label, values at sample i of 200 at 50 Hz).
fn log_channel(label: &str, i: usize) -> f64 {
    let t = i as f64 * 0.02;
    let s = (t * 3.0).sin();
    match label {
        "time" => t,
        "ias" => 18.0 + s,
        "aoa" => 4.0 + 2.0 * s, // deg
        "aos" => 0.5 * s,       // deg
        "p" | "r" => 0.1 * s,
        "q" => 0.2 * s,
        "roll" => 0.05 * s,
        "pitch" => 0.06 + 0.02 * s,
        "yaw" => 1.0,
        "ax" => 0.3,
        "ay" => 0.05 * s,
        "az" => -9.8 + 0.5 * s,
        "elev" => -0.05 + 0.02 * s,
        "ail" => 0.01 * s,
        "rud" => 0.0,
        _ => 0.55, // thr
    }
}

const LABELS: [&str; 16] = [
    "time", "ias", "aoa", "aos", "p", "q", "r", "roll", "pitch", "yaw", "ax", "ay", "az", "elev",
    "ail", "rud",
];
const ROWS: usize = 200;

fn log_columns() -> Vec<(String, Vec<f64>)> {
    LABELS
        .iter()
        .chain(["thr"].iter())
        .map(|l| {
            (
                l.to_string(),
                (0..ROWS).map(|i| log_channel(l, i)).collect(),
            )
        })
        .collect()
}

/// The map by labels; `by_index` names time, alpha and q by their 1-based position instead.
fn log_map(by_index: bool) -> String {
    let (t, a, q) = if by_index {
        ("1", "3", "6")
    } else {
        ("\"time\"", "\"aoa\"", "\"q\"")
    };
    format!(
        r#"format = "mavid-column-map"
[time]
column = {t}
[channels]
V = {{ column = "ias" }}
alpha = {{ column = {a}, unit = "deg" }}
beta = {{ column = "aos", unit = "deg" }}
p = {{ column = "p" }}
q = {{ column = {q} }}
r = {{ column = "r" }}
phi = {{ column = "roll" }}
theta = {{ column = "pitch" }}
psi = {{ column = "yaw" }}
ax = {{ column = "ax" }}
ay = {{ column = "ay" }}
az = {{ column = "az" }}
de_sym = {{ column = "elev" }}
de_asy = {{ column = "ail" }}
dr = {{ column = "rud" }}
thr = {{ column = "thr" }}
"#
    )
}

fn load(dir: &Path, log: &Path, map: &str) -> mavid::ingest::LoadedLog {
    let m = write(dir, "map.toml", map.as_bytes());
    let spec = mavid::ingest::LogSpec {
        path: log.to_path_buf(),
        map: Some(m),
    };
    mavid::ingest::load_log_detailed(&spec, &Default::default())
        .unwrap_or_else(|e| panic!("{}: {e}", log.display()))
}

fn same_log(a: &mavid::ingest::FlightLog, b: &mavid::ingest::FlightLog) {
    assert_eq!(a.table.names(), b.table.names());
    for n in a.table.names() {
        assert_eq!(a.table.get(n), b.table.get(n), "channel {n}");
    }
}

#[test]
fn mat_logs_read_through_a_column_map_equal_the_csv() {
    let dir = tempfile::tempdir().unwrap();
    let cols = log_columns();
    let mut csv = cols
        .iter()
        .map(|c| c.0.clone())
        .collect::<Vec<_>>()
        .join(",")
        + "\n";
    for i in 0..ROWS {
        let row: Vec<String> = cols.iter().map(|c| format!("{:?}", c.1[i])).collect();
        csv += &(row.join(",") + "\n");
    }
    let csv = write(dir.path(), "log.csv", csv.as_bytes());
    let reference = load(dir.path(), &csv, &log_map(false));
    assert_eq!(reference.log.t().len(), ROWS);
    // alpha read in degrees: 4 deg at t = 0.
    assert_eq!(
        reference.log.table.get("alpha").unwrap()[0],
        4f64.to_radians()
    );
    // SIDPAC: fdata n x m, varlab as a char matrix (compressed) and as a cell (big-endian).
    let mut fdata = Vec::new();
    for c in &cols {
        fdata.extend_from_slice(&c.1);
    }
    let names: Vec<String> = cols.iter().map(|c| c.0.clone()).collect();
    let m = vec![ROWS, cols.len()];
    let layouts = [
        (W::Rows(names.clone()), COMPRESSED),
        (
            W::Cell(
                vec![names.len(), 1],
                names.iter().map(|n| W::Str(n.clone())).collect(),
            ),
            Opts {
                compress: false,
                big_endian: true,
            },
        ),
    ];
    for (k, (labels, o)) in layouts.into_iter().enumerate() {
        let bytes = mat_file(
            &[
                ("fdata", W::Num(m.clone(), fdata.clone())),
                ("varlab", labels),
            ],
            o,
        );
        let p = write(dir.path(), &format!("sidpac{k}.mat"), &bytes);
        let l = load(dir.path(), &p, &log_map(false));
        assert_eq!(l.kind, mavid::ingest::LogKind::Mat);
        same_log(&reference.log, &l.log);
        same_log(&reference.log, &load(dir.path(), &p, &log_map(true)).log);
    }
    // One vector per channel (plus a scalar the layout leaves out, with a warning).
    let mut vars: Vec<(&str, W)> = cols.iter().map(|c| (c.0.as_str(), col(&c.1))).collect();
    vars.insert(3, ("rate_hz", num(50.0)));
    let p = write(dir.path(), "channels.mat", &mat_file(&vars, COMPRESSED));
    let l = load(dir.path(), &p, &log_map(false));
    same_log(&reference.log, &l.log);
    assert!(l
        .log
        .warnings
        .iter()
        .any(|w| w.contains("left out") && w.contains("rate_hz")));
    // Positions count the vectors, not the left-out scalar: the same log by index.
    same_log(&reference.log, &load(dir.path(), &p, &log_map(true)).log);
    // A position beyond the columns names the map, the channel and the columns there are.
    let m = write(
        dir.path(),
        "far.toml",
        log_map(true)
            .replace("column = 6 ", "column = 60 ")
            .as_bytes(),
    );
    let spec = mavid::ingest::LogSpec {
        path: p.clone(),
        map: Some(m),
    };
    let e = mavid::ingest::load_log_detailed(&spec, &Default::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("far.toml")
            && e.contains("channel \"q\"")
            && e.contains("\"#60\"")
            && e.contains("ias, aoa"),
        "{e}"
    );
    // The CSV by index too.
    same_log(&reference.log, &load(dir.path(), &csv, &log_map(true)).log);
}

#[test]
fn a_mat_log_without_a_map_lists_its_variables() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = mat_file(
        &[
            ("fdata", W::Num(vec![2, 2], vec![0., 1., 2., 3.])),
            ("varlab", W::Rows(vec!["t".into(), "V".into()])),
        ],
        PLAIN,
    );
    let p = write(dir.path(), "flight.mat", &bytes);
    let spec = mavid::ingest::LogSpec {
        path: p.clone(),
        map: None,
    };
    let e = mavid::ingest::load_log_detailed(&spec, &Default::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("column map")
            && e.contains("fdata (double 2x2)")
            && e.contains("varlab (char 2x1)"),
        "{e}"
    );
    let o = common::run_mavid(&["log-info", p.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", common::stderr_of(&o));
    assert!(
        out.contains("fdata") && out.contains("2x2") && out.contains("char"),
        "{out}"
    );
}

// ------------------------------------------------------------------ parameter sets

/// The X8 file's layout (flat real scalars) with made-up values; C_L_alpha per degree in the
/// map, C_L_q normalised by V (rates = "V"), to exercise both conversions.
fn parameter_vars() -> Vec<(&'static str, W)> {
    vec![
        ("r_cg", col(&[0.0, 0.0, 0.0])),
        ("mass", num(2.5)),
        ("Jx", num(0.3)),
        ("Jy", num(0.2)),
        ("Jz", num(0.45)),
        ("Jxz", num(0.02)),
        ("S_wing", num(0.6)),
        ("b", num(1.8)),
        ("c", num(0.33)),
        ("C_L_0", num(0.1)),
        ("C_L_alpha", num(0.08)),
        ("C_L_q", num(2.0)),
        ("C_m_alpha", num(-0.5)),
        ("C_m_q", num(-1.2)),
        ("C_l_p", num(-0.4)),
        ("C_n_r", num(-0.07)),
        ("C_l_delta_a", num(0.12)),
        ("C_D_alpha2", num(1.0)),
        ("label", W::Str("made-up X8 layout".into())),
    ]
}

const PARAMETER_MAP: &str = r#"format = "mavid-parameter-map"
rates = "V"
[reference]
S = "S_wing"
b = "b"
c = "c"
[mass]
m = "mass"
Ixx = "Jx"
Iyy = "Jy"
Izz = "Jz"
Ixz = "Jxz"
[[term]]
variable = "C_L_0"
coef = "CL"
term = "1"
[[term]]
variable = "C_L_alpha"
coef = "CL"
term = "alpha"
unit = "per_deg"
[[term]]
variable = "C_L_q"
coef = "CL"
term = "q_hat"
[[term]]
variable = "C_m_alpha"
coef = "Cm"
term = "alpha"
unit = "per_rad"
[[term]]
variable = "C_m_q"
coef = "Cm"
term = "q_hat"
[[term]]
variable = "C_l_p"
coef = "Cl"
term = "p_hat"
[[term]]
variable = "C_n_r"
coef = "Cn"
term = "r_hat"
[[term]]
variable = "C_l_delta_a"
coef = "Cl"
term = "de_asy"
unit = "per_rad"
sign = -1
[[term]]
variable = "C_D_alpha2"
coef = "CD"
term = "alpha^2"
unit = "per_deg"
"#;

const PARAMETER_MANIFEST: &str = r#"format = "mavid-manifest"
name = "X8 layout"
[geometry]
S = 0.6
b = 1.8
c = 0.33
[mass]
m = "set"
inertia = "set"
[propulsion]
T0 = 0
T1 = 0
T2 = 0
[[source]]
name = "set"
kind = "parameters"
file = "set.mat"
map = "set_map.toml"
"#;

#[test]
fn a_parameter_set_builds_an_aircraft_with_the_mat_values() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "set.mat",
        &mat_file(&parameter_vars(), COMPRESSED),
    );
    write(dir.path(), "set_map.toml", PARAMETER_MAP.as_bytes());
    let man = write(dir.path(), "manifest.toml", PARAMETER_MANIFEST.as_bytes());
    let ch = mavid::build::Characterization::read(&man).unwrap();
    let (ac, _, _) = ch.build().unwrap();
    let v = |c: Coef, t: &str| {
        let t = Monomial::parse(t).unwrap();
        ac.aero
            .iter()
            .find(|a| a.coef == c && a.term == t)
            .unwrap_or_else(|| panic!("no {c} {t}"))
            .value
    };
    let deg = 180.0 / std::f64::consts::PI;
    assert_eq!(v(Coef::CL, "1"), 0.1);
    assert_eq!(v(Coef::CL, "alpha"), 0.08 * deg);
    assert_eq!(v(Coef::CD, "alpha^2"), 1.0 * deg * deg);
    // Rates normalised by V: C * (q c / V) = 2 C * (q c / 2V).
    assert_eq!(v(Coef::CL, "q_hat"), 4.0);
    assert_eq!(v(Coef::Cm, "q_hat"), -2.4);
    assert_eq!(v(Coef::Cl, "p_hat"), -0.8);
    assert_eq!(v(Coef::Cn, "r_hat"), -0.14);
    assert_eq!(v(Coef::Cm, "alpha"), -0.5);
    assert_eq!(v(Coef::Cl, "de_asy"), -0.12);
    assert_eq!(ac.aero.len(), 9);
    assert_eq!(ac.mass.m, 2.5);
    assert_eq!(
        [ac.mass.ixx, ac.mass.iyy, ac.mass.izz, ac.mass.ixz],
        [0.3, 0.2, 0.45, 0.02]
    );
    let src = ch.source("set").unwrap();
    assert_eq!(src.reference, Some((Some(0.6), Some(1.8), Some(0.33))));
}

#[test]
fn parameter_map_errors_name_the_file_the_entry_and_the_variable() {
    let dir = tempfile::tempdir().unwrap();
    let mat = write(dir.path(), "set.mat", &mat_file(&parameter_vars(), PLAIN));
    let err = |map: &str| {
        let m = write(dir.path(), "m.toml", map.as_bytes());
        mavid::ingest::params::read_parameters(&mat, &m)
            .unwrap_err()
            .to_string()
    };
    let e = err(&PARAMETER_MAP.replace("\"C_m_q\"", "\"C_m_qq\""));
    assert!(
        e.contains("set.mat") && e.contains("C_m_qq") && e.contains("C_m_q,"),
        "{e}"
    );
    let e = err(&PARAMETER_MAP.replace(
        "unit = \"per_deg\"\n[[term]]\nvariable = \"C_L_q\"",
        "[[term]]\nvariable = \"C_L_q\"",
    ));
    assert!(
        e.contains("m.toml") && e.contains("term \"C_L_alpha\"") && e.contains("unit missing"),
        "{e}"
    );
    let e = err(&PARAMETER_MAP.replace("rates = \"V\"\n", ""));
    assert!(e.contains("term \"C_L_q\"") && e.contains("rates"), "{e}");
    let e = err(&PARAMETER_MAP.replace("variable = \"C_L_0\"", "variable = \"label\""));
    assert!(e.contains("\"label\"") && e.contains("char 1x17"), "{e}");
    let e = err(&PARAMETER_MAP.replace("mavid-parameter-map", "mavid-column-map"));
    assert!(e.contains("expected \"mavid-parameter-map\""), "{e}");
}

#[test]
fn a_parameters_source_is_checked_by_the_manifest() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "set.mat", &mat_file(&parameter_vars(), PLAIN));
    let no_mass = PARAMETER_MAP.replace(
        "[mass]\nm = \"mass\"\nIxx = \"Jx\"\nIyy = \"Jy\"\nIzz = \"Jz\"\nIxz = \"Jxz\"\n",
        "",
    );
    write(dir.path(), "set_map.toml", no_mass.as_bytes());
    let man = write(dir.path(), "manifest.toml", PARAMETER_MANIFEST.as_bytes());
    let e = mavid::build::Characterization::read(&man).unwrap_err();
    assert!(
        e.contains("manifest.toml") && e.contains("[mass].m") && e.contains("gives no mass data"),
        "{e}"
    );
    let stray = PARAMETER_MANIFEST.replace(
        "map = \"set_map.toml\"",
        "map = \"set_map.toml\"\ncontrol_units = \"per_rad\"",
    );
    let man = write(dir.path(), "manifest.toml", stray.as_bytes());
    let e = mavid::build::load(&man).unwrap_err();
    assert!(
        e.contains("control_units") && e.contains("it takes file, map"),
        "{e}"
    );
    let nomap = PARAMETER_MANIFEST.replace("map = \"set_map.toml\"\n", "");
    let man = write(dir.path(), "manifest.toml", nomap.as_bytes());
    let e = mavid::build::load(&man).unwrap_err();
    assert!(
        e.contains("[[source]] \"set\".map") && e.contains("missing"),
        "{e}"
    );
}

#[test]
fn a_manifest_builds_cm_q_from_the_tornado_mat() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "set.mat",
        &mat_file(&parameter_vars(), COMPRESSED),
    );
    write(dir.path(), "set_map.toml", PARAMETER_MAP.as_bytes());
    let tornado = sample("tornado/iff-gsc_q1-Cx.mat");
    let text = format!(
        "{PARAMETER_MANIFEST}[[source]]\nname = \"vlm\"\nkind = \"tornado\"\nfile = {:?}\ncontrol_units = \"per_rad\"\n[model]\nCm = [\"alpha\", \"q_hat\"]\n[choose]\ndefault = [\"vlm\", \"set\"]\n",
        tornado.display().to_string()
    );
    let man = write(dir.path(), "manifest.toml", text.as_bytes());
    let (ac, _, _) = mavid::build::Characterization::read(&man)
        .unwrap()
        .build()
        .unwrap();
    let q = ac
        .aero
        .iter()
        .find(|a| a.coef == Coef::Cm && a.term == Monomial::parse("q_hat").unwrap())
        .unwrap();
    assert_eq!(q.value, -14.556101588509238);
    assert!(
        q.source.as_deref().unwrap().contains("Cm_Q"),
        "{:?}",
        q.source
    );
}
