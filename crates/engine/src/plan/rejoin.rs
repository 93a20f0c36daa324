//! The way back onto a plan from a cell off it (CHOICE, docs/algorithms.md "Execution"):
//! the cheapest route to the goal that follows grid moves to some cell of the plan and the
//! plan from there, cost = Eq. 5 length. A robot pushed off its route by the low-level
//! avoider, or that stepped aside for an obstacle, uses it when its own table gives no
//! loop-free way from where it is.

use super::frontier::{Entry, Frontier};
use super::{GridWorld, Plan};
use crate::grid::{Cell, Move, Transitions};
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

/// The plan's cells from `from` on when `from` is on it (its last visit, so a plan that
/// passes a cell twice is not walked again), else the cheapest rejoin ([`rejoin_avoiding`]
/// with nothing avoided). `None` when the plan did not reach the goal or nothing connects.
pub fn rejoin(world: &GridWorld, plan: &Plan, from: Cell) -> Option<Vec<Cell>> {
    rejoin_avoiding(world, plan, from, &[])
}

/// [`rejoin`] with the cells of `avoid` treated as blocked (except `from` itself).
pub fn rejoin_avoiding(
    world: &GridWorld,
    plan: &Plan,
    from: Cell,
    avoid: &[Cell],
) -> Option<Vec<Cell>> {
    if avoid.is_empty()
        && plan.success
        && let Some(i) = plan.path.iter().rposition(|&c| c == from)
    {
        return Some(plan.path[i..].to_vec());
    }
    if avoid.is_empty() {
        return world.plan_field(plan)?.route(world, plan, from);
    }
    PlanField::new(world, plan, avoid, &[from], from)?.route(world, plan, from)
}

/// How many plans' fields a world keeps: the plans of the executions running at once.
const FIELDS_KEPT: usize = 4;

/// The whole-map fields (nothing avoided) of the last few plans asked for on a world: an
/// execution rejoins its plan from a cell off it at many decisions, and a bounded search
/// per decision cost more than one search of the whole map. The route from a cell is the
/// same either way: the search stops once that cell is settled, and a settled cell's cost
/// and next cell never change afterwards (every move costs more than nothing).
#[derive(Default)]
pub(crate) struct Fields(Mutex<VecDeque<(Vec<Cell>, Arc<PlanField>)>>);

impl Fields {
    /// The field of `plan` on `world`, searched on the first call for its path.
    pub(crate) fn get(&self, world: &GridWorld, plan: &Plan) -> Option<Arc<PlanField>> {
        if !plan.success || plan.path.last() != Some(&world.goal) {
            return None;
        }
        let kept = |f: &Self| {
            let fields = f.0.lock().unwrap_or_else(|e| e.into_inner());
            fields
                .iter()
                .find(|(path, _)| *path == plan.path)
                .map(|(_, field)| field.clone())
        };
        if let Some(field) = kept(self) {
            return Some(field);
        }
        // Searched outside the lock: another execution may search the same plan meanwhile,
        // and both find the same field.
        let field = Arc::new(PlanField::new(world, plan, &[], &[], world.goal)?);
        let mut fields = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if fields.len() == FIELDS_KEPT {
            fields.pop_front();
        }
        fields.push_back((plan.path.clone(), field.clone()));
        Some(field)
    }
}

/// A copy of a world starts with no fields of its own.
impl Clone for Fields {
    fn clone(&self) -> Self {
        Fields::default()
    }
}

impl std::fmt::Debug for Fields {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.0.lock().map_or(0, |fields| fields.len());
        write!(f, "{n} plan fields")
    }
}

/// The cost to the goal along a plan from every cell reached: the length of the cheapest
/// grid route onto some cell of the plan plus what remains of the plan from there.
#[derive(Debug, Clone)]
pub struct PlanField {
    /// Per cell index; infinite where not reached.
    pub cost: Vec<f64>,
    /// The next cell toward the plan (`u32::MAX` on the plan).
    toward: Vec<u32>,
    /// Per cell index: the plan position of its last visit (`usize::MAX` off the plan).
    at_plan: Vec<usize>,
}

impl PlanField {
    /// The field over the whole map, or (with `settle` non-empty) until every cell of
    /// `settle` has its final cost. The search runs backwards from every cell of the plan,
    /// seeded with what remains of the plan from it (moves are symmetric under every
    /// corner rule); cells of `avoid` other than `keep` are blocked. `None` when the plan
    /// did not reach the goal.
    pub fn new(
        world: &GridWorld,
        plan: &Plan,
        avoid: &[Cell],
        settle: &[Cell],
        keep: Cell,
    ) -> Option<PlanField> {
        if !plan.success || plan.path.last() != Some(&world.goal) {
            return None;
        }
        let path = &plan.path;
        let g = &world.grid;
        let n = g.len();
        // A mask, not `avoid.contains` per move: DOQL's optimization passes hundreds of
        // distorted cells, and the search tests every move of every cell.
        let mut avoided = vec![false; n];
        for c in avoid.iter().filter(|c| **c != keep && g.in_bounds(**c)) {
            avoided[g.index(*c)] = true;
        }
        let blocked = |c: Cell| g.in_bounds(c) && avoided[g.index(c)];
        let mut cost = vec![f64::INFINITY; n];
        let mut at_plan = vec![usize::MAX; n];
        let mut rest = 0.0;
        // Only the plan after its last avoided cell leads to the goal without one.
        let open_from = path.iter().rposition(|c| blocked(*c)).map_or(0, |k| k + 1);
        for (k, w) in path.iter().enumerate().rev() {
            if k < open_from {
                break;
            }
            if k + 1 < path.len() {
                rest += w.dist(path[k + 1]);
            }
            let i = g.index(*w);
            if at_plan[i] == usize::MAX {
                cost[i] = rest;
                at_plan[i] = k;
            }
        }
        let mut toward = vec![u32::MAX; n];
        let mut frontier = Frontier::default();
        for i in (0..n).filter(|&i| cost[i].is_finite()) {
            frontier.push(Entry {
                cost: cost[i],
                cell: i,
            });
        }
        // The cells of `settle` not yet settled: each is settled once (a cell's entry
        // passes the test below once; later ones are dearer).
        let mut unsettled = vec![false; n];
        let mut left = 0usize;
        for c in settle.iter().filter(|c| g.in_bounds(**c)) {
            let i = g.index(*c);
            left += usize::from(!unsettled[i]);
            unsettled[i] = true;
        }
        let bounded = left > 0;
        let mut pops = 0u64;
        while let Some(Entry { cost: c, cell }) = frontier.pop() {
            pops += 1;
            if crate::cancel::polled(pops) {
                return None;
            }
            if c > cost[cell] {
                continue;
            }
            if bounded && unsettled[cell] {
                unsettled[cell] = false;
                left -= 1;
                if left == 0 {
                    break;
                }
            }
            for m in Move::ALL {
                let next = world.transitions.get(cell, m.index());
                if next == Transitions::BLOCKED {
                    continue;
                }
                let j = next as usize;
                // `blocked` of the cell with index j, without the round trip through it.
                if avoided[j] {
                    continue;
                }
                let nc = c + m.cost();
                if nc < cost[j] {
                    cost[j] = nc;
                    toward[j] = cell as u32;
                    frontier.push(Entry { cost: nc, cell: j });
                }
            }
        }
        Some(PlanField {
            cost,
            toward,
            at_plan,
        })
    }

    /// The cost from `c` (infinite off the map or where the search did not reach).
    pub fn cost_at(&self, world: &GridWorld, c: Cell) -> f64 {
        if world.grid.in_bounds(c) {
            self.cost[world.grid.index(c)]
        } else {
            f64::INFINITY
        }
    }

    /// The cells from `from` to the goal along the field, then the plan.
    pub fn route(&self, world: &GridWorld, plan: &Plan, from: Cell) -> Option<Vec<Cell>> {
        if !self.cost_at(world, from).is_finite() {
            return None;
        }
        let g = &world.grid;
        let mut out = vec![from];
        let mut i = g.index(from);
        while self.toward[i] != u32::MAX {
            i = self.toward[i] as usize;
            out.push(g.cell(i));
        }
        out.extend_from_slice(&plan.path[self.at_plan[i] + 1..]);
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;

    fn world() -> (GridWorld, Plan) {
        let g = Grid::from_ascii(&["........", "...##...", "........"]);
        let w = GridWorld::new(g, Cell::new(0, 1), Cell::new(7, 1));
        let path: Vec<Cell> = (0..8)
            .map(|x| Cell::new(x, 0))
            .chain([Cell::new(7, 1)])
            .collect();
        let plan = Plan {
            path,
            success: true,
            episodes: 1,
            failure: None,
        };
        (w, plan)
    }

    #[test]
    fn on_the_plan_is_its_rest() {
        let (w, plan) = world();
        assert_eq!(rejoin(&w, &plan, Cell::new(5, 0)).unwrap(), plan.path[5..]);
    }

    #[test]
    fn off_the_plan_takes_the_cheapest_way_onto_it() {
        let (w, plan) = world();
        let r = rejoin(&w, &plan, Cell::new(2, 2)).unwrap();
        assert_eq!(r[0], Cell::new(2, 2));
        assert_eq!(r.last(), Some(&Cell::new(7, 1)));
        for p in r.windows(2) {
            assert!(Move::between(p[0], p[1]).is_some(), "{r:?}");
        }
        // Along the bottom row and a diagonal onto the goal: 4 + sqrt 2 (up to the top
        // row and along the plan would be 8).
        let len = crate::grid::path_length(&r);
        assert!((len - (4.0 + 2f64.sqrt())).abs() < 1e-9, "{len} {r:?}");
    }

    #[test]
    fn the_worlds_whole_map_field_routes_as_a_search_bounded_at_the_cell() {
        let (w, plan) = world();
        let field = w.plan_field(&plan).unwrap();
        assert!(Arc::ptr_eq(&field, &w.plan_field(&plan).unwrap()));
        for i in 0..w.grid.len() {
            let c = w.grid.cell(i);
            let bounded = PlanField::new(&w, &plan, &[], &[c], c).unwrap();
            assert_eq!(
                field.route(&w, &plan, c),
                bounded.route(&w, &plan, c),
                "{c:?}"
            );
        }
    }

    #[test]
    fn avoided_cells_are_walked_around() {
        let (w, plan) = world();
        let r = rejoin_avoiding(&w, &plan, Cell::new(2, 0), &[Cell::new(3, 0)]).unwrap();
        assert!(!r.contains(&Cell::new(3, 0)), "{r:?}");
        assert_eq!(r.last(), Some(&Cell::new(7, 1)));
        // Nothing left: a failed plan has no rejoin.
        let failed = Plan {
            success: false,
            ..plan
        };
        assert!(rejoin(&w, &failed, Cell::new(2, 2)).is_none());
    }
}
