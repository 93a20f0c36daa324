//! The live metrics panel: per planner, the paper's metrics as mean ± std over the
//! finished runs (`results::aggregate`, as the final report), improvement % against the
//! reference, the execution level below; or, with `p`, the paper's values beside ours.
//!
//! No number is ever cut: every column is as wide as its widest entry, and when the panel
//! is too narrow whole columns are left out, least important first, and the title says
//! how many (only the planner names may be shortened, with `…`).

use crate::tui::theme;
use amrlab_engine::experiment::metrics::Stat;
use amrlab_engine::experiment::metrics::descriptor::{self as m, METRICS};
use amrlab_engine::experiment::metrics::metric::find;
use amrlab_engine::experiment::paper::Level;
use amrlab_engine::experiment::results::{PlannerResult, Results};
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Row, Table, Widget};

pub struct MetricsView<'a> {
    pub results: Option<&'a Results>,
    /// Each planner's name and finished runs.
    pub planners: Vec<(String, u32)>,
    pub runs: u32,
    pub reference: &'a str,
    pub optimal_length: f64,
    pub selected: usize,
    /// Hide CPU seconds (they differ between runs of the same seed).
    pub frozen_clock: bool,
    /// Show the paper's values beside ours (`p`).
    pub paper_view: bool,
}

/// `mean±std` with fixed decimals; the mean alone for one run; `n/a` unmeasured.
pub fn pm(s: &Stat, decimals: usize) -> String {
    match (s.mean.is_finite(), s.std.is_finite()) {
        (false, _) => "n/a".into(),
        (true, false) => format!("{:.d$}", s.mean, d = decimals),
        (true, true) => format!("{:.d$}±{:.d$}", s.mean, s.std, d = decimals),
    }
}

/// Seconds in the unit that reads best (s, ms, µs), three significant digits.
pub fn seconds(v: f64) -> String {
    let (scale, unit) = time_unit(v);
    format!("{} {unit}", three(v * scale))
}

/// `mean±std` of seconds, both in the mean's unit: `12.3±1.10 ms`.
pub fn pm_seconds(s: &Stat) -> String {
    if !s.mean.is_finite() {
        return "n/a".into();
    }
    let (scale, unit) = time_unit(s.mean);
    if s.std.is_finite() {
        format!("{}±{} {unit}", three(s.mean * scale), three(s.std * scale))
    } else {
        format!("{} {unit}", three(s.mean * scale))
    }
}

fn time_unit(v: f64) -> (f64, &'static str) {
    match v.abs() {
        a if a >= 1.0 || a == 0.0 => (1.0, "s"),
        a if a >= 1e-3 => (1e3, "ms"),
        _ => (1e6, "µs"),
    }
}

/// Three significant digits, no exponent (values are 0.001 .. 999 after the unit).
fn three(v: f64) -> String {
    let a = v.abs();
    let d = if a >= 100.0 {
        0
    } else if a >= 10.0 {
        1
    } else {
        2
    };
    format!("{v:.d$}")
}

fn pct(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.1}")
    } else {
        "n/a".into()
    }
}

/// A column: its header, its cells (one per row) and how much it matters (lower first
/// to go).
struct Col {
    header: String,
    cells: Vec<String>,
    keep: u8,
}

impl Col {
    fn new(header: &str, keep: u8, cells: Vec<String>) -> Col {
        Col {
            header: header.into(),
            cells,
            keep,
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

/// `s` in at most `w` characters, `…` marking a cut.
fn clip(s: &str, w: usize) -> String {
    if s.chars().count() <= w {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(w.saturating_sub(1)).collect();
        t.push('…');
        t
    }
}

/// Keep the columns that fit `width`: minor columns (`keep` < 5) go first, then the row
/// names (the first column, always kept) shrink to 6 characters with `…`, then the other
/// columns go, least important first. Returns the columns kept and how many went.
fn fit(mut cols: Vec<Col>, width: u16) -> (Vec<Col>, usize) {
    let total = |cols: &[Col]| -> u16 {
        cols.iter().map(Col::width).sum::<u16>() + cols.len().saturating_sub(1) as u16
    };
    let least = |cols: &[Col]| (1..cols.len()).min_by_key(|&i| (cols[i].keep, usize::MAX - i));
    let mut hidden = 0;
    loop {
        let over = total(&cols).saturating_sub(width);
        if over == 0 {
            return (cols, hidden);
        }
        let name_w = cols[0].width();
        match least(&cols) {
            Some(i) if cols[i].keep < 5 || name_w <= 6 => {
                cols.remove(i);
                hidden += 1;
            }
            _ if name_w > 6 => {
                let w = name_w.saturating_sub(over).max(6) as usize;
                for c in &mut cols[0].cells {
                    *c = clip(c, w);
                }
                cols[0].header = clip(&cols[0].header, w);
            }
            _ => return (cols, hidden),
        }
    }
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

    /// The planning table's columns.
    fn planning(&self) -> Vec<Col> {
        let n = self.planners.len();
        let each = |f: &dyn Fn(&PlannerResult) -> String| -> Vec<String> {
            (0..n)
                .map(|i| self.planner(i).map_or_else(String::new, f))
                .collect()
        };
        vec![
            Col::new(
                "planner",
                9,
                (0..n)
                    .map(|i| format!("{} {}", theme::planner_glyph(i), self.planners[i].0))
                    .collect(),
            ),
            Col::new(
                "runs",
                8,
                self.planners
                    .iter()
                    .map(|(_, d)| format!("{d}/{}", self.runs))
                    .collect(),
            ),
            Col::new("ok", 7, each(&|p| pct2(p.mean(&m::PLANNING_SUCCESS)))),
            Col::new("path", 8, each(&|p| pm(&p.stat(&m::PATH_LENGTH), 2))),
            Col::new("Δpath%", 6, each(&|p| pct(p.improvement(&m::PATH_LENGTH)))),
            Col::new(
                "CPU",
                5,
                each(&|p| self.masked(pm_seconds(&p.stat(&m::PLANNING_TIME)))),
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
        let each = |f: &dyn Fn(&PlannerResult) -> String| -> Vec<String> {
            (0..n)
                .map(|i| {
                    self.planner(i)
                        .filter(|p| p.execution.is_some())
                        .map_or_else(String::new, f)
                })
                .collect()
        };
        let ex = |p: &PlannerResult| p.execution.clone().expect("filtered above");
        vec![
            Col::new(
                "execution",
                9,
                (0..n)
                    .map(|i| format!("  {}", self.planners[i].0))
                    .collect(),
            ),
            Col::new(
                "ran",
                5,
                each(&|p| {
                    let e = ex(p);
                    format!("{}/{}", e.drove, e.executed)
                }),
            ),
            Col::new("ok", 7, each(&|p| pct2(p.mean(&m::EXECUTION_SUCCESS)))),
            Col::new("time s", 8, each(&|p| pm(&p.stat(&m::TIME_TAKEN), 2))),
            Col::new("Δtime%", 6, each(&|p| pct(p.improvement(&m::TIME_TAKEN)))),
            Col::new("dist m", 4, each(&|p| pm(&p.stat(&m::DISTANCE), 3))),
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
                Col::new("metric, table", 9, names),
                Col::new("planner", 8, planner),
                Col::new("paper", 7, paper),
                Col::new("amrlab", 7, amrlab),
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

/// A rate or plain value with two decimals; `n/a` unmeasured.
fn pct2(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.2}")
    } else {
        "n/a".into()
    }
}

/// Our mean and improvement % for a paper key.
fn ours(p: &PlannerResult, level: Level, key: &str) -> (f64, f64) {
    find(METRICS, level, key).map_or((f64::NAN, f64::NAN), |m| (p.mean(m), p.improvement(m)))
}

pub fn render(view: &MetricsView, area: Rect, buf: &mut Buffer) {
    let inner_w = area.width.saturating_sub(2);
    let mut hidden = 0;
    let title;
    let block;
    if view.paper_view {
        let (cols, styles) = view.paper();
        let (cols, h) = fit(cols, inner_w);
        hidden += h;
        let mut parts = vec!["paper vs amrlab".to_string()];
        if styles.is_empty() {
            parts.push("this experiment has no [paper] values".into());
        } else {
            parts.push(format!("Δ% vs {}", view.reference));
        }
        parts.extend(hidden_note(hidden));
        parts.push("p: back".into());
        title = super::title(&parts, area.width);
        block = Block::bordered().title(Line::from(title));
        let inner = block.inner(area);
        block.render(area, buf);
        table(&cols, &styles, inner, buf);
        return;
    }
    let (planning, h1) = fit(view.planning(), inner_w);
    let (execution, h2) = fit(view.execution(), inner_w);
    hidden += h1 + h2;
    let mut parts = vec!["metrics".to_string()];
    parts.extend(hidden_note(hidden));
    parts.extend([
        "mean±std of finished runs".into(),
        format!("Δ% vs {}", view.reference),
        format!("A* optimum {:.2} cells", view.optimal_length),
        "p: paper".into(),
    ]);
    title = super::title(&parts, area.width);
    block = Block::bordered().title(Line::from(title));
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

fn hidden_note(hidden: usize) -> Option<String> {
    match hidden {
        0 => None,
        1 => Some("1 column hidden".into()),
        n => Some(format!("{n} columns hidden")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readable_seconds() {
        assert_eq!(seconds(0.0401), "40.1 ms");
        assert_eq!(seconds(0.000198), "198 µs");
        assert_eq!(seconds(2.5), "2.50 s");
        let s = Stat::of([0.040, 0.042]);
        assert_eq!(pm_seconds(&s), "41.0±1.41 ms");
        assert_eq!(pm(&Stat::of([674.0]), 0), "674");
        assert_eq!(pm(&Stat::of([]), 2), "n/a");
    }

    #[test]
    fn columns_go_whole_least_important_first() {
        let cols = vec![
            Col::new("planner", 9, vec!["• DMMTQL".into()]),
            Col::new("path", 8, vec!["674.35±35.20".into()]),
            Col::new("turns", 2, vec!["29.0±2.8".into()]),
        ];
        let (kept, hidden) = fit(cols, 22);
        assert_eq!(hidden, 1);
        assert_eq!(kept[1].cells[0], "674.35±35.20", "numbers are never cut");
        assert_eq!(kept.len(), 2);
        assert_eq!(
            kept[0].cells[0], "• DMMTQL",
            "a minor column goes before a name is cut"
        );
        let (kept, _) = fit(kept, 19);
        assert_eq!(kept[0].cells[0], "• DMM…");
        assert_eq!(kept[1].cells[0], "674.35±35.20");
    }
}
