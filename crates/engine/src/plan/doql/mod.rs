//! DOQL, distortion and optimization Q-learning: seed sec. 3.4 (ref. [51], whose text we
//! cannot read) with the collision cone of seed sec. 4.5 (Eq. 15-16). SEED: three modes;
//! normal is standard QL (highest Q); distortion, when a dynamic obstacle is detected,
//! lowers the Q-values of the states around it; optimization gets the robot out of the
//! local minima that the distortion creates. DOQL is an online method: it decides at every
//! cell, on the grid and while the robot drives (the seed's Table 12). Our reconstruction
//! (docs/algorithms.md, DOQL), each a field of [`DoqlParams`]:
//! - CHOICE normal: the greedy step of the table QL learned on the static map (the same
//!   route QL drives).
//! - CHOICE values ([`values`]): a move's value is the learned table's own, Q(s, a) scaled
//!   by the state's best value, wherever learning found a way to the goal through it
//!   (Q > 0); where the table is unlearned (Q <= 0, off the learned route) a completion
//!   from the learned route stands in: the discounted Eq. 5 length onto the route and on
//!   along it. Learned moves always rank above completed ones.
//! - CHOICE detection: an obstacle within `detect_radius` = 3 cells (Chebyshev).
//! - CHOICE distortion: an overlay never written into the table,
//!   `Q~ = Q^ - kappa * sum max(0, 1 - d/R)` over the cells the prediction says each
//!   detected obstacle reaches within `predict_steps` grid steps; R = 2, kappa = 2 (more
//!   than any difference of values in [0, 1]); the cells any obstacle reaches within one
//!   step are infeasible.
//! - CHOICE local minimum: the best move returns to one of the last 4 cells, or the cost to
//!   go along the learned route has not shrunk for 6 decisions. The robot stays in
//!   optimization mode until the cost to go is below what it was when the minimum was
//!   found (it is out of it), not only for the one decision.
//! - CHOICE optimization: PSO over the heading (20 particles, 30 iterations, w 0.7298,
//!   c1 = c2 = 1.49618); fitness = the cost to go of the cell the heading snaps to, along
//!   the learned route with the distorted cells blocked (so the way out of a pocket runs
//!   back along the learned route, not at the goal), + a penalty per obstacle whose
//!   collision cone holds the heading (gamma < mu, mu = asin(rho / d)) + a large penalty
//!   for an infeasible cell. After `max_optimization_steps` decisions in a row in this
//!   mode the run gives up.

mod optimize;
#[cfg(test)]
mod tests;
mod values;

pub use optimize::{Seen, in_collision_cone, snap};

use super::ql::{Ql, QlParams, table_route};
use super::qtable::QTable;
use super::rejoin::PlanField;
use super::trace::{Mode, TraceStep};
use super::{Episode, GridWorld, Plan, Planner, Situation, Step, follow_route};
use crate::Rng;
use crate::grid::{Cell, Move, Transitions};
use crate::optim::PsoParams;
use std::collections::VecDeque;
use std::f64::consts::PI;
use std::ops::ControlFlow;
use std::sync::Arc;
use values::Values;

/// DOQL parameters; the defaults are docs/algorithms.md's.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct DoqlParams {
    /// The QL that learns the normal-mode table on the static map (`[planner.ql]`).
    pub ql: QlParams,
    /// An obstacle is detected within this Chebyshev distance, cells. Default 3.
    pub detect_radius: i32,
    /// Radius R of the distortion around each predicted obstacle cell, cells. Default 2.
    pub distort_radius: f64,
    /// Depth kappa of the distortion, on values scaled to [0, 1]; 0 = no distortion.
    /// Default 2.
    pub kappa: f64,
    /// Grid steps of the prediction whose cells are distorted. Default 2.
    pub predict_steps: u32,
    /// A best move back into one of this many last cells is a local minimum. Default 4.
    pub revisit_window: usize,
    /// This many decisions without getting nearer the goal along the route is a local
    /// minimum. Default 6.
    pub stall_steps: u32,
    /// The optimizer of the optimization mode (`[planner.pso]`).
    pub pso: PsoParams,
    /// Collision-cone radius rho: obstacle radius enlarged by the robot's, cells. Default 1.
    pub cone_radius: f64,
    /// Fitness penalty per obstacle whose cone holds the heading, cells. Default pi.
    pub cone_penalty: f64,
    /// Fitness penalty for a heading that snaps to an infeasible cell. Default 1000.
    pub blocked_penalty: f64,
    /// Give up after this many optimization decisions in a row (a hopeless run ends with
    /// a reason instead of spinning). Default 200.
    pub max_optimization_steps: u32,
}

impl Default for DoqlParams {
    fn default() -> Self {
        DoqlParams {
            ql: QlParams::default(),
            detect_radius: 3,
            distort_radius: 2.0,
            kappa: 2.0,
            predict_steps: 2,
            revisit_window: 4,
            stall_steps: 6,
            pso: PsoParams::default(),
            cone_radius: 1.0,
            cone_penalty: PI,
            blocked_penalty: 1000.0,
            max_optimization_steps: 200,
        }
    }
}

impl crate::plan::PlannerParams for DoqlParams {
    fn build(&self, _trace: bool) -> Box<dyn Planner> {
        Box::new(Doql::new(self.clone()))
    }
    fn ranges() -> &'static crate::ranges::RangeTable {
        use crate::ranges::{KeyRange as K, RangeTable};
        const RANGES: RangeTable = RangeTable {
            keys: &[
                K::whole("detect_radius", 0, 1000, "cells"),
                K::real("distort_radius", 0.0, 1000.0, "cells"),
                K::real("kappa", 0.0, 1e6, "distortion depth"),
                K::whole("predict_steps", 0, 1000, "steps"),
                K::whole("revisit_window", 0, 1000, "cells"),
                K::whole("stall_steps", 0, 1_000_000, "decisions"),
                K::real("cone_radius", 0.0, 1000.0, "cells"),
                K::real("cone_penalty", 0.0, 1e9, "cells"),
                K::real("blocked_penalty", 0.0, 1e12, "fitness units"),
                K::whole("max_optimization_steps", 0, 1_000_000, "decisions"),
            ],
            tables: &[
                ("ql", &super::ql::QL_RANGES),
                ("pso", &crate::optim::pso::PSO_RANGES),
            ],
        };
        &RANGES
    }
}

/// The DOQL planner: the table learned by `learn`, the completion field, the online state.
#[derive(Debug, Clone, Default)]
pub struct Doql {
    pub params: DoqlParams,
    /// The normal-mode table, learned by `learn`. The distortion never writes into it;
    /// shared, so a decision borrows it without a copy of the whole table.
    pub table: Option<Arc<QTable>>,
    /// The cost to go along the learned route, for the completion and the stall count.
    field: Option<Arc<PlanField>>,
    /// The same around the cells the robot is to keep out of, for the last such set.
    avoid_field: Option<(Vec<Cell>, Arc<PlanField>)>,
    recent: VecDeque<Cell>,
    best_togo: f64,
    stall: u32,
    optimizing: u32,
    /// In optimization mode: the cost to go when the local minimum was found.
    escaping: Option<f64>,
}

/// A candidate move of one decision: the cell (the robot's own for a wait), its value on
/// the distorted overlay, whether it is feasible, whether it was distorted.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    cell: Cell,
    value: f64,
    feasible: bool,
    distorted: bool,
}

impl Doql {
    pub fn new(params: DoqlParams) -> Self {
        Doql {
            params,
            ..Doql::default()
        }
    }

    /// The completion field for this situation: the learned route's, or around the cells
    /// the robot is to keep out of (computed once per such set).
    fn field_for(&mut self, sit: &Situation<'_>) -> Option<Arc<PlanField>> {
        if sit.avoid.is_empty() {
            return self.field.clone();
        }
        match &self.avoid_field {
            Some((cells, f)) if cells == sit.avoid => Some(f.clone()),
            _ => {
                let f = Arc::new(PlanField::new(sit.world, sit.plan, sit.avoid, &[], sit.at)?);
                self.avoid_field = Some((sit.avoid.to_vec(), f.clone()));
                Some(f)
            }
        }
    }

    fn reset_online(&mut self) {
        self.recent.clear();
        self.best_togo = f64::INFINITY;
        self.stall = 0;
        self.optimizing = 0;
        self.escaping = None;
    }

    /// After a decision at `at` for `next`. Waiting for a moving obstacle is neither a
    /// visit nor a stall: waiting is how one lets it pass. In front of standing ones
    /// (`still`), waiting gets nowhere: a stall.
    fn remember(&mut self, at: Cell, next: Cell, togo: f64, still: bool) {
        if next == at {
            if still {
                self.stall += 1;
            }
            return;
        }
        if self.recent.back() != Some(&at) {
            self.recent.push_back(at);
        }
        while self.recent.len() > self.params.revisit_window {
            self.recent.pop_front();
        }
        if togo < self.best_togo - 1e-9 {
            self.best_togo = togo;
            self.stall = 0;
        } else {
            self.stall += 1;
        }
    }

    /// The distorted value of every move from `at` and of waiting (the last candidate).
    fn candidates(
        &self,
        values: &Values<'_>,
        at: Cell,
        hot: &[Cell],
        infeasible: &[Cell],
        avoid: &[Cell],
    ) -> Vec<Candidate> {
        let p = &self.params;
        let world = values.world();
        let s = world.grid.index(at);
        let distortion = |c: Cell| -> f64 {
            if p.distort_radius <= 0.0 {
                return 0.0;
            }
            hot.iter()
                .map(|h| (1.0 - c.dist(*h) / p.distort_radius).max(0.0))
                .sum()
        };
        Move::ALL
            .iter()
            .filter_map(|m| {
                let n = world.transitions.get(s, m.index());
                (n != Transitions::BLOCKED).then(|| world.grid.cell(n as usize))
            })
            .chain(std::iter::once(at))
            .map(|c| {
                let w = distortion(c);
                Candidate {
                    cell: c,
                    value: values.of(at, c) - p.kappa * w,
                    feasible: !infeasible.contains(&c) && (c == at || !avoid.contains(&c)),
                    distorted: w > 0.0,
                }
            })
            .collect()
    }
}

impl Planner for Doql {
    fn learn(
        &mut self,
        world: &GridWorld,
        rng: &mut Rng,
        on_episode: &mut dyn FnMut(Episode) -> ControlFlow<()>,
    ) -> Plan {
        let mut ql = Ql::new(self.params.ql.clone());
        let plan = ql.learn(world, rng, on_episode);
        self.table = ql.table.take().map(Arc::new);
        self.field = PlanField::new(world, &plan, &[], &[], world.start).map(Arc::new);
        self.avoid_field = None;
        self.reset_online();
        plan
    }

    fn route_from(
        &self,
        world: &GridWorld,
        plan: &Plan,
        from: Cell,
        avoid: &[Cell],
    ) -> Option<Vec<Cell>> {
        table_route(
            self.table.as_deref(),
            &self.params.ql,
            world,
            plan,
            from,
            avoid,
        )
    }

    fn react(&mut self, sit: &Situation<'_>, rng: &mut Rng, note: Option<&mut TraceStep>) -> Step {
        if sit.t == 0 {
            self.reset_online();
        }
        let (world, at) = (sit.world, sit.at);
        let route = self.route_from(world, sit.plan, at, sit.avoid);
        let (Some(table), Some(field)) = (self.table.clone(), self.field_for(sit)) else {
            return follow_route(sit, route.as_deref(), note);
        };
        if at == world.goal {
            return Step::Wait;
        }
        let p = self.params.clone();
        let values = Values::new(&table, &field, world, p.ql.gamma);
        // Normal mode: standard QL, the table's greedy move (its own value where it learned
        // one, the completion where not), refused only into a cell occupied now.
        let table_next = values.greedy(at).unwrap_or(at);
        let table_step = if table_next == at || sit.occupied_now().contains(&table_next) {
            Step::Wait
        } else {
            Step::To(table_next)
        };
        let _ = route;
        let togo_here = field.cost_at(world, at);
        if let Some(t0) = self.escaping
            && togo_here < t0 - 1e-9
        {
            self.escaping = None;
        }
        let detected: Vec<usize> = (0..sit.prediction.obstacles().len())
            .filter(|&k| {
                sit.obstacle_cell(k)
                    .is_some_and(|c| c.chebyshev(at) <= p.detect_radius)
            })
            .collect();
        // No obstacle in range: normal mode (seed sec. 3.4), whatever trap the AMR
        // escaped before; an escape lasts only while there is an obstacle to escape.
        if detected.is_empty() {
            self.optimizing = 0;
            self.escaping = None;
            if let Some(n) = note {
                n.mode = if table_next == at {
                    Mode::Wait
                } else {
                    Mode::Normal
                };
                n.table_step = Some(table_next);
            }
            self.remember(at, table_next, field.cost_at(world, table_next), false);
            return table_step;
        }
        // Distortion mode: the cells any obstacle reaches within a step are infeasible;
        // the values around the cells the detected ones reach within `predict_steps` drop.
        let infeasible: Vec<Cell> = sit
            .cells_within_steps(1.0)
            .into_iter()
            .map(|(c, _)| c)
            .collect();
        let hot = detected_cells(sit, &detected, f64::from(p.predict_steps));
        let cands = self.candidates(&values, at, &hot, &infeasible, sit.avoid);
        let best = cands
            .iter()
            .filter(|c| c.feasible)
            .fold(None::<&Candidate>, |b, c| match b {
                Some(b) if b.value >= c.value => Some(b),
                _ => Some(c),
            });
        let trapped = self.escaping.is_some()
            || match best {
                None => true,
                Some(b) => {
                    (b.cell != at && self.recent.contains(&b.cell)) || self.stall >= p.stall_steps
                }
            };
        if trapped && self.escaping.is_none() {
            self.escaping = Some(togo_here);
        }
        let distorted: Vec<Cell> = cands
            .iter()
            .filter(|c| c.distorted || !c.feasible)
            .map(|c| c.cell)
            .collect();
        let (step, mode, optimisation) = if trapped {
            self.optimizing += 1;
            if self.optimizing > p.max_optimization_steps {
                if let Some(n) = note {
                    n.mode = Mode::Optimization;
                }
                return Step::Stuck(format!(
                    "DOQL stayed in optimization mode for {} decisions without getting out",
                    p.max_optimization_steps
                ));
            }
            let mut blocked = hot.clone();
            blocked.extend(&infeasible);
            blocked.extend(sit.avoid);
            let seen: Vec<optimize::Seen> = detected
                .iter()
                .filter_map(|&k| {
                    Some(optimize::Seen {
                        cell: sit.obstacle_cell(k)?,
                        velocity: sit.obstacle_velocity(k),
                    })
                })
                .collect();
            let found = optimize::optimize(&p, world, sit.plan, at, &seen, &blocked, rng);
            let (step, mode) = match found.chosen {
                Some(c) => (Step::To(c), Mode::Optimization),
                None => (Step::Wait, Mode::Wait),
            };
            (step, mode, Some(found.note))
        } else {
            self.optimizing = 0;
            self.escaping = None;
            let b = best.expect("not trapped means a best move");
            if b.cell == at {
                (Step::Wait, Mode::Wait, None)
            } else {
                (Step::To(b.cell), Mode::Distortion, None)
            }
        };
        if let Some(n) = note {
            n.mode = mode;
            n.distorted = distorted;
            n.optimisation = optimisation;
            n.table_step = Some(table_next);
        }
        let next = match step {
            Step::To(c) => c,
            _ => at,
        };
        // Every obstacle in range stands still (under a tenth of a cell a step).
        let still = detected.iter().all(|&k| {
            let (vx, vy) = sit.obstacle_velocity(k);
            vx.hypot(vy) < 0.1
        });
        self.remember(at, next, field.cost_at(world, next), still);
        step
    }
}

/// The cells the detected obstacles reach within `steps` grid steps (each once).
fn detected_cells(sit: &Situation<'_>, detected: &[usize], steps: f64) -> Vec<Cell> {
    let mut out: Vec<Cell> = Vec::new();
    let n = (steps * sit.step / sit.prediction.step_s()).ceil().max(0.0) as u32;
    for &k in detected {
        let r = sit.prediction.obstacles()[k].radius + sit.reach;
        for i in 0..=n {
            let t = (f64::from(i) * sit.prediction.step_s()).min(steps * sit.step);
            for q in sit.prediction.positions(k, t) {
                for c in crate::predict::cells_within(q, r, sit.cell) {
                    if !out.contains(&c) {
                        out.push(c);
                    }
                }
            }
        }
    }
    out
}
