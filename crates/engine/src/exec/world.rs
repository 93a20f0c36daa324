//! The world an execution runs in: the grid, the patrols on their lines, and where every
//! robot starts (the AMR on the start cell, patrol k at a seeded phase of its cycle).

use super::params::ExecutionParams;
use crate::grid::{Cell, Grid};
use crate::robot::Pose;
use crate::robot::kinematics::DriveParams;
use crate::robot::sim::{SimBackend, SimParams, SimRobot};
use nalgebra::Vector2;

/// A dynamic obstacle: a polyline of cells it drives back and forth (ping-pong at the end
/// markers), and its cruise speed, m/s. The experiment builds it from a
/// `[[dynamic_obstacle]]` ([`ExecutionParams::patrol_speed_mps`]: without a `speed`, Table
/// 4's motor initial 70, which is 0.276 m/s).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PatrolLine {
    pub cells: Vec<Cell>,
    pub speed_mps: f64,
    /// The patrol car's own drive train (`[[robot.car_drive]]` where identified): the motor
    /// command that gives `speed_mps` is this car's.
    #[serde(skip)]
    pub drive: DriveParams,
}

/// The world the path runs in.
#[derive(Debug, Clone, Copy)]
pub struct ExecWorld<'a> {
    /// The static grid the path was planned on (C-space).
    pub grid: &'a Grid,
    /// Side of a cell, m.
    pub cell_size_m: f64,
    /// Dynamic obstacles, robots 1.. of the backend in this order.
    pub patrols: &'a [PatrolLine],
}

/// Pose at the first cell of a polyline, facing along its first segment (east if none).
pub fn start_pose(cells: &[Cell], cell_size_m: f64) -> Pose {
    let (x, y) = cells
        .first()
        .map_or((0.0, 0.0), |&c| c.centre_m(cell_size_m));
    let heading = cells
        .iter()
        .skip(1)
        .find(|&&c| c != cells[0])
        .map_or(0.0, |&c| {
            f64::from(c.y - cells[0].y).atan2(f64::from(c.x - cells[0].x))
        });
    Pose {
        x_m: x,
        y_m: y,
        heading_rad: heading,
    }
}

/// The pose of a patrol at `phase` (a fraction 0..1 of its back-and-forth cycle; wrapped)
/// on its polyline `cells`: phase 0 starts the outbound leg, 0.5 the return leg, facing
/// along the direction of travel. The obstacle turns around when its sensor row, which
/// is `front_m` ahead of its centre, meets an end marker, so its centre travels between
/// `front_m` from either end: the cycle is laid over that stretch (CHOICE). A line shorter
/// than `2 front_m`, or a single cell, gives its first cell facing along it.
pub fn patrol_pose_at_phase(cells: &[Cell], cell_size_m: f64, front_m: f64, phase: f64) -> Pose {
    let pts: Vec<Vector2<f64>> = cells
        .iter()
        .map(|&c| {
            let (x, y) = c.centre_m(cell_size_m);
            Vector2::new(x, y)
        })
        .collect();
    let total: f64 = pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    let span = total - 2.0 * front_m;
    if !(span > 0.0 && phase.is_finite()) {
        return start_pose(cells, cell_size_m);
    }
    let f = phase.rem_euclid(1.0);
    let (s, forward) = if f < 0.5 {
        (front_m + 2.0 * f * span, true)
    } else {
        (front_m + 2.0 * (1.0 - f) * span, false)
    };
    // Walk the polyline to arc length s.
    let mut left = s;
    for w in pts.windows(2) {
        let seg = w[1] - w[0];
        let l = seg.norm();
        if l <= 1e-12 {
            continue;
        }
        if left <= l {
            let p = w[0] + seg * (left / l);
            let dir = if forward { seg } else { -seg };
            return Pose {
                x_m: p.x,
                y_m: p.y,
                heading_rad: dir.y.atan2(dir.x),
            };
        }
        left -= l;
    }
    start_pose(cells, cell_size_m)
}

/// Where a run starts: the AMR (robot 0) at the start cell's centre facing along the first
/// path segment; patrol k (robot k + 1) at `phases[k]` of its cycle
/// ([`patrol_pose_at_phase`]), or without a phase (`None`, or no entry) at the start of its
/// line facing along it.
pub fn start_poses(
    path: &[Cell],
    world: &ExecWorld,
    params: &ExecutionParams,
    phases: &[Option<f64>],
) -> Vec<Pose> {
    let front_m = params.patrol.sensor_front_px * world.cell_size_m / params.follow.px_per_cell;
    std::iter::once(start_pose(path, world.cell_size_m))
        .chain(world.patrols.iter().enumerate().map(
            |(k, p)| match phases.get(k).copied().flatten() {
                Some(f) => patrol_pose_at_phase(&p.cells, world.cell_size_m, front_m, f),
                None => start_pose(&p.cells, world.cell_size_m),
            },
        ))
        .collect()
}

/// A simulated world for a run of `path`: the robots at their [`start_poses`] (patrol `k`
/// at `phases[k]` of its cycle), the simulator's noise drawn from `seed`.
pub fn sim_backend(
    path: &[Cell],
    world: &ExecWorld,
    params: &ExecutionParams,
    sim: &SimParams,
    seed: u64,
    phases: &[Option<f64>],
) -> SimBackend {
    sim_backend_at(
        world,
        params,
        sim,
        seed,
        &start_poses(path, world, params, phases),
    )
}

/// A simulated world with robot k at `poses[k]` (the AMR first).
pub fn sim_backend_at(
    world: &ExecWorld,
    params: &ExecutionParams,
    sim: &SimParams,
    seed: u64,
    poses: &[Pose],
) -> SimBackend {
    let robots = poses
        .iter()
        .enumerate()
        .map(|(k, &pose)| {
            let r = if k == 0 {
                params.amr_radius_m
            } else {
                params.obstacle_radius_m
            };
            SimRobot::new(pose, r)
        })
        .collect();
    SimBackend::new(
        world.grid.clone(),
        world.cell_size_m,
        sim.clone(),
        robots,
        seed,
    )
}
