//! A* with the octile heuristic (Hart, Nilsson & Raphael 1968): the optimal reference.
//! Same moves and corner rule as the learners (it reads the grid's [`Transitions`]).
//!
//! Flat arrays indexed by cell and an indexed 4-ary min-heap with decrease-key, so a cell
//! is in the open list at most once and no stale entry is ever popped; no hashing in the
//! loop. Keys are (f, g) with f = g + octile(cell, goal): the smallest f first, among
//! equal f the largest g (the deeper node, which settles ties toward the goal). Costs are
//! `f64` (1 straight, sqrt 2 diagonal); the heap compares their bit patterns as one
//! `u128`, which orders non-negative floats exactly like the numbers, without branches.
//! A newly reached cell whose f is no larger than the heap's smallest (within
//! [`F_SLACK`]) skips the heap and goes on a stack that is expanded first. The length
//! returned is recounted from the path as `straight + diagonal * sqrt 2`.
//!
//! Measured against the `pathfinding` crate's `astar` in `benches/astar.rs`.
//!
//! ```
//! use amrlab_engine::grid::{Cell, Grid};
//! use amrlab_engine::plan::astar::AStar;
//! let g = Grid::from_ascii(&["...", ".#.", "..."]);
//! let mut a = AStar::new(g.len());
//! let (len, path) = a.search(&g.transitions(), &g, Cell::new(0, 0), Cell::new(2, 2)).unwrap();
//! assert_eq!(len, 4.0);
//! assert_eq!(path.len(), 5);
//! ```

use super::{Episode, GridWorld, Plan, Planner};
use crate::Rng;
use crate::grid::{Cell, Grid, Move, Transitions};
use std::f64::consts::SQRT_2;

const STEP_COST: [f64; 8] = [1.0, SQRT_2, 1.0, SQRT_2, 1.0, SQRT_2, 1.0, SQRT_2];
/// Cell offsets (dx, dy) of the actions, in the fixed move order.
const DELTA: [(i32, i32); 8] = {
    let mut d = [(0, 0); 8];
    let mut a = 0;
    while a < 8 {
        d[a] = Move::ALL[a].delta();
        a += 1;
    }
    d
};

/// Children of a heap node: a 4-ary heap is half as deep as a binary one, and its four
/// children share a cache line or two.
const ARITY: usize = 4;

/// `pos` of a cell that has been expanded in this query.
const CLOSED: u32 = u32::MAX;
/// A cell whose f is within this of the heap's smallest goes on the stack. Sums of 1 and
/// sqrt 2 that are equal in exact arithmetic can differ by rounding; the slack (in cells)
/// bounds how far from optimal the length found can be, far below the 1e-4 tolerance.
const F_SLACK: f64 = 1e-9;
/// `pos` of a cell waiting on the stack of cells with the smallest f.
const ON_STACK: u32 = u32::MAX - 1;

/// Per-cell search state; valid only when `stamp` is the current generation.
#[derive(Clone, Copy)]
struct Node {
    g: f64,
    parent: u32,
    stamp: u32,
}

/// An open-list entry: `f` and `g` as the bit patterns of non-negative `f64`s.
#[derive(Clone, Copy)]
struct Entry {
    f: u64,
    g: u64,
    node: u32,
}

impl Entry {
    /// Pops before `o`: smaller f, then larger g.
    #[inline(always)]
    fn before(&self, o: &Entry) -> bool {
        (u128::from(self.f) << 64 | u128::from(!self.g))
            < (u128::from(o.f) << 64 | u128::from(!o.g))
    }
}

/// Reusable search buffers: allocate once, query many times (the scenario runner does).
pub struct AStar {
    nodes: Vec<Node>,
    /// Heap position of an open cell, or [`CLOSED`]; valid when the node's stamp is current.
    pos: Vec<u32>,
    /// Generation stamps, so a new query need not clear the arrays.
    generation: u32,
    heap: Vec<Entry>,
    /// Open cells whose f is no larger than the heap's smallest: expanded before the heap,
    /// last in first out (deepest first, like the g tie-break).
    stack: Vec<u32>,
}

#[inline(always)]
fn octile(dx: i32, dy: i32) -> f64 {
    let (dx, dy) = (dx.unsigned_abs(), dy.unsigned_abs());
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    f64::from(hi) + (SQRT_2 - 1.0) * f64::from(lo)
}

impl AStar {
    pub fn new(cells: usize) -> Self {
        AStar {
            nodes: vec![
                Node {
                    g: 0.0,
                    parent: u32::MAX,
                    stamp: 0,
                };
                cells
            ],
            pos: vec![0; cells],
            generation: 0,
            heap: Vec::new(),
            stack: Vec::new(),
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
        let (s, t) = (grid.index(start), grid.index(goal));
        self.run(tr, grid.width(), s, t)?;
        // Recount the moves: exact up to one rounding, whatever the summation order.
        let (mut straight, mut diagonal) = (0u32, 0u32);
        let mut n = t as u32;
        while n as usize != s {
            let p = self.nodes[n as usize].parent;
            let step = n.abs_diff(p) as usize;
            if step == 1 || step == grid.width() {
                straight += 1;
            } else {
                diagonal += 1;
            }
            n = p;
        }
        Some(f64::from(straight) + f64::from(diagonal) * SQRT_2)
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
            n = self.nodes[n as usize].parent;
            path.push(grid.cell(n as usize));
        }
        path.reverse();
        Some((len, path))
    }

    #[inline(always)]
    fn place(&mut self, i: usize, e: Entry) {
        self.heap[i] = e;
        self.pos[e.node as usize] = i as u32;
    }

    /// Move the entry at `i` up to its place.
    #[inline(always)]
    fn sift_up(&mut self, mut i: usize, e: Entry) {
        while i > 0 {
            let p = (i - 1) / ARITY;
            let pe = self.heap[p];
            if !e.before(&pe) {
                break;
            }
            self.place(i, pe);
            i = p;
        }
        self.place(i, e);
    }

    /// Remove and return the first entry. The hole left at the root goes down along the
    /// earlier child to a leaf, then the last entry fills it and sifts up (fewer compares
    /// than a plain sift-down: the last entry nearly always belongs near the bottom).
    #[inline(always)]
    fn pop(&mut self) -> Option<Entry> {
        let top = *self.heap.first()?;
        let last = self.heap.pop()?;
        let n = self.heap.len();
        if n == 0 {
            return Some(top);
        }
        let mut i = 0;
        loop {
            let first = ARITY * i + 1;
            if first >= n {
                break;
            }
            let c = if first + ARITY <= n {
                // All four children: a branch-free tournament (the outcome is random, so
                // a branch would be mispredicted half the time).
                let h = &self.heap[first..first + ARITY];
                let a = first + usize::from(h[1].before(&h[0]));
                let b = first + 2 + usize::from(h[3].before(&h[2]));
                let b_wins = usize::from(self.heap[b].before(&self.heap[a]));
                a ^ ((a ^ b) & b_wins.wrapping_neg())
            } else {
                let mut c = first;
                for k in first + 1..n {
                    if self.heap[k].before(&self.heap[c]) {
                        c = k;
                    }
                }
                c
            };
            let ce = self.heap[c];
            self.place(i, ce);
            i = c;
        }
        self.sift_up(i, last);
        Some(top)
    }

    /// Search from `start` to `goal`; `Some(())` when found (parents then lead back).
    fn run(&mut self, tr: &Transitions, width: usize, start: usize, goal: usize) -> Option<()> {
        if self.nodes.len() * 8 != tr.next.len() {
            *self = AStar::new(tr.next.len() / 8);
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.nodes.iter_mut().for_each(|n| n.stamp = 0);
            self.generation = 1;
        }
        let generation = self.generation;
        let w = width as i32;
        let (gx, gy) = ((goal % width) as i32, (goal / width) as i32);
        self.heap.clear();
        self.stack.clear();
        self.nodes[start] = Node {
            g: 0.0,
            parent: start as u32,
            stamp: generation,
        };
        let (sx, sy) = ((start % width) as i32, (start / width) as i32);
        let e = Entry {
            f: octile(sx - gx, sy - gy).to_bits(),
            g: 0.0f64.to_bits(),
            node: start as u32,
        };
        self.heap.push(e);
        self.pos[start] = 0;
        // f of the last entry taken from the heap: no open cell has a smaller f.
        let mut f_min = 0.0f64;
        let mut expanded = 0u64;
        loop {
            expanded += 1;
            if crate::cancel::polled(expanded) {
                return None;
            }
            let (u, g) = if let Some(u) = self.stack.pop() {
                (u as usize, self.nodes[u as usize].g)
            } else if let Some(e) = self.pop() {
                f_min = f64::from_bits(e.f);
                (e.node as usize, f64::from_bits(e.g))
            } else {
                return None;
            };
            if u == goal {
                return Some(());
            }
            self.pos[u] = CLOSED;
            // Goal-relative coordinates of u: a neighbour's heuristic needs no division.
            let (ux, uy) = ((u as i32 % w) - gx, (u as i32 / w) - gy);
            let row: &[u32; 8] = tr.next[u * 8..u * 8 + 8]
                .try_into()
                .expect("8 actions a cell by construction");
            for a in 0..8 {
                let v = row[a];
                if v == Transitions::BLOCKED {
                    continue;
                }
                let vi = v as usize;
                let ng = g + STEP_COST[a];
                let node = self.nodes[vi];
                let fresh = node.stamp != generation;
                if !fresh && (self.pos[vi] == CLOSED || ng >= node.g) {
                    continue;
                }
                self.nodes[vi] = Node {
                    g: ng,
                    parent: u as u32,
                    stamp: generation,
                };
                if !fresh && self.pos[vi] == ON_STACK {
                    continue;
                }
                let (dx, dy) = DELTA[a];
                let f = ng + octile(ux + dx, uy + dy);
                if fresh && f <= f_min + F_SLACK {
                    // As good as the best open cell: expand it next, past the heap.
                    self.pos[vi] = ON_STACK;
                    self.stack.push(v);
                    continue;
                }
                let e = Entry {
                    f: f.to_bits(),
                    g: ng.to_bits(),
                    node: v,
                };
                let i = if fresh {
                    self.heap.push(e);
                    self.heap.len() - 1
                } else {
                    self.pos[vi] as usize
                };
                self.sift_up(i, e);
            }
        }
    }
}

/// A* as a [`Planner`], the optimal reference row of the tables.
#[derive(Debug, Clone, Default)]
pub struct AStarPlanner;

/// A* takes no parameters; its `[[planner]]` table may hold only `kind` and `name`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct AStarParams {}

impl super::PlannerParams for AStarParams {
    fn build(&self, _trace: bool) -> Box<dyn Planner> {
        Box::new(AStarPlanner)
    }
}

impl Planner for AStarPlanner {
    fn learn(
        &mut self,
        world: &GridWorld,
        _rng: &mut Rng,
        _on: &mut dyn FnMut(Episode) -> std::ops::ControlFlow<()>,
    ) -> Plan {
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

    /// Plain Dijkstra by repeated relaxation: slow, obviously right.
    fn reference(g: &Grid, start: usize) -> Vec<f64> {
        let tr = g.transitions();
        let mut d = vec![f64::INFINITY; g.len()];
        d[start] = 0.0;
        let mut changed = true;
        while changed {
            changed = false;
            for u in 0..g.len() {
                for (a, &cost) in STEP_COST.iter().enumerate() {
                    let v = tr.get(u, a);
                    if v != Transitions::BLOCKED && d[u] + cost < d[v as usize] - 1e-12 {
                        d[v as usize] = d[u] + cost;
                        changed = true;
                    }
                }
            }
        }
        d
    }

    #[test]
    fn matches_dijkstra_on_random_grids() {
        use rand::{RngExt, SeedableRng};
        let mut rng = Rng::seed_from_u64(11);
        for _ in 0..20 {
            let (w, h) = (rng.random_range(2..14), rng.random_range(2..10));
            let mut g = Grid::new(w, h);
            for i in 0..g.len() {
                if rng.random::<f64>() < 0.3 {
                    g.set_blocked(g.cell(i), true);
                }
            }
            let tr = g.transitions();
            let mut a = AStar::new(g.len());
            for s in (0..g.len()).filter(|&i| g.is_free(g.cell(i))) {
                let d = reference(&g, s);
                for (t, &dt) in d.iter().enumerate() {
                    let (sc, tc) = (g.cell(s), g.cell(t));
                    match a.search(&tr, &g, sc, tc) {
                        None => assert!(dt.is_infinite() || g.is_blocked(tc)),
                        Some((len, path)) => {
                            assert!((len - dt).abs() < 1e-9, "{sc} -> {tc}: {len} vs {dt}");
                            assert!((crate::grid::path_length(&path) - len).abs() < 1e-9);
                            assert_eq!((path[0], *path.last().unwrap()), (sc, tc));
                            for st in path.windows(2) {
                                let m = Move::between(st[0], st[1]).expect("neighbours");
                                assert_eq!(g.step(st[0], m), Some(st[1]));
                            }
                        }
                    }
                }
            }
        }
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
