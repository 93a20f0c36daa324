//! `--format csv` and `results.csv`: tidy data, one row per (run, planner) with the
//! planning and the execution columns and each level's failure reason. A value that was not
//! measured (no execution table, an execution that never drove) is an empty field.

use crate::experiment::results::{Results, RunRecord};
use serde::Serialize;

#[derive(Serialize, Default)]
struct Row<'a> {
    experiment: &'a str,
    seed: u64,
    planner: &'a str,
    kind: &'a str,
    run: u32,
    learning_seed: u64,
    planning_success: bool,
    path_length: Option<f64>,
    planning_time_s: f64,
    decision_time_s: Option<f64>,
    episodes: u32,
    turns: Option<u32>,
    planning_collisions: u32,
    planning_failure: &'a str,
    execution_success: Option<bool>,
    time_taken_s: Option<f64>,
    distance_m: Option<f64>,
    distance_px: Option<f64>,
    mean_deviation_m: Option<f64>,
    max_deviation_m: Option<f64>,
    min_clearance_m: Option<f64>,
    execution_collisions: Option<usize>,
    ticks: Option<u64>,
    avoid_ticks: Option<u64>,
    decisions_normal: Option<u32>,
    decisions_escape: Option<u32>,
    decisions_distortion: Option<u32>,
    decisions_optimization: Option<u32>,
    decisions_wait: Option<u32>,
    execution_decision_time_s: Option<f64>,
    execution_wall_time_s: Option<f64>,
    execution_failure: String,
}

fn row<'a>(results: &'a Results, r: &'a RunRecord) -> Row<'a> {
    let p = &results.planners[r.planner];
    let e = r.execution.as_ref();
    let d = e.map(|e| e.decisions);
    Row {
        experiment: &results.experiment,
        seed: results.seed,
        planner: &p.name,
        kind: &p.kind,
        run: r.run,
        learning_seed: r.learning_seed,
        planning_success: r.planning.success,
        path_length: r.planning.path_length,
        planning_time_s: r.planning.planning_time_s,
        decision_time_s: r.planning.decision_time_s,
        episodes: r.planning.episodes,
        turns: r.planning.turns,
        planning_collisions: r.planning.collisions,
        planning_failure: r.planning.failure.as_deref().unwrap_or(""),
        execution_success: e.map(|e| e.success),
        time_taken_s: e.and_then(|e| e.time_taken_s),
        distance_m: e.and_then(|e| e.distance_m),
        distance_px: e.and_then(|e| e.distance_px),
        mean_deviation_m: e.and_then(|e| e.mean_deviation_m),
        max_deviation_m: e.and_then(|e| e.max_deviation_m),
        min_clearance_m: e.and_then(|e| e.min_clearance_m),
        execution_collisions: e.map(|e| e.collisions.len()),
        ticks: e.map(|e| e.ticks),
        avoid_ticks: e.map(|e| e.avoid_ticks),
        decisions_normal: d.map(|d| d.normal),
        decisions_escape: d.map(|d| d.escape),
        decisions_distortion: d.map(|d| d.distortion),
        decisions_optimization: d.map(|d| d.optimization),
        decisions_wait: d.map(|d| d.wait),
        execution_decision_time_s: e.and_then(|e| e.decision_time_s),
        execution_wall_time_s: e.and_then(|e| e.wall_time_s),
        execution_failure: e
            .and_then(|e| e.failure.as_ref())
            .map_or_else(String::new, ToString::to_string),
    }
}

/// The CSV text: a header, then the records planner by planner, runs in order.
pub fn to_string(results: &Results) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in results.records() {
        w.serialize(row(results, r))
            .expect("rows of plain values always serialise");
    }
    let empty = results.records().next().is_none();
    if empty {
        // No record yet: still the header, so that a reader sees the columns.
        w.serialize(Row::default())
            .expect("rows of plain values always serialise");
    }
    let text = String::from_utf8(w.into_inner().expect("writing to a Vec cannot fail"))
        .expect("csv writes UTF-8");
    match (empty, text.split_once('\n')) {
        (true, Some((header, _))) => format!("{header}\n"),
        _ => text,
    }
}
