//! `mavid pipeline` end to end on the repository's embedded AVCAAF example (mavid.toml), into
//! a temporary folder: every step's status, the products, the summary JSON, the PDF's pages
//! and section titles, every SVG well-formed; and the refusal to overwrite models.
//! Identification runs by equation error (`--quick`): output error takes minutes in the dev
//! profile.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::pdf;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn pipeline(out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mavid"))
        .current_dir(repo())
        .args(["pipeline", "--quick", "--json", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn pipeline_runs_the_embedded_example_into_a_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("avcaaf");
    let o = pipeline(&out, &[]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in [
        "project", "out", "report", "pages", "seconds", "success", "steps",
    ] {
        assert!(v.get(k).is_some(), "summary key {k}");
    }
    assert_eq!(v["project"], "AVCAAF");
    assert_eq!(v["success"], true);
    let steps = v["steps"].as_array().unwrap();
    let names: Vec<&str> = steps.iter().map(|s| s["step"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "fit",
            "build",
            "trim",
            "check",
            "identify",
            "validate",
            "frequency",
            "discover",
            "fly",
            "report"
        ]
    );
    for s in steps {
        for k in ["step", "status", "figure", "seconds", "products"] {
            assert!(s.get(k).is_some(), "step key {k}");
        }
        assert_eq!(s["status"], "ok", "{s}");
        for p in s["products"].as_array().unwrap() {
            assert!(Path::new(p.as_str().unwrap()).exists(), "{p}");
        }
    }
    // Key figures: the spec passes, the mission is flown.
    assert!(steps[3]["figure"]
        .as_str()
        .unwrap()
        .contains("13/13 checks pass"));
    assert!(steps[8]["figure"]
        .as_str()
        .unwrap()
        .starts_with("3 of 3 laps"));

    // Products: two aircraft revisions, the JSON results, the track.
    let (built, _) = mavid::model::load(&out.join("aircraft.toml")).unwrap();
    let (ident, _) = mavid::model::load(&out.join("aircraft_identified.toml")).unwrap();
    assert_eq!((built.revision, ident.revision), (1, 2));
    assert_eq!(ident.parent, mavid::model::content_hash(&built));
    for f in [
        "trim.json",
        "check.json",
        "identify.json",
        "frequency.json",
        "fly.json",
    ] {
        let t = std::fs::read_to_string(out.join(f)).unwrap();
        serde_json::from_str::<serde_json::Value>(&t).unwrap_or_else(|e| panic!("{f}: {e}"));
    }
    let fly: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fly.json")).unwrap()).unwrap();
    assert_eq!(fly["flights"][0]["laps_completed"], 3);
    assert!(fly["flights"][0]["miss_distance"]["median"].is_number());
    // The multisine's responses beside the identified model's (measured: q / de_sym 0.99 dB
    // and 4.9 deg, p / de_asy 0.78 dB and 7.9 deg at worst where coherent).
    let freq: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("frequency.json")).unwrap())
            .unwrap();
    assert_eq!(freq["model"], "identified");
    let responses = freq["responses"].as_array().unwrap();
    assert_eq!(responses.len(), 3);
    for r in &responses[..2] {
        let a = &r["agreement"];
        assert!(a["coherent_points"].as_u64().unwrap() >= 30, "{a}");
        assert!(a["worst_magnitude_db"].as_f64().unwrap() < 1.5, "{a}");
        assert!(a["worst_phase_deg"].as_f64().unwrap() < 10.0, "{a}");
        assert_eq!(r["trim"]["between_samples"], "next");
    }
    let track = std::fs::read_to_string(out.join("track_avcaaf_triangle.csv")).unwrap();
    assert!(track.starts_with("t,n,e,h,"));

    // The report: one page per SVG, the new sections' titles and table text in the PDF.
    let pdf_path = PathBuf::from(v["report"].as_str().unwrap());
    assert_eq!(pdf_path, out.join("report").join("report.pdf"));
    let bytes = std::fs::read(&pdf_path).unwrap();
    let pages = pdf::page_count(&bytes);
    assert_eq!(pages as u64, v["pages"].as_u64().unwrap());
    let mut svgs: Vec<PathBuf> = std::fs::read_dir(out.join("report"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        .collect();
    svgs.sort();
    assert_eq!(svgs.len(), pages);
    // The example's sections: 4 tunnel figures, fit table, sources, components, inertia,
    // trim, modes, s-plane, mode shapes, identification, time histories, the discrepancy
    // workflow's validation plot and effects table, three Bode plots and their table, mission
    // track.
    assert_eq!(pages, 21);
    for p in &svgs {
        let text = std::fs::read_to_string(p).unwrap();
        let doc = usvg::roxmltree::Document::parse(&text)
            .unwrap_or_else(|e| panic!("{}: not well-formed: {e}", p.display()));
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        mavid::report::parse_svg(&text).unwrap();
    }
    let text = pdf::squash(&pdf::pdf_text(&bytes));
    for e in [
        "Identification results (equation error)",
        "identified ± σ",
        "moved (σ)",
        "Time histories: model vs flight log noisy.csv.gz",
        "identified model (revision 2)",
        "prior model (revision 1)",
        "Closed-loop mission track: avcaaf_triangle.toml (AVCAAF revision 2)",
        "3 of 3 laps",
        "capture radius",
        "altitude h (m)",
        "north (m)",
        "Discrepancy workflow: effects named",
        "Discrepancy workflow: validation on",
        "Frequency response q / de_sym from noisy.csv.gz",
        "Frequency responses from noisy.csv.gz against the linear model",
    ] {
        assert!(
            text.contains(&pdf::squash(e)),
            "\"{e}\" not in the PDF text"
        );
    }

    // A second run into the same folder refuses, naming what is there, and writes nothing.
    let before = std::fs::read(out.join("aircraft.toml")).unwrap();
    let again = pipeline(&out, &[]);
    assert_eq!(again.status.code(), Some(2));
    let e = String::from_utf8_lossy(&again.stderr);
    assert!(e.contains("--force") && e.contains("aircraft.toml"), "{e}");
    assert_eq!(std::fs::read(out.join("aircraft.toml")).unwrap(), before);
}

#[test]
fn pipeline_refuses_a_bad_project() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("mavid.toml"),
        "format = \"mavid-project\"\nversion = 1\nname = \"x\"\nout = \"o\"\n[build]\nmanifest = \"m.toml\"\n[identify]\nmethod = \"magic\"\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_mavid"))
        .arg("pipeline")
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("method"));
    assert!(!dir.path().join("o").exists());
}

#[test]
fn unknown_project_keys_are_errors_naming_file_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let base = "format = \"mavid-project\"\nversion = 1\nname = \"x\"\nout = \"o\"\n[build]\nmanifest = \"m.toml\"\n";
    let cases = [
        (
            "[build]\nmanifest = \"m.toml\"\n",
            "[build]\nmanifest = \"m.toml\"\nmanfest = \"n.toml\"\n",
            "line 7: [build].manfest",
            "manfest",
        ),
        (
            "out = \"o\"\n",
            "out = \"o\"\noutput = \"p\"\n",
            "line 5: output",
            "output",
        ),
        (
            "",
            "[fly]\nmissons = []\n",
            "line 8: [fly].missons",
            "missons",
        ),
    ];
    for (from, to, place, key) in cases {
        let text = if from.is_empty() {
            format!("{base}{to}")
        } else {
            base.replacen(from, to, 1)
        };
        std::fs::write(dir.path().join("mavid.toml"), text).unwrap();
        let e = mavid::pipeline::Project::load(dir.path()).unwrap_err();
        println!("{e}");
        assert!(e.contains("mavid.toml: ") && e.contains(place), "{e}");
        assert!(e.contains(&format!("unknown field `{key}`")), "{e}");
    }
    // The repository's project file loads, its integer replay_seconds as seconds.
    let p = mavid::pipeline::Project::load(Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap();
    assert_eq!(p.file.report.replay_seconds, 8.0);
    assert_eq!(
        p.file.identify.unwrap().method,
        mavid::pipeline::IdentifyMethod::Oe
    );
}
