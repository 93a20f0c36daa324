//! The learning curve: steps per episode of each planner's latest run (ratatui Chart).

use crate::tui::component::Component;
use crate::tui::model::PlannerTrack;
use crate::tui::run_view::RunView;
use crate::tui::theme;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::Line;
use ratatui::widgets::{Axis, Block, Chart, Dataset, GraphType, Paragraph, Widget};

/// The chart panel (no keys of its own).
pub struct ChartPanel;

impl Component<RunView> for ChartPanel {
    fn name(&self) -> &'static str {
        "learning curve"
    }

    fn render(&self, v: &RunView, area: Rect, buf: &mut Buffer) {
        render(&v.model.planners, v.selected, area, buf);
    }
}

pub fn render(planners: &[PlannerTrack], selected: usize, area: Rect, buf: &mut Buffer) {
    let block = Block::bordered().title(super::title(
        &[
            "learning curve".to_string(),
            "steps per episode".into(),
            "latest run".into(),
        ],
        area.width,
    ));
    let with_data: Vec<(usize, &PlannerTrack)> = planners
        .iter()
        .enumerate()
        .filter(|(_, p)| !p.curve.is_empty())
        .collect();
    if with_data.is_empty() {
        Paragraph::new("no learning episodes yet (A* plans without learning)")
            .block(block)
            .render(area, buf);
        return;
    }
    let x_max = with_data
        .iter()
        .flat_map(|(_, p)| p.curve.last().map(|&(x, _)| x))
        .fold(1.0f64, f64::max);
    let y_max = with_data
        .iter()
        .flat_map(|(_, p)| p.curve.iter().map(|&(_, y)| y))
        .fold(1.0f64, f64::max);
    // Selected planner last, so it is drawn on top.
    let mut order = with_data.clone();
    order.sort_by_key(|(i, _)| *i == selected);
    let datasets: Vec<Dataset> = order
        .iter()
        .map(|(i, p)| {
            let mut style = Style::new().fg(theme::planner_colour(*i));
            if *i == selected {
                style = style.add_modifier(Modifier::BOLD);
            }
            Dataset::default()
                .name(format!("{} run {}", p.name, p.curve_run.unwrap_or(0)))
                .marker(Marker::Braille)
                .graph_type(GraphType::Line)
                .style(style)
                .data(&p.curve)
        })
        .collect();
    let label = |v: f64| Line::from(format!("{v:.0}"));
    Chart::new(datasets)
        .block(block)
        .x_axis(
            Axis::default()
                .title("episode")
                .bounds([0.0, x_max])
                .labels([label(0.0), label(x_max / 2.0), label(x_max)]),
        )
        .y_axis(Axis::default().title("steps").bounds([0.0, y_max]).labels([
            label(0.0),
            label(y_max / 2.0),
            label(y_max),
        ]))
        .render(area, buf);
}
