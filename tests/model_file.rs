//! The aircraft file: validation errors name the field and the reason, plausibility warnings
//! catch unit slips, revisions chain by content hash, writes never replace without --force.

mod common;

use common::{flight, repo};
use mavid::model::{check_str, diff, load, Coef, Monomial};
use mavid::model::{child_of, content_hash, save};
use std::path::Path;

fn truth_text() -> String {
    std::fs::read_to_string(flight("avcaaf_truth.toml")).unwrap()
}

/// Validation errors of the truth file with one edit applied.
fn errors_after(from: &str, to: &str) -> Vec<String> {
    let text = truth_text();
    assert!(text.contains(from), "edit target {from:?} not in file");
    let edited = text.replacen(from, to, 1);
    check_str(&edited, Path::new("edited.toml")).errors
}

fn has(errors: &[String], needles: &[&str]) -> bool {
    errors.iter().any(|e| needles.iter().all(|n| e.contains(n)))
}

#[test]
fn truth_and_example_files_are_valid() {
    for p in [
        flight("avcaaf_truth.toml"),
        repo("examples/avcaaf/aircraft.toml"),
    ] {
        let (a, warnings) = load(&p).unwrap();
        assert!(warnings.is_empty(), "{}: {warnings:?}", p.display());
        assert_eq!(a.name, "AVCAAF");
        assert_eq!(a.terms_of(Coef::Cm).count(), 6);
    }
}

#[test]
fn errors_name_the_field_and_the_reason() {
    let e = errors_after("m = 0.540", "m = -0.540");
    assert!(has(&e, &["[mass].m", "must be positive", "-0.54"]), "{e:?}");
    let e = errors_after("S = 0.0567\n", "");
    assert!(has(&e, &["[geometry].S", "missing"]), "{e:?}");
    let e = errors_after("b = 0.6096", "b = nan");
    assert!(has(&e, &["[geometry].b", "finite"]), "{e:?}");
    let e = errors_after("c = 0.093", "c = \"9.3 cm\"");
    assert!(has(&e, &["[geometry].c", "must be a number"]), "{e:?}");
    let e = errors_after(
        "coef = \"Cn\"\nterm = \"beta\"",
        "coef = \"CN\"\nterm = \"beta\"",
    );
    assert!(has(&e, &["coef", "unknown coefficient \"CN\""]), "{e:?}");
    let e = errors_after("term = \"de_sym\"", "term = \"de_symm\"");
    assert!(has(&e, &["term", "unknown regressor \"de_symm\""]), "{e:?}");
    let e = errors_after("term = \"alpha^2\"", "term = \"alpha^^2\"");
    assert!(has(&e, &["term", "malformed term"]), "{e:?}");
    // Cm alpha^3 respelled as "alpha * alpha" duplicates Cm alpha^2.
    let e = errors_after("term = \"alpha^3\"", "term = \"alpha * alpha\"");
    assert!(has(&e, &["duplicate term: Cm alpha^2"]), "{e:?}");
    let e = errors_after("Izz = 7.130e-3", "Izz = 9.130e-3");
    assert!(
        has(&e, &["[mass]", "triangle inequality", "Ixx + Iyy"]),
        "{e:?}"
    );
    let e = errors_after("Ixz = 3.798e-4", "Ixz = 3.0e-3");
    assert!(has(&e, &["[mass]", "not positive definite"]), "{e:?}");
    let e = errors_after("format = \"mavid-aircraft\"", "format = \"jsbsim\"");
    assert!(has(&e, &["format", "mavid-aircraft"]), "{e:?}");
    let e = errors_after("[geometry]", "[geometry\n");
    assert!(has(&e, &["line 10", "not valid TOML"]), "{e:?}");
}

#[test]
fn duplicate_terms_are_found_in_any_spelling() {
    let e = errors_after(
        "coef = \"CL\"\nterm = \"alpha\"\nvalue = 5.0342",
        "coef = \"CL\"\nterm = \"alpha*de_sym\"\nvalue = 0.1\n[[aero]]\ncoef = \"CL\"\nterm = \"de_sym * alpha\"\nvalue = 0.2",
    );
    assert!(has(&e, &["duplicate term: CL alpha*de_sym"]), "{e:?}");
}

#[test]
fn thesis_table_1_1_wing_area_slip_is_flagged() {
    // Table 1-1 prints 5.67 cm^2 for a 60.96 cm x 9.3 cm wing: b c says 0.0567 m^2.
    let text = truth_text().replacen("S = 0.0567", "S = 5.67e-4", 1);
    let r = check_str(&text, Path::new("table_1_1.toml"));
    assert!(r.errors.is_empty(), "{:?}", r.errors);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("[geometry].S") && w.contains("0.0567")),
        "{:?}",
        r.warnings
    );
    // The right value raises nothing.
    assert!(check_str(&truth_text(), Path::new("t.toml"))
        .warnings
        .is_empty());
    // Per-degree lift slope and grams for kilograms are flagged too.
    let r = check_str(
        &truth_text().replacen("value = 5.0342", "value = 0.0879", 1),
        Path::new("t.toml"),
    );
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("CL alpha") && w.contains("per degree")),
        "{:?}",
        r.warnings
    );
    let r = check_str(
        &truth_text().replacen("m = 0.540", "m = 540", 1),
        Path::new("t.toml"),
    );
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("[mass].m") && w.contains("grams")),
        "{:?}",
        r.warnings
    );
}

#[test]
fn canonical_text_round_trips() {
    let (a, _) = load(&flight("avcaaf_truth.toml")).unwrap();
    let text = a.to_toml();
    let r = check_str(&text, Path::new("canonical.toml"));
    assert!(r.errors.is_empty(), "{:?}", r.errors);
    assert_eq!(r.aircraft.unwrap(), a);
}

#[test]
fn new_revisions_chain_by_content_hash_and_are_never_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let (parent, _) = load(&flight("avcaaf_truth.toml")).unwrap();
    let mut child = child_of(
        &parent,
        "mavid identify",
        &["clean.csv".to_string()],
        vec!["Cm q_hat: -6.0391 -> -6.5".into()],
    );
    let t = child
        .aero
        .iter_mut()
        .find(|t| t.coef == Coef::Cm && t.term == Monomial::parse("q_hat").unwrap())
        .unwrap();
    t.value = -6.5;
    t.sigma = Some(0.1);
    t.source = Some("clean.csv, equation error".into());
    assert_eq!(child.revision, 2);
    assert_eq!(child.parent, content_hash(&parent));
    assert_eq!(child.parent.len(), 64);
    let path = dir.path().join("rev2.toml");
    save(&child, &path, false).unwrap();
    let (back, _) = load(&path).unwrap();
    assert_eq!(back, child);
    assert_eq!(back.history.len(), 1);
    assert_eq!(back.history[0].command, "mavid identify");
    assert_eq!(back.history[0].revision, 2);
    // No temporary file is left beside it.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    // An existing file is kept unless forced.
    let before = std::fs::read_to_string(&path).unwrap();
    let err = save(&parent, &path, false).unwrap_err();
    assert!(err.to_string().contains("--force"), "{err}");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), before);
    save(&parent, &path, true).unwrap();
    assert_eq!(load(&path).unwrap().0.revision, 1);
    // The diff names exactly the change.
    let d = diff(&parent, &child);
    assert!(d.added.is_empty() && d.removed.is_empty());
    assert_eq!(d.changed.len(), 1);
    assert_eq!(d.changed[0].term, "q_hat");
    assert_eq!(d.changed[0].old_value, Some(-6.0391));
    assert_eq!(d.changed[0].new_value, Some(-6.5));
    assert_eq!(d.fields.len(), 1); // revision 1 -> 2
}

#[test]
fn hash_ignores_comments_and_layout() {
    let text = truth_text();
    let a = check_str(&text, Path::new("a")).aircraft.unwrap();
    let reflowed = format!("# another comment\n{}", text.replace(" = ", "="));
    let b = check_str(&reflowed, Path::new("b")).aircraft.unwrap();
    assert_eq!(content_hash(&a), content_hash(&b));
    let changed = check_str(
        &text.replacen("value = 5.0342", "value = 5.0343", 1),
        Path::new("c"),
    )
    .aircraft
    .unwrap();
    assert_ne!(content_hash(&a), content_hash(&changed));
}
