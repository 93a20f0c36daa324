//! The run view's shared state and one small method per runner key: the runner behind
//! its gate, pause, step, skip, speed, planner, restart, backend, save, and the clock.
//! Opening an experiment starts it paused. The panels (`view/`) keep their own state
//! (zoom, the paper view, the log's scrollback) and only borrow this.

use super::component::Live;
use super::driver::Runner;
use super::model::RunModel;
use super::options::Options;
use amrlab_engine::exec::RobotSpec;
use amrlab_engine::experiment::results::aggregate;
use amrlab_engine::experiment::spec::Experiment;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Speeds in step events (episodes) per second; `None` is full speed.
pub const SPEEDS: &[Option<u32>] = &[
    Some(1),
    Some(2),
    Some(5),
    Some(10),
    Some(20),
    Some(50),
    Some(100),
    Some(200),
    Some(500),
    Some(1000),
    Some(2000),
    Some(5000),
    None,
];
const DEFAULT_SPEED: usize = 6;

pub struct RunView {
    pub exp: Experiment,
    pub model: RunModel,
    runner: Option<Runner>,
    pub opts: Options,
    pub paused: bool,
    pub speed: usize,
    /// The planner drawn on top and in bold.
    pub selected: usize,
    /// The last message for the user (also in the log).
    pub message: Option<String>,
    pub saved_to: Option<PathBuf>,
    started_at: Instant,
    /// Time spent paused before the current pause, and since when paused now: the
    /// clock stops while paused (and when the run finished).
    paused_for: Duration,
    paused_since: Option<Instant>,
    finished_after: Option<Duration>,
    credit: f64,
}

impl RunView {
    /// The run view of `exp`, its runner started and stopped at the first step: paused.
    pub fn new(exp: Experiment, opts: &Options) -> RunView {
        let mut v = RunView::detached(exp, opts);
        v.start();
        v
    }

    /// Without a runner: the model is filled by hand (the panels' fixture tests).
    pub fn detached(exp: Experiment, opts: &Options) -> RunView {
        RunView {
            model: RunModel::new(&exp),
            exp,
            runner: None,
            opts: opts.clone(),
            paused: true,
            speed: DEFAULT_SPEED,
            selected: 0,
            message: None,
            saved_to: None,
            started_at: Instant::now(),
            paused_for: Duration::ZERO,
            paused_since: Some(Instant::now()),
            finished_after: None,
            credit: 0.0,
        }
    }

    fn start(&mut self) {
        self.model = RunModel::new(&self.exp);
        self.started_at = Instant::now();
        self.paused_for = Duration::ZERO;
        self.paused_since = self.paused.then(Instant::now);
        self.finished_after = None;
        self.credit = 0.0;
        match Runner::start(self.exp.clone(), self.opts.plan_trace) {
            Ok(r) => self.runner = Some(r),
            Err(e) => self.say(format!("cannot start the runner thread: {e}")),
        }
        if !self.opts.sync && SPEEDS[self.speed].is_none() && !self.paused {
            self.set_unlimited(true);
        }
        self.settle();
    }

    fn say(&mut self, msg: String) {
        self.model.log.push(msg.clone());
        self.message = Some(msg);
    }

    fn runner(&mut self, f: impl FnOnce(&mut Runner)) {
        if let Some(r) = &mut self.runner {
            f(r);
        }
    }

    fn set_unlimited(&mut self, on: bool) {
        self.runner(|r| r.set_unlimited(on));
    }

    /// Fold every event that has arrived into the model, without waiting.
    pub fn pump(&mut self) {
        let events = self
            .runner
            .as_mut()
            .map(|r| r.drain(200_000))
            .unwrap_or_default();
        for e in events {
            self.model.apply(&self.exp, e);
        }
        self.note_finish();
    }

    fn note_finish(&mut self) {
        if self.model.finished && self.finished_after.is_none() {
            self.finished_after = Some(self.elapsed());
        }
    }

    /// Scripted console only: wait for the runner to stop at the gate.
    fn settle(&mut self) {
        if !self.opts.sync {
            return;
        }
        let events = self.runner.as_mut().map(|r| r.settle()).unwrap_or_default();
        for e in events {
            self.model.apply(&self.exp, e);
        }
        self.note_finish();
    }

    fn release(&mut self, n: u64) {
        if n > 0 {
            self.runner(|r| r.release(n));
            self.settle();
        }
    }

    pub fn finished(&self) -> bool {
        self.model.finished
    }

    /// Real time has passed: release steps at the chosen speed.
    pub fn on_frame(&mut self, dt: Duration) {
        if self.paused || self.finished() {
            return;
        }
        let Some(rate) = SPEEDS[self.speed] else {
            return;
        };
        self.credit += f64::from(rate) * dt.as_secs_f64();
        let want = self.credit.floor();
        self.credit -= want;
        // Never let credits pile up ahead of a slow runner: pausing must stop it soon.
        let cap = u64::from((rate / 10).max(2));
        let left = self.runner.as_ref().map_or(0, |r| r.credit());
        let n = (want as u64).min(cap.saturating_sub(left));
        if n > 0 {
            self.runner(|r| r.release(n));
        }
    }

    /// Scripted time: `ticks` steps pass unless paused.
    pub fn on_ticks(&mut self, ticks: u64) {
        if !self.paused && !self.finished() {
            self.release(ticks);
        }
    }

    pub fn pause_resume(&mut self) {
        self.paused = !self.paused;
        self.clock_pause(self.paused);
        let full = SPEEDS[self.speed].is_none() && !self.opts.sync;
        if full {
            self.set_unlimited(!self.paused);
        }
        self.say(if self.paused { "paused" } else { "resumed" }.into());
    }

    /// Stop or restart the elapsed clock.
    fn clock_pause(&mut self, pause: bool) {
        match (pause, self.paused_since) {
            (true, None) => self.paused_since = Some(Instant::now()),
            (false, Some(since)) => {
                self.paused_for += since.elapsed();
                self.paused_since = None;
            }
            _ => {}
        }
    }

    /// Pause (if running): no more steps until asked.
    fn pause(&mut self) {
        if !self.paused {
            self.paused = true;
            self.clock_pause(true);
            if SPEEDS[self.speed].is_none() && !self.opts.sync {
                self.set_unlimited(false);
            }
        }
    }

    pub fn step(&mut self) {
        self.pause();
        if self.finished() {
            self.say("finished: nothing to step (r restarts)".into());
            return;
        }
        self.release(1);
    }

    /// `e`: the rest of this learning (or execution) and the next learning at full speed,
    /// paused at the first step after the next plan: its first control tick, or the next
    /// run's first episode without an `[execution]`.
    pub fn skip(&mut self) {
        self.pause();
        if self.finished() {
            self.say("finished: nothing to skip (r restarts)".into());
            return;
        }
        self.runner(Runner::skip);
        self.settle();
        self.say(
            if self.exp.execution.is_some() {
                "skipped to the execution of the next plan"
            } else {
                "skipped to the next plan"
            }
            .into(),
        );
    }

    pub fn set_speed(&mut self, faster: bool) {
        let was_full = SPEEDS[self.speed].is_none();
        let was = self.speed;
        self.speed = if faster {
            (self.speed + 1).min(SPEEDS.len() - 1)
        } else {
            self.speed.saturating_sub(1)
        };
        if self.speed == was {
            // No change, no log line: `+` held at full speed must not flood the log.
            self.message = Some(format!("speed already {}", speed_label(self.speed)));
            return;
        }
        let full = SPEEDS[self.speed].is_none();
        if !self.opts.sync && !self.paused && was_full != full {
            self.set_unlimited(full);
        }
        self.say(format!("speed {}", speed_label(self.speed)));
    }

    pub fn next_planner(&mut self, forward: bool) {
        let n = self.model.planners.len().max(1);
        self.selected = if forward {
            (self.selected + 1) % n
        } else {
            (self.selected + n - 1) % n
        };
        let name = self.model.planners[self.selected].name.clone();
        self.say(format!("planner {name} on top"));
    }

    pub fn restart(&mut self) {
        self.runner = None;
        self.start();
        self.say("restarted from run 1".into());
    }

    /// `b`: execute on the micro:bit link (the `--port` given, else the first micro:bit
    /// found) or back on the simulator. The run starts again, so that the runner opens the
    /// new backend for every execution.
    pub fn switch_backend(&mut self) {
        if self.exp.robot.is_sim() {
            let port = self
                .opts
                .port
                .clone()
                .or_else(|| (self.opts.find_ports)().first().map(PathBuf::from));
            match port {
                None => self.say(
                    "no micro:bit found (USB 0D28:0204) and no --port given; staying on sim".into(),
                ),
                Some(port) => {
                    self.exp.robot = self
                        .exp
                        .robot
                        .microbit_at(Some(port.clone()))
                        .with_lockstep(self.opts.lockstep);
                    self.runner = None;
                    self.start();
                    self.say(format!(
                        "backend micro:bit on {}: restarted from run 1",
                        port.display()
                    ));
                }
            }
        } else {
            self.stop_robots();
            self.exp.robot = RobotSpec::default();
            self.runner = None;
            self.start();
            self.say("backend sim: restarted from run 1".into());
        }
    }

    /// Stop the run: the robots, then the runner (it ends at its next event).
    pub fn stop(&mut self) {
        self.stop_robots();
        self.runner = None;
    }

    /// Stop every robot on a micro:bit link now (safe to call more than once). The runner
    /// owns the backend and stops it when the execution ends or is cancelled; this covers
    /// a quit that does not wait for the runner thread.
    pub fn stop_robots(&mut self) {
        self.exp.robot.backend().emergency_stop();
    }

    /// The folder `s` writes to (the name made safe: [`super::save::safe_name`]).
    pub fn save_dir(&self) -> PathBuf {
        super::save::save_dir(&self.opts.save_root, &self.exp.name, self.exp.seed)
    }

    pub fn save(&mut self) {
        if self.model.records.is_empty() {
            self.say("nothing to save yet: no run has finished".into());
            return;
        }
        let results = self
            .model
            .results
            .clone()
            .unwrap_or_else(|| aggregate(&self.exp, self.model.records.clone(), false));
        let dir = self.save_dir();
        match super::save::save(&dir, &results) {
            Ok(_) => {
                self.say(format!(
                    "saved {} runs to {} (results.csv, results.json, curves.csv, paths.csv, map.map)",
                    self.model.records.len(),
                    dir.display()
                ));
                self.saved_to = Some(dir);
            }
            Err(e) => self.say(format!("cannot save to {}: {e}", dir.display())),
        }
    }

    /// Time the run has been running: paused time left out, stopped at the finish.
    pub fn elapsed(&self) -> Duration {
        if let Some(done) = self.finished_after {
            return done;
        }
        // One reading of the clock: two would let a paused clock tick backwards by the
        // time between them.
        let now = Instant::now();
        let paused = self.paused_for
            + self
                .paused_since
                .map_or(Duration::ZERO, |s| now.saturating_duration_since(s));
        now.saturating_duration_since(self.started_at)
            .saturating_sub(paused)
    }
}

pub fn speed_label(i: usize) -> String {
    match SPEEDS.get(i).copied().flatten() {
        Some(r) => format!("{r} steps/s"),
        None => "full".into(),
    }
}

impl Live for RunView {
    fn pump(&mut self) {
        RunView::pump(self);
    }
    fn on_frame(&mut self, dt: Duration) {
        RunView::on_frame(self, dt);
    }
    fn on_ticks(&mut self, n: u64) {
        RunView::on_ticks(self, n);
    }
    fn stop(&mut self) {
        RunView::stop(self);
    }
}
