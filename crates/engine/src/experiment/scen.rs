//! The Moving AI scenario runner behind `amrlab scen`: run one planner on every problem of
//! a `.scen` file (Sturtevant 2012) and compare the lengths found with the stored optimal
//! lengths (8-connected, costs 1 and sqrt 2, no corner cutting: our default rule).
//!
//! - A problem is *solved* when the planner returns a path that starts at the start, ends
//!   at the goal and makes only legal moves; its length is the length of that path
//!   (seed Eq. 5). A start or goal on a blocked cell is unsolved. A row with start == goal
//!   is solved with length 0 and length ratio 1.
//! - A *mismatch* is a solved problem whose length differs from the stored optimum by more
//!   than [`LENGTH_TOLERANCE`] (the old arena file rounds lengths to 4-5 decimals).
//!   Unsolved problems are not mismatches: they show as `problems - solved`.
//! - Time is the CPU time of the planner call alone (the thread's CPU clock, so other
//!   programs on a shared machine do not count), in microseconds; map loading and the
//!   transition table are built once per file and not counted. Right after each planner
//!   call A* solves the same problem and is timed too: the baseline of the same run, so
//!   `time_ratio_to_astar` compares like with like.
//! - Which rows: all, the first N ([`Selection::First`]; Moving AI files are sorted by
//!   bucket, so these are the shortest), or N spread evenly over the file
//!   ([`Selection::Sample`], every bucket).
//! - Any planner kind of the registry (`plan::registry`) with its default parameters;
//!   for problem `i` of the file its generator is the ChaCha8 stream `i` of `seed`: a
//!   problem gets the same result whether it runs alone or in the file.

use super::runner::thread_cpu_s;
use crate::Rng;
use crate::grid::{Cell, Grid, Move, Problem, ScenError, Scenario, Selection, read_scen};
use crate::plan::GridWorld;
use crate::plan::astar::AStar;
use crate::plan::registry::{PlannerConfig, Registry};
use rand::SeedableRng;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Largest difference from the stored optimal length that still counts as a match, in cells.
pub const LENGTH_TOLERANCE: f64 = 1e-4;

/// How many mismatches [`ScenReport::table`] lists.
const LISTED_MISMATCHES: usize = 10;

/// The planner a scenario runs: a kind of the registry with its default parameters.
#[derive(Debug, Clone)]
pub struct ScenPlanner {
    kind: &'static str,
    config: Arc<dyn PlannerConfig>,
}

impl ScenPlanner {
    /// The kind `kind` of amrlab's own registry.
    pub fn of(kind: &str) -> Result<ScenPlanner, String> {
        Self::of_registry(&Registry::builtin(), kind)
    }

    /// The kind `kind` of `registry`, with its default parameters.
    pub fn of_registry(registry: &Registry, kind: &str) -> Result<ScenPlanner, String> {
        let k = registry.get(kind).ok_or_else(|| {
            let known: Vec<&str> = registry.kinds().map(|k| k.kind()).collect();
            super::suggest::unknown_kind("planner", kind, &known)
        })?;
        Ok(ScenPlanner {
            kind: k.kind(),
            config: k.configure(toml::Table::new())?,
        })
    }

    /// Octile A* with reusable buffers (the optimal reference).
    pub fn astar() -> ScenPlanner {
        Self::of("astar").expect("A* is a built-in kind")
    }

    pub fn name(&self) -> &'static str {
        self.kind
    }

    fn is_astar(&self) -> bool {
        self.kind == "astar"
    }
}

impl Serialize for ScenPlanner {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.kind)
    }
}

impl std::fmt::Display for ScenPlanner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A solved problem whose length is not the stored optimum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Mismatch {
    /// 0-based index into [`Scenario::problems`] (file order, header not counted).
    pub index: usize,
    /// Length found, in cells.
    pub found: f64,
    /// Stored optimal length, in cells.
    pub optimal: f64,
}

/// One problem as run: a row of `scen --format csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProblemRow {
    /// 0-based index into [`Scenario::problems`].
    pub index: usize,
    pub bucket: u32,
    pub start_x: i32,
    pub start_y: i32,
    pub goal_x: i32,
    pub goal_y: i32,
    /// Stored optimal length, cells.
    pub optimum: f64,
    /// Length of the path found, cells; empty when unsolved.
    pub length: Option<f64>,
    /// length / optimum (1 for start == goal); empty when unsolved.
    pub ratio: Option<f64>,
    /// CPU time of the planner call, microseconds.
    pub time_us: f64,
    /// CPU time of A* on the same problem right after it, microseconds.
    pub astar_time_us: f64,
    pub solved: bool,
}

/// The result of a scenario run; its JSON form is the `scen --format json` contract.
#[derive(Debug, Clone, Serialize)]
pub struct ScenReport {
    /// The `.scen` path as the user gave it.
    pub scenario: String,
    pub planner: ScenPlanner,
    /// The map's size and free cells (`amrlab plot` draws the cost against them).
    pub map_width: usize,
    pub map_height: usize,
    pub free_cells: usize,
    /// Problems run (all rows, the first N, or a sample).
    pub problems: usize,
    /// Problems with a legal path from start to goal.
    pub solved: usize,
    /// Solved problems whose length is off the optimum by more than [`LENGTH_TOLERANCE`].
    pub mismatches: usize,
    /// Mean of found / optimal length over the solved problems (1 for start == goal);
    /// `null` when nothing was solved.
    pub mean_length_ratio: Option<f64>,
    /// Largest found / optimal length over the solved problems; `null` when none.
    pub max_length_ratio: Option<f64>,
    /// Mean CPU time of one planner call over all problems run, in microseconds.
    pub mean_time_us: f64,
    /// Mean CPU time of A* over the same problems, each timed right after the planner
    /// (the baseline of the same run), in microseconds.
    pub astar_mean_time_us: f64,
    /// `mean_time_us / astar_mean_time_us`; `null` when A* took no measurable time.
    pub time_ratio_to_astar: Option<f64>,
    /// Every mismatch, in problem order (not part of the JSON contract).
    #[serde(skip)]
    pub mismatch_list: Vec<Mismatch>,
    /// Every problem run, in the order run (`--format csv`; not part of the JSON).
    #[serde(skip)]
    pub rows: Vec<ProblemRow>,
}

/// How to run a scenario file.
#[derive(Debug, Clone)]
pub struct ScenOptions {
    pub planner: ScenPlanner,
    pub selection: Selection,
    /// Seed of the learners' generators; problem `i` uses stream `i`.
    pub seed: u64,
    /// The map to use instead of the one beside the `.scen`.
    pub map: Option<PathBuf>,
}

impl ScenOptions {
    /// Every row, the map beside the file, seed 1.
    pub fn new(planner: ScenPlanner) -> Self {
        ScenOptions {
            planner,
            selection: Selection::All,
            seed: 1,
            map: None,
        }
    }
}

/// Run a planner on the rows of the scenario at `path` that `opts.selection` picks.
/// `progress(done, total)` is called after each problem. Errors: the `.scen` or its map
/// cannot be read or is malformed.
pub fn run_scenario(
    path: &Path,
    opts: &ScenOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<ScenReport, ScenError> {
    let scen = read_scen(path)?;
    let grid = match &opts.map {
        Some(map) => scen.load_map_from(map)?,
        None => scen.load_map()?,
    };
    let indices = opts.selection.indices(scen.problems.len());
    Ok(run_problems(
        &path.display().to_string(),
        &scen,
        grid,
        &indices,
        opts.planner.clone(),
        opts.seed,
        progress,
    ))
}

/// The path `planner` finds for the world's start and goal (`None`: no path).
fn solve(
    planner: &ScenPlanner,
    world: &GridWorld,
    astar: &mut AStar,
    rng: &mut Rng,
) -> Option<Vec<Cell>> {
    if planner.is_astar() {
        return astar
            .search(&world.transitions, &world.grid, world.start, world.goal)
            .map(|(_, path)| path);
    }
    // A learner would spend its stability episodes walking away from a start that is
    // already the goal; the empty path is the answer.
    if world.start == world.goal {
        return Some(vec![world.start]);
    }
    let plan = planner
        .config
        .build(false)
        .learn(world, rng, &mut crate::plan::keep_learning);
    plan.success.then_some(plan.path)
}

/// Run `planner` on the problems of `scen` at `indices` (on `grid`, its loaded map).
/// The building block of [`run_scenario`], for samples. Indices out of range are skipped.
pub fn run_problems(
    scenario: &str,
    scen: &Scenario,
    grid: Grid,
    indices: &[usize],
    planner: ScenPlanner,
    seed: u64,
    progress: &mut dyn FnMut(usize, usize),
) -> ScenReport {
    let chosen: Vec<(usize, &Problem)> = indices
        .iter()
        .filter_map(|&i| scen.problems.get(i).map(|p| (i, p)))
        .collect();
    let total = chosen.len();
    let origin = Cell::new(0, 0);
    let mut world = GridWorld::new(grid, origin, origin);
    let mut astar = AStar::new(world.grid.len());
    let mut report = ScenReport {
        scenario: scenario.to_string(),
        planner: planner.clone(),
        map_width: world.grid.width(),
        map_height: world.grid.height(),
        free_cells: world.grid.free_count(),
        problems: total,
        solved: 0,
        mismatches: 0,
        mean_length_ratio: None,
        max_length_ratio: None,
        mean_time_us: 0.0,
        astar_mean_time_us: 0.0,
        time_ratio_to_astar: None,
        mismatch_list: Vec::new(),
        rows: Vec::with_capacity(total),
    };
    let (mut ratio_sum, mut ratio_n, mut time_sum_us, mut astar_sum_us) = (0.0, 0usize, 0.0, 0.0);
    for (done, &(index, p)) in chosen.iter().enumerate() {
        world.start = p.start;
        world.goal = p.goal;
        let ends_free = world.grid.is_free(p.start) && world.grid.is_free(p.goal);
        let mut rng = Rng::seed_from_u64(seed);
        rng.set_stream(index as u64);
        let clock = thread_cpu_s();
        let path = ends_free
            .then(|| solve(&planner, &world, &mut astar, &mut rng))
            .flatten();
        let time_us = micros(thread_cpu_s() - clock);
        let clock = thread_cpu_s();
        if ends_free {
            std::hint::black_box(solve(&ScenPlanner::astar(), &world, &mut astar, &mut rng));
        }
        let astar_time_us = micros(thread_cpu_s() - clock);
        time_sum_us += time_us;
        astar_sum_us += astar_time_us;
        let mut row = ProblemRow {
            index,
            bucket: p.bucket,
            start_x: p.start.x,
            start_y: p.start.y,
            goal_x: p.goal.x,
            goal_y: p.goal.y,
            optimum: p.optimal,
            length: None,
            ratio: None,
            time_us,
            astar_time_us,
            solved: false,
        };
        if let Some(path) = path.filter(|path| is_legal_path(&world.grid, path, p)) {
            report.solved += 1;
            let found = crate::grid::path_length(&path);
            if (found - p.optimal).abs() > LENGTH_TOLERANCE {
                report.mismatches += 1;
                report.mismatch_list.push(Mismatch {
                    index,
                    found,
                    optimal: p.optimal,
                });
            }
            let ratio = if p.optimal > 0.0 {
                Some(found / p.optimal)
            } else {
                (found == 0.0).then_some(1.0)
            };
            if let Some(r) = ratio {
                ratio_sum += r;
                ratio_n += 1;
                report.max_length_ratio = Some(report.max_length_ratio.map_or(r, |m| m.max(r)));
            }
            row.solved = true;
            row.length = Some(found);
            row.ratio = ratio;
        }
        report.rows.push(row);
        progress(done + 1, total);
    }
    report.mean_length_ratio = (ratio_n > 0).then(|| ratio_sum / ratio_n as f64);
    if total > 0 {
        report.mean_time_us = time_sum_us / total as f64;
        report.astar_mean_time_us = astar_sum_us / total as f64;
    }
    report.time_ratio_to_astar =
        (report.astar_mean_time_us > 0.0).then(|| report.mean_time_us / report.astar_mean_time_us);
    report
}

/// Seconds as microseconds, to the nanosecond (the clock's resolution).
fn micros(seconds: f64) -> f64 {
    (seconds * 1e9).round() / 1e3
}

/// From the start to the goal by legal moves under the grid's corner rule.
fn is_legal_path(grid: &Grid, path: &[Cell], p: &Problem) -> bool {
    path.first() == Some(&p.start)
        && path.last() == Some(&p.goal)
        && path
            .windows(2)
            .all(|w| Move::between(w[0], w[1]).and_then(|m| grid.step(w[0], m)) == Some(w[1]))
}

impl ScenReport {
    /// A small aligned text table of the report, then the first mismatches.
    pub fn table(&self) -> String {
        let opt = |v: Option<f64>, digits: usize| {
            v.map_or_else(|| "-".to_string(), |r| format!("{r:.digits$}"))
        };
        let ratio = opt(self.mean_length_ratio, 6);
        let rows = [
            ("scenario", self.scenario.clone()),
            ("planner", self.planner.to_string()),
            ("problems", self.problems.to_string()),
            ("solved", self.solved.to_string()),
            (
                "success rate",
                if self.problems == 0 {
                    "-".into()
                } else {
                    format!("{:.4}", self.solved as f64 / self.problems as f64)
                },
            ),
            ("mismatches (tol 1e-4)", self.mismatches.to_string()),
            ("mean length ratio", ratio),
            ("max length ratio", opt(self.max_length_ratio, 4)),
            (
                "mean time/query (us, CPU)",
                format!("{:.2}", self.mean_time_us),
            ),
            (
                "A* mean time/query (us, CPU)",
                format!("{:.2}", self.astar_mean_time_us),
            ),
            ("time / A* time", opt(self.time_ratio_to_astar, 2)),
        ];
        let key_w = rows.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
        let mut out = String::new();
        for (k, v) in rows {
            // Writing to a String cannot fail.
            let _ = writeln!(out, "{k:<key_w$}  {v}");
        }
        if !self.mismatch_list.is_empty() {
            let shown = self.mismatch_list.len().min(LISTED_MISMATCHES);
            let _ = writeln!(
                out,
                "\nfirst {shown} of {} mismatches:\n{:>8}  {:>12}  {:>12}",
                self.mismatch_list.len(),
                "problem",
                "found",
                "optimal"
            );
            for m in &self.mismatch_list[..shown] {
                let _ = writeln!(
                    out,
                    "{:>8}  {:>12.5}  {:>12.5}",
                    m.index, m.found, m.optimal
                );
            }
        }
        out
    }

    /// One CSV row per problem run ([`ProblemRow`]'s fields, a header first).
    pub fn write_csv(&self, out: impl std::io::Write) -> Result<(), csv::Error> {
        let mut w = csv::Writer::from_writer(out);
        for row in &self.rows {
            w.serialize(row)?;
        }
        if self.rows.is_empty() {
            // serde writes the header with the first row; an empty run still gets one.
            w.write_record(PROBLEM_COLUMNS)?;
        }
        w.flush()?;
        Ok(())
    }
}

/// The CSV columns, in [`ProblemRow`]'s field order.
const PROBLEM_COLUMNS: [&str; 12] = [
    "index",
    "bucket",
    "start_x",
    "start_y",
    "goal_x",
    "goal_y",
    "optimum",
    "length",
    "ratio",
    "time_us",
    "astar_time_us",
    "solved",
];
