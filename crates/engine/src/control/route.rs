//! The AMR's route in metres: the polyline through the cells it drives, the distance of a
//! point to it, and the AMR's progress along it.

pub use super::clearance::{Clearance, point_clear};
use super::line_image::LineImage;
use super::sensors::Raster;
use crate::grid::{Cell, Grid};
use std::sync::Arc;

/// Distance from point p to the polyline `pts` (m).
pub fn distance_to_polyline(p: (f64, f64), pts: &[(f64, f64)]) -> f64 {
    distance_to_polyline_near(p, pts, 0).0
}

/// [`distance_to_polyline`], the same to the bit, starting from segment `guess` (the
/// nearest for the last point, when points come one tick apart: its distance then rules
/// out almost every other segment without a hypot); also the nearest segment, the next
/// guess. An out-of-range guess counts as 0.
pub fn distance_to_polyline_near(p: (f64, f64), pts: &[(f64, f64)], guess: usize) -> (f64, usize) {
    if pts.len() == 1 {
        return ((p.0 - pts[0].0).hypot(p.1 - pts[0].1), 0);
    }
    let segment = |k: usize| {
        let (ex, ey) = offset(p, pts[k], pts[k + 1]);
        ex.hypot(ey)
    };
    let segments = pts.len().saturating_sub(1);
    if segments == 0 {
        return (f64::INFINITY, 0);
    }
    let guess = if guess < segments { guess } else { 0 };
    let mut best = (segment(guess), guess);
    for (k, w) in pts.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        // A segment whose bounding box is farther than the nearest so far cannot be nearer
        // (the margin is far above rounding): no projection, no hypot. The minimum does
        // not depend on the order the segments are looked at.
        let gx = (a.0.min(b.0) - p.0).max(p.0 - a.0.max(b.0)).max(0.0);
        let gy = (a.1.min(b.1) - p.1).max(p.1 - a.1.max(b.1)).max(0.0);
        let bound = best.0 + 1e-9;
        if k == guess || gx * gx + gy * gy > bound * bound {
            continue;
        }
        let d = segment(k);
        if d < best.0 {
            best = (d, k);
        }
    }
    best
}

/// From `p` to the nearest point of segment a-b.
fn offset(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a.0 + t * dx - p.0, a.1 + t * dy - p.1)
}

/// Whether `p` lies within `r` of segment a-b: `distance_to_polyline(p, &[a, b]) <= r`
/// to the bit, with the hypot taken only where the squared distance is too near r^2 to
/// tell (the margin is far above rounding).
fn within(p: (f64, f64), a: (f64, f64), b: (f64, f64), r: f64) -> bool {
    let (ex, ey) = offset(p, a, b);
    let (d2, r2) = (ex * ex + ey * ey, r * r);
    if d2 < r2 * (1.0 - 1e-9) {
        true
    } else if d2 > r2 * (1.0 + 1e-9) {
        false
    } else {
        ex.hypot(ey) <= r
    }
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
    /// The line through `pts` as the ring sees it.
    image: LineImage,
    end_extension_px: f64,
    clearance: Arc<Clearance>,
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
            image: LineImage::new(
                grid.width(),
                grid.height(),
                px_per_cell,
                cell_size_m,
                line_width_px,
            ),
            end_extension_px,
            clearance: Arc::new(Clearance::new(grid, cell_size_m, smooth_m)),
        }
    }

    /// Drive through `cells` from now on, starting at `from_m` (the AMR's position, so a
    /// new route does not send it back to its cell's centre) or at the first cell's centre.
    pub fn set(&mut self, from_m: Option<(f64, f64)>, cells: &[Cell], cell_size_m: f64) {
        let drawn = smooth(&self.clearance, cells, cell_size_m);
        let mut pts: Vec<(f64, f64)> = Vec::with_capacity(drawn.len() + 1);
        let skip = usize::from(from_m.is_some());
        pts.extend(from_m);
        pts.extend(drawn.iter().skip(skip).map(|&c| c.centre_m(cell_size_m)));
        if pts.is_empty() {
            pts.push((0.0, 0.0));
        }
        let px_per_m = self.image.px_per_m();
        let px: Vec<(f64, f64)> = pts
            .iter()
            .map(|&(x, y)| (x * px_per_m, y * px_per_m))
            .collect();
        self.image.set(Raster::extended(&px, self.end_extension_px));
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
    pub fn image(&self) -> &LineImage {
        &self.image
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
/// length `clearance` ([`Clearance::clear`]) from every blocked cell and the map's edge,
/// and passes within a cell of every cell it skips, is kept next (string pulling), so a
/// route the planner walked as a staircase of straight and diagonal steps is driven as the
/// straight lines it stands for, and no further from its cells. Start and end are kept; a
/// clearance of 0 keeps every cell.
pub fn smooth(clearance: &Clearance, cells: &[Cell], cell_size_m: f64) -> Vec<Cell> {
    if clearance.clearance_m <= 0.0 || cells.len() < 3 {
        return cells.to_vec();
    }
    let clear = |i: usize, k: usize| {
        let (a, b) = (
            cells[i].centre_m(cell_size_m),
            cells[k].centre_m(cell_size_m),
        );
        cells[i + 1..k]
            .iter()
            .all(|c| within(c.centre_m(cell_size_m), a, b, cell_size_m))
            && segment_clear(clearance, a, b, cell_size_m)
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

/// Whether every point of segment a-b (m) is clear by `clearance` ([`Clearance::clear`]).
fn segment_clear(clearance: &Clearance, a: (f64, f64), b: (f64, f64), cell_size_m: f64) -> bool {
    let len = (b.0 - a.0).hypot(b.1 - a.1);
    let n = (len / (0.25 * cell_size_m)).ceil().max(1.0) as u32;
    (0..=n).all(|i| {
        let f = f64::from(i) / f64::from(n);
        clearance.clear((a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)), cell_size_m)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The quick answer of `within` is the hypot's, also on the cells exactly one cell
    /// from a segment (the string pulling's own case: centres on a grid).
    #[test]
    fn within_is_the_distance_test() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let cs = 0.05;
        let centre = |x: i32, y: i32| Cell::new(x, y).centre_m(cs);
        let mut ties = 0;
        for _ in 0..20_000 {
            let mut g = || rng.random_range(0..12);
            let (a, b, p) = (centre(g(), g()), centre(g(), g()), centre(g(), g()));
            let d = distance_to_polyline(p, &[a, b]);
            ties += usize::from((d - cs).abs() < 1e-12);
            assert_eq!(within(p, a, b, cs), d <= cs, "{p:?} to {a:?}-{b:?}");
        }
        assert!(ties > 100, "{ties} points one cell from their segment");
    }

    /// Skipping the segments whose bounding box is farther than the nearest so far changes
    /// no distance: the minimum over the segments one by one, to the bit.
    #[test]
    fn polyline_distance_is_the_nearest_segment() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..500 {
            let pts: Vec<(f64, f64)> = (0..rng.random_range(2..30))
                .map(|_| (rng.random_range(0.0..2.0), rng.random_range(0.0..1.5)))
                .collect();
            let p = (rng.random_range(-0.5..2.5), rng.random_range(-0.5..2.0));
            let one_by_one = pts
                .windows(2)
                .map(|w| distance_to_polyline(p, w))
                .fold(f64::INFINITY, f64::min);
            assert_eq!(distance_to_polyline(p, &pts), one_by_one);
            // From any guess, also a wrong or out-of-range one.
            let guess = rng.random_range(0..pts.len() + 2);
            let (d, k) = distance_to_polyline_near(p, &pts, guess);
            assert_eq!(d, one_by_one);
            assert_eq!(distance_to_polyline(p, &pts[k..k + 2]), one_by_one);
        }
    }
}
