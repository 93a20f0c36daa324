//! A checked experiment, ready to run: what [`super::spec`] makes of an experiment file,
//! and what the budget, the runner and the reports read.

use super::paper::Paper;
use crate::control::registry::ControllerConfig;
use crate::exec::{ExecWorld, ExecutionParams, PatrolLine, RobotSpec, TrackingSpec};
use crate::plan::GridWorld;
use crate::plan::dynamic::DynamicObstacle;
use crate::plan::registry::PlannerConfig;
use std::path::PathBuf;
use std::sync::Arc;

/// One `[[planner]]` row: its unique name and its kind with resolved parameters.
#[derive(Debug, Clone)]
pub struct PlannerSpec {
    pub name: String,
    pub config: Arc<dyn PlannerConfig>,
}

/// A checked experiment, ready to run.
#[derive(Debug, Clone)]
pub struct Experiment {
    pub name: String,
    pub description: String,
    pub file: PathBuf,
    /// The experiment file's text, as read.
    pub source: Arc<str>,
    /// SHA-256 of the experiment file's text, lower-case hex.
    pub sha256: String,
    /// The `map` key as written (relative to the experiment file).
    pub map_file: String,
    pub map_path: PathBuf,
    /// SHA-256 of the map file's bytes, lower-case hex.
    pub map_sha256: String,
    pub world: GridWorld,
    pub seed: u64,
    pub runs: u32,
    pub cell_size_m: f64,
    pub planners: Vec<PlannerSpec>,
    /// Index into `planners` of the reference for the improvement column.
    pub reference: usize,
    /// A* optimum from start to goal, in cells.
    pub optimal_length: f64,
    /// Patrols on the grid; empty for a static map.
    pub obstacles: Vec<DynamicObstacle>,
    /// Execution on robots, when the file has an `[execution]` table.
    pub execution: Option<ExecutionParams>,
    /// The AMR's local controller, its kind's parameters resolved (`[execution.controller]`;
    /// the default kind without the table).
    pub controller: Arc<dyn ControllerConfig>,
    /// Which robots execute: the `[robot]` table (default: simulated).
    pub robot: RobotSpec,
    /// Where the micro:bit backend's poses come from: the `[tracking]` table, its paths
    /// resolved (default: the relay's telemetry).
    pub tracking: TrackingSpec,
    /// The paper's reported values, when the file has a `[paper]` table.
    pub paper: Option<Paper>,
    /// The file's `[sweep]` table: seeds and a parameter grid (empty without one).
    pub sweep: super::sweep_table::SweepTable,
}

impl Experiment {
    /// The dynamic obstacles as patrol lines for the continuous world (robots 1..), each
    /// at its `speed` (cells per grid step, see [`ExecutionParams::grid_step_s`]).
    pub fn patrol_lines(&self, params: &ExecutionParams) -> Vec<PatrolLine> {
        // The speed is the world's (the cars' drive train, as the loader resolved a patrol
        // without `speed`); the command that gives it is each patrol car's own.
        let drive = self.robot.drive();
        self.obstacles
            .iter()
            .enumerate()
            .map(|(k, o)| PatrolLine {
                cells: o.path.clone(),
                speed_mps: params.patrol_speed_mps(drive, o.speed),
                drive: self.robot.drive_of(k + 1),
            })
            .collect()
    }

    /// The continuous world of an execution among `patrols`.
    pub fn exec_world<'a>(&'a self, patrols: &'a [PatrolLine]) -> ExecWorld<'a> {
        ExecWorld {
            grid: &self.world.grid,
            cell_size_m: self.cell_size_m,
            patrols,
        }
    }
}
