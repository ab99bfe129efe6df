//! The trim, linearize, modes and check subcommands as a user runs them.

use serde_json::Value;
use std::process::Command;

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/flight_logs/avcaaf");
const SPEC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/avcaaf_modes.toml");

fn mavid(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_mavid"))
        .args(args)
        .output()
        .expect("run mavid");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn truth() -> String {
    format!("{SHARED}/avcaaf_truth.toml")
}

#[test]
fn trim_json_has_the_documented_keys() {
    let (code, out, err) = mavid(&[
        "trim",
        &truth(),
        "--speed",
        "13",
        "--altitude",
        "100",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in ["alpha", "theta", "de_sym", "thr", "beta", "phi", "residual"] {
        assert!(v[k].is_number(), "key {k} missing in {out}");
    }
    assert!((v["alpha"].as_f64().unwrap().to_degrees() - 9.2412).abs() < 1e-3);
    assert!(v["residual"].as_f64().unwrap() < 1e-8);
}

#[test]
fn trim_failure_explains_and_exits_1() {
    let (code, out, err) = mavid(&["trim", &truth(), "--speed", "8"]);
    assert_eq!(code, 1);
    assert!(err.contains("elevator saturated"), "{err}");
    assert!(out.contains("closest point"), "{out}");
    let (code, _, err) = mavid(&["trim", &truth(), "--speed", "-3"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn modes_reproduces_table_5_6_from_a_csv() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("alon.csv");
    std::fs::write(
        &p,
        "-0.1799,0.4617,0,-9.81\n-1.1198,-9.4678,13,0\n0.0942,-1.8271,-3.2945,0\n0,0,1,0\n",
    )
    .unwrap();
    let ps = p.to_str().unwrap();
    let (code, out, err) = mavid(&["modes", ps, "--states", "u,w,q,theta", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let modes = v["modes"].as_array().unwrap();
    let sp = modes.iter().find(|m| m["name"] == "short period").unwrap();
    assert!((sp["wn"].as_f64().unwrap() - 7.4846).abs() < 5e-4);
    assert!((sp["zeta"].as_f64().unwrap() - 0.8582).abs() < 5e-5);
    assert!(sp["eigenvalue"][1].as_f64().unwrap() > 0.0);
    let (code, _, err) = mavid(&["modes", ps, "--states", "u,w,q,x"]);
    assert_eq!(code, 2);
    assert!(err.contains("unknown state \"x\""), "{err}");
}

#[test]
fn linearize_json_has_matrices_derivatives_and_modes() {
    let (code, out, err) = mavid(&["linearize", &truth(), "--speed", "13", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["A"].as_array().unwrap().len(), 12);
    assert_eq!(v["B"][0].as_array().unwrap().len(), 4);
    assert_eq!(v["longitudinal"]["states"][3], "theta");
    assert_eq!(v["lateral"]["states"][0], "beta");
    assert!(v["derivatives"]
        .as_array()
        .unwrap()
        .iter()
        .any(|d| d["name"] == "N_r"));
    let names: Vec<&str> = v["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    for n in ["short period", "phugoid", "dutch roll", "roll", "spiral"] {
        assert!(names.contains(&n), "{names:?}");
    }
}

#[test]
fn check_passes_the_truth_and_fails_a_model_without_pitch_damping() {
    let (code, out, err) = mavid(&["check", &truth(), "--spec", SPEC]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("all 13 checks pass"), "{out}");
    let base = format!("{SHARED}/no_pitch_damping/base.toml");
    let (code, out, _) = mavid(&["check", &base, "--spec", SPEC, "--json"]);
    assert_eq!(code, 1, "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let failed: Vec<String> = v["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["pass"] == false)
        .map(|c| {
            format!(
                "{} {}",
                c["item"].as_str().unwrap(),
                c["quantity"].as_str().unwrap()
            )
        })
        .collect();
    assert!(
        failed.contains(&"short period zeta".to_string()),
        "{failed:?}"
    );
    // An unusable spec is exit 2 and names the field.
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[[mode]]\nname = \"roll\"\nwn = [30, 20]\n").unwrap();
    let (code, _, err) = mavid(&["check", &truth(), "--spec", bad.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("mode[0].wn"), "{err}");
}

#[test]
fn linearize_exports_state_space_systems_as_json_and_csv() {
    let dir = tempfile::tempdir().unwrap();
    let (json_out, csv_out) = (dir.path().join("lin.json"), dir.path().join("lin.csv"));
    let t = truth();
    for (fmt, out) in [("json", &json_out), ("csv", &csv_out)] {
        let args = [
            "linearize",
            &t,
            "--export",
            fmt,
            "--out",
            out.to_str().unwrap(),
        ];
        let (code, _, err) = mavid(&args);
        assert_eq!(code, 0, "{err}");
        // The output rule: an existing export is not replaced without --force.
        let (code, _, err) = mavid(&args);
        assert!(code == 2 && err.contains("--force"), "{err}");
    }
    let (_, printed, _) = mavid(&["linearize", &t, "--json"]);
    let printed: Value = serde_json::from_str(&printed).unwrap();
    let e: Value = serde_json::from_str(&std::fs::read_to_string(&json_out).unwrap()).unwrap();
    let names: Vec<&str> = e["models"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["full", "longitudinal", "lateral"]);
    let full = &e["models"][0];
    assert_eq!(full["A"], printed["A"]);
    assert_eq!(full["B"], printed["B"]);
    assert_eq!(full["outputs"][12], "V");
    assert_eq!(full["D"].as_array().unwrap().len(), 15);
    // The air-data rows of C are the gradients of V, alpha, beta at the trim state.
    let (v0, a0, b0) = (
        e["trim"]["speed"].as_f64().unwrap(),
        e["trim"]["alpha"].as_f64().unwrap(),
        e["trim"]["beta"].as_f64().unwrap(),
    );
    let x0 = [
        v0 * a0.cos() * b0.cos(),
        v0 * b0.sin(),
        v0 * a0.sin() * b0.cos(),
    ];
    let air = |x: [f64; 3]| {
        let v = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        [v, x[2].atan2(x[0]), (x[1] / v).asin()]
    };
    for k in 0..3 {
        let h = 1e-6;
        let (mut xp, mut xm) = (x0, x0);
        xp[k] += h;
        xm[k] -= h;
        for (row, (p, m)) in air(xp).iter().zip(air(xm)).enumerate() {
            let fd = (p - m) / (2.0 * h);
            let c = full["C"][12 + row][k].as_f64().unwrap();
            assert!(
                (c - fd).abs() < 1e-7,
                "C[{}][{k}] = {c}, finite difference {fd}",
                12 + row
            );
        }
    }
    // The CSV holds the same numbers, one line per entry.
    let csv = std::fs::read_to_string(&csv_out).unwrap();
    let line = csv
        .lines()
        .find(|l| l.starts_with("lateral,A,p,beta,"))
        .unwrap();
    let v: f64 = line.rsplit(',').next().unwrap().parse().unwrap();
    let lat = &e["models"][2];
    let (i, j) = (
        lat["states"]
            .as_array()
            .unwrap()
            .iter()
            .position(|s| s == "p")
            .unwrap(),
        lat["states"]
            .as_array()
            .unwrap()
            .iter()
            .position(|s| s == "beta")
            .unwrap(),
    );
    assert_eq!(v, lat["A"][i][j].as_f64().unwrap());
    let entries: usize = e["models"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            let n = |k: &str| m[k].as_array().unwrap().len();
            (n("states") + n("outputs")) * (n("states") + n("inputs"))
        })
        .sum();
    assert_eq!(csv.lines().count(), 1 + entries);
}

/// The MAT export read back by mavid's reader; by hand, scipy.io.loadmat 1.x reads the same file
/// (structs full, longitudinal, lateral, trim; full.A[0, :3] = -0.13809, 0, 1.26780).
#[test]
fn linearize_exports_a_mat_file_matlab_loads() {
    use mavid::ingest::{MatFile, MatValue};
    let dir = tempfile::tempdir().unwrap();
    let (mat, json) = (dir.path().join("lin.mat"), dir.path().join("lin.json"));
    let t = truth();
    for (fmt, out) in [("mat", &mat), ("json", &json)] {
        let (code, _, err) = mavid(&[
            "linearize",
            &t,
            "--export",
            fmt,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
    }
    let e: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    // Read back by mavid's MAT reader: the structs, column-major matrices and name cells.
    let m = MatFile::read(&mat).unwrap();
    assert!(m.header.starts_with("MATLAB 5.0 MAT-file"), "{}", m.header);
    for (k, model) in ["full", "longitudinal", "lateral"].iter().enumerate() {
        let want = &e["models"][k];
        for letter in ["A", "B", "C", "D"] {
            let v = m.lookup(&format!("{model}.{letter}")).unwrap();
            let MatValue::Numeric { dims, data, .. } = v else {
                panic!("{model}.{letter}: {v:?}")
            };
            let rows = want[letter].as_array().unwrap();
            assert_eq!(dims[0], rows.len(), "{model}.{letter}");
            for (i, row) in rows.iter().enumerate() {
                for (j, x) in row.as_array().unwrap().iter().enumerate() {
                    assert_eq!(
                        data[j * dims[0] + i],
                        x.as_f64().unwrap(),
                        "{model}.{letter}[{i}][{j}]"
                    );
                }
            }
        }
        let MatValue::Cell { elems, .. } = m.lookup(&format!("{model}.states")).unwrap() else {
            panic!("{model}.states is not a cell array")
        };
        let names: Vec<String> = elems
            .iter()
            .map(|c| match c {
                MatValue::Char { chars, .. } => chars.iter().collect(),
                other => panic!("{other:?}"),
            })
            .collect();
        let want: Vec<&str> = want["states"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_str().unwrap())
            .collect();
        assert_eq!(names, want);
    }
    assert_eq!(
        m.scalar("trim.speed").unwrap(),
        e["trim"]["speed"].as_f64().unwrap()
    );
    assert_eq!(
        m.scalar("trim.alpha").unwrap(),
        e["trim"]["alpha"].as_f64().unwrap()
    );
}
