//! View models of the map panel's moving layers: where the robots are, what the planner
//! distorted, its virtual target and mode. The live run fills them from the runner's
//! events ([`super::model::RunModel::apply`]), a replay from its recorded ticks; the
//! panel draws them without knowing which. Positions are in *cell units*:
//! `x = x_m / cell_size_m`, so cell `(cx, cy)` covers `[cx, cx + 1) x [cy, cy + 1)` and
//! its centre is `(cx + 0.5, cy + 0.5)`.

use amrlab_engine::grid::Cell;

/// A robot's pose on the grid panel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotView {
    /// Cell units, x to the right.
    pub x: f64,
    /// Cell units, y downward.
    pub y: f64,
    /// Radians from +x toward +y (the world frame of `robot::Pose`).
    pub heading_rad: f64,
}

impl RobotView {
    /// From a pose in metres.
    pub fn from_pose(p: &amrlab_engine::robot::Pose, cell_size_m: f64) -> RobotView {
        RobotView {
            x: p.x_m / cell_size_m,
            y: p.y_m / cell_size_m,
            heading_rad: p.heading_rad,
        }
    }

    pub fn cell(&self) -> Cell {
        Cell::new(self.x.floor() as i32, self.y.floor() as i32)
    }
}

/// Everything the map panel draws on top of the map and the planned paths.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GridOverlay {
    /// The AMR(s) (robot 0 first), drawn with a heading arrow. (The travelled trails are
    /// per planner, in `model::PlannerTrack::trail`.)
    pub robots: Vec<RobotView>,
    /// The dynamic obstacles (their patrol lines are part of the map's picture).
    pub obstacles: Vec<RobotView>,
    /// DOQL's distorted cells (seed sec. 3.4).
    pub distorted: Vec<Cell>,
    /// DMMTQL's virtual target.
    pub virtual_target: Option<Cell>,
    /// The planner's current mode ("normal", "distorted", ...), shown in the panel title.
    pub mode: Option<String>,
}

impl GridOverlay {
    pub fn is_empty(&self) -> bool {
        *self == GridOverlay::default()
    }
}

/// The 8-direction arrow of a heading (y grows downward, so pi/2 points down).
pub fn heading_arrow(heading_rad: f64) -> char {
    const ARROWS: [char; 8] = ['→', '↘', '↓', '↙', '←', '↖', '↑', '↗'];
    let eighth = std::f64::consts::FRAC_PI_4;
    let k = (heading_rad / eighth).round().rem_euclid(8.0) as usize;
    ARROWS[k % 8]
}

/// Cells on the segment from `a` to `b` (cell units), for patrol lines and trails.
pub fn segment_cells(a: (f64, f64), b: (f64, f64)) -> Vec<Cell> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let n = (dx.abs().max(dy.abs()) * 2.0).ceil().max(1.0) as usize;
    let mut out: Vec<Cell> = Vec::with_capacity(n + 1);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let c = Cell::new((a.0 + dx * t).floor() as i32, (a.1 + dy * t).floor() as i32);
        if out.last() != Some(&c) {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn arrows_follow_the_world_frame() {
        assert_eq!(heading_arrow(0.0), '→');
        assert_eq!(heading_arrow(PI / 2.0), '↓');
        assert_eq!(heading_arrow(PI), '←');
        assert_eq!(heading_arrow(-PI / 2.0), '↑');
        assert_eq!(heading_arrow(-PI / 4.0), '↗');
        assert_eq!(heading_arrow(2.0 * PI + 0.1), '→');
    }

    #[test]
    fn segments_are_connected() {
        let cells = segment_cells((0.5, 0.5), (4.5, 2.5));
        assert_eq!(cells.first(), Some(&Cell::new(0, 0)));
        assert_eq!(cells.last(), Some(&Cell::new(4, 2)));
        for w in cells.windows(2) {
            assert!(w[0].chebyshev(w[1]) <= 1);
        }
    }
}
