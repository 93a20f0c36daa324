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

use crate::control::avoid::{AvoidParams, Avoidance, Motion, decide};
use crate::control::follow::{Follower, target_reached};
use crate::control::patrol::{LineGeometry, Patroller};
use crate::control::pid::PidGains;
use crate::control::sensors::{RING_STEP_RAD, Raster};
use crate::grid::{Cell, Grid};
use crate::robot::kinematics::DriveParams;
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

/// Where a run starts: the AMR (robot 0) at the start cell's centre facing along the first
/// path segment, each obstacle (robots 1..) at the start of its patrol line facing along it.
pub fn start_poses(path: &[Cell], world: &ExecWorld) -> Vec<Pose> {
    std::iter::once(start_pose(path, world.cell_size_m))
        .chain(
            world
                .patrols
                .iter()
                .map(|p| start_pose(&p.cells, world.cell_size_m)),
        )
        .collect()
}

/// A simulated world for an experiment, the robots at [`start_poses`].
pub fn sim_backend(
    path: &[Cell],
    world: &ExecWorld,
    params: &ExecutionParams,
    seed: u64,
) -> SimBackend {
    let robots = start_poses(path, world)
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

/// Whether the straight run of `check_m` from the AMR along heading `h` stays in free
/// cells (sampled every quarter cell).
fn heading_free(world: &ExecWorld, amr: Pose, h: f64, check_m: f64) -> bool {
    let cs = world.cell_size_m;
    let steps = (check_m / (0.25 * cs)).ceil().max(1.0) as usize;
    let (s, c) = h.sin_cos();
    (1..=steps).all(|k| {
        let d = check_m * k as f64 / steps as f64;
        let (x, y) = (amr.x_m + d * c, amr.y_m + d * s);
        world
            .grid
            .is_free(Cell::new((x / cs).floor() as i32, (y / cs).floor() as i32))
    })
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
    let mut active: Option<(usize, f64)> = None;
    let mut last_mode = Mode::Follow;
    let mut t0: Option<f64> = None;
    let mut prev: Option<(f64, Vec<Pose>)> = None;
    let mut deviation_sum = 0.0;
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

        // AMR: collision cone (Eq. 15-21), else follow the path (Eq. 8-12, Table 3).
        let v_amr = velocity(0);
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
        let (sh, ch) = amr.heading_rad.sin_cos();
        let speed = v_amr.dot(&Vector2::new(ch, sh)).max(0.0);
        let avoidance = decide(
            &params.avoid,
            Motion {
                p: Vector2::new(amr.x_m, amr.y_m),
                v: v_amr,
            },
            amr.heading_rad,
            speed.max(nominal_speed * 0.5).min(nominal_speed),
            params.amr_radius_m,
            &obstacles,
            &|h| heading_free(world, amr, h, params.avoid.turn_check_m),
            active,
        );
        active = match avoidance {
            Avoidance::Clear => None,
            Avoidance::Turn {
                obstacle,
                d_alpha_rad,
            } => Some((obstacle, d_alpha_rad.signum())),
            Avoidance::Slow { obstacle, .. } => Some((obstacle, 0.0)),
        };
        let base = params.amr_motor_initial;
        let (mode, error, measured, base, scale) = match avoidance {
            Avoidance::Clear => {
                let (m, e) = follower.error(&raster, amr);
                (Mode::Follow, e, m, base, 1.0)
            }
            Avoidance::Turn { d_alpha_rad, .. } => {
                let e = (d_alpha_rad / RING_STEP_RAD).clamp(-11.0, 12.0);
                (Mode::AvoidTurn, e, follower.sense(&raster, amr), base, 1.0)
            }
            Avoidance::Slow { speed_mps, .. } => {
                let b = params.drive.command_for_speed(speed_mps).min(base);
                let b = if b <= f64::from(params.drive.dead_band) {
                    0.0
                } else {
                    b
                };
                let (m, e) = follower.error(&raster, amr);
                (Mode::AvoidSlow, e, m, b, b / base.max(1e-9))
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
        // Never half a cell off the path (it passes walls one cell away).
        assert!(
            out.max_deviation_m < 0.025 && out.mean_deviation_m < 0.01,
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
        let g = map();
        let path = astar(&g, Cell::new(3, 3), Cell::new(33, 24));
        let patrols = [
            PatrolLine {
                cells: (11..=19).rev().map(|x| Cell::new(x, 17)).collect(),
                speed_mps: None,
            },
            PatrolLine {
                cells: (16..=27).rev().map(|y| Cell::new(30, y)).collect(),
                speed_mps: None,
            },
        ];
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
        let mut sim = sim_backend(&path, &world, &params, seed);
        let mut ticks = Vec::new();
        let mut f = |r: &TickRecord| ticks.push(r.clone());
        let out = execute(&path, &world, &mut sim, &params, Some(&mut f));
        (out, ticks)
    }

    #[test]
    fn avoids_two_patrols_crossing_the_path() {
        let (blind, _) = dynamic(false, 1, false);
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
        let (out, ticks) = dynamic(true, 1, false);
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

    /// Simulation speed on a paper-static-like run (37x29, 0.05 m cells, A* path):
    /// `cargo test --release --lib sim_speed -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn sim_speed() {
        let g = map();
        let path = astar(&g, Cell::new(3, 3), Cell::new(33, 24));
        let world = ExecWorld {
            grid: &g,
            cell_size_m: 0.05,
            patrols: &[],
        };
        let params = ExecutionParams::default();
        let (mut sim_s, mut wall_s) = (0.0, 0.0);
        for seed in 0..200 {
            let mut sim = sim_backend(&path, &world, &params, seed);
            let out = execute(&path, &world, &mut sim, &params, None);
            assert!(out.success);
            sim_s += out.time_taken_s;
            wall_s += out.wall_time_s;
        }
        let (d, _) = dynamic(true, 1, false);
        eprintln!(
            "static: {sim_s:.1} sim s in {wall_s:.4} wall s = {:.0}x; dynamic: {:.2} s, {:.3} m, {:.1} px, clearance {:?}, {:.0}x",
            sim_s / wall_s,
            d.time_taken_s,
            d.distance_m,
            d.distance_px,
            d.min_clearance_m,
            d.speed_ratio()
        );
        assert!(sim_s / wall_s > 1000.0);
    }
}
