//! Progress toward the goal, for the bounded wait (CHOICE, docs/algorithms.md "Execution
//! level: the planner in the loop"): the AMR has made progress when it reaches a cell
//! nearer the goal than any before, nearer by the shortest grid length around the static
//! cells (Eq. 5's length, the patrols ignored). A robot that dodges back and forth in
//! front of a patrol it cannot get past moves all the time and never gets nearer; standing
//! still is only one way of not getting anywhere.

use super::online::cell_of;
use crate::grid::Cell;
use crate::plan::rejoin::PlanField;
use crate::plan::{GridWorld, Plan};
use crate::robot::Pose;

pub(crate) struct Progress {
    /// The shortest length to the goal from every cell (`None`: the goal is not reached
    /// from anywhere, no progress is measured).
    field: Option<PlanField>,
    best: f64,
    since_s: f64,
}

impl Progress {
    pub fn new(world: &GridWorld) -> Self {
        // A plan of the goal alone: the field is then the plain distance to the goal.
        let goal_only = Plan {
            path: vec![world.goal],
            success: true,
            episodes: 0,
            failure: None,
        };
        Progress {
            field: PlanField::new(world, &goal_only, &[], &[], world.goal),
            best: f64::INFINITY,
            since_s: 0.0,
        }
    }

    /// The AMR at `pose` at `t_s`: whether it has gone `limit_s` without getting nearer the
    /// goal (cells of `cell_size_m`).
    pub fn stalled(
        &mut self,
        world: &GridWorld,
        pose: Pose,
        cell_size_m: f64,
        t_s: f64,
        limit_s: f64,
    ) -> bool {
        let Some(field) = &self.field else {
            return false;
        };
        let c: Cell = cell_of(pose.x_m, pose.y_m, cell_size_m);
        let togo = field.cost_at(world, c);
        if togo < self.best - 1e-9 {
            self.best = togo;
            self.since_s = t_s;
        }
        t_s - self.since_s >= limit_s
    }

    /// Count the time without progress afresh from `t_s` (the wait's remedy was taken).
    pub fn restart(&mut self, t_s: f64) {
        self.since_s = t_s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;

    fn pose(cell: (i32, i32)) -> Pose {
        Pose {
            x_m: (f64::from(cell.0) + 0.5) * 0.05,
            y_m: (f64::from(cell.1) + 0.5) * 0.05,
            heading_rad: 0.0,
        }
    }

    #[test]
    fn moving_without_getting_nearer_is_a_stall_and_nearer_cells_restart_the_clock() {
        let world = GridWorld::new(Grid::new(10, 3), Cell::new(0, 1), Cell::new(9, 1));
        let mut p = Progress::new(&world);
        assert!(!p.stalled(&world, pose((2, 1)), 0.05, 0.0, 10.0));
        // Back and forth between two cells no nearer than (2, 1): no progress.
        for k in 1..10 {
            let c = if k % 2 == 0 { (1, 1) } else { (2, 0) };
            assert!(!p.stalled(&world, pose(c), 0.05, f64::from(k), 10.0));
        }
        assert!(p.stalled(&world, pose((1, 1)), 0.05, 10.0, 10.0));
        p.restart(10.0);
        assert!(!p.stalled(&world, pose((1, 1)), 0.05, 15.0, 10.0));
        // A nearer cell restarts the count.
        assert!(!p.stalled(&world, pose((3, 1)), 0.05, 21.0, 10.0));
        assert!(!p.stalled(&world, pose((3, 1)), 0.05, 30.0, 10.0));
        assert!(p.stalled(&world, pose((3, 1)), 0.05, 31.0, 10.0));
    }
}
