//! DMMTQL, distance metric and moving target Q-learning: seed sec. 3.3 (ref. [50], whose
//! text we cannot read). DMMTQL is Q-learning: its plan is the greedy roll-out of the
//! table it learned (seed Fig. 3), and the seed's three parts speed the learning up
//! (docs/algorithms.md, DMMTQL; every CHOICE is a field of [`DmmtqlParams`]):
//! - the update is Eq. 1 with the Eq. 4 rewards and the move's length tau (1 or sqrt 2)
//!   as an SMDP duration, Q += alpha [gamma^tau (r + max Q(s')) - Q], so a route's
//!   learned value is gamma^(its Eq. 5 length) (`learner.rs`);
//! - exploring: the distance metric is the table's prior, Q0(s,a) = gamma^tau
//!   gamma^octile(s', goal) (the same learning as potential-based shaping); the behaviour
//!   policy maximises the modified Q-function Q' = Q gamma^(beta N(s')), N the visits in
//!   the episode, with the penalty in the update too, ties by the metric, then at random;
//!   prioritized sweeping carries what is learned back to the moves into a state
//!   (`sweep.rs`);
//! - on the route: the table restarts from zero with the best route replayed; the prior
//!   aims at the virtual target, a point of the best route in sight that moves along as
//!   the robot advances (`route.rs`, `sight.rs`); each successful episode is replayed;
//! - stopping: the roll-out unchanged for `stable_episodes` episodes.
//!
//! ```
//! use amrlab_engine::grid::{Cell, Grid};
//! use amrlab_engine::plan::{GridWorld, Planner, dmmtql::{Dmmtql, DmmtqlParams}};
//! use rand::SeedableRng;
//! let g = Grid::from_ascii(&[".......", "...#...", "...#...", "......."]);
//! let world = GridWorld::new(g, Cell::new(0, 2), Cell::new(6, 2));
//! let plan = Dmmtql::new(DmmtqlParams::default()).learn(&world, &mut amrlab_engine::Rng::seed_from_u64(1), &mut amrlab_engine::plan::keep_learning);
//! assert!(plan.success);
//! assert!(plan.length() < 7.9);
//! ```

mod learner;
mod queue;
mod route;
mod sight;
mod sweep;

pub use sight::line_of_sight;

use super::trace::TraceStep;
use super::{Episode, GridWorld, Plan, Planner};
use crate::Rng;
use crate::grid::{Cell, path_length};
use learner::{Learner, Phase};
use route::Route;
use std::ops::ControlFlow;

/// DMMTQL parameters; the defaults are docs/algorithms.md's.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct DmmtqlParams {
    /// Learning rate alpha of Eq. 1 (0 = the table never learns). Default 1.
    pub alpha: f64,
    /// Discount factor gamma of Eq. 1, per cell of length. Default 0.9.
    pub gamma: f64,
    /// Visit penalty beta of the modified Q-function, in cells of length per earlier
    /// visit of s' in the episode. Default 0.2.
    pub beta: f64,
    /// Start the table from the distance metric's potential and break ties by it. Default
    /// true; false starts from the seed's zero table with random ties.
    pub distance_metric: bool,
    /// Aim the metric at a virtual target on the best route from the second episode on.
    /// Default true; false aims at the goal in every episode.
    pub virtual_target: bool,
    /// Longest line of sight to a virtual target, cells (Chebyshev); 0 = unlimited.
    /// Default 32.
    pub sight_cells: u32,
    /// Episode limit. Default 200.
    pub max_episodes: u32,
    /// Stop when the greedy roll-out reaches the goal unchanged for this many episodes.
    /// Default 2.
    pub stable_episodes: u32,
    /// Step budget of one episode; 0 means 4 * width * height. Default 0.
    pub max_steps: u32,
    /// Episodes against the goal's potential before the virtual target takes over.
    pub explore_episodes: u32,
    /// Stop exploring after this many episodes without a shorter path.
    pub explore_patience: u32,
    /// Planning updates (prioritized sweeping) per real step while exploring.
    pub planning_updates: u32,
}

impl Default for DmmtqlParams {
    fn default() -> Self {
        DmmtqlParams {
            alpha: 1.0,
            gamma: 0.9,
            beta: 0.2,
            distance_metric: true,
            virtual_target: true,
            sight_cells: 32,
            max_episodes: 200,
            stable_episodes: 2,
            max_steps: 0,
            explore_episodes: 20,
            explore_patience: 5,
            planning_updates: 10,
        }
    }
}

impl DmmtqlParams {
    pub fn step_budget(&self, world: &GridWorld) -> u32 {
        crate::plan::step_budget(self.max_steps, world)
    }
}

#[derive(Debug, Clone, Default)]
pub struct Dmmtql {
    pub params: DmmtqlParams,
    /// The learned table, kept after `learn`.
    pub table: Option<crate::plan::qtable::QTable>,
    /// Record a trace of every episode during `learn` (costs allocation; off by default).
    pub record_trace: bool,
    /// One trace per episode of the last `learn`, when `record_trace`.
    pub traces: Vec<Vec<TraceStep>>,
    /// 0-based episode after which the roll-out was final (the last episode run).
    pub best_episode: Option<usize>,
}

impl super::PlannerParams for DmmtqlParams {
    fn build(&self, trace: bool) -> Box<dyn Planner> {
        let d = Dmmtql::new(self.clone());
        Box::new(if trace { d.with_trace() } else { d })
    }
    fn ranges() -> &'static crate::ranges::RangeTable {
        use super::ql::shared_ranges::*;
        use crate::ranges::{KeyRange, RangeTable};
        const RANGES: RangeTable = RangeTable {
            keys: &[
                KeyRange::real("alpha", 0.0, 1.0, "Eq. 1 learning rate; 0 = never learns"),
                GAMMA,
                KeyRange::real("beta", 0.0, 1000.0, "cells of length per visit"),
                KeyRange::whole("sight_cells", 0, 100_000, "cells; 0 = unlimited"),
                MAX_EPISODES,
                STABLE_EPISODES,
                MAX_STEPS,
                KeyRange::whole("explore_episodes", 0, 1_000_000, "episodes"),
                KeyRange::whole("explore_patience", 0, 1_000_000, "episodes"),
                KeyRange::whole("planning_updates", 0, 10_000, "updates per step"),
            ],
            tables: &[],
        };
        &RANGES
    }
}

impl Dmmtql {
    pub fn new(params: DmmtqlParams) -> Self {
        Dmmtql {
            params,
            ..Dmmtql::default()
        }
    }

    /// The same planner, recording traces.
    pub fn with_trace(mut self) -> Self {
        self.record_trace = true;
        self
    }

    /// The trace of the last episode (the one the plan's table comes from), when traces
    /// were recorded.
    pub fn best_trace(&self) -> Option<&[TraceStep]> {
        self.traces.get(self.best_episode?).map(Vec::as_slice)
    }
}

impl Planner for Dmmtql {
    fn learning_trace(&self) -> Option<&[TraceStep]> {
        self.best_trace()
    }

    fn learn(
        &mut self,
        world: &GridWorld,
        rng: &mut Rng,
        on_episode: &mut dyn FnMut(Episode) -> ControlFlow<()>,
    ) -> Plan {
        self.traces.clear();
        self.best_episode = None;
        let p = self.params.clone();
        let mut l = Learner::new(&p, world);
        let mut route = Route::new(&world.grid, p.sight_cells);
        let use_route = p.virtual_target && p.distance_metric;
        // The shortest path walked or rolled out so far, and its length.
        let mut best: Option<(f64, Vec<Cell>)> = None;
        let mut since_better = 0u32;
        let mut last: Option<Vec<Cell>> = None;
        let mut stable = 0u32;
        let mut episodes = 0;
        let mut outcome: Result<Vec<Cell>, (Vec<Cell>, String)> =
            Err((vec![world.start], "no episode ran".into()));
        for n in 1..=p.max_episodes {
            if l.phase == Phase::Explore {
                let done = n > p.explore_episodes || since_better >= p.explore_patience;
                match &best {
                    None if since_better >= p.explore_patience => {
                        outcome = Err((vec![world.start], "no episode reached the target".into()));
                        break;
                    }
                    Some((_, path)) if use_route && done => {
                        l.enter_route_phase();
                        l.replay(path);
                        route.set(path, &world.grid);
                    }
                    _ => {}
                }
            }
            let on_route = l.phase == Phase::Route;
            let mut trace = Vec::new();
            let res = l.episode(
                on_route.then_some(&mut route),
                rng,
                self.record_trace.then_some(&mut trace),
            );
            if self.record_trace {
                self.traces.push(trace);
            }
            episodes = n;
            self.best_episode = Some(n as usize - 1);
            let flow = on_episode(Episode {
                n,
                steps: res.steps,
                reached: res.reached,
            });
            if flow.is_break() {
                break;
            }
            since_better += 1;
            let mut improve = |path: &[Cell], route: &mut Route| {
                let len = path_length(path);
                if best.as_ref().is_none_or(|(b, _)| len < b - 1e-9) {
                    best = Some((len, path.to_vec()));
                    if on_route {
                        route.set(path, &world.grid);
                    }
                    true
                } else {
                    false
                }
            };
            if res.reached {
                if on_route {
                    l.replay(&res.path);
                }
                if improve(&res.path, &mut route) {
                    since_better = 0;
                }
            }
            if use_route && !on_route {
                // Exploring: the plan is read off the table learned on the route.
                continue;
            }
            outcome = l.rollout();
            match &outcome {
                Ok(path) => {
                    improve(path, &mut route);
                    if last.as_ref() == Some(path) {
                        stable += 1;
                    } else {
                        stable = 0;
                        last = Some(path.clone());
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
        self.table = Some(l.q);
        Plan::from_rollout(outcome, episodes)
    }
}

#[cfg(test)]
mod tests;
