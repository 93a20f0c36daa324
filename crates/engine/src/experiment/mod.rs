//! Experiments: the TOML schema, the runner, the results model and the reporters.

pub mod asrun;
pub mod bounds;
pub mod budget;
pub mod definition;
pub mod events;
pub mod grid;
mod job;
pub mod kinds;
pub mod metrics;
pub mod paper;
pub mod record;
pub mod report;
pub mod results;
pub mod runner;
pub mod scen;
pub mod seeds;
pub mod spec;
pub mod store;
pub mod suggest;
pub mod sweep;
pub mod sweep_table;

use crate::robot::sim::SimBackend;

/// The world an emulated relay serves for `amrlab emulate`: the experiment's map and
/// robots, the AMR on the start cell facing along the A* route, the patrols at their
/// lines' starts. The host places the robots for each run.
pub fn emulated_world(exp: &spec::Experiment) -> SimBackend {
    let params = exp.execution.clone().unwrap_or_default();
    let patrols = exp.patrol_lines(&params);
    let world = exp.exec_world(&patrols);
    let route = crate::plan::astar::AStar::new(exp.world.grid.len())
        .search(
            &exp.world.transitions,
            &exp.world.grid,
            exp.world.start,
            exp.world.goal,
        )
        .map(|(_, p)| p)
        .unwrap_or_else(|| vec![exp.world.start]);
    let sim = match &exp.robot {
        crate::exec::RobotSpec::Sim(s) => s.clone(),
        other => crate::robot::sim::SimParams {
            drive: other.drive().clone(),
            ..Default::default()
        },
    };
    crate::exec::sim_backend(&route, &world, &params, &sim, exp.seed, &[])
}
