//! The status bar: runner state, run k/N, speed, backend and link state, seed, elapsed.

use crate::tui::app::{BackendChoice, RunView, speed_label};
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::Widget;

pub fn render(v: &RunView, frozen_clock: bool, area: Rect, buf: &mut Buffer) {
    let m = &v.model;
    let state = if m.finished {
        Span::styled(
            " ■ finished ",
            Style::new().fg(Color::Black).bg(Color::Green),
        )
    } else if v.paused {
        Span::styled(
            " ‖ paused ",
            Style::new().fg(Color::Black).bg(Color::Yellow),
        )
    } else {
        Span::styled(" ▶ running ", Style::new().fg(Color::Black).bg(Color::Cyan))
    };
    let now = match (m.current, m.last_episode) {
        (Some((p, r)), Some(ep)) if !m.finished => format!(
            " {} run {} ep {}",
            m.planners.get(p).map_or("?", |t| t.name.as_str()),
            r + 1,
            ep.n
        ),
        _ => String::new(),
    };
    let backend = match &v.backend {
        BackendChoice::Sim => "sim: ready".to_string(),
        BackendChoice::Microbit { port } => format!("micro:bit {port}: detected, not connected"),
    };
    let elapsed = if frozen_clock {
        "elapsed (frozen)".to_string()
    } else {
        let s = v.elapsed().as_secs();
        format!("elapsed {:02}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
    };
    let sep = Span::raw(" │ ").dark_gray();
    Line::from(vec![
        state,
        Span::raw(format!(" run {}/{}{now}", m.job_now(), m.jobs())),
        sep.clone(),
        Span::raw(format!("speed {}", speed_label(v.speed))),
        sep.clone(),
        Span::raw(format!("backend {backend}")),
        sep.clone(),
        Span::raw(format!("seed {}", v.exp.seed)),
        sep.clone(),
        Span::raw(elapsed),
        sep,
        Span::raw("? help").bold(),
    ])
    .style(Style::new().bg(Color::Reset))
    .render(area, buf);
}
