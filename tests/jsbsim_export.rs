//! `mavid export jsbsim`: the exported aircraft, flown by JSBSim (its Python package,
//! tests/jsbsim/fly.py), must fly as `mavid simulate` flies the aircraft file: from the same
//! trim, with the same elevator and rudder doublets, every state within 2 % of its swing over
//! 8 s. A sign, axis, unit or inertia-convention error in the export shows here at once.
//!
//! Without the jsbsim Python package the cross-check is skipped with a message, unless
//! MAVID_REQUIRE_JSBSIM=1 (as in CI), which makes it fail.

mod common;

use common::{flight, repo, run_mavid, stderr_of};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// Largest error allowed, as a share of the state's swing over the flight.
const SHARE_OF_SWING: f64 = 0.02;
/// Length of the compared flight (s).
const DURATION: f64 = 8.0;
/// The states compared (fly.py's names): airspeed, angles, rates, attitude, position.
const STATES: [&str; 12] = [
    "V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "n", "e", "h",
];

/// Whether `python3 -c "import jsbsim"` works; when it does not, the cross-check is skipped
/// (with a message) or, with MAVID_REQUIRE_JSBSIM=1, fails.
fn jsbsim_available() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import jsbsim, numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        let required = std::env::var("MAVID_REQUIRE_JSBSIM").is_ok_and(|v| v == "1");
        assert!(
            !required,
            "MAVID_REQUIRE_JSBSIM=1 but `python3 -c \"import jsbsim, numpy\"` fails: \
             pip install jsbsim==1.3.3"
        );
        // Straight to stderr, past the test harness's capture, so a plain `cargo test`
        // shows it.
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "skipped: the JSBSim cross-check needs python3 with the jsbsim package \
             (pip install jsbsim==1.3.3); set MAVID_REQUIRE_JSBSIM=1 to make its absence fail"
        );
    }
    ok
}

/// Runs mavid with `args`, asserting success; its stdout.
fn mavid_ok(args: &[&str]) -> String {
    let o = run_mavid(args);
    assert!(o.status.success(), "mavid {args:?}: {}", stderr_of(&o));
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// The control CSV: the trim, an elevator doublet at 1 s (+-0.04 rad, 0.25 s halves) and a
/// rudder doublet at 4 s (+-0.08 rad, 0.2 s halves); each row held until the next.
fn controls(trim: &Value, path: &Path) {
    let g = |k: &str| trim[k].as_f64().unwrap();
    let (de, da, dr, thr) = (g("de_sym"), g("de_asy"), g("dr"), g("thr"));
    let rows = [
        (0.0, 0.0, 0.0),
        (1.0, 0.04, 0.0),
        (1.25, -0.04, 0.0),
        (1.5, 0.0, 0.0),
        (4.0, 0.0, 0.08),
        (4.2, 0.0, -0.08),
        (4.4, 0.0, 0.0),
        (DURATION, 0.0, 0.0),
    ];
    let mut text = String::from("t,de_l,de_r,dr,thr\n");
    for (t, e, r) in rows {
        let (l, rr) = (de + da + e, de - da + e);
        text.push_str(&format!("{t:?},{l:?},{rr:?},{:?},{thr:?}\n", dr + r));
    }
    std::fs::write(path, text).unwrap();
}

/// Flies the export in JSBSim (fly.py) against mavid's CSV; the report JSON.
fn fly(dir: &Path, trim: &Path, inputs: &Path, sim: &Path) -> Value {
    let report = dir.join("report.json");
    let script = repo("tests/jsbsim/fly.py");
    let o = Command::new("python3")
        .arg(&script)
        .arg(dir.join("aircraft"))
        .arg("avcaaf")
        .args([trim, inputs, sim, &report])
        .arg(dir.join("jsbsim.csv"))
        .output()
        .unwrap();
    assert!(o.status.success(), "fly.py: {}", stderr_of(&o));
    serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap()
}

/// JSBSim's inertia tensor must be mavid's (the product-of-inertia signs).
fn check_inertia(report: &Value, truth: &Path) {
    let (a, _) = mavid::model::load(truth).unwrap();
    let j = a.mass.tensor();
    for i in 0..3 {
        for k in 0..3 {
            let got = report["inertia_kg_m2"][i][k].as_f64().unwrap();
            assert!(
                (got - j[(i, k)]).abs() <= 1e-9 * j[(i, i)],
                "J[{i}][{k}]: JSBSim {got}, mavid {}",
                j[(i, k)]
            );
        }
    }
}

/// Exports `truth`, trims it, flies the doublets in mavid and in JSBSim and compares; prints
/// the per-state figures and fails on any state off by 2 % of its swing or more.
fn cross_check(truth_path: &Path) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let truth = truth_path.to_str().unwrap();
    let out = dir.join("aircraft");
    mavid_ok(&["export", "jsbsim", truth, "--out", out.to_str().unwrap()]);
    let trim_text = mavid_ok(&[
        "trim",
        truth,
        "--speed",
        "13",
        "--altitude",
        "100",
        "--json",
    ]);
    let trim: Value = serde_json::from_str(&trim_text).unwrap();
    let trim_path = dir.join("trim.json");
    std::fs::write(&trim_path, &trim_text).unwrap();
    let inputs = dir.join("controls.csv");
    controls(&trim, &inputs);
    let sim = dir.join("mavid.csv");
    let alpha = trim["alpha"].as_f64().unwrap().to_string();
    let theta = trim["theta"].as_f64().unwrap().to_string();
    // A trim with a propulsion moment (a motor torque) flies with some sideslip.
    let beta = trim["beta"].as_f64().unwrap().to_string();
    let phi = trim["phi"].as_f64().unwrap().to_string();
    mavid_ok(&[
        "simulate",
        truth,
        "--inputs",
        inputs.to_str().unwrap(),
        "--speed",
        "13",
        "--alpha",
        &alpha,
        "--theta",
        &theta,
        "--beta",
        &beta,
        "--phi",
        &phi,
        "--altitude",
        "100",
        "--between-samples",
        "hold",
        "--dt",
        "0.001",
        "--rate",
        "100",
        "--out",
        sim.to_str().unwrap(),
    ]);
    let report = fly(dir, &trim_path, &inputs, &sim);
    assert_eq!(report["samples"].as_u64(), Some(801));
    check_inertia(&report, truth_path);
    println!("{truth}\nstate   max |JSBSim - mavid|   swing       error/swing");
    let mut failed = Vec::new();
    for s in STATES {
        let r = &report["states"][s];
        let (e, w, ratio) = (
            r["max_error"].as_f64().unwrap(),
            r["swing"].as_f64().unwrap(),
            r["ratio"].as_f64().unwrap(),
        );
        println!("{s:<7} {e:>20.6e}   {w:>10.6}   {:>9.3} %", 100.0 * ratio);
        if ratio.is_nan() || ratio >= SHARE_OF_SWING {
            failed.push(s);
        }
    }
    println!(
        "density at 100 m: JSBSim {:.6} kg/m^3; gravity {:.6} m/s^2",
        report["rho_kg_m3"].as_f64().unwrap(),
        report["gravity_m_s2"].as_f64().unwrap()
    );
    assert!(
        failed.is_empty(),
        "off by more than 2 % of the swing: {failed:?}"
    );
}

#[test]
fn exported_avcaaf_flies_in_jsbsim_as_in_mavid() {
    if jsbsim_available() {
        cross_check(&flight("avcaaf_truth.toml"));
    }
}

/// The same with a 30 ms servo delay: JSBSim's delay lines (started full of the trim) and
/// their frame count.
#[test]
fn exported_delay_flies_in_jsbsim_as_in_mavid() {
    if jsbsim_available() {
        cross_check(&flight("real/truth.toml"));
    }
}

/// The same with the 30 ms delay and a 50 ms first-order lag ahead of the rate limit (JSBSim's
/// lag is the bilinear discretisation, mavid's the exact one for a held input).
#[test]
fn exported_lag_flies_in_jsbsim_as_in_mavid() {
    if !jsbsim_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(flight("real/truth.toml")).unwrap();
    assert!(text.contains("\ndelay = 0.03\n"));
    let path = tmp.path().join("lag.toml");
    std::fs::write(
        &path,
        text.replace("\ndelay = 0.03\n", "\ndelay = 0.03\nlag = 0.05\n"),
    )
    .unwrap();
    cross_check(&path);
}

/// A thrust line 3 cm below the CG, tilted 3 deg up and 1 deg right, a motor torque and a
/// spinning rotor: JSBSim's external force at its location (r x F), the torque and the three
/// gyroscopic moments must fly as mavid's propulsion does.
#[test]
fn exported_propulsion_geometry_flies_in_jsbsim_as_in_mavid() {
    if !jsbsim_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(flight("avcaaf_truth.toml")).unwrap();
    let keys = "T2 = 0.0\nthrust_x = 0.05\nthrust_z = 0.03\nthrust_angle = 0.05\n\
                thrust_yaw = 0.02\ntorque_per_thrust = -0.01\nrotor_inertia = 2e-5\n\
                rotor_speed = 1500.0\n";
    assert!(text.contains("T2 = 0.0\n"));
    let path = tmp.path().join("geared.toml");
    std::fs::write(&path, text.replacen("T2 = 0.0\n", keys, 1)).unwrap();
    cross_check(&path);
}

#[test]
fn export_refuses_to_overwrite_without_force_and_reports_json() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("aircraft");
    let out_s = out.to_str().unwrap();
    let truth = flight("avcaaf_truth.toml");
    let truth = truth.to_str().unwrap();
    let json = mavid_ok(&["export", "jsbsim", truth, "--out", out_s, "--json"]);
    let v: Value = serde_json::from_str(&json).unwrap();
    let file = out.join("avcaaf").join("avcaaf.xml");
    assert_eq!(v["model"], "avcaaf");
    assert_eq!(v["files"][0], file.to_str().unwrap());
    assert_eq!(v["commands"]["de_l"], "fcs/de_l-cmd-rad");
    assert_eq!(v["commands"]["thr"], "fcs/thr-cmd-norm");
    assert_eq!(v["positions"]["dr"], "fcs/dr-pos-rad");
    assert_eq!(v["terms"], 30);
    let xml = std::fs::read_to_string(&file).unwrap();
    for needle in [
        "fcs/de_r-cmd-rad",
        "negated_crossproduct_inertia=\"true\"",
        "<planet",
    ] {
        assert!(xml.contains(needle), "{needle} missing");
    }
    assert!(!xml.contains("NaN") && !xml.contains("inf<"));
    let again = run_mavid(&["export", "jsbsim", truth, "--out", out_s]);
    assert_eq!(again.status.code(), Some(2));
    assert!(
        stderr_of(&again).contains("--force"),
        "{}",
        stderr_of(&again)
    );
    mavid_ok(&["export", "jsbsim", truth, "--out", out_s, "--force"]);
    let bad = run_mavid(&[
        "export",
        "jsbsim",
        truth,
        "--out",
        out_s,
        "--altitude",
        "1e6",
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr_of(&bad).contains("reference altitude"));
}
