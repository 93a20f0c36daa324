//! The console's panels as components (gitui's pattern): each one draws itself, answers
//! its own keys and lists them for the help overlay, so that adding a panel is its file
//! plus its line in a screen's panel list ([`Screen::new`]). A screen is a state shared
//! by its panels and the panels laid out around it: the map column on the left, a stack
//! of panels on the right, the status bar below.
//!
//! A new panel of the run view, whole (its file), and its line in `view/run_screen.rs`:
//! ```
//! use amrlab::tui::component::{Binding, Component, Help, Reply, Screen, Slot, find, help_of};
//! use amrlab::tui::input::Key;
//! use amrlab::tui::run_view::RunView;
//! use ratatui::{buffer::Buffer, layout::Rect, widgets::{Paragraph, Widget}};
//!
//! /// Episodes seen, counted in tens or ones.
//! #[derive(Default)]
//! struct Episodes { tens: bool }
//!
//! const KEYS: &[Binding<()>] = &[Binding { keys: &[Key::Char('T')], label: "T", help: "tens / ones", action: () }];
//!
//! impl Component<RunView> for Episodes {
//!     fn name(&self) -> &'static str { "episodes" }
//!     fn help(&self) -> Vec<Help> { help_of(KEYS) }
//!     fn on_key(&mut self, key: Key, _: &mut RunView) -> Reply {
//!         if find(KEYS, key).is_none() { return Reply::Ignored }
//!         self.tens = !self.tens;
//!         Reply::Handled
//!     }
//!     fn height(&self, _: &RunView, _: Rect) -> Option<u16> { Some(1) }
//!     fn render(&self, v: &RunView, area: Rect, buf: &mut Buffer) {
//!         let n = v.model.episodes_seen / if self.tens { 10 } else { 1 };
//!         Paragraph::new(format!("episodes {n}")).render(area, buf);
//!     }
//! }
//!
//! # let opts = amrlab::tui::scripted_options();
//! # let exp = amrlab_engine::experiment::spec::load("experiments/fig1.toml".as_ref()).unwrap();
//! # let view = RunView::detached(exp, &opts);
//! let screen = Screen::new(view, 50, vec![
//!     // ... the run view's panels, then the new one's line:
//!     (Slot::Side, Box::new(Episodes::default())),
//! ]);
//! assert_eq!(screen.help()[0].0, "episodes");
//! ```

use super::input::Key;
use amrlab_engine::experiment::spec::Experiment;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use std::time::Duration;

/// One row of a panel's key table: the keys, how the help writes them, what they do. A
/// row with an empty label shares the help line of the row before (`↑↓←→` is one line).
pub struct Binding<A: 'static> {
    pub keys: &'static [Key],
    pub label: &'static str,
    pub help: &'static str,
    pub action: A,
}

/// The action of `key` in `table`.
pub fn find<A: Copy>(table: &[Binding<A>], key: Key) -> Option<A> {
    table
        .iter()
        .find(|b| b.keys.contains(&key))
        .map(|b| b.action)
}

/// A key table without its actions: what the help overlay prints and what the test of
/// clashing keys reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Help {
    pub keys: &'static [Key],
    pub label: &'static str,
    pub text: &'static str,
}

pub fn help_of<A>(table: &[Binding<A>]) -> Vec<Help> {
    table
        .iter()
        .map(|b| Help {
            keys: b.keys,
            label: b.label,
            text: b.help,
        })
        .collect()
}

/// What a key did.
pub enum Reply {
    /// Not this panel's key.
    Ignored,
    Handled,
    /// Open this experiment in the run view (the browser's `enter`).
    Open(Box<Experiment>),
}

/// Where a screen puts a panel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// The left column (the map).
    Map,
    /// The stack on the right, top to bottom.
    Side,
    /// One line at the bottom.
    Bar,
}

/// A panel of a screen whose shared state is `S`.
pub trait Component<S> {
    /// The help overlay's heading for its keys.
    fn name(&self) -> &'static str;
    fn help(&self) -> Vec<Help> {
        Vec::new()
    }
    fn on_key(&mut self, _key: Key, _state: &mut S) -> Reply {
        Reply::Ignored
    }
    /// Rows it needs in `column` (borders included); `None` takes what is left.
    fn height(&self, _state: &S, _column: Rect) -> Option<u16> {
        None
    }
    /// Whether it takes the whole area above the bar this time (a wide table on a narrow
    /// terminal).
    fn covers(&self, _state: &S, _main: Rect) -> bool {
        false
    }
    fn render(&self, state: &S, area: Rect, buf: &mut Buffer);
}

/// What a screen's state does between keys.
pub trait Live {
    /// Fold what arrived (non-blocking).
    fn pump(&mut self) {}
    /// Real time passed.
    fn on_frame(&mut self, _dt: Duration) {}
    /// Scripted time: `n` steps pass (unless paused).
    fn on_ticks(&mut self, _n: u64) {}
    /// The screen closes: stop what it runs.
    fn stop(&mut self) {}
}

/// A state and its panels.
pub struct Screen<S> {
    pub state: S,
    panels: Vec<(Slot, Box<dyn Component<S>>)>,
    /// The map column's share of the width, %.
    map_pct: u16,
}

impl<S: Live> Screen<S> {
    pub fn new(state: S, map_pct: u16, panels: Vec<(Slot, Box<dyn Component<S>>)>) -> Self {
        Screen {
            state,
            panels,
            map_pct,
        }
    }

    /// The first panel's answer to `key`.
    pub fn on_key(&mut self, key: Key) -> Reply {
        for (_, p) in &mut self.panels {
            match p.on_key(key, &mut self.state) {
                Reply::Ignored => continue,
                r => return r,
            }
        }
        Reply::Ignored
    }

    /// Each panel's keys under its name: the bar's (the screen's own controls) first,
    /// then the others in panel order.
    pub fn help(&self) -> Vec<(&'static str, Vec<Help>)> {
        let bar = self.panels.iter().filter(|(s, _)| *s == Slot::Bar);
        let rest = self.panels.iter().filter(|(s, _)| *s != Slot::Bar);
        bar.chain(rest)
            .map(|(_, p)| (p.name(), p.help()))
            .filter(|(_, h)| !h.is_empty())
            .collect()
    }

    pub fn render(&self, area: Rect, buf: &mut Buffer) {
        let of = |slot: Slot| self.panels.iter().filter(move |(s, _)| *s == slot);
        let bars = of(Slot::Bar).count() as u16;
        let [main, bar_area] = area.layout(&Layout::vertical([
            Constraint::Fill(1),
            Constraint::Length(bars),
        ]));
        for ((_, p), row) in of(Slot::Bar).zip(bar_area.rows()) {
            p.render(&self.state, row, buf);
        }
        if let Some((_, p)) = self
            .panels
            .iter()
            .find(|(s, p)| *s != Slot::Bar && p.covers(&self.state, main))
        {
            p.render(&self.state, main, buf);
            return;
        }
        let has_side = of(Slot::Side).next().is_some();
        let pct = if has_side { self.map_pct } else { 100 };
        let [left, right] = main.layout(&Layout::horizontal([
            Constraint::Percentage(pct),
            Constraint::Fill(1),
        ]));
        self.stack(of(Slot::Map), left, buf);
        self.stack(of(Slot::Side), right, buf);
    }

    /// Panels top to bottom in `area`: each its height, the ones without one sharing
    /// what is left.
    fn stack<'a>(
        &'a self,
        panels: impl Iterator<Item = &'a (Slot, Box<dyn Component<S>>)>,
        area: Rect,
        buf: &mut Buffer,
    ) {
        let panels: Vec<&dyn Component<S>> = panels.map(|(_, p)| p.as_ref()).collect();
        let constraints: Vec<Constraint> = panels
            .iter()
            .map(|p| {
                p.height(&self.state, area)
                    .map_or(Constraint::Fill(1), Constraint::Length)
            })
            .collect();
        let areas = Layout::vertical(constraints).split(area);
        for (p, a) in panels.iter().zip(areas.iter()) {
            p.render(&self.state, *a, buf);
        }
    }
}
