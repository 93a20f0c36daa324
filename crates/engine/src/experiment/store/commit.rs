//! Writing results files so that a crash or a kill never leaves a half-written file, nor a
//! new `results.csv` beside an old `results.json`.
//!
//! Every file is first written to a temporary file ([`crate::files::temp_file`]: `O_EXCL`,
//! an unpredictable name in its target's folder), so a symbolic link planted there cannot
//! redirect the write, and synced. A set of files ([`write_together`]) is then
//! committed by a journal, `.amrlab-commit.json`, naming each temporary file and its
//! target: once the journal is on disk the set is committed, and the renames that follow
//! are finished by [`recover`] if the process dies among them (every command that writes
//! into a folder recovers it first). A rename replaces a link at the target's name, never
//! what it points to.

use crate::files::beneath::{self, is_inside};
use crate::files::{Durability, TMP_PREFIX, parent_of, replace_file, sync_dir, temp_file};
use serde::{Deserialize, Serialize};
use std::io;
use std::path::{Path, PathBuf};

/// The journal of a commit in progress.
pub const JOURNAL: &str = ".amrlab-commit.json";

#[derive(Debug, Serialize, Deserialize)]
struct Journal {
    /// (temporary file, target), both relative to the folder.
    renames: Vec<(PathBuf, PathBuf)>,
}

/// A synced temporary file in `dir` holding `bytes`, removed when dropped (it holds no
/// open file, so a set of thousands of files needs no more descriptors than one).
fn temp_with(dir: &Path, bytes: &[u8]) -> io::Result<tempfile::TempPath> {
    Ok(temp_file(dir, bytes, Durability::Synced)?.into_temp_path())
}

/// Write `bytes` to `path` atomically and durably (the folder is created if needed).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    std::fs::create_dir_all(parent_of(path))?;
    replace_file(path, bytes, Durability::Synced)
}

/// Whether a file can be created in `dir` (a temporary file is made and removed). The
/// folder is created if needed; a path that is not a folder is refused.
pub fn check_writable_dir(dir: &Path) -> io::Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "it exists and is not a folder",
        ));
    }
    std::fs::create_dir_all(dir)?;
    temp_file(dir, &[], Durability::Unsynced).map(drop)
}

/// Whether `file` can be written: not a folder, and its folder writable.
pub fn check_writable_file(file: &Path) -> io::Result<()> {
    if file.is_dir() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "it is a folder; give a file name",
        ));
    }
    check_writable_dir(parent_of(file))
}

/// Write every `(relative path, bytes)` into `dir`, all or none: after a crash either the
/// old set or the new one is there (once [`recover`] has run, which this does first).
pub fn write_together(dir: &Path, files: &[(PathBuf, Vec<u8>)]) -> io::Result<()> {
    recover(dir)?;
    let mut renames = Vec::new();
    // Removed if anything fails before the journal is on disk: a failed write leaves
    // nothing of its own behind.
    let mut temps = Vec::new();
    let mut folders: Vec<PathBuf> = vec![dir.to_path_buf()];
    for (rel, bytes) in files {
        if !is_inside(rel) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("{} is not a path inside the folder", rel.display()),
            ));
        }
        // A link planted as a subfolder would take the files elsewhere.
        let mut sub = dir.to_path_buf();
        for c in rel.parent().into_iter().flat_map(Path::components) {
            sub.push(c);
            if std::fs::symlink_metadata(&sub).is_ok_and(|m| m.file_type().is_symlink()) {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!(
                        "{} is a symbolic link; refusing to write through it",
                        sub.display()
                    ),
                ));
            }
        }
        let target = dir.join(rel);
        let folder = parent_of(&target).to_path_buf();
        std::fs::create_dir_all(&folder)?;
        let tmp = temp_with(&folder, bytes)?;
        // tempfile makes a relative folder absolute, so the temporary's path need not
        // start with `dir`: it is named beside its target instead.
        let tmp_rel = rel.with_file_name(
            tmp.file_name()
                .ok_or_else(|| io::Error::other(format!("{} has no file name", tmp.display())))?,
        );
        temps.push(tmp);
        renames.push((tmp_rel, rel.clone()));
        if !folders.contains(&folder) {
            folders.push(folder);
        }
    }
    for f in &folders {
        sync_dir(f)?;
    }
    let journal = serde_json::to_vec(&Journal { renames }).map_err(io::Error::other)?;
    write_atomic(&dir.join(JOURNAL), &journal)?;
    // Committed: from here the journal owns the temporaries.
    for t in temps {
        t.keep().map_err(|e| e.error)?;
    }
    finish(dir)
}

/// Carry out the renames of the journal in `dir`, then remove it. Every path is resolved
/// under `dir` with no link followed on the way ([`beneath`]): a journal planted beside a
/// link cannot move a file outside the folder.
fn finish(dir: &Path) -> io::Result<()> {
    let path = dir.join(JOURNAL);
    let bytes = crate::files::read_text(&path, crate::files::MAX_TEXT_BYTES)?;
    let journal: Journal = serde_json::from_str(&bytes).map_err(|e| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("{}: {e}", path.display()),
        )
    })?;
    let mut folders: Vec<PathBuf> = vec![PathBuf::new()];
    for (tmp, target) in &journal.renames {
        let ours = tmp
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with(TMP_PREFIX));
        if !(is_inside(tmp) && is_inside(target) && ours) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!("{} names a file outside the folder", path.display()),
            ));
        }
        // Renamed before the crash: nothing left to do for this one.
        if beneath::exists(dir, tmp)? {
            beneath::rename(dir, tmp, target).map_err(|e| {
                io::Error::new(
                    e.kind(),
                    format!(
                        "{}: cannot move {} to {} inside the folder: {e}",
                        path.display(),
                        tmp.display(),
                        target.display()
                    ),
                )
            })?;
        }
        let folder = target.parent().map(Path::to_path_buf).unwrap_or_default();
        if !folders.contains(&folder) {
            folders.push(folder);
        }
    }
    for f in &folders {
        beneath::sync(dir, f)?;
    }
    std::fs::remove_file(&path)?;
    sync_dir(dir)
}

/// Finish a commit that a crash interrupted, and remove the temporary files of writes
/// that never reached their commit. Safe to call on any folder (it need not exist).
pub fn recover(dir: &Path) -> io::Result<()> {
    if !dir.is_dir() {
        return Ok(());
    }
    match std::fs::symlink_metadata(dir.join(JOURNAL)) {
        Ok(m) if m.file_type().is_file() => finish(dir)?,
        // Not a journal of ours (a link planted at its name): drop the link itself.
        Ok(_) => std::fs::remove_file(dir.join(JOURNAL))?,
        Err(_) => {}
    }
    remove_stale(dir, 1)
}

/// Remove `.amrlab-*.tmp` files in `dir` and, `depth` levels down, in its folders.
fn remove_stale(dir: &Path, depth: u32) -> io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let kind = entry.file_type()?;
        if kind.is_dir() && depth > 0 {
            remove_stale(&entry.path(), depth - 1)?;
        } else if name.starts_with(TMP_PREFIX) && name.ends_with(".tmp") && !kind.is_dir() {
            std::fs::remove_file(entry.path())?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_set_is_written_together_and_leaves_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        let files = vec![
            (PathBuf::from("a.csv"), b"a".to_vec()),
            (PathBuf::from("sub/b.json"), b"b".to_vec()),
        ];
        write_together(dir.path(), &files).unwrap();
        assert_eq!(names(dir.path()), ["a.csv", "sub"]);
        assert_eq!(std::fs::read(dir.path().join("sub/b.json")).unwrap(), b"b");
        assert!(write_together(dir.path(), &[(PathBuf::from("../x"), vec![])]).is_err());
    }

    #[test]
    fn a_set_is_written_into_a_relative_folder() {
        // `--out results` is the usual case; tempfile returns absolute paths for it.
        let dir = tempfile::tempdir_in(".").unwrap();
        let rel_dir = Path::new(".").join(dir.path().file_name().unwrap());
        let files = vec![
            (PathBuf::from("a.csv"), b"a".to_vec()),
            (PathBuf::from("seed-1/b.json"), b"b".to_vec()),
        ];
        write_together(&rel_dir, &files).unwrap();
        assert_eq!(std::fs::read(rel_dir.join("a.csv")).unwrap(), b"a");
        assert_eq!(std::fs::read(rel_dir.join("seed-1/b.json")).unwrap(), b"b");
        assert_eq!(names(&rel_dir), ["a.csv", "seed-1"]);
        assert_eq!(names(&rel_dir.join("seed-1")), ["b.json"]);
    }

    #[test]
    fn recovery_finishes_a_committed_set_and_drops_uncommitted_temporaries() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(d.join("a.csv"), "old a").unwrap();
        std::fs::write(d.join("b.json"), "old b").unwrap();
        // A crash after the journal and the first rename: a is new, b is old.
        let ta = temp_with(d, b"new a").unwrap().keep().unwrap();
        let tb = temp_with(d, b"new b").unwrap().keep().unwrap();
        let rel = |p: &Path| p.strip_prefix(d).unwrap().to_path_buf();
        let journal = Journal {
            renames: vec![(rel(&ta), "a.csv".into()), (rel(&tb), "b.json".into())],
        };
        std::fs::write(d.join(JOURNAL), serde_json::to_vec(&journal).unwrap()).unwrap();
        std::fs::rename(&ta, d.join("a.csv")).unwrap();
        // And a write that never reached its journal.
        temp_with(d, b"lost").unwrap().keep().unwrap();
        recover(d).unwrap();
        assert_eq!(std::fs::read_to_string(d.join("a.csv")).unwrap(), "new a");
        assert_eq!(std::fs::read_to_string(d.join("b.json")).unwrap(), "new b");
        assert_eq!(names(d), ["a.csv", "b.json"]);
    }

    #[cfg(unix)]
    #[test]
    fn links_at_the_targets_are_replaced_not_followed() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim");
        std::fs::write(&victim, "keep").unwrap();
        let out = dir.path().join("out");
        std::fs::create_dir(&out).unwrap();
        for name in ["a.csv", JOURNAL, ".amrlab-x.tmp"] {
            std::os::unix::fs::symlink(&victim, out.join(name)).unwrap();
        }
        write_together(&out, &[(PathBuf::from("a.csv"), b"new".to_vec())]).unwrap();
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "new");
        write_atomic(&out.join("a.csv"), b"again").unwrap();
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
    }

    #[cfg(unix)]
    #[test]
    fn a_planted_journal_cannot_move_a_file_outside_the_folder() {
        let dir = tempfile::tempdir().unwrap();
        let elsewhere = dir.path().join("elsewhere");
        std::fs::create_dir(&elsewhere).unwrap();
        std::fs::write(elsewhere.join("victim.txt"), "keep").unwrap();
        let out = dir.path().join("out");
        std::fs::create_dir(&out).unwrap();
        std::os::unix::fs::symlink(&elsewhere, out.join("lnk")).unwrap();
        std::fs::write(out.join(".amrlab-x.tmp"), "evil").unwrap();
        std::fs::write(
            out.join(JOURNAL),
            r#"{"renames":[[".amrlab-x.tmp","lnk/victim.txt"]]}"#,
        )
        .unwrap();
        let e = recover(&out).unwrap_err().to_string();
        assert!(e.contains("inside the folder"), "{e}");
        let e = write_together(&out, &[(PathBuf::from("a.csv"), b"a".to_vec())]).unwrap_err();
        assert!(e.to_string().contains("lnk/victim.txt"), "{e}");
        assert_eq!(
            std::fs::read_to_string(elsewhere.join("victim.txt")).unwrap(),
            "keep"
        );
        assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 1);
    }

    #[test]
    fn a_failed_write_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        // The second file's folder cannot be made (a file stands at its name).
        std::fs::write(dir.path().join("sub"), "a file").unwrap();
        let files = vec![
            (PathBuf::from("a.csv"), b"a".to_vec()),
            (PathBuf::from("sub/b.json"), b"b".to_vec()),
        ];
        assert!(write_together(dir.path(), &files).is_err());
        assert_eq!(names(dir.path()), ["sub"]);
    }
}
