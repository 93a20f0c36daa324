//! The run view's state and one small method per key: the runner behind its gate, pause,
//! step, speed, planner, restart, backend, save, zoom and scroll, the paper view, the log's
//! scrollback and the clock. Drawing is in `view/`, which only borrows this.

use super::driver::{Control, Runner};
use super::model::RunModel;
use super::options::Options;
use amrlab_engine::exec::RobotSpec;
use amrlab_engine::experiment::results::aggregate;
use amrlab_engine::experiment::spec::Experiment;
use std::cell::Cell as StdCell;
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

/// How the grid panel maps the map to the screen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Zoom {
    /// The most detailed level at which the whole map fits.
    Fit,
    /// 0: each cell is two screen columns with a glyph; k >= 1: each half of a screen
    /// cell (upper/lower half block) covers k x k map cells.
    Level(u32),
}

pub struct RunView {
    pub exp: Experiment,
    pub model: RunModel,
    runner: Option<Runner>,
    pub paused: bool,
    pub speed: usize,
    /// The planner drawn on top and in bold.
    pub selected: usize,
    pub zoom: Zoom,
    /// Top-left map cell of the grid viewport.
    pub scroll: (i32, i32),
    /// The last message for the user (also in the log).
    pub message: Option<String>,
    pub saved_to: Option<PathBuf>,
    /// The metrics panel shows the paper's values beside ours (`p`).
    pub paper_view: bool,
    /// Log lines scrolled back from the newest (`pageup` / `pagedown`).
    pub log_scroll: usize,
    started_at: Instant,
    /// Time spent paused before the current pause, and since when paused now: the
    /// clock stops while paused (and when the run finished).
    paused_for: Duration,
    paused_since: Option<Instant>,
    finished_after: Option<Duration>,
    credit: f64,
    /// The level `Fit` resolved to at the last draw, and the grid panel's inner size.
    pub last_fit: StdCell<u32>,
    pub last_grid_size: StdCell<(u16, u16)>,
}

impl RunView {
    pub(crate) fn new(exp: Experiment, opts: &Options) -> RunView {
        let mut v = RunView {
            model: RunModel::new(&exp),
            exp,
            runner: None,
            paused: false,
            speed: DEFAULT_SPEED,
            selected: 0,
            zoom: Zoom::Fit,
            scroll: (0, 0),
            message: None,
            saved_to: None,
            paper_view: false,
            log_scroll: 0,
            started_at: Instant::now(),
            paused_for: Duration::ZERO,
            paused_since: None,
            finished_after: None,
            credit: 0.0,
            last_fit: StdCell::new(0),
            last_grid_size: StdCell::new((0, 0)),
        };
        v.start(opts);
        v
    }

    fn start(&mut self, opts: &Options) {
        self.model = RunModel::new(&self.exp);
        self.started_at = Instant::now();
        self.paused_for = Duration::ZERO;
        self.paused_since = self.paused.then(Instant::now);
        self.finished_after = None;
        self.log_scroll = 0;
        self.credit = 0.0;
        match Runner::start(self.exp.clone()) {
            Ok(r) => self.runner = Some(r),
            Err(e) => self.say(format!("cannot start the runner thread: {e}")),
        }
        if !opts.sync && SPEEDS[self.speed].is_none() && !self.paused {
            self.control(Control::Unlimited(true));
        }
        self.settle(opts);
    }

    fn say(&mut self, msg: String) {
        self.model.log.push(msg.clone());
        self.message = Some(msg);
    }

    fn control(&mut self, c: Control) {
        if let Some(r) = &mut self.runner {
            r.send(c);
        }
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
    fn settle(&mut self, opts: &Options) {
        if !opts.sync {
            return;
        }
        let events = self.runner.as_mut().map(|r| r.settle()).unwrap_or_default();
        for e in events {
            self.model.apply(&self.exp, e);
        }
        self.note_finish();
    }

    fn release(&mut self, n: u64, opts: &Options) {
        if n > 0 {
            self.control(Control::Release(n));
            self.settle(opts);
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
        // Never let releases pile up ahead of a slow runner: pausing must stop it soon.
        let cap = u64::from((rate / 10).max(2));
        let outstanding = self.runner.as_ref().map_or(0, |r| r.outstanding());
        let n = (want as u64).min(cap.saturating_sub(outstanding));
        if n > 0 {
            self.control(Control::Release(n));
        }
    }

    /// Scripted time: `ticks` steps pass unless paused.
    pub fn on_ticks(&mut self, ticks: u64, opts: &Options) {
        if !self.paused && !self.finished() {
            self.release(ticks, opts);
        }
    }

    pub fn pause_resume(&mut self, opts: &Options) {
        self.paused = !self.paused;
        self.clock_pause(self.paused);
        let full = SPEEDS[self.speed].is_none() && !opts.sync;
        if full {
            self.control(Control::Unlimited(!self.paused));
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

    pub fn step(&mut self, opts: &Options) {
        if !self.paused {
            self.paused = true;
            self.clock_pause(true);
            if SPEEDS[self.speed].is_none() && !opts.sync {
                self.control(Control::Unlimited(false));
            }
        }
        if self.finished() {
            self.say("finished: nothing to step (r restarts)".into());
            return;
        }
        self.release(1, opts);
    }

    pub fn set_speed(&mut self, faster: bool, opts: &Options) {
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
        if !opts.sync && !self.paused && was_full != full {
            self.control(Control::Unlimited(full));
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

    pub fn restart(&mut self, opts: &Options) {
        self.runner = None;
        self.start(opts);
        self.say("restarted from run 1".into());
    }

    /// `b`: execute on the micro:bit link (the `--port` given, else the first micro:bit
    /// found) or back on the simulator. The run starts again, so that the runner opens the
    /// new backend for every execution.
    pub fn switch_backend(&mut self, opts: &Options) {
        if self.exp.robot.is_sim() {
            let port = opts
                .port
                .clone()
                .or_else(|| (opts.find_ports)().first().map(PathBuf::from));
            match port {
                None => self.say(
                    "no micro:bit found (USB 0D28:0204) and no --port given; staying on sim".into(),
                ),
                Some(port) => {
                    self.exp.robot = self
                        .exp
                        .robot
                        .microbit_at(Some(port.clone()))
                        .with_lockstep(opts.lockstep);
                    self.runner = None;
                    self.start(opts);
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
            self.start(opts);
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
    pub fn save_dir(&self, opts: &Options) -> PathBuf {
        super::save::save_dir(&opts.save_root, &self.exp.name, self.exp.seed)
    }

    pub fn save(&mut self, opts: &Options) {
        if self.model.records.is_empty() {
            self.say("nothing to save yet: no run has finished".into());
            return;
        }
        let results = self
            .model
            .results
            .clone()
            .unwrap_or_else(|| aggregate(&self.exp, self.model.records.clone(), false));
        let dir = self.save_dir(opts);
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

    fn zoom_level(&self) -> u32 {
        match self.zoom {
            Zoom::Fit => self.last_fit.get(),
            Zoom::Level(k) => k,
        }
    }

    /// Zoom in down to one cell per two columns, out up to the whole map (the fit level).
    pub fn zoom(&mut self, inward: bool) {
        let now = self.zoom_level();
        let k = if inward {
            now.saturating_sub(1)
        } else {
            (now + 1).min(self.last_fit.get())
        };
        if k == now {
            self.message = Some(
                if inward {
                    "zoom: already the closest (1 cell = 2 columns)"
                } else {
                    "zoom: already the whole map"
                }
                .into(),
            );
            return;
        }
        self.zoom = Zoom::Level(k);
        self.say(format!("zoom {}", zoom_label(k)));
    }

    pub fn toggle_paper(&mut self) {
        self.paper_view = !self.paper_view;
        self.message = Some(if self.paper_view {
            "metrics: the paper's values beside ours".into()
        } else {
            "metrics: amrlab".into()
        });
    }

    /// Scroll the log by `pages` of its height (positive: older lines).
    pub fn scroll_log(&mut self, older: bool) {
        const PAGE: usize = 5;
        self.log_scroll = if older {
            (self.log_scroll + PAGE).min(self.model.log.lines.len())
        } else {
            self.log_scroll.saturating_sub(PAGE)
        };
    }

    pub fn zoom_fit(&mut self) {
        self.zoom = Zoom::Fit;
        self.scroll = (0, 0);
        self.say("zoom: whole map".into());
    }

    pub fn scroll_by(&mut self, dx: i32, dy: i32) {
        let (w, h) = self.last_grid_size.get();
        let k = self.zoom_level();
        // Map cells per screen column and row at this level.
        let (cx, cy) = if k == 0 {
            (0.5, 1.0)
        } else {
            (k as f64, 2.0 * k as f64)
        };
        let step_x = ((f64::from(w) * cx) / 4.0).max(1.0) as i32;
        let step_y = ((f64::from(h) * cy) / 4.0).max(1.0) as i32;
        let gw = self.exp.world.grid.width() as i32;
        let gh = self.exp.world.grid.height() as i32;
        self.scroll.0 = (self.scroll.0 + dx * step_x).clamp(0, (gw - 1).max(0));
        self.scroll.1 = (self.scroll.1 + dy * step_y).clamp(0, (gh - 1).max(0));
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

pub fn zoom_label(k: u32) -> String {
    if k == 0 {
        "1 cell = 2 columns".into()
    } else {
        format!("{k}x{k} cells per ▀")
    }
}
