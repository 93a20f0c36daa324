//! The live metrics panel: per planner, the paper's metrics as mean ± std over the
//! finished runs (`results::aggregate`, as the final report), improvement % against the
//! reference, the execution level below; or, with `p`, the paper's values beside ours
//! (over the whole screen when its columns do not fit beside the map).
//!
//! No number is ever cut: every column is as wide as its widest entry; when the panel is
//! too narrow, minor columns are left out whole, then the main ones (planner, success,
//! time, distance) show their means only, and the title says so. The columns of each
//! table are listed once, in [`MetricsView::planning`] and [`MetricsView::execution`].

use super::numbers::{mean, mean_seconds, pct, pct2, pm, pm_seconds, seconds};
use crate::tui::component::{Binding, Component, Help, Reply, find, help_of};
use crate::tui::input::Key;
use crate::tui::run_view::RunView;
use crate::tui::theme;
use amrlab_engine::experiment::metrics::descriptor::{self as m, METRICS};
use amrlab_engine::experiment::metrics::metric;
use amrlab_engine::experiment::paper::Level;
use amrlab_engine::experiment::results::{PlannerResult, Results};
use amrlab_engine::text::printable;
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Row, Table, Widget};

/// What the tables are made of, read from the run view at each draw.
pub struct MetricsView<'a> {
    pub results: Option<&'a Results>,
    /// Each planner's name (escaped) and finished runs.
    pub planners: Vec<(String, u32)>,
    pub runs: u32,
    pub reference: String,
    pub optimal_length: f64,
    pub selected: usize,
    /// Hide CPU seconds (they differ between runs of the same seed).
    pub frozen_clock: bool,
    /// Show the paper's values beside ours (`p`).
    pub paper_view: bool,
}

impl<'a> MetricsView<'a> {
    pub fn of(v: &'a RunView, paper_view: bool) -> MetricsView<'a> {
        let m = &v.model;
        MetricsView {
            results: m.results.as_ref(),
            planners: m
                .planners
                .iter()
                .map(|p| (p.name.clone(), p.runs_done))
                .collect(),
            runs: m.runs,
            reference: printable(&v.exp.planners[v.exp.reference].name).into_owned(),
            optimal_length: v.exp.optimal_length,
            selected: v.selected,
            frozen_clock: v.opts.frozen_clock,
            paper_view,
        }
    }
}

/// The metrics panel and its key.
#[derive(Default)]
pub struct MetricsPanel {
    pub paper_view: bool,
}

const KEYS: &[Binding<()>] = &[Binding {
    keys: &[Key::Char('p')],
    label: "p",
    help: "the paper's values / back",
    action: (),
}];

impl Component<RunView> for MetricsPanel {
    fn name(&self) -> &'static str {
        "metrics"
    }

    fn help(&self) -> Vec<Help> {
        help_of(KEYS)
    }

    fn on_key(&mut self, key: Key, _: &mut RunView) -> Reply {
        if find(KEYS, key).is_none() {
            return Reply::Ignored;
        }
        self.paper_view = !self.paper_view;
        Reply::Handled
    }

    fn height(&self, v: &RunView, column: Rect) -> Option<u16> {
        // The chart keeps at least 3 rows and the log 8; the metrics take what they need.
        let need = MetricsView::of(v, self.paper_view).height() + 2;
        Some(need.min(column.height.saturating_sub(11)).max(4))
    }

    fn covers(&self, v: &RunView, main: Rect) -> bool {
        // Beside the map the panel gets half the width.
        let beside = (main.width / 2).saturating_sub(2);
        self.paper_view && total_width(&MetricsView::of(v, true).paper().0) > beside
    }

    fn render(&self, v: &RunView, area: Rect, buf: &mut Buffer) {
        render(&MetricsView::of(v, self.paper_view), area, buf);
    }
}

/// A column: its header, its cells (one per row), the cells with means only (for the
/// main columns), and how much it matters (lower first to go; [`MAIN`] never goes).
struct Col {
    header: String,
    cells: Vec<String>,
    short: Option<Vec<String>>,
    keep: u8,
}

/// The priority of the columns that are never left out: planner, success, time, distance.
const MAIN: u8 = 9;

impl Col {
    fn new(header: &str, keep: u8, cells: Vec<String>) -> Col {
        Col {
            header: header.into(),
            cells,
            short: None,
            keep,
        }
    }

    /// A main column with its means-only form.
    fn main(header: &str, cells: Vec<String>, short: Vec<String>) -> Col {
        Col {
            short: Some(short),
            ..Col::new(header, MAIN, cells)
        }
    }

    fn width(&self) -> u16 {
        std::iter::once(&self.header)
            .chain(&self.cells)
            .map(|s| s.chars().count())
            .max()
            .unwrap_or(0) as u16
    }
}

/// How [`fit`] made the columns fit.
#[derive(Debug, Default, PartialEq, Eq)]
struct Fitted {
    hidden: usize,
    means_only: bool,
}

/// Keep the columns that fit `width`: the minor ones go whole, least important first;
/// then the main ones show their means only; the row names are never cut. Returns the
/// columns kept and what was done.
/// Columns side by side, one space apart.
fn total_width(cols: &[Col]) -> u16 {
    cols.iter().map(Col::width).sum::<u16>() + cols.len().saturating_sub(1) as u16
}

fn fit(mut cols: Vec<Col>, width: u16) -> (Vec<Col>, Fitted) {
    let mut done = Fitted::default();
    while total_width(&cols) > width {
        let least = (1..cols.len())
            .filter(|&i| cols[i].keep < MAIN)
            .min_by_key(|&i| (cols[i].keep, usize::MAX - i));
        if let Some(i) = least {
            cols.remove(i);
            done.hidden += 1;
        } else if !done.means_only {
            for c in &mut cols {
                if let Some(short) = c.short.take() {
                    c.cells = short;
                }
            }
            done.means_only = true;
        } else {
            break;
        }
    }
    (cols, done)
}

/// Draw `cols` as a table in `area`, row `i` in `styles[i]`.
fn table(cols: &[Col], styles: &[Style], area: Rect, buf: &mut Buffer) {
    let n = cols.first().map_or(0, |c| c.cells.len());
    let header = Row::new(cols.iter().map(|c| c.header.clone()))
        .style(Style::new().add_modifier(Modifier::BOLD));
    let rows = (0..n).map(|r| {
        Row::new(cols.iter().map(|c| c.cells[r].clone()))
            .style(styles.get(r).copied().unwrap_or_default())
    });
    let widths: Vec<Constraint> = cols.iter().map(|c| Constraint::Length(c.width())).collect();
    Table::new(rows, widths)
        .header(header)
        .column_spacing(1)
        .render(area, buf);
}

impl MetricsView<'_> {
    fn planner(&self, i: usize) -> Option<&PlannerResult> {
        self.results
            .and_then(|r| r.planners.get(i))
            .filter(|_| self.planners.get(i).is_some_and(|(_, done)| *done > 0))
    }

    fn row_style(&self, i: usize) -> Style {
        let mut style = Style::new().fg(theme::planner_colour(i));
        if i == self.selected {
            style = style.add_modifier(Modifier::BOLD | Modifier::REVERSED);
        }
        style
    }

    fn masked(&self, text: String) -> String {
        if self.frozen_clock {
            "masked".into()
        } else {
            text
        }
    }

    /// Each planner's cell of a column: `f` of its results once it has finished runs.
    fn each(&self, exec: bool, f: &dyn Fn(&PlannerResult) -> String) -> Vec<String> {
        (0..self.planners.len())
            .map(|i| {
                self.planner(i)
                    .filter(|p| !exec || p.execution.is_some())
                    .map_or_else(String::new, f)
            })
            .collect()
    }

    /// The planning table's columns.
    fn planning(&self) -> Vec<Col> {
        let n = self.planners.len();
        let each = |f: &dyn Fn(&PlannerResult) -> String| self.each(false, f);
        vec![
            Col::new(
                "planner",
                MAIN,
                (0..n)
                    .map(|i| format!("{} {}", theme::planner_glyph(i), self.planners[i].0))
                    .collect(),
            ),
            Col::new(
                "runs",
                6,
                self.planners
                    .iter()
                    .map(|(_, d)| format!("{d}/{}", self.runs))
                    .collect(),
            ),
            Col::new("ok", MAIN, each(&|p| pct2(p.mean(&m::PLANNING_SUCCESS)))),
            Col::main(
                "path",
                each(&|p| pm(&p.stat(&m::PATH_LENGTH), 2)),
                each(&|p| mean(&p.stat(&m::PATH_LENGTH), 2)),
            ),
            Col::new("Δpath%", 5, each(&|p| pct(p.improvement(&m::PATH_LENGTH)))),
            Col::main(
                "CPU",
                each(&|p| self.masked(pm_seconds(&p.stat(&m::PLANNING_TIME)))),
                each(&|p| self.masked(mean_seconds(&p.stat(&m::PLANNING_TIME)))),
            ),
            Col::new("episodes", 4, each(&|p| pm(&p.stat(&m::EPISODES), 0))),
            Col::new(
                "Δcpu%",
                3,
                each(&|p| self.masked(pct(p.improvement(&m::PLANNING_TIME)))),
            ),
            Col::new("turns", 2, each(&|p| pm(&p.stat(&m::TURNS), 1))),
        ]
    }

    /// The execution table's columns (the paper's Tables 6, 8, 10 / 13, 15, 17).
    fn execution(&self) -> Vec<Col> {
        let n = self.planners.len();
        let each = |f: &dyn Fn(&PlannerResult) -> String| self.each(true, f);
        let ex = |p: &PlannerResult| p.execution.clone().expect("filtered above");
        vec![
            Col::new(
                "execution",
                MAIN,
                (0..n)
                    .map(|i| format!("  {}", self.planners[i].0))
                    .collect(),
            ),
            Col::new(
                "ran",
                6,
                each(&|p| {
                    let e = ex(p);
                    format!("{}/{}", e.drove, e.executed)
                }),
            ),
            Col::new("ok", MAIN, each(&|p| pct2(p.mean(&m::EXECUTION_SUCCESS)))),
            Col::main(
                "time s",
                each(&|p| pm(&p.stat(&m::TIME_TAKEN), 2)),
                each(&|p| mean(&p.stat(&m::TIME_TAKEN), 2)),
            ),
            Col::new("Δtime%", 5, each(&|p| pct(p.improvement(&m::TIME_TAKEN)))),
            Col::main(
                "dist m",
                each(&|p| pm(&p.stat(&m::DISTANCE), 3)),
                each(&|p| mean(&p.stat(&m::DISTANCE), 3)),
            ),
            Col::new("Δdist%", 3, each(&|p| pct(p.improvement(&m::DISTANCE)))),
        ]
    }

    /// The paper view: one row per (metric, planner) the paper reports, with both values
    /// and both improvement percentages.
    fn paper(&self) -> (Vec<Col>, Vec<Style>) {
        const METRICS: &[(Level, &str, &str)] = &[
            (Level::Planning, "planning_time_s", "planning time"),
            (Level::Planning, "decision_time_s", "decision time"),
            (Level::Planning, "path_length", "path cells"),
            (Level::Planning, "success_rate", "success"),
            (Level::Execution, "time_taken_s", "time taken s"),
            (Level::Execution, "distance_px", "distance px"),
            (Level::Execution, "success_rate", "exec success"),
        ];
        let mut names = Vec::new();
        let mut cols: Vec<Vec<String>> = vec![Vec::new(); 5];
        let mut styles = Vec::new();
        for &(level, key, title) in METRICS {
            for (i, (name, _)) in self.planners.iter().enumerate() {
                let Some(p) = self.results.and_then(|r| r.planners.get(i)) else {
                    continue;
                };
                let Some(v) = p.paper.as_ref().and_then(|pp| pp.get(level, key)) else {
                    continue;
                };
                let ours = self.planner(i).map(|p| ours(p, level, key));
                names.push(format!("{title} T{}", v.table));
                let time = key.ends_with("time_s") && level == Level::Planning;
                cols[0].push(name.clone());
                cols[1].push(if time {
                    seconds(v.value)
                } else {
                    format!("{:.2}", v.value)
                });
                cols[2].push(match ours {
                    None => String::new(),
                    Some((v, _)) if time => self.masked(seconds(v)),
                    Some((v, _)) => pct2(v),
                });
                cols[3].push(v.improvement_pct.map_or_else(|| "n/a".into(), pct));
                cols[4].push(match ours {
                    None => String::new(),
                    Some((_, imp)) if time => self.masked(pct(imp)),
                    Some((_, imp)) => pct(imp),
                });
                styles.push(self.row_style(i));
            }
        }
        let [planner, paper, amrlab, paper_imp, amrlab_imp] =
            <[Vec<String>; 5]>::try_from(cols).expect("five columns");
        (
            vec![
                Col::new("metric, table", MAIN, names),
                Col::new("planner", MAIN, planner),
                Col::new("paper", MAIN, paper),
                Col::new("amrlab", MAIN, amrlab),
                Col::new("paper Δ%", 6, paper_imp),
                Col::new("amrlab Δ%", 6, amrlab_imp),
            ],
            styles,
        )
    }

    /// Rows the panel needs inside its border.
    pub fn height(&self) -> u16 {
        if self.paper_view {
            self.paper().1.len().max(1) as u16 + 1
        } else {
            2 * self.planners.len() as u16 + 2
        }
    }
}

/// Our mean and improvement % for a paper key.
fn ours(p: &PlannerResult, level: Level, key: &str) -> (f64, f64) {
    metric::find(METRICS, level, key)
        .map_or((f64::NAN, f64::NAN), |m| (p.mean(m), p.improvement(m)))
}

pub fn render(view: &MetricsView, area: Rect, buf: &mut Buffer) {
    let inner_w = area.width.saturating_sub(2);
    if view.paper_view {
        let (cols, styles) = view.paper();
        let (cols, done) = fit(cols, inner_w);
        let mut parts = vec!["paper vs amrlab".to_string()];
        if styles.is_empty() {
            parts.push("this experiment has no [paper] values".into());
        } else {
            parts.push(format!("Δ% vs {}", view.reference));
        }
        parts.extend(notes(&done));
        parts.push("p: back".into());
        let block = Block::bordered().title(Line::from(super::title(&parts, area.width)));
        let inner = block.inner(area);
        block.render(area, buf);
        table(&cols, &styles, inner, buf);
        return;
    }
    let (planning, a) = fit(view.planning(), inner_w);
    let (execution, b) = fit(view.execution(), inner_w);
    let done = Fitted {
        hidden: a.hidden + b.hidden,
        means_only: a.means_only || b.means_only,
    };
    let mut parts = vec!["metrics".to_string()];
    parts.extend(notes(&done));
    parts.extend([
        if done.means_only {
            "means of finished runs".into()
        } else {
            "mean±std of finished runs".into()
        },
        format!("Δ% vs {}", view.reference),
        format!("A* optimum {:.2} cells", view.optimal_length),
        "p: paper".into(),
    ]);
    let block = Block::bordered().title(Line::from(super::title(&parts, area.width)));
    let inner = block.inner(area);
    block.render(area, buf);
    let n = view.planners.len() as u16;
    let [top, bottom] = inner.layout(&Layout::vertical([
        Constraint::Length(n + 1),
        Constraint::Fill(1),
    ]));
    let styles: Vec<Style> = (0..view.planners.len())
        .map(|i| view.row_style(i))
        .collect();
    table(&planning, &styles, top, buf);
    let dim: Vec<Style> = styles.iter().map(|s| s.dim()).collect();
    table(&execution, &dim, bottom, buf);
}

/// What the title says of the columns left out or shortened.
fn notes(done: &Fitted) -> Vec<String> {
    let mut out = Vec::new();
    match done.hidden {
        0 => {}
        1 => out.push("1 column hidden".into()),
        n => out.push(format!("{n} columns hidden")),
    }
    if done.means_only {
        out.push("means only".into());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minor_columns_go_whole_then_the_main_ones_show_means_only() {
        let cols = || {
            vec![
                Col::new("planner", MAIN, vec!["• DMMTQL".into()]),
                Col::main("path", vec!["674.35±35.20".into()], vec!["674.35".into()]),
                Col::new("turns", 2, vec!["29.0±2.8".into()]),
            ]
        };
        let (kept, done) = fit(cols(), 22);
        assert_eq!(
            done,
            Fitted {
                hidden: 1,
                means_only: false
            }
        );
        assert_eq!(kept[1].cells[0], "674.35±35.20", "numbers are never cut");
        let (kept, done) = fit(cols(), 16);
        assert_eq!(
            done,
            Fitted {
                hidden: 1,
                means_only: true
            }
        );
        assert_eq!(kept[0].cells[0], "• DMMTQL", "names are never cut");
        assert_eq!(kept[1].cells[0], "674.35");
    }
}
