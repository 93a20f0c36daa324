//! The console's picture of a run: a fold over [`RunEvent`]s. Each panel reads its own
//! part (grid: plans and [`GridOverlay`]; chart: curves; metrics: results; log: lines).
//! A new event kind adds a field here and an arm in [`RunModel::apply`], and a drawing
//! layer in its panel; nothing else changes.

use super::overlay::{GridOverlay, RobotView};
use amrlab_engine::experiment::results::{Results, RunRecord, aggregate};
use amrlab_engine::experiment::runner::RunEvent;
use amrlab_engine::experiment::spec::Experiment;
use amrlab_engine::plan::{Episode, Mode, Plan, TraceStep};
use amrlab_engine::robot::LinkStatus;
use amrlab_engine::text::printable;
use std::collections::VecDeque;

/// One planner's live state.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerTrack {
    /// As the panels show it (control characters escaped).
    pub name: String,
    pub kind: String,
    /// The latest plan and the run it came from.
    pub plan: Option<(u32, Plan)>,
    /// Steps per episode of the run that is learning (or learned last): (episode, steps).
    pub curve: Vec<(f64, f64)>,
    /// The run `curve` belongs to.
    pub curve_run: Option<u32>,
    /// The robot's travelled trajectory in this planner's latest execution, cell units;
    /// cleared when its next run starts.
    pub trail: Vec<(f64, f64)>,
    /// Finished runs.
    pub runs_done: u32,
}

/// How a log line reads: failures and warnings stand out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    Info,
    Warning,
    Failure,
}

/// The event log: newest last, bounded.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Log {
    pub lines: VecDeque<(Level, String)>,
}

impl Log {
    pub const CAPACITY: usize = 500;

    pub fn push(&mut self, line: impl Into<String>) {
        self.push_at(Level::Info, line);
    }

    /// Lines carry names, paths and reasons from files: their control characters are
    /// written as visible escapes here, once for every panel that shows them.
    pub fn push_at(&mut self, level: Level, line: impl Into<String>) {
        if self.lines.len() == Self::CAPACITY {
            self.lines.pop_front();
        }
        let line = line.into();
        self.lines.push_back((level, printable(&line).into_owned()));
    }

    /// The text of the last line.
    pub fn last(&self) -> Option<&str> {
        self.lines.back().map(|(_, l)| l.as_str())
    }
}

#[derive(Debug, Clone)]
pub struct RunModel {
    pub planners: Vec<PlannerTrack>,
    /// Runs per planner.
    pub runs: u32,
    /// The (planner, run) learning now.
    pub current: Option<(usize, u32)>,
    pub last_episode: Option<Episode>,
    /// Episode events seen (all planners and runs).
    pub episodes_seen: u64,
    pub records: Vec<RunRecord>,
    /// `runner::aggregate` over the finished runs, as the final report computes it.
    pub results: Option<Results>,
    pub started: bool,
    pub finished: bool,
    /// Robots, dynamic obstacles, distortion, virtual target, mode.
    pub overlay: GridOverlay,
    /// Execution ticks seen (all planners and runs).
    pub ticks_seen: u64,
    /// The control tick now (while executing).
    pub tick: Option<u64>,
    /// The robot link's latest state (`RunEvent::Link`), for the status bar.
    pub link: Option<LinkStatus>,
    /// The planner whose execution is being driven now.
    pub executing: Option<usize>,
    /// Whether the robots are real (a link whose ups and downs are news).
    real_link: bool,
    pub log: Log,
}

impl RunModel {
    pub fn new(exp: &Experiment) -> RunModel {
        RunModel {
            planners: exp
                .planners
                .iter()
                .map(|p| PlannerTrack {
                    name: printable(&p.name).into_owned(),
                    kind: p.config.kind().to_string(),
                    plan: None,
                    curve: Vec::new(),
                    curve_run: None,
                    trail: Vec::new(),
                    runs_done: 0,
                })
                .collect(),
            runs: exp.runs,
            current: None,
            last_episode: None,
            episodes_seen: 0,
            records: Vec::new(),
            results: None,
            started: false,
            finished: false,
            overlay: GridOverlay::default(),
            ticks_seen: 0,
            tick: None,
            link: None,
            executing: None,
            real_link: !exp.robot.is_sim(),
            log: Log::default(),
        }
    }

    /// Show the telling moment of a planner's grid trace: the step with the strongest
    /// distortion (DOQL), else the first escape (DMMTQL), with the virtual target then
    /// aimed at and the obstacles where they were; and log how long each mode lasted.
    fn show_trace(&mut self, planner: usize, run: u32, trace: &[TraceStep]) {
        if trace.is_empty() {
            return;
        }
        let key = trace
            .iter()
            .filter(|s| !s.distorted.is_empty())
            .max_by_key(|s| s.distorted.len())
            .or_else(|| trace.iter().find(|s| s.mode == Mode::Escape))
            .or_else(|| trace.iter().find(|s| s.virtual_target.is_some()))
            .unwrap_or(&trace[0]);
        self.overlay.distorted = key.distorted.clone();
        self.overlay.virtual_target = key
            .virtual_target
            .or_else(|| trace.iter().find_map(|s| s.virtual_target));
        self.overlay.robots = vec![RobotView {
            x: f64::from(key.cell.x) + 0.5,
            y: f64::from(key.cell.y) + 0.5,
            heading_rad: 0.0,
        }];
        self.overlay.obstacles = key
            .obstacles
            .iter()
            .map(|c| RobotView {
                x: f64::from(c.x) + 0.5,
                y: f64::from(c.y) + 0.5,
                heading_rad: 0.0,
            })
            .collect();
        self.overlay.mode = Some(format!("{:?} at step {}", key.mode, key.t).to_lowercase());
        let mut counts: Vec<(Mode, usize)> = Vec::new();
        for s in trace {
            match counts.iter_mut().find(|(m, _)| *m == s.mode) {
                Some((_, n)) => *n += 1,
                None => counts.push((s.mode, 1)),
            }
        }
        let modes: Vec<String> = counts
            .iter()
            .map(|(m, n)| format!("{m:?} {n}").to_lowercase())
            .collect();
        self.log.push(format!(
            "{} run {}: grid steps by mode: {}",
            self.name(planner),
            run,
            modes.join(", ")
        ));
    }

    /// Jobs (planner x run) in the experiment.
    pub fn jobs(&self) -> u32 {
        self.runs * self.planners.len() as u32
    }

    /// 1-based number of the job in progress (the last one once finished).
    pub fn job_now(&self) -> u32 {
        (self.records.len() as u32 + u32::from(!self.finished)).min(self.jobs())
    }

    fn name(&self, planner: usize) -> &str {
        self.planners.get(planner).map_or("?", |p| p.name.as_str())
    }

    pub fn apply(&mut self, exp: &Experiment, event: RunEvent) {
        match event {
            RunEvent::Started { planners, runs } => {
                self.started = true;
                self.log.push(format!(
                    "started {}: {} x {runs} run{}",
                    exp.name,
                    planners.join(", "),
                    if runs == 1 { "" } else { "s" }
                ));
            }
            RunEvent::Episode {
                planner,
                run,
                episode,
            } => {
                self.current = Some((planner, run));
                self.last_episode = Some(episode);
                self.tick = None;
                self.episodes_seen += 1;
                if let Some(p) = self.planners.get_mut(planner) {
                    if p.curve_run != Some(run) {
                        // A new run starts: its curve and its trail begin afresh.
                        p.curve.clear();
                        p.trail.clear();
                        p.curve_run = Some(run);
                    }
                    p.curve
                        .push((f64::from(episode.n), f64::from(episode.steps)));
                }
            }
            RunEvent::PlanReady {
                planner,
                run,
                plan,
                trace,
            } => {
                self.show_trace(planner, run, &trace);
                if plan.success {
                    let line = format!(
                        "{} run {}: path {:.2} cells, {} turns, {} episodes",
                        self.name(planner),
                        run,
                        plan.length(),
                        plan.turns(),
                        plan.episodes
                    );
                    self.log.push(line);
                } else {
                    let line = format!(
                        "✗ {} run {}: planning FAILED after {} episodes: {}",
                        self.name(planner),
                        run,
                        plan.episodes,
                        plan.failure.as_deref().unwrap_or("no path")
                    );
                    self.log.push_at(Level::Failure, line);
                }
                self.current = Some((planner, run));
                if let Some(p) = self.planners.get_mut(planner) {
                    if p.curve_run != Some(run) {
                        p.trail.clear();
                    }
                    p.plan = Some((run, plan));
                }
            }
            RunEvent::Tick { planner, run, tick } => {
                let cell = exp.cell_size_m;
                // The grid trace's distortion and virtual target stay up while the plan is
                // driven; the next plan replaces them.
                self.overlay.robots = tick
                    .poses
                    .iter()
                    .take(1)
                    .map(|p| RobotView::from_pose(p, cell))
                    .collect();
                self.executing = Some(planner);
                if let (Some(r), Some(p)) =
                    (self.overlay.robots.first(), self.planners.get_mut(planner))
                {
                    if tick.tick == 0 {
                        p.trail.clear();
                    }
                    p.trail.push((r.x, r.y));
                }
                self.overlay.obstacles = tick
                    .poses
                    .iter()
                    .skip(1)
                    .map(|p| RobotView::from_pose(p, cell))
                    .collect();
                if !tick.distorted.is_empty() {
                    self.overlay.distorted = tick.distorted.clone();
                }
                self.overlay.mode = Some(format!(
                    "{} · {} t={:.2}s",
                    tick.plan_mode.as_str(),
                    tick.mode.as_str(),
                    tick.time_s
                ));
                for e in &tick.recovery_events {
                    self.log
                        .push_at(Level::Info, format!("recovery at {:.2} s: {e}", e.time_s));
                }
                self.ticks_seen += 1;
                self.tick = Some(tick.tick);
                self.current = Some((planner, run));
            }
            RunEvent::Warning(text) => self.log.push_at(Level::Warning, format!("! {text}")),
            RunEvent::Link(status) => {
                // The simulator is always there; a real link's ups and downs are news.
                let was = self.link.as_ref().map(|l| (l.name.as_str(), l.connected));
                if self.real_link && was != Some((status.name.as_str(), status.connected)) {
                    let (level, state) = if status.connected {
                        (Level::Info, "connected")
                    } else {
                        (Level::Failure, "lost")
                    };
                    self.log
                        .push_at(level, format!("link {}: {state}", status.name));
                }
                self.link = Some(status);
            }
            RunEvent::RunFinished { record } => {
                self.tick = None;
                let who = format!("{} run {}", self.name(record.planner), record.run);
                // A walk among the patrols can fail after a plan that looked fine (a QL
                // collision on the grid): said here, where the record knows.
                if !record.planning.success && !exp.obstacles.is_empty() {
                    let why = record.planning.failure.as_deref().unwrap_or("no path");
                    self.log
                        .push_at(Level::Failure, format!("✗ {who}: planning FAILED: {why}"));
                }
                if let Some(e) = &record.execution {
                    match &e.failure {
                        None => self.log.push(format!(
                            "{who}: executed in {} s, {} m",
                            opt(e.time_taken_s, 2),
                            opt(e.distance_m, 3)
                        )),
                        Some(why) => self
                            .log
                            .push_at(Level::Failure, format!("✗ {who}: execution FAILED: {why}")),
                    }
                }
                if self.executing == Some(record.planner) {
                    self.executing = None;
                }
                if let Some(p) = self.planners.get_mut(record.planner) {
                    p.runs_done += 1;
                }
                self.records.push(*record);
                self.results = Some(aggregate(exp, self.records.clone(), true));
            }
            RunEvent::Finished => {
                self.finished = true;
                self.current = None;
                self.log.push(format!(
                    "finished: {} runs; s saves the results",
                    self.records.len()
                ));
            }
        }
    }
}

/// A measured value with fixed decimals, `n/a` when not measured.
fn opt(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "n/a".into(), |v| format!("{v:.decimals$}"))
}

/// A patrol's way-points through the cell centres, in cell units.
pub fn patrol_line(cells: &[amrlab_engine::grid::Cell]) -> Vec<(f64, f64)> {
    cells
        .iter()
        .map(|c| (f64::from(c.x) + 0.5, f64::from(c.y) + 0.5))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use amrlab_engine::experiment::runner::{Observer, RunOptions};
    use amrlab_engine::experiment::spec;
    use std::path::Path;
    use std::sync::Mutex;

    struct Collect(Mutex<Vec<RunEvent>>);
    impl Observer for Collect {
        fn on_event(&self, e: RunEvent) {
            if let Ok(mut v) = self.0.lock() {
                v.push(e);
            }
        }
    }

    #[test]
    fn folding_all_events_matches_the_final_report() {
        let mut exp = spec::load(Path::new("experiments/fig1.toml")).expect("fig1");
        exp.runs = 2;
        let c = Collect(Mutex::new(Vec::new()));
        let opts = RunOptions {
            threads: 1,
            episode_events: true,
            trace: true,
            tick_events: true,
            ..RunOptions::default()
        };
        let results = amrlab_engine::experiment::runner::run(&exp, &opts, &c);
        let mut m = RunModel::new(&exp);
        for e in c.0.into_inner().expect("events") {
            m.apply(&exp, e);
        }
        assert!(m.finished);
        assert_eq!(m.records.len(), 4);
        assert_eq!(m.job_now(), 4);
        // JSON, not ==: an undefined improvement is NaN, and NaN != NaN.
        let json = amrlab_engine::experiment::report::json::to_string;
        assert_eq!(m.results.as_ref().map(json), Some(json(&results)));
        let ql = &m.planners[0];
        assert_eq!(ql.curve_run, Some(2), "runs count from 1");
        assert_eq!(
            ql.curve.len() as u32,
            results.planners[0].runs[1].planning.episodes
        );
        assert!(m.planners[1].plan.as_ref().is_some_and(|(_, p)| p.success));
    }
}
