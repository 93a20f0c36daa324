//! The one results model: a record per (planner, run), the per-planner aggregates, and the
//! whole experiment's results. The runner builds it, every reporter (table, CSV, JSON)
//! formats it and the console shows it, with the same [`aggregate`] as runs finish.

use super::metrics::compare::{Comparison, comparisons};
use super::metrics::{Improvement, Level, LevelSummary, METRICS, Metric, Metrics, Stat};
use super::paper::PaperPlanner;
pub use super::record::{PlanningRecord, RunRecord};
use super::spec::Experiment;
use crate::grid::{Cell, Grid};
use serde::Serialize;

/// Per-planner aggregates and records.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlannerResult {
    pub name: String,
    pub kind: String,
    /// Every parameter, defaults filled in.
    pub params: serde_json::Value,
    /// What the paper reports for this planner (the experiment's `[paper]` table).
    pub paper: Option<PaperPlanner>,
    pub planning: LevelSummary,
    /// Improvement % against the reference planner (paper Tables 7, 9, 14, 16).
    pub improvement_pct: Improvement,
    /// Present when the experiment executes (paper Tables 6, 8, 10, 13, 15, 17).
    pub execution: Option<ExecutionResult>,
    /// This planner's runs, in run order.
    pub runs: Vec<RunRecord>,
}

impl PlannerResult {
    /// The level's summaries; `None` for an execution level the experiment has not.
    pub fn level(&self, level: Level) -> Option<&LevelSummary> {
        match level {
            Level::Planning => Some(&self.planning),
            Level::Execution => self.execution.as_ref().map(|e| &e.summary),
        }
    }

    /// The metric's statistic (one with no value when it has none).
    pub fn stat(&self, m: &Metric) -> Stat {
        self.level(m.level)
            .map_or_else(|| Stat::of([]), |l| l.stat(m))
    }

    /// The metric's rate, or its mean; NaN when it has none.
    pub fn mean(&self, m: &Metric) -> f64 {
        self.level(m.level).map_or(f64::NAN, |l| l.mean(m))
    }

    /// The metric's improvement % against the reference; NaN when it has none.
    pub fn improvement(&self, m: &Metric) -> f64 {
        match m.level {
            Level::Planning => self.improvement_pct.get(m),
            Level::Execution => self
                .execution
                .as_ref()
                .map_or(f64::NAN, |e| e.improvement_pct.get(m)),
        }
    }
}

/// Per-planner aggregates of the execution level.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExecutionResult {
    /// Executions counted: every run (a learned route that does not reach the goal is a
    /// failed execution).
    pub executed: u32,
    /// Runs whose robots drove (the learned route reached the goal, and the link held).
    pub drove: u32,
    #[serde(flatten)]
    pub summary: LevelSummary,
    pub improvement_pct: Improvement,
}

/// The map of an experiment, as the results name it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MapInfo {
    /// The map's file name (the experiment's `map` key less its folders: an out folder's
    /// copy keeps it, in `maps/`).
    pub file: String,
    pub sha256: String,
    pub width: usize,
    pub height: usize,
}

/// Where results come from: what the command line and the build add to the experiment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Provenance {
    /// The experiment as run ([`crate::experiment::asrun::fingerprint`]), as the run log's
    /// header has it.
    pub fingerprint: String,
    /// The git commit amrlab was built from, when it was built from a git checkout.
    pub source_commit: Option<String>,
    /// The command line, its arguments one string each.
    pub command_line: Vec<String>,
}

/// A variant of a parameter sweep: its number (from 1) and its values of the swept keys.
#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    pub index: u32,
    pub values: Vec<(String, toml::Value)>,
}

impl Serialize for Variant {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        struct Values<'a>(&'a [(String, toml::Value)]);
        impl Serialize for Values<'_> {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                let mut m = s.serialize_map(Some(self.0.len()))?;
                for (k, v) in self.0 {
                    m.serialize_entry(k, v)?;
                }
                m.end()
            }
        }
        let mut m = s.serialize_map(Some(2))?;
        m.serialize_entry("variant", &self.index)?;
        m.serialize_entry("values", &Values(&self.values))?;
        m.end()
    }
}

/// Everything a run produces; every reporter formats this one struct. Nothing in it
/// depends on the clock except keys whose name contains `time`, so the same experiment
/// and seed give the same files.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Results {
    /// The metrics every report of these results shows ([`METRICS`], or a caller's own).
    #[serde(skip)]
    pub metrics: Metrics,
    /// The amrlab version that produced the results.
    pub amrlab_version: String,
    /// The fingerprint, commit and command line (absent from results no command made).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub provenance: Option<Provenance>,
    pub experiment: String,
    /// The variant of a parameter sweep these are the results of.
    #[serde(rename = "sweep", skip_serializing_if = "Option::is_none")]
    pub variant: Option<Variant>,
    /// Every resolved parameter of execution: `execution` (null without an `[execution]`
    /// table), `robot` and `tracking`, defaults filled in (the planners' are theirs).
    pub parameters: serde_json::Value,
    pub map: MapInfo,
    /// The grid the planners saw (obstacles inflated by `inflate_cells`): written as
    /// `map.map` beside the results, for plots.
    #[serde(skip)]
    pub grid: Grid,
    /// SHA-256 of the map file (the same as `map.sha256`).
    pub map_sha256: String,
    pub start: Cell,
    pub goal: Cell,
    pub cell_size_m: f64,
    /// The dynamic obstacles' patrol lines (cells), in the experiment's order.
    pub patrols: Vec<Vec<Cell>>,
    /// The experiment's random seed.
    pub seed: u64,
    pub runs: u32,
    /// False when the run was cancelled: only the finished runs are in.
    pub complete: bool,
    /// The experiment seeds of results pooled over a sweep (`--seeds`); their run k is run
    /// k mod `runs / seeds.len()` of seed `seeds[k / (runs / seeds.len())]`. Absent for
    /// the results of one seed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seeds: Option<Vec<u64>>,
    pub reference: String,
    /// A* optimum from start to goal, in cells.
    pub optimal_length: f64,
    /// Whether the map has dynamic obstacles (adds the collision rate to the tables).
    pub dynamic: bool,
    /// Backend seconds per wall second over all executions (the simulator's speed-up).
    pub execution_time_per_wall_time: Option<f64>,
    /// Where the planners' `paper` values are from; `None` without a `[paper]` table.
    pub paper_source: Option<String>,
    pub planners: Vec<PlannerResult>,
    /// Each planner against the reference, per metric (Welch's t, Mann-Whitney U, Cohen's
    /// d, Cliff's delta; see [`super::metrics::compare`]). In JSON by level and metric key
    /// (`comparisons.planning.path_length`: a list, a planner each), so that a timed
    /// metric's comparisons sit under a key containing `time`, as every clock-dependent
    /// value does.
    #[serde(serialize_with = "super::metrics::compare::by_level_and_metric")]
    pub comparisons: Vec<Comparison>,
}

impl Results {
    /// Every record, planner by planner in row order, runs in order.
    pub fn records(&self) -> impl Iterator<Item = &RunRecord> {
        self.planners.iter().flat_map(|p| p.runs.iter())
    }
}

/// Fold per-run records into per-planner summaries (also used by the console as runs
/// finish, so its live table and the final report are computed the same way).
pub fn aggregate(exp: &Experiment, records: Vec<RunRecord>, complete: bool) -> Results {
    aggregate_with(METRICS, exp, records, complete)
}

/// Every resolved parameter of the execution level, the robot and the tracking; the
/// local controller's table with its kind's defaults filled in (the experiment file's
/// `[execution.controller]` holds only what it sets).
fn parameters(exp: &Experiment) -> serde_json::Value {
    let mut v = serde_json::json!({
        "execution": exp.execution,
        "robot": exp.robot,
        "tracking": exp.tracking,
    });
    if let (Some(serde_json::Value::Object(table)), serde_json::Value::Object(params)) = (
        v.pointer_mut("/execution/controller"),
        exp.controller.params(),
    ) {
        table.extend(params);
    }
    v
}

/// [`aggregate`] over the metrics of `metrics`.
pub fn aggregate_with(
    metrics: Metrics,
    exp: &Experiment,
    mut records: Vec<RunRecord>,
    complete: bool,
) -> Results {
    records.sort_by_key(|r| (r.planner, r.seed, r.run));
    let mut by_planner: Vec<Vec<RunRecord>> = vec![Vec::new(); exp.planners.len()];
    for r in records {
        if let Some(v) = by_planner.get_mut(r.planner) {
            v.push(r);
        }
    }
    let summary = |runs: &[RunRecord], level| {
        LevelSummary::of(metrics, level, &runs.iter().collect::<Vec<_>>())
    };
    let planning: Vec<LevelSummary> = by_planner
        .iter()
        .map(|runs| summary(runs, Level::Planning))
        .collect();
    let executions: Option<Vec<LevelSummary>> = exp.execution.as_ref().map(|_| {
        by_planner
            .iter()
            .map(|runs| summary(runs, Level::Execution))
            .collect()
    });
    let (sim, wall) = by_planner
        .iter()
        .flatten()
        .filter_map(|r| r.execution.as_ref())
        .fold((0.0, 0.0), |(s, w), e| {
            match (e.time_taken_s, e.wall_time_s) {
                (Some(t), Some(x)) => (s + t, w + x),
                _ => (s, w),
            }
        });
    let reference = exp.reference;
    let levels: &[Level] = if exp.execution.is_some() {
        &Level::ALL
    } else {
        &[Level::Planning]
    };
    let names: Vec<String> = exp.planners.iter().map(|p| p.name.clone()).collect();
    let comparisons = comparisons(metrics, levels, &names, reference, &by_planner);
    let planners = exp
        .planners
        .iter()
        .zip(by_planner)
        .enumerate()
        .map(|(i, (spec, runs))| PlannerResult {
            name: spec.name.clone(),
            kind: spec.config.kind().to_string(),
            params: spec.config.params(),
            paper: exp
                .paper
                .as_ref()
                .and_then(|p| p.planners.get(&spec.name).cloned()),
            planning: planning[i].clone(),
            improvement_pct: Improvement::of(&planning[i], &planning[reference]),
            execution: executions.as_ref().map(|e| {
                let executed: Vec<_> = runs.iter().filter_map(|r| r.execution.as_ref()).collect();
                ExecutionResult {
                    executed: executed.len() as u32,
                    drove: executed.iter().filter(|e| e.drove()).count() as u32,
                    summary: e[i].clone(),
                    improvement_pct: Improvement::of(&e[i], &e[reference]),
                }
            }),
            runs,
        })
        .collect();
    let grid = &exp.world.grid;
    Results {
        metrics,
        amrlab_version: env!("CARGO_PKG_VERSION").to_string(),
        provenance: None,
        experiment: exp.name.clone(),
        variant: None,
        parameters: parameters(exp),
        map: MapInfo {
            file: exp
                .map_path
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
            sha256: exp.map_sha256.clone(),
            width: grid.width(),
            height: grid.height(),
        },
        grid: grid.clone(),
        map_sha256: exp.map_sha256.clone(),
        start: exp.world.start,
        goal: exp.world.goal,
        cell_size_m: exp.cell_size_m,
        patrols: exp.obstacles.iter().map(|o| o.path.clone()).collect(),
        seed: exp.seed,
        runs: exp.runs,
        complete,
        seeds: None,
        reference: exp.planners[reference].name.clone(),
        optimal_length: exp.optimal_length,
        dynamic: !exp.obstacles.is_empty(),
        execution_time_per_wall_time: (wall > 0.0).then(|| sim / wall),
        paper_source: exp.paper.as_ref().map(|p| p.source.clone()),
        planners,
        comparisons,
    }
}
