//! What the AMR's avoider predicts for the routes and moves others propose: the
//! executor's veto of a planner's new route (against how well the route driven now can be
//! kept clear), and the hazard a planner's online decision weighs; all by the same
//! prediction along the patrols' lines as the avoider's own candidates.

use super::{AmrController, Sight};
use crate::control::avoid::{Motion, PatrolTrack, Scene, heading_conflict_s, route_conflict_s};
use crate::control::route::Progress;
use crate::grid::Cell;
use nalgebra::Vector2;

/// A scene's static-obstacle test for these judgements: the planner and the executor
/// propose free cells, so only the patrols are judged.
fn anywhere(_: f64) -> bool {
    true
}

impl AmrController<'_> {
    /// When driving the route through `cells` (the first being the AMR's own cell) from
    /// where the AMR is now would first meet a patrol, s (infinite = clear): how the
    /// executor judges a route the planner proposes against the one it drives.
    pub fn route_conflict_s(&self, sight: &Sight<'_>, cells: &[Cell]) -> f64 {
        self.conflict_through(sight, cells.get(1..).unwrap_or_default(), false)
    }

    /// The first conflict driving from where the AMR is through the centres of `ahead`:
    /// at cruise speed, or (`best`) at the best of the speeds the avoider can slow to.
    fn conflict_through(&self, sight: &Sight<'_>, ahead: &[Cell], best: bool) -> f64 {
        let cs = self.cell_size_m;
        let mut pts = vec![(sight.pose.x_m, sight.pose.y_m)];
        pts.extend(ahead.iter().map(|&c| c.centre_m(cs)));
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
        let here = Vector2::new(sight.pose.x_m, sight.pose.y_m);
        let target = match route {
            [] => here,
            [c] if *c == own => here,
            [c] => {
                let (x, y) = c.centre_m(self.cell_size_m);
                Vector2::new(x, y)
            }
            // Judged as the avoider will drive it: at the best of the speeds it can slow
            // to along the route (a stop included), as the route driven is.
            _ => return self.conflict_through(sight, route, true),
        };
        let tracks = self.tracks(sight);
        heading_conflict_s(
            &self.p.avoid,
            &self.scene(sight, &|_| Vector2::zeros(), &tracks),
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
        route_conflict_s(&self.p.avoid, &self.scene(sight, &shift, &tracks), best)
    }

    /// The scene these judgements see: the AMR as it is, heading where it faces, moving by
    /// `shift` along its route.
    fn scene<'a>(
        &self,
        sight: &Sight<'_>,
        shift: &'a dyn Fn(f64) -> Vector2<f64>,
        tracks: &'a [PatrolTrack<'a>],
    ) -> Scene<'a> {
        Scene {
            amr: Motion {
                p: Vector2::new(sight.pose.x_m, sight.pose.y_m),
                v: sight.velocity,
            },
            heading: sight.pose.heading_rad,
            cruise_mps: self.cruise_mps,
            wanted: sight.pose.heading_rad,
            radius_m: self.p.amr_radius_m,
            shift,
            heading_free: &anywhere,
            patrols: tracks,
            active: None,
        }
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
