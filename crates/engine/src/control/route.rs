//! The AMR's route in metres: the polyline through the cells it drives, the distance of a
//! point to it, and the AMR's progress along it.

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

/// The AMR's progress along the planned polyline (for the rejoin when the line is lost):
/// the arc length of its nearest point, searched in a window ahead so that a path passing
/// near itself does not make it jump back (CHOICE: 0.05 m back, 0.3 m ahead).
#[derive(Debug, Clone)]
pub struct Progress {
    pts: Vec<(f64, f64)>,
    /// Arc length at each point.
    arc: Vec<f64>,
    s: f64,
}

impl Progress {
    pub fn new(pts: &[(f64, f64)]) -> Self {
        let mut arc = vec![0.0; pts.len()];
        for k in 1..pts.len() {
            arc[k] = arc[k - 1] + (pts[k].0 - pts[k - 1].0).hypot(pts[k].1 - pts[k - 1].1);
        }
        Progress {
            pts: pts.to_vec(),
            arc,
            s: 0.0,
        }
    }

    /// Update with the AMR's position; returns the nearest arc length.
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

    /// The point at arc length `s` (clamped to the path).
    pub fn point_at(&self, s: f64) -> (f64, f64) {
        let n = self.pts.len();
        if n == 1 || s <= 0.0 {
            return self.pts[0];
        }
        for k in 1..n {
            if self.arc[k] >= s {
                let l = self.arc[k] - self.arc[k - 1];
                let t = if l > 0.0 {
                    (s - self.arc[k - 1]) / l
                } else {
                    0.0
                };
                let (a, b) = (self.pts[k - 1], self.pts[k]);
                return (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
            }
        }
        self.pts[n - 1]
    }
}

/// The route without its zigzags: a cell whose predecessor and successor are 8-neighbours
/// (a diagonal step only where both cells beside it are free) is a detour that the line
/// follower overshoots (`[execution] smooth_zigzags`). Start and end are kept.
pub fn smooth_zigzags(grid: &Grid, path: &[Cell]) -> Vec<Cell> {
    let step_ok = |a: Cell, b: Cell| {
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        dx.abs() <= 1
            && dy.abs() <= 1
            && (dx == 0
                || dy == 0
                || (grid.is_free(Cell::new(a.x + dx, a.y))
                    && grid.is_free(Cell::new(a.x, a.y + dy))))
    };
    let mut out: Vec<Cell> = Vec::with_capacity(path.len());
    for &c in path {
        // Drop the last kept cell while it is a detour between its predecessor and `c`.
        while out.len() >= 2 {
            let a = out[out.len() - 2];
            if a != c && step_ok(a, c) {
                out.pop();
            } else {
                break;
            }
        }
        if out.last() != Some(&c) {
            out.push(c);
        }
    }
    out
}
