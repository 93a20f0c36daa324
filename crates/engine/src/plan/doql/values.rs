//! DOQL's online values (see the module docs): the learned table's own values where it
//! learned a way to the goal, a completion from the learned route where it did not.
//!
//! A Q-learned table is not converged (alpha 0.1, learning stops once the greedy roll-out
//! is stable) and most of it is never visited, so its raw values are neither on one scale
//! across states nor defined off the learned route. A decision compares the moves of one
//! state, so each learned value is scaled by the state's best value: 1 for the table's own
//! greedy move, and a distortion depth `kappa` means the same in every state. Waiting one
//! step is worth gamma of the best (the return of the best move one step later). Where
//! learning never reached the goal (Q <= 0), the value is the discounted length of the way
//! onto the learned route and along it, below every learned value.

use super::super::GridWorld;
use super::super::qtable::QTable;
use super::super::rejoin::PlanField;
use crate::grid::{Cell, Move};

pub(super) struct Values<'a> {
    table: &'a QTable,
    field: &'a PlanField,
    world: &'a GridWorld,
    gamma: f64,
}

impl<'a> Values<'a> {
    pub fn new(table: &'a QTable, field: &'a PlanField, world: &'a GridWorld, gamma: f64) -> Self {
        Values {
            table,
            field,
            world,
            gamma,
        }
    }

    pub fn world(&self) -> &'a GridWorld {
        self.world
    }

    /// The completion: the discounted cost to go of cell `c` after `step` cells, in (0, 0.5).
    fn completion(&self, c: Cell, step: f64) -> f64 {
        let togo = self.field.cost_at(self.world, c);
        if togo.is_finite() {
            0.5 * self.gamma.powf(step + togo)
        } else {
            0.0
        }
    }

    /// The table's greedy move from `at` on these values: the neighbour of the highest
    /// value, ties to the fixed move order (`None` with no free neighbour).
    pub fn greedy(&self, at: Cell) -> Option<Cell> {
        let g = &self.world.grid;
        let s = g.index(at);
        Move::ALL
            .iter()
            .filter_map(|m| {
                let n = self.world.transitions.get(s, m.index());
                (n != crate::grid::Transitions::BLOCKED).then(|| g.cell(n as usize))
            })
            .fold(None::<(Cell, f64)>, |best, c| {
                let v = self.of(at, c);
                match best {
                    Some((_, bv)) if bv >= v => best,
                    _ => Some((c, v)),
                }
            })
            .map(|(c, _)| c)
    }

    /// The value of going from `at` to the neighbouring cell `c` (waiting when `c == at`),
    /// in [0, 1].
    pub fn of(&self, at: Cell, c: Cell) -> f64 {
        let s = self.world.grid.index(at);
        let best = self.table.max(s);
        if c == at {
            return if best > 0.0 {
                0.5 + 0.5 * self.gamma
            } else {
                self.completion(at, 1.0)
            };
        }
        let Some(m) = Move::between(at, c) else {
            return 0.0;
        };
        let q = self.table.get(s, m.index());
        if q > 0.0 && best > 0.0 {
            0.5 + 0.5 * q / best
        } else {
            self.completion(c, m.cost())
        }
    }
}
