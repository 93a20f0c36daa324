//! The virtual (moving) target: a point of the best route found so far that the robot
//! can see, moved along the route as the robot advances.
//!
//! Per step the cost does not grow with the route: the target only moves forward, one
//! line-of-sight test a step checks the next route point (amortised over the episode,
//! each route point is passed once), and one more probes a point further ahead, at
//! 2, 4, ..., 64 points in turn, so a target hidden behind a wiggle of the route is still
//! found within a few steps. Each test is capped at `sight_cells` cells.

use super::sight::line_of_sight;
use crate::grid::{Cell, Grid};

/// Probes ahead of the target: 2^1 ... 2^PROBES route points.
const PROBES: u32 = 6;

pub(super) struct Route {
    cells: Vec<Cell>,
    /// Length of the route from each of its cells to the goal, cells.
    rest: Vec<f64>,
    /// Position of each grid cell in `cells`, `u32::MAX` off the route.
    index_of: Vec<u32>,
    /// Position of the current virtual target in `cells`.
    target: usize,
    /// Steps since the episode began, to cycle the probes.
    step: u32,
    sight_cells: u32,
}

impl Route {
    pub fn new(grid: &Grid, sight_cells: u32) -> Self {
        Route {
            cells: Vec::new(),
            rest: Vec::new(),
            index_of: vec![u32::MAX; grid.len()],
            target: 0,
            step: 0,
            sight_cells,
        }
    }

    /// Follow `path` (start to goal, loop-free) from now on.
    pub fn set(&mut self, path: &[Cell], grid: &Grid) {
        for &c in &self.cells {
            self.index_of[grid.index(c)] = u32::MAX;
        }
        self.cells.clear();
        self.cells.extend_from_slice(path);
        for (i, &c) in self.cells.iter().enumerate() {
            self.index_of[grid.index(c)] = i as u32;
        }
        self.rest.clear();
        self.rest.resize(self.cells.len(), 0.0);
        for i in (0..self.cells.len().saturating_sub(1)).rev() {
            self.rest[i] = self.rest[i + 1] + self.cells[i].dist(self.cells[i + 1]);
        }
        self.restart();
    }

    /// Moves along the route.
    pub fn moves(&self) -> u32 {
        self.cells.len().saturating_sub(1).min(u32::MAX as usize) as u32
    }

    /// A new episode: the target starts at the start again.
    pub fn restart(&mut self) {
        self.target = 0;
        self.step = 0;
    }

    fn sees(&self, from: Cell, to: Cell, grid: &Grid) -> bool {
        (self.sight_cells == 0 || from.chebyshev(to) as u32 <= self.sight_cells)
            && line_of_sight(from, to, |c| grid.is_free(c))
    }

    /// The virtual target for the robot at state `s` (cell `here`), and the route's
    /// length from it to the goal: never behind the route point the robot stands on,
    /// moved forward while the next point is in sight.
    pub fn advance(&mut self, s: usize, here: Cell, grid: &Grid) -> (Cell, f64) {
        let last = self.cells.len() - 1;
        let on = self.index_of[s];
        if on != u32::MAX {
            self.target = self.target.max(on as usize);
        }
        while self.target < last && self.sees(here, self.cells[self.target + 1], grid) {
            self.target += 1;
        }
        let probe = self.target + (2usize << (self.step % PROBES));
        self.step = self.step.wrapping_add(1);
        if probe <= last && self.sees(here, self.cells[probe], grid) {
            self.target = probe;
        }
        (self.cells[self.target], self.rest[self.target])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_target_moves_along_and_never_back() {
        let g = Grid::from_ascii(&["......", ".####.", "......"]);
        // Around the wall's right end: (0,0) ... (5,0), (5,1), (5,2) ... (0,2).
        let mut path: Vec<Cell> = (0..6).map(|x| Cell::new(x, 0)).collect();
        path.push(Cell::new(5, 1));
        path.extend((0..6).rev().map(|x| Cell::new(x, 2)));
        let mut r = Route::new(&g, 0);
        r.set(&path, &g);
        // From the start the whole top row is in sight, the far side is not.
        assert_eq!(r.advance(0, Cell::new(0, 0), &g), (Cell::new(5, 0), 7.0));
        // At the corner the wall's corner still hides the bottom row (the corner rule);
        // one step on, all of it comes into view.
        let at = g.index(Cell::new(5, 1));
        assert_eq!(r.advance(at, Cell::new(5, 1), &g), (Cell::new(5, 2), 5.0));
        let at = g.index(Cell::new(5, 2));
        assert_eq!(r.advance(at, Cell::new(5, 2), &g), (Cell::new(0, 2), 0.0));
        // Back at the start it stays where it was: it only moves forward.
        assert_eq!(r.advance(0, Cell::new(0, 0), &g), (Cell::new(0, 2), 0.0));
        let mut capped = Route::new(&g, 2);
        capped.set(&path, &g);
        assert_eq!(capped.advance(0, Cell::new(0, 0), &g).0, Cell::new(2, 0));
    }
}
