//! `mavid identify --stepwise / --candidate / --bound` from the command line: the JSON keys,
//! the written revision, and errors that name the flag and the reason.

mod common;

use common::flight;
use serde_json::Value;
use std::process::{Command, Output};

fn mavid(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mavid"))
        .args(args)
        .output()
        .unwrap()
}

fn json(o: &Output) -> Value {
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&o.stdout)))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn base_args<'a>(truth: &'a str, log: &'a str) -> Vec<&'a str> {
    vec![
        "identify", truth, "--log", log, "--method", "ee", "--to", "45", "--json",
    ]
}

fn terms_of(c: &Value) -> Vec<String> {
    c["terms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["term"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn stepwise_reports_its_steps_and_writes_only_the_selected_terms() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("stepwise.toml");
    let truth = flight("avcaaf_truth.toml");
    let log = flight("clean.csv.gz");
    let (t, l) = (truth.to_str().unwrap(), log.to_str().unwrap());
    let mut args = base_args(t, l);
    args.extend([
        "--stepwise",
        "--candidate",
        "Cm:alpha_dot_hat",
        "--candidate",
        "Cn:p_hat",
        "--out",
        out.to_str().unwrap(),
    ]);
    let o = mavid(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v = json(&o);
    let (model, _) = mavid::model::load(&out).unwrap();
    for (coef, c) in v["coefficients"].as_object().unwrap() {
        let steps = c["stepwise"].as_array().unwrap();
        assert!(!steps.is_empty(), "{coef}");
        let mut net: Vec<String> = Vec::new();
        let mut last_pse = f64::INFINITY;
        for s in steps {
            let term = s["term"].as_str().unwrap().to_string();
            let f = s["f"].as_f64().unwrap();
            let pse = s["pse"].as_f64().unwrap();
            match s["action"].as_str().unwrap() {
                "enter" => {
                    // An entry passes F-to-enter and lowers the predicted squared error.
                    assert!(f >= 4.0, "{coef} {term}: F {f}");
                    assert!(pse < last_pse, "{coef} {term}: PSE {pse} after {last_pse}");
                    net.push(term);
                }
                "remove" => {
                    assert!(f < 3.9, "{coef} {term}: F {f}");
                    net.retain(|x| *x != term);
                }
                a => panic!("{coef}: action {a}"),
            }
            last_pse = pse;
        }
        // The terms are the constant (always kept) and the net selection, and the written
        // revision has exactly these.
        let mut terms = terms_of(c);
        terms.retain(|x| x != "1");
        net.sort();
        terms.sort();
        assert_eq!(terms, net, "{coef}");
        let coef = mavid::model::Coef::parse(coef).unwrap();
        let mut written: Vec<String> = model.terms_of(coef).map(|t| t.term.to_string()).collect();
        let mut listed = terms_of(c);
        written.sort();
        listed.sort();
        assert_eq!(written, listed, "{coef}");
    }
    // The primary derivatives are all selected on the clean flight.
    for (coef, term) in [
        ("Cm", "q_hat"),
        ("Cm", "de_sym"),
        ("Cl", "beta"),
        ("Cl", "p_hat"),
        ("Cl", "de_asy"),
        ("Cn", "beta"),
        ("Cn", "r_hat"),
        ("Cn", "dr"),
    ] {
        assert!(
            terms_of(&v["coefficients"][coef]).contains(&term.to_string()),
            "{coef} {term}"
        );
    }
    // The constant of Cm is kept though it is no candidate.
    assert!(terms_of(&v["coefficients"]["Cm"]).contains(&"1".to_string()));
    // A dropped term is recorded in the history.
    let hist = model.history.last().unwrap();
    assert!(
        hist.changes.iter().any(|c| c.contains("(stepwise)")),
        "{hist:?}"
    );
}

#[test]
fn a_bound_holds_pitch_damping_and_is_reported_active() {
    let truth = flight("avcaaf_truth.toml");
    let log = flight("clean.csv.gz");
    let (t, l) = (truth.to_str().unwrap(), log.to_str().unwrap());
    let free = mavid(&base_args(t, l));
    assert_eq!(free.status.code(), Some(0), "{}", stderr(&free));
    let free = json(&free);
    let q_free = free["coefficients"]["Cm"]["terms"]
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["term"] == "q_hat")
        .unwrap()["value"]
        .as_f64()
        .unwrap();
    // The flight says about -6.1: a bound at -7 must hold it there.
    assert!(q_free > -7.0);
    let mut args = base_args(t, l);
    args.extend(["--bound", "Cm:q_hat::-7", "--bound", "Cn:r_hat:-1:0"]);
    let o = mavid(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v = json(&o);
    let cm = &v["coefficients"]["Cm"];
    let q = cm["terms"]
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["term"] == "q_hat")
        .unwrap();
    assert_eq!(q["value"].as_f64().unwrap(), -7.0);
    assert!(q["sigma"].as_f64().unwrap() > 0.0);
    let b = &cm["bounds"][0];
    assert_eq!(b["term"], "q_hat");
    assert_eq!(b["active"], "upper");
    assert!(b["lo"].is_null());
    assert_eq!(b["hi"].as_f64().unwrap(), -7.0);
    assert!((b["unconstrained"].as_f64().unwrap() - q_free).abs() < 1e-12);
    // Inside its bounds, Cn r_hat is free and unchanged.
    let bn = &v["coefficients"]["Cn"]["bounds"][0];
    assert!(bn["active"].is_null());
    assert_eq!(
        v["coefficients"]["Cn"]["terms"],
        free["coefficients"]["Cn"]["terms"]
    );
    // Holding q_hat costs fit.
    assert!(cm["r2"].as_f64().unwrap() < free["coefficients"]["Cm"]["r2"].as_f64().unwrap());
}

#[test]
fn bad_bounds_and_candidates_are_refused_with_the_reason() {
    let truth = flight("avcaaf_truth.toml");
    let log = flight("clean.csv.gz");
    let (t, l) = (truth.to_str().unwrap(), log.to_str().unwrap());
    for (flag, value, says) in [
        ("--bound", "Cm:q_hat:x:", "LO 'x' is not a finite number"),
        ("--bound", "Cm:q_hat:1:0", "LO 1 is above HI 0"),
        ("--bound", "Cm:q_hat::", "give LO, HI or both"),
        ("--bound", "Cm:q_hat", "expected COEF:TERM:LO:HI"),
        ("--bound", "Cx:alpha::0", "unknown coefficient 'Cx'"),
        ("--bound", "Cm:foo::0", "term 'foo'"),
        (
            "--bound",
            "Cm:alpha_dot_hat::0",
            "Cm has no term alpha_dot_hat",
        ),
        ("--candidate", "Cm:bogus", "term 'bogus'"),
        ("--candidate", "Cm", "expected COEF:TERM"),
    ] {
        let o = mavid(&[
            "identify",
            t,
            "--log",
            l,
            "--method",
            "ee",
            "--stepwise",
            flag,
            value,
        ]);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}");
        let e = stderr(&o);
        assert!(
            e.contains(&format!("{flag} {value}")) && e.contains(says),
            "{flag} {value}: {e}"
        );
    }
}

#[test]
fn correct_leaves_a_log_the_still_air_reconstruction_cannot_fit() {
    let truth = flight("avcaaf_truth.toml");
    let truth = truth.to_str().unwrap();
    let values = |o: &Output| -> Vec<f64> {
        let j = json(o);
        let mut v = Vec::new();
        for c in j["coefficients"].as_object().unwrap().values() {
            for t in c["terms"].as_array().unwrap() {
                v.push(t["value"].as_f64().unwrap());
            }
        }
        v
    };
    // Turbulence: the reconstruction's misfit would pass for a vane scale factor of -99%.
    let log = flight("turbulent.csv.gz");
    let plain = mavid(&base_args(truth, log.to_str().unwrap()));
    let mut args = base_args(truth, log.to_str().unwrap());
    args.push("--correct");
    let corrected = mavid(&args);
    assert!(corrected.status.success(), "{}", stderr(&corrected));
    assert!(
        stderr(&corrected)
            .contains("not corrected: the still-air flight-path reconstruction does not fit"),
        "{}",
        stderr(&corrected)
    );
    let c = &json(&corrected)["compatibility"][0];
    assert_eq!(c["fits_still_air"], Value::Bool(false));
    assert_eq!(
        values(&plain),
        values(&corrected),
        "the log must be left as it is"
    );
    // Still air with sensor noise only: corrected (and the estimates are small).
    let log = flight("noisy.csv.gz");
    let mut args = base_args(truth, log.to_str().unwrap());
    args.push("--correct");
    let o = mavid(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("not corrected"), "{}", stderr(&o));
    assert_eq!(
        json(&o)["compatibility"][0]["fits_still_air"],
        Value::Bool(true)
    );
}

/// A log without vanes (real/wind.csv.gz): identify reconstructs its air data and says what it
/// found under `air_data`; `mavid reconstruct` writes the log with the reconstructed columns;
/// a log with neither vanes nor velocity or position is refused naming alpha and beta.
#[test]
fn vaneless_log_is_reconstructed_and_reported() {
    let truth = flight("real/truth.toml").display().to_string();
    let log = flight("real/wind.csv.gz").display().to_string();
    let o = mavid(&[
        "identify", &truth, "--log", &log, "--method", "ee", "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json(&o);
    let a = &v["air_data"];
    for (k, truth) in [(0, 1.5), (1, -3.0), (2, 0.0)] {
        let w = a["wind"][k].as_f64().unwrap();
        assert!((w - truth).abs() < 0.3, "wind[{k}] = {w}");
        assert!(a["wind_sigma"][k].as_f64().unwrap() > 0.0);
    }
    let gyro = a["biases"]["gyro"].as_array().unwrap();
    assert!((gyro[0].as_f64().unwrap() - 0.004).abs() < 5e-4);
    assert!((a["biases"]["pitot_scale"].as_f64().unwrap() - 1.0).abs() < 0.03);
    assert!(a["rms"]["V"].as_f64().unwrap() > 0.0);
    assert_eq!(a["sideslip"], "side force");
    let cl_p = &v["coefficients"]["Cl"]["terms"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["term"] == "p_hat")
        .unwrap()
        .clone();
    let (s, s_air) = (
        cl_p["sigma"].as_f64().unwrap(),
        cl_p["sigma_air_data"].as_f64().unwrap(),
    );
    assert!(
        s_air > 0.0 && s_air < s,
        "sigma {s}, from the air data {s_air}"
    );

    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec.csv");
    let o = mavid(&[
        "reconstruct",
        &log,
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(json(&o)["sideslip"], "prior");
    let rec = mavid::ingest::FlightLog::read(&out).unwrap();
    for c in [
        "alpha", "beta", "u", "v", "w", "V_pitot", "wind_n", "wind_e", "wind_d",
    ] {
        assert!(rec.table.has(c), "{c} missing");
    }
    let again = mavid(&["reconstruct", &log, "--out", out.to_str().unwrap()]);
    assert_eq!(again.status.code(), Some(2));
    assert!(stderr(&again).contains("already exists"));

    let bare = dir.path().join("bare.csv");
    std::fs::write(
        &bare,
        "t,V,p,q,r,phi,theta,psi,ax,ay,az,de_l,de_r,dr,thr\n0,13,0,0,0,0,0.16,0,0,0,-9.8,0,0,0,0.3\n",
    )
    .unwrap();
    let o = mavid(&[
        "identify",
        &truth,
        "--log",
        bare.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("alpha, beta"), "{}", stderr(&o));
}

/// The clean log's text with the columns `drop` left out and the field of `blank` (column,
/// 0-based data row) emptied.
fn clean_log_text(drop: &[&str], blank: Option<(&str, usize)>) -> String {
    use std::io::Read;
    let mut text = String::new();
    flate2::read::GzDecoder::new(std::fs::File::open(flight("clean.csv.gz")).unwrap())
        .read_to_string(&mut text)
        .unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let kept: Vec<usize> = (0..header.len())
        .filter(|&j| !drop.contains(&header[j]))
        .collect();
    let row_of = |fields: &[&str]| {
        kept.iter()
            .map(|&j| fields[j])
            .collect::<Vec<_>>()
            .join(",")
    };
    let mut out = row_of(&header) + "\n";
    for (i, line) in lines.enumerate() {
        let mut fields: Vec<&str> = line.split(',').collect();
        if let Some((c, row)) = blank {
            if row == i {
                fields[header.iter().position(|h| *h == c).unwrap()] = "";
            }
        }
        out += &(row_of(&fields) + "\n");
    }
    out
}

#[test]
fn equation_error_is_the_same_without_the_columns_it_does_not_use() {
    let truth = flight("avcaaf_truth.toml").display().to_string();
    let dir = tempfile::tempdir().unwrap();
    let (full, lean) = (dir.path().join("full.csv"), dir.path().join("lean.csv"));
    std::fs::write(&full, clean_log_text(&[], None)).unwrap();
    std::fs::write(&lean, clean_log_text(&["u", "v", "w", "n", "e"], None)).unwrap();
    let run = |log: &std::path::Path| {
        let o = mavid(&base_args(&truth, log.to_str().unwrap()));
        assert!(o.status.success(), "{}", stderr(&o));
        json(&o)
    };
    let (a, b) = (run(&full), run(&lean));
    assert_eq!(a["coefficients"], b["coefficients"]);
    assert_eq!(a["input"], b["input"]);
}

#[test]
fn a_missing_surface_value_through_the_actuators_is_an_error_naming_its_line() {
    let truth = flight("avcaaf_truth.toml").display().to_string();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("gap.csv");
    std::fs::write(&log, clean_log_text(&[], Some(("de_l", 499)))).unwrap();
    let mut args = base_args(&truth, log.to_str().unwrap());
    args.extend(["--between-samples", "next"]);
    let o = mavid(&args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("first at line 501") && !e.contains("panicked"),
        "{e}"
    );
}
