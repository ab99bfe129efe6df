//! Revisions: every model mavid writes is a child of the one it came from (revision + 1,
//! `parent` = sha256 of the parent's canonical TOML, a `[[history]]` record), and files are
//! written atomically and never replaced without `force`.

use super::aircraft::{Aircraft, HistoryEntry};
use super::load::ModelError;
use crate::io::write_output;
use sha2::{Digest, Sha256};
use std::path::Path;

/// sha256 (lower-case hex) of the model's canonical content ([`Aircraft::to_toml`]).
pub fn content_hash(a: &Aircraft) -> String {
    let digest = Sha256::digest(a.to_toml().as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// A new revision made from `parent`: the caller changes the returned copy's contents.
pub fn child_of(
    parent: &Aircraft,
    command: &str,
    inputs: &[String],
    changes: Vec<String>,
) -> Aircraft {
    let mut a = parent.clone();
    a.revision = parent.revision + 1;
    a.parent = content_hash(parent);
    a.history.push(HistoryEntry {
        revision: a.revision,
        time: utc_now(),
        command: command.to_string(),
        inputs: inputs.to_vec(),
        changes,
    });
    a
}

/// Writes the model through [`crate::io::write_output`]: an existing file is replaced only
/// with `force`, a new one is created exclusively, a symbolic link or non-regular file is
/// never replaced, and the write is atomic. A model the reader would refuse (a non-finite
/// value, a term out of the grammar) is not written: mavid never writes an aircraft file it
/// cannot load.
pub fn save(a: &Aircraft, path: &Path, force: bool) -> Result<(), ModelError> {
    let unloadable = |errors| ModelError::Unloadable {
        file: path.display().to_string(),
        errors,
    };
    let non_finite: Vec<String> = a
        .aero
        .iter()
        .flat_map(|t| {
            [("value", Some(t.value)), ("sigma", t.sigma)]
                .into_iter()
                .filter_map(move |(k, v)| {
                    v.filter(|v| !v.is_finite())
                        .map(|v| format!("[[aero]] {} {}: {k} is {v}", t.coef, t.term))
                })
        })
        .collect();
    if !non_finite.is_empty() {
        return Err(unloadable(non_finite));
    }
    let text = a.to_toml();
    let check = super::load::check_str(&text, path);
    if !check.errors.is_empty() {
        return Err(unloadable(check.errors));
    }
    Ok(write_output(path, text.as_bytes(), force)?)
}

/// The model a build writes: revision 1 of `built` when there is no `previous` model at the
/// output, else a child of `previous` with `built`'s content whose history lists what changed
/// (terms added, removed and changed; geometry, mass, propulsion and actuator fields). One rule
/// for `mavid build` and the pipeline's build step.
pub fn rebuilt(
    built: &Aircraft,
    previous: Option<&Aircraft>,
    command: &str,
    inputs: &[String],
    manifest: &Path,
) -> Aircraft {
    let Some(parent) = previous else {
        let mut ac = built.clone();
        ac.history.push(HistoryEntry {
            revision: 1,
            time: utc_now(),
            command: command.to_string(),
            inputs: inputs.to_vec(),
            changes: vec![format!(
                "first revision: {} terms from {}",
                ac.aero.len(),
                manifest.display()
            )],
        });
        return ac;
    };
    let mut child = child_of(parent, command, inputs, changes_between(parent, built));
    child.name = built.name.clone();
    child.geometry = built.geometry;
    child.mass = built.mass;
    child.propulsion = built.propulsion;
    child.actuators = built.actuators;
    child.aero = built.aero.clone();
    child
}

/// What changed from `old` to `new`, one line each, for a history record.
fn changes_between(old: &Aircraft, new: &Aircraft) -> Vec<String> {
    let d = super::diff::diff(old, new);
    let o = |v: Option<f64>| v.map_or("-".to_string(), |x| x.to_string());
    let mut changes: Vec<String> = Vec::new();
    for t in &d.added {
        changes.push(format!("added {} {} = {}", t.coef, t.term, o(t.new_value)));
    }
    for t in &d.removed {
        changes.push(format!("removed {} {}", t.coef, t.term));
    }
    for t in &d.changed {
        changes.push(format!(
            "{} {}: {} -> {}",
            t.coef,
            t.term,
            o(t.old_value),
            o(t.new_value)
        ));
    }
    for f in d.fields.iter().filter(|f| f.field != "revision") {
        changes.push(format!("{}: {} -> {}", f.field, f.old, f.new));
    }
    if changes.is_empty() {
        changes.push("rebuilt from the manifest; no change".into());
    }
    changes
}

/// Current UTC time as ISO 8601 ("2026-12-13T09:30:00Z").
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    format_utc(secs)
}

/// Seconds since 1970 as ISO 8601 UTC (civil-from-days, H. Hinnant's algorithm).
pub fn format_utc(secs: i64) -> String {
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_known_dates() {
        assert_eq!(format_utc(0), "1970-01-01T00:00:00Z");
        assert_eq!(format_utc(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(format_utc(1_796_891_445), "2026-12-10T08:30:45Z");
    }

    #[test]
    fn a_model_that_would_not_load_is_not_written() {
        let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let path = repo.join("flight_logs/avcaaf/avcaaf_truth.toml");
        let (mut ac, _) = crate::model::load(&path).unwrap();
        let dir = std::env::temp_dir().join(format!("mavid-save-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("saved.toml");
        save(&ac, &out, false).unwrap();
        assert!(crate::model::load(&out).is_ok());
        ac.aero[0].value = f64::NAN;
        let before = std::fs::read(&out).unwrap();
        let e = save(&ac, &out, true).unwrap_err().to_string();
        assert!(
            e.contains("not written") && e.contains("value is NaN"),
            "{e}"
        );
        assert_eq!(std::fs::read(&out).unwrap(), before, "the old file stays");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
