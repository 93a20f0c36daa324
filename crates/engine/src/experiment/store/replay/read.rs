//! Reading `replay.jsonl` back: whole lines only, the last line of each run, in (seed,
//! planner, run) order; and the shards' files combined.

use super::{
    FORMAT, MAX_REPLAY_BYTES, REPLAY_FILE, Replay, ReplayError, ReplayHeader, ReplayRun,
    ReplayTick, RunLine, cells, header_line,
};
use crate::robot::Pose;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::io::{self, BufRead};
use std::path::{Path, PathBuf};

/// A run line's place in the file.
#[derive(Deserialize)]
struct Key {
    seed: u64,
    planner: String,
    run: u32,
}

/// Run lines by (seed, planner index, run): the last one of each.
pub(super) type Lines = BTreeMap<(u64, usize, u32), String>;

/// The header and the run lines of `path`, and the bytes of its whole lines (a line a
/// crash cut short lies beyond, and is not read).
pub(super) fn read_lines(path: &Path) -> Result<(ReplayHeader, Lines, u64), ReplayError> {
    let io_err = |source| ReplayError::Io {
        path: path.to_path_buf(),
        source,
    };
    let bad = |line: usize, message: String| ReplayError::Bad {
        path: path.to_path_buf(),
        line,
        message,
    };
    let file = crate::files::open_regular(path, false).map_err(io_err)?;
    if file.metadata().map_err(io_err)?.len() > MAX_REPLAY_BYTES {
        return Err(bad(
            0,
            format!(
                "larger than the {} GiB a recording may be",
                MAX_REPLAY_BYTES >> 30
            ),
        ));
    }
    let mut reader = io::BufReader::new(file);
    let mut header: Option<ReplayHeader> = None;
    let mut lines = Lines::new();
    let mut valid_len = 0u64;
    let mut buf = Vec::new();
    for n in 1.. {
        buf.clear();
        let got = reader.read_until(b'\n', &mut buf).map_err(io_err)?;
        if got == 0 || buf.last() != Some(&b'\n') {
            break;
        }
        valid_len += got as u64;
        let text = std::str::from_utf8(&buf).map_err(|e| bad(n, e.to_string()))?;
        let Some(h) = &header else {
            let h: ReplayHeader = serde_json::from_str(text)
                .map_err(|e| bad(n, format!("not the header of an amrlab replay ({e})")))?;
            if h.amrlab_replay != FORMAT {
                return Err(bad(
                    n,
                    format!(
                        "replay format {} (this amrlab reads {FORMAT})",
                        h.amrlab_replay
                    ),
                ));
            }
            header = Some(h);
            continue;
        };
        let k: Key = serde_json::from_str(text).map_err(|e| bad(n, e.to_string()))?;
        let planner = h
            .planners
            .iter()
            .position(|p| *p == k.planner)
            .ok_or_else(|| bad(n, format!("no planner `{}` in the header", k.planner)))?;
        lines.insert((k.seed, planner, k.run), text.to_string());
    }
    let header = header.ok_or_else(|| bad(1, "the replay has no header line".into()))?;
    Ok((header, lines, valid_len))
}

pub(super) fn encode(header: &ReplayHeader, lines: Lines) -> io::Result<Vec<u8>> {
    let mut out = header_line(header)?;
    for line in lines.into_values() {
        out.push_str(&line);
    }
    Ok(out.into_bytes())
}

/// Read the recording of `dir`.
pub fn read(dir: &Path) -> Result<Replay, ReplayError> {
    let path = dir.join(REPLAY_FILE);
    let (header, lines, _) = read_lines(&path)?;
    let mut runs = Vec::with_capacity(lines.len());
    for (n, ((_, planner, _), text)) in lines.into_iter().enumerate() {
        let l: RunLine = serde_json::from_str(&text).map_err(|e| ReplayError::Bad {
            path: path.clone(),
            line: n + 2,
            message: e.to_string(),
        })?;
        let ticks = l
            .ticks
            .iter()
            .map(|v| ReplayTick {
                time_s: v.first().copied().unwrap_or(0) as f64 / 1000.0,
                poses: v
                    .get(1..)
                    .unwrap_or_default()
                    .chunks_exact(3)
                    .map(|p| Pose {
                        x_m: p[0] as f64 / 1000.0,
                        y_m: p[1] as f64 / 1000.0,
                        heading_rad: p[2] as f64 / 1000.0,
                    })
                    .collect(),
            })
            .collect();
        runs.push(ReplayRun {
            seed: l.seed,
            planner,
            run: l.run,
            learned: cells(&l.learned),
            walked: cells(&l.walked),
            outcome: l.outcome,
            modes: l.modes,
            distorted: l.distorted,
            ticks,
        });
    }
    Ok(Replay { header, runs })
}

/// The combined recording of the shards in `dirs` (those that have one), in the
/// canonical order; `None` when none has a recording.
pub fn merge(dirs: &[PathBuf]) -> Result<Option<(PathBuf, Vec<u8>)>, ReplayError> {
    let mut header: Option<ReplayHeader> = None;
    let mut all = Lines::new();
    for d in dirs {
        let path = d.join(REPLAY_FILE);
        if std::fs::symlink_metadata(&path).is_err() {
            continue;
        }
        let (h, lines, _) = read_lines(&path)?;
        match &header {
            Some(first) if *first != h => {
                return Err(ReplayError::Bad {
                    path,
                    line: 1,
                    message: "recorded in another world than the first shard's".into(),
                });
            }
            Some(_) => {}
            None => header = Some(h),
        }
        all.extend(lines);
    }
    let Some(header) = header else {
        return Ok(None);
    };
    let bytes = encode(&header, all).map_err(|source| ReplayError::Io {
        path: PathBuf::from(REPLAY_FILE),
        source,
    })?;
    Ok(Some((PathBuf::from(REPLAY_FILE), bytes)))
}
