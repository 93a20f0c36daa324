//! The console's screens and the key dispatch (ratatui demo2's shape): the browser, the run
//! view ([`RunView`], its state and key methods), the help overlay. Drawing is in `view/`,
//! which only borrows this.

use super::catalog::Catalog;
use super::input::{Action, Key, action_of};
use amrlab_engine::experiment::spec::Experiment;
use std::time::Duration;

pub use super::options::{MIN_SIZE, Options, microbit_ports};
pub use super::run_view::{RunView, SPEEDS, Zoom, speed_label, zoom_label};

pub enum Screen {
    Browser(Catalog),
    Run(Box<RunView>),
}

pub struct App {
    pub screen: Screen,
    /// The browser a run view was opened from, for `esc`.
    parked: Option<Catalog>,
    pub help: bool,
    pub quit: bool,
    pub opts: Options,
}

impl App {
    /// The experiment browser over a folder of `*.toml`.
    pub fn browser(catalog: Catalog, opts: Options) -> App {
        App {
            screen: Screen::Browser(catalog),
            parked: None,
            help: false,
            quit: false,
            opts,
        }
    }

    /// The run view of one experiment; its runner starts now.
    pub fn run_view(exp: Experiment, opts: Options) -> App {
        let view = RunView::new(exp, &opts);
        App {
            screen: Screen::Run(Box::new(view)),
            parked: None,
            help: false,
            quit: false,
            opts,
        }
    }

    pub fn run(&self) -> Option<&RunView> {
        match &self.screen {
            Screen::Run(v) => Some(v),
            Screen::Browser(_) => None,
        }
    }

    pub fn run_mut(&mut self) -> Option<&mut RunView> {
        match &mut self.screen {
            Screen::Run(v) => Some(v),
            Screen::Browser(_) => None,
        }
    }

    /// Fold arrived events (non-blocking).
    pub fn pump(&mut self) {
        if let Some(v) = self.run_mut() {
            v.pump();
        }
    }

    pub fn on_frame(&mut self, dt: Duration) {
        if let Some(v) = self.run_mut() {
            v.on_frame(dt);
        }
    }

    pub fn on_ticks(&mut self, ticks: u64) {
        let opts = self.opts.clone();
        if let Some(v) = self.run_mut() {
            v.on_ticks(ticks, &opts);
        }
    }

    pub fn quit(&mut self) {
        if let Some(v) = self.run_mut() {
            v.stop();
        }
        self.quit = true;
    }

    pub fn on_key(&mut self, key: Key) {
        if key == Key::CtrlC {
            self.quit();
            return;
        }
        if self.help {
            self.help = false;
            return;
        }
        let Some(action) = action_of(key) else {
            return;
        };
        match action {
            Action::Help => self.help = true,
            Action::Quit => self.quit(),
            Action::Back => self.back(),
            _ => {
                let opts = self.opts.clone();
                match &mut self.screen {
                    Screen::Browser(cat) => {
                        if let Some(exp) = browser_action(cat, action) {
                            let view = Screen::Run(Box::new(RunView::new(exp, &opts)));
                            if let Screen::Browser(cat) = std::mem::replace(&mut self.screen, view)
                            {
                                self.parked = Some(cat);
                            }
                        }
                    }
                    Screen::Run(v) => run_action(v, action, &opts),
                }
            }
        }
    }

    /// `esc`: from a run, back to the browser it was opened from (or the experiment's own
    /// folder), the run stopped; from the browser, quit.
    pub fn back(&mut self) {
        let Screen::Run(v) = &mut self.screen else {
            self.quit();
            return;
        };
        v.stop();
        let file = v.exp.file.clone();
        let cat = self.parked.take().unwrap_or_else(|| {
            let dir = file
                .parent()
                .filter(|d| !d.as_os_str().is_empty())
                .unwrap_or(std::path::Path::new("."));
            Catalog::scan(dir)
        });
        let mut cat = cat;
        cat.select_file(&file);
        self.screen = Screen::Browser(cat);
    }
}

/// A browser key; returns the experiment to open.
fn browser_action(cat: &mut Catalog, action: Action) -> Option<Experiment> {
    match action {
        Action::ScrollDown | Action::NextPlanner => cat.next(),
        Action::ScrollUp | Action::PrevPlanner => cat.prev(),
        Action::Reload => cat.reload(),
        Action::Open => {
            if let Some(Ok(exp)) = cat.current().map(|e| &e.experiment) {
                return Some(exp.clone());
            }
        }
        _ => {}
    }
    None
}

fn run_action(v: &mut RunView, action: Action, opts: &Options) {
    match action {
        Action::PauseResume => v.pause_resume(opts),
        Action::Step => v.step(opts),
        Action::Faster => v.set_speed(true, opts),
        Action::Slower => v.set_speed(false, opts),
        Action::NextPlanner => v.next_planner(true),
        Action::PrevPlanner => v.next_planner(false),
        Action::Restart => v.restart(opts),
        Action::SwitchBackend => v.switch_backend(opts),
        Action::Save => v.save(opts),
        Action::ZoomIn => v.zoom(true),
        Action::ZoomOut => v.zoom(false),
        Action::ZoomFit => v.zoom_fit(),
        Action::ScrollUp => v.scroll_by(0, -1),
        Action::ScrollDown => v.scroll_by(0, 1),
        Action::ScrollLeft => v.scroll_by(-1, 0),
        Action::ScrollRight => v.scroll_by(1, 0),
        Action::PaperView => v.toggle_paper(),
        Action::LogOlder => v.scroll_log(true),
        Action::LogNewer => v.scroll_log(false),
        Action::Open | Action::Help | Action::Quit | Action::Back | Action::Reload => {}
    }
}
