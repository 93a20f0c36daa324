//! Plain Q-learning, seed sec. 3.2: update rule Eq. 1, reward Eq. 4, greedy action choice
//! (Fig. 3). The choices the seed leaves open follow ../docs/algorithms.md (QL):
//! random tie-breaking, optional epsilon-greedy, a move into an obstacle or off the map is
//! rewarded -1 and ends the episode, the target is terminal, early stop once the greedy
//! roll-out reaches the target unchanged for `stable_episodes` episodes.
//!
//! ```
//! use amrlab_engine::grid::{Cell, Grid};
//! use amrlab_engine::plan::{GridWorld, Planner, ql::{Ql, QlParams}};
//! use rand::SeedableRng;
//! let world = GridWorld::new(Grid::from_ascii(&["....", ".##.", "...."]), Cell::new(0, 1), Cell::new(3, 1));
//! let plan = Ql::new(QlParams::default()).learn(&world, &mut amrlab_engine::Rng::seed_from_u64(1), &mut amrlab_engine::plan::keep_learning);
//! assert!(plan.success);
//! assert_eq!(plan.path.last(), Some(&Cell::new(3, 1)));
//! ```

use super::qtable::QTable;
use super::{Episode, GridWorld, Plan, Planner};
use crate::Rng;
use crate::grid::{Cell, Transitions};
use crate::ranges::{KeyRange, RangeTable};
use rand::RngExt;
use std::ops::ControlFlow;

/// QL parameters; the defaults are docs/algorithms.md's (QL).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct QlParams {
    /// Learning rate alpha of Eq. 1.
    pub alpha: f64,
    /// Discount factor gamma of Eq. 1.
    pub gamma: f64,
    /// Probability of a uniformly random action (0 = the seed's pure greedy flowchart).
    pub epsilon: f64,
    /// Episode limit.
    pub max_episodes: u32,
    /// Step budget of one episode; 0 means 4 * width * height.
    pub max_steps: u32,
    /// Stop once the greedy roll-out reaches the target unchanged for this many episodes.
    pub stable_episodes: u32,
}

impl Default for QlParams {
    fn default() -> Self {
        QlParams {
            alpha: 0.1,
            gamma: 0.9,
            epsilon: 0.0,
            max_episodes: 2000,
            max_steps: 0,
            stable_episodes: 20,
        }
    }
}

impl super::PlannerParams for QlParams {
    fn build(&self, _trace: bool) -> Box<dyn Planner> {
        Box::new(Ql::new(self.clone()))
    }
    fn ranges() -> &'static RangeTable {
        &QL_RANGES
    }
}

/// The ranges of the keys every Q-learner shares (QL, DMMTQL, DOQL's table).
pub(crate) mod shared_ranges {
    use crate::ranges::KeyRange;
    pub const ALPHA: KeyRange = KeyRange::above("alpha", 0.0, 1.0, "Eq. 1 learning rate");
    pub const GAMMA: KeyRange = KeyRange::real("gamma", 0.0, 1.0, "Eq. 1 discount");
    pub const MAX_EPISODES: KeyRange = KeyRange::whole("max_episodes", 1, 1_000_000, "episodes");
    pub const MAX_STEPS: KeyRange =
        KeyRange::whole("max_steps", 0, 100_000_000, "steps; 0 = 4 x cells");
    pub const STABLE_EPISODES: KeyRange =
        KeyRange::whole("stable_episodes", 1, 1_000_000, "episodes");
}

/// The valid range of each QL key (see [`crate::ranges`]).
pub(crate) const QL_RANGES: RangeTable = {
    use shared_ranges::*;
    RangeTable {
        keys: &[
            ALPHA,
            GAMMA,
            KeyRange::real("epsilon", 0.0, 1.0, "probability"),
            MAX_EPISODES,
            MAX_STEPS,
            STABLE_EPISODES,
        ],
        tables: &[],
    }
};

impl QlParams {
    pub fn step_budget(&self, world: &GridWorld) -> u32 {
        super::step_budget(self.max_steps, world)
    }
}

/// Eq. 4 rewards.
pub const REWARD_TARGET: f64 = 1.0;
pub const REWARD_OBSTACLE: f64 = -1.0;

#[derive(Debug, Clone)]
pub struct Ql {
    pub params: QlParams,
    /// The learned table, kept after `learn` (DOQL's normal mode reads it).
    pub table: Option<QTable>,
    /// An initial table to learn from (FPA-initialised QL), used once by `learn`.
    pub initial: Option<QTable>,
}

impl Ql {
    pub fn new(params: QlParams) -> Self {
        Ql {
            params,
            table: None,
            initial: None,
        }
    }
}

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EpisodeEnd {
    Target,
    Obstacle,
    Budget,
}

/// One Q-learning episode from `start` (Eq. 1 and 4). Returns the steps taken and how it
/// ended. This is the hot loop: flat table, flat transitions, no allocation.
pub fn run_episode(
    q: &mut QTable,
    tr: &Transitions,
    start: usize,
    goal: usize,
    p: &QlParams,
    budget: u32,
    rng: &mut Rng,
) -> (u32, EpisodeEnd) {
    let mut s = start;
    for step in 1..=budget {
        let a = if p.epsilon > 0.0 && rng.random::<f64>() < p.epsilon {
            rng.random_range(0..8)
        } else {
            q.argmax_random(s, rng)
        };
        let next = tr.get(s, a);
        let old = q.get(s, a);
        if next == Transitions::BLOCKED {
            q.set(s, a, old + p.alpha * (REWARD_OBSTACLE - old));
            return (step, EpisodeEnd::Obstacle);
        }
        let s2 = next as usize;
        if s2 == goal {
            q.set(s, a, old + p.alpha * (REWARD_TARGET - old));
            return (step, EpisodeEnd::Target);
        }
        q.set(s, a, old + p.alpha * (p.gamma * q.max(s2) - old));
        s = s2;
    }
    (budget, EpisodeEnd::Budget)
}

/// The greedy roll-out of a table from the start (ties to the fixed move order).
/// `Err` carries the cells walked and why it is not a path.
pub fn greedy_rollout(
    q: &QTable,
    world: &GridWorld,
    budget: u32,
) -> Result<Vec<Cell>, (Vec<Cell>, String)> {
    greedy_from(q, world, world.start, budget)
}

/// [`greedy_rollout`] from any cell.
pub fn greedy_from(
    q: &QTable,
    world: &GridWorld,
    from: Cell,
    budget: u32,
) -> Result<Vec<Cell>, (Vec<Cell>, String)> {
    let n = world.grid.len();
    let mut seen = vec![false; n];
    let goal = world.goal_index();
    let mut s = world.grid.index(from);
    let mut path = vec![from];
    seen[s] = true;
    for _ in 0..budget {
        if s == goal {
            return Ok(path);
        }
        let a = q.argmax_first(s);
        let next = world.transitions.get(s, a);
        if next == Transitions::BLOCKED {
            return Err((path, "the greedy policy walks into an obstacle".into()));
        }
        s = next as usize;
        path.push(world.grid.cell(s));
        if seen[s] {
            return Err((path, "the greedy policy loops".into()));
        }
        seen[s] = true;
    }
    if s == goal {
        Ok(path)
    } else {
        Err((path, "the greedy policy exceeds the step budget".into()))
    }
}

impl Planner for Ql {
    fn learn(
        &mut self,
        world: &GridWorld,
        rng: &mut Rng,
        on_episode: &mut dyn FnMut(Episode) -> ControlFlow<()>,
    ) -> Plan {
        let p = &self.params;
        let budget = p.step_budget(world);
        let mut q = self
            .initial
            .take()
            .unwrap_or_else(|| QTable::new(world.grid.len()));
        let (start, goal) = (world.start_index(), world.goal_index());
        let mut last: Option<Vec<Cell>> = None;
        let mut stable = 0u32;
        let mut episodes = 0;
        for n in 1..=p.max_episodes {
            let (steps, end) = run_episode(&mut q, &world.transitions, start, goal, p, budget, rng);
            episodes = n;
            let flow = on_episode(Episode {
                n,
                steps,
                reached: end == EpisodeEnd::Target,
            });
            if flow.is_break() {
                break;
            }
            match greedy_rollout(&q, world, budget) {
                Ok(path) => {
                    if last.as_ref() == Some(&path) {
                        stable += 1;
                    } else {
                        stable = 0;
                        last = Some(path);
                    }
                    if stable >= p.stable_episodes {
                        break;
                    }
                }
                Err(_) => {
                    stable = 0;
                    last = None;
                }
            }
        }
        let plan = Plan::from_rollout(greedy_rollout(&q, world, budget), episodes);
        self.table = Some(q);
        plan
    }

    /// The table's greedy roll-out from `from` (QL follows its learned table greedily),
    /// or the way back onto the plan where the table gives none.
    fn route_from(
        &self,
        world: &GridWorld,
        plan: &Plan,
        from: Cell,
        avoid: &[Cell],
    ) -> Option<Vec<Cell>> {
        table_route(self.table.as_ref(), &self.params, world, plan, from, avoid)
    }
}

/// The route of a planner with a learned table: its greedy roll-out from `from` when it
/// reaches the goal loop-free and clear of `avoid`, else
/// [`super::rejoin::rejoin_avoiding`].
pub fn table_route(
    table: Option<&QTable>,
    params: &QlParams,
    world: &GridWorld,
    plan: &Plan,
    from: Cell,
    avoid: &[Cell],
) -> Option<Vec<Cell>> {
    table
        .and_then(|q| greedy_from(q, world, from, params.step_budget(world)).ok())
        .filter(|r| r.iter().skip(1).all(|c| !avoid.contains(c)))
        .or_else(|| super::rejoin::rejoin_avoiding(world, plan, from, avoid))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;
    use rand::SeedableRng;

    fn world(rows: &[&str], s: (i32, i32), g: (i32, i32)) -> GridWorld {
        GridWorld::new(
            Grid::from_ascii(rows),
            Cell::new(s.0, s.1),
            Cell::new(g.0, g.1),
        )
    }

    #[test]
    fn update_follows_eq1_and_eq4() {
        // A 1x3 corridor: from 0, E reaches 1; from 1, E reaches the goal 2.
        let w = world(&["..."], (0, 0), (2, 0));
        let mut q = QTable::new(3);
        q.set(1, 2, 0.5);
        let p = QlParams::default();
        let mut rng = Rng::seed_from_u64(0);
        // Make E the only best action in both states, so the episode is E, E.
        for s in 0..2 {
            for a in 0..8 {
                if a != 2 {
                    q.set(s, a, -0.5);
                }
            }
        }
        q.set(0, 2, 0.0);
        let (steps, end) = run_episode(&mut q, &w.transitions, 0, 2, &p, 10, &mut rng);
        assert_eq!((steps, end), (2, EpisodeEnd::Target));
        // Q(0,E) = 0 + 0.1 (0 + 0.9 * 0.5 - 0) = 0.045; Q(1,E) = 0.5 + 0.1 (1 - 0.5) = 0.55.
        assert!((q.get(0, 2) - 0.045).abs() < 1e-12);
        assert!((q.get(1, 2) - 0.55).abs() < 1e-12);
    }

    #[test]
    fn obstacle_is_terminal_minus_one() {
        let w = world(&[".#"], (0, 0), (0, 0));
        let mut q = QTable::new(2);
        for a in 0..8 {
            q.set(0, a, if a == 2 { 0.0 } else { -1.0 });
        }
        let mut rng = Rng::seed_from_u64(0);
        let (steps, end) = run_episode(
            &mut q,
            &w.transitions,
            0,
            1,
            &QlParams::default(),
            10,
            &mut rng,
        );
        assert_eq!((steps, end), (1, EpisodeEnd::Obstacle));
        assert!((q.get(0, 2) + 0.1).abs() < 1e-12);
    }

    #[test]
    fn learns_around_a_wall_and_is_deterministic() {
        let rows = [
            "..........",
            "....#.....",
            "....#.....",
            "....#.....",
            "..........",
        ];
        let w = world(&rows, (1, 2), (8, 2));
        let run = |seed| {
            Ql::new(QlParams::default()).learn(
                &w,
                &mut Rng::seed_from_u64(seed),
                &mut crate::plan::keep_learning,
            )
        };
        let a = run(3);
        assert!(a.success, "{:?}", a.failure);
        assert_eq!(a, run(3));
        assert!(a.length() >= 8.0);
        assert!(a.path.iter().all(|c| w.grid.is_free(*c)));
    }

    #[test]
    fn episodes_are_reported() {
        let w = world(&["....."], (0, 0), (4, 0));
        let mut n = 0;
        let plan = Ql::new(QlParams::default()).learn(&w, &mut Rng::seed_from_u64(1), &mut |e| {
            n += 1;
            assert_eq!(e.n, n);
            ControlFlow::Continue(())
        });
        assert_eq!(plan.episodes, n);
    }
}
