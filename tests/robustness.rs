//! Hostile and careless input as users give it: each test is a defect's reproduction and the
//! behaviour that replaces it (an error naming file, line or channel and exit 2; held terms
//! instead of NaN; bounded work instead of an allocation abort or a hang). docs/robustness.md
//! lists the checks and their thresholds.

mod common;

use common::{flight, repo, run_mavid as mavid, stderr_of as stderr};
use std::path::{Path, PathBuf};
use std::process::Output;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn truth() -> PathBuf {
    flight("avcaaf_truth.toml")
}

/// The clean JSBSim flight as CSV text.
fn clean_text() -> String {
    mavid::ingest::read_text(&flight("clean.csv.gz")).unwrap()
}

/// The clean flight with `edit(row, fields)` applied to each data row (row 0 is line 2),
/// written to `dir/name`.
fn edited(dir: &Path, name: &str, edit: impl Fn(usize, &mut Vec<String>)) -> PathBuf {
    let text = clean_text();
    let mut lines = text.lines();
    let mut out = String::from(lines.next().unwrap());
    out.push('\n');
    for (i, l) in lines.enumerate() {
        let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
        edit(i, &mut f);
        out.push_str(&f.join(","));
        out.push('\n');
    }
    let p = dir.join(name);
    std::fs::write(&p, out).unwrap();
    p
}

/// Index of a column of the clean flight.
fn col(name: &str) -> usize {
    clean_text()
        .lines()
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == name)
        .unwrap()
}

fn assert_unusable(o: &Output, needle: &str) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains(needle), "expected \"{needle}\" in: {e}");
}

#[test]
fn a_control_that_never_moves_holds_its_terms_and_nothing_non_finite_is_written() {
    // The first 10 s of the noisy flight: the rudder stays at 0.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("id.toml");
    let o = mavid(&[
        "identify",
        s(&truth()),
        "--log",
        s(&flight("noisy.csv.gz")),
        "--to",
        "10",
        "--method",
        "ee",
        "--json",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let held: Vec<String> = v["unidentifiable"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| {
            format!(
                "{} {}",
                h["coef"].as_str().unwrap(),
                h["term"].as_str().unwrap()
            )
        })
        .collect();
    assert_eq!(held, ["CY dr", "Cl dr", "Cn dr"]);
    assert!(v["unidentifiable"][0]["reason"]
        .as_str()
        .unwrap()
        .contains("zero throughout"));
    // Every other term has a finite value and sigma; the held ones keep the input's values.
    for (coef, fit) in v["coefficients"].as_object().unwrap() {
        for t in fit["terms"].as_array().unwrap() {
            let name = format!("{coef} {}", t["term"].as_str().unwrap());
            assert!(
                t["value"].as_f64().is_some_and(f64::is_finite),
                "{name}: {t}"
            );
            if !held.contains(&name) {
                assert!(
                    t["sigma"].as_f64().is_some_and(f64::is_finite),
                    "{name}: {t}"
                );
            }
        }
    }
    let (written, _) = mavid::model::load(&out).unwrap();
    let truth = mavid::model::load(&truth()).unwrap().0;
    let dr = mavid::model::Monomial::parse("dr").unwrap();
    for c in [
        mavid::model::Coef::CY,
        mavid::model::Coef::Cl,
        mavid::model::Coef::Cn,
    ] {
        assert_eq!(
            written.term(c, &dr).unwrap().value,
            truth.term(c, &dr).unwrap().value
        );
    }
    let o = mavid(&["inspect", s(&out)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn an_infinite_cell_is_named_by_line_and_column_in_every_reader() {
    let dir = tempfile::tempdir().unwrap();
    let v = col("V");
    let log = edited(dir.path(), "inf.csv", |i, f| {
        if i == 49 {
            f[v] = "-inf".into();
        }
    });
    for args in [
        vec!["log-info", s(&log)],
        vec!["identify", s(&truth()), "--log", s(&log), "--method", "ee"],
        vec!["validate", s(&truth()), "--log", s(&log)],
    ] {
        assert_unusable(
            &mavid(&args),
            "line 51, column \"V\": -inf is not a measurement",
        );
    }
}

#[test]
fn a_repeated_column_is_refused_by_both_csv_parsers() {
    let dir = tempfile::tempdir().unwrap();
    let text = clean_text();
    let (head, body) = text.split_once('\n').unwrap();
    let plain = dir.path().join("dup.csv");
    let dup_head = head.replacen("beta", "V", 1);
    std::fs::write(&plain, format!("{dup_head}\n{body}")).unwrap();
    assert_unusable(
        &mavid(&["log-info", s(&plain)]),
        "column \"V\" appears twice",
    );
    // A quoted header goes through the general reader, which renamed the second V.
    let quoted = dir.path().join("dup_quoted.csv");
    let q: Vec<String> = dup_head.split(',').map(|n| format!("\"{n}\"")).collect();
    std::fs::write(&quoted, format!("{}\n{body}", q.join(","))).unwrap();
    assert_unusable(
        &mavid(&["log-info", s(&quoted)]),
        "column \"V\" appears twice",
    );
}

#[test]
fn implausible_logs_are_refused_naming_the_channel_and_outliers_warn() {
    let dir = tempfile::tempdir().unwrap();
    let (v, alpha, thr, t, ax) = (col("V"), col("alpha"), col("thr"), col("t"), col("ax"));
    let scale = |c: usize, k: f64| {
        move |_: usize, f: &mut Vec<String>| f[c] = (f[c].parse::<f64>().unwrap() * k).to_string()
    };
    let cases: Vec<(PathBuf, &str)> = vec![
        (
            edited(dir.path(), "v0.csv", |i, f| {
                if i == 100 {
                    f[v] = "0".into();
                }
            }),
            "V: airspeed outside 0 < V <= 100 m/s (1 row(s), lines 102)",
        ),
        (
            edited(dir.path(), "deg.csv", scale(alpha, 57.2958)),
            "alpha: |value| above 1 rad looks like degrees",
        ),
        (
            edited(dir.path(), "pct.csv", scale(thr, 100.0)),
            "thr: throttle outside 0..1",
        ),
        (
            edited(dir.path(), "ms.csv", scale(t, 1000.0)),
            "time looks like milliseconds",
        ),
    ];
    for (log, needle) in &cases {
        for cmd in ["identify", "validate", "discover"] {
            let o = mavid(&[cmd, s(&truth()), "--log", s(log), "--json"]);
            assert_unusable(&o, needle);
            assert!(o.stdout.is_empty(), "{cmd}: JSON written for a refused log");
        }
    }
    // An isolated outlier only warns (on stderr, JSON intact on stdout).
    let spike = edited(dir.path(), "spike.csv", |i, f| {
        if i == 500 {
            f[ax] = "1e300".into();
        }
    });
    let o = mavid(&["log-info", s(&spike), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let all = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(
        all.contains("ax: 1 isolated outlier(s)") && all.contains("502"),
        "{all}"
    );
    let _: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
}

#[test]
fn csv_problems_name_the_line_and_quote_a_sane_length() {
    let dir = tempfile::tempdir().unwrap();
    let beta = col("beta");
    let junk = edited(dir.path(), "junk.csv", |i, f| {
        if i == 8 {
            f[beta] = "x".repeat(2_000_000);
        }
    });
    let o = mavid(&["log-info", s(&junk)]);
    assert_unusable(&o, "line 10, column \"beta\"");
    assert!(
        stderr(&o).len() < 400,
        "{} bytes of error",
        stderr(&o).len()
    );
    let text = clean_text();
    let mut lines: Vec<&str> = text.lines().collect();
    lines.insert(4, "# a comment");
    let comment = dir.path().join("comment.csv");
    std::fs::write(&comment, lines.join("\n")).unwrap();
    assert_unusable(&mavid(&["log-info", s(&comment)]), "line 5");
    let comma = dir.path().join("comma.csv");
    let decimal_commas: String = text
        .lines()
        .take(20)
        .map(|l| l.replace('.', ",") + "\n")
        .collect();
    std::fs::write(&comma, decimal_commas).unwrap();
    assert_unusable(&mavid(&["log-info", s(&comma)]), "line 2 has");
    // A gap is reported at the line before it, not at the start of the file.
    let gapped: String = text
        .lines()
        .enumerate()
        .filter(|(i, _)| !(300..400).contains(i))
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    let gap = dir.path().join("gap.csv");
    std::fs::write(&gap, gapped).unwrap();
    let o = mavid(&["log-info", s(&gap)]);
    let all = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(all.contains("gap after t = 2.98 (line 300)"), "{all}");
    // A missing density cell in a log without altitude names its line.
    let keep: Vec<usize> = text
        .lines()
        .next()
        .unwrap()
        .split(',')
        .enumerate()
        .filter(|(_, n)| !matches!(*n, "h" | "d"))
        .map(|(i, _)| i)
        .collect();
    let rho = col("rho");
    let no_alt_text: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let f: Vec<&str> = l.split(',').collect();
            let row: Vec<&str> = keep
                .iter()
                .map(|&k| if i == 6 && k == rho { "" } else { f[k] })
                .collect();
            row.join(",") + "\n"
        })
        .collect();
    let no_alt = dir.path().join("no_alt.csv");
    std::fs::write(&no_alt, no_alt_text).unwrap();
    let o = mavid(&[
        "identify",
        s(&truth()),
        "--log",
        s(&no_alt),
        "--method",
        "ee",
    ]);
    assert_unusable(&o, "rho is missing or not positive at line 7");
    // Blank lines at the end are not rows.
    let blank = dir.path().join("blank.csv");
    std::fs::write(&blank, format!("{text}\n\n\n")).unwrap();
    assert_eq!(mavid(&["log-info", s(&blank)]).status.code(), Some(0));
}

#[test]
fn bad_options_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let log = flight("clean.csv.gz");
    let truth = truth();
    let inputs = dir.path().join("in.csv");
    std::fs::write(&inputs, "t,de_l,de_r,dr,thr\n0,0,0,0,0.3\n1,0,0,0,0.3\n").unwrap();
    let header_only = dir.path().join("hdr.csv");
    std::fs::write(&header_only, "t,de_l,de_r,dr,thr\n").unwrap();
    let tf = dir.path().join("tf.csv");
    // Input times in microseconds: a 1 s schedule spans 1e6 s.
    let micro = dir.path().join("micro.csv");
    std::fs::write(
        &micro,
        "t,de_l,de_r,dr,thr\n0,0,0,0,0.3\n1000000,0,0,0,0.3\n",
    )
    .unwrap();
    let servo = dir.path().join("servo.toml");
    std::fs::write(&servo, common::SAMPLE_SERVO_MAP).unwrap();
    let ulog = repo("tests/data/ulog/pyulog_sample_log_small.ulg");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "validate",
                s(&truth),
                "--log",
                s(&log),
                "--max-theil",
                "nan",
            ],
            "--max-theil must be a number",
        ),
        (
            vec!["identify", s(&truth), "--log", s(&log), "--segment", "nan"],
            "--segment must be a positive number",
        ),
        (
            vec!["identify", s(&truth), "--log", s(&log), "--segment", "0"],
            "--segment must be a positive number",
        ),
        (
            vec!["simulate", s(&truth), "--inputs", s(&header_only)],
            "no rows",
        ),
        (
            vec![
                "simulate",
                s(&truth),
                "--inputs",
                s(&inputs),
                "--duration",
                "1e9",
            ],
            "longer than the 86400 s",
        ),
        (
            vec![
                "simulate",
                s(&truth),
                "--inputs",
                s(&inputs),
                "--dt",
                "1e-12",
            ],
            "integration steps",
        ),
        (
            vec![
                "simulate",
                s(&truth),
                "--inputs",
                s(&inputs),
                "--wind",
                "nan,0,0",
            ],
            "is not finite",
        ),
        (
            vec![
                "testflight",
                s(&truth),
                "--out",
                s(&tf),
                "--duration",
                "1e9",
            ],
            "longer than the 86400 s",
        ),
        (
            vec!["simulate", s(&truth), "--inputs", s(&micro)],
            "longer than the 86400 s",
        ),
        (
            vec!["log-info", s(&ulog), "--map", s(&servo), "--rate", "1e9"],
            "samples, more than the 1e7",
        ),
    ];
    for (args, needle) in &cases {
        assert_unusable(&mavid(args), needle);
    }
    assert!(!tf.exists());
}

/// A mission file with `laps` and one waypoint line.
fn mission(dir: &Path, name: &str, laps: &str, waypoint: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!(
            "laps = {laps}\n[start]\nnorth = 0\neast = 0\naltitude = 50\nspeed = 13\nheading_deg = 0\n\
             [[waypoint]]\n{waypoint}\n[[waypoint]]\nnorth = 0\neast = 100\naltitude = 50\nradius = 35\n"
        ),
    )
    .unwrap();
    p
}

#[test]
fn missions_that_cannot_end_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let far = mission(
        dir.path(),
        "far.toml",
        "1",
        "north = 1e12\neast = 0\naltitude = 50\nradius = 35",
    );
    let laps = mission(
        dir.path(),
        "laps.toml",
        "1000000000",
        "north = 100\neast = 0\naltitude = 50\nradius = 35",
    );
    let high = mission(
        dir.path(),
        "high.toml",
        "1",
        "north = 100\neast = 0\naltitude = inf\nradius = 35",
    );
    let ok = mission(
        dir.path(),
        "ok.toml",
        "1",
        "north = 100\neast = 0\naltitude = 50\nradius = 35",
    );
    for (m, needle) in [
        (&far, "beyond the 100000 m"),
        (&laps, "longer than the 2e6 m"),
        (&high, "positive finite altitude"),
    ] {
        assert_unusable(&mavid(&["fly", s(&truth()), "--mission", s(m)]), needle);
    }
    assert_unusable(
        &mavid(&[
            "fly",
            s(&truth()),
            "--mission",
            s(&ok),
            "--monte-carlo",
            "0",
        ]),
        "at least 1 flight",
    );
}

#[test]
fn a_term_mavid_would_write_as_alpha_18_is_refused_when_read() {
    let e = mavid::model::Monomial::parse("alpha^9*alpha^9").unwrap_err();
    assert!(e.to_string().contains("18"), "{e}");
    assert_eq!(
        mavid::model::Monomial::parse("alpha^4*alpha^5")
            .unwrap()
            .to_string(),
        "alpha^9"
    );
}

#[test]
fn modes_of_a_matrix_with_a_large_entry_and_a_byte_order_mark() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.csv");
    std::fs::write(&big, "0,1e8\n-1e2,0\n").unwrap();
    let o = mavid(&["modes", s(&big), "--states", "q,theta", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let im = v["modes"][0]["eigenvalue"][1].as_f64().unwrap();
    assert!((im - 1e5).abs() < 1e-6 * 1e5, "{}", v["modes"]);
    let bom = dir.path().join("bom.csv");
    std::fs::write(&bom, "\u{feff}0,1\n-4,-0.5\n").unwrap();
    let o = mavid(&["modes", s(&bom), "--states", "q,theta"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn inspect_exits_2_for_a_file_that_is_not_toml() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    std::fs::write(&p, "name = \"x\"\n[geometry\n").unwrap();
    let o = mavid(&["inspect", s(&p)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("not valid TOML"));
}

#[test]
fn importers_refuse_controls_the_file_lacks_and_files_cut_short() {
    use mavid::ingest::{avl, tornado, AngleUnit, ControlMap};
    use mavid::model::Regressor;
    let ctl = |key: &str| ControlMap {
        key: key.into(),
        to: Regressor::DeSym,
        sign: 1.0,
    };
    let st = repo("tests/data/avl/AVLWrapper_b737.st");
    let e = avl::read(&st, &[ctl("canard")], AngleUnit::PerDeg).unwrap_err();
    assert!(
        e.to_string()
            .contains("\"canard\", which the file does not have"),
        "{e}"
    );
    assert!(avl::read(&st, &[ctl("elevator")], AngleUnit::PerDeg).is_ok());
    let text = std::fs::read_to_string(&st).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for percent in [50, 80, 95] {
        let cut = dir.path().join(format!("cut{percent}.st"));
        std::fs::write(&cut, &text[..text.len() * percent / 100]).unwrap();
        let e = avl::read(&cut, &[ctl("elevator")], AngleUnit::PerDeg).unwrap_err();
        assert!(e.to_string().contains("cut short"), "{percent} %: {e}");
    }
    let tx = repo("tests/data/tornado/c182_q1_texport.txt");
    let e = tornado::read(&tx, &[ctl("7")], AngleUnit::PerRad).unwrap_err();
    assert!(e.to_string().contains("control column \"7\""), "{e}");
}

#[test]
fn a_fit_with_missing_cells_says_so_and_an_exact_fit_writes_no_infinity() {
    let dir = tempfile::tempdir().unwrap();
    let mut csv = String::from("alpha_deg,CL,Cm\n");
    for k in -4..=12 {
        let a = f64::from(k).to_radians();
        let cm = if k == 3 {
            String::new()
        } else {
            (0.05 - 0.8 * a).to_string()
        };
        csv.push_str(&format!("{k},{},{cm}\n", 0.2 + 5.0 * a));
    }
    let sweep = dir.path().join("exact.csv");
    std::fs::write(&sweep, csv).unwrap();
    let out = dir.path().join("fits.toml");
    let o = mavid(&["fit", s(&sweep), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let all = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(all.contains("Cm missing in 1 row(s) (lines 9)"), "{all}");
    let written = std::fs::read_to_string(&out).unwrap();
    assert!(
        !written.contains("inf") && !written.contains("nan"),
        "{written}"
    );
    mavid::fit::fits_file::read(&out).unwrap();
}
