//! The command line as a user meets it: exit statuses (0 ok, 1 check failed, 2 unusable
//! input), errors that name the file and field, JSON with stable keys.

mod common;

use common::{flight, repo};
use serde_json::Value;
use std::process::{Command, Output};

fn mavid(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mavid"))
        .args(args)
        .output()
        .unwrap()
}

fn stdout_json(o: &Output) -> Value {
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&o.stdout)))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

#[test]
fn inspect_reports_a_valid_file() {
    let truth = flight("avcaaf_truth.toml");
    let o = mavid(&["inspect", truth.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v = stdout_json(&o);
    assert_eq!(v["valid"], true);
    assert_eq!(v["errors"].as_array().unwrap().len(), 0);
    assert_eq!(v["warnings"].as_array().unwrap().len(), 0);
    assert_eq!(v["geometry"]["S"], 0.0567);
    assert_eq!(v["mass"]["Ixz"], 3.798e-4);
    assert_eq!(v["terms"]["Cm"].as_array().unwrap().len(), 6);
    assert_eq!(v["terms"]["Cm"][1]["term"], "alpha");
    let human = mavid(&["inspect", truth.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&human.stdout);
    assert!(
        text.contains("AVCAAF revision 1") && text.contains("q_hat"),
        "{text}"
    );
}

#[test]
fn inspect_lists_every_error_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    let text = std::fs::read_to_string(flight("avcaaf_truth.toml"))
        .unwrap()
        .replacen("m = 0.540", "m = 0", 1)
        .replacen("term = \"dr\"", "term = \"rudder\"", 1)
        .replacen("S = 0.0567", "S = 5.67e-4", 1);
    std::fs::write(&bad, text).unwrap();
    let o = mavid(&["inspect", bad.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let v = stdout_json(&o);
    assert_eq!(v["valid"], false);
    let errors: Vec<String> = v["errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap().to_string())
        .collect();
    assert!(
        errors
            .iter()
            .any(|e| e.contains("[mass].m") && e.contains("positive")),
        "{errors:?}"
    );
    assert!(
        errors
            .iter()
            .any(|e| e.contains("unknown regressor \"rudder\"")),
        "{errors:?}"
    );
    // Any other command refuses the file with status 2 and says why on stderr.
    let o = mavid(&[
        "simulate",
        bad.to_str().unwrap(),
        "--inputs",
        repo("examples/avcaaf/maneuver.csv").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("bad.toml") && stderr(&o).contains("[mass].m"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn unreadable_input_exits_2() {
    let o = mavid(&["inspect", "/nonexistent/aircraft.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/nonexistent/aircraft.toml"));
    let o = mavid(&["simulate", "--bogus-flag"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn simulate_writes_every_log_column_and_a_json_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim.csv");
    let o = mavid(&[
        "simulate",
        repo("examples/avcaaf/aircraft.toml").to_str().unwrap(),
        "--inputs",
        repo("examples/avcaaf/maneuver.csv").to_str().unwrap(),
        "--speed",
        "13",
        "--alpha",
        "9.2411deg",
        "--duration",
        "5",
        "--rate",
        "50",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v = stdout_json(&o);
    assert_eq!(v["steps"], 5000);
    assert_eq!(v["samples"], 251);
    assert_eq!(v["duration"], 5.0);
    for k in [
        "V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "n", "e", "d", "h",
    ] {
        assert!(v["final"][k].is_number(), "final.{k} missing");
    }
    let (amin, amax) = (
        v["alpha_min"].as_f64().unwrap(),
        v["alpha_max"].as_f64().unwrap(),
    );
    assert!(amin < 9.2411f64.to_radians() && amax > 9.2411f64.to_radians());
    // The CSV reads back as a flight log with all the required columns.
    let log = mavid::ingest::FlightLog::read(&out).unwrap();
    assert_eq!(log.len(), 251);
    for c in mavid::ingest::OPTIONAL_COLUMNS
        .iter()
        .filter(|c| !["lat", "lon", "vn", "ve", "vd"].contains(c))
    {
        assert!(log.table.has(c), "column {c} missing");
    }
    // Trimmed start: level flight, about -9.7 m/s^2 on the accelerometer's z axis.
    assert!(
        (log.col("az")[0] + 9.68).abs() < 0.02,
        "az = {}",
        log.col("az")[0]
    );
    assert!(log.col("ax")[0].abs() < 2.0);
}

#[test]
fn simulate_names_a_missing_input_column() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = dir.path().join("in.csv");
    std::fs::write(&inputs, "t,de_l,de_r,thr\n0,0,0,0.3\n1,0,0,0.3\n").unwrap();
    let o = mavid(&[
        "simulate",
        flight("avcaaf_truth.toml").to_str().unwrap(),
        "--inputs",
        inputs.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("in.csv") && e.contains("missing column(s) dr"),
        "{e}"
    );
    std::fs::write(&inputs, "t,de_l,de_r,dr,thr\n0,0,0,0,0.3\n1,0,x,0,0.3\n").unwrap();
    let o = mavid(&[
        "simulate",
        flight("avcaaf_truth.toml").to_str().unwrap(),
        "--inputs",
        inputs.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("line 3") && e.contains("\"de_r\""), "{e}");
}

#[test]
fn table_atmosphere_refuses_altitudes_outside_table_2_1() {
    let o = mavid(&[
        "simulate",
        flight("avcaaf_truth.toml").to_str().unwrap(),
        "--inputs",
        repo("examples/avcaaf/maneuver.csv").to_str().unwrap(),
        "--altitude",
        "1500",
        "--atmosphere",
        "table",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("outside the thesis Table 2-1 range"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn diff_exits_1_on_differences_and_0_on_the_same_model() {
    let truth = flight("avcaaf_truth.toml");
    let base = flight("no_pitch_damping/base.toml");
    let o = mavid(&[
        "diff",
        truth.to_str().unwrap(),
        base.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let v = stdout_json(&o);
    assert_eq!(v["identical"], false);
    let removed = v["removed"].as_array().unwrap();
    assert_eq!(removed.len(), 1);
    assert_eq!(removed[0]["coef"], "Cm");
    assert_eq!(removed[0]["term"], "q_hat");
    assert_eq!(removed[0]["old_value"], -6.0391);
    assert!(
        v["added"].as_array().unwrap().is_empty() && v["changed"].as_array().unwrap().is_empty()
    );
    let same = mavid(&[
        "diff",
        truth.to_str().unwrap(),
        flight("no_pitch_damping/truth.toml").to_str().unwrap(),
    ]);
    assert_eq!(same.status.code(), Some(0));
}

#[test]
fn identify_writes_a_new_revision_with_sigmas_and_sources() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("identified.toml");
    let truth = flight("avcaaf_truth.toml");
    let log = flight("clean.csv.gz");
    let o = mavid(&[
        "identify",
        truth.to_str().unwrap(),
        "--log",
        log.to_str().unwrap(),
        "--method",
        "ee",
        "--to",
        "45",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v = stdout_json(&o);
    let cm = &v["coefficients"]["Cm"];
    assert!(cm["r2"].as_f64().unwrap() > 0.99);
    let q = cm["terms"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["term"] == "q_hat")
        .unwrap();
    assert!((q["value"].as_f64().unwrap() + 6.0391).abs() < 0.3, "{q}");
    assert!(q["sigma"].as_f64().unwrap() > 0.0);
    assert!(["linear", "hold", "next"].contains(&v["input"]["between"].as_str().unwrap()));
    assert_eq!(v["method"], "ee");
    assert_eq!(v["method_reason"], "given");
    let (model, _) = mavid::model::load(&out).unwrap();
    assert_eq!(model.revision, 2);
    assert_eq!(
        model.history.last().unwrap().inputs,
        vec![log.display().to_string()]
    );
    let t = model
        .term(
            mavid::model::Coef::Cm,
            &mavid::model::Monomial::parse("q_hat").unwrap(),
        )
        .unwrap();
    assert!(t.sigma.is_some() && t.source.as_deref().unwrap().contains("equation error"));
    // An existing output is kept without --force.
    let again = mavid(&[
        "identify",
        truth.to_str().unwrap(),
        "--log",
        log.to_str().unwrap(),
        "--method",
        "ee",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(again.status.code(), Some(2));
    assert!(stderr(&again).contains("--force"));
}

/// The truth file with the given principal moments (kg m^2) and no products of inertia.
fn with_inertia(dir: &std::path::Path, ixx: f64, iyy: f64, izz: f64) -> std::path::PathBuf {
    let text = std::fs::read_to_string(flight("avcaaf_truth.toml")).unwrap();
    let mut out = Vec::new();
    let mut in_mass = false;
    for line in text.lines() {
        if line.starts_with('[') {
            in_mass = line == "[mass]";
        }
        let key = line.split('=').next().unwrap_or("").trim();
        let value = match key {
            "Ixx" => Some(ixx),
            "Iyy" => Some(iyy),
            "Izz" => Some(izz),
            "Ixy" | "Ixz" | "Iyz" => Some(0.0),
            _ => None,
        };
        match value.filter(|_| in_mass) {
            Some(v) => out.push(format!("{key} = {v:e}")),
            None => out.push(line.to_string()),
        }
    }
    let p = dir.join(format!("inertia_{izz}.toml"));
    std::fs::write(&p, out.join("\n")).unwrap();
    p
}

#[test]
fn a_measured_inertia_just_outside_the_triangle_inequality_loads_with_a_warning() {
    // The UMN UltraStick 25e's published principal moments: 0.0692 + 0.0864 = 0.1556 < 0.1560,
    // short by 0.26% of the largest (a measurement's error, not an impossible body).
    let dir = tempfile::tempdir().unwrap();
    let p = with_inertia(dir.path(), 0.0692, 0.0864, 0.1560);
    let o = mavid(&["inspect", p.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v = stdout_json(&o);
    assert_eq!(v["valid"], true);
    let warnings: Vec<&str> = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(Value::as_str)
        .collect();
    assert!(
        warnings.iter().any(|w| w.contains("[mass]")
            && w.contains("triangle inequality")
            && w.contains("0.26%")),
        "{warnings:?}"
    );
    // Short by 3% of the largest: no measurement is that far off; an error, exit 1.
    let p = with_inertia(dir.path(), 0.0692, 0.0864, 0.1556 / 0.97);
    let o = mavid(&["inspect", p.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let errors = stdout_json(&o)["errors"].to_string();
    assert!(
        errors.contains("triangle inequality") && errors.contains("3.00%"),
        "{errors}"
    );
}

/// Output piped into a reader that has gone (`mavid ... | head` after head quit) ends the
/// process quietly, by SIGPIPE as other command-line tools end, not by a panic (exit 101).
#[cfg(unix)]
#[test]
fn a_closed_stdout_pipe_ends_the_process_without_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    const SIGPIPE: i32 = 13;
    let mut child = Command::new(env!("CARGO_BIN_EXE_mavid"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "simulate",
            "examples/avcaaf/aircraft.toml",
            "--inputs",
            "examples/avcaaf/maneuver.csv",
            "--speed",
            "13",
            "--alpha",
            "9.2411deg",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The reader goes before the simulation has printed anything.
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(o.status.signal(), Some(SIGPIPE), "{:?}: {stderr}", o.status);
}
