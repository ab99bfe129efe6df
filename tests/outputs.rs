//! The output rule on the command line (src/io.rs, docs/robustness.md "Outputs"): an
//! existing output is refused without --force and replaced with it, a symbolic link is never
//! replaced, an output that cannot be written is refused with "cannot write" before any work,
//! and of two runs racing for one new file exactly one wins.

mod common;

use common::{flight, run_mavid as mavid, stderr_of as stderr};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A one-second simulation of the example aircraft, written to `out`, with `extra` flags.
fn simulate(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "simulate",
        "examples/avcaaf/aircraft.toml",
        "--inputs",
        "examples/avcaaf/maneuver.csv",
        "--duration",
        "1",
        "--rate",
        "50",
        "--out",
        s(out),
    ];
    args.extend_from_slice(extra);
    mavid(&args)
}

/// Each command's argument list with its file output at `out` (quick, real inputs).
fn commands_writing(out: &Path) -> Vec<Vec<String>> {
    let log = flight("clean.csv.gz");
    let o = s(out).to_string();
    let v = |a: &[&str]| a.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    vec![
        v(&[
            "simulate",
            "examples/avcaaf/aircraft.toml",
            "--inputs",
            "examples/avcaaf/maneuver.csv",
            "--out",
            &o,
        ]),
        v(&[
            "validate",
            "models/avcaaf.toml",
            "--log",
            s(&log),
            "--out",
            &o,
        ]),
        v(&["testflight", "models/avcaaf.toml", "--out", &o]),
        v(&[
            "fly",
            "models/avcaaf.toml",
            "--mission",
            "missions/avcaaf_triangle.toml",
            "--gains",
            "gains/avcaaf.toml",
            "--out",
            &o,
        ]),
        v(&["fly", "models/avcaaf.toml", "--design-gains", &o]),
    ]
}

#[test]
fn an_existing_output_is_refused_without_force_and_kept() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("existing.csv");
    for args in commands_writing(&out) {
        std::fs::write(&out, "old\n").unwrap();
        let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
        a.push("--json");
        let o = mavid(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("already exists") && e.contains("--force") && e.contains(s(&out)),
            "{args:?}: {e}"
        );
        assert!(o.stdout.is_empty(), "{args:?}: nothing on stdout");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "old\n", "{args:?}");
    }
}

#[test]
fn a_report_folder_with_files_is_refused_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("report.pdf"), "old").unwrap();
    let o = mavid(&["report", "--json", "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("report.pdf") && stderr(&o).contains("--force"),
        "{}",
        stderr(&o)
    );
    assert!(o.stdout.is_empty());
    assert_eq!(
        std::fs::read_to_string(out.join("report.pdf")).unwrap(),
        "old"
    );
    let names: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
    assert_eq!(names.len(), 1, "nothing else written");
}

#[test]
fn a_pipeline_output_folder_with_files_is_refused_before_any_step() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("avcaaf");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("aircraft.toml"), "old").unwrap();
    let o = mavid(&["pipeline", "--quick", "--json", "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("aircraft.toml") && stderr(&o).contains("--force"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("[1/"), "no step ran: {}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("aircraft.toml")).unwrap(),
        "old"
    );
}

#[test]
fn force_replaces_an_existing_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim.csv");
    std::fs::write(&out, "old\n").unwrap();
    let o = simulate(&out, &["--force"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let csv = std::fs::read_to_string(&out).unwrap();
    assert!(csv.starts_with("t,") && csv.lines().count() > 40, "{csv}");

    let gains = dir.path().join("gains.toml");
    std::fs::write(&gains, "old\n").unwrap();
    let o = mavid(&[
        "fly",
        "models/avcaaf.toml",
        "--design-gains",
        s(&gains),
        "--force",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&gains).unwrap();
    assert!(text.contains("mavid-gains"), "{text}");

    let log = dir.path().join("flight.csv");
    std::fs::write(&log, "old\n").unwrap();
    let o = mavid(&[
        "testflight",
        "models/avcaaf.toml",
        "--duration",
        "1",
        "--out",
        s(&log),
        "--force",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&log).unwrap().starts_with("t,"));
    let left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

#[test]
fn a_symbolic_link_output_is_refused_and_the_link_and_its_target_stay() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("target.csv");
    std::fs::write(&target, "kept\n").unwrap();
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    for force in [&[][..], &["--force"][..]] {
        let o = simulate(&link, force);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("cannot write") && stderr(&o).contains("symbolic link"),
            "{}",
            stderr(&o)
        );
    }
    let o = mavid(&[
        "testflight",
        "models/avcaaf.toml",
        "--force",
        "--out",
        s(&link),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read_link(&link).unwrap(), target);
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "kept\n");
}

/// Every writing command with its output at `out` and inputs that do not exist: a refusal
/// that names the output and not the inputs comes before any input is read.
fn commands_with_missing_inputs(out: &Path) -> Vec<Vec<String>> {
    let o = s(out).to_string();
    let v = |a: &[&str]| a.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    vec![
        v(&[
            "simulate",
            "absent-input/a.toml",
            "--inputs",
            "absent-input/c.csv",
            "--out",
            &o,
        ]),
        v(&[
            "validate",
            "absent-input/a.toml",
            "--log",
            "absent-input/l.csv",
            "--out",
            &o,
        ]),
        v(&[
            "identify",
            "absent-input/a.toml",
            "--log",
            "absent-input/l.csv",
            "--out",
            &o,
        ]),
        v(&[
            "discover",
            "absent-input/a.toml",
            "--log",
            "absent-input/l.csv",
            "--out",
            &o,
        ]),
        v(&[
            "discover",
            "absent-input/a.toml",
            "--log",
            "absent-input/l.csv",
            "--histories",
            &o,
        ]),
        v(&["testflight", "absent-input/a.toml", "--out", &o]),
        v(&[
            "fly",
            "absent-input/a.toml",
            "--mission",
            "absent-input/m.toml",
            "--out",
            &o,
        ]),
        v(&["fly", "absent-input/a.toml", "--design-gains", &o]),
        v(&["fit", "absent-input/s.csv", "--out", &o]),
        v(&["build", "absent-input/m.toml", "-o", &o]),
        v(&["reconstruct", "absent-input/l.csv", "--out", &o]),
    ]
}

#[test]
fn an_output_that_cannot_be_written_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let plain = dir.path().join("plain");
    std::fs::write(&plain, "x").unwrap();
    // A missing folder, and a regular file where a folder should be (this holds as root,
    // where permission bits would not stop the write).
    let outs: [PathBuf; 2] = [dir.path().join("missing/out.csv"), plain.join("out.csv")];
    for out in &outs {
        for args in commands_with_missing_inputs(out) {
            let a: Vec<&str> = args.iter().map(String::as_str).collect();
            let o = mavid(&a);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
            assert!(
                e.contains(&format!("cannot write {}", s(out))) && !e.contains("absent-input"),
                "{args:?}: {e}"
            );
        }
    }
    assert!(!dir.path().join("missing").exists());
    assert_eq!(std::fs::read_to_string(&plain).unwrap(), "x");
    // Output folders (created with their missing parents) under a regular file.
    let folder = plain.join("out");
    let report = [
        "report",
        "--manifest",
        "absent-input/m.toml",
        "--out",
        s(&folder),
    ];
    let pipeline = ["pipeline", "--quick", "--out", s(&folder)];
    for args in [&report[..], &pipeline[..]] {
        let o = mavid(args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(
            e.contains(&format!("cannot write {}", s(&folder))) && !e.contains("absent-input"),
            "{args:?}: {e}"
        );
    }
}

#[test]
fn of_two_runs_racing_for_one_new_file_exactly_one_wins() {
    let dir = tempfile::tempdir().unwrap();
    for round in 0..5 {
        let out = dir.path().join(format!("race_{round}.csv"));
        let spawn = || {
            Command::new(env!("CARGO_BIN_EXE_mavid"))
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .args(["simulate", "examples/avcaaf/aircraft.toml", "--inputs"])
                .args(["examples/avcaaf/maneuver.csv", "--duration", "1", "--out"])
                .arg(&out)
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        };
        let (a, b) = (spawn(), spawn());
        let outs = [a.wait_with_output().unwrap(), b.wait_with_output().unwrap()];
        let codes: Vec<Option<i32>> = outs.iter().map(|o| o.status.code()).collect();
        assert!(
            codes == [Some(0), Some(2)] || codes == [Some(2), Some(0)],
            "round {round}: {codes:?}"
        );
        let loser = outs.iter().find(|o| o.status.code() == Some(2)).unwrap();
        assert!(
            stderr(loser).contains("already exists"),
            "{}",
            stderr(loser)
        );
        assert!(std::fs::read_to_string(&out).unwrap().starts_with("t,"));
    }
}
