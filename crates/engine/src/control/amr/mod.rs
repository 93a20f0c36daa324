//! The AMR's controller: one type that turns what the AMR sees in a tick into its wheel
//! commands (seed sec. 4.4-4.5). It arbitrates, in this order:
//!
//! 1. **Follow** the route line with the 24-sensor ring and the PID of Eq. 8-12 (Table 3).
//!    When the ring sees no line (the AMR is off it by more than the ring radius), or the
//!    ring's direction points back along a route that doubles back, it aims at the route
//!    point `rejoin_lookahead_m` ahead of its nearest point instead (CHOICE: rejoin).
//! 2. **Avoid** the patrols ([`decide`]): follow when following is predicted clear, else
//!    slow down or wait along the route, turn by the collision cone's Eq. 21, or escape.
//! 3. **Hold** when the planner's online decision was to wait in its cell: stopped, unless
//!    waiting there is predicted to end in a collision (then the avoider's turn).
//!
//! The route is what the planner intends to drive from the AMR's cell on; the executor
//! replaces it when the planner's online decision changes it ([`AmrController::set_route`]).
//! What the avoider predicts for routes and moves proposed by others is in [`conflicts`].

use super::avoid::{AvoidParams, Avoidance, Motion, PatrolTrack, Scene, arc_gap_m, decide};
use super::follow::Follower;
use super::guard::{Guard, Surroundings, heading_free};
use super::pid::PidGains;
use super::route::Progress;
use super::sensors::{PATH, RING_STEP_RAD, Raster};
use crate::grid::{Cell, Grid};
use crate::robot::Pose;
use crate::robot::kinematics::{DriveParams, wrap_angle};
use nalgebra::Vector2;

mod conflicts;

/// What the AMR's controller did in a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControlMode {
    Follow,
    AvoidTurn,
    AvoidSlow,
    /// Stopped in its cell: the planner chose to wait.
    Hold,
    /// Turning on the spot: the command would have carried the centre into a blocked cell
    /// or a patrol's way ([`super::guard`]).
    Guard,
}

impl ControlMode {
    /// The collision cone or a look-ahead rule steered this tick.
    pub fn is_avoiding(self) -> bool {
        matches!(self, ControlMode::AvoidTurn | ControlMode::AvoidSlow)
    }

    pub fn as_str(self) -> &'static str {
        match self {
            ControlMode::Follow => "follow",
            ControlMode::AvoidTurn => "avoid-turn",
            ControlMode::AvoidSlow => "avoid-slow",
            ControlMode::Hold => "hold",
            ControlMode::Guard => "guard",
        }
    }
}

/// The controller's parameters (from `[execution]`; see `exec::ExecutionParams`).
#[derive(Debug, Clone, PartialEq)]
pub struct AmrParams {
    /// Table 3's gains and motor initial.
    pub gains: PidGains,
    pub ring_radius_px: f64,
    pub px_per_cell: f64,
    pub line_width_px: f64,
    /// The route line continues this far past its last point, px.
    pub end_extension_px: f64,
    /// 0 = no rejoin (keep the last error when the line is lost).
    pub rejoin_lookahead_m: f64,
    pub ring_override_rad: f64,
    pub amr_radius_m: f64,
    /// A command whose arc leaves the free cells, or meets a patrol where standing would
    /// not, within this becomes a turn on the spot, s; 0 = off ([`super::guard`]).
    pub guard_s: f64,
    /// ... and judges patrols, not static cells alone.
    pub guard_patrols: bool,
    /// ... and, where standing is within rho too, refuses coming closer than standing.
    pub guard_closer: bool,
    pub avoid: AvoidParams,
    pub drive: DriveParams,
}

/// What the AMR sees in one tick.
#[derive(Debug, Clone, Copy)]
pub struct Sight<'a> {
    pub pose: Pose,
    /// Its velocity from the last two observations, m/s.
    pub velocity: Vector2<f64>,
    /// The patrols: their known lines, what was observed of them, their radii.
    pub tracks: &'a [PatrolTrack<'a>],
}

/// The controller's output for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AmrCommand {
    pub left: i16,
    pub right: i16,
    pub mode: ControlMode,
    /// Eq. 9's error as the ring measured it (None = no sensor detects).
    pub measured: Option<f64>,
    /// The patrol the AMR turned, slowed or waited for.
    pub obstacle: Option<usize>,
}

/// The AMR's controller state for one execution.
pub struct AmrController<'g> {
    p: AmrParams,
    grid: &'g Grid,
    cell_size_m: f64,
    raster: Raster,
    /// The route line as drawn (image px), to erase it when the route changes.
    drawn: Vec<(f64, f64)>,
    progress: Progress,
    follower: Follower,
    /// The obstacle avoided last tick and the side of the turn (0 = slowed).
    active: Option<(usize, f64)>,
    last_mode: ControlMode,
    cruise_mps: f64,
    /// The fraction of the cruise speed a slow link allows (`exec::latency`), 1 = all.
    speed_factor: f64,
    hold: bool,
    /// Patrols no longer predicted along their lines (the AMR waited too long for them and
    /// there was no other way: it goes when the cone's constant-velocity test lets it).
    released: Vec<usize>,
    guard: Guard,
}

impl<'g> AmrController<'g> {
    /// A controller on `grid` (cells of `cell_size_m`) driving the route through `cells`.
    pub fn new(p: AmrParams, grid: &'g Grid, cell_size_m: f64, cells: &[Cell]) -> Self {
        let raster = Raster::new(grid.width(), grid.height(), p.px_per_cell, cell_size_m);
        let cruise_mps = p
            .drive
            .wheel_speed_mps(p.gains.motor_initial.round() as i16);
        let follower = Follower::new(p.gains, p.ring_radius_px);
        let mut c = AmrController {
            p,
            grid,
            cell_size_m,
            raster,
            drawn: Vec::new(),
            progress: Progress::new(&[(0.0, 0.0)]),
            follower,
            active: None,
            last_mode: ControlMode::Follow,
            cruise_mps,
            speed_factor: 1.0,
            hold: false,
            released: Vec::new(),
            guard: Guard::default(),
        };
        c.set_route(None, cells);
        c
    }

    /// The AMR's cruise speed (Table 3's motor initial), m/s.
    pub fn cruise_mps(&self) -> f64 {
        self.cruise_mps
    }

    /// Drive at `factor` (0..=1) of the cruise speed from now on, steering scaled with it
    /// so the path's curvature stays (a slow link: `exec::latency`).
    pub fn set_speed_factor(&mut self, factor: f64) {
        self.speed_factor = factor.clamp(0.0, 1.0);
    }

    /// The speed the avoider plans with, m/s.
    fn speed_mps(&self) -> f64 {
        self.cruise_mps * self.speed_factor
    }

    /// Drive the route through `cells` from now on, starting at `from_m` (the AMR's
    /// position, so that a new route does not send it back to its cell's centre) or at the
    /// first cell's centre.
    pub fn set_route(&mut self, from_m: Option<(f64, f64)>, cells: &[Cell]) {
        let cs = self.cell_size_m;
        let mut pts_m: Vec<(f64, f64)> = Vec::with_capacity(cells.len() + 1);
        let skip = usize::from(from_m.is_some());
        if let Some(p) = from_m {
            pts_m.push(p);
        }
        pts_m.extend(cells.iter().skip(skip).map(|&c| c.centre_m(cs)));
        if pts_m.is_empty() {
            pts_m.push((0.0, 0.0));
        }
        let px_per_m = self.raster.px_per_m();
        let pts_px: Vec<(f64, f64)> = pts_m
            .iter()
            .map(|&(x, y)| (x * px_per_m, y * px_per_m))
            .collect();
        let w = self.p.line_width_px;
        self.raster.erase_polyline(&self.drawn, w, PATH);
        self.drawn = Raster::extended(&pts_px, self.p.end_extension_px);
        self.raster.draw_polyline(&self.drawn, w, PATH);
        self.progress = Progress::new(&pts_m);
    }

    /// Hold (stop in the cell) while `on`: the planner's wait.
    pub fn set_hold(&mut self, on: bool) {
        self.hold = on;
    }

    /// Judge patrol `k` by the cone's own constant-velocity assumption from now on, not by
    /// its line (see [`Self::step`]): the bounded wait's last resort.
    pub fn release(&mut self, k: usize) {
        if !self.released.contains(&k) {
            self.released.push(k);
        }
    }

    /// The route line (for tests and the console).
    pub fn raster(&self) -> &Raster {
        &self.raster
    }

    /// One control tick: the wheel commands for what the AMR sees.
    pub fn step(&mut self, sight: &Sight<'_>) -> AmrCommand {
        let amr = sight.pose;
        let p = &self.p;
        let here_m = (amr.x_m, amr.y_m);
        let along = self.progress.update(here_m);
        let (measured, mut follow_error) = self.follower.error(&self.raster, amr);
        let aim = (p.rejoin_lookahead_m > 0.0)
            .then(|| self.progress.point_at(along + p.rejoin_lookahead_m));
        if let Some(aim) = aim {
            let bearing = (aim.1 - amr.y_m).atan2(aim.0 - amr.x_m);
            let aim_error = wrap_angle(bearing - amr.heading_rad) / RING_STEP_RAD;
            // The ring cannot tell the way along the line: where the route doubles back
            // it may lead the AMR back toward the start.
            let backward = measured.is_some_and(|e| {
                wrap_angle((e - aim_error) * RING_STEP_RAD).abs() > p.ring_override_rad
            });
            if measured.is_none() || backward {
                follow_error = aim_error.clamp(-11.0, 12.0);
                self.follower.set_last_error(follow_error);
            }
        }
        // The heading the cone judges: toward the route ahead (smoother than the ring's
        // sensor direction on a zigzag), or the ring's direction without the rejoin.
        let wanted = match aim {
            Some(aim) if !self.hold => (aim.1 - amr.y_m).atan2(aim.0 - amr.x_m),
            _ if self.hold => amr.heading_rad,
            _ => amr.heading_rad + follow_error * RING_STEP_RAD,
        };
        let me = Motion {
            p: Vector2::new(amr.x_m, amr.y_m),
            v: sight.velocity,
        };
        let here = self.progress.point_at(along);
        let hold = self.hold;
        let progress = &self.progress;
        // Holding, the AMR's "route" is its spot: waiting is judged where it stands.
        let shift = |d: f64| {
            if hold {
                return Vector2::zeros();
            }
            let q = progress.point_at(along + d);
            Vector2::new(q.0 - here.0, q.1 - here.1)
        };
        let tracks = self.tracks(sight);
        let free = |h: f64| {
            heading_free(
                self.grid,
                self.cell_size_m,
                amr,
                h,
                p.avoid.turn_check_m,
                p.avoid.turn_clearance_m,
            )
        };
        let avoidance = decide(
            &p.avoid,
            &Scene {
                amr: me,
                heading: amr.heading_rad,
                cruise_mps: self.speed_mps(),
                wanted,
                radius_m: p.amr_radius_m,
                shift: &shift,
                heading_free: &free,
                patrols: &tracks,
                active: self.active,
            },
        );
        self.active = match avoidance {
            Avoidance::Clear => None,
            Avoidance::Turn {
                obstacle,
                d_alpha_rad,
            } => Some((obstacle, d_alpha_rad.signum())),
            Avoidance::Slow { obstacle, .. } => Some((obstacle, 0.0)),
        };
        let full = p.gains.motor_initial;
        // A slow link's speed: the base command of that speed, the steering scaled alike.
        let (base, cruise_scale) = if self.speed_factor < 1.0 {
            let b = p
                .drive
                .command_for_speed(self.cruise_mps * self.speed_factor);
            (b.min(full), b.min(full) / full.max(1e-9))
        } else {
            (full, 1.0)
        };
        let (mode, error, base, scale) = match avoidance {
            Avoidance::Turn { d_alpha_rad, .. } => (
                ControlMode::AvoidTurn,
                (d_alpha_rad / RING_STEP_RAD).clamp(-11.0, 12.0),
                base,
                cruise_scale,
            ),
            _ if self.hold => (ControlMode::Hold, 0.0, 0.0, 0.0),
            Avoidance::Clear => (ControlMode::Follow, follow_error, base, cruise_scale),
            Avoidance::Slow { speed_mps, .. } => {
                let b = p.drive.command_for_speed(speed_mps).min(base);
                let b = if b <= f64::from(p.drive.dead_band) {
                    0.0
                } else {
                    b
                };
                (ControlMode::AvoidSlow, follow_error, b, b / full.max(1e-9))
            }
        };
        if mode != self.last_mode {
            // A mode switch restarts the PID memory, so D does not kick (CHOICE).
            self.follower.reset_to(error);
            self.last_mode = mode;
        }
        let (mut left, mut right) = if mode == ControlMode::Hold {
            (0, 0)
        } else {
            self.follower.steer_scaled(error, base, scale)
        };
        let mut mode = mode;
        let cruise_mps = self.speed_mps();
        let patrol_gap = |speed: f64, omega: f64| {
            if !p.guard_patrols {
                return f64::INFINITY;
            }
            let scene = Scene {
                amr: me,
                heading: amr.heading_rad,
                cruise_mps,
                wanted,
                radius_m: p.amr_radius_m,
                shift: &|_| Vector2::zeros(),
                heading_free: &|_| true,
                patrols: &tracks,
                active: None,
            };
            arc_gap_m(&p.avoid, &scene, speed, omega, p.guard_s)
        };
        let around = Surroundings {
            grid: self.grid,
            cell_size_m: self.cell_size_m,
            patrol_gap: &patrol_gap,
            refuse_closer: p.guard_closer,
        };
        if mode != ControlMode::Hold
            && let Some((l, r)) = self.guard.check(
                &around,
                &p.drive,
                amr,
                (left, right),
                p.guard_s,
                error.signum(),
            )
        {
            (left, right, mode) = (l, r, ControlMode::Guard);
        }
        AmrCommand {
            left,
            right,
            mode,
            measured,
            obstacle: self.active.map(|(k, _)| k),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::avoid::AvoidParams;

    fn params() -> AmrParams {
        AmrParams {
            gains: PidGains::AMR,
            ring_radius_px: 10.0,
            px_per_cell: 10.0,
            line_width_px: 4.0,
            end_extension_px: 10.0,
            rejoin_lookahead_m: 0.1,
            ring_override_rad: std::f64::consts::FRAC_PI_2,
            amr_radius_m: 0.05,
            guard_s: 0.1,
            guard_patrols: true,
            guard_closer: true,
            avoid: AvoidParams::default(),
            drive: DriveParams::default(),
        }
    }

    fn east_route() -> Vec<Cell> {
        (2..18).map(|x| Cell::new(x, 5)).collect()
    }

    fn at(x_m: f64, y_m: f64, heading_rad: f64) -> Pose {
        Pose {
            x_m,
            y_m,
            heading_rad,
        }
    }

    fn quiet(pose: Pose) -> Sight<'static> {
        Sight {
            pose,
            velocity: Vector2::new(pose.heading_rad.cos(), pose.heading_rad.sin()) * 0.44,
            tracks: &[],
        }
    }

    #[test]
    fn on_its_line_it_follows_straight_at_table_3_speed() {
        let g = Grid::new(20, 10);
        let mut c = AmrController::new(params(), &g, 0.05, &east_route());
        let cmd = c.step(&quiet(at(0.125, 0.275, 0.0)));
        assert_eq!(cmd.mode, ControlMode::Follow);
        assert_eq!((cmd.left, cmd.right), (100, 100));
        assert_eq!(cmd.measured, Some(0.0));
        // Off to the left of the line (smaller y), it turns right: left wheel faster.
        let cmd = c.step(&quiet(at(0.2, 0.26, 0.0)));
        assert!(cmd.left > cmd.right, "{cmd:?}");
    }

    #[test]
    fn holding_it_stands_still() {
        let g = Grid::new(20, 10);
        let mut c = AmrController::new(params(), &g, 0.05, &east_route());
        c.set_hold(true);
        let cmd = c.step(&quiet(at(0.125, 0.275, 0.0)));
        assert_eq!((cmd.mode, cmd.left, cmd.right), (ControlMode::Hold, 0, 0));
        c.set_hold(false);
        assert_eq!(
            c.step(&quiet(at(0.125, 0.275, 0.0))).mode,
            ControlMode::Follow
        );
    }

    #[test]
    fn a_new_route_starts_where_the_robot_is() {
        let g = Grid::new(20, 10);
        let mut c = AmrController::new(params(), &g, 0.05, &east_route());
        let before = c.raster().count(PATH);
        // A route south from (10, 5): drawn from the robot's position, not its cell.
        let south: Vec<Cell> = (5..10).map(|y| Cell::new(10, y)).collect();
        c.set_route(Some((0.51, 0.27)), &south);
        assert!(c.raster().count(PATH) < before, "the old line was erased");
        let cmd = c.step(&quiet(at(0.51, 0.27, 0.0)));
        // Heading east with the line to the south (+y): a right turn.
        assert!(cmd.left > cmd.right, "{cmd:?}");
    }

    #[test]
    fn a_head_on_patrol_is_avoided_and_a_released_one_judged_by_the_cone_alone() {
        let g = Grid::new(40, 10);
        let route: Vec<Cell> = (2..38).map(|x| Cell::new(x, 5)).collect();
        let mut c = AmrController::new(params(), &g, 0.05, &route);
        let line: Vec<Vector2<f64>> = (2..38)
            .map(|x| Vector2::new((f64::from(x) + 0.5) * 0.05, 0.275))
            .collect();
        let tracks = [PatrolTrack {
            line: &line,
            motion: Motion {
                p: Vector2::new(0.8, 0.275),
                v: Vector2::new(-0.3, 0.0),
            },
            speed_mps: 0.3,
            radius_m: 0.05,
        }];
        let sight = Sight {
            pose: at(0.3, 0.275, 0.0),
            velocity: Vector2::new(0.44, 0.0),
            tracks: &tracks,
        };
        let cmd = c.step(&sight);
        assert!(cmd.mode.is_avoiding() && cmd.obstacle == Some(0), "{cmd:?}");
        // Waiting on its line is no answer either: the hazard of standing is close.
        assert!(c.hazard_s(&sight, &[Cell::new(6, 5)], Cell::new(6, 5)) < 2.0);
        assert!(c.route_conflict_s(&sight, &route[4..]) < 2.0);
        c.release(0);
        assert!(c.step(&sight).mode.is_avoiding());
    }
}
