//! The event log: the newest lines that fit, newest at the bottom.

use crate::tui::model::Log;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::widgets::{Block, Paragraph, Widget};

pub fn render(log: &Log, area: Rect, buf: &mut Buffer) {
    let inner_h = usize::from(area.height.saturating_sub(2));
    let skip = log.lines.len().saturating_sub(inner_h);
    let text: Vec<ratatui::text::Line> = log
        .lines
        .iter()
        .skip(skip)
        .map(|l| ratatui::text::Line::from(l.as_str()))
        .collect();
    Paragraph::new(text)
        .block(Block::bordered().title(" log "))
        .render(area, buf);
}
