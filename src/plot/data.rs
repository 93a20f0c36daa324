//! What the plots draw, read back from a results folder (`results.json`, `curves.csv`,
//! `paths.csv`, `map.map`) or from `amrlab scen --format json` reports. `amrlab run
//! --plots` goes through the same reader on the texts it writes, so both give the same
//! pictures.

use super::PlotError;
use super::palette;
use super::ticks::Ticks;
use amrlab_engine::experiment::metrics::{Level, METRICS, Metric, Metrics};
use amrlab_engine::experiment::report::results_files;
use amrlab_engine::experiment::report::series::PATH_LAYERS;
use amrlab_engine::experiment::results::Results;
use amrlab_engine::grid::{Cell, Grid, parse_map};
use plotters::style::RGBColor;
use serde::Deserialize;
use std::collections::BTreeMap;

/// Count, mean and sample std of a metric (the results' summary; `null` is `None`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub struct StatIn {
    pub n: u32,
    pub mean: Option<f64>,
    pub std: Option<f64>,
}

/// A metric's summary as `results.json` writes it: a rate, or a statistic.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum SummaryIn {
    Stat(StatIn),
    Rate(Option<f64>),
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ExecutionIn {
    /// Runs executed: what an execution rate is a share of.
    pub executed: u32,
    /// The summaries by key (and the improvement %, which the plots do not read).
    #[serde(flatten)]
    pub summaries: BTreeMap<String, serde_json::Value>,
}

/// How one level of one run ended.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct OutcomeIn {
    pub success: bool,
    #[serde(default)]
    pub failure: Option<String>,
}

/// One run's outcomes (the per-run records of `results.json`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct RunIn {
    /// The experiment seed of the run (pooled results hold several); older files leave
    /// it out, and it is the results' seed.
    #[serde(default)]
    pub seed: Option<u64>,
    pub run: u32,
    pub planning: OutcomeIn,
    #[serde(default)]
    pub execution: Option<OutcomeIn>,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct PlannerIn {
    pub name: String,
    pub kind: String,
    /// The planning summaries by key.
    pub planning: BTreeMap<String, serde_json::Value>,
    pub execution: Option<ExecutionIn>,
    /// The paper's values of this planner, by level and key (`[paper]` tables).
    #[serde(default)]
    pub paper: Option<serde_json::Value>,
    #[serde(default)]
    pub runs: Vec<RunIn>,
}

/// A run of the results: its experiment seed and its run within that seed (pooled
/// results hold the runs of several seeds).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RunId {
    pub seed: u64,
    pub run: u32,
}

/// A value the paper reports for a planner, and its table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperValue {
    pub value: f64,
    pub table: Option<u32>,
}

impl PlannerIn {
    /// The summary of `m`; `None` when the results do not carry it.
    pub fn summary(&self, m: &Metric) -> Option<SummaryIn> {
        let level = match m.level {
            Level::Planning => &self.planning,
            Level::Execution => &self.execution.as_ref()?.summaries,
        };
        SummaryIn::deserialize(level.get(m.key)?).ok()
    }

    /// The paper's value of `m` for this planner, when the experiment has a `[paper]`
    /// table that gives it.
    pub fn paper_value(&self, m: &Metric) -> Option<PaperValue> {
        let entry = self.paper.as_ref()?.get(m.level.as_str())?.get(m.key)?;
        Some(PaperValue {
            value: entry.get("value")?.as_f64()?,
            table: entry
                .get("table")
                .and_then(serde_json::Value::as_u64)
                .and_then(|t| u32::try_from(t).ok()),
        })
    }

    /// The record of run `id`.
    pub fn run(&self, id: RunId) -> Option<&RunIn> {
        self.runs
            .iter()
            .find(|r| r.run == id.run && r.seed == Some(id.seed))
    }
}

/// The part of `results.json` the plots need.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ResultsIn {
    pub experiment: String,
    pub seed: u64,
    pub runs: u32,
    pub start: Cell,
    pub goal: Cell,
    pub cell_size_m: f64,
    pub patrols: Vec<Vec<Cell>>,
    pub dynamic: bool,
    pub planners: Vec<PlannerIn>,
    /// The seeds of pooled results (`pooled/` of a `--seeds` folder).
    #[serde(default)]
    pub seeds: Option<Vec<u64>>,
    /// The planner the others are compared with (absent in older files).
    #[serde(default)]
    pub reference: Option<String>,
    /// Each planner against the reference, by level and metric key (absent in older
    /// files): `comparisons.planning.path_length = [{planner, welch_p, ...}, ...]`.
    #[serde(default)]
    pub comparisons: BTreeMap<String, BTreeMap<String, Vec<CompareIn>>>,
}

/// One planner against the reference on one metric, as `results.json` lists it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct CompareIn {
    pub planner: String,
    pub welch_p: Option<f64>,
    pub mann_whitney_p: Option<f64>,
    pub cohens_d: Option<f64>,
    pub cliffs_delta: Option<f64>,
}

impl ResultsIn {
    /// Planner `name` against the reference on metric `m`, when the results carry it.
    pub fn comparison(&self, name: &str, m: &Metric) -> Option<&CompareIn> {
        self.comparisons
            .get(m.level.as_str())?
            .get(m.key)?
            .iter()
            .find(|c| c.planner == name)
    }
}

/// One run's paths, in metres (x right, y down from the map's top-left corner; cell (x, y)
/// covers [x, x + 1) x [y, y + 1) times the cell size): the layers of `paths.csv`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunPaths {
    /// The route the planner learned, which execution drives.
    pub learned: Vec<(f64, f64)>,
    /// On a dynamic map, the planning level's walk among the patrols.
    pub walked: Vec<(f64, f64)>,
    pub travelled: Vec<(f64, f64)>,
}

/// Everything the experiment plots draw.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotData {
    pub results: ResultsIn,
    /// The metrics the bar figures may show.
    pub metrics: Metrics,
    pub grid: Grid,
    /// Per planner (results order): steps of each episode, per run (seed, run order).
    pub curves: Vec<Vec<Vec<u32>>>,
    /// Per planner: run -> paths.
    pub paths: Vec<BTreeMap<RunId, RunPaths>>,
    /// Per planner (results order): its colour, the same for its name in every figure.
    pub colours: Vec<RGBColor>,
    /// The execution ticks (`--ticks FILE`, or `trace.csv` beside the results), when given.
    pub ticks: Option<Ticks>,
}

/// A row of `curves.csv` (rows come in episode order; `episode` is not needed).
#[derive(Deserialize)]
struct CurveRow {
    planner: String,
    /// Absent in files written before rows kept their seed.
    #[serde(default)]
    seed: Option<u64>,
    run: u32,
    steps: u32,
}

/// A row of `paths.csv` (rows come in point order).
#[derive(Deserialize)]
struct PathRow {
    planner: String,
    #[serde(default)]
    seed: Option<u64>,
    run: u32,
    layer: String,
    x_m: f64,
    y_m: f64,
}

fn bad(file: &str, e: impl std::fmt::Display) -> PlotError {
    PlotError::BadInput(format!("{file}: {e}"))
}

impl PlotData {
    /// Parse the four files' texts (`results.json`, `curves.csv`, `paths.csv`, `map.map`).
    pub fn parse(json: &str, curves: &str, paths: &str, map: &str) -> Result<Self, PlotError> {
        Self::parse_with(METRICS, json, curves, paths, map)
    }

    /// [`Self::parse`], for results of the metrics of `metrics`.
    fn parse_with(
        metrics: Metrics,
        json: &str,
        curves: &str,
        paths: &str,
        map: &str,
    ) -> Result<Self, PlotError> {
        let mut results: ResultsIn =
            serde_json::from_str(json).map_err(|e| bad("results.json", e))?;
        // Records written before they kept their seed are of the results' seed.
        let seed = results.seed;
        for p in &mut results.planners {
            for r in &mut p.runs {
                r.seed.get_or_insert(seed);
            }
        }
        let grid = parse_map(map).map_err(|e| bad("map.map", e))?;
        let index = |name: &str, file: &str| {
            results
                .planners
                .iter()
                .position(|p| p.name == name)
                .ok_or_else(|| bad(file, format!("planner `{name}` is not in results.json")))
        };
        let id = |seed: Option<u64>, run| RunId {
            seed: seed.unwrap_or(results.seed),
            run,
        };
        let mut by_run: Vec<BTreeMap<RunId, Vec<u32>>> =
            vec![BTreeMap::new(); results.planners.len()];
        for row in csv::Reader::from_reader(curves.as_bytes()).deserialize() {
            let row: CurveRow = row.map_err(|e| bad("curves.csv", e))?;
            let i = index(&row.planner, "curves.csv")?;
            by_run[i]
                .entry(id(row.seed, row.run))
                .or_default()
                .push(row.steps);
        }
        let curves = by_run
            .into_iter()
            .map(|m| m.into_values().collect())
            .collect();
        let paths_text = paths;
        let mut paths: Vec<BTreeMap<RunId, RunPaths>> =
            vec![BTreeMap::new(); results.planners.len()];
        for row in csv::Reader::from_reader(paths_text.as_bytes()).deserialize() {
            let row: PathRow = row.map_err(|e| bad("paths.csv", e))?;
            let i = index(&row.planner, "paths.csv")?;
            let run = paths[i].entry(id(row.seed, row.run)).or_default();
            let p = (row.x_m, row.y_m);
            match row.layer.as_str() {
                "learned" => run.learned.push(p),
                "walked" => run.walked.push(p),
                "travelled" => run.travelled.push(p),
                // Folders written before the learned route was kept: their one planning
                // layer was the walk on a dynamic map, the learned route on a static one.
                "planned" if results.dynamic => run.walked.push(p),
                "planned" => run.learned.push(p),
                other => {
                    return Err(bad(
                        "paths.csv",
                        format!(
                            "layer `{other}`; expected one of {}",
                            PATH_LAYERS.join(", ")
                        ),
                    ));
                }
            }
        }
        let names: Vec<&str> = results.planners.iter().map(|p| p.name.as_str()).collect();
        let colours = palette::colours(&names);
        Ok(PlotData {
            results,
            metrics,
            grid,
            curves,
            paths,
            colours,
            ticks: None,
        })
    }

    /// The data of results still in memory, through the texts of the files `--out`
    /// writes: so `amrlab run --plots` draws exactly what `amrlab plot` draws of that
    /// folder.
    pub fn from_results(results: &Results) -> Result<Self, PlotError> {
        let files = results_files(results);
        let text = |name: &str| {
            files
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, t)| t.as_str())
                .unwrap_or_default()
        };
        Self::parse_with(
            results.metrics,
            text("results.json"),
            text("curves.csv"),
            text("paths.csv"),
            text("map.map"),
        )
    }

    /// The seeds the results are of: several for pooled results.
    pub fn seeds(&self) -> Vec<u64> {
        self.results
            .seeds
            .clone()
            .unwrap_or_else(|| vec![self.results.seed])
    }

    /// Whether the results hold run `id` (any planner's record of it).
    pub fn has_run(&self, id: RunId) -> bool {
        self.results.planners.iter().any(|p| p.run(id).is_some())
            || self.paths.iter().any(|p| p.contains_key(&id))
    }

    /// The cell size in metres.
    pub fn cell_m(&self) -> f64 {
        self.results.cell_size_m
    }

    /// Read a results folder (and its `trace.csv`, when it has one).
    pub fn read(dir: &std::path::Path) -> Result<Self, PlotError> {
        let read = |name: &str| {
            let path = dir.join(name);
            std::fs::read_to_string(&path).map_err(|e| {
                PlotError::BadInput(format!(
                    "{}: {e}; a results folder comes from `amrlab run EXP.toml --out DIR`",
                    path.display()
                ))
            })
        };
        let mut data = Self::parse(
            &read("results.json")?,
            &read("curves.csv")?,
            &read("paths.csv")?,
            &read("map.map")?,
        )?;
        let trace = dir.join("trace.csv");
        if trace.is_file() {
            data.ticks = Some(Ticks::read(&trace)?);
        }
        Ok(data)
    }
}

/// The part of an `amrlab scen --format json` report the cost plot needs.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ScenIn {
    pub scenario: String,
    pub planner: String,
    pub map_width: usize,
    pub map_height: usize,
    pub free_cells: usize,
    pub problems: usize,
    pub solved: usize,
    pub mean_time_us: f64,
    pub mean_length_ratio: Option<f64>,
}
