//! The AMR's route in metres: the polyline through the cells it drives, the distance of a
//! point to it, and the AMR's progress along it.

use super::sensors::{PATH, Raster};
use crate::grid::{Cell, Grid};

/// Distance from point p to the polyline `pts` (m).
pub fn distance_to_polyline(p: (f64, f64), pts: &[(f64, f64)]) -> f64 {
    if pts.len() == 1 {
        return (p.0 - pts[0].0).hypot(p.1 - pts[0].1);
    }
    let mut best = f64::INFINITY;
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        best = best.min((a.0 + t * dx - p.0).hypot(a.1 + t * dy - p.1));
    }
    best
}

/// The route the AMR drives: the polyline through its cells (m), drawn into the "final
/// image" for the ring sensors (seed sec. 4.4), and the AMR's progress along it: the arc
/// length of its nearest point, searched in a window ahead so that a route passing near
/// itself does not make it jump back (CHOICE: 0.05 m back, 0.3 m ahead).
#[derive(Debug, Clone)]
pub struct Route {
    pts: Vec<(f64, f64)>,
    /// Arc length at each point.
    arc: Vec<f64>,
    s: f64,
    cells: Vec<Cell>,
    raster: Raster,
    /// The line as drawn (image px), to erase it when the route changes.
    drawn: Vec<(f64, f64)>,
    line_width_px: f64,
    end_extension_px: f64,
    grid: Grid,
    smooth_m: f64,
}

impl Route {
    /// An empty route over a `width` x `height` grid of `cell_size_m` cells drawn at
    /// `px_per_cell`; lines `line_width_px` wide, extended `end_extension_px` past their
    /// end (so the ring still sees a line ahead in the target area: `control::follow`).
    pub fn new(
        grid: &Grid,
        cell_size_m: f64,
        px_per_cell: f64,
        line_width_px: f64,
        end_extension_px: f64,
        smooth_m: f64,
    ) -> Self {
        Route {
            pts: vec![(0.0, 0.0)],
            arc: vec![0.0],
            s: 0.0,
            cells: Vec::new(),
            raster: Raster::new(grid.width(), grid.height(), px_per_cell, cell_size_m),
            drawn: Vec::new(),
            line_width_px,
            end_extension_px,
            grid: grid.clone(),
            smooth_m,
        }
    }

    /// Drive through `cells` from now on, starting at `from_m` (the AMR's position, so a
    /// new route does not send it back to its cell's centre) or at the first cell's centre.
    pub fn set(&mut self, from_m: Option<(f64, f64)>, cells: &[Cell], cell_size_m: f64) {
        let drawn = smooth(&self.grid, cells, cell_size_m, self.smooth_m);
        let mut pts: Vec<(f64, f64)> = Vec::with_capacity(drawn.len() + 1);
        let skip = usize::from(from_m.is_some());
        pts.extend(from_m);
        pts.extend(drawn.iter().skip(skip).map(|&c| c.centre_m(cell_size_m)));
        if pts.is_empty() {
            pts.push((0.0, 0.0));
        }
        let px_per_m = self.raster.px_per_m();
        let px: Vec<(f64, f64)> = pts
            .iter()
            .map(|&(x, y)| (x * px_per_m, y * px_per_m))
            .collect();
        self.raster
            .erase_polyline(&self.drawn, self.line_width_px, PATH);
        self.drawn = Raster::extended(&px, self.end_extension_px);
        self.raster
            .draw_polyline(&self.drawn, self.line_width_px, PATH);
        self.arc = vec![0.0; pts.len()];
        for k in 1..pts.len() {
            self.arc[k] =
                self.arc[k - 1] + (pts[k].0 - pts[k - 1].0).hypot(pts[k].1 - pts[k - 1].1);
        }
        self.pts = pts;
        self.s = 0.0;
        self.cells = cells.to_vec();
    }

    /// The cells it was set from.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// The line as the ring sensors see it.
    pub fn raster(&self) -> &Raster {
        &self.raster
    }

    /// Update with the AMR's position; returns the arc length of its nearest point.
    pub fn update(&mut self, p: (f64, f64)) -> f64 {
        let (lo, hi) = (self.s - 0.05, self.s + 0.3);
        let mut best = (f64::INFINITY, self.s);
        for k in 1..self.pts.len() {
            if self.arc[k] < lo || self.arc[k - 1] > hi {
                continue;
            }
            let (a, b) = (self.pts[k - 1], self.pts[k]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len2 = dx * dx + dy * dy;
            let t = if len2 > 0.0 {
                (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = (a.0 + t * dx - p.0).hypot(a.1 + t * dy - p.1);
            let s = self.arc[k - 1] + t * (self.arc[k] - self.arc[k - 1]);
            if d < best.0 && (lo..=hi).contains(&s) {
                best = (d, s);
            }
        }
        self.s = self.s.max(best.1);
        self.s
    }

    /// The arc length reached so far.
    pub fn progress(&self) -> f64 {
        self.s
    }

    /// The route's length.
    pub fn length(&self) -> f64 {
        self.arc.last().copied().unwrap_or(0.0)
    }

    /// The point at arc length `s` (clamped to the route).
    pub fn point_at(&self, s: f64) -> (f64, f64) {
        let n = self.pts.len();
        if n == 1 || s <= 0.0 {
            return self.pts[0];
        }
        let k = match self.arc.binary_search_by(|a| a.total_cmp(&s)) {
            Ok(k) => k.max(1),
            Err(k) if k >= n => return self.pts[n - 1],
            Err(k) => k.max(1),
        };
        let l = self.arc[k] - self.arc[k - 1];
        let t = if l > 0.0 {
            (s - self.arc[k - 1]) / l
        } else {
            0.0
        };
        let (a, b) = (self.pts[k - 1], self.pts[k]);
        (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
    }

    /// Nearest arc length to `p` over the whole route (no window: for judging where a
    /// candidate motion would end up).
    pub fn nearest(&self, p: (f64, f64)) -> (f64, f64) {
        let mut best = (f64::INFINITY, 0.0);
        for k in 1..self.pts.len() {
            let (a, b) = (self.pts[k - 1], self.pts[k]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len2 = dx * dx + dy * dy;
            let t = if len2 > 0.0 {
                (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = (a.0 + t * dx - p.0).hypot(a.1 + t * dy - p.1);
            if d < best.0 {
                best = (d, self.arc[k - 1] + t * (self.arc[k] - self.arc[k - 1]));
            }
        }
        if self.pts.len() == 1 {
            best = ((p.0 - self.pts[0].0).hypot(p.1 - self.pts[0].1), 0.0);
        }
        best
    }
}

/// The route as the follower draws it (the smoother of `[execution.follow] smooth_m`):
/// from each kept cell, the farthest later cell whose straight segment keeps its whole
/// length at least `clearance_m` from every blocked cell and the map's edge, and passes
/// within a cell of every cell it skips, is kept next (string pulling), so a route the
/// planner walked as a staircase of straight and diagonal steps is driven as the straight
/// lines it stands for, and no further from its cells. Start and end are kept;
/// `clearance_m` 0 keeps every cell.
pub fn smooth(grid: &Grid, cells: &[Cell], cell_size_m: f64, clearance_m: f64) -> Vec<Cell> {
    if clearance_m <= 0.0 || cells.len() < 3 {
        return cells.to_vec();
    }
    let clear = |i: usize, k: usize| {
        let (a, b) = (
            cells[i].centre_m(cell_size_m),
            cells[k].centre_m(cell_size_m),
        );
        cells[i + 1..k]
            .iter()
            .all(|c| distance_to_polyline(c.centre_m(cell_size_m), &[a, b]) <= cell_size_m)
            && segment_clear(grid, a, b, cell_size_m, clearance_m)
    };
    let mut out = vec![cells[0]];
    let mut i = 0;
    while i + 1 < cells.len() {
        // The farthest j that still sees cell i; at least the next cell.
        let mut j = i + 1;
        for k in (i + 2)..cells.len() {
            if clear(i, k) {
                j = k;
            } else if k > j + 4 {
                // Far past the last visible cell the route has turned away: stop looking.
                break;
            }
        }
        out.push(cells[j]);
        i = j;
    }
    out
}

/// Whether every point of segment a-b (m) is at least `clearance_m` from every blocked
/// cell and from the map's edge.
fn segment_clear(
    grid: &Grid,
    a: (f64, f64),
    b: (f64, f64),
    cell_size_m: f64,
    clearance_m: f64,
) -> bool {
    let len = (b.0 - a.0).hypot(b.1 - a.1);
    let n = (len / (0.25 * cell_size_m)).ceil().max(1.0) as u32;
    (0..=n).all(|i| {
        let f = f64::from(i) / f64::from(n);
        point_clear(
            grid,
            (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)),
            cell_size_m,
            clearance_m,
        )
    })
}

/// Whether point `p` (m) lies on a free cell at least `clearance_m` from every blocked cell
/// and from the map's edge.
pub fn point_clear(grid: &Grid, p: (f64, f64), cell_size_m: f64, clearance_m: f64) -> bool {
    let reach = (clearance_m / cell_size_m).ceil() as i32 + 1;
    let c = Cell::new(
        (p.0 / cell_size_m).floor() as i32,
        (p.1 / cell_size_m).floor() as i32,
    );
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
