//! Recording `replay.jsonl`: the runner's events folded into one line per finished run,
//! appended and synced.

use super::read::{encode, read_lines};
use super::{
    DistortedChange, ModeChange, REPLAY_FILE, ReplayError, ReplayHeader, ReplayOutcome, RunLine,
    header_line, milli, xy,
};
use crate::exec::TickRecord;
use crate::experiment::events::{Observer, RunEvent};
use crate::experiment::results::RunRecord;
use std::collections::HashMap;
use std::io::{self, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::thread::ThreadId;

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
                crate::experiment::store::commit::write_atomic(&path, text.as_bytes())?;
                text.len() as u64
            }
        };
        let mut file = crate::files::open_regular(&path, true)?;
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
