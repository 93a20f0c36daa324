//! DOQL, distortion and optimization Q-learning: seed sec. 3.4 (ref. [51], whose text we
//! cannot read) with the collision cone of seed sec. 4.5 (Eq. 15-16). SEED: three modes;
//! normal is standard QL (highest Q); distortion, when a dynamic obstacle is detected,
//! lowers the Q-values of the states around it; optimization gets the robot out of the
//! local minima that the distortion creates. DOQL is an online method: it decides at every
//! cell, on the grid and while the robot drives (the seed's Table 12). Our reconstruction
//! (docs/algorithms.md, DOQL), each a field of [`DoqlParams`]:
//! - CHOICE normal: the greedy roll-out of the table QL learned on the static map.
//! - CHOICE values: a move's value is the discounted return of the learned route,
//!   `Q^(s, s') = gamma^(|s s'| + togo(s'))`, with `togo` the Eq. 5 length from s' along
//!   the cheapest way onto the learned route and on along it ([`PlanField`]). This is what
//!   the QL table converges to on the route (reward 1 at the target only), completed off
//!   it, where the table is unlearned (zeros) and a distortion would otherwise push the
//!   robot toward cells whose values mean nothing. Waiting is a move of value
//!   `gamma^(1 + togo(s))`.
//! - CHOICE detection: an obstacle within `detect_radius` = 3 cells (Chebyshev).
//! - CHOICE distortion: an overlay never written into the table,
//!   `Q~ = Q^ - kappa * sum max(0, 1 - d/R)` over each detected obstacle's cell and its
//!   next `predict_steps` cells predicted from its velocity; R = 2, kappa = 2 (more than
//!   any difference of values in (0, 1]); an obstacle's cell now and its next cell are
//!   infeasible.
//! - CHOICE local minimum: the best move returns to one of the last 4 cells, or `togo` has
//!   not shrunk for 6 decisions.
//! - CHOICE optimization: PSO over the heading (20 particles, 30 iterations, w 0.7298,
//!   c1 = c2 = 1.49618); fitness = `togo` of the cell the heading snaps to, recomputed
//!   with the distorted cells blocked (so the way out of a pocket runs back along the
//!   learned route, not at the goal), + a penalty per obstacle whose collision cone holds
//!   the heading (gamma < mu, mu = asin(rho / d)) + a large penalty for an infeasible cell.
//!   After `max_optimization_steps` decisions in a row in this mode the run gives up.

mod optimize;
#[cfg(test)]
mod tests;

pub use optimize::{in_collision_cone, snap};

use super::dynamic::SeenObstacle;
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

/// DOQL parameters; the defaults are docs/algorithms.md's.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct DoqlParams {
    /// The QL that learns the normal-mode table on the static map (`[planner.ql]`).
    pub ql: QlParams,
    /// An obstacle is detected within this Chebyshev distance, cells. Default 3.
    pub detect_radius: i32,
    /// Radius R of the distortion around each obstacle cell, cells. Default 2.
    pub distort_radius: f64,
    /// Depth kappa of the distortion. Default 2.
    pub kappa: f64,
    /// Steps of the obstacle's velocity to predict its next cells. Default 2.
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
    /// In distortion mode, a move turning by angle theta from the last move costs
    /// `turn_cost * (1 - cos theta)` cells more (a reversal twice this). Default 1.
    pub turn_cost: f64,
    /// At execution level, a move the collision cone predicts to meet a patrol within this
    /// is infeasible, within twice this distorted, s. Default 1.
    pub hazard_s: f64,
    /// Judge a move's hazard along the route the robot drives after it (the move, then
    /// the table's route on from its cell); false = straight toward the cell and on past
    /// it. Default true.
    pub hazard_along_route: bool,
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
            turn_cost: 1.0,
            hazard_s: 1.0,
            hazard_along_route: true,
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
                K::real("turn_cost", 0.0, 1000.0, "cells"),
                K::real("hazard_s", 0.0, 3600.0, "s"),
            ],
            tables: &[
                ("ql", &super::ql::QL_RANGES),
                ("pso", &crate::optim::pso::PSO_RANGES),
            ],
        };
        &RANGES
    }
}

/// The DOQL planner: the table learned by `learn`, the route values, the online state.
#[derive(Debug, Clone, Default)]
pub struct Doql {
    pub params: DoqlParams,
    /// The normal-mode table, learned by `learn`. The distortion never writes into it.
    pub table: Option<QTable>,
    /// `togo` along the learned route, for the values.
    field: Option<Arc<PlanField>>,
    /// The same around the cells the robot gave up on, for the last such set.
    avoid_field: Option<(Vec<Cell>, Arc<PlanField>)>,
    recent: VecDeque<Cell>,
    best_togo: f64,
    stall: u32,
    optimizing: u32,
    /// The direction of the last move, for the turn cost.
    last_move: Option<(i32, i32)>,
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

    /// The values' field for this situation: the learned route's, or around the cells the
    /// robot gave up on (computed once per such set).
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
        self.last_move = None;
    }

    /// After a decision at `at` for `next`. A wait for a moving obstacle is neither a
    /// visit nor a stall: waiting is how one lets it pass. In front of standing ones
    /// (`blocked_still`), waiting gets nowhere: a stall.
    fn remember(&mut self, at: Cell, next: Cell, togo: f64, blocked_still: bool) {
        if next == at {
            if blocked_still {
                self.stall += 1;
            }
            return;
        }
        self.last_move = Some((next.x - at.x, next.y - at.y));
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
        world: &GridWorld,
        field: &PlanField,
        at: Cell,
        hot: &[Cell],
        infeasible: &[Cell],
    ) -> Vec<Candidate> {
        let p = &self.params;
        let gamma = p.ql.gamma;
        let s = world.grid.index(at);
        let distortion = |c: Cell| -> f64 {
            hot.iter()
                .map(|h| (1.0 - c.dist(*h) / p.distort_radius).max(0.0))
                .sum()
        };
        // Turning away from the last move costs up to twice `turn_cost` cells (a reversal):
        // a dodge keeps to the side it took instead of swinging back and forth.
        let turn = |c: Cell| -> f64 {
            match self.last_move {
                Some((dx, dy)) if c != at => {
                    let (ex, ey) = (f64::from(c.x - at.x), f64::from(c.y - at.y));
                    let cos = (ex * f64::from(dx) + ey * f64::from(dy))
                        / (ex.hypot(ey) * f64::from(dx).hypot(f64::from(dy)));
                    p.turn_cost * (1.0 - cos)
                }
                _ => 0.0,
            }
        };
        let value = |c: Cell, step: f64| {
            let togo = field.cost_at(world, c);
            if togo.is_finite() {
                gamma.powf(step + togo + turn(c))
            } else {
                // No way onto the route from there: never better than a cell with one.
                -p.kappa * 16.0
            }
        };
        let out: Vec<Candidate> = Move::ALL
            .iter()
            .filter_map(|m| {
                let n = world.transitions.get(s, m.index());
                (n != Transitions::BLOCKED).then(|| {
                    let c = world.grid.cell(n as usize);
                    (c, m.cost())
                })
            })
            .chain(std::iter::once((at, 1.0)))
            .map(|(c, step)| {
                let w = distortion(c);
                Candidate {
                    cell: c,
                    value: value(c, step) - p.kappa * w,
                    feasible: !infeasible.contains(&c),
                    distorted: w > 0.0,
                }
            })
            .collect();
        out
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
        self.table = ql.table.take();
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
            self.table.as_ref(),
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
        let Some(field) = self.field_for(sit) else {
            let route = self.route_from(world, sit.plan, at, sit.avoid);
            return follow_route(sit, route.as_deref(), note);
        };
        if at == world.goal {
            return Step::Wait;
        }
        let p = self.params.clone();
        let detected: Vec<&SeenObstacle> = sit
            .seen
            .iter()
            .filter(|o| o.cell.chebyshev(at) <= p.detect_radius)
            .collect();
        // Every obstacle in range stands still (under a tenth of a cell a step).
        let still = !detected.is_empty()
            && detected
                .iter()
                .all(|o| o.velocity.0.hypot(o.velocity.1) < 0.1);
        // Normal mode: standard QL on the learned table. At execution level the collision
        // cone vouches for it while a patrol is near too: the distortion acts only when the
        // table's step (or its wait) is predicted to meet a patrol (CHOICE).
        let route = self.route_from(world, sit.plan, at, sit.avoid);
        let table_step = follow_route(sit, route.as_deref(), None);
        let table_next = match &table_step {
            Step::To(c) => *c,
            _ => at,
        };
        // What the hazard judges for a move to `c`: the table's route on from `c` (`on`,
        // starting at `c`) with `hazard_along_route`, else `c` alone (for `at`: staying).
        let along = |c: Cell| p.hazard_along_route && c != at;
        let drives = |c: Cell, on: Option<&[Cell]>| -> Vec<Cell> {
            match on {
                Some(r) if r.first() == Some(&c) => r.to_vec(),
                _ => vec![c],
            }
        };
        let vouched = sit.hazard.is_some_and(|h| {
            let on = route
                .as_deref()
                .and_then(|r| r.get(1..))
                .filter(|_| along(table_next));
            h(&drives(table_next, on)) >= 2.0 * p.hazard_s
        });
        if detected.is_empty() || vouched {
            self.optimizing = 0;
            if let Some(n) = note {
                n.mode = match (&table_step, detected.is_empty()) {
                    (Step::Wait, _) => Mode::Wait,
                    (_, true) => Mode::Normal,
                    (_, false) => Mode::Distortion,
                };
            }
            self.remember(at, table_next, field.cost_at(world, table_next), still);
            return table_step;
        }
        // Distortion mode: every obstacle's cell now and the next cell of each detected
        // one are infeasible; the values around the detected ones' predicted cells drop.
        let mut infeasible: Vec<Cell> = sit.seen.iter().map(|o| o.cell).collect();
        let mut hot: Vec<Cell> = Vec::new();
        for o in &detected {
            hot.push(o.cell);
            let ahead = o.predicted(p.predict_steps.max(1));
            infeasible.extend(ahead.first().copied());
            hot.extend(ahead);
        }
        let mut cands = self.candidates(world, &field, at, &hot, &infeasible);
        // At execution level the collision cone's prediction along the patrols' lines
        // says which moves (and whether waiting) would meet a patrol soon: those are
        // infeasible, and a little later still distorted (CHOICE).
        if let Some(hazard) = sit.hazard {
            let soon = p.hazard_s.max(1e-9);
            for c in &mut cands {
                let on = along(c.cell)
                    .then(|| self.route_from(world, sit.plan, c.cell, sit.avoid))
                    .flatten();
                let h = hazard(&drives(c.cell, on.as_deref()));
                // Standing is only safe if nothing comes for a while: a patrol does not
                // stop for the robot.
                let limit = if c.cell == at { 2.0 * soon } else { soon };
                if h < limit {
                    c.feasible = false;
                } else if h < 2.0 * soon {
                    c.value -= p.kappa * (2.0 * soon - h) / soon;
                    c.distorted = true;
                }
            }
        }
        let best = cands
            .iter()
            .filter(|c| c.feasible)
            .fold(None::<&Candidate>, |b, c| match b {
                Some(b) if b.value >= c.value => Some(b),
                _ => Some(c),
            });
        let trapped = match best {
            None => true,
            Some(b) => {
                (b.cell != at && self.recent.contains(&b.cell)) || self.stall >= p.stall_steps
            }
        };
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
            // Moves the cone predicts to meet a patrol soon are blocked here too.
            blocked.extend(cands.iter().filter(|c| !c.feasible).map(|c| c.cell));
            let found = optimize::optimize(&p, world, sit.plan, at, &detected, &blocked, rng);
            let step = match found.chosen {
                Some(c) => Step::To(c),
                None => Step::Wait,
            };
            let mode = if found.chosen.is_some() {
                Mode::Optimization
            } else {
                Mode::Wait
            };
            (step, mode, Some(found.note))
        } else {
            self.optimizing = 0;
            let b = best.expect("not trapped means a best move");
            let (step, mode) = if b.cell == at {
                (Step::Wait, Mode::Wait)
            } else {
                (Step::To(b.cell), Mode::Distortion)
            };
            (step, mode, None)
        };
        if let Some(n) = note {
            n.mode = mode;
            n.distorted = distorted;
            n.optimisation = optimisation;
        }
        let next = match step {
            Step::To(c) => c,
            _ => at,
        };
        self.remember(at, next, field.cost_at(world, next), still);
        step
    }
}
