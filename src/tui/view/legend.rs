//! The legend: what every glyph and colour of the grid panel means.

use crate::tui::model::PlannerTrack;
use crate::tui::theme;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget};

fn item(glyph: impl Into<String>, colour: Color, text: &str) -> [Span<'static>; 2] {
    [
        Span::styled(glyph.into(), Style::new().fg(colour)),
        Span::raw(format!(" {text}  ")),
    ]
}

pub fn render(planners: &[PlannerTrack], level: u32, area: Rect, buf: &mut Buffer) {
    let mut spans: Vec<Span> = Vec::new();
    spans.extend(item(
        theme::G_OBSTACLE.to_string(),
        theme::OBSTACLE,
        "obstacle",
    ));
    spans.extend(item(theme::G_FREE.to_string(), theme::FREE_DOT, "free"));
    spans.extend(item(theme::G_START.to_string(), theme::START, "start"));
    spans.extend(item(theme::G_GOAL.to_string(), theme::GOAL, "goal"));
    for (i, p) in planners.iter().enumerate() {
        spans.extend(item(
            theme::planner_glyph(i).to_string(),
            theme::planner_colour(i),
            &format!("{} path", p.name),
        ));
    }
    spans.extend(item("→↘↓", theme::ROBOT, "robot, heading"));
    spans.extend(item(
        theme::G_TRAJECTORY.to_string(),
        theme::TRAJECTORY,
        "travelled",
    ));
    spans.extend(item(
        theme::G_DYN_OBSTACLE.to_string(),
        theme::DYN_OBSTACLE,
        "dynamic obstacle",
    ));
    spans.extend(item(
        theme::G_PATROL.to_string(),
        theme::PATROL,
        "patrol line",
    ));
    spans.extend(item(
        theme::G_DISTORTED.to_string(),
        theme::DISTORTED,
        "distorted cell",
    ));
    spans.extend(item(
        theme::G_VIRTUAL_TARGET.to_string(),
        theme::VIRTUAL_TARGET,
        "virtual target",
    ));
    let scale = if level == 0 {
        "1 cell = 2 columns".to_string()
    } else {
        format!(
            "scaled: each ▀/▄ half is {level}x{level} cells, coloured by its top layer; grey: half or more blocked, dark grey: some"
        )
    };
    spans.push(Span::raw(scale));
    // Break between items only, never inside one.
    let width = usize::from(area.width.saturating_sub(2));
    let mut lines: Vec<Line> = Vec::new();
    let mut line: Vec<Span> = Vec::new();
    let mut used = 0;
    let mut i = 0;
    while i < spans.len() {
        let item: Vec<Span> = spans[i..(i + 2).min(spans.len())].to_vec();
        let w: usize = item.iter().map(|s| s.width()).sum();
        if used + w > width && !line.is_empty() {
            lines.push(Line::from(std::mem::take(&mut line)));
            used = 0;
        }
        used += w;
        line.extend(item);
        i += 2;
    }
    if !line.is_empty() {
        lines.push(Line::from(line));
    }
    Paragraph::new(lines)
        .block(Block::bordered().title(" legend "))
        .render(area, buf);
}
