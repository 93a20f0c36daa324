//! The advisory lock on an out folder: every writer (`run --out`, `run --resume`, `merge
//! --out`) holds it exclusively for as long as it runs, so two writers never append to
//! one run log or commit into one folder at once; a reader (`merge`'s inputs) holds it
//! shared, so it never reads a log that a run is still appending to. The lock is
//! `flock(2)` on `.amrlab-lock` in the folder, which holds the writer's pid; the kernel
//! drops it when the process ends, however it ends.

use std::io::{self, Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The lock file's name in an out folder.
pub const LOCK: &str = ".amrlab-lock";

/// A held lock; released when dropped.
#[derive(Debug)]
pub struct FolderLock {
    _file: std::fs::File,
}

/// Why a folder could not be locked.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    #[error(
        "{} is in use by another amrlab ({}); wait for it to finish, or choose another folder",
        dir.display(),
        pid.map_or_else(|| "its pid is not known yet".to_string(), |p| format!("pid {p}"))
    )]
    Busy { dir: PathBuf, pid: Option<u32> },
    #[error("cannot lock {}: {source}", path.display())]
    Io { path: PathBuf, source: io::Error },
}

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Exclusive,
    Shared,
}

fn open(path: &Path, create: bool) -> io::Result<std::fs::File> {
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true);
    if create {
        opts.write(true).create(true);
    }
    // A link planted at the lock's name is refused, not followed.
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut opts, libc::O_NOFOLLOW | libc::O_NONBLOCK);
    let f = opts.open(path)?;
    if !f.metadata()?.is_file() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "not a regular file",
        ));
    }
    Ok(f)
}

#[cfg(unix)]
fn try_lock(f: &std::fs::File, mode: Mode) -> io::Result<bool> {
    use std::os::fd::AsRawFd;
    let op = match mode {
        Mode::Exclusive => libc::LOCK_EX,
        Mode::Shared => libc::LOCK_SH,
    };
    // SAFETY: an open fd of ours.
    if unsafe { libc::flock(f.as_raw_fd(), op | libc::LOCK_NB) } == 0 {
        return Ok(true);
    }
    let e = io::Error::last_os_error();
    if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
        Ok(false)
    } else {
        Err(e)
    }
}

#[cfg(not(unix))]
fn try_lock(_f: &std::fs::File, _mode: Mode) -> io::Result<bool> {
    Ok(true)
}

/// The pid the holder wrote, if it has yet.
fn holder(f: &mut std::fs::File) -> Option<u32> {
    let mut s = String::new();
    f.rewind().ok()?;
    f.take(32).read_to_string(&mut s).ok()?;
    s.trim().parse().ok()
}

impl FolderLock {
    /// Lock `dir` (which must exist) for writing.
    pub fn exclusive(dir: &Path) -> Result<FolderLock, LockError> {
        let path = dir.join(LOCK);
        let io_err = |source| LockError::Io {
            path: path.clone(),
            source,
        };
        let mut f = open(&path, true).map_err(io_err)?;
        if !try_lock(&f, Mode::Exclusive).map_err(io_err)? {
            return Err(LockError::Busy {
                dir: dir.to_path_buf(),
                pid: holder(&mut f),
            });
        }
        f.set_len(0)
            .and_then(|()| f.rewind())
            .and_then(|()| writeln!(f, "{}", std::process::id()))
            .map_err(io_err)?;
        Ok(FolderLock { _file: f })
    }

    /// Lock `dir` for reading: `None` when it cannot be locked because the folder is not
    /// ours to write (read-only, with no lock file in it), which no writer can hold either.
    pub fn shared(dir: &Path) -> Result<Option<FolderLock>, LockError> {
        let path = dir.join(LOCK);
        let io_err = |source| LockError::Io {
            path: path.clone(),
            source,
        };
        let opened = match open(&path, true) {
            Ok(f) => Ok(f),
            Err(e) if matches!(e.kind(), io::ErrorKind::PermissionDenied) || is_read_only(&e) => {
                open(&path, false)
            }
            Err(e) => Err(e),
        };
        let mut f = match opened {
            Ok(f) => f,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io_err(e)),
        };
        if !try_lock(&f, Mode::Shared).map_err(io_err)? {
            return Err(LockError::Busy {
                dir: dir.to_path_buf(),
                pid: holder(&mut f),
            });
        }
        Ok(Some(FolderLock { _file: f }))
    }
}

fn is_read_only(e: &io::Error) -> bool {
    #[cfg(unix)]
    return e.raw_os_error() == Some(libc::EROFS);
    #[cfg(not(unix))]
    return false;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_writer_is_refused_naming_the_first() {
        let d = tempfile::tempdir().unwrap();
        let held = FolderLock::exclusive(d.path()).unwrap();
        // flock locks belong to the open file, so a second open in this process contends.
        match FolderLock::exclusive(d.path()) {
            Err(LockError::Busy { pid, .. }) => assert_eq!(pid, Some(std::process::id())),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            FolderLock::shared(d.path()),
            Err(LockError::Busy { .. })
        ));
        drop(held);
        let reader = FolderLock::shared(d.path()).unwrap();
        assert!(reader.is_some());
        assert!(
            FolderLock::shared(d.path()).unwrap().is_some(),
            "readers share"
        );
        assert!(FolderLock::exclusive(d.path()).is_err());
    }

    #[cfg(unix)]
    #[test]
    fn a_link_at_the_lock_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let victim = d.path().join("victim");
        std::fs::write(&victim, "keep").unwrap();
        std::os::unix::fs::symlink(&victim, d.path().join(LOCK)).unwrap();
        assert!(matches!(
            FolderLock::exclusive(d.path()),
            Err(LockError::Io { .. })
        ));
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
    }
}
