//! The dynamic obstacles' own controllers (seed sec. 4.4, Eq. 13-14, Table 4): each
//! patrol follows its red line with its 6-sensor row and turns at the green end markers.
//! Also what the AMR knows of the patrols: their lines and cruise speeds.

use super::params::ExecutionParams;
use super::world::ExecWorld;
use crate::control::avoid::{Motion, PatrolTrack};
use crate::control::patrol::{LineGeometry, Patroller};
use crate::control::route::distance_to_polyline;
use crate::control::sensors::Raster;
use crate::grid::{Cell, Grid};
use crate::robot::{MotorCommand, Pose};
use nalgebra::Vector2;

pub(crate) struct Patrols {
    drivers: Vec<(Raster, Patroller)>,
    /// Each line's cell centres, m.
    lines: Vec<Vec<Vector2<f64>>>,
    /// Each patrol's cruise speed, m/s.
    speeds: Vec<f64>,
    radius_m: f64,
}

impl Patrols {
    pub fn new(world: &ExecWorld, params: &ExecutionParams) -> Self {
        let (gw, gh) = (world.grid.width(), world.grid.height());
        let cs = world.cell_size_m;
        let geometry = LineGeometry {
            front_px: params.obstacle_sensor_front_px,
            spacing_px: params.obstacle_sensor_spacing_px,
        };
        let table4_mps = params
            .drive
            .wheel_speed_mps(params.obstacle_motor_initial.round() as i16);
        let mut drivers = Vec::new();
        let mut lines = Vec::new();
        let mut speeds = Vec::new();
        for p in world.patrols {
            let r = Raster::for_patrol(
                gw,
                gh,
                params.px_per_cell,
                cs,
                &p.cells,
                params.line_width_px,
                params.marker_half_px,
                params.marker_depth_px,
            );
            let mut g = params.obstacle_gains();
            if let Some(v) = p.speed_mps {
                g.motor_initial = params.drive.command_for_speed(v);
            }
            drivers.push((r, Patroller::new(g, geometry)));
            lines.push(
                p.cells
                    .iter()
                    .map(|&c| {
                        let (x, y) = c.centre_m(cs);
                        Vector2::new(x, y)
                    })
                    .collect(),
            );
            speeds.push(p.speed_mps.unwrap_or(table4_mps));
        }
        Patrols {
            drivers,
            lines,
            speeds,
            radius_m: params.obstacle_radius_m,
        }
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

    /// The cells of patrol `k`'s corridor: every free cell whose centre is within
    /// `half_width_m` of its line (the band it sweeps, enlarged by the AMR's radius).
    pub fn corridor_cells(
        &self,
        k: usize,
        grid: &Grid,
        cell_size_m: f64,
        half_width_m: f64,
    ) -> Vec<Cell> {
        let Some(line) = self.lines.get(k) else {
            return Vec::new();
        };
        let pts: Vec<(f64, f64)> = line.iter().map(|p| (p.x, p.y)).collect();
        let reach = (half_width_m / cell_size_m).ceil() as i32 + 1;
        let (mut x0, mut y0, mut x1, mut y1) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
        for p in line {
            let c = Cell::new(
                (p.x / cell_size_m).floor() as i32,
                (p.y / cell_size_m).floor() as i32,
            );
            (x0, y0) = (x0.min(c.x - reach), y0.min(c.y - reach));
            (x1, y1) = (x1.max(c.x + reach), y1.max(c.y + reach));
        }
        let mut out = Vec::new();
        for y in y0..=y1 {
            for x in x0..=x1 {
                let c = Cell::new(x, y);
                if grid.is_free(c)
                    && distance_to_polyline(c.centre_m(cell_size_m), &pts) < half_width_m
                {
                    out.push(c);
                }
            }
        }
        out
    }

    /// The patrols as the AMR's avoider sees them: motion and radius, and on their lines.
    pub fn tracks<'a>(&'a self, motions: &[Motion]) -> Vec<PatrolTrack<'a>> {
        motions
            .iter()
            .enumerate()
            .map(|(k, m)| PatrolTrack {
                line: &self.lines[k],
                motion: *m,
                speed_mps: self.speeds[k],
                radius_m: self.radius_m,
            })
            .collect()
    }
}
