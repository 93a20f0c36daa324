//! The simulated world: Tiny:bit discs on the static occupancy grid (seed sec. 4.1, 4.4).
//!
//! - The grid is scaled by `cell_size_m`: cell (x, y) covers
//!   `[x, x+1) x [y, y+1) * cell_size_m` in the world frame.
//! - Each robot is a disc driven by [`super::kinematics`]; a command holds until the next
//!   one. [`Backend::advance`] integrates in fixed sub-steps of at most `substep_s`
//!   (exact arcs inside each), on a simulated clock; the wall clock is never read unless
//!   `pacing` is on.
//! - Seeded noise (ChaCha8, Gaussian by Box-Muller): a relative error on each wheel speed,
//!   drawn once per `advance`, and an error on every observed pose. Zero noise draws nothing.
//! - Collisions are checked after every sub-step: a disc of radius `static_radius_m`
//!   against blocked cells and the map edge (the grid is C-space, obstacles already
//!   enlarged by about the robot's size, seed sec. 4.2, so the default 0 checks the
//!   centre point), and the robots' own discs against each other. Each contact is reported
//!   once, when it begins; robots are not stopped by it (the executor decides).

use super::kinematics::{BodyArc, CarDrive, DriveParams, drive_of};
use super::{
    Backend, BackendError, Collision, Contact, LinkStatus, MotorCommand, Observation, Pose,
};
use crate::Rng;
use crate::grid::{Cell, Grid, floor_i32};
use rand::{RngExt, SeedableRng};
use std::time::{Duration, Instant};

/// Simulator parameters, the `[robot]` table of `backend = "sim"` (all have defaults; see
/// the field docs for units).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimParams {
    /// The simulated cars' drive train (`[robot.drive]`).
    pub drive: DriveParams,
    /// Cars whose drive train differs (`[[robot.car_drive]]`).
    pub car_drive: Vec<CarDrive>,
    /// Longest integration sub-step, s (default 0.005: 10 sub-steps of a 20 Hz tick).
    pub substep_s: f64,
    /// Standard deviation of the relative wheel-speed error, drawn per wheel per advance
    /// (default 0: `0.05` means 5 %).
    pub wheel_noise_rel: f64,
    /// Standard deviation of the observed position error per axis, m (default 0).
    pub pose_noise_m: f64,
    /// Standard deviation of the observed heading error, rad (default 0).
    pub heading_noise_rad: f64,
    /// Radius of the disc checked against static obstacles, m (default 0: the centre, as
    /// the grid is C-space).
    pub static_radius_m: f64,
    /// Real-time pacing: `advance(dt)` lasts at least `dt / pacing` wall seconds. 0 = off
    /// (default; headless runs are never paced).
    pub pacing: f64,
}

impl SimParams {
    /// The valid range of every key of the simulator's `[robot]` table.
    pub const RANGES: crate::ranges::RangeTable = {
        use crate::ranges::KeyRange as K;
        crate::ranges::RangeTable {
            keys: &[
                K::real("substep_s", 0.00001, 1.0, "s"),
                K::real("wheel_noise_rel", 0.0, 1.0, "relative std"),
                K::real("pose_noise_m", 0.0, 10.0, "m"),
                K::real("heading_noise_rad", 0.0, std::f64::consts::PI, "rad"),
                K::real("static_radius_m", 0.0, 10.0, "m"),
                K::real("pacing", 0.01, 1000.0, "x real time; 0 = off").or_zero(),
            ],
            tables: &[
                ("drive", &DriveParams::RANGES),
                ("car_drive", &CarDrive::RANGES),
            ],
        }
    };

    /// Car `k`'s drive train.
    pub fn drive_of(&self, k: usize) -> DriveParams {
        drive_of(&self.drive, &self.car_drive, k)
    }
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            drive: DriveParams::default(),
            car_drive: Vec::new(),
            substep_s: 0.005,
            wheel_noise_rel: 0.0,
            pose_noise_m: 0.0,
            heading_noise_rad: 0.0,
            static_radius_m: 0.0,
            pacing: 0.0,
        }
    }
}

/// One simulated robot.
#[derive(Debug, Clone, PartialEq)]
pub struct SimRobot {
    pub pose: Pose,
    /// Radius of the robot's disc for robot-robot contacts, m.
    pub radius_m: f64,
    left: i16,
    right: i16,
}

impl SimRobot {
    pub fn new(pose: Pose, radius_m: f64) -> Self {
        SimRobot {
            pose,
            radius_m,
            left: 0,
            right: 0,
        }
    }

    /// The command currently held (left, right).
    pub fn command(&self) -> (i16, i16) {
        (self.left, self.right)
    }
}

/// The simulated world as a [`Backend`].
pub struct SimBackend {
    grid: Grid,
    cell_size_m: f64,
    params: SimParams,
    robots: Vec<SimRobot>,
    /// Each robot's drive train ([`SimParams::drive_of`]).
    drives: Vec<DriveParams>,
    time_s: f64,
    rng: Rng,
    collisions: Vec<Collision>,
    /// Whether robot i touches a static obstacle now.
    static_contact: Vec<bool>,
    /// Whether robots i < j touch now, `pair[i * n + j]`.
    pair_contact: Vec<bool>,
    /// Per cell (row-major), whether every cell within [`open_reach`] of it is free and on
    /// the map: a disc of `static_radius_m` centred on such a cell touches nothing static,
    /// so the check (after every sub-step, of every robot) needs no look at the cells.
    open: Vec<bool>,
    last_wall: Option<Instant>,
}

/// How far [`SimBackend::static_contact_of`]'s square of cells can reach from the cell of
/// a disc's centre for radius `r_m`: `ceil(r / cell)` and one cell more for the rounding
/// of `(x + r) / cell`.
fn open_reach(r_m: f64, cell_size_m: f64) -> i32 {
    (r_m / cell_size_m).ceil() as i32 + 1
}

/// [`SimBackend::open`] of `grid`: the square about a cell is free when, along its row,
/// the cells within `reach` are all free on every row within `reach` of it (two passes of
/// `2 reach + 1` look-ups a cell, once per execution).
fn open_cells(grid: &Grid, reach: i32) -> Vec<bool> {
    let (w, h) = (grid.width() as i32, grid.height() as i32);
    let at = |x: i32, y: i32| (y * w + x) as usize;
    let free: Vec<bool> = (0..grid.len())
        .map(|i| grid.is_free(grid.cell(i)))
        .collect();
    let row_free: Vec<bool> = (0..grid.len() as i32)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            (x - reach..=x + reach).all(|xx| xx >= 0 && xx < w && free[at(xx, y)])
        })
        .collect();
    (0..grid.len() as i32)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            (y - reach..=y + reach).all(|yy| yy >= 0 && yy < h && row_free[at(x, yy)])
        })
        .collect()
}

/// A standard normal sample (Box-Muller).
fn gaussian(rng: &mut Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

impl SimBackend {
    /// A world of `robots` (robot 0 the AMR) on `grid` scaled by `cell_size_m`.
    pub fn new(
        grid: Grid,
        cell_size_m: f64,
        params: SimParams,
        robots: Vec<SimRobot>,
        seed: u64,
    ) -> Self {
        let n = robots.len();
        let drives = (0..n).map(|k| params.drive_of(k)).collect();
        let open = open_cells(&grid, open_reach(params.static_radius_m, cell_size_m));
        let mut sim = SimBackend {
            grid,
            cell_size_m,
            params,
            robots,
            drives,
            time_s: 0.0,
            rng: Rng::seed_from_u64(seed),
            collisions: Vec::new(),
            static_contact: vec![false; n],
            pair_contact: vec![false; n * n],
            open,
            last_wall: None,
        };
        sim.check_contacts();
        sim
    }

    pub fn robots(&self) -> &[SimRobot] {
        &self.robots
    }

    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    pub fn cell_size_m(&self) -> f64 {
        self.cell_size_m
    }

    /// The static contact of a disc, if any.
    fn static_contact_of(&self, p: Pose, r: f64) -> Option<Contact> {
        let cs = self.cell_size_m;
        let (w, h) = (
            self.grid.width() as f64 * cs,
            self.grid.height() as f64 * cs,
        );
        if p.x_m - r < 0.0 || p.y_m - r < 0.0 || p.x_m + r >= w || p.y_m + r >= h {
            return Some(Contact::Boundary);
        }
        let own = Cell::containing(p.x_m, p.y_m, cs);
        if r == self.params.static_radius_m
            && self.grid.in_bounds(own)
            && self.open[self.grid.index(own)]
        {
            return None;
        }
        self.blocked_cell_touched(p, r)
    }

    /// The first blocked cell (row by row) that a disc inside the map touches.
    fn blocked_cell_touched(&self, p: Pose, r: f64) -> Option<Contact> {
        let cs = self.cell_size_m;
        let x0 = floor_i32((p.x_m - r) / cs);
        let x1 = floor_i32((p.x_m + r) / cs);
        let y0 = floor_i32((p.y_m - r) / cs);
        let y1 = floor_i32((p.y_m + r) / cs);
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                let c = Cell::new(cx, cy);
                if self.grid.is_free(c) {
                    continue;
                }
                // Nearest point of the cell square to the centre.
                let nx = p.x_m.clamp(f64::from(cx) * cs, f64::from(cx + 1) * cs);
                let ny = p.y_m.clamp(f64::from(cy) * cs, f64::from(cy + 1) * cs);
                let d2 = (nx - p.x_m).powi(2) + (ny - p.y_m).powi(2);
                if (r == 0.0 && d2 == 0.0) || d2 < r * r {
                    return Some(Contact::Static(c));
                }
            }
        }
        None
    }

    fn check_contacts(&mut self) {
        let n = self.robots.len();
        let r_static = self.params.static_radius_m;
        for i in 0..n {
            let c = self.static_contact_of(self.robots[i].pose, r_static);
            let now = c.is_some();
            if now && !self.static_contact[i] {
                self.collisions.push(Collision {
                    time_s: self.time_s,
                    robot: i as u8,
                    with: c.expect("checked"),
                });
            }
            self.static_contact[i] = now;
        }
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = (&self.robots[i], &self.robots[j]);
                let d2 = (a.pose.x_m - b.pose.x_m).powi(2) + (a.pose.y_m - b.pose.y_m).powi(2);
                let rr = a.radius_m + b.radius_m;
                let now = d2 < rr * rr;
                let k = i * n + j;
                if now && !self.pair_contact[k] {
                    self.collisions.push(Collision {
                        time_s: self.time_s,
                        robot: i as u8,
                        with: Contact::Robot(j as u8),
                    });
                }
                self.pair_contact[k] = now;
            }
        }
    }

    fn pace(&mut self, dt_s: f64) {
        if self.params.pacing <= 0.0 {
            return;
        }
        let want = Duration::from_secs_f64((dt_s / self.params.pacing).max(0.0));
        let now = Instant::now();
        if let Some(last) = self.last_wall {
            let spent = now.duration_since(last);
            if spent < want {
                std::thread::sleep(want - spent);
            }
        }
        self.last_wall = Some(Instant::now());
    }
}

impl Backend for SimBackend {
    fn observe(&mut self) -> Result<Observation, BackendError> {
        let (pn, hn) = (self.params.pose_noise_m, self.params.heading_noise_rad);
        let mut poses = Vec::with_capacity(self.robots.len());
        for i in 0..self.robots.len() {
            let mut p = self.robots[i].pose;
            if pn > 0.0 {
                p.x_m += pn * gaussian(&mut self.rng);
                p.y_m += pn * gaussian(&mut self.rng);
            }
            if hn > 0.0 {
                p.heading_rad =
                    super::kinematics::wrap_angle(p.heading_rad + hn * gaussian(&mut self.rng));
            }
            poses.push(p);
        }
        Ok(Observation {
            time_s: self.time_s,
            poses,
        })
    }

    fn command(&mut self, cmds: &[MotorCommand]) -> Result<(), BackendError> {
        for c in cmds {
            let r = self
                .robots
                .get_mut(c.robot as usize)
                .ok_or_else(|| BackendError::Other(format!("no robot {}", c.robot)))?;
            r.left = c.left.clamp(-255, 255);
            r.right = c.right.clamp(-255, 255);
        }
        Ok(())
    }

    fn advance(&mut self, dt_s: f64) -> Result<(), BackendError> {
        if !(dt_s.is_finite() && dt_s >= 0.0) {
            return Err(BackendError::Other(format!("bad time step {dt_s}")));
        }
        if dt_s == 0.0 {
            return Ok(());
        }
        let steps = (dt_s / self.params.substep_s.max(1e-6) - 1e-9)
            .ceil()
            .max(1.0) as usize;
        let h = dt_s / steps as f64;
        // Body velocities for this advance, with the wheel noise drawn once.
        let wn = self.params.wheel_noise_rel;
        let mut vel = Vec::with_capacity(self.robots.len());
        for i in 0..self.robots.len() {
            let (l, r) = (self.robots[i].left, self.robots[i].right);
            let drive = &self.drives[i];
            let mut vl = drive.wheel_speed_mps(l);
            let mut vr = drive.wheel_speed_mps(r);
            if wn > 0.0 {
                vl *= 1.0 + wn * gaussian(&mut self.rng);
                vr *= 1.0 + wn * gaussian(&mut self.rng);
            }
            vel.push(drive.body_velocity(vl, vr));
        }
        let arcs: Vec<BodyArc> = vel
            .iter()
            .map(|&(v, omega)| BodyArc::new(v, omega, h))
            .collect();
        for k in 0..steps {
            for (robot, arc) in self.robots.iter_mut().zip(&arcs) {
                robot.pose = arc.end_from(robot.pose);
            }
            self.time_s += h;
            if k + 1 == steps {
                // Keep the clock free of sub-step rounding drift.
                self.time_s = (self.time_s * 1e9).round() / 1e9;
            }
            self.check_contacts();
        }
        self.pace(dt_s);
        Ok(())
    }

    fn stop_all(&mut self) {
        for r in &mut self.robots {
            r.left = 0;
            r.right = 0;
        }
    }

    fn status(&self) -> LinkStatus {
        LinkStatus {
            name: "sim".into(),
            connected: true,
            round_trip_ms: None,
            frames_dropped: 0,
            cars: Vec::new(),
        }
    }

    fn collisions(&self) -> Option<&[Collision]> {
        Some(&self.collisions)
    }

    /// Teleport, stop every wheel and start the collision bookkeeping afresh (contacts at
    /// the new poses are reported as beginning now, as [`SimBackend::new`] does). The clock
    /// runs on: executions measure time from their first observation.
    fn place(&mut self, poses: &[Pose]) -> Result<(), BackendError> {
        if poses.len() > self.robots.len() {
            return Err(BackendError::Other(format!(
                "cannot place {} robots: the world has {}",
                poses.len(),
                self.robots.len()
            )));
        }
        if let Some(p) = poses
            .iter()
            .find(|p| !(p.x_m.is_finite() && p.y_m.is_finite() && p.heading_rad.is_finite()))
        {
            return Err(BackendError::Other(format!(
                "cannot place a robot at {p:?}"
            )));
        }
        for (r, p) in self.robots.iter_mut().zip(poses) {
            r.pose = *p;
        }
        for r in &mut self.robots {
            r.left = 0;
            r.right = 0;
        }
        self.collisions.clear();
        self.static_contact.fill(false);
        self.pair_contact.fill(false);
        self.check_contacts();
        Ok(())
    }
}

#[cfg(test)]
mod tests;
