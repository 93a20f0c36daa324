//! A live camera directory: the files `amrlab emulate --camera-dir DIR` writes and the
//! host's `dir:` pose source reads while a run goes on.
//!
//! - `DIR/camera.toml`: the camera's calibration (exact: the renderer's own model).
//! - `DIR/fNNNNNNNN.png`: frame N (from 1), the arena when the world clock read `time_us`.
//! - `DIR/frames.csv`: `frame,time_us,file,wall_us`, one line per frame, appended only
//!   once the PNG is complete (written to a temporary name, then renamed); `wall_us` is
//!   the wall clock at capture (microseconds since the Unix epoch), from which a host on
//!   the same machine measures a real-time frame's age. It may be left out.
//! - `DIR/truth.csv`: `frame,robot,x_m,y_m,heading_rad`, the emulated poses of each frame.
//!   The host reads it for the error statistics only, never for control.
//!
//! Sync in lockstep (CHOICE): the emulator renders a frame for every `T` frame it carries
//! out (also `T,0`), and writes it, its `frames.csv` line and its truth before it sends
//! the `T`'s ack. The host reads the frames only after the ack, so the frame it takes for
//! an observation is always the one of the world time it asked for, whatever the two
//! processes' speeds: runs stay byte-identical. In real time the host tracks every frame
//! written since its last look, up to the newest [`BACKLOG`]: the tracker then sees the
//! cars move frame by frame even when the control loop runs slower than the camera.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

/// The header of `frames.csv`.
pub const FRAMES_HEADER: &str = "frame,time_us,file,wall_us";
/// The header of `truth.csv`.
pub const TRUTH_HEADER: &str = "frame,robot,x_m,y_m,heading_rad";

/// The file name of frame `index`.
pub fn frame_file(index: u64) -> String {
    format!("f{index:08}.png")
}

/// At most this many frames are tracked per look; older unread ones are skipped.
pub const BACKLOG: usize = 8;

/// One line of `frames.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameEntry {
    pub index: u64,
    pub time_us: u64,
    pub path: PathBuf,
    /// Wall clock at capture, µs since the Unix epoch.
    pub wall_us: Option<u64>,
}

/// The wall clock now, µs since the Unix epoch.
pub fn wall_us() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64)
}

/// Reads the complete lines another process appends to a file.
struct Tail {
    path: PathBuf,
    reader: Option<BufReader<File>>,
    carry: String,
}

impl Tail {
    fn new(path: PathBuf) -> Tail {
        Tail {
            path,
            reader: None,
            carry: String::new(),
        }
    }

    /// Every line completed since the last call (the header skipped).
    fn lines(&mut self) -> std::io::Result<Vec<String>> {
        if self.reader.is_none() {
            match File::open(&self.path) {
                Ok(f) => self.reader = Some(BufReader::new(f)),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
                Err(e) => return Err(e),
            }
        }
        let r = self.reader.as_mut().expect("opened above");
        let mut text = String::new();
        r.read_to_string(&mut text)?;
        self.carry.push_str(&text);
        let mut out = Vec::new();
        while let Some(n) = self.carry.find('\n') {
            let line: String = self.carry.drain(..=n).collect();
            let line = line.trim_end();
            if !line.is_empty() && !line.starts_with("frame,") {
                out.push(line.to_string());
            }
        }
        Ok(out)
    }
}

/// The host's side of `frames.csv`.
pub struct FrameIndex {
    dir: PathBuf,
    tail: Tail,
}

impl FrameIndex {
    pub fn open(dir: &Path) -> FrameIndex {
        FrameIndex {
            dir: dir.to_path_buf(),
            tail: Tail::new(dir.join("frames.csv")),
        }
    }

    /// Whether `dir` is a live directory (it has a `frames.csv`).
    pub fn is_live(dir: &Path) -> bool {
        dir.join("frames.csv").is_file()
    }

    /// The frames written since the last call, oldest first (at most the newest
    /// [`BACKLOG`]).
    pub fn fresh(&mut self) -> Result<Vec<FrameEntry>, String> {
        let lines = self
            .tail
            .lines()
            .map_err(|e| format!("{}: {e}", self.tail.path.display()))?;
        let skip = lines.len().saturating_sub(BACKLOG);
        lines[skip..].iter().map(|l| self.entry(l)).collect()
    }

    fn entry(&self, line: &str) -> Result<FrameEntry, String> {
        let bad = || format!("{}: bad line `{line}`", self.tail.path.display());
        let mut f = line.split(',');
        let index = f.next().and_then(|v| v.parse().ok()).ok_or_else(bad)?;
        let time_us = f.next().and_then(|v| v.parse().ok()).ok_or_else(bad)?;
        let file = f.next().filter(|v| !v.is_empty()).ok_or_else(bad)?;
        let wall_us = match f.next() {
            Some(v) => Some(v.parse().map_err(|_| bad())?),
            None => None,
        };
        Ok(FrameEntry {
            index,
            time_us,
            path: self.dir.join(file),
            wall_us,
        })
    }
}

/// The host's side of `truth.csv`: each robot's true position in a frame.
pub struct TruthReader {
    tail: Tail,
    /// Rows read past the frame asked for last.
    ahead: Vec<(u64, usize, f64, f64)>,
}

impl TruthReader {
    pub fn open(dir: &Path) -> Option<TruthReader> {
        let path = dir.join("truth.csv");
        path.is_file().then(|| TruthReader {
            tail: Tail::new(path),
            ahead: Vec::new(),
        })
    }

    /// The (robot, x_m, y_m) rows of frame `index`; rows of older frames are dropped.
    pub fn of_frame(&mut self, index: u64) -> Vec<(usize, f64, f64)> {
        for line in self.tail.lines().unwrap_or_default() {
            let v: Vec<&str> = line.split(',').collect();
            let parsed = (|| {
                Some((
                    v.first()?.parse().ok()?,
                    v.get(1)?.parse().ok()?,
                    v.get(2)?.parse().ok()?,
                    v.get(3)?.parse().ok()?,
                ))
            })();
            self.ahead.extend(parsed);
        }
        self.ahead.retain(|r| r.0 >= index);
        self.ahead
            .iter()
            .filter(|r| r.0 == index)
            .map(|r| (r.1, r.2, r.3))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    #[test]
    fn only_complete_lines_count_and_a_backlog_is_capped() {
        let d = tempfile::tempdir().unwrap();
        let mut idx = FrameIndex::open(d.path());
        assert_eq!(idx.fresh().unwrap(), vec![]);
        let mut f = File::create(d.path().join("frames.csv")).unwrap();
        writeln!(f, "{FRAMES_HEADER}").unwrap();
        write!(f, "1,0,f00000001.png\n2,50000,f0000").unwrap();
        f.flush().unwrap();
        let e = idx.fresh().unwrap();
        assert_eq!((e.len(), e[0].index, e[0].time_us), (1, 1, 0));
        assert_eq!(idx.fresh().unwrap(), vec![]);
        write!(f, "0002.png\n3,100000,f00000003.png,77\n").unwrap();
        f.flush().unwrap();
        let e = idx.fresh().unwrap();
        assert_eq!((e[0].index, e[1].index, e[1].time_us), (2, 3, 100_000));
        assert_eq!(e[1].path, d.path().join("f00000003.png"));
        assert_eq!((e[0].wall_us, e[1].wall_us), (None, Some(77)));
        for k in 4..20 {
            writeln!(f, "{k},{},f.png", k * 50_000).unwrap();
        }
        let e = idx.fresh().unwrap();
        assert_eq!((e.len(), e[0].index, e[7].index), (BACKLOG, 12, 19));
        writeln!(f, "20,x,f.png").unwrap();
        assert!(idx.fresh().unwrap_err().contains("bad line"));

        let mut t = File::create(d.path().join("truth.csv")).unwrap();
        write!(
            t,
            "{TRUTH_HEADER}\n1,0,0.5,0.25,0\n2,0,0.6,0.25,0\n2,1,1,1,0\n"
        )
        .unwrap();
        let mut truth = TruthReader::open(d.path()).unwrap();
        assert_eq!(truth.of_frame(2), vec![(0, 0.6, 0.25), (1, 1.0, 1.0)]);
        assert_eq!(truth.of_frame(1), vec![]);
    }
}
