//! The AMR's path follower (seed sec. 4.4): the 24-sensor ring (Eq. 8-9) feeds the PID of
//! Eq. 10-12 with the gains of Table 3 (Kp 20, Ki 0, Kd 3, motor initial 100).
//!
//! A positive error means the path is to the robot's right (higher sensor numbers); the
//! PID value is then positive, the left motor runs faster (Eq. 12) and the robot turns
//! right, which is clockwise in the y-down world frame: the loop closes with this sign.
//!
//! CHOICES (listed in docs/algorithms.md):
//! - No sensor detects (the robot has left the line by more than the ring radius, e.g.
//!   after avoiding an obstacle): it aims at the route's point `rejoin_lookahead_m` ahead
//!   of its nearest point (the rejoin); with the rejoin off (0) the last error is kept, a
//!   search turn toward where it last saw the line. Before any detection the error is 0.
//! - End of path: the image line is extended past the target by `end_extension_px`
//!   (default: the ring radius), so that the ring keeps seeing a line ahead while the robot
//!   enters the target area instead of turning toward the line behind it.
//! - Target area: reached when the robot's centre is within `target_radius_m` of the goal
//!   cell's centre; the executor then stops the motors.

use super::pid::{Pid, PidGains, motor_commands};
use super::route::Route;
use super::sensors::{Image, PATH, RING_STEP_RAD, read_ring_error};
use crate::ranges::{KeyRange, RangeTable};
use crate::robot::Pose;
use crate::robot::kinematics::wrap_angle;

/// `[execution.follow]`: the AMR's line follower (seed sec. 4.4, Table 3) and the image it
/// reads. SEED = the paper's value, CHOICE = ours.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct FollowParams {
    /// SEED Table 3: Kp 20, Ki 0, Kd 3, motor initial 100.
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    pub motor_initial: f64,
    /// Image pixels per grid cell of the "final image" (CHOICE 10).
    pub px_per_cell: f64,
    /// Width of the drawn route line, px (CHOICE 4).
    pub line_width_px: f64,
    /// Radius of the 24-sensor ring, px (CHOICE 10, one cell).
    pub ring_radius_px: f64,
    /// The line continues this far past the target, px; negative = the ring radius
    /// (CHOICE -1).
    pub end_extension_px: f64,
    /// With no sensor on the line, aim at the route's point this far ahead of the nearest
    /// one, m; 0 = keep the last error (CHOICE 0.1).
    pub rejoin_lookahead_m: f64,
    /// The route is drawn as straight segments that keep this clearance from blocked cells
    /// and the map's edge (string pulling, `control::route::smooth`), m; 0 = through every
    /// cell centre (CHOICE 0.02: the follower swings about 1-2 cm about its line).
    pub smooth_m: f64,
}

impl Default for FollowParams {
    fn default() -> Self {
        FollowParams {
            kp: PidGains::AMR.kp,
            ki: PidGains::AMR.ki,
            kd: PidGains::AMR.kd,
            motor_initial: PidGains::AMR.motor_initial,
            px_per_cell: 10.0,
            line_width_px: 4.0,
            ring_radius_px: 10.0,
            end_extension_px: -1.0,
            rejoin_lookahead_m: 0.1,
            smooth_m: 0.02,
        }
    }
}

impl FollowParams {
    pub const RANGES: RangeTable = RangeTable {
        keys: &[
            KeyRange::real("kp", 0.0, 10_000.0, "PID gain"),
            KeyRange::real("ki", 0.0, 10_000.0, "PID gain"),
            KeyRange::real("kd", 0.0, 10_000.0, "PID gain"),
            KeyRange::above("motor_initial", 0.0, 255.0, "motor units"),
            KeyRange::real("px_per_cell", 1.0, 100.0, "image px per cell"),
            KeyRange::above("line_width_px", 0.0, 100.0, "px"),
            KeyRange::above("ring_radius_px", 0.0, 100.0, "px"),
            KeyRange::real(
                "end_extension_px",
                -1000.0,
                1000.0,
                "px; negative = the ring radius",
            ),
            KeyRange::real("rejoin_lookahead_m", 0.0, 100.0, "m; 0 = off"),
            KeyRange::real("smooth_m", 0.0, 10.0, "m; 0 = off"),
        ],
        tables: &[],
    };

    pub fn gains(&self) -> PidGains {
        PidGains {
            kp: self.kp,
            ki: self.ki,
            kd: self.kd,
            motor_initial: self.motor_initial,
        }
    }

    /// The route line's extension past the target, px.
    pub fn end_extension(&self) -> f64 {
        if self.end_extension_px < 0.0 {
            self.ring_radius_px
        } else {
            self.end_extension_px
        }
    }

    /// An empty route drawn as this follower reads it.
    pub fn route(&self, grid: &crate::grid::Grid, cell_size_m: f64) -> Route {
        Route::new(
            grid,
            cell_size_m,
            self.px_per_cell,
            self.line_width_px,
            self.end_extension(),
            self.smooth_m,
        )
    }
}

/// The follower's output for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowStep {
    /// Eq. 9 error measured now, or `None` when no sensor detects.
    pub measured: Option<f64>,
    /// The error fed to the PID (the measured one, else the last one).
    pub error: f64,
    pub left: i16,
    pub right: i16,
}

/// The AMR controller state.
#[derive(Debug, Clone)]
pub struct Follower {
    pid: Pid,
    ring_radius_px: f64,
    last_error: f64,
}

impl Follower {
    pub fn new(gains: PidGains, ring_radius_px: f64) -> Self {
        Follower {
            pid: Pid::new(gains),
            ring_radius_px,
            last_error: 0.0,
        }
    }

    pub fn gains(&self) -> PidGains {
        self.pid.gains
    }

    /// Read the ring (Eq. 8-9).
    pub fn sense(&self, raster: &impl Image, pose: Pose) -> Option<f64> {
        read_ring_error(raster, pose, self.ring_radius_px, PATH)
    }

    /// The error to steer by: the measured one (Eq. 9), else the last one. Returns
    /// (measured, used).
    pub fn error(&mut self, raster: &impl Image, pose: Pose) -> (Option<f64>, f64) {
        let measured = self.sense(raster, pose);
        let error = measured.unwrap_or(self.last_error);
        self.last_error = error;
        (measured, error)
    }

    /// Eq. 10-12 for `error` at base command `motor_initial`, the PID value scaled by
    /// `scale` (CHOICE: the avoider's slow-down scales the steering with the base speed,
    /// so the path curvature stays the same and a stopped robot does not spin).
    pub fn steer_scaled(&mut self, error: f64, motor_initial: f64, scale: f64) -> (i16, i16) {
        motor_commands(motor_initial, scale * self.pid.update(error))
    }

    /// Steer by an error in sensor units (also the avoider's heading change), Eq. 10-12.
    pub fn steer(&mut self, error: f64, motor_initial: f64) -> (i16, i16) {
        self.steer_scaled(error, motor_initial, 1.0)
    }

    /// One control tick at the Table 3 base speed: Eq. 8-12.
    pub fn step(&mut self, raster: &impl Image, pose: Pose) -> FollowStep {
        let (measured, error) = self.error(raster, pose);
        let (left, right) = self.steer(error, self.pid.gains.motor_initial);
        FollowStep {
            measured,
            error,
            left,
            right,
        }
    }

    /// The error to steer by along `route` (Eq. 8-9), with the rejoin when the ring sees
    /// no line: (measured, used), in sensor steps (15 degrees, positive = right).
    pub fn route_error(
        &mut self,
        route: &Route,
        pose: Pose,
        rejoin_lookahead_m: f64,
    ) -> (Option<f64>, f64) {
        let (measured, error) = self.error(route.image(), pose);
        if measured.is_some() || rejoin_lookahead_m <= 0.0 {
            return (measured, error);
        }
        let aim = route.point_at(route.progress() + rejoin_lookahead_m);
        let bearing = (aim.1 - pose.y_m).atan2(aim.0 - pose.x_m);
        let e = (wrap_angle(bearing - pose.heading_rad) / RING_STEP_RAD).clamp(-11.0, 12.0);
        self.last_error = e;
        (None, e)
    }

    /// A mode switch: restart the PID memory at `error` so D does not kick.
    pub fn reset_to(&mut self, error: f64) {
        self.pid.reset_to(error);
    }
}

/// Whether the robot is in the target area.
pub fn target_reached(pose: Pose, goal_x_m: f64, goal_y_m: f64, radius_m: f64) -> bool {
    (pose.x_m - goal_x_m).hypot(pose.y_m - goal_y_m) <= radius_m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::sensors::Raster;
    use crate::grid::Cell;

    fn raster(path: &[Cell]) -> Raster {
        Raster::for_path(20, 20, 10.0, 0.05, path, 4.0, 10.0)
    }

    #[test]
    fn straight_path_gives_error_0_and_equal_motors() {
        let path: Vec<Cell> = (2..15).map(|x| Cell::new(x, 5)).collect();
        let mut f = Follower::new(PidGains::AMR, 10.0);
        let s = f.step(
            &raster(&path),
            Pose {
                x_m: 0.325,
                y_m: 0.275,
                heading_rad: 0.0,
            },
        );
        assert_eq!(s.measured, Some(0.0));
        assert_eq!((s.left, s.right), (100, 100));
    }

    #[test]
    fn path_to_the_right_turns_right() {
        // The robot at (5, 5) facing east; the path goes from it south-east, then south:
        // to the robot's right in the y-down frame.
        let path = [
            Cell::new(5, 5),
            Cell::new(6, 6),
            Cell::new(6, 7),
            Cell::new(6, 8),
            Cell::new(6, 9),
        ];
        let mut f = Follower::new(PidGains::AMR, 10.0);
        let s = f.step(
            &raster(&path),
            Pose {
                x_m: 0.275,
                y_m: 0.275,
                heading_rad: 0.0,
            },
        );
        // The SE diagonal crosses the ring at +45 degrees: sensor 15, error 3.
        assert_eq!(s.measured, Some(3.0));
        // PID = 20 * 3 + 3 * (3 - 0) = 69: left 169, right 31.
        assert_eq!((s.left, s.right), (169, 31));
        assert!(s.left > s.right, "left motor faster turns right");
    }

    #[test]
    fn lost_line_keeps_the_last_error() {
        let path: Vec<Cell> = (2..15).map(|x| Cell::new(x, 5)).collect();
        let r = raster(&path);
        let mut f = Follower::new(PidGains::AMR, 10.0);
        let on = f.step(
            &r,
            Pose {
                x_m: 0.325,
                y_m: 0.275 + 0.03,
                heading_rad: 0.0,
            },
        );
        assert!(on.measured.unwrap() < 0.0);
        let off = f.step(
            &r,
            Pose {
                x_m: 0.325,
                y_m: 0.8,
                heading_rad: 0.0,
            },
        );
        assert_eq!(off.measured, None);
        assert_eq!(off.error, on.error);
    }

    #[test]
    fn target_area() {
        let p = Pose {
            x_m: 1.0,
            y_m: 1.0,
            heading_rad: 0.0,
        };
        assert!(target_reached(p, 1.02, 1.04, 0.05));
        assert!(!target_reached(p, 1.04, 1.04, 0.05));
    }
}
