//! Where each obstacle has been: the cells its centre crossed over the last `trail_s`.
//! A patrol drives the same beat again and again, so a way around an obstacle that avoids
//! only where it is predicted to go over the next horizon leads back into its beat once it
//! turns; recovery's replan avoids the beat as well. Built from tracked positions only (what
//! a camera gives), like the `observed` prediction.

use super::cells_within;
use crate::grid::Cell;
use nalgebra::Vector2;

/// The recent cells of each tracked obstacle.
#[derive(Debug, Clone)]
pub struct Trails {
    window_s: f64,
    cell_size_m: f64,
    /// Per obstacle: each cell crossed and when it was last seen there, oldest first.
    seen: Vec<Vec<(Cell, f64)>>,
}

impl Trails {
    /// Trails of `obstacles` obstacles on cells of side `cell_size_m`, kept `window_s`
    /// (0 = none kept).
    pub fn new(obstacles: usize, cell_size_m: f64, window_s: f64) -> Self {
        Trails {
            window_s: window_s.max(0.0),
            cell_size_m,
            seen: vec![Vec::new(); obstacles],
        }
    }

    /// Take the obstacles' positions observed at `time_s` (obstacle k at `positions[k]`).
    pub fn observe(&mut self, time_s: f64, positions: impl IntoIterator<Item = Vector2<f64>>) {
        if self.window_s <= 0.0 {
            return;
        }
        let cs = self.cell_size_m;
        for (trail, p) in self.seen.iter_mut().zip(positions) {
            let c = Cell::new((p.x / cs).floor() as i32, (p.y / cs).floor() as i32);
            match trail.iter_mut().find(|(d, _)| *d == c) {
                Some(e) => e.1 = time_s,
                None => trail.push((c, time_s)),
            }
            trail.retain(|&(_, t)| time_s - t <= self.window_s + 1e-9);
        }
    }

    /// The cells whose centres lie within `r` (m) of a cell obstacle `k` crossed, each once.
    pub fn cells_near(&self, k: usize, r: f64) -> Vec<Cell> {
        let cs = self.cell_size_m;
        let mut out: Vec<Cell> = self
            .seen
            .get(k)
            .into_iter()
            .flatten()
            .flat_map(|&(c, _)| {
                let (x, y) = c.centre_m(cs);
                cells_within(Vector2::new(x, y), r, cs)
            })
            .collect();
        out.sort();
        out.dedup();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trail_keeps_the_cells_crossed_within_its_window_and_nothing_without_one() {
        let mut t = Trails::new(1, 0.05, 1.0);
        for i in 0..10 {
            t.observe(
                f64::from(i) * 0.2,
                [Vector2::new(0.025 + 0.05 * f64::from(i), 0.025)],
            );
        }
        // Seen at 1.8 s: cells 4..=9 (0.8 s .. 1.8 s), not the older ones.
        let cells = t.cells_near(0, 0.0);
        assert_eq!(cells, (4..10).map(|x| Cell::new(x, 0)).collect::<Vec<_>>());
        // Enlarged by a cell: the rows either side too.
        assert!(t.cells_near(0, 0.051).contains(&Cell::new(5, 1)));
        let mut off = Trails::new(1, 0.05, 0.0);
        off.observe(0.0, [Vector2::new(0.025, 0.025)]);
        assert!(off.cells_near(0, 1.0).is_empty());
    }
}
