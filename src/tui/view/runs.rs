//! The replay's run list: every recorded run of the seed shown, with how it planned and
//! drove; the run shown is reversed, the compared one marked. Its keys pick them.

use crate::tui::component::{Binding, Component, Help, Reply, find, help_of};
use crate::tui::input::Key;
use crate::tui::replay::ReplayView;
use crate::tui::theme;
use amrlab_engine::text::printable;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::widgets::{Block, Row, Table, Widget};

#[derive(Clone, Copy)]
enum Act {
    Run(bool),
    Compare,
}

const KEYS: &[Binding<Act>] = &[
    Binding {
        keys: &[Key::Tab],
        label: "tab S-tab",
        help: "next / previous run",
        action: Act::Run(true),
    },
    Binding {
        keys: &[Key::BackTab],
        label: "",
        help: "",
        action: Act::Run(false),
    },
    Binding {
        keys: &[Key::Char('c')],
        label: "c",
        help: "compare: next planner, off",
        action: Act::Compare,
    },
];

pub struct RunList;

fn opt(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "n/a".into(), |v| format!("{v:.decimals$}"))
}

fn ok(v: Option<bool>) -> &'static str {
    match v {
        Some(true) => "✓",
        Some(false) => "✗",
        None => "-",
    }
}

impl Component<ReplayView> for RunList {
    fn name(&self) -> &'static str {
        "runs"
    }

    fn help(&self) -> Vec<Help> {
        help_of(KEYS)
    }

    fn on_key(&mut self, key: Key, v: &mut ReplayView) -> Reply {
        match find(KEYS, key) {
            Some(Act::Run(forward)) => v.next_run(forward),
            Some(Act::Compare) => v.cycle_compare(),
            None => return Reply::Ignored,
        }
        Reply::Handled
    }

    fn render(&self, v: &ReplayView, area: Rect, buf: &mut Buffer) {
        let names = &v.replay.header.planners;
        let compared = v.compared().map(|r| (r.planner, r.run));
        let rows_room = usize::from(area.height.saturating_sub(3));
        let first = v.selected.saturating_sub(rows_room / 2);
        let rows = v
            .list
            .iter()
            .enumerate()
            .skip(first)
            .take(rows_room)
            .map(|(i, &k)| {
                let r = &v.replay.runs[k];
                let mark = if i == v.selected {
                    "▶"
                } else if compared == Some((r.planner, r.run)) {
                    "◆"
                } else {
                    " "
                };
                let name = names.get(r.planner).map_or("?", String::as_str);
                let o = &r.outcome;
                let mut style = Style::new().fg(theme::planner_colour(r.planner));
                if i == v.selected {
                    style = style.add_modifier(Modifier::REVERSED | Modifier::BOLD);
                }
                Row::new(vec![
                    format!("{mark} {}", printable(name)),
                    r.run.to_string(),
                    ok(Some(o.planning_success)).to_string(),
                    ok(o.execution_success).to_string(),
                    opt(o.time_taken_s, 2),
                    opt(o.distance_m, 3),
                ])
                .style(style)
            });
        let width = names
            .iter()
            .map(|n| printable(n).chars().count())
            .max()
            .unwrap_or(4) as u16
            + 2;
        let title = super::title(
            &[
                format!("runs of seed {}", v.seed),
                format!("{} recorded", v.list.len()),
                "▶ shown ◆ compared".into(),
            ],
            area.width,
        );
        Table::new(
            rows,
            [
                Constraint::Length(width.max(7)),
                Constraint::Length(3),
                Constraint::Length(4),
                Constraint::Length(4),
                Constraint::Length(6),
                Constraint::Length(6),
            ],
        )
        .header(
            Row::new(["planner", "run", "plan", "exec", "time s", "dist m"])
                .style(Style::new().add_modifier(Modifier::BOLD)),
        )
        .column_spacing(1)
        .block(Block::bordered().title(title))
        .render(area, buf);
    }
}
