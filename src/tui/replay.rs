//! A recorded out folder in the console (`amrlab replay DIR`): which run is shown (and
//! which is compared beside it: another planner's run of the same seed and number, the
//! same world), the tick shown, and playback. The recording is the engine's
//! `store::replay`; the panels (`view/replay_screen.rs`) only borrow this.

use super::component::Live;
use super::model::{Level, Log};
use super::options::Options;
use amrlab_engine::experiment::store::replay::{self, REPLAY_FILE, Replay, ReplayRun};
use amrlab_engine::grid::Grid;
use amrlab_engine::text::printable;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Playback speeds, times real time.
pub const PLAYBACK: &[f64] = &[0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0];
const DEFAULT_PLAYBACK: usize = 2;

pub fn playback_label(i: usize) -> String {
    let x = PLAYBACK.get(i).copied().unwrap_or(1.0);
    format!("{x}x")
}

pub struct ReplayView {
    pub replay: Replay,
    pub grid: Grid,
    /// The folder it was read from, as shown.
    pub dir: String,
    pub seed: u64,
    /// The runs of `seed`, planner by planner, run by run (indices into `replay.runs`).
    pub list: Vec<usize>,
    /// The run shown (on the left when comparing), an index into `list`.
    pub selected: usize,
    /// The planner whose run of the same seed and number is shown on the right.
    pub compare: Option<usize>,
    pub tick: usize,
    pub playing: bool,
    pub speed: usize,
    /// Playback's clock, backend seconds (real-time playback moves it).
    clock_s: f64,
    /// The shown runs' outcomes and mode changes.
    pub log: Log,
    pub opts: Options,
}

/// The folder holding the recording of `dir`: `dir` itself, or for a sweep's `seed-S/`
/// or `pooled/` the out folder above it (and the seed S).
pub fn locate(dir: &Path) -> Option<(PathBuf, Option<u64>)> {
    if dir.join(REPLAY_FILE).is_file() {
        return Some((dir.to_path_buf(), None));
    }
    let name = dir.file_name()?.to_str()?;
    let parent = dir.parent()?;
    let seed = name.strip_prefix("seed-").and_then(|s| s.parse().ok());
    (parent.join(REPLAY_FILE).is_file() && (seed.is_some() || name == "pooled"))
        .then(|| (parent.to_path_buf(), seed))
}

impl ReplayView {
    /// Read the recording of the out folder `dir`.
    pub fn open(dir: &Path, opts: &Options) -> Result<ReplayView, String> {
        let (folder, seed) = locate(dir).ok_or_else(|| {
            format!(
                "{} holds no {REPLAY_FILE}: it is written by `amrlab run EXP --out DIR` (amrlab 0.1 \
                 out folders made before replays were recorded have none: run the experiment \
                 again with --out)",
                printable(&dir.display().to_string())
            )
        })?;
        let replay = replay::read(&folder).map_err(|e| printable(&e.to_string()).into_owned())?;
        let mut v = ReplayView::new(replay, opts);
        v.dir = printable(&folder.display().to_string()).into_owned();
        if let Some(s) = seed {
            v.set_seed(s)?;
        }
        Ok(v)
    }

    /// A recording already read (the fixtures of the panels' tests).
    pub fn new(replay: Replay, opts: &Options) -> ReplayView {
        let seed = replay.runs.first().map_or(0, |r| r.seed);
        let mut v = ReplayView {
            grid: replay.header.grid(),
            replay,
            dir: String::new(),
            seed,
            list: Vec::new(),
            selected: 0,
            compare: None,
            tick: 0,
            playing: false,
            speed: DEFAULT_PLAYBACK,
            clock_s: 0.0,
            log: Log::default(),
            opts: opts.clone(),
        };
        v.set_seed(seed).ok();
        v
    }

    /// Show the runs of experiment seed `seed`.
    pub fn set_seed(&mut self, seed: u64) -> Result<(), String> {
        let list: Vec<usize> = (0..self.replay.runs.len())
            .filter(|&i| self.replay.runs[i].seed == seed)
            .collect();
        if list.is_empty() && !self.replay.runs.is_empty() {
            let seeds: Vec<String> = self.replay.seeds().iter().map(u64::to_string).collect();
            return Err(format!(
                "no run of seed {seed} is recorded; the seeds are {}",
                seeds.join(", ")
            ));
        }
        self.seed = seed;
        self.list = list;
        self.selected = 0;
        self.shown_changed();
        Ok(())
    }

    /// The planner index of `name`.
    pub fn planner_index(&self, name: &str) -> Result<usize, String> {
        let names = &self.replay.header.planners;
        names.iter().position(|n| n == name).ok_or_else(|| {
            format!(
                "no planner `{}` in the recording; it has {}",
                printable(name),
                printable(&names.join(", "))
            )
        })
    }

    /// Show run `run` of planner `planner` (of the seed shown).
    pub fn select(&mut self, planner: usize, run: u32) -> Result<(), String> {
        let at = self.list.iter().position(|&i| {
            let r = &self.replay.runs[i];
            r.planner == planner && r.run == run
        });
        let Some(at) = at else {
            let runs: Vec<u32> = self
                .list
                .iter()
                .map(|&i| &self.replay.runs[i])
                .filter(|r| r.planner == planner)
                .map(|r| r.run)
                .collect();
            let name = printable(&self.replay.header.planners[planner]).into_owned();
            return Err(match (runs.first(), runs.last()) {
                (Some(a), Some(b)) => {
                    format!(
                        "run {run} of {name} is not recorded (seed {}: runs {a}..={b})",
                        self.seed
                    )
                }
                _ => format!("no run of {name} is recorded for seed {}", self.seed),
            });
        };
        self.selected = at;
        self.shown_changed();
        Ok(())
    }

    pub fn current(&self) -> Option<&ReplayRun> {
        self.list.get(self.selected).map(|&i| &self.replay.runs[i])
    }

    /// The compared run: the compare planner's run of the same seed and number.
    pub fn compared(&self) -> Option<&ReplayRun> {
        let c = self.compare?;
        let cur = self.current()?;
        self.list
            .iter()
            .map(|&i| &self.replay.runs[i])
            .find(|r| r.planner == c && r.run == cur.run)
    }

    /// The shown runs, left first.
    pub fn shown(&self) -> Vec<&ReplayRun> {
        self.current().into_iter().chain(self.compared()).collect()
    }

    /// The last tick of the longest shown run.
    pub fn last_tick(&self) -> usize {
        self.shown()
            .iter()
            .map(|r| r.ticks.len().saturating_sub(1))
            .max()
            .unwrap_or(0)
    }

    /// The backend time of the tick shown (of the longest run, once a shorter one ended).
    pub fn time_s(&self) -> f64 {
        self.shown()
            .iter()
            .filter_map(|r| r.ticks.get(self.tick.min(r.ticks.len().saturating_sub(1))))
            .map(|t| t.time_s)
            .fold(0.0, f64::max)
    }

    /// The end of the longest shown run, s.
    pub fn end_s(&self) -> f64 {
        self.shown()
            .iter()
            .filter_map(|r| r.ticks.last())
            .map(|t| t.time_s)
            .fold(0.0, f64::max)
    }

    /// Which run or comparison is shown changed: back to its first tick, its log anew.
    fn shown_changed(&mut self) {
        self.tick = 0;
        self.clock_s = 0.0;
        self.playing = false;
        let mut log = Log::default();
        for r in self.shown() {
            run_log(&self.replay.header.planners, r, &mut log);
        }
        self.log = log;
    }

    pub fn next_run(&mut self, forward: bool) {
        let n = self.list.len();
        if n == 0 {
            return;
        }
        self.selected = if forward {
            (self.selected + 1) % n
        } else {
            (self.selected + n - 1) % n
        };
        self.shown_changed();
    }

    /// Compare with planner `c`'s run (none: no comparison).
    pub fn set_compare(&mut self, c: Option<usize>) {
        self.compare = c;
        self.shown_changed();
    }

    /// Show tick `tick` (the last, past the end), paused.
    pub fn seek(&mut self, tick: usize) {
        self.playing = false;
        self.go_to(tick.min(i64::MAX as usize) as i64);
    }

    /// `c`: compare with the next other planner; after the last one, no comparison.
    pub fn cycle_compare(&mut self) {
        let Some(cur) = self.current().map(|r| r.planner) else {
            return;
        };
        let n = self.replay.header.planners.len();
        let start = self.compare.map_or(0, |c| c + 1);
        self.compare = (start..n).find(|&p| p != cur);
        self.shown_changed();
    }

    /// Move by `ticks` (negative: back), paused.
    pub fn step(&mut self, ticks: i64) {
        self.playing = false;
        self.go_to(self.tick as i64 + ticks);
    }

    fn go_to(&mut self, tick: i64) {
        self.tick = tick.clamp(0, self.last_tick() as i64) as usize;
        self.clock_s = self.time_s();
    }

    /// Jump by `seconds` of backend time.
    pub fn jump_s(&mut self, seconds: f64) {
        let target = self.time_s() + seconds;
        let Some(longest) = self.shown().into_iter().max_by_key(|r| r.ticks.len()) else {
            return;
        };
        let k = longest.ticks.partition_point(|t| t.time_s <= target + 1e-9);
        let k = if seconds < 0.0 {
            k.saturating_sub(1)
        } else {
            k.saturating_sub(1).max(self.tick + 1)
        };
        self.go_to(k as i64);
    }

    pub fn to_end(&mut self, end: bool) {
        self.playing = false;
        self.go_to(if end { self.last_tick() as i64 } else { 0 });
    }

    pub fn play_pause(&mut self) {
        if !self.playing && self.tick >= self.last_tick() {
            self.go_to(0);
        }
        self.playing = !self.playing;
    }

    pub fn set_speed(&mut self, faster: bool) {
        self.speed = if faster {
            (self.speed + 1).min(PLAYBACK.len() - 1)
        } else {
            self.speed.saturating_sub(1)
        };
    }

    fn advance(&mut self, ticks: u64) {
        self.go_to(self.tick as i64 + ticks as i64);
        if self.tick >= self.last_tick() {
            self.playing = false;
        }
    }
}

/// What a run's log says: how it planned, how it drove, and each change of mode.
fn run_log(planners: &[String], r: &ReplayRun, log: &mut Log) {
    let who = format!(
        "{} run {}",
        planners.get(r.planner).map_or("?", String::as_str),
        r.run
    );
    let o = &r.outcome;
    match o.path_length {
        Some(len) if o.planning_success => log.push(format!(
            "{who}: planned {len:.2} cells in {} episodes",
            o.episodes
        )),
        _ => log.push_at(
            Level::Failure,
            format!(
                "✗ {who}: planning FAILED: {}",
                o.failure.as_deref().unwrap_or("no path")
            ),
        ),
    }
    match (o.execution_success, o.time_taken_s, o.distance_m) {
        (None, ..) => log.push(format!("{who}: not executed (no [execution] table)")),
        (Some(true), Some(t), Some(d)) => {
            log.push(format!("{who}: reached the goal in {t:.2} s, {d:.3} m"))
        }
        (Some(_), t, _) => log.push_at(
            Level::Failure,
            format!(
                "✗ {who}: execution FAILED{}: {}",
                t.map_or(String::new(), |t| format!(" after {t:.2} s")),
                o.failure.as_deref().unwrap_or("?")
            ),
        ),
    }
    for m in &r.modes {
        let t = r.ticks.get(m.0 as usize).map_or(0.0, |t| t.time_s);
        log.push(format!("{who} t {t:.2} s: {} · {}", m.1, m.2));
    }
}

impl Live for ReplayView {
    fn on_frame(&mut self, dt: Duration) {
        if !self.playing {
            return;
        }
        self.clock_s += dt.as_secs_f64() * PLAYBACK[self.speed];
        let Some(longest) = self.shown().into_iter().max_by_key(|r| r.ticks.len()) else {
            return;
        };
        let k = longest
            .ticks
            .partition_point(|t| t.time_s <= self.clock_s)
            .saturating_sub(1);
        self.tick = k.max(self.tick).min(self.last_tick());
        if self.tick >= self.last_tick() {
            self.playing = false;
        }
    }

    /// Scripted time: `n` ticks pass while playing.
    fn on_ticks(&mut self, n: u64) {
        if self.playing {
            self.advance(n);
        }
    }
}
