//! Drawing: each screen lays out its panels (`component::Screen`), each panel draws
//! itself; the help overlay and the too-small notice are drawn over any screen. Panels
//! only borrow the state.

pub mod browser;
pub mod chart;
pub mod grid;
pub mod help;
pub mod legend;
pub mod log;
pub mod map;
pub mod metrics;
pub mod numbers;
mod replay_screen;
mod run_screen;
pub mod runs;
pub mod status;
pub mod timeline;

pub use replay_screen::replay_screen;
pub use run_screen::run_screen;

use super::app::{App, MIN_SIZE, Shown};
use super::catalog::Catalog;
use super::component::{Screen, Slot};
use ratatui::Frame;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Stylize;
use ratatui::text::Line;
use ratatui::widgets::{Paragraph, Widget, Wrap};

/// The browser: one panel over the whole screen.
pub fn browser_screen(cat: Catalog) -> Screen<Catalog> {
    Screen::new(cat, 100, vec![(Slot::Map, Box::new(browser::BrowserPanel))])
}

/// Draw the whole console.
pub fn draw(frame: &mut Frame, app: &App) {
    let area = frame.area();
    render(app, area, frame.buffer_mut());
}

/// Draw the whole console into a buffer (the bench and tests call this directly).
pub fn render(app: &App, area: Rect, buf: &mut Buffer) {
    if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
        too_small(area, buf);
        return;
    }
    match &app.shown {
        Shown::Browser(s) => s.render(area, buf),
        Shown::Run(s) => s.render(area, buf),
        Shown::Replay(s) => s.render(area, buf),
    }
    if app.help {
        help::render(&app.help_sections(), area, buf);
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

/// Parts of a line joined by `sep`, as many as fit `width` from the first; when some are
/// left out, the line ends in `…`. A part is never cut, so no number is.
pub fn fit_parts(parts: &[String], sep: &str, width: usize) -> String {
    let mut out = String::new();
    for (i, p) in parts.iter().enumerate() {
        let piece = if i == 0 {
            p.clone()
        } else {
            format!("{sep}{p}")
        };
        let room_for_mark = usize::from(i + 1 < parts.len());
        if out.chars().count() + piece.chars().count() + room_for_mark > width {
            out.push('…');
            return out;
        }
        out.push_str(&piece);
    }
    out
}

/// A block title of `parts` that fits a panel of `width` columns (borders and the two
/// spaces around the title left out).
pub fn title(parts: &[String], width: u16) -> String {
    format!(
        " {} ",
        fit_parts(parts, " · ", usize::from(width).saturating_sub(4))
    )
}

/// The buffer as plain text, one line per row, trailing spaces trimmed (screen dumps and
/// snapshots).
pub fn buffer_text(buf: &Buffer) -> String {
    let a = buf.area;
    let mut out = String::new();
    for y in a.top()..a.bottom() {
        let mut line = String::new();
        for x in a.left()..a.right() {
            line.push_str(buf[(x, y)].symbol());
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}
