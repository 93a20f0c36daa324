//! `--format table`: one table per metric in the form of the paper's Tables 6-18
//! (algorithm, value, improvement % against the reference), with std, min and max added,
//! and, when the experiment carries the paper's values (`[paper]`), the paper's value and
//! its printed improvement beside ours. Columns are as wide as their widest entry, so no
//! number is ever cut; a value no run measured reads `n/a`.

use crate::experiment::metrics::metric::Fold;
use crate::experiment::metrics::{Level, Metric};
use crate::experiment::paper::PaperValue;
use crate::experiment::results::{PlannerResult, Results};
use std::fmt::Write;

pub(crate) use crate::text::fixed as num;

/// A text table: the first column left-aligned, the others right-aligned, two spaces apart,
/// each column as wide as its widest cell.
fn render(out: &mut String, header: &[String], rows: &[Vec<String>]) {
    let cols = header.len();
    let width = |c: usize| {
        std::iter::once(&header[c])
            .chain(rows.iter().map(|r| &r[c]))
            .map(|s| s.chars().count())
            .max()
            .unwrap_or(0)
    };
    let widths: Vec<usize> = (0..cols).map(width).collect();
    for line in std::iter::once(header).chain(rows.iter().map(Vec::as_slice)) {
        let mut text = String::from(" ");
        for (c, cell) in line.iter().enumerate() {
            let w = widths[c];
            if c == 0 {
                let _ = write!(text, " {cell:<w$}");
            } else {
                let _ = write!(text, "  {cell:>w$}");
            }
        }
        let _ = writeln!(out, "{}", text.trim_end());
    }
    out.push('\n');
}

fn title_line(out: &mut String, res: &Results, m: &Metric) {
    let table = level_table(res, m)
        .filter(|_| res.paper_source.is_some())
        .map(|t| format!("  [paper Table {t}]"))
        .unwrap_or_default();
    let unit = m.table_unit_text();
    if unit.is_empty() {
        let _ = writeln!(out, "{}{table}", m.label);
    } else {
        let _ = writeln!(out, "{} ({unit}){table}", m.label);
    }
}

fn paper(p: &PlannerResult, m: &Metric) -> Option<PaperValue> {
    p.paper.as_ref()?.get(m.level, m.key)
}

/// The paper's table the values come from, else the one of the same form.
fn level_table(res: &Results, m: &Metric) -> Option<u32> {
    res.planners
        .iter()
        .find_map(|p| paper(p, m))
        .map(|v| v.table)
        .or(m.paper_table(res.dynamic))
}

fn stat_table(out: &mut String, res: &Results, m: &Metric) {
    let with_paper = res.planners.iter().any(|p| paper(p, m).is_some());
    title_line(out, res, m);
    let mut header: Vec<String> = ["Algorithm", "mean", "std", "min", "max"]
        .map(String::from)
        .to_vec();
    if m.improvement {
        header.push("Improvement (%)".into());
    }
    if with_paper {
        header.extend(["Paper".into(), "Paper improvement (%)".into()]);
    }
    let na = || "n/a".to_string();
    let rows: Vec<Vec<String>> = res
        .planners
        .iter()
        .map(|p| {
            let s = p.stat(m);
            let f = m.table_factor();
            let mut row = vec![
                p.name.clone(),
                num(s.mean * f, m.decimals),
                num(s.std * f, m.decimals),
                num(s.min * f, m.decimals),
                num(s.max * f, m.decimals),
            ];
            if m.improvement {
                row.push(num(p.improvement(m), 2));
            }
            if with_paper {
                let v = paper(p, m);
                row.push(v.map_or_else(na, |v| num(v.value * f, m.decimals)));
                row.push(
                    v.and_then(|v| v.improvement_pct)
                        .map_or_else(na, |v| num(v, 2)),
                );
            }
            row
        })
        .collect();
    render(out, &header, &rows);
}

/// A level's rates in one table (the paper's Tables 10, 11, 17, 18): each rate, how many
/// runs drove at execution level, and the paper's rates. Titled by the first rate.
fn rate_table(out: &mut String, res: &Results, level: Level, rates: &[&Metric]) {
    let Some(first) = rates.first() else {
        return;
    };
    title_line(out, res, first);
    let papered: Vec<&&Metric> = rates
        .iter()
        .filter(|m| res.planners.iter().any(|p| paper(p, m).is_some()))
        .collect();
    let executed = level == Level::Execution;
    let mut header: Vec<String> = vec!["Algorithm".into()];
    header.extend(rates.iter().map(|m| m.label.to_string()));
    if executed {
        header.push("Executed".into());
    }
    for m in &papered {
        header.push(if papered.len() == 1 {
            "Paper".into()
        } else {
            format!("Paper {}", m.label.to_lowercase())
        });
    }
    let rows: Vec<Vec<String>> = res
        .planners
        .iter()
        .map(|p| {
            let mut row = vec![p.name.clone()];
            row.extend(rates.iter().map(|m| num(p.mean(m), 2)));
            if executed {
                row.push(
                    p.execution
                        .as_ref()
                        .map_or_else(|| "n/a".into(), |e| format!("{}/{}", e.drove, e.executed)),
                );
            }
            for m in &papered {
                row.push(paper(p, m).map_or_else(|| "n/a".into(), |v| num(v.value, 2)));
            }
            row
        })
        .collect();
    render(out, &header, &rows);
}

pub fn to_string(res: &Results) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}: {} run{} per planner, {}, reference {}, A* optimum {:.4} cells",
        res.experiment,
        res.runs,
        if res.runs == 1 { "" } else { "s" },
        match &res.seeds {
            Some(seeds) => format!(
                "seeds {}",
                seeds
                    .iter()
                    .map(u64::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            None => format!("seed {}", res.seed),
        },
        res.reference,
        res.optimal_length
    );
    if let Some(source) = &res.paper_source {
        let _ = writeln!(out, "Paper values: {source}");
    }
    out.push('\n');
    level_tables(&mut out, res, Level::Planning);
    comparison_table(&mut out, res, Level::Planning);
    if res.planners.iter().any(|p| p.execution.is_some()) {
        let _ = writeln!(out, "Execution on robots (the paper's real-world level)\n");
        level_tables(&mut out, res, Level::Execution);
        comparison_table(&mut out, res, Level::Execution);
        if let Some(x) = res.execution_time_per_wall_time {
            let _ = writeln!(
                out,
                "Execution ran at {x:.0}x real time (backend seconds per wall second)\n"
            );
        }
    }
    failures(&mut out, res);
    out
}

/// The tables of one level, in the descriptor table's order: a table per statistic, the rates
/// together where the first of them stands.
fn level_tables(out: &mut String, res: &Results, level: Level) {
    let shown: Vec<&Metric> = res
        .metrics
        .iter()
        .copied()
        .filter(|m| m.level == level && m.shown(res.dynamic))
        .collect();
    let rates: Vec<&Metric> = shown
        .iter()
        .copied()
        .filter(|m| m.fold == Fold::Rate)
        .collect();
    let mut rates_shown = false;
    for m in &shown {
        match m.fold {
            Fold::Rate if !rates_shown => {
                rate_table(out, res, level, &rates);
                rates_shown = true;
            }
            Fold::Stat(_) => stat_table(out, res, m),
            _ => {}
        }
    }
}

/// A p-value: 4 decimals, `<0.0001` below them.
fn p_value(p: Option<f64>) -> String {
    match p {
        Some(p) if p < 1e-4 => "<0.0001".into(),
        Some(p) => num(p, 4),
        None => "n/a".into(),
    }
}

/// Each planner against the reference on each metric the tables show: the two tests'
/// p-values and the two effect sizes.
fn comparison_table(out: &mut String, res: &Results, level: Level) {
    let shown: Vec<&Metric> = res
        .metrics
        .iter()
        .copied()
        .filter(|m| m.level == level && m.shown(res.dynamic))
        .collect();
    let rows: Vec<Vec<String>> = shown
        .iter()
        .flat_map(|m| {
            res.comparisons
                .iter()
                .filter(move |c| c.level == level && c.metric == m.key)
                .map(move |c| {
                    vec![
                        m.key.to_string(),
                        c.planner.clone(),
                        format!("{}/{}", c.n, c.n_reference),
                        p_value(c.welch_p),
                        p_value(c.mann_whitney_p),
                        c.cohens_d.map_or_else(|| "n/a".into(), |d| num(d, 2)),
                        c.cliffs_delta.map_or_else(|| "n/a".into(), |d| num(d, 2)),
                    ]
                })
        })
        .collect();
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "Against the reference {} (two-sided p: Welch's t, Mann-Whitney U; effect sizes: Cohen's d, Cliff's delta, positive when the planner's values are larger)",
        res.reference
    );
    let header = [
        "Metric",
        "Algorithm",
        "n",
        "p (Welch)",
        "p (M-W U)",
        "d",
        "delta",
    ]
    .map(String::from)
    .to_vec();
    render(out, &header, &rows);
}

/// `run 5`, or in results pooled over seeds `seed 2 run 5`.
fn which(res: &Results, r: &crate::experiment::results::RunRecord) -> String {
    if res.seeds.is_some() {
        format!("seed {} run {}", r.seed, r.run)
    } else {
        format!("run {}", r.run)
    }
}

/// The runs that failed, per level, with their reasons (the first ten of each).
fn failures(out: &mut String, res: &Results) {
    const LISTED: usize = 10;
    let total = res.records().count();
    let planning: Vec<String> = res
        .records()
        .filter(|r| !r.planning.success)
        .map(|r| {
            let why = r
                .planning
                .failure
                .as_deref()
                .unwrap_or("no path to the goal");
            format!(
                "  {} {}: {why}",
                res.planners[r.planner].name,
                which(res, r)
            )
        })
        .collect();
    let execution: Vec<String> = res
        .records()
        .filter_map(|r| {
            let e = r.execution.as_ref().filter(|e| !e.success)?;
            let why = e
                .failure
                .as_ref()
                .map_or_else(|| "failed".to_string(), ToString::to_string);
            Some(format!(
                "  {} {}: {why}",
                res.planners[r.planner].name,
                which(res, r)
            ))
        })
        .collect();
    for (what, list) in [
        ("Failed planning", planning),
        ("Failed executions", execution),
    ] {
        if list.is_empty() {
            continue;
        }
        let _ = writeln!(out, "{what} ({} of {total} runs)", list.len());
        for f in list.iter().take(LISTED) {
            let _ = writeln!(out, "{f}");
        }
        if list.len() > LISTED {
            let _ = writeln!(
                out,
                "  ... and {} more (see results.csv)",
                list.len() - LISTED
            );
        }
        out.push('\n');
    }
}
