//! `mavid build` of the repo's AVCAAF manifest reproduces Table 5-4's chosen values, Table 5-3's
//! rate derivatives and Table 5-2's inertias (after the frame conversion), i.e. the aerodynamic
//! and mass content of flight_logs/avcaaf/avcaaf_truth.toml, which was written from the same
//! tables. Wind-tunnel terms come from fitting the reconstructed sweeps, so they match within
//! their fit sigmas rather than exactly.

use mavid::build;
use mavid::model::{self, Coef, Monomial};
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::manifest_copy;

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

#[test]
fn avcaaf_build_matches_the_thesis_tables_and_the_truth_file() {
    let l = build::Characterization::read(&repo("avcaaf.toml")).unwrap();
    let (ac, _choices, notes) = l.build().unwrap();
    for n in &notes {
        println!("note: {n}");
    }
    let (truth, _) = model::load(&repo("flight_logs/avcaaf/avcaaf_truth.toml")).unwrap();
    // Same term structure.
    let keys = |a: &model::Aircraft| {
        let mut v: Vec<String> = a
            .aero
            .iter()
            .map(|t| format!("{} {}", t.coef, t.term))
            .collect();
        v.sort();
        v
    };
    assert_eq!(keys(&ac), keys(&truth));
    println!("coef term         built      sigma      truth   (b-t)/sigma  source");
    for t in &truth.aero {
        let b = ac.term(t.coef, &t.term).unwrap();
        let src = b.source.as_deref().unwrap_or("");
        match b.sigma {
            Some(s) => {
                let k = (b.value - t.value) / s;
                println!(
                    "{:4} {:8} {:10.5} {:10.5} {:10.5} {:8.2}  {}",
                    t.coef,
                    t.term.to_string(),
                    b.value,
                    s,
                    t.value,
                    k,
                    &src[..src.len().min(40)]
                );
                assert!(
                    k.abs() < 3.0,
                    "{} {}: {} +- {} vs {}",
                    t.coef,
                    t.term,
                    b.value,
                    s,
                    t.value
                );
                assert!(src.starts_with("tunnel"), "{src}");
            }
            None => {
                println!(
                    "{:4} {:8} {:10.5} {:>10} {:10.5}     exact  {}",
                    t.coef,
                    t.term.to_string(),
                    b.value,
                    "-",
                    t.value,
                    &src[..src.len().min(40)]
                );
                assert!(
                    (b.value - t.value).abs() < 1e-12,
                    "{} {}: {} vs {}",
                    t.coef,
                    t.term,
                    b.value,
                    t.value
                );
            }
        }
    }
    // Table 5-4's bold choices and Table 5-3, exact where they come from Tornado.
    let tornado = [
        ("CD", "de_sym", 0.0274),
        ("CY", "beta", -0.7121),
        ("Cl", "beta", -0.0769),
        ("Cn", "beta", 0.31274),
        ("Cm", "q_hat", -6.0391),
        ("CY", "p_hat", -0.2920),
        ("CY", "r_hat", 0.7587),
        ("Cn", "p_hat", 0.0190),
        ("Cn", "r_hat", -0.3061),
        ("Cl", "p_hat", -0.3857),
        ("Cl", "r_hat", 0.3178),
    ];
    for (c, t, v) in tornado {
        let x = ac
            .term(Coef::parse(c).unwrap(), &Monomial::parse(t).unwrap())
            .unwrap();
        assert_eq!(x.value, v, "{c} {t}");
        assert!(x
            .source
            .as_deref()
            .unwrap()
            .contains("tornado/avcaaf_texport.txt"));
    }
    // Tunnel choices of Table 5-4 within 3 sigma of the published tunnel column.
    for (c, t, v) in [
        ("CL", "de_sym", 0.7833),
        ("Cm", "de_sym", -1.4177),
        ("CY", "dr", 0.1377),
        ("Cl", "dr", 0.0753),
        ("Cn", "dr", -0.3312),
        ("CY", "de_asy", 0.1556),
        ("Cl", "de_asy", -0.0675),
        ("Cn", "de_asy", -0.2920),
    ] {
        let x = ac
            .term(Coef::parse(c).unwrap(), &Monomial::parse(t).unwrap())
            .unwrap();
        let s = x.sigma.unwrap();
        assert!(
            (x.value - v).abs() < 3.0 * s,
            "{c} {t}: {} +- {s} vs {v}",
            x.value
        );
    }
    // Table 5-2 after the frame conversion; Table 1-1 mass and geometry.
    let (m, tm) = (ac.mass, truth.mass);
    println!(
        "mass: m {} Ixx {} Iyy {} Izz {} Ixy {} Ixz {} Iyz {}",
        m.m, m.ixx, m.iyy, m.izz, m.ixy, m.ixz, m.iyz
    );
    for (a, b) in [
        (m.m, tm.m),
        (m.ixx, tm.ixx),
        (m.iyy, tm.iyy),
        (m.izz, tm.izz),
        (m.ixy, tm.ixy),
        (m.ixz, tm.ixz),
        (m.iyz, tm.iyz),
    ] {
        assert!((a - b).abs() <= 1e-15, "{a} vs {b}");
    }
    assert_eq!(ac.geometry, truth.geometry);
    assert_eq!(ac.propulsion, truth.propulsion);
    assert_eq!(ac.actuators, truth.actuators);
}

#[test]
fn committed_example_aircraft_is_what_the_manifest_builds() {
    let (ac, _, _) = build::Characterization::read(&repo("avcaaf.toml"))
        .unwrap()
        .build()
        .unwrap();
    let (committed, warnings) = model::load(&repo("models/avcaaf.toml")).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(committed.aero, ac.aero);
    assert_eq!(committed.mass, ac.mass);
    assert_eq!(committed.geometry, ac.geometry);
    assert_eq!(committed.history.len(), 1);
}

#[test]
fn sources_flag_the_disagreements_table_5_4_shows() {
    let l = build::Characterization::read(&repo("avcaaf.toml")).unwrap();
    let rows = build::side_by_side(&l);
    let row = |c: &str, t: &str| {
        rows.iter()
            .find(|r| r.coef == Coef::parse(c).unwrap() && r.term == Monomial::parse(t).unwrap())
            .unwrap()
    };
    // The tunnel's beta derivatives against Tornado's: far apart.
    for (c, t) in [
        ("Cl", "beta"),
        ("Cn", "beta"),
        ("CY", "beta"),
        ("CY", "dr"),
        ("CD", "de_sym"),
    ] {
        assert!(!row(c, t).disagree.is_empty(), "{c} {t}");
    }
    // Within 10%: Cn dr (-0.3304 vs -0.3239), Cn de_asy, Cm de_sym (-1.418 vs -1.646 is 15%: 2 sigma
    // of 10% each is 0.31, so not flagged either).
    for (c, t) in [("Cn", "dr"), ("Cn", "de_asy"), ("Cm", "de_sym")] {
        assert!(
            row(c, t).disagree.is_empty(),
            "{c} {t}: {:?}",
            row(c, t).disagree
        );
    }
    assert_eq!(row("Cl", "beta").chosen.as_deref(), Some("tornado"));
    assert_eq!(row("Cl", "dr").chosen.as_deref(), Some("tunnel"));
    assert!(!row("CY", "alpha").in_model);
}

#[test]
fn build_cli_writes_revisions_and_never_overwrites_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("a.toml");
    let bin = env!("CARGO_BIN_EXE_mavid");
    let run = |extra: &[&str]| {
        let mut c = Command::new(bin);
        c.arg("build")
            .arg(repo("avcaaf.toml"))
            .arg("-o")
            .arg(&out)
            .args(extra);
        c.output().unwrap()
    };
    let o = run(&["--json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["revision"], 1);
    // The manifest's { value, source } texts reach the summary: S, b, c and T0, T1 (T2 is a
    // bare number).
    let texts = |key: &str| -> Vec<String> {
        v[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_str().unwrap().split(':').next().unwrap().to_string())
            .collect()
    };
    assert_eq!(texts("geometry_sources"), ["S", "b", "c"]);
    assert_eq!(texts("propulsion_sources"), ["T0", "T1"]);
    assert!(v["propulsion_sources"][0]
        .as_str()
        .unwrap()
        .contains("static thrust 3.2 N"));
    let first = std::fs::read_to_string(&out).unwrap();
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), first);
    let o = run(&["--force"]);
    assert_eq!(o.status.code(), Some(0));
    let (a1, _) = model::load(&repo("models/avcaaf.toml")).unwrap();
    let (a2, _) = model::load(&out).unwrap();
    assert_eq!(a2.revision, 2);
    assert_eq!(a2.history.len(), 2);
    assert_eq!(a2.aero, a1.aero);
    let parent_text = first.parse::<toml::Table>().unwrap();
    assert_eq!(parent_text["revision"].as_integer(), Some(1));
    let (p, _) = {
        let f = dir.path().join("p.toml");
        std::fs::write(&f, &first).unwrap();
        model::load(&f).unwrap()
    };
    assert_eq!(a2.parent, model::content_hash(&p));
}

#[test]
fn fit_cli_json_keys() {
    let bin = env!("CARGO_BIN_EXE_mavid");
    let o = Command::new(bin)
        .arg("fit")
        .arg(repo("wind_tunnel/avcaaf_alpha_sweeps.csv"))
        .arg("--json")
        .arg("--constrain")
        .arg("Cm:alpha<=-0.9")
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["fits"]["CL"]["order"], 2);
    assert_eq!(v["fits"]["Cm"]["order"], 3);
    assert!(v["fits"]["CL"]["r2"].as_f64().unwrap() > 0.99);
    let terms = v["fits"]["Cm"]["terms"].as_array().unwrap();
    let alpha = terms.iter().find(|t| t["term"] == "alpha").unwrap();
    assert!(alpha["value"].as_f64().unwrap() <= -0.9 + 1e-9);
    assert!(alpha["sigma"].as_f64().unwrap() > 0.0);
    assert_eq!(alpha["at_bound"], true);
    // A missing sweep file is unusable input, named.
    let o = Command::new(bin)
        .arg("fit")
        .arg("/nonexistent/s.csv")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/s.csv"));
}

#[test]
fn manifest_errors_name_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo("avcaaf.toml")).unwrap();
    let base = repo("");
    let fix = |t: &str| {
        t.replace(
            "\"wind_tunnel/",
            &format!("\"{}/wind_tunnel/", base.display()),
        )
        .replace("\"tornado/", &format!("\"{}/tornado/", base.display()))
        .replace("\"mass/", &format!("\"{}/mass/", base.display()))
    };
    let cases = [
        (
            text.replace("control_units = \"per_rad\"\n", ""),
            "control_units",
        ),
        (text.replace("products = \"integral\"\n", ""), "products"),
        (
            text.replace("\"Cl beta\" = \"tornado\"", "\"Cl beta\" = \"avl\""),
            "no aerodynamic source named \"avl\"",
        ),
        (
            text.replace("CL = [\"1\",", "CL = [\"CL_a\","),
            "[model].CL",
        ),
        (
            text.replace(
                "frame = \"x=fwd y=left z=up\"",
                "frame = \"x=fwd y=right z=up\"",
            ),
            "left-handed",
        ),
        (
            text.replace("kind = \"sweeps\"\n", "kind = \"sweeps\"\nlevel = 1.5\n"),
            "\"tunnel\".level: 1.5: a significance level is above 0 and at most 1",
        ),
        (
            text.replace("kind = \"sweeps\"\n", "kind = \"sweeps\"\nmax_order = 7\n"),
            "\"tunnel\".max_order: 7: the fit order is 0 ..= 4",
        ),
    ];
    // Where each error should point: the source's name line when a key is missing, the key's
    // own line otherwise.
    let line_of = |needle: &str| text.lines().position(|l| l.contains(needle)).unwrap() + 1;
    let lines = [
        line_of("name = \"tornado\""),
        line_of("name = \"cad\""),
        line_of("\"Cl beta\" ="),
        line_of("CL = [\"1\","),
        line_of("frame = \"x=fwd y=left z=up\""),
        line_of("name = \"tunnel\""),
        line_of("name = \"tunnel\""),
    ];
    for (i, (t, want)) in cases.iter().enumerate() {
        let p = dir.path().join(format!("m{i}.toml"));
        std::fs::write(&p, fix(t)).unwrap();
        let e = build::load(&p).unwrap_err();
        println!("{e}");
        assert!(
            e.contains(want) && e.contains(&format!("m{i}.toml")),
            "{want}: {e}"
        );
        assert!(e.contains(&format!("line {}", lines[i])), "{e}");
    }
}

#[test]
fn overrides_none_and_zero_values() {
    let dir = tempfile::tempdir().unwrap();
    let base = repo("");
    let text = std::fs::read_to_string(repo("avcaaf.toml"))
        .unwrap()
        .replace("\"wind_tunnel/", &format!("\"{}/wind_tunnel/", base.display()))
        .replace("\"tornado/", &format!("\"{}/tornado/", base.display()))
        .replace("\"mass/", &format!("\"{}/mass/", base.display()))
        .replace("CY = [\"beta\",", "CY = [\"alpha\", \"beta\",")
        .replace(
            "\"CD de_sym\" = \"tornado\"",
            "\"CD de_sym\" = \"tornado\"\n\"CL alpha\" = \"tornado\"\n\"Cm q_hat\" = \"none\"\n\"CY alpha\" = \"tornado\"",
        );
    let p = dir.path().join("m.toml");
    std::fs::write(&p, text).unwrap();
    let (ac, choices, notes) = build::Characterization::read(&p).unwrap().build().unwrap();
    let get = |c: &str, t: &str| ac.term(Coef::parse(c).unwrap(), &Monomial::parse(t).unwrap());
    assert_eq!(get("CL", "alpha").unwrap().value, 4.4486);
    assert!(get("CL", "alpha").unwrap().sigma.is_none());
    assert!(get("Cm", "q_hat").is_none());
    // Tornado's CY_alpha is 0: no term, and a note says so.
    assert!(get("CY", "alpha").is_none());
    assert!(
        notes
            .iter()
            .any(|n| n.contains("CY alpha") && n.contains("exactly 0")),
        "{notes:?}"
    );
    assert!(choices
        .iter()
        .any(|c| c.coef == Coef::Cm && c.source.is_none()));
}

#[test]
fn sources_cli_json() {
    let o = Command::new(env!("CARGO_BIN_EXE_mavid"))
        .arg("sources")
        .arg(repo("avcaaf.toml"))
        .arg("--alpha")
        .arg("5deg")
        .arg("--json")
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let d = v["derivatives"].as_array().unwrap();
    let clb = d
        .iter()
        .find(|r| r["coef"] == "Cl" && r["term"] == "beta")
        .unwrap();
    assert_eq!(clb["disagree"], true);
    assert_eq!(clb["chosen"], "tornado");
    assert_eq!(clb["values"]["tornado"]["value"], -0.0769);
    // dCL/dalpha of the tunnel polynomial at 5 deg: 4.9726 + 2 * 10.848 * 0.0873 = 6.87.
    let s = v["local_slopes"]["slopes"].as_array().unwrap();
    let cla = s
        .iter()
        .find(|x| x["derivative"] == "dCL/dalpha" && x["source"] == "tunnel")
        .unwrap();
    let got = cla["value"].as_f64().unwrap();
    let eq52 = 5.0342 + 2.0 * 10.5381 * 5f64.to_radians();
    println!("dCL/dalpha at 5 deg: fit {got:.4}, eq. 5.2 {eq52:.4}");
    assert!((got - eq52).abs() < 0.1, "{got} vs {eq52}");
}

/// Line (1-based) of the first line of the repository's manifest containing `needle`.
fn manifest_line(needle: &str) -> usize {
    let text = std::fs::read_to_string(repo("avcaaf.toml")).unwrap();
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn unknown_manifest_keys_are_errors_naming_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "kind = \"sweeps\"",
            "kind = \"sweeps\"\nlevle = 0.05",
            "[[source]] \"tunnel\".levle",
        ),
        ("version = 1", "version = 1\ncolour = \"red\"", "colour"),
        ("[mass]", "[mass]\nmass_g = 540", "[mass].mass_g"),
        (
            "{ column = \"2\", to = \"de_asy\" }",
            "{ column = \"2\", to = \"de_asy\", sing = 1 }",
            "[[source]] \"tornado\".controls #2.sing",
        ),
    ];
    for (i, (from, to, want)) in cases.iter().enumerate() {
        let p = manifest_copy(dir.path(), &format!("u{i}.toml"), |t| {
            t.replacen(from, to, 1)
        });
        let e = build::load(&p).unwrap_err();
        println!("{e}");
        let key = want.rsplit(['.', ' ']).next().unwrap();
        assert!(e.contains(&format!("u{i}.toml")), "{e}");
        assert!(e.contains(want), "{want}: {e}");
        assert!(e.contains(&format!("unknown field `{key}`")), "{e}");
    }
    // A key of another kind of source is refused too.
    let p = manifest_copy(dir.path(), "k.toml", |t| {
        t.replace(
            "control_units = \"per_rad\"",
            "control_units = \"per_rad\"\nlevel = 0.05",
        )
    });
    let e = build::load(&p).unwrap_err();
    assert!(
        e.contains("[[source]] \"tornado\".level: not a key of a tornado source"),
        "{e}"
    );
}

#[test]
fn a_manifest_value_of_the_wrong_type_names_its_field_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "kind = \"sweeps\"",
            "kind = \"sweeps\"\nlevel = \"high\"",
            "[[source]] \"tunnel\".level",
            manifest_line("kind = \"sweeps\"") + 1,
        ),
        (
            "S = { value = 0.0567,",
            "S = { value = \"small\",",
            "[geometry].S.value",
            manifest_line("S = { value"),
        ),
        (
            "de_limit = 0.3490658504",
            "de_limit = true",
            "[actuators].de_limit",
            manifest_line("de_limit ="),
        ),
        (
            "value = 3.0",
            "value = \"3\"",
            "[[source]] \"assumed\".term #1.value",
            manifest_line("value = 3.0"),
        ),
    ];
    for (i, (from, to, field, line)) in cases.iter().enumerate() {
        let p = manifest_copy(dir.path(), &format!("w{i}.toml"), |t| t.replace(from, to));
        let e = build::load(&p).unwrap_err();
        println!("{e}");
        assert!(
            e.contains(&format!("w{i}.toml: line {line}: {field}: invalid type")),
            "{e}"
        );
    }
    // TOML syntax errors say their line.
    let p = manifest_copy(dir.path(), "s.toml", |t| t.replace("T2 = 0.0", "T2 == 0.0"));
    let e = build::load(&p).unwrap_err();
    assert!(
        e.contains(&format!(
            "line {}: not valid TOML",
            manifest_line("T2 = 0.0")
        )),
        "{e}"
    );
}

#[test]
fn integer_and_float_numbers_load_alike() {
    let dir = tempfile::tempdir().unwrap();
    let as_int = manifest_copy(dir.path(), "i.toml", |t| {
        t.replace("T2 = 0.0", "T2 = 0")
            .replace("delay = 0.0", "delay = 0")
            .replace("value = 3.0", "value = 3")
    });
    let a = build::Characterization::read(&as_int)
        .unwrap()
        .build()
        .unwrap()
        .0;
    let b = build::Characterization::read(&repo("avcaaf.toml"))
        .unwrap()
        .build()
        .unwrap()
        .0;
    let values = |ac: &mavid::model::Aircraft| {
        ac.aero
            .iter()
            .map(|t| (t.coef, t.term.clone(), t.value, t.sigma))
            .collect::<Vec<_>>()
    };
    assert_eq!(values(&a), values(&b));
    assert_eq!(a.propulsion, b.propulsion);
    assert_eq!(a.actuators, b.actuators);
}

/// A manifest of AVL files only: the Supra's 3.52 stability file with its geometry file and its
/// body-axis file as cross-checks, the Allegro's mass file (inches and grams) for mass and
/// inertia.
fn avl_manifest(dir: &Path, geometry_zref_matches: bool) -> PathBuf {
    let data = |f: &str| repo(&format!("tests/data/avl/{f}")).display().to_string();
    let geometry = if geometry_zref_matches {
        let text = std::fs::read_to_string(data("AVLWrapper_supra.avl")).unwrap();
        let p = dir.join("supra.avl");
        std::fs::write(&p, text.replace("3.750  0.0   1.5", "3.750  0.0   0.0")).unwrap();
        p.display().to_string()
    } else {
        data("AVLWrapper_supra.avl")
    };
    let text = format!(
        r#"format = "mavid-manifest"
version = 1
name = "Supra"
[geometry]
S = 0.66709544
b = 3.400044
c = 0.19304
[mass]
m = "mass"
inertia = "mass"
[propulsion]
T0 = 0.0
T1 = 0.0
T2 = 0.0
[[source]]
name = "avl"
kind = "avl"
file = "{}"
control_units = "per_deg"
controls = [{{ control = "elevator", to = "de_sym" }}]
length_scale = 0.0254
geometry = "{geometry}"
body_axes = "{}"
[[source]]
name = "mass"
kind = "avl_mass"
file = "{}"
products = "integral"
"#,
        data("AVLWrapper_avl352_supra.st"),
        data("AVLWrapper_avl352_supra.sb"),
        data("allegro.mass")
    );
    let m = dir.join("supra.toml");
    std::fs::write(&m, text).unwrap();
    m
}

#[test]
fn avl_sources_mass_file_and_cross_checks_build_an_aircraft() {
    let dir = tempfile::tempdir().unwrap();
    let l = build::Characterization::read(&avl_manifest(dir.path(), true)).unwrap();
    let avl = l.source("avl").unwrap();
    assert!(avl.anomalies.is_empty(), "{:?}", avl.anomalies);
    assert!(avl
        .notes
        .iter()
        .any(|n| n.contains("27 body-axis derivatives agree")));
    assert!(avl
        .notes
        .iter()
        .any(|n| n.contains("agree with the geometry file")));
    // Sref 1034 in^2 and Bref 133.86 in in metres match [geometry]: no reference note.
    let (ac, _, notes) = l.build().unwrap();
    assert!(!notes.iter().any(|n| n.contains("reference")), "{notes:?}");
    // Mass and inertia from the AVL mass file (0.514 kg; Ixx by the parallel-axis sum).
    assert!((ac.mass.m - 0.514).abs() < 1e-12);
    assert!((ac.mass.ixx - 0.063_915_633_433_696_5).abs() < 1e-12);
    // Cm0 with the elevator's trim deflection taken out (0.0147, by hand from the .st).
    let cm0 = ac
        .aero
        .iter()
        .find(|t| t.coef == Coef::Cm && t.term == Monomial::constant())
        .unwrap();
    assert!((cm0.value - 0.0147).abs() < 5e-5, "{}", cm0.value);

    // The unchanged geometry file puts Zref at 1.5 in, the run at 0: an anomaly naming it.
    let dir2 = tempfile::tempdir().unwrap();
    let l = build::Characterization::read(&avl_manifest(dir2.path(), false)).unwrap();
    let an = &l.source("avl").unwrap().anomalies;
    assert!(an.len() == 1 && an[0].contains("Zref 0 in"), "{an:?}");
}
