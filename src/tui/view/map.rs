//! The map panel: one map, or two side by side (a replay's compare view), each with its
//! title, and the legend below; its own zoom and scroll and their keys. What it draws
//! comes from the screen's state through [`MapSource`].

use super::grid::{self, GridView, PathLayer};
use super::legend::{self, Legend};
use crate::tui::component::{Binding, Component, Help, Reply, find, help_of};
use crate::tui::input::Key;
use crate::tui::overlay::GridOverlay;
use amrlab_engine::grid::{Cell, Grid};
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::widgets::{Block, Widget};
use std::borrow::Cow;
use std::cell::Cell as StdCell;

/// One map's picture.
pub struct MapLayers<'a> {
    /// The title before the coordinates, most important first (escaped for the screen).
    pub title: Vec<String>,
    pub grid: &'a Grid,
    pub start: Option<Cell>,
    pub goal: Option<Cell>,
    pub patrols: Vec<Vec<(f64, f64)>>,
    pub paths: Vec<PathLayer<'a>>,
    pub overlay: Cow<'a, GridOverlay>,
}

/// A screen state the map panel can draw.
pub trait MapSource {
    /// One map, or two to compare side by side (the same grid).
    fn maps(&self) -> Vec<MapLayers<'_>>;
    /// What the legend names.
    fn legend(&self) -> Legend;
}

/// How the map panel maps the map to the screen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Zoom {
    /// The most detailed level at which the whole map fits.
    Fit,
    /// 0: each cell is two screen columns with a glyph; k >= 1: each half of a screen
    /// cell (upper/lower half block) covers k x k map cells.
    Level(u32),
}

#[derive(Clone, Copy)]
enum Act {
    ZoomIn,
    ZoomOut,
    ZoomFit,
    Scroll(i32, i32),
}

const KEYS: &[Binding<Act>] = &[
    Binding {
        keys: &[Key::Char('z')],
        label: "z",
        help: "zoom in",
        action: Act::ZoomIn,
    },
    Binding {
        keys: &[Key::Char('x')],
        label: "x",
        help: "zoom out",
        action: Act::ZoomOut,
    },
    Binding {
        keys: &[Key::Char('0')],
        label: "0",
        help: "fit the whole map",
        action: Act::ZoomFit,
    },
    Binding {
        keys: &[Key::Up, Key::Char('k')],
        label: "↑↓←→ hjkl",
        help: "scroll the map",
        action: Act::Scroll(0, -1),
    },
    Binding {
        keys: &[Key::Down, Key::Char('j')],
        label: "",
        help: "",
        action: Act::Scroll(0, 1),
    },
    Binding {
        keys: &[Key::Left, Key::Char('h')],
        label: "",
        help: "",
        action: Act::Scroll(-1, 0),
    },
    Binding {
        keys: &[Key::Right, Key::Char('l')],
        label: "",
        help: "",
        action: Act::Scroll(1, 0),
    },
];

/// The legend's rows below the map.
const LEGEND_ROWS: u16 = 5;

pub struct MapPanel {
    pub zoom: Zoom,
    /// Top-left map cell of the viewport.
    pub scroll: (i32, i32),
    /// The level `Fit` resolved to at the last draw, and one map's inner size then.
    pub last_fit: StdCell<u32>,
    last_size: StdCell<(u16, u16)>,
    /// The map's size in cells at the last draw.
    last_grid: StdCell<(i32, i32)>,
    /// What the last key could not do (already the closest zoom, ...), for the title.
    pub note: Option<&'static str>,
}

impl Default for MapPanel {
    fn default() -> Self {
        MapPanel {
            zoom: Zoom::Fit,
            scroll: (0, 0),
            last_fit: StdCell::new(0),
            last_size: StdCell::new((0, 0)),
            last_grid: StdCell::new((1, 1)),
            note: None,
        }
    }
}

pub fn zoom_label(k: u32) -> String {
    if k == 0 {
        "1 cell = 2 columns".into()
    } else {
        format!("{k}x{k} cells per ▀")
    }
}

impl MapPanel {
    pub fn level(&self) -> u32 {
        match self.zoom {
            Zoom::Fit => self.last_fit.get(),
            Zoom::Level(k) => k,
        }
    }

    fn zoom_by(&mut self, inward: bool) {
        let now = self.level();
        let k = if inward {
            now.saturating_sub(1)
        } else {
            (now + 1).min(self.last_fit.get())
        };
        if k == now {
            self.note = Some(if inward {
                "already the closest"
            } else {
                "already the whole map"
            });
            return;
        }
        self.zoom = Zoom::Level(k);
    }

    fn scroll_by(&mut self, dx: i32, dy: i32) {
        let (w, h) = self.last_size.get();
        let k = self.level();
        // Map cells per screen column and row at this level.
        let (cx, cy) = if k == 0 {
            (0.5, 1.0)
        } else {
            (f64::from(k), 2.0 * f64::from(k))
        };
        let step_x = ((f64::from(w) * cx) / 4.0).max(1.0) as i32;
        let step_y = ((f64::from(h) * cy) / 4.0).max(1.0) as i32;
        let (gw, gh) = self.last_grid.get();
        self.scroll.0 = (self.scroll.0 + dx * step_x).clamp(0, (gw - 1).max(0));
        self.scroll.1 = (self.scroll.1 + dy * step_y).clamp(0, (gh - 1).max(0));
    }
}

impl<S: MapSource> Component<S> for MapPanel {
    fn name(&self) -> &'static str {
        "map"
    }

    fn help(&self) -> Vec<Help> {
        help_of(KEYS)
    }

    fn on_key(&mut self, key: Key, _: &mut S) -> Reply {
        let Some(act) = find(KEYS, key) else {
            return Reply::Ignored;
        };
        self.note = None;
        match act {
            Act::ZoomIn => self.zoom_by(true),
            Act::ZoomOut => self.zoom_by(false),
            Act::ZoomFit => {
                self.zoom = Zoom::Fit;
                self.scroll = (0, 0);
            }
            Act::Scroll(dx, dy) => self.scroll_by(dx, dy),
        }
        Reply::Handled
    }

    fn render(&self, state: &S, area: Rect, buf: &mut Buffer) {
        let [maps_area, legend_area] = area.layout(&Layout::vertical([
            Constraint::Fill(1),
            Constraint::Length(LEGEND_ROWS),
        ]));
        let maps = state.maps();
        let n = maps.len().max(1) as u32;
        let areas = Layout::horizontal(vec![Constraint::Ratio(1, n); n as usize]).split(maps_area);
        let mut level = self.level();
        for (i, (m, &a)) in maps.iter().zip(areas.iter()).enumerate() {
            let block = Block::bordered();
            let inner = block.inner(a);
            if i == 0 {
                let fit =
                    grid::fit_level(m.grid.width(), m.grid.height(), inner.width, inner.height);
                self.last_fit.set(fit);
                self.last_size.set((inner.width, inner.height));
                self.last_grid
                    .set((m.grid.width() as i32, m.grid.height() as i32));
                level = match self.zoom {
                    Zoom::Fit => fit,
                    Zoom::Level(k) => k,
                };
            }
            let (ox, oy, vw, vh) =
                grid::viewport(m.grid, level, self.scroll, inner.width, inner.height);
            // What is shown first, then the zoom, then where: a narrow compare pane keeps
            // the names.
            let mut parts = m.title.clone();
            parts.push(zoom_label(level));
            if let Some(note) = self.note.filter(|_| i == 0) {
                parts.push(format!("zoom: {note}"));
            }
            parts.push(format!("x {}-{} y {}-{}", ox, ox + vw - 1, oy, oy + vh - 1));
            block.title(super::title(&parts, a.width)).render(a, buf);
            let view = GridView {
                grid: m.grid,
                start: m.start,
                goal: m.goal,
                patrols: &m.patrols,
                paths: &m.paths,
                overlay: &m.overlay,
                level,
                scroll: self.scroll,
            };
            grid::render(&view, inner, buf);
        }
        legend::render(&state.legend(), level, legend_area, buf);
    }
}
