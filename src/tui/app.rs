//! The console: the screen shown (the browser, a run, a replay), the help overlay, and
//! the keys every screen shares (help, quit, back). Each screen's own keys belong to its
//! panels (`component`); drawing is in `view/`, which only borrows this.

use super::catalog::Catalog;
use super::component::{Binding, Help, Live, Reply, Screen, find, help_of};
use super::input::Key;
use super::replay::ReplayView;
use super::run_view::RunView;
use super::view::{replay_screen, run_screen};
use amrlab_engine::experiment::spec::Experiment;
use ratatui::Frame;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Stylize;
use ratatui::text::Line;
use ratatui::widgets::{Paragraph, Widget, Wrap};
use std::time::Duration;

pub use super::options::{MIN_SIZE, Options, microbit_ports};
pub use super::run_view::{SPEEDS, speed_label};
pub use super::view::map::{Zoom, zoom_label};

pub enum Shown {
    Browser(Screen<Catalog>),
    Run(Box<Screen<RunView>>),
    Replay(Box<Screen<ReplayView>>),
}

#[derive(Clone, Copy)]
enum Global {
    Help,
    Quit,
    Back,
}

/// The keys of every screen.
const GLOBAL: &[Binding<Global>] = &[
    Binding {
        keys: &[Key::Char('?')],
        label: "?",
        help: "this help (any key closes)",
        action: Global::Help,
    },
    Binding {
        keys: &[Key::Esc],
        label: "esc",
        help: "back (a run stops); quit",
        action: Global::Back,
    },
    Binding {
        keys: &[Key::Char('q'), Key::CtrlC],
        label: "q ctrl-c",
        help: "quit (robots stopped)",
        action: Global::Quit,
    },
];

pub struct App {
    pub shown: Shown,
    /// The browser a run view was opened from, for `esc`.
    parked: Option<Screen<Catalog>>,
    pub help: bool,
    pub quit: bool,
    pub opts: Options,
}

impl App {
    fn with(shown: Shown, opts: Options) -> App {
        App {
            shown,
            parked: None,
            help: false,
            quit: false,
            opts,
        }
    }

    /// The experiment browser over a folder of `*.toml`.
    pub fn browser(catalog: Catalog, opts: Options) -> App {
        App::with(Shown::Browser(super::view::browser_screen(catalog)), opts)
    }

    /// The run view of one experiment; its runner starts now, paused at the first step.
    pub fn run_view(exp: Experiment, opts: Options) -> App {
        App::run_of(RunView::new(exp, &opts), opts)
    }

    /// The run view of a run view's state (a fixture's, in tests).
    pub fn run_of(view: RunView, opts: Options) -> App {
        App::with(Shown::Run(Box::new(run_screen(view))), opts)
    }

    /// A recorded run of an out folder.
    pub fn replay(view: ReplayView, opts: Options) -> App {
        App::with(Shown::Replay(Box::new(replay_screen(view))), opts)
    }

    pub fn run(&self) -> Option<&RunView> {
        match &self.shown {
            Shown::Run(s) => Some(&s.state),
            _ => None,
        }
    }

    pub fn run_mut(&mut self) -> Option<&mut RunView> {
        match &mut self.shown {
            Shown::Run(s) => Some(&mut s.state),
            _ => None,
        }
    }

    pub fn replay_view(&self) -> Option<&ReplayView> {
        match &self.shown {
            Shown::Replay(s) => Some(&s.state),
            _ => None,
        }
    }

    pub fn catalog(&self) -> Option<&Catalog> {
        match &self.shown {
            Shown::Browser(s) => Some(&s.state),
            _ => None,
        }
    }

    fn live(&mut self) -> &mut dyn Live {
        match &mut self.shown {
            Shown::Browser(s) => &mut s.state,
            Shown::Run(s) => &mut s.state,
            Shown::Replay(s) => &mut s.state,
        }
    }

    /// Fold arrived events (non-blocking).
    pub fn pump(&mut self) {
        self.live().pump();
    }

    pub fn on_frame(&mut self, dt: Duration) {
        self.live().on_frame(dt);
    }

    pub fn on_ticks(&mut self, ticks: u64) {
        self.live().on_ticks(ticks);
    }

    /// Stop what the screen runs (the robots first), and end.
    pub fn quit(&mut self) {
        self.live().stop();
        self.quit = true;
    }

    /// The help overlay's sections: the shared keys, then each panel's.
    pub fn help_sections(&self) -> Vec<(&'static str, Vec<Help>)> {
        let mut out = vec![("every screen", help_of(GLOBAL))];
        out.extend(match &self.shown {
            Shown::Browser(s) => s.help(),
            Shown::Run(s) => s.help(),
            Shown::Replay(s) => s.help(),
        });
        out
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
        match find(GLOBAL, key) {
            Some(Global::Help) => self.help = true,
            Some(Global::Quit) => self.quit(),
            Some(Global::Back) => self.back(),
            None => self.screen_key(key),
        }
    }

    /// A key of the screen's own panels.
    fn screen_key(&mut self, key: Key) {
        let reply = match &mut self.shown {
            Shown::Browser(s) => s.on_key(key),
            Shown::Run(s) => s.on_key(key),
            Shown::Replay(s) => s.on_key(key),
        };
        if let Reply::Open(exp) = reply {
            let run = Shown::Run(Box::new(run_screen(RunView::new(*exp, &self.opts))));
            if let Shown::Browser(cat) = std::mem::replace(&mut self.shown, run) {
                self.parked = Some(cat);
            }
        }
    }

    /// Draw the whole console.
    pub fn draw(&self, frame: &mut Frame) {
        let area = frame.area();
        self.render(area, frame.buffer_mut());
    }

    /// Draw the whole console into a buffer: the screen shown, the help over it, or the
    /// notice of a window too small.
    pub fn render(&self, area: Rect, buf: &mut Buffer) {
        if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
            too_small(area, buf);
            return;
        }
        match &self.shown {
            Shown::Browser(s) => s.render(area, buf),
            Shown::Run(s) => s.render(area, buf),
            Shown::Replay(s) => s.render(area, buf),
        }
        if self.help {
            super::view::help::render(&self.help_sections(), area, buf);
        }
    }

    /// `esc`: from a run, back to the browser it was opened from (or the experiment's own
    /// folder), the run stopped; in the browser, a folder up; else quit.
    pub fn back(&mut self) {
        match &mut self.shown {
            Shown::Browser(s) => {
                if !s.state.up() {
                    self.quit();
                }
            }
            Shown::Replay(_) => self.quit(),
            Shown::Run(s) => {
                s.state.stop();
                let file = s.state.exp.file.clone();
                let browser = self.parked.take().unwrap_or_else(|| {
                    let dir = file
                        .parent()
                        .filter(|d| !d.as_os_str().is_empty())
                        .unwrap_or(std::path::Path::new("."));
                    super::view::browser_screen(Catalog::scan(dir))
                });
                let mut browser = browser;
                browser.state.select(&file);
                self.shown = Shown::Browser(browser);
            }
        }
    }
}

fn too_small(area: Rect, buf: &mut Buffer) {
    let text = vec![
        Line::from("amrlab needs a bigger window").bold(),
        Line::from(format!(
            "at least {}x{}; this one is {}x{}",
            MIN_SIZE.0, MIN_SIZE.1, area.width, area.height
        )),
        Line::from("enlarge it, or press q to quit"),
    ];
    let h = 3.min(area.height);
    let [_, mid, _] = area.layout(&Layout::vertical([
        Constraint::Fill(1),
        Constraint::Length(h),
        Constraint::Fill(1),
    ]));
    Paragraph::new(text)
        .centered()
        .wrap(Wrap { trim: true })
        .render(mid, buf);
}

#[cfg(test)]
mod tests {
    use super::*;
    use amrlab_engine::experiment::spec;
    use amrlab_engine::experiment::store::replay::{Replay, ReplayHeader};
    use std::path::Path;

    /// Every key of a screen does one thing: no panel's key is another's, or a shared one.
    fn assert_no_key_twice(app: &App) {
        let mut seen: Vec<(Key, &str)> = Vec::new();
        for (name, keys) in app.help_sections() {
            for h in keys {
                for k in h.keys {
                    if let Some((_, other)) = seen.iter().find(|(s, _)| s == k) {
                        panic!("{k:?} is bound by {other} and {name}");
                    }
                    seen.push((*k, name));
                }
            }
        }
        assert!(seen.iter().any(|(k, _)| *k == Key::Char('q')));
    }

    #[test]
    fn no_key_is_bound_twice_on_any_screen() {
        let opts = super::super::scripted_options();
        let exp = spec::load(Path::new("experiments/fig1.toml")).expect("fig1");
        assert_no_key_twice(&App::browser(
            Catalog::scan(Path::new("experiments")),
            opts.clone(),
        ));
        assert_no_key_twice(&App::run_of(
            RunView::detached(exp.clone(), &opts),
            opts.clone(),
        ));
        let header = ReplayHeader::of(&exp, "");
        let replay = ReplayView::new(
            Replay {
                header,
                runs: Vec::new(),
            },
            &opts,
        );
        assert_no_key_twice(&App::replay(replay, opts));
    }
}
