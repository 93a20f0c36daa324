//! The two levels are counted as documented (README, Outputs; docs/metrics.md), pinned on
//! paper-dynamic at its own seed: planning is the grid walk among the patrols, which a
//! collision ends at the collision cell; execution drives the learned route whenever it
//! reaches the goal, whatever the walk met.

use amrlab_engine::experiment::report::{csv, series};
use amrlab_engine::experiment::results::Results;
use amrlab_engine::experiment::runner::{Quiet, RunOptions, run};
use amrlab_engine::experiment::spec;
use amrlab_engine::grid::Cell;
use std::collections::BTreeMap;
use std::path::Path;

fn paper_dynamic() -> Results {
    let exp = spec::load(Path::new("experiments/paper-dynamic.toml")).expect("loads");
    assert_eq!(
        (exp.seed, exp.runs),
        (1, 30),
        "the file's own seed and runs"
    );
    run(&exp, &RunOptions::default(), &Quiet)
}

/// `paths.csv` of one run: layer -> points (m).
fn layers(paths: &str, planner: &str, run: u32) -> BTreeMap<String, Vec<(f64, f64)>> {
    let mut out: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    let mut rows = ::csv::Reader::from_reader(paths.as_bytes());
    for row in rows.records() {
        let row = row.unwrap();
        // planner, seed, run, layer, point, x_m, y_m
        if &row[0] == planner && row[2].parse::<u32>().unwrap() == run {
            let p = (row[5].parse().unwrap(), row[6].parse().unwrap());
            out.entry(row[3].to_string()).or_default().push(p);
        }
    }
    out
}

#[test]
fn paper_dynamic_counts_the_walk_at_planning_and_the_learned_route_at_execution() {
    let res = paper_dynamic();
    let goal = res.goal;
    let cs = res.cell_size_m;
    let centre = |c: Cell| {
        let (x, y) = c.centre_m(cs);
        ((x * 1e4).round() / 1e4, (y * 1e4).round() / 1e4)
    };
    let mut split = Vec::new();
    for r in res.records() {
        let name = &res.planners[r.planner].name;
        let e = r.execution.as_ref().expect("every run is executed");
        let learned_arrives = r.learned.last() == Some(&goal);
        // Execution drives the learned route whenever it reaches the goal ...
        assert_eq!(e.drove(), learned_arrives, "{name} run {}", r.run);
        if !learned_arrives {
            let why = e
                .failure
                .as_ref()
                .map(ToString::to_string)
                .unwrap_or_default();
            assert!(why.starts_with("no plan"), "{name} run {}: {why}", r.run);
        }
        // ... and planning is the walk: the goal reached with no collision, a collision
        // ending it at the collision cell.
        let walk_end = *r.path.last().expect("a walk");
        assert_eq!(
            r.planning.success,
            walk_end == goal && r.planning.collisions == 0,
            "{name} run {}",
            r.run
        );
        if r.planning.collisions > 0 {
            let why = r.planning.failure.as_deref().unwrap_or_default();
            assert!(why.ends_with(&format!("at {walk_end}")), "{why}");
        }
        if !r.planning.success && e.success {
            split.push((name.clone(), r.run));
        }
    }
    // Which runs the walk failed and the robot got through: pinned for this file and seed.
    assert_eq!(split, [("QL".to_string(), 12), ("QL".to_string(), 15)]);

    // results.csv says so in their rows ...
    let text = csv::to_string(&res);
    let mut rows = ::csv::Reader::from_reader(text.as_bytes());
    let header = rows.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    for row in rows.records() {
        let row = row.unwrap();
        let run: u32 = row[col("run")].parse().unwrap();
        if &row[col("planner")] == "QL" && (run == 12 || run == 15) {
            assert_eq!(&row[col("planning_success")], "false");
            assert_eq!(&row[col("execution_success")], "true");
            assert!(row[col("planning_failure")].contains("collision with dynamic obstacle"));
            assert_eq!(&row[col("execution_failure")], "");
        }
    }
    // ... and paths.csv draws both: the walk stopping at the collision cell, the learned
    // route to the goal, the robot's trajectory.
    let paths = series::paths_csv(&res);
    for (name, run) in &split {
        let l = layers(&paths, name, *run);
        let keys: Vec<&str> = l.keys().map(String::as_str).collect();
        assert_eq!(keys, ["learned", "travelled", "walked"], "{name} run {run}");
        let r = res
            .records()
            .find(|r| res.planners[r.planner].name == *name && r.run == *run)
            .unwrap();
        assert_eq!(l["walked"].last(), Some(&centre(*r.path.last().unwrap())));
        assert_ne!(l["walked"].last(), Some(&centre(goal)));
        assert_eq!(l["learned"].last(), Some(&centre(goal)));
    }
}
