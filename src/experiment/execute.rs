//! Executing a planned path on robots (seed sec. 4, 4.4-4.5): the AMR follows the path
//! with the 24-sensor PID follower, dynamic obstacles patrol their lines with the 6-sensor
//! PID, and the collision cone makes the AMR turn or slow for a threatening obstacle.
//!
//! The loop runs on any [`Backend`] (the simulator or the micro:bit link), at a fixed
//! control rate: observe -> metrics and end checks -> controllers -> command -> advance.
//!
//! Metrics (seed sec. 4, Eq. 5): time taken on the backend's clock; distance travelled =
//! sum of the Euclidean steps between the AMR positions observed at successive ticks, in
//! metres and in image pixels (the seed's "units": `px_per_cell` per cell); deviation = the
//! distance from the AMR's centre to the planned polyline (cell centres) at every tick,
//! mean and max; clearance = the gap between the AMR's disc and an obstacle's disc.
//! Success = target area reached, no collision of the AMR, within the time limit.

use crate::control::avoid::{
    AvoidParams, Avoidance, Motion, PatrolTrack, corridor_yield, decide, path_speed,
};
use crate::control::follow::{Follower, target_reached};
use crate::control::patrol::{LineGeometry, Patroller};
use crate::control::pid::PidGains;
use crate::control::sensors::{RING_STEP_RAD, Raster};
use crate::grid::{Cell, Grid};
use crate::robot::kinematics::{DriveParams, wrap_angle};
use crate::robot::sim::{SimBackend, SimParams, SimRobot};
use crate::robot::{Backend, Collision, Contact, MotorCommand, Pose};
use nalgebra::Vector2;
use std::io::Write;
use std::time::Instant;

/// The `[execution]` table of an experiment file. Every field has a default; units are in
/// the names or the docs. SEED = seed paper value, CHOICE = ours (docs/algorithms.md).
///
/// ```toml
/// [execution]
/// control_rate_hz = 20.0
/// time_limit_s = 120.0
/// amr_motor_initial = 100.0
/// [execution.avoid]
/// max_turn_rad = 0.785
/// ```
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExecutionParams {
    /// Control ticks per second, Hz (CHOICE 20).
    pub control_rate_hz: f64,
    /// A run that has not reached the target after this long fails, s (CHOICE 120).
    pub time_limit_s: f64,
    /// Image pixels per grid cell of the "final image" (CHOICE 10).
    pub px_per_cell: f64,
    /// Width of the drawn path lines, px (CHOICE 4).
    pub line_width_px: f64,
    /// Radius of the AMR's 24-sensor ring, px (CHOICE 10, one cell).
    pub ring_radius_px: f64,
    /// The AMR's line continues this far past the target, px; negative = the ring radius
    /// (CHOICE -1, so the ring radius).
    pub end_extension_px: f64,
    /// When no ring sensor sees the line (the AMR is off the path by more than the ring
    /// radius, e.g. after avoiding), it heads for the planned path's point this far ahead
    /// of its nearest point, m; 0 = keep the last error, a search turn (CHOICE 0.1).
    pub rejoin_lookahead_m: f64,
    /// With the rejoin on, the ring's direction (Eq. 9) is also replaced by the rejoin's
    /// when they differ by more than this, rad: the ring alone would follow a path that
    /// doubles back (a dodge walked on the grid) back toward the start (CHOICE 1.571, 90
    /// degrees).
    pub ring_override_rad: f64,
    /// Target area radius around the goal cell's centre, m (CHOICE 0.05).
    pub target_radius_m: f64,
    /// Disc radius of the AMR for robot-robot contacts and the cone, m (CHOICE 0.05).
    pub amr_radius_m: f64,
    /// Disc radius of a dynamic obstacle, m (CHOICE 0.05).
    pub obstacle_radius_m: f64,
    /// AMR PID (SEED Table 3: 20, 0, 3, motor initial 100).
    pub amr_kp: f64,
    pub amr_ki: f64,
    pub amr_kd: f64,
    pub amr_motor_initial: f64,
    /// Dynamic obstacle PID (SEED Table 4: 20, 0, 3, motor initial 70; a patrol line's
    /// own `speed_mps` overrides the motor initial).
    pub obstacle_kp: f64,
    pub obstacle_ki: f64,
    pub obstacle_kd: f64,
    pub obstacle_motor_initial: f64,
    /// The obstacle's sensor row: distance ahead of its centre, px (CHOICE 8).
    pub obstacle_sensor_front_px: f64,
    /// Spacing of the obstacle's 6 sensors, px (CHOICE 2).
    pub obstacle_sensor_spacing_px: f64,
    /// Half length of the end markers across a patrol line, px (CHOICE 10).
    pub marker_half_px: f64,
    /// Simulator: longest integration sub-step, s (CHOICE 0.005).
    pub substep_s: f64,
    /// Simulator: relative wheel-speed noise, standard deviation (CHOICE 0).
    pub wheel_noise_rel: f64,
    /// Simulator: observed position noise per axis, m (CHOICE 0).
    pub pose_noise_m: f64,
    /// Simulator: observed heading noise, rad (CHOICE 0).
    pub heading_noise_rad: f64,
    /// Simulator: disc radius checked against static cells, m (CHOICE 0: C-space grid).
    pub static_radius_m: f64,
    /// Simulator: real-time pacing factor for the console, 0 = off (CHOICE 0).
    pub pacing: f64,
    /// Drop the zigzags of the route before driving it: a cell whose predecessor and
    /// successor are 8-neighbours (a diagonal step only where both cells beside it are
    /// free, as A* moves) is a detour the line follower overshoots, near a block's corner
    /// into the block (CHOICE true). Start and goal are kept.
    pub smooth_zigzags: bool,
    /// Drive train (Tiny:bit).
    pub drive: DriveParams,
    /// Collision cone.
    pub avoid: AvoidParams,
}

impl Default for ExecutionParams {
    fn default() -> Self {
        let sim = SimParams::default();
        ExecutionParams {
            control_rate_hz: 20.0,
            time_limit_s: 120.0,
            px_per_cell: 10.0,
            line_width_px: 4.0,
            ring_radius_px: 10.0,
            end_extension_px: -1.0,
            rejoin_lookahead_m: 0.1,
            ring_override_rad: std::f64::consts::FRAC_PI_2,
            target_radius_m: 0.05,
            amr_radius_m: 0.05,
            obstacle_radius_m: 0.05,
            amr_kp: PidGains::AMR.kp,
            amr_ki: PidGains::AMR.ki,
            amr_kd: PidGains::AMR.kd,
            amr_motor_initial: PidGains::AMR.motor_initial,
            obstacle_kp: PidGains::OBSTACLE.kp,
            obstacle_ki: PidGains::OBSTACLE.ki,
            obstacle_kd: PidGains::OBSTACLE.kd,
            obstacle_motor_initial: PidGains::OBSTACLE.motor_initial,
            obstacle_sensor_front_px: 8.0,
            obstacle_sensor_spacing_px: 2.0,
            marker_half_px: 10.0,
            substep_s: sim.substep_s,
            wheel_noise_rel: sim.wheel_noise_rel,
            pose_noise_m: sim.pose_noise_m,
            heading_noise_rad: sim.heading_noise_rad,
            static_radius_m: sim.static_radius_m,
            pacing: sim.pacing,
            smooth_zigzags: true,
            drive: DriveParams::default(),
            avoid: AvoidParams::default(),
        }
    }
}

impl ExecutionParams {
    pub fn amr_gains(&self) -> PidGains {
        PidGains {
            kp: self.amr_kp,
            ki: self.amr_ki,
            kd: self.amr_kd,
            motor_initial: self.amr_motor_initial,
        }
    }

    pub fn obstacle_gains(&self) -> PidGains {
        PidGains {
            kp: self.obstacle_kp,
            ki: self.obstacle_ki,
            kd: self.obstacle_kd,
            motor_initial: self.obstacle_motor_initial,
        }
    }

    pub fn sim_params(&self) -> SimParams {
        SimParams {
            substep_s: self.substep_s,
            wheel_noise_rel: self.wheel_noise_rel,
            pose_noise_m: self.pose_noise_m,
            heading_noise_rad: self.heading_noise_rad,
            static_radius_m: self.static_radius_m,
            pacing: self.pacing,
        }
    }

    /// Check ranges; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("control_rate_hz", self.control_rate_hz),
            ("time_limit_s", self.time_limit_s),
            ("px_per_cell", self.px_per_cell),
            ("line_width_px", self.line_width_px),
            ("ring_radius_px", self.ring_radius_px),
            ("target_radius_m", self.target_radius_m),
            ("substep_s", self.substep_s),
            ("drive.max_speed_mps", self.drive.max_speed_mps),
            ("drive.wheel_base_m", self.drive.wheel_base_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("execution.{name} must be > 0, found {v}"));
            }
        }
        let non_negative = [
            ("amr_radius_m", self.amr_radius_m),
            ("obstacle_radius_m", self.obstacle_radius_m),
            ("wheel_noise_rel", self.wheel_noise_rel),
            ("pose_noise_m", self.pose_noise_m),
            ("heading_noise_rad", self.heading_noise_rad),
            ("static_radius_m", self.static_radius_m),
            ("pacing", self.pacing),
            ("rejoin_lookahead_m", self.rejoin_lookahead_m),
            ("ring_override_rad", self.ring_override_rad),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("execution.{name} must be >= 0, found {v}"));
            }
        }
        if !(0..255).contains(&self.drive.dead_band) {
            return Err(format!(
                "execution.drive.dead_band must be in 0..=254, found {}",
                self.drive.dead_band
            ));
        }
        Ok(())
    }

    fn end_extension(&self) -> f64 {
        if self.end_extension_px < 0.0 {
            self.ring_radius_px
        } else {
            self.end_extension_px
        }
    }
}

/// A dynamic obstacle: a polyline of cells it drives back and forth (ping-pong at the end
/// markers), and its speed (m/s; `None` = the obstacle motor initial of Table 4, 70, which
/// is 0.276 m/s).
/// (Built by the experiment spec; `Cell` has no `Deserialize`.)
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PatrolLine {
    pub cells: Vec<Cell>,
    pub speed_mps: Option<f64>,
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

/// Why an execution failed.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum FailureReason {
    /// The AMR touched something.
    Collision(Collision),
    /// The target area was not reached within `time_limit_s`.
    TimeLimit,
    /// Nothing to follow.
    EmptyPath,
    /// The backend reported an error; `link_lost` when it was
    /// [`BackendError::LinkLost`](crate::robot::BackendError::LinkLost).
    Backend { message: String, link_lost: bool },
}

impl FailureReason {
    fn backend(e: &crate::robot::BackendError) -> Self {
        FailureReason::Backend {
            message: e.to_string(),
            link_lost: matches!(e, crate::robot::BackendError::LinkLost(_)),
        }
    }

    /// Whether the robot link was lost (later executions on it are not attempted).
    pub fn is_link_lost(&self) -> bool {
        matches!(
            self,
            FailureReason::Backend {
                link_lost: true,
                ..
            }
        )
    }
}

impl std::fmt::Display for FailureReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FailureReason::Collision(c) => match c.with {
                Contact::Static(cell) => write!(
                    f,
                    "collision with a static obstacle at {cell} after {:.2} s",
                    c.time_s
                ),
                Contact::Boundary => write!(f, "left the map after {:.2} s", c.time_s),
                Contact::Robot(r) => {
                    let other = if c.robot == 0 { r } else { c.robot };
                    write!(
                        f,
                        "collision with dynamic obstacle {other} after {:.2} s",
                        c.time_s
                    )
                }
            },
            FailureReason::TimeLimit => write!(f, "target not reached within the time limit"),
            FailureReason::EmptyPath => write!(f, "empty path"),
            FailureReason::Backend { message, .. } => write!(f, "backend: {message}"),
        }
    }
}

/// The result of one execution.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ExecutionOutcome {
    /// Target area reached, no collision, within the time limit.
    pub success: bool,
    pub failure: Option<FailureReason>,
    /// Backend clock from the first observation to the end, s.
    pub time_taken_s: f64,
    /// Eq. 5 over the AMR's observed positions, m.
    pub distance_m: f64,
    /// The same in image pixels (the seed's "units").
    pub distance_px: f64,
    /// Distance from the AMR to the planned polyline, mean and max over ticks, m.
    pub mean_deviation_m: f64,
    pub max_deviation_m: f64,
    /// Smallest gap between the AMR's disc and a dynamic obstacle's, m (None without
    /// obstacles; negative = overlap).
    pub min_clearance_m: Option<f64>,
    /// Collisions involving the AMR.
    pub collisions: Vec<Collision>,
    /// Control ticks run.
    pub ticks: u64,
    /// Ticks in which the collision cone steered (turn or slow).
    pub avoid_ticks: u64,
    /// Wall-clock seconds the execution took (simulated / wall = speed-up).
    pub wall_time_s: f64,
}

impl ExecutionOutcome {
    /// Simulated seconds per wall second.
    pub fn speed_ratio(&self) -> f64 {
        self.time_taken_s / self.wall_time_s.max(1e-12)
    }
}

/// What the AMR's controller did in a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    Follow,
    AvoidTurn,
    AvoidSlow,
}

impl Mode {
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Follow => "follow",
            Mode::AvoidTurn => "avoid-turn",
            Mode::AvoidSlow => "avoid-slow",
        }
    }
}

/// One control tick, for `--trace FILE`.
#[derive(Debug, Clone, PartialEq)]
pub struct TickRecord {
    pub tick: u64,
    /// Backend clock since the start, s.
    pub time_s: f64,
    /// Observed poses, robot 0 first.
    pub poses: Vec<Pose>,
    /// Commands sent this tick, robot 0 first.
    pub commands: Vec<MotorCommand>,
    /// Sensor error per robot (Eq. 9 for the AMR, Eq. 14 for obstacles); None = nothing
    /// detected (or an obstacle turning around).
    pub errors: Vec<Option<f64>>,
    pub mode: Mode,
    /// The AMR's distance to the planned path, m.
    pub deviation_m: f64,
}

impl TickRecord {
    /// CSV header for `robots` robots: `tick,time_s,mode,deviation_m`, then per robot i
    /// `r{i}_x_m,r{i}_y_m,r{i}_heading_rad,r{i}_left,r{i}_right,r{i}_error`.
    pub fn csv_header(robots: usize) -> Vec<String> {
        let mut h: Vec<String> = ["tick", "time_s", "mode", "deviation_m"]
            .map(String::from)
            .to_vec();
        for i in 0..robots {
            for f in ["x_m", "y_m", "heading_rad", "left", "right", "error"] {
                h.push(format!("r{i}_{f}"));
            }
        }
        h
    }

    /// CSV fields in the order of [`Self::csv_header`]; an absent error is empty.
    pub fn csv_row(&self) -> Vec<String> {
        let mut r = vec![
            self.tick.to_string(),
            format!("{:.4}", self.time_s),
            self.mode.as_str().to_string(),
            format!("{:.5}", self.deviation_m),
        ];
        for (i, p) in self.poses.iter().enumerate() {
            let cmd = self.commands.iter().find(|c| usize::from(c.robot) == i);
            r.push(format!("{:.5}", p.x_m));
            r.push(format!("{:.5}", p.y_m));
            r.push(format!("{:.5}", p.heading_rad));
            r.push(cmd.map_or(String::new(), |c| c.left.to_string()));
            r.push(cmd.map_or(String::new(), |c| c.right.to_string()));
            r.push(
                self.errors
                    .get(i)
                    .copied()
                    .flatten()
                    .map_or(String::new(), |e| format!("{e}")),
            );
        }
        r
    }
}

/// Streams tick records as CSV (header from the first record).
pub struct TraceWriter<W: Write> {
    csv: csv::Writer<W>,
    header: bool,
}

impl<W: Write> TraceWriter<W> {
    pub fn new(w: W) -> Self {
        TraceWriter {
            csv: csv::Writer::from_writer(w),
            header: false,
        }
    }

    pub fn write(&mut self, rec: &TickRecord) -> csv::Result<()> {
        if !self.header {
            self.csv
                .write_record(TickRecord::csv_header(rec.poses.len()))?;
            self.header = true;
        }
        self.csv.write_record(rec.csv_row())
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        self.csv.flush()
    }
}

/// Write a whole trace as CSV.
pub fn write_trace_csv<W: Write>(w: W, records: &[TickRecord]) -> csv::Result<()> {
    let mut t = TraceWriter::new(w);
    for r in records {
        t.write(r)?;
    }
    t.flush()?;
    Ok(())
}

/// Centre of a cell in metres.
pub fn cell_centre_m(c: Cell, cell_size_m: f64) -> (f64, f64) {
    (
        (f64::from(c.x) + 0.5) * cell_size_m,
        (f64::from(c.y) + 0.5) * cell_size_m,
    )
}

/// Pose at the first cell of a polyline, facing along its first segment (east if none).
pub fn start_pose(cells: &[Cell], cell_size_m: f64) -> Pose {
    let (x, y) = cells
        .first()
        .map_or((0.0, 0.0), |&c| cell_centre_m(c, cell_size_m));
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
            let (x, y) = cell_centre_m(c, cell_size_m);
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

/// Start phases (fractions 0..1 of the cycle, see [`patrol_pose_at_phase`]) for `count`
/// patrols, drawn uniformly and in order from a generator seeded with `world_seed` (the
/// runner's `world_seed(exp.seed, run)`, so that every planner of run k meets the same
/// patrols).
pub fn draw_patrol_phases(world_seed: u64, count: usize) -> Vec<f64> {
    use rand::{RngExt, SeedableRng};
    let mut rng = crate::Rng::seed_from_u64(world_seed ^ PHASE_SALT);
    (0..count).map(|_| rng.random::<f64>()).collect()
}

/// Mixed into the world seed for the execution phases, so that they are not the grid
/// level's draws (CHOICE).
const PHASE_SALT: u64 = 0x0E7E_C0DE_9A5E_0001;

/// Where a run starts: the AMR (robot 0) at the start cell's centre facing along the first
/// path segment; patrol k (robot k + 1) at `phases[k]` of its cycle
/// ([`patrol_pose_at_phase`]), or without a phase at the start of its line facing along it.
pub fn start_poses(
    path: &[Cell],
    world: &ExecWorld,
    params: &ExecutionParams,
    phases: &[f64],
) -> Vec<Pose> {
    let front_m = params.obstacle_sensor_front_px * world.cell_size_m / params.px_per_cell;
    std::iter::once(start_pose(path, world.cell_size_m))
        .chain(
            world
                .patrols
                .iter()
                .enumerate()
                .map(|(k, p)| match phases.get(k) {
                    Some(&f) => patrol_pose_at_phase(&p.cells, world.cell_size_m, front_m, f),
                    None => start_pose(&p.cells, world.cell_size_m),
                }),
        )
        .collect()
}

/// A simulated world for an experiment, the robots at [`start_poses`] without phases.
pub fn sim_backend(
    path: &[Cell],
    world: &ExecWorld,
    params: &ExecutionParams,
    seed: u64,
) -> SimBackend {
    sim_backend_with_phases(path, world, params, seed, &[])
}

/// [`sim_backend`] with patrol `k` starting at `phases[k]` of its cycle (see
/// [`start_poses`]).
pub fn sim_backend_with_phases(
    path: &[Cell],
    world: &ExecWorld,
    params: &ExecutionParams,
    seed: u64,
    phases: &[f64],
) -> SimBackend {
    let robots = start_poses(path, world, params, phases)
        .into_iter()
        .enumerate()
        .map(|(k, pose)| {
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
        params.drive.clone(),
        params.sim_params(),
        robots,
        seed,
    )
}

/// Distance from point p to the polyline `pts` (m).
fn distance_to_polyline(p: (f64, f64), pts: &[(f64, f64)]) -> f64 {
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
struct Progress {
    pts: Vec<(f64, f64)>,
    /// Arc length at each point.
    arc: Vec<f64>,
    s: f64,
}

impl Progress {
    fn new(pts: &[(f64, f64)]) -> Self {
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
    fn update(&mut self, p: (f64, f64)) -> f64 {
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
    fn point_at(&self, s: f64) -> (f64, f64) {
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

/// Whether the straight run of `check_m` from the AMR along heading `h` keeps at least
/// `clearance_m` from blocked cells and the map edge (sampled every quarter cell; the
/// first sample a quarter cell out, so a robot already near a wall may still turn away).
fn heading_free(world: &ExecWorld, amr: Pose, h: f64, check_m: f64, clearance_m: f64) -> bool {
    let cs = world.cell_size_m;
    let steps = (check_m / (0.25 * cs)).ceil().max(1.0) as usize;
    let (s, c) = h.sin_cos();
    let (w, hgt) = (
        world.grid.width() as f64 * cs,
        world.grid.height() as f64 * cs,
    );
    let r = clearance_m.max(0.0);
    (1..=steps).all(|k| {
        let d = check_m * k as f64 / steps as f64;
        let (x, y) = (amr.x_m + d * c, amr.y_m + d * s);
        if x - r < 0.0 || y - r < 0.0 || x + r >= w || y + r >= hgt {
            return false;
        }
        let (x0, x1) = (((x - r) / cs).floor() as i32, ((x + r) / cs).floor() as i32);
        let (y0, y1) = (((y - r) / cs).floor() as i32, ((y + r) / cs).floor() as i32);
        (y0..=y1).all(|cy| {
            (x0..=x1).all(|cx| {
                let cell = Cell::new(cx, cy);
                if world.grid.is_free(cell) {
                    return true;
                }
                let nx = x.clamp(f64::from(cx) * cs, f64::from(cx + 1) * cs);
                let ny = y.clamp(f64::from(cy) * cs, f64::from(cy + 1) * cs);
                (nx - x).hypot(ny - y) >= r && r > 0.0
            })
        })
    })
}

/// The route without its zigzags (see [`ExecutionParams::smooth_zigzags`]).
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

/// Pose-based collision check for backends that detect none themselves.
fn pose_collision(
    world: &ExecWorld,
    params: &ExecutionParams,
    poses: &[Pose],
    time_s: f64,
) -> Option<Collision> {
    let amr = poses.first()?;
    let cs = world.cell_size_m;
    let cell = Cell::new((amr.x_m / cs).floor() as i32, (amr.y_m / cs).floor() as i32);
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

/// Execute `path` (cells from start to goal) in `world` on `backend` at the control rate of
/// `params`, calling `trace` after every tick. The backend's robot 0 is the AMR and robots
/// 1.. are `world.patrols` in order. Always stops the motors before returning. Fails (never
/// panics) on an empty path, a collision of the AMR, the time limit or a backend error.
pub fn execute(
    path: &[Cell],
    world: &ExecWorld,
    backend: &mut dyn Backend,
    params: &ExecutionParams,
    mut trace: Option<&mut dyn FnMut(&TickRecord)>,
) -> ExecutionOutcome {
    let wall = Instant::now();
    let mut out = ExecutionOutcome {
        success: false,
        failure: None,
        time_taken_s: 0.0,
        distance_m: 0.0,
        distance_px: 0.0,
        mean_deviation_m: 0.0,
        max_deviation_m: 0.0,
        min_clearance_m: None,
        collisions: Vec::new(),
        ticks: 0,
        avoid_ticks: 0,
        wall_time_s: 0.0,
    };
    let smoothed;
    let path = if params.smooth_zigzags {
        smoothed = smooth_zigzags(world.grid, path);
        &smoothed[..]
    } else {
        path
    };
    let Some(&goal) = path.last() else {
        out.failure = Some(FailureReason::EmptyPath);
        return out;
    };
    let cs = world.cell_size_m;
    let (gw, gh) = (world.grid.width(), world.grid.height());
    let raster = Raster::for_path(
        gw,
        gh,
        params.px_per_cell,
        cs,
        path,
        params.line_width_px,
        params.end_extension(),
    );
    let px_per_m = raster.px_per_m();
    let geometry = LineGeometry {
        front_px: params.obstacle_sensor_front_px,
        spacing_px: params.obstacle_sensor_spacing_px,
    };
    let mut patrols: Vec<(Raster, Patroller)> = world
        .patrols
        .iter()
        .map(|p| {
            let r = Raster::for_patrol(
                gw,
                gh,
                params.px_per_cell,
                cs,
                &p.cells,
                params.line_width_px,
                params.marker_half_px,
            );
            let mut g = params.obstacle_gains();
            if let Some(v) = p.speed_mps {
                g.motor_initial = params.drive.command_for_speed(v);
            }
            (r, Patroller::new(g, geometry))
        })
        .collect();
    let mut follower = Follower::new(params.amr_gains(), params.ring_radius_px);
    let planned: Vec<(f64, f64)> = path.iter().map(|&c| cell_centre_m(c, cs)).collect();
    let goal_m = cell_centre_m(goal, cs);
    let dt = 1.0 / params.control_rate_hz;
    let nominal_speed = params
        .drive
        .wheel_speed_mps(params.amr_motor_initial.round() as i16);
    let mut seen_collisions = 0usize;
    let patrol_lines: Vec<Vec<Vector2<f64>>> = world
        .patrols
        .iter()
        .map(|p| {
            p.cells
                .iter()
                .map(|&c| {
                    let (x, y) = cell_centre_m(c, cs);
                    Vector2::new(x, y)
                })
                .collect()
        })
        .collect();
    // Each patrol's cruise speed (its base motor command), for the corridor yield.
    let patrol_speed: Vec<f64> = world
        .patrols
        .iter()
        .map(|p| {
            p.speed_mps.unwrap_or_else(|| {
                params
                    .drive
                    .wheel_speed_mps(params.obstacle_motor_initial.round() as i16)
            })
        })
        .collect();
    let mut active: Option<(usize, f64)> = None;
    let mut last_mode = Mode::Follow;
    let mut t0: Option<f64> = None;
    let mut prev: Option<(f64, Vec<Pose>)> = None;
    let mut deviation_sum = 0.0;
    let mut progress = Progress::new(&planned);
    let mut commands: Vec<MotorCommand> = Vec::with_capacity(1 + patrols.len());
    let mut errors: Vec<Option<f64>> = Vec::with_capacity(1 + patrols.len());

    let failure = loop {
        let obs = match backend.observe() {
            Ok(o) => o,
            Err(e) => break Some(FailureReason::backend(&e)),
        };
        if obs.poses.len() < 1 + patrols.len() {
            break Some(FailureReason::Backend {
                message: format!(
                    "{} robots observed, {} needed",
                    obs.poses.len(),
                    1 + patrols.len()
                ),
                link_lost: false,
            });
        }
        let start = *t0.get_or_insert(obs.time_s);
        let t = obs.time_s - start;
        out.time_taken_s = t;
        let amr = obs.poses[0];

        // Metrics: Eq. 5 distance, deviation, clearance.
        if let Some((_, pp)) = &prev {
            out.distance_m += (amr.x_m - pp[0].x_m).hypot(amr.y_m - pp[0].y_m);
        }
        let deviation = distance_to_polyline((amr.x_m, amr.y_m), &planned);
        deviation_sum += deviation;
        out.max_deviation_m = out.max_deviation_m.max(deviation);
        for o in &obs.poses[1..=patrols.len()] {
            let gap = (o.x_m - amr.x_m).hypot(o.y_m - amr.y_m)
                - params.amr_radius_m
                - params.obstacle_radius_m;
            out.min_clearance_m = Some(out.min_clearance_m.map_or(gap, |m: f64| m.min(gap)));
        }
        out.ticks += 1;

        // End checks: collision, target, time.
        match backend.collisions() {
            Some(list) => {
                for c in &list[seen_collisions..] {
                    if c.robot == 0 || c.with == Contact::Robot(0) {
                        out.collisions.push(*c);
                    }
                }
                seen_collisions = list.len();
            }
            None => {
                if let Some(c) = pose_collision(world, params, &obs.poses, obs.time_s) {
                    out.collisions.push(c);
                }
            }
        }
        if let Some(c) = out.collisions.first() {
            break Some(FailureReason::Collision(*c));
        }
        if target_reached(amr, goal_m.0, goal_m.1, params.target_radius_m) {
            break None;
        }
        if t >= params.time_limit_s {
            break Some(FailureReason::TimeLimit);
        }

        // Velocities from the previous observation (the camera gives poses only).
        let velocity = |i: usize| -> Vector2<f64> {
            match &prev {
                Some((tp, pp)) if obs.time_s > *tp => Vector2::new(
                    (obs.poses[i].x_m - pp[i].x_m) / (obs.time_s - tp),
                    (obs.poses[i].y_m - pp[i].y_m) / (obs.time_s - tp),
                ),
                _ => Vector2::zeros(),
            }
        };

        // Dynamic obstacles: patrol (Eq. 13-14, Table 4).
        commands.clear();
        errors.clear();
        commands.push(MotorCommand {
            robot: 0,
            left: 0,
            right: 0,
        });
        errors.push(None);
        for (k, (r, p)) in patrols.iter_mut().enumerate() {
            let s = p.step(r, obs.poses[k + 1]);
            commands.push(MotorCommand {
                robot: (k + 1) as u8,
                left: s.left,
                right: s.right,
            });
            errors.push(s.measured);
        }

        // AMR: the follower's wanted heading (Eq. 8-9 over the ring; when the ring sees no
        // line, toward the path `rejoin_lookahead_m` ahead), then the collision cone
        // (Eq. 15-21) on that wanted velocity; follow (Eq. 10-12, Table 3) unless it
        // threatens.
        let along = progress.update((amr.x_m, amr.y_m));
        let (measured, mut follow_error) = follower.error(&raster, amr);
        if params.rejoin_lookahead_m > 0.0 {
            let aim = progress.point_at(along + params.rejoin_lookahead_m);
            let bearing = (aim.1 - amr.y_m).atan2(aim.0 - amr.x_m);
            let aim_error = wrap_angle(bearing - amr.heading_rad) / RING_STEP_RAD;
            // The ring cannot tell the way along the line: where the path doubles back
            // (a dodge walked on the grid) it may lead the AMR back toward the start.
            let backward = measured.is_some_and(|e| {
                wrap_angle((e - aim_error) * RING_STEP_RAD).abs() > params.ring_override_rad
            });
            if measured.is_none() || backward {
                follow_error = aim_error.clamp(-11.0, 12.0);
                follower.set_last_error(follow_error);
            }
        }
        // The wanted heading for the cone: toward the path `rejoin_lookahead_m` ahead of
        // the nearest point (smoother than the ring's sensor direction on a zigzag path;
        // the ring's direction when that is off).
        let wanted = if params.rejoin_lookahead_m > 0.0 {
            let aim = progress.point_at(along + params.rejoin_lookahead_m);
            (aim.1 - amr.y_m).atan2(aim.0 - amr.x_m)
        } else {
            amr.heading_rad + follow_error * RING_STEP_RAD
        };
        let obstacles: Vec<(Motion, f64)> = (1..=patrols.len())
            .map(|i| {
                let p = obs.poses[i];
                (
                    Motion {
                        p: Vector2::new(p.x_m, p.y_m),
                        v: velocity(i),
                    },
                    params.obstacle_radius_m,
                )
            })
            .collect();
        let avoidance = decide(
            &params.avoid,
            Motion {
                p: Vector2::new(amr.x_m, amr.y_m),
                v: velocity(0),
            },
            amr.heading_rad,
            nominal_speed,
            wanted,
            params.amr_radius_m,
            &obstacles,
            &|h| {
                heading_free(
                    world,
                    amr,
                    h,
                    params.avoid.turn_check_m,
                    params.avoid.turn_clearance_m,
                )
            },
            active,
        );
        // Path look-ahead when the cone is clear: slow (or wait) for a patrol about to
        // cross the path ahead.
        let avoidance = match avoidance {
            Avoidance::Clear => {
                let here = progress.point_at(along);
                let shift = |d: f64| {
                    let q = progress.point_at(along + d);
                    Vector2::new(q.0 - here.0, q.1 - here.1)
                };
                match path_speed(
                    &params.avoid,
                    Vector2::new(amr.x_m, amr.y_m),
                    nominal_speed,
                    params.amr_radius_m,
                    &shift,
                    &obstacles,
                ) {
                    Some((Some(v), obstacle)) => Avoidance::Slow {
                        speed_mps: v,
                        obstacle,
                    },
                    _ => Avoidance::Clear,
                }
            }
            other => other,
        };
        // Corridor yield: wait outside a patrol's corridor rather than cross in front of it
        // (overrides the cone: a robot outside the corridor is safe from that patrol).
        let tracks: Vec<PatrolTrack> = obstacles
            .iter()
            .enumerate()
            .map(|(k, (m, r))| PatrolTrack {
                line: patrol_lines[k].clone(),
                motion: *m,
                speed_mps: patrol_speed[k],
                radius_m: *r,
            })
            .collect();
        let here = progress.point_at(along);
        let shift = |d: f64| {
            let q = progress.point_at(along + d);
            Vector2::new(q.0 - here.0, q.1 - here.1)
        };
        let avoidance = match corridor_yield(
            &params.avoid,
            Vector2::new(amr.x_m, amr.y_m),
            nominal_speed,
            params.amr_radius_m,
            &shift,
            &tracks,
        ) {
            Some(obstacle) => Avoidance::Slow {
                speed_mps: 0.0,
                obstacle,
            },
            None => avoidance,
        };
        active = match avoidance {
            Avoidance::Clear => None,
            Avoidance::Turn {
                obstacle,
                d_alpha_rad,
            } => Some((obstacle, d_alpha_rad.signum())),
            Avoidance::Slow { obstacle, .. } => Some((obstacle, 0.0)),
        };
        let base = params.amr_motor_initial;
        let (mode, error, base, scale) = match avoidance {
            Avoidance::Clear => (Mode::Follow, follow_error, base, 1.0),
            Avoidance::Turn { d_alpha_rad, .. } => (
                Mode::AvoidTurn,
                (d_alpha_rad / RING_STEP_RAD).clamp(-11.0, 12.0),
                base,
                1.0,
            ),
            Avoidance::Slow { speed_mps, .. } => {
                let b = params.drive.command_for_speed(speed_mps).min(base);
                let b = if b <= f64::from(params.drive.dead_band) {
                    0.0
                } else {
                    b
                };
                (Mode::AvoidSlow, follow_error, b, b / base.max(1e-9))
            }
        };
        if mode != last_mode {
            // A mode switch restarts the PID memory, so D does not kick (CHOICE).
            follower.reset_to(error);
            last_mode = mode;
        }
        let (left, right) = follower.steer_scaled(error, base, scale);
        let err = measured;
        if mode != Mode::Follow {
            out.avoid_ticks += 1;
        }
        commands[0] = MotorCommand {
            robot: 0,
            left,
            right,
        };
        errors[0] = err;

        if let Err(e) = backend.command(&commands) {
            break Some(FailureReason::backend(&e));
        }
        if let Some(f) = trace.as_mut() {
            f(&TickRecord {
                tick: out.ticks - 1,
                time_s: t,
                poses: obs.poses.clone(),
                commands: commands.clone(),
                errors: errors.clone(),
                mode,
                deviation_m: deviation,
            });
        }
        if let Err(e) = backend.advance(dt) {
            break Some(FailureReason::backend(&e));
        }
        prev = Some((obs.time_s, obs.poses));
    };
    backend.stop_all();
    out.distance_px = out.distance_m * px_per_m;
    out.mean_deviation_m = if out.ticks > 0 {
        deviation_sum / out.ticks as f64
    } else {
        0.0
    };
    out.success = failure.is_none();
    out.failure = failure;
    out.wall_time_s = wall.elapsed().as_secs_f64();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::astar::AStar;

    /// A 37x29 map (the seed's size) with three walls, 0.05 m cells (1.85 x 1.45 m).
    fn map() -> Grid {
        let mut g = Grid::new(37, 29);
        for y in 0..20 {
            g.set_blocked(Cell::new(10, y), true);
        }
        for y in 9..29 {
            g.set_blocked(Cell::new(20, y), true);
        }
        for x in 26..37 {
            g.set_blocked(Cell::new(x, 14), true);
        }
        g
    }

    /// Two patrols across the A* route of [`map`]: row 17 and column 30, each listed from
    /// its far end.
    fn crossing_patrols() -> [PatrolLine; 2] {
        [
            PatrolLine {
                cells: (11..=19).rev().map(|x| Cell::new(x, 17)).collect(),
                speed_mps: None,
            },
            PatrolLine {
                cells: (16..=27).rev().map(|y| Cell::new(30, y)).collect(),
                speed_mps: None,
            },
        ]
    }

    /// The two patrols of experiments/paper-dynamic.toml, across the start-goal row.
    fn paper_dynamic_patrols() -> [PatrolLine; 2] {
        [14, 24].map(|x| PatrolLine {
            cells: vec![Cell::new(x, 4), Cell::new(x, 24)],
            speed_mps: None,
        })
    }

    fn astar(g: &Grid, s: Cell, e: Cell) -> Vec<Cell> {
        AStar::new(g.len())
            .search(&g.transitions(), g, s, e)
            .unwrap()
            .1
    }

    #[test]
    fn static_map_end_to_end() {
        let g = map();
        let path = astar(&g, Cell::new(3, 3), Cell::new(33, 24));
        assert_eq!(path.len(), 50);
        let world = ExecWorld {
            grid: &g,
            cell_size_m: 0.05,
            patrols: &[],
        };
        let params = ExecutionParams::default();
        let mut sim = sim_backend(&path, &world, &params, 1);
        let out = execute(&path, &world, &mut sim, &params, None);
        assert!(out.success, "{:?}", out.failure);
        assert!(out.collisions.is_empty() && out.min_clearance_m.is_none());
        // Planned length 30 + 19 sqrt 2 = 56.9 cells = 2.84 m; the robot rounds corners.
        assert!((2.8..3.1).contains(&out.distance_m), "{}", out.distance_m);
        assert!((out.distance_px - out.distance_m * 200.0).abs() < 1e-9);
        // Never more than 0.6 cell off the path (it passes walls one cell away); corners
        // are rounded by up to about half a cell.
        assert!(
            out.max_deviation_m < 0.03 && out.mean_deviation_m < 0.01,
            "{out:?}"
        );
        // At ~0.44 m/s.
        assert!(
            (6.0..8.0).contains(&out.time_taken_s),
            "{}",
            out.time_taken_s
        );
        assert_eq!(out.ticks, (out.time_taken_s * 20.0).round() as u64 + 1);
    }

    /// Two patrols across the path (rows 17 and column 30 of [`map`]), at Table 4's speed.
    fn dynamic(avoid: bool, seed: u64, noise: bool) -> (ExecutionOutcome, Vec<TickRecord>) {
        dynamic_at(avoid, seed, noise, &[])
    }

    /// [`dynamic`] with the patrols starting at `phases` of their cycles.
    fn dynamic_at(
        avoid: bool,
        seed: u64,
        noise: bool,
        phases: &[f64],
    ) -> (ExecutionOutcome, Vec<TickRecord>) {
        let g = map();
        let path = astar(&g, Cell::new(3, 3), Cell::new(33, 24));
        let patrols = crossing_patrols();
        let world = ExecWorld {
            grid: &g,
            cell_size_m: 0.05,
            patrols: &patrols,
        };
        let mut params = ExecutionParams::default();
        params.avoid.enabled = avoid;
        if noise {
            params.wheel_noise_rel = 0.02;
            params.pose_noise_m = 0.0005;
        }
        let mut sim = sim_backend_with_phases(&path, &world, &params, seed, phases);
        let mut ticks = Vec::new();
        let mut f = |r: &TickRecord| ticks.push(r.clone());
        let out = execute(&path, &world, &mut sim, &params, Some(&mut f));
        (out, ticks)
    }

    #[test]
    fn avoids_two_patrols_crossing_the_path() {
        // The patrols' start phases that make a robot without the cone collide: which
        // ones do depends on the exact route, so search a grid of them.
        let phases: Vec<[f64; 2]> = (0..8)
            .flat_map(|a| (0..8).map(move |b| [f64::from(a) / 8.0, f64::from(b) / 8.0]))
            .collect();
        let hit = phases
            .iter()
            .find(|p| !dynamic_at(false, 1, false, &p[..]).0.success)
            .expect("some start phases make the blind robot collide");
        let (blind, _) = dynamic_at(false, 1, false, &hit[..]);
        assert!(!blind.success);
        assert!(
            matches!(
                blind.failure,
                Some(FailureReason::Collision(Collision {
                    with: Contact::Robot(_),
                    ..
                }))
            ),
            "without the cone the AMR is hit: {:?}",
            blind.failure
        );
        let (out, ticks) = dynamic_at(true, 1, false, &hit[..]);
        assert!(out.success, "{:?}", out.failure);
        assert!(out.collisions.is_empty());
        let clearance = out.min_clearance_m.unwrap();
        assert!(clearance > 0.0 && clearance < 0.1, "{clearance}");
        assert!(out.avoid_ticks > 10, "{}", out.avoid_ticks);
        assert_eq!(
            ticks.iter().filter(|t| t.mode != Mode::Follow).count() as u64,
            out.avoid_ticks
        );
        // Both patrols turned around at their ends meanwhile: their headings reversed.
        let turned = |i: usize| {
            ticks
                .iter()
                .any(|t| (t.poses[i].heading_rad - ticks[0].poses[i].heading_rad).abs() > 2.5)
        };
        assert!(turned(1) && turned(2));
    }

    /// The case the first collision cone failed on: on [`map`], patrol 1 starting at the
    /// west end of its row (x = 11) heading east and patrol 2 at the north end of its
    /// column (y = 16) heading south. The AMR used to turn away, find the cone clear, and
    /// let the path follower steer it straight back into the obstacle.
    #[test]
    fn regression_patrols_starting_east_and_south() {
        let g = map();
        let path = astar(&g, Cell::new(3, 3), Cell::new(33, 24));
        let patrols = crossing_patrols();
        let world = ExecWorld {
            grid: &g,
            cell_size_m: 0.05,
            patrols: &patrols,
        };
        let params = ExecutionParams::default();
        let (x11, y17) = cell_centre_m(Cell::new(11, 17), 0.05);
        let (x30, y16) = cell_centre_m(Cell::new(30, 16), 0.05);
        let pose = |x_m, y_m, heading_rad| Pose {
            x_m,
            y_m,
            heading_rad,
        };
        let robots = vec![
            SimRobot::new(start_pose(&path, 0.05), params.amr_radius_m),
            SimRobot::new(pose(x11, y17, 0.0), params.obstacle_radius_m),
            SimRobot::new(
                pose(x30, y16, std::f64::consts::FRAC_PI_2),
                params.obstacle_radius_m,
            ),
        ];
        let mut sim = SimBackend::new(
            g.clone(),
            0.05,
            params.drive.clone(),
            params.sim_params(),
            robots,
            1,
        );
        let out = execute(&path, &world, &mut sim, &params, None);
        assert!(out.success, "{:?}", out.failure);
        assert!(out.collisions.is_empty() && out.avoid_ticks > 0, "{out:?}");
        assert!(out.min_clearance_m.unwrap() > 0.0);
        // The same start through the phases: 0.5 is the start of the return leg.
        let mut sim = sim_backend_with_phases(&path, &world, &params, 1, &[0.5, 0.5]);
        let poses = sim.observe().unwrap().poses;
        assert!((poses[1].x_m - (x11 + 0.04)).abs() < 1e-9 && poses[1].heading_rad.abs() < 1e-9);
        assert!((poses[2].y_m - (y16 + 0.04)).abs() < 1e-9);
        assert!((poses[2].heading_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        let out = execute(&path, &world, &mut sim, &params, None);
        assert!(out.success, "{:?}", out.failure);
    }

    #[test]
    fn patrol_phases() {
        let line = [Cell::new(14, 4), Cell::new(14, 24)];
        let (x, y4) = cell_centre_m(line[0], 0.05);
        let at = |f| patrol_pose_at_phase(&line, 0.05, 0.04, f);
        // Phase 0 starts the outbound leg a sensor row from the end, facing along it;
        // 0.25 is the middle going out, 0.75 the middle coming back.
        let p = at(0.0);
        assert!((p.x_m - x).abs() < 1e-12 && (p.y_m - (y4 + 0.04)).abs() < 1e-12);
        assert!((p.heading_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let mid = y4 + 0.5;
        assert!((at(0.25).y_m - mid).abs() < 1e-12);
        assert!((at(0.75).y_m - mid).abs() < 1e-12);
        assert!((at(0.75).heading_rad + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(at(1.25), at(0.25));
        let a = draw_patrol_phases(7, 2);
        assert_eq!(a, draw_patrol_phases(7, 2));
        assert_ne!(a, draw_patrol_phases(8, 2));
        assert!(a.iter().all(|f| (0.0..1.0).contains(f)));
    }

    /// Paper-dynamic-like scenarios (the 37x29 map, patrols at x = 14 and x = 24 between
    /// y = 4 and 24, AMR from (2, 14) to (34, 14)) at seeded patrol phases, on the straight
    /// A* path and on a DOQL-like path that dodges and doubles back: no collision.
    #[test]
    fn paper_dynamic_like_scenarios_without_collision() {
        let g = crate::grid::parse_map(include_str!("../../maps/dynamic-37x29.map")).unwrap();
        let straight = astar(&g, Cell::new(2, 14), Cell::new(34, 14));
        // A dodge before each patrol line, and a step back near the goal.
        let mut dodging: Vec<Cell> = Vec::new();
        for x in 2..=34 {
            let y = match x {
                12 | 22 => 15,
                13 | 23 => 16,
                _ => 14,
            };
            dodging.push(Cell::new(x, y));
            if x == 31 {
                dodging.push(Cell::new(32, 15));
                dodging.push(Cell::new(31, 14));
            }
        }
        let patrols = paper_dynamic_patrols();
        let world = ExecWorld {
            grid: &g,
            cell_size_m: 0.05,
            patrols: &patrols,
        };
        let params = ExecutionParams::default();
        let mut close = 0;
        for (k, path) in [&straight, &dodging].into_iter().enumerate() {
            for run in 0..6u64 {
                let phases = draw_patrol_phases(run, 2);
                let mut sim = sim_backend_with_phases(path, &world, &params, run, &phases);
                let out = execute(path, &world, &mut sim, &params, None);
                assert!(
                    out.success,
                    "path {k} run {run} phases {phases:?}: {:?}",
                    out.failure
                );
                close += usize::from(out.avoid_ticks > 0);
            }
        }
        assert!(close >= 4, "the patrols met the AMR in {close} of 12 runs");
    }

    /// Regression (paper-dynamic seed 4, DOQL run 19): the route hugs the patrol line
    /// x = 14 (cells at x = 12) before crossing it, and the patrol came up alongside; the
    /// AMR, already at the corridor's edge, took a cone turn running north with the patrol
    /// and ended in a static block at (17, 25). The corridor yield keeps it waiting at the
    /// edge until the patrol has passed.
    #[test]
    fn regression_route_hugging_a_patrol_line() {
        use crate::experiment::runner::{run_seed, world_seed};
        let g = crate::grid::parse_map(include_str!("../../maps/dynamic-37x29.map")).unwrap();
        let path: Vec<Cell> = [
            (2, 14),
            (3, 15),
            (4, 14),
            (5, 14),
            (6, 15),
            (7, 15),
            (8, 14),
            (9, 14),
            (10, 13),
            (11, 13),
            (12, 12),
            (12, 13),
            (12, 14),
            (13, 13),
            (14, 13),
            (15, 14),
            (16, 13),
            (17, 12),
            (18, 13),
            (19, 12),
            (20, 13),
            (21, 14),
            (22, 13),
            (22, 14),
            (23, 15),
            (24, 14),
            (25, 14),
            (26, 15),
            (27, 15),
            (28, 15),
            (29, 15),
            (30, 15),
            (31, 16),
            (31, 15),
            (32, 14),
            (33, 15),
            (34, 14),
        ]
        .into_iter()
        .map(|(x, y)| Cell::new(x, y))
        .collect();
        let patrols = paper_dynamic_patrols();
        let world = ExecWorld {
            grid: &g,
            cell_size_m: 0.05,
            patrols: &patrols,
        };
        let phases = draw_patrol_phases(world_seed(4, 19), 2);
        let run = |params: &ExecutionParams| {
            let seed = run_seed(4, 1, 19) ^ 0x5EED;
            let mut sim = sim_backend_with_phases(&path, &world, params, seed, &phases);
            execute(&path, &world, &mut sim, params, None)
        };
        // The route as it was then (with its zigzags), to isolate the yield.
        let mut params = ExecutionParams {
            smooth_zigzags: false,
            ..ExecutionParams::default()
        };
        let out = run(&params);
        assert!(out.success, "{:?}", out.failure);
        assert!(out.max_deviation_m < 0.2, "{}", out.max_deviation_m);
        assert!(run(&ExecutionParams::default()).success);
        // Without the yield (the cone alone) this run failed.
        params.avoid.yield_margin_m = -1.0;
        assert!(!run(&params).success);
    }

    /// Regression (paper-dynamic seed 1, QL run 5): the route zigzags (15, 17), (15, 16),
    /// (16, 17), (16, 16) past the corner of the block at (17, 17); the follower overshot
    /// into the block. Without the zigzags the route runs (14, 16), (15, 16), (16, 16).
    #[test]
    fn regression_zigzag_at_a_block_corner() {
        use crate::experiment::runner::{run_seed, world_seed};
        let g = crate::grid::parse_map(include_str!("../../maps/dynamic-37x29.map")).unwrap();
        let path: Vec<Cell> = [
            (2, 14),
            (3, 13),
            (4, 12),
            (5, 12),
            (6, 11),
            (7, 12),
            (8, 13),
            (9, 13),
            (10, 14),
            (11, 13),
            (11, 14),
            (12, 14),
            (13, 15),
            (14, 15),
            (14, 16),
            (15, 17),
            (15, 16),
            (16, 17),
            (16, 16),
            (17, 15),
            (18, 14),
            (19, 14),
            (20, 14),
            (21, 14),
            (22, 15),
            (23, 14),
            (24, 14),
            (25, 13),
            (26, 13),
            (27, 14),
            (28, 14),
            (29, 14),
            (30, 13),
            (31, 14),
            (32, 15),
            (33, 16),
            (34, 15),
            (34, 14),
        ]
        .into_iter()
        .map(|(x, y)| Cell::new(x, y))
        .collect();
        let smooth = smooth_zigzags(&g, &path);
        // The detour through (16, 17), beside the block's corner, is gone.
        assert!(!smooth.contains(&Cell::new(16, 17)), "{smooth:?}");
        assert!(smooth.len() < path.len());
        assert_eq!(
            (smooth[0], *smooth.last().unwrap()),
            (path[0], path[path.len() - 1])
        );
        // Every step of the smoothed route is still a grid move without corner cutting.
        for w in smooth.windows(2) {
            let (dx, dy) = (w[1].x - w[0].x, w[1].y - w[0].y);
            assert!(dx.abs() <= 1 && dy.abs() <= 1 && (dx, dy) != (0, 0));
            assert!(
                g.is_free(Cell::new(w[0].x + dx, w[0].y))
                    && g.is_free(Cell::new(w[0].x, w[0].y + dy))
            );
        }
        let patrols = paper_dynamic_patrols();
        let world = ExecWorld {
            grid: &g,
            cell_size_m: 0.05,
            patrols: &patrols,
        };
        let phases = draw_patrol_phases(world_seed(1, 5), 2);
        let run = |params: &ExecutionParams| {
            let seed = run_seed(1, 0, 5) ^ 0x5EED;
            let mut sim = sim_backend_with_phases(&path, &world, params, seed, &phases);
            execute(&path, &world, &mut sim, params, None)
        };
        let out = run(&ExecutionParams::default());
        assert!(out.success, "{:?}", out.failure);
        let params = ExecutionParams {
            smooth_zigzags: false,
            ..ExecutionParams::default()
        };
        assert!(
            !run(&params).success,
            "the zigzag no longer fails: update this test"
        );
    }

    #[test]
    fn same_seed_same_outcome() {
        let run = |seed| {
            let (mut o, t) = dynamic(true, seed, true);
            o.wall_time_s = 0.0;
            (o, t)
        };
        let (a, ta) = run(5);
        let (b, tb) = run(5);
        assert_eq!(a, b);
        assert_eq!(ta, tb);
        let (c, _) = run(6);
        assert_ne!(a.distance_m, c.distance_m);
    }

    #[test]
    fn trace_csv() {
        let (_, ticks) = dynamic(true, 1, false);
        let mut buf = Vec::new();
        write_trace_csv(&mut buf, &ticks[..2]).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with("tick,time_s,mode,deviation_m,r0_x_m,r0_y_m,r0_heading_rad,r0_left,r0_right,r0_error,r1_x_m"));
        assert_eq!(lines[0].split(',').count(), 4 + 3 * 6);
        assert!(
            lines[1].starts_with("0,0.0000,follow,0.00000,0.17500,0.17500,0.78540,100,100,0,"),
            "{}",
            lines[1]
        );
    }

    #[test]
    fn params_from_toml() {
        let p: ExecutionParams = toml::from_str("").unwrap();
        assert_eq!(p, ExecutionParams::default());
        let p: ExecutionParams =
            toml::from_str("amr_motor_initial = 120\n[avoid]\nmax_turn_rad = 0.5\n").unwrap();
        assert_eq!(p.amr_gains().motor_initial, 120.0);
        assert_eq!(p.obstacle_gains(), PidGains::OBSTACLE);
        assert_eq!(p.avoid.max_turn_rad, 0.5);
        assert!(toml::from_str::<ExecutionParams>("speed = 1").is_err());
        assert!(p.validate().is_ok());
        let bad = ExecutionParams {
            control_rate_hz: 0.0,
            ..p
        };
        assert!(bad.validate().unwrap_err().contains("control_rate_hz"));
    }

    #[test]
    fn empty_path_fails_cleanly() {
        let g = map();
        let world = ExecWorld {
            grid: &g,
            cell_size_m: 0.05,
            patrols: &[],
        };
        let params = ExecutionParams::default();
        let mut sim = sim_backend(&[], &world, &params, 1);
        let out = execute(&[], &world, &mut sim, &params, None);
        assert_eq!(out.failure, Some(FailureReason::EmptyPath));
    }
}
