//! The dynamic obstacles' own controllers (seed sec. 4.4, Eq. 13-14, Table 4): each
//! patrol follows its red line with its 6-sensor row and turns at the green end markers.
//! Also the patrols' known lines and cruise speeds, for the `lines` prediction (the host's
//! knowledge of the patrols it programmed).

use super::cache::{ExecCache, PatrolImage};
use super::params::ExecutionParams;
use super::world::ExecWorld;
use crate::control::patrol::{LineGeometry, Patroller};
use crate::control::sensors::Raster;
use crate::predict::Line;
use crate::robot::{MotorCommand, Pose};
use nalgebra::Vector2;
use std::sync::Arc;

pub(crate) struct Patrols {
    /// Each patrol's line image (shared with the other executions) and its driver.
    drivers: Vec<(Arc<Raster>, Patroller)>,
    /// Each line's cell centres, m.
    pub lines: Vec<Line>,
    /// Each patrol's cruise speed, m/s.
    pub speeds: Vec<f64>,
}

impl Patrols {
    pub fn new(world: &ExecWorld, params: &ExecutionParams, cache: &ExecCache) -> Self {
        let (gw, gh) = (world.grid.width(), world.grid.height());
        let cs = world.cell_size_m;
        let p = &params.patrol;
        let geometry = LineGeometry {
            front_px: p.sensor_front_px,
            spacing_px: p.sensor_spacing_px,
        };
        let px_per_cell = params.follow.px_per_cell;
        let mut out = Patrols {
            drivers: Vec::new(),
            lines: Vec::new(),
            speeds: Vec::new(),
        };
        for line in world.patrols {
            let r = cache.patrol_image(&PatrolImage {
                grid_width: gw,
                grid_height: gh,
                px_per_cell,
                cell_size_m: cs,
                line: line.cells.clone(),
                line_width_px: params.follow.line_width_px,
                marker_half_px: p.marker_half_px,
                marker_depth_px: p.marker_depth_px,
            });
            let mut g = p.gains();
            g.motor_initial = line.drive.command_for_speed(line.speed_mps);
            out.drivers.push((r, Patroller::new(g, geometry)));
            out.lines.push(Line::new(
                line.cells
                    .iter()
                    .map(|&c| {
                        let (x, y) = c.centre_m(cs);
                        Vector2::new(x, y)
                    })
                    .collect(),
            ));
            out.speeds.push(line.speed_mps);
        }
        out
    }

    pub fn len(&self) -> usize {
        self.drivers.len()
    }

    /// One tick of every patrol at `poses` (robot k + 1 is patrol k): its command and its
    /// Eq. 14 error, appended to `commands` and `errors`.
    pub fn step(
        &mut self,
        poses: &[Pose],
        commands: &mut Vec<MotorCommand>,
        errors: &mut Vec<Option<f64>>,
    ) {
        for (k, (r, p)) in self.drivers.iter_mut().enumerate() {
            let s = p.step(r, poses[k + 1]);
            commands.push(MotorCommand {
                robot: (k + 1) as u8,
                left: s.left,
                right: s.right,
            });
            errors.push(s.measured);
        }
    }
}
