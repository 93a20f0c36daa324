//! `--format table`: one table per metric in the form of the paper's Tables 6-18
//! (algorithm, value, improvement % against the reference), with std, min and max added,
//! and, when the experiment carries the paper's values (`[paper]`), the paper's value and
//! its printed improvement beside ours. Columns are as wide as their widest entry, so no
//! number is ever cut; a value no run measured reads `n/a`.

use crate::experiment::metrics::Stat;
use crate::experiment::paper::{Level, PaperValue};
use crate::experiment::results::{PlannerResult, Results};
use std::fmt::Write;

/// A number with fixed decimals; `n/a` for a value no run measured.
pub(crate) fn num(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        "n/a".into()
    }
}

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

/// A planner's summary of a metric and its improvement %, if the metric has the level.
type StatOf<'a> = &'a dyn Fn(&PlannerResult) -> Option<(Stat, Option<f64>)>;

/// One metric's table: what it measures and where its numbers come from.
struct Metric<'a> {
    title: &'a str,
    unit: &'a str,
    level: Level,
    /// The results key (also the `[paper]` key).
    key: &'a str,
    /// The paper's table of the same form, cited when the experiment carries no values.
    cf_table: Option<u32>,
    decimals: usize,
    stat: StatOf<'a>,
}

fn title_line(out: &mut String, res: &Results, m: &Metric) {
    let table = m
        .level_table(res)
        .map(|t| format!("  [paper Table {t}]"))
        .unwrap_or_default();
    let _ = writeln!(out, "{} ({}){table}", m.title, m.unit);
}

impl Metric<'_> {
    fn paper(&self, p: &PlannerResult) -> Option<PaperValue> {
        p.paper.as_ref()?.get(self.level, self.key)
    }

    fn level_table(&self, res: &Results) -> Option<u32> {
        res.planners
            .iter()
            .find_map(|p| self.paper(p))
            .map(|v| v.table)
            .or(self.cf_table)
    }
}

fn stat_table(out: &mut String, res: &Results, m: &Metric) {
    let with_paper = res.planners.iter().any(|p| m.paper(p).is_some());
    // Deviation and clearance have no better side, so no improvement column.
    let with_imp = res
        .planners
        .iter()
        .any(|p| (m.stat)(p).is_some_and(|(_, imp)| imp.is_some()));
    title_line(out, res, m);
    let mut header: Vec<String> = ["Algorithm", "mean", "std", "min", "max"]
        .map(String::from)
        .to_vec();
    if with_imp {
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
            let (s, imp) = (m.stat)(p).unwrap_or((Stat::of([]), None));
            let mut row = vec![
                p.name.clone(),
                num(s.mean, m.decimals),
                num(s.std, m.decimals),
                num(s.min, m.decimals),
                num(s.max, m.decimals),
            ];
            if with_imp {
                row.push(imp.map_or_else(na, |v| num(v, 2)));
            }
            if with_paper {
                let v = m.paper(p);
                row.push(v.map_or_else(na, |v| num(v.value, m.decimals)));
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

/// The success-rate table (the paper's Tables 10, 11, 17, 18): the rate, the collision
/// rate on dynamic maps, how many runs were executed, and the paper's rate.
fn rate_table(
    out: &mut String,
    res: &Results,
    m: &Metric,
    rates: &dyn Fn(&PlannerResult) -> Vec<String>,
    extra: &[&str],
) {
    let with_paper = res.planners.iter().any(|p| m.paper(p).is_some());
    title_line(out, res, m);
    let mut header: Vec<String> = vec!["Algorithm".into(), "Success rate".into()];
    header.extend(extra.iter().map(|s| s.to_string()));
    if with_paper {
        header.push("Paper".into());
    }
    let rows: Vec<Vec<String>> = res
        .planners
        .iter()
        .map(|p| {
            let mut row = vec![p.name.clone()];
            row.extend(rates(p));
            if with_paper {
                row.push(m.paper(p).map_or_else(|| "n/a".into(), |v| num(v.value, 2)));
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
    planning_tables(&mut out, res);
    if res.planners.iter().any(|p| p.execution.is_some()) {
        execution_tables(&mut out, res);
    }
    failures(&mut out, res);
    out
}

fn planning_tables(out: &mut String, res: &Results) {
    let cf = |stat: u32, dynamic: u32| Some(if res.dynamic { dynamic } else { stat });
    stat_table(
        out,
        res,
        &Metric {
            title: "Planning time",
            unit: "CPU s of learning",
            level: Level::Planning,
            key: "planning_time_s",
            cf_table: cf(7, 14),
            decimals: 6,
            stat: &|p| {
                Some((
                    p.planning.planning_time_s,
                    Some(p.improvement_pct.planning_time_s),
                ))
            },
        },
    );
    if res.dynamic {
        // The paper's Table 14 times its "simulated environment" without saying whether
        // learning or the online decisions; both are shown (docs/algorithms.md).
        stat_table(
            out,
            res,
            &Metric {
                title: "Online decision time",
                unit: "CPU s per decision among the patrols",
                level: Level::Planning,
                key: "decision_time_s",
                cf_table: Some(14),
                decimals: 7,
                stat: &|p| {
                    Some((
                        p.planning.decision_time_s,
                        Some(p.improvement_pct.decision_time_s),
                    ))
                },
            },
        );
    }
    stat_table(
        out,
        res,
        &Metric {
            title: "Path length",
            unit: "cells, successful runs",
            level: Level::Planning,
            key: "path_length",
            cf_table: cf(9, 16),
            decimals: 3,
            stat: &|p| Some((p.planning.path_length, Some(p.improvement_pct.path_length))),
        },
    );
    let success = Metric {
        title: "Success rate",
        unit: "successful runs / runs, Eq. 6",
        level: Level::Planning,
        key: "success_rate",
        cf_table: cf(11, 18),
        decimals: 2,
        stat: &|_| None,
    };
    let dynamic = res.dynamic;
    rate_table(
        out,
        res,
        &success,
        &|p| {
            let mut v = vec![num(p.planning.success_rate, 2)];
            if dynamic {
                v.push(num(p.planning.collision_rate, 2));
            }
            v
        },
        if dynamic { &["Collision rate"] } else { &[] },
    );
    stat_table(
        out,
        res,
        &Metric {
            title: "Episodes",
            unit: "learning episodes",
            level: Level::Planning,
            key: "episodes",
            cf_table: None,
            decimals: 1,
            stat: &|p| Some((p.planning.episodes, Some(p.improvement_pct.episodes))),
        },
    );
    stat_table(
        out,
        res,
        &Metric {
            title: "Turns",
            unit: "direction changes, successful runs",
            level: Level::Planning,
            key: "turns",
            cf_table: None,
            decimals: 1,
            stat: &|p| Some((p.planning.turns, Some(p.improvement_pct.turns))),
        },
    );
}

/// The execution tables in the form of the paper's Tables 6, 8, 10 (static) and 13, 15,
/// 17 (dynamic), then deviation and clearance.
fn execution_tables(out: &mut String, res: &Results) {
    let cf = |stat: u32, dynamic: u32| Some(if res.dynamic { dynamic } else { stat });
    let _ = writeln!(out, "Execution on robots (the paper's real-world level)\n");
    let exec_stat = |p: &PlannerResult, f: fn(&PlannerResult) -> (Stat, Option<f64>)| {
        p.execution.as_ref().map(|_| f(p))
    };
    stat_table(
        out,
        res,
        &Metric {
            title: "Time taken",
            unit: "s, successful executions",
            level: Level::Execution,
            key: "time_taken_s",
            cf_table: cf(6, 13),
            decimals: 3,
            stat: &|p| {
                exec_stat(p, |p| {
                    let e = p.execution.as_ref().expect("checked by exec_stat");
                    (e.summary.time_taken_s, Some(e.improvement_pct.time_taken_s))
                })
            },
        },
    );
    stat_table(
        out,
        res,
        &Metric {
            title: "Distance travelled",
            unit: "m, successful executions",
            level: Level::Execution,
            key: "distance_m",
            cf_table: None,
            decimals: 4,
            stat: &|p| {
                exec_stat(p, |p| {
                    let e = p.execution.as_ref().expect("checked by exec_stat");
                    (e.summary.distance_m, Some(e.improvement_pct.distance_m))
                })
            },
        },
    );
    stat_table(
        out,
        res,
        &Metric {
            title: "Distance travelled",
            unit: "image px, the paper's units",
            level: Level::Execution,
            key: "distance_px",
            cf_table: cf(8, 15),
            decimals: 1,
            stat: &|p| {
                exec_stat(p, |p| {
                    let e = p.execution.as_ref().expect("checked by exec_stat");
                    (e.summary.distance_px, Some(e.improvement_pct.distance_m))
                })
            },
        },
    );
    let success = Metric {
        title: "Success rate",
        unit: "target reached, no collision; of all runs",
        level: Level::Execution,
        key: "success_rate",
        cf_table: cf(10, 17),
        decimals: 2,
        stat: &|_| None,
    };
    rate_table(
        out,
        res,
        &success,
        &|p| match &p.execution {
            Some(e) => vec![
                num(e.summary.success_rate, 2),
                num(e.summary.collision_rate, 2),
                format!("{}/{}", e.summary.drove, e.summary.executed),
            ],
            None => vec!["n/a".into(), "n/a".into(), "n/a".into()],
        },
        &["Collision rate", "Executed"],
    );
    let plain = |title: &'static str, unit: &'static str, f: fn(&PlannerResult) -> Stat| {
        let stat = move |p: &PlannerResult| p.execution.as_ref().map(|_| (f(p), None));
        (title, unit, stat)
    };
    let mut extra = vec![
        plain("Mean deviation from the planned path", "m", |p| {
            p.execution
                .as_ref()
                .expect("checked")
                .summary
                .mean_deviation_m
        }),
        plain("Max deviation from the planned path", "m", |p| {
            p.execution
                .as_ref()
                .expect("checked")
                .summary
                .max_deviation_m
        }),
    ];
    if res.dynamic {
        extra.push(plain(
            "Minimum clearance to a dynamic obstacle",
            "m, disc to disc",
            |p| {
                p.execution
                    .as_ref()
                    .expect("checked")
                    .summary
                    .min_clearance_m
            },
        ));
    }
    for (title, unit, stat) in &extra {
        stat_table(
            out,
            res,
            &Metric {
                title,
                unit,
                level: Level::Execution,
                key: "",
                cf_table: None,
                decimals: 4,
                stat,
            },
        );
    }
    if let Some(x) = res.execution_time_per_wall_time {
        let _ = writeln!(
            out,
            "Execution ran at {x:.0}x real time (backend seconds per wall second)\n"
        );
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
            format!("  {} run {}: {why}", res.planners[r.planner].name, r.run)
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
                "  {} run {}: {why}",
                res.planners[r.planner].name, r.run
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
