//! Planners on the grid: the planning level of the paper (seed sec. 3, "simulated
//! environment"). Each planner learns on a [`GridWorld`] and returns a [`Plan`].

pub mod astar;
pub mod dmmtql;
pub mod doql;
pub mod dynamic;
mod frontier;
pub mod ql;
pub mod qtable;
pub mod registry;
pub mod rejoin;
pub mod trace;

pub use trace::{Mode, TraceStep};

use crate::Rng;
use crate::grid::{Cell, Grid, Transitions, path_length, path_turns};
use crate::predict::{self, Prediction};
use std::ops::ControlFlow;
use std::sync::{Arc, OnceLock};

/// What a planner sees: the static grid with its transition table, start and goal.
#[derive(Debug, Clone)]
pub struct GridWorld {
    pub grid: Grid,
    pub transitions: Transitions,
    pub start: Cell,
    pub goal: Cell,
    /// [`GridWorld::lengths_to_goal`], searched on its first call: every execution of an
    /// experiment asks for it on the same world.
    to_goal: ToGoal,
    /// [`GridWorld::plan_field`]'s last few fields.
    fields: rejoin::Fields,
}

/// The goal a search ran for and its lengths.
#[derive(Clone, Default)]
struct ToGoal(OnceLock<(Cell, Arc<[f64]>)>);

impl std::fmt::Debug for ToGoal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.get().is_some() {
            "searched"
        } else {
            "not searched"
        })
    }
}

impl GridWorld {
    pub fn new(grid: Grid, start: Cell, goal: Cell) -> Self {
        let transitions = grid.transitions();
        GridWorld {
            grid,
            transitions,
            start,
            goal,
            to_goal: ToGoal::default(),
            fields: rejoin::Fields::default(),
        }
    }

    /// The shortest grid length (Eq. 5) from every cell (by index) to the goal, infinite
    /// where the goal cannot be reached. Searched once for the goal of the first call and
    /// shared by every later one (a world whose `goal` was moved since is searched again).
    pub fn lengths_to_goal(&self) -> Arc<[f64]> {
        let (goal, lengths) = self
            .to_goal
            .0
            .get_or_init(|| (self.goal, grid_lengths_to(self).into()));
        if *goal == self.goal {
            lengths.clone()
        } else {
            grid_lengths_to(self).into()
        }
    }

    /// The cost to the goal along `plan` from every cell, nothing avoided
    /// ([`rejoin::PlanField`]); searched on the first call for a plan and shared by the
    /// next calls for it. `None` when the plan did not reach the goal.
    pub fn plan_field(&self, plan: &Plan) -> Option<Arc<rejoin::PlanField>> {
        self.fields.get(self, plan)
    }

    pub fn start_index(&self) -> usize {
        self.grid.index(self.start)
    }

    pub fn goal_index(&self) -> usize {
        self.grid.index(self.goal)
    }
}

/// The shortest grid length (Eq. 5) from every cell to the goal of `world`.
fn grid_lengths_to(world: &GridWorld) -> Vec<f64> {
    let n = world.grid.len();
    let mut d = vec![f64::INFINITY; n];
    let goal = world.goal_index();
    d[goal] = 0.0;
    let mut heap = std::collections::BinaryHeap::new();
    heap.push(std::cmp::Reverse((0u64, goal)));
    while let Some(std::cmp::Reverse((k, s))) = heap.pop() {
        let ds = k as f64 * 1e-9;
        if ds > d[s] + 1e-12 {
            continue;
        }
        for m in crate::grid::Move::ALL {
            // Moves are symmetric under every corner rule: walk them backwards.
            let nb = world.transitions.get(s, m.index());
            if nb == Transitions::BLOCKED {
                continue;
            }
            let nd = ds + m.cost();
            if nd < d[nb as usize] - 1e-12 {
                d[nb as usize] = nd;
                heap.push(std::cmp::Reverse(((nd * 1e9) as u64, nb as usize)));
            }
        }
    }
    d
}

/// The step budget of one learning episode: `max_steps`, or 4 * width * height when it
/// is 0 (docs/algorithms.md, QL).
pub(crate) fn step_budget(max_steps: u32, world: &GridWorld) -> u32 {
    if max_steps > 0 {
        max_steps
    } else {
        (4 * world.grid.len()).min(u32::MAX as usize) as u32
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
    /// The plan of a learner after `episodes` episodes from its greedy roll-out: the path,
    /// or the cells walked and why they are not one.
    pub fn from_rollout(rollout: Result<Vec<Cell>, (Vec<Cell>, String)>, episodes: u32) -> Self {
        match rollout {
            Ok(path) => Plan {
                path,
                success: true,
                episodes,
                failure: None,
            },
            Err((path, why)) => Plan {
                path,
                success: false,
                episodes,
                failure: Some(format!("{why} after {episodes} episodes")),
            },
        }
    }

    /// Path length in cells (seed Eq. 5).
    pub fn length(&self) -> f64 {
        path_length(&self.path)
    }

    pub fn turns(&self) -> u32 {
        path_turns(&self.path)
    }
}

/// What a planner knows at one step of a run among moving obstacles: on the grid (one
/// step a cell, `plan::dynamic`) or at execution level, where the robot's tracked pose is
/// mapped to a cell at each cell crossing (`exec`). The obstacles come as the one
/// [`Prediction`] of this step, in the prediction's units: cells and steps on the grid,
/// metres and seconds at execution level ([`Situation::cell`], [`Situation::step`] say
/// which).
#[derive(Clone, Copy)]
pub struct Situation<'a> {
    pub world: &'a GridWorld,
    /// The plan `learn` returned for this world.
    pub plan: &'a Plan,
    /// Decision number; 0 starts a new run (planners reset their online state there).
    pub t: u32,
    /// The robot's cell now.
    pub at: Cell,
    /// What every dynamic obstacle will do over the horizon (each planner applies its own
    /// detection range).
    pub prediction: &'a Prediction,
    /// The side of a cell in the prediction's length unit (1 on the grid).
    pub cell: f64,
    /// One grid step in the prediction's time unit (1 on the grid; at execution level the
    /// time the robot needs to cross a cell at its cruise speed).
    pub step: f64,
    /// How near an obstacle's disc the robot's centre may come, in the prediction's length
    /// unit (the robot's radius and a margin at execution level; 0 on the grid).
    pub reach: f64,
    /// Cells the robot is to keep out of (recovery's way around an obstacle it waited for
    /// too long, at execution level): routes go around them. Empty on the grid.
    pub avoid: &'a [Cell],
}

impl Situation<'_> {
    /// The cells an obstacle's disc (enlarged by [`Situation::reach`]) covers within
    /// `steps` grid steps from now, each with the earliest time, in steps.
    pub fn cells_within_steps(&self, steps: f64) -> Vec<(Cell, f64)> {
        self.prediction
            .cells_reached(self.cell, self.reach, steps * self.step)
            .into_iter()
            .map(|(c, t)| (c, t / self.step))
            .collect()
    }

    /// The cells obstacles occupy now.
    pub fn occupied_now(&self) -> Vec<Cell> {
        self.cells_within_steps(0.0)
            .into_iter()
            .map(|(c, _)| c)
            .collect()
    }

    /// Obstacle `k`'s cell now.
    pub fn obstacle_cell(&self, k: usize) -> Option<Cell> {
        self.prediction
            .obstacles()
            .get(k)
            .map(|o| predict::cells_within(o.p, 0.0, self.cell)[0])
    }

    /// Obstacle `k`'s velocity now, cells per step.
    pub fn obstacle_velocity(&self, k: usize) -> (f64, f64) {
        self.prediction.obstacles().get(k).map_or((0.0, 0.0), |o| {
            let f = self.step / self.cell;
            (o.v.x * f, o.v.y * f)
        })
    }
}

/// A planner kind's parameters, as its `[[planner]]` table holds them (serde, unknown
/// keys refused, every field defaulted), and how to build a fresh planner from them.
pub trait PlannerParams:
    serde::de::DeserializeOwned
    + serde::Serialize
    + Clone
    + std::fmt::Debug
    + PartialEq
    + Send
    + Sync
    + 'static
{
    /// A fresh planner for one run; `trace` asks it to record per-step traces.
    fn build(&self, trace: bool) -> Box<dyn Planner>;

    /// The valid range of each numeric key (see [`crate::ranges`]); none by default.
    fn ranges() -> &'static crate::ranges::RangeTable {
        &crate::ranges::RangeTable::EMPTY
    }
}

/// An online decision: where the robot goes from its cell.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// Move to this neighbouring cell.
    To(Cell),
    /// Stay in the cell for a step.
    Wait,
    /// The planner gives up (a hopeless run ends early, with this reason).
    Stuck(String),
}

/// A path planner. `learn` is the planning level of the paper; `react` is the online
/// decision among moving obstacles, one cell a step, after `learn`, on the grid and while
/// the robot drives.
pub trait Planner: Send {
    /// Learn on the static world. Deterministic given the RNG. Each finished episode is
    /// reported through `on_episode`; a `Break` from it stops learning early (a cancelled
    /// run: the plan is then whatever the planner has, and is not recorded).
    fn learn(
        &mut self,
        world: &GridWorld,
        rng: &mut Rng,
        on_episode: &mut dyn FnMut(Episode) -> ControlFlow<()>,
    ) -> Plan;

    /// The per-step trace of the learning episode that produced the plan, when the
    /// planner was built to record one (DMMTQL: modes and virtual targets).
    fn learning_trace(&self) -> Option<&[TraceStep]> {
        None
    }

    /// The cells this planner would drive from `from` to the goal with no dynamic obstacle
    /// in sight (`from` first), around the cells of `avoid`, after `learn`. The default is
    /// the plan from `from` when it is on the plan, else the cheapest way back onto it
    /// ([`rejoin::rejoin_avoiding`]); a planner with a learned table overrides it with the
    /// table's greedy roll-out.
    fn route_from(
        &self,
        world: &GridWorld,
        plan: &Plan,
        from: Cell,
        avoid: &[Cell],
    ) -> Option<Vec<Cell>> {
        rejoin::rejoin_avoiding(world, plan, from, avoid)
    }

    /// The next step from `situation.at`: a legal move, a wait, or giving up. When `note`
    /// is given, fill in its mode and whatever else the planner can tell.
    ///
    /// The default follows [`Planner::route_from`] and refuses only a move into a cell
    /// that an obstacle occupies now, waiting instead (docs/algorithms.md: the QL baseline in
    /// dynamic maps).
    fn react(
        &mut self,
        situation: &Situation<'_>,
        rng: &mut Rng,
        note: Option<&mut TraceStep>,
    ) -> Step {
        let _ = rng;
        let route = self.route_from(
            situation.world,
            situation.plan,
            situation.at,
            situation.avoid,
        );
        follow_route(situation, route.as_deref(), note)
    }
}

/// One step along `route` (which starts at `situation.at`), waiting while its next cell is
/// occupied now, or when there is no route.
pub fn follow_route(
    situation: &Situation<'_>,
    route: Option<&[Cell]>,
    note: Option<&mut TraceStep>,
) -> Step {
    let next = route.and_then(|r| r.get(1).copied());
    let (step, mode) = match next {
        Some(n) if situation.occupied_now().contains(&n) => (Step::Wait, Mode::Wait),
        Some(n) => (Step::To(n), Mode::Normal),
        None => (Step::Wait, Mode::Wait),
    };
    if let Some(note) = note {
        note.mode = mode;
    }
    step
}

/// Run `on_episode`-style callbacks that never stop learning (tests, benches).
pub fn keep_learning(_: Episode) -> ControlFlow<()> {
    ControlFlow::Continue(())
}
