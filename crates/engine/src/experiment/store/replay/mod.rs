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

mod read;
mod record;

pub use read::{merge, read};
pub use record::Recorder;

use super::super::results::RunRecord;
use super::super::spec::Experiment;
use crate::grid::{Cell, Grid};
use crate::robot::Pose;
use serde::{Deserialize, Serialize};
use std::io;
use std::path::PathBuf;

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

fn header_line(h: &ReplayHeader) -> io::Result<String> {
    let mut text = serde_json::to_string(h).map_err(io::Error::other)?;
    text.push('\n');
    Ok(text)
}

#[cfg(test)]
mod tests;
