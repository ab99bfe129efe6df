//! `mavid report` end to end: the AVCAAF manifest, a flight log made here, identification
//! results as plain data; the PDF's pages and text, and every SVG well-formed.

use mavid::controls::ControlSchedule;
use mavid::dynamics::{simulate, write_csv, InitialCondition, SimConfig};
use mavid::linear::trim::Condition;
use mavid::report::{self, Inputs};
use mavid::report::{IdentResults, IdentRow};
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// A 6 s log: the AVCAAF model from its trim, an elevator doublet at 1 s.
fn make_log(dir: &Path) -> PathBuf {
    let l = mavid::build::Characterization::read(&repo("avcaaf.toml")).unwrap();
    let (aircraft, _, _) = l.build().unwrap();
    let r = mavid::linear::analyze(
        &aircraft,
        mavid::environment::Atmosphere::Standard1976,
        &Condition::level(13.0, 100.0),
        mavid::linear::decoupled::Axes::Stability,
    )
    .unwrap();
    let t = &r.trim;
    let inputs = dir.join("inputs.csv");
    let mut csv = String::from("t,de_sym,de_asy,dr,thr\n");
    for k in 0..=600 {
        let time = k as f64 * 0.01;
        let d = if (1.0..1.5).contains(&time) {
            0.05
        } else if (1.5..2.0).contains(&time) {
            -0.05
        } else {
            0.0
        };
        csv.push_str(&format!("{time},{},0,0,{}\n", t.de_sym + d, t.thr));
    }
    std::fs::write(&inputs, csv).unwrap();
    let mut sched = ControlSchedule::read(&inputs).unwrap();
    let init = InitialCondition {
        v: 13.0,
        alpha: t.alpha,
        theta: t.theta,
        ..Default::default()
    };
    let cfg = SimConfig {
        dt: 0.001,
        rate: 100.0,
        duration: 6.0,
        atmosphere: mavid::environment::Atmosphere::Standard1976,
        wind_ned: nalgebra::Vector3::zeros(),
        bypass_actuators: true,
    };
    let res = simulate(&aircraft, &init, &mut sched, &cfg).unwrap();
    let log = dir.join("flight.csv");
    let mut buf = Vec::new();
    write_csv(&res.samples, &mut buf).unwrap();
    std::fs::write(&log, buf).unwrap();
    log
}

fn ident() -> IdentResults {
    IdentResults {
        method: "output error".into(),
        data: "flight.csv".into(),
        rows: vec![
            IdentRow {
                coef: "Cm".into(),
                term: "q_hat".into(),
                value: -6.1,
                sigma: Some(0.21),
                prior: Some(-6.0391),
                source: Some("output error on flight.csv".into()),
            },
            IdentRow {
                coef: "CL".into(),
                term: "alpha".into(),
                value: 4.9,
                sigma: None,
                prior: None,
                source: None,
            },
        ],
        notes: vec!["Cramér-Rao bounds scaled for coloured residuals".into()],
        held: Vec::new(),
    }
}

/// The repository's AVCAAF manifest with its sources read.
fn avcaaf() -> mavid::build::Characterization {
    mavid::build::Characterization::read(&repo("avcaaf.toml")).unwrap()
}

mod common;
use common::pdf::{page_count, pdf_text, squash};

fn have(tool: &str) -> bool {
    Command::new(tool).arg("-v").output().is_ok()
}

#[test]
fn report_writes_svgs_and_a_pdf_with_every_title_and_table_text() {
    let dir = tempfile::tempdir().unwrap();
    let log = make_log(dir.path());
    let inputs = Inputs {
        aircraft: None,
        log: Some(log),
        duration: Some(5.0),
        condition: Condition::level(13.0, 100.0),
        ident: Some(ident()),
        identified: None,
        flights: Vec::new(),
        discrepancy: None,
        frequency: Vec::new(),
    };
    let rep = report::assemble(&avcaaf(), &inputs).unwrap();
    let out = dir.path().join("reports/avcaaf");
    let w = report::write(&out, &rep, false).unwrap();

    // The sections that exist today, each once.
    let names: Vec<&str> = rep.figures.iter().map(|f| f.name.as_str()).collect();
    for n in [
        "tunnel_cl",
        "tunnel_cd",
        "tunnel_cm",
        "table_fits_tunnel",
        "table_sources",
        "table_components",
        "table_inertia",
        "table_trim",
        "table_modes",
        "s_plane",
        "mode_shapes",
        "time_histories",
        "table_identification",
    ] {
        assert_eq!(
            names.iter().filter(|x| **x == n).count(),
            1,
            "{n} in {names:?}"
        );
    }

    // Every SVG on disk is well-formed XML with text in it, and usvg can lay it out.
    let mut files: Vec<PathBuf> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let svgs: Vec<&PathBuf> = files
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        .collect();
    assert_eq!(svgs.len(), rep.figures.len());
    assert!(
        files
            .iter()
            .all(|p| !p.file_name().unwrap().to_string_lossy().ends_with(".tmp")),
        "temporary files left: {files:?}"
    );
    for p in &svgs {
        let text = std::fs::read_to_string(p).unwrap();
        let doc = usvg::roxmltree::Document::parse(&text)
            .unwrap_or_else(|e| panic!("{}: not well-formed: {e}", p.display()));
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        assert!(doc.descendants().any(|n| n.has_tag_name("text")));
        mavid::report::parse_svg(&text).unwrap();
    }

    // The PDF: one page per figure, every title and some table text present.
    let pdf = std::fs::read(&w.pdf).unwrap();
    assert!(pdf.starts_with(b"%PDF-"));
    assert_eq!(page_count(&pdf), rep.figures.len());
    assert_eq!(w.pages, rep.figures.len());
    assert!(
        String::from_utf8_lossy(&pdf).contains("/FontFile2"),
        "the font must be embedded"
    );
    let mut expected: Vec<String> = rep.figures.iter().map(|f| f.title.clone()).collect();
    expected.extend(
        [
            "Battery",
            "131.7",
            "Ixx",
            "short period",
            "dutch roll",
            "angle of attack α (deg)",
            "δe_sym",
            "tornado",
            "output error",
            "-6.10000 ± 0.21",
            "Re(λ)",
        ]
        .map(String::from),
    );
    let rust_text = squash(&pdf_text(&pdf));
    let mut texts = vec![("Rust extraction", rust_text)];
    if have("pdftotext") {
        let o = Command::new("pdftotext")
            .arg(&w.pdf)
            .arg("-")
            .output()
            .unwrap();
        assert!(o.status.success());
        texts.push(("pdftotext", squash(&String::from_utf8_lossy(&o.stdout))));
    }
    for (how, text) in &texts {
        for e in &expected {
            let e = squash(e);
            assert!(text.contains(&e), "{how}: \"{e}\" not in the PDF text");
        }
    }
    if have("pdftoppm") {
        let o = Command::new("pdftoppm")
            .args(["-r", "20", "-png", "-f", "1", "-l", "1"])
            .arg(&w.pdf)
            .arg(dir.path().join("page"))
            .output()
            .unwrap();
        assert!(o.status.success(), "pdftoppm cannot render the PDF");
    }
}

#[test]
fn report_command_writes_json_and_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let bin = env!("CARGO_BIN_EXE_mavid");
    let o = Command::new(bin)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["report", "--json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let files = v["files"].as_array().unwrap();
    assert_eq!(v["pages"].as_u64().unwrap() as usize, files.len());
    for f in files {
        assert!(Path::new(f["file"].as_str().unwrap()).exists());
        assert!(!f["title"].as_str().unwrap().is_empty());
    }
    assert!(out.join("report.pdf").exists());
    // No log given: said so, no time histories.
    assert!(v["notes"]
        .as_array()
        .unwrap()
        .iter()
        .any(|n| n.as_str().unwrap().contains("no --log")));
    let bad = Command::new(bin)
        .args(["report", "--manifest", "no/such.toml", "--out"])
        .arg(dir.path().join("x"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        !dir.path().join("x").exists(),
        "nothing written for unusable input"
    );
}

#[test]
fn plotted_fits_and_residuals_are_the_fits_of_mavid_fit() {
    let l = mavid::build::Characterization::read(&repo("avcaaf.toml")).unwrap();
    let fits = l.tunnel_fits();
    assert_eq!(fits.len(), 1);
    let (name, fitted) = fits[0];
    let (data, fits) = (&fitted.data, &fitted.fits);
    assert_eq!(name, "tunnel");
    for f in fits {
        let k = f.coef.index();
        let res: Vec<f64> = data
            .points
            .iter()
            .filter(|p| p.coef[k].is_finite())
            .map(|p| p.coef[k] - mavid::report::fit_value(f, &p.cond))
            .collect();
        assert_eq!(res.len(), f.n);
        let rms = (res.iter().map(|r| r * r).sum::<f64>() / res.len() as f64).sqrt();
        assert!(
            (rms - f.rms).abs() <= 1e-9 * f.rms.max(1e-12),
            "{}: residual RMS {rms} vs the fit's {}",
            f.coef,
            f.rms
        );
    }
    // The source table carries every source's value of a derivative Table 5-4 lists.
    let t = mavid::report::sources_table(&l);
    let row = t
        .rows
        .iter()
        .find(|r| r[0] == "Cm" && r[1] == "δe_sym")
        .expect("Cm de_sym row");
    assert!(row[2].starts_with("-1.41"), "tunnel Cm_de_sym: {row:?}");
    assert!(row[3].starts_with("-1.646"), "tornado Cm_de_sym: {row:?}");
}

#[test]
fn identification_results_come_in_as_plain_json() {
    let dir = tempfile::tempdir().unwrap();
    let results = dir.path().join("ident.json");
    std::fs::write(&results, serde_json::to_string(&ident()).unwrap()).unwrap();
    let out = dir.path().join("r");
    let o = Command::new(env!("CARGO_BIN_EXE_mavid"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["report", "--json", "--ident"])
        .arg(&results)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let ident_page = v["files"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["title"] == "Identification results (output error)")
        .expect("identification page");
    let svg = std::fs::read_to_string(ident_page["file"].as_str().unwrap()).unwrap();
    assert!(svg.contains("-6.10000 ± 0.21") && svg.contains("-6.03910"));
    std::fs::write(&results, "{\"method\": 3}").unwrap();
    let bad = Command::new(env!("CARGO_BIN_EXE_mavid"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["report", "--ident"])
        .arg(&results)
        .arg("--out")
        .arg(dir.path().join("y"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn report_draws_the_identified_replay_the_mission_track_and_the_discrepancy_section() {
    let dir = tempfile::tempdir().unwrap();
    let log = make_log(dir.path());
    // An "identified" model: the built one with a stronger pitch damping, revision 2.
    let l = mavid::build::Characterization::read(&repo("avcaaf.toml")).unwrap();
    let (built, _, _) = l.build().unwrap();
    let mut id = mavid::model::child_of(&built, "test", &[], vec!["Cm q_hat".into()]);
    for t in id.aero.iter_mut() {
        if t.coef == mavid::model::Coef::Cm && t.term.to_string() == "q_hat" {
            t.value *= 1.2;
        }
    }
    let id_path = dir.path().join("identified.toml");
    mavid::model::save(&id, &id_path, false).unwrap();
    let flights = mavid::report::fly_missions(
        &id,
        &[repo("missions/avcaaf_triangle.toml")],
        Some(&repo("gains/avcaaf.toml")),
    )
    .unwrap();
    assert_eq!(flights.len(), 1);
    assert!(flights[0].1.success);
    let n = 50;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.1).collect();
    let wave: Vec<f64> = t.iter().map(|x| x.sin()).collect();
    let disc = mavid::report::Discrepancy {
        log: "flight.csv".into(),
        theil_before: 0.31,
        theil_after: 0.08,
        channels: vec![mavid::report::ChannelHistory {
            y_desc: "pitch rate q (deg/s)".into(),
            t: t.clone(),
            measured: wave.clone(),
            before: wave.iter().map(|v| 1.3 * v).collect(),
            after: wave.iter().map(|v| 1.02 * v).collect(),
        }],
        effects: vec![mavid::report::EffectRow {
            effect: "pitch damping".into(),
            coef: "Cm".into(),
            term: "q_hat".into(),
            value: -7.2,
            sigma: Some(0.3),
            gap_before: 0.31,
            gap_after: 0.08,
        }],
    };
    let inputs = Inputs {
        aircraft: None,
        log: Some(log),
        duration: Some(5.0),
        condition: Condition::level(13.0, 100.0),
        ident: Some(ident()),
        identified: Some(id_path),
        flights: flights.into_iter().map(|f| f.0).collect(),
        discrepancy: Some(disc),
        frequency: Vec::new(),
    };
    let rep = report::assemble(&avcaaf(), &inputs).unwrap();
    let get = |name: &str| {
        rep.figures
            .iter()
            .find(|f| f.name == name)
            .unwrap_or_else(|| panic!("no {name}"))
    };
    let th = get("time_histories");
    assert!(
        th.svg.contains("identified model (revision 2)")
            && th.svg.contains("prior model (revision 1)")
    );
    let track = get("mission_track");
    assert_eq!(
        track.title,
        "Closed-loop mission track: avcaaf_triangle.toml (AVCAAF revision 2)"
    );
    for text in [
        "north (m)",
        "east (m)",
        "altitude h (m)",
        "capture radius",
        "3 of 3 laps",
    ] {
        assert!(track.svg.contains(text), "{text}");
    }
    let table = get("table_identification");
    for text in [
        "prior",
        "identified ± σ",
        "moved (σ)",
        "output error on flight.csv",
        "-0.3",
    ] {
        assert!(table.svg.contains(text), "{text}");
    }
    assert!(get("discrepancy_validation")
        .title
        .contains("0.310 → 0.080"));
    assert!(get("table_discrepancy_effects")
        .svg
        .contains("pitch damping"));
    let out = dir.path().join("r");
    let w = report::write(&out, &rep, false).unwrap();
    let pdf = std::fs::read(&w.pdf).unwrap();
    assert_eq!(page_count(&pdf), rep.figures.len());
    let text = squash(&pdf_text(&pdf));
    for f in &rep.figures {
        assert!(
            text.contains(&squash(&f.title)),
            "{} not in the PDF",
            f.title
        );
    }
    for (p, _) in &w.svgs {
        let s = std::fs::read_to_string(p).unwrap();
        usvg::roxmltree::Document::parse(&s).unwrap();
    }
}

#[test]
fn report_command_flies_a_mission_for_the_track() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = Command::new(env!("CARGO_BIN_EXE_mavid"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "report",
            "--json",
            "--mission",
            "missions/avcaaf_triangle.toml",
        ])
        .args(["--gains", "gains/avcaaf.toml", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["files"].as_array().unwrap().iter().any(|f| f["title"]
        .as_str()
        .unwrap()
        .starts_with("Closed-loop mission track: avcaaf_triangle.toml")));
}

#[test]
fn report_command_adds_bode_pages_of_the_log_beside_the_model() {
    let dir = tempfile::tempdir().unwrap();
    let run = |out: &str, extra: &[&str]| {
        let out = dir.path().join(out);
        let base = ["report", "--json", "--aircraft"];
        let truth = "flight_logs/avcaaf/avcaaf_truth.toml";
        let out = ["--out", out.to_str().unwrap()];
        let args: Vec<&str> = base
            .iter()
            .chain([&truth])
            .chain(extra)
            .chain(&out)
            .copied()
            .collect();
        common::run_mavid(&args)
    };
    let log = ["--log", "flight_logs/avcaaf/noisy.csv.gz"];
    let pairs = ["--response", "q/de_sym", "--response", "p/de_asy"];
    let segment = ["--from", "45", "--to", "75", "--band", "0.2,3"];
    let o = run("r", &[&log[..], &pairs, &segment].concat());
    assert_eq!(o.status.code(), Some(0), "{}", common::stderr_of(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let titles: Vec<&str> = v["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["title"].as_str().unwrap())
        .collect();
    for pair in ["q / de_sym", "p / de_asy"] {
        let title = format!("Frequency response {pair} from");
        assert!(titles.iter().any(|t| t.starts_with(&title)), "{titles:?}");
    }
    let o = run("bad", &["--response", "q/de_sym"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(common::stderr_of(&o).contains("--response needs --log"));
}

/// The report's fit table and the aircraft built from a copy of the repository's manifest whose
/// sweeps source says `extra` (paths made absolute).
fn fits_and_build(dir: &Path, name: &str, extra: &str) -> (String, Vec<(String, f64)>) {
    let p = common::manifest_copy(dir, name, |t| {
        t.replace("kind = \"sweeps\"", &format!("kind = \"sweeps\"\n{extra}"))
    });
    let c = mavid::build::Characterization::read(&p).unwrap();
    let (ac, _, _) = c.build().unwrap();
    let inputs = Inputs {
        aircraft: None,
        log: None,
        duration: None,
        condition: Condition::level(13.0, 100.0),
        ident: None,
        identified: None,
        flights: Vec::new(),
        discrepancy: None,
        frequency: Vec::new(),
    };
    let rep = report::assemble(&c, &inputs).unwrap();
    let table = rep
        .figures
        .iter()
        .find(|f| f.name == "table_fits_tunnel")
        .unwrap()
        .svg
        .clone();
    // Every tunnel term of the built aircraft is the value of the fit the report shows.
    let (_, fitted) = c.tunnel_fits()[0];
    let mut built = Vec::new();
    for t in &ac.aero {
        if !t.source.as_deref().unwrap_or("").starts_with("tunnel") {
            continue;
        }
        let f = fitted.fits.iter().find(|f| f.coef == t.coef).unwrap();
        let shown = f
            .terms
            .iter()
            .find(|x| x.term.as_ref() == Some(&t.term))
            .unwrap();
        assert_eq!(shown.value, t.value, "{} {}", t.coef, t.term);
        built.push((format!("{} {}", t.coef, t.term), t.value));
    }
    (table, built)
}

#[test]
fn a_sweeps_level_written_as_integer_or_float_gives_the_report_the_build_fits() {
    let dir = tempfile::tempdir().unwrap();
    let (int_table, int_built) = fits_and_build(dir.path(), "int.toml", "level = 1");
    let (float_table, float_built) = fits_and_build(dir.path(), "float.toml", "level = 1.0");
    assert_eq!(int_table, float_table);
    assert_eq!(int_built, float_built);
    // The level is applied (1 keeps every order the F-test would drop at the default 0.01).
    let (default_table, default_built) = fits_and_build(dir.path(), "default.toml", "");
    assert_ne!(int_table, default_table);
    assert_ne!(int_built, default_built);
}
