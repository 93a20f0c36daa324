//! What the AMR's avoider predicts for the routes and moves others propose: the
//! executor's veto of a planner's new route (against how well the route driven now can be
//! kept clear), and the hazard a planner's online decision weighs; all by the same
//! prediction along the patrols' lines as the avoider's own candidates.

use super::{AmrController, Sight};
use crate::control::avoid::{Motion, PatrolTrack, Scene, heading_conflict_s, route_conflict_s};
use crate::control::route::Progress;
use crate::grid::Cell;
use nalgebra::Vector2;

impl AmrController<'_> {
    /// When driving the route through `cells` (the first being the AMR's own cell) from
    /// where the AMR is now would first meet a patrol, s (infinite = clear): how the
    /// executor judges a route the planner proposes against the one it drives.
    pub fn route_conflict_s(&self, sight: &Sight<'_>, cells: &[Cell]) -> f64 {
        self.route_conflict_at(sight, cells, false)
    }

    fn route_conflict_at(&self, sight: &Sight<'_>, cells: &[Cell], best: bool) -> f64 {
        let cs = self.cell_size_m;
        let centre = |c: Cell| ((f64::from(c.x) + 0.5) * cs, (f64::from(c.y) + 0.5) * cs);
        let mut pts = vec![(sight.pose.x_m, sight.pose.y_m)];
        pts.extend(cells.iter().skip(1).map(|&c| centre(c)));
        self.conflict_along(sight, &Progress::new(&pts), 0.0, best)
    }

    /// The latest first conflict the avoider can get on the route driven now, slowing
    /// down along it or stopping (infinite = one of them is clear).
    pub fn current_conflict_s(&mut self, sight: &Sight<'_>) -> f64 {
        let along = self.progress.update((sight.pose.x_m, sight.pose.y_m));
        self.conflict_along(sight, &self.progress.clone(), along, true)
    }

    /// The hazard of driving `route` from where the AMR is, in cell `own`: see
    /// [`crate::plan::Situation::hazard`].
    pub fn hazard_s(&self, sight: &Sight<'_>, route: &[Cell], own: Cell) -> f64 {
        let c = match route {
            [] => own,
            [c] => *c,
            _ => {
                let cells: Vec<Cell> = std::iter::once(own).chain(route.iter().copied()).collect();
                // Judged as the avoider will drive it: at the best of the speeds it can
                // slow to along the route (a stop included), as the route driven is.
                return self.route_conflict_at(sight, &cells, true);
            }
        };
        let cs = self.cell_size_m;
        let here = Vector2::new(sight.pose.x_m, sight.pose.y_m);
        let target = if c == own {
            here
        } else {
            Vector2::new((f64::from(c.x) + 0.5) * cs, (f64::from(c.y) + 0.5) * cs)
        };
        let tracks = self.tracks(sight);
        heading_conflict_s(
            &self.p.avoid,
            &Scene {
                amr: Motion {
                    p: here,
                    v: sight.velocity,
                },
                heading: sight.pose.heading_rad,
                cruise_mps: self.cruise_mps,
                wanted: sight.pose.heading_rad,
                radius_m: self.p.amr_radius_m,
                shift: &|_| Vector2::zeros(),
                heading_free: &|_| true,
                patrols: &tracks,
                active: None,
            },
            target,
        )
    }

    fn conflict_along(
        &self,
        sight: &Sight<'_>,
        progress: &Progress,
        along: f64,
        best: bool,
    ) -> f64 {
        let here = progress.point_at(along);
        let shift = |d: f64| {
            let q = progress.point_at(along + d);
            Vector2::new(q.0 - here.0, q.1 - here.1)
        };
        let tracks = self.tracks(sight);
        route_conflict_s(
            &self.p.avoid,
            &Scene {
                amr: Motion {
                    p: Vector2::new(sight.pose.x_m, sight.pose.y_m),
                    v: sight.velocity,
                },
                heading: sight.pose.heading_rad,
                cruise_mps: self.cruise_mps,
                wanted: sight.pose.heading_rad,
                radius_m: self.p.amr_radius_m,
                shift: &shift,
                heading_free: &|_| true,
                patrols: &tracks,
                active: None,
            },
            best,
        )
    }

    /// The patrols as judged: released ones at constant velocity (no line).
    pub(super) fn tracks<'a>(&self, sight: &Sight<'a>) -> Vec<PatrolTrack<'a>> {
        sight
            .tracks
            .iter()
            .enumerate()
            .map(|(k, t)| PatrolTrack {
                line: if self.released.contains(&k) {
                    &[]
                } else {
                    t.line
                },
                ..t.clone()
            })
            .collect()
    }
}
