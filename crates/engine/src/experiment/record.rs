//! The record of one planner x run, and the measurement of its planning level.
//!
//! The accounting every output follows (README, Outputs; docs/metrics.md):
//! - **Planning** is the paper's simulated level. On a static map it is the route the
//!   planner learned (its greedy roll-out after learning); on a map with dynamic obstacles
//!   it is the walk on the grid among the patrols, the planner deciding online at every
//!   cell. It succeeds when it reaches the goal with no collision (Eq. 6); its path is that
//!   route or that walk, and a collision ends the walk at the collision cell.
//! - **Execution** is the paper's real-world level: the robot drives the *learned* route
//!   with the planner online. It runs whenever the learned route reaches the goal, whatever
//!   the grid walk met; a learned route that does not reach the goal is executed as a
//!   failure, `no plan`. So on a dynamic map a run can fail at planning (its walk met a
//!   patrol) and succeed at execution (the robot, avoiding the patrols, got through).

use crate::exec::ExecutionOutcome;
use crate::grid::{Cell, path_length, path_turns};
use serde::Serialize;

/// The planning-level outcome of one run (the paper's "simulated environment").
#[derive(Debug, Clone, PartialEq, Default, Serialize, serde::Deserialize)]
pub struct PlanningRecord {
    /// Reached the goal with no collision (Eq. 6).
    pub success: bool,
    /// Eq. 5 over the cells of the path to the goal, in cells; `None` when planning failed
    /// (a walk that did not arrive is no path).
    pub path_length: Option<f64>,
    /// CPU seconds of learning (the offline part; paper Table 7).
    pub planning_time_s: f64,
    /// On a dynamic map, the mean CPU seconds of one online decision of the grid walk
    /// among the patrols (what the paper's Table 14 most plausibly times for DOQL; see
    /// docs/algorithms.md); `None` on a static map.
    pub decision_time_s: Option<f64>,
    pub episodes: u32,
    /// Direction changes along the path; `None` when planning failed.
    pub turns: Option<u32>,
    /// Collisions with dynamic obstacles (0 or 1: a collision ends the walk).
    pub collisions: u32,
    pub failure: Option<String>,
}

/// What the planning level did, before it is measured: the learned route on a static map,
/// the grid walk on a dynamic one.
pub(crate) struct GridLevel {
    pub success: bool,
    /// The cells in order; a wait repeats a cell.
    pub path: Vec<Cell>,
    pub collisions: u32,
    pub failure: Option<String>,
    pub decision_time_s: Option<f64>,
}

impl PlanningRecord {
    /// Measure the planning level: the metrics of its path, the learning's cost.
    pub(crate) fn measure(level: &GridLevel, planning_time_s: f64, episodes: u32) -> Self {
        // Waits repeat a cell; they are neither distance nor a turn.
        let mut moved = level.path.clone();
        moved.dedup();
        let success = level.success;
        PlanningRecord {
            success,
            path_length: success.then(|| path_length(&moved)),
            planning_time_s,
            decision_time_s: level.decision_time_s,
            episodes,
            turns: success.then(|| path_turns(&moved)),
            collisions: level.collisions,
            failure: level.failure.clone(),
        }
    }
}

/// One planner x run. Read back from a run log (`runs.jsonl`), the skipped fields come
/// from the log's own keys.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct RunRecord {
    /// The planner's row in the experiment (results list planners in row order).
    #[serde(skip)]
    pub planner: usize,
    /// The experiment seed the run is of (a sweep over seeds pools runs of several).
    pub seed: u64,
    /// The run number within its seed, from 1 (as every output shows it).
    pub run: u32,
    /// The random seed of the planner's learning in this run (from the experiment seed,
    /// the planner's name and the run).
    pub learning_seed: u64,
    pub planning: PlanningRecord,
    /// Present when the experiment has an `[execution]` table: every run is executed (a
    /// learned route that does not reach the goal is a failed execution, "no plan").
    pub execution: Option<ExecutionOutcome>,
    /// The planning level's path: the learned route on a static map, the grid walk among
    /// the patrols on a dynamic one (ending at the collision cell when it met a patrol).
    /// `paths.csv` layer `walked` on a dynamic map.
    #[serde(skip)]
    pub path: Vec<Cell>,
    /// The route the planner learned (its greedy roll-out on the static map): the route
    /// execution drives, the black line of the paper's Tables 5 and 12. `paths.csv` layer
    /// `learned`.
    #[serde(skip)]
    pub learned: Vec<Cell>,
    /// Moves made in each learning episode, in order (the learning curve). Written to
    /// `curves.csv`.
    #[serde(skip)]
    pub episode_steps: Vec<u32>,
}
