//! The legend: what every glyph and colour of the map means.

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

/// What a legend names: the planners shown (each its index, for its colour and glyph,
/// and its name) and the layers this experiment can draw.
#[derive(Debug, Clone, Default)]
pub struct Legend {
    pub planners: Vec<(usize, String)>,
    /// Robots drive (an `[execution]` table).
    pub execution: bool,
    pub patrols: bool,
    /// A planner distorts cells (DOQL).
    pub distortion: bool,
    /// A planner aims at virtual targets (DMMTQL).
    pub virtual_target: bool,
}

impl Legend {
    /// The layers the planners of these kinds draw; the virtual target comes from their
    /// traces only (`traced`).
    pub fn of(
        planners: Vec<(usize, String)>,
        kinds: &[String],
        execution: bool,
        patrols: bool,
        traced: bool,
    ) -> Legend {
        Legend {
            planners,
            execution,
            patrols,
            distortion: kinds.iter().any(|k| k == "doql"),
            virtual_target: traced && kinds.iter().any(|k| k == "dmmtql"),
        }
    }
}

/// Only what the experiment can show is named, so the legend stays short.
pub fn render(legend: &Legend, level: u32, area: Rect, buf: &mut Buffer) {
    let mut spans: Vec<Span> = Vec::new();
    spans.extend(item(
        theme::G_OBSTACLE.to_string(),
        theme::OBSTACLE,
        "obstacle",
    ));
    spans.extend(item(theme::G_FREE.to_string(), theme::FREE_DOT, "free"));
    spans.extend(item(theme::G_START.to_string(), theme::START, "start"));
    spans.extend(item(theme::G_GOAL.to_string(), theme::GOAL, "goal"));
    for (i, name) in &legend.planners {
        spans.extend(item(
            theme::planner_glyph(*i).to_string(),
            theme::planner_colour(*i),
            &format!("{name} path"),
        ));
    }
    if legend.execution {
        spans.extend(item("→↘↓", theme::ROBOT, "robot, heading"));
        spans.extend(item(
            theme::G_TRAJECTORY.to_string(),
            theme::TRAJECTORY,
            "travelled",
        ));
    }
    if legend.patrols {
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
    }
    if legend.distortion {
        spans.extend(item(
            theme::G_DISTORTED.to_string(),
            theme::DISTORTED,
            "distorted cell",
        ));
    }
    if legend.virtual_target {
        spans.extend(item(
            theme::G_VIRTUAL_TARGET.to_string(),
            theme::VIRTUAL_TARGET,
            "virtual target",
        ));
    }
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
