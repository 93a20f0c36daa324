//! The collision test for backends that detect none themselves (a real link): the AMR's
//! observed centre on a blocked cell or off the map, or its disc overlapping a patrol's.

use super::params::ExecutionParams;
use super::world::ExecWorld;
use crate::grid::Cell;
use crate::robot::{Collision, Contact, Pose};

/// Pose-based collision check for backends that detect none themselves.
pub(crate) fn pose_collision(
    world: &ExecWorld,
    params: &ExecutionParams,
    poses: &[Pose],
    time_s: f64,
) -> Option<Collision> {
    let amr = poses.first()?;
    let cs = world.cell_size_m;
    let cell = Cell::containing(amr.x_m, amr.y_m, cs);
    if !world.grid.in_bounds(cell) {
        return Some(Collision {
            time_s,
            robot: 0,
            with: Contact::Boundary,
        });
    }
    if world.grid.is_blocked(cell) {
        return Some(Collision {
            time_s,
            robot: 0,
            with: Contact::Static(cell),
        });
    }
    for (i, o) in poses.iter().enumerate().skip(1) {
        if (o.x_m - amr.x_m).hypot(o.y_m - amr.y_m) < params.amr_radius_m + params.obstacle_radius_m
        {
            return Some(Collision {
                time_s,
                robot: 0,
                with: Contact::Robot(i as u8),
            });
        }
    }
    None
}
