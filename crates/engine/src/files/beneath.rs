//! Paths inside a folder, resolved with no symbolic link followed on the way: each folder
//! of the path is opened from the one before it (`openat` with `O_NOFOLLOW`), so a link
//! planted anywhere under the folder cannot take a rename or a removal outside it. The
//! folder itself is the user's choice and is opened as named.

use std::io;
use std::path::{Component, Path};

/// Whether `rel` is a relative path of plain names (no root, no `.`, no `..`).
pub fn is_inside(rel: &Path) -> bool {
    !rel.as_os_str().is_empty() && rel.components().all(|c| matches!(c, Component::Normal(_)))
}

fn not_inside(rel: &Path) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("{} is not a path inside the folder", rel.display()),
    )
}

#[cfg(unix)]
mod imp {
    use super::{is_inside, not_inside};
    use std::ffi::{CString, OsStr};
    use std::io;
    use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
    use std::os::unix::ffi::OsStrExt;
    use std::path::Path;

    fn c_name(name: &OsStr) -> io::Result<CString> {
        CString::new(name.as_bytes()).map_err(|_| {
            io::Error::new(io::ErrorKind::InvalidInput, "a file name holds a NUL byte")
        })
    }

    fn check(ret: libc::c_int) -> io::Result<libc::c_int> {
        if ret < 0 {
            Err(io::Error::last_os_error())
        } else {
            Ok(ret)
        }
    }

    const DIR_FLAGS: libc::c_int =
        libc::O_RDONLY | libc::O_DIRECTORY | libc::O_NOFOLLOW | libc::O_CLOEXEC;

    /// The folder `root/rel` (`rel` may be empty: the root), no link followed below root.
    pub fn open_dir(root: &Path, rel: &Path) -> io::Result<OwnedFd> {
        let c = c_name(root.as_os_str())?;
        // SAFETY: a NUL-terminated path we own; the fd returned is ours to own.
        let mut fd = unsafe {
            OwnedFd::from_raw_fd(check(libc::open(
                c.as_ptr(),
                libc::O_RDONLY | libc::O_DIRECTORY | libc::O_CLOEXEC,
            ))?)
        };
        for part in rel.iter() {
            let c = c_name(part)?;
            // SAFETY: `fd` is an open folder; the name is NUL-terminated; the new fd is ours.
            fd = unsafe {
                OwnedFd::from_raw_fd(check(libc::openat(fd.as_raw_fd(), c.as_ptr(), DIR_FLAGS))?)
            };
        }
        Ok(fd)
    }

    /// The folder holding `rel` and `rel`'s last name.
    fn split(root: &Path, rel: &Path) -> io::Result<(OwnedFd, CString)> {
        if !is_inside(rel) {
            return Err(not_inside(rel));
        }
        let name = rel.file_name().ok_or_else(|| not_inside(rel))?;
        let dir = open_dir(root, rel.parent().unwrap_or(Path::new("")))?;
        Ok((dir, c_name(name)?))
    }

    pub fn exists(root: &Path, rel: &Path) -> io::Result<bool> {
        let (dir, name) = split(root, rel)?;
        // SAFETY: a zeroed stat is a valid out-buffer for fstatat.
        let mut st: libc::stat = unsafe { std::mem::zeroed() };
        // SAFETY: an open folder, a NUL-terminated name, and a buffer of the right type.
        let r = unsafe {
            libc::fstatat(
                dir.as_raw_fd(),
                name.as_ptr(),
                &mut st,
                libc::AT_SYMLINK_NOFOLLOW,
            )
        };
        match check(r) {
            Ok(_) => Ok(true),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(false),
            Err(e) => Err(e),
        }
    }

    pub fn rename(root: &Path, from: &Path, to: &Path) -> io::Result<()> {
        let (fd_from, n_from) = split(root, from)?;
        let (fd_to, n_to) = split(root, to)?;
        // SAFETY: two open folders and two NUL-terminated names.
        check(unsafe {
            libc::renameat(
                fd_from.as_raw_fd(),
                n_from.as_ptr(),
                fd_to.as_raw_fd(),
                n_to.as_ptr(),
            )
        })?;
        Ok(())
    }

    pub fn sync(root: &Path, rel: &Path) -> io::Result<()> {
        let fd = open_dir(root, rel)?;
        // SAFETY: an open fd.
        check(unsafe { libc::fsync(fd.as_raw_fd()) }).map(drop)
    }
}

#[cfg(not(unix))]
mod imp {
    //! Elsewhere: each folder on the way is checked not to be a link (a race remains).
    use super::{is_inside, not_inside};
    use std::io;
    use std::path::Path;

    fn checked(root: &Path, rel: &Path) -> io::Result<std::path::PathBuf> {
        let mut p = root.to_path_buf();
        for part in rel.iter() {
            p.push(part);
            if std::fs::symlink_metadata(&p).is_ok_and(|m| m.file_type().is_symlink()) {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!("{} is a symbolic link", p.display()),
                ));
            }
        }
        Ok(p)
    }

    pub fn exists(root: &Path, rel: &Path) -> io::Result<bool> {
        if !is_inside(rel) {
            return Err(not_inside(rel));
        }
        let parent = checked(root, rel.parent().unwrap_or(Path::new("")))?;
        Ok(std::fs::symlink_metadata(parent.join(rel.file_name().unwrap_or_default())).is_ok())
    }

    pub fn rename(root: &Path, from: &Path, to: &Path) -> io::Result<()> {
        if !is_inside(from) || !is_inside(to) {
            return Err(not_inside(to));
        }
        let a = checked(root, from.parent().unwrap_or(Path::new("")))?;
        let b = checked(root, to.parent().unwrap_or(Path::new("")))?;
        std::fs::rename(
            a.join(from.file_name().unwrap_or_default()),
            b.join(to.file_name().unwrap_or_default()),
        )
    }

    pub fn sync(_root: &Path, _rel: &Path) -> io::Result<()> {
        Ok(())
    }
}

/// Whether `root/rel` exists (as anything, a link included), no link followed on the way.
pub fn exists(root: &Path, rel: &Path) -> io::Result<bool> {
    imp::exists(root, rel)
}

/// Rename `root/from` to `root/to`, no link followed on the way to either; a link at
/// `to` itself is replaced, never followed.
pub fn rename(root: &Path, from: &Path, to: &Path) -> io::Result<()> {
    imp::rename(root, from, to)
}

/// Sync the folder `root/rel` (empty `rel`: the root), no link followed on the way.
pub fn sync(root: &Path, rel: &Path) -> io::Result<()> {
    imp::sync(root, rel)
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    #[test]
    fn a_link_on_the_way_is_not_followed() {
        let d = tempfile::tempdir().unwrap();
        let elsewhere = d.path().join("elsewhere");
        std::fs::create_dir(&elsewhere).unwrap();
        let root = d.path().join("root");
        std::fs::create_dir_all(root.join("sub")).unwrap();
        std::os::unix::fs::symlink(&elsewhere, root.join("lnk")).unwrap();
        std::fs::write(root.join("a"), "a").unwrap();
        let e = rename(&root, Path::new("a"), Path::new("lnk/victim")).unwrap_err();
        assert!(e.raw_os_error().is_some(), "{e}");
        assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0);
        rename(&root, Path::new("a"), Path::new("sub/b")).unwrap();
        assert!(exists(&root, Path::new("sub/b")).unwrap());
        assert!(!exists(&root, Path::new("a")).unwrap());
        assert!(exists(&root, Path::new("lnk")).unwrap());
        assert!(rename(&root, Path::new("sub/b"), Path::new("../x")).is_err());
        assert!(!is_inside(Path::new("")) && !is_inside(Path::new("/x")));
    }
}
