//! The event log: the newest lines that fit, newest at the bottom, or older ones after
//! `pageup` (scrollback); failures in red and bold, warnings in yellow, each also marked
//! by its first character (`✗`, `!`) so they stand out without colour.

use crate::tui::component::{Binding, Component, Help, Reply, find, help_of};
use crate::tui::input::Key;
use crate::tui::model::{Level, Log};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Paragraph, Widget};

/// The first line shown when `scroll` lines from the bottom are skipped, and the scroll
/// clamped to what the log holds.
pub fn window(len: usize, rows: usize, scroll: usize) -> (usize, usize) {
    let scroll = scroll.min(len.saturating_sub(rows));
    (len.saturating_sub(rows + scroll), scroll)
}

/// A screen state with an event log.
pub trait LogSource {
    fn log(&self) -> &Log;
}

/// The log panel: its scrollback and its keys.
#[derive(Default)]
pub struct LogPanel {
    /// Lines scrolled back from the newest.
    pub scroll: usize,
}

const KEYS: &[Binding<bool>] = &[
    Binding {
        keys: &[Key::PageUp],
        label: "pgup pgdn",
        help: "older / newer lines",
        action: true,
    },
    Binding {
        keys: &[Key::PageDown],
        label: "",
        help: "",
        action: false,
    },
];

/// Lines a key scrolls.
const PAGE: usize = 5;

/// The log keeps this many rows (borders included).
pub const LOG_ROWS: u16 = 8;

impl<S: LogSource> Component<S> for LogPanel {
    fn name(&self) -> &'static str {
        "log"
    }

    fn help(&self) -> Vec<Help> {
        help_of(KEYS)
    }

    fn on_key(&mut self, key: Key, state: &mut S) -> Reply {
        let Some(older) = find(KEYS, key) else {
            return Reply::Ignored;
        };
        self.scroll = if older {
            (self.scroll + PAGE).min(state.log().lines.len())
        } else {
            self.scroll.saturating_sub(PAGE)
        };
        Reply::Handled
    }

    fn height(&self, _: &S, _: Rect) -> Option<u16> {
        Some(LOG_ROWS)
    }

    fn render(&self, state: &S, area: Rect, buf: &mut Buffer) {
        render(state.log(), self.scroll, area, buf);
    }
}

pub fn render(log: &Log, scroll: usize, area: Rect, buf: &mut Buffer) {
    let rows = usize::from(area.height.saturating_sub(2));
    let cols = usize::from(area.width.saturating_sub(2));
    let (first, scroll) = window(log.lines.len(), rows, scroll);
    let text: Vec<Line> = log
        .lines
        .iter()
        .skip(first)
        .take(rows)
        .map(|(level, l)| {
            let style = match level {
                Level::Info => Style::new(),
                Level::Warning => Style::new().fg(Color::Yellow),
                Level::Failure => Style::new()
                    .fg(Color::LightRed)
                    .add_modifier(Modifier::BOLD),
            };
            // A line too long for the panel ends in `…` (the results files hold every
            // reason in full).
            let text = if l.chars().count() > cols {
                let mut t: String = l.chars().take(cols.saturating_sub(1)).collect();
                t.push('…');
                t
            } else {
                l.clone()
            };
            Line::styled(text, style)
        })
        .collect();
    let failures = log
        .lines
        .iter()
        .filter(|(l, _)| *l == Level::Failure)
        .count();
    let plural = |n: usize| if n == 1 { "" } else { "s" };
    let mut parts = vec!["log".to_string()];
    if failures > 0 {
        parts.push(format!("{failures} failure{}", plural(failures)));
    }
    parts.push(if scroll == 0 {
        "pgup: older".into()
    } else {
        format!("{scroll} newer line{} below, pgdn", plural(scroll))
    });
    let title = super::title(&parts, area.width);
    Paragraph::new(text)
        .block(Block::bordered().title(title))
        .render(area, buf);
}

#[cfg(test)]
mod tests {
    use super::window;

    #[test]
    fn scrollback_is_clamped() {
        assert_eq!(window(10, 6, 0), (4, 0));
        assert_eq!(window(10, 6, 3), (1, 3));
        assert_eq!(window(10, 6, 99), (0, 4));
        assert_eq!(window(3, 6, 5), (0, 0));
    }
}
