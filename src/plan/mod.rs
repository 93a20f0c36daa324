//! Planners on the grid: the planning level of the paper (seed sec. 3, "simulated
//! environment"). Each planner learns on a [`GridWorld`] and returns a [`Plan`].

pub mod astar;
pub mod ql;
pub mod qtable;

use crate::Rng;
use crate::grid::{Cell, Grid, Transitions, path_length, path_turns};

/// What a planner sees: the static grid with its transition table, start and goal.
#[derive(Debug, Clone)]
pub struct GridWorld {
    pub grid: Grid,
    pub transitions: Transitions,
    pub start: Cell,
    pub goal: Cell,
}

impl GridWorld {
    pub fn new(grid: Grid, start: Cell, goal: Cell) -> Self {
        let transitions = grid.transitions();
        GridWorld {
            grid,
            transitions,
            start,
            goal,
        }
    }

    pub fn start_index(&self) -> usize {
        self.grid.index(self.start)
    }

    pub fn goal_index(&self) -> usize {
        self.grid.index(self.goal)
    }
}

/// One finished learning episode, reported while a planner learns (learning curves).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Episode {
    /// 1-based episode number.
    pub n: u32,
    /// Moves made in the episode.
    pub steps: u32,
    /// Whether the episode reached the goal.
    pub reached: bool,
}

/// The result of planning.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Cells from the start; ends at the goal when `success`.
    pub path: Vec<Cell>,
    pub success: bool,
    /// Learning episodes used (0 for A*).
    pub episodes: u32,
    /// Why planning failed, for the user.
    pub failure: Option<String>,
}

impl Plan {
    /// Path length in cells (seed Eq. 5).
    pub fn length(&self) -> f64 {
        path_length(&self.path)
    }

    pub fn turns(&self) -> u32 {
        path_turns(&self.path)
    }
}

/// A path planner. `learn` is the planning level of the paper; it must be deterministic
/// given the RNG, and report each episode through `on_episode`.
pub trait Planner: Send {
    fn learn(
        &mut self,
        world: &GridWorld,
        rng: &mut Rng,
        on_episode: &mut dyn FnMut(Episode),
    ) -> Plan;
}
