//! The experiment browser: the subfolders and files on the left (bad files with their
//! error), the selected experiment's description, planners and map thumbnail on the
//! right; its keys. Every name and path from the files is escaped before it is shown.

use super::grid::{self, GridView};
use crate::tui::catalog::{Catalog, Item, clean_path};
use crate::tui::component::{Binding, Component, Help, Reply, find, help_of};
use crate::tui::input::Key;
use crate::tui::model::patrol_line;
use crate::tui::overlay::GridOverlay;
use crate::tui::theme;
use amrlab_engine::experiment::spec::Experiment;
use amrlab_engine::text::{printable, printable_lines};
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style, Stylize};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};
use std::path::Path;

#[derive(Clone, Copy)]
enum Act {
    Next,
    Prev,
    Open,
    Reload,
}

const KEYS: &[Binding<Act>] = &[
    Binding {
        keys: &[Key::Down, Key::Char('j'), Key::Tab],
        label: "↑↓ jk tab",
        help: "select",
        action: Act::Next,
    },
    Binding {
        keys: &[Key::Up, Key::Char('k'), Key::BackTab],
        label: "",
        help: "",
        action: Act::Prev,
    },
    Binding {
        keys: &[Key::Enter],
        label: "enter",
        help: "open the file or folder",
        action: Act::Open,
    },
    Binding {
        keys: &[Key::Char('R')],
        label: "R",
        help: "read the folder again",
        action: Act::Reload,
    },
];

/// The browser screen's one panel.
pub struct BrowserPanel;

impl Component<Catalog> for BrowserPanel {
    fn name(&self) -> &'static str {
        "browser"
    }

    fn help(&self) -> Vec<Help> {
        help_of(KEYS)
    }

    fn on_key(&mut self, key: Key, cat: &mut Catalog) -> Reply {
        let Some(act) = find(KEYS, key) else {
            return Reply::Ignored;
        };
        match act {
            Act::Next => cat.next(),
            Act::Prev => cat.prev(),
            Act::Reload => cat.reload(),
            Act::Open => {
                if !cat.enter()
                    && let Some(Ok(exp)) = cat.current().and_then(|e| e.experiment())
                {
                    return Reply::Open(exp.clone());
                }
            }
        }
        Reply::Handled
    }

    fn render(&self, cat: &Catalog, area: Rect, buf: &mut Buffer) {
        render(cat, area, buf);
    }
}

/// `experiments in DIR`, or as much of DIR's end as fits (`…/data/browser`).
fn list_title(dir: &str, width: u16) -> String {
    let room = usize::from(width).saturating_sub(4);
    let full = format!("experiments in {dir}");
    if full.chars().count() <= room {
        return format!(" {full} ");
    }
    let n = dir.chars().count();
    if n <= room {
        return format!(" {dir} ");
    }
    let tail: String = dir.chars().skip(n + 1 - room).collect();
    format!(" …{tail} ")
}

/// A path as the browser shows it: clean and escaped.
fn shown(p: &Path) -> String {
    printable(&clean_path(p).display().to_string()).into_owned()
}

fn render(cat: &Catalog, area: Rect, buf: &mut Buffer) {
    let [main, keys] = area.layout(&Layout::vertical([
        Constraint::Fill(1),
        Constraint::Length(1),
    ]));
    let [list, detail] = main.layout(&Layout::horizontal([
        Constraint::Percentage(30),
        Constraint::Fill(1),
    ]));
    let mut lines: Vec<Line> = Vec::new();
    if let Some(p) = &cat.problem {
        lines.push(Line::from(printable(p).into_owned()).red());
    }
    for (i, e) in cat.entries.iter().enumerate() {
        let bad = matches!(e.item, Item::File(Err(_)));
        let mark = match e.item {
            Item::Folder { .. } => "▸ ",
            Item::File(Ok(_)) => "  ",
            Item::File(Err(_)) => "✗ ",
        };
        let mut style = if bad {
            Style::new().fg(Color::LightRed)
        } else {
            Style::new()
        };
        if i == cat.selected {
            style = style.add_modifier(Modifier::REVERSED | Modifier::BOLD);
        }
        let title = printable(&e.title()).into_owned();
        lines.push(Line::styled(format!("{mark}{title}"), style));
    }
    let title = list_title(&shown(&cat.dir), list.width);
    Paragraph::new(lines)
        .block(Block::bordered().title(title))
        .render(list, buf);

    let block = Block::bordered().title(" experiment ");
    let inner = block.inner(detail);
    block.render(detail, buf);
    match cat.current().map(|e| (e, &e.item)) {
        None => {}
        Some((e, Item::Folder { experiments })) => {
            Paragraph::new(vec![
                Line::from(format!("{}/", shown(&e.path))).bold(),
                Line::from(""),
                Line::from(format!(
                    "{experiments} experiment files; enter opens the folder, esc comes back"
                )),
            ])
            .wrap(Wrap { trim: false })
            .render(inner, buf);
        }
        Some((e, Item::File(Err(msg)))) => {
            Paragraph::new(vec![
                Line::from(format!("{} does not load:", shown(&e.path))).bold(),
                Line::from(""),
                Line::from(printable_lines(msg)).light_red(),
            ])
            .wrap(Wrap { trim: false })
            .render(inner, buf);
        }
        Some((e, Item::File(Ok(x)))) => detail_of(&e.path, x, inner, buf),
    }
    Line::from(" ↑↓ jk select   enter open   R reload   esc up / quit   ? help   q quit ")
        .dark_gray()
        .render(keys, buf);
}

fn detail_of(file: &Path, x: &Experiment, inner: Rect, buf: &mut Buffer) {
    let planners: Vec<Span> = x
        .planners
        .iter()
        .enumerate()
        .flat_map(|(i, p)| {
            [
                Span::styled(
                    format!("{} {}", theme::planner_glyph(i), printable(&p.name)),
                    Style::new().fg(theme::planner_colour(i)),
                ),
                Span::raw(format!(" ({})  ", p.config.kind())),
            ]
        })
        .collect();
    let text = vec![
        Line::from(printable(&x.name).into_owned()).bold(),
        Line::from(printable(&x.description).into_owned()),
        Line::from(""),
        Line::from(format!("file     {}", shown(file))),
        Line::from(format!(
            "map      {} ({}x{})",
            shown(&x.map_path),
            x.world.grid.width(),
            x.world.grid.height()
        )),
        Line::from(format!(
            "start    {}   goal {}   A* optimum {:.2} cells",
            x.world.start, x.world.goal, x.optimal_length
        )),
        Line::from(format!(
            "runs     {} per planner   seed {}   reference {}",
            x.runs,
            x.seed,
            printable(&x.planners[x.reference].name)
        )),
        Line::from([vec![Span::raw("planners ")], planners].concat()),
    ];
    let n = text.len() as u16 + 1;
    let [info, thumb] = inner.layout(&Layout::vertical([
        Constraint::Length(n),
        Constraint::Fill(1),
    ]));
    Paragraph::new(text)
        .wrap(Wrap { trim: false })
        .render(info, buf);
    let ov = GridOverlay::default();
    let g = &x.world.grid;
    let patrols: Vec<Vec<(f64, f64)>> = x.obstacles.iter().map(|o| patrol_line(&o.path)).collect();
    let view = GridView {
        grid: g,
        start: Some(x.world.start),
        goal: Some(x.world.goal),
        patrols: &patrols,
        paths: &[],
        overlay: &ov,
        level: grid::fit_level(g.width(), g.height(), thumb.width, thumb.height),
        scroll: (0, 0),
    };
    grid::render(&view, thumb, buf);
}
