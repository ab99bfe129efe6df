//! Files: every file mavid writes goes through [`write_output`] (or [`write_output_with`]),
//! every output folder through [`check_folder`]; commands call [`check_writable`] and
//! [`check_folder`] before their work starts. [`is_kind`] tells a file's format by its
//! extension or its first bytes.
//!
//! The rule for an output (docs/robustness.md, "Outputs"):
//! - an existing file is replaced only with `force`; an existing folder that is not empty is
//!   written into only with `force`;
//! - the bytes go to a temporary file in the target's folder, flushed to disk, then moved to
//!   the target, so a reader (or a failed write) sees the old content or the new, never a part;
//! - a new file is created exclusively: of two writers racing for the same new path without
//!   `force`, exactly one succeeds and the other gets [`OutputError::Exists`];
//! - a symbolic link or anything but a regular file (a device, a fifo, a folder) is never
//!   replaced, `force` or not.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Why an output was not written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The target exists and `force` was not given.
    #[error("{}: already exists; pass --force to replace it", path.display())]
    Exists {
        /// The output asked for.
        path: PathBuf,
    },
    /// The output folder has files in it and `force` was not given.
    #[error(
        "{}: already exists and is not empty ({}); pass --force to replace its files",
        path.display(),
        entries.join(", ")
    )]
    FolderNotEmpty {
        /// The output folder.
        path: PathBuf,
        /// Names of (up to ten of) the entries in it.
        entries: Vec<String>,
    },
    /// The target is of a kind mavid never replaces (a symbolic link, a device, a fifo, a
    /// folder where a file is expected), or its folder is missing or not a folder.
    #[error("cannot write {}: {reason}", path.display())]
    Refused {
        /// The output asked for.
        path: PathBuf,
        /// What is in the way.
        reason: String,
    },
    /// The operating system refused a write.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The output asked for.
        path: PathBuf,
        /// What the operating system reported.
        #[source]
        source: std::io::Error,
    },
}

impl OutputError {
    fn refused(path: &Path, reason: impl Into<String>) -> OutputError {
        OutputError::Refused {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    fn io(path: &Path, source: std::io::Error) -> OutputError {
        OutputError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// The folder a file output goes into ("." for a bare file name).
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// What kind of thing `meta` is, for an error, when it is not a regular file.
fn kind_name(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_symlink() {
        return "it is a symbolic link";
    }
    if t.is_dir() {
        return "it is a folder, not a file";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() || t.is_block_device() {
            return "it is a device";
        }
        if t.is_fifo() {
            return "it is a fifo";
        }
        if t.is_socket() {
            return "it is a socket";
        }
    }
    "it is not a regular file"
}

/// Checks what is at `path` now: nothing (Ok(false)), a regular file (Ok(true), or
/// [`OutputError::Exists`] without `force`), anything else refused.
fn check_target(path: &Path, force: bool) -> Result<bool, OutputError> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(OutputError::io(path, e)),
        Ok(m) if !m.file_type().is_file() => Err(OutputError::refused(
            path,
            format!("{}; mavid never replaces one", kind_name(&m)),
        )),
        Ok(_) if !force => Err(OutputError::Exists {
            path: path.to_path_buf(),
        }),
        Ok(_) => Ok(true),
    }
}

/// Checks that `dir` is an existing folder (following symbolic links).
fn check_folder_exists(path: &Path, dir: &Path) -> Result<(), OutputError> {
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(OutputError::refused(
            path,
            format!("{} is not a folder", dir.display()),
        )),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(OutputError::refused(
            path,
            format!("folder {} does not exist", dir.display()),
        )),
        Err(e) => Err(OutputError::io(path, e)),
    }
}

/// A new, empty temporary file in `dir` named after `name`, created exclusively (a name
/// taken by another writer, thread or process, is skipped).
fn create_temp(dir: &Path, name: &str) -> std::io::Result<(PathBuf, std::fs::File)> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.mavid-{}-{n}.tmp", std::process::id()));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}

/// The preflight of a file output, run before a command's work: the folder exists and a file
/// can be created in it, and the target is absent, or (with `force`) a regular file. A
/// symbolic link or a non-regular target is refused whatever `force` says. Creates nothing
/// that stays.
pub fn check_writable(path: &Path, force: bool) -> Result<(), OutputError> {
    let dir = folder_of(path);
    check_folder_exists(path, &dir)?;
    check_target(path, force)?;
    let name = file_name(path)?;
    let (tmp, f) = create_temp(&dir, &name).map_err(|e| OutputError::io(path, e))?;
    drop(f);
    let _ = std::fs::remove_file(&tmp);
    Ok(())
}

/// The last component of `path`, refused when there is none ("..", "/").
fn file_name(path: &Path) -> Result<String, OutputError> {
    path.file_name()
        .map(|n| n.to_string_lossy().to_string())
        .ok_or_else(|| OutputError::refused(path, "it names no file"))
}

/// Writes `bytes` to the file output `path` under the rule of this module: see
/// [`write_output_with`].
pub fn write_output(path: &Path, bytes: &[u8], force: bool) -> Result<(), OutputError> {
    write_output_with(path, force, |w| w.write_all(bytes))
}

/// Writes the file output `path` with `fill`, which writes the content into a temporary file
/// in the same folder; the file is flushed to disk, then moved into place: without `force` by
/// an exclusive create (a hard link, which fails when `path` exists), with `force` by a
/// rename over the old file. When `fill` or any step fails, the temporary file is removed and
/// `path` is as it was. A symbolic link or non-regular target is refused.
pub fn write_output_with(
    path: &Path,
    force: bool,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    let dir = folder_of(path);
    check_folder_exists(path, &dir)?;
    check_target(path, force)?;
    let name = file_name(path)?;
    let (tmp, mut f) = create_temp(&dir, &name).map_err(|e| OutputError::io(path, e))?;
    let result = (|| {
        let mut w = std::io::BufWriter::new(&mut f);
        fill(&mut w)?;
        w.flush()?;
        drop(w);
        f.sync_all()
    })()
    .map_err(|e| OutputError::io(path, e))
    .and_then(|()| place(&tmp, path, force));
    let _ = std::fs::remove_file(&tmp);
    if result.is_ok() {
        // The new directory entry on disk too; a folder that cannot be synced is no error.
        if let Ok(d) = std::fs::File::open(&dir) {
            let _ = d.sync_all();
        }
    }
    result
}

/// Moves the finished temporary file `tmp` to `path`: an exclusive hard link without
/// `force`, a rename with it (after checking once more that `path` is not a link or a
/// non-regular file; the new file takes the old one's permissions). The caller removes `tmp`
/// afterwards (a no-op after the rename).
fn place(tmp: &Path, path: &Path, force: bool) -> Result<(), OutputError> {
    if force {
        if check_target(path, true)? {
            if let Ok(old) = std::fs::metadata(path) {
                let _ = std::fs::set_permissions(tmp, old.permissions());
            }
        }
        return std::fs::rename(tmp, path).map_err(|e| OutputError::io(path, e));
    }
    match std::fs::hard_link(tmp, path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Err(OutputError::Exists {
            path: path.to_path_buf(),
        }),
        // A file system without hard links: claim the name exclusively, then rename.
        Err(_) => {
            std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(path)
                .map_err(|e| match e.kind() {
                    std::io::ErrorKind::AlreadyExists => OutputError::Exists {
                        path: path.to_path_buf(),
                    },
                    _ => OutputError::io(path, e),
                })?;
            std::fs::rename(tmp, path).map_err(|e| {
                let _ = std::fs::remove_file(path);
                OutputError::io(path, e)
            })
        }
    }
}

/// The preflight of an output folder (a report folder, the pipeline's output), run before a
/// command's work. An existing folder (or a symbolic link to one) must be writable, and
/// without `force` empty; an absent one is created later ([`create_folder`]) under its
/// nearest existing ancestor, which must be a writable folder. Anything else at `dir` is
/// refused. Creates nothing that stays.
pub fn check_folder(dir: &Path, force: bool) -> Result<(), OutputError> {
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => {
            if !force {
                let entries = folder_entries(dir).map_err(|e| OutputError::io(dir, e))?;
                if !entries.is_empty() {
                    return Err(OutputError::FolderNotEmpty {
                        path: dir.to_path_buf(),
                        entries,
                    });
                }
            }
            probe(dir, dir)
        }
        Ok(m) => Err(OutputError::refused(
            dir,
            format!("{}; an output folder was expected", kind_name(&m)),
        )),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let mut up = folder_of(dir);
            while !up.exists() {
                let next = folder_of(&up);
                if next == up {
                    break;
                }
                up = next;
            }
            check_folder_exists(dir, &up)?;
            probe(dir, &up)
        }
        Err(e) => Err(OutputError::io(dir, e)),
    }
}

/// Up to ten names of the entries of `dir`, sorted.
fn folder_entries(dir: &Path) -> std::io::Result<Vec<String>> {
    let mut names: Vec<String> = std::fs::read_dir(dir)?
        .map(|e| e.map(|e| e.file_name().to_string_lossy().to_string()))
        .collect::<std::io::Result<_>>()?;
    names.sort();
    names.truncate(10);
    Ok(names)
}

/// Creates and removes a temporary file in `folder`, so an output under it can be written.
fn probe(output: &Path, folder: &Path) -> Result<(), OutputError> {
    let (tmp, f) = create_temp(folder, "probe").map_err(|e| OutputError::io(output, e))?;
    drop(f);
    let _ = std::fs::remove_file(&tmp);
    Ok(())
}

/// Creates the output folder `dir` (and its missing parents) after [`check_folder`].
pub fn create_folder(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|e| OutputError::io(dir, e))
}

/// True when `path` has the extension `ext` (any case) or starts with the bytes `magic`.
pub fn is_kind(path: &Path, ext: &str, magic: &[u8]) -> bool {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case(ext))
    {
        return true;
    }
    use std::io::Read;
    let mut head = vec![0u8; magic.len()];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok()
        && head == magic
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Names in `dir` other than `keep`: temporary files left behind.
    fn leftovers(dir: &Path, keep: &[&str]) -> Vec<String> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .filter(|n| !keep.contains(&n.as_str()))
            .collect()
    }

    #[test]
    fn a_new_file_is_written_and_an_existing_one_replaced_only_with_force() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.csv");
        write_output(&p, b"first\n", false).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"first\n");
        let e = write_output(&p, b"second\n", false).unwrap_err();
        assert!(matches!(e, OutputError::Exists { .. }), "{e}");
        assert!(e.to_string().contains("already exists") && e.to_string().contains("--force"));
        assert_eq!(std::fs::read(&p).unwrap(), b"first\n");
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
        write_output(&p, b"second\n", true).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second\n");
        let mode = std::fs::metadata(&p).unwrap().permissions().mode();
        assert_eq!(
            mode & 0o777,
            0o600,
            "the replaced file keeps its permissions"
        );
        assert!(leftovers(dir.path(), &["out.csv"]).is_empty());
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_whole_and_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("track.csv");
        std::fs::write(&p, "t,n\n0,1\n").unwrap();
        // The disk filling up half way through: part of a line written, then an error.
        let e = write_output_with(&p, true, |w| {
            w.write_all(b"t,n\n0,")?;
            Err(std::io::Error::new(
                std::io::ErrorKind::StorageFull,
                "no space left on device",
            ))
        })
        .unwrap_err();
        assert!(e.to_string().starts_with("cannot write "), "{e}");
        assert!(e.to_string().contains("no space left"), "{e}");
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "t,n\n0,1\n");
        assert!(leftovers(dir.path(), &["track.csv"]).is_empty());
    }

    #[test]
    fn a_symbolic_link_is_never_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("target.csv");
        std::fs::write(&target, "kept\n").unwrap();
        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        for force in [false, true] {
            let e = write_output(&link, b"new\n", force).unwrap_err();
            assert!(matches!(e, OutputError::Refused { .. }), "{e}");
            assert!(e.to_string().contains("symbolic link"), "{e}");
            let e = check_writable(&link, force).unwrap_err();
            assert!(e.to_string().contains("symbolic link"), "{e}");
        }
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(std::fs::read_link(&link).unwrap(), target);
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "kept\n");
        // A dangling link is refused too: writing would create a file wherever it points.
        let dangling = dir.path().join("dangling.csv");
        std::os::unix::fs::symlink(dir.path().join("nowhere.csv"), &dangling).unwrap();
        assert!(write_output(&dangling, b"x", false).is_err());
        assert!(!dir.path().join("nowhere.csv").exists());
    }

    #[test]
    fn a_folder_or_a_fifo_where_a_file_is_expected_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        std::fs::write(sub.join("inside"), "x").unwrap();
        let e = write_output(&sub, b"x", true).unwrap_err();
        assert!(e.to_string().contains("is a folder"), "{e}");
        assert_eq!(std::fs::read_to_string(sub.join("inside")).unwrap(), "x");
        let fifo = dir.path().join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let e = write_output(&fifo, b"x", true).unwrap_err();
            assert!(e.to_string().contains("fifo"), "{e}");
            assert!(check_writable(&fifo, true).is_err());
            assert!(std::fs::symlink_metadata(&fifo)
                .unwrap()
                .file_type()
                .is_fifo());
        }
    }

    use std::os::unix::fs::FileTypeExt;

    #[test]
    fn a_missing_folder_or_a_file_as_folder_cannot_be_written() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("plain");
        std::fs::write(&file, "x").unwrap();
        for p in [dir.path().join("missing/out.csv"), file.join("out.csv")] {
            let e = check_writable(&p, false).unwrap_err();
            assert!(e.to_string().starts_with("cannot write "), "{e}");
            let e = write_output(&p, b"x", true).unwrap_err();
            assert!(
                e.to_string()
                    .starts_with(&format!("cannot write {}", p.display())),
                "{e}"
            );
        }
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
        assert!(leftovers(dir.path(), &["plain"]).is_empty());
    }

    #[test]
    fn the_preflight_leaves_nothing_and_says_what_is_in_the_way() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("model.toml");
        check_writable(&p, false).unwrap();
        assert!(leftovers(dir.path(), &[]).is_empty());
        std::fs::write(&p, "old").unwrap();
        let e = check_writable(&p, false).unwrap_err();
        assert!(matches!(e, OutputError::Exists { .. }), "{e}");
        check_writable(&p, true).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
        assert!(leftovers(dir.path(), &["model.toml"]).is_empty());
    }

    #[test]
    fn of_two_writers_of_a_new_file_exactly_one_wins() {
        let dir = tempfile::tempdir().unwrap();
        for round in 0..20 {
            let p = dir.path().join(format!("new_{round}.toml"));
            let barrier = std::sync::Barrier::new(2);
            let results: Vec<(Vec<u8>, Result<(), OutputError>)> = std::thread::scope(|s| {
                let handles: Vec<_> = (0..2)
                    .map(|k| {
                        let (p, barrier) = (&p, &barrier);
                        s.spawn(move || {
                            let bytes = format!("writer {k}\n").repeat(1000).into_bytes();
                            barrier.wait();
                            let r = write_output(p, &bytes, false);
                            (bytes, r)
                        })
                    })
                    .collect();
                handles.into_iter().map(|h| h.join().unwrap()).collect()
            });
            let won: Vec<&Vec<u8>> = results
                .iter()
                .filter(|(_, r)| r.is_ok())
                .map(|(b, _)| b)
                .collect();
            assert_eq!(won.len(), 1, "round {round}: {} writers won", won.len());
            let lost = results.iter().find(|(_, r)| r.is_err()).unwrap();
            let e = lost.1.as_ref().unwrap_err();
            assert!(e.to_string().contains("already exists"), "{e}");
            assert_eq!(&std::fs::read(&p).unwrap(), won[0]);
        }
        let names: Vec<String> = (0..20).map(|r| format!("new_{r}.toml")).collect();
        let keep: Vec<&str> = names.iter().map(String::as_str).collect();
        assert!(leftovers(dir.path(), &keep).is_empty());
    }

    #[test]
    fn an_output_folder_must_be_empty_without_force() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("a/b/report");
        check_folder(&out, false).unwrap();
        assert!(
            !dir.path().join("a").exists(),
            "the preflight creates nothing"
        );
        create_folder(&out).unwrap();
        check_folder(&out, false).unwrap();
        std::fs::write(out.join("report.pdf"), "x").unwrap();
        let e = check_folder(&out, false).unwrap_err();
        assert!(
            e.to_string().contains("report.pdf") && e.to_string().contains("--force"),
            "{e}"
        );
        check_folder(&out, true).unwrap();
        let file = dir.path().join("plain");
        std::fs::write(&file, "x").unwrap();
        let e = check_folder(&file, true).unwrap_err();
        assert!(e.to_string().starts_with("cannot write "), "{e}");
        let e = check_folder(&file.join("report"), true).unwrap_err();
        assert!(e.to_string().starts_with("cannot write "), "{e}");
    }
}
