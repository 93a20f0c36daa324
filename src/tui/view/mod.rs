//! The panels, one file each (each draws itself and answers its own keys), the panel
//! lists of the screens, and the helpers they share. Panels only borrow the state; the
//! app above draws the screen shown, the help and the too-small notice
//! (`app::App::draw`).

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

use super::catalog::Catalog;
use super::component::{Screen, Slot};
use ratatui::buffer::Buffer;

/// The browser: one panel over the whole screen.
pub fn browser_screen(cat: Catalog) -> Screen<Catalog> {
    Screen::new(cat, 100, vec![(Slot::Map, Box::new(browser::BrowserPanel))])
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
