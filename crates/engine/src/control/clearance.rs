//! Whether a point keeps a clearance from the blocked cells and the map's edge (the route
//! smoother's and the sampling controller's test), with what the grid alone decides worked
//! out once per grid.

use crate::grid::{Cell, Grid};

/// [`point_clear`] on one grid for one clearance, with the cells known beforehand whose
/// every neighbour that [`point_clear`] looks at is free and on the map (a point on such a
/// cell is clear without a look), and for the other free cells the neighbours that are
/// not (the only squares whose gap can fail): the string pulling asks for thousands of
/// points a route.
#[derive(Debug, Clone)]
pub struct Clearance {
    grid: Grid,
    cell_size_m: f64,
    pub(crate) clearance_m: f64,
    /// Per cell (row-major), whether the square of `reach(clearance_m)` cells about it is
    /// free and on the map.
    open: Vec<bool>,
    /// Per cell (row-major), where its entries in `near` start; one more at the end.
    starts: Vec<u32>,
    /// For each free cell that is not open, the blocked or off-map cells of its square.
    near: Vec<Cell>,
}

/// How many cells about a point's cell [`point_clear`] looks at.
fn reach(clearance_m: f64, cell_size_m: f64) -> i32 {
    (clearance_m / cell_size_m).ceil() as i32 + 1
}

impl Clearance {
    pub fn new(grid: &Grid, cell_size_m: f64, clearance_m: f64) -> Self {
        let (w, h) = (grid.width() as i32, grid.height() as i32);
        // Blocked cells summed over the rectangles from the top-left corner, so that a
        // square's count is four look-ups.
        let at = |x: i32, y: i32| (y * (w + 1) + x) as usize;
        let mut sum = vec![0u32; at(w, h) + 1];
        for y in 0..h {
            for x in 0..w {
                let blocked = u32::from(!grid.is_free(Cell::new(x, y)));
                sum[at(x + 1, y + 1)] =
                    blocked + sum[at(x, y + 1)] + sum[at(x + 1, y)] - sum[at(x, y)];
            }
        }
        let r = reach(clearance_m, cell_size_m);
        let open: Vec<bool> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                let (x0, y0, x1, y1) = (x - r, y - r, x + r + 1, y + r + 1);
                x0 >= 0
                    && y0 >= 0
                    && x1 <= w
                    && y1 <= h
                    && sum[at(x1, y1)] + sum[at(x0, y0)] == sum[at(x0, y1)] + sum[at(x1, y0)]
            })
            .collect();
        let mut starts = Vec::with_capacity(open.len() + 1);
        let mut near = Vec::new();
        for (i, &is_open) in open.iter().enumerate() {
            starts.push(near.len() as u32);
            let c = grid.cell(i);
            if is_open || !grid.is_free(c) {
                continue;
            }
            for dy in -r..=r {
                for dx in -r..=r {
                    let q = Cell::new(c.x + dx, c.y + dy);
                    if !grid.is_free(q) {
                        near.push(q);
                    }
                }
            }
        }
        starts.push(near.len() as u32);
        Clearance {
            grid: grid.clone(),
            cell_size_m,
            clearance_m,
            open,
            starts,
            near,
        }
    }

    /// Only the open cells (no list of the others' near squares): for [`Self::surely_clear`].
    pub(crate) fn open_only(grid: &Grid, cell_size_m: f64, clearance_m: f64) -> Self {
        let r = reach(clearance_m, cell_size_m);
        let (w, h) = (grid.width() as i32, grid.height() as i32);
        let open = (0..h)
            .flat_map(|y| (0..w).map(move |x| Cell::new(x, y)))
            .map(|c| {
                (-r..=r).all(|dy| (-r..=r).all(|dx| grid.is_free(Cell::new(c.x + dx, c.y + dy))))
            })
            .collect();
        Clearance {
            grid: grid.clone(),
            cell_size_m,
            clearance_m,
            open,
            starts: Vec::new(),
            near: Vec::new(),
        }
    }

    /// Whether `p` (m) is at least `clearance_m` from every blocked cell and the map's edge
    /// for sure, by its cell alone (`false`: maybe not; ask [`Self::clear`]). A cell is
    /// open when every cell within `reach` of it is free, and the nearest cell outside
    /// that square is `reach` cells (more than the clearance) from any point of it.
    pub(crate) fn surely_clear(&self, p: (f64, f64)) -> bool {
        let cs = self.cell_size_m;
        let c = Cell::containing(p.0, p.1, cs);
        self.grid.in_bounds(c) && self.open[self.grid.index(c)]
    }

    /// [`point_clear`] of `p` (m) on cells of `cell_size_m`.
    pub fn clear(&self, p: (f64, f64), cell_size_m: f64) -> bool {
        if cell_size_m != self.cell_size_m {
            return point_clear(&self.grid, p, cell_size_m, self.clearance_m);
        }
        let c = Cell::containing(p.0, p.1, cell_size_m);
        if !self.grid.is_free(c) {
            return false;
        }
        let i = self.grid.index(c);
        self.open[i]
            || self.near[self.starts[i] as usize..self.starts[i + 1] as usize]
                .iter()
                .all(|&q| square_gap_at_least(p, q, cell_size_m, self.clearance_m))
    }
}

/// Whether the gap from `p` to the square of cell `q` is at least `clearance_m`, as
/// `hypot(gap) >= clearance_m` to the bit: the hypot taken only where the squared gap is
/// too near clearance^2 to tell (the margin is far above rounding).
fn square_gap_at_least(p: (f64, f64), q: Cell, cell_size_m: f64, clearance_m: f64) -> bool {
    let (x0, y0) = (f64::from(q.x) * cell_size_m, f64::from(q.y) * cell_size_m);
    let gx = (x0 - p.0).max(p.0 - (x0 + cell_size_m)).max(0.0);
    let gy = (y0 - p.1).max(p.1 - (y0 + cell_size_m)).max(0.0);
    let (d2, c2) = (gx * gx + gy * gy, clearance_m * clearance_m);
    if d2 > c2 * (1.0 + 1e-9) {
        true
    } else if d2 < c2 * (1.0 - 1e-9) {
        false
    } else {
        gx.hypot(gy) >= clearance_m
    }
}

/// Whether point `p` (m) lies on a free cell at least `clearance_m` from every blocked cell
/// and from the map's edge.
pub fn point_clear(grid: &Grid, p: (f64, f64), cell_size_m: f64, clearance_m: f64) -> bool {
    let reach = reach(clearance_m, cell_size_m);
    let c = Cell::containing(p.0, p.1, cell_size_m);
    if !grid.is_free(c) {
        return false;
    }
    (-reach..=reach).all(|dy| {
        (-reach..=reach).all(|dx| {
            let q = Cell::new(c.x + dx, c.y + dy);
            if grid.is_free(q) {
                return true;
            }
            // The gap from p to the square of cell q (off the map counts as blocked).
            let (x0, y0) = (f64::from(q.x) * cell_size_m, f64::from(q.y) * cell_size_m);
            let gx = (x0 - p.0).max(p.0 - (x0 + cell_size_m)).max(0.0);
            let gy = (y0 - p.1).max(p.1 - (y0 + cell_size_m)).max(0.0);
            gx.hypot(gy) >= clearance_m
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn grid() -> Grid {
        Grid::from_ascii(&[
            "..........#.............",
            "..##......#.............",
            "..##....................",
            "........#...............",
            "........................",
            "#.......####............",
            "........................",
            "........................",
            "...............##.......",
            "........................",
            "........................",
            "........................",
            "....#...................",
            "........................",
        ])
    }

    /// The known open cells and neighbours answer as the full look does, at every clearance, on every
    /// point of the map and beyond its edge.
    #[test]
    fn clearance_agrees_with_point_clear() {
        let (g, cs) = (grid(), 0.05);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for clearance in [0.0, 0.01, 0.02, 0.05, 0.07, 0.12] {
            let known = Clearance::new(&g, cs, clearance);
            let mut open = 0;
            for _ in 0..4000 {
                let p = (rng.random_range(-0.1..1.3), rng.random_range(-0.1..0.8));
                let c = Cell::new((p.0 / cs).floor() as i32, (p.1 / cs).floor() as i32);
                open += usize::from(g.in_bounds(c) && known.open[g.index(c)]);
                assert_eq!(
                    known.clear(p, cs),
                    point_clear(&g, p, cs, clearance),
                    "{p:?} at {clearance}"
                );
            }
            // A lattice of 1 cm: gaps of exactly the clearance, where the squared test
            // hands over to the hypot.
            for i in -10..130 {
                for j in -10..80 {
                    let p = (f64::from(i) * 0.01, f64::from(j) * 0.01);
                    assert_eq!(
                        known.clear(p, cs),
                        point_clear(&g, p, cs, clearance),
                        "{p:?} at {clearance}"
                    );
                }
            }
            // The quick answer is taken (the test would prove nothing without it).
            if clearance <= 0.07 {
                assert!(open > 0, "no point on an open cell at {clearance}");
            }
        }
    }
}
