//! A* with the octile heuristic (Hart, Nilsson & Raphael 1968): the optimal reference.
//! Same moves and corner rule as the learners. Flat arrays indexed by cell, a binary heap of
//! (f, g) keys and lazy deletion; no hashing in the loop.
//!
//! ```
//! use amrlab::grid::{Cell, Grid};
//! use amrlab::plan::astar::AStar;
//! let g = Grid::from_ascii(&["...", ".#.", "..."]);
//! let mut a = AStar::new(g.len());
//! let (len, path) = a.search(&g.transitions(), &g, Cell::new(0, 0), Cell::new(2, 2)).unwrap();
//! assert_eq!(len, 4.0);
//! assert_eq!(path.len(), 5);
//! ```

use super::{Episode, GridWorld, Plan, Planner};
use crate::Rng;
use crate::grid::{Cell, Grid, Move, Transitions};
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::f64::consts::SQRT_2;

#[derive(Clone, Copy, PartialEq)]
struct Open {
    f: f64,
    g: f64,
    node: u32,
}

impl Eq for Open {}

impl Ord for Open {
    // Min-heap on f; among equal f prefer the larger g (deeper node), which settles ties
    // toward the goal and expands fewer nodes on open maps.
    fn cmp(&self, o: &Self) -> Ordering {
        o.f.total_cmp(&self.f).then(self.g.total_cmp(&o.g))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

const STEP_COST: [f64; 8] = [1.0, SQRT_2, 1.0, SQRT_2, 1.0, SQRT_2, 1.0, SQRT_2];

/// Reusable search buffers: allocate once, query many times (the scenario runner does).
pub struct AStar {
    g: Vec<f64>,
    parent: Vec<u32>,
    /// Generation stamps, so a new query need not clear the arrays.
    stamp: Vec<u32>,
    closed: Vec<u32>,
    generation: u32,
    heap: BinaryHeap<Open>,
}

#[inline]
fn octile(w: usize, a: usize, b: usize) -> f64 {
    let (ax, ay) = ((a % w) as f64, (a / w) as f64);
    let (bx, by) = ((b % w) as f64, (b / w) as f64);
    let dx = (ax - bx).abs();
    let dy = (ay - by).abs();
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    hi + (SQRT_2 - 1.0) * lo
}

impl AStar {
    pub fn new(cells: usize) -> Self {
        AStar {
            g: vec![0.0; cells],
            parent: vec![u32::MAX; cells],
            stamp: vec![0; cells],
            closed: vec![0; cells],
            generation: 0,
            heap: BinaryHeap::new(),
        }
    }

    /// Shortest length from `start` to `goal` in cells, or `None` when the goal cannot be
    /// reached (or either end is blocked). Does not build the path.
    pub fn distance(
        &mut self,
        tr: &Transitions,
        grid: &Grid,
        start: Cell,
        goal: Cell,
    ) -> Option<f64> {
        if !grid.is_free(start) || !grid.is_free(goal) {
            return None;
        }
        self.run(tr, grid.width(), grid.index(start), grid.index(goal))
    }

    /// Shortest length and the path (start and goal included).
    pub fn search(
        &mut self,
        tr: &Transitions,
        grid: &Grid,
        start: Cell,
        goal: Cell,
    ) -> Option<(f64, Vec<Cell>)> {
        let len = self.distance(tr, grid, start, goal)?;
        let mut path = vec![goal];
        let mut n = grid.index(goal) as u32;
        let s = grid.index(start) as u32;
        while n != s {
            n = self.parent[n as usize];
            path.push(grid.cell(n as usize));
        }
        path.reverse();
        Some((len, path))
    }

    fn run(&mut self, tr: &Transitions, width: usize, start: usize, goal: usize) -> Option<f64> {
        if self.g.len() * 8 != tr.next.len() {
            *self = AStar::new(tr.next.len() / 8);
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.fill(0);
            self.closed.fill(0);
            self.generation = 1;
        }
        let generation = self.generation;
        self.heap.clear();
        self.g[start] = 0.0;
        self.stamp[start] = generation;
        self.parent[start] = start as u32;
        self.heap.push(Open {
            f: octile(width, start, goal),
            g: 0.0,
            node: start as u32,
        });
        while let Some(Open { g, node, .. }) = self.heap.pop() {
            let u = node as usize;
            if self.closed[u] == generation {
                continue;
            }
            if u == goal {
                return Some(g);
            }
            self.closed[u] = generation;
            let row = &tr.next[u * 8..u * 8 + 8];
            for (a, &v) in row.iter().enumerate() {
                if v == Transitions::BLOCKED {
                    continue;
                }
                let v = v as usize;
                if self.closed[v] == generation {
                    continue;
                }
                let ng = g + STEP_COST[a];
                if self.stamp[v] != generation || ng < self.g[v] {
                    self.stamp[v] = generation;
                    self.g[v] = ng;
                    self.parent[v] = node;
                    self.heap.push(Open {
                        f: ng + octile(width, v, goal),
                        g: ng,
                        node: v as u32,
                    });
                }
            }
        }
        None
    }
}

/// A* as a [`Planner`], the optimal reference row of the tables.
#[derive(Debug, Clone, Default)]
pub struct AStarPlanner;

impl Planner for AStarPlanner {
    fn learn(&mut self, world: &GridWorld, _rng: &mut Rng, _on: &mut dyn FnMut(Episode)) -> Plan {
        let mut a = AStar::new(world.grid.len());
        match a.search(&world.transitions, &world.grid, world.start, world.goal) {
            Some((_, path)) => Plan {
                path,
                success: true,
                episodes: 0,
                failure: None,
            },
            None => Plan {
                path: vec![world.start],
                success: false,
                episodes: 0,
                failure: Some("the target cannot be reached".into()),
            },
        }
    }
}

/// Keep `Move` linked to the cost table above: its order is the action order.
const _: () = assert!(Move::NE.is_diagonal() && !Move::N.is_diagonal());

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unreachable_and_blocked_ends() {
        let g = Grid::from_ascii(&[".#.", ".#.", ".#."]);
        let tr = g.transitions();
        let mut a = AStar::new(g.len());
        assert_eq!(a.distance(&tr, &g, Cell::new(0, 0), Cell::new(2, 2)), None);
        assert_eq!(a.distance(&tr, &g, Cell::new(1, 0), Cell::new(0, 0)), None);
        assert_eq!(
            a.distance(&tr, &g, Cell::new(0, 0), Cell::new(0, 0)),
            Some(0.0)
        );
    }

    #[test]
    fn no_corner_cutting() {
        let g = Grid::from_ascii(&["..", "#."]);
        let mut a = AStar::new(g.len());
        let d = a
            .distance(&g.transitions(), &g, Cell::new(0, 0), Cell::new(1, 1))
            .unwrap();
        assert_eq!(d, 2.0);
    }

    #[test]
    fn buffers_are_reused_across_queries() {
        let g = Grid::from_ascii(&["....", "....", "...."]);
        let tr = g.transitions();
        let mut a = AStar::new(g.len());
        for _ in 0..3 {
            let (d, p) = a.search(&tr, &g, Cell::new(0, 0), Cell::new(3, 2)).unwrap();
            assert!((d - (1.0 + 2.0 * SQRT_2)).abs() < 1e-12);
            assert_eq!(p.len(), 4);
        }
    }
}
