//! The execution loop behind a slow link: the simulator seen through a delay, as the
//! emulator's `--delay-ms` shows it (every pose late by the latency, commands at once).

use super::*;
use crate::Rng;
use crate::grid::Cell;
use crate::grid::read_map;
use crate::plan::astar::AStarPlanner;
use crate::plan::{GridWorld, Planner};
use crate::robot::sim::SimBackend;
use crate::robot::{Backend, BackendError, Collision, LinkStatus, MotorCommand, Observation};
use rand::SeedableRng;
use std::collections::VecDeque;

/// The simulator, observed `latency_s` late (and saying so).
struct Late {
    sim: SimBackend,
    latency_s: f64,
    seen: VecDeque<Observation>,
}

impl Backend for Late {
    fn observe(&mut self) -> Result<Observation, BackendError> {
        let now = self.sim.observe()?;
        let due = now.time_s - self.latency_s;
        self.seen.push_back(now);
        while self.seen.len() > 1 && self.seen[1].time_s <= due + 1e-9 {
            self.seen.pop_front();
        }
        Ok(self.seen[0].clone())
    }
    fn command(&mut self, cmds: &[MotorCommand]) -> Result<(), BackendError> {
        self.sim.command(cmds)
    }
    fn advance(&mut self, dt_s: f64) -> Result<(), BackendError> {
        self.sim.advance(dt_s)
    }
    fn stop_all(&mut self) {
        self.sim.stop_all()
    }
    fn status(&self) -> LinkStatus {
        self.sim.status()
    }
    fn latency_s(&self) -> f64 {
        self.latency_s
    }
    fn collisions(&self) -> Option<&[Collision]> {
        self.sim.collisions()
    }
}

/// A* on paper-static's map (its route passes blocks' sides half a cell off), driven
/// with every pose `latency_s` late; the trace's commands too.
fn late_run(latency_s: f64, params: &ExecutionParams) -> (ExecutionOutcome, Vec<TickRecord>) {
    let grid = read_map(&crate::repo_file("maps/static-37x29.map")).expect("map");
    let world = GridWorld::new(grid, Cell::new(2, 14), Cell::new(34, 14));
    let plan = AStarPlanner.learn(
        &world,
        &mut Rng::seed_from_u64(1),
        &mut crate::plan::keep_learning,
    );
    let w = ExecWorld {
        grid: &world.grid,
        cell_size_m: 0.05,
        patrols: &[],
    };
    let sim = crate::robot::sim::SimParams::default();
    let c = crate::control::registry::Registry::builtin()
        .get("cone")
        .expect("the cone")
        .configure(toml::Table::new())
        .expect("defaults");
    let cache = crate::exec::ExecCache::default();
    let d = Execution {
        world: w,
        grid_world: &world,
        plan: &plan,
        params,
        drive: &sim.drive,
        controller: c.as_ref(),
        cache: &cache,
    };
    let mut b = Late {
        sim: sim_backend(&d.start_route(), &w, params, &sim, 1, &[]),
        latency_s,
        seen: VecDeque::new(),
    };
    let mut ticks = Vec::new();
    let mut on_tick = |t: &TickRecord| ticks.push(t.clone());
    let out = execute(
        &d,
        &mut AStarPlanner,
        &mut Rng::seed_from_u64(7),
        &mut b,
        &|| false,
        Some(&mut on_tick),
    );
    (out, ticks)
}

/// The AMR's fastest straight-ahead command (both wheels alike: no steering in it).
fn straight_speed(ticks: &[TickRecord]) -> i16 {
    ticks
        .iter()
        .map(|t| t.commands[0])
        .filter(|c| c.left == c.right)
        .map(|c| c.left)
        .max()
        .unwrap_or(0)
}

#[test]
fn without_latency_handling_a_late_pose_drives_into_a_block() {
    let params = ExecutionParams {
        link: super::params::LinkParams {
            predict_latency: false,
            blind_cells: 0.0,
            ..Default::default()
        },
        ..ExecutionParams::default()
    };
    let (out, _) = late_run(0.1, &params);
    assert!(
        matches!(out.failure, Some(FailureReason::Collision(_))),
        "{:?}",
        out.failure
    );
}

#[test]
fn with_it_the_same_late_poses_reach_the_goal_slower() {
    let params = ExecutionParams::default();
    let (fresh, fresh_ticks) = late_run(0.0, &params);
    let (late, late_ticks) = late_run(0.1, &params);
    assert!(fresh.success && late.success, "{:?}", late.failure);
    // 0.5 cells in 0.1 s + 0.05 s: 0.167 m/s of 0.441, the command 20 + 0.38 x 80.
    assert_eq!(straight_speed(&fresh_ticks), 100);
    assert_eq!(straight_speed(&late_ticks), 50);
    assert!(late.time_taken_s > fresh.time_taken_s);
}

#[test]
fn a_latency_beyond_the_limit_stops_the_run_before_it_drives() {
    let (out, ticks) = late_run(0.2, &ExecutionParams::default());
    let why = out
        .failure
        .as_ref()
        .map(ToString::to_string)
        .unwrap_or_default();
    assert!(
        why.starts_with("link too slow (rtt 200 ms > 177 ms limit at a 50 ms control period"),
        "{why}"
    );
    assert!(out.link_failed() && !out.drove() && ticks.is_empty());
    assert!(out.time_taken_s.is_none() && out.collisions.is_empty());
}
