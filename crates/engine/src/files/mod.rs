//! Reading the files a user names: regular files only (a FIFO would block, `/dev/zero`
//! never ends), and no more than a size cap, so no input can hang or exhaust memory. And
//! writing: every temporary file amrlab makes, and every file it replaces at once, without
//! following a link planted at a predictable name.

pub mod beneath;

use std::io::{self, Read, Write};
use std::path::Path;

/// Experiment files and console scripts.
pub const MAX_TEXT_BYTES: u64 = 1 << 20;
/// Map and scenario files: a 64 Mi-cell map with its line ends, and some slack.
pub const MAX_MAP_BYTES: u64 = 80 << 20;

/// How amrlab's temporary files begin (a results folder's recovery removes leftovers).
pub const TMP_PREFIX: &str = ".amrlab-";

/// Whether a file written must be on disk before it takes its name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// Synced, and its folder after the rename: results and run logs, which a crash must
    /// leave whole.
    Synced,
    /// Not synced: files made again if lost (the emulator's camera frames), where a sync
    /// per file would cost the frame rate.
    Unsynced,
}

/// The folder `path` is in (`.` for a bare file name).
pub fn parent_of(path: &Path) -> &Path {
    path.parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Sync a folder, so that the renames and creations in it are on disk.
pub fn sync_dir(dir: &Path) -> io::Result<()> {
    std::fs::File::open(dir)?.sync_all()
}

/// A temporary file in `dir` holding `bytes`: the one place amrlab makes one. Its name
/// (`.amrlab-*.tmp`) is unpredictable and it is created exclusively (`O_EXCL`), so a link
/// planted beside it is never followed. It is removed when dropped, unless persisted or
/// kept. Its mode is 0666 less the umask, as any file a user's tool writes (so results are
/// 0644 under umask 022): the name's randomness and `O_EXCL`, not the mode, keep it safe.
pub fn temp_file(
    dir: &Path,
    bytes: &[u8],
    durability: Durability,
) -> io::Result<tempfile::NamedTempFile> {
    let mut builder = tempfile::Builder::new();
    builder.prefix(TMP_PREFIX).suffix(".tmp");
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let mut tmp = builder.tempfile_in(dir)?;
    tmp.write_all(bytes)?;
    if durability == Durability::Synced {
        tmp.as_file().sync_all()?;
    }
    Ok(tmp)
}

/// Replace `path` with `bytes` at once, readers seeing the old file or the new one,
/// never a part, through a [`temp_file`] beside it. A rename replaces a link at `path`,
/// never what it points to.
pub fn replace_file(path: &Path, bytes: &[u8], durability: Durability) -> io::Result<()> {
    let dir = parent_of(path);
    temp_file(dir, bytes, durability)?
        .persist(path)
        .map_err(|e| e.error)?;
    if durability == Durability::Synced {
        sync_dir(dir)?;
    }
    Ok(())
}

/// The text of the regular file `path`, at most `limit` bytes of UTF-8.
pub fn read_text(path: &Path, limit: u64) -> io::Result<String> {
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true);
    // Opening a FIFO for reading waits for a writer; non-blocking, it returns at once and
    // the check below refuses it. Reads of regular files ignore the flag.
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut opts, libc::O_NONBLOCK);
    let file = opts.open(path)?;
    let kind = file.metadata()?.file_type();
    if !kind.is_file() {
        let what = if kind.is_dir() {
            "a directory"
        } else {
            "not a regular file (a device, FIFO or socket)"
        };
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("it is {what}; give the path of a text file"),
        ));
    }
    let mut bytes = Vec::new();
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!("the file is larger than the limit of {} MiB", limit >> 20),
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let before = String::from_utf8_lossy(&e.as_bytes()[..at]);
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        io::Error::new(
            io::ErrorKind::InvalidData,
            NotText {
                line,
                column,
                byte: at + 1,
            },
        )
    })
}

/// A file that is not UTF-8 text, and where: the first byte that is not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the file is not UTF-8 text (line {line}, column {column}, byte {byte})")]
pub struct NotText {
    pub line: usize,
    pub column: usize,
    pub byte: usize,
}

impl NotText {
    /// The (line, column) of a [`read_text`] error that is a `NotText`.
    pub fn place(e: &io::Error) -> Option<(usize, usize)> {
        e.get_ref()?
            .downcast_ref::<NotText>()
            .map(|n| (n.line, n.column))
    }
}

/// Open `path` without following a link at its name, without blocking on a FIFO, and only
/// if it is a regular file.
pub(crate) fn open_regular(path: &Path, write: bool) -> std::io::Result<std::fs::File> {
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true).write(write);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut opts, libc::O_NOFOLLOW | libc::O_NONBLOCK);
    let f = opts.open(path)?;
    if !f.metadata()?.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        ));
    }
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_devices_directories_and_large_files() {
        let e = read_text(Path::new("/dev/zero"), 10).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let e = read_text(dir.path(), 10).unwrap_err();
        assert!(e.to_string().contains("directory"), "{e}");
        let f = dir.path().join("big.txt");
        std::fs::write(&f, "x".repeat(11)).unwrap();
        let e = read_text(&f, 10).unwrap_err();
        assert!(e.to_string().contains("larger than"), "{e}");
        assert_eq!(read_text(&f, 11).unwrap().len(), 11);
        std::fs::write(&f, [0xff, 0xfe]).unwrap();
        assert!(read_text(&f, 10).unwrap_err().to_string().contains("UTF-8"));
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: mkfifo reads the NUL-terminated path we own.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = read_text(&fifo, 10).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn replace_file_replaces_a_link_at_the_target_and_leaves_its_target_alone() {
        let d = tempfile::tempdir().unwrap();
        let victim = d.path().join("victim");
        std::fs::write(&victim, "keep").unwrap();
        let frame = d.path().join("f00000001.png");
        std::os::unix::fs::symlink(&victim, &frame).unwrap();
        replace_file(&frame, b"png", Durability::Unsynced).unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
        assert_eq!(std::fs::read(&frame).unwrap(), b"png");
        assert!(!std::fs::symlink_metadata(&frame).unwrap().is_symlink());
        let names: Vec<_> = std::fs::read_dir(d.path()).unwrap().flatten().collect();
        assert_eq!(names.len(), 2, "no temporary left");
    }
}
