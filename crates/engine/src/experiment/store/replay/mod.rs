//! `replay.jsonl`, what `amrlab replay` shows of an out folder: the world once (map,
//! start, goal, patrol lines, planners), then one line per finished run with the route
//! the planner learned, the cells it walked on the grid, its outcome, and every control
//! tick of its execution (the time and each robot's pose).
//!
//! Fed from the runner's events ([`Recorder::observer`]); the observation that ended the
//! execution, which no tick event reports, is the last tick, from the run's record.
//! Appended (and synced) as each run finishes, before its run-log line, so a resumed run
//! keeps the recordings of the runs before the kill; a run recorded twice (killed between
//! the two appends, then run again) keeps its last line. [`Recorder::canonical`] gives the
//! file in (seed, planner, run) order, the bytes a results folder ends with, so the same
//! experiment and seed give the same file whatever the thread count; `amrlab merge`
//! combines the shards' files the same way ([`merge`]).
//!
//! Compact: whole numbers in fixed units (ms, mm, mrad), modes and distorted cells only
//! where they change. Line formats:
//! ```text
//! {"amrlab_replay":1,"experiment":..,"fingerprint":..,"cell_size_m":..,"start":[x,y],
//!  "goal":[x,y],"map":["@@..",..],"planners":[..],"kinds":[..],"patrols":[[[x,y],..],..]}
//! {"seed":1,"planner":"QL","run":3,"learned":[[x,y],..],"walked":[[x,y],..],
//!  "outcome":{..},"modes":[[tick,"follow","normal"],..],"distorted":[[tick,[[x,y],..]],..],
//!  "ticks":[[t_ms,x_mm,y_mm,heading_mrad, ..one triple per robot, the AMR first],..]}
//! ```
//! Positions are from the map's top-left corner, y downward; headings from +x toward +y.

use super::super::events::{Observer, RunEvent};
use super::super::results::RunRecord;
use super::super::spec::Experiment;
use crate::exec::TickRecord;
use crate::grid::{Cell, Grid};
use crate::robot::Pose;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::io::{self, BufRead, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::thread::ThreadId;

/// The recording's name in an out folder.
pub const REPLAY_FILE: &str = "replay.jsonl";
/// The version of the format, the header's `amrlab_replay`.
pub const FORMAT: u32 = 1;
/// The largest recording read back (a 30-run sweep of 2-minute executions is a few MB).
pub const MAX_REPLAY_BYTES: u64 = 1 << 31;

/// The first line: the world every run of the file was driven in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayHeader {
    pub amrlab_replay: u32,
    pub experiment: String,
    /// The run log's fingerprint of the experiment file and map (`runs.jsonl`).
    pub fingerprint: String,
    pub cell_size_m: f64,
    pub start: [i32; 2],
    pub goal: [i32; 2],
    /// The grid the planners saw, a row a string: `@` blocked, `.` free.
    pub map: Vec<String>,
    pub planners: Vec<String>,
    /// Each planner's kind (`ql`, `doql`, ...), in the order of `planners`.
    pub kinds: Vec<String>,
    /// The dynamic obstacles' patrol way-points, cells.
    pub patrols: Vec<Vec<[i32; 2]>>,
}

impl ReplayHeader {
    pub fn of(exp: &Experiment, fingerprint: &str) -> ReplayHeader {
        let g = &exp.world.grid;
        let map = (0..g.height() as i32)
            .map(|y| {
                (0..g.width() as i32)
                    .map(|x| {
                        if g.is_blocked(Cell::new(x, y)) {
                            '@'
                        } else {
                            '.'
                        }
                    })
                    .collect()
            })
            .collect();
        ReplayHeader {
            amrlab_replay: FORMAT,
            experiment: exp.name.clone(),
            fingerprint: fingerprint.to_string(),
            cell_size_m: exp.cell_size_m,
            start: xy(exp.world.start),
            goal: xy(exp.world.goal),
            map,
            planners: exp.planners.iter().map(|p| p.name.clone()).collect(),
            kinds: exp
                .planners
                .iter()
                .map(|p| p.config.kind().to_string())
                .collect(),
            patrols: exp
                .obstacles
                .iter()
                .map(|o| o.path.iter().copied().map(xy).collect())
                .collect(),
        }
    }

    /// The grid of `map`.
    pub fn grid(&self) -> Grid {
        let w = self.map.iter().map(|r| r.len()).max().unwrap_or(0);
        let mut g = Grid::new(w, self.map.len());
        for (y, row) in self.map.iter().enumerate() {
            for (x, c) in row.bytes().enumerate() {
                g.set_blocked(Cell::new(x as i32, y as i32), c == b'@');
            }
        }
        g
    }
}

/// How a run ended, as its results say (the recording's own summary of it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayOutcome {
    pub planning_success: bool,
    /// Cells (Eq. 5); absent when planning failed.
    pub path_length: Option<f64>,
    pub episodes: u32,
    /// Absent without an `[execution]` table.
    pub execution_success: Option<bool>,
    /// Why the run failed (planning's reason, else execution's), as the results say it.
    pub failure: Option<String>,
    pub time_taken_s: Option<f64>,
    pub distance_m: Option<f64>,
}

impl ReplayOutcome {
    fn of(r: &RunRecord) -> ReplayOutcome {
        let e = r.execution.as_ref();
        ReplayOutcome {
            planning_success: r.planning.success,
            path_length: r.planning.path_length,
            episodes: r.planning.episodes,
            execution_success: e.map(|e| e.success),
            failure: r
                .planning
                .failure
                .clone()
                .or_else(|| e.and_then(|e| e.failure.as_ref()).map(ToString::to_string)),
            time_taken_s: e.and_then(|e| e.time_taken_s),
            distance_m: e.and_then(|e| e.distance_m),
        }
    }
}

/// The modes in force from a tick on: the AMR's controller's and the planner's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeChange(pub u64, pub String, pub String);

/// The cells the planner's decisions distorted from a tick on (DOQL).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DistortedChange(pub u64, pub Vec<[i32; 2]>);

/// One run's line as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct RunLine {
    seed: u64,
    planner: String,
    run: u32,
    learned: Vec<[i32; 2]>,
    walked: Vec<[i32; 2]>,
    outcome: ReplayOutcome,
    modes: Vec<ModeChange>,
    distorted: Vec<DistortedChange>,
    ticks: Vec<Vec<i64>>,
}

/// One control tick: the backend's clock and every robot's pose, the AMR first.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayTick {
    pub time_s: f64,
    pub poses: Vec<Pose>,
}

/// One recorded run, read back.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayRun {
    pub seed: u64,
    /// Index into the header's planners.
    pub planner: usize,
    /// From 1.
    pub run: u32,
    /// The route the planner learned (what the execution drives).
    pub learned: Vec<Cell>,
    /// The cells walked at planning level (among the patrols on a dynamic map).
    pub walked: Vec<Cell>,
    pub outcome: ReplayOutcome,
    pub modes: Vec<ModeChange>,
    pub distorted: Vec<DistortedChange>,
    /// Empty when nothing was driven.
    pub ticks: Vec<ReplayTick>,
}

impl ReplayRun {
    /// The (controller, planner) modes in force at `tick`.
    pub fn modes_at(&self, tick: usize) -> Option<(&str, &str)> {
        self.modes
            .iter()
            .take_while(|m| m.0 <= tick as u64)
            .last()
            .map(|m| (m.1.as_str(), m.2.as_str()))
    }

    /// The cells distorted at `tick`.
    pub fn distorted_at(&self, tick: usize) -> Vec<Cell> {
        self.distorted
            .iter()
            .take_while(|d| d.0 <= tick as u64)
            .last()
            .map(|d| d.1.iter().map(|&[x, y]| Cell::new(x, y)).collect())
            .unwrap_or_default()
    }
}

/// A recording read back: the world and its runs in (seed, planner, run) order.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    pub header: ReplayHeader,
    pub runs: Vec<ReplayRun>,
}

impl Replay {
    /// The seeds recorded, in order.
    pub fn seeds(&self) -> Vec<u64> {
        let mut s: Vec<u64> = self.runs.iter().map(|r| r.seed).collect();
        s.dedup();
        s
    }
}

/// A recording that cannot be read as one.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: io::Error },
    #[error("{}:{line}: {message}", path.display())]
    Bad {
        path: PathBuf,
        line: usize,
        message: String,
    },
}

fn xy(c: Cell) -> [i32; 2] {
    [c.x, c.y]
}

fn cells(v: &[[i32; 2]]) -> Vec<Cell> {
    v.iter().map(|&[x, y]| Cell::new(x, y)).collect()
}

/// Metres (or radians, or seconds) as whole thousandths.
fn milli(v: f64) -> i64 {
    (v * 1000.0).round() as i64
}

/// The only reading of a tick record: its clock and poses.
fn tick_values(t: &TickRecord) -> Vec<i64> {
    let mut v = Vec::with_capacity(1 + 3 * t.poses.len());
    v.push(milli(t.time_s));
    for p in &t.poses {
        v.extend([milli(p.x_m), milli(p.y_m), milli(p.heading_rad)]);
    }
    v
}

/// The observation that ended an execution (the goal reached, a collision), which no
/// tick event reports: the AMR where the results say it ended, at the time taken, its
/// heading and the others' poses as at the tick before.
fn last_observation(record: &RunRecord, before: Option<&Vec<i64>>) -> Option<Vec<i64>> {
    let e = record.execution.as_ref()?;
    let [x, y] = *e.trajectory_m.last()?;
    let mut v = before?.clone();
    if v.len() < 4 {
        return None;
    }
    v[0] = milli(e.time_taken_s?);
    v[1] = milli(x);
    v[2] = milli(y);
    Some(v)
}

/// A run's recording while it runs.
struct Pending {
    planner: usize,
    run: u32,
    learned: Vec<[i32; 2]>,
    modes: Vec<ModeChange>,
    distorted: Vec<DistortedChange>,
    ticks: Vec<Vec<i64>>,
}

impl Pending {
    fn tick(&mut self, t: &TickRecord) {
        let k = self.ticks.len() as u64;
        let (control, plan) = (t.mode.as_str(), t.plan_mode.as_str());
        if self
            .modes
            .last()
            .is_none_or(|m| m.1 != control || m.2 != plan)
        {
            self.modes
                .push(ModeChange(k, control.to_string(), plan.to_string()));
        }
        let d: Vec<[i32; 2]> = t.distorted.iter().copied().map(xy).collect();
        let last = self.distorted.last().map_or(&[][..], |c| &c.1[..]);
        if d != last {
            self.distorted.push(DistortedChange(k, d));
        }
        self.ticks.push(tick_values(t));
    }
}

/// Records the runs of one out folder into its `replay.jsonl`.
///
/// A job's events come from the thread that runs it, and `runner::run_jobs` hears of its
/// record on that thread right after them, so what is being recorded is kept per thread.
pub struct Recorder {
    path: PathBuf,
    header: ReplayHeader,
    /// None once an append failed: a line may be cut short there, and nothing may follow.
    file: Mutex<Option<std::fs::File>>,
    pending: Mutex<HashMap<ThreadId, Pending>>,
}

/// Open `path` without following a link at its name, without blocking on a FIFO, and only
/// if it is a regular file.
fn open_regular(path: &Path, write: bool) -> io::Result<std::fs::File> {
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true).write(write);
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

impl Recorder {
    /// Record into `dir/replay.jsonl`: continued when `resume` and the file there is of
    /// the same world (its whole lines kept), else started afresh.
    pub fn open(dir: &Path, header: ReplayHeader, resume: bool) -> io::Result<Recorder> {
        let path = dir.join(REPLAY_FILE);
        let kept = if resume {
            read_lines(&path)
                .ok()
                .filter(|(h, _, _)| *h == header)
                .map(|(_, _, valid_len)| valid_len)
        } else {
            None
        };
        let valid_len = match kept {
            Some(n) => n,
            None => {
                let text = header_line(&header)?;
                super::commit::write_atomic(&path, text.as_bytes())?;
                text.len() as u64
            }
        };
        let mut file = open_regular(&path, true)?;
        file.set_len(valid_len)?;
        file.seek(io::SeekFrom::End(0))?;
        Ok(Recorder {
            path,
            header,
            file: Mutex::new(Some(file)),
            pending: Mutex::new(HashMap::new()),
        })
    }

    /// An observer that records the events it passes on to `inner`. The runner must send
    /// tick events (`RunOptions::tick_events`).
    pub fn observer<'a>(&'a self, inner: &'a dyn Observer) -> impl Observer + 'a {
        Tee {
            recorder: self,
            inner,
        }
    }

    fn note(&self, e: &RunEvent) {
        let me = std::thread::current().id();
        let mut pending = self.pending.lock().unwrap_or_else(|p| p.into_inner());
        match e {
            RunEvent::PlanReady {
                planner, run, plan, ..
            } => {
                pending.insert(
                    me,
                    Pending {
                        planner: *planner,
                        run: *run,
                        learned: plan.path.iter().copied().map(xy).collect(),
                        modes: Vec::new(),
                        distorted: Vec::new(),
                        ticks: Vec::new(),
                    },
                );
            }
            RunEvent::Tick { planner, run, tick } => {
                if let Some(p) = pending
                    .get_mut(&me)
                    .filter(|p| p.planner == *planner && p.run == *run)
                {
                    p.tick(tick);
                }
            }
            _ => {}
        }
    }

    /// Append the recording of `record` (of the experiment with `seed`), just finished on
    /// this thread, and sync it to disk.
    pub fn append(&self, seed: u64, record: &RunRecord) -> io::Result<()> {
        let me = std::thread::current().id();
        let p = self
            .pending
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .remove(&me)
            .filter(|p| p.planner == record.planner && p.run == record.run);
        let name = self
            .header
            .planners
            .get(record.planner)
            .cloned()
            .unwrap_or_default();
        let (learned, modes, distorted, mut ticks) = match p {
            Some(p) => (p.learned, p.modes, p.distorted, p.ticks),
            None => Default::default(),
        };
        if let Some(end) = last_observation(record, ticks.last()) {
            ticks.push(end);
        }
        let line = RunLine {
            seed,
            planner: name,
            run: record.run,
            learned,
            walked: record.path.iter().copied().map(xy).collect(),
            outcome: ReplayOutcome::of(record),
            modes,
            distorted,
            ticks,
        };
        let mut text = serde_json::to_string(&line).map_err(io::Error::other)?;
        text.push('\n');
        let mut slot = self.file.lock().unwrap_or_else(|p| p.into_inner());
        let Some(f) = slot.as_mut() else {
            return Err(io::Error::other("an earlier append to the replay failed"));
        };
        let written = f.write_all(text.as_bytes()).and_then(|()| f.sync_data());
        if written.is_err() {
            *slot = None;
        }
        written
    }

    /// The file in its final form: the header, then each run's last line in (seed,
    /// planner, run) order; as (name in the out folder, bytes).
    pub fn canonical(&self) -> io::Result<(PathBuf, Vec<u8>)> {
        let (header, lines, _) = read_lines(&self.path).map_err(|e| match e {
            ReplayError::Io { source, .. } => source,
            other => io::Error::new(io::ErrorKind::InvalidData, other.to_string()),
        })?;
        Ok((PathBuf::from(REPLAY_FILE), encode(&header, lines)?))
    }
}

struct Tee<'a> {
    recorder: &'a Recorder,
    inner: &'a dyn Observer,
}

impl Observer for Tee<'_> {
    fn on_event(&self, event: RunEvent) {
        self.recorder.note(&event);
        self.inner.on_event(event);
    }
}

fn header_line(h: &ReplayHeader) -> io::Result<String> {
    let mut text = serde_json::to_string(h).map_err(io::Error::other)?;
    text.push('\n');
    Ok(text)
}

/// A run line's place in the file.
#[derive(Deserialize)]
struct Key {
    seed: u64,
    planner: String,
    run: u32,
}

/// Run lines by (seed, planner index, run): the last one of each.
type Lines = BTreeMap<(u64, usize, u32), String>;

/// The header and the run lines of `path`, and the bytes of its whole lines (a line a
/// crash cut short lies beyond, and is not read).
fn read_lines(path: &Path) -> Result<(ReplayHeader, Lines, u64), ReplayError> {
    let io_err = |source| ReplayError::Io {
        path: path.to_path_buf(),
        source,
    };
    let bad = |line: usize, message: String| ReplayError::Bad {
        path: path.to_path_buf(),
        line,
        message,
    };
    let file = open_regular(path, false).map_err(io_err)?;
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

fn encode(header: &ReplayHeader, lines: Lines) -> io::Result<Vec<u8>> {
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

#[cfg(test)]
mod tests;
